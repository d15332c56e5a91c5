//! mlp2rtl's shift-add layers against da4ml 0.6.0 on the same constant matrices (cartpole's fc1
//! and fc3, at zero DSPs, both synthesized by Yosys): `tools/bench-cmvm --check` fails when
//! mlp2rtl needs more LUTs than da4ml. Makes the venv of `tools/da4ml/setup.sh` once (da4ml and
//! numpy from PyPI). Needs python3 and yosys; in CI (CI=true) a missing one is a failure,
//! elsewhere the test is skipped with a note. The whole comparison (all layers, f1tenth too) is
//! `tools/bench-cmvm` (docs/qor.md).

mod common;
use std::process::Command;

#[test]
fn shift_add_layers_need_fewer_luts_than_da4ml() {
    let tools = [
        ("yosys", "-V"),
        ("python3", "--version"),
        ("bash", "--version"),
    ];
    if !common::tools_present(&tools, "the da4ml comparison") {
        return;
    }
    let root = common::root();
    let out = Command::new("bash")
        .arg(root.join("tools").join("bench-cmvm"))
        .args(["--layers", "fc1,fc3", "--check", "cartpole"])
        .env("MLP2RTL_BIN", env!("CARGO_BIN_EXE_mlp2rtl"))
        .output()
        .expect("tools/bench-cmvm runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    assert!(
        out.status.success(),
        "mlp2rtl needs more LUTs than da4ml, or a tool failed (exit {:?}):\n{stdout}\n{stderr}",
        out.status.code()
    );
    // both layers gave a row with a ratio below one
    for layer in ["fc1", "fc3"] {
        let row = stdout
            .lines()
            .find(|l| l.split_whitespace().nth(1) == Some(layer))
            .unwrap_or_else(|| panic!("no row for {layer}:\n{stdout}"));
        let ratio: f64 = row.rsplit('|').next().unwrap().trim().parse().unwrap();
        assert!(ratio > 0.0 && ratio < 1.0, "{layer}: {row}");
    }
}
