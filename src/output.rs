//! Writing results: every file and folder mlp2rtl writes goes through here, so none is ever left
//! half-written. A folder is built beside its destination and renamed into place; a file is
//! written to a temporary name and renamed. The Verilator build cache has one home too.

use crate::error::{Error, ErrorKind, Result};
use std::path::{Path, PathBuf};

/// The list of generated files kept in every output folder (what a later run may replace).
const MANIFEST: &str = ".mlp2rtl-manifest";

/// Where Verilator builds are cached and run files are written: `rtl-out/.cache` under the
/// current folder.
pub fn cache_dir() -> PathBuf {
    std::env::current_dir()
        .unwrap_or_default()
        .join("rtl-out")
        .join(".cache")
}

/// `path`'s folder (`.` for a bare file name) and file name.
fn split(path: &Path) -> (PathBuf, String) {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "out".into());
    (dir, name)
}

/// An error writing `path`, with what to do about the usual causes.
fn write_error(path: &Path, e: std::io::Error) -> Error {
    let hint = match e.raw_os_error() {
        Some(libc::ENOSPC) | Some(libc::EDQUOT) => {
            "; the disk is full: free some space, or write somewhere else (-o)"
        }
        Some(libc::EROFS) | Some(libc::EACCES) | Some(libc::EPERM) => {
            "; that folder cannot be written: choose a writable place for the output (-o)"
        }
        Some(libc::ENOTDIR) => "; part of that path is a file, not a folder",
        _ => "",
    };
    Error::new(
        ErrorKind::Io,
        format!("cannot write {}: {e}{hint}", path.display()),
    )
}

/// Writes `data` to `path` through a temporary file in the same folder and a rename. A path
/// that is there and is no regular file or folder (`/dev/null`, `/dev/stdout`, a named pipe) is
/// written to as it is: a rename would replace the device or pipe with a file.
pub fn write_file(path: &Path, data: &[u8]) -> Result<()> {
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir()) {
        use std::io::Write;
        return std::fs::OpenOptions::new()
            .write(true)
            .truncate(true)
            .open(path)
            .and_then(|mut f| f.write_all(data))
            .map_err(|e| write_error(path, e));
    }
    let (dir, name) = split(path);
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let _unfinished = crate::interrupt::temp(&tmp);
    std::fs::write(&tmp, data).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        write_error(path, e)
    })?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        write_error(path, e)
    })
}

/// An exclusive lock on a folder (flock), held while the guard lives: two runs writing the same
/// output folder take turns instead of renaming over each other.
struct FolderLock(#[allow(dead_code)] Option<std::fs::File>);

impl FolderLock {
    fn take(dir: &Path, what: &Path) -> FolderLock {
        #[cfg(unix)]
        {
            use std::os::fd::AsRawFd;
            let Ok(f) = std::fs::File::open(dir) else {
                return FolderLock(None);
            };
            // SAFETY: flock on a descriptor this function owns.
            let busy = unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0;
            if busy {
                eprintln!("waiting: another mlp2rtl run is writing {}", what.display());
                // SAFETY: as above, now waiting for the lock.
                unsafe {
                    libc::flock(f.as_raw_fd(), libc::LOCK_EX);
                }
            }
            FolderLock(Some(f))
        }
        #[cfg(not(unix))]
        {
            let _ = (dir, what);
            FolderLock(None)
        }
    }
}

/// Whether process `pid` still runs (a temporary folder named after a process that ended was
/// left by a run that was killed).
fn alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        // SAFETY: signal 0 only checks that the process exists.
        let found = unsafe { libc::kill(pid as libc::pid_t, 0) } == 0;
        found || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// Removes the temporary folders `.{base}.tmp-PID` / `.{base}.old-PID` in `parent` whose
/// process has ended (a run killed with SIGKILL cannot clean up after itself).
fn remove_stale(parent: &Path, base: &str) {
    let Ok(rd) = std::fs::read_dir(parent) else {
        return;
    };
    for e in rd.flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        let pid = [".tmp-", ".old-"].iter().find_map(|k| {
            n.strip_prefix(&format!(".{base}{k}"))
                .and_then(|p| p.parse::<u32>().ok())
        });
        if let Some(pid) = pid
            && pid != std::process::id()
            && !alive(pid)
        {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// Writes the files into `dir` atomically: everything goes to a temporary folder beside it,
/// which then replaces `dir`. A folder holding files mlp2rtl did not write is kept unless `force`.
/// Runs writing the same folder at the same time take turns; an interrupted run leaves `dir` as
/// it was (see [`crate::interrupt`]).
pub fn write_dir(dir: &Path, files: &[(String, String)], force: bool) -> Result<()> {
    let (parent, base) = split(dir);
    if let Some(file) = parent.ancestors().find(|a| a.is_file()) {
        return Err(Error::new(
            ErrorKind::Io,
            format!(
                "cannot write {}: {} is a file, not a folder; choose another output folder (-o)",
                dir.display(),
                file.display()
            ),
        ));
    }
    std::fs::create_dir_all(&parent).map_err(|e| write_error(&parent, e))?;
    let _turn = FolderLock::take(&parent, dir);
    remove_stale(&parent, &base);
    if dir.exists() {
        if !dir.is_dir() {
            return Err(Error::new(
                ErrorKind::Io,
                format!("{}: exists and is not a folder", dir.display()),
            ));
        }
        let manifest: Vec<String> = std::fs::read_to_string(dir.join(MANIFEST))
            .map(|t| t.lines().map(String::from).collect())
            .unwrap_or_default();
        let foreign: Vec<String> = std::fs::read_dir(dir)
            .map_err(|e| Error::io(dir, e))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n != MANIFEST && !manifest.contains(n))
            .collect();
        if !foreign.is_empty() && !force {
            return Err(Error::new(
                ErrorKind::Io,
                format!(
                    "{}: the folder holds files mlp2rtl did not generate ({}); choose another -o folder or pass --force to replace it",
                    dir.display(),
                    foreign.join(", ")
                ),
            ));
        }
    }
    let tmp = parent.join(format!(".{base}.tmp-{}", std::process::id()));
    let old = parent.join(format!(".{base}.old-{}", std::process::id()));
    let _unfinished = crate::interrupt::temp(&tmp);
    let _replaced = crate::interrupt::temp(&old);
    let _ = std::fs::remove_dir_all(&tmp);
    let result = (|| -> Result<()> {
        std::fs::create_dir(&tmp).map_err(|e| write_error(dir, e))?;
        let mut names: Vec<&str> = Vec::new();
        for (name, text) in files {
            let p = tmp.join(name);
            std::fs::write(&p, text).map_err(|e| write_error(&dir.join(name), e))?;
            names.push(name);
        }
        std::fs::write(tmp.join(MANIFEST), names.join("\n") + "\n")
            .map_err(|e| write_error(&dir.join(MANIFEST), e))?;
        crate::interrupt::critical(|| {
            if dir.exists() {
                std::fs::rename(dir, &old).map_err(|e| write_error(dir, e))?;
            }
            if let Err(e) = std::fs::rename(&tmp, dir) {
                let _ = std::fs::rename(&old, dir);
                return Err(write_error(dir, e));
            }
            Ok(())
        })?;
        let _ = std::fs::remove_dir_all(&old);
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_is_replaced_whole_and_foreign_files_are_kept() {
        let t = std::env::temp_dir().join(format!("mlp2rtl-output-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&t);
        let d = t.join("out");
        write_dir(
            &d,
            &[("a.v".into(), "1".into()), ("b.v".into(), "2".into())],
            false,
        )
        .unwrap();
        write_dir(&d, &[("a.v".into(), "3".into())], false).unwrap();
        assert_eq!(std::fs::read_to_string(d.join("a.v")).unwrap(), "3");
        assert!(!d.join("b.v").exists(), "files of the earlier run are gone");
        std::fs::write(d.join("mine.txt"), "x").unwrap();
        let e = write_dir(&d, &[("a.v".into(), "4".into())], false).unwrap_err();
        assert!(e.to_string().contains("mine.txt"), "{e}");
        assert_eq!(std::fs::read_to_string(d.join("a.v")).unwrap(), "3");
        write_dir(&d, &[("a.v".into(), "4".into())], true).unwrap();
        assert!(!d.join("mine.txt").exists());
        write_file(&t.join("f.csv"), b"1,2\n").unwrap();
        // a named pipe is written through, not replaced by a file
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            let fifo = t.join("pipe");
            let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
            // SAFETY: mkfifo on a NUL-terminated path this test owns.
            assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
            let reader = {
                let fifo = fifo.clone();
                std::thread::spawn(move || std::fs::read(&fifo).unwrap())
            };
            write_file(&fifo, b"through\n").unwrap();
            assert_eq!(reader.join().unwrap(), b"through\n");
            assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
            std::fs::remove_file(&fifo).unwrap();
        }
        assert_eq!(std::fs::read_to_string(t.join("f.csv")).unwrap(), "1,2\n");
        let leftovers: Vec<_> = std::fs::read_dir(&t)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n.starts_with('.'))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
        let _ = std::fs::remove_dir_all(&t);
    }
}
