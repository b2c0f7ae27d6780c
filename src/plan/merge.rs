//! `dthsim plan-merge PLAN.toml --shards N`: joins the parts `plan.part-K-of-N.csv` of a
//! sharded plan (`dthsim plan --shard K/N`) into `plan.csv`, checking every part against the
//! plan spec: all `N` parts present (missing ones named), the header equal to the plan's
//! columns, and each part holding exactly the rows of its shard (the contiguous slice
//! [`crate::sweep::Shard::range`] of the lengths), with the rod count and length of each row
//! equal to the spec's (the length written in shortest round-trip form, compared exactly), the
//! same number of fields as the header, and every numeric field a number. The merged text
//! equals the single run's `plan.csv` (`tests/plan.rs`).
//!
//! The summary and the plot are then drawn from the merged rows ([`table_from_csv`]): the CSV
//! holds every figure they use, each written in shortest round-trip form (`{}` of an `f64`),
//! so the parsed values are the single run's numbers exactly and `summary.md` and `plan.svg`
//! equal the single run's (`tests/plan.rs`). Two figures of a row are not in the CSV and not
//! used by either: the probe's peak |stress| and the bottom's peak-to-peak displacement of the
//! steady state (NaN in the parsed rows), and the time-domain step count (0).

use std::path::{Path, PathBuf};

use super::evaluate::{PlanRow, PlanTable, Verdict};
use super::output::COLUMNS;
use super::spec::PlanSpec;
use super::time_domain::RunFigures;
use super::PlanError;
use crate::sweep::{LengthResponse, Shard};

/// Largest number of shards.
pub const MAX_SHARDS: usize = 10_000;

/// The part file of shard `K/N` in `dir`.
pub fn part_path(dir: &Path, k: usize, n: usize) -> PathBuf {
    dir.join(format!("plan.part-{k}-of-{n}.csv"))
}

fn bad(path: &Path, key: String, value: String, allowed: &str) -> PlanError {
    PlanError::Invalid {
        file: path.to_path_buf(),
        key,
        value,
        allowed: allowed.into(),
    }
}

/// Checks one part against the spec's rows `range` and appends its rows to `out`.
fn check_part(
    spec: &PlanSpec,
    path: &Path,
    text: &str,
    range: std::ops::Range<usize>,
    out: &mut String,
) -> Result<(), PlanError> {
    let mut lines = text.lines();
    let header = lines.next().unwrap_or("");
    if header != COLUMNS.join(",") {
        return Err(bad(
            path,
            "line 1".into(),
            header.chars().take(80).collect(),
            "the plan CSV header (a part of another version or file?)",
        ));
    }
    let rows: Vec<&str> = lines.collect();
    if rows.len() != range.len() {
        return Err(bad(
            path,
            "rows".into(),
            rows.len().to_string(),
            &format!(
                "{} rows (lengths {}..{} of the plan)",
                range.len(),
                range.start,
                range.end
            ),
        ));
    }
    for (j, (line, idx)) in rows.iter().zip(range).enumerate() {
        let key = format!("line {}", j + 2);
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != COLUMNS.len() {
            return Err(bad(
                path,
                key,
                format!("{} fields", fields.len()),
                &format!("{} fields", COLUMNS.len()),
            ));
        }
        let (count, l) = spec.lengths[idx];
        if fields[0] != count.to_string() || fields[1].parse::<f64>().ok() != Some(l) {
            return Err(bad(
                path,
                key,
                format!("rod_count {}, length_m {}", fields[0], fields[1]),
                &format!("row {idx} of the plan: rod_count {count}, length_m {l}"),
            ));
        }
        for (name, f) in COLUMNS.iter().zip(&fields) {
            let text_column = matches!(*name, "verdict" | "rests_on" | "nominal_safe");
            let optional = name.starts_with("run_") || name.starts_with("window_");
            if !(text_column || optional && f.is_empty()) && f.parse::<f64>().is_err() {
                return Err(bad(path, format!("{key}, {name}"), (*f).into(), "a number"));
            }
        }
        out.push_str(line);
        out.push('\n');
    }
    Ok(())
}

/// Merges the `shards` parts in `dir` into the text of `plan.csv`. Errors name the missing
/// parts, or the part, line, column and value that do not fit the spec.
pub fn merge_parts(spec: &PlanSpec, dir: &Path, shards: usize) -> Result<String, PlanError> {
    if !(1..=MAX_SHARDS).contains(&shards) {
        return Err(bad(
            &spec.file,
            "--shards".into(),
            shards.to_string(),
            "an integer in 1..=10000",
        ));
    }
    let missing: Vec<String> = (1..=shards)
        .filter(|&k| !part_path(dir, k, shards).is_file())
        .map(|k| format!("{k}/{shards}"))
        .collect();
    if !missing.is_empty() {
        return Err(bad(
            dir,
            "shards".into(),
            missing.join(" "),
            &format!("missing: run `dthsim plan {} --shard K/{shards}` for each (part files plan.part-K-of-{shards}.csv)", spec.file.display()),
        ));
    }
    let mut out = COLUMNS.join(",");
    out.push('\n');
    for k in 1..=shards {
        let path = part_path(dir, k, shards);
        let text = crate::scenario::bounds::read_text_capped(&path, 1 << 30).map_err(|e| {
            PlanError::Io {
                path: path.clone(),
                message: e.to_string(),
            }
        })?;
        let range = Shard {
            index: k,
            count: shards,
        }
        .range(spec.lengths.len());
        check_part(spec, &path, &text, range, &mut out)?;
    }
    Ok(out)
}

/// The verdict of its CSV text.
fn verdict_of(text: &str) -> Option<Verdict> {
    [
        Verdict::Ok,
        Verdict::NearResonance,
        Verdict::EnergyLimited,
        Verdict::AboveYield,
    ]
    .into_iter()
    .find(|v| v.as_str() == text)
}

/// One row of a checked `plan.csv` (`line` for the errors), every field by its column name.
fn row_from_fields(path: &Path, line: usize, fields: &[&str]) -> Result<PlanRow, PlanError> {
    let field = |name: &str| {
        let i = COLUMNS.iter().position(|c| *c == name).unwrap_or(0);
        fields.get(i).copied().unwrap_or("")
    };
    let num = |name: &str| {
        field(name).parse::<f64>().map_err(|_| {
            bad(
                path,
                format!("line {line}, {name}"),
                field(name).into(),
                "a number",
            )
        })
    };
    let opt = |name: &str| match field(name) {
        "" => Ok(None),
        _ => num(name).map(Some),
    };
    let int = |name: &str| {
        field(name).parse::<usize>().map_err(|_| {
            bad(
                path,
                format!("line {line}, {name}"),
                field(name).into(),
                "an integer >= 0",
            )
        })
    };
    let verdict = verdict_of(field("verdict")).ok_or_else(|| {
        bad(
            path,
            format!("line {line}, verdict"),
            field("verdict").into(),
            "ok, near resonance, energy-limited or above yield",
        )
    })?;
    let window = match (opt("window_lo_hz")?, opt("window_hi_hz")?) {
        (Some(a), Some(b)) => Some((a, b)),
        _ => None,
    };
    let run = match opt("run_duration_s")? {
        None => None,
        Some(duration_s) => Some(RunFigures {
            duration_s,
            probe_peak_pa: num("run_probe_peak_pa")?,
            probe_ptp_pa: num("run_probe_ptp_pa")?,
            string_peak_pa: num("run_string_peak_pa")?,
            string_ptp_pa: num("run_string_ptp_pa")?,
            steps: 0,
        }),
    };
    let length_m = num("length_m")?;
    Ok(PlanRow {
        rod_count: int("rod_count")?,
        length_m,
        n: int("n")?,
        i: int("i")?,
        mode_frequency_hz: num("mode_frequency_hz")?,
        detuning_zeta: num("detuning_zeta")?,
        steady: LengthResponse {
            length_m,
            f0_hz: num("f0_hz")?,
            depth_m: num("probe_depth_m")?,
            peak_stress_pa: f64::NAN,
            ptp_stress_pa: num("probe_ptp_stress_pa")?,
            string_peak_stress_pa: num("string_peak_stress_pa")?,
            string_ptp_stress_pa: num("string_ptp_stress_pa")?,
            string_ptp_depth_m: num("string_ptp_depth_m")?,
            bottom_ptp_displacement_m: f64::NAN,
        },
        steady_work_per_blow_j: num("steady_work_per_blow_j")?,
        energy_factor: num("energy_factor")?,
        tau_s: num("tau_s")?,
        time_at_length_s: num("time_at_length_s")?,
        buildup_factor: num("buildup_factor")?,
        resonant_ptp_pa: num("resonant_ptp_pa")?,
        reached_ptp_pa: num("reached_ptp_pa")?,
        reached_peak_pa: num("reached_peak_pa")?,
        energy_limited_ptp_pa: num("energy_limited_ptp_pa")?,
        energy_limited_peak_pa: num("energy_limited_peak_pa")?,
        continuum_ptp_pa: num("continuum_ptp_pa")?,
        damage_per_hour: num("damage_per_hour")?,
        damage_at_length: num("damage_at_length")?,
        damage_at_length_energy_limited: num("damage_at_length_energy_limited")?,
        window_hz: window,
        safe_fraction: num("safe_fraction")?,
        verdict,
        run,
    })
}

/// The plan's table from the text of a merged (checked) `plan.csv` at `path`: the rows the
/// summary and the plot are drawn from (see the module doc for the two figures not in it).
pub fn table_from_csv(spec: &PlanSpec, path: &Path, text: &str) -> Result<PlanTable, PlanError> {
    let mut lines = text.lines();
    if lines.next() != Some(COLUMNS.join(",").as_str()) {
        return Err(bad(
            path,
            "line 1".into(),
            "(header)".into(),
            "the plan CSV header",
        ));
    }
    let rows = lines
        .enumerate()
        .map(|(j, l)| {
            let fields: Vec<&str> = l.split(',').collect();
            if fields.len() != COLUMNS.len() {
                return Err(bad(
                    path,
                    format!("line {}", j + 2),
                    format!("{} fields", fields.len()),
                    &format!("{} fields", COLUMNS.len()),
                ));
            }
            row_from_fields(path, j + 2, &fields)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(PlanTable {
        rows,
        closed_form: spec.scenario.string.as_uniform().is_some(),
    })
}
