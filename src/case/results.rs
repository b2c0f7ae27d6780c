//! One call from a scenario to its results in memory: [`run`] integrates a scenario's [`Case`]
//! from rest and returns the probe histories, the bottom force and the energy ledger as plain
//! vectors, for scripts, notebooks (the Python bindings) and tests. No file is written; the
//! MCAP output of `dthsim run` is the same solution sampled the same way.
//!
//! ```no_run
//! let s = dthsim::scenario::Scenario::load("scenarios/paper-l4-60m.toml".as_ref()).unwrap();
//! let r = dthsim::run(&s, &dthsim::Options { duration_s: Some(0.1), ..Default::default() }).unwrap();
//! let x03 = r.probe_index("x0.3l").unwrap();
//! println!("peak stress at 0.3 l: {:.1} MPa", r.peak_abs_stress_pa(x03) / 1e6);
//! ```

use super::{Case, CaseError, RunSettings, DEFAULT_DURATION_S};
use crate::solver::{FieldFrame, Observer, RunStats, Sample, StopFlag};

/// Largest number of values [`run`] keeps in memory (samples x channels): 2e8 f64 = 1.6 GB.
pub const MAX_VALUES: u64 = 200_000_000;

/// What to simulate beyond the scenario (every field optional: the scenario's value, else the
/// default).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Options {
    /// Simulated duration, s (default: `integration.duration_s`, else 10 s).
    pub duration_s: Option<f64>,
    /// Time step, s (default: `integration.dt_s`, else automatic).
    pub dt_s: Option<f64>,
    /// Sample rate of the returned histories, Hz (default: `output.sample_rate_hz`, else
    /// 10 kHz); rounded to a whole number of steps, as `dthsim run` does, which also samples
    /// at each field-snapshot step (`output.field_rate_hz`, default 50 Hz).
    pub sample_rate_hz: Option<f64>,
}

/// The histories of a run, one value per sample (time `t_s`).
#[derive(Debug, Clone, Default)]
pub struct Results {
    /// Sample times, s.
    pub t_s: Vec<f64>,
    /// Probe names, in the order of the per-probe vectors.
    pub probe_names: Vec<String>,
    /// Probe depths, m.
    pub probe_depth_m: Vec<f64>,
    /// Stress per probe per sample, Pa (tension positive): `stress_pa[probe][sample]`.
    pub stress_pa: Vec<Vec<f64>>,
    /// Displacement relative to the rigid-body motion per probe per sample, m.
    pub u_rel_m: Vec<Vec<f64>>,
    /// Velocity relative to the rigid-body motion per probe per sample, m/s.
    pub v_rel_m_s: Vec<Vec<f64>>,
    /// Force on the bottom node along +x, N.
    pub force_n: Vec<f64>,
    /// Kinetic energy of the relative motion, J.
    pub kinetic_relative_j: Vec<f64>,
    /// Kinetic energy of the rigid-body motion, J.
    pub kinetic_rigid_j: Vec<f64>,
    /// Strain energy, J.
    pub strain_j: Vec<f64>,
    /// Energy dissipated so far, J.
    pub dissipated_j: Vec<f64>,
    /// Work done by the external forces so far, J.
    pub work_j: Vec<f64>,
    /// Energy balance residual, J.
    pub residual_j: Vec<f64>,
    /// Time step, s.
    pub dt_s: f64,
    /// Elements of the mesh.
    pub elements: usize,
    /// Counters and timings of the solver.
    pub stats: RunStats,
}

impl Results {
    /// Index of the probe called `name`.
    pub fn probe_index(&self, name: &str) -> Option<usize> {
        self.probe_names.iter().position(|n| n == name)
    }

    /// Largest |stress| at probe `i` over the samples, Pa.
    pub fn peak_abs_stress_pa(&self, i: usize) -> f64 {
        self.stress_pa[i].iter().fold(0.0, |m, v| m.max(v.abs()))
    }
}

struct Collect<'a> {
    r: &'a mut Results,
}

impl Observer for Collect<'_> {
    fn sample(&mut self, s: &Sample) -> crate::solver::ObserverResult {
        let r = &mut *self.r;
        r.t_s.push(s.t_s);
        for (i, ((st, u), v)) in s
            .probe_stress_pa
            .iter()
            .zip(&s.probe_u_m)
            .zip(&s.probe_v_m_s)
            .enumerate()
        {
            r.stress_pa[i].push(*st);
            r.u_rel_m[i].push(*u);
            r.v_rel_m_s[i].push(*v);
        }
        r.force_n.push(s.force_n);
        r.kinetic_relative_j.push(s.kinetic_relative_j);
        r.kinetic_rigid_j.push(s.kinetic_rigid_j);
        r.strain_j.push(s.strain_j);
        r.dissipated_j.push(s.dissipated_j);
        r.work_j.push(s.work_j);
        r.residual_j.push(s.residual_j);
        Ok(())
    }
    fn field(&mut self, _f: &FieldFrame) -> crate::solver::ObserverResult {
        Ok(())
    }
}

/// Integrates the scenario from rest as `dthsim run` does (same case, step, sampling) and
/// returns the histories in memory. Bad options are [`CaseError::Options`]; a run longer than
/// [`MAX_VALUES`] values is refused before it starts.
pub fn run(s: &crate::scenario::Scenario, opts: &Options) -> Result<Results, CaseError> {
    run_with_stop(s, opts, None)
}

/// [`run`] with a stop flag (a set flag ends the run early; `stats.interrupted` says so).
pub fn run_with_stop(
    s: &crate::scenario::Scenario,
    opts: &Options,
    stop: Option<&StopFlag>,
) -> Result<Results, CaseError> {
    let bad = |key: &str, v: f64, allowed: &str| CaseError::Options {
        key: key.into(),
        value: v.to_string(),
        allowed: allowed.into(),
    };
    let mut s = s.clone();
    if let Some(dt) = opts.dt_s {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(bad("dt_s", dt, "a finite time step > 0 in seconds"));
        }
        s.integration.dt_s = Some(dt);
    }
    let case = Case::from_scenario(&s)?;
    let dt = case.plan.dt_s;
    let duration = opts
        .duration_s
        .or(s.integration.duration_s)
        .unwrap_or(DEFAULT_DURATION_S);
    if !(duration.is_finite() && duration >= dt) {
        return Err(bad(
            "duration_s",
            duration,
            &format!("a finite duration >= the time step {dt:e} s"),
        ));
    }
    if let Some(rate) = opts.sample_rate_hz {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(bad("sample_rate_hz", rate, "a finite rate > 0 in Hz"));
        }
    }
    // The cadence of `dthsim run`: samples every `sample_every` steps and at every field
    // snapshot step (the solver samples there too), so the histories equal the file's.
    let sample_every = case.sample_every(opts.sample_rate_hz);
    let field_every = case.field_every();
    let steps = duration / dt;
    let samples = steps / sample_every as f64 + steps / field_every as f64 + 2.0;
    let channels = 7.0 + 3.0 * case.probes.len() as f64;
    if samples * channels > MAX_VALUES as f64 {
        return Err(bad(
            "duration_s",
            duration,
            &format!(
                "{samples:.3e} samples x {channels} channels exceed the in-memory limit of {MAX_VALUES:e} values: lower the sample rate or the duration"
            ),
        ));
    }
    let spec = case.run_spec(&RunSettings {
        duration_s: duration,
        sample_every,
        field_every,
        dense_from_s: f64::INFINITY,
        // field frames are not kept: the fewest nodes (top and bottom)
        field_stride: case.model.mesh().node_count(),
    });
    let n = case.probes.len();
    let cap = samples as usize;
    let series = || vec![Vec::with_capacity(cap); n];
    let mut r = Results {
        probe_names: case.probes.iter().map(|p| p.name.clone()).collect(),
        probe_depth_m: case.probes.iter().map(|p| p.depth_m).collect(),
        stress_pa: series(),
        u_rel_m: series(),
        v_rel_m_s: series(),
        dt_s: dt,
        elements: case.model.mesh().element_count(),
        ..Results::default()
    };
    let stats = case.simulate(&spec, &mut Collect { r: &mut r }, stop)?;
    r.stats = stats;
    Ok(r)
}
