//! The F1TENTH race track: the race line (waypoint CSV), the map (occupancy PNG and its YAML),
//! the controller's 64 inputs built from the race line, the input/output normalisation of the
//! network (min/max rows of the training statistics), lap timing, the distance to the race line,
//! and the crash check. Every quirk of the simulator the network was trained and tested in is
//! kept on purpose (docs/closed-loop.md).

use super::f1tenth::{Params, State};
use crate::error::{Error, ErrorKind, Result};
use std::path::{Path, PathBuf};

/// Every `DECIMATION`-th row of the race line is a waypoint.
pub const DECIMATION: usize = 4;
/// Waypoints ahead of the car that the network sees.
pub const LOOK_AHEAD: usize = 20;
/// A lap completes at a 50 Hz sample closer than this to the first one [m] ...
pub const LAP_RADIUS: f64 = 1.0;
/// ... more than this after the previous such sample [s].
pub const LAP_MIN_GAP: f64 = 5.0;
/// Map pixels at or below this grey level are occupied.
pub const OCCUPIED_AT_MOST: u8 = 128;
/// The crash box is stretched forward by v times this [s].
pub const TTC: f64 = 0.005;

fn bad(src: &str, m: String) -> Error {
    Error::new(ErrorKind::Usage, format!("{src}: {m}"))
}

/// One row of the race-line CSV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub s: f64,
    pub x: f64,
    pub y: f64,
    pub psi: f64,
    pub kappa: f64,
    pub vx: f64,
    pub ax: f64,
}

/// The data rows of a race-line CSV (`#s_m,x_m,y_m,psi_rad,kappa_radpm,vx_mps,ax_mps2`; lines
/// starting with `#` are comments), all of them.
pub fn read_rows(path: &Path) -> Result<Vec<Row>> {
    let src = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        if f.len() != 7 {
            return Err(bad(
                &src,
                format!(
                    "line {}: {} fields; expected 7 (s_m, x_m, y_m, psi_rad, kappa_radpm, vx_mps, ax_mps2)",
                    n + 1,
                    f.len()
                ),
            ));
        }
        const NAMES: [&str; 7] = [
            "s_m",
            "x_m",
            "y_m",
            "psi_rad",
            "kappa_radpm",
            "vx_mps",
            "ax_mps2",
        ];
        let mut v = [0.0; 7];
        for (k, (s, name)) in f.iter().zip(NAMES).enumerate() {
            v[k] = match s.parse::<f64>() {
                Ok(x) if x.is_finite() => x,
                _ => {
                    return Err(bad(
                        &src,
                        format!(
                            "line {}: field {name} = `{s}` is not a finite number",
                            n + 1
                        ),
                    ));
                }
            };
        }
        rows.push(Row {
            s: v[0],
            x: v[1],
            y: v[2],
            psi: v[3],
            kappa: v[4],
            vx: v[5],
            ax: v[6],
        });
    }
    if rows.len() < 2 * DECIMATION * (LOOK_AHEAD + 2) {
        return Err(bad(
            &src,
            format!(
                "{} data rows; a race line needs at least {}",
                rows.len(),
                2 * DECIMATION * (LOOK_AHEAD + 2)
            ),
        ));
    }
    Ok(rows)
}

/// A waypoint the controller sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    pub x: f64,
    pub y: f64,
    /// Heading of the line, atan2 convention (the file's psi_rad).
    pub psi: f64,
    /// Suggested speed times the speed factor [m/s].
    pub vx: f64,
}

/// The controller's waypoints: the first data row dropped (the simulator's loader reads it as
/// the header), vx × `speed_factor`, every 4th row from the first remaining one, repeated (x, y)
/// removed (first kept). Closed: indices wrap.
pub fn controller_waypoints(rows: &[Row], speed_factor: f64) -> Vec<Waypoint> {
    let mut out: Vec<Waypoint> = Vec::new();
    for r in rows[1..].iter().step_by(DECIMATION) {
        if out.iter().any(|w| w.x == r.x && w.y == r.y) {
            continue;
        }
        out.push(Waypoint {
            x: r.x,
            y: r.y,
            psi: r.psi,
            vx: r.vx * speed_factor,
        });
    }
    out
}

/// The race line of the distance metric: every 4th data row from the first (all rows kept),
/// as an open polyline.
pub fn metric_line(rows: &[Row]) -> Vec<(f64, f64)> {
    rows.iter()
        .step_by(DECIMATION)
        .map(|r| (r.x, r.y))
        .collect()
}

/// The index of the waypoint nearest (x, y) (the first on ties).
pub fn nearest(wps: &[Waypoint], x: f64, y: f64) -> usize {
    let mut best = 0;
    let mut bd = f64::INFINITY;
    for (i, w) in wps.iter().enumerate() {
        let d = (w.x - x).powi(2) + (w.y - y).powi(2);
        if d < bd {
            bd = d;
            best = i;
        }
    }
    best
}

/// Rounds to 4 decimals, halves to even (numpy's round).
pub fn round4(v: f64) -> f64 {
    (v * 1e4).round_ties_even() / 1e4
}

/// The network's 64 raw (not normalised) inputs in its order: the 20 waypoints after the
/// nearest one, relative to the car (x forward, y left, each rounded to 4 decimals), their
/// speeds, then ψ̇, v, β, δ.
pub fn network_inputs(wps: &[Waypoint], s: &State) -> [f64; 64] {
    let n = wps.len();
    let k = nearest(wps, s.x, s.y);
    let (sn, cs) = s.psi.sin_cos();
    let mut out = [0.0; 64];
    for j in 0..LOOK_AHEAD {
        let w = &wps[(k + 1 + j) % n];
        let (dx, dy) = (w.x - s.x, w.y - s.y);
        out[j] = round4(dx * cs + dy * sn);
        out[LOOK_AHEAD + j] = round4(-dx * sn + dy * cs);
        out[2 * LOOK_AHEAD + j] = w.vx;
    }
    out[60] = s.psi_dot;
    out[61] = s.v;
    out[62] = s.beta;
    out[63] = s.delta;
    out
}

/// Min-max normalisation to [−1, 1] per named column (`minmax_sym`).
#[derive(Debug, Clone, PartialEq)]
pub struct MinMax {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

impl MinMax {
    /// The `min` and `max` rows of a normalisation CSV (first column the row name, header row
    /// of column names, `#` comments) for the columns `names`, in that order.
    pub fn load(path: &Path, names: &[String]) -> Result<MinMax> {
        let src = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let mut lines = text
            .lines()
            .filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
        let header: Vec<&str> = lines
            .next()
            .ok_or_else(|| bad(&src, "no header row".into()))?
            .split(',')
            .map(str::trim)
            .collect();
        let mut rows: Vec<(String, Vec<&str>)> = Vec::new();
        for l in lines {
            let f: Vec<&str> = l.split(',').map(str::trim).collect();
            rows.push((f[0].to_string(), f));
        }
        let row = |name: &str| -> Result<&Vec<&str>> {
            rows.iter()
                .find(|(n, _)| n == name)
                .map(|(_, f)| f)
                .ok_or_else(|| bad(&src, format!("no `{name}` row")))
        };
        let (mx, mn) = (row("max")?, row("min")?);
        let mut out = MinMax {
            min: vec![],
            max: vec![],
        };
        for name in names {
            let c = header
                .iter()
                .position(|h| h == name)
                .ok_or_else(|| bad(&src, format!("no column `{name}`")))?;
            let get = |r: &Vec<&str>, which: &str| -> Result<f64> {
                r.get(c)
                    .and_then(|v| v.parse::<f64>().ok())
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        bad(
                            &src,
                            format!("column `{name}`, row `{which}`: not a finite number"),
                        )
                    })
            };
            let (lo, hi) = (get(mn, "min")?, get(mx, "max")?);
            if hi <= lo {
                return Err(bad(
                    &src,
                    format!("column `{name}`: max {hi} is not above min {lo}"),
                ));
            }
            out.min.push(lo);
            out.max.push(hi);
        }
        Ok(out)
    }

    /// x_n = −1 + 2(x − min)/(max − min), no clipping.
    pub fn normalize(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(self.min.iter().zip(&self.max))
            .map(|(&v, (&lo, &hi))| -1.0 + 2.0 * (v - lo) / (hi - lo))
            .collect()
    }

    /// y = (y_n + 1)/2 · (max − min) + min.
    pub fn denormalize(&self, y: &[f64]) -> Vec<f64> {
        y.iter()
            .zip(self.min.iter().zip(&self.max))
            .map(|(&v, (&lo, &hi))| (v + 1.0) / 2.0 * (hi - lo) + lo)
            .collect()
    }
}

/// The occupancy map: row 0 at origin y (the image flipped), occupied = grey ≤ 128, outside the
/// image occupied.
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    pub width: usize,
    pub height: usize,
    pub resolution: f64,
    pub origin: (f64, f64),
    /// Row-major, row 0 at origin y.
    pub occupied: Vec<bool>,
}

/// The `resolution` and `origin` of a map YAML and the image it names.
fn read_yaml(path: &Path) -> Result<(PathBuf, f64, (f64, f64))> {
    let src = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut image = None;
    let mut res = None;
    let mut origin = None;
    for line in text.lines() {
        let Some((k, v)) = line.split_once(':') else {
            continue;
        };
        let v = v.trim();
        match k.trim() {
            "image" => image = Some(v.trim_matches(|c| c == '"' || c == '\'').to_string()),
            "resolution" => {
                res = Some(
                    v.parse::<f64>()
                        .ok()
                        .filter(|r| r.is_finite() && *r > 0.0)
                        .ok_or_else(|| {
                            bad(
                                &src,
                                format!("resolution `{v}`: expected a positive number"),
                            )
                        })?,
                )
            }
            "origin" => {
                let inner = v.trim_start_matches('[').trim_end_matches(']');
                let n: Vec<Option<f64>> = inner
                    .split(',')
                    .map(|s| s.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
                    .collect();
                match n.as_slice() {
                    [Some(x), Some(y), ..] => origin = Some((*x, *y)),
                    _ => {
                        return Err(bad(
                            &src,
                            format!("origin `{v}`: expected [x, y, yaw] in metres"),
                        ));
                    }
                }
            }
            _ => {}
        }
    }
    let image = image.ok_or_else(|| bad(&src, "no `image` field".into()))?;
    let res = res.ok_or_else(|| bad(&src, "no `resolution` field".into()))?;
    let origin = origin.ok_or_else(|| bad(&src, "no `origin` field".into()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    Ok((dir.join(image), res, origin))
}

impl Map {
    /// Reads a map YAML (`image`, `resolution`, `origin`) and its PNG.
    pub fn load(yaml: &Path) -> Result<Map> {
        let (png_path, resolution, origin) = read_yaml(yaml)?;
        let src = png_path.display().to_string();
        let bytes = std::fs::read(&png_path).map_err(|e| Error::io(&png_path, e))?;
        let mut dec = png::Decoder::new(std::io::Cursor::new(bytes));
        dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut reader = dec
            .read_info()
            .map_err(|e| bad(&src, format!("not a PNG image: {e}")))?;
        let size = reader
            .output_buffer_size()
            .ok_or_else(|| bad(&src, "image too large".into()))?;
        let mut buf = vec![0u8; size];
        let info = reader
            .next_frame(&mut buf)
            .map_err(|e| bad(&src, format!("cannot decode the image: {e}")))?;
        let (w, h) = (info.width as usize, info.height as usize);
        let ch = match info.color_type {
            png::ColorType::Grayscale => 1,
            png::ColorType::GrayscaleAlpha => 2,
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            png::ColorType::Indexed => {
                return Err(bad(&src, "indexed colour after expansion".into()));
            }
        };
        let mut occupied = vec![false; w * h];
        for r_img in 0..h {
            let row = &buf[r_img * info.line_size..];
            for c in 0..w {
                let px = &row[c * ch..c * ch + ch];
                let grey = if ch >= 3 {
                    ((px[0] as u32 + px[1] as u32 + px[2] as u32) / 3) as u8
                } else {
                    px[0]
                };
                occupied[(h - 1 - r_img) * w + c] = grey <= OCCUPIED_AT_MOST;
            }
        }
        Ok(Map {
            width: w,
            height: h,
            resolution,
            origin,
            occupied,
        })
    }

    /// Is the map occupied at (x, y)? Outside the image: yes.
    pub fn occupied_at(&self, x: f64, y: f64) -> bool {
        let c = ((x - self.origin.0) / self.resolution).floor();
        let r = ((y - self.origin.1) / self.resolution).floor();
        if c < 0.0 || r < 0.0 || c >= self.width as f64 || r >= self.height as f64 {
            return true;
        }
        self.occupied[r as usize * self.width + c as usize]
    }

    /// The crash rule: some point of the car's box (length lf + lr, width `width`, around
    /// (x, y) heading ψ, stretched forward by v·5 ms) is on an occupied pixel. The box is sampled
    /// on a grid of at most 1/4 pixel, edges included.
    pub fn crashed(&self, p: &Params, s: &State) -> bool {
        let half_len = (p.lf + p.lr) / 2.0;
        let half_w = p.width / 2.0;
        let front = half_len + s.v.max(0.0) * TTC;
        let back = -half_len;
        let step = self.resolution / 4.0;
        let nl = ((front - back) / step).ceil() as usize;
        let nw = ((2.0 * half_w) / step).ceil() as usize;
        let (sn, cs) = s.psi.sin_cos();
        for i in 0..=nl {
            let a = back + (front - back) * i as f64 / nl as f64;
            for j in 0..=nw {
                let b = -half_w + 2.0 * half_w * j as f64 / nw as f64;
                let x = s.x + a * cs - b * sn;
                let y = s.y + a * sn + b * cs;
                if self.occupied_at(x, y) {
                    return true;
                }
            }
        }
        false
    }
}

/// Distance from (x, y) to the open polyline (minimum over its segments, projection clamped).
pub fn distance_to_line(line: &[(f64, f64)], x: f64, y: f64) -> f64 {
    let mut best = f64::INFINITY;
    for w in line.windows(2) {
        let ((ax, ay), (bx, by)) = (w[0], w[1]);
        let (dx, dy) = (bx - ax, by - ay);
        let l2 = dx * dx + dy * dy;
        let t = if l2 > 0.0 {
            (((x - ax) * dx + (y - ay) * dy) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (px, py) = (ax + t * dx, ay + t * dy);
        best = best.min(((x - px).powi(2) + (y - py).powi(2)).sqrt());
    }
    best
}

/// Online lap timing on the 50 Hz samples: a lap completes at a sample closer than 1 m to the
/// first sample and more than 5 s after the previous such sample.
#[derive(Debug, Clone, PartialEq)]
pub struct LapTimer {
    start: Option<(f64, f64)>,
    last_near: f64,
    /// Times at which laps completed [s].
    pub completions: Vec<f64>,
}

impl Default for LapTimer {
    fn default() -> Self {
        LapTimer::new()
    }
}

impl LapTimer {
    pub fn new() -> LapTimer {
        LapTimer {
            start: None,
            last_near: 0.0,
            completions: vec![],
        }
    }

    /// Feeds the sample at time t; returns true when it completes a lap.
    pub fn sample(&mut self, t: f64, x: f64, y: f64) -> bool {
        let (x0, y0) = *self.start.get_or_insert((x, y));
        let near = ((x - x0).powi(2) + (y - y0).powi(2)).sqrt() < LAP_RADIUS;
        if !near {
            return false;
        }
        let lap = t - self.last_near > LAP_MIN_GAP;
        self.last_near = t;
        if lap {
            self.completions.push(t);
        }
        lap
    }

    /// Lap times: differences of the completion times, the first from t = 0.
    pub fn lap_times(&self) -> Vec<f64> {
        let mut prev = 0.0;
        self.completions
            .iter()
            .map(|&c| {
                let d = c - prev;
                prev = c;
                d
            })
            .collect()
    }
}

/// A track: race line, map and the name it goes by.
#[derive(Debug, Clone)]
pub struct Track {
    pub name: String,
    pub csv: PathBuf,
    pub rows: Vec<Row>,
    pub map: Map,
}

impl Track {
    /// `RCA2`, `RCA1` (bundled in `dir`) or the path of a `*_wp.csv` with its `<stem>.yaml`
    /// beside it (`X_wp.csv` → `X.yaml`).
    pub fn load(spec: &str, dir: &Path) -> Result<Track> {
        let csv = if spec == "RCA2" || spec == "RCA1" {
            dir.join(format!("{spec}_wp.csv"))
        } else {
            PathBuf::from(spec)
        };
        let stem = csv
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        let base = stem
            .strip_suffix("_wp.csv")
            .or_else(|| stem.strip_suffix(".csv"))
            .ok_or_else(|| {
                Error::new(
                    ErrorKind::Usage,
                    format!(
                        "--track `{spec}`: expected RCA2, RCA1 or a race-line file NAME_wp.csv (with NAME.yaml and its image beside it)"
                    ),
                )
            })?
            .to_string();
        let rows = read_rows(&csv)?;
        let yaml = csv.with_file_name(format!("{base}.yaml"));
        let map = Map::load(&yaml)?;
        Ok(Track {
            name: base,
            csv,
            rows,
            map,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(n: usize) -> Vec<Row> {
        // a circle of radius 5 m, 0.1 m apart, last row = first row
        let r = 5.0;
        let m = n - 1;
        (0..n)
            .map(|i| {
                let a = 2.0 * std::f64::consts::PI * (i % m) as f64 / m as f64;
                Row {
                    s: i as f64 * 0.1,
                    x: r * a.cos(),
                    y: r * a.sin(),
                    psi: a + std::f64::consts::FRAC_PI_2,
                    kappa: 0.2,
                    vx: 2.0 + i as f64 * 0.001,
                    ax: 0.0,
                }
            })
            .collect()
    }

    #[test]
    fn decimation_drops_the_first_row_and_removes_repeats() {
        let rs = rows(314);
        let w = controller_waypoints(&rs, 1.1);
        // rows 1, 5, ..., 313 (= row 0's position, distinct from row 1's): 79 waypoints
        assert_eq!(w.len(), 79);
        assert_eq!(w[0].x, rs[1].x);
        assert_eq!(w[1].x, rs[5].x);
        assert!((w[0].vx - rs[1].vx * 1.1).abs() < 1e-15);
        let m = metric_line(&rs);
        assert_eq!(m.len(), 79);
        assert_eq!(m[0], (rs[0].x, rs[0].y));
        // a repeated position is kept once
        let mut rs2 = rs.clone();
        rs2[9].x = rs2[5].x;
        rs2[9].y = rs2[5].y;
        assert_eq!(controller_waypoints(&rs2, 1.0).len(), 78);
    }

    #[test]
    fn nearest_and_inputs_wrap_around() {
        let rs = rows(314);
        let w = controller_waypoints(&rs, 1.0);
        let n = w.len();
        // the car on the last waypoint, heading along the line
        let last = w[n - 1];
        let s = State {
            x: last.x,
            y: last.y,
            psi: last.psi,
            v: 2.5,
            psi_dot: 0.3,
            beta: 0.01,
            delta: -0.05,
        };
        assert_eq!(nearest(&w, s.x, s.y), n - 1);
        let x = network_inputs(&w, &s);
        // the next waypoint is w[0], then w[1], ...
        let (sn, cs) = s.psi.sin_cos();
        for j in 0..LOOK_AHEAD {
            let p = w[j];
            let (dx, dy) = (p.x - s.x, p.y - s.y);
            assert_eq!(x[j], round4(dx * cs + dy * sn), "x_rel {j}");
            assert_eq!(x[20 + j], round4(-dx * sn + dy * cs), "y_rel {j}");
            assert_eq!(x[40 + j], p.vx);
        }
        // ahead and to the left on a counter-clockwise circle
        assert!(x[0] > 0.0 && x[20] > 0.0, "{} {}", x[0], x[20]);
        assert_eq!(&x[60..], &[0.3, 2.5, 0.01, -0.05]);
        // ties: the first index
        let w2 = vec![
            Waypoint {
                x: 1.0,
                y: 0.0,
                psi: 0.0,
                vx: 1.0,
            },
            Waypoint {
                x: -1.0,
                y: 0.0,
                psi: 0.0,
                vx: 1.0,
            },
        ];
        assert_eq!(nearest(&w2, 0.0, 0.0), 0);
    }

    #[test]
    fn rounding_is_numpy_s() {
        assert_eq!(round4(0.12345), 0.1234);
        assert_eq!(round4(0.12355), 0.1236);
        assert_eq!(round4(-1.00004), -1.0);
        assert_eq!(round4(1.23456), 1.2346);
    }

    #[test]
    fn minmax_round_trip() {
        let n = MinMax {
            min: vec![-2.0, 0.0],
            max: vec![2.0, 10.0],
        };
        assert_eq!(n.normalize(&[-2.0, 10.0]), vec![-1.0, 1.0]);
        assert_eq!(n.normalize(&[0.0, 2.5]), vec![0.0, -0.5]);
        // no clipping
        assert_eq!(n.normalize(&[4.0, 0.0]), vec![2.0, -1.0]);
        assert_eq!(n.denormalize(&[0.0, -0.5]), vec![0.0, 2.5]);
    }

    #[test]
    fn distance_to_open_segments() {
        let l = vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)];
        let near = |a: f64, b: f64| assert!((a - b).abs() < 1e-12, "{a} != {b}");
        near(distance_to_line(&l, 0.5, 0.3), 0.3);
        near(distance_to_line(&l, -0.3, -0.4), 0.5);
        near(distance_to_line(&l, 1.2, 0.5), 0.2);
        // no closing segment from (1, 1) back to (0, 0)
        near(distance_to_line(&l, 0.3, 0.5), 0.5);
    }

    #[test]
    fn laps_complete_near_the_start_after_five_seconds() {
        let mut t = LapTimer::new();
        // leave the start, come back at 16 s and at 31.9 s
        let path = |time: f64| -> (f64, f64) {
            let a = 2.0 * std::f64::consts::PI * (time / 16.0);
            (10.0 * a.sin(), 10.0 * (1.0 - a.cos()))
        };
        let mut laps = vec![];
        for k in 0..2000 {
            let time = k as f64 * 0.02;
            let (x, y) = path(time);
            if t.sample(time, x, y) {
                laps.push(time);
            }
        }
        assert_eq!(laps.len(), 2, "{laps:?}");
        // 1 m on a 10 m radius at 16 s per lap is 0.2546 s before the start point
        assert!((laps[0] - 15.76).abs() < 0.03, "{laps:?}");
        let lt = t.lap_times();
        assert_eq!(lt[0], laps[0]);
        assert!((lt[1] - 16.0).abs() < 0.03, "{lt:?}");
        // standing near the start is no lap
        let mut t = LapTimer::new();
        for k in 0..1000 {
            assert!(!t.sample(k as f64 * 0.02, 0.1, 0.0));
        }
    }

    fn square_map() -> Map {
        // 20 x 20 pixels of 0.05 m, free inside a 1-pixel wall
        let (w, h) = (20, 20);
        let mut occ = vec![false; w * h];
        for r in 0..h {
            for c in 0..w {
                occ[r * w + c] = r == 0 || c == 0 || r == h - 1 || c == w - 1;
            }
        }
        Map {
            width: w,
            height: h,
            resolution: 0.05,
            origin: (-0.5, -0.5),
            occupied: occ,
        }
    }

    #[test]
    fn crash_box() {
        let m = square_map();
        let p = Params::default();
        assert!(m.occupied_at(-0.49, 0.0));
        assert!(!m.occupied_at(-0.44, 0.0));
        assert!(m.occupied_at(5.0, 0.0), "outside the image");
        let s = State::at(0.0, 0.0, 0.0);
        assert!(!m.crashed(&p, &s));
        // half-length 0.165: the front reaches x = 0.45 (the wall) from x = 0.285 + ε
        assert!(!m.crashed(&p, &State::at(0.28, 0.0, 0.0)));
        assert!(m.crashed(&p, &State::at(0.29, 0.0, 0.0)));
        // half-width 0.155 sideways
        assert!(!m.crashed(&p, &State::at(0.0, 0.29, 0.0)));
        assert!(m.crashed(&p, &State::at(0.0, 0.30, 0.0)));
        // turned by 90°, the length is along y
        let s = State::at(0.0, 0.29, std::f64::consts::FRAC_PI_2);
        assert!(m.crashed(&p, &s));
        // stretched forward by v·5 ms
        let s = State {
            v: 4.0,
            ..State::at(0.27, 0.0, 0.0)
        };
        assert!(m.crashed(&p, &s));
    }

    #[test]
    fn the_bundled_rca2() {
        let dir =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("models/upstream/f1tenth-64-64-64-2/track");
        let t = Track::load("RCA2", &dir).unwrap();
        assert_eq!(t.name, "RCA2");
        assert_eq!(t.rows.len(), 914);
        let w = controller_waypoints(&t.rows, 1.1);
        assert_eq!(w.len(), 229);
        assert_eq!(w[0].x, t.rows[1].x);
        assert_eq!(w[228].x, t.rows[913].x);
        assert_eq!(metric_line(&t.rows).len(), 229);
        assert_eq!((t.map.width, t.map.height), (662, 414));
        assert_eq!(t.map.origin, (-24.252060, -8.117816));
        let p = Params::default();
        // the car stands free on every waypoint, heading along the line
        for (i, p0) in w.iter().enumerate() {
            assert!(
                !t.map.crashed(&p, &State::at(p0.x, p0.y, p0.psi)),
                "waypoint {i}"
            );
        }
        // the default start (a waypoint plus up to 0.2 m in x and y) is near the line
        let d = distance_to_line(&metric_line(&t.rows), -14.3666, 3.8386);
        assert!(d < 0.3, "{d}");
        // a missing file is named
        let e = Track::load("/nonexistent/X_wp.csv", &dir).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/X_wp.csv"), "{e}");
        let e = Track::load("RCA2.txt", &dir).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Usage);
    }

    #[test]
    fn bad_files_are_named_with_the_field() {
        let dir = std::env::temp_dir().join(format!("mlp2rtl-track-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let y = dir.join("M.yaml");
        std::fs::write(&y, "image: M.png\nresolution: fine\norigin: [0, 0, 0]\n").unwrap();
        let e = Map::load(&y).unwrap_err().to_string();
        assert!(
            e.contains("M.yaml") && e.contains("resolution `fine`"),
            "{e}"
        );
        std::fs::write(&y, "image: M.png\nresolution: 0.05\n").unwrap();
        let e = Map::load(&y).unwrap_err().to_string();
        assert!(
            e.contains("M.yaml") && e.contains("no `origin` field"),
            "{e}"
        );
        std::fs::write(&y, "image: M.png\nresolution: 0.05\norigin: [0, 0, 0]\n").unwrap();
        std::fs::write(dir.join("M.png"), b"not a png").unwrap();
        let e = Map::load(&y).unwrap_err().to_string();
        assert!(e.contains("M.png") && e.contains("not a PNG"), "{e}");
        let ni = dir.join("ni.csv");
        std::fs::write(&ni, "# c\n,a,b\nmax,1,2\nmin,0,x\n").unwrap();
        let n = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(
            MinMax::load(&ni, &n(&["a"])).unwrap(),
            MinMax {
                min: vec![0.0],
                max: vec![1.0]
            }
        );
        let e = MinMax::load(&ni, &n(&["b"])).unwrap_err().to_string();
        assert!(
            e.contains("ni.csv") && e.contains("column `b`, row `min`"),
            "{e}"
        );
        let e = MinMax::load(&ni, &n(&["c"])).unwrap_err().to_string();
        assert!(e.contains("no column `c`"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
