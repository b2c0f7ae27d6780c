//! The case layer: the one place where a validated [`Scenario`] becomes something runnable.
//!
//! A [`Case`] holds everything a run of the scenario needs and nothing it has to re-derive:
//! the discretisation plan (`crate::discretisation`: mesh, mass matrix, method and step chosen
//! from the dispersion relations of `docs/physics.md` §6), the FE model built from it, the
//! forcing at the bottom node (the prescribed history `F(t)` of Eq. 22 or another
//! `[excitation]`, or the piston-bit-rock contact model of `docs/physics.md` §7), the probes
//! and the damping. `run`, `check`, `modes`, `sweep` (every method), `validate` and
//! `calibrate` all start from a `Case`; nothing below the command layer builds a model or
//! chooses a forcing by hand, so a study cannot silently integrate the `[excitation]` table of a
//! scenario that is driven by its contact model.
//!
//! ```text
//! Scenario --Case::from_scenario--> Case { plan, model, forcing, probes }
//!     Case::run_spec(settings)           -> RunSpec (what to sample, for how long)
//!     Case::simulate(&spec, obs, stop)   -> RunStats (prescribed or contact, as the scenario says)
//!     Case::execute(&spec, contact, obs, stop) -> Execution { reason: StopReason, stats }
//! ```

use crate::contact::{ContactError, ContactModel, ContactSpec};
use crate::discretisation::{scenario_plan, Plan};
use crate::excitation::Excitation;
use crate::model::Damping;
use crate::model::{FeModel, MassMatrix, Mesh, MeshResolution};
use crate::scenario::{MethodChoice, Probe, Scenario};
use crate::solver::{
    EngineOptions, Forcing, Observer, ProbeSpec, RunSpec, RunStats, Simulation, SolverError,
    StopFlag, StopReason,
};

pub mod results;

pub use results::{run, run_with_stop, Options, Results};

/// Errors of building or running a case (the case layer's one error enum).
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// An option of the one-call API is out of range.
    #[error("option {key} = {value}: must be {allowed}")]
    Options {
        /// The option.
        key: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The scenario's `[contact]` table does not give a usable contact model at the run's step.
    #[error("{}: [contact]: {source}", file.display())]
    Contact {
        /// Scenario file.
        file: std::path::PathBuf,
        /// What is wrong.
        source: ContactError,
    },
    /// The solver refused the run or failed during it.
    #[error("{}: {source}", file.display())]
    Solver {
        /// Scenario file.
        file: std::path::PathBuf,
        /// What went wrong.
        source: SolverError,
    },
}

/// What drives the bottom node of the string.
#[derive(Debug, Clone)]
pub enum CaseForcing {
    /// A prescribed force history `F(t)` (the `[excitation]` table; Eq. 22 by default).
    Prescribed(Excitation),
    /// The piston-bit-rock contact model (`[contact]`), solved with the string in every step.
    Contact(ContactSpec),
}

impl CaseForcing {
    /// Short name for messages and reports.
    pub fn name(&self) -> &'static str {
        match self {
            CaseForcing::Prescribed(_) => "prescribed force",
            CaseForcing::Contact(_) => "contact model",
        }
    }
}

/// Default simulated duration of a run, s: 200 impacts at 20 Hz, enough to show the build-up of
/// resonance at 128 m (time constant `1/(zeta omega_1)` = 8 s).
pub const DEFAULT_DURATION_S: f64 = 10.0;
/// Default probe, force and energy sample rate, Hz.
pub const DEFAULT_SAMPLE_RATE_HZ: f64 = 10_000.0;
/// Default full-field snapshot rate, Hz (not a multiple of 20 Hz, so successive snapshots see
/// different phases of the impact cycle).
pub const DEFAULT_FIELD_RATE_HZ: f64 = 50.0;

/// Fraction of the string length of the default probes (the stress node of even modes is at
/// `l / 2`, so the paper's comparisons probe at `0.3 l`; `docs/physics.md` §5).
pub const DEFAULT_PROBE_FRACTION: f64 = 0.3;

/// A runnable case: a scenario with its discretisation, model and forcing resolved.
#[derive(Debug, Clone)]
pub struct Case {
    /// The scenario it was built from (kept for names, files and outputs).
    pub scenario: Scenario,
    /// Mesh, mass matrix, method and step, with where they came from.
    pub plan: Plan,
    /// The FE model of the string on the plan's mesh.
    pub model: FeModel,
    /// What drives the bottom node.
    pub forcing: CaseForcing,
    /// The probes (the scenario's, or the defaults: top, `0.3 l`, middle, bottom).
    pub probes: Vec<Probe>,
}

/// What to record and for how long (the parts of a [`RunSpec`] that are not the scenario's).
#[derive(Debug, Clone, PartialEq)]
pub struct RunSettings {
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Probe sample every this many steps (>= 1).
    pub sample_every: u64,
    /// Field snapshot every this many steps (0 = never).
    pub field_every: u64,
    /// Sample every step from this time on (`f64::INFINITY` = never).
    pub dense_from_s: f64,
    /// Node stride of field snapshots (>= 1).
    pub field_stride: usize,
}

/// How a run of a case ended ([`Case::execute`]), with the statistics the simulation kept.
#[derive(Debug)]
pub struct Execution {
    /// Why the loop returned ([`StopReason`]: finished, interrupted, a guard failed with its
    /// figures), or the error that ended it (the setup, the observer or the contact model).
    pub reason: Result<StopReason, SolverError>,
    /// The statistics as the simulation kept them, also after a failure during the loop
    /// (steps, simulated time, wall times, peaks up to the failure). A setup that failed
    /// has run nothing: its statistics hold only the model's equations.
    pub stats: RunStats,
}

impl Execution {
    /// The statistics of a finished or interrupted run, else the error (a guard's included).
    pub fn into_result(self) -> Result<RunStats, SolverError> {
        match self.reason {
            Ok(StopReason::Finished | StopReason::Interrupted) => Ok(self.stats),
            Ok(StopReason::GuardFailed(e)) | Err(e) => Err(e),
        }
    }
}

/// Builds the FE model of a scenario for a given plan (the plan's mesh, mass matrix and the
/// scenario's top boundary).
pub fn model_for(s: &Scenario, plan: &Plan) -> FeModel {
    FeModel::new(Mesh::build(&s.string, plan.resolution), plan.mass, s.top)
}

/// The default probes of a string of length `l`: top, `0.3 l`, middle and bottom.
pub fn default_probes(l: f64) -> Vec<Probe> {
    [
        ("top", 0.0),
        ("x0.3l", DEFAULT_PROBE_FRACTION),
        ("mid", 0.5),
        ("bottom", 1.0),
    ]
    .into_iter()
    .map(|(name, f)| Probe {
        name: name.into(),
        depth_m: f * l,
    })
    .collect()
}

impl Case {
    /// The case of a validated scenario: its discretisation plan (automatic or explicit, see
    /// `crate::discretisation`), the FE model on that plan, the forcing (the contact model where
    /// the scenario has a `[contact]` table, else the `[excitation]` history) and its probes.
    pub fn from_scenario(s: &Scenario) -> Result<Case, CaseError> {
        let plan = scenario_plan(s);
        Ok(Self::with_plan(s, plan))
    }

    /// [`Case::from_scenario`] with a given plan (studies that change the mesh or step).
    pub fn with_plan(s: &Scenario, plan: Plan) -> Case {
        let model = model_for(s, &plan);
        let forcing = match &s.contact {
            Some(c) => CaseForcing::Contact(*c),
            None => CaseForcing::Prescribed(s.excitation.clone()),
        };
        let probes = if s.output.probes.is_empty() {
            default_probes(s.string.length_m())
        } else {
            s.output.probes.clone()
        };
        Case {
            scenario: s.clone(),
            plan,
            model,
            forcing,
            probes,
        }
    }

    /// The case on an explicit mesh and mass matrix (convergence studies, frequency-domain
    /// maps): the scenario's plan with its resolution and mass replaced; the time step and
    /// method stay the plan's.
    pub fn with_mesh(s: &Scenario, resolution: MeshResolution, mass: MassMatrix) -> Case {
        let mut plan = scenario_plan(s);
        plan.resolution = resolution;
        plan.mass = mass;
        Self::with_plan(s, plan)
    }

    /// The blow period of the forcing, s: the contact model's `period_s`, or the period of a
    /// periodic excitation (`None` for a transient one).
    pub fn period_s(&self) -> Option<f64> {
        match &self.forcing {
            CaseForcing::Contact(c) => Some(c.period_s),
            CaseForcing::Prescribed(e) => e.period_s(),
        }
    }

    /// Steps between probe samples for a sample rate (default: the scenario's
    /// `output.sample_rate_hz`, else [`DEFAULT_SAMPLE_RATE_HZ`]): `round(1 / (rate dt))`, at
    /// least 1. The solver also samples at every field snapshot and at the last step.
    pub fn sample_every(&self, rate_hz: Option<f64>) -> u64 {
        let rate = rate_hz
            .or(self.scenario.output.sample_rate_hz)
            .unwrap_or(DEFAULT_SAMPLE_RATE_HZ);
        ((1.0 / (rate * self.plan.dt_s)).round() as u64).max(1)
    }

    /// Steps between field snapshots (the scenario's `output.field_rate_hz`, else
    /// [`DEFAULT_FIELD_RATE_HZ`]), at least 1.
    pub fn field_every(&self) -> u64 {
        let rate = self
            .scenario
            .output
            .field_rate_hz
            .unwrap_or(DEFAULT_FIELD_RATE_HZ);
        ((1.0 / (rate * self.plan.dt_s)).round() as u64).max(1)
    }

    /// The damping model of the run.
    pub fn damping(&self) -> Damping {
        self.scenario.damping
    }

    /// The solver's run specification for these settings, probing at the case's probes.
    pub fn run_spec(&self, settings: &RunSettings) -> RunSpec {
        let probes = self
            .probes
            .iter()
            .map(|p| ProbeSpec {
                name: p.name.clone(),
                depth_m: p.depth_m,
            })
            .collect();
        self.run_spec_with_probes(settings, probes)
    }

    /// [`Case::run_spec`] with other probes than the case's (studies that probe one depth).
    pub fn run_spec_with_probes(&self, settings: &RunSettings, probes: Vec<ProbeSpec>) -> RunSpec {
        RunSpec {
            method: self.plan.method,
            method_name: self.plan.method_name.clone(),
            dt_s: self.plan.dt_s,
            duration_s: settings.duration_s,
            sample_every: settings.sample_every,
            field_every: settings.field_every,
            dense_from_s: settings.dense_from_s,
            field_stride: settings.field_stride,
            probes,
            damping: self.scenario.damping,
            feed_force_n: self.scenario.feed_force_n,
        }
    }

    /// The contact model of a contact case at the plan's step (`None` for a prescribed force).
    pub fn contact_model(&self) -> Result<Option<ContactModel>, CaseError> {
        match &self.forcing {
            CaseForcing::Contact(c) => self.contact_model_of(c).map(Some),
            CaseForcing::Prescribed(_) => Ok(None),
        }
    }

    fn contact_model_of(&self, c: &ContactSpec) -> Result<ContactModel, CaseError> {
        self.build_contact(c).map_err(|source| CaseError::Contact {
            file: self.scenario.file.clone(),
            source,
        })
    }

    /// The contact model at the plan's step, knowing the string's bottom element (the
    /// rod-on-rod law derives its stiffness from it).
    fn build_contact(&self, c: &ContactSpec) -> Result<ContactModel, ContactError> {
        match crate::contact::StringEnd::of_model(&self.model) {
            Some(end) => ContactModel::for_string(c, self.plan.dt_s, end),
            None => ContactModel::new(c, self.plan.dt_s),
        }
        .and_then(|m| m.with_blow_timing(self.scenario.blow_timing))
    }

    /// Integrates the case from rest for `spec`, driven as the scenario says: the prescribed
    /// history, or a fresh contact model (per-blow records not kept). The entry point of
    /// studies (sweeps, validation); `run` uses [`Case::execute`] with a contact model it
    /// holds (its stop reason, and the model's last blow after the loop).
    pub fn simulate(
        &self,
        spec: &RunSpec,
        observer: &mut dyn Observer,
        stop: Option<&StopFlag>,
    ) -> Result<RunStats, CaseError> {
        let mut contact = self.contact_model()?;
        if let Some(m) = contact.as_mut() {
            m.set_keep_blows(false);
        }
        self.simulate_with(spec, contact.as_mut(), observer, stop)
            .map_err(|source| CaseError::Solver {
                file: self.scenario.file.clone(),
                source,
            })
    }

    /// Integrates the case with a contact model the caller holds (to read its per-blow figures
    /// afterwards; its figures during the run reach `observer` through
    /// [`Observer::contact`]). A contact case given no model gets a fresh one; a prescribed case
    /// ignores `contact`: the forcing is always the scenario's.
    pub fn simulate_with(
        &self,
        spec: &RunSpec,
        contact: Option<&mut ContactModel>,
        observer: &mut dyn Observer,
        stop: Option<&StopFlag>,
    ) -> Result<RunStats, SolverError> {
        self.execute(spec, contact, observer, stop).into_result()
    }

    /// Runs the case as an executor: builds the [`Simulation`] for the scenario's forcing
    /// (as [`Case::simulate_with`]), runs it to the end or to a stop request and returns its
    /// [`StopReason`] with the statistics it kept, also after a failure.
    /// `integration.method = "exact"` runs the exact integrator instead
    /// ([`crate::solver::exact`]), which keeps no statistics after a failure: then they hold the
    /// failure's step and time alone.
    pub fn execute(
        &self,
        spec: &RunSpec,
        contact: Option<&mut ContactModel>,
        observer: &mut dyn Observer,
        stop: Option<&StopFlag>,
    ) -> Execution {
        let model = &self.model;
        let failed = |e: SolverError| {
            let (t_end_s, steps) = e.when().unwrap_or((0.0, 0));
            Execution {
                reason: Err(e),
                stats: RunStats {
                    steps,
                    dofs: model.dof_count(),
                    t_end_s,
                    ..RunStats::default()
                },
            }
        };
        if self.scenario.integration.method == MethodChoice::Exact {
            return match self.simulate_exact(spec, observer, stop) {
                Ok(stats) if stats.interrupted => Execution {
                    reason: Ok(StopReason::Interrupted),
                    stats,
                },
                Ok(stats) => Execution {
                    reason: Ok(StopReason::Finished),
                    stats,
                },
                Err(e) => failed(e),
            };
        }
        let run = |forcing: Forcing<'_>, observer: &mut dyn Observer, starts: Option<Vec<f64>>| {
            let opts = EngineOptions::default();
            match Simulation::new(model, spec, None, forcing, observer, &opts) {
                Ok(mut sim) => {
                    if let Some(starts) = starts {
                        sim.set_blow_starts(&starts);
                    }
                    let reason = sim.run(observer, stop);
                    Execution {
                        reason,
                        stats: sim.stats().clone(),
                    }
                }
                Err(e) => failed(e),
            }
        };
        match (&self.forcing, contact) {
            (CaseForcing::Prescribed(e), _) => {
                // `[blow_timing]`: the jittered train of the pulse, scheduled before the loop
                let train = self
                    .scenario
                    .blow_timing
                    .map(|j| crate::excitation::jitter::JitteredTrain::new(j, e, spec.duration_s))
                    .transpose();
                let train = match train {
                    Ok(t) => t,
                    Err(message) => {
                        return failed(SolverError::BottomLoad {
                            time_s: 0.0,
                            step: 0,
                            message,
                        })
                    }
                };
                let force = |t: f64| train.as_ref().map_or_else(|| e.force(t), |j| j.force(t));
                let starts = train
                    .as_ref()
                    .map(|j| j.blows().iter().map(|b| b.time_s).collect());
                run(Forcing::Prescribed(&force), observer, starts)
            }
            (CaseForcing::Contact(_), Some(m)) => run(Forcing::Contact(m), observer, None),
            (CaseForcing::Contact(c), None) => match self.build_contact(c) {
                Ok(mut m) => {
                    m.set_keep_blows(false);
                    run(Forcing::Contact(&mut m), observer, None)
                }
                Err(e) => failed(SolverError::BottomLoad {
                    time_s: 0.0,
                    step: 0,
                    message: e.to_string(),
                }),
            },
        }
    }

    /// `integration.method = "exact"`: the prescribed history integrated exactly in time
    /// ([`crate::solver::exact`]); a contact case is refused.
    fn simulate_exact(
        &self,
        spec: &RunSpec,
        observer: &mut dyn Observer,
        stop: Option<&StopFlag>,
    ) -> Result<RunStats, SolverError> {
        match &self.forcing {
            CaseForcing::Prescribed(e) => crate::solver::exact::simulate_exact(
                &self.model,
                spec,
                e.as_piecewise_polynomial(),
                observer,
                stop,
            ),
            CaseForcing::Contact(_) => Err(SolverError::ExactUnsupported {
                what: "a [contact] model (the force depends on the motion)".into(),
                allowed: "a prescribed [excitation] history".into(),
            }),
        }
    }
}
