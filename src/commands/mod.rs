//! The text the CLI commands print, as library functions (so tests can call them).

pub mod calibrate;
pub mod check_timing;
pub mod envelope;
pub mod estimate;
pub mod export;
pub mod impulse;
pub mod modes;
pub mod outputs;
pub mod plan;
pub mod progress;
pub mod recover;
pub mod run;
pub mod signals;
pub mod sweep;
pub mod validate;
pub mod xt;

use thiserror::Error;

/// Where a command writes what it prints (standard output in the CLI, which ends quietly when
/// the reader has gone away; a `String` in tests).
pub type Print<'a> = &'a mut dyn FnMut(&str);

/// Errors a command can report, split into bad input (exit code 2) and run-time failures
/// (exit code 1).
#[derive(Debug, Error)]
pub enum CommandError {
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// A command-line value is invalid.
    #[error("invalid value for {flag}: {value}: {allowed}")]
    Usage {
        /// The flag.
        flag: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// Modal analysis failed.
    #[error(transparent)]
    Modal(#[from] crate::modal::ModalError),
    /// The excitation could not be analysed or written.
    #[error(transparent)]
    Excitation(#[from] crate::excitation::ExcitationError),
    /// The solver refused the settings or failed.
    #[error(transparent)]
    Solver(crate::solver::SolverError),
    /// The solver refused the settings of a scenario.
    #[error("{}: {source}", file.display())]
    SolverFor {
        /// The scenario file.
        file: std::path::PathBuf,
        /// The solver's reason.
        source: crate::solver::SolverError,
    },
    /// The output file could not be written.
    #[error(transparent)]
    Output(crate::output::OutputError),
    /// A file could not be written at run time.
    #[error("{0}")]
    Io(String),
    /// Validation failed.
    #[error("validation: {0}")]
    Validation(String),
    /// The scenario could not be turned into a runnable case.
    #[error(transparent)]
    Case(#[from] crate::case::CaseError),
    /// The run was stopped by a signal (the output file is finished and marked incomplete).
    #[error("interrupted")]
    Interrupted,
    /// The run was stopped by signal number `.0` (the output file is finished and marked
    /// incomplete); exit code 128 + the number (130 for SIGINT, 143 for SIGTERM).
    #[error("interrupted by signal {0}")]
    InterruptedBy(i32),
}

impl CommandError {
    /// Process exit code: 2 for bad input or usage, 1 for a failure at run time.
    pub fn exit_code(&self) -> i32 {
        match self {
            CommandError::Scenario(_) | CommandError::Usage { .. } => 2,
            CommandError::Excitation(e) => e.exit_code(),
            CommandError::SolverFor { .. } => 2,
            CommandError::Io(_) => 1,
            CommandError::Solver(e) => solver_exit_code(e),
            CommandError::Output(_) | CommandError::Interrupted | CommandError::Validation(_) => 1,
            CommandError::Modal(_) => 1,
            CommandError::Case(
                crate::case::CaseError::Contact { .. } | crate::case::CaseError::Options { .. },
            ) => 2,
            CommandError::Case(crate::case::CaseError::Solver { source, .. }) => {
                solver_exit_code(source)
            }
            CommandError::InterruptedBy(sig) => 128 + sig,
        }
    }
}

/// Exit code of a solver error: 1 for a failure during the run, 2 for settings it refused.
fn solver_exit_code(e: &crate::solver::SolverError) -> i32 {
    use crate::solver::SolverError as E;
    match e {
        E::NonFinite { .. }
        | E::EnergyDrift { .. }
        | E::BottomLoad { .. }
        | E::Modal(_)
        | E::Singular
        | E::Observer(_) => 1,
        _ => 2,
    }
}

/// Checks before any work that an output path can be created: its folder exists and it is not
/// itself a folder (bad input, exit code 2).
pub fn check_output_path(flag: &str, path: &std::path::Path) -> Result<(), CommandError> {
    let usage = |allowed: String| CommandError::Usage {
        flag: flag.into(),
        value: path.display().to_string(),
        allowed,
    };
    if path.is_dir() {
        return Err(usage("is a folder; give a file name".into()));
    }
    match path.parent().filter(|p| !p.as_os_str().is_empty()) {
        Some(dir) if !dir.is_dir() => Err(usage(format!(
            "the folder {} does not exist",
            dir.display()
        ))),
        _ => Ok(()),
    }
}

/// Checks before any work that an output folder can be written (bad input, exit code 2): the
/// folder exists and is a folder, or its nearest existing ancestor is a folder (the command
/// creates the missing levels later, like `mkdir -p`); the folder that will be written to (the
/// folder itself, or that ancestor) accepts a new file, tried with a probe file that is removed
/// again. Creates nothing that stays.
pub fn check_output_dir(flag: &str, dir: &std::path::Path) -> Result<(), CommandError> {
    use std::path::Path;
    let usage = |allowed: String| CommandError::Usage {
        flag: flag.into(),
        value: dir.display().to_string(),
        allowed,
    };
    if dir.as_os_str().is_empty() {
        return Err(usage("must not be empty; give a folder".into()));
    }
    // The nearest existing path: the folder itself or the ancestor `create_dir_all` starts at.
    let existing = dir
        .ancestors()
        .map(|a| {
            if a.as_os_str().is_empty() {
                Path::new(".")
            } else {
                a
            }
        })
        .find(|a| a.exists())
        .unwrap_or(Path::new("."));
    if !existing.is_dir() {
        return Err(usage(if existing == dir {
            "is a file, not a folder".into()
        } else {
            format!(
                "cannot create the folder: {} is not a folder",
                existing.display()
            )
        }));
    }
    let mut last = None;
    for attempt in 0..8 {
        let probe = existing.join(format!(
            ".dthsim-write-probe-{}-{attempt}",
            std::process::id()
        ));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&probe)
        {
            Ok(f) => {
                drop(f);
                let _ = std::fs::remove_file(&probe);
                return Ok(());
            }
            // A leftover probe of the same name: try another name.
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => {
                last = Some(e);
                break;
            }
        }
    }
    let why = last.map(|e| format!(" ({e})")).unwrap_or_default();
    Err(usage(format!(
        "the folder {} is not writable{why}",
        existing.display()
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_dir_check_creates_nothing() {
        let base = std::env::temp_dir().join(format!("dthsim-out-dir-{}", std::process::id()));
        std::fs::create_dir_all(&base).unwrap();
        // A missing folder under a writable one is fine (the command creates it later).
        let missing = base.join("a").join("b");
        assert!(check_output_dir("--out", &missing).is_ok());
        assert!(check_output_dir("--out", &base).is_ok());
        assert!(!base.join("a").exists());
        assert_eq!(
            std::fs::read_dir(&base).unwrap().count(),
            0,
            "probe left behind"
        );
        let file = base.join("f");
        std::fs::write(&file, "x").unwrap();
        let e = check_output_dir("--out", &file.join("d")).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert_eq!(
            e.to_string(),
            format!(
                "invalid value for --out: {}: cannot create the folder: {} is not a folder",
                file.join("d").display(),
                file.display()
            )
        );
        assert!(check_output_dir("--out", std::path::Path::new("")).is_err());
        let _ = std::fs::remove_dir_all(&base);
    }
}
