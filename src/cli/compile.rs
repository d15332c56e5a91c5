//! `mlp2rtl MODEL --target T` (compile: write the output folder) and `mlp2rtl estimate` (the
//! report only): both run `mlp2rtl::compile`.

use super::HwArgs;
use mlp2rtl::error::Result;
use mlp2rtl::model::Network;
use mlp2rtl::{CompileOptions, compile as compile_net, default_out_dir, output};

pub fn compile(net: &Network, hw: &HwArgs) -> Result<()> {
    let opts = CompileOptions::try_from(hw)?;
    let a = compile_net(net, &opts)?;
    let dir = hw
        .out
        .clone()
        .unwrap_or_else(|| default_out_dir(net, opts.backend));
    output::write_dir(&dir, &a.files, hw.force)?;
    print!("{}", a.report_txt);
    println!("wrote {} files to {}", a.files.len() + 1, dir.display());
    Ok(())
}

pub fn estimate(net: &Network, hw: &HwArgs, json: bool) -> Result<()> {
    let a = compile_net(net, &CompileOptions::try_from(hw)?)?;
    if json {
        print!("{}", a.report_json);
    } else {
        print!("{}", a.report_txt);
    }
    Ok(())
}
