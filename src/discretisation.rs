//! Choice of mesh and mass matrix (and, for the time-domain solver, the time step).
//!
//! Frequency errors of linear bar elements for a wave `theta = k h` (physics.md §6):
//! consistent mass `+theta²/24`, lumped `-theta²/24`, mixed `-theta⁴/480`. At a resonant length
//! with damping ratio `zeta` a frequency error above `~zeta` detunes the resonance, so the
//! automatic choice keeps the error of the highest frequency of interest below a target
//! (default `zeta / 10`, or `1e-4` without damping). The mixed mass matrix is fourth order, so
//! it needs the fewest elements: `h = theta_max / k_max` with `theta_max = (480 target)^(1/4)`
//! and `k_max = 2 pi f_max / a_min`.

use crate::model::{DrillString, MassMatrix, MeshResolution};
use crate::scenario::{Damping, Scenario};

/// Highest frequency of interest when neither the scenario nor the excitation gives one, Hz.
pub const DEFAULT_MAX_FREQUENCY_HZ: f64 = 10_000.0;

/// Mesh and mass matrix actually used, with where they came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshPlan {
    /// Element count or size.
    pub resolution: MeshResolution,
    /// Mass matrix.
    pub mass: MassMatrix,
    /// Highest frequency of interest, Hz.
    pub max_frequency_hz: f64,
    /// Target relative frequency error.
    pub target: f64,
    /// Whether the resolution was chosen automatically.
    pub automatic: bool,
}

/// Default relative frequency error target for a damping model.
pub fn default_target(damping: &Damping) -> f64 {
    match damping {
        Damping::Modal { ratio } if *ratio > 0.0 => ratio / 10.0,
        _ => 1e-4,
    }
}

/// Smallest bar wave speed over the sections, m/s.
pub fn min_wave_speed(string: &DrillString) -> f64 {
    string
        .sections()
        .iter()
        .map(|s| s.wave_speed_m_s())
        .fold(f64::INFINITY, f64::min)
}

/// Largest element size in metres that keeps the leading dispersion error of `mass` at
/// `f_max_hz` below `target`.
pub fn element_size_for(mass: MassMatrix, f_max_hz: f64, a_min: f64, target: f64) -> f64 {
    let theta = match mass {
        MassMatrix::Mixed => (480.0 * target).powf(0.25),
        MassMatrix::Consistent | MassMatrix::Lumped => (24.0 * target).sqrt(),
    };
    theta * a_min / (2.0 * std::f64::consts::PI * f_max_hz)
}

/// The mesh plan of a scenario: explicit settings win, missing ones are chosen.
pub fn mesh_plan(s: &Scenario) -> MeshPlan {
    let target = s
        .integration
        .frequency_error_target
        .unwrap_or_else(|| default_target(&s.damping));
    let max_frequency_hz = s
        .integration
        .max_frequency_hz
        .unwrap_or(DEFAULT_MAX_FREQUENCY_HZ);
    let mass = s.mesh.mass.unwrap_or(MassMatrix::Mixed);
    match s.mesh.resolution {
        Some(resolution) => MeshPlan {
            resolution,
            mass,
            max_frequency_hz,
            target,
            automatic: false,
        },
        None => MeshPlan {
            resolution: MeshResolution::ElementSize(element_size_for(
                mass,
                max_frequency_hz,
                min_wave_speed(&s.string),
                target,
            )),
            mass,
            max_frequency_hz,
            target,
            automatic: true,
        },
    }
}
