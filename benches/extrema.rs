//! Criterion bench of the exact per-blow extrema's cost (issue 17: "cost <= 10 % of the run"):
//! the main job's case (`scenarios/paper-l1-128m.toml`, 3148 elements, the modal engine with
//! its force-free jumps) integrated for 2 s (40 blows) through the case layer, samples at the
//! default 10 kHz and field snapshots at the default 50 Hz, once with the extrema tracker
//! (the observer asks for the blow period, as `dthsim run` does by default) and once without
//! (as `--no-exact-extrema`). The observer keeps nothing, so the two differ by the tracker
//! alone; the MCAP writing of `dthsim run` (about a fifth of its time) is not in either, which
//! makes this ratio the stricter one.
//!
//! Run: `cargo bench --bench extrema -- --warm-up-time 2 --measurement-time 20`.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use dthsim::case::{Case, RunSettings};
use dthsim::scenario::Scenario;
use dthsim::solver::{ExtremaRecord, FieldFrame, Observer, ObserverResult, Sample};

/// Simulated duration, s: 40 blows of the 20 Hz train.
const DURATION_S: f64 = 2.0;

/// Reads what the run hands out and drops it; asks for the per-blow extrema when `period`.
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

fn main_job(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper-l1-128m.toml");
    let scenario = match Scenario::load(&path) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    let case = match Case::from_scenario(&scenario) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    };
    let period = case.period_s();
    assert!(period.is_some(), "the main job is periodic");
    let spec = case.run_spec(&RunSettings {
        duration_s: DURATION_S,
        sample_every: case.sample_every(None),
        field_every: case.field_every(),
        dense_from_s: f64::INFINITY,
        field_stride: 1,
    });
    let mut g = c.benchmark_group("extrema_main_job_2s");
    g.sample_size(10);
    for (name, period) in [("exact_extrema", period), ("no_exact_extrema", None)] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut sink = Sink { period };
                match case.simulate(&spec, &mut sink, None) {
                    Ok(st) => black_box(st.extrema_refined_steps),
                    Err(e) => panic!("{e}"),
                }
            })
        });
    }
    g.finish();
}

criterion_group!(benches, main_job);
/// As the `dthsim` binary: wide blocks aligned to a cache line (`dthsim::alloc`).
#[global_allocator]
static ALLOC: dthsim::alloc::LineAligned = dthsim::alloc::LineAligned;

criterion_main!(benches);
