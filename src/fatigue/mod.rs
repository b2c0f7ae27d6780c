//! Fatigue: rainflow cycle counting (ASTM E1049-85 (2011) §5.4.4, three-point rule with
//! residue), S-N curves per section (Basquin segments, two slopes, optional endurance limit,
//! optional Goodman mean-stress correction) and Palmgren-Miner damage (to be folded into
//! `docs/physics.md`, section "Fatigue"; the paper has no fatigue equations).
//!
//! - [`mod@rainflow`]: reversals and cycles `(range, mean, count = 1 or 1/2)` of a stress history.
//! - [`SnCurve`]: `N(Δσ)`, the cycles to failure at a stress range, from a curve the user gives
//!   (no built-in default); [`SnCurve::dnv_b1_in_air`] is a named example from a standard.
//! - [`miner_damage`]: `D = sum_j n_j / N(Δσ_j)`; [`damage_per_hour`].
//!
//! Units: pascals for stresses, cycles are counts, time in seconds.

pub mod rainflow;
pub mod sn;

pub use rainflow::{rainflow, reversals, Cycle};
pub use sn::{MeanStressCorrection, SnCurve, SnError, SnSpec};

/// Palmgren-Miner damage `D = sum_j count_j / N(range_j, mean_j)` of a cycle list (a half
/// cycle counts 1/2). `f64::INFINITY` when a cycle's mean reaches the ultimate strength of the
/// Goodman correction (immediate failure).
pub fn miner_damage(cycles: &[Cycle], curve: &SnCurve) -> f64 {
    cycles
        .iter()
        .map(|c| c.count / curve.cycles_to_failure(c.range, c.mean))
        .sum()
}

/// Damage per hour of a stress record of `duration_s` seconds that repeats (e.g. one steady
/// period, or a run's window): `D_record * 3600 / duration_s`.
pub fn damage_per_hour(record_damage: f64, duration_s: f64) -> Option<f64> {
    (duration_s.is_finite() && duration_s > 0.0).then(|| record_damage * 3600.0 / duration_s)
}
