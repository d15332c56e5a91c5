//! Interrupted runs leave nothing behind. Every folder or file that is still being written (an
//! output folder before its rename into place, a Verilator build before it enters the cache, a
//! verification's run folder) is registered here while it exists, and so is every external
//! program started (Verilator, make and the compilers it runs, the testbenches), each in a
//! process group of its own. When the `mlp2rtl` command receives SIGINT, SIGTERM or SIGHUP
//! ([`install`]), one thread kills those process groups, removes those paths and ends the
//! process with status 128 + the signal number (130 for Ctrl-C, 143 for SIGTERM).
//!
//! A few steps must not be cut in two (the two renames that swap an output folder into place):
//! they run under [`critical`], and a signal that arrives meanwhile is handled when they are
//! done. The library works the same without [`install`] (nothing is cleaned up then, as before).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Mutex, MutexGuard};

struct State {
    next: u64,
    temps: Vec<(u64, PathBuf)>,
    groups: Vec<(u64, u32)>,
}

static STATE: Mutex<State> = Mutex::new(State {
    next: 0,
    temps: Vec::new(),
    groups: Vec::new(),
});

fn lock() -> MutexGuard<'static, State> {
    STATE.lock().unwrap_or_else(|e| e.into_inner())
}

/// A path that is removed if the run is interrupted while the guard lives. Dropping the guard
/// forgets the path (its owner has removed it, or published it under another name).
#[must_use]
pub struct Temp {
    id: u64,
}

impl Drop for Temp {
    fn drop(&mut self) {
        lock().temps.retain(|t| t.0 != self.id);
    }
}

/// Registers `path` (a file or a folder, existing or about to be created) for removal on an
/// interrupt.
pub fn temp(path: &Path) -> Temp {
    let mut s = lock();
    s.next += 1;
    let id = s.next;
    s.temps.push((id, path.to_path_buf()));
    Temp { id }
}

/// Runs `f` with interrupts held off: a signal that arrives meanwhile is handled after `f`
/// returns. `f` must not register paths or start programs.
pub fn critical<T>(f: impl FnOnce() -> T) -> T {
    let _held = lock();
    f()
}

/// An external program started by [`spawn`]: killed, with everything it started, if the run is
/// interrupted. Dereferences to the [`Child`].
pub struct Process {
    child: Option<Child>,
    id: u64,
}

impl std::ops::Deref for Process {
    type Target = Child;
    fn deref(&self) -> &Child {
        self.child.as_ref().expect("a running process")
    }
}

impl std::ops::DerefMut for Process {
    fn deref_mut(&mut self) -> &mut Child {
        self.child.as_mut().expect("a running process")
    }
}

impl Process {
    /// Waits for the program and collects its output (as [`Child::wait_with_output`]).
    pub fn wait_with_output(mut self) -> std::io::Result<Output> {
        self.child
            .take()
            .expect("a running process")
            .wait_with_output()
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        lock().groups.retain(|g| g.0 != self.id);
    }
}

/// Starts `cmd` in a process group of its own, registered for killing on an interrupt.
pub fn spawn(cmd: &mut Command) -> std::io::Result<Process> {
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        cmd.process_group(0);
    }
    let mut s = lock();
    let child = cmd.spawn()?;
    s.next += 1;
    let id = s.next;
    s.groups.push((id, child.id()));
    Ok(Process {
        child: Some(child),
        id,
    })
}

/// Runs `cmd` to its end and collects its standard output and error (as [`Command::output`]),
/// killed if the run is interrupted.
pub fn output(cmd: &mut Command) -> std::io::Result<Output> {
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    spawn(cmd)?.wait_with_output()
}

/// Removes a file or a folder, retrying while programs that were just killed may still be
/// writing into it.
fn remove(p: &Path) {
    for _ in 0..20 {
        let gone = match std::fs::symlink_metadata(p) {
            Err(_) => true,
            Ok(m) if m.is_dir() => std::fs::remove_dir_all(p).is_ok(),
            Ok(_) => std::fs::remove_file(p).is_ok(),
        };
        if gone {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(25));
    }
}

/// Kills the registered programs and removes the registered paths; the caller then ends the
/// process. The state stays locked, so nothing new is started or published meanwhile.
#[cfg(unix)]
fn clean_up(s: &MutexGuard<'static, State>) {
    for (_, pgid) in &s.groups {
        // SAFETY: plain system calls on a process group this process created.
        unsafe {
            libc::kill(-(*pgid as libc::pid_t), libc::SIGKILL);
        }
    }
    for (_, pgid) in &s.groups {
        let mut status = 0;
        // SAFETY: reaps the group's leader, our child; ECHILD (already reaped) is harmless.
        unsafe {
            libc::waitpid(*pgid as libc::pid_t, &mut status, 0);
        }
    }
    for (_, p) in s.temps.iter().rev() {
        remove(p);
    }
}

/// Installs the handler of SIGINT, SIGTERM and SIGHUP (once, at start-up of a command-line
/// program): on the first of them, registered programs are killed, registered paths removed, a
/// line is written to stderr and the process ends with status 128 + the signal's number.
#[cfg(unix)]
pub fn install() {
    use signal_hook::consts::signal::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let s = lock();
            clean_up(&s);
            let name = match sig {
                SIGINT => "SIGINT",
                SIGTERM => "SIGTERM",
                _ => "SIGHUP",
            };
            eprintln!("\nerror: interrupted ({name}); unfinished output and builds were removed");
            std::process::exit(128 + sig);
        }
    });
}

#[cfg(not(unix))]
pub fn install() {}
