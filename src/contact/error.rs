//! Errors of the contact layer: one line each, naming the parameter (its scenario key path),
//! the value and what is allowed.

use thiserror::Error;

/// A contact-model parameter is invalid, or a step of the model failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ContactError {
    /// A parameter is outside its allowed range.
    #[error("{key} = {value}: {allowed}")]
    Invalid {
        /// Key path of the parameter, e.g. `contact.rock.unloading_stiffness_n_m`.
        key: String,
        /// The value found, as text.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The coupled step found no consistent set of contact forces (should not happen for
    /// valid parameters: the laws are monotone and the flexibilities positive).
    #[error("t = {time_s} s: no consistent contact state found ({what})")]
    NoSolution {
        /// Time of the step, s.
        time_s: f64,
        /// What failed.
        what: String,
    },
}

impl ContactError {
    pub(crate) fn invalid(
        key: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            key: key.into(),
            value: crate::scenario::bounds::one_line(value.to_string()),
            allowed: crate::scenario::bounds::one_line(allowed.into()),
        }
    }
}
