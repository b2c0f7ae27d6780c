//! `dthsim plan PLAN.toml`: the engineering answers of [`crate::plan`] for every rod count;
//! writes `plan.csv`, `plan.svg` and `summary.md` into the plan's output folder and returns the
//! summary (printed).

use std::path::{Path, PathBuf};

use super::CommandError;
use crate::plan::{output, run_plan, PlanError, PlanSpec};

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

/// Runs the plan at `path`; `out_dir` overrides the plan's `output_dir`.
pub fn plan(path: &Path, out_dir: Option<PathBuf>) -> Result<String, CommandError> {
    let spec = PlanSpec::load(path).map_err(command_error)?;
    let dir = out_dir.unwrap_or_else(|| spec.output_dir.clone());
    super::check_output_dir("--out", &dir)?;
    let table = run_plan(&spec).map_err(command_error)?;
    std::fs::create_dir_all(&dir)
        .map_err(|e| CommandError::Io(format!("cannot create {}: {e}", dir.display())))?;
    let csv = dir.join("plan.csv");
    let svg = dir.join("plan.svg");
    let md = dir.join("summary.md");
    std::fs::write(&csv, output::to_csv(&spec, &table))
        .map_err(|e| CommandError::Io(format!("cannot write {}: {e}", csv.display())))?;
    output::write_plot(&spec, &table, &svg).map_err(command_error)?;
    let text = output::summary(&spec, &table, &csv, &svg);
    std::fs::write(&md, &text)
        .map_err(|e| CommandError::Io(format!("cannot write {}: {e}", md.display())))?;
    Ok(text)
}
