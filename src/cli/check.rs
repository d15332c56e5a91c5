//! `mlp2rtl check`: validate a model and print its summary.

use mlp2rtl::error::Result;
use mlp2rtl::model::{ActFunc, LayerKind, Network};

pub fn run(net: &Network) -> Result<()> {
    println!(
        "model {} (hash {}), from {}",
        net.name, net.hash, net.source
    );
    println!("input: {} × {}", net.input.size, net.input.fmt);
    println!(
        "{:>3}  {:<16} {:<10} {:>9}  {:<36} {:>8}  accumulator",
        "#", "name", "type", "shape", "formats", "nonzero"
    );
    for l in &net.layers {
        let shape = format!("{}→{}", l.n_in, l.n_out);
        match &l.kind {
            LayerKind::Dense(d) => {
                let formats = format!(
                    "w {} b {} → {}",
                    d.w_fmt,
                    if d.bias.is_some() {
                        d.b_fmt.to_string()
                    } else {
                        "-".into()
                    },
                    d.result
                );
                println!(
                    "{:>3}  {:<16} {:<10} {:>9}  {:<36} {:>8}  {} ({})",
                    l.index,
                    l.name,
                    "dense",
                    shape,
                    formats,
                    format!("{}/{}", d.nonzero_weights(), l.n_in * l.n_out),
                    d.acc,
                    if d.acc_auto {
                        "auto, exact"
                    } else {
                        "explicit, wraps"
                    }
                );
            }
            LayerKind::Act(a) => {
                let f = match &a.func {
                    ActFunc::Table(t) => format!(
                        "→ {} (table {}×{}, range 2^{})",
                        a.out, t.size, t.fmt, t.range_log2
                    ),
                    ActFunc::Exact(_) => format!("→ {} (exact)", a.out),
                    _ => format!("→ {}", a.out),
                };
                println!(
                    "{:>3}  {:<16} {:<10} {:>9}  {:<36} {:>8}  -",
                    l.index,
                    l.name,
                    l.type_name(),
                    shape,
                    f,
                    "-"
                );
            }
        }
    }
    println!("output: {} × {}", net.output_size(), net.output_fmt());
    let total: usize = net
        .layers
        .iter()
        .map(|l| {
            if let LayerKind::Dense(d) = &l.kind {
                d.nonzero_weights()
            } else {
                0
            }
        })
        .sum();
    println!("non-zero weights: {total}");
    Ok(())
}
