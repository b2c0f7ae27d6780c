//! The case both extrema benches run (`benches/extrema.rs`, `benches/extrema_pairs.rs`): the
//! main job's scenario (`scenarios/paper-l1-128m.toml`, 3148 elements, the modal engine with
//! its force-free jumps) for [`DURATION_S`] through the case layer, samples at the default
//! 10 kHz and field snapshots at the default 50 Hz, and an observer that keeps nothing, so a
//! run with the tracker and one without differ by the tracker alone.

use std::hint::black_box;
use std::path::PathBuf;

use dthsim::case::{Case, RunSettings};
use dthsim::scenario::Scenario;
use dthsim::solver::{ExtremaRecord, FieldFrame, Observer, ObserverResult, RunSpec, Sample};

/// Simulated duration, s: 40 blows of the 20 Hz train.
pub const DURATION_S: f64 = 2.0;

/// Reads what the run hands out and drops it; asks for the per-blow extrema when `period`
/// (as `dthsim run` does by default; `None` as `--no-exact-extrema`).
struct Sink {
    period: Option<f64>,
}

impl Observer for Sink {
    fn sample(&mut self, s: &Sample) -> ObserverResult {
        black_box(s.probe_stress_pa.first());
        Ok(())
    }
    fn field(&mut self, f: &FieldFrame) -> ObserverResult {
        black_box(f);
        Ok(())
    }
    fn extrema_period_s(&self) -> Option<f64> {
        self.period
    }
    fn extrema(&mut self, e: &ExtremaRecord) -> ObserverResult {
        black_box(e.max_stress_pa.first());
        Ok(())
    }
}

/// The main job's case, its run of [`DURATION_S`] and its blow period.
pub fn main_job() -> (Case, RunSpec, f64) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper-l1-128m.toml");
    let scenario = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let case = Case::from_scenario(&scenario).unwrap_or_else(|e| panic!("{e}"));
    let Some(period) = case.period_s() else {
        panic!("the main job is periodic");
    };
    let spec = case.run_spec(&RunSettings {
        duration_s: DURATION_S,
        sample_every: case.sample_every(None),
        field_every: case.field_every(),
        dense_from_s: f64::INFINITY,
        field_stride: 1,
    });
    (case, spec, period)
}

/// One run with the tracker (`period`) or without (`None`); returns the refined steps.
pub fn run(case: &Case, spec: &RunSpec, period: Option<f64>) -> u64 {
    let mut sink = Sink { period };
    match case.simulate(spec, &mut sink, None) {
        Ok(st) => black_box(st.extrema_refined_steps),
        Err(e) => panic!("{e}"),
    }
}
