//! The text the CLI commands print, as library functions (so tests can call them).

pub mod modes;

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
}

impl CommandError {
    /// Process exit code: 2 for bad input or usage, 1 for a failure at run time.
    pub fn exit_code(&self) -> i32 {
        match self {
            CommandError::Scenario(_) | CommandError::Usage { .. } => 2,
            CommandError::Modal(_) => 1,
        }
    }
}
