//! Criterion benches of one time step of the linear FE model (Eq. 1 discretised, Newmark family
//! of `src/solver/stepper.rs`), per element count, plus the driver loop, a coupled bottom load
//! step, and the tridiagonal `L D L^T` solve against faer's general sparse Cholesky.
//!
//! Throughput is reported per DOF (`elements + 1`), so criterion's `elem/s` is DOF-steps per
//! second and `1e9 / (elem/s)` is ns per DOF-step. Run (figures in BENCHMARKS-perf.md):
//! `cargo bench --bench step -- --warm-up-time 1 --measurement-time 3`.

mod common;

use std::hint::black_box;

use common::{
    explicit_dt, force_table, implicit_dt, modal_system, model, physical_system,
    RAYLEIGH_ALPHA_PER_S, RAYLEIGH_BETA_S, ZETA,
};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dthsim::model::MassMatrix;
use dthsim::scenario::Damping;
use dthsim::solver::{
    simulate, AlphaParams, BottomLoad, FieldFrame, Observer, RunSpec, Sample, Stepper, Tri, TriLdl,
};

const SIZES: [usize; 4] = [100, 1_000, 10_000, 100_000];
const RAYLEIGH: Option<(f64, f64)> = Some((RAYLEIGH_ALPHA_PER_S, RAYLEIGH_BETA_S));

/// Cycles through one period of the pulse, one value per step.
struct Forces {
    table: Vec<f64>,
    k: usize,
}

impl Forces {
    fn new(dt: f64) -> Self {
        Self {
            table: force_table(dt),
            k: 0,
        }
    }
    #[inline]
    fn next(&mut self) -> f64 {
        self.k += 1;
        if self.k == self.table.len() {
            self.k = 0;
        }
        self.table[self.k]
    }
}

/// Runs `steps` steps of the current `Stepper` and of a prototype from rest with the same forces
/// and asserts they agree before the prototype is timed. Tolerance: both evaluate the same
/// formulas with the additions in a different order (about 10 operations per DOF per step, each
/// rounding by at most eps = 2.2e-16 of its magnitude); the schemes are stable (no growth of a
/// perturbation), so the differences add at most linearly over the steps, and the solve with
/// `S` (condition number below 1 + (omega_max dt)²/4 = 1.5 at Courant 1/sqrt(2)) amplifies
/// them by less than 2: `steps * 10 * 2 * eps` relative to the largest entry, times 10 margin.
fn check_prototype(
    stepper: &mut Stepper,
    proto: &mut dyn FnMut(&mut dthsim::solver::State, f64),
    dt: f64,
    steps: usize,
) {
    let mut reference = stepper.rest(0.0).unwrap_or_else(|_| panic!("rest"));
    let mut st = reference.clone();
    let mut f = Forces::new(dt);
    for _ in 0..steps {
        let force = f.next();
        stepper.step(&mut reference, force);
        proto(&mut st, force);
    }
    let tol = steps as f64 * 10.0 * 2.0 * f64::EPSILON * 10.0;
    let umax = reference.u.iter().map(|p| p.abs()).fold(0.0, f64::max);
    for (name, x, y) in [
        ("u", &reference.u, &st.u),
        ("v", &reference.v, &st.v),
        ("a", &reference.a, &st.a),
    ] {
        let mut scale = x.iter().map(|p| p.abs()).fold(0.0, f64::max);
        if name == "a" {
            // a = S^-1 (f - K u* - ...) is a difference of terms of size omega_max² |u|; with
            // omega_max dt <= 2.45 at these steps, omega_max² <= 6 / dt²: that is the scale the
            // rounding of a is relative to (the cancellation can make |a| itself much smaller).
            scale = scale.max(6.0 / (dt * dt) * umax);
        }
        let err = x
            .iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        assert!(
            err <= tol * scale,
            "{name}: prototype differs by {err:e} of {scale:e}"
        );
    }
    for (name, x, y) in [
        ("work", reference.work, st.work),
        ("dissipated", reference.dissipated, st.dissipated),
    ] {
        assert!(
            (x - y).abs() <= tol * x.abs().max(reference.work.abs()),
            "{name}: {x:e} vs {y:e}"
        );
    }
}

/// A bottom load that returns a given force: drives `Stepper::step_coupled`, i.e. the general
/// (unfused) path of the step, with a prescribed force.
struct Given(f64);

impl dthsim::solver::BottomLoad for Given {
    fn solve(&mut self, _t: f64, _u0: f64, _gu: f64, _v0: f64, _gv: f64) -> Result<f64, String> {
        Ok(self.0)
    }
}

/// One step of the general path with the force `f` at the new time.
fn general_step(s: &mut Stepper, st: &mut dthsim::solver::State, f: f64) {
    if s.step_coupled(st, &mut Given(f)).is_err() {
        panic!("general path failed");
    }
}

fn stepper_or_panic(sys: dthsim::solver::LinearSystem, p: AlphaParams, dt: f64) -> Stepper {
    match Stepper::new(sys, p, dt) {
        Ok(s) => s,
        Err(_) => panic!("bench system is not positive definite"),
    }
}

/// Implicit Newmark (average acceleration), consistent mass, Rayleigh damping: the current
/// `Stepper::step` and the fused prototype.
fn newmark_rayleigh(c: &mut Criterion) {
    let mut g = c.benchmark_group("newmark_rayleigh");
    for &ne in &SIZES {
        let fe = model(ne, MassMatrix::Consistent);
        let dt = implicit_dt(ne);
        let sys = physical_system(&fe, RAYLEIGH);
        g.throughput(Throughput::Elements(fe.dof_count() as u64));
        let mut stepper = stepper_or_panic(sys.clone(), AlphaParams::average_acceleration(), dt);
        let mut st = stepper.rest(0.0).unwrap_or_else(|_| panic!("rest"));
        let mut f = Forces::new(dt);
        g.bench_function(BenchmarkId::new("stepper", ne), |bch| {
            bch.iter(|| stepper.step(black_box(&mut st), f.next()))
        });
        // The general (unfused) path of the same step, reached through `step_coupled` with
        // the force given: checked against the fused kernel, then timed.
        let mut general = stepper_or_panic(sys.clone(), AlphaParams::average_acceleration(), dt);
        check_prototype(
            &mut stepper,
            &mut |st, f| general_step(&mut general, st, f),
            dt,
            300,
        );
        let mut st = stepper.rest(0.0).unwrap_or_else(|_| panic!("rest"));
        let mut f = Forces::new(dt);
        g.bench_function(BenchmarkId::new("general", ne), |bch| {
            bch.iter(|| general_step(&mut general, black_box(&mut st), f.next()))
        });
    }
    g.finish();
}

/// Explicit central difference, lumped mass, mass-proportional damping (diagonal `C`, so
/// `S = M + dt/2 C` stays diagonal).
fn explicit(c: &mut Criterion) {
    let mut g = c.benchmark_group("explicit_cd");
    for &ne in &SIZES {
        let fe = model(ne, MassMatrix::Lumped);
        let dt = explicit_dt(ne);
        let sys = physical_system(&fe, Some((RAYLEIGH_ALPHA_PER_S, 0.0)));
        g.throughput(Throughput::Elements(fe.dof_count() as u64));
        let mut stepper = stepper_or_panic(sys.clone(), AlphaParams::central_difference(), dt);
        let mut st = stepper.rest(0.0).unwrap_or_else(|_| panic!("rest"));
        let mut f = Forces::new(dt);
        g.bench_function(BenchmarkId::new("stepper", ne), |bch| {
            bch.iter(|| stepper.step(black_box(&mut st), f.next()))
        });
        let mut general = stepper_or_panic(sys.clone(), AlphaParams::central_difference(), dt);
        check_prototype(
            &mut stepper,
            &mut |st, f| general_step(&mut general, st, f),
            dt,
            300,
        );
        let mut st = stepper.rest(0.0).unwrap_or_else(|_| panic!("rest"));
        let mut f = Forces::new(dt);
        g.bench_function(BenchmarkId::new("general", ne), |bch| {
            bch.iter(|| general_step(&mut general, black_box(&mut st), f.next()))
        });
    }
    g.finish();
}

/// Constant modal damping: the diagonal modal system (the driver's modal formulation).
fn modal(c: &mut Criterion) {
    let mut g = c.benchmark_group("modal");
    for &ne in &SIZES {
        let sys = modal_system(ne, ZETA);
        let dt = implicit_dt(ne);
        g.throughput(Throughput::Elements(sys.m.n() as u64));
        let mut stepper = stepper_or_panic(sys, AlphaParams::average_acceleration(), dt);
        let mut st = stepper.rest(0.0).unwrap_or_else(|_| panic!("rest"));
        let mut f = Forces::new(dt);
        g.bench_function(BenchmarkId::new("stepper", ne), |bch| {
            bch.iter(|| stepper.step(black_box(&mut st), f.next()))
        });
    }
    g.finish();
}

/// A linear spring `F = -k u_b` under the bottom, solved exactly from the step's affine
/// bottom response `u_b = u0 + gu F`: `F = -k u0 / (1 + k gu)`. Stands in for the contact model
/// (written in parallel) to measure the cost of `Stepper::step_coupled`.
struct LinearSpring {
    k_n_m: f64,
}

impl BottomLoad for LinearSpring {
    fn solve(&mut self, _t: f64, u0: f64, gu: f64, _v0: f64, _gv: f64) -> Result<f64, String> {
        Ok(-self.k_n_m * u0 / (1.0 + self.k_n_m * gu))
    }
}

fn contact(c: &mut Criterion) {
    let mut g = c.benchmark_group("contact_step");
    for &ne in &SIZES {
        let fe = model(ne, MassMatrix::Consistent);
        let dt = implicit_dt(ne);
        let sys = physical_system(&fe, RAYLEIGH);
        g.throughput(Throughput::Elements(fe.dof_count() as u64));
        let mut stepper = stepper_or_panic(sys, AlphaParams::average_acceleration(), dt);
        let mut st = stepper.rest(0.0).unwrap_or_else(|_| panic!("rest"));
        // Rock-like stiffness (Lundberg loading k1 of the order of 1e9 N/m).
        let mut spring = LinearSpring { k_n_m: 1e9 };
        // Start moving so the spring does work.
        st.v.iter_mut().for_each(|v| *v = -1.0);
        g.bench_function(BenchmarkId::new("step_coupled_spring", ne), |bch| {
            bch.iter(|| {
                if stepper
                    .step_coupled(black_box(&mut st), &mut spring)
                    .is_err()
                {
                    panic!("spring load cannot fail")
                }
            })
        });
    }
    g.finish();
}

struct NoOp;

impl Observer for NoOp {
    fn sample(&mut self, s: &Sample) -> dthsim::solver::ObserverResult {
        black_box(s.force_n);
        Ok(())
    }
    fn field(&mut self, _f: &FieldFrame) -> dthsim::solver::ObserverResult {
        Ok(())
    }
}

/// The whole `simulate` call (setup included) for 2000 steps, samples only at the start and
/// the end: the driver's per-step overhead on top of the raw step (force evaluation through a
/// `dyn Fn`, stop flag, cadence test).
fn driver(c: &mut Criterion) {
    let mut g = c.benchmark_group("driver_newmark_rayleigh_2000_steps");
    g.sample_size(20);
    let steps = 2000u64;
    for &ne in &[1_000usize, 10_000] {
        let fe = model(ne, MassMatrix::Consistent);
        let dt = implicit_dt(ne);
        let pulse = common::paper_pulse();
        let force = move |t: f64| pulse.force(t);
        let spec = RunSpec {
            method: AlphaParams::average_acceleration(),
            method_name: "average acceleration".into(),
            dt_s: dt,
            duration_s: steps as f64 * dt,
            sample_every: steps + 1,
            field_every: 0,
            dense_from_s: f64::INFINITY,
            field_stride: 1,
            probes: vec![],
            damping: Damping::Rayleigh {
                alpha_per_s: RAYLEIGH_ALPHA_PER_S,
                beta_s: RAYLEIGH_BETA_S,
            },
            feed_force_n: 0.0,
        };
        g.throughput(Throughput::Elements(fe.dof_count() as u64 * steps));
        g.bench_function(BenchmarkId::new("simulate", ne), |bch| {
            bch.iter(|| match simulate(&fe, &spec, &force, &mut NoOp, None) {
                Ok(s) => black_box(s.steps),
                Err(e) => panic!("{e}"),
            })
        });
    }
    g.finish();
}

/// One solve with the effective matrix `S = M + dt/2 C + dt²/4 K`: dthsim's tridiagonal
/// `L D L^T` against faer 0.22's sparse Cholesky (symbolic and numeric factorisation done once;
/// solve through the high-level `Solve` trait, which allocates its scratch per call, and
/// through `LltRef` with scratch allocated once).
fn solve(c: &mut Criterion) {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::solvers::Solve;
    use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef};
    use faer::sparse::{SparseColMat, Triplet};
    use faer::{Conj, MatMut, Par, Side};

    let mut g = c.benchmark_group("solve_effective_matrix");
    for &ne in &[1_000usize, 100_000] {
        let fe = model(ne, MassMatrix::Consistent);
        let dt = implicit_dt(ne);
        let sys = physical_system(&fe, RAYLEIGH);
        let mc = Tri::combine(1.0, &sys.m, 0.5 * dt, &sys.c);
        let s = Tri::combine(1.0, &mc, 0.25 * dt * dt, &sys.k);
        let n = s.n();
        g.throughput(Throughput::Elements(n as u64));
        let rhs: Vec<f64> = (0..n).map(|i| ((i * 7919) % 1000) as f64 - 500.0).collect();

        let Some(ldl) = TriLdl::new(&s) else {
            panic!("S not positive definite")
        };
        let mut x = rhs.clone();
        g.bench_function(BenchmarkId::new("tri_ldl", ne), |bch| {
            bch.iter(|| {
                x.copy_from_slice(&rhs);
                ldl.solve_in_place(black_box(&mut x));
            })
        });

        // Lower triangle of S in CSC.
        let mut trip = Vec::with_capacity(2 * n);
        for i in 0..n {
            trip.push(Triplet::new(i, i, s.diag[i]));
            if i + 1 < n {
                trip.push(Triplet::new(i + 1, i, s.off[i]));
            }
        }
        let Ok(a) = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip) else {
            panic!("faer matrix")
        };
        let Ok(llt) = a.sp_cholesky(Side::Lower) else {
            panic!("faer llt")
        };
        let mut xm = rhs.clone();
        g.bench_function(BenchmarkId::new("faer_llt_solve", ne), |bch| {
            bch.iter(|| {
                xm.copy_from_slice(&rhs);
                llt.solve_in_place(MatMut::from_column_major_slice_mut(&mut xm, n, 1));
            })
        });

        let Ok(sym) = factorize_symbolic_cholesky(
            a.symbolic(),
            Side::Lower,
            Default::default(),
            Default::default(),
        ) else {
            panic!("faer symbolic")
        };
        let mut l_values = vec![0.0f64; sym.len_val()];
        let par = Par::Seq;
        let mut fbuf =
            MemBuffer::new(sym.factorize_numeric_llt_scratch::<f64>(par, Default::default()));
        let Ok(_) = sym.factorize_numeric_llt::<f64>(
            &mut l_values,
            a.as_ref(),
            Side::Lower,
            Default::default(),
            par,
            MemStack::new(&mut fbuf),
            Default::default(),
        ) else {
            panic!("faer numeric")
        };
        let mut sbuf = MemBuffer::new(sym.solve_in_place_scratch::<f64>(1, par));
        let lref = LltRef::<usize, f64>::new(&sym, &l_values);
        let mut xr = rhs.clone();
        g.bench_function(BenchmarkId::new("faer_lltref_prealloc", ne), |bch| {
            bch.iter(|| {
                xr.copy_from_slice(&rhs);
                lref.solve_in_place_with_conj(
                    Conj::No,
                    MatMut::from_column_major_slice_mut(&mut xr, n, 1),
                    par,
                    MemStack::new(&mut sbuf),
                );
            })
        });
        // Both solve the same system: check before trusting the timings.
        let err = x
            .iter()
            .zip(&xr)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        let scale = x.iter().map(|p| p.abs()).fold(0.0, f64::max);
        assert!(
            err <= 1e-10 * scale,
            "tri vs faer differ by {err} of {scale}"
        );
    }
    g.finish();
}

criterion_group!(
    benches,
    newmark_rayleigh,
    explicit,
    modal,
    contact,
    driver,
    solve
);
/// As the `dthsim` binary: wide blocks aligned to a cache line (`dthsim::alloc`).
#[global_allocator]
static ALLOC: dthsim::alloc::LineAligned = dthsim::alloc::LineAligned;

criterion_main!(benches);
