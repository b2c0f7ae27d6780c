//! Errors of the excitation layer: every message is one line naming the file, the key path or
//! CSV row, the offending value and what is allowed.

use std::path::PathBuf;

/// What went wrong while building, analysing or writing an excitation.
#[derive(Debug, thiserror::Error)]
pub enum ExcitationError {
    /// A scenario key has a value outside its allowed range.
    #[error("{}: {key} = {value}: {allowed}", file.display())]
    InvalidValue {
        /// Scenario file.
        file: PathBuf,
        /// Full key path, e.g. `excitation.tau_s`.
        key: String,
        /// The offending value as written.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The CSV file of a tabulated history could not be read.
    #[error("{}: {key} = {}: cannot read the CSV file: {source}", file.display(), csv.display())]
    CsvRead {
        /// Scenario file.
        file: PathBuf,
        /// Key holding the path, e.g. `excitation.path`.
        key: String,
        /// The CSV path as resolved.
        csv: PathBuf,
        /// Underlying I/O error.
        source: std::io::Error,
    },
    /// A row of a CSV force history is malformed.
    #[error("{}: row {row}: {problem}", csv.display())]
    CsvRow {
        /// The CSV file.
        csv: PathBuf,
        /// 1-based line number in the file.
        row: usize,
        /// What is wrong and what is allowed, including the offending text.
        problem: String,
    },
    /// A CSV force history has fewer than two data rows.
    #[error("{}: {rows} data row(s): a tabulated force history needs at least 2 rows (time_s, force_n)", csv.display())]
    CsvTooFewRows {
        /// The CSV file.
        csv: PathBuf,
        /// Number of data rows found.
        rows: usize,
    },
    /// A Fourier series was asked of a history that does not repeat.
    #[error("{what}: is one-shot (no period); a Fourier series needs a periodic history (set period_s, or periodic = true for a CSV)")]
    NotPeriodic {
        /// Description of the history.
        what: String,
    },
    /// An output file could not be written.
    #[error("{}: cannot write {what}: {source}", path.display())]
    Write {
        /// Output path.
        path: PathBuf,
        /// What was being written (e.g. "spectrum CSV").
        what: &'static str,
        /// Underlying I/O error.
        source: std::io::Error,
    },
    /// The plot could not be drawn.
    #[error("{}: cannot draw the pulse plot: {message}", path.display())]
    Plot {
        /// Output path.
        path: PathBuf,
        /// The plotting backend's message.
        message: String,
    },
}

impl ExcitationError {
    /// Process exit code: 1 for writing an output (a failure at run time, e.g. a full disk),
    /// 2 for bad input.
    pub fn exit_code(&self) -> i32 {
        match self {
            // A path that cannot be opened (missing folder, no permission, a folder) is bad
            // input; a write that fails once open (a full disk) is a run-time failure.
            ExcitationError::Write { source, .. } => match source.kind() {
                std::io::ErrorKind::NotFound
                | std::io::ErrorKind::PermissionDenied
                | std::io::ErrorKind::IsADirectory
                | std::io::ErrorKind::NotADirectory => 2,
                _ => 1,
            },
            ExcitationError::Plot { .. } => 1,
            _ => 2,
        }
    }
}
