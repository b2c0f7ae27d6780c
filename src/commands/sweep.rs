//! `dthsim resonance`, `dthsim sweep` and `dthsim merge`: the resonance map of Eq. 27 and
//! parameter sweeps (see [`crate::sweep`]).

use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::analytic::resonant_lengths;
use crate::scenario::Scenario;
use crate::sweep::plot::{write_heatmap, write_length_plot};
use crate::sweep::{resonance_peaks, run_sweep, Method, Shard, SweepError, SweepSpec, SweepTable};

use super::CommandError;

/// Default number of harmonics listed by `dthsim resonance`.
pub const DEFAULT_RESONANCE_HARMONICS: usize = 10;
/// Largest number of table rows `dthsim resonance` prints.
pub const MAX_RESONANCE_ROWS: usize = 100_000;

/// Maps a sweep error to the command layer: bad input exits with 2, run-time failures with 1.
pub fn command_error(e: SweepError) -> CommandError {
    match e {
        SweepError::Scenario(s) => CommandError::Scenario(s),
        SweepError::Excitation(x) => CommandError::Excitation(x),
        e if e.is_input_error() => CommandError::Usage {
            flag: "the sweep".into(),
            value: e.to_string(),
            allowed: "see README.md, \"Resonance map and sweeps\"".into(),
        },
        e => CommandError::Solver(crate::solver::SolverError::Observer(
            crate::solver::ObserverError::new(e),
        )),
    }
}

fn usage(flag: &str, value: impl std::fmt::Display, allowed: &str) -> CommandError {
    CommandError::Usage {
        flag: flag.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

/// Harmonics of the force series behind the steady stress of `dthsim resonance` (the stress
/// at a resonant length holds every harmonic of the pulse, not only the `n` listed; 500 as
/// `dthsim plan` and the paper sweeps).
pub const RESONANCE_STRESS_HARMONICS: usize = 500;

/// The text of `dthsim resonance`: every `(n, i, l)` of Eq. 27 with `l <= max_length_m`
/// (default: the scenario's string length) and `n <= harmonics`, ranked by the steady string
/// peak-to-peak stress at that length (the sweep engine's closed form,
/// [`crate::sweep::HystereticMap`], with the scenario's constant modal damping), printed with
/// the stress at `0.3 l` and `|c_n|`.
pub fn resonance_report(
    s: &Scenario,
    max_length_m: Option<f64>,
    harmonics: usize,
) -> Result<String, CommandError> {
    let (f0, a, list, stresses) = resonance_rows(s, max_length_m, harmonics)?;
    let max_l = max_length_m.unwrap_or(s.string.length_m());
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}: resonances of Eq. 27, l = i a / (2 n f0), a = {a:.2} m/s, f0 = {f0} Hz, l <= {max_l} m, n <= {harmonics}",
        s.name
    );
    let _ = writeln!(
        out,
        "each length once, with its lowest (n, i); the multiples (k n, k i) resonate there too; ranked by the steady string peak-to-peak stress (closed form, {RESONANCE_STRESS_HARMONICS} harmonics, constant modal damping of the scenario; prescribed force)"
    );
    let _ = writeln!(
        out,
        "{:>5}  {:>4}  {:>5}  {:>12}  {:>10}  {:>16}  {:>15}  {:>12}",
        "rank",
        "n",
        "i",
        "length [m]",
        "n f0 [Hz]",
        "string p2p [MPa]",
        "0.3 l p2p [MPa]",
        "|c_n| [N]"
    );
    let mut order: Vec<usize> = (0..list.len()).collect();
    order.sort_by(|&p, &q| {
        stresses[q]
            .0
            .total_cmp(&stresses[p].0)
            .then(list[q].length_m.total_cmp(&list[p].length_m))
    });
    for (k, &j) in order.iter().enumerate() {
        let r = &list[j];
        let _ = writeln!(
            out,
            "{:>5}  {:>4}  {:>5}  {:>12.4}  {:>10.1}  {:>16.3}  {:>15.3}  {:>12.2}",
            k + 1,
            r.n,
            r.i,
            r.length_m,
            r.n as f64 * f0,
            stresses[j].0 * 1e-6,
            stresses[j].1 * 1e-6,
            r.harmonic_amplitude_n
        );
    }
    Ok(out)
}

type ResonanceRows = (f64, f64, Vec<crate::analytic::Resonance>, Vec<(f64, f64)>);

/// The resonances of [`resonance_report`] and their steady `(string p2p, 0.3 l p2p)` stress.
fn resonance_rows(
    s: &Scenario,
    max_length_m: Option<f64>,
    harmonics: usize,
) -> Result<ResonanceRows, CommandError> {
    use rayon::prelude::*;
    if !(1..=100_000).contains(&harmonics) {
        return Err(usage(
            "--harmonics",
            harmonics,
            "must be an integer in 1..=100000",
        ));
    }
    let max_l = max_length_m.unwrap_or(s.string.length_m());
    if !(max_l.is_finite() && max_l > 0.0) {
        return Err(usage(
            "--max-length",
            max_l,
            "must be a finite length > 0 in metres",
        ));
    }
    let rod = s.string.as_uniform().ok_or_else(|| {
        usage(
            "SCENARIO",
            s.file.display(),
            "Eq. 27 needs a uniform string (one wave speed)",
        )
    })?;
    let zeta = match s.damping {
        crate::scenario::Damping::Modal { ratio } if ratio > 0.0 => ratio,
        _ => {
            return Err(usage(
                "SCENARIO",
                s.file.display(),
                "ranking by steady stress needs damping kind = \"modal\" with ratio > 0 (undamped resonances are unbounded)",
            ))
        }
    };
    let period = s
        .excitation
        .period_s()
        .ok_or_else(|| usage("SCENARIO", s.file.display(), "needs a periodic excitation"))?;
    let f0 = 1.0 / period;
    let a = rod.wave_speed_m_s();
    let series = s.excitation.fourier(harmonics)?;
    let list = resonant_lengths(a, f0, max_l, harmonics, &series);
    if list.len() > MAX_RESONANCE_ROWS {
        return Err(usage(
            "--harmonics",
            harmonics,
            &format!("gives {} resonances up to {max_l} m; at most {MAX_RESONANCE_ROWS} are listed (lower --harmonics or --max-length)", list.len()),
        ));
    }
    let nh = RESONANCE_STRESS_HARMONICS;
    let full = s.excitation.fourier(nh)?;
    let map = crate::sweep::HystereticMap::new(
        &rod,
        &full,
        zeta,
        &crate::sweep::MapSettings::with_harmonics(nh),
    )
    .map_err(command_error)?;
    let stresses: Vec<(f64, f64)> = list
        .par_iter()
        .map_init(
            || map.workspace(),
            |ws, r| {
                map.evaluate(r.length_m, ws)
                    .map(|x| (x.string_ptp_stress_pa, x.ptp_stress_pa))
            },
        )
        .collect::<Result<_, _>>()
        .map_err(command_error)?;
    Ok((f0, a, list, stresses))
}

fn draw_plots(spec: &SweepSpec, table: &SweepTable, out: &mut String) -> Result<(), SweepError> {
    let (Method::Analytic { settings, .. } | Method::FeFrequency { settings, .. }) = &spec.method
    else {
        return Ok(());
    };
    if let Some(p) = &spec.plots.length {
        write_length_plot(table, settings.depth_fraction, p)?;
        let _ = writeln!(out, "length plot written to {}", p.display());
    }
    if let Some(p) = &spec.plots.heatmap {
        match spec.scenario.string.as_uniform() {
            Some(rod) => {
                write_heatmap(table, rod.wave_speed_m_s(), p)?;
                let _ = writeln!(out, "heat map written to {}", p.display());
            }
            None => {
                let _ = writeln!(
                    out,
                    "heat map not drawn: its Eq. 27 lines need a uniform string ({} not written)",
                    p.display()
                );
            }
        }
    }
    Ok(())
}

/// The strongest resonance peaks of a length sweep at the first frequency, with the nearest
/// Eq. 27 length.
fn peaks_summary(spec: &SweepSpec, table: &SweepTable, out: &mut String) {
    let (
        Method::Analytic {
            lengths_m,
            settings,
            ..
        }
        | Method::FeFrequency {
            lengths_m,
            settings,
            ..
        },
        Some(rod),
    ) = (&spec.method, spec.scenario.string.as_uniform())
    else {
        return;
    };
    let (Some(l), Some(f), Some(v)) = (
        table.column("length_m"),
        table.column("f0_hz"),
        table.column("ptp_stress_pa"),
    ) else {
        return;
    };
    if lengths_m.len() < 3 || l.len() < 3 {
        return;
    }
    let f_first = f[0];
    let (xs, ys): (Vec<f64>, Vec<f64>) = l
        .iter()
        .zip(&f)
        .zip(&v)
        .filter(|((_, &fi), _)| fi == f_first)
        .map(|((&x, _), &y)| (x, y))
        .unzip();
    let mut peaks = resonance_peaks(&xs, &ys, 3.0);
    peaks.sort_by(|p, q| q.value.total_cmp(&p.value));
    if peaks.is_empty() {
        return;
    }
    let a = rod.wave_speed_m_s();
    let _ = writeln!(
        out,
        "strongest resonance peaks at f0 = {f_first} Hz (peak-to-peak stress at {} l):",
        settings.depth_fraction
    );
    for p in peaks.iter().take(10) {
        // nearest Eq. 27 length with n <= harmonics
        let mut best = (f64::INFINITY, 0, 0);
        for n in 1..=settings.harmonics.min(50) {
            let i = (p.x * 2.0 * n as f64 * f_first / a).round().max(1.0) as usize;
            let li = i as f64 * a / (2.0 * n as f64 * f_first);
            // strictly better by more than rounding: keep the lowest n of equal lengths
            if (li - p.x).abs() < best.0 - 1e-9 {
                best = ((li - p.x).abs(), n, i);
            }
        }
        let _ = writeln!(
            out,
            "  l = {:.3} m: {:.3} MPa (Eq. 27 nearest, n <= 50: n = {}, i = {}, {:.4} m)",
            p.x,
            p.value * 1e-6,
            best.1,
            best.2,
            best.2 as f64 * a / (2.0 * best.1 as f64 * f_first)
        );
    }
}

/// `dthsim sweep SPEC [--shard K/N] [--part FILE]`: runs the sweep, writes the CSV (or the part
/// file of a shard, default `<output>.part-K-of-N.csv`) and the plots; returns the summary.
pub fn sweep(
    spec_path: &Path,
    shard: Option<&str>,
    part: Option<PathBuf>,
) -> Result<String, CommandError> {
    let t0 = Instant::now();
    let shard = shard.map(Shard::parse).transpose().map_err(command_error)?;
    if part.is_some() && shard.is_none() {
        return Err(usage("--part", "(given)", "only with --shard K/N"));
    }
    let spec = SweepSpec::load(spec_path).map_err(command_error)?;
    let table = run_sweep(&spec, shard).map_err(command_error)?;
    let wall = t0.elapsed().as_secs_f64();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "sweep {}: {} of {} cases in {wall:.3} s on {} thread(s)",
        spec.name,
        table.rows.len(),
        table.total_cases,
        rayon::current_num_threads()
    );
    match shard {
        Some(s) => {
            let path = part.unwrap_or_else(|| part_path(&spec.output, s));
            refuse_input_as_output("--part", &path, &[spec_path, spec.scenario.file.as_path()])?;
            table.write(&path).map_err(command_error)?;
            let _ = writeln!(
                out,
                "part {}/{} written to {} (join the parts with dthsim merge)",
                s.index,
                s.count,
                path.display()
            );
        }
        None => {
            refuse_input_as_output(
                "output",
                &spec.output,
                &[spec_path, spec.scenario.file.as_path()],
            )?;
            table.write(&spec.output).map_err(command_error)?;
            let _ = writeln!(out, "results written to {}", spec.output.display());
            peaks_summary(&spec, &table, &mut out);
            draw_plots(&spec, &table, &mut out).map_err(command_error)?;
        }
    }
    Ok(out)
}

/// `dthsim sweep SPEC --estimate [--shard K/N | --shards N]`: per shard, the cases, the
/// estimated CPU and wall time and the memory ([`crate::sweep::estimate`]); computes a few
/// cases to measure their cost and writes nothing.
pub fn sweep_estimate(
    spec_path: &Path,
    shard: Option<&str>,
    shards: Option<usize>,
) -> Result<String, CommandError> {
    let shard = shard.map(Shard::parse).transpose().map_err(command_error)?;
    let (count, only) = match (shard, shards) {
        (Some(_), Some(_)) => {
            return Err(usage(
                "--shards",
                "(given with --shard)",
                "give --shard K/N (one shard) or --shards N (all), not both",
            ))
        }
        (Some(s), None) => (s.count, Some(s.index)),
        (None, Some(n)) => (n, None),
        (None, None) => (1, None),
    };
    check_shards(count)?;
    let spec = SweepSpec::load(spec_path).map_err(command_error)?;
    let e = crate::sweep::estimate::estimate(&spec, count, only, rayon::current_num_threads())
        .map_err(command_error)?;
    Ok(e.report(&spec))
}

/// The default part file of a shard: `<output>.part-K-of-N.csv`.
pub fn part_path(output: &Path, s: Shard) -> PathBuf {
    crate::sweep::table::default_part_path(output, s)
}

/// Largest `N` of `--shards N` (Slurm's default `MaxArraySize` is 1001).
pub const MAX_SHARDS: usize = 100_000;

fn check_shards(shards: usize) -> Result<(), CommandError> {
    if (1..=MAX_SHARDS).contains(&shards) {
        Ok(())
    } else {
        Err(usage(
            "--shards",
            shards,
            &format!("must be an integer in 1..={MAX_SHARDS}"),
        ))
    }
}

/// Refuses an output path that is one of the command's inputs (compared as canonical paths,
/// through symlinks), so that `-o` can never overwrite the spec, its scenario or a part.
fn refuse_input_as_output(flag: &str, output: &Path, inputs: &[&Path]) -> Result<(), CommandError> {
    let Ok(out) = output.canonicalize() else {
        return Ok(()); // does not exist yet: cannot be an input
    };
    for input in inputs {
        if input.canonicalize().is_ok_and(|i| i == out) {
            return Err(usage(
                flag,
                output.display(),
                &format!(
                    "is an input of this command ({}); give another output file",
                    input.display()
                ),
            ));
        }
    }
    Ok(())
}

/// `dthsim merge SPEC PART...`: joins the part files into the spec's output CSV (or `output`)
/// and draws the spec's plots. Every part is checked against the spec first
/// ([`crate::sweep::merge_checked`]).
pub fn merge(
    spec_path: &Path,
    parts: &[PathBuf],
    output: Option<PathBuf>,
) -> Result<String, CommandError> {
    merge_shards(spec_path, parts, None, output)
}

/// `dthsim merge SPEC (PART... | --shards N)`: with `shards = Some(N)` the parts are the N
/// default part files `<output>.part-K-of-N.csv`, and a missing one is refused by name.
pub fn merge_shards(
    spec_path: &Path,
    parts: &[PathBuf],
    shards: Option<usize>,
    output: Option<PathBuf>,
) -> Result<String, CommandError> {
    let spec = SweepSpec::load(spec_path).map_err(command_error)?;
    let parts: Vec<PathBuf> = match shards {
        Some(_) if !parts.is_empty() => {
            return Err(usage(
                "--shards",
                "(given with part files)",
                "give either the part files or --shards N, not both",
            ))
        }
        Some(n) => {
            check_shards(n)?;
            let paths: Vec<PathBuf> = (1..=n)
                .map(|k| part_path(&spec.output, Shard { index: k, count: n }))
                .collect();
            if let Some((k, p)) = paths.iter().enumerate().find(|(_, p)| !p.exists()) {
                return Err(command_error(SweepError::Part {
                    file: p.clone(),
                    message: format!(
                        "the part of shard {}/{n} is missing (failed or cancelled? recompute it with dthsim sweep {} --shard {}/{n})",
                        k + 1,
                        spec_path.display(),
                        k + 1
                    ),
                }));
            }
            paths
        }
        None => parts.to_vec(),
    };
    let path = output.unwrap_or_else(|| spec.output.clone());
    let mut inputs: Vec<&Path> = vec![spec_path, spec.scenario.file.as_path()];
    inputs.extend(parts.iter().map(PathBuf::as_path));
    refuse_input_as_output("--output", &path, &inputs)?;
    let table = crate::sweep::merge_checked(&spec, &parts).map_err(command_error)?;
    table.write(&path).map_err(command_error)?;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "merged {} parts, {} cases, every row checked against {}, into {}",
        parts.len(),
        table.rows.len(),
        spec_path.display(),
        path.display()
    );
    peaks_summary(&spec, &table, &mut out);
    draw_plots(&spec, &table, &mut out).map_err(command_error)?;
    Ok(out)
}
