//! Criterion benches of the analytic steady state (Eq. 25 with the errata of docs/physics.md §4):
//! one length of a sweep = `SteadyState::new` + `phasors` (stress at `x = 0.3 l`) +
//! `period_into` (1024 samples per period), for the closed-form hysteretic transfer function
//! and the mode-acceleration modal sum. Stands in for `src/sweep/` (written in parallel): the
//! throughput is lengths per second on one core.
//!
//! Run: `cargo bench --bench steady -- --warm-up-time 1 --measurement-time 3`.

mod common;

use std::hint::black_box;

use common::{paper_pulse, section, ZETA};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dthsim::analytic::{ModalDamping, Response, SteadyMethod, SteadyState};

const HARMONICS: usize = 1000;
const SAMPLES: usize = 1024;
/// Lengths of one sweep batch, m (around the paper's resonances, docs/physics.md §5).
const LENGTHS: usize = 16;

fn sweep(c: &mut Criterion) {
    let series = match paper_pulse().fourier(HARMONICS) {
        Ok(s) => s,
        Err(e) => panic!("fourier: {e}"),
    };
    let damping = ModalDamping::Constant(ZETA);
    let lengths: Vec<f64> = (0..LENGTHS)
        .map(|k| 60.0 + 70.0 * k as f64 / (LENGTHS - 1) as f64)
        .collect();
    let mut g = c.benchmark_group("steady_sweep");
    g.throughput(Throughput::Elements(LENGTHS as u64));
    let mut out = vec![0.0; SAMPLES];
    for (name, method) in [
        (
            "hysteretic_n1000",
            SteadyMethod::Hysteretic {
                harmonics: HARMONICS,
            },
        ),
        (
            "mode_acceleration_m100_n1000",
            SteadyMethod::ModeAcceleration {
                modes: 100,
                harmonics: HARMONICS,
            },
        ),
    ] {
        g.bench_function(BenchmarkId::new(name, LENGTHS), |bch| {
            bch.iter(|| {
                let mut pp = 0.0;
                for &l in &lengths {
                    let st = match SteadyState::new(&section(l), &series, &damping, method) {
                        Ok(s) => s,
                        Err(e) => panic!("{e}"),
                    };
                    let ph = match st.phasors(Response::StressPa { x_m: 0.3 * l }) {
                        Ok(p) => p,
                        Err(e) => panic!("{e}"),
                    };
                    ph.period_into(&mut out);
                    pp += dthsim::analytic::peak_to_peak(&out);
                }
                black_box(pp)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, sweep);
/// As the `dthsim` binary: wide blocks aligned to a cache line (`dthsim::alloc`).
#[global_allocator]
static ALLOC: dthsim::alloc::LineAligned = dthsim::alloc::LineAligned;

criterion_main!(benches);
