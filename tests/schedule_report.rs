//! What the scheduler reports holds: the "why" lines are written from the same figures as the
//! table (for every layer that got an option of its own, the DSP/lane count, cycles and resources
//! the line states are those of the table's rows it covers: one row, or three for a DSP chain),
//! and a chosen design fits its budget in the estimate.

mod common;

use mlp2rtl::model::{LoadOptions, load_file};
use serde_json::Value;

/// The numbers after "— " in a reason line: cycles, LUT, DSP, BRAM18.
fn line_figures(line: &str) -> (u64, u64, u64, u64) {
    let tail = line.split(" — ").nth(1).unwrap_or_else(|| panic!("{line}"));
    let nums: Vec<u64> = tail
        .split(':')
        .next()
        .unwrap()
        .split(',')
        .map(|p| p.split_whitespace().next().unwrap().parse().unwrap())
        .collect();
    (nums[0], nums[1], nums[2], nums[3])
}

fn check(report: &str, what: &str) -> usize {
    let r: Value = serde_json::from_str(report).unwrap();
    let layers = r["layers"].as_array().unwrap();
    let reasons = r["reasons"].as_array().unwrap();
    assert_eq!(layers.len(), reasons.len(), "{what}");
    let mut checked = 0;
    for (k, reason) in reasons.iter().enumerate() {
        let line = reason.as_str().unwrap();
        if line.ends_with("on the DSP chain of an earlier layer") {
            continue;
        }
        // the layers this option covers: itself and the chained ones after it
        let mut span = 1;
        while k + span < reasons.len()
            && reasons[k + span]
                .as_str()
                .unwrap()
                .ends_with("on the DSP chain of an earlier layer")
        {
            span += 1;
        }
        let rows = &layers[k..k + span];
        let sum = |key: &str| {
            rows.iter()
                .map(|l| l["resources"][key].as_u64().unwrap())
                .sum::<u64>()
        };
        let first = &rows[0];
        let last = &rows[span - 1];
        let cycles = last["start_cycle"].as_u64().unwrap() + last["latency"].as_u64().unwrap()
            - first["start_cycle"].as_u64().unwrap();
        let (c, lut, dsp, bram) = line_figures(line);
        assert_eq!(
            (c, lut, dsp, bram),
            (cycles, sum("lut"), sum("dsp"), sum("bram18")),
            "{what}: {line}"
        );
        // a DSP or lane count in the line is the table's `parallel`
        let par = first["parallel"].as_u64().unwrap();
        let desc = line.split(": ").nth(1).unwrap();
        if desc.contains("DSP MAC(s)") || desc.contains("lane(s)") {
            let n: u64 = desc.split_whitespace().next().unwrap().parse().unwrap();
            assert_eq!(n, par, "{what}: {line}");
        }
        checked += 1;
    }
    checked
}

#[test]
fn why_lines_state_the_table_figures() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let cases: &[(&str, Option<&str>)] = &[
        ("models/cartpole.json", None),
        ("models/cartpole.json", Some("lut=15%,dsp=5%")),
        ("models/f1tenth.json", Some("lut=17000,dsp=26,bram=22")),
    ];
    let mut checked = 0;
    for (m, budget) in cases {
        let net = load_file(&root.join(m), &LoadOptions::default()).unwrap();
        let a = mlp2rtl::compile(&net, &common::compile_options("zynq7020", *budget)).unwrap();
        checked += check(&a.report_json, &format!("{m} {budget:?}"));
    }
    // random models, some squeezed onto few DSPs
    let dir = tempfile::tempdir().unwrap();
    for seed in 0..24u64 {
        let p = dir.path().join(format!("r{seed}.json"));
        std::fs::write(&p, common::random_model(seed, 12, 12)).unwrap();
        let net = load_file(&p, &LoadOptions::default()).unwrap();
        let budget = if seed % 3 == 0 {
            Some("lut=1%,dsp=6")
        } else {
            None
        };
        if let Ok(a) = mlp2rtl::compile(&net, &common::compile_options("zynq7020", budget)) {
            checked += check(&a.report_json, &format!("random model {seed}"));
        }
    }
    assert!(checked > 50, "only {checked} lines checked");
}

#[test]
fn chosen_designs_fit_their_budget_in_the_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let mut compiled = 0;
    let budgets = [
        "lut=2%,dsp=2",
        "lut=1%,dsp=4",
        "lut=3%,dsp=0,bram=0",
        "lut=600,ff=800,dsp=1",
        "lut=5%,dsp=1%",
    ];
    for seed in 100..130u64 {
        let p = dir.path().join(format!("r{seed}.json"));
        std::fs::write(&p, common::random_model(seed, 16, 12)).unwrap();
        let net = load_file(&p, &LoadOptions::default()).unwrap();
        for b in budgets {
            let opts = common::compile_options("zynq7020", Some(b));
            let Ok(a) = mlp2rtl::compile(&net, &opts) else {
                continue;
            };
            let r = a.total;
            let o = opts.budget;
            assert!(
                r.lut <= o.lut && r.ff <= o.ff && r.dsp <= o.dsp && r.bram18 <= o.bram18,
                "random model {seed}, --budget {b}: {r:?} exceeds {o:?}"
            );
            compiled += 1;
        }
    }
    assert!(compiled > 40, "only {compiled} designs compiled");
}

/// When no design fits, the error names the smallest design as a compile of it reports it: with
/// the budget it suggests, `--objective area` compiles, within that budget.
#[test]
fn the_smallest_design_of_the_error_compiles_within_its_figures() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let mut nets =
        vec![load_file(&root.join("models/f1tenth.json"), &LoadOptions::default()).unwrap()];
    for seed in 200..212u64 {
        let p = dir.path().join(format!("r{seed}.json"));
        std::fs::write(&p, common::random_model(seed, 16, 12)).unwrap();
        nets.push(load_file(&p, &LoadOptions::default()).unwrap());
    }
    let mut checked = 0;
    for net in &nets {
        let e = match mlp2rtl::compile(
            net,
            &common::compile_options("zynq7020", Some("lut=100%,ff=20,dsp=1,bram=0")),
        ) {
            Ok(_) => continue,
            Err(e) => e.message,
        };
        let Some(suggested) = e.split("use at least --budget ").nth(1) else {
            continue;
        };
        let mut opts = common::compile_options("zynq7020", Some(suggested.trim()));
        opts.objective = mlp2rtl::passes::schedule::Objective::Area;
        let a = mlp2rtl::compile(net, &opts).unwrap_or_else(|e| {
            panic!("{}: the suggested budget {suggested} fails: {e}", net.name)
        });
        let (r, b) = (a.total, opts.budget);
        assert!(
            r.lut <= b.lut && r.ff <= b.ff && r.dsp <= b.dsp && r.bram18 <= b.bram18,
            "{}: {r:?} over the suggested {b:?}",
            net.name
        );
        checked += 1;
    }
    assert!(checked >= 5, "only {checked} models checked");
}

/// A clock too fast for a primitive is named where it decides the outcome: a refusal for want
/// of LUTs at 300 MHz says that no product can take a DSP48E1 there (and the same model at
/// 200 MHz, with DSPs, compiles).
#[test]
fn a_refusal_says_what_the_clock_rules_out() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let net = load_file(&root.join("models/f1tenth.json"), &LoadOptions::default()).unwrap();
    let mut o = common::compile_options("zynq7020", None);
    assert!(mlp2rtl::compile(&net, &o).is_ok());
    o.clock_mhz = 300.0;
    let e = match mlp2rtl::compile(&net, &o) {
        Ok(_) => panic!("f1tenth at 300 MHz fits the default budget without DSPs"),
        Err(e) => e.message,
    };
    assert!(e.contains("does not fit the budget"), "{e}");
    assert!(
        e.contains("at 300 MHz") && e.contains("DSP48E1 multiply-accumulate"),
        "{e}"
    );
}
