//! The scheduler prices every option of a layer by building that layer alone (`build_part`),
//! from what the layers before it hand on. These tests hold those prices against the design as
//! built: for every layer of the chosen plan, the priced cycles, DSPs and block RAMs are the
//! built design's, and its LUTs and flip-flops within a few percent.

mod common;

use mlp2rtl::estimate::estimate;
use mlp2rtl::hw::build::LayerChoice;
use mlp2rtl::model::{LoadOptions, load_file, load_str};
use mlp2rtl::passes::schedule::{Options, schedule, schedule_priced};

/// Priced against built figures of the layers checked: (layers, priced LUT, built LUT, priced
/// FF, built FF).
#[derive(Default)]
struct Tally {
    layers: usize,
    lut: (u64, u64),
    ff: (u64, u64),
    worst: (f64, String),
}

/// Holds the prices of `net`'s chosen plan against its build. A layer is priced from the values
/// it reads and with the layer after it; what the layers further on read of its results is not
/// known then, so its LUTs and flip-flops are priced as if every bit of them were read: never
/// much below the built figure, sometimes above.
fn check(net: &mlp2rtl::model::Network, opts: &mlp2rtl::CompileOptions, t: &mut Tally) {
    let so = Options {
        clock_mhz: opts.clock_mhz,
        objective: opts.objective,
        budget: opts.budget,
        max_latency_ns: opts.max_latency_ns,
        every_dsp_count: false,
    };
    let Ok((c, s)) = schedule_priced(net, opts.device, &so) else {
        return;
    };
    let (_, per) = estimate(&s.dp, opts.device);
    for (k, choice) in s.plan.layers.iter().enumerate() {
        if *choice == LayerChoice::Chained {
            continue;
        }
        let priced = c.priced(k);
        let &(_, span, res, latency) = priced
            .iter()
            .find(|p| p.0 == *choice)
            .unwrap_or_else(|| panic!("{}: layer {k}: {choice:?} was not priced", net.name));
        let (first, last) = (&s.dp.layers[k], &s.dp.layers[k + span - 1]);
        let built_latency = last.start_cycle + last.latency - first.start_cycle;
        let mut built = mlp2rtl::estimate::Resources::default();
        for r in &per[k..k + span] {
            built.add(r);
        }
        let what = format!("{}: layer {k} ({choice:?})", net.name);
        assert_eq!(latency, built_latency, "{what}: cycles");
        assert_eq!(res.dsp, built.dsp, "{what}: DSPs");
        assert_eq!(res.bram18, built.bram18, "{what}: BRAM18");
        // never much below what is built
        assert!(
            res.lut * 105 / 100 + 8 >= built.lut && res.ff * 105 / 100 + 8 >= built.ff,
            "{what}: priced {} LUT {} FF, built {} LUT {} FF",
            res.lut,
            res.ff,
            built.lut,
            built.ff
        );
        let over = res.lut as f64 / built.lut.max(1) as f64;
        if over > t.worst.0 {
            t.worst = (
                over,
                format!("{what}: priced {} LUT, built {}", res.lut, built.lut),
            );
        }
        t.layers += 1;
        t.lut.0 += res.lut;
        t.lut.1 += built.lut;
        t.ff.0 += res.ff;
        t.ff.1 += built.ff;
    }
}

fn report(what: &str, t: &Tally) {
    let pct = |(a, b): (u64, u64)| (a as f64 / b.max(1) as f64 - 1.0) * 100.0;
    eprintln!(
        "{what}: {} layers, priced LUT {:+.1}%, FF {:+.1}% of the built; most over: {:.2}x ({})",
        t.layers,
        pct(t.lut),
        pct(t.ff),
        t.worst.0,
        t.worst.1
    );
}

#[test]
fn prices_hold_on_the_paper_models() {
    for m in ["cartpole", "f1tenth"] {
        let net = load_file(
            &common::root().join(format!("models/{m}.json")),
            &LoadOptions::default(),
        )
        .unwrap();
        for budget in [None, Some("lut=60%,dsp=10%"), Some("lut=90%,dsp=4")] {
            let mut t = Tally::default();
            check(&net, &common::compile_options("zynq7020", budget), &mut t);
            assert!(t.layers > 0, "{m} {budget:?}: nothing checked");
            report(&format!("{m} {budget:?}"), &t);
            // the paper models' prices: within 5% in all
            assert!(t.lut.0 <= t.lut.1 * 105 / 100, "{m} {budget:?}: LUT");
            assert!(t.ff.0 <= t.ff.1 * 105 / 100, "{m} {budget:?}: FF");
        }
    }
}

#[test]
fn prices_hold_on_random_models() {
    let mut t = Tally::default();
    for seed in 0..60u64 {
        let text = common::random_model(seed, 40, 12);
        let net = load_str(&text, &format!("rnd{seed}"), &LoadOptions::default()).unwrap();
        let budget = ["lut=30%", "dsp=5%", "lut=5%,dsp=2%"][seed as usize % 3];
        check(
            &net,
            &common::compile_options("zynq7020", Some(budget)),
            &mut t,
        );
    }
    report("60 random models", &t);
    assert!(t.layers > 100, "only {} layers checked", t.layers);
    // in all, within 15%
    assert!(t.lut.0 <= t.lut.1 * 115 / 100, "LUT");
    assert!(t.ff.0 <= t.ff.1 * 115 / 100, "FF");
}

/// DSP chains are priced at a coarse grid of DSP counts, then at the counts around the one a
/// plan chooses, leaving out chains slower than the fastest plan without any; the plan is as
/// fast (latency, then II) as the one chosen from every count. And every chain priced (at every
/// count) takes at least as many cycles as it has products for each DSP MAC, the bound that
/// leaves chains out.
#[test]
fn coarse_dsp_counts_choose_as_every_count_does() {
    let mut nets = Vec::new();
    for m in ["cartpole", "f1tenth"] {
        let p = common::root().join(format!("models/{m}.json"));
        nets.push((load_file(&p, &LoadOptions::default()).unwrap(), vec![None]));
    }
    // models whose dense layers all chain, at DSP caps where the chains are chosen
    for seed in 1..=16u64 {
        let mut rng = common::Rng(seed);
        let depth = rng.range(2, 4) as usize;
        let widths: Vec<usize> = (0..=depth).map(|_| rng.range(6, 40) as usize).collect();
        let zeros = *rng.pick(&[0.0, 0.5, 0.8]);
        let text = common::uniform_model(seed, &widths, seed % 2 == 0, zeros, rng.range(4, 10));
        let net = load_str(&text, &format!("uni{seed}"), &LoadOptions::default()).unwrap();
        let b = [
            "lut=4%,dsp=3",
            "lut=6%,dsp=7",
            "lut=8%,dsp=13",
            "lut=10%,dsp=29",
            "lut=3%",
        ];
        nets.push((
            net,
            vec![Some(b[seed as usize % 5]), Some(b[(seed as usize + 2) % 5])],
        ));
    }
    let (mut compared, mut chains, mut bounded) = (0, 0, 0);
    for (net, budgets) in &nets {
        for b in budgets {
            let o = common::compile_options("zynq7020", *b);
            let coarse = Options {
                clock_mhz: o.clock_mhz,
                objective: o.objective,
                budget: o.budget,
                max_latency_ns: o.max_latency_ns,
                every_dsp_count: false,
            };
            let every = Options {
                every_dsp_count: true,
                ..coarse.clone()
            };
            let what = format!("{} {b:?}", net.name);
            match (
                schedule(net, o.device, &coarse),
                schedule_priced(net, o.device, &every),
            ) {
                (Ok(a), Ok((c, e))) => {
                    let needed = mlp2rtl::hw::build::needed_values(net);
                    for k in 0..net.layers.len() {
                        for (choice, span, _, latency) in c.priced(k) {
                            let LayerChoice::Chain { dsps, .. } = choice else {
                                continue;
                            };
                            // the products of the units anything reads
                            let products: usize = (k..k + span)
                                .map(|i| match &net.layers[i].kind {
                                    mlp2rtl::model::LayerKind::Dense(d) => (0..d.units())
                                        .filter(|&u| needed[i + 1][u])
                                        .map(|u| d.unit_weights(u).len())
                                        .sum(),
                                    _ => 0,
                                })
                                .sum();
                            assert!(
                                latency as usize >= products.div_ceil(dsps),
                                "{what}: layer {k} {choice:?}: {latency} cycles for {products} products"
                            );
                            bounded += 1;
                        }
                    }
                    assert_eq!(
                        (a.dp.latency, a.dp.ii),
                        (e.dp.latency, e.dp.ii),
                        "{what}: coarse {:?}, every count {:?}",
                        a.plan.layers,
                        e.plan.layers
                    );
                    compared += 1;
                    let chain = |p: &mlp2rtl::hw::build::Plan| {
                        p.layers
                            .iter()
                            .any(|c| matches!(c, LayerChoice::Chain { .. }))
                    };
                    if chain(&a.plan) || chain(&e.plan) {
                        chains += 1;
                    }
                }
                (Err(_), Err(_)) => {}
                (a, e) => panic!(
                    "{what}: coarse {:?}, every count {:?}",
                    a.map(|s| s.dp.latency).map_err(|e| e.message),
                    e.map(|s| s.1.dp.latency).map_err(|e| e.message)
                ),
            }
        }
    }
    eprintln!(
        "{compared} plans compared, {chains} with a DSP chain; {bounded} chains held to the bound"
    );
    assert!(
        compared >= 25 && chains >= 12 && bounded >= 500,
        "{compared} plans, {chains} with a chain, {bounded} chains bounded"
    );
}
