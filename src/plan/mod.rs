//! `dthsim plan`: engineering answers for a hole drilled rod by rod (project issue 18).
//!
//! For each string length of the plan (rod count `k`: pipe `k L_rod` plus the sections below
//! the top one, e.g. the hammer body) at the nominal impact frequency `f0`:
//!
//! - the dominant Eq. 27 resonance `(n, i)`: harmonic `n f0` against the natural frequency
//!   `f_i` of elastic mode `i` of the actual stack (continuum transfer matrices,
//!   [`continuum::natural_frequencies_hz`]; `f_i = i a / (2 l)` for a uniform string, Eq. 27),
//!   the pair with the largest single-mode stress estimate `|c_n| A(r) / i`,
//!   `A(r) = 1 / |1 - r^2 + 2 i zeta r|`, `r = n f0 / f_i` (uniform-rod modal weights:
//!   mode `i`'s stress amplitude is `|c_n| A 2 |sin(i pi x / l)| / (S i pi)`); its detuning in
//!   units of zeta, `(r - 1) / zeta` (`|.| <= 1`: inside the half-power band);
//! - the steady state (docs/physics.md §4, paper Eqs. 19-25): probe and string peak-to-peak stress by
//!   the sweep engine's closed form for a uniform string ([`crate::sweep::HystereticMap`]) or by
//!   the FE frequency map otherwise ([`crate::sweep::fe_map::evaluate`]), the same functions
//!   `dthsim sweep` calls;
//! - the steady work per blow of the prescribed force and the energy-limited factor
//!   `sqrt(E_blow / W_T)` ([`crate::analytic::energy`], docs/physics.md §8);
//! - build-up: `tau = 1 / (zeta w_i)`; the time at the length is `t_L = L_rod / ROP`; starting
//!   from rest, the resonant mode's envelope is `b(t) = |1 - e^{-(zeta w_i + i (n w - w_i)) t}|`
//!   (detuned: it beats and can reach up to 2 before settling at 1); the stress reached is
//!   estimated as `sigma_nonres + sigma_res max_{t <= t_L} b(t)` with `sigma_res` the resonant
//!   mode's peak-to-peak (clipped to the steady value). An estimate: the string does not start
//!   from rest when a rod is added, and the other modes are taken as settled;
//! - fatigue: rainflow ([`crate::fatigue`]) of the steady stress period at the depth of the
//!   largest peak-to-peak (continuum stress history, [`continuum::stress_period_into`]), scaled
//!   by the reached/steady ratio (conservative: the largest amplitude of the stay for all of
//!   it), Miner damage per hour and over `t_L`, and the same with the energy-limited amplitude;
//! - the f0 window: the steady string peak-to-peak over the operating range of f0 on a grid;
//!   the widest interval below the threshold;
//! - a verdict: `above yield` (reached peak or its energy-limited bound above the yield
//!   strength), `energy-limited` (steady work per blow above the blow energy), `near
//!   resonance` (`|detuning| <= near_resonance_zeta`), else `ok`.
//!
//! Every figure but the energy-limited ones rests on the prescribed force, which is an unlimited
//! energy source at resonance; the outputs say so.

pub mod continuum;
pub mod evaluate;
pub mod merge;
pub mod output;
pub mod spec;
pub mod time_domain;

pub use evaluate::{run_plan, run_plan_shard, PlanRow, PlanTable, Verdict};
pub use spec::PlanSpec;

/// Errors of the plan layer: bad input names the file, key, value and what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// A key of the plan file has a bad value.
    #[error("{file}: {key} = {value}: {allowed}")]
    Invalid {
        /// The plan file.
        file: std::path::PathBuf,
        /// Key path.
        key: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The plan file is not valid TOML or does not fit the schema.
    #[error("{file}: {message}")]
    Syntax {
        /// The plan file.
        file: std::path::PathBuf,
        /// The parser's message (one line).
        message: String,
    },
    /// The base scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// The sweep engines refused a case.
    #[error(transparent)]
    Sweep(#[from] crate::sweep::SweepError),
    /// The case layer refused a time-domain row.
    #[error(transparent)]
    Case(#[from] crate::case::CaseError),
    /// The analytic layer refused a case.
    #[error(transparent)]
    Analytic(#[from] crate::analytic::AnalyticError),
    /// An output file could not be written.
    #[error("cannot write {path}: {message}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The system's message.
        message: String,
    },
}

impl PlanError {
    /// Whether the error is bad input (exit code 2) rather than a failure at run time.
    pub fn is_input_error(&self) -> bool {
        match self {
            Self::Io { .. } => false,
            Self::Sweep(e) => e.is_input_error(),
            Self::Case(e) => !matches!(e, crate::case::CaseError::Solver { .. }),
            _ => true,
        }
    }
}
