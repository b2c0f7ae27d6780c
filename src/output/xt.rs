//! x-t diagram: the axial stress `sigma(x, t) = E u_x` (docs/physics.md, "Stress"; paper Eq. 24-25
//! for its steady form) over depth and time for a chosen window of a run, read back from the
//! `/field` channel of a dthsim MCAP file ([`crate::output`], "File layout"). This is the main
//! figure of wave-propagation codes (e.g. elwaspatid): a stress wave is a straight band whose
//! slope is the bar wave speed `a = sqrt(E / rho)`.
//!
//! The figure is a heat map, x = time, y = depth (top of the string at the top), colours
//! diverging and symmetric about zero: compression (negative) blue, tension (positive) red,
//! the scale `+-max|sigma|` of the window's snapshots, with a colour bar in MPa.
//!
//! It needs dense field snapshots: the scenario's `[output] field_rate_hz` (default 50 Hz) must
//! be high for a short window, e.g. `field_rate_hz = 20000.0` for a 10 ms window (200
//! snapshots; a wave crosses a 60 m string in 12 ms). A window with fewer than
//! [`MIN_SNAPSHOTS`] snapshots is refused with an error that says so.
//!
//! Counts are bounded before anything is allocated from them: the file size
//! ([`MAX_FILE_BYTES`], it is read whole), the snapshots in the window ([`MAX_SNAPSHOTS`]) and
//! the nodes of a snapshot ([`MAX_NODES`]). The drawn grid is at most [`MAX_COLUMNS`] x
//! [`MAX_ROWS`] cells (nearest snapshot and node when there are more); equal neighbouring
//! cells of a row are merged so the SVG stays small.

use std::path::Path;

use plotters::prelude::*;

use crate::validation::plot::{diverging, draw_colour_bar, tick_label};

/// Fewest snapshots in a window for a diagram.
pub const MIN_SNAPSHOTS: usize = 5;
/// Most snapshots in a window (a shorter window or a lower `field_rate_hz` is needed above).
pub const MAX_SNAPSHOTS: usize = 100_000;
/// Most nodes per snapshot.
pub const MAX_NODES: usize = 1_000_000;
/// Most snapshot values kept in memory (snapshots x nodes).
pub const MAX_VALUES: usize = 50_000_000;
/// Largest MCAP file read (it is read whole into memory).
pub const MAX_FILE_BYTES: u64 = 4 << 30;
/// Most columns (time) of the drawn grid.
pub const MAX_COLUMNS: usize = 800;
/// Most rows (depth) of the drawn grid.
pub const MAX_ROWS: usize = 400;
/// Colour levels of the map (cells are quantised to these; odd, so that zero is one level).
pub const COLOUR_LEVELS: usize = 129;

/// The field snapshots of a window.
#[derive(Debug, Clone)]
pub struct XtWindow {
    /// Snapshot times in seconds, increasing.
    pub t_s: Vec<f64>,
    /// Node depths in metres (top = 0).
    pub depth_m: Vec<f64>,
    /// Stress in Pa, snapshot-major: `stress_pa[k * depth_m.len() + j]`.
    pub stress_pa: Vec<f64>,
    /// `max |stress|` over the window's snapshots, Pa.
    pub max_abs_pa: f64,
}

/// Reads the `/field` snapshots with `from_s <= t_s <= to_s` from the MCAP file at `path`.
pub fn read_window(path: &Path, from_s: f64, to_s: f64) -> Result<XtWindow, String> {
    let p = path.display();
    if !(from_s.is_finite() && to_s.is_finite() && from_s >= 0.0 && to_s > from_s) {
        return Err(format!(
            "x-t window --from {from_s} --to {to_s}: both must be finite, 0 <= from < to (seconds)"
        ));
    }
    let size = std::fs::metadata(path)
        .map_err(|e| format!("{p}: cannot read: {e}"))?
        .len();
    if size > MAX_FILE_BYTES {
        return Err(format!(
            "{p}: {size} bytes, at most {MAX_FILE_BYTES} are read for an x-t diagram (record a shorter run)"
        ));
    }
    let buf = std::fs::read(path).map_err(|e| format!("{p}: cannot read: {e}"))?;
    let stream =
        mcap::MessageStream::new(&buf).map_err(|e| format!("{p}: not an MCAP file: {e}"))?;
    let mut w = XtWindow {
        t_s: Vec::new(),
        depth_m: Vec::new(),
        stress_pa: Vec::new(),
        max_abs_pa: 0.0,
    };
    let mut field_seen = 0usize;
    for (k, m) in stream.enumerate() {
        let m = m.map_err(|e| {
            if k == 0 {
                format!("{p}: not an MCAP file written by dthsim run: {e}")
            } else {
                format!("{p}: bad MCAP record after {k} messages: {e}")
            }
        })?;
        if m.channel.topic != "/field" {
            continue;
        }
        field_seen += 1;
        let text = std::str::from_utf8(&m.data)
            .map_err(|_| format!("{p}: /field message at {} ns is not UTF-8 JSON", m.log_time))?;
        let t = json_number(text, "t_s").unwrap_or(m.log_time as f64 * 1e-9);
        if t < from_s || t > to_s {
            continue;
        }
        if w.t_s.len() >= MAX_SNAPSHOTS {
            return Err(format!(
                "{p}: more than {MAX_SNAPSHOTS} /field snapshots in {from_s} .. {to_s} s: choose a shorter window"
            ));
        }
        let bad = |what: &str| format!("{p}: /field message at t = {t} s: {what}");
        let stress = json_array(text, "stress_pa", MAX_NODES).map_err(|e| bad(&e))?;
        if w.t_s.is_empty() {
            w.depth_m = json_array(text, "depth_m", MAX_NODES).map_err(|e| bad(&e))?;
            if w.depth_m.len() < 2 {
                return Err(bad("fewer than 2 nodes in depth_m"));
            }
        }
        if stress.len() != w.depth_m.len() {
            return Err(bad(&format!(
                "stress_pa has {} values, depth_m {}",
                stress.len(),
                w.depth_m.len()
            )));
        }
        if w.stress_pa.len() + stress.len() > MAX_VALUES {
            return Err(format!(
                "{p}: more than {MAX_VALUES} stress values in {from_s} .. {to_s} s: choose a shorter window"
            ));
        }
        if let Some(&last) = w.t_s.last() {
            if t <= last {
                return Err(bad(&format!("t_s does not increase (previous {last} s)")));
            }
        }
        w.max_abs_pa = stress.iter().fold(w.max_abs_pa, |a, v| a.max(v.abs()));
        w.stress_pa.extend_from_slice(&stress);
        w.t_s.push(t);
    }
    if w.t_s.len() < MIN_SNAPSHOTS {
        return Err(format!(
            "{p}: {} /field snapshots in {from_s} .. {to_s} s ({field_seen} in the file), at least {MIN_SNAPSHOTS} are needed: \
             widen the window or set [output] field_rate_hz higher in the scenario (e.g. 20000 for a 10 ms window) and run again",
            w.t_s.len()
        ));
    }
    Ok(w)
}

/// The number after `"key":` in a flat JSON object, if present.
fn json_number(text: &str, key: &str) -> Option<f64> {
    let pat = format!("\"{key}\":");
    let rest = text[text.find(&pat)? + pat.len()..].trim_start();
    let end = rest
        .find(|c: char| c == ',' || c == '}' || c.is_whitespace())
        .unwrap_or(rest.len());
    rest[..end].parse().ok().filter(|v: &f64| v.is_finite())
}

/// The array of numbers after `"key":` in a flat JSON object (at most `max` values).
fn json_array(text: &str, key: &str, max: usize) -> Result<Vec<f64>, String> {
    let pat = format!("\"{key}\":");
    let start = text.find(&pat).ok_or_else(|| format!("no `{key}` array"))? + pat.len();
    let rest = text[start..].trim_start();
    let body = rest
        .strip_prefix('[')
        .and_then(|r| r.find(']').map(|e| &r[..e]))
        .ok_or_else(|| format!("`{key}` is not an array"))?;
    if body.trim().is_empty() {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    for (i, s) in body.split(',').enumerate() {
        if i >= max {
            return Err(format!("`{key}` has more than {max} values"));
        }
        let v: f64 = s
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| format!("{key}[{i}] = {:?} is not a finite number", s.trim()))?;
        out.push(v);
    }
    Ok(out)
}

/// Draws the x-t diagram of `w` as an SVG at `path`.
pub fn write_svg(w: &XtWindow, path: &Path, title: &str) -> Result<(), String> {
    let err =
        |e: &dyn std::fmt::Display| format!("{}: cannot draw x-t diagram: {e}", path.display());
    let (nt, nx) = (w.t_s.len(), w.depth_m.len());
    if nt < 2 || nx < 2 || w.stress_pa.len() != nt * nx {
        return Err(format!(
            "{}: cannot draw x-t diagram: {nt} snapshots of {nx} nodes, {} values",
            path.display(),
            w.stress_pa.len()
        ));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| err(&e))?;
    }
    let scale = if w.max_abs_pa > 0.0 {
        w.max_abs_pa
    } else {
        1.0
    };
    let (cols, rows) = (nt.min(MAX_COLUMNS), nx.min(MAX_ROWS));
    // cell edges: halfway between samples (the first and last cells extend half a step out)
    let edges = |v: &[f64], n: usize| -> (Vec<f64>, Vec<usize>) {
        let pick: Vec<usize> = (0..n)
            .map(|k| {
                if n == v.len() {
                    k
                } else {
                    (k * (v.len() - 1) + (n - 1) / 2) / (n - 1)
                }
            })
            .collect();
        let c: Vec<f64> = pick.iter().map(|&i| v[i]).collect();
        let mut e = Vec::with_capacity(n + 1);
        e.push(c[0] - 0.5 * (c[1] - c[0]));
        e.extend(c.windows(2).map(|p| 0.5 * (p[0] + p[1])));
        e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
        (e, pick)
    };
    let (te, tk) = edges(&w.t_s, cols);
    let (xe, xk) = edges(&w.depth_m, rows);
    let half = (COLOUR_LEVELS / 2) as f64;
    let level = |s: f64| ((s / scale).clamp(-1.0, 1.0) * half).round() as i64;
    let mpa = scale * 1e-6;
    let root = SVGBackend::new(path, (1300, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let root = root
        .titled(
            &format!("{title}; colour scale +-max |stress| = +-{mpa:.6} MPa"),
            ("sans-serif", 18),
        )
        .map_err(|e| err(&e))?;
    let (main, bar) = root.split_horizontally(1150);
    let fmt_ms = |v: &f64| tick_label(*v * 1e3);
    let fmt = |v: &f64| tick_label(*v);
    let mut chart = ChartBuilder::on(&main)
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(te[0]..te[cols], xe[rows]..xe[0])
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("time (ms)")
        .y_desc("depth x (m), top of the string at 0")
        .x_label_formatter(&fmt_ms)
        .y_label_formatter(&fmt)
        .draw()
        .map_err(|e| err(&e))?;
    for (r, &j) in xk.iter().enumerate() {
        // runs of equal colour level along time merged into one rectangle
        let mut c0 = 0usize;
        while c0 < cols {
            let lv = level(w.stress_pa[tk[c0] * nx + j]);
            let mut c1 = c0 + 1;
            while c1 < cols && level(w.stress_pa[tk[c1] * nx + j]) == lv {
                c1 += 1;
            }
            let colour = diverging(lv as f64 / half);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(te[c0], xe[r]), (te[c1], xe[r + 1])],
                    colour.filled(),
                )))
                .map_err(|e| err(&e))?;
            c0 = c1;
        }
    }
    draw_colour_bar(
        &bar,
        -mpa,
        mpa,
        false,
        &|t| diverging(2.0 * t - 1.0),
        "stress (MPa): compression < 0 blue, tension > 0 red",
    )?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_fields_are_read_and_bounded() {
        let t = r#"{"t_s":0.25,"depth_m":[0,1.5,3e0],"stress_pa":[-1e6,0,2.5e6]}"#;
        assert_eq!(json_number(t, "t_s"), Some(0.25));
        assert_eq!(json_array(t, "depth_m", 10).unwrap(), vec![0.0, 1.5, 3.0]);
        assert_eq!(
            json_array(t, "stress_pa", 10).unwrap(),
            vec![-1e6, 0.0, 2.5e6]
        );
        assert!(json_array(t, "stress_pa", 2)
            .unwrap_err()
            .contains("more than 2"));
        assert!(json_array(t, "u_rel_m", 10)
            .unwrap_err()
            .contains("no `u_rel_m`"));
        let bad = r#"{"stress_pa":[1,x]}"#;
        assert!(json_array(bad, "stress_pa", 10)
            .unwrap_err()
            .contains("stress_pa[1]"));
    }
}
