//! The resource estimate against Yosys: `tools/estimate-vs-yosys --quick` (the small models, their
//! budget and objective variants, and one mid-size case) must be within the tolerance of
//! docs/estimates.md. Needs yosys and python3; in CI (CI=true) a missing yosys is a failure,
//! elsewhere the test is skipped with a note.

use std::path::PathBuf;
use std::process::Command;

fn have(tool: &str, arg: &str) -> bool {
    Command::new(tool)
        .arg(arg)
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

#[test]
fn estimate_matches_yosys_on_quick_cases() {
    let in_ci = std::env::var("CI").map(|v| v == "true").unwrap_or(false);
    for (tool, arg) in [("yosys", "-V"), ("python3", "--version")] {
        if !have(tool, arg) {
            if in_ci {
                panic!("{tool} is not installed; CI needs it for the estimate-vs-Yosys comparison");
            }
            eprintln!("note: {tool} not found, skipping the estimate-vs-Yosys comparison");
            return;
        }
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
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
