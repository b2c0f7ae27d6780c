//! The time loop: builds the system, owns the state, calls the observer at its cadence.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use thiserror::Error;

use super::dots::dots4_into;
pub use super::envelope::EnvelopeRecord;
use super::envelope::ExactEnvelope;
pub use super::extrema::ExtremaRecord;
use super::extrema::{ExtremaTracker, ModalParts};
use super::jump::Jumper;
use super::stepper::{AlphaParams, BottomLoad, LinearSystem, State, Stepper};
use super::tridiag::Tri;
use crate::contact::{ContactModel, ContactRecord};
use crate::modal::pencil::{ModalRows, SetupEstimate};
use crate::modal::{FeModes, ModalError};
use crate::model::{FeModel, TopBoundary};
use crate::scenario::Damping;

/// Errors of the solver layer.
#[derive(Debug, Error)]
pub enum SolverError {
    /// Time step not positive and finite.
    #[error("time step dt = {dt_s} s: must be a finite number > 0")]
    BadTimeStep {
        /// The step.
        dt_s: f64,
    },
    /// Duration shorter than one step.
    #[error("duration = {duration_s} s: must be >= the time step dt = {dt_s} s")]
    BadDuration {
        /// Duration.
        duration_s: f64,
        /// Step.
        dt_s: f64,
    },
    /// Too many steps.
    #[error("duration {duration_s} s with dt = {dt_s:e} s needs {steps:e} steps: at most {max:e} are allowed (use a larger step or a shorter duration)")]
    TooManySteps {
        /// Duration.
        duration_s: f64,
        /// Step.
        dt_s: f64,
        /// Steps asked for.
        steps: f64,
        /// Limit.
        max: f64,
    },
    /// Constant modal damping on too large a mesh.
    #[error("constant modal damping needs the complete modal basis: {dofs} equations exceed the limit of {max} (its O(n²) setup would take minutes; use Rayleigh or viscous damping, or a coarser mesh)")]
    ModalTooLarge {
        /// Equations.
        dofs: usize,
        /// Limit.
        max: usize,
    },
    /// Conditionally stable method above its critical step.
    #[error("time step dt = {dt_s:e} s is above the critical step {critical_s:e} s of {method} for this mesh (highest mode {f_max_hz:.1} Hz); use dt < {critical_s:e} s or an unconditionally stable method")]
    AboveCritical {
        /// Requested step.
        dt_s: f64,
        /// Critical step.
        critical_s: f64,
        /// Method name.
        method: String,
        /// Highest natural frequency, Hz.
        f_max_hz: f64,
    },
    /// The explicit method needs a lumped mass.
    #[error("central difference needs mesh.mass = \"lumped\" (got \"{mass}\"): a consistent or mixed mass makes it implicit")]
    ExplicitNeedsLumped {
        /// The mass kind found.
        mass: String,
    },
    /// Probe outside the string.
    #[error("probe {name} at depth {depth_m} m lies outside the string (0 ..= {length_m} m)")]
    ProbeOutside {
        /// Probe name.
        name: String,
        /// Depth.
        depth_m: f64,
        /// String length.
        length_m: f64,
    },
    /// The effective matrix is singular.
    #[error("the effective system matrix is not positive definite (check the mass, damping and time step)")]
    Singular,
    /// Modal analysis failed.
    #[error(transparent)]
    Modal(#[from] ModalError),
    /// The state became non-finite.
    #[error("the solution became non-finite at t = {time_s} s (step {step}); likely causes: a time step above the stability limit, or a force or parameter too large for double precision")]
    NonFinite {
        /// Time.
        time_s: f64,
        /// Step.
        step: u64,
    },
    /// The observer failed (for example, the output file could not be written).
    #[error("output: {0}")]
    Observer(#[source] ObserverError),
    /// The motion-dependent bottom load (contact model) failed.
    #[error("bottom load at t = {time_s} s (step {step}): {message}")]
    BottomLoad {
        /// Time.
        time_s: f64,
        /// Step.
        step: u64,
        /// What went wrong.
        message: String,
    },
    /// The energy balance residual grew beyond the guard.
    #[error("the energy balance residual reached {ratio:.3e} of the energy in the system at t = {time_s} s (step {step}); likely cause: a time step above the stability limit (with damping or contact stiffness the limit is lower than the undamped critical step)")]
    EnergyDrift {
        /// Time.
        time_s: f64,
        /// Step.
        step: u64,
        /// |residual| / energy scale.
        ratio: f64,
    },
    /// `integration.method = "exact"` cannot integrate this run (`super::exact`).
    #[error("integration.method = \"exact\": {what}; allowed: {allowed}")]
    ExactUnsupported {
        /// What the run has.
        what: String,
        /// What the exact integrator accepts.
        allowed: String,
    },
}

impl SolverError {
    /// Time and step at which a run-time failure happened, if it happened during the loop.
    pub fn when(&self) -> Option<(f64, u64)> {
        match self {
            SolverError::NonFinite { time_s, step }
            | SolverError::EnergyDrift { time_s, step, .. }
            | SolverError::BottomLoad { time_s, step, .. } => Some((*time_s, *step)),
            _ => None,
        }
    }
}

/// A probe to sample.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeSpec {
    /// Label.
    pub name: String,
    /// Depth in metres.
    pub depth_m: f64,
}

/// What to integrate and how.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Integrator parameters.
    pub method: AlphaParams,
    /// Human-readable method name.
    pub method_name: String,
    /// Time step, s.
    pub dt_s: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Samples (probes, force, energy) every this many steps (>= 1).
    pub sample_every: u64,
    /// Field snapshots every this many steps (0 = none).
    pub field_every: u64,
    /// From this time on, samples are taken at every step (`f64::INFINITY`: never), e.g. to
    /// resolve the peaks of the last period exactly.
    pub dense_from_s: f64,
    /// Field snapshots sample every this many nodes (>= 1; the bottom node is always included).
    pub field_stride: usize,
    /// Probes.
    pub probes: Vec<ProbeSpec>,
    /// Damping.
    pub damping: Damping,
    /// Constant feed force on the top node along +x, N.
    pub feed_force_n: f64,
}

/// One output sample.
#[derive(Debug, Clone, Default)]
pub struct Sample {
    /// Time, s.
    pub t_s: f64,
    /// Bottom force `F(t)`, N.
    pub force_n: f64,
    /// Relative displacement at each probe, m.
    pub probe_u_m: Vec<f64>,
    /// Relative velocity at each probe, m/s.
    pub probe_v_m_s: Vec<f64>,
    /// Stress at each probe, Pa (positive in tension).
    pub probe_stress_pa: Vec<f64>,
    /// Relative displacement of the bottom end, m.
    pub bottom_u_rel_m: f64,
    /// Rigid-body displacement, velocity, acceleration.
    pub rigid: [f64; 3],
    /// Kinetic energy of the relative motion, J.
    pub kinetic_relative_j: f64,
    /// Kinetic energy of the rigid-body motion, J.
    pub kinetic_rigid_j: f64,
    /// Strain energy, J.
    pub strain_j: f64,
    /// Dissipated energy, J.
    pub dissipated_j: f64,
    /// External work, J.
    pub work_j: f64,
    /// Balance residual `kinetic + strain + dissipated - work`, J.
    pub residual_j: f64,
    /// Total momentum `1^T M v`, N s.
    pub momentum_n_s: f64,
}

/// A field snapshot at the field nodes (every `field_stride`-th node and the bottom node);
/// nodal stress is the average of the two adjacent elements' stresses.
#[derive(Debug, Clone, Default)]
pub struct FieldFrame {
    /// Time, s.
    pub t_s: f64,
    /// Node index of each field point.
    pub node_index: Vec<usize>,
    /// Relative displacement per field node, m.
    pub u_rel_m: Vec<f64>,
    /// Relative velocity per field node, m/s.
    pub v_rel_m_s: Vec<f64>,
    /// Stress per field node, Pa.
    pub stress_pa: Vec<f64>,
}

/// The field nodes for a stride: `0, k, 2k, ...` and the last node.
pub fn field_nodes(node_count: usize, stride: usize) -> Vec<usize> {
    let mut v: Vec<usize> = (0..node_count).step_by(stride.max(1)).collect();
    if v.last() != Some(&(node_count - 1)) {
        v.push(node_count - 1);
    }
    v
}

/// An observer's failure, with the observer's own error kept as its source (typed: a caller
/// gets it back with [`ObserverError::downcast`], e.g. the output layer's `OutputError`).
#[derive(Debug)]
pub struct ObserverError(Box<dyn std::error::Error + Send + Sync + 'static>);

impl ObserverError {
    /// Wraps an error value of the observer's own type.
    pub fn new(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        Self(Box::new(e))
    }
    /// An error described by a message only.
    pub fn msg(m: impl Into<String>) -> Self {
        Self(m.into().into())
    }
    /// The observer's error, if it is an `E`.
    pub fn downcast<E: std::error::Error + 'static>(self) -> Result<E, Self> {
        self.0.downcast::<E>().map(|b| *b).map_err(Self)
    }
    /// A reference to the observer's error, if it is an `E`.
    pub fn downcast_ref<E: std::error::Error + 'static>(&self) -> Option<&E> {
        self.0.downcast_ref::<E>()
    }
}

impl From<String> for ObserverError {
    fn from(m: String) -> Self {
        Self::msg(m)
    }
}

impl From<&str> for ObserverError {
    fn from(m: &str) -> Self {
        Self::msg(m)
    }
}

impl std::fmt::Display for ObserverError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for ObserverError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

/// What an observer's hook returns.
pub type ObserverResult = Result<(), ObserverError>;

/// Receives the run's output. Physics code never writes files; observers do. Each hook has its
/// own cadence (samples, field snapshots, blow periods, the end of the run) and returns a
/// typed [`ObserverError`]; the loop stops on the first one with [`SolverError::Observer`].
pub trait Observer {
    /// A sample at the sample cadence.
    fn sample(&mut self, s: &Sample) -> ObserverResult;
    /// A field snapshot at the field cadence.
    fn field(&mut self, f: &FieldFrame) -> ObserverResult;
    /// Progress notification (simulated time), at most every sample.
    fn progress(&mut self, _t_s: f64) {}
    /// The formulation chosen, before its setup (`true`: modal basis), for a setup display.
    fn formulation(&mut self, _modal: bool) {}
    /// The blow period over which to report probe extrema exact to the step
    /// ([`ExtremaRecord`], [`Observer::extrema`]); `None` (the default): none.
    fn extrema_period_s(&self) -> Option<f64> {
        None
    }
    /// One blow period's probe extrema, exact to the integration step (written before the
    /// first sample of the next period, and at the end of the run for the last period).
    fn extrema(&mut self, _e: &ExtremaRecord) -> ObserverResult {
        Ok(())
    }
    /// Whether to collect the stress envelope at the field nodes ([`Observer::envelope`]).
    fn wants_envelope(&self) -> bool {
        false
    }
    /// With [`Observer::wants_envelope`]: take the envelope over every integration step
    /// (every node where the formulation gives it; [`EnvelopeRecord::every_step`]) instead of
    /// the field snapshots. The run then goes in physical coordinates where the damping
    /// allows, else the modal engine jumps one step at a time (`super::envelope`).
    fn envelope_every_step(&self) -> bool {
        false
    }
    /// The envelope over the run's field snapshots (or every step), at the end of the run.
    fn envelope(&mut self, _e: &EnvelopeRecord) -> ObserverResult {
        Ok(())
    }
    /// The contact model's figures ([`Forcing::Contact`]) at the sample cadence, just before
    /// [`Observer::sample`] of the same sample `s` (whose string energies complete the
    /// contact's energy ledger): state, ledger, and the events, blows and warnings since the
    /// last call.
    fn contact(&mut self, _s: &Sample, _c: &ContactRecord<'_>) -> ObserverResult {
        Ok(())
    }
}

/// Cooperative stop request (set from a signal handler).
pub type StopFlag = Arc<AtomicBool>;

/// Counters and timings of a run.
#[derive(Debug, Clone, Default)]
pub struct RunStats {
    /// Steps taken.
    pub steps: u64,
    /// Equations.
    pub dofs: usize,
    /// Formulation: "physical" or "modal".
    pub formulation: String,
    /// Wall time of the setup (assembly, modes, factorisation), s.
    pub setup_s: f64,
    /// Wall time of the time loop, s.
    pub loop_s: f64,
    /// Loop time per DOF-step, ns.
    pub ns_per_dof_step: f64,
    /// Largest |stress| seen at any probe, Pa.
    pub peak_probe_stress_pa: f64,
    /// Largest |stress| seen at the field nodes of the snapshots, Pa.
    pub peak_field_stress_pa: f64,
    /// Largest |energy residual| relative to the largest energy scale seen.
    pub max_relative_residual: f64,
    /// |energy residual| relative to the largest |work| put in so far, at the latest sample
    /// (the quantity the energy guard watches: an unstable scheme creates energy out of
    /// nothing, so its residual outgrows the work done on the system).
    pub last_relative_residual: f64,
    /// Samples written.
    pub samples: u64,
    /// Field snapshots written.
    pub fields: u64,
    /// Whether the run was stopped early.
    pub interrupted: bool,
    /// Simulated time reached, s.
    pub t_end_s: f64,
    /// Blow periods whose probe extrema were tracked (0: not asked for); then
    /// `peak_probe_stress_pa` is exact to the step.
    pub extrema_periods: u64,
    /// Steps evaluated inside jumped intervals to make the extrema exact.
    pub extrema_refined_steps: u64,
    /// Probe-steps checked against their interval's bound, and outside it (only with
    /// `verify_extrema_bounds(true)`; 0 otherwise).
    pub extrema_bound_checks: u64,
    pub extrema_bound_violations: u64,
    /// Contact runs in modal coordinates: steps the string jumped over while it carried no
    /// force (the train stepped alone).
    pub contact_jumped_steps: u64,
}

/// How to turn the state into physical output.
enum Reconstruct {
    Physical {
        /// `M 1` (free top only), for the rigid-body motion `U = w.u / m`.
        rigid_w: Option<Vec<f64>>,
    },
    /// Modal coordinates: the functionals (rows of `Phi`) the output needs.
    Rows {
        rows: ModalRows,
        /// Row of probe `k`'s displacement: `probe_base + 2 k` (its stress: `+ 1`).
        probe_base: usize,
        /// Row of field node `j`'s displacement: `field_base + 2 j` (its stress: `+ 1`).
        field_base: usize,
        /// A uniform free chain's snapshots by one fast transform instead of the field rows
        /// ([`super::field_dct`]).
        field_dct: Option<Box<super::field_dct::DctField>>,
    },
}

/// Probe interpolation: element and local coordinate.
pub(super) struct ProbeAt {
    n0: usize,
    xi: f64,
    /// Element stress weights (see `Mesh::stress_weights`).
    stress: [(usize, f64); 2],
}

/// Checks a run specification against a model before anything is written: time step,
/// duration, probes on the string, explicit method with lumped mass, and the critical step of
/// conditionally stable methods. Returns the probe locations.
pub(super) fn check_spec(model: &FeModel, spec: &RunSpec) -> Result<Vec<ProbeAt>, SolverError> {
    let dt = spec.dt_s;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SolverError::BadTimeStep { dt_s: dt });
    }
    if !(spec.duration_s.is_finite() && spec.duration_s >= dt) {
        return Err(SolverError::BadDuration {
            duration_s: spec.duration_s,
            dt_s: dt,
        });
    }
    let mesh = model.mesh();
    let length = mesh.length_m();
    let mut probes = Vec::with_capacity(spec.probes.len());
    for p in &spec.probes {
        let (e, xi) = mesh
            .locate(p.depth_m)
            .ok_or_else(|| SolverError::ProbeOutside {
                name: p.name.clone(),
                depth_m: p.depth_m,
                length_m: length,
            })?;
        let stress = mesh
            .stress_weights(p.depth_m)
            .unwrap_or([(e, 1.0), (e, 0.0)]);
        probes.push(ProbeAt { n0: e, xi, stress });
    }
    let steps = spec.duration_s / dt;
    if steps > MAX_STEPS {
        return Err(SolverError::TooManySteps {
            duration_s: spec.duration_s,
            dt_s: dt,
            steps,
            max: MAX_STEPS,
        });
    }
    if matches!(spec.damping, Damping::Modal { .. }) && model.dof_count() > MAX_MODAL_DOFS {
        return Err(SolverError::ModalTooLarge {
            dofs: model.dof_count(),
            max: MAX_MODAL_DOFS,
        });
    }
    let explicit = spec.method.method.is_explicit();
    if explicit && model.mass_kind() != crate::model::MassMatrix::Lumped {
        return Err(SolverError::ExplicitNeedsLumped {
            mass: model.mass_kind().name().into(),
        });
    }
    // Stability of conditionally stable members: omega_max dt <= critical.
    let crit = if explicit {
        2.0
    } else {
        spec.method.critical_omega_dt()
    };
    if crit.is_finite() {
        let lam_max = crate::modal::sturm::highest_eigenvalue(model);
        let w_max = lam_max.sqrt();
        if w_max * dt > crit * (1.0 + 1e-12) {
            return Err(SolverError::AboveCritical {
                dt_s: dt,
                critical_s: crit / w_max,
                method: spec.method_name.clone(),
                f_max_hz: w_max / (2.0 * std::f64::consts::PI),
            });
        }
    }

    Ok(probes)
}

/// Validates `spec` for `model` without running (see [`simulate`]); the CLI calls it before it
/// creates the output file.
pub fn validate(model: &FeModel, spec: &RunSpec) -> Result<(), SolverError> {
    check_spec(model, spec).map(|_| ())
}

/// Most steps a run may take (a guard against a mistyped step: 1e11 steps of even a small
/// model take days).
pub const MAX_STEPS: f64 = 1e11;

/// Largest system for the modal formulation. The basis ([`crate::modal::pencil`]) costs
/// `O(n²)` time, about 70 ns n² of CPU on this machine (0.66 s at 3149 DOFs, 1.7 s at 4917;
/// 2x to 3x that in wall time when the machine is loaded, BENCHMARKS.md), plus at most
/// `CLUSTER_MAX` re-orthogonalisations per mode, and `8 n rows` bytes for the rows kept (2 per
/// field node, at most 501 field nodes, 2 per probe: about 8 kB per DOF). At 20,000 equations:
/// about half a minute to a minute and 170 MB, well inside the old dense limit's cost (12,000
/// equations: O(n³), a few minutes and 1.2 GB). Beyond it the low modes' gaps
/// (~ lambda_max / n²) make their M-orthogonality degrade as n² (2.4e-11 at 1500 DOFs, so
/// ~4e-9 at 20,000) and the physical formulation with Rayleigh damping is the better tool.
pub const MAX_MODAL_DOFS: usize = 20_000;

/// |energy residual| / largest |work| so far above which a run stops as unstable (checked from step
/// `ENERGY_GUARD_FROM_STEP` on). Not an accuracy threshold: the average acceleration method
/// keeps the residual at rounding level, dissipative methods count their algorithmic
/// dissipation in it, and the central difference method's ledger (velocities at whole steps)
/// differs from its conserved (shadow) energy by up to the energy itself, most in the first
/// steps of a pulse; an unstable run grows exponentially past this bound within a few steps.
pub const ENERGY_GUARD: f64 = 10.0;
/// First step at which [`ENERGY_GUARD`] applies: in the first steps of a pulse the work done
/// is still small against the central difference ledger's O(1) oscillation; an unstable run
/// keeps growing past the bound long after.
pub const ENERGY_GUARD_FROM_STEP: u64 = 1000;

/// How the bottom force of a run is given.
pub enum Forcing<'a> {
    /// A prescribed history `F(t)`.
    Prescribed(&'a (dyn Fn(f64) -> f64 + Sync)),
    /// A motion-dependent load solved with each step.
    Coupled(&'a mut dyn BottomLoad),
    /// The piston-bit-rock contact model: coupled like [`Forcing::Coupled`], and its figures
    /// go to [`Observer::contact`] at every sample.
    Contact(&'a mut ContactModel),
}

impl Forcing<'_> {
    /// The motion-dependent load, if the forcing is one.
    fn coupled(&mut self) -> Option<&mut dyn BottomLoad> {
        match self {
            Forcing::Prescribed(_) => None,
            Forcing::Coupled(load) => Some(&mut **load),
            Forcing::Contact(m) => Some(&mut **m),
        }
    }

    /// Hands the contact model's figures to the observer (before the sample `s`) and clears
    /// its buffers; nothing for other forcings.
    fn report(&mut self, s: &Sample, observer: &mut dyn Observer) -> Result<(), SolverError> {
        if let Forcing::Contact(m) = self {
            observer
                .contact(s, &m.record())
                .map_err(SolverError::Observer)?;
            m.clear_record();
        }
        Ok(())
    }
}

/// Integrates `model` from rest for `spec`. `force(t)` is the bottom force. Returns the stats;
/// a stop request ends the loop early with `interrupted = true`.
pub fn simulate(
    model: &FeModel,
    spec: &RunSpec,
    force: &(dyn Fn(f64) -> f64 + Sync),
    observer: &mut dyn Observer,
    stop: Option<&StopFlag>,
) -> Result<RunStats, SolverError> {
    simulate_with_modes(model, spec, None, force, observer, stop)
}

/// [`simulate`] with the model's complete FE modes already computed (the modal formulation
/// needs them; callers that also use the modes elsewhere avoid a second decomposition).
pub fn simulate_with_modes(
    model: &FeModel,
    spec: &RunSpec,
    modes: Option<&FeModes>,
    force: &(dyn Fn(f64) -> f64 + Sync),
    observer: &mut dyn Observer,
    stop: Option<&StopFlag>,
) -> Result<RunStats, SolverError> {
    simulate_driven(
        model,
        spec,
        modes,
        Forcing::Prescribed(force),
        observer,
        stop,
    )
}

/// Which coordinates a run integrates in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FormulationChoice {
    /// Modal damping: modal coordinates. Proportional damping (none, Rayleigh, viscous with a
    /// consistent mass of uniform `rho S`) under a prescribed force and Newmark: modal
    /// coordinates when the cost model ([`modal_setup_estimate`] and the loop's counts) says
    /// they are cheaper than the physical step loop; otherwise physical.
    #[default]
    Auto,
    /// Physical coordinates unless the damping is modal (which needs modal coordinates).
    Physical,
    /// Modal coordinates whenever the damping is proportional.
    Modal,
}

/// Switches of the time-domain engine; the defaults are what [`simulate_driven`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EngineOptions {
    /// Exact jumps over force-free intervals in modal coordinates (Newmark, prescribed force):
    /// the same Newmark solution as stepping, to rounding.
    pub jumps: bool,
    /// Formulation.
    pub formulation: FormulationChoice,
}

impl Default for EngineOptions {
    fn default() -> Self {
        Self {
            jumps: true,
            formulation: FormulationChoice::Auto,
        }
    }
}

/// The general entry point: [`simulate`] with precomputed modes (optional) and either a
/// prescribed bottom force or a motion-dependent [`BottomLoad`].
pub fn simulate_driven(
    model: &FeModel,
    spec: &RunSpec,
    modes: Option<&FeModes>,
    forcing: Forcing<'_>,
    observer: &mut dyn Observer,
    stop: Option<&StopFlag>,
) -> Result<RunStats, SolverError> {
    simulate_engine(
        model,
        spec,
        modes,
        forcing,
        observer,
        stop,
        &EngineOptions::default(),
    )
}

/// Modal damping `c_j` of a mode, when the run's damping is diagonal in modal coordinates.
#[derive(Debug, Clone, Copy)]
enum ModalDamping {
    /// `2 zeta omega_j` (the rigid-body mode: none).
    Ratio(f64),
    /// `alpha + beta omega_j²` (Rayleigh `C = alpha M + beta K`).
    Rayleigh(f64, f64),
    /// `c / (rho S)`: viscous `C = (c / (rho S)) M` (consistent mass, uniform `rho S`).
    MassProportional(f64),
}

impl ModalDamping {
    fn of(self, omega: f64, rigid: bool) -> f64 {
        match self {
            ModalDamping::Ratio(z) => {
                if rigid {
                    0.0
                } else {
                    2.0 * z * omega
                }
            }
            ModalDamping::Rayleigh(a, b) => a + b * omega * omega,
            ModalDamping::MassProportional(c) => c,
        }
    }
}

/// The run's damping as modal damping, if it is proportional for this model (`None`:
/// non-proportional, e.g. a top dashpot, or viscous damping with a lumped mass).
fn proportional_damping(model: &FeModel, damping: &Damping) -> Option<ModalDamping> {
    if let Damping::Modal { ratio } = damping {
        return Some(ModalDamping::Ratio(*ratio));
    }
    if let TopBoundary::Spring { damping_n_s_m, .. } = model.top() {
        if damping_n_s_m != 0.0 {
            return None;
        }
    }
    match *damping {
        Damping::None => Some(ModalDamping::Rayleigh(0.0, 0.0)),
        Damping::Rayleigh {
            alpha_per_s,
            beta_s,
        } => Some(ModalDamping::Rayleigh(alpha_per_s, beta_s)),
        Damping::Viscous { c_n_s_m2 } => {
            let els = model.mesh().elements();
            let rho_s = els.first()?.mass_per_length_kg_m;
            let uniform = els
                .iter()
                .all(|e| (e.mass_per_length_kg_m - rho_s).abs() <= 1e-12 * rho_s.abs());
            (model.mass_kind() == crate::model::MassMatrix::Consistent && uniform && rho_s > 0.0)
                .then_some(ModalDamping::MassProportional(c_n_s_m2 / rho_s))
        }
        Damping::Modal { .. } => None,
    }
}

/// Number of modal functionals a run keeps: bottom, top, two per probe, two per field node.
fn functional_count(model: &FeModel, spec: &RunSpec) -> usize {
    let nf = if spec.field_every > 0 {
        field_nodes(model.mesh().node_count(), spec.field_stride).len()
    } else {
        0
    };
    2 + 2 * spec.probes.len() + 2 * nf
}

/// Estimated setup (time, memory) of the modal formulation of `spec` on `model`: the `O(n²)`
/// basis ([`crate::modal::pencil::estimate_setup`]) keeping the run's functionals, and the
/// jump tables. For modal damping this is the run's setup; for proportional damping it is the
/// cost the engine weighs against the physical loop.
pub fn modal_setup_estimate(model: &FeModel, spec: &RunSpec) -> SetupEstimate {
    let n = model.dof_count();
    let mut e = crate::modal::pencil::estimate_setup_for(model, functional_count(model, spec));
    e.memory_bytes += super::jump::Jumper::bytes(n, spec.sample_every.max(1)) as f64;
    e
}

/// Whether the run integrates in modal coordinates.
fn use_modal(
    model: &FeModel,
    spec: &RunSpec,
    forcing: &Forcing<'_>,
    opts: &EngineOptions,
) -> Option<ModalDamping> {
    let md = proportional_damping(model, &spec.damping)?;
    if matches!(spec.damping, Damping::Modal { .. }) {
        return Some(md);
    }
    let n = model.dof_count();
    if n > MAX_MODAL_DOFS || opts.formulation == FormulationChoice::Physical {
        return None;
    }
    if opts.formulation == FormulationChoice::Modal {
        return Some(md);
    }
    let newmark = spec.method.is_newmark();
    let Forcing::Prescribed(f) = forcing else {
        return None;
    };
    if !(newmark && opts.jumps) {
        return None;
    }
    // Cost model (ns, measured constants of the two loops, BENCHMARKS.md): physical ~6 ns per
    // DOF-step; modal: the force's support (sampled at up to 4096 step times) stepped at
    // ~3 ns per mode-step, one jump (~4 ns per mode) and ~1 ns per functional-mode per sample.
    let dt = spec.dt_s;
    let steps = (spec.duration_s / dt).round().max(1.0);
    let probes_n = 4096.0f64.min(steps);
    let on = (0..probes_n as u64)
        .filter(|&i| f((i as f64 * steps / probes_n).floor() * dt) != 0.0)
        .count() as f64
        / probes_n;
    let nf = n as f64;
    let samples = steps / spec.sample_every.max(1) as f64;
    let fields = if spec.field_every > 0 {
        steps / spec.field_every as f64
    } else {
        0.0
    };
    let nfield = functional_count(model, spec) as f64 - 2.0 - 2.0 * spec.probes.len() as f64;
    let physical = 6.0 * steps * nf;
    let modal = modal_setup_estimate(model, spec).time_s * 1e9
        + on * steps * 3.0 * nf
        + samples * (4.0 + 1.5 * (1.0 + 3.0 * spec.probes.len() as f64)) * nf
        + fields * 1.5 * nfield * nf
        + 40.0 * steps;
    (modal < 0.5 * physical).then_some(md)
}

/// [`simulate_driven`] with explicit engine switches (tests compare jumps with steps, and the
/// modal with the physical formulation).
pub fn simulate_engine(
    model: &FeModel,
    spec: &RunSpec,
    modes: Option<&FeModes>,
    forcing: Forcing<'_>,
    observer: &mut dyn Observer,
    stop: Option<&StopFlag>,
    opts: &EngineOptions,
) -> Result<RunStats, SolverError> {
    let mut sim = Simulation::new(model, spec, modes, forcing, observer, opts)?;
    match sim.run(observer, stop)? {
        StopReason::Finished | StopReason::Interrupted => Ok(sim.stats),
        StopReason::GuardFailed(e) => Err(e),
    }
}

/// What the engine built: the system, how to reconstruct output, the formulation's name.
struct Built {
    sys: LinearSystem,
    recon: Reconstruct,
    formulation: &'static str,
}

/// The modal functionals: bottom node, top node, per probe (displacement, stress), per field
/// node (displacement, stress).
pub(super) fn modal_functionals(
    model: &FeModel,
    probes: &[ProbeAt],
    fnodes: &[usize],
    node_dof: &[Option<usize>],
) -> Vec<crate::modal::pencil::Functional> {
    let mesh = model.mesh();
    let (nn, ne) = (mesh.node_count(), mesh.element_count());
    let elements = mesh.elements();
    let node = |i: usize, w: f64| -> Vec<(usize, f64)> {
        node_dof[i].map(|d| vec![(d, w)]).unwrap_or_default()
    };
    let elem_stress = |e: usize, w: f64| -> Vec<(usize, f64)> {
        let el = &elements[e];
        let g = w * el.youngs_modulus_pa / el.length_m;
        let mut v = node(e + 1, g);
        v.extend(node(e, -g));
        v
    };
    let mut funs: Vec<crate::modal::pencil::Functional> = vec![node(nn - 1, 1.0), node(0, 1.0)];
    for p in probes {
        let mut u = node(p.n0, 1.0 - p.xi);
        u.extend(node(p.n0 + 1, p.xi));
        funs.push(u);
        let mut s = Vec::new();
        for &(e, w) in &p.stress {
            if w != 0.0 {
                s.extend(elem_stress(e, w));
            }
        }
        funs.push(s);
    }
    for &i in fnodes {
        funs.push(node(i, 1.0));
        funs.push(match i {
            0 => elem_stress(0, 1.0),
            i if i == ne => elem_stress(ne - 1, 1.0),
            i => {
                let mut s = elem_stress(i - 1, 0.5);
                s.extend(elem_stress(i, 0.5));
                s
            }
        });
    }
    funs
}

/// The modal system (`M = I`, diagonal `C`, `K`) and its output rows.
fn modal_system(
    model: &FeModel,
    spec: &RunSpec,
    modes: Option<&FeModes>,
    funs: &[crate::modal::pencil::Functional],
    probe_count: usize,
    md: ModalDamping,
) -> Result<Built, SolverError> {
    let n = model.dof_count();
    // The transform reproduces the closed-form basis only: not a basis given as `modes`.
    let field_dct = match modes {
        Some(m) if m.count() == n => None,
        _ if spec.field_every > 0 => crate::modal::uniform::UniformChain::of(model)
            .and_then(|u| u.field_transform(model))
            .map(Box::new),
        _ => None,
    };
    // With the transform the field nodes' rows are never read: keep the bottom, top and
    // probe rows only.
    let kept = if field_dct.is_some() {
        &funs[..(2 + 2 * probe_count).min(funs.len())]
    } else {
        funs
    };
    let rows = match modes {
        Some(m) if m.count() == n => {
            let phi = m.shapes();
            let mut rows = vec![0.0; kept.len() * n];
            for (f, fun) in kept.iter().enumerate() {
                for j in 0..n {
                    rows[f * n + j] = fun.iter().map(|&(d, w)| w * phi[(d, j)]).sum();
                }
            }
            ModalRows::from_parts(m.omega_rad_s().to_vec(), m.rigid_body(), rows)
        }
        _ => crate::modal::pencil::modal_rows(model, kept)?,
    };
    let nm = rows.count();
    let w = rows.omega_rad_s();
    let mut c = Tri::zeros(nm);
    let mut k = Tri::zeros(nm);
    for (j, &wj) in w.iter().enumerate() {
        k.diag[j] = wj * wj;
        c.diag[j] = md.of(wj, Some(j) == rows.rigid_body());
    }
    // A top dashpot is not diagonal in modal coordinates: with modal damping it is left out
    // (as before); with other damping the physical formulation is used.
    let m = Tri {
        diag: vec![1.0; nm],
        off: vec![0.0; nm.saturating_sub(1)],
    };
    let sys = LinearSystem {
        b: rows.row(0).to_vec(),
        f_const: rows.row(1).iter().map(|p| p * spec.feed_force_n).collect(),
        m,
        c,
        k,
    };
    Ok(Built {
        sys,
        recon: Reconstruct::Rows {
            rows,
            probe_base: 2,
            field_base: 2 + 2 * probe_count,
            field_dct,
        },
        formulation: "modal",
    })
}

/// Viscous damping `C = (c / (rho S)) M_consistent`, element by element (`rho S` may vary).
fn viscous_damping(model: &FeModel, c_n_s_m2: f64) -> Tri {
    let mut c = Tri::zeros(model.dof_count());
    for (e, el) in model.mesh().elements().iter().enumerate() {
        let s = c_n_s_m2 * el.length_m / 6.0;
        let (a, b) = (
            model.pattern().dof_of_node(e),
            model.pattern().dof_of_node(e + 1),
        );
        if let Some(a) = a {
            c.diag[a] += 2.0 * s;
        }
        if let Some(b) = b {
            c.diag[b] += 2.0 * s;
        }
        if let (Some(a), Some(_)) = (a, b) {
            c.off[a] += s;
        }
    }
    c
}

/// The physical (tridiagonal) system.
fn physical_system(model: &FeModel, spec: &RunSpec) -> Built {
    let n = model.dof_count();
    let m_phys = Tri::from_csr(model.mass());
    let k_phys = Tri::from_csr(model.stiffness());
    let mut c_phys = match spec.damping {
        Damping::None | Damping::Modal { .. } => Tri::zeros(n),
        Damping::Rayleigh {
            alpha_per_s,
            beta_s,
        } => Tri::combine(alpha_per_s, &m_phys, beta_s, &k_phys),
        Damping::Viscous { c_n_s_m2 } => viscous_damping(model, c_n_s_m2),
    };
    if let TopBoundary::Spring { damping_n_s_m, .. } = model.top() {
        if let Some(d) = model.pattern().dof_of_node(0) {
            c_phys.diag[d] += damping_n_s_m;
        }
    }
    let mut b_phys = vec![0.0; n];
    b_phys[model.bottom_dof()] = 1.0;
    let mut f_phys = vec![0.0; n];
    if let Some(d) = model.pattern().dof_of_node(0) {
        f_phys[d] += spec.feed_force_n;
    }
    let rigid_w = model.has_rigid_body_mode().then(|| {
        let ones = vec![1.0; n];
        let mut w = vec![0.0; n];
        m_phys.mul_into(&ones, &mut w);
        w
    });
    Built {
        sys: LinearSystem {
            m: m_phys,
            c: c_phys,
            k: k_phys,
            b: b_phys,
            f_const: f_phys,
        },
        recon: Reconstruct::Physical { rigid_w },
        formulation: "physical",
    }
}

/// A prescribed force is sampled at the step times as the mean of its one-sided limits:
/// at a jump (the paper's pulse starts at F(0+) = -22 kN) the trapezoidal rule then keeps
/// its second-order impulse, dt (F(t-) + F(t+)) / 2 over the two intervals that share the
/// step; elsewhere the mean equals F(t) to O(delta) at a kink and O(delta²) where smooth.
/// delta: 1e-10 of a step, but at least a few ulps of t so that t +- delta differ from t.
fn sampled(f: &(dyn Fn(f64) -> f64 + Sync), t: f64, dt: f64) -> f64 {
    let delta = (1e-10 * dt).max(8.0 * f64::EPSILON * t.abs());
    0.5 * (f(t - delta) + f(t + delta))
}

/// The output cadence of a run.
struct Clock {
    steps_total: u64,
    sample_every: u64,
    field_every: u64,
    dense_step: u64,
    dense_from_s: f64,
    /// Every step is an output event (the every-step envelope: jumps of one step).
    every_step: bool,
}

impl Clock {
    fn new(spec: &RunSpec) -> Self {
        let dt = spec.dt_s;
        // The first step at or after `dense_from_s`.
        let dense_step = if spec.dense_from_s.is_finite() {
            let mut kd = (spec.dense_from_s / dt).floor().max(0.0) as u64;
            while (kd as f64) * dt < spec.dense_from_s {
                kd += 1;
            }
            while kd > 0 && ((kd - 1) as f64) * dt >= spec.dense_from_s {
                kd -= 1;
            }
            kd
        } else {
            u64::MAX
        };
        Self {
            steps_total: (spec.duration_s / dt).round() as u64,
            sample_every: spec.sample_every.max(1),
            field_every: spec.field_every,
            dense_step,
            dense_from_s: spec.dense_from_s,
            every_step: false,
        }
    }

    /// The next step at which output is due after step `s`.
    fn next_event(&self, s: u64) -> u64 {
        if self.every_step {
            return (s + 1).min(self.steps_total);
        }
        let mut e = (s / self.sample_every + 1) * self.sample_every;
        if let Some(q) = s.checked_div(self.field_every) {
            e = e.min((q + 1) * self.field_every);
        }
        e.min(self.steps_total).min(self.dense_step.max(s + 1))
    }

    /// (sample due, field due) at the state's step.
    fn due(&self, st: &State) -> (bool, bool) {
        let s_due = st.step.is_multiple_of(self.sample_every) || st.t >= self.dense_from_s;
        let f_due = self.field_every > 0 && st.step.is_multiple_of(self.field_every);
        (s_due, f_due)
    }
}

/// Turns the state into output: samples, field frames, energies, extrema and the envelope.
struct Output<'m> {
    recon: Reconstruct,
    probes: Vec<ProbeAt>,
    node_dof: Vec<Option<usize>>,
    elements: &'m [crate::model::mesh::Element],
    nn: usize,
    ne: usize,
    total_mass: f64,
    has_rigid: bool,
    sample: Sample,
    frame: FieldFrame,
    energy_scale: f64,
    /// The energy budget: the largest |work| put in so far (a passive system never holds
    /// more).
    work_scale: f64,
    tracker: Option<ExtremaTracker>,
    envelope: Option<EnvelopeRecord>,
    /// The envelope over every step (`None`: over the field snapshots).
    exact_env: Option<ExactEnvelope>,
    /// Probe stresses at a step that is not sampled (extrema tracking; with modal rows from
    /// the probes' stress rows, four to a pass over the state).
    stress: Vec<f64>,
}

impl Output<'_> {
    fn value_at(&self, node: usize, x: &[f64]) -> f64 {
        self.node_dof[node].map_or(0.0, |d| x[d])
    }

    /// Stress at probe `k` from the physical displacements.
    fn physical_probe_stress(&self, k: usize, u: &[f64]) -> f64 {
        let p = &self.probes[k];
        let (u0, u1) = (self.value_at(p.n0, u), self.value_at(p.n0 + 1, u));
        let mut sigma = 0.0;
        for &(e, w) in &p.stress {
            if w != 0.0 {
                let el = &self.elements[e];
                let du = if e == p.n0 {
                    u1 - u0
                } else {
                    self.value_at(e + 1, u) - self.value_at(e, u)
                };
                sigma += w * el.youngs_modulus_pa * du / el.length_m;
            }
        }
        sigma
    }

    /// Kinetic (total) and strain energy.
    fn energies(&self, st: &State, sys: &LinearSystem) -> (f64, f64) {
        match &self.recon {
            // Modal: M = I and K diagonal, one pass.
            Reconstruct::Rows { .. } => {
                let (a, b) = diagonal_energies(&sys.k.diag, &st.u, &st.v);
                (0.5 * a, 0.5 * b)
            }
            Reconstruct::Physical { .. } => (
                0.5 * sys.m.bilinear(&st.v, &st.v),
                0.5 * sys.k.bilinear(&st.u, &st.u),
            ),
        }
    }

    /// Rigid-body displacement, velocity, acceleration and momentum.
    fn rigid_motion(&self, st: &State) -> (f64, f64, f64, f64) {
        let total_mass = self.total_mass;
        match &self.recon {
            Reconstruct::Physical { rigid_w: Some(w) } => {
                let dot = |x: &[f64]| dot4(w, x);
                let p = dot(&st.v);
                (
                    dot(&st.u) / total_mass,
                    p / total_mass,
                    dot(&st.a) / total_mass,
                    p,
                )
            }
            Reconstruct::Rows { rows, .. } => match rows.rigid_body() {
                // Rigid mode r: phi_r = 1/sqrt(m) at every DOF, so U = q_r / sqrt(m) and the
                // momentum is sqrt(m) q_r'.
                Some(r) => {
                    let s = 1.0 / total_mass.sqrt();
                    (
                        st.u[r] * s,
                        st.v[r] * s,
                        st.a[r] * s,
                        st.v[r] * s * total_mass,
                    )
                }
                None => (0.0, 0.0, 0.0, 0.0),
            },
            _ => (0.0, 0.0, 0.0, 0.0),
        }
    }

    /// The probe values of the sample; returns the bottom node's displacement.
    fn probes_into(&mut self, st: &State, ur: f64, vr: f64) -> f64 {
        match &self.recon {
            Reconstruct::Physical { .. } => {
                for k in 0..self.probes.len() {
                    let p = &self.probes[k];
                    let (u0, u1) = (self.value_at(p.n0, &st.u), self.value_at(p.n0 + 1, &st.u));
                    let (v0, v1) = (self.value_at(p.n0, &st.v), self.value_at(p.n0 + 1, &st.v));
                    self.sample.probe_u_m[k] = (1.0 - p.xi) * u0 + p.xi * u1 - ur;
                    self.sample.probe_v_m_s[k] = (1.0 - p.xi) * v0 + p.xi * v1 - vr;
                    self.sample.probe_stress_pa[k] = self.physical_probe_stress(k, &st.u);
                }
                self.value_at(self.nn - 1, &st.u)
            }
            Reconstruct::Rows {
                rows, probe_base, ..
            } => {
                pair_dots_into(
                    rows,
                    *probe_base,
                    &st.u,
                    &st.v,
                    &mut self.sample.probe_u_m,
                    &mut self.sample.probe_v_m_s,
                    &mut self.sample.probe_stress_pa,
                );
                for k in 0..self.probes.len() {
                    self.sample.probe_u_m[k] -= ur;
                    self.sample.probe_v_m_s[k] -= vr;
                }
                dot4(rows.row(0), &st.u)
            }
        }
    }

    /// The field frame's values.
    fn field_into(&mut self, st: &State, ur: f64, vr: f64) {
        self.frame.t_s = st.t;
        if let Reconstruct::Rows {
            field_dct: Some(d), ..
        } = &mut self.recon
        {
            let f = &mut self.frame;
            d.snapshot_into(
                &st.u,
                &st.v,
                (ur, vr),
                &f.node_index,
                &mut f.u_rel_m,
                &mut f.v_rel_m_s,
                &mut f.stress_pa,
            );
            return;
        }
        match &self.recon {
            Reconstruct::Physical { .. } => {
                let ne = self.ne;
                let (node_dof, elements) = (&self.node_dof, self.elements);
                let value_at =
                    |node: usize, x: &[f64]| -> f64 { node_dof[node].map_or(0.0, |d| x[d]) };
                let elem_stress = |e: usize| -> f64 {
                    let el = &elements[e];
                    el.youngs_modulus_pa * (value_at(e + 1, &st.u) - value_at(e, &st.u))
                        / el.length_m
                };
                let frame = &mut self.frame;
                for j in 0..frame.node_index.len() {
                    let i = frame.node_index[j];
                    frame.u_rel_m[j] = value_at(i, &st.u) - ur;
                    frame.v_rel_m_s[j] = value_at(i, &st.v) - vr;
                    frame.stress_pa[j] = match i {
                        0 => elem_stress(0),
                        i if i == ne => elem_stress(ne - 1),
                        i => 0.5 * (elem_stress(i - 1) + elem_stress(i)),
                    };
                }
            }
            Reconstruct::Rows {
                rows, field_base, ..
            } => {
                par_pair_dots_into(
                    rows,
                    *field_base,
                    &st.u,
                    &st.v,
                    &mut self.frame.u_rel_m,
                    &mut self.frame.v_rel_m_s,
                    &mut self.frame.stress_pa,
                );
                for j in 0..self.frame.node_index.len() {
                    self.frame.u_rel_m[j] -= ur;
                    self.frame.v_rel_m_s[j] -= vr;
                }
            }
        }
    }

    /// Feeds the tracker the probe stresses `s` (the sample's, or `self.stress`) at the
    /// state's step and delivers a finished period's record.
    fn track(
        &mut self,
        st: &State,
        jumped: u64,
        from_sample: bool,
        observer: &mut dyn Observer,
    ) -> Result<(), SolverError> {
        let Some(tr) = self.tracker.as_mut() else {
            return Ok(());
        };
        let s = if from_sample {
            &self.sample.probe_stress_pa
        } else {
            &self.stress
        };
        tr.observe(st.step, s, jumped, &st.u, &st.v);
        while let Some(rec) = tr.take_finished() {
            observer.extrema(rec).map_err(SolverError::Observer)?;
            tr.clear_finished();
        }
        Ok(())
    }

    /// A step that is not sampled: the probe stresses for the extrema alone.
    fn track_step(
        &mut self,
        st: &State,
        jumped: u64,
        observer: &mut dyn Observer,
    ) -> Result<(), SolverError> {
        if self.tracker.is_none() {
            return Ok(());
        }
        match &self.recon {
            Reconstruct::Physical { .. } => {
                for k in 0..self.probes.len() {
                    self.stress[k] = self.physical_probe_stress(k, &st.u);
                }
            }
            Reconstruct::Rows {
                rows, probe_base, ..
            } => {
                let np = self.probes.len();
                for g in (0..np).step_by(4) {
                    // (a group of fewer than four reads its last row again and drops it)
                    let r: [&[f64]; 4] =
                        std::array::from_fn(|l| rows.row(probe_base + 2 * (g + l).min(np - 1) + 1));
                    dots4_into(r, (np - g).min(4), &st.u, &mut self.stress[g..]);
                }
            }
        }
        self.track(st, jumped, false, observer)
    }

    /// Takes the state into the every-step envelope (after each step and at the start).
    fn envelope_step(&mut self, st: &State) {
        let (Some(ex), Some(rec)) = (self.exact_env.as_mut(), self.envelope.as_mut()) else {
            return;
        };
        match &self.recon {
            Reconstruct::Rows {
                rows,
                field_base,
                field_dct: None,
                ..
            } if matches!(ex.source, super::envelope::Source::Rows) => {
                for (j, s) in ex.node_pa.iter_mut().enumerate() {
                    *s = dot4(rows.row(field_base + 2 * j + 1), &st.u);
                }
                ex.stresses(st.t, rec);
            }
            _ => ex.observe(st.t, &st.u, rec),
        }
    }

    /// Writes a sample (and a field frame when `field`) of the state.
    #[allow(clippy::too_many_arguments)] // the loop's disjoint parts, borrowed together
    fn emit(
        &mut self,
        st: &State,
        sys: &LinearSystem,
        forcing: &mut Forcing<'_>,
        observer: &mut dyn Observer,
        stats: &mut RunStats,
        field: bool,
        jumped: u64,
    ) -> Result<(), SolverError> {
        let (kin_total, strain) = self.energies(st, sys);
        let (ur, vr, ar, p_mom) = self.rigid_motion(st);
        let ub = self.probes_into(st, ur, vr);
        for s in &self.sample.probe_stress_pa {
            stats.peak_probe_stress_pa = stats.peak_probe_stress_pa.max(s.abs());
        }
        let total_mass = self.total_mass;
        let kin_rigid = 0.5 * total_mass * vr * vr;
        let sample = &mut self.sample;
        sample.t_s = st.t;
        sample.force_n = st.force;
        sample.bottom_u_rel_m = ub - ur;
        sample.rigid = [ur, vr, ar];
        sample.kinetic_rigid_j = if self.has_rigid { kin_rigid } else { 0.0 };
        sample.kinetic_relative_j = kin_total - sample.kinetic_rigid_j;
        sample.strain_j = strain;
        sample.dissipated_j = st.dissipated;
        sample.work_j = st.work;
        sample.residual_j = kin_total + strain + st.dissipated - st.work;
        sample.momentum_n_s = p_mom;
        self.energy_scale = self.energy_scale.max(kin_total + strain).max(st.work.abs());
        self.work_scale = self.work_scale.max(st.work.abs());
        if self.work_scale > 0.0 {
            stats.last_relative_residual = sample.residual_j.abs() / self.work_scale;
        }
        if self.energy_scale > 0.0 {
            stats.max_relative_residual = stats
                .max_relative_residual
                .max(sample.residual_j.abs() / self.energy_scale);
        }
        // A finished period's extrema go out before the sample (times never decrease).
        self.track(st, jumped, true, observer)?;
        forcing.report(&self.sample, observer)?;
        observer
            .sample(&self.sample)
            .map_err(SolverError::Observer)?;
        observer.progress(st.t);
        stats.samples += 1;
        if field {
            self.field_into(st, ur, vr);
            for s in &self.frame.stress_pa {
                stats.peak_field_stress_pa = stats.peak_field_stress_pa.max(s.abs());
            }
            if let Some(env) = self.envelope.as_mut() {
                if !env.every_step {
                    env.update(st.t, &self.frame.stress_pa);
                }
                env.snapshots += 1;
            }
            observer.field(&self.frame).map_err(SolverError::Observer)?;
            stats.fields += 1;
        }
        Ok(())
    }
}

/// Why [`Simulation::run`] returned.
#[derive(Debug)]
pub enum StopReason {
    /// The duration was reached.
    Finished,
    /// A stop request ended the loop early (`stats().interrupted`).
    Interrupted,
    /// A guard stopped the run: [`SolverError::NonFinite`] or [`SolverError::EnergyDrift`],
    /// with the time, step and figures.
    GuardFailed(SolverError),
}

/// The solver as an executor: built once ([`Simulation::new`]: checks, system, modes,
/// factorisation), then [`Simulation::run`] to the end or to a stop request; the statistics
/// stay readable after any outcome.
pub struct Simulation<'m, 'f> {
    spec: &'m RunSpec,
    forcing: Forcing<'f>,
    stepper: Stepper,
    jumper: Option<Jumper>,
    st: State,
    out: Output<'m>,
    clock: Clock,
    rigid_mode: Option<usize>,
    /// The accelerations are stale after a jump (only a step needs them).
    a_stale: bool,
    /// Contact runs: (steps left before the open-contact bound is tried again, back-off).
    open_backoff: (u64, u64),
    /// Contact runs: the bound of the string's bottom in the current force-free run and the
    /// step it was built at.
    open_bound: Option<(u64, super::stepper::FreeBottomBound)>,
    /// Contact runs: whether the train stepped alone since the last coupled step.
    open_progress: bool,
    /// Contact runs: the string's own state behind an output copy.
    shadow: ContactShadow,

    started: bool,
    stats: RunStats,
}

/// The error of a bottom load (a contact model) that failed in the step from `step` at
/// `time_s`: the message, with where it happened.
fn bottom_load_error(time_s: f64, step: u64) -> impl FnOnce(String) -> SolverError {
    move |message| SolverError::BottomLoad {
        time_s,
        step,
        message,
    }
}

/// The exact jumps a run takes (modal Newmark runs, prescribed or contact), with their
/// longest jump: the sample stride, or [`CONTACT_GRID`] for a contact run.
fn jumper_for(
    recon: &Reconstruct,
    sys: &LinearSystem,
    spec: &RunSpec,
    forcing: &Forcing<'_>,
    opts: &EngineOptions,
    clock: &Clock,
) -> Option<Jumper> {
    let dt = spec.dt_s;
    let newmark = spec.method.is_newmark();
    (matches!(recon, Reconstruct::Rows { .. })
        && opts.jumps
        && newmark
        && matches!(forcing, Forcing::Prescribed(_) | Forcing::Contact(_)))
    .then(|| {
        let contact = matches!(forcing, Forcing::Contact(_));
        let max_jump = if contact {
            CONTACT_GRID
        } else {
            clock.sample_every.min(clock.steps_total.max(1))
        };
        // contact runs: no stride level, so a jump's bits do not depend on the cadence
        let stride = if contact { 1 } else { clock.sample_every };
        Jumper::new(
            &sys.k.diag,
            &sys.c.diag,
            &sys.f_const,
            spec.method.beta,
            spec.method.gamma,
            dt,
            max_jump,
            stride,
        )
    })
}

/// Jumps `st` force-free from its step to step `z > st.step` (state, work and dissipation,
/// step and time) and returns the steps jumped. Of the accelerations only the rigid-body mode's
/// is set by the equilibrium (the output needs it alone; a step that needs the others computes
/// them: the caller marks them stale).
fn jump_state(jumper: &Jumper, st: &mut State, z: u64, dt: f64, rigid: Option<usize>) -> u64 {
    let jumped = z - st.step;
    let (w, d) = jumper.jump(&mut st.u, &mut st.v, jumped);
    st.work += w;
    st.dissipated += d;
    st.step = z;
    st.t = z as f64 * dt;
    if let Some(r) = rigid {
        st.a[r] = jumper.accel(r, st.u[r], st.v[r]);
    }
    jumped
}

/// The extrema tracker a run needs (when the observer asks for extrema).
fn tracker_for(
    observer: &dyn Observer,
    spec: &RunSpec,
    recon: &Reconstruct,
    sys: &LinearSystem,
    jumps: bool,
    probes: usize,
    sample_every: u64,
) -> Option<ExtremaTracker> {
    let period = observer.extrema_period_s()?;
    if !(period.is_finite() && period > 0.0) || probes == 0 {
        return None;
    }
    let modal = match recon {
        Reconstruct::Rows {
            rows, probe_base, ..
        } if jumps => Some(ModalParts {
            stress_rows: (0..probes)
                .map(|k| rows.row(probe_base + 2 * k + 1).to_vec())
                .collect(),
            k: sys.k.diag.clone(),
            c: sys.c.diag.clone(),
            f: sys.f_const.clone(),
            beta: spec.method.beta,
            gamma: spec.method.gamma,
            max_jump: sample_every,
        }),
        _ => None,
    };
    Some(ExtremaTracker::new(period, spec.dt_s, probes, modal))
}

/// The envelope a run collects when the observer asks for one: over the field snapshots at
/// the field nodes (none without field nodes), or over every step (`every_step`: every node
/// in physical coordinates and by the transform of a uniform free chain, else the field
/// nodes) with its source.
fn envelope_for(
    model: &FeModel,
    modes: Option<&FeModes>,
    recon: &Reconstruct,
    node_dof: &[Option<usize>],
    fnodes: &[usize],
    every_step: bool,
) -> (Option<EnvelopeRecord>, Option<ExactEnvelope>) {
    let mesh = model.mesh();
    let record = |nodes: Vec<usize>| {
        let depth = nodes.iter().map(|&i| mesh.nodes_m()[i]).collect();
        Some(EnvelopeRecord::new(nodes, depth, every_step))
    };
    let all = || (0..mesh.node_count()).collect::<Vec<usize>>();
    if !every_step {
        return match fnodes.is_empty() {
            true => (None, None),
            false => (record(fnodes.to_vec()), None),
        };
    }
    match recon {
        Reconstruct::Physical { .. } => (
            record(all()),
            Some(ExactEnvelope::new_physical(
                node_dof.to_vec(),
                mesh.elements(),
            )),
        ),
        Reconstruct::Rows {
            rows, field_dct, ..
        } => {
            let n = model.dof_count();
            // the transform reproduces the closed-form basis only (as `modal_system`)
            let dct = match (field_dct, modes) {
                (Some(d), _) => Some(d.clone()),
                (None, Some(m)) if m.count() == n => None,
                _ => crate::modal::uniform::UniformChain::of(model)
                    .and_then(|u| u.field_transform(model))
                    .map(Box::new),
            };
            match dct {
                Some(d) => (
                    record(all()),
                    Some(ExactEnvelope::new_dct(d, rows.count(), mesh.node_count())),
                ),
                None if !fnodes.is_empty() => (
                    record(fnodes.to_vec()),
                    Some(ExactEnvelope::new_rows(fnodes.len())),
                ),
                None => (None, None),
            }
        }
    }
}

impl<'m, 'f> Simulation<'m, 'f> {
    /// Checks `spec`, builds the system (modal or physical, [`EngineOptions`]) and the state at
    /// rest. `observer` is told the formulation before its setup ([`Observer::formulation`])
    /// and asked which optional outputs (extrema, envelope) it wants.
    pub fn new(
        model: &'m FeModel,
        spec: &'m RunSpec,
        modes: Option<&FeModes>,
        mut forcing: Forcing<'f>,
        observer: &mut dyn Observer,
        opts: &EngineOptions,
    ) -> Result<Self, SolverError> {
        // The envelope over every step: physical coordinates where the damping allows, else
        // jumps of one step (the clock's events).
        let every_step = observer.wants_envelope() && observer.envelope_every_step();
        let every_step_opts = EngineOptions {
            formulation: FormulationChoice::Physical,
            ..*opts
        };
        let opts = if every_step { &every_step_opts } else { opts };
        observer.formulation(use_modal(model, spec, &forcing, opts).is_some());
        let t_setup = Instant::now();
        let probes = check_spec(model, spec)?;
        let dt = spec.dt_s;
        let mesh = model.mesh();
        let n = model.dof_count();
        let nn = mesh.node_count();
        let node_dof: Vec<Option<usize>> =
            (0..nn).map(|i| model.pattern().dof_of_node(i)).collect();
        let fnodes = if spec.field_every > 0 {
            field_nodes(nn, spec.field_stride)
        } else {
            Vec::new()
        };
        let Built {
            sys,
            recon,
            formulation,
        } = match use_modal(model, spec, &forcing, opts) {
            Some(md) => {
                let funs = modal_functionals(model, &probes, &fnodes, &node_dof);
                modal_system(model, spec, modes, &funs, probes.len(), md)?
            }
            None => physical_system(model, spec),
        };
        let mut clock = Clock::new(spec);
        clock.every_step = every_step;
        let jumper = jumper_for(&recon, &sys, spec, &forcing, opts, &clock);
        let tracker = tracker_for(
            observer,
            spec,
            &recon,
            &sys,
            jumper.is_some(),
            probes.len(),
            clock.sample_every,
        );
        let (envelope, exact_env) = if observer.wants_envelope() {
            envelope_for(model, modes, &recon, &node_dof, &fnodes, every_step)
        } else {
            (None, None)
        };
        let shadow = if jumper.is_some() && matches!(forcing, Forcing::Contact(_)) {
            ContactShadow {
                u: vec![0.0; sys.b.len()],
                v: vec![0.0; sys.b.len()],
                ..ContactShadow::default()
            }
        } else {
            ContactShadow::default()
        };
        let stepper = Stepper::new(sys, spec.method, dt).map_err(|_| SolverError::Singular)?;
        let force0 = match &mut forcing {
            Forcing::Prescribed(f) => sampled(*f, 0.0, dt),
            coupled => coupled.coupled().map_or(Ok(0.0), |load| {
                load.solve(0.0, 0.0, 0.0, 0.0, 0.0)
                    .map_err(bottom_load_error(0.0, 0))
            })?,
        };
        let st: State = stepper.rest(force0).map_err(|_| SolverError::Singular)?;
        let setup_s = t_setup.elapsed().as_secs_f64();
        let rigid_mode = match &recon {
            Reconstruct::Rows { rows, .. } => rows.rigid_body(),
            Reconstruct::Physical { .. } => None,
        };
        // Output buffers (allocated once).
        let np = probes.len();
        let nf = fnodes.len();
        let out = Output {
            probes,
            node_dof,
            elements: mesh.elements(),
            nn,
            ne: mesh.element_count(),
            total_mass: model.total_mass_kg(),
            has_rigid: model.has_rigid_body_mode(),
            sample: Sample {
                probe_u_m: vec![0.0; np],
                probe_v_m_s: vec![0.0; np],
                probe_stress_pa: vec![0.0; np],
                ..Default::default()
            },
            frame: FieldFrame {
                node_index: fnodes,
                u_rel_m: vec![0.0; nf],
                v_rel_m_s: vec![0.0; nf],
                stress_pa: vec![0.0; nf],
                ..Default::default()
            },
            energy_scale: 0.0,
            work_scale: 0.0,
            recon,
            tracker,
            envelope,
            exact_env,
            stress: vec![0.0; np],
        };
        Ok(Self {
            spec,
            forcing,
            stepper,
            jumper,
            st,
            out,
            clock,
            rigid_mode,
            a_stale: false,
            open_backoff: (0, 1),
            open_bound: None,
            open_progress: false,
            shadow,
            started: false,
            stats: RunStats {
                dofs: n,
                formulation: formulation.into(),
                setup_s,
                ..Default::default()
            },
        })
    }

    /// Per-blow extrema over the blows starting at `starts` (s; a jittered prescribed train,
    /// `[blow_timing]`) instead of the grid of the observer's period.
    pub fn set_blow_starts(&mut self, starts: &[f64]) {
        if let Some(t) = self.out.tracker.as_mut() {
            t.set_blow_starts(starts);
        }
    }

    /// The statistics so far (also after a failure).
    pub fn stats(&self) -> &RunStats {
        &self.stats
    }

    /// Runs to the end of the duration or to a stop request; then writes the extrema of the
    /// last (partial) period and the envelope.
    pub fn run(
        &mut self,
        observer: &mut dyn Observer,
        stop: Option<&StopFlag>,
    ) -> Result<StopReason, SolverError> {
        let t_loop = Instant::now();
        if !self.started {
            self.started = true;
            let field = self.spec.field_every > 0;
            self.out.envelope_step(&self.st);
            self.out.emit(
                &self.st,
                self.stepper.system(),
                &mut self.forcing,
                observer,
                &mut self.stats,
                field,
                0,
            )?;
        }
        let reason = self.run_loop(observer, stop);
        let stats = &mut self.stats;
        stats.steps = self.st.step;
        stats.loop_s += t_loop.elapsed().as_secs_f64();
        stats.t_end_s = self.st.t;
        if !matches!(reason, Ok(StopReason::Finished | StopReason::Interrupted)) {
            return reason;
        }
        stats.ns_per_dof_step = if stats.steps > 0 {
            stats.loop_s * 1e9 / (stats.steps as f64 * stats.dofs as f64)
        } else {
            0.0
        };
        if let Some(tr) = self.out.tracker.as_mut() {
            tr.end(self.st.t);
            while let Some(rec) = tr.take_finished() {
                observer.extrema(rec).map_err(SolverError::Observer)?;
                tr.clear_finished();
            }
            stats.peak_probe_stress_pa = stats.peak_probe_stress_pa.max(tr.peak_abs_pa);
            stats.extrema_periods = tr.periods;
            stats.extrema_refined_steps = tr.refined_steps;
            (stats.extrema_bound_checks, stats.extrema_bound_violations) = tr.bound_checks();
        }
        if let Some(env) = self.out.envelope.as_mut() {
            if let Some(ex) = self.out.exact_env.as_mut() {
                ex.flush(env);
            }
            env.t_s = self.st.t;
            observer.envelope(env).map_err(SolverError::Observer)?;
        }
        reason
    }

    fn run_loop(
        &mut self,
        observer: &mut dyn Observer,
        stop: Option<&StopFlag>,
    ) -> Result<StopReason, SolverError> {
        while self.st.step < self.clock.steps_total {
            if let Some(flag) = stop {
                if flag.load(Ordering::Relaxed) {
                    self.stats.interrupted = true;
                    return Ok(StopReason::Interrupted);
                }
            }
            let jumped = self.advance(observer)?;
            self.note_launch();
            self.out.envelope_step(&self.st);
            let st = &self.st;
            let (s_due, f_due) = self.clock.due(st);
            if !(s_due || f_due || st.step == self.clock.steps_total) {
                self.out.track_step(st, jumped, observer)?;
                continue;
            }
            // Guard: a non-finite state stops the run with a clear message.
            let probe = st.u[st.u.len() - 1] + st.v[st.v.len() - 1];
            if !probe.is_finite() || !st.work.is_finite() {
                return Ok(StopReason::GuardFailed(SolverError::NonFinite {
                    time_s: st.t,
                    step: st.step,
                }));
            }
            let sys = self.stepper.system();
            self.out.emit(
                st,
                sys,
                &mut self.forcing,
                observer,
                &mut self.stats,
                f_due,
                jumped,
            )?;
            if st.step >= ENERGY_GUARD_FROM_STEP && self.stats.last_relative_residual > ENERGY_GUARD
            {
                return Ok(StopReason::GuardFailed(SolverError::EnergyDrift {
                    time_s: st.t,
                    step: st.step,
                    ratio: self.stats.last_relative_residual,
                }));
            }
        }
        Ok(StopReason::Finished)
    }

    /// One step, or one exact jump over force-free steps up to the next output (or to the step
    /// before the force acts again). Returns the length of a jump that ended at the new state
    /// (0 after a step).
    fn advance(&mut self, observer: &mut dyn Observer) -> Result<u64, SolverError> {
        // With `[blow_timing]` and the extrema tracker a contact run steps: a launch inside a
        // jump of the string would be told to the tracker after the jump's end was observed
        // (measured: a one-step blow between a swapped pair lost its record).
        let timed = matches!(&self.forcing, Forcing::Contact(m) if m.blow_timing_varies());
        if self.jumper.is_some()
            && matches!(self.forcing, Forcing::Contact(_))
            && !(timed && self.out.tracker.is_some())
        {
            return self.advance_contact(observer);
        }
        let dt = self.spec.dt_s;
        let st = &mut self.st;
        let f = match &mut self.forcing {
            Forcing::Prescribed(f) => *f,
            coupled => {
                if let Some(load) = coupled.coupled() {
                    self.stepper
                        .step_coupled(st, load)
                        .map_err(bottom_load_error(st.t, st.step))?;
                }
                if let Some(t) = self.out.tracker.as_mut() {
                    t.stepped();
                }
                return Ok(0);
            }
        };
        let jumper = match &self.jumper {
            Some(j) if st.force == 0.0 => j,
            _ => {
                let t_next = (st.step + 1) as f64 * dt;
                self.stepper.step(st, sampled(f, t_next, dt));
                if let Some(t) = self.out.tracker.as_mut() {
                    t.stepped();
                }
                return Ok(0);
            }
        };
        // Force-free run up to the next output: the force is zero at every step time up to z
        // (the stepped run samples it exactly there).
        let e = self.clock.next_event(st.step);
        let mut z = st.step;
        let mut f_next = None;
        while z < e {
            let fz = sampled(f, (z + 1) as f64 * dt, dt);
            if fz != 0.0 {
                f_next = Some(fz);
                break;
            }
            z += 1;
        }
        let mut jumped = 0;
        if z > st.step {
            if let Some(t) = self.out.tracker.as_mut() {
                t.before_jump(st.step, &st.u, &st.v);
            }
            jumped = jump_state(jumper, st, z, dt, self.rigid_mode);
            st.force = 0.0;
            self.a_stale = true;
        }
        if let Some(fz) = f_next {
            if jumped > 0 {
                self.out.track_step(st, jumped, observer)?;
            }
            if self.a_stale {
                jumper.accel_into(&st.u, &st.v, &mut st.a);
                self.a_stale = false;
            }
            self.stepper.step(st, fz);
            if let Some(t) = self.out.tracker.as_mut() {
                t.stepped();
            }
            jumped = 0;
        }
        Ok(jumped)
    }

    /// [`Simulation::advance`] for the contact model in modal coordinates with jumps: the
    /// train is stepped alone while the string carries no force, and the string jumps over
    /// those steps. One-way (`net_force`): the train never feels the string, so every step is
    /// a train step ([`ContactModel::step_train`]) and the string steps with its force where it
    /// is not 0. Two-way (`contact`, `striker`): a step is taken by the train alone only where
    /// the string's contact is proven open against a bound of the string's bottom
    /// ([`crate::solver::stepper::FreeBottomBound`], [`ContactModel::step_open`]); the first
    /// step that is not proven is a coupled step from the state the jumps reached.
    ///
    /// The string's own state jumps only to the ends of force-free runs and to the steps that
    /// are multiples of [`CONTACT_GRID`] (where the bound is rebuilt); an output inside a run
    /// is a copy jumped on from there ([`ContactShadow`]). So the string's arithmetic does not
    /// depend on the output cadence (a contact amplifies rounding: a sweep's run and `dthsim
    /// run` of the same scenario stay equal).
    fn advance_contact(&mut self, observer: &mut dyn Observer) -> Result<u64, SolverError> {
        let dt = self.spec.dt_s;
        self.note_track_start();
        // the train's step: ahead of the string's own state inside a force-free run
        let mut z = self.restore_shadow();
        let e = self.clock.next_event(z);
        let (one_way, loaded) = match &self.forcing {
            Forcing::Contact(m) => (m.one_way(), m.string_loaded()),
            _ => return Ok(0),
        };
        let in_run = z > self.st.step;
        // One-way: the train has been stepped to z + 1 with this force on the string.
        let mut f_next = None;
        if one_way {
            while z < e {
                let Forcing::Contact(m) = &mut self.forcing else {
                    return Ok(0);
                };
                let f = m
                    .step_train((z + 1) as f64 * dt)
                    .map_err(bottom_load_error(z as f64 * dt, z))?;
                self.note_launch();
                if f != 0.0 || self.st.force != 0.0 {
                    f_next = Some(f);
                    break;
                }
                z += 1;
                if z.is_multiple_of(CONTACT_GRID) {
                    self.jump_string(z);
                }
            }
        } else if in_run || (self.st.force == 0.0 && !loaded) {
            if !in_run && self.open_backoff.0 > 0 {
                self.open_backoff.0 -= 1;
            } else {
                z = self.open_run(z, e)?;
            }
        }
        if z == e && f_next.is_none() {
            // the output at e: the string's own state stays where it is, a copy goes on
            let copy = self.shadow_to(e);
            return Ok(self.track_from(e).unwrap_or(copy));
        }
        if z > self.st.step {
            self.jump_string(z);
        }
        if let Some(m) = self.track_from(z) {
            // the end of a force-free interval the tracker bounds, before the force acts
            self.out.track_step(&self.st, m, observer)?;
        }
        self.step_contact(f_next)?;
        if let Some(t) = self.out.tracker.as_mut() {
            t.stepped();
        }
        Ok(0)
    }

    /// `[blow_timing]` with a contact model: tells the extrema tracker the current blow's
    /// start, so the per-blow records follow the launches (after every step of the train,
    /// also inside a jump of the string).
    fn note_launch(&mut self) {
        if let (Forcing::Contact(m), Some(tr)) = (&self.forcing, self.out.tracker.as_mut()) {
            if let Some(t0) = m.timed_blow_start_s() {
                tr.blow_started(t0);
            }
        }
    }

    /// With the extrema tracker and the string force-free: keeps the output state the
    /// advance starts from (the tracker's last step), the start of a jumped interval.
    fn note_track_start(&mut self) {
        let sh = &mut self.shadow;
        sh.from = None;
        if self.out.tracker.is_none() || self.st.force != 0.0 {
            return;
        }
        sh.from_u.resize(self.st.u.len(), 0.0);
        sh.from_v.resize(self.st.v.len(), 0.0);
        sh.from_u.copy_from_slice(&self.st.u);
        sh.from_v.copy_from_slice(&self.st.v);
        sh.from = Some(self.st.step);
    }

    /// The force-free interval from the kept start to `end` (the state `st` now shows) for
    /// the tracker: its start opened, its length returned (`None`: nothing to bound).
    fn track_from(&mut self, end: u64) -> Option<u64> {
        let from = self.shadow.from.take()?;
        if end <= from {
            return None;
        }
        let t = self.out.tracker.as_mut()?;
        t.before_jump(from, &self.shadow.from_u, &self.shadow.from_v);
        Some(end - from)
    }

    /// Two-way contact from the train's step `z0` (the string force-free, the contact open):
    /// steps the train alone while the bound of the string's bottom proves the contact open,
    /// up to `e`; returns the step reached. The bound is rebuilt from the string's own state
    /// at every multiple of [`CONTACT_GRID`] and where a bound built earlier fails (the string
    /// jumps there first).
    fn open_run(&mut self, z0: u64, e: u64) -> Result<u64, SolverError> {
        let dt = self.spec.dt_s;
        let mut z = z0;
        while z < e {
            let (zs, bound) = match self.open_bound {
                Some(b) if z > self.st.step || b.0 == z => b,
                _ => {
                    if z > self.st.step {
                        self.jump_string(z);
                    }
                    // modes with sqrt(k) 4 dt <= 2 bounded by their speed: the bound is
                    // most needed in the first steps after it is built (measured on
                    // contact-paper-128m.toml: 94 % of 0.06 s jumped, against 42 % with 32 dt)
                    let horizon = 4.0 * dt;
                    match self.stepper.free_bottom_bound(&self.st, horizon) {
                        Some(b) => {
                            self.open_bound = Some((z, b));
                            (z, b)
                        }
                        None => break,
                    }
                }
            };
            let Forcing::Contact(m) = &mut self.forcing else {
                break;
            };
            let upper = bound.upper((z + 1 - zs) as f64 * dt);
            let open = m
                .step_open((z + 1) as f64 * dt, upper)
                .map_err(bottom_load_error(z as f64 * dt, z))?;
            self.note_launch();
            if open {
                z += 1;
                self.open_backoff = (0, 1);
                self.open_progress = true;
                if z.is_multiple_of(CONTACT_GRID) {
                    self.jump_string(z);
                    self.open_bound = None;
                }
            } else if zs < z {
                // a bound from earlier in the run: rebuild it here and try again
                self.jump_string(z);
                self.open_bound = None;
            } else {
                // A fresh bound that proves nothing at the start of a free run is not tried
                // again for a while (doubling, at most 16 steps): it costs a pass over the
                // modes.
                if !self.open_progress {
                    let next = (self.open_backoff.1 * 2).min(16);
                    self.open_backoff = (next, next);
                }
                self.open_bound = None;
                break;
            }
        }
        Ok(z)
    }

    /// Jumps the string's own state (force-free) from its step to step `z` and tells the
    /// contact model where the string's bottom is.
    fn jump_string(&mut self, z: u64) {
        let (Some(jumper), Forcing::Contact(m)) = (&self.jumper, &mut self.forcing) else {
            return;
        };
        let st = &mut self.st;
        if z <= st.step {
            return;
        }
        let jumped = jump_state(jumper, st, z, self.spec.dt_s, self.rigid_mode);
        st.force = 0.0;
        self.a_stale = true;
        self.stats.contact_jumped_steps += jumped;
        m.set_string_bottom(dot4(&self.stepper.system().b, &st.u));
    }

    /// Makes `st` the output at step `e` of a force-free run: the string's own state goes to
    /// the shadow and `st` becomes a copy jumped on to `e`. Returns the copy's jump length.
    fn shadow_to(&mut self, e: u64) -> u64 {
        let Some(jumper) = &self.jumper else {
            return 0;
        };
        let st = &mut self.st;
        if e <= st.step {
            return 0;
        }
        let sh = &mut self.shadow;
        sh.u.copy_from_slice(&st.u);
        sh.v.copy_from_slice(&st.v);
        (sh.step, sh.work, sh.dissipated, sh.active) = (st.step, st.work, st.dissipated, true);
        let jumped = jump_state(jumper, st, e, self.spec.dt_s, self.rigid_mode);
        self.a_stale = true;
        jumped
    }

    /// Puts the string's own state back into `st` after an output copy; returns the train's
    /// step (the copy's).
    fn restore_shadow(&mut self) -> u64 {
        let st = &mut self.st;
        let train = st.step;
        let sh = &mut self.shadow;
        if !sh.active {
            return train;
        }
        sh.active = false;
        std::mem::swap(&mut st.u, &mut sh.u);
        std::mem::swap(&mut st.v, &mut sh.v);
        (st.step, st.work, st.dissipated) = (sh.step, sh.work, sh.dissipated);
        st.t = st.step as f64 * self.spec.dt_s;
        st.force = 0.0;
        if let (Some(jumper), Some(r)) = (&self.jumper, self.rigid_mode) {
            st.a[r] = jumper.accel(r, st.u[r], st.v[r]);
        }
        self.a_stale = true;
        train
    }

    /// One coupled step of the string from its current step: with the force the one-way train
    /// already took (`f_next`), else solved with the contact model.
    fn step_contact(&mut self, f_next: Option<f64>) -> Result<(), SolverError> {
        let (Some(jumper), Forcing::Contact(m)) = (&self.jumper, &mut self.forcing) else {
            return Ok(());
        };
        let st = &mut self.st;
        if self.a_stale {
            jumper.accel_into(&st.u, &st.v, &mut st.a);
            self.a_stale = false;
        }
        let (t, step) = (st.t, st.step);
        let res = match f_next {
            Some(f) => self.stepper.step_coupled(st, &mut TrainStepped { m, f }),
            None => self.stepper.step_coupled(st, &mut **m),
        };
        res.map_err(bottom_load_error(t, step))?;
        // the next force-free run builds its own bound
        self.open_bound = None;
        self.open_progress = false;
        if st.force != 0.0 {
            // a loaded step: the next free interval starts trying at once
            self.open_backoff = (0, 1);
        }
        Ok(())
    }
}

/// Steps of the grid the string's own state jumps to inside a force-free run of a contact
/// run (a power of two: the jump tables' largest level).
const CONTACT_GRID: u64 = 32;

/// The string's own state while `Simulation::st` holds an output copy jumped ahead of it
/// (contact runs, [`Simulation::advance_contact`]); the vectors are allocated once.
#[derive(Default)]
struct ContactShadow {
    active: bool,
    step: u64,
    u: Vec<f64>,
    v: Vec<f64>,
    work: f64,
    dissipated: f64,
    /// With the extrema tracker: the output state an advance starts from (`from`, the step
    /// the tracker last saw) while the string is force-free, the start of the interval the
    /// tracker bounds when the advance jumps.
    from: Option<u64>,
    from_u: Vec<f64>,
    from_v: Vec<f64>,
}

/// The string's side of a one-way contact step whose train step is taken
/// ([`ContactModel::step_train`]): returns that force and books the string's work.
struct TrainStepped<'a> {
    m: &'a mut ContactModel,
    f: f64,
}

impl BottomLoad for TrainStepped<'_> {
    fn solve(&mut self, _t: f64, u0: f64, gu: f64, _v0: f64, _gv: f64) -> Result<f64, String> {
        self.m.string_stepped(u0, gu);
        Ok(self.f)
    }
}

/// For the row pairs `(first + 2 k, first + 2 k + 1)`, `k < pu.len()`: `pu[k] = row_a . u`,
/// `pv[k] = row_a . v`, `ps[k] = row_b . u` (a blocked variant that keeps `u`, `v` in L1 was
/// measured no faster on this machine).
fn pair_dots_into(
    rows: &ModalRows,
    first: usize,
    u: &[f64],
    v: &[f64],
    pu: &mut [f64],
    pv: &mut [f64],
    ps: &mut [f64],
) {
    for k in 0..pu.len() {
        let (x, y) = dot4x2(rows.row(first + 2 * k), u, v);
        pu[k] = x;
        pv[k] = y;
        ps[k] = dot4(rows.row(first + 2 * k + 1), u);
    }
}

/// Rows per half below which [`par_pair_dots_into`] stays on one thread (a half of 64 rows of
/// 3000 modes is about 1.5 MB of rows: long enough to outweigh a fork-join of a few
/// microseconds).
const PAR_MIN_ROWS: usize = 64;

/// [`pair_dots_into`] split in two halves run by `rayon::join` (a field snapshot streams
/// `2 x nodes x modes` rows from memory: 22.7 MB for the main job's 451 nodes of 3149 modes,
/// bound by one core's memory bandwidth). Each output is the same dot product either way, so
/// the values are bit-identical to the serial call.
fn par_pair_dots_into(
    rows: &ModalRows,
    first: usize,
    u: &[f64],
    v: &[f64],
    pu: &mut [f64],
    pv: &mut [f64],
    ps: &mut [f64],
) {
    let k = pu.len();
    if k < 2 * PAR_MIN_ROWS {
        return pair_dots_into(rows, first, u, v, pu, pv, ps);
    }
    let mid = k / 2;
    let (pu0, pu1) = pu.split_at_mut(mid);
    let (pv0, pv1) = pv.split_at_mut(mid);
    let (ps0, ps1) = ps.split_at_mut(mid);
    rayon::join(
        || pair_dots_into(rows, first, u, v, pu0, pv0, ps0),
        || pair_dots_into(rows, first + 2 * mid, u, v, pu1, pv1, ps1),
    );
}

/// `(v . v, sum k u²)` in one pass ([`super::dots`]).
#[inline]
fn diagonal_energies(k: &[f64], u: &[f64], v: &[f64]) -> (f64, f64) {
    super::dots::energies(k, u, v)
}

/// `(a . x, a . y)` in one pass over `a` ([`super::dots`]).
#[inline]
fn dot4x2(a: &[f64], x: &[f64], y: &[f64]) -> (f64, f64) {
    super::dots::dot2(a, x, y)
}

/// `a . b` ([`super::dots`]: sixteen partial sums, reproducible bit for bit).
#[inline]
pub(super) fn dot4(a: &[f64], b: &[f64]) -> f64 {
    super::dots::dot(a, b)
}
