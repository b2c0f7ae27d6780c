//! Criterion bench of the exact per-blow extrema's cost (issue 17: "cost <= 10 % of the run"):
//! the main job's case for 2 s (40 blows; `common/extrema_case.rs`), once with the extrema
//! tracker (the observer asks for the blow period, as `dthsim run` does by default) and once
//! without (as `--no-exact-extrema`). The observer keeps nothing, so the two differ by the
//! tracker alone; the MCAP writing of `dthsim run` (about a fifth of its time) is not in
//! either, which makes this ratio the stricter one.
//!
//! Run: `cargo bench --bench extrema -- --warm-up-time 2 --measurement-time 20`.

use criterion::{criterion_group, criterion_main, Criterion};

#[path = "common/extrema_case.rs"]
mod extrema_case;

fn main_job(c: &mut Criterion) {
    let (case, spec, period) = extrema_case::main_job();
    let mut g = c.benchmark_group("extrema_main_job_2s");
    g.sample_size(10);
    for (name, period) in [("exact_extrema", Some(period)), ("no_exact_extrema", None)] {
        g.bench_function(name, |b| b.iter(|| extrema_case::run(&case, &spec, period)));
    }
    g.finish();
}

criterion_group!(benches, main_job);
/// As the `dthsim` binary: wide blocks aligned to a cache line (`dthsim::alloc`).
#[global_allocator]
static ALLOC: dthsim::alloc::LineAligned = dthsim::alloc::LineAligned;

criterion_main!(benches);
