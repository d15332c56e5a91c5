//! `mlp2rtl explore`: the latency-LUT-DSP front over budgets and objectives.

use mlp2rtl::CompileOptions;
use mlp2rtl::error::Result;
use mlp2rtl::model::Network;
use std::path::PathBuf;

pub fn run(
    net: &Network,
    target: Option<String>,
    clock_mhz: f64,
    svg: Option<PathBuf>,
    json: bool,
) -> Result<()> {
    let dev = super::options::device(target.as_deref())?;
    let mut check = CompileOptions::new(dev);
    check.clock_mhz = clock_mhz;
    check.check_clock()?;
    let e = mlp2rtl::explore::explore(net, dev, clock_mhz)?;
    if let Some(p) = &svg {
        let text = mlp2rtl::explore::svg(&net.name, dev, &e.all, e.default.as_ref());
        mlp2rtl::output::write_file(p, text.as_bytes())?;
    }
    if json {
        let v = serde_json::json!({
            "model": net.name,
            "target": dev.name,
            "clock_mhz": clock_mhz,
            "front": e.front,
            "points": e.all,
            "default": e.default,
            "staircases": mlp2rtl::explore::staircases(&e.all, dev),
        });
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    } else {
        println!(
            "{} on {} at {clock_mhz} MHz: {} distinct points swept, {} on the latency-LUT-DSP front (estimates)",
            net.name,
            dev.name,
            e.all.len(),
            e.front.len()
        );
        print!("{}", mlp2rtl::explore::table(&e.front, dev));
        if let Some(d) = &e.default {
            println!(
                "default design (default budget, latency objective): {} cycles ({:.1} ns), {} LUT, {} DSP",
                d.latency_cycles, d.latency_ns, d.lut, d.dsp
            );
        }
        if let Some(p) = &svg {
            println!("plot: {}", p.display());
        }
    }
    Ok(())
}
