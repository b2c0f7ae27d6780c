//! `dthsim calibrate SCENARIO`: fits the rock and contact stiffnesses of the scenario's
//! `[contact]` model so that the force it puts on the string matches a target pulse (the
//! scenario's `[excitation]`, by default the paper's Eq. 22) in duration, peak, impulse and
//! shape.
//!
//! For one blow (0.35 ms) the string is a semi-infinite rod: its bottom end answers a force
//! `F` with velocity `v = F / Z`, `Z = A sqrt(E rho)` of the bottom section (no reflection
//! returns within `2 l / a`, 50 ms at 128 m). Integrated with the trapezoidal rule like the
//! bodies, this gives the affine response `u = u_n + dt v_n / 2 + (dt / 2Z) F`, `v = F / Z`
//! the contact model needs. The simulated pulse is `-F_string` (see `crate::contact` for the
//! sign mapping of the paper's `F = F_b - F_a`).
//!
//! Objective (dimensionless): `e_T² + e_P² + e_I² + e_S²`, the relative errors of duration,
//! peak and impulse and the relative L2 shape error after aligning the pulse starts. It is
//! minimised by Nelder-Mead (five starts, the best restarted while it improves) in the
//! logarithms of `k1`,
//! `k2/k1 - 1`, `k_a` and, with `string_load = "contact"`, `k_bs` (positive, `k2 >= k1` by
//! construction); `--fit-bit-mass` adds the mass of a rigid bit (the paper treats the bit as a
//! point mass without giving it). Piston, impact velocity and gaps are kept.
//!
//! Window: one blow is simulated over 12 target pulse lengths; a pulse still acting at its end
//! (or no pulse at all) is infeasible.
//!
//! Constraint: every rigid-body contact must be resolved by the run's time step (50 steps per
//! half period, [`ContactModel::suggested_max_dt_s`]); unresolved points score as infeasible.
//! Without it the fit drifts to penalty stiffnesses far beyond the step, where switching the
//! contact at step ends creates energy (seen: a two-way fit putting 270 J into the string
//! from a 192 J piston at `k_a = 1e14` N/m).
//!
//! Which load path can reach the paper's pulse: its impulse (130 N s) is the positive part of
//! `F_b - F_a`; with `"net_force"` that is the rock stopping and throwing back the bit (up to
//! twice the bit's momentum), with `"contact"` only what the rebounding bit passes on to the
//! string's shoulder, which stays well below (see `crate::contact`).

use crate::contact::{ContactModel, ContactSpec, StringLoad};
use crate::scenario::Scenario;
use crate::solver::BottomLoad;

use super::CommandError;

/// Relative excess over the piston's energy below which the energy notes stay silent (the
/// string's share is a quadrature of the sampled force: a matched striker reads 1.000).
const ENERGY_NOTE_MARGIN: f64 = 1e-3;

/// Length of the simulated single blow, in target pulse lengths.
const WINDOW_PULSES: usize = 12;

/// Features of a pulse.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PulseFeatures {
    /// From the first to the last positive sample of the main pulse, s.
    pub duration_s: f64,
    /// Largest value, N.
    pub peak_n: f64,
    /// Integral of the positive part, N s.
    pub impulse_n_s: f64,
}

/// Result of a calibration.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The fitted model.
    pub spec: ContactSpec,
    /// Target features.
    pub target: PulseFeatures,
    /// Features of the fitted model's pulse.
    pub fitted: PulseFeatures,
    /// Relative L2 shape error after aligning the starts.
    pub shape_error: f64,
    /// Objective value (sum of the four squared relative errors).
    pub residual: f64,
    /// Objective evaluations.
    pub evaluations: usize,
    /// Time step of the single-blow simulations, s.
    pub dt_s: f64,
    /// The run's time step, which every fitted contact is resolved by, s.
    pub run_dt_s: f64,
    /// The fitted blow sample by sample: `[t_s, target_n, fitted_n, piston_bit_n, rock_n]`
    /// (target and fitted along the paper's positive `F`, upwards on the string).
    pub trace: Vec<[f64; 5]>,
    /// What was fitted.
    pub fit: Fit,
    /// Energy the target pulse puts into the string taken as semi-infinite (`int F² dt / Z`), J.
    pub target_string_energy_j: f64,
    /// The same for the fitted pulse, J.
    pub fitted_string_energy_j: f64,
    /// Kinetic energy of the piston at launch, J.
    pub piston_energy_j: f64,
    /// The stiffnesses the scenario left to the rod-on-rod law, with the value the run
    /// resolves (the fit's start; `--no-fit` scores them), N/m.
    pub derived_stiffnesses: Vec<DerivedStiffness>,
}

fn features(samples: &[f64], dt: f64) -> (PulseFeatures, usize) {
    let first = samples.iter().position(|&f| f > 0.0).unwrap_or(0);
    // the main pulse ends at the first return to zero after the first positive sample
    let len = samples[first..]
        .iter()
        .position(|&f| f <= 0.0)
        .unwrap_or(samples.len() - first);
    let main = &samples[first..first + len];
    (
        PulseFeatures {
            duration_s: len as f64 * dt,
            peak_n: main.iter().fold(0.0f64, |m, &x| m.max(x)),
            impulse_n_s: samples.iter().map(|&f| f.max(0.0)).sum::<f64>() * dt,
        },
        first,
    )
}

/// One blow against the impedance `z_n_s_m`; `-F_string` at every step (and, when `forces`
/// is given, the piston-bit and rock forces).
fn single_blow(
    spec: &ContactSpec,
    z_n_s_m: f64,
    dt: f64,
    steps: usize,
    out: &mut Vec<f64>,
    mut forces: Option<&mut Vec<(f64, f64)>>,
) -> Option<()> {
    let mut m = ContactModel::new(spec, dt).ok()?;
    out.clear();
    let (mut u, mut v) = (0.0, 0.0);
    m.solve(0.0, 0.0, 0.0, 0.0, 0.0).ok()?;
    out.push(0.0);
    if let Some(fo) = forces.as_deref_mut() {
        fo.clear();
        fo.push((0.0, 0.0));
    }
    for n in 1..=steps {
        let f = m
            .solve(
                n as f64 * dt,
                u + 0.5 * dt * v,
                0.5 * dt / z_n_s_m,
                0.0,
                1.0 / z_n_s_m,
            )
            .ok()?;
        u += 0.5 * dt * (v + f / z_n_s_m);
        v = f / z_n_s_m;
        out.push(-f);
        if let Some(fo) = forces.as_deref_mut() {
            let st = m.state();
            fo.push((st.piston_bit_force_n, st.rock_force_n));
        }
    }
    Some(())
}

/// The fitted parameters in order: `ln k1`, `ln(k2/k1 - 1)`, `ln k_a`, then `ln k_bs` (with
/// the bit-string contact), then `ln m_bit` (with `fit_bit_mass`).
/// The force one blow of `spec` puts on a semi-infinite string of impedance `z_n_s_m` (along
/// the paper's positive `F`, i.e. `-F_string`), at `steps + 1` samples `n dt_s`; `None` if the
/// model is invalid or fails. This is what `calibrate` compares with its target.
pub fn blow_pulse(spec: &ContactSpec, z_n_s_m: f64, dt_s: f64, steps: usize) -> Option<Vec<f64>> {
    let mut one = *spec;
    one.period_s = 1e3;
    let mut out = Vec::with_capacity(steps + 1);
    single_blow(&one, z_n_s_m, dt_s, steps, &mut out, None)?;
    Some(out)
}

fn with_params(base: &ContactSpec, p: &[f64], fit_bit_mass: bool) -> ContactSpec {
    let mut s = *base;
    s.rock.loading_stiffness_n_m = p[0].exp();
    s.rock.unloading_stiffness_n_m = p[0].exp() * (1.0 + p[1].exp());
    s.piston_bit.stiffness_n_m = p[2].exp();
    let mut next = 3;
    if let StringLoad::Contact(law) = &mut s.string_load {
        law.stiffness_n_m = p[next].exp();
        next += 1;
    }
    if fit_bit_mass {
        s.bit = crate::contact::BodySpec::Rigid {
            mass_kg: p[next].exp(),
        };
    }
    // one blow only
    s.period_s = 1e3;
    s
}

/// What `calibrate` fits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fit {
    /// Nothing: scores the scenario's model as it is.
    None,
    /// The rock and contact stiffnesses.
    Stiffnesses,
    /// The stiffnesses and the mass of a rigid bit.
    StiffnessesAndBitMass,
}

impl Fit {
    /// The fit that the flags `--no-fit` and `--fit-bit-mass` select (clap refuses both).
    pub fn from_flags(no_fit: bool, fit_bit_mass: bool) -> Self {
        if no_fit {
            Fit::None
        } else if fit_bit_mass {
            Fit::StiffnessesAndBitMass
        } else {
            Fit::Stiffnesses
        }
    }
}

/// Options of `dthsim calibrate` besides the scenario.
#[derive(Debug, Clone)]
pub struct CalibrateOptions {
    /// Largest number of single-blow simulations, in 10..=100000.
    pub evaluations: usize,
    /// `--csv`: the fitted blow as CSV.
    pub csv: Option<std::path::PathBuf>,
    /// `--plot`: the fitted blow against the target as SVG.
    pub plot: Option<std::path::PathBuf>,
    /// What is fitted.
    pub fit: Fit,
    /// `--follow-symlinks`.
    pub follow_symlinks: bool,
}

/// `dthsim calibrate`: checks the options and outputs, fits, prints the report and writes the
/// optional CSV and plot.
pub fn calibrate_command(
    scenario: &std::path::Path,
    o: &CalibrateOptions,
    print: super::Print,
) -> Result<(), CommandError> {
    if !(10..=100_000).contains(&o.evaluations) {
        return Err(CommandError::Usage {
            flag: "--evaluations".into(),
            value: o.evaluations.to_string(),
            allowed: "must be an integer in 10..=100000".into(),
        });
    }
    let s = Scenario::load(scenario)?;
    let (csv, plot) = super::outputs::claim_pair(&s, &o.csv, &o.plot, o.follow_symlinks)?;
    let c = calibrate(&s, o.evaluations, o.fit)?;
    print(&report(&c));
    if let Some(p) = csv {
        let shown = p.path().to_path_buf();
        write_csv_to(&c, p)?;
        print(&format!("fitted blow written to {}\n", shown.display()));
    }
    if let Some(p) = plot {
        write_plot(&c, p.write_path())?;
        let shown = p.path().to_path_buf();
        p.commit("the calibration plot")?;
        print(&format!("plot written to {}\n", shown.display()));
    }
    Ok(())
}

/// The contact spec of a scenario that `calibrate` can fit (`fit_bit_mass` needs a rigid bit;
/// a striker has nothing to fit, only `--no-fit` scores it).
fn calibratable(s: &Scenario, fit: Fit) -> Result<ContactSpec, CommandError> {
    let fit_bit_mass = fit == Fit::StiffnessesAndBitMass;
    let base = s.contact.ok_or_else(|| CommandError::Usage {
        flag: "SCENARIO".into(),
        value: s.file.display().to_string(),
        allowed: "needs bottom.kind = \"contact\" and a [contact] table to calibrate".into(),
    })?;
    if base.string_load.is_striker() && fit != Fit::None {
        return Err(CommandError::Usage {
            flag: "contact.string_load".into(),
            value: format!("\"striker\" (in {})", s.file.display()),
            allowed: "calibrate fits the rock and bit contacts of a piston-bit-rock train, which a striker does not have (its pulse is the striker's own against the string): use --no-fit to score it against the target, or string_load = \"contact\" or \"net_force\"".into(),
        });
    }
    if fit_bit_mass && !matches!(base.bit, crate::contact::BodySpec::Rigid { .. }) {
        return Err(CommandError::Usage {
            flag: "--fit-bit-mass".into(),
            value: s.file.display().to_string(),
            allowed: "needs contact.bit.kind = \"rigid\" (an elastic bit's mass is rho A L)".into(),
        });
    }
    Ok(base)
}

/// A stiffness the scenario left to the rod-on-rod law: its key and the value the run resolves,
/// N/m.
pub type DerivedStiffness = (&'static str, f64);

/// `base` with every derived (rod-on-rod) stiffness replaced by the value the run resolves
/// (the contact model of the run's case: the run's step and the string's bottom element), and
/// the keys so resolved with their values. The fit starts from these values (a derived law
/// has no stiffness of its own: its logarithm would be `ln 0`), and `--no-fit` scores the law
/// the run integrates.
fn resolve_derived(
    base: &ContactSpec,
    case: &crate::case::Case,
) -> Result<(ContactSpec, Vec<DerivedStiffness>), CommandError> {
    let striker = base.string_load.is_striker();
    let pb_derived = base.piston_bit.derived && !striker;
    let load_derived = base.string_load.contact().is_some_and(|l| l.derived);
    let mut s = *base;
    let mut resolved = Vec::new();
    if !(pb_derived || load_derived) {
        return Ok((s, resolved));
    }
    let Some(model) = case.contact_model()? else {
        return Ok((s, resolved));
    };
    let (k_pb, k_load) = model.stiffnesses_n_m();
    if pb_derived {
        s.piston_bit.stiffness_n_m = k_pb;
        s.piston_bit.derived = false;
        resolved.push(("contact.piston_bit.stiffness_n_m", k_pb));
    }
    if let (true, Some(k), StringLoad::Contact(l) | StringLoad::Striker(l)) =
        (load_derived, k_load, &mut s.string_load)
    {
        (l.stiffness_n_m, l.derived) = (k, false);
        if striker {
            // the striker's idle piston-bit law mirrors its law (`crate::scenario`)
            s.piston_bit = *l;
        }
        resolved.push((
            if striker {
                "contact.piston_string.stiffness_n_m"
            } else {
                "contact.bit_string.stiffness_n_m"
            },
            k,
        ));
    }
    Ok((s, resolved))
}

/// The scenario's parameters in the fit's coordinates (logarithms; see [`with_params`]).
fn initial_params(base: &ContactSpec, fit_bit_mass: bool) -> Vec<f64> {
    let mut x0 = vec![
        base.rock.loading_stiffness_n_m.ln(),
        (base.rock.unloading_stiffness_n_m / base.rock.loading_stiffness_n_m - 1.0)
            .max(1e-3)
            .ln(),
        base.piston_bit.stiffness_n_m.ln(),
    ];
    if let Some(law) = base.string_load.contact() {
        x0.push(law.stiffness_n_m.ln());
    }
    if fit_bit_mass {
        x0.push(base.bit.mass_kg().ln());
    }
    x0
}

/// The target pulse and how a single blow is scored against it.
struct Scorer {
    /// Target force on the string, N, sampled every `dt`.
    target: Vec<f64>,
    /// Features of the target.
    tf: PulseFeatures,
    /// Index of the target's first positive sample.
    t_first: usize,
    /// Euclidean norm of the target.
    norm: f64,
    /// Impedance of the bottom section, N s/m.
    z: f64,
    /// Sample step of a blow, s.
    dt: f64,
    /// Number of steps of a blow.
    steps: usize,
    /// The run's time step, s (a fitted contact must be resolved by it).
    run_dt: f64,
}

impl Scorer {
    /// The objective, the blow's features and its shape error; `None` when infeasible.
    fn score(&self, spec: &ContactSpec, buf: &mut Vec<f64>) -> Option<(f64, PulseFeatures, f64)> {
        let (dt, run_dt, target, tf) = (self.dt, self.run_dt, &self.target, &self.tf);
        let resolved = ContactModel::new(spec, run_dt)
            .ok()?
            .suggested_max_dt_s()
            .is_none_or(|dt_max| run_dt <= dt_max);
        if !resolved {
            return None;
        }
        single_blow(spec, self.z, dt, self.steps, buf, None)?;
        // A pulse still acting at the end of the window cannot be measured: infeasible
        // (else its truncation would pass for the target's duration).
        if buf.last().is_some_and(|&f| f > 0.0) || buf.iter().all(|&f| f <= 0.0) {
            return None;
        }
        let (sf, first) = features(buf, dt);
        let mut d2 = 0.0;
        for (i, g) in target[self.t_first..].iter().enumerate() {
            let x = buf.get(first + i).copied().unwrap_or(0.0).max(0.0);
            d2 += (x - g) * (x - g);
        }
        let shape = d2.sqrt() / self.norm;
        let e = |a: f64, b: f64| (a - b) / b;
        let obj = e(sf.duration_s, tf.duration_s).powi(2)
            + e(sf.peak_n, tf.peak_n).powi(2)
            + e(sf.impulse_n_s, tf.impulse_n_s).powi(2)
            + shape * shape;
        Some((obj, sf, shape))
    }
}

/// The minimiser of `calibrate` from `x0`: the best point, its objective and the evaluations
/// used (at most `max_evaluations` after the coarse scan).
fn search(
    obj: &mut dyn FnMut(&[f64]) -> f64,
    mut x0: Vec<f64>,
    max_evaluations: usize,
) -> (Vec<f64>, f64, usize) {
    let mut obj = |p: &[f64]| obj(p);
    // Coarse scan of k2/k1 first: with much permanent penetration the bit never rebounds
    // back onto the string and every point scores the same (no pulse at all).
    let mut best0 = obj(&x0);
    for r in [1e-3f64, 1e-2, 0.03, 0.1, 0.3, 1.0, 4.0] {
        let mut x = x0.clone();
        x[1] = r.ln();
        let v = obj(&x);
        if v < best0 {
            best0 = v;
            x0 = x;
        }
    }
    // Multi-start: Nelder-Mead from the scenario's values and from four points a factor e
    // away in every parameter (sign patterns ++++, ----, +-+-, -+-+), each with a sixth of
    // the budget; the best is then restarted with a fresh simplex while that still improves
    // (a collapsed simplex stalls on the kinks of the piecewise-linear laws).
    let share = (max_evaluations / 6).max(2 * x0.len() + 2);
    let (mut best, mut residual, mut evaluations) =
        crate::optim::nelder_mead(&mut obj, &x0, 0.5, share);
    for pattern in 0..4 {
        if evaluations + share > max_evaluations {
            break;
        }
        let start: Vec<f64> = x0
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let sign = match pattern {
                    0 => 1.0,
                    1 => -1.0,
                    2 => [1.0, -1.0][i % 2],
                    _ => [-1.0, 1.0][i % 2],
                };
                x + sign
            })
            .collect();
        let (x, v, n) = crate::optim::nelder_mead(&mut obj, &start, 0.5, share);
        evaluations += n;
        if v < residual {
            best = x;
            residual = v;
        }
    }
    while evaluations < max_evaluations {
        let (x, v, n) =
            crate::optim::nelder_mead(&mut obj, &best, 0.25, max_evaluations - evaluations);
        evaluations += n;
        let gain = residual - v;
        if v < residual {
            best = x;
            residual = v;
        }
        if gain <= 1e-6 * residual.max(1e-12) {
            break;
        }
    }
    (best, residual, evaluations)
}

/// Fits the scenario's contact model to its excitation pulse (or only scores it).
pub fn calibrate(
    s: &Scenario,
    max_evaluations: usize,
    fit: Fit,
) -> Result<Calibration, CommandError> {
    let fit_bit_mass = fit == Fit::StiffnessesAndBitMass;
    let base = calibratable(s, fit)?;
    let z = s
        .string
        .sections()
        .last()
        .map(|sec| sec.impedance_n_s_m())
        .unwrap_or(1.0);
    let tau = s.excitation.pulse_duration_s();
    // The run's time step: a fitted contact must be resolved by it (50 steps per half period
    // of every rigid-body contact, as `run` asks), else the fit could exploit the energy a
    // penalty contact switched at step ends creates when it is too stiff for the step.
    let case = crate::case::Case::from_scenario(s)?;
    let run_dt = case.plan.dt_s;
    let (base, derived) = resolve_derived(&base, &case)?;
    // 500 steps over the target pulse; simulate 12 pulse lengths (the two-way load path
    // delays the pulse by the bit's round trip to the rock, about three pulse lengths here).
    let dt = tau / 500.0;
    let steps = WINDOW_PULSES * 500;
    let target: Vec<f64> = (0..=steps)
        .map(|n| {
            let t = n as f64 * dt;
            if t <= tau {
                s.excitation.force(t).max(0.0)
            } else {
                0.0
            }
        })
        .collect();
    let (tf, t_first) = features(&target, dt);
    let norm = target.iter().map(|x| x * x).sum::<f64>().sqrt();
    let scorer = Scorer {
        target,
        tf,
        t_first,
        norm,
        z,
        dt,
        steps,
        run_dt,
    };
    let x0 = initial_params(&base, fit_bit_mass);
    let mut buf = Vec::with_capacity(steps + 1);
    let mut obj = |p: &[f64]| {
        scorer
            .score(&with_params(&base, p, fit_bit_mass), &mut buf)
            .map(|r| r.0)
            .filter(|v| v.is_finite())
            .unwrap_or(1e6)
    };
    let (best, residual, evaluations) = if fit == Fit::None {
        let residual = obj(&x0);
        (x0, residual, 1)
    } else {
        search(&mut obj, x0, max_evaluations)
    };
    let mut spec = with_params(&base, &best, fit_bit_mass);
    let mut buf = Vec::with_capacity(steps + 1);
    let Some((_, fitted, shape_error)) = scorer.score(&spec, &mut buf) else {
        return Err(CommandError::Usage {
            flag: "SCENARIO".into(),
            value: s.file.display().to_string(),
            allowed: format!(
                "the contact model cannot be scored: a rigid-body contact is too stiff for the run's time step dt = {run_dt:e} s (50 steps per half period; see `dthsim check`)"
            ),
        });
    };
    let Scorer { target, tf, .. } = scorer;
    let mut forces = Vec::with_capacity(steps + 1);
    single_blow(&spec, z, dt, steps, &mut buf, Some(&mut forces));
    let trace = buf
        .iter()
        .zip(&forces)
        .enumerate()
        .map(|(n, (&f, &(fa, fb)))| [n as f64 * dt, target[n], f, fa, fb])
        .collect();
    spec.period_s = base.period_s;
    // Energy into the semi-infinite string: int F v dt = int F² / Z dt.
    let target_string_energy_j = trace_energy(&target, dt, z);
    let fitted_string_energy_j = trace_energy(&buf, dt, z);
    let piston_energy_j = 0.5 * spec.piston.mass_kg() * spec.impact_velocity_m_s.powi(2);
    Ok(Calibration {
        spec,
        target: tf,
        fitted,
        shape_error,
        residual,
        evaluations,
        dt_s: dt,
        run_dt_s: run_dt,
        trace,
        fit,
        target_string_energy_j,
        fitted_string_energy_j,
        piston_energy_j,
        derived_stiffnesses: derived,
    })
}

/// `int F² / Z dt` by the trapezoidal rule.
fn trace_energy(f: &[f64], dt: f64, z: f64) -> f64 {
    let n = f.len();
    if n < 2 {
        return 0.0;
    }
    let inner: f64 = f[1..n - 1].iter().map(|x| x * x).sum();
    dt * (inner + 0.5 * (f[0] * f[0] + f[n - 1] * f[n - 1])) / z
}

/// The fitted blow as CSV text (`t_s,target_n,fitted_n,piston_bit_n,rock_n`).
fn csv_text(c: &Calibration) -> String {
    use std::fmt::Write;
    let mut text = String::from("t_s,target_n,fitted_n,piston_bit_n,rock_n\n");
    for r in &c.trace {
        let _ = writeln!(
            text,
            "{:e},{:e},{:e},{:e},{:e}",
            r[0], r[1], r[2], r[3], r[4]
        );
    }
    text
}

/// Writes the fitted blow as CSV (`t_s,target_n,fitted_n,piston_bit_n,rock_n`); the file
/// appears complete or not at all (written beside it, then renamed: [`crate::output::safe`]).
pub fn write_csv(c: &Calibration, path: &std::path::Path) -> Result<(), CommandError> {
    let p = crate::output::safe::PendingFile::unchecked(path)?;
    write_csv_to(c, p)
}

/// Like [`write_csv`] into an output already checked by the command.
pub fn write_csv_to(
    c: &Calibration,
    p: crate::output::safe::PendingFile,
) -> Result<(), CommandError> {
    p.write_all_and_commit(csv_text(c).as_bytes(), "calibration CSV")
        .map_err(CommandError::from)
}

/// Draws the target and fitted pulses with `F_a` and `F_b` (SVG).
pub fn write_plot(c: &Calibration, path: &std::path::Path) -> Result<(), CommandError> {
    use crate::validation::plot::{line_plot, Curve};
    let end = c
        .trace
        .iter()
        .rposition(|r| r[1] > 0.0 || r[2] > 0.0 || r[3] > 0.0 || r[4] > 0.0)
        .map_or(c.trace.len(), |i| (i + i / 10 + 2).min(c.trace.len()));
    // at most ~1500 points per curve (the figure stays small)
    let stride = end.div_ceil(1500).max(1);
    let curve = |label, col: usize, colour, dashed| Curve {
        label,
        points: c.trace[..end]
            .iter()
            .step_by(stride)
            .map(|r| (1e3 * r[0], 1e-3 * r[col]))
            .collect(),
        colour,
        dashed,
    };
    // the fitted pulse moved to the target's start, as the shape error compares them
    let first = |col: usize| c.trace.iter().position(|r| r[col] > 0.0).unwrap_or(0);
    let shift = first(2) as isize - first(1) as isize;
    let aligned = Curve {
        label: "fitted, moved to the target's start",
        points: c
            .trace
            .iter()
            .enumerate()
            .step_by(stride)
            .filter_map(|(n, r)| {
                let m = n as isize + shift;
                (m >= 0 && (m as usize) < c.trace.len() && n < end)
                    .then(|| (1e3 * r[0], 1e-3 * c.trace[m as usize][2]))
            })
            .collect(),
        colour: 4,
        dashed: false,
    };
    line_plot(
        path,
        "Contact model vs target pulse (one blow)",
        "t (ms)",
        "force (kN)",
        &[
            curve("F_a piston on bit", 3, 0, false),
            curve("F_b rock on bit", 4, 2, false),
            curve("target (scenario excitation)", 1, 5, false),
            curve("fitted: force on the string (paper's +F)", 2, 1, false),
            aligned,
        ],
        false,
    )
    .map_err(CommandError::Io)
}

/// The report `dthsim calibrate` prints.
pub fn report(c: &Calibration) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let e = |a: f64, b: f64| 100.0 * (a - b) / b;
    let (t, f) = (&c.target, &c.fitted);
    let _ = writeln!(
        o,
        "calibration of the contact model against the target pulse ({} single-blow evaluations, dt = {:.3e} s; contacts resolved by the run's dt = {:.3e} s)",
        c.evaluations, c.dt_s, c.run_dt_s
    );
    let _ = writeln!(o, "  feature      target         fitted         error");
    for (name, unit, target, fitted) in [
        ("duration", "s", t.duration_s, f.duration_s),
        ("peak", "N", t.peak_n, f.peak_n),
        ("impulse", "Ns", t.impulse_n_s, f.impulse_n_s),
    ] {
        let _ = writeln!(
            o,
            "  {name:<13}{target:.4e} {unit:<2}  {fitted:.4e} {unit:<2}  {:+.2} %",
            e(fitted, target)
        );
    }
    let _ = writeln!(
        o,
        "  shape (relative L2 after aligning starts): {:.2} %",
        100.0 * c.shape_error
    );
    let _ = writeln!(
        o,
        "  residual (sum of squared relative errors): {:.4e}",
        c.residual
    );
    let _ = writeln!(
        o,
        "energy into the string (semi-infinite, int F² dt / Z): target {:.1} J, fitted {:.1} J; piston kinetic energy {:.1} J",
        c.target_string_energy_j, c.fitted_string_energy_j, c.piston_energy_j
    );
    // The string's energy is a quadrature of the sampled force, the piston's is exact: a
    // matched striker, which gives the string all its energy, reads 1 to the quadrature's
    // error (579.9 J of 579.9 J), so only a ratio above 1 + ENERGY_NOTE_MARGIN is noted.
    if c.fitted_string_energy_j > (1.0 + ENERGY_NOTE_MARGIN) * c.piston_energy_j {
        let _ = writeln!(
            o,
            "  note: the fitted force gives the string {:.2} times the piston's energy: possible only with string_load = \"net_force\", which does not take the string's work from the train",
            c.fitted_string_energy_j / c.piston_energy_j
        );
    }
    if c.target_string_energy_j > (1.0 + ENERGY_NOTE_MARGIN) * c.piston_energy_j {
        let _ = writeln!(
            o,
            "  note: the target pulse needs at least {:.1} J per blow; this piston has {:.1} J (at {:.2} m/s it needs >= {:.2} kg)",
            c.target_string_energy_j,
            c.piston_energy_j,
            c.spec.impact_velocity_m_s,
            2.0 * c.target_string_energy_j / c.spec.impact_velocity_m_s.powi(2)
        );
    }
    parameter_lines(c, &mut o);
    o
}

/// The parameters block of the report (a striker has only its law against the string; a law
/// the scenario left to the rod-on-rod rule says so).
fn parameter_lines(c: &Calibration, o: &mut String) {
    use std::fmt::Write;
    let s = &c.spec;
    let _ = writeln!(
        o,
        "{}",
        if c.fit == Fit::None {
            "parameters (the scenario's, not fitted: --no-fit):"
        } else {
            "fitted parameters (paste into the [contact] tables):"
        }
    );
    if let crate::contact::StringLoad::Striker(law) = &s.string_load {
        let _ = writeln!(
            o,
            "  [contact.piston_string] stiffness_n_m = {:.4e}",
            law.stiffness_n_m
        );
    } else {
        let _ = writeln!(
            o,
            "  [contact.rock]        loading_stiffness_n_m = {:.4e}, unloading_stiffness_n_m = {:.4e}",
            s.rock.loading_stiffness_n_m, s.rock.unloading_stiffness_n_m
        );
        let _ = writeln!(
            o,
            "  [contact.piston_bit]  stiffness_n_m = {:.4e}",
            s.piston_bit.stiffness_n_m
        );
    }
    if c.fit == Fit::StiffnessesAndBitMass {
        let _ = writeln!(
            o,
            "  [contact.bit]         kind = \"rigid\", mass_kg = {:.4}",
            s.bit.mass_kg()
        );
    }
    match &s.string_load {
        StringLoad::Contact(law) => {
            let _ = writeln!(
                o,
                "  [contact.bit_string]  stiffness_n_m = {:.4e}",
                law.stiffness_n_m
            );
        }
        StringLoad::NetForce => {
            let _ = writeln!(
                o,
                "  (string_load = \"net_force\": the string carries max(F_b - F_a, 0); no bit-string contact)"
            );
        }
        StringLoad::Striker(_) => {}
    }
    for (key, k) in &c.derived_stiffnesses {
        let _ = writeln!(
            o,
            "  ({key} left out in the scenario: {} the rod-on-rod value {k:.4e} N/m of the run's meshes, docs/physics.md §7.2)",
            if c.fit == Fit::None { "scored with" } else { "fit started from" }
        );
    }
}
