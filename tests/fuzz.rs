//! Fuzzing on stable Rust: a structured, seeded mutator (no nightly, no cargo-fuzz) over valid
//! inputs, run for a bounded time.
//!
//! Seeds: the models in models/ and models/small/, tests/fixtures/*.json, `random_model`
//! outputs, the scenarios in models/scenarios/, the cartpole's float weights, CSV vectors and
//! option strings. Mutations work on
//! the parsed JSON tree (a field removed, a key duplicated, a value of another type, extreme
//! numbers, huge and empty arrays, deep nesting, long strings, odd format strings) and on the
//! bytes (flips, truncation, insertions, non-UTF-8).
//!
//! Targets:
//! - in-process: model loading (and, for models that load, the reference and the hls4ml export;
//!   for a fraction of the small ones the compile pipeline and the interpreter), CSV vectors,
//!   scenario and float-weights files,
//!   `--budget` / `--clock-mhz` / `--rate-hz` spellings and format strings; a panic is caught
//!   and the test fails listing every panicking input;
//! - subprocess: the `mlp2rtl` binary on mutated model files, CSVs (`sim --input`,
//!   `verify --input`), scenario files (`closed-loop --scenario`) and option strings (`--budget`,
//!   `--clock-mhz`, `--interface`, ...): the exit status is 0 or 2, a refusal prints `error: ...`,
//!   no panic, and a refusal writes nothing.
//!
//! `MLP2RTL_FUZZ_SECS` (default 60) is the total time, split across the targets;
//! `MLP2RTL_FUZZ_SEED` changes the starting seed; `MLP2RTL_FUZZ_SAVE=1` saves every failing input
//! under tests/fixtures/fuzz/; `MLP2RTL_FUZZ_REPLAY=TARGET:SEED` runs one case and prints its
//! input; `MLP2RTL_FUZZ_TRACE=FILE` writes each case's replay line there before it runs. The
//! address space is capped at 6 GiB. The inputs of tests/fixtures/fuzz/ (regressions of fixed panics) are run by
//! `fuzz_fixtures_are_refused_cleanly`.

mod common;

use common::{Rng, random_model, report, root};
use mlp2rtl::closed_loop::scenario::Scenario;
use mlp2rtl::closed_loop::{FloatNet, Timing};
use mlp2rtl::model::{ActFunc, LayerKind, LoadOptions, Network};
use mlp2rtl::passes::schedule::{Budget, Objective};
use mlp2rtl::plant::cartpole::{self, Params};
use mlp2rtl::quant::Format;
use mlp2rtl::vector_csv::{CsvOptions, parse_csv};
use mlp2rtl::zynq::Interface;
use mlp2rtl::{Backend, CompileOptions};
use serde_json::Value;
use std::cell::{Cell, RefCell};
use std::ffi::OsString;
use std::os::unix::ffi::OsStringExt;
use std::panic::{self, AssertUnwindSafe};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

// ---------------------------------------------------------------------------------------------
// settings

fn total_secs() -> f64 {
    std::env::var("MLP2RTL_FUZZ_SECS")
        .ok()
        .and_then(|s| s.trim().parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s >= 0.0)
        .unwrap_or(60.0)
}

fn base_seed() -> u64 {
    std::env::var("MLP2RTL_FUZZ_SEED")
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(1)
}

fn save_failures() -> bool {
    std::env::var("MLP2RTL_FUZZ_SAVE").is_ok_and(|v| v == "1")
}

/// `MLP2RTL_FUZZ_REPLAY=TARGET:SEED`: that one case.
fn replay() -> Option<(String, u64)> {
    let v = std::env::var("MLP2RTL_FUZZ_REPLAY").ok()?;
    let (t, s) = v.split_once(':')?;
    Some((t.to_string(), s.trim().parse().ok()?))
}

/// The seed of case `i` of a target (reproducible from the base seed alone).
fn case_seed(target: usize, i: u64) -> u64 {
    let mut r = Rng(base_seed()
        .wrapping_mul(0x2545_f491_4f6c_dd1d)
        .wrapping_add((target as u64) << 40)
        .wrapping_add(i));
    r.next()
}

// ---------------------------------------------------------------------------------------------
// panics: caught, recorded quietly on the fuzzing thread, the previous hook everywhere else

thread_local! {
    static QUIET: Cell<bool> = const { Cell::new(false) };
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
    /// Set by a case whose input was accepted (loaded, parsed, exit status 0).
    static ACCEPTED: Cell<bool> = const { Cell::new(false) };
}

fn accepted() {
    ACCEPTED.with(|a| a.set(true));
}

type Hook = Box<dyn Fn(&panic::PanicHookInfo<'_>) + Sync + Send + 'static>;

static HOOK_LOCK: Mutex<()> = Mutex::new(());

/// While alive, panics on a thread inside `guarded` are recorded instead of printed; dropping it
/// restores the previous hook.
struct QuietPanics {
    prev: Option<Arc<Hook>>,
    _lock: std::sync::MutexGuard<'static, ()>,
}

impl QuietPanics {
    fn install() -> QuietPanics {
        let lock = HOOK_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let prev: Arc<Hook> = Arc::new(panic::take_hook());
        let p = prev.clone();
        panic::set_hook(Box::new(move |info| {
            if QUIET.with(|q| q.get()) {
                let msg = info.to_string();
                LAST_PANIC.with(|l| *l.borrow_mut() = Some(msg));
            } else {
                p(info)
            }
        }));
        QuietPanics {
            prev: Some(prev),
            _lock: lock,
        }
    }
}

impl Drop for QuietPanics {
    fn drop(&mut self) {
        if std::thread::panicking() {
            return;
        }
        drop(panic::take_hook());
        if let Some(prev) = self.prev.take() {
            match Arc::try_unwrap(prev) {
                Ok(h) => panic::set_hook(h),
                Err(a) => panic::set_hook(Box::new(move |i| a(i))),
            }
        }
    }
}

/// Runs `f`; a panic becomes `Err(message)`.
fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    QUIET.with(|q| q.set(true));
    let r = panic::catch_unwind(AssertUnwindSafe(f));
    QUIET.with(|q| q.set(false));
    r.map_err(|_| {
        LAST_PANIC
            .with(|l| l.borrow_mut().take())
            .unwrap_or_else(|| "panic (no message)".into())
    })
}

// ---------------------------------------------------------------------------------------------
// findings and figures

struct Finding {
    target: &'static str,
    seed: u64,
    what: String,
    input: Vec<u8>,
    ext: &'static str,
}

fn excerpt(b: &[u8]) -> String {
    let s = String::from_utf8_lossy(b);
    let s: String = s.chars().take(300).collect();
    let more = if b.len() > 300 {
        format!(" … ({} bytes)", b.len())
    } else {
        String::new()
    };
    format!("{}{more}", s.escape_debug())
}

/// An execution slower than this is a finding (a hang, or arithmetic that grows too fast).
const SLOW_SECS: f64 = 60.0;

#[derive(Default)]
struct Stats {
    execs: u64,
    accepted: u64,
    panics: u64,
    slowest: f64,
    slowest_seed: u64,
}

struct Fuzz {
    findings: Vec<Finding>,
    lines: Vec<String>,
}

impl Fuzz {
    fn find(&mut self, f: Finding) {
        // the first 50 as they are found, the first 200 in the test's failure message
        if self.findings.len() >= 50 {
            self.findings.push(f);
            return;
        }
        report(&format!(
            "fuzz {}: FAILURE at seed {}: {}\n  input: {}\n",
            f.target,
            f.seed,
            f.what.lines().next().unwrap_or(""),
            excerpt(&f.input)
        ));
        self.findings.push(f);
    }

    /// Runs `case(seed) -> findings` for `secs` seconds (or the one replayed case).
    fn run(
        &mut self,
        idx: usize,
        name: &'static str,
        secs: f64,
        mut case: impl FnMut(u64, bool) -> Vec<Finding>,
    ) {
        let mut st = Stats::default();
        let t0 = Instant::now();
        if let Some((t, seed)) = replay() {
            if t == name {
                ACCEPTED.with(|a| a.set(false));
                let f = case(seed, true);
                st.accepted = ACCEPTED.with(|a| a.get()) as u64;
                st.slowest = t0.elapsed().as_secs_f64();
                st.slowest_seed = seed;
                st.execs = 1;
                st.panics = f.len() as u64;
                for x in f {
                    self.find(x);
                }
            }
        } else {
            let limit = Duration::from_secs_f64(secs);
            // MLP2RTL_FUZZ_TRACE=FILE: each case's seed is written there before it runs (to
            // find a case that kills the process: an abort, memory exhausted)
            let mut trace = std::env::var_os("MLP2RTL_FUZZ_TRACE")
                .map(|p| std::fs::File::create(p).expect("the trace file can be written"));
            let mut i = 0;
            while t0.elapsed() < limit {
                if let Some(t) = &mut trace {
                    use std::io::Write;
                    let _ = writeln!(t, "MLP2RTL_FUZZ_REPLAY={name}:{}", case_seed(idx, i));
                    let _ = t.flush();
                }
                let t = Instant::now();
                ACCEPTED.with(|a| a.set(false));
                let seed = case_seed(idx, i);
                let mut f = case(seed, false);
                st.accepted += ACCEPTED.with(|a| a.get()) as u64;
                let took = t.elapsed().as_secs_f64();
                if took > st.slowest {
                    st.slowest = took;
                    st.slowest_seed = seed;
                }
                if took > SLOW_SECS && f.is_empty() {
                    f.push(Finding {
                        target: name,
                        seed,
                        what: format!("one execution took {took:.1} s (more than {SLOW_SECS} s)"),
                        input: format!("MLP2RTL_FUZZ_REPLAY={name}:{seed}").into_bytes(),
                        ext: "txt",
                    });
                }
                st.execs += 1;
                st.panics += f.len() as u64;
                for x in f {
                    self.find(x);
                }
                i += 1;
            }
        }
        let line = format!(
            "fuzz {name}: {} executions in {:.1} s, {} panics ({} inputs accepted; slowest execution {:.2} s, seed {})",
            st.execs,
            t0.elapsed().as_secs_f64(),
            st.panics,
            st.accepted,
            st.slowest,
            st.slowest_seed
        );
        report(&format!("{line}\n"));
        self.lines.push(line);
    }
}

// ---------------------------------------------------------------------------------------------
// the mutator

/// Numbers that break arithmetic, as text (some are not JSON).
const EXTREMES: &[&str] = &[
    "0",
    "-0",
    "-1",
    "1",
    "2",
    "3",
    "7",
    "64",
    "65",
    "128",
    "129",
    "1000000",
    "1e308",
    "-1e308",
    "1e999",
    "9223372036854775807",
    "9223372036854775808",
    "-9223372036854775809",
    "18446744073709551615",
    "18446744073709551616",
    "170141183460469231731687303715884105728",
    "99999999999999999999",
    "-99999999999999999999",
    "1e-320",
    "4.9e-324",
    "0.5",
    "-0.5",
    "1.0000000000000000000000001",
    "4294967296",
    "NaN",
    "Infinity",
    "-Infinity",
    "1e5",
    "0.0625",
    "65536",
    "65537",
    "1048576",
    "1048577",
];

/// Format strings, odd and ordinary.
const FORMATS: &[&str] = &[
    "ap_fixed<0,0>",
    "ap_fixed<4000,1>",
    "ap_ufixed<1,-70>",
    "ap_fixed<1,1>",
    "ap_fixed<1,0>",
    "ap_fixed<2,2,AP_RND,AP_SAT_SYM>",
    "ap_ufixed<1,1,AP_RND_CONV,AP_SAT_SYM>",
    "ap_fixed<64,64>",
    "ap_fixed<64,-200>",
    "ap_fixed<64,300>",
    "ap_fixed<65,1>",
    "ap_fixed<128,64>",
    "ap_fixed<-1,0>",
    "ap_fixed<8,4,AP_FOO,AP_SAT>",
    "ap_fixed<8,4,AP_RND>",
    "ap_fixed<8,4,AP_RND,AP_SAT,0>",
    "ap_fixed<8 , 4>",
    "ap_fixed<8,4",
    "ap_fixed<99999999999999999999,1>",
    "ap_fixed<8,99999999999>",
    "ap_fixed<8,-2147483648>",
    "ap_uint<8>",
    "fixed<16,6,RND,SAT>",
    "ufixed<8,0>",
    "Q0.0",
    "Q8.4",
    "Q1.0",
    "Q1.1",
    "Q64.0",
    "UQ64.64",
    "UQ1.-70",
    "Q8.-2",
    "Q-1.3",
    "Q.",
    "Q99999999999.1",
    "Q8.4.2",
    "auto",
    "",
    "hls4ml",
];

/// Formats a model may use, at the edges of what is allowed (the gentle mutations put them in
/// place of a model's formats, so the compile pipeline sees them).
const LEGAL_FORMATS: &[&str] = &[
    "ap_fixed<64,64>",
    "ap_fixed<64,1,AP_RND_CONV,AP_SAT_SYM>",
    "ap_fixed<64,-60>",
    "ap_fixed<64,120,AP_RND_INF,AP_SAT_ZERO>",
    "ap_ufixed<64,0,AP_RND,AP_SAT>",
    "ap_ufixed<1,-70>",
    "ap_ufixed<1,1>",
    "ap_fixed<1,1>",
    "ap_fixed<1,-3,AP_RND_MIN_INF,AP_SAT>",
    "ap_fixed<2,2,AP_RND,AP_SAT_SYM>",
    "ap_fixed<2,-8,AP_TRN_ZERO,AP_WRAP>",
    "ap_fixed<3,10,AP_RND_ZERO,AP_SAT>",
    "ap_fixed<32,16,AP_RND_CONV,AP_WRAP>",
    "ap_fixed<48,8,AP_RND,AP_SAT_SYM>",
    "UQ64.64",
    "Q63.-1",
    "Q2.1",
    "UQ8.8",
    "Q16.200",
    "Q16.-200",
];

const MODEL_WORDS: &[&str] = &[
    "format",
    "name",
    "input",
    "size",
    "quant",
    "names",
    "layers",
    "type",
    "units",
    "weight_quant",
    "bias_quant",
    "accum_quant",
    "result_quant",
    "kernel",
    "kernel_raw",
    "bias",
    "bias_raw",
    "use_bias",
    "table",
    "range",
    "output",
    "bits",
    "integer",
    "signed",
    "rounding",
    "overflow",
    "dense",
    "relu",
    "tanh",
    "sigmoid",
    "linear",
    "hard_tanh",
    "quantize",
    "softmax",
    "mlp2rtl.model/1",
    "mlp2rtl.model/2",
    "rnd_conv",
    "sat_sym",
    "module",
    "wire",
    "clk",
    "in_data",
    "out_valid",
    "fc1",
    "a b",
    "x\"y\\z",
    "名前",
    "\u{0}",
    "\u{202e}",
    "../../x",
    "_",
    "9lives",
];

const SCENARIO_WORDS: &[&str] = &[
    "description",
    "duration",
    "initial",
    "theta",
    "theta_d",
    "x",
    "x_d",
    "targets",
    "t",
    "equilibrium",
    "position",
];

#[derive(Clone, Debug)]
enum Seg {
    Key(String),
    Idx(usize),
}

fn node_mut<'a>(v: &'a mut Value, path: &[Seg]) -> &'a mut Value {
    let mut cur = v;
    for s in path {
        cur = match (s, cur) {
            (Seg::Key(k), Value::Object(m)) => m.get_mut(k).unwrap(),
            (Seg::Idx(i), Value::Array(a)) => &mut a[*i],
            _ => unreachable!("stale path"),
        };
    }
    cur
}

fn all_paths(v: &Value, prefix: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    out.push(prefix.clone());
    match v {
        Value::Object(m) => {
            for (k, c) in m {
                prefix.push(Seg::Key(k.clone()));
                all_paths(c, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, c) in a.iter().enumerate() {
                prefix.push(Seg::Idx(i));
                all_paths(c, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

/// A node: uniformly among all, or by a walk from the root that stops early (so the fields near
/// the top are picked often).
fn pick_path(rng: &mut Rng, v: &Value) -> Vec<Seg> {
    if rng.below(2) == 0 {
        let mut out = Vec::new();
        all_paths(v, &mut Vec::new(), &mut out);
        return rng.pick(&out).clone();
    }
    let mut path = Vec::new();
    let mut cur = v;
    loop {
        if rng.below(4) == 0 {
            return path;
        }
        match cur {
            Value::Object(m) if !m.is_empty() => {
                let k = rng.below(m.len() as u64) as usize;
                let (key, c) = m.iter().nth(k).unwrap();
                path.push(Seg::Key(key.clone()));
                cur = c;
            }
            Value::Array(a) if !a.is_empty() => {
                let k = rng.below(a.len() as u64) as usize;
                path.push(Seg::Idx(k));
                cur = &a[k];
            }
            _ => return path,
        }
    }
}

/// Text spliced in after serialisation in place of the string `"@@R{i}@@"`.
struct Raws(Vec<String>);
impl Raws {
    fn add(&mut self, text: String) -> Value {
        self.0.push(text);
        Value::String(format!("@@R{}@@", self.0.len() - 1))
    }
}

fn repeated(item: &str, n: usize) -> String {
    let mut s = String::with_capacity(n * (item.len() + 1) + 2);
    s.push('[');
    for i in 0..n {
        if i > 0 {
            s.push(',');
        }
        s.push_str(item);
    }
    s.push(']');
    s
}

fn deep(rng: &mut Rng) -> String {
    let n = *rng.pick(&[200usize, 10_000, 100_000]);
    match rng.below(4) {
        0 => "[".repeat(n) + &"]".repeat(n),
        1 => "[".repeat(n),
        2 => "{\"a\":".repeat(n) + "1" + &"}".repeat(n),
        _ => "[{\"units\":".repeat(n / 2) + "1" + &"}]".repeat(n / 2),
    }
}

/// A number spelt with very many digits (its cost must not grow with the square of its length).
fn long_number(rng: &mut Rng) -> String {
    let n = *rng.pick(&[2100usize, 100_000, 1 << 20]);
    match rng.below(4) {
        0 => format!("1{}", "0".repeat(n)),
        1 => format!("0.{}1", "0".repeat(n)),
        2 => "9".repeat(n),
        _ => format!("-{}.5", "7".repeat(n)),
    }
}

fn long_string(rng: &mut Rng) -> String {
    let n = *rng.pick(&[300usize, 70_000, 1 << 20]);
    let body = match rng.below(4) {
        0 => "a".repeat(n),
        1 => "é".repeat(n / 2),
        2 => format!("ap_fixed<{},1>", "9".repeat(n)),
        _ => format!("Q8.{}", "1".repeat(n)),
    };
    serde_json::to_string(&body).unwrap()
}

/// A string with some of its digits changed.
fn tweak_digits(rng: &mut Rng, s: &str) -> String {
    let mut out = String::new();
    let mut chars = s.chars().peekable();
    let mut done = false;
    while let Some(c) = chars.next() {
        if c.is_ascii_digit() && !done && rng.below(2) == 0 {
            while chars.peek().is_some_and(|c| c.is_ascii_digit()) {
                chars.next();
            }
            out.push_str(rng.pick::<&str>(&[
                "0",
                "1",
                "-1",
                "63",
                "64",
                "65",
                "127",
                "128",
                "129",
                "256",
                "257",
                "4000",
                "2147483648",
                "99999999999999999999",
            ]));
            done = rng.below(2) == 0;
        } else {
            out.push(c);
        }
    }
    out
}

fn other_type(rng: &mut Rng, v: &Value, raws: &mut Raws) -> Value {
    match rng.below(10) {
        0 => Value::Null,
        1 => Value::Bool(rng.below(2) == 0),
        2 => Value::String(String::new()),
        3 => match v {
            Value::Number(n) => Value::String(n.to_string()),
            _ => Value::String("1".into()),
        },
        4 => match v {
            Value::String(s) => raws.add(s.clone()),
            _ => raws.add("1".into()),
        },
        5 => Value::Array(vec![]),
        6 => Value::Object(Default::default()),
        7 => Value::Array(vec![v.clone()]),
        8 => {
            let mut m = serde_json::Map::new();
            m.insert("v".into(), v.clone());
            Value::Object(m)
        }
        _ => raws.add((*rng.pick(EXTREMES)).into()),
    }
}

/// One mutation of the tree.
fn tree_mutation(rng: &mut Rng, root: &mut Value, raws: &mut Raws, words: &[&str]) {
    let op = rng.below(18);
    tree_op(rng, root, raws, words, op);
}

/// A mutation that keeps the document's shape: a number nudged or made extreme, a format string
/// or a name changed, an element of an array removed, duplicated or swapped. Many such models
/// still load, and go on to the compile pipeline.
fn gentle_mutation(rng: &mut Rng, root: &mut Value, raws: &mut Raws, words: &[&str]) {
    for _ in 0..8 {
        let path = pick_path(rng, root);
        let ops: &[u64] = match node_mut(root, &path) {
            Value::Number(_) => &[5, 15, 15, 15],
            Value::String(_) => &[11, 12, 12, 17, 17],
            Value::Array(a) if !a.is_empty() => &[13],
            Value::Object(_) => &[0, 14],
            _ => continue,
        };
        let op = *rng.pick(ops);
        // ops 0 and 13 act on the parent: pick an element of this container
        let path = match (op, node_mut(root, &path)) {
            (13, Value::Array(a)) => {
                let i = rng.below(a.len() as u64) as usize;
                [path, vec![Seg::Idx(i)]].concat()
            }
            (0, Value::Object(m)) if !m.is_empty() => {
                let i = rng.below(m.len() as u64) as usize;
                let k = m.keys().nth(i).unwrap().clone();
                [path, vec![Seg::Key(k)]].concat()
            }
            _ => path,
        };
        tree_op_at(rng, root, raws, words, op, path);
        return;
    }
}

fn tree_op(rng: &mut Rng, root: &mut Value, raws: &mut Raws, words: &[&str], op: u64) {
    let path = pick_path(rng, root);
    tree_op_at(rng, root, raws, words, op, path);
}

fn tree_op_at(
    rng: &mut Rng,
    root: &mut Value,
    raws: &mut Raws,
    words: &[&str],
    op: u64,
    path: Vec<Seg>,
) {
    let parent = path
        .split_last()
        .map(|(last, p)| (last.clone(), p.to_vec()));
    match op {
        // remove the node from its parent
        0 | 1 => {
            if let Some((last, p)) = parent {
                match (last, node_mut(root, &p)) {
                    (Seg::Key(k), Value::Object(m)) => {
                        m.shift_remove(&k);
                    }
                    (Seg::Idx(i), Value::Array(a)) => {
                        a.remove(i);
                    }
                    _ => {}
                }
            }
        }
        // duplicate a key (text level), with the same or another value
        2 => {
            if let Some((Seg::Key(k), p)) = parent {
                let val = node_mut(root, &path).clone();
                let val = if rng.below(2) == 0 {
                    val
                } else {
                    other_type(rng, &val, raws)
                };
                let key = raws.add(serde_json::to_string(&k).unwrap());
                if let (Value::Object(m), Value::String(ks)) = (node_mut(root, &p), key) {
                    m.insert(ks, val);
                }
            }
        }
        3 | 4 => {
            let n = node_mut(root, &path);
            *n = other_type(rng, &n.clone(), raws);
        }
        5 | 6 => {
            let n = node_mut(root, &path);
            *n = raws.add((*rng.pick(EXTREMES)).into());
        }
        // huge or empty array
        7 => {
            let n = node_mut(root, &path);
            let item = match n {
                Value::Array(a) if !a.is_empty() => {
                    // not a stand-in for spliced text: 10^5 copies of a 1 MB string would
                    // exhaust the memory of the test, not of the program
                    let t = serde_json::to_string(&a[0]).unwrap();
                    if t.len() <= 64 && !t.contains("@@R") {
                        t
                    } else {
                        "0".into()
                    }
                }
                Value::Number(x) => x.to_string(),
                _ => "0".into(),
            };
            let len = *rng.pick(&[0usize, 1, 100_000, 1 << 17]);
            *n = raws.add(repeated(&item, len));
        }
        8 => {
            let n = node_mut(root, &path);
            *n = match rng.below(3) {
                0 => Value::Array(vec![]),
                1 => Value::Object(Default::default()),
                _ => Value::String(String::new()),
            };
        }
        9 => {
            let n = node_mut(root, &path);
            *n = raws.add(deep(rng));
        }
        10 => {
            let n = node_mut(root, &path);
            *n = if rng.below(2) == 0 {
                raws.add(long_string(rng))
            } else {
                raws.add(long_number(rng))
            };
        }
        11 => {
            let n = node_mut(root, &path);
            *n = Value::String((*rng.pick(FORMATS)).into());
        }
        12 => {
            let n = node_mut(root, &path);
            *n = match n {
                Value::String(s) if rng.below(2) == 0 => Value::String(tweak_digits(rng, s)),
                _ => Value::String((*rng.pick(words)).into()),
            };
        }
        // duplicate or swap elements of the parent array (layers, rows)
        13 => {
            if let Some((Seg::Idx(i), p)) = parent
                && let Value::Array(a) = node_mut(root, &p)
            {
                let c = a[i].clone();
                if rng.below(2) == 0 {
                    a.insert(i, c);
                } else {
                    let j = rng.below(a.len() as u64) as usize;
                    a.swap(i, j);
                }
            }
        }
        // a field of another object (or an unknown one) added
        14 => {
            let n = node_mut(root, &path);
            if let Value::Object(m) = n {
                let k = if rng.below(4) == 0 {
                    "zzz".to_string()
                } else {
                    (*rng.pick(words)).to_string()
                };
                let v = match rng.below(4) {
                    0 => Value::String((*rng.pick(FORMATS)).into()),
                    1 => Value::String((*rng.pick(words)).into()),
                    2 => Value::Array(vec![]),
                    _ => raws.add((*rng.pick(EXTREMES)).into()),
                };
                m.insert(k, v);
            }
        }
        // a number nudged
        15 => {
            let n = node_mut(root, &path);
            if let Value::Number(x) = n {
                let f = x.as_f64().unwrap_or(0.0);
                let t = match rng.below(6) {
                    0 => format!("{}", f + 1.0),
                    1 => format!("{}", f - 1.0),
                    2 => format!("{}", -f),
                    3 => format!("{:e}", f * 1024.0),
                    4 => format!("{:e}", f / 1024.0 + 1e-9),
                    _ => format!("{}", f.trunc() as i64 * 2 + 1),
                };
                *n = raws.add(t);
            }
        }
        // a format a model may use, at the edges
        17 => {
            let n = node_mut(root, &path);
            *n = Value::String((*rng.pick(LEGAL_FORMATS)).into());
        }
        // the object form of a format, with extreme fields
        _ => {
            let n = node_mut(root, &path);
            let mut m = serde_json::Map::new();
            m.insert("bits".into(), raws.add((*rng.pick(EXTREMES)).into()));
            m.insert("integer".into(), raws.add((*rng.pick(EXTREMES)).into()));
            if rng.below(2) == 0 {
                m.insert("signed".into(), Value::Bool(rng.below(2) == 0));
            }
            if rng.below(2) == 0 {
                m.insert(
                    "rounding".into(),
                    Value::String((*rng.pick(&["rnd_conv", "trn", "xx", ""])).into()),
                );
            }
            *n = Value::Object(m);
        }
    }
}

const BYTES: &[u8] = b"{}[]\",:\\0-e.+ \n\t\xff\x00\xc3\x80aE9";

/// Byte-level mutations: bit flips, truncation, insertions (non-UTF-8 among them), deletion and
/// duplication of ranges.
fn byte_mutation(rng: &mut Rng, b: &mut Vec<u8>) {
    let len = b.len() as u64;
    let at = rng.below(len + 1) as usize;
    match rng.below(7) {
        0 if !b.is_empty() => {
            let i = rng.below(len) as usize;
            b[i] ^= 1 << rng.below(8);
        }
        1 => b.truncate(at),
        2 => {
            for _ in 0..1 + rng.below(4) {
                b.insert(at, *rng.pick(BYTES));
            }
        }
        3 => {
            let bad: &[&[u8]] = &[
                b"\xff",
                b"\xfe\xff",
                b"\xc0\x80",
                b"\xed\xa0\x80",
                b"\xe2\x82",
                b"\x00",
                b"\xef\xbb\xbf",
                b"\\ud800",
                b"\\u0000",
            ];
            let s = *rng.pick(bad);
            b.splice(at..at, s.iter().copied());
        }
        4 => {
            let end = (at + 1 + rng.below(16) as usize).min(b.len());
            if at < end {
                b.drain(at..end);
            }
        }
        5 if !b.is_empty() => {
            let s = rng.below(len) as usize;
            let e = (s + 1 + rng.below(64) as usize).min(b.len());
            let piece = b[s..e].to_vec();
            b.splice(at..at, piece);
        }
        _ => {
            if !b.is_empty() {
                let i = rng.below(len) as usize;
                b[i] = *rng.pick(BYTES);
            }
        }
    }
}

/// A mutated JSON document: tree mutations, then (sometimes) byte mutations.
fn mutate_json(rng: &mut Rng, text: &str, words: &[&str]) -> Vec<u8> {
    let mut v: Value = serde_json::from_str(text).expect("a seed is valid JSON");
    let mut raws = Raws(Vec::new());
    let gentle = rng.below(2) == 0;
    let n = if !gentle && rng.below(8) == 0 {
        0
    } else {
        1 + rng.below(3)
    };
    for _ in 0..n {
        if gentle {
            gentle_mutation(rng, &mut v, &mut raws, words);
        } else {
            tree_mutation(rng, &mut v, &mut raws, words);
        }
    }
    let mut s = if rng.below(2) == 0 {
        serde_json::to_string(&v).unwrap()
    } else {
        serde_json::to_string_pretty(&v).unwrap()
    };
    for (i, r) in raws.0.iter().enumerate().rev() {
        s = s.replace(&format!("\"@@R{i}@@\""), r);
    }
    let mut b = s.into_bytes();
    if n == 0 || (!gentle && rng.below(4) == 0) {
        for _ in 0..1 + rng.below(3) {
            byte_mutation(rng, &mut b);
        }
    }
    b
}

/// A mutated short text (an option value, a CSV field).
fn mutate_str(rng: &mut Rng, s: &str, words: &[&str]) -> String {
    let mut s = s.to_string();
    for _ in 0..1 + rng.below(3) {
        s = match rng.below(9) {
            0 => tweak_digits(rng, &s),
            1 => (*rng.pick(EXTREMES)).to_string(),
            2 => (*rng.pick(words)).to_string(),
            3 => {
                let cut = s.char_indices().map(|(i, _)| i).collect::<Vec<_>>();
                match cut.len() {
                    0 => s,
                    n => s[..cut[rng.below(n as u64) as usize]].to_string(),
                }
            }
            4 => {
                let ins = *rng.pick(&[
                    ",", "=", "%", "%%", " ", "-", "+", ".", "e", "é", "\u{0}", "\t", "==", "0x",
                    "_", "١",
                ]);
                let cut = s.char_indices().map(|(i, _)| i).collect::<Vec<_>>();
                let at = if cut.is_empty() {
                    0
                } else {
                    cut[rng.below(cut.len() as u64) as usize]
                };
                format!("{}{ins}{}", &s[..at], &s[at..])
            }
            5 => format!("{s},{s}"),
            6 => s.to_uppercase(),
            7 => match rng.below(4) {
                0 => "9".repeat(*rng.pick(&[30usize, 400, 5000])),
                1 => "1".repeat(100_000),
                2 => long_number(rng),
                _ => format!("0.{}1", "0".repeat(*rng.pick(&[30usize, 2100, 100_000]))),
            },
            _ => String::new(),
        };
    }
    s
}

// ---------------------------------------------------------------------------------------------
// seeds

fn read_jsons(dir: &Path) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// The model seeds: models/, models/small/, tests/fixtures/ (small first; the paper models are
/// picked less often, they are slow to mutate and load).
fn model_seeds() -> (Vec<String>, Vec<String>) {
    let r = root();
    let mut small: Vec<String> = read_jsons(&r.join("models/small"))
        .into_iter()
        .chain(read_jsons(&r.join("tests/fixtures")))
        .map(|(_, t)| t)
        .collect();
    small.retain(|t| serde_json::from_str::<Value>(t).is_ok());
    let big = read_jsons(&r.join("models"))
        .into_iter()
        .map(|(_, t)| t)
        .collect();
    (small, big)
}

fn model_input(rng: &mut Rng, small: &[String], big: &[String]) -> Vec<u8> {
    let base = match rng.below(20) {
        0 => rng.pick(big).clone(),
        1..=8 => random_model(rng.next(), 6, 10),
        _ => rng.pick(small).clone(),
    };
    mutate_json(rng, &base, MODEL_WORDS)
}

fn scenario_seeds() -> Vec<String> {
    read_jsons(&root().join("models/scenarios"))
        .into_iter()
        .map(|(_, t)| t)
        .collect()
}

/// The float weights of the cartpole controller (closed-loop --float-weights).
fn float_weights_seed() -> String {
    std::fs::read_to_string(root().join("models/upstream/cartpole-7-32-32-1/float-weights.json"))
        .unwrap()
}

const FLOAT_WORDS: &[&str] = &[
    "layers",
    "kernel",
    "bias",
    "activation",
    "normalization",
    "a",
    "b",
    "A",
    "B",
    "tanh",
    "linear",
    "relu",
    "sigmoid",
];

fn scenario_input(rng: &mut Rng, seeds: &[String]) -> Vec<u8> {
    let base = rng.pick(seeds).clone();
    mutate_json(rng, &base, SCENARIO_WORDS)
}

const CSV_WORDS: &[&str] = &[
    "",
    " ",
    "nan",
    "inf",
    "-inf",
    "NaN",
    "1e-999",
    "1e999",
    "1e99999999999999999999",
    ".5",
    "5.",
    ".",
    "-",
    "+",
    "--1",
    "+-1",
    "0x10",
    "1_0",
    "1,5",
    "1e",
    "1e+",
    "e5",
    "0.1",
    "-0.0",
    "٣",
    "\u{feff}1",
    "1\u{0}",
    "\"1\"",
    "1;2",
];

/// Vectors for `n` inputs of `fmt`: in range, on the grid (or raw codes).
fn csv_base(rng: &mut Rng, n: usize, fmt: &Format, raw: bool) -> String {
    let rows = 1 + rng.below(4);
    let mut s = String::new();
    for _ in 0..rows {
        let vals: Vec<String> = (0..n)
            .map(|_| {
                let (lo, hi) = (fmt.min_raw(), fmt.max_raw());
                let span = (hi - lo) as u128;
                let r = lo + (rng.next() as u128 % (span + 1)) as i128;
                if raw { r.to_string() } else { fmt.decimal(r) }
            })
            .collect();
        s.push_str(&vals.join(","));
        s.push('\n');
    }
    s
}

fn mutate_csv(rng: &mut Rng, text: &str) -> Vec<u8> {
    let mut lines: Vec<Vec<String>> = text
        .lines()
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    if lines.is_empty() {
        lines.push(vec![String::new()]);
    }
    for _ in 0..1 + rng.below(3) {
        let li = rng.below(lines.len() as u64) as usize;
        let line = &mut lines[li];
        if line.is_empty() {
            line.push(String::new());
        }
        let fi = rng.below(line.len() as u64) as usize;
        match rng.below(8) {
            0 => line[fi] = (*rng.pick(CSV_WORDS)).into(),
            1 => line[fi] = mutate_str(rng, &line[fi].clone(), CSV_WORDS),
            2 => line[fi] = (*rng.pick(EXTREMES)).into(),
            3 => {
                line.remove(fi);
            }
            4 => line.push(line[fi].clone()),
            5 => {
                let l = line.clone();
                lines.insert(li, l);
            }
            6 => {
                let n = *rng.pick(&[1000usize, 100_000]);
                *line = vec!["0".to_string(); n];
            }
            _ => lines.insert(li, vec![String::new()]),
        }
    }
    let eol = *rng.pick(&["\n", "\r\n", "\r", "\n\n"]);
    let mut b = lines
        .iter()
        .map(|l| l.join(","))
        .collect::<Vec<_>>()
        .join(eol)
        .into_bytes();
    if rng.below(2) == 0 {
        b.extend_from_slice(eol.as_bytes());
    }
    if rng.below(4) == 0 {
        for _ in 0..1 + rng.below(3) {
            byte_mutation(rng, &mut b);
        }
    }
    b
}

const CSV_FORMATS: &[&str] = &[
    "Q8.4",
    "Q12.2",
    "UQ8.0",
    "Q1.1",
    "Q1.0",
    "UQ1.1",
    "Q64.0",
    "UQ64.0",
    "Q64.64",
    "Q64.-60",
    "Q8.-2",
    "Q4.6",
    "ap_ufixed<1,-70>",
    "ap_fixed<64,200>",
    "ap_fixed<64,-200>",
    "Q16.1",
];

const BUDGETS: &[&str] = &[
    "lut=70%,dsp=100%,bram=100%,ff=100%",
    "lut=13300,dsp=20,bram=15",
    "lut=15%,dsp=5%",
    "dsp=0",
    "lut=2000,dsp=4,bram=2",
    "bram18=0,ff=1000",
    "lut=100%",
    "",
];

const CLOCKS: &[&str] = &["200", "1", "1000", "0.5", "1000.0001", "250.5", "100"];

const OPTION_WORDS: &[&str] = &[
    "lut",
    "ff",
    "dsp",
    "bram",
    "bram18",
    "LUT",
    "=",
    "%",
    "none",
    "axi-lite",
    "axi-stream",
    "axis",
    "axil",
    "axi4-lite",
    "AXI-LITE",
    "latency",
    "area",
    "verilog",
    "hls",
    "rtl",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "-0",
    "0",
    "1e-400",
];

// ---------------------------------------------------------------------------------------------
// in-process targets

const MODEL_SRC: &str = "fuzz.json";

/// Small enough to compile in a fraction of a second.
fn small_net(net: &Network) -> bool {
    net.input.size <= 16
        && net.layers.len() <= 8
        && net.layers.iter().all(|l| {
            l.n_in * l.n_out <= 256
                && match &l.kind {
                    LayerKind::Act(a) => match &a.func {
                        ActFunc::Table(t) => t.size <= 4096,
                        _ => true,
                    },
                    LayerKind::Softmax(sm) => sm.exp_a.len().max(sm.inv.len()) <= 4096,
                    LayerKind::Dense(_) | LayerKind::ArgMax => true,
                }
        })
}

/// Edge vectors of the input format: all-min, all-max, zero, mixed.
fn edge_vectors(net: &Network, rng: &mut Rng) -> Vec<Vec<i128>> {
    let f = &net.input.fmt;
    let n = net.input.size;
    let mut v = vec![
        vec![f.min_raw(); n],
        vec![f.max_raw(); n],
        vec![0i128.clamp(f.min_raw(), f.max_raw()); n],
    ];
    v.push(
        (0..n)
            .map(|_| {
                if rng.below(2) == 0 {
                    f.min_raw()
                } else {
                    f.max_raw()
                }
            })
            .collect(),
    );
    v
}

/// Loads (and for some small models compiles, simulates) one model text; an error must name the
/// file. Returns what is wrong, if anything.
fn model_case_in_process(text: &[u8], seed: u64, compile: bool) -> Option<String> {
    let s = String::from_utf8_lossy(text);
    // --quantize-weights (every other case) saturates and rounds weights that a changed format
    // no longer holds, so more mutated models load
    let opts = LoadOptions {
        quantize_weights: seed % 2 == 1,
    };
    let r = guarded(|| mlp2rtl::model::load_str(&s, MODEL_SRC, &opts));
    let net = match r {
        Err(p) => return Some(format!("load panicked: {p}")),
        Ok(Err(e)) => {
            if !e.message.contains(MODEL_SRC) {
                return Some(format!("the error does not name the file: {}", e.message));
            }
            return None;
        }
        Ok(Ok(net)) => net,
    };
    accepted();
    let mut rng = Rng(seed ^ 0x5eed);
    // the reference on edge vectors
    if net.input.size <= 64 {
        let xs = edge_vectors(&net, &mut rng);
        if let Err(p) = guarded(|| {
            let r = mlp2rtl::reference::Reference::new(&net);
            for x in &xs {
                r.eval(x);
            }
        }) {
            return Some(format!("the reference panicked: {p}"));
        }
    }
    // the hls4ml export (limits and files) of every model that loads
    if net.input.size <= 64
        && let Err(p) = guarded(|| {
            mlp2rtl::export_hls4ml::limits(&net);
            mlp2rtl::export_hls4ml::files(&net, &s);
        })
    {
        return Some(format!("export-hls4ml panicked: {p}"));
    }
    if !(compile && small_net(&net)) {
        return None;
    }
    let dev = &mlp2rtl::target::DEVICES[rng.below(mlp2rtl::target::DEVICES.len() as u64) as usize];
    let mut o = CompileOptions::new(dev);
    let budget = *rng.pick(BUDGETS);
    o.budget = match Budget::parse(Some(budget), dev) {
        Ok(b) => b,
        Err(_) => Budget::default_for(dev),
    };
    o.clock_mhz = *rng.pick(&[200.0, 100.0, 450.0, 1.0, 1000.0, 0.5]);
    if rng.below(3) == 0 {
        o.objective = Objective::Area;
        o.max_latency_ns = if rng.below(2) == 0 {
            Some(*rng.pick(&[1.0, 100.0, 2000.0, 1e9, 0.0, -1.0, f64::NAN, f64::INFINITY]))
        } else {
            None
        };
    }
    o.interface = *rng.pick(&[Interface::None, Interface::AxiLite, Interface::AxiStream]);
    if rng.below(4) == 0 {
        o.backend = Backend::Hls;
    }
    let xs = edge_vectors(&net, &mut rng);
    COMPILES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    match guarded(|| {
        mlp2rtl::compile(&net, &o).map(|art| {
            if o.backend == Backend::Verilog {
                mlp2rtl::sim::run_traced(&art.sched.dp, &xs, true);
            }
        })
    }) {
        Err(p) => Some(format!("compile (budget {budget}, {o:?}) panicked: {p}")),
        Ok(Err(e)) if e.message.trim().is_empty() => Some("empty compile error".into()),
        _ => None,
    }
}

/// Compiles run by the model target (for the figures).
static COMPILES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

fn model_in_process(fz: &mut Fuzz, secs: f64) {
    let (small, big) = model_seeds();
    fz.run(0, "model", secs, |seed, show| {
        let mut rng = Rng(seed);
        let input = model_input(&mut rng, &small, &big);
        if show {
            report(&format!("input: {}\n", excerpt(&input)));
        }
        let compile = seed % 4 == 0;
        match model_case_in_process(&input, seed, compile) {
            None => vec![],
            Some(what) => vec![Finding {
                target: "model",
                seed,
                what,
                input,
                ext: "json",
            }],
        }
    });
}

fn csv_in_process(fz: &mut Fuzz, secs: f64) {
    fz.run(1, "csv", secs, |seed, show| {
        let mut rng = Rng(seed);
        let fmt = Format::parse(rng.pick::<&str>(CSV_FORMATS)).unwrap();
        let n = 1 + rng.below(4) as usize;
        let opts = CsvOptions {
            raw: rng.below(3) == 0,
            quantize: rng.below(3) == 0,
        };
        let base = csv_base(&mut rng, n, &fmt, opts.raw);
        let input = mutate_csv(&mut rng, &base);
        if show {
            report(&format!(
                "input ({n} × {fmt}, {opts:?}): {}\n",
                excerpt(&input)
            ));
        }
        let text = String::from_utf8_lossy(&input);
        let what = match guarded(|| parse_csv(&text, "x.csv", n, &fmt, None, opts)) {
            Err(p) => Some(format!("parse_csv ({n} × {fmt}, {opts:?}) panicked: {p}")),
            Ok(Err(e)) if !e.message.contains("x.csv") => {
                Some(format!("the error does not name the file: {}", e.message))
            }
            Ok(Ok(_)) => {
                accepted();
                None
            }
            _ => None,
        };
        what.map(|what| Finding {
            target: "csv",
            seed,
            what,
            input,
            ext: "csv",
        })
        .into_iter()
        .collect()
    });
}

fn scenario_in_process(fz: &mut Fuzz, secs: f64, dir: &Path) {
    let seeds = scenario_seeds();
    let weights = float_weights_seed();
    let path = dir.join("s.json");
    fz.run(2, "scenario", secs, |seed, show| {
        let mut rng = Rng(seed);
        // one case in four is a float-weights file (closed-loop --float-weights)
        let float = rng.below(4) == 0;
        let input = if float {
            mutate_json(&mut rng, &weights, FLOAT_WORDS)
        } else {
            scenario_input(&mut rng, &seeds)
        };
        if show {
            report(&format!("input: {}\n", excerpt(&input)));
        }
        std::fs::write(&path, &input).unwrap();
        let what = match guarded(|| {
            if float {
                return FloatNet::load(&path, 7, &cartpole::INPUT_SCALE).map(|f| {
                    f.eval(&[0.0; 7]);
                });
            }
            Scenario::load(&path, &Params::default()).map(|s| {
                if let Ok(t) = Timing::new(1000.0, s.duration.min(1.0), None) {
                    s.step_targets(t.dt, t.steps);
                }
            })
        }) {
            Err(p) if float => Some(format!("FloatNet::load panicked: {p}")),
            Err(p) => Some(format!("Scenario::load panicked: {p}")),
            Ok(Err(e)) if !e.message.contains("s.json") => {
                Some(format!("the error does not name the file: {}", e.message))
            }
            Ok(Ok(_)) => {
                accepted();
                None
            }
            _ => None,
        };
        what.map(|what| Finding {
            target: "scenario",
            seed,
            what,
            input,
            ext: "json",
        })
        .into_iter()
        .collect()
    });
}

fn options_in_process(fz: &mut Fuzz, secs: f64) {
    fz.run(3, "options", secs, |seed, show| {
        let mut rng = Rng(seed);
        let dev = &mlp2rtl::target::DEVICES[rng.below(mlp2rtl::target::DEVICES.len() as u64) as usize];
        let budget_base = *rng.pick::<&str>(BUDGETS);
        let budget = mutate_str(&mut rng, budget_base, OPTION_WORDS);
        let clock_base = *rng.pick::<&str>(CLOCKS);
        let clock = mutate_str(&mut rng, clock_base, OPTION_WORDS);
        let fmt_base = *rng.pick::<&str>(FORMATS);
        let fmt = mutate_str(&mut rng, fmt_base, FORMATS);
        let rate = mutate_str(&mut rng, "1000", OPTION_WORDS);
        let dt = mutate_str(&mut rng, "0.5", OPTION_WORDS);
        let input = format!(
            "--budget {budget:?} --clock-mhz {clock:?} format {fmt:?} --rate-hz {rate:?} --dt-ms {dt:?} ({})",
            dev.name
        );
        if show {
            report(&format!("input: {}\n", excerpt(input.as_bytes())));
        }
        let r = guarded(|| {
            if Budget::parse(Some(&budget), dev).is_ok() {
                accepted();
            }
            if let Ok(c) = clock.trim().parse::<f64>() {
                let mut o = CompileOptions::new(dev);
                o.clock_mhz = c;
                let _ = o.check_clock();
            }
            if let Ok(f) = Format::parse(&fmt) {
                let _ = f.check_model_limits();
            }
            let r = rate.parse::<f64>().unwrap_or(1000.0);
            let d = dt.parse::<f64>().ok().map(|d| d * 1e-3);
            let _ = Timing::new(r, 1.0, d);
        });
        match r {
            Err(p) => vec![Finding {
                target: "options",
                seed,
                what: format!("option parsing panicked: {p}"),
                input: input.into_bytes(),
                ext: "txt",
            }],
            Ok(()) => vec![],
        }
    });
}

// ---------------------------------------------------------------------------------------------
// the subprocess target

fn list(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn clear(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            std::fs::remove_dir_all(&p).unwrap();
        } else {
            std::fs::remove_file(&p).unwrap();
        }
    }
}

const TIMEOUT: Duration = Duration::from_secs(120);

/// Runs the binary in `work` (which must be empty) with `args`; checks the exit status, the
/// message and that a refusal wrote nothing. Returns what is wrong, if anything.
fn run_binary(tmp: &Path, args: &[OsString]) -> Option<String> {
    let work = tmp.join("work");
    let err_path = tmp.join("stderr.txt");
    let inputs_before = list(&tmp.join("in"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_mlp2rtl"))
        .args(args)
        .current_dir(&work)
        .env_remove("RUST_BACKTRACE")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .expect("the mlp2rtl binary runs");
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            clear(&work);
            return Some(format!("no answer within {} s", TIMEOUT.as_secs()));
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let stderr = String::from_utf8_lossy(&std::fs::read(&err_path).unwrap()).into_owned();
    let written = list(&work);
    let new_inputs: Vec<String> = list(&tmp.join("in"))
        .into_iter()
        .filter(|f| !inputs_before.contains(f))
        .collect();
    clear(&work);
    let code = status.code();
    let tail: String = stderr.chars().take(400).collect();
    if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
        return Some(format!("panicked ({status}): {tail}"));
    }
    if !new_inputs.is_empty() {
        return Some(format!("files written beside the inputs: {new_inputs:?}"));
    }
    match code {
        Some(0) => {
            accepted();
            None
        }
        Some(2) => {
            let first = stderr
                .lines()
                .find(|l| !l.starts_with("warning:") && !l.trim().is_empty());
            if !first.is_some_and(|l| l.starts_with("error:")) {
                return Some(format!("refusal without an `error:` line: {tail}"));
            }
            if !written.is_empty() {
                return Some(format!("refused but wrote {written:?}: {tail}"));
            }
            None
        }
        _ => Some(format!("exit status {status} (expected 0 or 2): {tail}")),
    }
}

fn os(s: &str) -> OsString {
    OsString::from(s)
}

/// An option value: mostly a mutated string, sometimes bytes that are not UTF-8.
fn option_value(rng: &mut Rng, base: &str) -> OsString {
    if rng.below(25) == 0 {
        let mut b = base.as_bytes().to_vec();
        b.push(0xff);
        return OsString::from_vec(b);
    }
    if rng.below(4) == 0 {
        return os(base);
    }
    // one argument holds at most 128 KiB (MAX_ARG_STRLEN) and no NUL
    let mut s = mutate_str(rng, base, OPTION_WORDS).replace('\u{0}', "");
    while s.len() > 100_000 {
        s.pop();
    }
    os(&s)
}

fn push_opt(rng: &mut Rng, args: &mut Vec<OsString>, name: &str, val: OsString) {
    if rng.below(4) == 0 {
        let mut s = os(&format!("{name}="));
        s.push(val);
        args.push(s);
    } else {
        args.push(os(name));
        args.push(val);
    }
}

fn subprocess(fz: &mut Fuzz, secs: f64) {
    let tmp = tempfile::tempdir().unwrap();
    let tmp = tmp.path();
    std::fs::create_dir(tmp.join("work")).unwrap();
    std::fs::create_dir(tmp.join("in")).unwrap();
    let (small, _) = model_seeds();
    let scenarios = scenario_seeds();
    let weights = float_weights_seed();
    let r = root();
    let tiny = r.join("models/small/tiny_2_2_1.json");
    let cartpole = r.join("models/cartpole.json");
    let tiny_fmt = Format::parse("Q8.4").unwrap();
    fz.run(4, "subprocess", secs, |seed, show| {
        let mut rng = Rng(seed);
        let inp = tmp.join("in");
        let mut args: Vec<OsString> = Vec::new();
        let (input, ext): (Vec<u8>, &'static str) = match rng.below(9) {
            // check / compile a mutated model
            0..=2 => {
                let base = if rng.below(3) == 0 {
                    random_model(rng.next(), 5, 8)
                } else {
                    rng.pick(&small).clone()
                };
                let m = mutate_json(&mut rng, &base, MODEL_WORDS);
                let p = inp.join("m.json");
                std::fs::write(&p, &m).unwrap();
                match rng.below(8) {
                    0 | 1 => {
                        args.push(p.into());
                        args.extend(["--target", "zynq7020", "-o", "out"].map(os));
                    }
                    2 | 3 => {
                        args.extend([os("estimate"), p.into(), os("--target"), os("zynq7020")])
                    }
                    4 => {
                        args.extend([os("export-hls4ml"), p.into(), os("-o"), os("out")]);
                    }
                    5 => {
                        let x = inp.join("x.csv");
                        // as many zeros as the model says it has inputs
                        let n = serde_json::from_slice::<Value>(&m)
                            .ok()
                            .and_then(|v| v["input"]["size"].as_u64())
                            .filter(|n| (1..=1000).contains(n))
                            .unwrap_or(1);
                        std::fs::write(&x, vec!["0"; n as usize].join(",") + "\n").unwrap();
                        args.extend([os("sim"), p.into(), os("--raw"), os("--input"), x.into()]);
                    }
                    _ => args.extend([os("check"), p.into()]),
                }
                if rng.below(2) == 0 {
                    args.push(os("--quantize-weights"));
                }
                (m, "json")
            }
            // sim / verify --input with a mutated CSV
            3 | 4 => {
                let raw = rng.below(3) == 0;
                let base = csv_base(&mut rng, 2, &tiny_fmt, raw);
                let c = mutate_csv(&mut rng, &base);
                let p = inp.join("x.csv");
                std::fs::write(&p, &c).unwrap();
                if rng.below(3) == 0 {
                    // verify refuses bad vectors before it compiles; the unknown target stops a
                    // good file before the RTL simulator would run
                    args.extend([os("verify"), tiny.clone().into(), os("--input"), p.into()]);
                    args.extend(["--target", "no-such-device"].map(os));
                } else {
                    args.extend([os("sim"), tiny.clone().into(), os("--input"), p.into()]);
                    if rng.below(3) == 0 {
                        args.extend(["-o", "y.csv"].map(os));
                    }
                    if rng.below(3) == 0 {
                        args.push(os("--quantize-inputs"));
                    }
                }
                if raw {
                    args.push(os("--raw"));
                }
                (c, "csv")
            }
            // closed-loop --scenario with a mutated scenario, the reference controller only
            5 => {
                let s = scenario_input(&mut rng, &scenarios);
                let p = inp.join("s.json");
                std::fs::write(&p, &s).unwrap();
                args.extend([
                    os("closed-loop"),
                    cartpole.clone().into(),
                    os("--scenario"),
                    p.into(),
                ]);
                args.extend(["--no-rtl", "--duration", "0.05", "-o", "out"].map(os));
                if rng.below(4) == 0 {
                    // and a mutated float-weights file (the scenario's mutation is kept as the
                    // input shown; the weights are reproduced from the seed)
                    let w = mutate_json(&mut rng, &weights, FLOAT_WORDS);
                    let wp = inp.join("w.json");
                    std::fs::write(&wp, &w).unwrap();
                    args.extend([os("--float-weights"), wp.into()]);
                }
                (s, "json")
            }
            // option strings of compile / estimate / sim --cycle / closed-loop
            _ => {
                let which = rng.below(5);
                match which {
                    4 => {
                        args.extend([os("explore"), tiny.clone().into()]);
                        if rng.below(2) == 0 {
                            args.extend(["--svg", "front.svg"].map(os));
                        }
                        if rng.below(2) == 0 {
                            args.push(os("--json"));
                        }
                    }
                    0 => args.extend([os("estimate"), tiny.clone().into()]),
                    1 => args.extend([tiny.clone().into(), os("-o"), os("out")]),
                    2 => {
                        let p = inp.join("x.csv");
                        std::fs::write(&p, "1.0,2.0\n-0.5,0.25\n").unwrap();
                        args.extend([
                            os("sim"),
                            tiny.clone().into(),
                            os("--cycle"),
                            os("--input"),
                            p.into(),
                        ]);
                    }
                    _ => {
                        args.extend([os("closed-loop"), cartpole.clone().into(), os("--no-rtl")]);
                        args.extend(["-o", "out"].map(os));
                        let rate = option_value(&mut rng, "1000");
                        push_opt(&mut rng, &mut args, "--rate-hz", rate);
                        if rng.below(2) == 0 {
                            let dt = option_value(&mut rng, "0.5");
                            push_opt(&mut rng, &mut args, "--dt-ms", dt);
                        }
                        // a long run is not an error but takes time: the duration stays short
                        let d = option_value(&mut rng, "0.05");
                        let short = d
                            .to_str()
                            .and_then(|s| s.trim().parse::<f64>().ok())
                            .is_some_and(|v| v.is_nan() || v <= 0.2);
                        push_opt(
                            &mut rng,
                            &mut args,
                            "--duration",
                            if short { d } else { os("0.05") },
                        );
                    }
                }
                if which != 3 || rng.below(2) == 0 {
                    let t = if rng.below(10) == 0 {
                        option_value(&mut rng, "zynq7020")
                    } else {
                        os(mlp2rtl::target::DEVICES
                            [rng.below(mlp2rtl::target::DEVICES.len() as u64) as usize]
                            .name)
                    };
                    push_opt(&mut rng, &mut args, "--target", t);
                }
                if which != 4 && rng.below(4) != 0 {
                    let b_base = *rng.pick::<&str>(BUDGETS);
                    let b = option_value(&mut rng, b_base);
                    push_opt(&mut rng, &mut args, "--budget", b);
                }
                if rng.below(2) == 0 {
                    let c_base = *rng.pick::<&str>(CLOCKS);
                    let c = option_value(&mut rng, c_base);
                    push_opt(&mut rng, &mut args, "--clock-mhz", c);
                }
                if which < 2 && rng.below(2) == 0 {
                    let i_base = *rng.pick::<&str>(&["none", "axi-lite", "axi-stream"]);
                    let i = option_value(&mut rng, i_base);
                    push_opt(&mut rng, &mut args, "--interface", i);
                }
                if which != 4 && rng.below(4) == 0 {
                    let o_base = *rng.pick::<&str>(&["latency", "area"]);
                    let o = option_value(&mut rng, o_base);
                    push_opt(&mut rng, &mut args, "--objective", o);
                }
                if which < 2 && rng.below(4) == 0 {
                    let b_base = *rng.pick::<&str>(&["verilog", "hls"]);
                    let b = option_value(&mut rng, b_base);
                    push_opt(&mut rng, &mut args, "--backend", b);
                }
                if which != 2 && which != 4 && rng.below(5) == 0 {
                    let l = option_value(&mut rng, "2000");
                    push_opt(&mut rng, &mut args, "--max-latency-ns", l);
                }
                let shown: Vec<String> = args
                    .iter()
                    .map(|a| a.to_string_lossy().into_owned())
                    .collect();
                (shown.join(" ").into_bytes(), "txt")
            }
        };
        if show {
            report(&format!("args: {args:?}\ninput: {}\n", excerpt(&input)));
        }
        match run_binary(tmp, &args) {
            None => vec![],
            Some(what) => {
                let shown: Vec<String> = args
                    .iter()
                    .map(|a| a.to_string_lossy().into_owned())
                    .collect();
                vec![Finding {
                    target: "subprocess",
                    seed,
                    what: format!("mlp2rtl {}: {what}", shown.join(" ")),
                    input,
                    ext,
                }]
            }
        }
    });
}

// ---------------------------------------------------------------------------------------------
// the tests

/// Address space of this test process (and of the binaries it starts) at most 6 GiB: an input
/// that makes the program allocate without bound ends in "memory allocation of N bytes failed"
/// (run again with MLP2RTL_FUZZ_TRACE to find it) instead of exhausting the machine.
fn limit_memory() {
    const LIMIT: libc::rlim_t = 6 << 30;
    // SAFETY: getrlimit/setrlimit on a local struct; lowering a limit is always allowed.
    unsafe {
        let mut r = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        if libc::getrlimit(libc::RLIMIT_AS, &mut r) == 0 && r.rlim_cur > LIMIT {
            r.rlim_cur = LIMIT;
            libc::setrlimit(libc::RLIMIT_AS, &r);
        }
    }
}

#[test]
fn fuzz_for_a_bounded_time() {
    limit_memory();
    let total = total_secs();
    let scratch = tempfile::tempdir().unwrap();
    let mut fz = Fuzz {
        findings: vec![],
        lines: vec![],
    };
    report(&format!(
        "fuzz: {total} s in all (MLP2RTL_FUZZ_SECS), base seed {} (MLP2RTL_FUZZ_SEED)\n",
        base_seed()
    ));
    {
        let _quiet = QuietPanics::install();
        model_in_process(&mut fz, total * 0.40);
        report(&format!(
            "fuzz model: {} of the models that loaded went through the compile pipeline\n",
            COMPILES.load(std::sync::atomic::Ordering::Relaxed)
        ));
        csv_in_process(&mut fz, total * 0.08);
        scenario_in_process(&mut fz, total * 0.07, scratch.path());
        options_in_process(&mut fz, total * 0.05);
    }
    subprocess(&mut fz, total * 0.40);
    if fz.findings.is_empty() {
        return;
    }
    if save_failures() {
        let dir = root().join("tests/fixtures/fuzz");
        std::fs::create_dir_all(&dir).unwrap();
        for f in &fz.findings {
            let p = dir.join(format!("found-{}-{}.{}", f.target, f.seed, f.ext));
            std::fs::write(&p, &f.input).unwrap();
            report(&format!("saved {}\n", p.display()));
        }
    }
    let mut msg = format!("{} failing input(s):\n", fz.findings.len());
    for f in fz.findings.iter().take(200) {
        msg.push_str(&format!(
            "- {} seed {} (MLP2RTL_FUZZ_REPLAY={}:{}): {}\n  input: {}\n",
            f.target,
            f.seed,
            f.target,
            f.seed,
            f.what.chars().take(600).collect::<String>(),
            excerpt(&f.input)
        ));
    }
    if fz.findings.len() > 200 {
        msg.push_str(&format!("… and {} more\n", fz.findings.len() - 200));
    }
    panic!("{msg}");
}

/// The regressions: every input of tests/fixtures/fuzz/ (each once made the program panic) is
/// refused cleanly or accepted, in process and through the binary. `*.json` is a model
/// (`scenario-*.json` a closed-loop scenario), `*.csv` vectors for models/small/tiny_2_2_1.json
/// (2 × Q8.4), `*.txt` a command line, one argument a line, with `$TINY` and `$CARTPOLE` standing
/// for those models and `$DIR` for the fixture folder.
#[test]
fn fuzz_fixtures_are_refused_cleanly() {
    let r = root();
    let dir = r.join("tests/fixtures/fuzz");
    let tiny = r.join("models/small/tiny_2_2_1.json");
    let cartpole = r.join("models/cartpole.json");
    let tmp = tempfile::tempdir().unwrap();
    let tmp = tmp.path();
    std::fs::create_dir(tmp.join("work")).unwrap();
    std::fs::create_dir(tmp.join("in")).unwrap();
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(&dir)
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    files.sort();
    let mut failures = Vec::new();
    let mut n = 0;
    for p in &files {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let bytes = std::fs::read(p).unwrap();
        let ext = p.extension().map(|e| e.to_string_lossy().into_owned());
        let (in_process, args): (Option<String>, Vec<OsString>) = match ext.as_deref() {
            Some("json") if name.starts_with("scenario-") => {
                let _q = QuietPanics::install();
                let w = match guarded(|| Scenario::load(p, &Params::default())) {
                    Err(e) => Some(format!("Scenario::load panicked: {e}")),
                    _ => None,
                };
                let mut a = vec![os("closed-loop"), cartpole.clone().into(), os("--scenario")];
                a.push(p.clone().into());
                a.extend(["--no-rtl", "--duration", "0.05", "-o", "out"].map(os));
                (w, a)
            }
            Some("json") => {
                let w = {
                    let _q = QuietPanics::install();
                    model_case_in_process(&bytes, 0, true)
                };
                // estimate: the model is loaded and, when it loads, compiled
                let a = vec![
                    os("estimate"),
                    p.clone().into(),
                    os("--target"),
                    os("zynq7020"),
                ];
                (w, a)
            }
            Some("csv") => {
                let fmt = Format::parse("Q8.4").unwrap();
                let text = String::from_utf8_lossy(&bytes);
                let _q = QuietPanics::install();
                let mut w = None;
                for raw in [false, true] {
                    for quantize in [false, true] {
                        let o = CsvOptions { raw, quantize };
                        if let Err(e) = guarded(|| parse_csv(&text, "x.csv", 2, &fmt, None, o)) {
                            w = Some(format!("parse_csv ({o:?}) panicked: {e}"));
                        }
                    }
                }
                let mut a = vec![os("sim"), tiny.clone().into(), os("--input")];
                a.push(p.clone().into());
                (w, a)
            }
            Some("txt") => {
                let text = String::from_utf8_lossy(&bytes);
                let a = text
                    .lines()
                    .map(|l| {
                        os(&l
                            .replace("$TINY", &tiny.display().to_string())
                            .replace("$CARTPOLE", &cartpole.display().to_string())
                            .replace("$DIR", &dir.display().to_string()))
                    })
                    .collect();
                (None, a)
            }
            _ => continue,
        };
        n += 1;
        if let Some(w) = in_process {
            failures.push(format!("{name}: {w}"));
        }
        if let Some(w) = run_binary(tmp, &args) {
            failures.push(format!("{name}: {w}"));
        }
    }
    report(&format!(
        "fuzz fixtures: {n} inputs of tests/fixtures/fuzz/, {} failures\n",
        failures.len()
    ));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A number spelt with a million digits (in a CSV and as a weight) is refused at once: the
/// length check comes before any arithmetic on the digits, which took minutes (the text was
/// parsed and its trailing zeros divided out one by one first).
#[test]
fn numbers_with_a_million_digits_are_refused_at_once() {
    let fmt = Format::parse("Q8.4").unwrap();
    for big in [
        format!("1{}", "0".repeat(1 << 20)),
        format!("0.{}1", "0".repeat(1 << 20)),
    ] {
        let t = Instant::now();
        let e = parse_csv(
            &format!("{big},1\n"),
            "x.csv",
            2,
            &fmt,
            None,
            CsvOptions::default(),
        )
        .unwrap_err();
        assert!(
            e.message.starts_with("x.csv: line 1, value 1: `") && e.message.len() < 300,
            "{}",
            e.message
        );
        let raw = CsvOptions {
            raw: true,
            quantize: false,
        };
        let e = parse_csv(&format!("{big},1\n"), "x.csv", 2, &fmt, None, raw).unwrap_err();
        assert!(e.message.len() < 300, "{}", e.message);
        let tiny = std::fs::read_to_string(root().join("models/small/tiny_2_2_1.json")).unwrap();
        let m = tiny.replacen("0.5", &big, 1);
        let e = mlp2rtl::model::load_str(&m, MODEL_SRC, &LoadOptions::default()).unwrap_err();
        assert!(
            e.message.contains(MODEL_SRC) && e.message.len() < 600,
            "{}",
            e.message.chars().take(600).collect::<String>()
        );
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "{:.1} s for a number of {} digits",
            t.elapsed().as_secs_f64(),
            big.len()
        );
    }
}
