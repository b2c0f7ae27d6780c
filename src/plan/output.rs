//! Plan outputs: CSV (one row per length), a markdown summary and an SVG plot of stress and
//! damage against depth with the flagged lengths shaded.

use std::fmt::Write;
use std::path::Path;

use super::evaluate::{PlanRow, PlanTable, Verdict};
use super::spec::PlanSpec;
use super::PlanError;

/// CSV column names.
pub const COLUMNS: [&str; 38] = [
    "rod_count",
    "length_m",
    "f0_hz",
    "n",
    "i",
    "mode_frequency_hz",
    "detuning_zeta",
    "probe_depth_m",
    "probe_ptp_stress_pa",
    "string_ptp_stress_pa",
    "string_peak_stress_pa",
    "string_ptp_depth_m",
    "steady_work_per_blow_j",
    "blow_energy_j",
    "energy_factor",
    "tau_s",
    "time_at_length_s",
    "buildup_factor",
    "resonant_ptp_pa",
    "reached_ptp_pa",
    "reached_peak_pa",
    "energy_limited_ptp_pa",
    "energy_limited_peak_pa",
    "continuum_ptp_pa",
    "damage_per_hour",
    "damage_at_length",
    "damage_at_length_energy_limited",
    "window_lo_hz",
    "window_hi_hz",
    "nominal_safe",
    "safe_fraction",
    "verdict",
    "rests_on",
    "run_duration_s",
    "run_probe_peak_pa",
    "run_probe_ptp_pa",
    "run_string_peak_pa",
    "run_string_ptp_pa",
];

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| x.to_string())
}

/// The CSV text.
pub fn to_csv(spec: &PlanSpec, t: &PlanTable) -> String {
    let mut out = COLUMNS.join(",");
    out.push('\n');
    for r in &t.rows {
        let s = &r.steady;
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},prescribed force,{},{},{},{},{}",
            r.rod_count,
            r.length_m,
            s.f0_hz,
            r.n,
            r.i,
            r.mode_frequency_hz,
            r.detuning_zeta,
            s.depth_m,
            s.ptp_stress_pa,
            s.string_ptp_stress_pa,
            s.string_peak_stress_pa,
            s.string_ptp_depth_m,
            r.steady_work_per_blow_j,
            spec.blow_energy_j,
            r.energy_factor,
            r.tau_s,
            r.time_at_length_s,
            r.buildup_factor,
            r.resonant_ptp_pa,
            r.reached_ptp_pa,
            r.reached_peak_pa,
            r.energy_limited_ptp_pa,
            r.energy_limited_peak_pa,
            r.continuum_ptp_pa,
            r.damage_per_hour,
            r.damage_at_length,
            r.damage_at_length_energy_limited,
            opt(r.window_hz.map(|w| w.0)),
            opt(r.window_hz.map(|w| w.1)),
            s.string_ptp_stress_pa <= spec.window_ptp_threshold_pa,
            r.safe_fraction,
            r.verdict.as_str(),
            opt(r.run.map(|x| x.duration_s)),
            opt(r.run.map(|x| x.probe_peak_pa)),
            opt(r.run.map(|x| x.probe_ptp_pa)),
            opt(r.run.map(|x| x.string_peak_pa)),
            opt(r.run.map(|x| x.string_ptp_pa)),
        );
    }
    out
}

fn mpa(v: f64) -> String {
    format!("{:.1}", v * 1e-6)
}

/// The markdown summary (printed and written).
pub fn summary(spec: &PlanSpec, t: &PlanTable, csv: &Path, svg: &Path) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "# dthsim plan: {}\n", spec.name);
    if !spec.description.is_empty() {
        let _ = writeln!(o, "{}\n", spec.description);
    }
    let _ = writeln!(
        o,
        "Base scenario `{}`; rods of {} m; f0 = {} Hz nominal, operating range {}-{} Hz; ROP {} m/h (time per rod {:.0} s); blow energy {:.1} J; zeta = {}; steady state by {}; S-N: {}; yield {} MPa.\n",
        spec.scenario.file.display(),
        spec.rod_length_m,
        spec.f0_nominal_hz,
        spec.f0_range_hz.0,
        spec.f0_range_hz.1,
        spec.rop_m_s * 3600.0,
        spec.rod_length_m / spec.rop_m_s,
        spec.blow_energy_j,
        spec.zeta,
        if t.closed_form {
            "the closed-form hysteretic map (uniform string, the sweep engine)"
        } else {
            "the FE frequency-domain map (several sections, as `method = \"fe_frequency\"` sweeps)"
        },
        spec.sn.name,
        mpa(spec.yield_strength_pa),
    );
    let _ = writeln!(
        o,
        "**Every stress, work and damage figure below rests on the prescribed force (paper Eq. 22 repeated at f0), an unlimited energy source at resonance.** The energy-limited figures scale the steady amplitude by sqrt(E_blow / W_steady) (docs/physics.md §8); the reached stress is a build-up estimate from rest of the dominant mode (src/plan/mod.rs).\n"
    );
    let count = |v: Verdict| t.rows.iter().filter(|r| r.verdict == v).count();
    let _ = writeln!(
        o,
        "{} lengths: {} ok, {} near resonance, {} energy-limited, {} above yield. Total damage over the hole: {:.3e} (prescribed force), {:.3e} (energy-limited).\n",
        t.rows.len(),
        count(Verdict::Ok),
        count(Verdict::NearResonance),
        count(Verdict::EnergyLimited),
        count(Verdict::AboveYield),
        t.rows.iter().map(|r| r.damage_at_length).sum::<f64>(),
        t.rows.iter().map(|r| r.damage_at_length_energy_limited).sum::<f64>(),
    );
    let mut worst: Vec<&PlanRow> = t.rows.iter().collect();
    worst.sort_by(|a, b| b.reached_ptp_pa.total_cmp(&a.reached_ptp_pa));
    let _ = writeln!(o, "## Worst lengths (by reached peak-to-peak stress)\n");
    let _ = writeln!(
        o,
        "| rods | length m | (n, i) | detuning/zeta | steady p2p MPa | reached p2p MPa | energy-limited p2p MPa | work/blow J | tau s | damage/h | damage at length | f0 window Hz | verdict |"
    );
    let _ = writeln!(o, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in worst.iter().take(10) {
        let _ = writeln!(
            o,
            "| {} | {:.2} | ({}, {}) | {:.1} | {} | {} | {} | {:.1} | {:.2} | {:.2e} | {:.2e} | {} | {} |",
            r.rod_count,
            r.length_m,
            r.n,
            r.i,
            r.detuning_zeta,
            mpa(r.steady.string_ptp_stress_pa),
            mpa(r.reached_ptp_pa),
            mpa(r.energy_limited_ptp_pa),
            r.steady_work_per_blow_j,
            r.tau_s,
            r.damage_per_hour,
            r.damage_at_length,
            r.window_hz
                .map_or("none".into(), |(a, b)| format!("{a:.2}-{b:.2}")),
            r.verdict.as_str(),
        );
    }
    time_domain_summary(&mut o, t);
    let _ = writeln!(
        o,
        "\nf0 window: the widest interval of the {}-point grid over {}-{} Hz where the steady string peak-to-peak stays below {} MPa at every grid point (grid points only: a resonance peak is 2 zeta n f0 wide in f0, 0.04 Hz for n = 1 at 20 Hz, and can lie between points coarser than that).\n\nFiles: `{}`, `{}`.",
        spec.f0_grid_hz.len(),
        spec.f0_range_hz.0,
        spec.f0_range_hz.1,
        mpa(spec.window_ptp_threshold_pa),
        csv.display(),
        svg.display()
    );
    o
}

/// The rows integrated in time (`[time_domain] rod_counts`) against the build-up estimate.
fn time_domain_summary(o: &mut String, t: &PlanTable) {
    let rows: Vec<&PlanRow> = t.rows.iter().filter(|r| r.run.is_some()).collect();
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        o,
        "\n## Stays integrated in time (the case layer, as `dthsim run`, from rest for the time at the length)\n"
    );
    let _ = writeln!(
        o,
        "| rods | length m | time s | run string p2p MPa | estimated reached p2p MPa | run string peak MPa | estimated reached peak MPa | run probe p2p MPa |"
    );
    let _ = writeln!(o, "|---|---|---|---|---|---|---|---|");
    for r in rows {
        let Some(x) = r.run else { continue };
        let _ = writeln!(
            o,
            "| {} | {:.2} | {:.1} | {} | {} | {} | {} | {} |",
            r.rod_count,
            r.length_m,
            x.duration_s,
            mpa(x.string_ptp_pa),
            mpa(r.reached_ptp_pa),
            mpa(x.string_peak_pa),
            mpa(r.reached_peak_pa),
            mpa(x.probe_ptp_pa),
        );
    }
}

/// Writes `plan.csv` (the text `csv`, [`to_csv`] of the table or the merged parts),
/// `plan.svg` and `summary.md` of `t` into `dir`; returns the summary.
pub fn write_outputs(
    spec: &PlanSpec,
    t: &PlanTable,
    csv: &str,
    dir: &Path,
) -> Result<String, PlanError> {
    let csv_path = dir.join("plan.csv");
    let svg = dir.join("plan.svg");
    let md = dir.join("summary.md");
    std::fs::write(&csv_path, csv).map_err(|e| io(&csv_path, e))?;
    write_plot(spec, t, &svg)?;
    let text = summary(spec, t, &csv_path, &svg);
    std::fs::write(&md, &text).map_err(|e| io(&md, e))?;
    Ok(text)
}

fn io(path: &Path, e: impl std::fmt::Display) -> PlanError {
    PlanError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// The plot's axes: lengths `x0..x1`, stress `floor..y_max` (MPa, log), damage `d_lo..d_hi`.
fn plot_ranges(spec: &PlanSpec, t: &PlanTable) -> (f64, f64, f64, f64, f64, f64) {
    let x0 = t.rows[0].length_m - spec.rod_length_m;
    let x1 = t.rows[t.rows.len() - 1].length_m + spec.rod_length_m;
    // lower edge: half the smallest plotted stress (log axis), at least 1 kPa
    let floor = t
        .rows
        .iter()
        .map(|r| r.energy_limited_ptp_pa.min(r.steady.string_ptp_stress_pa) * 1e-6)
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold(f64::INFINITY, f64::min)
        .min(spec.yield_strength_pa * 1e-6)
        .max(1e-3)
        * 0.5;
    let y_max = t
        .rows
        .iter()
        .map(|r| r.reached_ptp_pa.max(r.steady.string_ptp_stress_pa) * 1e-6)
        .chain(std::iter::once(spec.yield_strength_pa * 1e-6))
        .fold(floor, f64::max)
        * 1.5;
    let dmg: Vec<f64> = t
        .rows
        .iter()
        .flat_map(|r| [r.damage_at_length, r.damage_at_length_energy_limited])
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    let d_hi = dmg.iter().copied().fold(1e-12, f64::max) * 3.0;
    let d_lo = dmg.iter().copied().fold(d_hi, f64::min).max(d_hi * 1e-12) / 3.0;
    (x0, x1, floor, y_max, d_lo, d_hi)
}

/// The SVG plot: stress (MPa) and damage at each length against depth, flagged lengths shaded.
pub fn write_plot(spec: &PlanSpec, t: &PlanTable, path: &Path) -> Result<(), PlanError> {
    use plotters::prelude::*;
    if t.rows.is_empty() {
        return Err(io(path, "no rows"));
    }
    let (x0, x1, floor, y_max, d_lo, d_hi) = plot_ranges(spec, t);
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::new(path, (1400, 900)).into_drawing_area();
        root.fill(&WHITE)?;
        let (upper, lower) = root.split_vertically(540);
        let band = |r: &PlanRow| match r.verdict {
            Verdict::Ok => None,
            Verdict::NearResonance => Some(RGBColor(255, 220, 120).mix(0.5)),
            Verdict::EnergyLimited => Some(RGBColor(255, 150, 80).mix(0.5)),
            Verdict::AboveYield => Some(RGBColor(230, 60, 60).mix(0.5)),
        };
        let half = 0.5 * spec.rod_length_m;
        let mut c = ChartBuilder::on(&upper)
            .caption(
                format!(
                    "{}: string peak-to-peak stress against depth (prescribed force, f0 = {} Hz)",
                    spec.name, spec.f0_nominal_hz
                ),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, (floor..y_max).log_scale())?;
        c.configure_mesh()
            .x_desc("string length = hole depth (m)")
            .y_desc("stress (MPa)")
            .draw()?;
        for r in &t.rows {
            if let Some(col) = band(r) {
                c.draw_series(std::iter::once(Rectangle::new(
                    [(r.length_m - half, floor), (r.length_m + half, y_max)],
                    col.filled(),
                )))?;
            }
        }
        let line = |f: &dyn Fn(&PlanRow) -> f64| -> Vec<(f64, f64)> {
            t.rows
                .iter()
                .map(|r| (r.length_m, (f(r) * 1e-6).max(floor)))
                .collect()
        };
        c.draw_series(LineSeries::new(
            line(&|r| r.steady.string_ptp_stress_pa),
            BLUE.stroke_width(2),
        ))?
        .label("steady p2p (max along string)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        c.draw_series(LineSeries::new(
            line(&|r| r.reached_ptp_pa),
            RED.stroke_width(2),
        ))?
        .label("reached in the time at the length (estimate)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        c.draw_series(LineSeries::new(
            line(&|r| r.energy_limited_ptp_pa),
            GREEN.stroke_width(2),
        ))?
        .label("energy-limited bound")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN));
        let yl = spec.yield_strength_pa * 1e-6;
        c.draw_series(LineSeries::new(
            vec![(x0, yl), (x1, yl)],
            BLACK.stroke_width(1),
        ))?
        .label("yield strength")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        c.configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        let mut d = ChartBuilder::on(&lower)
            .caption(
                "Miner damage during the time at each length (shaded: near resonance / energy-limited / above yield)",
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, (d_lo..d_hi).log_scale())?;
        d.configure_mesh()
            .x_desc("string length = hole depth (m)")
            .y_desc("damage")
            .draw()?;
        for r in &t.rows {
            if let Some(col) = band(r) {
                d.draw_series(std::iter::once(Rectangle::new(
                    [(r.length_m - half, d_lo), (r.length_m + half, d_hi)],
                    col.filled(),
                )))?;
            }
        }
        let pts = |f: &dyn Fn(&PlanRow) -> f64| -> Vec<(f64, f64)> {
            t.rows
                .iter()
                .map(|r| (r.length_m, f(r).clamp(d_lo, d_hi)))
                .collect()
        };
        d.draw_series(
            pts(&|r| r.damage_at_length)
                .into_iter()
                .map(|p| Circle::new(p, 4, RED.filled())),
        )?
        .label("prescribed force")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, RED.filled()));
        d.draw_series(
            pts(&|r| r.damage_at_length_energy_limited)
                .into_iter()
                .map(|p| Circle::new(p, 3, GREEN.filled())),
        )?
        .label("energy-limited")
        .legend(|(x, y)| Circle::new((x + 10, y), 3, GREEN.filled()));
        d.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
        Ok(())
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| io(path, e))?;
    }
    draw().map_err(|e| io(path, e))
}
