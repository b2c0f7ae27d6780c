//! `dthsim plan-merge PLAN.toml --shards N`: joins the parts `plan.part-K-of-N.csv` of a
//! sharded plan (`dthsim plan --shard K/N`) into `plan.csv`, checking every part against the
//! plan spec: all `N` parts present (missing ones named), the header equal to the plan's
//! columns, and each part holding exactly the rows of its shard (the contiguous slice
//! [`crate::sweep::Shard::range`] of the lengths), with the rod count and length of each row
//! equal to the spec's (the length written in shortest round-trip form, compared exactly), the
//! same number of fields as the header, and every numeric field a number. The merged text
//! equals the single run's `plan.csv` (`tests/plan.rs`).

use std::path::{Path, PathBuf};

use super::output::COLUMNS;
use super::spec::PlanSpec;
use super::PlanError;
use crate::sweep::Shard;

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
