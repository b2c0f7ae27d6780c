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

/// Elements over an elastic striker's length that resolve its pulse to 0.5 % in plateau and
/// duration against de Saint-Venant's closed form, with the string's bottom elements of the
/// same size and the Courant number `1/sqrt(2)` (measured, tests/striker.rs: 24, 48 and 96
/// elements give a duration of +0.74, +1.05 and +0.27 % and a plateau of +0.29, -0.25 and
/// -0.02 %; docs/physics.md §7.2).
pub const STRIKER_ELEMENTS: f64 = 96.0;

/// For an elastic striker on the string: the largest element size (of the striker and of the
/// string's bottom) and the largest step that [`STRIKER_ELEMENTS`] asks for, `(h, dt)` in m
/// and s (`None` for a rigid striker or another train).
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
            let h = length_m / STRIKER_ELEMENTS;
            let a = (youngs_modulus_pa / density_kg_m3).sqrt();
            Some((h, h / (std::f64::consts::SQRT_2 * a)))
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
    if let Some((h, dt_max)) = striker_advice(spec) {
        let h_string = end.map_or(f64::INFINITY, |e| e.element_m);
        let met = dt_s <= dt_max * (1.0 + 1e-9) && h_string <= h * (1.0 + 1e-9);
        out.push(format!(
            "striker pulse: for plateau and duration within 0.5 % use {STRIKER_ELEMENTS} elements over the striker: dt <= {dt_max:.5e} s and the string's bottom elements h <= {h:.5e} m (now dt = {dt_s:.5e} s, h = {h_string:.5e} m): {}",
            if met { "met" } else { "NOT met" }
        ));
    }
    out.extend(
        resolution_warnings(spec, dt_s, end, true)
            .into_iter()
            .map(|w| format!("warning: {w}")),
    );
    out
}
