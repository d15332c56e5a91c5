//! `mlp2rtl timing`: the longest path of a synthesized design (see `mlp2rtl::timing`).

use mlp2rtl::error::{Error, ErrorKind, Result};
use mlp2rtl::timing;
use std::path::Path;

pub fn run(path: &Path, top: Option<&str>, clock_mhz: Option<f64>, check: bool) -> Result<()> {
    let (t, clock) = if path.is_dir() {
        let (name, clock, files) = timing::read_folder(path)?;
        if files.is_empty() {
            return Err(Error::new(
                ErrorKind::Io,
                format!("{}: no .v files in the folder", path.display()),
            ));
        }
        let t = timing::synthesize_and_analyze(&files, top.unwrap_or(&name))?;
        (t, clock_mhz.unwrap_or(clock))
    } else {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let top = top.ok_or_else(|| {
            Error::new(
                ErrorKind::Usage,
                "a netlist needs --top (the module to analyse)",
            )
        })?;
        let t = timing::analyze(&text, top)
            .map_err(|e| Error::new(e.kind, format!("{}: {}", path.display(), e.message)))?;
        (t, clock_mhz.unwrap_or(200.0))
    };
    print!("{}", timing::describe(&t, clock));
    if check && !t.meets(clock) {
        return Err(Error::new(
            ErrorKind::Mismatch,
            format!(
                "the estimated longest path ({:.3} ns) does not leave the {:.0}% margin at {clock} MHz",
                t.period_ps as f64 / 1000.0,
                timing::MARGIN * 100.0
            ),
        ));
    }
    Ok(())
}
