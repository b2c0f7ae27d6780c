//! The coupled piston-bit-rock model: a [`BottomLoad`] solved with every string step.
//!
//! Unknowns of a step: the three compressive contact forces `F = (F_a, F_bs, F_b)` (piston on
//! bit, bit on string, rock on bit), all `>= 0`. Every position at `t_{n+1}` is affine in them
//! (bodies: `super::body`; string: `u_s = u0 + gu F_string`, `F_string = -F_bs`), and every
//! law is piecewise linear, so the step is an exact piecewise-linear complementarity problem.
//! It is solved by a semismooth Newton (active-set) iteration started from the previous step's
//! branches, which terminates when the branches repeat; if it does not within a few
//! iterations, all 12 branch combinations are tried (the laws are monotone and the
//! flexibilities positive definite, so exactly one is consistent).

use super::body::{Body, EndResponse};
use super::rock::{Rock, RockPiece};
use super::spec::{ContactLaw, ContactSpec};
use super::ContactError;
use crate::excitation::jitter::{Blow, BlowSchedule, JitterSpec};
use crate::solver::BottomLoad;

/// One of the three interfaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interface {
    /// Piston on bit (force `F_a`).
    PistonBit,
    /// Bit on the string's bottom end.
    BitString,
    /// Bit on rock (force `F_b`).
    BitRock,
}

impl Interface {
    /// Short name for logs.
    pub fn name(&self) -> &'static str {
        match self {
            Interface::PistonBit => "piston-bit",
            Interface::BitString => "bit-string",
            Interface::BitRock => "bit-rock",
        }
    }
}

/// A contact opening or closing, at the end of the step where it happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactEvent {
    /// Time, s.
    pub t_s: f64,
    /// Which interface.
    pub interface: Interface,
    /// `true` = closed (came into contact), `false` = opened.
    pub closed: bool,
}

/// The state of the model at the end of a step (what `/contact` records).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactState {
    /// Time, s.
    pub t_s: f64,
    /// Piston-on-bit force `F_a`, N (compression positive).
    pub piston_bit_force_n: f64,
    /// Rock-on-bit force `F_b`, N (compression positive).
    pub rock_force_n: f64,
    /// Bit-on-string compressive force, N.
    pub bit_string_force_n: f64,
    /// Force on the string's bottom node along +x, N (`= -bit_string_force_n`).
    pub force_on_string_n: f64,
    /// Displacement of the piston's bottom face along +x, m.
    pub piston_u_m: f64,
    /// Velocity of the piston's bottom face along +x, m/s.
    pub piston_v_m_s: f64,
    /// Displacement of the bit's top face along +x, m.
    pub bit_u_m: f64,
    /// Velocity of the bit's top face along +x, m/s.
    pub bit_v_m_s: f64,
    /// Bit bottom below the hole bottom of this blow, m (negative: stand-off).
    pub penetration_m: f64,
    /// Permanent depth drilled since the start, m.
    pub depth_drilled_m: f64,
    /// Kinetic plus strain energy of piston and bit plus recoverable contact and rock
    /// energy, J.
    pub stored_energy_j: f64,
    /// Index of the current blow (1-based).
    pub blow: u64,
}

/// Figures of one blow, from its launch to the next launch (or the end of the run).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BlowSummary {
    /// 1-based index.
    pub index: u64,
    /// Launch time, s.
    pub start_s: f64,
    /// End time, s.
    pub end_s: f64,
    /// Kinetic energy of the piston at launch, J.
    pub piston_energy_j: f64,
    /// Net work done on the rock in this blow, J (dissipated plus still stored).
    pub rock_energy_j: f64,
    /// Net work done on the string in this blow, J.
    pub string_energy_j: f64,
    /// Kinetic plus strain energy of the piston at the end of the blow (removed by the return
    /// stroke), J.
    pub rebound_energy_j: f64,
    /// Permanent penetration of this blow, m.
    pub penetration_m: f64,
    /// Depth drilled at the end of the blow, m.
    pub depth_m: f64,
    /// Largest compressive bit-string force, N.
    pub peak_string_force_n: f64,
    /// Largest rock force, N.
    pub peak_rock_force_n: f64,
    /// Largest piston-bit force, N.
    pub peak_piston_bit_force_n: f64,
    /// Impulse of the force on the string, N s (along +x; negative = upwards).
    pub string_impulse_n_s: f64,
    /// Closings per interface in this blow (piston-bit, bit-string or striker-string,
    /// bit-rock).
    pub closings: [u64; 3],
}

/// Counters of the model.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ContactStats {
    /// Steps solved.
    pub steps: u64,
    /// Open/close transitions per interface (piston-bit, bit-string, bit-rock).
    pub transitions: [u64; 3],
    /// Active-set (Newton) iterations in total.
    pub iterations: u64,
    /// Steps that needed the exhaustive branch search.
    pub fallbacks: u64,
    /// Launches while the piston was still in contact with the bit (energy not conserved at
    /// those instants).
    pub launches_in_contact: u64,
    /// Blows in which an interface closed more than [`MAX_CLOSINGS_PER_BLOW`] times (it
    /// chattered), per interface.
    pub chattering_blows: [u64; 3],
}

/// Closings of one interface within one blow above which the blow counts as chattering: a
/// resolved impact closes an interface once (twice for a bit that is struck, rebounds from the
/// rock and meets the string); more is contact chatter.
pub const MAX_CLOSINGS_PER_BLOW: u64 = 4;

/// What the model hands to observers at a sample: the solver's loop builds it from the model
/// ([`ContactModel::record`]) at its sample cadence, passes it to
/// `crate::solver::Observer::contact` just before the sample, and then clears the model's
/// buffers ([`ContactModel::clear_record`]).
#[derive(Debug, Clone, Copy)]
pub struct ContactRecord<'a> {
    /// State at the end of the last step.
    pub state: ContactState,
    /// The train's energy ledger at the end of the last step.
    pub ledger: ContactLedger,
    /// Openings and closings since the last record (recorded only with
    /// [`ContactModel::set_record_events`]).
    pub events: &'a [ContactEvent],
    /// Blows finished since the last record (recorded only with
    /// [`ContactModel::set_record_events`]).
    pub blows: &'a [BlowSummary],
    /// Warnings since the last record (chatter; always recorded, once per interface).
    pub warnings: &'a [String],
}

/// Energy ledger (trapezoidal work of the contact forces, consistent with Newmark).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactLedger {
    /// Kinetic energy given to the piston by the launches, J.
    pub launched_j: f64,
    /// Energy removed by the return strokes (piston energy at each reset), J.
    pub removed_j: f64,
    /// Work done on the string's bottom node, J.
    pub string_work_j: f64,
    /// Work done on the rock, J.
    pub rock_work_j: f64,
    /// Work done on the two penalty contacts (potential plus damping), J.
    pub contact_work_j: f64,
    /// Kinetic plus strain energy of the piston and the bit (or the striker) now, J.
    pub bodies_j: f64,
    /// Energy stored in the penalty springs now, `sum k delta² / 2`, J.
    pub springs_j: f64,
    /// Recoverable energy of the rock now, J.
    pub rock_stored_j: f64,
    /// Whether the string's load acts back on the train (`false` with the paper's one-way net
    /// force: the work on the string then comes from outside the train).
    pub two_way: bool,
}

impl ContactLedger {
    /// Residual of the train's own balance, J: what the bodies hold plus the work they did on
    /// the contacts, the rock and the string plus what the return strokes removed, minus what
    /// the launches gave. Zero to round-off: average acceleration makes each body's energy
    /// change equal the trapezoidal work of its end forces.
    pub fn train_residual_j(&self) -> f64 {
        let string = if self.two_way {
            self.string_work_j
        } else {
            0.0
        };
        self.bodies_j + self.contact_work_j + self.rock_work_j + string + self.removed_j
            - self.launched_j
    }

    /// The total ledger of the run with the string's own energies (from `/energy`).
    pub fn total(&self, string: &StringEnergy) -> TotalLedger {
        // work on the string from anything but the contact (feed force, gravity)
        let other = string.work_j - self.string_work_j;
        let from_outside = if self.two_way {
            0.0
        } else {
            self.string_work_j
        };
        let work_in_j = self.launched_j + other + from_outside;
        let stored_j = string.kinetic_j
            + string.strain_j
            + self.bodies_j
            + self.springs_j
            + self.rock_stored_j;
        let dissipated_j = string.dissipated_j
            + (self.rock_work_j - self.rock_stored_j)
            + (self.contact_work_j - self.springs_j);
        TotalLedger {
            work_in_j,
            stored_j,
            removed_j: self.removed_j,
            dissipated_j,
            rock_dissipated_j: self.rock_work_j - self.rock_stored_j,
            contact_dissipated_j: self.contact_work_j - self.springs_j,
            residual_j: stored_j + self.removed_j + dissipated_j - work_in_j,
        }
    }
}

/// The string's energies at a sample (the solver's `/energy` figures), J.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StringEnergy {
    /// Kinetic energy (relative plus rigid), J.
    pub kinetic_j: f64,
    /// Strain energy, J.
    pub strain_j: f64,
    /// Dissipated by the string's damping, J.
    pub dissipated_j: f64,
    /// External work on the string (the contact force and any constant force), J.
    pub work_j: f64,
}

/// The energy ledger of a contact run: string + piston + bit + rock + contacts.
///
/// `residual = stored + removed + dissipated - work_in`, with `work_in` the launches' kinetic
/// energy plus any other work on the string (feed force; the one-way net force), `stored` the
/// kinetic and strain energy of string and bodies plus the springs' and the rock's
/// recoverable energy, `removed` what the return strokes took, `dissipated` the string's
/// damping, the rock's permanent work and the contacts' damping and switching losses.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TotalLedger {
    /// Energy put in, J.
    pub work_in_j: f64,
    /// Energy stored now, J.
    pub stored_j: f64,
    /// Energy removed by the return strokes, J.
    pub removed_j: f64,
    /// Energy dissipated (string, rock, contacts), J.
    pub dissipated_j: f64,
    /// Of which in the rock, J.
    pub rock_dissipated_j: f64,
    /// Of which in the contacts (damping and switching within a step), J.
    pub contact_dissipated_j: f64,
    /// The residual, J.
    pub residual_j: f64,
}

impl TotalLedger {
    /// `|residual| / work_in` (0 before any work).
    pub fn relative_residual(&self) -> f64 {
        if self.work_in_j.abs() > 0.0 {
            self.residual_j.abs() / self.work_in_j.abs()
        } else {
            0.0
        }
    }
    /// One line for the run summary and the log.
    pub fn line(&self) -> String {
        format!(
            "total energy ledger (string + piston + bit + rock + contacts): work in {:.6e} J, stored {:.6e} J, removed by return strokes {:.6e} J, dissipated {:.6e} J (rock {:.4e} J, contacts {:.4e} J), residual {:.3e} J = {:.2e} of the work in",
            self.work_in_j,
            self.stored_j,
            self.removed_j,
            self.dissipated_j,
            self.rock_dissipated_j,
            self.contact_dissipated_j,
            self.residual_j,
            self.relative_residual()
        )
    }
}

/// Branches of one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Pieces {
    pb: bool,
    bs: bool,
    rock: RockPiece,
}

/// An affine function `c + g . F` of the three forces.
#[derive(Debug, Clone, Copy, Default)]
struct Affine {
    c: f64,
    g: [f64; 3],
}

impl Affine {
    fn at(&self, f: &[f64; 3]) -> f64 {
        self.c + self.g[0] * f[0] + self.g[1] * f[1] + self.g[2] * f[2]
    }
    fn combine(a: f64, x: &Affine, b: f64, y: &Affine) -> Affine {
        Affine {
            c: a * x.c + b * y.c,
            g: [
                a * x.g[0] + b * y.g[0],
                a * x.g[1] + b * y.g[1],
                a * x.g[2] + b * y.g[2],
            ],
        }
    }
}

/// The string's bottom end as the contact law sees it: the axial stiffness and length of the
/// string's last element (for the rod-on-rod law) and its impedance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StringEnd {
    /// `E A` of the last element, N.
    pub axial_stiffness_n: f64,
    /// Length of the last element, m.
    pub element_m: f64,
    /// `Z = sqrt(E A rho A)` of the last element, N s/m.
    pub impedance_n_s_m: f64,
}

impl StringEnd {
    /// The bottom element of an FE model of the string.
    pub fn of_model(model: &crate::model::FeModel) -> Option<Self> {
        let e = model.mesh().elements().last()?;
        Some(Self {
            axial_stiffness_n: e.axial_stiffness_n,
            element_m: e.length_m,
            impedance_n_s_m: (e.axial_stiffness_n * e.mass_per_length_kg_m).sqrt(),
        })
    }
}

/// The piston-bit-rock model (or the striker) coupled to the string's bottom node.
#[derive(Debug)]
pub struct ContactModel {
    spec: ContactSpec,
    /// The piston-bit law with its stiffness resolved.
    piston_bit: ContactLaw,
    /// The law of the contact that loads the string (bit-string or striker-string) with its
    /// stiffness resolved (`None` with the paper's net force).
    bit_string: Option<ContactLaw>,
    /// The piston strikes the string directly: `bit` is the striker, `piston` and the rock
    /// are idle.
    striker: bool,
    dt: f64,
    piston: Body,
    bit: Body,
    rock: Rock,
    /// Forces at the current step `(F_a, F_bs, F_b)`.
    f: [f64; 3],
    pieces: Pieces,
    /// Closures and positions at the current step (for the ledger).
    d_pb: f64,
    d_bs: f64,
    w: f64,
    u_s: f64,
    t: f64,
    started: bool,
    blow: BlowSummary,
    next_launch_s: f64,
    /// `[blow_timing]`: the schedule and its next blow (`None`: every `period_s`).
    timing: Option<(BlowSchedule, Blow)>,
    /// The schedule has some variability (not all of its settings zero: launches off the grid).
    timing_varies: bool,
    ledger: ContactLedger,
    stats: ContactStats,
    /// Events, blows and warnings since the last record ([`ContactRecord`]).
    events: Vec<ContactEvent>,
    new_blows: Vec<BlowSummary>,
    warnings: Vec<String>,
    /// Whether to record events and blows for the observers.
    record_events: bool,
    finished: Vec<BlowSummary>,
    keep_blows: bool,
    /// The string's force before the last [`ContactModel::step_train`] (its work is booked by
    /// [`ContactModel::string_stepped`]).
    f_s_pending: f64,
}

/// The affine responses of one step (see the module doc).
struct StepAffine {
    d_pb: Affine,
    dv_pb: Affine,
    d_bs: Affine,
    dv_bs: Affine,
    /// Bit bottom.
    w: Affine,
    /// String bottom.
    u_s: Affine,
}

fn contact_force(law: &ContactLaw, d: f64, dd: f64) -> f64 {
    if d > 0.0 {
        (law.stiffness_n_m * d + law.damping_n_s_m * dd).max(0.0)
    } else {
        0.0
    }
}

/// Solves the 3x3 system `a x = b` by Gaussian elimination with partial pivoting.
#[allow(clippy::needless_range_loop)] // small dense index arithmetic
fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> Option<[f64; 3]> {
    for col in 0..3 {
        let p = (col..3).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[p][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, p);
        b.swap(col, p);
        for r in col + 1..3 {
            let m = a[r][col] / a[col][col];
            for c in col..3 {
                a[r][c] -= m * a[col][c];
            }
            b[r] -= m * b[col];
        }
    }
    let mut x = [0.0; 3];
    for r in (0..3).rev() {
        let mut s = b[r];
        for c in r + 1..3 {
            s -= a[r][c] * x[c];
        }
        x[r] = s / a[r][r];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// A law with its stiffness resolved: the derived rod-on-rod stiffness where `derived`.
fn resolve(law: &ContactLaw, a: Option<(f64, f64)>, b: Option<(f64, f64)>) -> Option<ContactLaw> {
    if !law.derived {
        return Some(*law);
    }
    let ((ea1, h1), (ea2, h2)) = (a?, b?);
    Some(ContactLaw {
        stiffness_n_m: super::spec::rod_on_rod_stiffness_n_m(ea1, h1, ea2, h2),
        derived: false,
        ..*law
    })
}

impl ContactModel {
    /// Builds the model for a string integrated with time step `dt_s` (validates `spec`).
    /// A derived (rod-on-rod) law against the string needs the string's end: use
    /// [`ContactModel::for_string`].
    pub fn new(spec: &ContactSpec, dt_s: f64) -> Result<Self, ContactError> {
        Self::build(spec, dt_s, None)
    }

    /// [`ContactModel::new`] knowing the string's bottom element (for the derived law).
    pub fn for_string(spec: &ContactSpec, dt_s: f64, end: StringEnd) -> Result<Self, ContactError> {
        Self::build(spec, dt_s, Some(end))
    }

    fn build(spec: &ContactSpec, dt_s: f64, end: Option<StringEnd>) -> Result<Self, ContactError> {
        spec.validate()?;
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(ContactError::invalid(
                "integration.dt_s",
                dt_s,
                "must be a finite time step > 0 in seconds",
            ));
        }
        let body = |b, key: &str| {
            Body::new(b, dt_s).ok_or_else(|| {
                ContactError::invalid(key, "(matrix)", "the body's effective matrix is singular")
            })
        };
        let striker = spec.string_load.is_striker();
        let (piston, bit) = if striker {
            // the striker takes the bit's place under the string; the piston idles
            let idle = super::spec::BodySpec::Rigid {
                mass_kg: spec.piston.mass_kg(),
            };
            (
                body(&idle, "contact.piston")?,
                body(&spec.piston, "contact.piston")?,
            )
        } else {
            (
                body(&spec.piston, "contact.piston")?,
                body(&spec.bit, "contact.bit")?,
            )
        };
        let string_side = end.map(|e| (e.axial_stiffness_n, e.element_m));
        let piston_bit = if striker {
            spec.piston_bit
        } else {
            resolve(&spec.piston_bit, piston.element(), bit.element()).ok_or_else(|| {
                ContactError::invalid(
                    "contact.piston_bit.stiffness_n_m",
                    "(derived)",
                    "the derived law needs two rods",
                )
            })?
        };
        let piston_bit = ContactLaw {
            stiffness_n_m: if striker {
                0.0
            } else {
                piston_bit.stiffness_n_m
            },
            derived: false,
            ..piston_bit
        };
        let key = if striker {
            "contact.piston_string.stiffness_n_m"
        } else {
            "contact.bit_string.stiffness_n_m"
        };
        let bit_string = match spec.string_load.contact() {
            None => None,
            Some(l) => Some(resolve(l, bit.element(), string_side).ok_or_else(|| {
                ContactError::invalid(
                    key,
                    "(derived)",
                    "the derived rod-on-rod law needs the string's mesh: build the model with ContactModel::for_string (the run and check do)",
                )
            })?),
        };
        let rock = Rock::new(&spec.rock);
        Ok(Self {
            spec: *spec,
            piston_bit,
            bit_string,
            striker,
            dt: dt_s,
            piston,
            bit,
            rock,
            f: [0.0; 3],
            pieces: Pieces {
                pb: false,
                bs: false,
                rock: RockPiece::Open,
            },
            d_pb: -spec.piston_bit.gap_m,
            d_bs: -spec.string_load.contact().map_or(0.0, |l| l.gap_m),
            w: 0.0,
            u_s: 0.0,
            t: 0.0,
            started: false,
            blow: BlowSummary::default(),
            next_launch_s: 0.0,
            timing: None,
            timing_varies: false,
            ledger: ContactLedger {
                two_way: spec.string_load.contact().is_some(),
                ..Default::default()
            },
            stats: ContactStats::default(),
            events: Vec::new(),
            new_blows: Vec::new(),
            warnings: Vec::new(),
            record_events: false,
            finished: Vec::new(),
            keep_blows: true,
            f_s_pending: 0.0,
        })
    }

    /// The validated parameters.
    pub fn spec(&self) -> &ContactSpec {
        &self.spec
    }
    /// The stiffnesses in use, N/m: piston-bit (0 for the striker) and the contact that loads
    /// the string (`None` with the net force); derived laws resolved.
    pub fn stiffnesses_n_m(&self) -> (f64, Option<f64>) {
        (
            self.piston_bit.stiffness_n_m,
            self.bit_string.as_ref().map(|l| l.stiffness_n_m),
        )
    }
    /// Time step, s.
    pub fn dt_s(&self) -> f64 {
        self.dt
    }
    /// Whether the openings, closings and finished blows are recorded for the observers
    /// ([`ContactRecord::events`], [`ContactRecord::blows`]; default: no).
    pub fn set_record_events(&mut self, record: bool) {
        self.record_events = record;
    }
    /// The figures for the observers: the state and ledger at the end of the last step, and
    /// the events, blows and warnings since the last [`ContactModel::clear_record`].
    pub fn record(&self) -> ContactRecord<'_> {
        let ledger = self.ledger();
        ContactRecord {
            state: self.state_with(ledger.bodies_j + ledger.springs_j + ledger.rock_stored_j),
            ledger,
            events: &self.events,
            blows: &self.new_blows,
            warnings: &self.warnings,
        }
    }
    /// Forgets the events, blows and warnings handed out in the last record (the buffers keep
    /// their capacity: no allocation in the time loop once warm).
    pub fn clear_record(&mut self) {
        self.events.clear();
        self.new_blows.clear();
        self.warnings.clear();
    }
    /// Takes the warnings not yet handed out (at the end of a run).
    pub fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }
    /// Whether finished blows are also kept in [`ContactModel::blows`] (default: yes).
    pub fn set_keep_blows(&mut self, keep: bool) {
        self.keep_blows = keep;
    }
    /// The finished blows (when kept).
    pub fn blows(&self) -> &[BlowSummary] {
        &self.finished
    }
    /// The body that is launched: the piston, or the striker.
    fn launched_body(&self) -> &Body {
        if self.striker {
            &self.bit
        } else {
            &self.piston
        }
    }
    /// The blow in progress (figures so far).
    pub fn current_blow(&self) -> BlowSummary {
        let mut b = self.blow;
        b.end_s = self.t;
        b.rebound_energy_j = self.launched_body().energy_j();
        b.depth_m = self.rock.depth_m();
        b.penetration_m = self.rock.w_p - b.penetration_m;
        b
    }
    /// Counters.
    pub fn stats(&self) -> ContactStats {
        self.stats
    }
    /// Energy ledger of the train (its stored energies as of the last step).
    pub fn ledger(&self) -> ContactLedger {
        let spring = |law: &ContactLaw, d: f64| 0.5 * law.stiffness_n_m * d.max(0.0).powi(2);
        ContactLedger {
            bodies_j: self.piston.energy_j() + self.bit.energy_j(),
            springs_j: spring(&self.piston_bit, self.d_pb)
                + self
                    .bit_string
                    .as_ref()
                    .map_or(0.0, |l| spring(l, self.d_bs)),
            rock_stored_j: self.rock.stored_j(self.f[2]),
            ..self.ledger
        }
    }
    /// Elements of the piston and the bit (1 node = rigid mass); for the striker, the
    /// striker's and 1.
    pub fn body_nodes(&self) -> (usize, usize) {
        if self.striker {
            (self.bit.nodes(), 1)
        } else {
            (self.piston.nodes(), self.bit.nodes())
        }
    }
    /// State at the end of the last step.
    pub fn state(&self) -> ContactState {
        self.state_with(self.stored_energy_j())
    }
    fn state_with(&self, stored_energy_j: f64) -> ContactState {
        let pn = self.piston.nodes() - 1;
        let (pu, pv, bu, bv) = if self.striker {
            (self.bit.u[0], self.bit.v[0], 0.0, 0.0)
        } else {
            (
                self.piston.u[pn],
                self.piston.v[pn],
                self.bit.u[0],
                self.bit.v[0],
            )
        };
        ContactState {
            t_s: self.t,
            piston_bit_force_n: self.f[0],
            rock_force_n: self.f[2],
            bit_string_force_n: self.f[1],
            force_on_string_n: -self.f[1],
            piston_u_m: pu,
            piston_v_m_s: pv,
            bit_u_m: bu,
            bit_v_m_s: bv,
            penetration_m: if self.striker {
                0.0
            } else {
                self.w - self.rock.w_s
            },
            depth_drilled_m: self.rock.depth_m(),
            stored_energy_j,
            blow: self.blow.index,
        }
    }

    /// Kinetic and strain energy of the bodies plus the recoverable energy of the two contact
    /// springs and of the rock, J.
    pub fn stored_energy_j(&self) -> f64 {
        let l = self.ledger();
        l.bodies_j + l.springs_j + l.rock_stored_j
    }

    /// The largest time step that resolves the stiffest penalty contact between rigid bodies
    /// with 50 steps per half period `pi sqrt(mu / k)` (`mu` the reduced mass; a rod counts
    /// with its whole mass, a lower bound of its end's participation). `None` if no pair of
    /// rigid bodies is in contact.
    pub fn suggested_max_dt_s(&self) -> Option<f64> {
        if self.striker {
            return None; // the striker meets the string, a rod
        }
        let rigid = |b: &super::spec::BodySpec| match b {
            super::spec::BodySpec::Rigid { mass_kg } => Some(*mass_kg),
            super::spec::BodySpec::Rod { .. } => None,
        };
        let (mp, mb) = (rigid(&self.spec.piston), rigid(&self.spec.bit));
        let half = |mu: f64, k: f64| std::f64::consts::PI * (mu / k).sqrt() / 50.0;
        let mut best: Option<f64> = None;
        let mut take = |v: f64| best = Some(best.map_or(v, |b: f64| b.min(v)));
        if let (Some(a), Some(b)) = (mp, mb) {
            take(half(a * b / (a + b), self.piston_bit.stiffness_n_m));
        }
        if let Some(b) = mb {
            if let Some(l) = self.bit_string.as_ref() {
                take(half(b, l.stiffness_n_m));
            }
            take(half(b, self.spec.rock.unloading_stiffness_n_m));
        }
        best
    }

    /// The contacts between two rods (the string is one) whose penalty stiffness exceeds
    /// [`super::check::ROD_STIFFNESS_FACTOR`] times the rod-on-rod law's: `(interface, k,
    /// k_rod)`. A penalty spring between the end nodes of two meshes adds a mode of
    /// `omega = sqrt(k / mu)`; the rod-on-rod law puts it at the mesh's own highest
    /// frequencies, and a much stiffer spring rings at frequencies the step does not resolve
    /// (average acceleration does not damp them), and chatters. Needs the string's end for
    /// the bit-string or striker contact.
    pub fn unresolved_rod_contacts(&self, end: Option<StringEnd>) -> Vec<(Interface, f64, f64)> {
        let mut out = Vec::new();
        let factor = super::check::ROD_STIFFNESS_FACTOR;
        let string_side = end.map(|e| (e.axial_stiffness_n, e.element_m));
        let mut test = |iface, k: f64, a: Option<(f64, f64)>, b: Option<(f64, f64)>| {
            if let (Some((ea1, h1)), Some((ea2, h2))) = (a, b) {
                let k_rod = super::spec::rod_on_rod_stiffness_n_m(ea1, h1, ea2, h2);
                if k > factor * k_rod {
                    out.push((iface, k, k_rod));
                }
            }
        };
        if !self.striker {
            test(
                Interface::PistonBit,
                self.piston_bit.stiffness_n_m,
                self.piston.element(),
                self.bit.element(),
            );
        }
        if let Some(l) = self.bit_string.as_ref() {
            test(
                Interface::BitString,
                l.stiffness_n_m,
                self.bit.element(),
                string_side,
            );
        }
        out
    }

    /// Mean velocity of the piston (the striker) (momentum / mass) along +x, m/s.
    pub fn piston_mean_velocity_m_s(&self) -> f64 {
        let b = self.launched_body();
        b.momentum_n_s() / b.mass_kg()
    }

    /// Total momentum of piston and bit (or the striker) along +x, N s.
    pub fn momentum_n_s(&self) -> f64 {
        self.piston.momentum_n_s() + self.bit.momentum_n_s()
    }

    /// Closes the blow in progress (call at the end of a run to get its figures).
    pub fn finish_blow(&mut self) -> BlowSummary {
        let b = self.current_blow();
        self.push_blow(b);
        b
    }

    fn push_blow(&mut self, b: BlowSummary) {
        if b.index == 0 {
            return;
        }
        if self.keep_blows {
            self.finished.push(b);
        }
        if self.record_events {
            self.new_blows.push(b);
        }
    }

    /// The name of interface `i` (0 piston-bit, 1 bit-string or striker-string, 2 bit-rock).
    pub fn interface_name(&self, i: usize) -> &'static str {
        match (i, self.striker) {
            (1, true) => "striker-string",
            (0, _) => Interface::PistonBit.name(),
            (1, _) => Interface::BitString.name(),
            _ => Interface::BitRock.name(),
        }
    }

    /// The model with the blow-timing variability `timing` (`[blow_timing]`,
    /// `docs/physics.md` §3.1; `None`: unchanged, a launch every `period_s`). Blow `k` of the
    /// [`BlowSchedule`] at `f0 = 1 / period_s` (the prescribed train's stream) is launched at
    /// the step nearest its time `t_k`, at the impact velocity times its amplitude `a_k`; a
    /// launch is never before `t = 0` nor less than one step after the previous launch (a
    /// blow whose time comes earlier is launched one step after it). Must be called before
    /// the first step.
    pub fn with_blow_timing(mut self, timing: Option<JitterSpec>) -> Result<Self, ContactError> {
        let Some(spec) = timing else {
            return Ok(self);
        };
        if self.started {
            return Err(ContactError::invalid(
                "blow_timing",
                "(table)",
                "must be set before the first step",
            ));
        }
        let mut schedule =
            BlowSchedule::new(spec, 1.0 / self.spec.period_s).map_err(|(k, v, a)| {
                ContactError::invalid(format!("blow_timing.{k}"), v, format!("must be {a}"))
            })?;
        let first = schedule.next().ok_or_else(|| {
            ContactError::invalid("blow_timing", "(table)", "the schedule has no blow")
        })?;
        self.next_launch_s = first.time_s.max(0.0);
        self.timing = Some((schedule, first));
        self.timing_varies = JitterSpec { seed: 0, ..spec } != JitterSpec::none();
        Ok(self)
    }

    /// Launches the next blow at time `t`: closes the previous blow, removes the piston's
    /// energy (return stroke), gives the rock fresh material, with the paper's net force puts
    /// the bit back at rest on the hole bottom, and places the piston with its bottom face on
    /// the bit's top face (closure `-gap`) moving at the impact velocity. The striker is
    /// placed with its top face on the string's bottom face (closure `-gap`), moving up.
    /// With `[blow_timing]` the velocity is scaled by the blow's amplitude, and nothing
    /// happens before the first blow's time (the call at `t = 0` of a schedule whose first
    /// blow comes later).
    fn launch(&mut self, t: f64) {
        if t < self.next_launch_s - 0.5 * self.dt {
            return;
        }
        if self.blow.index > 0 {
            let b = self.current_blow();
            self.push_blow(b);
        }
        let v =
            self.spec.impact_velocity_m_s * self.timing.as_ref().map_or(1.0, |(_, b)| b.amplitude);
        if self.striker {
            self.launch_striker(v);
        } else {
            self.launch_piston(v);
        }
        let e0 = 0.5 * self.launched_body().mass_kg() * v * v;
        self.ledger.launched_j += e0;
        self.blow = BlowSummary {
            index: self.blow.index + 1,
            start_s: t,
            piston_energy_j: e0,
            // holds the hole bottom at the start until the blow is closed
            penetration_m: self.rock.w_p,
            ..Default::default()
        };
        self.next_launch_s = self.next_launch(t);
    }

    /// Whether the launches follow a `[blow_timing]` schedule with some variability (off the
    /// grid of `period_s`).
    pub fn blow_timing_varies(&self) -> bool {
        self.timing.is_some() && self.timing_varies
    }

    /// With `[blow_timing]`, the start time of the current blow (`None` before the first
    /// launch, and without blow timing: the blows are then on the grid of `period_s`).
    pub fn timed_blow_start_s(&self) -> Option<f64> {
        (self.timing.is_some() && self.blow.index > 0).then_some(self.blow.start_s)
    }

    /// The time of the launch after the one at `t`: `index * period_s`, or the schedule's next
    /// blow, at least one step after `t`.
    fn next_launch(&mut self, t: f64) -> f64 {
        match self.timing.as_mut() {
            None => self.blow.index as f64 * self.spec.period_s,
            Some((schedule, pending)) => match schedule.next() {
                Some(b) => {
                    *pending = b;
                    b.time_s.max(t + self.dt)
                }
                None => f64::INFINITY,
            },
        }
    }

    fn launch_piston(&mut self, v: f64) {
        if self.f[0] > 0.0 {
            self.stats.launches_in_contact += 1;
        }
        let spring = 0.5 * self.piston_bit.stiffness_n_m * self.d_pb.max(0.0).powi(2);
        self.ledger.removed_j += self.piston.energy_j() + spring;
        self.ledger.contact_work_j -= spring;
        self.rock.new_blow(self.w);
        if self.bit_string.is_none() && self.blow.index > 0 && self.f[0] <= 0.0 && self.f[2] <= 0.0
        {
            // the bit back at rest on the new hole bottom (feed force not modelled; the rock's
            // stand-off gap applies to the first blow only)
            self.ledger.removed_j += self.bit.energy_j();
            self.bit.launch(self.rock.w_s, 0.0);
            self.w = self.rock.w_s;
        }
        self.piston.launch(self.bit.u[0], v);
        self.f[0] = 0.0;
        self.d_pb = -self.spec.piston_bit.gap_m;
        self.pieces.pb = false;
    }

    fn launch_striker(&mut self, v: f64) {
        let Some(law) = self.bit_string else {
            return;
        };
        if self.f[1] > 0.0 {
            self.stats.launches_in_contact += 1;
        }
        let spring = 0.5 * law.stiffness_n_m * self.d_bs.max(0.0).powi(2);
        self.ledger.removed_j += self.bit.energy_j() + spring;
        self.ledger.contact_work_j -= spring;
        self.bit.launch(self.u_s, -v);
        self.f[1] = 0.0;
        self.d_bs = -law.gap_m;
        self.pieces.bs = false;
    }

    fn pieces_at(&self, f: &[f64; 3], a: &StepAffine) -> Pieces {
        let closed = |law: &ContactLaw, d: &Affine, v: &Affine| {
            let (d, v) = (d.at(f), v.at(f));
            d > 0.0 && law.stiffness_n_m * d + law.damping_n_s_m * v > 0.0
        };
        Pieces {
            pb: !self.striker && closed(&self.piston_bit, &a.d_pb, &a.dv_pb),
            bs: self
                .bit_string
                .as_ref()
                .is_some_and(|l| closed(l, &a.d_bs, &a.dv_bs)),
            rock: if self.striker {
                RockPiece::Open
            } else {
                self.rock.piece(a.w.at(f))
            },
        }
    }

    /// The forces for given branches: solves `F_i = phi_i(F)` with each law linear.
    #[allow(clippy::needless_range_loop)] // small dense index arithmetic
    fn solve_pieces(&self, p: Pieces, a: &StepAffine) -> Option<[f64; 3]> {
        let law_row = |on: bool, law: &ContactLaw, d: &Affine, v: &Affine| {
            if on {
                Affine::combine(law.stiffness_n_m, d, law.damping_n_s_m, v)
            } else {
                Affine::default()
            }
        };
        let (ra, rb) = self.rock.affine(p.rock);
        let w = &a.w;
        let rows = [
            law_row(p.pb, &self.piston_bit, &a.d_pb, &a.dv_pb),
            match self.bit_string.as_ref() {
                Some(l) => law_row(p.bs, l, &a.d_bs, &a.dv_bs),
                None => Affine::default(),
            },
            Affine {
                c: ra + rb * w.c,
                g: [rb * w.g[0], rb * w.g[1], rb * w.g[2]],
            },
        ];
        // (I - G) F = c
        let mut m = [[0.0; 3]; 3];
        let mut b = [0.0; 3];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = if i == j { 1.0 } else { 0.0 } - rows[i].g[j];
            }
            b[i] = rows[i].c;
        }
        solve3(m, b)
    }

    /// Predicts the bodies and returns every closure and position of the step as affine
    /// functions of `(F_a, F_bs, F_b)`. Piston bottom carries -F_a; bit top carries
    /// F_a + F_bs, bit bottom -F_b; the string's bottom -F_bs.
    fn predict(&mut self, u0: f64, gu: f64, v0: f64, gv: f64) -> StepAffine {
        let (_, p_bot) = self.piston.predict();
        let (b_top, b_bot) = self.bit.predict();
        let rp = self.piston.velocity_per_displacement();
        let rb = self.bit.velocity_per_displacement();
        let body_u = |e: &EndResponse| Affine {
            c: e.u0,
            g: [e.c_top, e.c_top, -e.c_bot],
        };
        // Piston: its only load is -F_a on the bottom node.
        let u_p = Affine {
            c: p_bot.u0,
            g: [-p_bot.c_bot, 0.0, 0.0],
        };
        let u_bt = body_u(&b_top);
        let u_bb = body_u(&b_bot);
        let vel = |u: &Affine, e: &EndResponse, r: f64| Affine {
            c: e.v0,
            g: [r * u.g[0], r * u.g[1], r * u.g[2]],
        };
        let v_p = vel(&u_p, &p_bot, rp);
        let v_bt = vel(&u_bt, &b_top, rb);
        let u_s = Affine {
            c: u0,
            g: [0.0, -gu, 0.0],
        };
        let v_s = Affine {
            c: v0,
            g: [0.0, -gv, 0.0],
        };
        let mut d_pb = Affine::combine(1.0, &u_p, -1.0, &u_bt);
        d_pb.c -= self.piston_bit.gap_m;
        let mut d_bs = Affine::combine(1.0, &u_s, -1.0, &u_bt);
        d_bs.c -= self.bit_string.as_ref().map_or(0.0, |l| l.gap_m);
        StepAffine {
            d_pb,
            dv_pb: Affine::combine(1.0, &v_p, -1.0, &v_bt),
            d_bs,
            dv_bs: Affine::combine(1.0, &v_s, -1.0, &v_bt),
            w: u_bb,
            u_s,
        }
    }

    /// Active-set Newton from the previous branches (`None` if it does not settle).
    fn solve_active_set(&mut self, a: &StepAffine) -> Option<([f64; 3], Pieces)> {
        let mut p = self.pieces;
        for _ in 0..8 {
            self.stats.iterations += 1;
            let f = self.solve_pieces(p, a)?;
            let q = self.pieces_at(&f, a);
            if q == p {
                return Some((f, p));
            }
            p = q;
        }
        None
    }

    /// Every branch combination; the one whose forces satisfy the true piecewise laws.
    fn solve_exhaustive(
        &mut self,
        a: &StepAffine,
        t_next: f64,
    ) -> Result<([f64; 3], Pieces), String> {
        self.stats.fallbacks += 1;
        let mut best: Option<([f64; 3], Pieces, f64)> = None;
        for pb in [false, true] {
            for bs in [false, true] {
                if (bs && self.bit_string.is_none()) || (pb && self.striker) {
                    continue;
                }
                for rock in [RockPiece::Open, RockPiece::Unloading, RockPiece::Loading] {
                    if self.striker && rock != RockPiece::Open {
                        continue;
                    }
                    let p = Pieces { pb, bs, rock };
                    let Some(f) = self.solve_pieces(p, a) else {
                        continue;
                    };
                    let res = self.law_residual(&f, a);
                    if best.as_ref().is_none_or(|b| res < b.2) {
                        best = Some((f, p, res));
                    }
                }
            }
        }
        match best {
            Some((f, p, res)) if res < 1e-9 => Ok((f, p)),
            Some((_, _, res)) => Err(ContactError::NoSolution {
                time_s: t_next,
                what: format!("smallest relative residual {res:e}"),
            }
            .to_string()),
            None => Err(ContactError::NoSolution {
                time_s: t_next,
                what: "every branch system is singular".into(),
            }
            .to_string()),
        }
    }

    /// Relative residual of the true (piecewise) laws at `f`.
    fn law_residual(&self, f: &[f64; 3], a: &StepAffine) -> f64 {
        let rock = if self.striker {
            0.0
        } else {
            self.rock.force(a.w.at(f))
        };
        let pb = if self.striker {
            0.0
        } else {
            contact_force(&self.piston_bit, a.d_pb.at(f), a.dv_pb.at(f))
        };
        let r = [
            f[0] - pb,
            f[1] - self
                .bit_string
                .as_ref()
                .map_or(0.0, |l| contact_force(l, a.d_bs.at(f), a.dv_bs.at(f))),
            f[2] - rock,
        ];
        let scale = 1.0 + f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        r.iter().fold(0.0f64, |m, x| m.max(x.abs())) / scale
    }

    fn step(&mut self, t_next: f64, u0: f64, gu: f64, v0: f64, gv: f64) -> Result<f64, String> {
        let t_now = t_next - self.dt;
        if t_now >= self.next_launch_s - 0.5 * self.dt {
            self.launch(t_now);
        }
        let a = self.predict(u0, gu, v0, gv);
        let (f, p) = self.solve_forces(&a, t_next)?;
        Ok(self.commit_step(f, p, &a, t_next))
    }

    /// The forces of the predicted step (active set, else every branch).
    fn solve_forces(&mut self, a: &StepAffine, t_next: f64) -> Result<([f64; 3], Pieces), String> {
        let (mut f, p) = match self.solve_active_set(a) {
            Some(found) => found,
            None => self.solve_exhaustive(a, t_next)?,
        };
        if self.striker {
            // idle interfaces: exactly zero (the elimination leaves round-off there)
            f[0] = 0.0;
            f[2] = 0.0;
        }
        Ok((f, p))
    }

    /// Accepts the solved step: bodies, ledger, events; returns the force on the string.
    fn commit_step(&mut self, mut f: [f64; 3], p: Pieces, a: &StepAffine, t_next: f64) -> f64 {
        // The paper's net force: F_bs = max(F_b - F_a, 0), not acting back on the bit.
        let f_bit_top = f[0] + f[1];
        if self.bit_string.is_none() {
            f[1] = (f[2] - f[0]).max(0.0);
        }
        self.piston.commit(0.0, -f[0]);
        self.bit.commit(f_bit_top, -f[2]);
        self.commit_ledger(&f, a);
        self.record_events(&f, t_next);
        self.f = f;
        self.pieces = p;
        self.t = t_next;
        self.stats.steps += 1;
        -f[1]
    }

    /// Whether the string's load comes from the train alone (`string_load = "net_force"`): the
    /// train is then stepped on its own ([`ContactModel::step_train`]).
    pub fn one_way(&self) -> bool {
        self.bit_string.is_none()
    }

    /// Whether the contact that loads the string carries a force now.
    pub fn string_loaded(&self) -> bool {
        self.f[1] != 0.0
    }

    /// Whether the step that ends at `t_next_s` launches a blow.
    pub fn launches_at(&self, t_next_s: f64) -> bool {
        t_next_s - self.dt >= self.next_launch_s - 0.5 * self.dt
    }

    /// The checks of [`BottomLoad::solve`] for a step after the start.
    fn check_next(&self, t_next_s: f64) -> Result<(), String> {
        let expected = self.t + self.dt;
        if !self.started || (t_next_s - expected).abs() > 1e-6 * self.dt {
            return Err(format!(
                "the contact model was built for dt = {:e} s but was asked for t = {t_next_s:e} s after t = {:e} s",
                self.dt, self.t
            ));
        }
        Ok(())
    }

    /// One-way load (`net_force`): steps the train alone to `t_next_s` and returns the force
    /// on the string's bottom node along +x (`-max(F_b - F_a, 0)`). The train does not feel
    /// the string, so this is the step [`BottomLoad::solve`] takes; only the string's work of
    /// the step waits for the string's bottom displacement ([`ContactModel::string_stepped`]
    /// after the string's step, or [`ContactModel::set_string_bottom`] after a jump of the
    /// string over force-free steps, whose work is zero).
    pub fn step_train(&mut self, t_next_s: f64) -> Result<f64, String> {
        if !self.one_way() {
            return Err("internal: step_train is for the one-way (net_force) load".into());
        }
        self.check_next(t_next_s)?;
        self.f_s_pending = -self.f[1];
        // the string's bottom held where it was: the step's string work is booked later
        self.step(t_next_s, self.u_s, 0.0, 0.0, 0.0)
    }

    /// After [`ContactModel::step_train`]: the string took its step with the returned force;
    /// `u0`, `gu` are that step's affine bottom response (`u_b = u0 + gu F`). Books the string's
    /// trapezoidal work of the step as [`BottomLoad::solve`] does.
    pub fn string_stepped(&mut self, u0: f64, gu: f64) {
        let us = u0 + (-gu) * self.f[1];
        let f_s_new = -self.f[1];
        let string_work = 0.5 * (self.f_s_pending + f_s_new) * (us - self.u_s);
        self.ledger.string_work_j += string_work;
        self.blow.string_energy_j += string_work;
        self.u_s = us;
    }

    /// Two-way load (`contact`, `striker`): takes the step to `t_next_s` with the string's
    /// contact open if that is proven for every string bottom displacement `<= u_s_upper_m`
    /// (the caller's bound of the string's bottom at `t_next_s`), and returns `true`; the
    /// train is then stepped alone (its forces do not depend on the string while the contact
    /// is open, and the step is the unique solution of the coupled step). Returns `false` and
    /// leaves the model as it was when the contact carries a force now, the step launches a
    /// blow, or the bound does not keep the closure `< 0`. After a run of such steps the
    /// caller sets the string's true bottom ([`ContactModel::set_string_bottom`]).
    pub fn step_open(&mut self, t_next_s: f64, u_s_upper_m: f64) -> Result<bool, String> {
        if self.one_way() || self.f[1] != 0.0 || self.launches_at(t_next_s) {
            return Ok(false);
        }
        self.check_next(t_next_s)?;
        let stats = self.stats;
        let a = self.predict(u_s_upper_m, 0.0, 0.0, 0.0);
        let found = self.solve_forces(&a, t_next_s);
        let proven = match &found {
            Ok((f, p)) => f[1] == 0.0 && !p.bs && a.d_bs.at(f) < 0.0,
            Err(_) => false,
        };
        match found {
            Ok((f, p)) if proven => {
                self.commit_step(f, p, &a, t_next_s);
                Ok(true)
            }
            _ => {
                self.stats = stats;
                Ok(false)
            }
        }
    }

    /// Sets the string's bottom displacement (after the string jumped over force-free steps):
    /// the reference of the next step's string work and, two-way, the closure of the string's
    /// contact.
    pub fn set_string_bottom(&mut self, u_s_m: f64) {
        self.u_s = u_s_m;
        if let Some(l) = self.bit_string.as_ref() {
            self.d_bs = (u_s_m - self.bit.u[0]) - l.gap_m;
        }
    }

    /// Books the step's trapezoidal work and the blow's figures, and accepts the positions.
    fn commit_ledger(&mut self, f: &[f64; 3], a: &StepAffine) {
        let (dpb, w, us) = (a.d_pb.at(f), a.w.at(f), a.u_s.at(f));
        // no bit-string spring with the net force (its "closure" is not defined)
        let dbs = if self.bit_string.is_some() {
            a.d_bs.at(f)
        } else {
            0.0
        };
        let half = 0.5;
        let f_s_old = -self.f[1];
        let f_s_new = -f[1];
        let string_work = half * (f_s_old + f_s_new) * (us - self.u_s);
        let rock_work = half * (self.f[2] + f[2]) * (w - self.w);
        self.ledger.string_work_j += string_work;
        self.ledger.rock_work_j += rock_work;
        self.ledger.contact_work_j += half * (self.f[0] + f[0]) * (dpb - self.d_pb);
        if self.bit_string.is_some() {
            self.ledger.contact_work_j += half * (self.f[1] + f[1]) * (dbs - self.d_bs);
        }
        self.blow.string_energy_j += string_work;
        self.blow.rock_energy_j += rock_work;
        self.blow.string_impulse_n_s += half * (f_s_old + f_s_new) * self.dt;
        self.blow.peak_string_force_n = self.blow.peak_string_force_n.max(f[1]);
        self.blow.peak_rock_force_n = self.blow.peak_rock_force_n.max(f[2]);
        self.blow.peak_piston_bit_force_n = self.blow.peak_piston_bit_force_n.max(f[0]);
        if !self.striker {
            self.rock.commit(w);
        }
        self.d_pb = dpb;
        self.d_bs = dbs;
        self.w = w;
        self.u_s = us;
    }

    /// Counts the openings and closings of the step and records them as events.
    fn record_events(&mut self, f: &[f64; 3], t_next: f64) {
        let was = [self.f[0] > 0.0, self.f[1] > 0.0, self.f[2] > 0.0];
        let now = [f[0] > 0.0, f[1] > 0.0, f[2] > 0.0];
        for (i, iface) in [
            Interface::PistonBit,
            Interface::BitString,
            Interface::BitRock,
        ]
        .into_iter()
        .enumerate()
        {
            if was[i] != now[i] {
                self.stats.transitions[i] += 1;
                if now[i] {
                    self.blow.closings[i] += 1;
                    if self.blow.closings[i] == MAX_CLOSINGS_PER_BLOW + 1 {
                        self.stats.chattering_blows[i] += 1;
                        if self.stats.chattering_blows[i] == 1 {
                            self.warnings.push(format!(
                                "the {} contact closed {} times in blow {} by t = {t_next:.7} s (more than {MAX_CLOSINGS_PER_BLOW}: it chatters; a resolved impact closes once): check its stiffness against the step (dthsim check) or whether the bodies really meet again and again",
                                self.interface_name(i),
                                MAX_CLOSINGS_PER_BLOW + 1,
                                self.blow.index
                            ));
                        }
                    }
                }
                if self.record_events {
                    self.events.push(ContactEvent {
                        t_s: t_next,
                        interface: iface,
                        closed: now[i],
                    });
                }
            }
        }
    }
}

impl BottomLoad for ContactModel {
    /// See the module doc; `solve(0, 0, 0, 0, 0)` launches the first blow and returns the
    /// initial force 0 (everything at rest and, with gaps >= 0, not compressed).
    fn solve(&mut self, t_next_s: f64, u0: f64, gu: f64, v0: f64, gv: f64) -> Result<f64, String> {
        if !self.started {
            self.started = true;
            if t_next_s == 0.0 && gu == 0.0 && gv == 0.0 {
                self.u_s = u0;
                self.launch(0.0);
                return Ok(0.0);
            }
        }
        let expected = self.t + self.dt;
        if (t_next_s - expected).abs() > 1e-6 * self.dt {
            return Err(format!(
                "the contact model was built for dt = {:e} s but was asked for t = {t_next_s:e} s after t = {:e} s",
                self.dt, self.t
            ));
        }
        self.step(t_next_s, u0, gu, v0, gv)
    }
}
