//! Benchmarks (not tests): prints the figures the project's targets are stated in.
//!   cargo bench --bench throughput
//! - parse + validate of models/f1tenth.json (target < 20 ms)
//! - reference throughput on f1tenth, one core (target ≥ 200k vectors/s)
//! - end-to-end compile of f1tenth.json (target < 1 s) and cartpole.json (target < 0.5 s) for
//!   zynq7020 at default options: the `mlp2rtl` command as a user runs it, a fresh process each
//!   time (no memo of an earlier compile), its CPU time on every core (the pricing is spread
//!   over them), the least of three runs
//! - cycle-accurate interpreter throughput on both paper models
//!
//! Every figure is CPU time of the measuring thread, so it does not depend on what else the
//! machine is running. MLP2RTL_BENCH=interp runs only the interpreter part (=lanes: only its
//! lane-parallel figure); MLP2RTL_BENCH_SCALE sets its size (default 10).
use mlp2rtl::CompileOptions;

use mlp2rtl::model::{LoadOptions, load_str};
use mlp2rtl::reference::Reference;

fn main() {
    // MLP2RTL_BENCH=interp runs only the interpreter figures (for profiling)
    let only_interp = std::env::var("MLP2RTL_BENCH").is_ok_and(|v| v == "interp" || v == "lanes");
    let opts = LoadOptions::default();
    let mut state = 0x9e3779b97f4a7c15u64;
    let hw = CompileOptions::new(mlp2rtl::target::find("zynq7020").unwrap());
    if !only_interp {
        others(&opts, &mut state);
    }
    interpreter(&opts, &hw, &mut state);
}

fn others(opts: &LoadOptions, state: &mut u64) {
    let text =
        std::fs::read_to_string("models/f1tenth.json").expect("run from the repository root");
    // parse + validate
    let n = 20;
    let t = thread_cpu_seconds();
    for _ in 0..n {
        std::hint::black_box(load_str(&text, "models/f1tenth.json", opts).unwrap());
    }
    let per = (thread_cpu_seconds() - t) / n as f64;
    println!(
        "parse+validate f1tenth.json: {:.2} ms of CPU time (target < 20 ms)",
        per * 1e3
    );

    // reference throughput
    let net = load_str(&text, "models/f1tenth.json", opts).unwrap();
    let r = Reference::new(&net);
    let f = net.input.fmt;
    let vectors: Vec<Vec<i128>> = (0..4096)
        .map(|_| {
            (0..net.input.size)
                .map(|_| {
                    *state ^= *state << 13;
                    *state ^= *state >> 7;
                    *state ^= *state << 17;
                    f.min_raw() + (*state as i128).rem_euclid(f.max_raw() - f.min_raw() + 1)
                })
                .collect()
        })
        .collect();
    let reps = 100;
    let t = thread_cpu_seconds();
    let mut sink = 0i128;
    for _ in 0..reps {
        for x in &vectors {
            sink ^= r.eval(x)[0];
        }
    }
    let secs = thread_cpu_seconds() - t;
    std::hint::black_box(sink);
    println!(
        "reference throughput on f1tenth: {:.0} vectors per second of CPU time, one core (target ≥ 200000)",
        (reps * vectors.len()) as f64 / secs
    );

    // compile, as the command (a fresh process each run): CPU time of every thread
    let out = std::env::temp_dir().join(format!("mlp2rtl-bench-{}", std::process::id()));
    for (path, target) in [("models/f1tenth.json", 1.0), ("models/cartpole.json", 0.5)] {
        let mut least = f64::INFINITY;
        for _ in 0..3 {
            let t = children_cpu_seconds();
            let st = std::process::Command::new(env!("CARGO_BIN_EXE_mlp2rtl"))
                .args([path, "--target", "zynq7020", "--force", "-o"])
                .arg(&out)
                .stdout(std::process::Stdio::null())
                .status()
                .expect("mlp2rtl runs");
            assert!(st.success(), "mlp2rtl {path} failed");
            least = least.min(children_cpu_seconds() - t);
        }
        println!(
            "compile {path} (mlp2rtl {path} --target zynq7020): {least:.3} s of CPU time, least of 3 (target < {target} s)"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
    println!(
        "peak memory of a compile: {} MB (target < 200 MB)",
        children_peak_rss_kb() / 1024
    );
}

fn interpreter(opts: &LoadOptions, hw: &CompileOptions, state: &mut u64) {
    let scale: usize = std::env::var("MLP2RTL_BENCH_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);

    // interpreter throughput (one core, vectors back to back)
    for (path, nvec) in [
        ("models/cartpole.json", 400 * scale),
        ("models/f1tenth.json", 2000 * scale),
    ] {
        let text = std::fs::read_to_string(path).unwrap();
        let net = load_str(&text, path, opts).unwrap();
        let a = mlp2rtl::compile(&net, hw).unwrap();
        let dp = &a.sched.dp;
        let f = net.input.fmt;
        let events: Vec<mlp2rtl::sim::Event> = (0..nvec)
            .map(|_| mlp2rtl::sim::Event::Vector {
                gap: 0,
                data: (0..net.input.size)
                    .map(|_| {
                        *state ^= *state << 13;
                        *state ^= *state >> 7;
                        *state ^= *state << 17;
                        f.min_raw() + (*state as i128).rem_euclid(f.max_raw() - f.min_raw() + 1)
                    })
                    .collect(),
            })
            .collect();
        // MLP2RTL_BENCH=lanes: only the lane-parallel figure (for profiling)
        let lanes_only = std::env::var("MLP2RTL_BENCH").is_ok_and(|v| v == "lanes");
        let cpu0 = thread_cpu_seconds();
        let outs = if lanes_only {
            vec![]
        } else {
            mlp2rtl::sim::run_stream(dp, &events, |_, _| {})
        };
        let secs = thread_cpu_seconds() - cpu0;
        if !lanes_only {
            println!(
                "interpreter on {}: {:.0} vectors/s, {:.0} cycles/s per second of CPU time (II {}, {} nodes, {} outputs)",
                net.name,
                outs.len() as f64 / secs,
                (outs.len() as f64 * dp.ii as f64) / secs,
                dp.ii,
                dp.graph.node_count(),
                outs.len()
            );
        }
        // the same stream in LANES lanes at once (what `verify` runs), each lane its own data
        if let Some(mut lanes) = mlp2rtl::sim::Lanes::new(dp) {
            let l = mlp2rtl::sim::LANES;
            let data = |lane: usize, k: usize| -> &[i128] {
                match &events[(k * l + lane) % events.len()] {
                    mlp2rtl::sim::Event::Vector { data, .. } => data,
                    _ => &[],
                }
            };
            let per_lane = nvec / l;
            let cpu0 = thread_cpu_seconds();
            lanes.step_ports(true, false);
            let (mut k, mut got, mut cycles) = (0usize, 0usize, 1u64);
            while got < per_lane {
                let valid = k < per_lane;
                if valid {
                    for lane in 0..l {
                        lanes.set_input(lane, data(lane, k));
                    }
                }
                let (ready, out_valid) = lanes.step_ports(false, valid);
                cycles += 1;
                if valid && ready {
                    k += 1;
                }
                if out_valid {
                    got += 1;
                    for lane in 0..l {
                        std::hint::black_box(lanes.out_data(lane).next());
                    }
                }
            }
            let secs = thread_cpu_seconds() - cpu0;
            println!(
                "interpreter on {}, {l} lanes: {:.0} vectors/s, {:.0} cycles/s per second of CPU time (cycles of all lanes)",
                net.name,
                (got * l) as f64 / secs,
                (cycles * l as u64) as f64 / secs,
            );
        }
    }
}

/// CPU time of the calling thread (so the figure does not depend on what else the machine runs).
/// User and system CPU time of the child processes waited for so far, all their threads.
fn children_cpu_seconds() -> f64 {
    // SAFETY: getrusage fills the struct it is given; a zeroed rusage is a valid value
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) } != 0 {
        return 0.0;
    }
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    s(u.ru_utime) + s(u.ru_stime)
}

/// The largest peak resident memory of the child processes waited for so far, in KB.
fn children_peak_rss_kb() -> u64 {
    // SAFETY: as in children_cpu_seconds
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) } != 0 {
        return 0;
    }
    u.ru_maxrss.max(0) as u64
}

fn thread_cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map(|ns| ns * 1e-9)
        .unwrap_or(0.0)
}
