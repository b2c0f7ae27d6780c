//! Whether the step resolves the contacts (for `dthsim check` and `dthsim run`).
//!
//! - Between two rigid masses (or a rigid mass and the rock): 50 steps per half period
//!   `pi sqrt(mu / k)` ([`ContactModel::suggested_max_dt_s`]).
//! - Between two rods (the string is one): a penalty spring `k` between the end nodes of the
//!   two meshes adds a mode of frequency `sqrt(k / mu)` with `mu` of the order of the end
//!   elements' mass. The rod-on-rod law `k_rod = 2 / (h_1/(E_1 A_1) + h_2/(E_2 A_2))`
//!   (docs/physics.md §7.6) puts that mode at the meshes' own highest frequencies (about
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
            out.push(format!(
                "contact stiffnesses in use: {}",
                parts.join(", ")
            ));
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
    out.extend(
        resolution_warnings(spec, dt_s, end, true)
            .into_iter()
            .map(|w| format!("warning: {w}")),
    );
    out
}
