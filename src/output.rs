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

/// Writes `data` to `path` through a temporary file in the same folder and a rename.
pub fn write_file(path: &Path, data: &[u8]) -> Result<()> {
    let (dir, name) = split(path);
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    std::fs::write(&tmp, data).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// Writes the files into `dir` atomically: everything goes to a temporary folder beside it,
/// which then replaces `dir`. A folder holding files mlp2rtl did not write is kept unless `force`.
pub fn write_dir(dir: &Path, files: &[(String, String)], force: bool) -> Result<()> {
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
    let (parent, base) = split(dir);
    std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
    let tmp = parent.join(format!(".{base}.tmp-{}", std::process::id()));
    let old = parent.join(format!(".{base}.old-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let result = (|| -> Result<()> {
        std::fs::create_dir(&tmp).map_err(|e| Error::io(&tmp, e))?;
        let mut names: Vec<&str> = Vec::new();
        for (name, text) in files {
            std::fs::write(tmp.join(name), text).map_err(|e| Error::io(&tmp.join(name), e))?;
            names.push(name);
        }
        std::fs::write(tmp.join(MANIFEST), names.join("\n") + "\n")
            .map_err(|e| Error::io(&tmp, e))?;
        if dir.exists() {
            std::fs::rename(dir, &old).map_err(|e| Error::io(dir, e))?;
        }
        if let Err(e) = std::fs::rename(&tmp, dir) {
            let _ = std::fs::rename(&old, dir);
            return Err(Error::io(dir, e));
        }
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
