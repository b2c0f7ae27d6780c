//! Errors of the scenario layer: one line each, naming the file, the key path, the value and
//! what is allowed.

use std::path::PathBuf;

use thiserror::Error;

/// A scenario file could not be read, parsed or validated.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{}: cannot read scenario file: {source}", file.display())]
    Io {
        /// The scenario file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// TOML syntax error.
    #[error("{}:{line}: TOML syntax error: {message}", file.display())]
    Syntax {
        /// The scenario file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// The parser's message.
        message: String,
    },
    /// A key is unknown, missing, of the wrong type (serde level) or given twice.
    #[error("{}:{line}: {key}: {message}", file.display())]
    Schema {
        /// The scenario file.
        file: PathBuf,
        /// 1-based line, 0 if unknown.
        line: usize,
        /// Key path, e.g. `string.sections[0].length_m`.
        key: String,
        /// What is wrong, including the value found and what was expected.
        message: String,
    },
    /// A value is outside its allowed range or inconsistent with another.
    #[error("{}: {key} = {value}: {allowed}", file.display())]
    Invalid {
        /// The scenario file.
        file: PathBuf,
        /// Key path.
        key: String,
        /// The value found, as written.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A setting that a later version implements.
    #[error("{}: {key} = {value}: not implemented yet ({what})", file.display())]
    NotImplemented {
        /// The scenario file.
        file: PathBuf,
        /// Key path.
        key: String,
        /// The value found.
        value: String,
        /// What is missing.
        what: String,
    },
    /// The excitation table (or its CSV file) is invalid.
    #[error(transparent)]
    Excitation(#[from] crate::excitation::ExcitationError),
}

impl ScenarioError {
    /// Builds an [`ScenarioError::Invalid`].
    pub fn invalid(
        file: &std::path::Path,
        key: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        use super::bounds::one_line;
        Self::Invalid {
            file: file.to_path_buf(),
            key: one_line(key.into()),
            value: one_line(value.to_string()),
            allowed: one_line(allowed.into()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A value with a newline or an escape character (a fuzzed `kind = "n\ne"`) stays on the
    /// error's one line, escaped; a plain value is unchanged.
    #[test]
    fn invalid_values_stay_on_one_line() {
        let f = std::path::Path::new("s.toml");
        let e = ScenarioError::invalid(f, "damping.kind", "\"n\ne\u{1b}\"", "must be \"modal\"");
        let msg = e.to_string();
        assert!(!msg.contains('\n') && !msg.contains('\u{1b}'), "{msg:?}");
        assert_eq!(
            msg,
            "s.toml: damping.kind = \"n\\ne\\u{1b}\": must be \"modal\""
        );
        let plain = ScenarioError::invalid(f, "mesh.mass", "\"lumpy\"", "one of ...");
        assert_eq!(
            plain.to_string(),
            "s.toml: mesh.mass = \"lumpy\": one of ..."
        );
    }
}
