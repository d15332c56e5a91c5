//! Reference (Network) against the cycle-accurate interpreter (Datapath) under several bindings.

use mlp2rtl::hw::build::{LayerChoice, Plan, build};
use mlp2rtl::hw::{Op, RomStyle};
use mlp2rtl::model::{LayerKind, LoadOptions, Network, load_file};
use mlp2rtl::reference::Reference;
use mlp2rtl::sim::{Event, run_stream};
use mlp2rtl::target;

mod common;

/// The small models (models/small).
const SMALL: [&str; 6] = [
    "tiny_2_2_1",
    "tiny_tanh",
    "tiny_sigmoid_exact",
    "tiny_wrap",
    "sparse_4_8_2",
    "softmax_3_4_3",
];

fn load(p: &str) -> Network {
    load_file(std::path::Path::new(p), &LoadOptions::default()).unwrap()
}

fn plan(net: &Network, dsp: Option<usize>, lanes: Option<usize>) -> Plan {
    Plan {
        layers: net
            .layers
            .iter()
            .map(|l| match &l.kind {
                LayerKind::Dense(_) => match dsp {
                    Some(p) => LayerChoice::Dsp {
                        dsps: p,
                        ring: false,
                    },
                    // both adder-tree kinds: ternary on every other layer
                    None => LayerChoice::Lut {
                        ternary: l.index % 2 == 0,
                    },
                },
                LayerKind::Act(_) | LayerKind::ArgMax | LayerKind::Softmax(_) => LayerChoice::Act {
                    lanes: lanes.unwrap_or(l.n_in),
                    block: false,
                },
            })
            .collect(),
    }
}

/// `p` with every DSP layer's inputs on a ring, however sparse its matrix.
fn ring(mut p: Plan) -> Plan {
    for c in &mut p.layers {
        if let LayerChoice::Dsp { ring, .. } = c {
            *ring = true;
        }
    }
    p
}

/// `verilator --lint-only -Wall` on the RTL of `dp`, written into `dir` (top `top`).
fn lint_rtl(dp: &mlp2rtl::hw::Datapath, dev: &target::Device, dir: &std::path::Path, top: &str) {
    std::fs::create_dir_all(dir).unwrap();
    for f in mlp2rtl::emit::verilog::emit(dp, "test", "0", dev.part) {
        std::fs::write(dir.join(&f.name), &f.text).unwrap();
    }
    common::verilator_lint(&common::verilog_files(dir), top);
}

/// Small deterministic generator (xorshift) so the test needs no extra crate.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn range(&mut self, lo: i128, hi: i128) -> i128 {
        lo + (self.next() as i128).rem_euclid(hi - lo + 1)
    }
}

fn check(net: &Network, plan: &Plan, n: usize, seed: u64) {
    let dev = target::find("zynq7020").unwrap();
    let dp = build(net, plan, dev, 200.0).unwrap();
    let r = Reference::new(net);
    let mut rng = Rng(seed | 1);
    let f = net.input.fmt;
    let mut events = Vec::new();
    let mut xs = Vec::new();
    for k in 0..n {
        let x: Vec<i128> = (0..net.input.size)
            .map(|e| {
                // per-element formats: a value of the element's own format
                let ef = net.input.elem(e);
                if ef.bits == 0 {
                    return 0;
                }
                let c = rng.range(ef.min_raw(), ef.max_raw());
                mlp2rtl::quant::elem_to_common(c, &ef, &f)
            })
            .collect();
        let gap = if k % 7 == 3 {
            (rng.next() % 5) as u32
        } else {
            0
        };
        xs.push(x.clone());
        events.push(Event::Vector { gap, data: x });
    }
    let mut accepted = Vec::new();
    let outs = run_stream(&dp, &events, |i, c| accepted.push((i, c)));
    assert_eq!(
        outs.len(),
        n,
        "{}: outputs {} of {n} vectors (plan {plan:?})",
        net.name,
        outs.len()
    );
    for (k, o) in outs.iter().enumerate() {
        assert_eq!(
            o.data,
            r.eval(&xs[k]),
            "{}: vector {k} plan {plan:?}",
            net.name
        );
        assert_eq!(
            o.cycle,
            accepted[k].1 + dp.latency as u64,
            "{}: vector {k} cycle",
            net.name
        );
    }
    // II: consecutive accepts of back-to-back vectors are II apart
    for w in accepted.windows(2) {
        assert!(w[1].1 - w[0].1 >= dp.ii as u64);
    }
}

#[test]
fn small_models_all_bindings() {
    for m in SMALL {
        let net = load(&format!("models/small/{m}.json"));
        for (dsp, lanes) in [
            (None, None),
            (Some(1), Some(1)),
            (Some(2), Some(2)),
            (Some(64), None),
            (None, Some(3)),
        ] {
            check(&net, &plan(&net, dsp, lanes), 300, 7);
        }
        for dsp in [3, 5] {
            check(&net, &ring(plan(&net, Some(dsp), Some(2))), 300, 7);
        }
    }
}

#[test]
fn paper_models_lut_and_dsp() {
    for m in ["cartpole", "f1tenth"] {
        let net = load(&format!("models/{m}.json"));
        check(&net, &plan(&net, None, None), 200, 3);
        check(&net, &plan(&net, Some(64), Some(4)), 100, 5);
        check(&net, &plan(&net, Some(8), Some(1)), 30, 9);
        let p = ring(plan(&net, Some(12), Some(4)));
        let dev = target::find("zynq7020").unwrap();
        let dp = build(&net, &p, dev, 200.0).unwrap();
        let rings = dp
            .graph
            .node_weights()
            .filter(|n| n.label.contains("_ring"))
            .count();
        assert!(rings > 0, "{m}: no DSP layer on a ring");
        check(&net, &p, 60, 11);
    }
}

#[test]
fn corrupted_datapath_is_caught() {
    // flipping one constant in the datapath must make the interpreter disagree with the reference
    let net = load("models/small/tiny_2_2_1.json");
    let dev = target::find("zynq7020").unwrap();
    let mut dp = build(&net, &plan(&net, None, None), dev, 200.0).unwrap();
    // the bias constant of the last layer's unit
    let c = dp
        .graph
        .node_indices()
        .rfind(|&n| {
            matches!(dp.graph[n].op, mlp2rtl::hw::Op::Const { .. }) && dp.graph[n].layer == Some(2)
        })
        .unwrap();
    if let mlp2rtl::hw::Op::Const { value } = &mut dp.graph[c].op {
        *value += 64;
    }
    let r = Reference::new(&net);
    let f = net.input.fmt;
    let mut bad = 0;
    let mut events = vec![];
    let mut xs = vec![];
    for a in (f.min_raw()..=f.max_raw()).step_by(7) {
        for b in (f.min_raw()..=f.max_raw()).step_by(11) {
            xs.push(vec![a, b]);
            events.push(Event::Vector {
                gap: 0,
                data: vec![a, b],
            });
        }
    }
    let outs = run_stream(&dp, &events, |_, _| {});
    for (k, o) in outs.iter().enumerate() {
        if o.data != r.eval(&xs[k]) {
            bad += 1;
        }
    }
    assert!(bad > 0, "a corrupted constant went unnoticed");
}

#[test]
fn wide_values_take_the_128_bit_path() {
    // 40-bit inputs times 30-bit weights: accumulators beyond 64 bits, so the interpreter must
    // compute in 128-bit words; its results must still equal the reference's
    let json = r#"{
      "format": "mlp2rtl.model/1",
      "name": "wide_acc",
      "input": {"size": 3, "quant": "Q40.0"},
      "layers": [
        {"type": "dense", "name": "fc1", "units": 2,
         "weight_quant": "Q30.0", "bias_quant": "Q30.0", "accum_quant": "auto",
         "result_quant": "ap_fixed<64,64,AP_TRN,AP_WRAP>",
         "kernel_raw": [[536870911, -536870912], [-123456789, 1], [77, 536870000]],
         "bias_raw": [5, -7]},
        {"type": "dense", "name": "fc2", "units": 1,
         "weight_quant": "Q8.0", "bias_quant": "Q8.0", "accum_quant": "auto",
         "result_quant": "ap_fixed<60,50,AP_RND,AP_SAT>",
         "kernel_raw": [[-3], [5]], "bias_raw": [1]}
      ]
    }"#;
    let net = mlp2rtl::model::load_str(json, "wide_acc.json", &LoadOptions::default()).unwrap();
    let dev = target::find("zynq7020").unwrap();
    for p in [plan(&net, None, None), plan(&net, Some(1), None)] {
        let dp = build(&net, &p, dev, 200.0).unwrap();
        assert!(
            matches!(mlp2rtl::sim::Sim::new(&dp), mlp2rtl::sim::Sim::Wide(_)),
            "a datapath with values beyond 64 bits must use the 128-bit interpreter"
        );
        check(&net, &p, 300, 11);
    }
    // and the usual models use the 64-bit one
    let net = load("models/cartpole.json");
    let dp = build(&net, &plan(&net, None, None), dev, 200.0).unwrap();
    assert!(matches!(
        mlp2rtl::sim::Sim::new(&dp),
        mlp2rtl::sim::Sim::Narrow(_)
    ));
}

/// `sim::Lanes`: every lane equals the reference on its own vectors, with one control shared by
/// all lanes (gaps, in_valid held while in_ready is low, a reset with vectors in flight); the
/// result cycles are the accept cycles + LATENCY.
fn check_lanes(net: &Network, plan: &Plan, per_lane: usize, seed: u64) {
    use mlp2rtl::sim::{LANES, Lanes};
    let dev = target::find("zynq7020").unwrap();
    let dp = build(net, plan, dev, 200.0).unwrap();
    let Some(mut sim) = Lanes::new(&dp) else {
        return;
    };
    let r = Reference::new(net);
    let mut rng = Rng(seed | 1);
    let f = net.input.fmt;
    let xs: Vec<Vec<Vec<i128>>> = (0..LANES)
        .map(|_| {
            (0..per_lane)
                .map(|_| {
                    (0..net.input.size)
                        .map(|_| rng.range(f.min_raw(), f.max_raw()))
                        .collect()
                })
                .collect()
        })
        .collect();
    let zeros = vec![0i128; net.input.size];
    let lat = dp.latency as u64;
    // (vector index, accept cycle) of the offers still in flight and of the finished ones
    let mut flight: Vec<(usize, u64)> = Vec::new();
    let mut want: Vec<(usize, u64)> = Vec::new();
    let mut got: Vec<(u64, Vec<Vec<i128>>)> = Vec::new();
    let (mut k, mut cycle, mut idle, mut reset_done) = (0usize, 0u64, 0u32, false);
    let mut rst = true;
    let mut resets = 0;
    while k < per_lane || !flight.is_empty() || rst {
        let valid = !rst && idle == 0 && k < per_lane;
        for (lane, x) in xs.iter().enumerate() {
            sim.set_input(lane, if valid { &x[k] } else { &zeros });
        }
        let (ready, out_valid) = sim.step_ports(rst, valid);
        if out_valid {
            got.push((
                cycle,
                (0..LANES).map(|l| sim.out_data(l).collect()).collect(),
            ));
        }
        // a result due in the reset cycle itself still shows (it comes from registers)
        if let Some(p) = flight.iter().position(|&(_, a)| a + lat == cycle) {
            want.push(flight.remove(p));
        }
        if rst {
            flight.clear();
        }
        if valid && ready {
            flight.push((k, cycle));
            k += 1;
            idle = if rng.next().is_multiple_of(6) {
                1 + (rng.next() % 4) as u32
            } else {
                0
            };
        } else {
            idle = idle.saturating_sub(1);
        }
        rst = false;
        // one reset with vectors in flight, half way: they are offered again after it
        if !reset_done && k == per_lane / 2 && !flight.is_empty() && lat > 1 {
            let first = flight.iter().map(|f| f.0).min().unwrap();
            k = first;
            rst = true;
            reset_done = true;
            resets += 1;
        }
        cycle += 1;
        assert!(cycle < 1_000_000, "{}: the stream does not end", net.name);
    }
    assert_eq!(
        resets,
        usize::from(lat > 1),
        "{}: one reset in mid-stream",
        net.name
    );
    assert_eq!(
        got.len(),
        want.len(),
        "{}: results (plan {plan:?})",
        net.name
    );
    for ((c, outs), (v, a)) in got.iter().zip(&want) {
        assert_eq!(*c, a + lat, "{}: vector {v} cycle", net.name);
        for (lane, o) in outs.iter().enumerate() {
            assert_eq!(
                o,
                &r.eval(&xs[lane][*v]),
                "{}: lane {lane} vector {v} plan {plan:?}",
                net.name
            );
        }
    }
    assert_eq!(want.iter().map(|w| w.0).max(), Some(per_lane - 1));
}

#[test]
fn lanes_equal_the_reference() {
    for m in SMALL {
        let net = load(&format!("models/small/{m}.json"));
        for (dsp, lanes) in [
            (None, None),
            (Some(1), Some(1)),
            (Some(2), Some(2)),
            (None, Some(3)),
        ] {
            check_lanes(&net, &plan(&net, dsp, lanes), 40, 11);
        }
    }
    for m in ["cartpole", "f1tenth"] {
        let net = load(&format!("models/{m}.json"));
        check_lanes(&net, &plan(&net, None, None), 12, 13);
        check_lanes(&net, &plan(&net, Some(8), Some(1)), 6, 17);
    }
}

/// Random models with every dense–table–dense run on a DSP chain (1 to 7 DSPs, 1 or 2 table
/// ports): the interpreter equals the reference, back to back and with gaps, at the chain's
/// latency and II; the emitted RTL (binary-phase muxes and all) is clean under Verilator -Wall.
#[test]
fn random_models_on_dsp_chains() {
    let dev = target::find("zynq7020").unwrap();
    let lint = common::tool("verilator");
    let tmp = tempfile::tempdir().unwrap();
    let mut chained = 0;
    for seed in 1..=120u64 {
        let text = common::random_model(seed, 12, 8);
        let Ok(net) = mlp2rtl::model::load_str(&text, "random", &LoadOptions::default()) else {
            continue;
        };
        let ks: Vec<usize> = (0..net.layers.len())
            .filter(|&k| mlp2rtl::hw::build::chainable(&net, k))
            .collect();
        let Some(&k) = ks.first() else { continue };
        for (dsps, ports, block, ring, wbram) in [
            (1, 1, false, false, false),
            (3, 2, true, false, false),
            (7, 1, false, false, false),
            (3, 2, true, true, false),
            (7, 1, false, true, false),
            (3, 2, true, true, true),
            (7, 1, false, true, true),
            (1, 1, false, false, true),
        ] {
            let mut p = plan(&net, Some(2), Some(2));
            p.layers[k] = LayerChoice::Chain {
                dsps,
                ports,
                block,
                dense: 2,
                ring,
                wbram,
            };
            p.layers[k + 1] = LayerChoice::Chained;
            p.layers[k + 2] = LayerChoice::Chained;
            check(&net, &p, 80, seed);
            if lint && chained < 12 {
                let dp = build(&net, &p, dev, 200.0).unwrap();
                lint_rtl(
                    &dp,
                    dev,
                    &tmp.path().join(format!("s{seed}-{dsps}")),
                    &net.name,
                );
            }
        }
        chained += 1;
    }
    println!("{chained} random models on DSP chains");
    assert!(chained >= 10, "only {chained} random models had a chain");
}

/// Random models with per-element formats (input, dense results, activations; mixed widths,
/// signedness and modes; 0-bit elements), half of them ending in an argmax (its ties: the lowest
/// index), under LUT, DSP, ring, one-lane and DSP-chain plans:
/// the interpreter equals the reference; some of the RTL is linted.
#[test]
fn random_per_element_models_all_bindings() {
    let dev = target::find("zynq7020").unwrap();
    let lint = common::tool("verilator");
    let tmp = tempfile::tempdir().unwrap();
    let g = common::Gen {
        per_element: true,
        argmax: true,
        softmax: true,
        ..common::Gen::all(10, 8)
    };
    let (mut models, mut chains, mut zero_elems, mut linted, mut heads) = (0, 0, 0, 0, 0);
    for seed in 1..=80u64 {
        let text = common::random_model_with(seed, &g);
        let Ok(net) = mlp2rtl::model::load_str(&text, "random", &LoadOptions::default()) else {
            continue;
        };
        if !net.has_elem_formats() {
            continue;
        }
        models += 1;
        heads += net
            .layers
            .iter()
            .filter(|l| matches!(l.kind, LayerKind::ArgMax))
            .count();
        zero_elems += net
            .layers
            .iter()
            .filter_map(|l| l.out_elems.as_ref())
            .chain(net.input.elems.as_ref())
            .flatten()
            .filter(|f| f.bits == 0)
            .count();
        let mut plans = vec![
            plan(&net, None, None),
            plan(&net, Some(1), Some(1)),
            plan(&net, Some(3), Some(2)),
            ring(plan(&net, Some(2), None)),
        ];
        if let Some(k) = (0..net.layers.len()).find(|&k| mlp2rtl::hw::build::chainable(&net, k)) {
            plans.push(chain_at(&net, k, 2, 3, 2, true, (false, false)));
            plans.push(chain_at(&net, k, 2, 4, 1, false, (true, false)));
            plans.push(chain_at(&net, k, 2, 4, 1, false, (true, true)));
            chains += 1;
        }
        for (pi, p) in plans.iter().enumerate() {
            check(&net, p, 60, seed);
            if lint && linted < 8 && pi == 2 {
                let dp = build(&net, p, dev, 200.0).unwrap();
                lint_rtl(&dp, dev, &tmp.path().join(format!("e{seed}")), &net.name);
                linted += 1;
            }
        }
    }
    println!(
        "{models} per-element models ({zero_elems} 0-bit elements, {heads} argmax heads), {chains} on DSP chains"
    );
    assert!(heads >= 10, "{heads} argmax heads");
    assert!(
        models >= 20 && chains >= 3 && zero_elems >= 10,
        "{models} models, {chains} chains, {zero_elems} 0-bit elements"
    );
}

/// `plan(net, Some(2), Some(2))` with the `dense` dense layers from layer k (and the
/// activations between) on one DSP chain.
/// (`ring`: the layers' inputs on rotating rings, and the weights in block ROMs)
fn chain_at(
    net: &Network,
    k: usize,
    dense: usize,
    dsps: usize,
    ports: usize,
    block: bool,
    ring: (bool, bool),
) -> Plan {
    let mut p = plan(net, Some(2), Some(2));
    put_chain(&mut p, k, dense, dsps, ports, block, ring);
    p
}

fn put_chain(
    p: &mut Plan,
    k: usize,
    dense: usize,
    dsps: usize,
    ports: usize,
    block: bool,
    (ring, wbram): (bool, bool),
) {
    p.layers[k] = LayerChoice::Chain {
        dsps,
        ports,
        block,
        dense,
        ring,
        wbram,
    };
    for c in &mut p.layers[k + 1..k + 2 * dense - 1] {
        *c = LayerChoice::Chained;
    }
}

/// Random models of up to four dense layers (classic and edge formats) with a DSP chain of
/// three or four dense layers (every length from three up to the longest the model allows,
/// several DSP counts, 1 to 16 table ports, block and distributed ROM), and with two chains of
/// two where four dense layers chain: the interpreter equals the reference, back to back and
/// with gaps, at the chain's latency and II; some of the emitted RTL is linted.
#[test]
fn random_models_on_long_dsp_chains() {
    let dev = target::find("zynq7020").unwrap();
    let lint = common::tool("verilator");
    let tmp = tempfile::tempdir().unwrap();
    let families = [
        common::Gen {
            max_dense: 4,
            ..common::Gen::classic(12, 8)
        },
        common::Gen {
            max_dense: 4,
            ..common::Gen::all(10, 8)
        },
    ];
    // chains of 3 and 4 dense layers, the activations in them that are tables and logic
    let (mut of3, mut of4, mut tables, mut logic, mut linted) = (0, 0, 0, 0, 0);
    // chains whose products ended up on two DSPs or more, and with weights in block ROMs
    let (mut shared, mut in_bram) = (0, 0);
    for (fi, g) in families.iter().enumerate() {
        for seed in 1..=400u64 {
            let text = common::random_model_with(seed, g);
            let Ok(net) = mlp2rtl::model::load_str(&text, "random", &LoadOptions::default()) else {
                continue;
            };
            // the longest chain of at least three dense layers
            let Some((k, longest)) = (0..net.layers.len())
                .filter_map(|k| {
                    let d = (3..=4)
                        .take_while(|&d| mlp2rtl::hw::build::chainable_over(&net, k, d))
                        .last()?;
                    Some((k, d))
                })
                .max_by_key(|&(k, d)| (d, std::cmp::Reverse(k)))
            else {
                continue;
            };
            for dense in 3..=longest {
                for (dsps, ports, block, ring, wbram) in [
                    (1, 1, false, false, false),
                    (2, 2, true, false, false),
                    (5, 1, false, false, false),
                    (9, 4, true, false, false),
                    (64, 16, true, false, false),
                    (3, 2, true, true, false),
                    (9, 4, false, true, false),
                    (5, 2, true, true, true),
                    (9, 1, false, true, true),
                    (2, 2, true, false, true),
                ] {
                    let p = chain_at(&net, k, dense, dsps, ports, block, (ring, wbram));
                    check(&net, &p, 60, seed + 1000 * fi as u64);
                    let built = build(&net, &p, dev, 200.0).unwrap();
                    if built.layers[k].parallel >= 2 {
                        shared += 1;
                    }
                    // the DSPs' weights (and select codes) in block ROMs
                    let wroms = built
                        .graph
                        .node_weights()
                        .filter(|n| {
                            matches!(
                                n.op,
                                Op::Rom {
                                    style: RomStyle::Block,
                                    ..
                                }
                            ) && n.label.ends_with("_wsel")
                        })
                        .count();
                    assert_eq!(
                        wroms > 0,
                        wbram && built.layers[k].parallel > 0,
                        "seed {seed}: {wroms} weight block ROMs"
                    );
                    if wroms > 0 {
                        in_bram += 1;
                    }
                    if lint && linted < 10 && (dsps == 5 || (wroms > 0 && linted < 5)) {
                        let dp = build(&net, &p, dev, 200.0).unwrap();
                        lint_rtl(
                            &dp,
                            dev,
                            &tmp.path().join(format!("f{fi}-s{seed}-{dense}")),
                            &net.name,
                        );
                        linted += 1;
                    }
                }
                for ai in 0..dense - 1 {
                    match &net.layers[k + 2 * ai + 1].kind {
                        LayerKind::Act(a)
                            if matches!(
                                a.func,
                                mlp2rtl::model::ActFunc::Table(_)
                                    | mlp2rtl::model::ActFunc::Exact(_)
                            ) =>
                        {
                            tables += 1
                        }
                        _ => logic += 1,
                    }
                }
                if dense == 3 {
                    of3 += 1;
                } else {
                    of4 += 1;
                }
            }
            if longest == 4 {
                // two chains of two dense layers
                for (dsps, ports, block) in [(1, 1, false), (3, 2, true)] {
                    let mut p = chain_at(&net, k, 2, dsps, ports, block, (block, block));
                    put_chain(&mut p, k + 4, 2, dsps + 1, ports, !block, (!block, false));
                    check(&net, &p, 60, seed + 7);
                }
            }
        }
    }
    println!(
        "{of3} chains of 3 dense layers, {of4} of 4 ({shared} plans on 2 DSPs or more, {in_bram} with weights in block ROMs); {tables} table and {logic} logic activations in them"
    );
    assert!(shared >= 100, "only {shared} plans shared 2 DSPs or more");
    assert!(
        in_bram >= 40,
        "only {in_bram} plans had weights in block ROMs"
    );
    assert!(of3 >= 20, "only {of3} random models had a chain of 3");
    assert!(of4 >= 8, "only {of4} random models had a chain of 4");
    assert!(
        tables >= 10 && logic >= 10,
        "{tables} table, {logic} logic activations"
    );
}

/// Random models ending in a softmax (either implementation, drawn table sizes, formats and
/// modes; hls4ml's defaults for the fields left out; some followed by an argmax), classic and
/// edge formats: every one loads, and the interpreter equals the reference with the tables in
/// LUTs and in block RAM, the products on DSPs and in logic, under LUT and DSP plans, back to back and with gaps.
#[test]
fn random_softmax_models_all_bindings() {
    let families = [
        common::Gen {
            softmax: true,
            argmax: true,
            ..common::Gen::classic(12, 10)
        },
        common::Gen {
            softmax: true,
            ..common::Gen::all(10, 8)
        },
    ];
    let (mut models, mut stable, mut heads, mut with_max) = (0, 0, 0, 0);
    for g in &families {
        for seed in 1..=60u64 {
            let text = common::random_model_with(seed, g);
            if !text.contains("\"softmax\"") {
                continue;
            }
            let net = match mlp2rtl::model::load_str(&text, "random", &LoadOptions::default()) {
                Ok(n) => n,
                // the other layers' edge formats may be refused; a softmax never
                Err(e) => {
                    let m = e.to_string();
                    assert!(!m.contains("prob"), "seed {seed}: {m}\n{text}");
                    continue;
                }
            };
            models += 1;
            for l in &net.layers {
                match &l.kind {
                    LayerKind::Softmax(sm) => stable += usize::from(sm.stable),
                    LayerKind::ArgMax => {
                        heads += 1;
                        with_max += usize::from(l.n_out == 2);
                    }
                    _ => {}
                }
            }
            let mut block = plan(&net, Some(2), None);
            for (c, l) in block.layers.iter_mut().zip(&net.layers) {
                if let (LayerChoice::Act { block, lanes }, LayerKind::Softmax(_)) = (c, &l.kind) {
                    // the tables in block RAM, the products in logic
                    (*block, *lanes) = (true, 0);
                }
            }
            for p in [plan(&net, None, None), block] {
                check(&net, &p, 60, seed);
            }
        }
    }
    println!(
        "{models} softmax models ({stable} stable, {heads} then an argmax, {with_max} of them with the maximum)"
    );
    assert!(
        models >= 25 && stable >= 8 && models - stable >= 8 && heads >= 3 && with_max >= 1,
        "{models} models, {stable} stable, {heads} argmax heads ({with_max} with the maximum)"
    );
}

/// DSP chains with long programmes and their weights in block ROMs: where the select codes fit
/// the weights' block RAMs they share the word, else (over 1 024 phases of 8-bit weights and
/// 5-bit codes) they keep a LUT ROM of their own; with and without rings, two and three dense
/// layers. The interpreter equals the reference, back to back and with gaps, and the RTL lints.
#[test]
fn long_programmes_with_weights_in_block_roms() {
    let dev = target::find("zynq7020").unwrap();
    let lint = common::tool("verilator");
    let tmp = tempfile::tempdir().unwrap();
    let (mut shared, mut own) = (0, 0);
    for (seed, widths, dsps, ring) in [
        (1u64, &[32usize, 64, 64, 4][..], 2usize, true),
        (2, &[32, 64, 64, 4][..], 6, true),
        (3, &[24, 48, 8][..], 1, false),
        (4, &[40, 40, 40, 3][..], 3, true),
    ] {
        let text = common::uniform_model(seed, widths, true, 0.3, 8);
        let net = mlp2rtl::model::load_str(&text, "long", &LoadOptions::default()).unwrap();
        let dense = widths.len() - 1;
        let p = chain_at(&net, 0, dense, dsps, 1, true, (ring, true));
        check(&net, &p, 40, seed);
        let dp = build(&net, &p, dev, 200.0).unwrap();
        let rom = |n: &mlp2rtl::hw::Node, suffix: &str| n.label.ends_with(suffix);
        let words = dp.graph.node_weights().filter(|n| rom(n, "_wsel")).count();
        let codes = dp.graph.node_weights().filter(|n| rom(n, "_sel")).count();
        assert!(words > 0, "seed {seed}: no weight block ROM");
        if ring {
            if codes > 0 { own += 1 } else { shared += 1 }
        }
        if lint {
            lint_rtl(&dp, dev, &tmp.path().join(format!("l{seed}")), &net.name);
        }
    }
    assert!(
        shared >= 1 && own >= 1,
        "codes in the word {shared}, in their own ROM {own}"
    );
}

/// LUT ROMs of more than 1 024 phases (`phase_lut_rom`): blocks of 256 read a cycle ahead,
/// multiplexed on the phase's bits and registered. A time-shared DSP MAC's weights and a DSP
/// chain's codes and weights (rings, no block ROMs, the chain on the second and third dense
/// layers), each over 1 024 phases, and one at
/// exactly 1 024 that stays one ROM (relu models: no activation tables). The interpreter equals the reference, back to back and
/// with gaps, and the RTL lints.
#[test]
fn long_programmes_in_lut_roms_are_pipelined() {
    let dev = target::find("zynq7020").unwrap();
    let lint = common::tool("verilator");
    let tmp = tempfile::tempdir().unwrap();
    // (seed, widths, zeros, a DSP layer of one DSP or a chain of `dsps`, pipelined ROMs expected)
    for (seed, widths, zeros, chain, pipelined) in [
        (1u64, &[40usize, 40, 3][..], 0.2, None, true),
        (2, &[32, 32, 2][..], 0.0, None, false),
        (3, &[8, 40, 48, 40, 3][..], 0.3, Some(2usize), true),
    ] {
        let text = common::uniform_model(seed, widths, false, zeros, 8);
        let net = mlp2rtl::model::load_str(&text, "long", &LoadOptions::default()).unwrap();
        let p = match chain {
            // (from the second dense layer on: a code ROM read at the chain's first cycle
            // has no cycle before it to read ahead in)
            Some(dsps) => chain_at(&net, 2, 2, dsps, 1, true, (true, false)),
            None => plan(&net, Some(1), Some(2)),
        };
        check(&net, &p, 12, seed);
        let dp = build(&net, &p, dev, 200.0).unwrap();
        let longest = dp
            .graph
            .node_weights()
            .filter_map(|n| match &n.op {
                Op::Rom { data, .. } => Some(data.len()),
                _ => None,
            })
            .max()
            .unwrap_or(0);
        let blocks = dp
            .graph
            .node_weights()
            .filter(|n| n.label.contains("_b") && matches!(n.op, Op::Rom { .. }))
            .count();
        if pipelined {
            assert!(blocks >= 5, "seed {seed}: {blocks} ROM blocks");
            let left: Vec<&str> = dp
                .graph
                .node_weights()
                .filter(|n| matches!(&n.op, Op::Rom { data, .. } if data.len() > 256))
                .map(|n| n.label.as_str())
                .collect();
            assert!(
                longest <= 256,
                "seed {seed}: ROMs of up to {longest} entries are left: {left:?}"
            );
        } else {
            assert_eq!(blocks, 0, "seed {seed}: 1 024 phases are one ROM");
            assert_eq!(longest, 1024, "seed {seed}: the longest ROM");
        }
        if lint {
            lint_rtl(&dp, dev, &tmp.path().join(format!("p{seed}")), &net.name);
        }
    }
}
