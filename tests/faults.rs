//! Runs that do not go as planned: interrupted by a signal, two at once on the same folders, a
//! damaged cache, an output folder that cannot be written or fills the disk, Verilator or the
//! C++ compiler missing or failing. Each leaves nothing half-done behind and says what failed
//! and what to do, with the exit status `mlp2rtl --help` documents.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mlp2rtl"));
    c.current_dir(common::root());
    c
}

fn model(name: &str) -> String {
    common::root().join(name).display().to_string()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Every path under `dir` (relative), folders included.
fn tree(dir: &Path) -> BTreeSet<String> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeSet<String>) {
        if let Ok(rd) = std::fs::read_dir(d) {
            for e in rd.flatten() {
                let p = e.path();
                out.insert(p.strip_prefix(root).unwrap().display().to_string());
                if e.file_type().is_ok_and(|t| t.is_dir()) {
                    walk(root, &p, out);
                }
            }
        }
    }
    let mut s = BTreeSet::new();
    walk(dir, dir, &mut s);
    s
}

/// Unfinished things a run may leave under `dir`: temporary output folders, builds not yet in
/// the cache, run folders.
fn leftovers(dir: &Path) -> Vec<String> {
    tree(dir)
        .into_iter()
        .filter(|p| {
            let name = Path::new(p)
                .file_name()
                .unwrap()
                .to_string_lossy()
                .to_string();
            name.contains(".tmp")
                || name.contains(".old-")
                || name.starts_with(".build-")
                || name.starts_with(".runtime-")
                || name.starts_with("run-")
                || name.starts_with("probe-")
        })
        .collect()
}

/// The process group ids of `pid`'s children (read from /proc), but the group of this test
/// (that of a quick `verilator --version`, which is not part of a build).
fn child_groups(pid: u32) -> BTreeSet<i64> {
    // SAFETY: getpgrp has no preconditions.
    let own = unsafe { libc::getpgrp() } as i64;
    let mut g = BTreeSet::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        if let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) {
            // pid (comm) state ppid pgrp ...
            if let Some(rest) = stat.rsplit_once(')').map(|r| r.1) {
                let f: Vec<&str> = rest.split_whitespace().collect();
                if f.len() > 2 && f[1] == pid.to_string() {
                    let group: i64 = f[2].parse().unwrap();
                    if group != own {
                        g.insert(group);
                    }
                }
            }
        }
    }
    g
}

/// The live processes (not zombies) in any of these process groups.
fn processes_in(groups: &BTreeSet<i64>) -> Vec<String> {
    let mut v = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        if let Ok(stat) = std::fs::read_to_string(e.path().join("stat"))
            && let Some((head, rest)) = stat.rsplit_once(')')
        {
            let f: Vec<&str> = rest.split_whitespace().collect();
            if f.len() > 2 && f[0] != "Z" && groups.contains(&f[2].parse().unwrap_or(-1)) {
                v.push(head.to_string() + ")");
            }
        }
    }
    v
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: sends a signal to a process this test started.
    unsafe {
        libc::kill(child.id() as libc::pid_t, sig);
    }
}

/// Waits until `cond` holds (or panics after `limit`).
fn wait_for(limit: Duration, what: &str, mut cond: impl FnMut() -> bool) {
    let t = Instant::now();
    while !cond() {
        assert!(t.elapsed() < limit, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn finish(child: Child) -> Output {
    child.wait_with_output().unwrap()
}

fn spawn(cmd: &mut Command) -> Child {
    cmd.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn has_tools() -> bool {
    common::tools_present(
        &[("verilator", "--version"), ("g++", "--version")],
        "the fault tests",
    )
}

/// Ctrl-C while Verilator builds the simulation: status 130, no unfinished build in the cache,
/// none of the programs it started still running; the next run builds and passes.
#[test]
fn interrupted_verify_leaves_no_build_and_no_process() {
    if !has_tools() {
        return;
    }
    let cwd = tempfile::tempdir().unwrap();
    let cache = cwd.path().join("rtl-out/.cache");
    let args = [
        "verify",
        &model("models/small/tiny_tanh.json"),
        "--target",
        "zynq7020",
        "--vectors",
        "100",
    ];
    let mut c = bin();
    c.current_dir(cwd.path()).args(args);
    let child = spawn(&mut c);
    // a build under way: the C++ compile has started
    let mut groups = BTreeSet::new();
    wait_for(Duration::from_secs(60), "the Verilator build", || {
        groups.extend(child_groups(child.id()));
        tree(&cache)
            .iter()
            .any(|p| p.starts_with(".build-") && p.ends_with("Vdut.mk"))
    });
    std::thread::sleep(Duration::from_millis(300));
    groups.extend(child_groups(child.id()));
    signal(&child, libc::SIGINT);
    let o = finish(child);
    assert_eq!(o.status.code(), Some(130), "{}", text(&o));
    assert!(text(&o).contains("interrupted (SIGINT)"), "{}", text(&o));
    assert!(
        leftovers(cwd.path()).is_empty(),
        "{:?}",
        leftovers(cwd.path())
    );
    assert!(!groups.is_empty(), "the build ran programs");
    std::thread::sleep(Duration::from_millis(200));
    assert!(
        processes_in(&groups).is_empty(),
        "still running: {:?}",
        processes_in(&groups)
    );
    let o = bin().current_dir(cwd.path()).args(args).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains(" 0 mismatches"), "{}", text(&o));
}

/// SIGTERM at many moments of a compile that replaces an earlier output folder: status 0 with
/// the new folder whole, or 143 with the earlier folder exactly as it was; never a mix, never a
/// temporary folder left.
#[test]
fn interrupted_compile_keeps_the_earlier_output_whole() {
    let cwd = tempfile::tempdir().unwrap();
    let out = cwd.path().join("out");
    let m = model("models/f1tenth.json");
    let compile = |extra: &[&str], dir: &Path| {
        let o = bin()
            .args([m.as_str(), "--target", "zynq7020", "-o"])
            .arg(dir)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
    };
    let area = ["--objective", "area"];
    // the two possible contents, made once
    let (old_dir, new_dir) = (cwd.path().join("old"), cwd.path().join("new"));
    compile(&area, &old_dir);
    compile(&[], &new_dir);
    let snapshot = |d: &Path| -> Vec<(String, Vec<u8>)> {
        tree(d)
            .into_iter()
            .map(|p| (p.clone(), std::fs::read(d.join(&p)).unwrap()))
            .collect()
    };
    let (old, new) = (snapshot(&old_dir), snapshot(&new_dir));
    assert_ne!(old, new);
    let t0 = Instant::now();
    compile(&[], &cwd.path().join("timed"));
    let full = t0.elapsed();
    let (mut stopped, mut finished) = (0, 0);
    for k in 0..12u32 {
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir(&out).unwrap();
        for (p, data) in &old {
            std::fs::write(out.join(p), data).unwrap();
        }
        let mut c = bin();
        c.args([m.as_str(), "--target", "zynq7020", "-o"]).arg(&out);
        let child = spawn(&mut c);
        // from early in the compile to about its end, where the folder is written
        std::thread::sleep(full.mul_f64(0.3 + 0.07 * k as f64));
        signal(&child, libc::SIGTERM);
        let o = finish(child);
        let now = snapshot(&out);
        match o.status.code() {
            Some(0) => {
                finished += 1;
                assert!(
                    now == new,
                    "run {k}: exit 0 but the folder is not the new output"
                );
            }
            Some(143) => {
                stopped += 1;
                assert!(
                    now == old,
                    "run {k}: interrupted but the earlier output changed"
                );
            }
            c => panic!("run {k}: exit {c:?}: {}", text(&o)),
        }
        assert!(
            leftovers(cwd.path()).is_empty(),
            "{:?}",
            leftovers(cwd.path())
        );
    }
    assert!(stopped > 0, "no run was interrupted ({finished} finished)");
    common::report(&format!(
        "interrupted compiles: {stopped} stopped, {finished} finished (a compile takes {:.2} s)\n",
        full.as_secs_f64()
    ));
}

/// Ctrl-C while closed-loop builds its harness: no output folder, no unfinished build.
#[test]
fn interrupted_closed_loop_leaves_nothing() {
    if !has_tools() {
        return;
    }
    let cwd = tempfile::tempdir().unwrap();
    let cache = cwd.path().join("rtl-out/.cache");
    let mut c = bin();
    c.current_dir(cwd.path()).args([
        "closed-loop",
        &model("models/cartpole.json"),
        "--target",
        "zynq7020",
        "-o",
        "loop",
    ]);
    let child = spawn(&mut c);
    wait_for(Duration::from_secs(60), "the harness build", || {
        tree(&cache).iter().any(|p| p.starts_with(".build-"))
    });
    std::thread::sleep(Duration::from_millis(500));
    signal(&child, libc::SIGINT);
    let o = finish(child);
    assert_eq!(o.status.code(), Some(130), "{}", text(&o));
    assert!(!cwd.path().join("loop").exists());
    assert!(
        leftovers(cwd.path()).is_empty(),
        "{:?}",
        leftovers(cwd.path())
    );
}

fn cached_sims(cache: &Path) -> Vec<PathBuf> {
    tree(cache)
        .into_iter()
        .filter(|p| p.starts_with("verilator-") && p.ends_with("obj/sim"))
        .map(|p| cache.join(p))
        .collect()
}

/// A cached build whose executable was truncated (or whose seal is gone) is rebuilt, not run.
#[test]
fn damaged_cache_entries_are_rebuilt() {
    if !has_tools() {
        return;
    }
    let cwd = tempfile::tempdir().unwrap();
    let cache = cwd.path().join("rtl-out/.cache");
    let verify = || {
        let o = bin()
            .current_dir(cwd.path())
            .args([
                "verify",
                &model("models/small/tiny_2_2_1.json"),
                "--target",
                "zynq7020",
                "--vectors",
                "100",
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains(" 0 mismatches"), "{}", text(&o));
        text(&o).contains("build cached")
    };
    assert!(!verify(), "the first run builds");
    assert!(verify(), "the second run uses the cache");
    let sims = cached_sims(&cache);
    assert_eq!(sims.len(), 1, "{sims:?}");
    let data = std::fs::read(&sims[0]).unwrap();
    std::fs::write(&sims[0], &data[..data.len() / 2]).unwrap();
    assert!(!verify(), "a truncated executable is rebuilt");
    assert!(verify());
    std::fs::remove_file(sims[0].parent().unwrap().parent().unwrap().join("ok")).unwrap();
    assert!(!verify(), "a build without its seal is rebuilt");
    // the runtime objects shared by all builds: one damaged is rebuilt too
    let rt: Vec<String> = tree(&cache)
        .into_iter()
        .filter(|p| p.starts_with("verilator-runtime-") && p.ends_with(".o"))
        .collect();
    assert!(!rt.is_empty());
    std::fs::write(cache.join(&rt[0]), b"garbage").unwrap();
    let sims = cached_sims(&cache);
    std::fs::remove_dir_all(sims[0].parent().unwrap().parent().unwrap()).unwrap();
    assert!(!verify(), "rebuilt with fresh runtime objects");
    assert!(verify());
}

/// Two compiles into the same folder at the same moment both succeed and leave one whole
/// output; two verifications sharing a cold cache both pass and leave one build.
#[test]
fn concurrent_runs_share_folders_and_cache() {
    let cwd = tempfile::tempdir().unwrap();
    let m = model("models/cartpole.json");
    let reference = cwd.path().join("ref");
    let o = bin()
        .args([m.as_str(), "--target", "zynq7020", "-o"])
        .arg(&reference)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let want: Vec<(String, Vec<u8>)> = tree(&reference)
        .into_iter()
        .map(|p| (p.clone(), std::fs::read(reference.join(&p)).unwrap()))
        .collect();
    let out = cwd.path().join("same");
    for round in 0..6 {
        let children: Vec<Child> = (0..2)
            .map(|_| {
                let mut c = bin();
                c.args([m.as_str(), "--target", "zynq7020", "-o"]).arg(&out);
                spawn(&mut c)
            })
            .collect();
        for c in children {
            let o = finish(c);
            assert!(o.status.success(), "round {round}: {}", text(&o));
        }
        let got: Vec<(String, Vec<u8>)> = tree(&out)
            .into_iter()
            .map(|p| (p.clone(), std::fs::read(out.join(&p)).unwrap()))
            .collect();
        assert!(
            got == want,
            "round {round}: the folder is not one whole output"
        );
        assert!(
            leftovers(cwd.path()).is_empty(),
            "{:?}",
            leftovers(cwd.path())
        );
    }
    if !has_tools() {
        return;
    }
    let children: Vec<Child> = (0..2)
        .map(|_| {
            let mut c = bin();
            c.current_dir(cwd.path()).args([
                "verify",
                &model("models/small/tiny_wrap.json"),
                "--target",
                "zynq7020",
                "--vectors",
                "100",
            ]);
            spawn(&mut c)
        })
        .collect();
    for c in children {
        let o = finish(c);
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains(" 0 mismatches"), "{}", text(&o));
    }
    let cache = cwd.path().join("rtl-out/.cache");
    assert_eq!(cached_sims(&cache).len(), 1, "{:?}", tree(&cache));
    assert!(
        leftovers(cwd.path()).is_empty(),
        "{:?}",
        leftovers(cwd.path())
    );
}

/// A small file system of our own (tmpfs), mounted for the test and unmounted after.
struct Mount(PathBuf);

impl Mount {
    fn new(options: &str) -> Option<Mount> {
        let dir = tempfile::tempdir().unwrap().keep();
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs"])
            .arg(&dir)
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
        if ok {
            Some(Mount(dir))
        } else {
            let _ = std::fs::remove_dir(&dir);
            None
        }
    }
}

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
        let _ = std::fs::remove_dir(&self.0);
    }
}

/// An output folder that cannot be written, or a disk that fills up while writing: exit 2, a
/// message naming the path and what to do, and nothing left on that disk.
#[test]
fn unwritable_or_full_output_is_refused_cleanly() {
    let m = model("models/f1tenth.json");
    let compile_to = |dir: &Path| {
        bin()
            .args([m.as_str(), "--target", "zynq7020", "-o"])
            .arg(dir)
            .output()
            .unwrap()
    };
    // part of the path is a file
    let t = tempfile::tempdir().unwrap();
    std::fs::write(t.path().join("file"), "x").unwrap();
    let o = compile_to(&t.path().join("file/out"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("not a folder") || text(&o).contains("Not a directory"));
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    let (ro, full) = if root {
        (Mount::new("ro,size=1m"), Mount::new("size=48k"))
    } else {
        (None, None)
    };
    if ro.is_none() && root {
        // a root without CAP_SYS_ADMIN (some containers) cannot mount: nothing to test with
        eprintln!("note: cannot mount a tmpfs here; read-only and full disks not tested");
        return;
    }
    let ro_dir = match &ro {
        Some(m) => m.0.clone(),
        None => {
            let d = t.path().join("locked");
            std::fs::create_dir(&d).unwrap();
            let mut p = std::fs::metadata(&d).unwrap().permissions();
            std::os::unix::fs::PermissionsExt::set_mode(&mut p, 0o555);
            std::fs::set_permissions(&d, p).unwrap();
            d
        }
    };
    let o = compile_to(&ro_dir.join("out"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let msg = text(&o);
    assert!(msg.starts_with("error: "), "{msg}");
    assert!(msg.contains(&ro_dir.display().to_string()), "{msg}");
    assert!(msg.contains("cannot be written"), "{msg}");
    if let Some(full) = &full {
        let o = compile_to(&full.0.join("out"));
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        let msg = text(&o);
        assert!(msg.contains("the disk is full"), "{msg}");
        assert!(msg.contains("-o"), "{msg}");
        assert!(
            tree(&full.0).is_empty(),
            "left on the full disk: {:?}",
            tree(&full.0)
        );
        common::report(&format!("disk full: {msg}"));
    }
}

/// A folder of stand-ins for programs, put first on PATH.
fn fake_bin(dir: &Path, scripts: &[(&str, &str)]) -> String {
    std::fs::create_dir_all(dir).unwrap();
    for (name, body) in scripts {
        let p = dir.join(name);
        std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
        let mut perm = std::fs::metadata(&p).unwrap().permissions();
        std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o755);
        std::fs::set_permissions(&p, perm).unwrap();
    }
    format!("{}:{}", dir.display(), std::env::var("PATH").unwrap())
}

/// Verilator or g++ missing or failing, and a Verilated model that does not compile: exit 1,
/// the step that failed, the tool's own words and what to do; no build left in the cache.
#[test]
fn missing_or_failing_tools_are_named() {
    if !has_tools() {
        return;
    }
    let cwd = tempfile::tempdir().unwrap();
    let verify = |env: &[(&str, &str)]| {
        let mut c = bin();
        c.current_dir(cwd.path()).args([
            "verify",
            &model("models/small/tiny_tanh.json"),
            "--target",
            "zynq7020",
            "--vectors",
            "50",
        ]);
        for (k, v) in env {
            c.env(k, v);
        }
        let o = c.output().unwrap();
        assert!(
            leftovers(cwd.path()).is_empty(),
            "{:?}",
            leftovers(cwd.path())
        );
        o
    };
    let expect = |o: &Output, needles: &[&str]| {
        let msg = text(o);
        assert_eq!(o.status.code(), Some(1), "{msg}");
        assert!(msg.starts_with("error: "), "{msg}");
        assert!(!msg.contains("panicked"), "{msg}");
        for n in needles {
            assert!(msg.contains(n), "`{n}` not in: {msg}");
        }
        msg
    };
    expect(
        &verify(&[("VERILATOR", "/nonexistent/verilator")]),
        &[
            "Verilator not found",
            "/nonexistent/verilator",
            "apt-get install verilator",
        ],
    );
    let bins = tempfile::tempdir().unwrap();
    let fakes = bins.path().join("fake");
    let path = fake_bin(
        &fakes,
        &[
            ("verilator", "echo 'verilator: out of licences' >&2; exit 3"),
            (
                "g++",
                "echo 'g++: internal compiler error: simulated' >&2; exit 4",
            ),
            ("c++", "exit 4"),
        ],
    );
    expect(
        &verify(&[("PATH", &path)]),
        &[
            "Verilator (lint",
            "out of licences",
            "what to do",
            "verilator --version",
        ],
    );
    // the real Verilator, a g++ that fails
    let real_verilator = std::process::Command::new("sh")
        .args(["-c", "command -v verilator"])
        .output()
        .unwrap();
    let real_verilator = String::from_utf8_lossy(&real_verilator.stdout)
        .trim()
        .to_string();
    let env = [
        ("PATH", path.as_str()),
        ("VERILATOR", real_verilator.as_str()),
    ];
    expect(
        &verify(&env),
        &[
            "C++ build of the Verilator model failed",
            "simulated",
            "g++ --version",
        ],
    );
    // no g++ at all: a PATH holding every program but the C++ compilers
    let bare = bins.path().join("bare");
    std::fs::create_dir(&bare).unwrap();
    for d in ["/usr/local/bin", "/usr/bin", "/bin"] {
        for e in std::fs::read_dir(d).into_iter().flatten().flatten() {
            let n = e.file_name().to_string_lossy().to_string();
            let cxx = n.starts_with("g++") || n == "c++" || n.contains("-g++") || n == "cc";
            if !cxx && !bare.join(&n).exists() {
                let _ = std::os::unix::fs::symlink(e.path(), bare.join(&n));
            }
        }
    }
    let bare_path = bare.display().to_string();
    let env = [
        ("PATH", bare_path.as_str()),
        ("VERILATOR", real_verilator.as_str()),
    ];
    expect(
        &verify(&env),
        &[
            "C++ build of the Verilator model failed",
            "g++",
            "apt-get install",
        ],
    );
    // a Verilated model that does not compile: Verilator's C++ output is damaged on its way
    let path = fake_bin(
        &bins.path().join("damage"),
        &[(
            "verilator",
            &format!(
                "{real_verilator} \"$@\" || exit $?\nfor a in \"$@\"; do case $prev in --Mdir) d=$a;; esac; prev=$a; done\necho 'this is not C++;' >> \"$d/Vdut.cpp\""
            ),
        )],
    );
    let damaged = fakes.with_file_name("damage").join("verilator");
    let damaged = damaged.display().to_string();
    let env = [("PATH", path.as_str()), ("VERILATOR", damaged.as_str())];
    expect(
        &verify(&env),
        &[
            "C++ build of the Verilator model failed",
            "Vdut.cpp",
            "what to do",
        ],
    );
    // and with the tools back, the same run builds and passes
    let o = verify(&[]);
    assert!(o.status.success(), "{}", text(&o));
}

/// `mlp2rtl --help` documents the exit statuses the tests above see.
#[test]
fn help_documents_exit_statuses() {
    let o = bin().arg("--help").output().unwrap();
    let t = text(&o);
    for s in [
        "Exit status",
        "0    success",
        "1    a verification",
        "2    the input",
        "130",
        "143",
    ] {
        assert!(t.contains(s), "`{s}` not in --help");
    }
}
