//! `mlp2rtl check`: validate a model and print its summary.

use mlp2rtl::error::Result;
use mlp2rtl::model::{ActFunc, LayerKind, Network};
use mlp2rtl::quant::Format;

/// A vector's formats: `n × F`, or with per-element formats how many elements have which
/// format (0-bit ones as "0-bit"), held as the layer-wide F.
fn vector_formats(n: usize, f: &Format, elems: Option<&Vec<Format>>) -> String {
    let Some(es) = elems else {
        return format!("{n} × {f}");
    };
    let mut counts: Vec<(String, usize)> = Vec::new();
    for e in es {
        let k = if e.bits == 0 {
            "0-bit".to_string()
        } else {
            e.to_string()
        };
        match counts.iter_mut().find(|c| c.0 == k) {
            Some(c) => c.1 += 1,
            None => counts.push((k, 1)),
        }
    }
    let list: Vec<String> = counts.iter().map(|(k, c)| format!("{c} × {k}")).collect();
    format!("{n} per-element ({}), held as {f}", list.join(", "))
}

pub fn run(net: &Network) -> Result<()> {
    println!(
        "model {} (hash {}), from {}",
        net.name, net.hash, net.source
    );
    println!(
        "input: {}",
        vector_formats(net.input.size, &net.input.fmt, net.input.elems.as_ref())
    );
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
            LayerKind::ArgMax => println!(
                "{:>3}  {:<16} {:<10} {:>9}  {:<36} {:>8}  -",
                l.index,
                l.name,
                "argmax",
                shape,
                if l.n_out == 2 {
                    format!("→ index and maximum, held as {}", l.out_fmt)
                } else {
                    format!("→ {} (index, ties: lowest)", l.out_fmt)
                },
                "-"
            ),
            LayerKind::Softmax(sm) => println!(
                "{:>3}  {:<16} {:<10} {:>9}  {:<36} {:>8}  {}",
                l.index,
                l.name,
                "softmax",
                shape,
                format!("→ {}", l.out_fmt),
                "-",
                format_args!(
                    "{}, exp {}×{}, inv {}×{}, sum {}",
                    if sm.stable { "stable" } else { "latency" },
                    sm.exp_a.len(),
                    sm.exp_fmt,
                    sm.inv.len(),
                    sm.inv_fmt,
                    sm.acc
                )
            ),
            LayerKind::Act(a) => {
                let f = match &a.func {
                    ActFunc::Table(t) => format!(
                        "→ {} (table {}×{}, range 2^{})",
                        a.out, t.size, t.fmt, t.range_log2
                    ),
                    ActFunc::Exact(_) => format!("→ {} (exact)", a.out),
                    _ if a.elems.is_some() => format!("→ per-element, held as {}", a.out),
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
    println!(
        "output: {}",
        vector_formats(net.output_size(), &net.output_fmt(), net.output_elems())
    );
    for l in net.layers.iter().filter(|l| l.out_elems.is_some()) {
        println!(
            "{} output: {}",
            l.name,
            vector_formats(l.n_out, &l.out_fmt, l.out_elems.as_ref())
        );
    }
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
