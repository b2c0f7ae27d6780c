//! Resonance map and parameter sweeps (project issue 8).
//!
//! # What is computed
//!
//! - **Resonance condition** (paper Eq. 27): harmonic `n f0` meets free-free mode `i` at
//!   `l = i a / (2 n f0)`, `a = sqrt(E / rho)` ([`crate::analytic::resonant_lengths`]).
//! - **Analytic steady-state sweeps** over string length `l` and impact frequency `f0`
//!   ([`engine::HystereticMap`]): peak and peak-to-peak stress at the depth
//!   `x = depth_fraction * l` and the maxima over `string_points` depths, and the peak-to-peak
//!   bottom displacement relative to the rigid-body motion. The engine is the closed-form
//!   hysteretic transfer function `sigma_n(x) = c_n sin(k_n x) / (S sin(k_n l))`,
//!   `k_n = n w sqrt(rho / (E (1 + 2 i zeta)))` (docs/physics.md §4, the steady state of Eqs. 19-25
//!   summed over all modes): it costs `O(harmonics)` per length instead of
//!   `O(harmonics x modes)` for the modal sum, and it agrees with the constant-zeta modal sum of
//!   the paper to about 1e-4 in peak-to-peak stress.
//! - **Time-domain sweeps** over any scenario key ([`time_domain`]): the FE model integrated
//!   from rest, one case per rayon task, summarised over the last impact period.
//!
//! # Determinism
//!
//! Every case is computed by one task, sequentially, with no reduction across cases, and the
//! cases are written in their index order: the output is bit-identical for any number of rayon
//! threads. A shard `K/N` computes the contiguous case slice `[(K-1) M / N, K M / N)` of the `M`
//! cases; [`table::merge_parts`] joins the part files into exactly the single-run output.
//!
//! # Layout
//!
//! - `fft`: radix-2 FFT used to synthesise one period from the harmonics.
//! - `engine`: the hysteretic length map.
//! - `estimate`: per-shard cases, time and memory from measured per-case costs (`--estimate`).
//! - `extremum`: the exact extremes of a periodic series (root of its derivative).
//! - `spec`: the sweep spec file (TOML) and its validation.
//! - `cases`: case enumeration and evaluation (analytic and time domain), shards.
//! - `time_domain`: the summary observer of a time-domain case.
//! - `table`: CSV output, part files and merging.
//! - `verify`: the checks of part files against the spec before merging (size, shard slice,
//!   every row's parameters recomputed from the spec, finite values).
//! - `plot`: SVG plots (amplitude against length, heat map over `(l, f0)` with the Eq. 27 lines).
//! - `peaks`: resonance peaks of a length sweep.

pub mod cases;
pub mod engine;
pub mod estimate;
pub mod extremum;
pub mod fe_map;
pub mod fft;
pub mod peaks;
pub mod plot;
pub mod spec;
pub mod table;
pub mod time_domain;
pub mod verify;

use std::path::PathBuf;

pub use cases::{run_sweep, Shard};
pub use engine::{HystereticMap, LengthResponse, MapSettings, Workspace};
pub use peaks::{resonance_peaks, Peak};
pub use spec::{Method, SweepSpec};
pub use table::{merge_checked, merge_parts, SweepTable};

/// Errors of the sweep layer. [`SweepError::is_input_error`] tells bad input (exit code 2) from
/// failures at run time (exit code 1).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A value is out of range.
    #[error("{what} = {value}: allowed: {allowed}")]
    Invalid {
        /// What was wrong.
        what: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A key of a sweep spec file is invalid.
    #[error("{file}: key `{key}` = {value}: {allowed}")]
    Spec {
        /// The spec file.
        file: PathBuf,
        /// Key path.
        key: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A sweep spec file is not valid TOML or does not fit the schema.
    #[error("{file}:{line}: {message}")]
    SpecSyntax {
        /// The spec file.
        file: PathBuf,
        /// Line (0 if unknown).
        line: usize,
        /// The parser's message (one line).
        message: String,
    },
    /// The base scenario (or a scenario derived from it by a sweep value) is invalid.
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// The excitation cannot be expanded.
    #[error(transparent)]
    Excitation(#[from] crate::excitation::ExcitationError),
    /// A part file is malformed or does not belong with the others.
    #[error("part file {file}: {message}")]
    Part {
        /// The part file.
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A time-domain case failed at run time.
    #[error("case {case} ({values}): {message}")]
    Case {
        /// Case index.
        case: usize,
        /// Its parameter values.
        values: String,
        /// The solver's message.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{action} {path}: {message}")]
    Io {
        /// "cannot read", "cannot write", ...
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The system's message.
        message: String,
    },
}

impl SweepError {
    pub(crate) fn invalid(
        what: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            what: what.into(),
            value: crate::scenario::bounds::one_line(value.to_string()),
            allowed: crate::scenario::bounds::one_line(allowed.into()),
        }
    }

    pub(crate) fn io(
        action: &'static str,
        path: &std::path::Path,
        e: impl std::fmt::Display,
    ) -> Self {
        Self::Io {
            action,
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }

    /// Whether the error is bad input (spec, scenario, values, part files, a file that cannot be
    /// read) rather than a failure at run time (writing output, a diverging case).
    pub fn is_input_error(&self) -> bool {
        match self {
            // a spec or part file that cannot be read is a bad argument
            Self::Io { action, .. } => *action == "cannot read",
            Self::Case { .. } => false,
            _ => true,
        }
    }
}
