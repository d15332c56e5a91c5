//! Golden outputs: for each case (a model and either command-line options or an explicit
//! binding plan) the datapath dump, the estimate and every file a compile writes are compared
//! with the checked-in files under tests/golden/<case>/. Any change of generated output fails
//! here until it is reviewed and blessed on purpose:
//!
//!     MLP2RTL_BLESS=1 cargo test --release --test golden
//!
//! rewrites the folders of the cases that differ (and only those); `git diff tests/golden` then
//! shows what changed. See docs/testing.md.

use mlp2rtl::CompileOptions;
use mlp2rtl::hw::build::{LayerChoice, Plan, build};
use mlp2rtl::model::{LoadOptions, Network, load_file};
use mlp2rtl::passes::schedule::{Budget, Objective};
use mlp2rtl::target;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

enum How {
    /// The compile command with these options (after `MODEL --target zynq7020`): `--budget B`,
    /// `--objective area`, `--max-latency-ns N`.
    Options(&'static [&'static str]),
    /// The datapath of this plan, one choice per layer: `lut`, `lut3` (ternary adders),
    /// `dspN`, `actN` / `actNb` (N lanes, distributed / block ROM), `chainD.P` / `chainD.Pb`
    /// (D DSPs, P table ports; over as many dense layers as the `chained` layers after it
    /// reach), `chained`.
    Plan(&'static str),
}

struct Case {
    name: &'static str,
    model: &'static str,
    how: How,
}

const CASES: &[Case] = &[
    // models/small at the default options: LUT shift-add, ROM lanes, logic activations
    Case {
        name: "tiny_2_2_1-default",
        model: "models/small/tiny_2_2_1.json",
        how: How::Options(&[]),
    },
    Case {
        name: "tiny_tanh-default",
        model: "models/small/tiny_tanh.json",
        how: How::Options(&[]),
    },
    Case {
        name: "tiny_sigmoid_exact-default",
        model: "models/small/tiny_sigmoid_exact.json",
        how: How::Options(&[]),
    },
    Case {
        name: "tiny_wrap-default",
        model: "models/small/tiny_wrap.json",
        how: How::Options(&[]),
    },
    Case {
        name: "softmax_3_4_3-default",
        model: "models/small/softmax_3_4_3.json",
        how: How::Options(&[]),
    },
    Case {
        name: "sparse_4_8_2-area",
        model: "models/small/sparse_4_8_2.json",
        how: How::Options(&["--objective", "area"]),
    },
    // every binding family on the small models, by explicit plans
    Case {
        name: "tiny_tanh-plan-dsp2-act1b-lut3",
        model: "models/small/tiny_tanh.json",
        how: How::Plan("dsp2,act1b,lut3"),
    },
    Case {
        name: "tiny_tanh-plan-lut3-act2-dsp1",
        model: "models/small/tiny_tanh.json",
        how: How::Plan("lut3,act2,dsp1"),
    },
    Case {
        name: "tiny_tanh-plan-chain2.1",
        model: "models/small/tiny_tanh.json",
        how: How::Plan("chain2.1,chained,chained"),
    },
    Case {
        name: "tiny_tanh-plan-chain3.2b",
        model: "models/small/tiny_tanh.json",
        how: How::Plan("chain3.2b,chained,chained"),
    },
    Case {
        name: "sparse_4_8_2-plan-dsp3-act4-dsp1",
        model: "models/small/sparse_4_8_2.json",
        how: How::Plan("dsp3,act4,dsp1"),
    },
    Case {
        name: "sparse_4_8_2-plan-ring3-act4-dsp1",
        model: "models/small/sparse_4_8_2.json",
        how: How::Plan("ring3,act4,dsp1"),
    },
    Case {
        name: "sparse_4_8_2-plan-chain3.8",
        model: "models/small/sparse_4_8_2.json",
        how: How::Plan("chain3.8,chained,chained"),
    },
    Case {
        name: "tiny_sigmoid_exact-plan-dsp1-act1",
        model: "models/small/tiny_sigmoid_exact.json",
        how: How::Plan("dsp1,act1"),
    },
    // the paper models under each binding family the scheduler picks
    Case {
        name: "cartpole-default",
        model: "models/cartpole.json",
        how: How::Options(&[]),
    },
    Case {
        name: "cartpole-lut-only",
        model: "models/cartpole.json",
        how: How::Options(&["--budget", "dsp=0,lut=100%,bram=100%"]),
    },
    Case {
        name: "cartpole-dsp-shared",
        model: "models/cartpole.json",
        how: How::Options(&["--budget", "lut=15%,dsp=5%"]),
    },
    Case {
        name: "f1tenth-default",
        model: "models/f1tenth.json",
        how: How::Options(&[]),
    },
    Case {
        name: "f1tenth-chain",
        model: "models/f1tenth.json",
        how: How::Options(&["--budget", "lut=17000,dsp=26,bram=22"]),
    },
    Case {
        name: "f1tenth-area",
        model: "models/f1tenth.json",
        how: How::Options(&["--objective", "area", "--max-latency-ns", "2000"]),
    },
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn load(p: &str) -> Network {
    load_file(&root().join(p), &LoadOptions::default()).unwrap()
}

fn parse_plan(net: &Network, text: &str) -> Plan {
    let layers: Vec<LayerChoice> = text
        .split(',')
        .map(|c| {
            let num = |s: &str| s.parse::<usize>().unwrap();
            if c == "lut" {
                LayerChoice::Lut { ternary: false }
            } else if c == "lut3" {
                LayerChoice::Lut { ternary: true }
            } else if c == "chained" {
                LayerChoice::Chained
            } else if let Some(n) = c.strip_prefix("ring") {
                LayerChoice::Dsp {
                    dsps: num(n),
                    ring: true,
                }
            } else if let Some(n) = c.strip_prefix("dsp") {
                LayerChoice::Dsp {
                    dsps: num(n),
                    ring: false,
                }
            } else if let Some(n) = c.strip_prefix("act") {
                let block = n.ends_with('b');
                LayerChoice::Act {
                    lanes: num(n.trim_end_matches('b')),
                    block,
                }
            } else if let Some(n) = c.strip_prefix("chain") {
                // chainD.P, then `b` for block RAM ports, `r` for inputs on rings, `w` for
                // weights in block ROMs
                let wbram = n.ends_with('w');
                let n = n.trim_end_matches('w');
                let ring = n.ends_with('r');
                let n = n.trim_end_matches('r');
                let block = n.ends_with('b');
                let (d, p) = n.trim_end_matches('b').split_once('.').unwrap();
                LayerChoice::Chain {
                    dsps: num(d),
                    ports: num(p),
                    block,
                    // set below from the `chained` layers after it
                    dense: 0,
                    ring,
                    wbram,
                }
            } else {
                panic!("plan choice `{c}`")
            }
        })
        .collect();
    assert_eq!(layers.len(), net.layers.len(), "plan `{text}`");
    // a chain takes the dense layers of the `chained` layers after it
    let mut layers = layers;
    for k in 0..layers.len() {
        if let LayerChoice::Chain { dense, .. } = &mut layers[k].clone() {
            let n = layers[k + 1..]
                .iter()
                .take_while(|c| **c == LayerChoice::Chained)
                .count();
            *dense = n / 2 + 1;
            if let LayerChoice::Chain { dense: d, .. } = &mut layers[k] {
                *d = *dense;
            }
        }
    }
    Plan { layers }
}

fn compile_options(opts: &[&str]) -> CompileOptions {
    let dev = target::find("zynq7020").unwrap();
    let mut o = CompileOptions::new(dev);
    for pair in opts.chunks(2) {
        match pair {
            ["--budget", b] => o.budget = Budget::parse(Some(b), dev).unwrap(),
            ["--objective", "area"] => o.objective = Objective::Area,
            ["--max-latency-ns", n] => o.max_latency_ns = Some(n.parse().unwrap()),
            _ => panic!("option {pair:?}"),
        }
    }
    o
}

/// The files of one case, name → text.
fn outputs(case: &Case) -> BTreeMap<String, String> {
    let net = load(case.model);
    let mut out = BTreeMap::new();
    match case.how {
        How::Options(opts) => {
            let a = mlp2rtl::compile(&net, &compile_options(opts)).unwrap();
            out.insert("datapath.dump".to_string(), a.sched.dp.dump());
            for (name, text) in a.files {
                out.insert(name, text);
            }
        }
        How::Plan(text) => {
            let dev = target::find("zynq7020").unwrap();
            let plan = parse_plan(&net, text);
            let dp = build(&net, &plan, dev, 200.0).unwrap();
            let (total, per) = mlp2rtl::estimate::estimate(&dp, dev);
            let mut est = serde_json::to_string_pretty(&serde_json::json!({
                "total": total,
                "per_layer": per,
            }))
            .unwrap();
            est.push('\n');
            out.insert("estimate.json".to_string(), est);
            out.insert("datapath.dump".to_string(), dp.dump());
            let banner = format!("golden case {}", case.name);
            for f in mlp2rtl::emit::verilog::emit(&dp, &banner, &net.hash, dev.part) {
                out.insert(f.name, f.text);
            }
        }
    }
    out
}

fn read_dir(dir: &Path) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            m.insert(name, std::fs::read_to_string(e.path()).unwrap());
        }
    }
    m
}

/// The first differing line of two texts, for the failure message.
fn first_diff(want: &str, got: &str) -> String {
    for (i, (a, b)) in want.lines().zip(got.lines()).enumerate() {
        if a != b {
            let cut = |s: &str| s.chars().take(160).collect::<String>();
            return format!(
                "line {}:\n      golden: {}\n      now:    {}",
                i + 1,
                cut(a),
                cut(b)
            );
        }
    }
    format!(
        "{} lines golden, {} lines now",
        want.lines().count(),
        got.lines().count()
    )
}

/// What differs between the golden files and the outputs (empty when they are equal).
fn differences(golden: &BTreeMap<String, String>, now: &BTreeMap<String, String>) -> Vec<String> {
    let mut d = Vec::new();
    for (name, text) in now {
        match golden.get(name) {
            None => d.push(format!("  {name}: new file (not in the golden folder)")),
            Some(g) if g != text => d.push(format!("  {name}: {}", first_diff(g, text))),
            _ => {}
        }
    }
    for name in golden.keys() {
        if !now.contains_key(name) {
            d.push(format!("  {name}: no longer written"));
        }
    }
    d
}

#[test]
fn golden_outputs() {
    let bless = std::env::var("MLP2RTL_BLESS").is_ok_and(|v| v == "1");
    let base = root().join("tests/golden");
    let mut failures = Vec::new();
    for case in CASES {
        let dir = base.join(case.name);
        let now = outputs(case);
        let golden = read_dir(&dir);
        let diff = differences(&golden, &now);
        if diff.is_empty() {
            continue;
        }
        if bless {
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            for (name, text) in &now {
                std::fs::write(dir.join(name), text).unwrap();
            }
            eprintln!("blessed {}", case.name);
        } else {
            failures.push(format!("{}:\n{}", case.name, diff.join("\n")));
        }
    }
    // a golden folder without a case is stale
    let known: Vec<&str> = CASES.iter().map(|c| c.name).collect();
    for e in std::fs::read_dir(&base).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        if e.path().is_dir() && !known.contains(&n.as_str()) {
            if bless {
                std::fs::remove_dir_all(e.path()).unwrap();
                eprintln!("removed stale {n}");
            } else {
                failures.push(format!("{n}: golden folder of no case"));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "generated output differs from tests/golden (review, then bless with MLP2RTL_BLESS=1 cargo test --release --test golden):\n{}",
        failures.join("\n")
    );
}

/// The comparison itself catches what it must: a changed line, a new file, a missing file.
#[test]
fn differences_are_reported() {
    let g: BTreeMap<String, String> = [("a.v".to_string(), "x\ny\n".to_string())].into();
    assert!(differences(&g, &g).is_empty());
    let changed: BTreeMap<String, String> = [("a.v".to_string(), "x\nz\n".to_string())].into();
    let d = differences(&g, &changed);
    assert_eq!(d.len(), 1);
    assert!(d[0].contains("line 2"), "{d:?}");
    let extra: BTreeMap<String, String> = [
        ("a.v".to_string(), "x\ny\n".to_string()),
        ("b.v".to_string(), String::new()),
    ]
    .into();
    assert!(differences(&g, &extra)[0].contains("new file"));
    assert!(differences(&extra, &g)[0].contains("no longer written"));
}

/// The dump is deterministic and names every node once.
#[test]
fn dump_is_stable_and_complete() {
    let net = load("models/small/tiny_tanh.json");
    let dev = target::find("zynq7020").unwrap();
    let plan = parse_plan(&net, "dsp2,act1b,lut3");
    let a = build(&net, &plan, dev, 200.0).unwrap();
    let b = build(&net, &plan, dev, 200.0).unwrap();
    assert_eq!(a.dump(), b.dump());
    let nodes = a.dump().lines().filter(|l| l.starts_with('n')).count();
    assert_eq!(nodes, a.graph.node_count());
}
