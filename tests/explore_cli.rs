//! `mlp2rtl explore`: the sweep prints a front whose points no other swept point dominates, the
//! SVG plot is written whole, and the front's points are ones `estimate` reproduces with the
//! budget and objective they name.

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_mlp2rtl"))
        .args(args)
        .output()
        .expect("the mlp2rtl binary runs");
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn front_is_non_dominated_and_reproducible() {
    let m = root().join("models/small/tiny_tanh.json");
    let m = m.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("front.svg");
    let (ok, out, err) = run(&[
        "explore",
        m,
        "--target",
        "zynq7020",
        "--json",
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    let front = v["front"].as_array().unwrap();
    let points = v["points"].as_array().unwrap();
    assert!(!front.is_empty());
    let key = |p: &serde_json::Value| {
        (
            p["latency_cycles"].as_u64().unwrap(),
            p["lut"].as_u64().unwrap(),
            p["dsp"].as_u64().unwrap(),
        )
    };
    for f in front {
        let (l, u, d) = key(f);
        for q in points {
            let (l2, u2, d2) = key(q);
            assert!(
                !(l2 <= l && u2 <= u && d2 <= d && (l2, u2, d2) != (l, u, d)),
                "front point {f} is dominated by {q}"
            );
        }
    }
    // the fastest point, compiled with its own budget, has the latency and LUTs shown
    let p = &front[0];
    let budget = p["budget"].as_str().unwrap();
    let obj = p["objective"].as_str().unwrap();
    let (ok, out, err) = run(&[
        "estimate",
        m,
        "--target",
        "zynq7020",
        "--budget",
        budget,
        "--objective",
        obj,
        "--json",
    ]);
    assert!(ok, "{err}");
    let r: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(r["latency_cycles"].as_u64(), p["latency_cycles"].as_u64());
    assert_eq!(r["resources"]["lut"].as_u64(), p["lut"].as_u64());
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
    check_staircases(&v);
    let stairs = v["staircases"].as_array().unwrap();
    // one path and one legend entry per staircase, the default design ringed and in the legend
    assert_eq!(text.matches("<path ").count(), stairs.len());
    assert!(text.contains(">default design</text>"));
    assert!(v["default"]["latency_cycles"].as_u64().is_some());
    for st in stairs {
        let label = st["label"].as_str().unwrap().replace('<', "&lt;");
        assert!(
            text.contains(&format!(">{label}</text>")),
            "legend lacks {label}"
        );
    }
}

/// Every staircase: its steps within its DSP cap, LUTs rising and latency falling, and no swept
/// point within the cap faster at no more LUTs than a step.
fn check_staircases(v: &serde_json::Value) {
    let points = v["points"].as_array().unwrap();
    let stairs = v["staircases"].as_array().unwrap();
    assert!(!stairs.is_empty());
    let u = |p: &serde_json::Value, k: &str| p[k].as_u64().unwrap();
    for st in stairs {
        let cap = u(st, "max_dsp");
        let steps = st["steps"].as_array().unwrap();
        assert!(!steps.is_empty());
        for w in steps.windows(2) {
            assert!(u(&w[0], "lut") <= u(&w[1], "lut"), "{st}");
            assert!(
                u(&w[0], "latency_cycles") > u(&w[1], "latency_cycles"),
                "{st}"
            );
        }
        for p in steps {
            assert!(u(p, "dsp") <= cap);
            for q in points.iter().filter(|q| u(q, "dsp") <= cap) {
                assert!(
                    !(u(q, "lut") <= u(p, "lut")
                        && u(q, "latency_cycles") < u(p, "latency_cycles")),
                    "step {p} of {} is beaten by {q}",
                    st["label"]
                );
            }
        }
    }
}

#[test]
fn unknown_target_is_a_usage_error() {
    let m = root().join("models/small/tiny_tanh.json");
    let (ok, _, err) = run(&["explore", m.to_str().unwrap(), "--target", "nope"]);
    assert!(!ok);
    assert!(err.contains("unknown target"), "{err}");
}
