//! `mlp2rtl explore`: the latency–LUT–DSP trade-off a model can reach on a target. Every
//! layer's options are evaluated once; the scheduler then chooses a plan under a sweep of
//! budgets (DSP and LUT shares of the device, both objectives), and the points no other point
//! beats in latency, LUTs and DSPs together form the Pareto front.

use crate::error::Result;
use crate::model::Network;
use crate::passes::schedule::{
    Budget, Candidates, Objective, Options, candidates, check_lower_bound, choose_plan,
};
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

/// What `explore` finds.
pub struct Exploration {
    /// Every distinct point of the sweep.
    pub all: Vec<Point>,
    /// The Pareto front among them (latency, LUT, DSP).
    pub front: Vec<Point>,
    /// The design a compile with the default budget and objective gives (None: it does not fit).
    pub default: Option<Point>,
}

/// Every distinct point of the sweep, the Pareto front among them (latency, LUT, DSP), and the
/// default design.
pub fn explore(net: &Network, dev: &Device, clock_mhz: f64) -> Result<Exploration> {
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
        // (each point is chosen from these prices alone, so every count is priced)
        every_dsp_count: true,
    };
    // a model that cannot fit even the whole device is refused before anything is priced
    check_lower_bound(net, dev, &base)?;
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
                let Some(p) = point(
                    net,
                    dev,
                    &opts,
                    &cands,
                    format!("lut={lp}%,dsp={dp}%,bram=100%,ff=100%"),
                ) else {
                    continue;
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
    let default = point(
        net,
        dev,
        &Options {
            budget: Budget::default_for(dev),
            ..base.clone()
        },
        &cands,
        "default".into(),
    );
    Ok(Exploration {
        all,
        front,
        default,
    })
}

/// The design `choose` picks under `opts`, as a point (None when nothing fits).
fn point(
    net: &Network,
    dev: &Device,
    opts: &Options,
    cands: &Candidates,
    budget: String,
) -> Option<Point> {
    let (_, f) = choose_plan(net, dev, opts, cands).ok()?;
    let r = f.total;
    Some(Point {
        budget,
        objective: match opts.objective {
            Objective::Latency => "latency".into(),
            Objective::Area => "area".into(),
        },
        latency_cycles: f.latency,
        latency_ns: f.latency as f64 * 1000.0 / opts.clock_mhz,
        ii: f.ii,
        lut: r.lut,
        ff: r.ff,
        dsp: r.dsp,
        bram18: r.bram18,
    })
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

/// One DSP cap of the plot: the fastest design for each LUT count among the swept points with at
/// most `max_dsp` DSP slices, as a staircase (LUTs ascending, latency strictly falling).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Staircase {
    pub label: String,
    pub max_dsp: u64,
    pub steps: Vec<Point>,
}

/// The staircases for no DSPs, a quarter, half and all of the device's DSP slices (caps that
/// give the same staircase as a smaller cap are left out).
pub fn staircases(all: &[Point], dev: &Device) -> Vec<Staircase> {
    let caps = [
        ("no DSP".to_string(), 0),
        (format!("≤ {} DSP (¼)", dev.dsp / 4), dev.dsp / 4),
        (format!("≤ {} DSP (½)", dev.dsp / 2), dev.dsp / 2),
        (format!("≤ {} DSP (all)", dev.dsp), dev.dsp),
    ];
    let mut out: Vec<Staircase> = Vec::new();
    for (label, max_dsp) in caps {
        let mut pts: Vec<&Point> = all.iter().filter(|p| p.dsp <= max_dsp).collect();
        pts.sort_by_key(|p| (p.lut, p.latency_cycles, p.dsp));
        let mut steps: Vec<Point> = Vec::new();
        for p in pts {
            if steps
                .last()
                .is_none_or(|q| p.latency_cycles < q.latency_cycles)
            {
                steps.push(p.clone());
            }
        }
        if steps.is_empty() || out.last().is_some_and(|o| o.steps == steps) {
            continue;
        }
        out.push(Staircase {
            label,
            max_dsp,
            steps,
        });
    }
    out
}

const COLOURS: [&str; 4] = ["#d62728", "#ff7f0e", "#2ca02c", "#1f77b4"];

/// An SVG plot of latency (ns, log scale) against LUTs: per DSP cap the staircase of the fastest
/// design for each LUT count (coloured, with a legend), every swept point in grey, the device's
/// LUT capacity and the default budget's LUTs as vertical lines, the default design ringed.
/// Each step is labelled with its DSP count where the label does not cover another.
pub fn svg(name: &str, dev: &Device, all: &[Point], default: Option<&Point>) -> String {
    let (w, h, ml, mr, mt, mb) = (760.0, 500.0, 70.0, 190.0, 40.0, 50.0);
    let xmax = all
        .iter()
        .map(|p| p.lut)
        .chain([dev.lut])
        .max()
        .unwrap_or(1)
        .max(1) as f64
        * 1.05;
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
        "<text x=\"{}\" y=\"20\" font-size=\"14\" text-anchor=\"middle\">{} on {}: the fastest design for a LUT count, per DSP cap</text>\n",
        (ml + w - mr) / 2.0,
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
    // ticks at round numbers: a step of 1, 2 or 5 times a power of ten, five to ten of them
    let mut step = 10f64.powf((xmax / 10.0).log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if xmax / (step * m) <= 10.0 {
            step *= m;
            break;
        }
    }
    for k in 0..=((xmax / step) as u64) {
        let v = (step * k as f64) as u64;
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
    // capacity lines: the device, and the default budget's half of it
    for (lut, what) in [(dev.lut, "device LUTs"), (dev.lut / 2, "default budget")] {
        let x = px(lut);
        s.push_str(&format!(
            "<line x1=\"{x:.1}\" y1=\"{mt}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#888\" stroke-dasharray=\"2 3\"/><text x=\"{:.1}\" y=\"{}\" fill=\"#555\" transform=\"rotate(-90 {:.1} {})\" text-anchor=\"end\">{what} ({lut})</text>\n",
            h - mb,
            x - 3.0,
            mt + 4.0,
            x - 3.0,
            mt + 4.0
        ));
    }
    for p in all {
        s.push_str(&format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"2.5\" fill=\"#ccc\"/>\n",
            px(p.lut),
            py(p.latency_ns)
        ));
    }
    // label boxes placed so far (x0, y0, x1, y1), and the markers they must not cover
    let mut boxes: Vec<(f64, f64, f64, f64)> = Vec::new();
    let stairs = staircases(all, dev);
    // the widest cap first, so that where a tighter cap's staircase is the same it shows on top
    for (i, st) in stairs.iter().enumerate().rev() {
        let c = COLOURS[i % COLOURS.len()];
        let mut path = String::new();
        for (j, p) in st.steps.iter().enumerate() {
            let (x, y) = (px(p.lut), py(p.latency_ns));
            if j == 0 {
                path.push_str(&format!("M{x:.1},{y:.1}"));
            } else {
                path.push_str(&format!(" H{x:.1} V{y:.1}"));
            }
        }
        // the last step holds on to the right edge
        path.push_str(&format!(" H{:.1}", w - mr));
        s.push_str(&format!(
            "<path d=\"{path}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"1.5\"/>\n"
        ));
        for p in &st.steps {
            let (x, y) = (px(p.lut), py(p.latency_ns));
            s.push_str(&format!(
                "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"3.5\" fill=\"{c}\"/>\n"
            ));
            boxes.push((x - 3.5, y - 3.5, x + 3.5, y + 3.5));
        }
    }
    for (i, st) in stairs.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        for p in &st.steps {
            let (x, y) = (px(p.lut), py(p.latency_ns));
            let text = format!("{} DSP", p.dsp);
            let tw = 6.2 * text.chars().count() as f64;
            let b = (x + 5.0, y - 16.0, x + 5.0 + tw, y - 4.0);
            let overlaps =
                |o: &(f64, f64, f64, f64)| b.0 < o.2 && o.0 < b.2 && b.1 < o.3 && o.1 < b.3;
            if b.2 > w - mr || boxes.iter().any(overlaps) {
                continue;
            }
            boxes.push(b);
            s.push_str(&format!(
                "<text x=\"{:.1}\" y=\"{:.1}\" fill=\"{c}\">{text}</text>\n",
                b.0,
                b.3 - 2.0
            ));
        }
    }
    if let Some(p) = default {
        let (x, y) = (px(p.lut), py(p.latency_ns));
        s.push_str(&format!(
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"7\" fill=\"none\" stroke=\"black\" stroke-width=\"1.5\"/>\n"
        ));
    }
    // legend
    let lx = w - mr + 15.0;
    let mut ly = mt + 10.0;
    for (i, st) in stairs.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        s.push_str(&format!(
            "<line x1=\"{lx}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{c}\" stroke-width=\"2\"/><circle cx=\"{}\" cy=\"{ly}\" r=\"3.5\" fill=\"{c}\"/><text x=\"{}\" y=\"{}\">{}</text>\n",
            lx + 24.0,
            lx + 12.0,
            lx + 30.0,
            ly + 4.0,
            xml(&st.label)
        ));
        ly += 18.0;
    }
    s.push_str(&format!(
        "<circle cx=\"{}\" cy=\"{ly}\" r=\"2.5\" fill=\"#ccc\"/><text x=\"{}\" y=\"{}\">other swept points</text>\n",
        lx + 12.0,
        lx + 30.0,
        ly + 4.0
    ));
    ly += 18.0;
    if default.is_some() {
        s.push_str(&format!(
            "<circle cx=\"{}\" cy=\"{ly}\" r=\"7\" fill=\"none\" stroke=\"black\" stroke-width=\"1.5\"/><text x=\"{}\" y=\"{}\">default design</text>\n",
            lx + 12.0,
            lx + 30.0,
            ly + 4.0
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
