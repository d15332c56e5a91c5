//! `mlp2rtl targets` and `mlp2rtl passes`.

use mlp2rtl::error::Result;

pub fn run() -> Result<()> {
    println!(
        "{:<12} {:<22} {:>8} {:>8} {:>6} {:>7} {:>7}  family",
        "target", "part", "LUT", "FF", "DSP", "BRAM36", "LUTRAM"
    );
    for d in mlp2rtl::target::DEVICES {
        println!(
            "{:<12} {:<22} {:>8} {:>8} {:>6} {:>7} {:>7}  {}",
            d.name, d.part, d.lut, d.ff, d.dsp, d.bram36, d.lutram, d.family
        );
    }
    Ok(())
}

/// `mlp2rtl passes`: the compiler's passes in the order they run.
pub fn passes() -> Result<()> {
    for p in mlp2rtl::passes::PASSES {
        println!("{:<10} {}", p.name, p.description);
    }
    Ok(())
}
