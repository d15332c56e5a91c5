//! The outputs of a closed-loop run: the metrics table (text), the trace (CSV) and the plot
//! (SVG: θ, x with its target, and Q over time for every controller).

use super::metrics::{self, Metrics};
use super::scenario::Scenario;
use super::{Kind, Timing, Trace};
use plotters::prelude::*;
use std::fmt::Write;

/// What the header of the report says about the run.
pub struct RunInfo<'a> {
    pub model: &'a str,
    pub model_hash: &'a str,
    pub plant: &'a str,
    pub timing: &'a Timing,
    pub scenario: &'a Scenario,
    /// Target device and clock of the RTL (None: no RTL in the loop).
    pub target: Option<(&'a str, f64)>,
    pub float_source: Option<&'a str>,
}

fn opt_s(v: Option<f64>) -> String {
    v.map(|t| format!("{t:.3}"))
        .unwrap_or_else(|| "never".into())
}

fn eq_name(e: f64) -> &'static str {
    if e > 0.0 { "up" } else { "down" }
}

/// The metrics table, one column per controller, then the checks of the controller that
/// matters most (RTL when present, else the reference).
pub fn metrics_text(info: &RunInfo, traces: &[Trace], ms: &[Metrics]) -> String {
    let mut s = String::new();
    let t = info.timing;
    let _ = writeln!(
        s,
        "closed loop: model {} (hash {}) on the {} plant",
        info.model, info.model_hash, info.plant
    );
    let _ = writeln!(
        s,
        "control {} Hz, integration step {} ms (Euler–Cromer), {} s, scenario {}: {}",
        fmt_num(t.rate_hz),
        fmt_num(t.dt * 1e3),
        fmt_num(t.steps as f64 * t.dt),
        info.scenario.name,
        info.scenario.description
    );
    let i = &info.scenario.initial;
    let _ = writeln!(
        s,
        "initial state θ = {:.4} rad, θ̇ = {:.4} rad/s, x = {:.4} m, ẋ = {:.4} m/s",
        i.theta, i.theta_d, i.x, i.x_d
    );
    if let Some((dev, mhz)) = info.target {
        let _ = writeln!(
            s,
            "RTL: the generated Verilog for {dev} at {} MHz, Verilated, stepped cycle by cycle; equal to the reference at every control step",
            fmt_num(mhz)
        );
    }
    if let Some(f) = info.float_source {
        let _ = writeln!(s, "float: {f} (f64)");
    }
    s.push('\n');
    let cols: Vec<&str> = traces.iter().map(|t| t.kind.label()).collect();
    let row = |s: &mut String, name: &str, vals: Vec<String>| {
        let _ = write!(s, "{name:<30}");
        for v in vals {
            let _ = write!(s, " {v:>14}");
        }
        s.push('\n');
    };
    row(&mut s, "", cols.iter().map(|c| c.to_string()).collect());
    row(
        &mut s,
        "swing-up time [s]",
        ms.iter().map(|m| opt_s(m.swing_up)).collect(),
    );
    row(
        &mut s,
        "max |x| [m]",
        ms.iter().map(|m| format!("{:.4}", m.max_abs_x)).collect(),
    );
    row(
        &mut s,
        "bounces",
        ms.iter().map(|m| m.bounces.to_string()).collect(),
    );
    let cycles: Vec<Option<(u64, u64)>> = ms.iter().map(|m| m.cycles).collect();
    for (name, vals) in latency_rows(&cycles, info.target.map(|t| t.1)) {
        row(&mut s, name, vals);
    }
    let nh = ms.first().map(|m| m.holds.len()).unwrap_or(0);
    for h in 0..nh {
        let hd = &ms[0].holds[h];
        let _ = writeln!(
            s,
            "hold {:.1}–{:.1} s: {}, x* = {:+.3} m",
            hd.start,
            hd.end,
            eq_name(hd.equilibrium),
            hd.position
        );
        row(
            &mut s,
            "  pole at equilibrium after [s]",
            ms.iter().map(|m| opt_s(m.holds[h].reached)).collect(),
        );
        row(
            &mut s,
            "  settling time [s]",
            ms.iter().map(|m| opt_s(m.holds[h].settle)).collect(),
        );
        row(
            &mut s,
            "  position error [mm]",
            ms.iter()
                .map(|m| format!("{:+.2}", m.holds[h].position_error * 1e3))
                .collect(),
        );
        row(
            &mut s,
            "  RMS angle [deg]",
            ms.iter()
                .map(|m| format!("{:.4}", m.holds[h].rms_deg))
                .collect(),
        );
    }
    // the checks
    let pick = traces
        .iter()
        .position(|t| t.kind == Kind::Rtl)
        .or_else(|| traces.iter().position(|t| t.kind == Kind::Reference))
        .unwrap_or(0);
    if let (Some(m), Some(tr)) = (ms.get(pick), traces.get(pick)) {
        let f = m.failures();
        s.push('\n');
        if f.is_empty() {
            let _ = writeln!(
                s,
                "checks ({}): PASS — up within {} s, RMS angle < {}° and |position error| < {} mm at every hold, no bounce, max |x| < {} m",
                tr.kind.label(),
                metrics::MAX_SWING_UP,
                metrics::MAX_RMS_DEG,
                metrics::MAX_POSITION_ERROR * 1e3,
                metrics::MAX_ABS_X
            );
        } else {
            let _ = writeln!(s, "checks ({}): FAIL — {}", tr.kind.label(), f.join("; "));
        }
    }
    s
}

/// A number without trailing zeros (1000, 0.5, 2).
fn fmt_num(v: f64) -> String {
    let t = format!("{v:.6}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    t.to_string()
}

/// The trace as CSV: time, targets, and per controller θ, θ̇, x, ẋ, Q (one row per
/// integration step).
pub fn trace_csv(timing: &Timing, scen: &Scenario, traces: &[Trace]) -> String {
    let n = traces.first().map(|t| t.states.len()).unwrap_or(0);
    let targets = scen.step_targets(timing.dt, n.saturating_sub(1));
    let mut s = String::with_capacity(n * (24 + 80 * traces.len()));
    s.push_str("t,target_equilibrium,target_position");
    for t in traces {
        let k = t.kind.label().to_ascii_lowercase();
        let _ = write!(s, ",{k}_theta,{k}_theta_d,{k}_x,{k}_x_d,{k}_q");
    }
    s.push('\n');
    for (i, &(eq, pos)) in targets.iter().enumerate().take(n) {
        let _ = write!(s, "{:.6},{},{}", i as f64 * timing.dt, eq, pos);
        for t in traces {
            let st = &t.states[i];
            let _ = write!(
                s,
                ",{:.9},{:.9},{:.9},{:.9},{:.9}",
                st.theta, st.theta_d, st.x, st.x_d, t.q[i]
            );
        }
        s.push('\n');
    }
    s
}

fn color(kind: Kind) -> (RGBColor, u32) {
    match kind {
        Kind::Float => (RGBColor(31, 119, 180), 2),
        Kind::Reference => (RGBColor(255, 150, 40), 4),
        Kind::Rtl => (RGBColor(20, 20, 20), 1),
    }
}

fn legend_label(kind: Kind, traces: &[Trace]) -> String {
    match kind {
        Kind::Float => "float network".into(),
        Kind::Reference => "fixed-point reference".into(),
        Kind::Rtl if traces.iter().any(|t| t.kind == Kind::Reference) => {
            "RTL (Verilator; = reference)".into()
        }
        Kind::Rtl => "RTL (Verilator)".into(),
    }
}

/// The plot: θ [deg], x [m] with the target, Q over time.
pub fn plot_svg(info: &RunInfo, traces: &[Trace]) -> Result<String, String> {
    let mut out = String::new();
    let timing = info.timing;
    let n = traces.first().map(|t| t.states.len()).unwrap_or(0);
    let stride = n.div_ceil(2500).max(1);
    let idx: Vec<usize> = (0..n).step_by(stride).chain(n.checked_sub(1)).collect();
    let t_end = (n.saturating_sub(1)) as f64 * timing.dt;
    let targets = info.scenario.step_targets(timing.dt, n.saturating_sub(1));
    let e = |e: DrawingAreaErrorKind<std::io::Error>| e.to_string();
    {
        let root = SVGBackend::with_string(&mut out, (1000, 820)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        let title = format!(
            "{} on the {} plant: {} Hz control, scenario {}",
            info.model,
            info.plant,
            fmt_num(timing.rate_hz),
            info.scenario.name
        );
        let (top, rest) = root.split_vertically(40);
        top.titled(&title, ("sans-serif", 20)).map_err(e)?;
        let panels = rest.split_evenly((3, 1));
        let specs: [(&str, f64, f64); 3] = [
            ("θ [deg]", -180.0, 180.0),
            ("x [m]", -0.2, 0.2),
            ("Q", -1.05, 1.05),
        ];
        for (p, (label, lo, hi)) in panels.iter().zip(specs) {
            let mut chart = ChartBuilder::on(p)
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(60)
                .build_cartesian_2d(0f64..t_end.max(1e-3), lo..hi)
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc("t [s]")
                .y_desc(label)
                .light_line_style(WHITE)
                .draw()
                .map_err(e)?;
            if label.starts_with('x') {
                let pts: Vec<(f64, f64)> = idx
                    .iter()
                    .map(|&i| (i as f64 * timing.dt, targets[i].1))
                    .collect();
                chart
                    .draw_series(LineSeries::new(pts, RED.stroke_width(1)))
                    .map_err(e)?
                    .label("target position")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
            }
            // the thick reference first, the float and the thin RTL over it
            let mut order: Vec<&Trace> = traces.iter().collect();
            order.sort_by_key(|t| match t.kind {
                Kind::Reference => 0,
                Kind::Float => 1,
                Kind::Rtl => 2,
            });
            for tr in order {
                let (c, w) = color(tr.kind);
                let pts: Vec<(f64, f64)> = idx
                    .iter()
                    .map(|&i| {
                        let s = &tr.states[i];
                        let v = match label.chars().next() {
                            Some('θ') => s.theta.to_degrees(),
                            Some('x') => s.x,
                            _ => tr.q[i],
                        };
                        (i as f64 * timing.dt, v)
                    })
                    .collect();
                // θ is drawn in pieces, broken where it wraps from +180° to −180°
                let mut pieces: Vec<Vec<(f64, f64)>> = vec![vec![]];
                for p in pts {
                    let last = pieces.last_mut().expect("one piece");
                    if last.last().is_some_and(|q| (p.1 - q.1).abs() > 180.0) {
                        pieces.push(vec![p]);
                    } else {
                        last.push(p);
                    }
                }
                for (k, piece) in pieces.into_iter().enumerate() {
                    let s = chart
                        .draw_series(LineSeries::new(piece, c.stroke_width(w)))
                        .map_err(e)?;
                    if k == 0 {
                        s.label(legend_label(tr.kind, traces))
                            .legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(w))
                            });
                    }
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(e)?;
        }
        root.present().map_err(e)?;
    }
    Ok(out)
}

/// The latency rows of a metrics table: cycles per run (`a..b` when they vary, `-` without
/// hardware) and, at a clock of `mhz`, the longest in µs.
pub(super) fn latency_rows(
    cycles: &[Option<(u64, u64)>],
    mhz: Option<f64>,
) -> Vec<(&'static str, Vec<String>)> {
    let mut rows = vec![(
        "latency [cycles]",
        cycles
            .iter()
            .map(|c| match c {
                Some((a, b)) if a == b => a.to_string(),
                Some((a, b)) => format!("{a}..{b}"),
                None => "-".into(),
            })
            .collect(),
    )];
    if let Some(mhz) = mhz {
        rows.push((
            "latency [µs]",
            cycles
                .iter()
                .map(|c| match c {
                    Some((_, b)) => format!("{:.3}", *b as f64 / mhz),
                    None => "-".into(),
                })
                .collect(),
        ));
    }
    rows
}
