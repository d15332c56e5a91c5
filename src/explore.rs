//! `mlp2rtl explore`: the latency–LUT–DSP trade-off a model can reach on a target. Every
//! layer's options are evaluated once; the scheduler then chooses a plan under a sweep of
//! budgets (DSP and LUT shares of the device, both objectives), and the points no other point
//! beats in latency, LUTs and DSPs together form the Pareto front.

use crate::error::Result;
use crate::estimate::estimate;
use crate::model::Network;
use crate::passes::schedule::{Budget, Objective, Options, candidates, choose};
use crate::target::Device;

/// One reachable design point.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Point {
    /// The budget that produced it (`--budget` syntax) and the objective.
    pub budget: String,
    pub objective: String,
    pub latency_cycles: u32,
    pub latency_ns: f64,
    pub ii: u32,
    pub lut: u64,
    pub ff: u64,
    pub dsp: u64,
    pub bram18: u64,
}

/// DSP shares of the device swept (percent).
const DSP_PCT: [f64; 12] = [
    0.0, 2.5, 5.0, 7.5, 9.0, 12.5, 15.0, 20.0, 30.0, 50.0, 75.0, 100.0,
];
/// LUT shares swept (percent).
const LUT_PCT: [f64; 4] = [12.5, 25.0, 50.0, 100.0];

/// Every distinct point of the sweep, and the Pareto front among them (latency, LUT, DSP).
pub fn explore(net: &Network, dev: &Device, clock_mhz: f64) -> Result<(Vec<Point>, Vec<Point>)> {
    let full = Budget {
        lut: dev.lut,
        ff: dev.ff,
        dsp: dev.dsp,
        bram18: dev.bram18(),
    };
    let base = Options {
        clock_mhz,
        objective: Objective::Latency,
        budget: full,
        max_latency_ns: None,
    };
    let cands = candidates(net, dev, &base)?;
    let mut all: Vec<Point> = Vec::new();
    for obj in [Objective::Latency, Objective::Area] {
        for &lp in &LUT_PCT {
            for &dp in &DSP_PCT {
                let budget = Budget {
                    lut: (dev.lut as f64 * lp / 100.0).floor() as u64,
                    ff: dev.ff,
                    dsp: (dev.dsp as f64 * dp / 100.0).floor() as u64,
                    bram18: dev.bram18(),
                };
                let opts = Options {
                    objective: obj,
                    budget,
                    ..base.clone()
                };
                // a budget nothing fits is simply not a point
                let Ok(s) = choose(net, dev, &opts, &cands) else {
                    continue;
                };
                let (r, _) = estimate(&s.dp, dev);
                let p = Point {
                    budget: format!("lut={lp}%,dsp={dp}%,bram=100%,ff=100%"),
                    objective: match obj {
                        Objective::Latency => "latency".into(),
                        Objective::Area => "area".into(),
                    },
                    latency_cycles: s.dp.latency,
                    latency_ns: s.dp.latency as f64 * 1000.0 / clock_mhz,
                    ii: s.dp.ii,
                    lut: r.lut,
                    ff: r.ff,
                    dsp: r.dsp,
                    bram18: r.bram18,
                };
                let same = |q: &Point| {
                    (q.latency_cycles, q.lut, q.dsp, q.bram18, q.ff)
                        == (p.latency_cycles, p.lut, p.dsp, p.bram18, p.ff)
                };
                if !all.iter().any(same) {
                    all.push(p);
                }
            }
        }
    }
    let front = pareto(&all);
    Ok((all, front))
}

/// The points that no other point matches or beats in latency, LUTs and DSPs with one of them
/// strictly better; sorted by latency.
pub fn pareto(pts: &[Point]) -> Vec<Point> {
    let key = |p: &Point| (p.latency_cycles, p.lut, p.dsp);
    let mut front: Vec<Point> = pts
        .iter()
        .filter(|p| {
            let (l, u, d) = key(p);
            !pts.iter().any(|q| {
                let (l2, u2, d2) = key(q);
                l2 <= l && u2 <= u && d2 <= d && (l2, u2, d2) != (l, u, d)
            })
        })
        .cloned()
        .collect();
    front.sort_by_key(|p| (p.latency_cycles, p.lut, p.dsp));
    front.dedup_by_key(|p| key(p));
    front
}

/// The front as a table.
pub fn table(front: &[Point], dev: &Device) -> String {
    let mut s = format!(
        "{:>8} {:>9} {:>8} {:>14} {:>14} {:>12} {:>12}   budget / objective\n",
        "cycles", "ns", "II", "LUT", "FF", "DSP", "BRAM18"
    );
    for p in front {
        s.push_str(&format!(
            "{:>8} {:>9.1} {:>8} {:>7} ({:>4.1}%) {:>7} ({:>4.1}%) {:>4} ({:>4.1}%) {:>4} ({:>4.1}%)   {} / {}\n",
            p.latency_cycles,
            p.latency_ns,
            p.ii,
            p.lut,
            100.0 * p.lut as f64 / dev.lut as f64,
            p.ff,
            100.0 * p.ff as f64 / dev.ff as f64,
            p.dsp,
            100.0 * p.dsp as f64 / dev.dsp as f64,
            p.bram18,
            100.0 * p.bram18 as f64 / dev.bram18() as f64,
            p.budget,
            p.objective
        ));
    }
    s
}

/// An SVG plot of latency (ns, log scale) against LUTs; each front point is labelled with its
/// DSP count, the other points of the sweep are grey.
pub fn svg(name: &str, dev: &Device, all: &[Point], front: &[Point]) -> String {
    let (w, h, ml, mr, mt, mb) = (720.0, 480.0, 70.0, 20.0, 40.0, 50.0);
    let xmax = all.iter().map(|p| p.lut).max().unwrap_or(1).max(1) as f64 * 1.05;
    let lat: Vec<f64> = all.iter().map(|p| p.latency_ns.max(0.1)).collect();
    let lmin = lat.iter().cloned().fold(f64::MAX, f64::min).min(1e9);
    let lmax = lat.iter().cloned().fold(0.0, f64::max).max(lmin * 1.5);
    let (y0, y1) = ((lmin / 1.2).log10(), (lmax * 1.2).log10());
    let px = |lut: u64| ml + (w - ml - mr) * lut as f64 / xmax;
    let py = |ns: f64| mt + (h - mt - mb) * (1.0 - (ns.max(0.1).log10() - y0) / (y1 - y0));
    let mut s = String::new();
    s.push_str(&format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"11\">\n"
    ));
    s.push_str("<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
    s.push_str(&format!(
        "<text x=\"{}\" y=\"20\" font-size=\"14\" text-anchor=\"middle\">{} on {}: latency against LUTs (labels: DSP48 slices)</text>\n",
        w / 2.0,
        xml(name),
        xml(dev.name)
    ));
    // axes
    s.push_str(&format!(
        "<line x1=\"{ml}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n<line x1=\"{ml}\" y1=\"{mt}\" x2=\"{ml}\" y2=\"{}\" stroke=\"black\"/>\n",
        h - mb,
        w - mr,
        h - mb,
        h - mb
    ));
    for k in 0..=5 {
        let v = (xmax / 5.0 * k as f64) as u64;
        let x = px(v);
        s.push_str(&format!(
            "<line x1=\"{x:.1}\" y1=\"{}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"black\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{v}</text>\n",
            h - mb,
            h - mb + 4.0,
            h - mb + 16.0
        ));
    }
    let mut d = 10f64.powf(y0.floor());
    while d <= 10f64.powf(y1) {
        for m in [1.0, 2.0, 5.0] {
            let v = d * m;
            if v.log10() >= y0 && v.log10() <= y1 {
                let y = py(v);
                s.push_str(&format!(
                    "<line x1=\"{}\" y1=\"{y:.1}\" x2=\"{ml}\" y2=\"{y:.1}\" stroke=\"black\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{v}</text>\n",
                    ml - 4.0,
                    ml - 6.0,
                    y + 4.0
                ));
            }
        }
        d *= 10.0;
    }
    s.push_str(&format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">LUTs (estimate)</text>\n<text x=\"16\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 16 {})\">latency (ns, log scale)</text>\n",
        (ml + w - mr) / 2.0,
        h - 12.0,
        h / 2.0,
        h / 2.0
    ));
    for p in all {
        s.push_str(&format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3\" fill=\"#bbb\"/>\n",
            px(p.lut),
            py(p.latency_ns)
        ));
    }
    let pts: Vec<String> = front
        .iter()
        .map(|p| format!("{:.1},{:.1}", px(p.lut), py(p.latency_ns)))
        .collect();
    s.push_str(&format!(
        "<polyline points=\"{}\" fill=\"none\" stroke=\"#1f77b4\" stroke-dasharray=\"4 3\"/>\n",
        pts.join(" ")
    ));
    for p in front {
        let (x, y) = (px(p.lut), py(p.latency_ns));
        s.push_str(&format!(
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4\" fill=\"#1f77b4\"/><text x=\"{:.1}\" y=\"{:.1}\">{} DSP</text>\n",
            x + 6.0,
            y - 6.0,
            p.dsp
        ));
    }
    s.push_str("</svg>\n");
    s
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
