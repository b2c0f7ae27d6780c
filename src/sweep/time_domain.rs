//! One time-domain case of a sweep: the scenario's [`Case`] (the same model, plan and forcing
//! as `dthsim run`: the prescribed history or the contact model) integrated from rest, reduced
//! by a [`SummaryObserver`] to peak and peak-to-peak values over the last impact period
//! `[t_end - T, t_end]` (the steady state is approached as `e^{-zeta w_1 t}`; see docs/physics.md §6
//! for the time it takes).
//!
//! Energy (`docs/physics.md` §8, as the steady-state methods' `steady_work_per_blow_j` and
//! `energy_limited_string_ptp_pa`): `last_period_work_j` is the work the external forces (the
//! bottom force, and a feed force if any) do on the string over the last period, the solver's
//! work accumulator at the last sample minus its value at the first sample of the window (the
//! first step at or after `t_end - T`: one period to within a step). Where the run has reached
//! the steady state it is the steady work per blow; during the build-up it is less. Where the
//! scenario declares the blow energy (`[hammer]`), `energy_limited_ptp_stress_pa` is the
//! probe's peak-to-peak times `sqrt(E_blow / W)` when `W > E_blow` (else the value itself),
//! [`crate::analytic::energy::energy_limited_factor`]; empty without a declared blow energy.

use crate::analytic::peak_trough;
use crate::case::{Case, RunSettings};
use crate::scenario::Scenario;
use crate::solver::{FieldFrame, Observer, ProbeSpec, Sample};

use super::SweepError;

/// Probe sample rate of a time-domain case, Hz (35 samples over the paper's 0.35 ms pulse).
pub const SUMMARY_SAMPLE_RATE_HZ: f64 = 100_000.0;

/// Keeps the samples of the last period only (a ring over the window, no growth).
#[derive(Debug, Clone)]
pub struct SummaryObserver {
    window_start_s: f64,
    stress_pa: Vec<f64>,
    bottom_m: Vec<f64>,
    /// External work at the first and at the last sample of the window, J.
    work_j: Option<(f64, f64)>,
}

impl SummaryObserver {
    /// Records samples with `t >= window_start_s`.
    pub fn new(window_start_s: f64, expected_samples: usize) -> Self {
        Self {
            window_start_s,
            stress_pa: Vec::with_capacity(expected_samples),
            bottom_m: Vec::with_capacity(expected_samples),
            work_j: None,
        }
    }

    /// External work on the string from the first to the last sample of the window, J (0
    /// without samples).
    pub fn window_work_j(&self) -> f64 {
        self.work_j.map_or(0.0, |(a, b)| b - a)
    }

    /// `(peak |sigma|, peak-to-peak sigma)` at the first probe over the window, in pascals.
    pub fn stress_summary(&self) -> (f64, f64) {
        let (lo, hi) = peak_trough(&self.stress_pa);
        if self.stress_pa.is_empty() {
            (0.0, 0.0)
        } else {
            (hi.max(-lo), hi - lo)
        }
    }

    /// Peak-to-peak relative bottom displacement over the window, in metres.
    pub fn bottom_ptp_m(&self) -> f64 {
        crate::analytic::peak_to_peak(&self.bottom_m)
    }

    /// Samples recorded.
    pub fn samples(&self) -> usize {
        self.stress_pa.len()
    }
}

impl Observer for SummaryObserver {
    fn sample(&mut self, s: &Sample) -> crate::solver::ObserverResult {
        if s.t_s >= self.window_start_s {
            self.stress_pa
                .push(s.probe_stress_pa.first().copied().unwrap_or(0.0));
            self.bottom_m.push(s.bottom_u_rel_m);
            let first = self.work_j.map_or(s.work_j, |w| w.0);
            self.work_j = Some((first, s.work_j));
        }
        Ok(())
    }
    fn field(&mut self, _f: &FieldFrame) -> crate::solver::ObserverResult {
        Ok(())
    }
}

/// Summary of one time-domain case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaseSummary {
    /// String length, m.
    pub length_m: f64,
    /// Impact frequency, Hz.
    pub f0_hz: f64,
    /// Probe depth, m.
    pub depth_m: f64,
    /// Peak |stress| at the probe over the last period, Pa.
    pub peak_stress_pa: f64,
    /// Peak-to-peak stress at the probe over the last period, Pa.
    pub ptp_stress_pa: f64,
    /// Peak-to-peak relative bottom displacement over the last period, m.
    pub bottom_ptp_displacement_m: f64,
    /// Time steps taken.
    pub steps: u64,
    /// Time step, s.
    pub dt_s: f64,
    /// Elements.
    pub elements: usize,
    /// Work of the external forces on the string over the last period, J (module doc).
    pub last_period_work_j: f64,
    /// Energy-limited bound of the probe's peak-to-peak stress, Pa (`None`: the scenario
    /// declares no blow energy).
    pub energy_limited_ptp_stress_pa: Option<f64>,
}

/// Column names of the result rows of the time-domain method after the swept keys.
pub const TIME_DOMAIN_COLUMNS: [&str; 11] = [
    "length_m",
    "f0_hz",
    "depth_m",
    "peak_stress_pa",
    "ptp_stress_pa",
    "bottom_ptp_displacement_m",
    "steps",
    "dt_s",
    "elements",
    "last_period_work_j",
    "energy_limited_ptp_stress_pa",
];

impl CaseSummary {
    /// The CSV fields of [`TIME_DOMAIN_COLUMNS`] (shortest round-trip numbers; the bound empty
    /// without a declared blow energy).
    pub fn csv_fields(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{},{},{},{}",
            self.length_m,
            self.f0_hz,
            self.depth_m,
            self.peak_stress_pa,
            self.ptp_stress_pa,
            self.bottom_ptp_displacement_m,
            self.steps,
            self.dt_s,
            self.elements,
            self.last_period_work_j,
            self.energy_limited_ptp_stress_pa
                .map_or(String::new(), |v| v.to_string())
        )
    }
}

/// Integrates `s` for `duration_s` and summarises the last period at `depth_fraction * l`.
/// Errors are returned as text for the caller to attach the case.
pub fn run_case(s: &Scenario, duration_s: f64, depth_fraction: f64) -> Result<CaseSummary, String> {
    let case = Case::from_scenario(s).map_err(|e| e.to_string())?;
    let period = case
        .period_s()
        .ok_or("a time-domain sweep needs a periodic excitation or a contact model")?;
    let plan = &case.plan;
    let length = s.string.length_m();
    let depth_m = depth_fraction * length;
    let sample_every = ((1.0 / (SUMMARY_SAMPLE_RATE_HZ * plan.dt_s)).floor() as u64).max(1);
    let settings = RunSettings {
        duration_s,
        sample_every,
        field_every: 0,
        // Every step in the last period, so its peaks are resolved.
        dense_from_s: duration_s - period,
        field_stride: 1,
    };
    let spec = case.run_spec_with_probes(
        &settings,
        vec![ProbeSpec {
            name: "probe".into(),
            depth_m,
        }],
    );
    let window = (duration_s - period).max(0.0);
    let expected = (period / (plan.dt_s * sample_every as f64)).ceil() as usize + 2;
    let mut obs = SummaryObserver::new(window, expected);
    let stats = case
        .simulate(&spec, &mut obs, None)
        .map_err(|e| e.to_string())?;
    let (peak, ptp) = obs.stress_summary();
    let work = obs.window_work_j();
    Ok(CaseSummary {
        length_m: length,
        f0_hz: 1.0 / period,
        depth_m,
        peak_stress_pa: peak,
        ptp_stress_pa: ptp,
        bottom_ptp_displacement_m: obs.bottom_ptp_m(),
        steps: stats.steps,
        dt_s: plan.dt_s,
        elements: case.model.mesh().element_count(),
        last_period_work_j: work,
        energy_limited_ptp_stress_pa: s
            .blow_energy_j
            .map(|e| ptp * crate::analytic::energy::energy_limited_factor(e, work)),
    })
}

/// Sets `key` (dotted path with optional `[index]`, e.g. `string.sections[0].length_m`) in a
/// TOML document to `value`, creating missing tables.
pub fn set_key(doc: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let mut table = doc;
    for (pi, part) in parts.iter().enumerate() {
        let last = pi + 1 == parts.len();
        let (name, index) = match part.split_once('[') {
            Some((n, rest)) => {
                let idx: usize = rest
                    .strip_suffix(']')
                    .and_then(|r| r.parse().ok())
                    .ok_or_else(|| format!("`{part}`: index must be `name[integer]`"))?;
                (n, Some(idx))
            }
            None => (*part, None),
        };
        if name.is_empty() {
            return Err(format!("empty segment in key `{key}`"));
        }
        match index {
            None if last => {
                table.insert(name.to_string(), value);
                return Ok(());
            }
            None => {
                let entry = table
                    .entry(name.to_string())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                table = entry
                    .as_table_mut()
                    .ok_or_else(|| format!("`{name}` in `{key}` is not a table"))?;
            }
            Some(i) => {
                let arr = table
                    .get_mut(name)
                    .and_then(|v| v.as_array_mut())
                    .ok_or_else(|| {
                        format!("`{name}` in `{key}` is not an array in the scenario")
                    })?;
                let len = arr.len();
                let item = arr
                    .get_mut(i)
                    .ok_or_else(|| format!("index {i} in `{key}` is outside 0..{len}"))?;
                if last {
                    *item = value;
                    return Ok(());
                }
                table = item
                    .as_table_mut()
                    .ok_or_else(|| format!("`{name}[{i}]` in `{key}` is not a table"))?;
            }
        }
    }
    Ok(())
}

/// The base scenario with the given `(key, value)` overrides, validated like a file.
pub fn derived_scenario(
    base: &Scenario,
    overrides: &[(&str, &toml::Value)],
) -> Result<Scenario, SweepError> {
    let mut doc: toml::Table =
        base.text
            .parse()
            .map_err(|e: toml::de::Error| SweepError::Spec {
                file: base.file.clone(),
                key: "(scenario)".into(),
                value: "(text)".into(),
                allowed: e.message().to_string(),
            })?;
    for (key, value) in overrides {
        set_key(&mut doc, key, (*value).clone()).map_err(|allowed| SweepError::Spec {
            file: base.file.clone(),
            key: key.to_string(),
            value: value.to_string(),
            allowed,
        })?;
    }
    let text = toml::to_string(&doc)
        .map_err(|e| SweepError::invalid("derived scenario", key_list(overrides), e.to_string()))?;
    Ok(Scenario::from_toml(&text, &base.file)?)
}

fn key_list(overrides: &[(&str, &toml::Value)]) -> String {
    overrides
        .iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_key_paths() {
        let mut doc: toml::Table = "[[string.sections]]\nlength_m = 1.0\n".parse().unwrap();
        set_key(
            &mut doc,
            "string.sections[0].length_m",
            toml::Value::Float(2.5),
        )
        .unwrap();
        set_key(&mut doc, "mesh.elements", toml::Value::Integer(40)).unwrap();
        assert_eq!(
            doc["string"]["sections"][0]["length_m"].as_float(),
            Some(2.5)
        );
        assert_eq!(doc["mesh"]["elements"].as_integer(), Some(40));
        assert!(set_key(
            &mut doc,
            "string.sections[3].length_m",
            toml::Value::Float(1.0)
        )
        .is_err());
        assert!(set_key(&mut doc, "mesh.elements.x", toml::Value::Float(1.0)).is_err());
    }
}
