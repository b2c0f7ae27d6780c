//! Choice of mesh, mass matrix and time step ("right by default"), and the estimate of the
//! frequency error they leave.
//!
//! At a resonant length with damping ratio `zeta` every significant harmonic sits on a mode,
//! and a frequency error above `~zeta` detunes it (docs/physics.md §6). The numerical frequency of
//! a wave of wavenumber `k` on elements of size `h` (`theta = k h`), integrated with step `dt`
//! (Courant number `nu = a dt / h`), is computed exactly, not by its leading term:
//!
//! * space: `omega_h h / a = sqrt(6 (1 - cos theta) / (2 + cos theta))` (consistent mass),
//!   `sqrt(2 (1 - cos theta))` (lumped), `sqrt(12 (1 - cos theta) / (5 + cos theta))` (mixed);
//! * time, Newmark with `gamma = 1/2`: a mode `omega_h` resonates with the drive `Omega` where
//!   `cos(Omega dt) = 1 - (omega_h dt)² / (2 (1 + beta (omega_h dt)²))` (average acceleration:
//!   `Omega dt = 2 atan(omega_h dt / 2)`; central difference: `2 asin(omega_h dt / 2)`).
//!
//! The relative error `e = Omega / (k a) - 1` must stay below a target (default `zeta / 10`) up to
//! the highest frequency of interest `f_max`. Defaults: consistent mass with average
//! acceleration at `nu = 1/sqrt(2)`, where the second-order errors of the two cancel
//! (`e ≈ -0.0016 theta⁴`); central difference with lumped mass at `nu = 1`, which is exact.
//! `f_max` defaults to the frequency above which the excitation's harmonics carry at most
//! 0.25 % of `sum |c_n| / n`, the sum that bounds a resonant stress response (stress terms of
//! resonant harmonic `n` scale as `|c_n| / n`).
//!
//! # Several sections, one step (issue 17 item 2)
//!
//! The error of a section depends on its own `theta_s = omega_max h_s / a_s` and Courant number
//! `nu_s = a_s dt / h_s`, and with consistent mass and average acceleration the second-order
//! terms cancel only at `nu_s = 1/sqrt(2)`: a section off that Courant number keeps an error
//! `~ theta_s² (1 - 2 nu_s²) / 24`. One element size for all sections (and `dt` from the
//! smallest element) leaves the longer sections off it (100 m over 1 m of body: `nu = 0.695`
//! in the pipe, `+2.47e-4`). For an implicit method with automatic mesh and step the plan is
//! per section (explicit methods too): each section starts from the count `n_s = ceil(L_s / h_s)` with
//! `h_s = theta a_s / omega_max`; the candidate steps are `dt = nu L_k / (n a_k)` for each
//! section `k` (the fewest-element sections first, whose rounding matters most) and
//! `n = n_k, n_k + 1, ...`; for a candidate every section takes the count whose Courant number
//! is nearest `nu` (`MeshResolution::CourantMatched`; explicit methods: the nearest not above
//! `nu`, their stability limit), and the candidate is accepted when every
//! section's worst error up to `f_max` is within the target. The largest accepted `dt` (the
//! cheapest run) wins. A uniform string's plan is the single-section one unchanged (its first
//! candidate is the old plan). Every plan reports each section's element size, Courant number
//! and estimated error, and `estimated_error` is the worst of them.

use crate::excitation::FourierSeries;
use crate::model::Damping;
use crate::model::{DrillString, MassMatrix, MeshResolution};
use crate::scenario::Scenario;
use crate::solver::{AlphaParams, Method};

/// Highest frequency of interest when neither the scenario nor a periodic excitation gives
/// one, Hz.
pub const DEFAULT_MAX_FREQUENCY_HZ: f64 = 10_000.0;

/// Fraction of `sum |c_n| / n` that the harmonics above the automatic `f_max` may carry.
pub const SPECTRUM_TAIL_FRACTION: f64 = 0.0025;

/// The discretisation of a run: mesh, mass, method, step, and where they came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Element count or size.
    pub resolution: MeshResolution,
    /// Mass matrix.
    pub mass: MassMatrix,
    /// Integrator.
    pub method: AlphaParams,
    /// Method name for messages.
    pub method_name: String,
    /// Time step in seconds.
    pub dt_s: f64,
    /// Highest frequency of interest, Hz.
    pub max_frequency_hz: f64,
    /// Target relative frequency error.
    pub target: f64,
    /// Estimated worst relative frequency error up to `max_frequency_hz` (signed).
    pub estimated_error: f64,
    /// Whether the mesh was chosen automatically.
    pub automatic_mesh: bool,
    /// Whether the step was chosen automatically.
    pub automatic_dt: bool,
    /// Warnings (explicit settings too coarse for the target).
    pub warnings: Vec<String>,
    /// Each section's discretisation (top first).
    pub sections: Vec<SectionPlan>,
}

/// The discretisation of one section under a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionPlan {
    /// Element count.
    pub elements: usize,
    /// Element size `h_s = L_s / n_s`, m.
    pub element_size_m: f64,
    /// Courant number `a_s dt / h_s`.
    pub courant: f64,
    /// Estimated worst relative frequency error up to `f_max` (signed; infinite when the
    /// section does not resolve `f_max` or the step is unstable for it).
    pub estimated_error: f64,
}

/// Most elements an automatic per-section plan may use (candidates above it are skipped).
pub const MAX_AUTOMATIC_ELEMENTS: usize = 20_000_000;

/// Refinements of the key section's count tried per key section in the per-section search.
pub const PER_SECTION_REFINEMENTS: usize = 64;

/// Sections (fewest elements first) tried as the key section in the per-section search.
pub const PER_SECTION_KEYS: usize = 16;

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

/// Largest bar wave speed over the sections, m/s.
pub fn max_wave_speed(string: &DrillString) -> f64 {
    string
        .sections()
        .iter()
        .map(|s| s.wave_speed_m_s())
        .fold(0.0, f64::max)
}

/// `omega_h h / a` of the FE chain for `theta = k h`.
pub fn space_frequency(mass: MassMatrix, theta: f64) -> f64 {
    let c = theta.cos();
    match mass {
        MassMatrix::Consistent => (6.0 * (1.0 - c) / (2.0 + c)).sqrt(),
        MassMatrix::Lumped => (2.0 * (1.0 - c)).sqrt(),
        MassMatrix::Mixed => (12.0 * (1.0 - c) / (5.0 + c)).sqrt(),
    }
}

/// Relative error `Omega / (k a) - 1` of the drive frequency that resonates with the wave
/// `theta = k h` at Courant number `nu` (`nu = 0`: space error only). `None` if the step is
/// unstable for this wave.
pub fn frequency_error(mass: MassMatrix, method: &AlphaParams, theta: f64, nu: f64) -> Option<f64> {
    let wh = space_frequency(mass, theta); // omega_h h / a
    if nu == 0.0 {
        return Some(wh / theta - 1.0);
    }
    let wdt = wh * nu; // omega_h dt
    let beta = method.beta;
    let c = 1.0 - wdt * wdt / (2.0 * (1.0 + beta * wdt * wdt));
    if !(-1.0..=1.0).contains(&c) {
        return None;
    }
    Some(c.acos() / (nu * theta) - 1.0)
}

/// Largest `theta` in `(0, pi]` such that `|frequency_error| <= target` on all of `(0, theta]`.
pub fn theta_for(mass: MassMatrix, method: &AlphaParams, nu: f64, target: f64) -> f64 {
    let steps = 2000;
    let mut last_ok = 0.0;
    for i in 1..=steps {
        let th = std::f64::consts::PI * i as f64 / steps as f64;
        match frequency_error(mass, method, th, nu) {
            Some(e) if e.abs() <= target => last_ok = th,
            _ => break,
        }
    }
    last_ok
}

/// Worst signed error on `(0, theta_max]`.
pub fn worst_error(mass: MassMatrix, method: &AlphaParams, nu: f64, theta_max: f64) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 1..=400 {
        let th = theta_max * i as f64 / 400.0;
        let e = frequency_error(mass, method, th, nu).unwrap_or(f64::INFINITY);
        if e.abs() > worst.abs() {
            worst = e;
        }
    }
    worst
}

/// The automatic `f_max` of a periodic excitation from its Fourier series (see module doc).
pub fn max_frequency_from_series(series: &FourierSeries) -> f64 {
    let amp: Vec<f64> = series
        .a
        .iter()
        .zip(&series.b)
        .enumerate()
        .map(|(i, (a, b))| a.hypot(*b) / (i + 1) as f64)
        .collect();
    let total: f64 = amp.iter().sum();
    let mut tail = total;
    let f0 = series.omega_rad_s / (2.0 * std::f64::consts::PI);
    for (i, v) in amp.iter().enumerate() {
        tail -= v;
        if tail <= SPECTRUM_TAIL_FRACTION * total {
            return (i + 1) as f64 * f0;
        }
    }
    amp.len() as f64 * f0
}

/// The discretisation of a scenario. `f_max_hz`: the highest frequency of interest when the
/// scenario does not set one (from the excitation spectrum, or [`DEFAULT_MAX_FREQUENCY_HZ`]).
pub fn plan(s: &Scenario, f_max_hz: f64) -> Plan {
    let target = s
        .integration
        .frequency_error_target
        .unwrap_or_else(|| default_target(&s.damping));
    let max_frequency_hz = s.integration.max_frequency_hz.unwrap_or(f_max_hz);
    let (method, method_name) = (s.integration.method.params(), s.integration.method.name());
    let explicit = method.method.is_explicit();
    let average_acceleration = method.method == Method::AverageAcceleration;
    let mass = s.mesh.mass.unwrap_or(if explicit {
        MassMatrix::Lumped
    } else if average_acceleration {
        MassMatrix::Consistent
    } else {
        MassMatrix::Mixed
    });
    // Default Courant number: the cancelling or exact pairs, else split the budget.
    let nu_default = match (explicit, mass) {
        (true, MassMatrix::Lumped) => 1.0,
        (false, MassMatrix::Consistent) if average_acceleration => std::f64::consts::FRAC_1_SQRT_2,
        _ => {
            // Time error ~ (1/12 - beta) (omega dt)² ... keep it below target / 2 at theta_max.
            let th = theta_for(mass, &method, 0.0, target / 2.0);
            let c = (method.beta - 1.0 / 12.0).abs().max(1e-3);
            ((target / 2.0) / c).sqrt() / th.max(1e-6)
        }
    };
    let a_min = min_wave_speed(&s.string);
    let a_max = max_wave_speed(&s.string);
    let omega_max = 2.0 * std::f64::consts::PI * max_frequency_hz;
    let mut theta = theta_for(mass, &method, nu_default, target);
    if explicit && mass == MassMatrix::Lumped && nu_default == 1.0 {
        // Exact scheme: resolve f_max with the same element density as the implicit default.
        theta = theta.min(0.5);
    }
    if s.mesh.resolution.is_none() && s.integration.dt_s.is_none() {
        theta = theta.min(striker_theta(s, omega_max, nu_default));
    }
    let h_uniform = theta.max(1e-3) * a_min / omega_max;
    let per_section = (s.mesh.resolution.is_none()
        && s.integration.dt_s.is_none()
        && s.string.sections().len() > 1)
        .then(|| {
            per_section_plan(
                s,
                mass,
                &method,
                nu_default,
                theta.max(1e-3),
                omega_max,
                target,
            )
        })
        .flatten();
    let (resolution, automatic_mesh) = match (s.mesh.resolution, per_section) {
        (Some(r), _) => (r, false),
        (None, Some((r, _))) => (r, true),
        (None, None) => (MeshResolution::ElementSize(h_uniform), true),
    };
    let counts = crate::model::Mesh::section_counts(&s.string, resolution);
    let h_min = s
        .string
        .sections()
        .iter()
        .zip(&counts)
        .map(|(sec, &n)| sec.length_m / n as f64)
        .fold(f64::INFINITY, f64::min);
    let (dt_s, automatic_dt) = match (s.integration.dt_s, per_section) {
        (Some(dt), _) => (dt, false),
        (None, Some((_, dt))) => (dt, true),
        (None, None) => (nu_default * h_min / a_max, true),
    };
    let sections = section_plans(s, &counts, mass, &method, dt_s, omega_max);
    let estimated_error = sections
        .iter()
        .map(|p| p.estimated_error)
        .fold(0.0, |w: f64, e| {
            if e.is_nan() || e.abs() > w.abs() {
                e
            } else {
                w
            }
        });
    let h_max = sections
        .iter()
        .map(|p| p.element_size_m)
        .fold(0.0, f64::max);
    let mut warnings = Vec::new();
    if estimated_error.is_nan() || estimated_error.abs() > target {
        warnings.push(format!(
            "the discretisation ({}, {} mass, dt = {dt_s:.3e} s, h = {h_max:.4} m) has an estimated frequency error of {estimated_error:+.2e} at {max_frequency_hz:.0} Hz, above the target {target:.1e}; resonant amplitudes may be detuned",
            method_name,
            mass.name()
        ));
    }
    Plan {
        resolution,
        mass,
        method,
        method_name,
        dt_s,
        max_frequency_hz,
        target,
        estimated_error,
        automatic_mesh,
        automatic_dt,
        warnings,
        sections,
    }
}

/// The largest `theta = omega_max h / a` whose plan gives an elastic striker on the string's
/// bottom (`contact.string_load = "striker"`) the step it needs for its pulse
/// ([`crate::contact::striker_advice`], docs/physics.md §7.2): every plan's step is at most
/// `nu h_min / a_max <= nu theta / omega_max`, so `theta <= omega_max dt_max / nu` bounds it
/// (infinite without such a striker).
fn striker_theta(s: &Scenario, omega_max: f64, nu: f64) -> f64 {
    s.contact
        .as_ref()
        .and_then(crate::contact::striker_advice)
        .map_or(f64::INFINITY, |(_, dt_max)| omega_max * dt_max / nu)
}

/// Each section's element size, Courant number and estimated error for `counts` elements per
/// section and the step `dt_s` (the error from `theta_s = omega_max h_s / a_s` and
/// `nu_s = a_s dt / h_s`, module doc).
fn section_plans(
    s: &Scenario,
    counts: &[usize],
    mass: MassMatrix,
    method: &AlphaParams,
    dt_s: f64,
    omega_max: f64,
) -> Vec<SectionPlan> {
    s.string
        .sections()
        .iter()
        .zip(counts)
        .map(|(sec, &n)| {
            let h = sec.length_m / n as f64;
            let a = sec.wave_speed_m_s();
            let courant = a * dt_s / h;
            let theta = omega_max * h / a;
            let estimated_error = if theta <= std::f64::consts::PI {
                worst_error(mass, method, courant, theta)
            } else {
                f64::INFINITY
            };
            SectionPlan {
                elements: n,
                element_size_m: h,
                courant,
                estimated_error,
            }
        })
        .collect()
}

/// The per-section search of the module doc: the mesh and the largest common step with which
/// every section meets `target`, or `None` when no candidate does (then the uniform element
/// size applies and the plan warns).
fn per_section_plan(
    s: &Scenario,
    mass: MassMatrix,
    method: &AlphaParams,
    nu: f64,
    theta: f64,
    omega_max: f64,
    target: f64,
) -> Option<(MeshResolution, f64)> {
    let sections = s.string.sections();
    let start: Vec<usize> = sections
        .iter()
        .map(|sec| {
            let h = theta * sec.wave_speed_m_s() / omega_max;
            let n = (sec.length_m / h).ceil();
            if n.is_finite() && n <= MAX_AUTOMATIC_ELEMENTS as f64 {
                (n as usize).max(1)
            } else {
                usize::MAX
            }
        })
        .collect();
    if start.contains(&usize::MAX) {
        return None;
    }
    let mut keys: Vec<usize> = (0..sections.len()).collect();
    keys.sort_by_key(|&k| (start[k], k));
    keys.truncate(PER_SECTION_KEYS);
    // Explicit methods: no section above `nu`, their stability limit.
    let at_most = method.method.is_explicit();
    let mut best: Option<f64> = None;
    for &k in &keys {
        let (l_k, a_k) = (sections[k].length_m, sections[k].wave_speed_m_s());
        for n in start[k]..=start[k] + PER_SECTION_REFINEMENTS {
            let dt = nu * (l_k / n as f64) / a_k;
            if best.is_some_and(|b| dt <= b) {
                break;
            }
            let res = MeshResolution::CourantMatched {
                dt_s: dt,
                courant: nu,
                at_most,
            };
            // Bound the counts before anything allocates for them.
            let total: f64 = sections
                .iter()
                .map(|sec| {
                    (sec.length_m * nu / (sec.wave_speed_m_s() * dt))
                        .ceil()
                        .max(1.0)
                })
                .sum();
            if total.is_nan() || total > MAX_AUTOMATIC_ELEMENTS as f64 {
                break;
            }
            let counts = crate::model::Mesh::section_counts(&s.string, res);
            let ok = section_plans(s, &counts, mass, method, dt, omega_max)
                .iter()
                .all(|p| p.estimated_error.abs() <= target);
            if ok {
                best = Some(dt);
                break;
            }
        }
    }
    best.map(|dt| {
        (
            MeshResolution::CourantMatched {
                dt_s: dt,
                courant: nu,
                at_most,
            },
            dt,
        )
    })
}

/// Harmonics used to find the automatic `f_max` of a periodic excitation.
pub const SPECTRUM_HARMONICS: usize = 20_000;

/// The highest frequency of interest a scenario implies: `integration.max_frequency_hz`, else
/// from the spectrum of a periodic excitation, else [`DEFAULT_MAX_FREQUENCY_HZ`].
pub fn scenario_max_frequency_hz(s: &Scenario) -> f64 {
    if let Some(f) = s.integration.max_frequency_hz {
        return f;
    }
    match s.excitation.fourier(SPECTRUM_HARMONICS) {
        Ok(series) if s.excitation.period_s().is_some() => max_frequency_from_series(&series),
        _ => DEFAULT_MAX_FREQUENCY_HZ,
    }
}

/// The discretisation of a scenario with its implied `f_max`.
pub fn scenario_plan(s: &Scenario) -> Plan {
    plan(s, scenario_max_frequency_hz(s))
}
