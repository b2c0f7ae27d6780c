//! Length map of issue 8: 19,001 lengths from 10 to 200 m at 0.01 m, 2000 harmonics, the
//! paper's string and pulse, on the default rayon pool (`RAYON_NUM_THREADS` to change it).
//! Reproduce: `cargo bench --bench sweep`.

use std::path::PathBuf;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use dthsim::sweep::{run_sweep, SweepSpec};

fn length_map(c: &mut Criterion) {
    let spec_path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/sweeps/length-map.toml");
    let spec = match SweepSpec::load(&spec_path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("cannot load {}: {e}", spec_path.display());
            return;
        }
    };
    let mut group = c.benchmark_group("sweep");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(60));
    group.bench_function("length_map_19001_lengths_2000_harmonics", |b| {
        b.iter(|| run_sweep(&spec, None).map(|t| t.rows.len()))
    });
    group.finish();
}

criterion_group!(benches, length_map);
/// As the `dthsim` binary: wide blocks aligned to a cache line (`dthsim::alloc`).
#[global_allocator]
static ALLOC: dthsim::alloc::LineAligned = dthsim::alloc::LineAligned;

criterion_main!(benches);
