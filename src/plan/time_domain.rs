//! The plan's time-domain figures (`[time_domain] rod_counts`): the case of the plan's scenario
//! at one string length, integrated from rest by the case layer for the time the string spends
//! at that length, `t_L = L_rod / ROP` (the same [`Case`], step, formulation and sample cadence
//! as `dthsim run` of that scenario, so the figures equal the run's: `tests/plan.rs`). The
//! stress histories are reduced on the fly to their extremes (no history is kept: a stay of
//! 720 s at 10 kHz would be 7.2e6 samples per probe).
//!
//! Figures: the largest |stress| and the peak-to-peak (largest minus smallest value over the
//! stay) at the plan's probe (`depth_fraction l`) and the largest of both over the string
//! points `x = j l / string_points`, `j = 1..=string_points`. Unlike the build-up estimate of
//! [`super::evaluate`], nothing here is a single-mode approximation; like it, the string starts
//! from rest (a rod is added to a string that is already vibrating) and the force is the
//! prescribed one (with the scenario's `[blow_timing]`, if any).

use super::spec::PlanSpec;
use super::PlanError;
use crate::case::{Case, RunSettings};
use crate::model::DrillString;
use crate::scenario::{Probe, Scenario};
use crate::solver::{FieldFrame, Observer, Sample};

/// Largest number of probe samples of one time-domain row (steps / sample_every).
pub const MAX_SAMPLES: f64 = 1e9;

/// The time-domain figures of one length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunFigures {
    /// Simulated duration (the time at the length), s.
    pub duration_s: f64,
    /// Largest |stress| at the probe, Pa.
    pub probe_peak_pa: f64,
    /// Largest minus smallest stress at the probe, Pa.
    pub probe_ptp_pa: f64,
    /// Largest |stress| over the string points, Pa.
    pub string_peak_pa: f64,
    /// Largest peak-to-peak over the string points, Pa.
    pub string_ptp_pa: f64,
    /// Time steps taken.
    pub steps: u64,
}

/// The plan's scenario at total length `l`: the top section takes the change (as the steady
/// figures), probes `probe` at `depth_fraction l` and `s1..sN` at `j l / N`.
pub fn scenario_at(spec: &PlanSpec, l: f64) -> Result<Scenario, PlanError> {
    let mut s = spec.scenario.clone();
    let mut sections = s.string.sections().to_vec();
    let below: f64 = sections[1..].iter().map(|x| x.length_m).sum();
    sections[0].length_m = l - below;
    s.string = DrillString::new(sections).ok_or_else(|| PlanError::Invalid {
        file: spec.file.clone(),
        key: "time_domain.rod_counts".into(),
        value: l.to_string(),
        allowed: "a length whose sections are all > 0".into(),
    })?;
    let n = spec.string_points;
    s.output.probes = std::iter::once(Probe {
        name: "probe".into(),
        depth_m: spec.depth_fraction * l,
    })
    .chain((1..=n).map(|j| Probe {
        name: format!("s{j}"),
        depth_m: j as f64 * l / n as f64,
    }))
    .collect();
    Ok(s)
}

/// Running extremes per probe (allocated once, before the loop).
struct Extremes {
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl Observer for Extremes {
    fn sample(&mut self, s: &Sample) -> crate::solver::ObserverResult {
        for ((lo, hi), &v) in self.lo.iter_mut().zip(&mut self.hi).zip(&s.probe_stress_pa) {
            *lo = lo.min(v);
            *hi = hi.max(v);
        }
        Ok(())
    }
    fn field(&mut self, _f: &FieldFrame) -> crate::solver::ObserverResult {
        Ok(())
    }
}

/// Integrates the plan's case at length `l` for the time at the length and returns its
/// figures. The settings are those of `dthsim run` (and `dthsim::run`) without options: the
/// scenario's sample rate (default 10 kHz) and field cadence (the solver also samples there).
pub fn run_at(spec: &PlanSpec, l: f64) -> Result<RunFigures, PlanError> {
    let s = scenario_at(spec, l)?;
    let case = Case::from_scenario(&s)?;
    let duration = spec.rod_length_m / spec.rop_m_s;
    let sample_every = case.sample_every(None);
    let field_every = case.field_every();
    let steps = duration / case.plan.dt_s;
    if (steps / sample_every as f64).is_nan() || steps / sample_every as f64 > MAX_SAMPLES {
        return Err(PlanError::Invalid {
            file: spec.file.clone(),
            key: "time_domain.rod_counts".into(),
            value: format!("{l} m"),
            allowed: format!("a stay of {duration} s at {:e} s steps gives {steps:.3e} steps, more than {MAX_SAMPLES:e} samples: a higher drilling.rate_of_penetration_m_h or fewer rows", case.plan.dt_s),
        });
    }
    let settings = RunSettings {
        duration_s: duration,
        sample_every,
        field_every,
        dense_from_s: f64::INFINITY,
        field_stride: case.model.mesh().node_count(),
    };
    let run_spec = case.run_spec(&settings);
    let n = case.probes.len();
    let mut obs = Extremes {
        lo: vec![f64::INFINITY; n],
        hi: vec![f64::NEG_INFINITY; n],
    };
    let stats = case.simulate(&run_spec, &mut obs, None)?;
    let peak = |j: usize| obs.hi[j].max(-obs.lo[j]);
    let ptp = |j: usize| obs.hi[j] - obs.lo[j];
    Ok(RunFigures {
        duration_s: duration,
        probe_peak_pa: peak(0),
        probe_ptp_pa: ptp(0),
        string_peak_pa: (1..n).map(peak).fold(0.0, f64::max),
        string_ptp_pa: (1..n).map(ptp).fold(0.0, f64::max),
        steps: stats.steps,
    })
}
