//! The generated RTL as a function: an interactive Verilator harness (verif/tb_step.cpp.tera)
//! built once per design (cached like `verify`'s builds) and driven through pipes, one input
//! vector per request. Used by closed-loop simulation, where each control step needs the
//! hardware's answer before the plant can move on.

use super::rtl::{self, tool_error};
use crate::emit::verilog::VerilogFile;
use crate::error::Result;
use crate::hw::Datapath;
use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{ChildStdin, ChildStdout, Command, Stdio};

const TB_STEP: &str = include_str!("../../verif/tb_step.cpp.tera");

/// The harness waits at most this many cycles for in_ready or out_valid.
pub const CYCLE_LIMIT: u64 = 1_000_000;

/// The interactive C++ harness for this datapath.
pub fn tb_step_cpp(dp: &Datapath) -> String {
    let mut ctx = super::rtl::port_context(dp);
    ctx.insert("cycle_limit", &CYCLE_LIMIT);
    ctx.insert("rand_seed", &12345);
    crate::emit::render("tb_step.cpp", TB_STEP, &ctx)
}

/// A running harness.
pub struct Stepper {
    child: crate::interrupt::Process,
    stdin: BufWriter<ChildStdin>,
    stdout: BufReader<ChildStdout>,
    n_in: usize,
    n_out: usize,
    exe: PathBuf,
    line: String,
    /// Clock cycles simulated for results so far (accept to out_valid, summed).
    pub cycles: u64,
    /// The Verilator build came from the cache.
    pub cached: bool,
    /// Build time in seconds (0 when cached).
    pub build_seconds: f64,
}

impl Stepper {
    /// Builds (or takes from `cache_dir`) the harness for `files` and starts it.
    pub fn start(dp: &Datapath, files: &[VerilogFile], cache_dir: &Path) -> Result<Stepper> {
        let t = std::time::Instant::now();
        let (exe, cached) = rtl::build_verilator_with(dp, files, cache_dir, &tb_step_cpp(dp))?;
        let build_seconds = if cached {
            0.0
        } else {
            t.elapsed().as_secs_f64()
        };
        let mut child = crate::interrupt::spawn(
            Command::new(&exe)
                .stdin(Stdio::piped())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped()),
        )
        .map_err(|e| tool_error(format!("cannot run the harness {}: {e}", exe.display())))?;
        let stdin = BufWriter::new(child.stdin.take().expect("piped"));
        let stdout = BufReader::new(child.stdout.take().expect("piped"));
        let mut s = Stepper {
            child,
            stdin,
            stdout,
            n_in: dp.n_in,
            n_out: dp.n_out,
            exe,
            line: String::new(),
            cycles: 0,
            cached,
            build_seconds,
        };
        s.read_line()?;
        let want = format!("READY {} {} ", dp.n_in, dp.n_out);
        if !s.line.starts_with(&want) {
            return Err(s.failure(&format!(
                "unexpected greeting `{}` (expected `{want}...`)",
                s.line.trim()
            )));
        }
        Ok(s)
    }

    fn read_line(&mut self) -> Result<()> {
        self.line.clear();
        match self.stdout.read_line(&mut self.line) {
            Ok(0) => Err(self.failure("the harness ended without an answer")),
            Ok(_) => Ok(()),
            Err(e) => Err(self.failure(&format!("reading its answer: {e}"))),
        }
    }

    /// An error with the harness's exit status and what it wrote on stderr.
    fn failure(&mut self, what: &str) -> crate::error::Error {
        let _ = self.child.kill();
        let status = self.child.wait().ok();
        let mut err = String::new();
        if let Some(e) = self.child.stderr.as_mut() {
            let _ = e.read_to_string(&mut err);
        }
        tool_error(format!(
            "the Verilator harness {}: {what}{}{}",
            self.exe.display(),
            status.map(|s| format!(" ({s})")).unwrap_or_default(),
            if err.trim().is_empty() {
                String::new()
            } else {
                format!(":\n{}", err.trim_end())
            }
        ))
    }

    /// Runs one vector of raw input codes through the RTL: (output codes, cycles from the accept
    /// to out_valid).
    pub fn eval(&mut self, x: &[i128]) -> Result<(Vec<i128>, u64)> {
        assert_eq!(x.len(), self.n_in, "input vector length");
        let mut req = String::with_capacity(8 * x.len() + 4);
        req.push('V');
        for c in x {
            req.push(' ');
            req.push_str(&c.to_string());
        }
        req.push('\n');
        if let Err(e) = self
            .stdin
            .write_all(req.as_bytes())
            .and_then(|_| self.stdin.flush())
        {
            return Err(self.failure(&format!("sending a vector: {e}")));
        }
        self.read_line()?;
        let f: Vec<&str> = self.line.split_whitespace().collect();
        let parsed = (|| {
            if f.len() != self.n_out + 2 || f[0] != "O" {
                return None;
            }
            let cycles: u64 = f[1].parse().ok()?;
            let ys: Option<Vec<i128>> = f[2..].iter().map(|v| v.parse().ok()).collect();
            Some((ys?, cycles))
        })();
        match parsed {
            Some((ys, c)) => {
                self.cycles += c;
                Ok((ys, c))
            }
            None => {
                let l = self.line.trim().to_string();
                Err(self.failure(&format!("unexpected answer `{l}`")))
            }
        }
    }
}

impl Drop for Stepper {
    fn drop(&mut self) {
        let _ = self.stdin.write_all(b"Q\n");
        let _ = self.stdin.flush();
        if !matches!(self.child.try_wait(), Ok(Some(_))) {
            // give it a moment to exit on its own, then stop it
            for _ in 0..50 {
                if matches!(self.child.try_wait(), Ok(Some(_))) {
                    return;
                }
                std::thread::sleep(std::time::Duration::from_millis(2));
            }
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}
