//! Validation of the time-domain FE solution against the analytic modal solution of the paper
//! (Eqs. 19-25 with the errata of docs/physics.md §4) at the paper's four lengths.
//!
//! For each case the time-domain run starts from rest and runs until *steady*: the slowest
//! mode (the fundamental) has decayed to `exp(-7) = 0.09 %` of its initial transient, i.e. for
//! `t_end = ceil(7 / (zeta omega_1) / T) T` (whole periods). The last period is compared with
//! (b) the FE steady state in the frequency domain on the same mesh ([`frequency`]), (c) the
//! analytic mode-acceleration series and the closed-form hysteretic transfer function, and (d)
//! the paper's truncation (50 modes, 1000 harmonics). The whole transient is compared with the
//! analytic transient from rest (modal Duhamel, exact per step).

pub mod frequency;
pub mod plot;

use std::fmt::Write;
use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;

use crate::analytic::{
    mode_acceleration_modes, peak_to_peak, ModalDamping, Phasors, Response, SteadyMethod,
    SteadyState, Transient,
};
use crate::case::{Case, RunSettings};
use crate::modal::FeModes;
use crate::scenario::{Damping, Scenario};
use crate::solver::exact::simulate_exact;
use crate::solver::{simulate_with_modes, FieldFrame, Observer, ProbeSpec, RunSpec, Sample};
use frequency::{fe_steady_phasors, Functional};
use plot::{line_plot, line_plot_with, stem_panels, Curve, Legend, Panel, PlotOptions};

/// Harmonics of the references (the paper's 1000).
pub const HARMONICS: usize = 1000;
/// Samples per period of the fine-grid reference peak-to-peak values.
pub const FINE_SAMPLES: usize = 1 << 14;
/// Decay times of the fundamental after which a run counts as steady.
pub const STEADY_DECAY_TIMES: f64 = 7.0;
/// Simulated time per case of `validate --quick`, s (10 impacts).
pub const QUICK_DURATION_S: f64 = 0.5;
/// Periods per point of the build-up envelope.
pub const ENVELOPE_BLOCK: usize = 10;
/// Probe depth as a fraction of the length (off the even modes' stress node at l/2).
pub const PROBE_FRACTION: f64 = 0.3;

/// Results of one length.
#[derive(Debug, Clone, Default)]
pub struct CaseResult {
    /// Scenario name.
    pub name: String,
    /// String length, m.
    pub length_m: f64,
    /// Elements, mass, dt, estimated frequency error.
    pub elements: usize,
    /// Mass matrix name.
    pub mass: String,
    /// Time step, s.
    pub dt_s: f64,
    /// Estimated frequency error of the discretisation.
    pub estimated_error: f64,
    /// Simulated time, s.
    pub t_end_s: f64,
    /// Periods simulated.
    pub periods: usize,
    /// Steady peak-to-peak stress at 0.3 l, Pa: time domain, FE frequency domain, analytic
    /// mode acceleration, hysteretic closed form, paper truncation.
    pub stress_pp: [f64; 5],
    /// Same for the relative bottom displacement, m.
    pub disp_pp: [f64; 5],
    /// Peak-to-peak of the average-acceleration scheme's exact steady state (warped FE
    /// frequency domain) at the run's sample times: stress, displacement.
    pub scheme_pp: [Option<f64>; 2],
    /// Change of the time-domain peak-to-peak stress over the last period, relative.
    pub last_period_change: f64,
    /// RMS of (time domain - analytic transient) over the whole run / steady p2p: stress.
    pub transient_rms_stress: f64,
    /// Same for the relative bottom displacement.
    pub transient_rms_disp: f64,
    /// (e) The same mesh exact in time: steady peak-to-peak stress at 0.3 l and relative
    /// bottom displacement over the last period.
    pub exact_pp: [f64; 2],
    /// RMS over the whole run of ((e) - analytic transient) / steady p2p: stress,
    /// displacement (the mesh's error alone).
    pub exact_transient_rms: [f64; 2],
    /// RMS over the whole run of ((a) - (e)) / steady p2p: stress, displacement (the step's
    /// error alone).
    pub step_rms: [f64; 2],
    /// Wall time of (e), s.
    pub exact_wall_s: f64,
    /// Mode count of the mode-acceleration reference.
    pub ma_modes: usize,
    /// Mode count of the analytic transient.
    pub transient_modes: usize,
    /// Wall time of the case, s.
    pub wall_s: f64,
    /// Wall time per DOF-step of the time loop, ns.
    pub ns_per_dof_step: f64,
    /// Last period: (t within the period, [TD, FD, MA, truncated]) stress, Pa.
    pub last_stress: Vec<(f64, [f64; 4])>,
    /// Last period: displacement, m.
    pub last_disp: Vec<(f64, [f64; 4])>,
    /// Per-period peak-to-peak stress: (t, TD, analytic transient).
    pub envelope: Vec<(f64, f64, f64)>,
    /// Stress harmonic amplitudes |H_n| of the analytic steady state, (f, amplitude).
    pub spectrum: Vec<(f64, f64)>,
}

#[derive(Default)]
struct Collect {
    t: Vec<f64>,
    stress: Vec<f64>,
    disp: Vec<f64>,
}

impl Observer for Collect {
    fn sample(&mut self, s: &Sample) -> crate::solver::ObserverResult {
        self.t.push(s.t_s);
        self.stress.push(s.probe_stress_pa[0]);
        self.disp.push(s.bottom_u_rel_m);
        Ok(())
    }
    fn field(&mut self, _f: &FieldFrame) -> crate::solver::ObserverResult {
        Ok(())
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b) / b
}

/// Outcome of one accuracy check of the validation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CheckStatus {
    /// Measured within the tolerance.
    Pass,
    /// Measured outside the tolerance: the installation or a change is wrong.
    Fail,
    /// Not evaluated in this mode (e.g. `--quick` does not reach the steady state).
    NotChecked,
}

impl std::fmt::Display for CheckStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            CheckStatus::Pass => "pass",
            CheckStatus::Fail => "**FAIL**",
            CheckStatus::NotChecked => "not checked (--quick: not steady)",
        })
    }
}

/// One accuracy check: what is compared, the worst measured value, and the outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// What is compared, with its tolerance.
    pub name: String,
    /// The worst case over the paper's lengths.
    pub measured: String,
    /// Pass, fail, or not evaluated.
    pub status: CheckStatus,
}

/// The accuracy checks of a validation (tolerances from the issue that set them; each is a
/// statement about the solver's correctness, so a failure is an error, not a goal missed).
/// The steady-state checks need the full run (`quick = false`).
pub fn accuracy_checks(results: &[CaseResult], quick: bool) -> Vec<Check> {
    let worst =
        |f: &dyn Fn(&CaseResult) -> f64| results.iter().map(f).fold(0.0f64, |a, b| a.max(b.abs()));
    let t1 = worst(&|c| rel(c.stress_pp[0], c.stress_pp[2]));
    let t2 = worst(&|c| c.transient_rms_stress.max(c.transient_rms_disp));
    let t3b = worst(&|c| c.scheme_pp[0].map_or(f64::INFINITY, |p| rel(c.stress_pp[0], p)));
    let t4 = worst(&|c| rel(c.stress_pp[3], c.stress_pp[2]));
    let status = |ok: bool, steady: bool| {
        if steady && quick {
            CheckStatus::NotChecked
        } else if ok {
            CheckStatus::Pass
        } else {
            CheckStatus::Fail
        }
    };
    vec![
        Check {
            name: "steady p2p stress, TD vs analytic, within 1 %".into(),
            measured: pct(t1),
            status: status(t1 <= 0.01, true),
        },
        Check {
            name: "whole transient within 2 % RMS of steady p2p".into(),
            measured: format!("{t2:.3e}"),
            status: status(t2 <= 0.02, false),
        },
        Check {
            name: "TD vs the scheme's own FE steady state (same mesh and step) within 0.2 %".into(),
            measured: pct(t3b),
            status: status(t3b <= 0.002, true),
        },
        Check {
            name: "closed form vs mode acceleration within 0.1 %".into(),
            measured: pct(t4),
            status: status(t4 <= 0.001, false),
        },
    ]
}

/// The validated inputs of a case.
struct Inputs {
    zeta: f64,
    rod: crate::model::Section,
    period: f64,
    pp: crate::excitation::PiecewisePolynomial,
    series: crate::excitation::FourierSeries,
    l: f64,
    x: f64,
    a: f64,
    t_end: f64,
    periods: usize,
}

fn inputs(s: &Scenario, duration_override: Option<f64>) -> Result<Inputs, String> {
    let zeta = match s.damping {
        Damping::Modal { ratio } => ratio,
        _ => {
            return Err(format!(
                "{}: validation needs damping.kind = \"modal\"",
                s.file.display()
            ))
        }
    };
    let rod = s
        .string
        .as_uniform()
        .ok_or_else(|| format!("{}: validation needs a uniform string", s.file.display()))?;
    let period = s.excitation.period_s().ok_or_else(|| {
        format!(
            "{}: validation needs a periodic excitation",
            s.file.display()
        )
    })?;
    let pp = s
        .excitation
        .as_piecewise_polynomial()
        .ok_or_else(|| {
            format!(
                "{}: validation needs a piecewise-polynomial excitation",
                s.file.display()
            )
        })?
        .clone();
    let series = s.excitation.fourier(HARMONICS).map_err(|e| e.to_string())?;
    let l = rod.length_m;
    let a = rod.wave_speed_m_s();
    let w1 = std::f64::consts::PI * a / l;
    let steady_t = (STEADY_DECAY_TIMES / (zeta * w1) / period).ceil() * period;
    let t_end = duration_override.unwrap_or(steady_t);
    Ok(Inputs {
        zeta,
        rod,
        period,
        pp,
        series,
        l,
        x: PROBE_FRACTION * l,
        a,
        t_end,
        periods: (t_end / period).round() as usize,
    })
}

/// The steady references of a case: [FE-FD, MA, closed form, paper truncation] for the stress
/// at `x` and the bottom displacement, and the mode count of the MA series.
fn references(
    inp: &Inputs,
    model: &crate::model::FeModel,
    modes: &FeModes,
) -> Result<(Vec<Phasors>, Vec<Phasors>, usize), String> {
    let (x, l) = (inp.x, inp.l);
    let damping = ModalDamping::Constant(inp.zeta);
    let build = |m: SteadyMethod| {
        SteadyState::new(&inp.rod, &inp.series, &damping, m).map_err(|e| e.to_string())
    };
    // Mode count of the mode-acceleration series from its a-priori tail bound (conservative)
    // at 1e-4 of the response, ten times below the tightest comparison (0.1 %); the response
    // scale comes from the closed form, which costs O(harmonics).
    let hy = build(SteadyMethod::Hysteretic {
        harmonics: HARMONICS,
    })?;
    let scale = peak_to_peak(
        &hy.phasors(Response::StressPa { x_m: x })
            .map_err(|e| e.to_string())?
            .period(1024),
    );
    let ma_modes =
        mode_acceleration_modes(&inp.rod, &inp.series, &damping, HARMONICS, 1e-4 * scale)
            .map_err(|e| e.to_string())?;
    let ma = build(SteadyMethod::ModeAcceleration {
        modes: ma_modes,
        harmonics: HARMONICS,
    })?;
    let tr = build(SteadyMethod::Truncated {
        modes: 50,
        harmonics: HARMONICS,
    })?;
    let ph = |st: &SteadyState, r: Response| st.phasors(r).map_err(|e| e.to_string());
    let sx = Functional::stress_at(model, x).ok_or("probe")?;
    let ub = Functional::displacement_at(model, l).ok_or("probe")?;
    let stress_ref: Vec<Phasors> = vec![
        fe_steady_phasors(model, modes, inp.zeta, &inp.series, &sx, None),
        ph(&ma, Response::StressPa { x_m: x })?,
        ph(&hy, Response::StressPa { x_m: x })?,
        ph(&tr, Response::StressPa { x_m: x })?,
    ];
    let disp_ref: Vec<Phasors> = vec![
        fe_steady_phasors(model, modes, inp.zeta, &inp.series, &ub, None),
        ph(&ma, Response::DisplacementM { x_m: l })?,
        ph(&hy, Response::DisplacementM { x_m: l })?,
        ph(&tr, Response::DisplacementM { x_m: l })?,
    ];
    Ok((stress_ref, disp_ref, ma_modes))
}

/// Indices of the samples in the last period and in the one before it.
fn last_periods(obs: &Collect, t_last: f64, period: f64) -> (Vec<usize>, Vec<usize>) {
    let last = (0..obs.t.len())
        .filter(|&i| obs.t[i] > t_last - period)
        .collect();
    let prev = (0..obs.t.len())
        .filter(|&i| obs.t[i] > t_last - 2.0 * period && obs.t[i] <= t_last - period)
        .collect();
    (last, prev)
}

fn td_pp(v: &[f64], idx: &[usize]) -> f64 {
    peak_to_peak(&idx.iter().map(|&i| v[i]).collect::<Vec<_>>())
}

/// The last period's curves for the figures: (t within the period, [TD, FD, MA, truncated]).
fn last_curves(
    obs_v: &[f64],
    t: &[f64],
    last: &[usize],
    t_start: f64,
    refs: &[Phasors],
) -> Vec<(f64, [f64; 4])> {
    last.iter()
        .step_by(4)
        .map(|&i| {
            let ti = t[i];
            (
                ti - t_start,
                [obs_v[i], refs[0].at(ti), refs[1].at(ti), refs[3].at(ti)],
            )
        })
        .collect()
}

/// Whole-run comparisons with the analytic transient: (TD RMS stress, disp; exact RMS stress,
/// disp; TD vs exact RMS stress, disp; mode count; build-up envelope).
struct TransientCmp {
    rms: [f64; 6],
    modes: usize,
    envelope: Vec<(f64, f64, f64)>,
}

fn transient_compare(
    inp: &Inputs,
    f_max: f64,
    obs: &Collect,
    exact: &Collect,
    pp: [f64; 2],
) -> Result<TransientCmp, String> {
    let damping = ModalDamping::Constant(inp.zeta);
    let transient_modes = ((2.0 * f_max / (inp.a / (2.0 * inp.l))).ceil() as usize).max(50);
    let transient =
        Transient::new(&inp.rod, &inp.pp, &damping, transient_modes).map_err(|e| e.to_string())?;
    let idx: Vec<usize> = (0..obs.t.len()).step_by(2).collect();
    let times: Vec<f64> = idx.iter().map(|&i| obs.t[i]).collect();
    let an = transient.sample(inp.x, &times).map_err(|e| e.to_string())?;
    let rms = |td: &[f64], reference: &dyn Fn(usize) -> f64, scale: f64| {
        let s2: f64 = idx
            .iter()
            .enumerate()
            .map(|(k, &i)| (td[i] - reference(k)).powi(2))
            .sum();
        (s2 / idx.len() as f64).sqrt() / scale
    };
    let same_grid = exact.t.len() == obs.t.len();
    let ex = |v: &[f64], k: usize| if same_grid { v[idx[k]] } else { f64::NAN };
    let r = [
        rms(&obs.stress, &|k| an.stress_pa[k], pp[0]),
        rms(&obs.disp, &|k| an.bottom_relative_displacement_m[k], pp[1]),
        rms(&exact.stress, &|k| an.stress_pa[k], pp[0]),
        rms(
            &exact.disp,
            &|k| an.bottom_relative_displacement_m[k],
            pp[1],
        ),
        rms(&obs.stress, &|k| ex(&exact.stress, k), pp[0]),
        rms(&obs.disp, &|k| ex(&exact.disp, k), pp[1]),
    ];
    // Build-up envelope: per block of ENVELOPE_BLOCK periods, the largest per-period
    // peak-to-peak of the samples (outside the dense last periods the run is sampled every
    // `sample_every` steps, which can miss a sharp peak in any one period; the sampling phase
    // drifts from period to period, so the block maximum recovers the envelope).
    let mut envelope = Vec::with_capacity(inp.periods / ENVELOPE_BLOCK + 1);
    let mut start = 0;
    let mut block = (0.0f64, 0.0f64);
    for p in 0..inp.periods {
        let t_hi = (p + 1) as f64 * inp.period;
        let mut end = start;
        while end < idx.len() && times[end] < t_hi {
            end += 1;
        }
        if end > start {
            let td: Vec<f64> = idx[start..end].iter().map(|&i| obs.stress[i]).collect();
            block.0 = block.0.max(peak_to_peak(&td));
            block.1 = block.1.max(peak_to_peak(&an.stress_pa[start..end]));
        }
        if (p + 1) % ENVELOPE_BLOCK == 0 || p + 1 == inp.periods {
            envelope.push((t_hi, block.0, block.1));
            block = (0.0, 0.0);
        }
        start = end;
    }
    Ok(TransientCmp {
        rms: r,
        modes: transient_modes,
        envelope,
    })
}

/// Runs one validation case. `duration_override`: simulate this long instead of until steady
/// (the `--quick` mode). Four solutions: (a) the time domain (the scenario's method), (b) the
/// FE frequency domain, (c) the analytic references, and (e) the same mesh exact in time
/// (`crate::solver::exact`), which splits (a)'s error into the mesh's and the step's.
pub fn run_case(s: &Scenario, duration_override: Option<f64>) -> Result<CaseResult, String> {
    let t0 = Instant::now();
    let inp = inputs(s, duration_override)?;
    let (period, x, zeta) = (inp.period, inp.x, inp.zeta);

    // Time domain.
    let case = Case::from_scenario(s).map_err(|e| e.to_string())?;
    let (plan, model) = (&case.plan, &case.model);
    let modes = FeModes::compute(model, model.dof_count()).map_err(|e| e.to_string())?;
    let per_period = (period / plan.dt_s).round() as u64;
    let spec = case.run_spec_with_probes(
        &RunSettings {
            duration_s: inp.t_end,
            sample_every: (per_period / 400).max(1),
            field_every: 0,
            dense_from_s: inp.t_end - 2.0 * period,
            field_stride: 1,
        },
        vec![ProbeSpec {
            name: "x0.3l".into(),
            depth_m: x,
        }],
    );
    let exc = &s.excitation;
    let force = |t: f64| exc.force(t);
    // (a) and (e) (the same mesh, exact in time, at the same sample times) and the references
    // are independent: run side by side.
    let ((td, ex), refs) = rayon::join(
        || {
            rayon::join(
                || {
                    let mut obs = Collect::default();
                    simulate_with_modes(model, &spec, Some(&modes), &force, &mut obs, None)
                        .map(|stats| (obs, stats))
                        .map_err(|e| e.to_string())
                },
                || {
                    let t_ex = Instant::now();
                    let mut exact = Collect::default();
                    simulate_exact(model, &spec, Some(&inp.pp), &mut exact, None)
                        .map(|_| (exact, t_ex.elapsed().as_secs_f64()))
                        .map_err(|e| e.to_string())
                },
            )
        },
        || references(&inp, model, &modes),
    );
    let ((obs, stats), (exact, exact_wall_s)) = (td?, ex?);
    let t_last = stats.t_end_s;
    let (stress_ref, disp_ref, ma_modes) = refs?;
    // The warped FE steady state is the exact steady state of the average acceleration method.
    let aa = plan.method.method == crate::solver::Method::AverageAcceleration;
    let warp = aa.then_some(plan.dt_s);

    // The last period of the time-domain run (dense samples, every step).
    let (last, prev) = last_periods(&obs, t_last, period);
    let mut stress_pp = [td_pp(&obs.stress, &last), 0.0, 0.0, 0.0, 0.0];
    let mut disp_pp = [td_pp(&obs.disp, &last), 0.0, 0.0, 0.0, 0.0];
    for k in 0..4 {
        stress_pp[k + 1] = peak_to_peak(&stress_ref[k].period(FINE_SAMPLES));
        disp_pp[k + 1] = peak_to_peak(&disp_ref[k].period(FINE_SAMPLES));
    }
    let (last_e, _) = last_periods(&exact, t_last, period);
    let exact_pp = [td_pp(&exact.stress, &last_e), td_pp(&exact.disp, &last_e)];
    let last_period_change = rel(stress_pp[0], td_pp(&obs.stress, &prev));
    // The discrete scheme's own steady state, at the same sample times as the run.
    let (scheme_stress_pp, scheme_disp_pp) = match warp {
        Some(_) => {
            let sx = Functional::stress_at(model, x).ok_or("probe")?;
            let ub = Functional::displacement_at(model, inp.l).ok_or("probe")?;
            let ps = fe_steady_phasors(model, &modes, zeta, &inp.series, &sx, warp);
            let pd = fe_steady_phasors(model, &modes, zeta, &inp.series, &ub, warp);
            let at = |p: &Phasors| {
                peak_to_peak(&last.iter().map(|&i| p.at(obs.t[i])).collect::<Vec<_>>())
            };
            (Some(at(&ps)), Some(at(&pd)))
        }
        None => (None, None),
    };
    let t_start = t_last - period;
    let last_stress = last_curves(&obs.stress, &obs.t, &last, t_start, &stress_ref);
    let last_disp = last_curves(&obs.disp, &obs.t, &last, t_start, &disp_ref);

    // Analytic transient at the (decimated) time-domain sample times.
    let tc = transient_compare(
        &inp,
        plan.max_frequency_hz,
        &obs,
        &exact,
        [stress_pp[2], disp_pp[2]],
    )?;
    let spectrum = stress_ref[1]
        .harmonics
        .iter()
        .enumerate()
        .map(|(n, h)| ((n + 1) as f64 / period, h.norm()))
        .collect();
    Ok(CaseResult {
        name: s.name.clone(),
        length_m: inp.l,
        elements: model.mesh().element_count(),
        mass: plan.mass.name().into(),
        dt_s: plan.dt_s,
        estimated_error: plan.estimated_error,
        t_end_s: t_last,
        periods: inp.periods,
        stress_pp,
        disp_pp,
        last_period_change,
        scheme_pp: [scheme_stress_pp, scheme_disp_pp],
        transient_rms_stress: tc.rms[0],
        transient_rms_disp: tc.rms[1],
        exact_pp,
        exact_transient_rms: [tc.rms[2], tc.rms[3]],
        step_rms: [tc.rms[4], tc.rms[5]],
        exact_wall_s,
        ma_modes,
        transient_modes: tc.modes,
        wall_s: t0.elapsed().as_secs_f64(),
        ns_per_dof_step: stats.ns_per_dof_step,
        last_stress,
        last_disp,
        envelope: tc.envelope,
        spectrum,
    })
}

/// Runs all cases in parallel (one rayon task per case, longest first; each case runs its
/// solutions side by side).
pub fn run_all(scenarios: &[Scenario], quick: bool) -> Result<Vec<CaseResult>, String> {
    let dur = quick.then_some(QUICK_DURATION_S);
    scenarios.par_iter().map(|s| run_case(s, dur)).collect()
}

/// [`run_all`] and, unless `quick`, [`convergence`] side by side (the two are independent).
pub fn run_all_and_convergence(
    scenarios: &[Scenario],
    quick: bool,
) -> Result<(Vec<CaseResult>, Option<Convergence>), String> {
    let (results, conv) = rayon::join(
        || run_all(scenarios, quick),
        || (!quick).then(|| convergence(scenarios)).transpose(),
    );
    Ok((results?, conv?))
}

/// One row of a convergence table.
#[derive(Debug, Clone)]
pub struct ConvergenceRow {
    /// Element count, or time step in seconds.
    pub parameter: f64,
    /// The quantity (peak-to-peak stress, Pa).
    pub value: f64,
    /// Error against the reference (relative), or the change from the previous row.
    pub error: f64,
    /// Observed order from this and the previous row (`log2` of the error ratio).
    pub order: Option<f64>,
}

/// Mesh convergence of the FE steady state (frequency domain, exact in time, so only the
/// spatial error is left) of the peak-to-peak stress at 0.3 l, against the analytic
/// mode-acceleration value: consistent and mixed mass, element counts `n0 * 2^k`.
pub fn mesh_convergence(
    s: &Scenario,
    n0: usize,
    levels: usize,
    harmonics: usize,
) -> Result<MeshTables, String> {
    let zeta = match s.damping {
        Damping::Modal { ratio } => ratio,
        _ => return Err("mesh convergence needs modal damping".into()),
    };
    let rod = s.string.as_uniform().ok_or("uniform string needed")?;
    let series = s.excitation.fourier(harmonics).map_err(|e| e.to_string())?;
    let x = PROBE_FRACTION * rod.length_m;
    let damping = ModalDamping::Constant(zeta);
    let hy = SteadyState::new(
        &rod,
        &series,
        &damping,
        SteadyMethod::Hysteretic { harmonics },
    )
    .map_err(|e| e.to_string())?;
    let scale = peak_to_peak(
        &hy.phasors(Response::StressPa { x_m: x })
            .map_err(|e| e.to_string())?
            .period(1024),
    );
    let m = mode_acceleration_modes(&rod, &series, &damping, harmonics, 1e-6 * scale)
        .map_err(|e| e.to_string())?;
    let ma = SteadyState::new(
        &rod,
        &series,
        &damping,
        SteadyMethod::ModeAcceleration {
            modes: m,
            harmonics,
        },
    )
    .map_err(|e| e.to_string())?;
    let reference = peak_to_peak(
        &ma.stress_period(x, FINE_SAMPLES)
            .map_err(|e| e.to_string())?,
    );
    let mut out = Vec::new();
    for mass in [
        crate::model::MassMatrix::Consistent,
        crate::model::MassMatrix::Mixed,
    ] {
        let rows: Result<Vec<(f64, f64)>, String> = (0..levels)
            .into_par_iter()
            .map(|k| {
                let n = n0 << k;
                let model =
                    Case::with_mesh(s, crate::model::MeshResolution::Elements(n), mass).model;
                let modes =
                    FeModes::compute(&model, model.dof_count()).map_err(|e| e.to_string())?;
                let f = Functional::stress_at(&model, x).ok_or("probe")?;
                let p = fe_steady_phasors(&model, &modes, zeta, &series, &f, None);
                Ok((n as f64, peak_to_peak(&p.period(FINE_SAMPLES))))
            })
            .collect();
        let mut table = Vec::new();
        for (i, (n, v)) in rows?.into_iter().enumerate() {
            let err = (v - reference) / reference;
            let order = (i > 0).then(|| {
                let prev: &ConvergenceRow = &table[i - 1];
                (prev.error.abs() / err.abs()).log2()
            });
            table.push(ConvergenceRow {
                parameter: n,
                value: v,
                error: err,
                order,
            });
        }
        out.push((mass.name().to_string(), table));
    }
    Ok(out)
}

/// Time-step convergence of the time domain (average acceleration) on a fixed coarse mesh:
/// the stress at 0.3 l over the 2nd period from rest, for steps `dt0 / 2^k`; the error of each
/// row is the RMS change from the next finer step (Richardson), normalised by the peak-to-peak.
pub fn time_step_convergence(
    s: &Scenario,
    elements: usize,
    dt0: f64,
    levels: usize,
) -> Result<Vec<ConvergenceRow>, String> {
    let period = s
        .excitation
        .period_s()
        .ok_or("periodic excitation needed")?;
    let model = Case::with_mesh(
        s,
        crate::model::MeshResolution::Elements(elements),
        crate::model::MassMatrix::Consistent,
    )
    .model;
    let modes = FeModes::compute(&model, model.dof_count()).map_err(|e| e.to_string())?;
    let x = PROBE_FRACTION * s.string.length_m();
    let n_out = 2000usize;
    let grid: Vec<f64> = (0..n_out)
        .map(|k| period + period * k as f64 / n_out as f64)
        .collect();
    let runs: Result<Vec<Vec<f64>>, String> = (0..levels)
        .into_par_iter()
        .map(|k| {
            let dt = dt0 / (1u64 << k) as f64;
            let spec = RunSpec {
                method: crate::solver::AlphaParams::average_acceleration(),
                method_name: "average acceleration".into(),
                dt_s: dt,
                duration_s: 2.0 * period,
                sample_every: 1,
                field_every: 0,
                dense_from_s: f64::INFINITY,
                field_stride: 1,
                probes: vec![ProbeSpec {
                    name: "p".into(),
                    depth_m: x,
                }],
                damping: s.damping,
                feed_force_n: 0.0,
            };
            let mut obs = Collect::default();
            let exc = &s.excitation;
            let force = |t: f64| exc.force(t);
            simulate_with_modes(&model, &spec, Some(&modes), &force, &mut obs, None)
                .map_err(|e| e.to_string())?;
            // Linear interpolation onto the common output grid.
            Ok(grid
                .iter()
                .map(|&t| {
                    let i = ((t / dt).floor() as usize).min(obs.t.len() - 2);
                    let w = (t - obs.t[i]) / dt;
                    (1.0 - w) * obs.stress[i] + w * obs.stress[i + 1]
                })
                .collect())
        })
        .collect();
    let runs = runs?;
    let pp = peak_to_peak(runs.last().ok_or("no runs")?);
    let mut rows = Vec::new();
    for k in 0..levels - 1 {
        let rms = (runs[k]
            .iter()
            .zip(&runs[k + 1])
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            / n_out as f64)
            .sqrt()
            / pp;
        let order = (k > 0).then(|| {
            let prev: &ConvergenceRow = &rows[k - 1];
            (prev.error / rms).log2()
        });
        rows.push(ConvergenceRow {
            parameter: dt0 / (1u64 << k) as f64,
            value: peak_to_peak(&runs[k]),
            error: rms,
            order,
        });
    }
    Ok(rows)
}

fn pct(x: f64) -> String {
    format!("{:+.3} %", 100.0 * x)
}

/// Mesh-convergence tables of one case: (mass matrix name, rows).
pub type MeshTables = Vec<(String, Vec<ConvergenceRow>)>;

/// Convergence studies of the full validation.
#[derive(Debug, Clone, Default)]
pub struct Convergence {
    /// (case name, [(mass, rows)]).
    pub mesh: Vec<(String, MeshTables)>,
    /// (case name, elements, rows).
    pub time: Vec<(String, usize, Vec<ConvergenceRow>)>,
}

/// Harmonics of the mesh-convergence study (1 kHz: every mesh of the study resolves them, so
/// the observed orders are asymptotic).
pub const CONVERGENCE_HARMONICS: usize = 50;

/// Runs the convergence studies at the non-resonant 60 m: mesh (frequency domain, exact in time,
/// [`CONVERGENCE_HARMONICS`] harmonics) and time step (time domain, 200 elements).
pub fn convergence(scenarios: &[Scenario]) -> Result<Convergence, String> {
    let mut c = Convergence::default();
    if let Some(s) = scenarios.iter().find(|s| s.name.contains("l4")) {
        c.mesh.push((
            s.name.clone(),
            mesh_convergence(s, 100, 5, CONVERGENCE_HARMONICS)?,
        ));
        let elements = 200;
        c.time.push((
            s.name.clone(),
            elements,
            time_step_convergence(s, elements, 1e-5, 5)?,
        ));
    }
    Ok(c)
}

/// Writes the figures into `dir/figures` and returns the report text.
pub fn write_report(
    results: &[CaseResult],
    conv: Option<&Convergence>,
    dir: &Path,
    quick: bool,
    command: &str,
    wall_s: f64,
) -> Result<String, String> {
    let fig = dir.join("figures");
    std::fs::create_dir_all(&fig).map_err(|e| format!("{}: {e}", fig.display()))?;
    let mut r = String::new();
    let w = &mut r;
    let _ = writeln!(w, "# dthsim validation report\n");
    let _ = writeln!(w, "Regenerate with `{command}` (total wall time of this run: {wall_s:.1} s on this machine, 2 cores).{}\n", if quick { format!(" **Quick mode**: {QUICK_DURATION_S} s of simulated time per case, so the time-domain steady-state columns are NOT steady; only the references and the transient comparison are meaningful.") } else { String::new() });
    let _ = writeln!(w, "Cases: the paper's four lengths (scenarios/paper-*.toml): paper impulse (Eq. 22, printed coefficients), zeta = 0.001 for every mode, f0 = 20 Hz. Each time-domain run uses dthsim's default discretisation (consistent mass, Newmark average acceleration at Courant number 1/sqrt(2), constant modal damping in the full FE modal basis) and starts from rest. **Steady criterion**: the run lasts `ceil(7 / (zeta omega_1) / T)` periods, after which the fundamental's transient has decayed to exp(-7) = 0.09 %; the last period is compared. Stress is probed at x = 0.3 l (even modes have a stress node at l/2); displacement is the bottom's, relative to the rigid-body motion. References use {HARMONICS} harmonics; fine-grid peak-to-peak values use {FINE_SAMPLES} samples per period.\n");
    report_steady_stress(w, results);
    report_displacement_transient(w, results);
    report_exact(w, results);
    report_convergence(w, conv);
    report_checks(w, results, quick, wall_s);
    report_figures(w, results, &fig)?;
    report_spectrum_figure(w, results, &fig)?;
    Ok(r)
}

/// Report: discretisation, steady stress and the scheme's own steady state.
fn report_steady_stress(w: &mut String, results: &[CaseResult]) {
    let _ = writeln!(w, "## Discretisation and runs\n");
    let _ = writeln!(w, "| case | l (m) | elements | mass | dt (s) | est. freq. error | simulated (s) | periods | wall (s) | ns/DOF-step |");
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|");
    for c in results {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {:.4e} | {:+.2e} | {:.2} | {} | {:.1} | {:.2} |",
            c.name,
            c.length_m,
            c.elements,
            c.mass,
            c.dt_s,
            c.estimated_error,
            c.t_end_s,
            c.periods,
            c.wall_s,
            c.ns_per_dof_step
        );
    }
    let _ = writeln!(w, "\n## Steady peak-to-peak stress at x = 0.3 l\n");
    let _ = writeln!(w, "(a) time domain, last period; (b) FE frequency domain, same mesh; (c1) analytic mode acceleration; (c2) analytic closed form (hysteretic); (d) the paper's truncation (50 modes, 1000 harmonics). Relative errors against (c1).\n");
    let _ = writeln!(w, "| case | (a) TD (MPa) | (b) FE-FD (MPa) | (c1) MA (MPa) | (c2) closed form (MPa) | (d) paper 50 modes (MPa) | TD vs MA | TD vs FE-FD | closed form vs MA | paper vs MA | TD change over last period |");
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|");
    for c in results {
        let p = c.stress_pp;
        let _ = writeln!(
            w,
            "| {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {} | {} | {} |",
            c.name,
            p[0] / 1e6,
            p[1] / 1e6,
            p[2] / 1e6,
            p[3] / 1e6,
            p[4] / 1e6,
            pct(rel(p[0], p[2])),
            pct(rel(p[0], p[1])),
            pct(rel(p[3], p[2])),
            pct(rel(p[4], p[2])),
            pct(c.last_period_change)
        );
    }
    let _ = writeln!(
        w,
        "\n### The time loop against the scheme's own steady state\n"
    );
    let _ = writeln!(w, "(b') is the FE frequency-domain solution at the average acceleration method's warped frequencies `(2/dt) tan(Omega dt/2)`: the exact steady state of the discrete scheme on this mesh and step, evaluated at the run's sample times. (a) must agree with it up to the decayed transient (0.09 %) and rounding. (b) vs (c1) is the spatial error alone (consistent mass is stiff by theta²/24); (b') vs (c1) is space and time together, where the default Courant number makes the two cancel.\n");
    let _ = writeln!(w, "| case | (b') scheme steady (MPa) | TD vs (b') | (b') vs MA | (b) vs MA | displacement: TD vs (b') |");
    let _ = writeln!(w, "|---|---|---|---|---|---|");
    for c in results {
        if let [Some(ps), Some(pd)] = c.scheme_pp {
            let _ = writeln!(
                w,
                "| {} | {:.3} | {} | {} | {} | {} |",
                c.name,
                ps / 1e6,
                pct(rel(c.stress_pp[0], ps)),
                pct(rel(ps, c.stress_pp[2])),
                pct(rel(c.stress_pp[1], c.stress_pp[2])),
                pct(rel(c.disp_pp[0], pd))
            );
        }
    }
}

/// Report: steady displacement and the whole transient.
fn report_displacement_transient(w: &mut String, results: &[CaseResult]) {
    let _ = writeln!(w, "\n## Steady peak-to-peak relative bottom displacement\n");
    let _ = writeln!(w, "| case | (a) TD (mm) | (b) FE-FD (mm) | (c1) MA (mm) | (c2) closed form (mm) | (d) paper (mm) | TD vs MA | TD vs FE-FD | closed form vs MA | paper vs MA |");
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|");
    for c in results {
        let p = c.disp_pp;
        let _ = writeln!(
            w,
            "| {} | {:.5} | {:.5} | {:.5} | {:.5} | {:.5} | {} | {} | {} | {} |",
            c.name,
            p[0] * 1e3,
            p[1] * 1e3,
            p[2] * 1e3,
            p[3] * 1e3,
            p[4] * 1e3,
            pct(rel(p[0], p[2])),
            pct(rel(p[0], p[1])),
            pct(rel(p[3], p[2])),
            pct(rel(p[4], p[2]))
        );
    }
    let _ = writeln!(
        w,
        "\n## Whole transient against the analytic transient from rest\n"
    );
    let _ = writeln!(w, "RMS over the whole run of (time domain - analytic modal Duhamel transient), normalised by the steady analytic peak-to-peak.\n");
    let _ = writeln!(
        w,
        "| case | analytic modes | stress RMS / p2p | displacement RMS / p2p |"
    );
    let _ = writeln!(w, "|---|---|---|---|");
    for c in results {
        let _ = writeln!(
            w,
            "| {} | {} | {:.3e} | {:.3e} |",
            c.name, c.transient_modes, c.transient_rms_stress, c.transient_rms_disp
        );
    }
}

/// Report: the fourth solution, the same mesh exact in time.
fn report_exact(w: &mut String, results: &[CaseResult]) {
    let _ = writeln!(
        w,
        "\n## The same mesh exact in time: the mesh's error and the step's, separated\n"
    );
    let _ = writeln!(w, "(e) is the FE semi-discrete system of (a) (same mesh, mass, damping and sample times) integrated exactly in time, mode by mode (`integration.method = \"exact\"`, docs/physics.md §6.1). (e) vs (b) is the decayed transient alone (exact in time on both sides: exp(-7) = 0.09 % at most); (e) vs (c1) is the mesh's error alone; (a) vs (e) is the step's error alone. The RMS columns cover the whole run from rest, normalised by the steady analytic peak-to-peak: (a) - (e) is the step's error, (e) - analytic transient the mesh's.\n");
    let _ = writeln!(w, "| case | (e) exact p2p stress (MPa) | (e) vs (b) FE-FD | (e) vs MA (mesh) | (a) TD vs (e) (step) | displacement: (e) vs MA | displacement: TD vs (e) | RMS (a) - (e): stress, displacement | RMS (e) - analytic: stress, displacement | (e) wall (s) |");
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|");
    for c in results {
        let _ = writeln!(
            w,
            "| {} | {:.3} | {} | {} | {} | {} | {} | {:.3e}, {:.3e} | {:.3e}, {:.3e} | {:.1} |",
            c.name,
            c.exact_pp[0] / 1e6,
            pct(rel(c.exact_pp[0], c.stress_pp[1])),
            pct(rel(c.exact_pp[0], c.stress_pp[2])),
            pct(rel(c.stress_pp[0], c.exact_pp[0])),
            pct(rel(c.exact_pp[1], c.disp_pp[2])),
            pct(rel(c.disp_pp[0], c.exact_pp[1])),
            c.step_rms[0],
            c.step_rms[1],
            c.exact_transient_rms[0],
            c.exact_transient_rms[1],
            c.exact_wall_s
        );
    }
}

/// Report: mesh and time-step convergence.
fn report_convergence(w: &mut String, conv: Option<&Convergence>) {
    if let Some(conv) = conv {
        let _ = writeln!(
            w,
            "\n## Mesh convergence (FE frequency domain, exact in time: spatial error only)\n"
        );
        let _ = writeln!(w, "Peak-to-peak stress at 0.3 l of the non-resonant 60 m string under the first {CONVERGENCE_HARMONICS} harmonics of the pulse (up to 1 kHz), against the analytic mode-acceleration value with the same harmonics; observed order = log2 of the error ratio of successive meshes (theory: 2 for consistent mass, 4 for mixed mass). At a resonant length the amplitude error is the frequency error amplified by up to 1/(2 zeta) = 500, so orders there are asymptotic only once the resonant harmonics' frequency error is well below zeta, which is why the study uses the non-resonant length; the headline comparison above uses all 1000 harmonics.\n");
        for (case, tables) in &conv.mesh {
            for (mass, rows) in tables {
                let _ = writeln!(w, "**{case}, {mass} mass**\n\n| elements | p2p stress (MPa) | error vs analytic | observed order |\n|---|---|---|---|");
                for r in rows {
                    let _ = writeln!(
                        w,
                        "| {} | {:.4} | {} | {} |",
                        r.parameter,
                        r.value / 1e6,
                        pct(r.error),
                        r.order
                            .map(|o| format!("{o:.2}"))
                            .unwrap_or_else(|| "-".into())
                    );
                }
                let _ = writeln!(w);
            }
        }
        for (case, elements, rows) in &conv.time {
            let _ = writeln!(w, "## Time-step convergence (time domain, average acceleration)\n\n{case}, {elements} elements, consistent mass, modal damping: stress at 0.3 l over the second period from rest; the error of a step is the RMS change to the next finer step, normalised by the peak-to-peak (theory: order 2).\n\n| dt (s) | p2p stress (MPa) | RMS change to dt/2 | observed order |\n|---|---|---|---|");
            for r in rows {
                let _ = writeln!(
                    w,
                    "| {:.4e} | {:.4} | {:.3e} | {} |",
                    r.parameter,
                    r.value / 1e6,
                    r.error,
                    r.order
                        .map(|o| format!("{o:.2}"))
                        .unwrap_or_else(|| "-".into())
                );
            }
        }
    }
}

/// Report: accuracy checks and reported figures.
fn report_checks(w: &mut String, results: &[CaseResult], quick: bool, wall_s: f64) {
    // Accuracy checks (pass/fail) and performance goals (reported).
    let _ = writeln!(
        w,
        "\n## Accuracy checks (pass or fail; `validate` exits 1 on a failure)\n"
    );
    let _ = writeln!(
        w,
        "| check | measured (worst case) | result |\n|---|---|---|"
    );
    for c in accuracy_checks(results, quick) {
        let _ = writeln!(w, "| {} | {} | {} |", c.name, c.measured, c.status);
    }
    let _ = writeln!(w, "\n## Reported, not checked\n");
    let _ = writeln!(w, "| figure | measured | note |\n|---|---|---|");
    let worst =
        |f: &dyn Fn(&CaseResult) -> f64| results.iter().map(f).fold(0.0f64, |a, b| a.max(b.abs()));
    let t3 = worst(&|c| rel(c.stress_pp[0], c.stress_pp[1]));
    let t5 = worst(&|c| rel(c.stress_pp[4], c.stress_pp[2]));
    let _ = writeln!(
        w,
        "| TD vs FE frequency domain (same mesh, exact in time) | {} | the default scheme's accuracy comes from the cancellation of the mesh's and the step's errors (docs/physics.md §6); the same mesh exact in time keeps the mesh's error alone |",
        pct(t3)
    );
    let _ = writeln!(
        w,
        "| the paper's 50-mode truncation vs mode acceleration | off by up to {} | why the paper's figures are low |",
        pct(t5)
    );
    let _ = writeln!(
        w,
        "| wall time of this validate ({}) | {wall_s:.1} s | performance goal: full under 2 min, --quick under 15 s ({}); see BENCHMARKS.md |",
        if quick { "--quick" } else { "full" },
        if (quick && wall_s < 15.0) || (!quick && wall_s < 120.0) {
            "reached"
        } else {
            "not reached on this machine"
        }
    );
}

/// Report and figures: modes against length, and per case the last period and build-up.
fn report_figures(w: &mut String, results: &[CaseResult], fig: &Path) -> Result<(), String> {
    // Figures.
    let _ = writeln!(w, "\n## Figures\n");
    // Figure 7: modal frequencies against length, with the impulse harmonics.
    let wave = (2.06e11f64 / 7850.0).sqrt();
    let mut curves = Vec::new();
    let labels: Vec<String> = (1..=8).map(|i| format!("mode {i}")).collect();
    for i in 1..=8usize {
        curves.push(Curve {
            label: &labels[i - 1],
            points: (0..=380)
                .map(|k| {
                    let l = 10.0 + 0.5 * k as f64;
                    (l, i as f64 * wave / (2.0 * l))
                })
                .filter(|p| p.1 <= 200.0)
                .collect(),
            // eight distinct colours, none of them the harmonics' grey (palette index 5)
            colour: [0, 1, 2, 3, 4, 6, 7, 8][i - 1],
            dashed: false,
        });
    }
    // the harmonics: thin grey lines, each labelled at its right end (first point)
    let hl: Vec<String> = (1..=10).map(|n| format!("{n} f0")).collect();
    for n in 1..=10usize {
        curves.push(Curve {
            label: &hl[n - 1],
            points: vec![(200.0, 20.0 * n as f64), (10.0, 20.0 * n as f64)],
            colour: 5,
            dashed: false,
        });
    }
    let f7 = fig.join("fig7_modes_vs_length.svg");
    line_plot_with(
        &f7,
        "Modal frequencies f_i = i a / (2 l) (colours) and harmonics n f0 (grey, f0 = 20 Hz)",
        "string length l (m)",
        "frequency (Hz)",
        &curves,
        PlotOptions {
            y_log: false,
            legend: Legend::Direct,
        },
    )?;
    let _ = writeln!(
        w,
        "![modal frequencies against length](figures/fig7_modes_vs_length.svg)\n"
    );
    let _ = writeln!(w, "Resonant lengths (Eq. 27, l = i a / (2 n f0)) lie where a mode curve crosses a harmonic line: 128.07 m (n = i = 1), 85.38 m (n = 3, i = 2), 64.03 m (n = 2, i = 1); 60 m is off every crossing.\n");
    for c in results {
        let names = [
            "(a) time domain",
            "(b) FE frequency domain",
            "(c) analytic (mode acceleration)",
            "(d) paper truncation",
        ];
        let mk = |data: &[(f64, [f64; 4])], scale: f64| -> Vec<Curve<'static>> {
            (0..4)
                .map(|k| Curve {
                    label: names[k],
                    points: data.iter().map(|(t, v)| (t * 1e3, v[k] * scale)).collect(),
                    colour: k,
                    dashed: k == 0,
                })
                .collect()
        };
        let fs = fig.join(format!("stress_last_period_{}.svg", c.name));
        line_plot(
            &fs,
            &format!("{}: stress at x = 0.3 l over the last period", c.name),
            "time within the period (ms)",
            "stress (MPa)",
            &mk(&c.last_stress, 1e-6),
            false,
        )?;
        let fd = fig.join(format!("displacement_last_period_{}.svg", c.name));
        line_plot(
            &fd,
            &format!(
                "{}: relative bottom displacement over the last period",
                c.name
            ),
            "time within the period (ms)",
            "displacement (mm)",
            &mk(&c.last_disp, 1e3),
            false,
        )?;
        let fe = fig.join(format!("buildup_{}.svg", c.name));
        let env = vec![
            Curve {
                label: "time domain",
                points: c.envelope.iter().map(|e| (e.0, e.1 / 1e6)).collect(),
                colour: 0,
                dashed: false,
            },
            Curve {
                label: "analytic transient",
                points: c.envelope.iter().map(|e| (e.0, e.2 / 1e6)).collect(),
                colour: 1,
                dashed: true,
            },
        ];
        line_plot(
            &fe,
            &format!(
                "{}: build-up of the peak-to-peak stress at 0.3 l, per period",
                c.name
            ),
            "time (s)",
            "peak-to-peak stress (MPa)",
            &env,
            false,
        )?;
        let _ = writeln!(w, "### {} (l = {} m)\n", c.name, c.length_m);
        let _ = writeln!(w, "![stress](figures/stress_last_period_{n}.svg)\n![displacement](figures/displacement_last_period_{n}.svg)\n![build-up](figures/buildup_{n}.svg)\n", n = c.name);
    }
    Ok(())
}

/// Report and figure: the stress spectrum of each length.
fn report_spectrum_figure(
    w: &mut String,
    results: &[CaseResult],
    fig: &Path,
) -> Result<(), String> {
    // Figure 9: one panel per length, the harmonic amplitudes as stems (a line through them
    // would suggest values between the harmonics), in MPa on one shared log axis.
    let spec_names: Vec<String> = results
        .iter()
        .map(|c| format!("{} (l = {} m)", c.name, c.length_m))
        .collect();
    let panels: Vec<Panel> = results
        .iter()
        .zip(&spec_names)
        .map(|(c, name)| Panel {
            name,
            points: c
                .spectrum
                .iter()
                .take(250)
                .map(|&(f, a)| (f, a * 1e-6))
                .collect(),
        })
        .collect();
    stem_panels(
        &fig.join("fig9_stress_spectrum.svg"),
        "Frequency-domain response: stress harmonic amplitude at 0.3 l (analytic)",
        "frequency (Hz)",
        "amplitude (MPa)",
        &panels,
        true,
    )?;
    let _ = writeln!(
        w,
        "### Frequency-domain response\n\n![spectrum](figures/fig9_stress_spectrum.svg)\n"
    );
    Ok(())
}

/// The paper's four scenarios, built in (the files in `scenarios/`).
pub fn paper_scenarios() -> Result<Vec<Scenario>, crate::scenario::ScenarioError> {
    [
        (
            "scenarios/paper-l1-128m.toml",
            include_str!("../../scenarios/paper-l1-128m.toml"),
        ),
        (
            "scenarios/paper-l2-85m.toml",
            include_str!("../../scenarios/paper-l2-85m.toml"),
        ),
        (
            "scenarios/paper-l3-64m.toml",
            include_str!("../../scenarios/paper-l3-64m.toml"),
        ),
        (
            "scenarios/paper-l4-60m.toml",
            include_str!("../../scenarios/paper-l4-60m.toml"),
        ),
    ]
    .iter()
    .map(|(p, t)| Scenario::from_toml(t, Path::new(p)))
    .collect()
}
