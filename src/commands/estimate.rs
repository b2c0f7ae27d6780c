//! The up-front estimate of a run (issue 15 items 2 and 7, issue 19 item 2): steps, blows, wall
//! time, memory and output size, printed by `check` and `run` before any work; hard limits
//! (counts that would loop or allocate without end) refuse always, soft limits (an hour of
//! wall time, memory, file size) refuse unless `--yes`.
//!
//! Implements no equation of the paper. The counts are exact (`steps = ceil(duration / dt)`,
//! `blows = duration / T`, the mesh of the plan); the costs are models fitted to this
//! machine's measurements (BENCHMARKS.md, issue 15), good to a factor of about 2-3:
//!
//! * loop: `steps x DOF x` [`NS_PER_DOF_STEP_MODAL`] (measured 6.8-9.5 ns at 1476-3150 DOF) or
//!   [`NS_PER_DOF_STEP_PHYSICAL`];
//! * setup of the modal formulation: `DOF x rows x` [`MODAL_SETUP_S_PER_VALUE_CLOSED_FORM`]
//!   for a uniform string (closed-form modes), `DOF² x` [`MODAL_SETUP_S_PER_DOF2`] otherwise
//!   (Sturm bisection and twisted factorisation);
//! * memory: `30 MB + 10 kB x DOF` (modal: the kept rows and jump tables; measured 37 MB
//!   for the main job's 3149 DOFs), `30 MB + 2 kB x DOF` (physical);
//! * output: the uncompressed JSON of every message (the file is zstd-compressed, typically
//!   3-10x smaller; this is the bound).

use crate::discretisation::Plan;
use crate::model::{Damping, TopBoundary};
use crate::scenario::Scenario;

use super::CommandError;

/// Loop cost per DOF and step, modal formulation stepping every step (a contact model), ns
/// (measured 3.2 ns on the modal step bench, `BENCHMARKS.md`; rounded up).
pub const NS_PER_DOF_STEP_MODAL: f64 = 4.0;
/// Loop cost per DOF and step, modal formulation with exact jumps over force-free time (a
/// prescribed pulse), ns: measured 0.71 ns on the paper's main job (output reconstruction
/// included, idle machine), rounded up.
pub const NS_PER_DOF_STEP_MODAL_JUMPS: f64 = 1.0;
/// Setup of the modal basis per DOF², s: the pencil's O(n²) Sturm bisection and inverse
/// iteration, measured 0.66 s CPU for 3149 DOFs (6.7e-8 s), rounded up.
pub const MODAL_SETUP_S_PER_DOF2: f64 = 1e-7;
/// Setup of the closed-form basis of a uniform string per kept value (`rows x DOF`), s:
/// measured 0.11-0.16 s wall for the main job's 3149 DOFs x 906 rows (4e-8 s, setup display
/// included), rounded up.
pub const MODAL_SETUP_S_PER_VALUE_CLOSED_FORM: f64 = 5e-8;
/// Loop cost per DOF and step, physical formulation (banded solves), ns.
pub const NS_PER_DOF_STEP_PHYSICAL: f64 = 30.0;
/// `--exact-envelope` on a uniform string in modal coordinates (every step reconstructed by the
/// field transform, two states per transform), per DOF and step, ns: measured 465.5 s CPU for
/// the main job's 1.78e6 steps x 3149 DOFs (83 ns; BENCHMARKS.md), rounded up.
pub const NS_PER_DOF_STEP_EXACT_ENVELOPE_TRANSFORM: f64 = 90.0;
/// `--exact-envelope` on other modal runs: one row product per field node and step, ns per
/// node, DOF and step (a dot product's cost, rounded up).
pub const NS_PER_NODE_DOF_STEP_EXACT_ENVELOPE_ROWS: f64 = 1.0;
/// Most blows (impacts) in one run: 20 Hz for 5.8 days. Above it the per-blow bookkeeping
/// alone would fill the log.
pub const MAX_BLOWS: f64 = 1e7;
/// Above this estimated wall time `run` refuses without `--yes`, s.
pub const YES_WALL_S: f64 = 3600.0;
/// Above this estimated peak memory `run` refuses without `--yes`, bytes.
pub const YES_MEMORY_BYTES: f64 = 8e9;
/// Above this estimated output size (uncompressed bound) `run` refuses without `--yes`, bytes.
pub const YES_OUTPUT_BYTES: f64 = 20e9;

/// What a run will cost, before it starts.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Time steps.
    pub steps: f64,
    /// Degrees of freedom of the string (nodes).
    pub dofs: f64,
    /// Elements of the mesh.
    pub elements: f64,
    /// Blows (impact periods) in the run; 0 for a one-shot excitation.
    pub blows: f64,
    /// Whether the modal formulation is used (constant modal damping).
    pub modal: bool,
    /// Setup wall time, s.
    pub setup_s: f64,
    /// Loop wall time, s.
    pub loop_s: f64,
    /// Peak memory, bytes.
    pub memory_bytes: f64,
    /// Output size bound (uncompressed message bytes), bytes.
    pub output_bytes: f64,
}

/// Elements of the plan's mesh, without building it.
pub fn plan_elements(s: &Scenario, plan: &Plan) -> f64 {
    crate::model::Mesh::section_counts(&s.string, plan.resolution)
        .iter()
        .map(|&n| n as f64)
        .sum()
}

impl Estimate {
    /// The estimate with `--exact-envelope` (`src/solver/envelope.rs`): every step is
    /// reconstructed, by the field transform on a uniform modal string, by row products at the
    /// field nodes on other modal runs; the physical loop steps every step anyway.
    pub fn with_exact_envelope(mut self, s: &Scenario) -> Self {
        if !self.modal {
            return self;
        }
        let closed_form = s.string.sections().len() == 1
            && matches!(s.top, TopBoundary::Free | TopBoundary::Fixed);
        let points = self.dofs.min(super::run::MAX_FIELD_POINTS as f64);
        let ns = if closed_form {
            NS_PER_DOF_STEP_EXACT_ENVELOPE_TRANSFORM
        } else {
            NS_PER_DOF_STEP_MODAL + NS_PER_NODE_DOF_STEP_EXACT_ENVELOPE_ROWS * points
        };
        self.loop_s = self.steps * self.dofs * ns * 1e-9;
        self
    }
}

/// The estimate of `run` for a scenario, its plan and the duration.
pub fn estimate(s: &Scenario, plan: &Plan, duration_s: f64) -> Estimate {
    let elements = plan_elements(s, plan);
    let dofs = elements + 1.0;
    let steps = (duration_s / plan.dt_s).ceil();
    let period = match &s.contact {
        Some(c) => Some(c.period_s),
        None => s.excitation.period_s(),
    };
    let blows = period.map_or(0.0, |t| (duration_s / t).ceil());
    let modal = matches!(s.damping, Damping::Modal { .. });
    // One section and a free or fixed top: the closed-form basis (`crate::modal::pencil`).
    let closed_form =
        s.string.sections().len() == 1 && matches!(s.top, TopBoundary::Free | TopBoundary::Fixed);
    let rows = 2.0 + 2.0 * 4.0 + 2.0 * dofs.min(super::run::MAX_FIELD_POINTS as f64);
    let (setup_s, loop_ns, memory_bytes) = if modal {
        (
            if closed_form {
                MODAL_SETUP_S_PER_VALUE_CLOSED_FORM * dofs * rows
            } else {
                MODAL_SETUP_S_PER_DOF2 * dofs * dofs
            },
            if s.contact.is_some() {
                NS_PER_DOF_STEP_MODAL
            } else {
                NS_PER_DOF_STEP_MODAL_JUMPS
            },
            // the rows the output needs (probes, bottom, field nodes), ~8 kB per DOF measured
            30e6 + 1e4 * dofs,
        )
    } else {
        (
            0.1 + 1e-6 * dofs,
            NS_PER_DOF_STEP_PHYSICAL,
            30e6 + 2e3 * dofs,
        )
    };
    let loop_s = steps * dofs * loop_ns * 1e-9;
    let sample_rate = s
        .output
        .sample_rate_hz
        .unwrap_or(super::run::DEFAULT_SAMPLE_RATE_HZ);
    let field_rate = s
        .output
        .field_rate_hz
        .unwrap_or(super::run::DEFAULT_FIELD_RATE_HZ);
    let samples = (duration_s * sample_rate).min(steps) + 1.0;
    let fields = (duration_s * field_rate).min(steps) + 1.0;
    let probes = if s.output.probes.is_empty() {
        4.0
    } else {
        s.output.probes.len() as f64
    };
    let points = dofs.min(super::run::MAX_FIELD_POINTS as f64);
    // about 25 characters per number in the JSON; /energy, /force, /rigid and the /probes
    // keys about 600 bytes per sample; /scene about 60 bytes per point; /contact 400 bytes.
    let per_sample = 600.0 + 4.0 * 25.0 * probes + if s.contact.is_some() { 400.0 } else { 0.0 };
    let per_field = 200.0 + 4.0 * 25.0 * points + 60.0 * points;
    let per_blow = 120.0;
    let output_bytes = samples * per_sample + fields * per_field + blows * per_blow;
    Estimate {
        steps,
        dofs,
        elements,
        blows,
        modal,
        setup_s,
        loop_s,
        memory_bytes,
        output_bytes,
    }
}

fn human_bytes(b: f64) -> String {
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.0} kB", (b / 1e3).max(1.0))
    }
}

fn human_seconds(t: f64) -> String {
    if t >= 86_400.0 {
        format!("{:.1} days", t / 86_400.0)
    } else if t >= 3600.0 {
        format!("{:.1} h", t / 3600.0)
    } else if t >= 60.0 {
        format!("{:.1} min", t / 60.0)
    } else {
        format!("{t:.1} s")
    }
}

impl Estimate {
    /// One line: `estimate: 1.8e6 steps x 3150 DOF (modal), 200 blows; wall ~ 45 s (setup
    /// 26 s, loop 19 s); memory ~ 830 MB; output <= 40 MB`.
    pub fn line(&self, duration_s: f64) -> String {
        format!(
            "estimate for {duration_s} s simulated: {:.3e} steps x {:.0} DOF ({} formulation), {:.0} blows; wall time ~ {} (setup {}, loop {}); peak memory ~ {}; output <= {} (uncompressed bound)",
            self.steps,
            self.dofs,
            if self.modal { "modal" } else { "physical" },
            self.blows,
            human_seconds(self.setup_s + self.loop_s),
            human_seconds(self.setup_s),
            human_seconds(self.loop_s),
            human_bytes(self.memory_bytes),
            human_bytes(self.output_bytes)
        )
    }

    /// Hard limits (always) and soft limits (unless `yes`): the refusal names the estimate.
    pub fn check(&self, duration_s: f64, yes: bool) -> Result<(), CommandError> {
        let usage = |flag: &str, value: String, allowed: String| CommandError::Usage {
            flag: flag.into(),
            value,
            allowed,
        };
        if self.blows > MAX_BLOWS {
            return Err(usage(
                "--duration",
                format!("{duration_s}"),
                format!(
                    "gives {:.3e} blows (impact periods), more than {MAX_BLOWS:e}; shorten the run or check the period",
                    self.blows
                ),
            ));
        }
        if yes {
            return Ok(());
        }
        let wall = self.setup_s + self.loop_s;
        let over = if wall > YES_WALL_S {
            Some(format!(
                "the estimated wall time {} is above {}",
                human_seconds(wall),
                human_seconds(YES_WALL_S)
            ))
        } else if self.memory_bytes > YES_MEMORY_BYTES {
            Some(format!(
                "the estimated peak memory {} is above {}",
                human_bytes(self.memory_bytes),
                human_bytes(YES_MEMORY_BYTES)
            ))
        } else if self.output_bytes > YES_OUTPUT_BYTES {
            Some(format!(
                "the estimated output {} is above {}",
                human_bytes(self.output_bytes),
                human_bytes(YES_OUTPUT_BYTES)
            ))
        } else {
            None
        };
        match over {
            Some(why) => Err(usage(
                "--yes",
                "(not given)".into(),
                format!("{why} ({}); add --yes to run anyway", self.line(duration_s)),
            )),
            None => Ok(()),
        }
    }
}

/// Most candidate lengths `resonance` may enumerate (before removing the non-coprime pairs;
/// about 61 % of them are kept, so this allows the listed maximum of 100,000 rows).
pub const MAX_RESONANCE_CANDIDATES: f64 = 2e6;

/// Checks `resonance --max-length` before the enumeration: the candidates
/// `sum_{n <= N} floor(2 l_max n f0 / a)` of Eq. 27 (`l = i a / (2 n f0)`) must stay below
/// [`MAX_RESONANCE_CANDIDATES`]. Other problems are left to the command.
pub fn check_resonance(
    s: &Scenario,
    max_length_m: Option<f64>,
    harmonics: usize,
) -> Result<(), CommandError> {
    let (Some(rod), Some(period)) = (s.string.as_uniform(), s.excitation.period_s()) else {
        return Ok(());
    };
    let max_l = max_length_m.unwrap_or(s.string.length_m());
    if !(max_l.is_finite() && max_l > 0.0 && (1..=100_000).contains(&harmonics)) {
        return Ok(());
    }
    let x = 2.0 * max_l / (period * rod.wave_speed_m_s());
    let n = harmonics as f64;
    let candidates = x * n * (n + 1.0) / 2.0;
    if candidates > MAX_RESONANCE_CANDIDATES {
        return Err(CommandError::Usage {
            flag: "--max-length".into(),
            value: format!("{max_l}"),
            allowed: format!(
                "gives about {candidates:.3e} candidate lengths with n <= {harmonics}, more than {MAX_RESONANCE_CANDIDATES:e}; lower --max-length or --harmonics"
            ),
        });
    }
    Ok(())
}

/// Fewest steps per half period of the stiffest contact (as `check` reports it).
pub const CONTACT_STEPS_PER_HALF_PERIOD: f64 = 50.0;

/// The contact model's step check (issue 15, item 3): a step that resolves the stiffest
/// contact with fewer than [`CONTACT_STEPS_PER_HALF_PERIOD`] steps per half period is refused
/// unless `allow` (`--allow-unresolved`); then the warning text is returned for stderr. An
/// unresolved stiff contact creates energy (1e15 N/m at the default step gave 630 J to the
/// string from a 192 J piston).
pub fn check_contact(
    s: &Scenario,
    plan: &Plan,
    allow: bool,
) -> Result<Option<String>, CommandError> {
    let Some(c) = &s.contact else {
        return Ok(None);
    };
    let Ok(m) = crate::contact::ContactModel::new(c, plan.dt_s) else {
        return Ok(None); // reported by the run with its own message
    };
    let Some(dt_max) = m.suggested_max_dt_s() else {
        return Ok(None);
    };
    if plan.dt_s <= dt_max {
        return Ok(None);
    }
    let steps = CONTACT_STEPS_PER_HALF_PERIOD * dt_max / plan.dt_s;
    let text = format!(
        "dt = {:e} s resolves the stiffest contact with {steps:.3} steps per half period (at least {CONTACT_STEPS_PER_HALF_PERIOD} needed: dt <= {dt_max:e} s); an unresolved contact creates or destroys energy",
        plan.dt_s
    );
    if allow {
        Ok(Some(text))
    } else {
        Err(CommandError::Usage {
            flag: "integration.dt_s".into(),
            value: format!("{:e}", plan.dt_s),
            allowed: format!("{text}; set integration.dt_s <= {dt_max:e} or --dt, or --allow-unresolved to run anyway"),
        })
    }
}
