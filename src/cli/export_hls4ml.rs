//! `mlp2rtl export-hls4ml`: the Keras model + hls4ml config folder (see the library's
//! `export_hls4ml`).

use mlp2rtl::error::{Error, Result};
use mlp2rtl::model::Network;
use mlp2rtl::output;
use std::path::{Path, PathBuf};

pub fn run(model: &Path, net: &Network, out: Option<PathBuf>, force: bool) -> Result<()> {
    let text = std::fs::read_to_string(model).map_err(|e| Error::io(model, e))?;
    let dir = out.unwrap_or_else(|| PathBuf::from("hls4ml-out").join(&net.name));
    let files = mlp2rtl::export_hls4ml::files(net, &text);
    let limits = mlp2rtl::export_hls4ml::limits(net);
    output::write_dir(&dir, &files, force)?;
    for l in &limits {
        eprintln!("warning: hls4ml cannot express: {l}");
    }
    println!(
        "export-hls4ml {}: {} files to {} ({}); next: cd {} && python3 build_hls4ml.py --predict X.csv Y.csv",
        net.name,
        files.len(),
        dir.display(),
        if limits.is_empty() {
            "bit-exact in hls4ml 1.3.0".to_string()
        } else {
            format!(
                "NOT bit-exact in hls4ml: {} reason(s), see README.txt",
                limits.len()
            )
        },
        dir.display()
    );
    Ok(())
}
