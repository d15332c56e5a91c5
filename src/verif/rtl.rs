//! The RTL side: testbenches (C++ for Verilator, Verilog for Icarus), their builds (cached by a
//! hash of everything that goes into them), the stimulus files and the result files.

use super::schedule::{CTL_ACCEPT, CTL_INDEX, CTL_RST, CTL_VALID, Schedule};
use super::stimulus::VectorSet;
use crate::emit::verilog::VerilogFile;
use crate::error::{Error, ErrorKind, Result};
use crate::hw::Datapath;
use sha2::{Digest, Sha256};
use std::io::{BufRead, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const TB_CPP: &str = include_str!("../../verif/tb.cpp.tera");
const TB_ICARUS: &str = include_str!("../../verif/tb_icarus.v.tera");

/// Verilator options for the design (the RTL is linted with -Wall; warnings stay fatal).
/// The build is `verilator --cc --exe` then `make` (what `--build` does), so that Verilator's
/// runtime objects can be compiled once and shared by every design (see `runtime_dir`).
pub(crate) const VERILATOR_FLAGS: &[&str] = &[
    "--cc",
    "--exe",
    "-O3",
    "-Wall",
    "--x-assign",
    "fast",
    "--x-initial",
    "unique",
    "--output-split",
    "20000",
    "--output-split-cfuncs",
    "20000",
    "--prefix",
    "Vdut",
];
/// make variables: the model's per-cycle code and the testbench at -O1, which simulates as fast
/// as -O2 here (f1tenth, II = 1: 6.5 µs per cycle either way) and compiles in half the time
/// (23 s instead of 50 s); the initialisation code at -O0 (its huge straight-line functions take
/// gcc minutes at -O1 and run once).
pub(crate) const MAKE_VARS: &[&str] = &["OPT_FAST=-O1", "OPT_SLOW=-O0", "OPT_GLOBAL=-O1"];
/// Parallel compile jobs.
pub(crate) const MAKE_JOBS: &str = "2";

pub fn tool_error(msg: impl Into<String>) -> Error {
    Error::new(ErrorKind::Tool, msg)
}

fn io_err(p: &Path, e: std::io::Error) -> Error {
    Error::io(p, e)
}

/// An executable: `$var` if set, else the first `name` on PATH.
pub fn find_tool(name: &str, var: &str) -> Option<PathBuf> {
    if let Some(v) = std::env::var_os(var) {
        let p = PathBuf::from(v);
        if p.is_file() {
            return Some(p);
        }
        return None;
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

pub fn find_verilator() -> Result<PathBuf> {
    match find_tool("verilator", "VERILATOR") {
        Some(p) => Ok(p),
        None => Err(tool_error(match std::env::var_os("VERILATOR") {
            Some(v) => format!(
                "Verilator not found: $VERILATOR is set to `{}`, which is not a file; install Verilator 5 (`apt-get install verilator`) or point $VERILATOR at the `verilator` program",
                PathBuf::from(v).display()
            ),
            None => "Verilator not found on PATH (nor in $VERILATOR): install Verilator 5 with `apt-get install verilator`, or set $VERILATOR to the `verilator` program".to_string(),
        })),
    }
}

pub fn find_iverilog() -> Result<PathBuf> {
    find_tool("iverilog", "IVERILOG").ok_or_else(|| {
        tool_error(
            "Icarus Verilog not found on PATH (nor in $IVERILOG): install it with `apt-get install iverilog`, or set $IVERILOG to the `iverilog` program",
        )
    })
}

fn vvp_for(iverilog: &Path) -> PathBuf {
    let beside = iverilog.with_file_name("vvp");
    if beside.is_file() {
        beside
    } else {
        find_tool("vvp", "VVP").unwrap_or(beside)
    }
}

pub(crate) fn hash_hex(parts: &[&[u8]]) -> String {
    let mut h = Sha256::new();
    for p in parts {
        h.update((p.len() as u64).to_le_bytes());
        h.update(p);
    }
    h.finalize()
        .iter()
        .take(10)
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn words(bits: u32) -> usize {
    (bits as usize).div_ceil(32).max(1)
}

/// The port shapes every C++ harness template reads: name, element counts and widths, packed bits
/// and 32-bit words of in_data / out_data, the outputs' signedness.
pub fn port_context(dp: &Datapath) -> tera::Context {
    let in_bits = dp.n_in as u32 * dp.in_fmt.bits;
    let out_bits = dp.n_out as u32 * dp.out_fmt.bits;
    let mut ctx = tera::Context::new();
    ctx.insert("name", &dp.name);
    ctx.insert("n_in", &dp.n_in);
    ctx.insert("w_in", &dp.in_fmt.bits);
    ctx.insert("in_bits", &in_bits);
    ctx.insert("out_bits", &out_bits);
    ctx.insert("in_words", &words(in_bits));
    ctx.insert("out_words", &words(out_bits));
    ctx.insert("n_out", &dp.n_out);
    ctx.insert("w_out", &dp.out_fmt.bits);
    ctx.insert(
        "out_signed",
        if dp.out_fmt.signed { "true" } else { "false" },
    );
    ctx
}

/// The C++ testbench for this datapath.
pub fn tb_cpp(dp: &Datapath) -> String {
    let mut ctx = port_context(dp);
    ctx.insert("rand_seed", &12345);
    crate::emit::render("tb.cpp", TB_CPP, &ctx)
}

#[derive(serde::Serialize)]
pub struct IcarusProbe {
    pub cycle: u64,
    pub layer: usize,
    pub elem: usize,
    pub signal: String,
}

/// The Icarus testbench; `probes` adds prints of internal signals.
pub fn tb_icarus(dp: &Datapath, probes: &[IcarusProbe]) -> String {
    let in_bits = dp.n_in as u32 * dp.in_fmt.bits;
    let out_bits = dp.n_out as u32 * dp.out_fmt.bits;
    let w = dp.out_fmt.bits;
    let elems: Vec<String> = (0..dp.n_out as u32)
        .map(|e| {
            let s = format!("out_data[{}:{}]", e * w + w - 1, e * w);
            if dp.out_fmt.signed {
                format!("$signed({s})")
            } else {
                s
            }
        })
        .collect();
    let mut ctx = tera::Context::new();
    ctx.insert("name", &dp.name);
    ctx.insert("in_bits", &in_bits);
    ctx.insert("out_bits", &out_bits);
    ctx.insert("out_elems", &elems);
    ctx.insert("probes", probes);
    crate::emit::render("tb_icarus.v", TB_ICARUS, &ctx)
}

/// Packs a vector of codes into 32-bit words, element 0 in the low bits.
pub fn pack(x: &[i128], bits: u32, out: &mut [u32]) {
    out.iter_mut().for_each(|w| *w = 0);
    let m = crate::quant::mask(bits);
    for (e, &c) in x.iter().enumerate() {
        let v = (c as u128) & m;
        let pos = e * bits as usize;
        let (wi, sh) = (pos / 32, (pos % 32) as u32);
        // bits ≤ 64, so the value spans at most 3 words
        let lo = v << sh;
        for t in 0..3 {
            if wi + t < out.len() {
                out[wi + t] |= (lo >> (32 * t)) as u32;
            }
        }
    }
}

/// Writes the binary stimulus of the Verilator testbench.
pub fn write_stimulus_bin(
    path: &Path,
    dp: &Datapath,
    set: &VectorSet,
    sched: &Schedule,
) -> Result<()> {
    let f = std::fs::File::create(path).map_err(|e| io_err(path, e))?;
    let mut w = BufWriter::with_capacity(1 << 20, f);
    let bits = dp.in_fmt.bits;
    let nw = words(dp.n_in as u32 * bits);
    let mut buf = vec![0u32; nw];
    let mut x = vec![0i128; dp.n_in];
    let mut bytes: Vec<u8> = Vec::with_capacity(nw * 4);
    let res: std::io::Result<()> = (|| {
        w.write_all(b"MLPSTIM1")?;
        w.write_all(&(nw as u32).to_le_bytes())?;
        w.write_all(&0u32.to_le_bytes())?;
        w.write_all(&(set.len() as u64).to_le_bytes())?;
        w.write_all(&sched.cycles().to_le_bytes())?;
        for k in 0..set.len() {
            set.fill(k, &mut x);
            pack(&x, bits, &mut buf);
            bytes.clear();
            for v in &buf {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
            w.write_all(&bytes)?;
        }
        let mut cb: Vec<u8> = Vec::with_capacity(4 * 4096);
        for ch in sched.ctl.chunks(4096) {
            cb.clear();
            for v in ch {
                cb.extend_from_slice(&v.to_le_bytes());
            }
            w.write_all(&cb)?;
        }
        w.flush()
    })();
    res.map_err(|e| io_err(path, e))
}

/// Writes the text stimulus of the Icarus testbench.
pub fn write_stimulus_hex(path: &Path, dp: &Datapath, set: &VectorSet, ctl: &[u32]) -> Result<()> {
    let f = std::fs::File::create(path).map_err(|e| io_err(path, e))?;
    let mut w = BufWriter::with_capacity(1 << 20, f);
    let bits = dp.in_fmt.bits;
    let total = dp.n_in as u32 * bits;
    let nw = words(total);
    let digits = (total as usize).div_ceil(4);
    let mut buf = vec![0u32; nw];
    let mut x = vec![0i128; dp.n_in];
    let mut line = String::new();
    let mut cur: Option<u32> = None;
    let mut hex = "0".repeat(digits);
    let res: std::io::Result<()> = (|| {
        for &c in ctl {
            let flags = ((c & CTL_RST != 0) as u32) << 2
                | ((c & CTL_VALID != 0) as u32) << 1
                | (c & CTL_ACCEPT != 0) as u32;
            let want = if c & CTL_VALID != 0 {
                Some(c & CTL_INDEX)
            } else {
                None
            };
            if want != cur {
                match want {
                    Some(k) => {
                        set.fill(k as usize, &mut x);
                        pack(&x, bits, &mut buf);
                        hex = words_hex(&buf, digits);
                    }
                    None => hex = "0".repeat(digits),
                }
                cur = want;
            }
            line.clear();
            line.push_str(&format!("{flags:x} {hex}\n"));
            w.write_all(line.as_bytes())?;
        }
        w.flush()
    })();
    res.map_err(|e| io_err(path, e))
}

fn words_hex(buf: &[u32], digits: usize) -> String {
    let mut s = String::with_capacity(buf.len() * 8);
    for w in buf.iter().rev() {
        s.push_str(&format!("{w:08x}"));
    }
    s[s.len() - digits..].to_string()
}

/// One line of a result file.
#[derive(Default)]
pub struct RtlRun {
    pub cycles: Vec<u64>,
    /// n_out codes per output (None: the simulator printed an unknown value, x or z).
    pub data: Vec<Option<i128>>,
    pub ready_errors: Vec<(u64, bool)>,
    /// Cycles where out_valid was unknown (Icarus only).
    pub unknown_valid: Vec<u64>,
    pub end: Option<u64>,
    pub build_seconds: f64,
    pub run_seconds: f64,
    pub cached: bool,
}

pub fn parse_results(text: &str, n_out: usize, into: &mut RtlRun) -> Result<()> {
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f.first() {
            None => continue,
            Some(&"R") if f.len() == 3 => {
                let c = f[1].parse::<u64>().ok();
                let v = f[2] == "1";
                if let Some(c) = c {
                    into.ready_errors.push((c, v));
                }
            }
            Some(&"X") if f.len() == 2 => {
                if let Ok(c) = f[1].parse::<u64>() {
                    into.unknown_valid.push(c);
                }
            }
            Some(&"E") if f.len() == 2 => into.end = f[1].parse().ok(),
            Some(&"L") => {}
            Some(c) if f.len() == n_out + 1 => {
                let Ok(c) = c.parse::<u64>() else {
                    return Err(tool_error(format!("testbench output: bad line `{line}`")));
                };
                into.cycles.push(c);
                into.data
                    .extend(f[1..].iter().map(|v| v.parse::<i128>().ok()));
            }
            _ => return Err(tool_error(format!("testbench output: bad line `{line}`"))),
        }
    }
    Ok(())
}

fn tail(s: &[u8], lines: usize) -> String {
    let t = String::from_utf8_lossy(s);
    let v: Vec<&str> = t.lines().collect();
    v[v.len().saturating_sub(lines)..].join("\n")
}

/// What to do when Verilator fails.
pub(crate) const VERILATOR_HINT: &str = "what to do: a lint or syntax error in the generated RTL is a bug of mlp2rtl (please report it with the model); a crash or a missing file points at the Verilator installation: `verilator --version` should print Verilator 5 (`apt-get install verilator`, or set $VERILATOR)";
/// What to do when the C++ build of a Verilated model fails.
pub(crate) const CXX_HINT: &str = "what to do: this step runs `make` and the C++ compiler `g++` that Verilator's makefiles name; check that `make --version` and `g++ --version` work (`apt-get install make g++`)";
/// What to do when Icarus Verilog fails.
pub(crate) const ICARUS_HINT: &str = "what to do: check the Icarus installation (`iverilog -V` should print version 11 or later; `apt-get install iverilog`), or verify with Verilator (the default)";

/// `e` with a line saying what to do.
pub(crate) fn with_hint(mut e: Error, hint: &str) -> Error {
    e.message.push_str(&format!("\n{hint}"));
    e
}

pub(crate) fn run_capture(cmd: &mut Command, what: &str) -> Result<std::process::Output> {
    let out = crate::interrupt::output(cmd)
        .map_err(|e| tool_error(format!("{what}: cannot run {:?}: {e}", cmd.get_program())))?;
    if !out.status.success() {
        let mut msg = format!("{what} failed ({})", out.status);
        let e = tail(&out.stderr, 40);
        let o = tail(&out.stdout, 20);
        if !e.is_empty() {
            msg.push_str(&format!(":\n{e}"));
        }
        if !o.is_empty() {
            msg.push_str(&format!("\n{o}"));
        }
        return Err(tool_error(msg));
    }
    Ok(out)
}

static UNIQUE: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// A directory name unique to this process and call.
pub fn unique_name(prefix: &str) -> String {
    let n = UNIQUE.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    format!("{prefix}-{}-{n}-{t:x}", std::process::id())
}

fn write_sources(dir: &Path, files: &[VerilogFile]) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let mut v = Vec::new();
    for f in files {
        let p = dir.join(&f.name);
        std::fs::write(&p, &f.text).map_err(|e| io_err(&p, e))?;
        v.push(p);
    }
    Ok(v)
}

/// Moves a finished build directory into its cache slot (another process may have won the race:
/// then its copy is used).
pub(crate) fn publish(tmp: &Path, fin: &Path) -> Result<()> {
    // a damaged entry in the slot is removed by `sealed`, then the slot is free
    let attempt = std::fs::rename(tmp, fin);
    let attempt = match attempt {
        Err(_) if !sealed(fin) => std::fs::rename(tmp, fin),
        a => a,
    };
    match attempt {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_dir_all(tmp);
            if sealed(fin) {
                Ok(())
            } else {
                Err(io_err(fin, e))
            }
        }
    }
}

/// Verilator configuration: modules other than the top (the ROMs) are kept as modules of their
/// own instead of being inlined into every instance, so a table's contents are initialised by one
/// C++ function shared by all its lanes (inlined, 64 lanes of a 1024-entry table make a 65536-line
/// initialisation function that takes the C++ compiler minutes).
fn build_config(dp: &Datapath, files: &[VerilogFile]) -> String {
    let mut s = String::from("`verilator_config\n");
    for f in files {
        for line in f.text.lines() {
            if let Some(rest) = line.trim_start().strip_prefix("module ") {
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                // the adder modules are small and instantiated many times: inlined
                if !name.is_empty()
                    && name != dp.name
                    && name != format!("{}_add", dp.name)
                    && name != format!("{}_add3", dp.name)
                {
                    s.push_str(&format!("no_inline -module \"{name}\"\n"));
                }
            }
        }
    }
    s
}

/// Reads a `NAME += \\` list (one entry a line) of Verilator's Vdut_classes.mk.
fn mk_list(text: &str, var: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut on = false;
    for line in text.lines() {
        let t = line.trim();
        if !on {
            on = t.starts_with(var) && t[var.len()..].trim_start().starts_with("+=");
            continue;
        }
        let more = t.ends_with('\\');
        let name = t.trim_end_matches('\\').trim();
        if !name.is_empty() {
            out.push(name.to_string());
        }
        if !more {
            on = false;
        }
    }
    out
}

/// Groups Verilator's generated C++ files into a few translation units (what its single-file
/// `__ALL` build does, but in up to MAKE_JOBS parallel bundles of the per-cycle code plus one of
/// the initialisation code, each at its own optimisation level). Every file compiled on its own
/// re-parses verilated.h (about a second each): a design with 30 ROM modules makes 100 files.
/// Returns the make variables that name the bundles (none if the class list cannot be read).
pub(crate) fn bundle_sources(obj: &Path) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(obj.join("Vdut_classes.mk")) else {
        return vec![];
    };
    let list = |a: &str, b: &str| {
        let mut v = mk_list(&text, a);
        v.extend(mk_list(&text, b));
        v
    };
    let fast = list("VM_CLASSES_FAST", "VM_SUPPORT_FAST");
    let slow = list("VM_CLASSES_SLOW", "VM_SUPPORT_SLOW");
    let size = |n: &String| {
        std::fs::metadata(obj.join(format!("{n}.cpp")))
            .map(|m| m.len())
            .unwrap_or(0)
    };
    if fast.is_empty() || fast.iter().chain(&slow).any(|n| size(n) == 0) {
        return vec![];
    }
    let total: u64 = fast.iter().map(size).sum();
    let jobs: usize = MAKE_JOBS.parse().unwrap_or(1);
    let nb = (total.div_ceil(1 << 20) as usize).clamp(1, jobs.max(1));
    // largest first, each into the lightest bundle
    let mut sorted = fast.clone();
    sorted.sort_by_key(|n| std::cmp::Reverse(size(n)));
    let mut bundles: Vec<(u64, Vec<String>)> = vec![(0, vec![]); nb];
    for n in sorted {
        let b = bundles.iter_mut().min_by_key(|b| b.0).expect("one bundle");
        b.0 += size(&n);
        b.1.push(n);
    }
    let write = |name: &str, files: &[String]| -> bool {
        let mut t = String::from(
            "// Generated by mlp2rtl verify: Verilator output files compiled together\n#define VL_INCLUDE_OPT include\n",
        );
        for f in files {
            t.push_str(&format!("#include \"{f}.cpp\"\n"));
        }
        std::fs::write(obj.join(format!("{name}.cpp")), t).is_ok()
    };
    let mut fast_names = Vec::new();
    for (i, b) in bundles.iter().enumerate() {
        let name = format!("Vdut__mlp2rtl_fast{i}");
        if !write(&name, &b.1) {
            return vec![];
        }
        fast_names.push(name);
    }
    let mut slow_names = Vec::new();
    if !slow.is_empty() {
        let name = "Vdut__mlp2rtl_slow".to_string();
        if !write(&name, &slow) {
            return vec![];
        }
        slow_names.push(name);
    }
    vec![
        format!("VM_FAST={}", fast_names.join(" ")),
        format!("VM_SLOW={}", slow_names.join(" ")),
    ]
}

/// The seal of a build folder: a line `path size digest` for every file in it but the seal
/// itself (the file `ok`), in path order.
fn seal_text(dir: &Path) -> Option<String> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<(String, PathBuf)>) -> std::io::Result<()> {
        for e in std::fs::read_dir(dir)? {
            let e = e?;
            let p = e.path();
            let t = e.file_type()?;
            if t.is_dir() {
                walk(root, &p, out)?;
            } else if p != root.join("ok") {
                let rel = p.strip_prefix(root).unwrap_or(&p).display().to_string();
                out.push((rel, p));
            }
        }
        Ok(())
    }
    let mut files = Vec::new();
    walk(dir, dir, &mut files).ok()?;
    files.sort();
    let mut text = String::new();
    for (rel, p) in files {
        let data = std::fs::read(&p).ok()?;
        text.push_str(&format!("{rel} {} {}\n", data.len(), hash_hex(&[&data])));
    }
    Some(text)
}

/// Seals a finished build folder before it is published: its seal names every file with its
/// size and digest (see [`sealed`]).
pub(crate) fn seal(dir: &Path) -> Result<()> {
    let text = seal_text(dir).ok_or_else(|| {
        tool_error(format!(
            "{}: cannot read the finished build to seal it",
            dir.display()
        ))
    })?;
    crate::output::write_file(&dir.join("ok"), text.as_bytes())
}

/// Whether the cached build `dir` is whole: it has a seal and its files still match it. A
/// build that does not (truncated, edited, half-deleted) is removed, so the caller rebuilds it.
/// A build that is used has its seal's time set to now (the cache keeps the most recently used).
pub(crate) fn sealed(dir: &Path) -> bool {
    let okp = dir.join("ok");
    let Ok(want) = std::fs::read_to_string(&okp) else {
        if dir.exists() {
            let _ = std::fs::remove_dir_all(dir);
        }
        return false;
    };
    if want.is_empty() || seal_text(dir).as_deref() != Some(want.as_str()) {
        let _ = std::fs::remove_dir_all(dir);
        return false;
    }
    if let Ok(f) = std::fs::File::options().append(true).open(&okp) {
        let _ = f.set_modified(std::time::SystemTime::now());
    }
    true
}

/// Where Verilator's runtime objects (verilated.o, ...) compiled with our flags are kept.
pub(crate) fn runtime_dir(cache_dir: &Path, version: &str) -> PathBuf {
    let flags = MAKE_VARS.join(" ");
    let key = hash_hex(&[b"runtime", version.as_bytes(), flags.as_bytes()]);
    cache_dir.join(format!("verilator-runtime-{key}"))
}

/// Copies the runtime objects `verilated*.o` from one directory to another.
pub(crate) fn copy_objects(from: &Path, to: &Path) -> Result<()> {
    let rd = std::fs::read_dir(from).map_err(|e| io_err(from, e))?;
    for e in rd.flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        if n.starts_with("verilated") && n.ends_with(".o") {
            let d = to.join(&n);
            std::fs::copy(e.path(), &d).map_err(|e| io_err(&d, e))?;
        }
    }
    Ok(())
}

/// Verilator version text (part of the cache key).
pub(crate) fn tool_version(p: &Path) -> String {
    Command::new(p)
        .arg("--version")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

/// Builds (or finds in the cache) the Verilator simulation; returns (executable, cached).
pub fn build_verilator(
    dp: &Datapath,
    files: &[VerilogFile],
    cache_dir: &Path,
) -> Result<(PathBuf, bool)> {
    build_verilator_with(dp, files, cache_dir, &tb_cpp(dp))
}

/// Builds (or finds in the cache) the design with the C++ testbench `tb`; returns (executable,
/// cached). The cache key covers the testbench text, so each testbench has its own build.
pub fn build_verilator_with(
    dp: &Datapath,
    files: &[VerilogFile],
    cache_dir: &Path,
    tb: &str,
) -> Result<(PathBuf, bool)> {
    let verilator = find_verilator()?;
    let version = tool_version(&verilator);
    let mut parts: Vec<&[u8]> = vec![b"verilator", version.as_bytes(), tb.as_bytes()];
    let flags = format!(
        "{} {} -j{MAKE_JOBS}",
        VERILATOR_FLAGS.join(" "),
        MAKE_VARS.join(" ")
    );
    parts.push(flags.as_bytes());
    for f in files {
        parts.push(f.name.as_bytes());
        parts.push(f.text.as_bytes());
    }
    let key = hash_hex(&parts);
    let fin = cache_dir.join(format!("verilator-{}-{key}", dp.name));
    let exe = fin.join("obj").join("sim");
    if sealed(&fin) && exe.is_file() {
        return Ok((exe, true));
    }
    std::fs::create_dir_all(cache_dir).map_err(|e| io_err(cache_dir, e))?;
    let tmp = cache_dir.join(unique_name(&format!(".build-{}", dp.name)));
    let _unfinished = crate::interrupt::temp(&tmp);
    let srcs = write_sources(&tmp.join("rtl"), files)?;
    let tbp = tmp.join("tb.cpp");
    std::fs::write(&tbp, tb).map_err(|e| io_err(&tbp, e))?;
    let vlt = tmp.join("build.vlt");
    std::fs::write(&vlt, build_config(dp, files)).map_err(|e| io_err(&vlt, e))?;
    let obj = tmp.join("obj");
    let mut cmd = Command::new(&verilator);
    cmd.args(VERILATOR_FLAGS)
        .arg("--top-module")
        .arg(&dp.name)
        .arg("--Mdir")
        .arg(&obj)
        .arg("-o")
        .arg("sim")
        .arg(&vlt)
        .args(&srcs)
        .arg(&tbp)
        .stdin(Stdio::null());
    let r = run_capture(
        &mut cmd,
        "Verilator (lint -Wall and C++ generation) of the generated RTL",
    )
    .map_err(|e| with_hint(e, VERILATOR_HINT))
    .and_then(|_| {
        make_model(
            cache_dir,
            &version,
            &obj,
            "C++ build of the Verilator model",
        )
    });
    if let Err(e) = r {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    strip_objects(&tmp.join("obj"));
    if let Err(e) = seal(&tmp) {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    publish(&tmp, &fin)?;
    evict(cache_dir);
    Ok((exe, false))
}

/// Compiles the Verilated model in `obj` with make, reusing the Verilator runtime objects cached
/// for this Verilator `version` (and caching them after the first build).
pub(crate) fn make_model(cache_dir: &Path, version: &str, obj: &Path, what: &str) -> Result<()> {
    let rt = runtime_dir(cache_dir, version);
    let have_rt = sealed(&rt);
    if have_rt {
        // copied after generation, so make finds them newer than Vdut.mk
        copy_objects(&rt, obj)?;
    }
    let mut mk = Command::new("make");
    mk.arg("-s")
        .arg("-C")
        .arg(obj)
        .arg("-f")
        .arg("Vdut.mk")
        .arg("-j")
        .arg(MAKE_JOBS)
        .args(MAKE_VARS)
        .args(bundle_sources(obj))
        .stdin(Stdio::null());
    run_capture(&mut mk, what).map_err(|e| with_hint(e, CXX_HINT))?;
    if !have_rt {
        let t = cache_dir.join(unique_name(".runtime"));
        let _guard = crate::interrupt::temp(&t);
        if std::fs::create_dir_all(&t).is_ok() && copy_objects(obj, &t).is_ok() && seal(&t).is_ok()
        {
            let _ = publish(&t, &rt);
        } else {
            let _ = std::fs::remove_dir_all(&t);
        }
    }
    Ok(())
}

/// Removes every file of a build folder but the executable `sim` (all a cached build needs).
pub(crate) fn strip_objects(obj: &Path) {
    if let Ok(rd) = std::fs::read_dir(obj) {
        for e in rd.flatten() {
            let p = e.path();
            if p.file_name().map(|n| n != "sim").unwrap_or(false) && p.is_file() {
                let _ = std::fs::remove_file(p);
            }
        }
    }
}

/// Builds kept in the cache: the most recently used ones.
pub const CACHE_KEEP: usize = 24;

/// Removes all but the `CACHE_KEEP` most recently used design builds (and stale temporaries).
pub(crate) fn evict(cache_dir: &Path) {
    let Ok(rd) = std::fs::read_dir(cache_dir) else {
        return;
    };
    let mut builds: Vec<(std::time::SystemTime, PathBuf)> = Vec::new();
    let day = std::time::Duration::from_secs(24 * 3600);
    for e in rd.flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        let p = e.path();
        if n.starts_with("verilator-") && !n.starts_with("verilator-runtime-") {
            let t = std::fs::metadata(p.join("ok"))
                .and_then(|m| m.modified())
                .unwrap_or(std::time::UNIX_EPOCH);
            builds.push((t, p));
        } else if n.starts_with(".build-")
            || n.starts_with(".runtime-")
            || n.starts_with("run-")
            || n.starts_with("probe-")
        {
            // left over by a process that was killed: remove once a day old
            let old = std::fs::metadata(&p)
                .and_then(|m| m.modified())
                .map(|t| t.elapsed().map(|d| d > day).unwrap_or(false))
                .unwrap_or(false);
            if old {
                let _ = std::fs::remove_dir_all(&p);
            }
        }
    }
    builds.sort_by_key(|b| std::cmp::Reverse(b.0));
    for (_, p) in builds.into_iter().skip(CACHE_KEEP) {
        let _ = std::fs::remove_dir_all(p);
    }
}

/// Runs the Verilator simulation: one process per part of the stream (`parts`, consecutive
/// cycle ranges that each open with a reset cycle, together the whole stream), concurrently;
/// `progress(cycles)` is called as they go with the cycles simulated so far. The results are in
/// stream order.
pub fn run_verilator(
    exe: &Path,
    stim: &Path,
    out: &Path,
    n_out: usize,
    parts: &[std::ops::Range<u64>],
    mut progress: impl FnMut(u64),
) -> Result<RtlRun> {
    use std::sync::atomic::{AtomicU64, Ordering};
    let outs: Vec<PathBuf> = (0..parts.len())
        .map(|k| {
            let mut name = out.as_os_str().to_owned();
            name.push(format!(".{k}"));
            PathBuf::from(name)
        })
        .collect();
    let mut children = Vec::new();
    for (part, o) in parts.iter().zip(&outs) {
        let child = crate::interrupt::spawn(
            Command::new(exe)
                .arg(stim)
                .arg(o)
                .arg(part.start.to_string())
                .arg(part.end.to_string())
                .stdin(Stdio::null())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped()),
        );
        match child {
            Ok(c) => children.push(c),
            Err(e) => {
                for mut c in children {
                    let _ = c.kill();
                    let _ = c.wait();
                }
                return Err(tool_error(format!(
                    "cannot run the testbench {}: {e}",
                    exe.display()
                )));
            }
        }
    }
    let done: Vec<AtomicU64> = parts.iter().map(|_| AtomicU64::new(0)).collect();
    let statuses = std::thread::scope(|s| {
        let mut handles = Vec::new();
        for (k, child) in children.iter_mut().enumerate() {
            let stdout = child.stdout.take().expect("piped");
            let stderr = child.stderr.take().expect("piped");
            let done = &done[k];
            let err_h = s.spawn(move || {
                let mut v = Vec::new();
                let mut r = std::io::BufReader::new(stderr);
                let _ = std::io::Read::read_to_end(&mut r, &mut v);
                v
            });
            let out_h = s.spawn(move || {
                for line in std::io::BufReader::new(stdout)
                    .lines()
                    .map_while(|l| l.ok())
                {
                    if let Some(c) = line.strip_prefix("P ").and_then(|c| c.trim().parse().ok()) {
                        done.store(c, Ordering::Relaxed);
                    }
                }
            });
            handles.push((err_h, out_h));
        }
        while !handles.iter().all(|(_, o)| o.is_finished()) {
            progress(done.iter().map(|d| d.load(Ordering::Relaxed)).sum());
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
        let mut res = Vec::new();
        for ((err_h, out_h), child) in handles.into_iter().zip(children.iter_mut()) {
            let _ = out_h.join();
            let err = err_h.join().unwrap_or_default();
            res.push((child.wait(), err));
        }
        res
    });
    let mut run = RtlRun::default();
    let mut end: Option<u64> = None;
    let mut all_ended = true;
    for ((status, err), (part, o)) in statuses.into_iter().zip(parts.iter().zip(&outs)) {
        let status = status.map_err(|e| tool_error(format!("testbench {}: {e}", exe.display())))?;
        if !status.success() {
            return Err(tool_error(format!(
                "the Verilator testbench failed ({status}):\n{}",
                tail(&err, 30)
            )));
        }
        let text = std::fs::read_to_string(o).map_err(|e| io_err(o, e))?;
        let mut r = RtlRun::default();
        parse_results(&text, n_out, &mut r)?;
        run.cycles.extend(r.cycles);
        run.data.extend(r.data);
        run.ready_errors.extend(r.ready_errors);
        run.unknown_valid.extend(r.unknown_valid);
        if all_ended {
            end = r.end;
            all_ended = r.end == Some(part.end);
        }
    }
    run.end = end;
    Ok(run)
}

/// Compiles the design with Icarus and a testbench; returns the vvp file.
pub fn build_icarus(
    dp: &Datapath,
    files: &[VerilogFile],
    dir: &Path,
    probes: &[IcarusProbe],
) -> Result<PathBuf> {
    let iverilog = find_iverilog()?;
    let srcs = write_sources(&dir.join("rtl"), files)?;
    let tbp = dir.join("tb.v");
    std::fs::write(&tbp, tb_icarus(dp, probes)).map_err(|e| io_err(&tbp, e))?;
    let vvp = dir.join("sim.vvp");
    let mut cmd = Command::new(&iverilog);
    cmd.arg("-g2005")
        .arg("-o")
        .arg(&vvp)
        .arg("-s")
        .arg("mlp2rtl_tb")
        .arg(&tbp)
        .args(&srcs)
        .stdin(Stdio::null());
    run_capture(&mut cmd, "Icarus Verilog compile of the generated RTL")
        .map_err(|e| with_hint(e, ICARUS_HINT))?;
    Ok(vvp)
}

pub fn run_icarus(vvp: &Path, stim: &Path, out: &Path, n_out: usize) -> Result<RtlRun> {
    let iverilog = find_iverilog()?;
    let mut cmd = Command::new(vvp_for(&iverilog));
    cmd.arg("-n")
        .arg(vvp)
        .arg(format!("+stim={}", stim.display()))
        .arg(format!("+out={}", out.display()))
        .stdin(Stdio::null());
    run_capture(&mut cmd, "Icarus Verilog simulation").map_err(|e| with_hint(e, ICARUS_HINT))?;
    let text = std::fs::read_to_string(out).map_err(|e| io_err(out, e))?;
    let mut run = RtlRun::default();
    parse_results(&text, n_out, &mut run)?;
    Ok(run)
}

/// Lines "L CYCLE LAYER ELEMENT VALUE" of a probe run: (layer, element, value or None if unknown).
pub fn parse_probes(text: &str) -> Vec<(usize, usize, Option<i128>)> {
    text.lines()
        .filter_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            if f.len() == 5 && f[0] == "L" {
                Some((f[2].parse().ok()?, f[3].parse().ok()?, f[4].parse().ok()))
            } else {
                None
            }
        })
        .collect()
}
