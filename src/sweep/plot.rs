//! SVG plots of an analytic sweep: the peak-to-peak stress against length (log scale: the
//! resonance regions of Eq. 27 are adjacent but not continuous), and a heat map over
//! `(l, f0)` with the Eq. 27 curves `f0 = i a / (2 n l)` drawn over it.

use std::path::Path;

use super::table::SweepTable;
use super::SweepError;
use crate::validation::plot::{draw_colour_bar, log_ticks, sequential, tick_label};

/// Lowest-order pairs `(n, i)` of Eq. 27 drawn on the heat map: `n <= MAX_LINE_HARMONIC`.
pub const MAX_LINE_HARMONIC: usize = 3;

fn plot_err(path: &Path, e: impl std::fmt::Display) -> SweepError {
    SweepError::io("cannot draw plot", path, e)
}

/// `(length_m, f0_hz, ptp_stress_pa, string_ptp_stress_pa)` columns.
type Columns = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

fn columns(t: &SweepTable, path: &Path) -> Result<Columns, SweepError> {
    let get = |name: &str| {
        t.column(name)
            .ok_or_else(|| plot_err(path, format!("the table has no numeric column `{name}`")))
    };
    Ok((
        get("length_m")?,
        get("f0_hz")?,
        get("ptp_stress_pa")?,
        get("string_ptp_stress_pa")?,
    ))
}

/// Peak-to-peak stress at the probe depth and over the string against length, for the first
/// impact frequency of the table.
pub fn write_length_plot(
    t: &SweepTable,
    depth_fraction: f64,
    path: &Path,
) -> Result<(), SweepError> {
    use plotters::prelude::*;
    let (l, f0, ptp, string_ptp) = columns(t, path)?;
    let Some(&f_first) = f0.first() else {
        return Err(plot_err(path, "the table is empty"));
    };
    let pick = |v: &[f64]| -> Vec<(f64, f64)> {
        l.iter()
            .zip(&f0)
            .zip(v)
            .filter(|((_, &f), _)| f == f_first)
            .map(|((&x, _), &y)| (x, (y * 1e-6).max(1e-3)))
            .collect()
    };
    let probe = pick(&ptp);
    let string = pick(&string_ptp);
    let (x0, x1) = probe
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    let (y0, y1) = probe
        .iter()
        .chain(&string)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    // Log axis: labelled decades (1-2-5 when under two decades) and light lines at 2 and 5
    // times each decade only, not plotters' default light lines (a grey band near each decade).
    let (y_lo, y_hi) = (y0 * 0.8, y1 * 1.25);
    let (bold, light) = log_ticks(y_lo, y_hi);
    let fmt = |v: &f64| tick_label(*v);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| plot_err(path, e))?;
    }
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::new(path, (1400, 700)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "Steady-state peak-to-peak stress against string length, f0 = {f_first} Hz"
                ),
                ("sans-serif", 22),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(
                x0..x1.max(x0 + 1e-9),
                (y_lo..y_hi)
                    .log_scale()
                    .with_key_points(bold)
                    .with_light_points(light),
            )?;
        chart
            .configure_mesh()
            .x_desc("string length l (m)")
            .y_desc("peak-to-peak stress (MPa)")
            .x_label_formatter(&fmt)
            .y_label_formatter(&fmt)
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        chart
            .draw_series(LineSeries::new(string, RED.stroke_width(1)))?
            .label("maximum over the string")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        chart
            .draw_series(LineSeries::new(probe, BLUE.stroke_width(1)))?
            .label(format!("at x = {depth_fraction} l"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| plot_err(path, e))
}

/// Heat map of `log10` peak-to-peak stress at the probe over `(l, f0)`, with the Eq. 27 curves
/// for `n <= 3` (`a` = bar wave speed in m/s).
pub fn write_heatmap(t: &SweepTable, wave_speed_m_s: f64, path: &Path) -> Result<(), SweepError> {
    use plotters::prelude::*;
    let (l, f0, ptp, _) = columns(t, path)?;
    let mut ls: Vec<f64> = l.clone();
    ls.sort_by(f64::total_cmp);
    ls.dedup();
    let mut fs: Vec<f64> = f0.clone();
    fs.sort_by(f64::total_cmp);
    fs.dedup();
    if ls.len() < 2 || fs.len() < 2 {
        return Err(plot_err(
            path,
            "a heat map needs at least two lengths and two frequencies",
        ));
    }
    let dl = (ls[ls.len() - 1] - ls[0]) / (ls.len() - 1) as f64;
    let df = (fs[fs.len() - 1] - fs[0]) / (fs.len() - 1) as f64;
    let logs: Vec<f64> = ptp.iter().map(|v| v.max(1.0).log10()).collect();
    let (vmin, vmax) = logs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let span = (vmax - vmin).max(1e-12);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| plot_err(path, e))?;
    }
    let (lx0, lx1) = (ls[0] - dl / 2.0, ls[ls.len() - 1] + dl / 2.0);
    let (fy0, fy1) = (fs[0] - df / 2.0, fs[fs.len() - 1] + df / 2.0);
    // colour: log10 of the stress, from vmin (dark) to vmax (yellow); the bar is in MPa
    let colour_of = |v: f64| sequential((v - vmin) / span);
    let fmt = |v: &f64| tick_label(*v);
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::new(path, (1400, 800)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(
            "Peak-to-peak stress at the probe over (l, f0); lines: Eq. 27 resonances, n = 1 white, 2 red, 3 magenta",
            ("sans-serif", 20),
        )?;
        let (main, bar) = root.split_horizontally(1240);
        let mut chart = ChartBuilder::on(&main)
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(lx0..lx1, fy0..fy1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("string length l (m)")
            .y_desc("impact frequency f0 (Hz)")
            .x_label_formatter(&fmt)
            .y_label_formatter(&fmt)
            .draw()?;
        chart.draw_series(l.iter().zip(&f0).zip(&logs).map(|((&x, &y), &v)| {
            Rectangle::new(
                [(x - dl / 2.0, y - df / 2.0), (x + dl / 2.0, y + df / 2.0)],
                colour_of(v).filled(),
            )
        }))?;
        draw_colour_bar(
            &bar,
            10f64.powf(vmin) * 1e-6,
            10f64.powf(vmin + span) * 1e-6,
            true,
            &sequential,
            "peak-to-peak stress (MPa, log scale)",
        )?;
        for n in 1..=MAX_LINE_HARMONIC {
            let i_max = (lx1 * 2.0 * n as f64 * fy1 / wave_speed_m_s).ceil() as usize;
            for i in 1..=i_max {
                if gcd(n, i) != 1 {
                    continue;
                }
                let pts: Vec<(f64, f64)> = (0..=400)
                    .map(|k| lx0 + (lx1 - lx0) * k as f64 / 400.0)
                    .map(|x| (x, i as f64 * wave_speed_m_s / (2.0 * n as f64 * x)))
                    .filter(|p| p.1 >= fy0 && p.1 <= fy1)
                    .collect();
                if pts.len() >= 2 {
                    let color = [WHITE, RED, MAGENTA][n - 1];
                    chart.draw_series(LineSeries::new(pts, color.stroke_width(1)))?;
                }
            }
        }
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| plot_err(path, e))
}

fn gcd(mut a: usize, mut b: usize) -> usize {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}
