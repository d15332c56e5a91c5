//! The outputs of an F1TENTH closed-loop run: the metrics table (text and JSON), the trace (CSV)
//! and the plot (SVG: the track walls, the race line, the driven paths coloured by their distance
//! to the line, and the lap times).

use super::Kind;
use super::car::{self, CarMetrics, CarTrace, Setup};
use crate::plant::f1tenth::State;
use plotters::prelude::*;
use serde_json::{Value, json};
use std::fmt::Write;

/// What the report says about the run besides the traces.
pub struct CarInfo<'a> {
    pub model: &'a str,
    pub model_hash: &'a str,
    pub setup: &'a Setup,
    pub start: State,
    /// Target device and clock of the RTL (None: no RTL in the loop).
    pub target: Option<(&'a str, f64)>,
    pub float_source: Option<&'a str>,
    pub normalization: &'a str,
    /// `--check` judges this run (the first speed factor of a sweep).
    pub checked: bool,
}

fn r2(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

fn r6(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

/// The controller whose figures count: the RTL when present, else the reference.
pub fn pick(traces: &[CarTrace]) -> usize {
    traces
        .iter()
        .position(|t| t.kind == Kind::Rtl)
        .or_else(|| traces.iter().position(|t| t.kind == Kind::Reference))
        .unwrap_or(0)
}

/// Does the RTL's run equal the reference's (None: no RTL)?
pub fn rtl_equals_reference(traces: &[CarTrace]) -> Option<bool> {
    let r = traces.iter().find(|t| t.kind == Kind::Reference)?;
    let h = traces.iter().find(|t| t.kind == Kind::Rtl)?;
    Some(r.samples == h.samples && r.crashed == h.crashed && r.completions == h.completions)
}

/// The metrics table of one speed factor.
pub fn metrics_text(info: &CarInfo, traces: &[CarTrace], ms: &[CarMetrics]) -> String {
    let mut s = String::new();
    let st = info.setup;
    let _ = writeln!(
        s,
        "closed loop: model {} (hash {}) on the f1tenth plant, track {} ({})",
        info.model,
        info.model_hash,
        st.track.name,
        st.track.csv.display()
    );
    let _ = writeln!(
        s,
        "control 50 Hz, physics step 10 ms (explicit Euler), command delay 80 ms; speed factor {}; {} laps (limit {} s)",
        st.speed_factor,
        st.laps,
        st.max_steps() as f64 * 0.02
    );
    let _ = writeln!(
        s,
        "start x = {:.4} m, y = {:.4} m, ψ = {:.4} rad, at rest; normalisation {}",
        info.start.x, info.start.y, info.start.psi, info.normalization
    );
    if let Some((dev, mhz)) = info.target {
        let _ = writeln!(
            s,
            "RTL: the generated Verilog for {dev} at {mhz} MHz, Verilated, stepped at every control step; equal to the reference at every control step"
        );
    }
    if let Some(f) = info.float_source {
        let _ = writeln!(s, "float: {f} (f64)");
    }
    s.push('\n');
    let row = |s: &mut String, name: &str, vals: Vec<String>| {
        let _ = write!(s, "{name:<24}");
        for v in vals {
            let _ = write!(s, " {v:>12}");
        }
        s.push('\n');
    };
    row(
        &mut s,
        "",
        traces.iter().map(|t| t.kind.label().to_string()).collect(),
    );
    row(
        &mut s,
        "laps completed",
        ms.iter().map(|m| m.laps_completed.to_string()).collect(),
    );
    row(
        &mut s,
        "crashed",
        ms.iter()
            .map(|m| match m.crashed {
                Some(t) => format!("at {t:.2} s"),
                None => "no".into(),
            })
            .collect(),
    );
    row(
        &mut s,
        "mean lap time [s]",
        ms.iter()
            .map(|m| match m.lap_time_mean {
                Some(t) => format!("{t:.3}"),
                None => "-".into(),
            })
            .collect(),
    );
    row(
        &mut s,
        "d_mean [m]",
        ms.iter().map(|m| format!("{:.4}", m.d_mean)).collect(),
    );
    row(
        &mut s,
        "d_max [m]",
        ms.iter().map(|m| format!("{:.4}", m.d_max)).collect(),
    );
    let nl = ms.iter().map(|m| m.lap_times.len()).max().unwrap_or(0);
    for l in 0..nl {
        row(
            &mut s,
            &format!("lap {} [s]", l + 1),
            ms.iter()
                .map(|m| {
                    m.lap_times
                        .get(l)
                        .map(|t| format!("{t:.2}"))
                        .unwrap_or_else(|| "-".into())
                })
                .collect(),
        );
    }
    let cycles: Vec<Option<(u64, u64)>> = ms.iter().map(|m| m.cycles).collect();
    for (name, vals) in super::report::latency_rows(&cycles, info.target.map(|t| t.1)) {
        row(&mut s, name, vals);
    }
    let _ = writeln!(
        s,
        "paper (neural controller, F = 1.1, RCA2): mean lap time {} s, d_mean 0.086 m, d_max 0.317 m",
        car::PAPER_LAP_TIME
    );
    let p = pick(traces);
    if let (Some(m), Some(tr)) = (ms.get(p), traces.get(p)) {
        let f = m.failures(st.laps);
        let what = if info.checked {
            "checks"
        } else {
            "thresholds (not checked at this speed factor)"
        };
        if f.is_empty() {
            let _ = writeln!(
                s,
                "{what} ({}): PASS — {} laps without a crash, mean lap time within {}% of {} s, d_mean ≤ {} m, d_max ≤ {} m",
                tr.kind.label(),
                st.laps,
                car::LAP_TIME_TOLERANCE * 100.0,
                car::PAPER_LAP_TIME,
                car::MAX_D_MEAN,
                car::MAX_D_MAX
            );
        } else {
            let _ = writeln!(s, "{what} ({}): FAIL — {}", tr.kind.label(), f.join("; "));
        }
    }
    s
}

/// One run's figures as JSON.
pub fn run_json(m: &CarMetrics) -> Value {
    json!({
        "laps_completed": m.laps_completed,
        "crashed": m.crashed.is_some(),
        "crash_time_s": m.crashed.map(r2),
        "lap_times_s": m.lap_times.iter().map(|&t| r2(t)).collect::<Vec<_>>(),
        "lap_time_mean_s": m.lap_time_mean.map(r6),
        "d_mean_m": r6(m.d_mean),
        "d_max_m": r6(m.d_max),
    })
}

/// The JSON of one speed factor: per controller (`float`, `reference`, `rtl`) and the run's
/// settings.
pub fn metrics_json(info: &CarInfo, traces: &[CarTrace], ms: &[CarMetrics]) -> Value {
    let mut o = serde_json::Map::new();
    o.insert("model".into(), json!(info.model));
    o.insert("track".into(), json!(info.setup.track.name));
    o.insert("speed_factor".into(), json!(info.setup.speed_factor));
    o.insert("laps".into(), json!(info.setup.laps));
    o.insert(
        "start".into(),
        json!({ "x": info.start.x, "y": info.start.y, "psi": info.start.psi }),
    );
    for (t, m) in traces.iter().zip(ms) {
        o.insert(t.kind.label().to_ascii_lowercase(), run_json(m));
    }
    o.insert(
        "rtl_equals_reference".into(),
        json!(rtl_equals_reference(traces)),
    );
    let rtl = traces
        .iter()
        .zip(ms)
        .find(|(t, _)| t.kind == Kind::Rtl)
        .and_then(|(_, m)| m.cycles);
    o.insert(
        "latency".into(),
        match (rtl, info.target) {
            (Some((_, b)), Some((dev, mhz))) => json!({
                "cycles": b,
                "us": r6(b as f64 / mhz),
                "clock_mhz": mhz,
                "target": dev,
            }),
            _ => Value::Null,
        },
    );
    o.insert(
        "paper".into(),
        json!({"lap_time_mean_s": car::PAPER_LAP_TIME, "d_mean_m": 0.086, "d_max_m": 0.317}),
    );
    let p = pick(traces);
    o.insert(
        "checks".into(),
        json!({
            "controller": traces.get(p).map(|t| t.kind.label().to_ascii_lowercase()),
            "failures": ms.get(p).map(|m| m.failures(info.setup.laps)).unwrap_or_default(),
        }),
    );
    Value::Object(o)
}

/// The trace as CSV: one row per control step (50 Hz), per controller the state read at that
/// step, the command computed from it and the distance to the race line; empty after the
/// controller's run ended.
pub fn trace_csv(traces: &[CarTrace]) -> String {
    let n = traces.iter().map(|t| t.samples.len()).max().unwrap_or(0);
    let mut s = String::with_capacity(n * (8 + 110 * traces.len()));
    s.push('t');
    for t in traces {
        let k = t.kind.label().to_ascii_lowercase();
        for c in [
            "x",
            "y",
            "psi",
            "v",
            "delta",
            "psi_dot",
            "beta",
            "steer_cmd",
            "speed_cmd",
            "d",
        ] {
            let _ = write!(s, ",{k}_{c}");
        }
    }
    s.push('\n');
    for i in 0..n {
        let _ = write!(s, "{:.2}", i as f64 * 0.02);
        for t in traces {
            match t.samples.get(i) {
                Some(p) => {
                    let q = &p.state;
                    let _ = write!(
                        s,
                        ",{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
                        q.x,
                        q.y,
                        q.psi,
                        q.v,
                        q.delta,
                        q.psi_dot,
                        q.beta,
                        p.cmd.steer,
                        p.cmd.speed,
                        p.d
                    );
                }
                None => s.push_str(",,,,,,,,,,"),
            }
        }
        s.push('\n');
    }
    s
}

/// Colour of a distance to the race line: green → yellow → red up to 0.45 m, then purple.
fn d_color(d: f64) -> RGBColor {
    const BINS: [RGBColor; 9] = [
        RGBColor(26, 152, 80),
        RGBColor(102, 189, 99),
        RGBColor(166, 217, 106),
        RGBColor(217, 239, 139),
        RGBColor(254, 224, 139),
        RGBColor(253, 174, 97),
        RGBColor(244, 109, 67),
        RGBColor(215, 48, 39),
        RGBColor(165, 0, 38),
    ];
    let b = (d / 0.05).floor();
    if b >= BINS.len() as f64 {
        RGBColor(118, 42, 131)
    } else {
        BINS[b.max(0.0) as usize]
    }
}

/// The plot: per controller (the RTL, equal to the reference, shares its panel) the map with
/// the walls, the race line and the path coloured by distance; below, the lap times.
pub fn plot_svg(info: &CarInfo, traces: &[CarTrace], ms: &[CarMetrics]) -> Result<String, String> {
    let mut out = String::new();
    let e = |e: DrawingAreaErrorKind<std::io::Error>| e.to_string();
    let map = &info.setup.track.map;
    let (x0, y0) = map.origin;
    let (x1, y1) = (
        x0 + map.width as f64 * map.resolution,
        y0 + map.height as f64 * map.resolution,
    );
    // the panels: float, then reference (titled with the RTL when it equals it), or the RTL
    let same = rtl_equals_reference(traces) == Some(true);
    let panels: Vec<usize> = traces
        .iter()
        .enumerate()
        .filter(|(_, t)| !(same && t.kind == Kind::Rtl))
        .map(|(i, _)| i)
        .collect();
    // wall cells: occupied pixels with a free neighbour, merged into horizontal runs
    let occ = |r: isize, c: isize| -> bool {
        if r < 0 || c < 0 || r >= map.height as isize || c >= map.width as isize {
            return true;
        }
        map.occupied[r as usize * map.width + c as usize]
    };
    // (first row, last row + 1, first column, last column + 1); a run continues the rectangle
    // of the row below when it spans the same columns
    let mut walls: Vec<(usize, usize, usize, usize)> = Vec::new();
    let mut open: std::collections::BTreeMap<(usize, usize), usize> = Default::default();
    for r in 0..map.height as isize {
        let mut next_open = std::collections::BTreeMap::new();
        let mut run: Option<usize> = None;
        for c in 0..=map.width as isize {
            let edge = c < map.width as isize
                && occ(r, c)
                && (!occ(r - 1, c) || !occ(r + 1, c) || !occ(r, c - 1) || !occ(r, c + 1));
            match (edge, run) {
                (true, None) => run = Some(c as usize),
                (false, Some(a)) => {
                    let key = (a, c as usize);
                    let i = match open.get(&key) {
                        Some(&i) => {
                            walls[i].1 = r as usize + 1;
                            i
                        }
                        None => {
                            walls.push((r as usize, r as usize + 1, a, c as usize));
                            walls.len() - 1
                        }
                    };
                    next_open.insert(key, i);
                    run = None;
                }
                _ => {}
            }
        }
        open = next_open;
    }
    let n_panels = panels.len().max(1);
    let width = 700 * n_panels as u32;
    {
        let root = SVGBackend::with_string(&mut out, (width, 760)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        let title = format!(
            "{} on {} at speed factor {}: paths coloured by distance to the race line (0.05 m steps; purple > 0.45 m)",
            info.model, info.setup.track.name, info.setup.speed_factor
        );
        let (top, rest) = root.split_vertically(36);
        top.titled(&title, ("sans-serif", 17)).map_err(e)?;
        let (maps, laps) = rest.split_vertically(470);
        let areas = maps.split_evenly((1, n_panels));
        for (area, &i) in areas.iter().zip(&panels) {
            let tr = &traces[i];
            let m = &ms[i];
            let name = match tr.kind {
                Kind::Float => "float network".to_string(),
                Kind::Reference if same => "fixed-point reference = RTL".to_string(),
                Kind::Reference => "fixed-point reference".to_string(),
                Kind::Rtl => "RTL (Verilator)".to_string(),
            };
            let cap = format!(
                "{name}: {} laps{}, d_mean {:.3} m, d_max {:.3} m",
                m.laps_completed,
                m.crashed
                    .map(|t| format!(", crashed at {t:.2} s"))
                    .unwrap_or_default(),
                m.d_mean,
                m.d_max
            );
            let mut chart = ChartBuilder::on(area)
                .caption(cap, ("sans-serif", 15))
                .margin(6)
                .x_label_area_size(25)
                .y_label_area_size(35)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(e)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("x [m]")
                .y_desc("y [m]")
                .draw()
                .map_err(e)?;
            let res = map.resolution;
            chart
                .draw_series(walls.iter().map(|&(r0, r1, a, b)| {
                    Rectangle::new(
                        [
                            (x0 + a as f64 * res, y0 + r0 as f64 * res),
                            (x0 + b as f64 * res, y0 + r1 as f64 * res),
                        ],
                        RGBColor(60, 60, 60).filled(),
                    )
                }))
                .map_err(e)?;
            chart
                .draw_series(LineSeries::new(
                    info.setup.line.iter().copied(),
                    RGBColor(120, 120, 120).stroke_width(1),
                ))
                .map_err(e)?;
            // the path in pieces of one colour
            let mut piece: Vec<(f64, f64)> = vec![];
            let mut col = None;
            for s in &tr.samples {
                let c = d_color(s.d);
                let p = (s.state.x, s.state.y);
                if col != Some(c) {
                    if let Some(cc) = col {
                        piece.push(p);
                        chart
                            .draw_series(LineSeries::new(
                                std::mem::take(&mut piece),
                                cc.stroke_width(2),
                            ))
                            .map_err(e)?;
                    }
                    col = Some(c);
                }
                piece.push(p);
            }
            if let Some(cc) = col
                && piece.len() > 1
            {
                chart
                    .draw_series(LineSeries::new(piece, cc.stroke_width(2)))
                    .map_err(e)?;
            }
            let s0 = info.start;
            chart
                .draw_series(std::iter::once(Circle::new(
                    (s0.x, s0.y),
                    4,
                    BLACK.filled(),
                )))
                .map_err(e)?;
        }
        // lap times
        let n_laps = ms
            .iter()
            .map(|m| m.lap_times.len())
            .max()
            .unwrap_or(0)
            .max(1);
        let all: Vec<f64> = ms.iter().flat_map(|m| m.lap_times.clone()).collect();
        let lo = all
            .iter()
            .copied()
            .fold(car::PAPER_LAP_TIME, f64::min)
            .floor()
            - 0.5;
        let hi = all
            .iter()
            .copied()
            .fold(car::PAPER_LAP_TIME, f64::max)
            .ceil()
            + 0.5;
        let mut chart = ChartBuilder::on(&laps)
            .caption(
                "lap times (the first lap includes the standing start); dashed: the paper's mean, 17.51 s",
                ("sans-serif", 15),
            )
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.5f64..n_laps as f64 + 0.5, lo..hi)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("lap")
            .y_desc("lap time [s]")
            .x_labels(n_laps.min(20))
            .light_line_style(WHITE)
            .draw()
            .map_err(e)?;
        let paper: Vec<(f64, f64)> = (0..=4 * n_laps + 2)
            .step_by(2)
            .map(|i| 0.5 + i as f64 * 0.25)
            .map(|x| (x, car::PAPER_LAP_TIME))
            .collect();
        for w in paper.chunks(2) {
            chart
                .draw_series(LineSeries::new(w.to_vec(), RED.stroke_width(1)))
                .map_err(e)?;
        }
        for (tr, m) in traces.iter().zip(ms) {
            let (c, size) = match tr.kind {
                Kind::Float => (RGBColor(31, 119, 180), 5),
                Kind::Reference => (RGBColor(255, 150, 40), 7),
                Kind::Rtl => (RGBColor(20, 20, 20), 3),
            };
            let pts: Vec<(f64, f64)> = m
                .lap_times
                .iter()
                .enumerate()
                .map(|(i, &t)| (i as f64 + 1.0, t))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(1)))
                .map_err(e)?;
            let label = match tr.kind {
                Kind::Float => "float network",
                Kind::Reference => "fixed-point reference",
                Kind::Rtl => "RTL (Verilator)",
            };
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, size, c.filled())))
                .map_err(e)?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
        root.present().map_err(e)?;
    }
    Ok(out)
}
