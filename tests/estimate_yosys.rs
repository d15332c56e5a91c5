//! The resource estimate against Yosys: `tools/estimate-vs-yosys --quick` (the small models, their
//! budget and objective variants, and one mid-size case) must be within the tolerance of
//! docs/estimates.md. Needs yosys and python3; in CI (CI=true) a missing yosys is a failure,
//! elsewhere the test is skipped with a note.

mod common;
use std::process::Command;

#[test]
fn estimate_matches_yosys_on_quick_cases() {
    let tools = [("yosys", "-V"), ("python3", "--version")];
    if !common::tools_present(&tools, "the estimate-vs-Yosys comparison") {
        return;
    }
    let root = common::root();
    let out = Command::new("python3")
        .arg(root.join("tools").join("estimate-vs-yosys"))
        .arg("--quick")
        .arg("--bin")
        .arg(env!("CARGO_BIN_EXE_mlp2rtl"))
        .output()
        .expect("tools/estimate-vs-yosys runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    assert!(
        out.status.success(),
        "estimate outside tolerance or a tool failed (exit {:?}):\n{stdout}\n{stderr}",
        out.status.code()
    );
    // every quick case produced a row
    let rows = stdout.lines().filter(|l| l.ends_with("yes")).count();
    assert!(rows >= 10, "expected at least 10 cases:\n{stdout}");
}
