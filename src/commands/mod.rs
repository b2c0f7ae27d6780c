//! The text the CLI commands print, as library functions (so tests can call them).

pub mod calibrate;
pub mod modes;
pub mod run;
pub mod sweep;

use thiserror::Error;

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
    /// The run was stopped by a signal (the output file is finished and marked incomplete).
    #[error("interrupted")]
    Interrupted,
}

impl CommandError {
    /// Process exit code: 2 for bad input or usage, 1 for a failure at run time.
    pub fn exit_code(&self) -> i32 {
        match self {
            CommandError::Scenario(_) | CommandError::Usage { .. } => 2,
            CommandError::Excitation(e) => e.exit_code(),
            CommandError::SolverFor { .. } => 2,
            CommandError::Io(_) => 1,
            CommandError::Solver(e) => match e {
                crate::solver::SolverError::NonFinite { .. }
                | crate::solver::SolverError::EnergyDrift { .. }
                | crate::solver::SolverError::BottomLoad { .. }
                | crate::solver::SolverError::Modal(_)
                | crate::solver::SolverError::Singular
                | crate::solver::SolverError::Observer(_) => 1,
                _ => 2,
            },
            CommandError::Output(_) | CommandError::Interrupted | CommandError::Validation(_) => 1,
            CommandError::Modal(_) => 1,
        }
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
