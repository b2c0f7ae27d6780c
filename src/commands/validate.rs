//! `dthsim validate [--quick] [--out DIR]`: the time-domain solution against the analytic modal
//! solution at the paper's four lengths ([`crate::validation`]); writes `report.md` and the SVG
//! figures, prints the report and fails when an accuracy check fails.

use std::path::PathBuf;

use super::{CommandError, Print};

/// Runs the validation, writes the report into `out` (default `validation/`, or
/// `out/validation-quick` with `quick`) and prints it; an accuracy check that fails is an error
/// after the report is written.
pub fn validate(
    quick: bool,
    out: Option<PathBuf>,
    follow_symlinks: bool,
    print: Print,
) -> Result<(), CommandError> {
    let t0 = std::time::Instant::now();
    let given = out.is_some();
    let dir = out.unwrap_or_else(|| {
        PathBuf::from(if quick {
            "out/validation-quick"
        } else {
            "validation"
        })
    });
    // Before minutes of computation: the report and figures must be writable.
    super::check_output_dir(if given { "--out" } else { "--out (default)" }, &dir)?;
    let scenarios = crate::validation::paper_scenarios()?;
    let (results, conv) = crate::validation::run_all_and_convergence(&scenarios, quick)
        .map_err(CommandError::Validation)?;
    let cmd = format!(
        "cargo run --release -- validate{}",
        if quick { " --quick" } else { "" }
    );
    let report = crate::validation::write_report(
        &results,
        conv.as_ref(),
        &dir,
        quick,
        &cmd,
        t0.elapsed().as_secs_f64(),
    )
    .map_err(CommandError::Validation)?;
    let path = dir.join("report.md");
    super::outputs::claim_output("--out", &path, &mut Vec::new(), follow_symlinks)?
        .write_all_and_commit(report.as_bytes(), "the validation report")?;
    print(&report);
    print(&format!("report written to {}\n", path.display()));
    let failed: Vec<String> = crate::validation::accuracy_checks(&results, quick)
        .into_iter()
        .filter(|c| c.status == crate::validation::CheckStatus::Fail)
        .map(|c| format!("{} (measured {})", c.name, c.measured))
        .collect();
    if !failed.is_empty() {
        return Err(CommandError::Validation(format!(
            "{} accuracy check(s) failed: {}",
            failed.len(),
            failed.join("; ")
        )));
    }
    Ok(())
}
