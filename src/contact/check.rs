//! Whether the step resolves the contacts (for `dthsim check` and `dthsim run`).
//!
//! - Between two rigid masses (or a rigid mass and the rock): 50 steps per half period
//!   `pi sqrt(mu / k)` ([`ContactModel::suggested_max_dt_s`]).
//! - Between two rods (the string is one): a penalty spring `k` between the end nodes of the
//!   two meshes adds a mode of frequency `sqrt(k / mu)` with `mu` of the order of the end
//!   elements' mass. The rod-on-rod law `k_rod = 2 / (h_1/(E_1 A_1) + h_2/(E_2 A_2))`
//!   (docs/physics.md §7.2) puts that mode at the meshes' own highest frequencies (about
//!   `sqrt(3) / dt` at the Courant number `1/sqrt(2)`); a spring [`ROD_STIFFNESS_FACTOR`] times
//!   stiffer puts it at `omega dt > 5`, a period below 1.2 steps, which average acceleration
//!   neither resolves nor damps: the force rings and the contact chatters. Where the law is
//!   much softer, the spring's time constant `tau = Z_1 Z_2 / ((Z_1 + Z_2) k)` lengthens the
//!   pulse instead (not warned: it is resolved, only compliant).
//!
//! The run also counts the closings of each interface per blow and warns when one closes more
//! than [`super::model::MAX_CLOSINGS_PER_BLOW`] times in a blow.

use super::model::{ContactModel, StringEnd};
use super::spec::ContactSpec;

/// How much stiffer than the rod-on-rod law a rod contact may be before `check` and `run`
/// warn that the step does not resolve it (`omega dt` grows as its square root: 10 takes the
/// contact mode from about 1.7 to 5.5 rad per step).
pub const ROD_STIFFNESS_FACTOR: f64 = 10.0;

/// The duration target of an elastic striker's pulse against its closed form `2 L_s / a_s`
/// (relative; issue 17).
pub const STRIKER_DURATION_TARGET: f64 = 0.005;

/// Steps of the time grid by which the two edges of a striker's pulse may be misplaced,
/// together, beyond the release front's dispersion (docs/physics.md §7.2): the rise happens
/// within the first step, and the contact opens at a step with the interface ringing near the
/// mesh's cutoff (about 3 steps per period), which moves the sample that first falls below
/// half the plateau by up to one step.
pub const STRIKER_EDGE_STEPS: f64 = 2.0;

/// Courant number of the striker's mesh when the mesh follows the step (`contact::body`).
const STRIKER_COURANT: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Points of the frequency integral of [`striker_release_delay`].
const RELEASE_POINTS: usize = 8192;

/// Delay of the half level of the striker's release front, in units of `h / a`, after it has
/// crossed `2 n` elements (down the striker and back) of a consistent-mass chain integrated
/// with average acceleration at the Courant number `courant` (docs/physics.md §7.2). A
/// component of frequency `W` travels with the numerical wavenumber `k_h(W)` (the exact
/// relation of `crate::discretisation::frequency_error`), so after the distance `D = 2 n h` it
/// lags by the phase `phi(W) = D (k_h - W / a)`; the unit step arrives as
/// `s(t') = 1/2 + (1/pi) int_0^{W_c} sin(W t' - phi(W)) / W dW` (`t'` after the exact arrival,
/// `W_c` the chain's cutoff, above which the waves are evanescent), and the delay is the first
/// `t'` with `s = 1/2`.
pub fn striker_release_delay(n: f64, courant: f64) -> f64 {
    let method = crate::solver::AlphaParams::of(crate::solver::Method::AverageAcceleration);
    let mass = crate::model::MassMatrix::Consistent;
    // theta = k h on (0, pi]; w = W h / a = theta (1 + e(theta))
    let pts: Vec<(f64, f64)> = (1..=RELEASE_POINTS)
        .map(|j| {
            let th = std::f64::consts::PI * j as f64 / RELEASE_POINTS as f64;
            let e =
                crate::discretisation::frequency_error(mass, &method, th, courant).unwrap_or(0.0);
            (th, th * (1.0 + e))
        })
        .collect();
    let d = 2.0 * n;
    let s = |t: f64| {
        let mut sum = 0.0;
        let mut w_prev = 0.0;
        for &(th, w) in &pts {
            let phi = d * (th - w);
            sum += (w * t - phi).sin() / w * (w - w_prev);
            w_prev = w;
        }
        0.5 + sum / std::f64::consts::PI
    };
    // the front spreads as (|c4| D)^(1/5) (e ~ c4 theta^4): scan from well ahead of it
    let width = (2e-3 * d).powf(0.2).max(1.0);
    let (mut lo, step) = (-10.0 * width, 0.05 * width);
    while s(lo + step) < 0.5 && lo < 20.0 * width {
        lo += step;
    }
    let mut hi = lo + step;
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if s(mid) < 0.5 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The predicted bound of the relative duration error of an elastic striker's pulse with `n`
/// elements over the striker at the Courant number `courant` (docs/physics.md §7.2):
/// `(t_release + STRIKER_EDGE_STEPS dt) / (2 L_s / a)`, with `h = L_s / n`,
/// `dt = courant h / a`, so `(t_release [h/a] + STRIKER_EDGE_STEPS courant) / (2 n)`. Returns
/// `(bound, release front's part)`.
pub fn striker_duration_error(n: f64, courant: f64) -> (f64, f64) {
    let release = striker_release_delay(n, courant) / (2.0 * n);
    (release + STRIKER_EDGE_STEPS * courant / (2.0 * n), release)
}

/// The fewest elements over a striker whose predicted duration error
/// ([`striker_duration_error`], at the Courant number `1/sqrt(2)` of a mesh that follows the
/// step) is within [`STRIKER_DURATION_TARGET`]. The release delay grows slowly with `n`
/// (`n^(1/5)`), so the fixed point `n = ceil((t_release(n) + 2 nu) / (2 target))` is reached
/// from below in a few iterations.
pub fn striker_elements() -> usize {
    // the count depends on the constants only: computed once (about 0.1 s)
    static ELEMENTS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *ELEMENTS.get_or_init(striker_elements_uncached)
}

fn striker_elements_uncached() -> usize {
    let nu = STRIKER_COURANT;
    let mut n = (STRIKER_EDGE_STEPS * nu / (2.0 * STRIKER_DURATION_TARGET)).ceil();
    for _ in 0..20 {
        let next = ((striker_release_delay(n, nu) + STRIKER_EDGE_STEPS * nu)
            / (2.0 * STRIKER_DURATION_TARGET))
            .ceil();
        if next <= n {
            break;
        }
        n = next;
    }
    n as usize
}

/// For an elastic striker on the string: the largest element size of the striker (and of the
/// string's bottom, of the same material) and the largest step that [`striker_elements`] asks
/// for, `(h, dt)` in m and s (`None` for a rigid striker or another train). The striker's mesh
/// follows the step at the Courant number `1/sqrt(2)`, so `dt = h / (sqrt(2) a_s)`.
pub fn striker_advice(spec: &ContactSpec) -> Option<(f64, f64)> {
    if !spec.string_load.is_striker() {
        return None;
    }
    match spec.piston {
        super::spec::BodySpec::Rod {
            length_m,
            density_kg_m3,
            youngs_modulus_pa,
            ..
        } => {
            let h = length_m / striker_elements() as f64;
            let a = (youngs_modulus_pa / density_kg_m3).sqrt();
            Some((h, STRIKER_COURANT * h / a))
        }
        super::spec::BodySpec::Rigid { .. } => None,
    }
}

/// The striker's mesh at step `dt_s`: `(elements, courant)` (`None` for a rigid striker or
/// another train): its own count if given, else the count that follows the step.
pub fn striker_mesh(spec: &ContactSpec, dt_s: f64) -> Option<(usize, f64)> {
    if !spec.string_load.is_striker() {
        return None;
    }
    match spec.piston {
        super::spec::BodySpec::Rod {
            length_m,
            density_kg_m3,
            youngs_modulus_pa,
            elements,
            ..
        } => {
            let a = (youngs_modulus_pa / density_kg_m3).sqrt();
            let n = elements.unwrap_or_else(|| {
                ((length_m / (std::f64::consts::SQRT_2 * a * dt_s)).round() as usize)
                    .clamp(1, 100_000)
            });
            Some((n, a * dt_s * n as f64 / length_m))
        }
        super::spec::BodySpec::Rigid { .. } => None,
    }
}

/// The warnings about the contacts' resolution at step `dt_s` (empty if resolved or if the
/// model cannot be built: its error is reported elsewhere); the rigid-body criterion only with
/// `include_rigid` (`run` checks that one before it starts).
pub fn resolution_warnings(
    spec: &ContactSpec,
    dt_s: f64,
    end: Option<StringEnd>,
    include_rigid: bool,
) -> Vec<String> {
    let built = match end {
        Some(e) => ContactModel::for_string(spec, dt_s, e),
        None => ContactModel::new(spec, dt_s),
    };
    let Ok(m) = built else {
        return Vec::new();
    };
    let mut out = Vec::new();
    if let Some(dt_max) = m.suggested_max_dt_s().filter(|_| include_rigid) {
        if dt_s > dt_max {
            out.push(format!(
                "dt = {dt_s:e} s resolves the stiffest rigid-body contact with fewer than 50 steps per half period; use integration.dt_s <= {dt_max:e} s"
            ));
        }
    }
    for (iface, k, k_rod) in m.unresolved_rod_contacts(end) {
        let name = if spec.string_load.is_striker() && iface == super::Interface::BitString {
            "striker-string"
        } else {
            iface.name()
        };
        out.push(format!(
            "the {name} contact (rod on rod) has k = {k:e} N/m, {:.0} times the rod-on-rod law's {k_rod:.4e} N/m (more than {ROD_STIFFNESS_FACTOR}): the step dt = {dt_s:e} s does not resolve its mode, the force rings and the contact chatters; leave stiffness_n_m out to use the rod-on-rod law",
            k / k_rod
        ));
    }
    out
}

/// The lines `dthsim check` prints about the contacts at step `dt_s`: the stiffnesses in use
/// and, prefixed `warning: `, what [`resolution_warnings`] finds.
pub fn check_lines(spec: &ContactSpec, dt_s: f64, end: Option<StringEnd>) -> Vec<String> {
    let built = match end {
        Some(e) => ContactModel::for_string(spec, dt_s, e),
        None => ContactModel::new(spec, dt_s),
    };
    let mut out = Vec::new();
    match &built {
        Ok(m) => {
            let (k_pb, k_s) = m.stiffnesses_n_m();
            let string_side = if spec.string_load.is_striker() {
                "striker-string"
            } else {
                "bit-string"
            };
            let mut parts = Vec::new();
            if !spec.string_load.is_striker() {
                parts.push(format!("piston-bit {k_pb:.4e} N/m"));
            }
            if let Some(k) = k_s {
                parts.push(format!("{string_side} {k:.4e} N/m"));
            }
            out.push(format!("contact stiffnesses in use: {}", parts.join(", ")));
            match m.suggested_max_dt_s() {
                Some(dt_max) => out.push(format!(
                    "contact time step: dt = {dt_s:.4e} s, at most {dt_max:.4e} s for 50 steps per half period of the stiffest rigid-body contact: {}",
                    if dt_s <= dt_max { "met" } else { "NOT met" }
                )),
                None => out.push(format!(
                    "contact time step: dt = {dt_s:.4e} s (no contact between rigid bodies; rod contacts are checked against the rod-on-rod law)"
                )),
            }
        }
        Err(e) => out.push(format!("warning: the contact model cannot be built: {e}")),
    }
    if let (Some((h, dt_max)), Some((n, courant))) =
        (striker_advice(spec), striker_mesh(spec, dt_s))
    {
        let h_string = end.map_or(f64::INFINITY, |e| e.element_m);
        let (bound, release) = striker_duration_error(n as f64, courant);
        let met = bound <= STRIKER_DURATION_TARGET;
        out.push(format!(
            "striker pulse: {n} elements over the striker (Courant number {courant:.4}), string's bottom elements h = {h_string:.5e} m: predicted duration error <= {:.3} % (release front's dispersion over 2 L_s {:+.3} %, edges on the step grid <= {STRIKER_EDGE_STEPS} dt {:.3} %), target {:.1} %: {}",
            100.0 * bound,
            100.0 * release,
            100.0 * (bound - release),
            100.0 * STRIKER_DURATION_TARGET,
            if met {
                "met".to_string()
            } else {
                format!(
                    "NOT met (use {} elements over the striker: dt <= {dt_max:.5e} s, string elements h <= {h:.5e} m)",
                    striker_elements()
                )
            }
        ));
    }
    out.extend(
        resolution_warnings(spec, dt_s, end, true)
            .into_iter()
            .map(|w| format!("warning: {w}")),
    );
    out
}
