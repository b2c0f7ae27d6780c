//! `dthsim plan PLAN.toml`: the engineering answers of [`crate::plan`] for every rod count;
//! writes `plan.csv`, `plan.svg` and `summary.md` into the plan's output folder and returns the
//! summary (printed).

use std::path::{Path, PathBuf};

use super::CommandError;
use crate::plan::{output, run_plan_shard, PlanError, PlanSpec};

/// Maps a plan error to the command layer (bad input: exit code 2).
pub fn command_error(e: PlanError) -> CommandError {
    match e {
        PlanError::Scenario(s) => CommandError::Scenario(s),
        PlanError::Sweep(s) => super::sweep::command_error(s),
        e if e.is_input_error() => CommandError::Usage {
            flag: "PLAN".into(),
            value: e.to_string(),
            allowed: "see README.md, \"Planning a hole\"".into(),
        },
        e => CommandError::Io(e.to_string()),
    }
}

/// Runs the plan at `path`; `out_dir` overrides the plan's `output_dir`. With `shard` = `K/N`
/// only that slice of the lengths is computed and written to `plan.part-K-of-N.csv` (the parts'
/// rows in `K` order under one header are exactly the single run's `plan.csv`); the summary and
/// the plot need the whole plan.
pub fn plan(
    path: &Path,
    out_dir: Option<PathBuf>,
    shard: Option<&str>,
) -> Result<String, CommandError> {
    let spec = PlanSpec::load(path).map_err(command_error)?;
    let shard = shard
        .map(|text| {
            crate::sweep::Shard::parse(text).map_err(|_| CommandError::Usage {
                flag: "--shard".into(),
                value: text.into(),
                allowed: "K/N with integers 1 <= K <= N, e.g. 2/8".into(),
            })
        })
        .transpose()?;
    let dir = out_dir.unwrap_or_else(|| spec.output_dir.clone());
    super::check_output_dir("--out", &dir)?;
    let table = run_plan_shard(&spec, shard).map_err(command_error)?;
    std::fs::create_dir_all(&dir)
        .map_err(|e| CommandError::Io(format!("cannot create {}: {e}", dir.display())))?;
    if let Some(s) = shard {
        let part = dir.join(format!("plan.part-{}-of-{}.csv", s.index, s.count));
        std::fs::write(&part, output::to_csv(&spec, &table))
            .map_err(|e| CommandError::Io(format!("cannot write {}: {e}", part.display())))?;
        return Ok(format!(
            "{}: shard {}/{}: {} of {} lengths written to {}\n",
            spec.name,
            s.index,
            s.count,
            table.rows.len(),
            spec.lengths.len(),
            part.display()
        ));
    }
    output::write_outputs(&spec, &table, &output::to_csv(&spec, &table), &dir)
        .map_err(command_error)
}

/// `dthsim plan-merge PLAN.toml --shards N`: checks the parts `plan.part-K-of-N.csv` in the
/// plan's output folder (or `out_dir`) against the plan ([`crate::plan::merge`]) and writes
/// `plan.csv`, `plan.svg` and `summary.md` as `dthsim plan` does; returns the summary.
pub fn plan_merge(
    path: &Path,
    out_dir: Option<PathBuf>,
    shards: usize,
) -> Result<String, CommandError> {
    let spec = PlanSpec::load(path).map_err(command_error)?;
    let dir = out_dir.unwrap_or_else(|| spec.output_dir.clone());
    let text = crate::plan::merge::merge_parts(&spec, &dir, shards).map_err(command_error)?;
    let table = crate::plan::merge::table_from_csv(&spec, &dir.join("plan.csv"), &text)
        .map_err(command_error)?;
    let summary = output::write_outputs(&spec, &table, &text, &dir).map_err(command_error)?;
    Ok(format!(
        "{}: {shards} part(s) checked against the plan ({} lengths), merged\n{summary}",
        spec.name,
        spec.lengths.len(),
    ))
}
