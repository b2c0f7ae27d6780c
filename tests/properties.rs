//! Property tests (proptest) on random multi-section strings and random pulses (issue 10).
//!
//! * Matrices (docs/physics.md §6, linear bar elements): for every mass kind, `K` and `M` are
//!   symmetric, `M` is positive definite, `1^T M 1 = sum rho S L` (mass conservation), and with a
//!   free top `K` is positive semi-definite with exactly one null vector, the rigid-body mode
//!   `K 1 = 0`; a fixed or spring top removes it (`K` positive definite).
//! * Momentum theorem: with no mass-proportional damping, `1^T C = 0` and `1^T K = 0`, so
//!   `d/dt (1^T M v) = F(t)` and the momentum equals the impulse `int F dt`. The Newmark update
//!   `v_{n+1} = v_n + dt (a_n + a_{n+1}) / 2` applies the trapezoidal rule to `F`, which is exact
//!   for a piecewise-linear pulse with corners on the step grid: `P(t_n) = I(t_n)` at every step,
//!   to rounding.
//!
//! Positive (semi-)definiteness is checked with the `L D L^T` pivots of the tridiagonal
//! matrices (a chain of two-node elements): all pivots > 0 means positive definite; for the
//! free-free `K` the exact pivots are `d_i = k_{i+1}` (element stiffnesses) for `i < n - 1` and
//! `d_{n-1} = 0`; an error `delta` in `d_{i-1}` propagates as `(k_i / d_{i-1})² delta = delta`, so
//! the rounding adds up to at most about `2 n eps max k_ii`: the tolerance below is `4 n eps`.

use dthsim::model::{DrillString, FeModel, MassMatrix, Mesh, MeshResolution, Section, TopBoundary};
use dthsim::scenario::Damping;
use dthsim::solver::{simulate, AlphaParams, FieldFrame, Observer, RunSpec, Sample};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

const EPS: f64 = f64::EPSILON;

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/properties.txt",
        ))),
        ..ProptestConfig::default()
    }
}

/// A random section: lengths 0.5-40 m, areas 1e-4-1e-2 m², steel to tungsten densities,
/// moduli 1e10-4e11 Pa (a wide range of impedances between neighbouring sections).
fn section() -> impl Strategy<Value = Section> {
    (
        0.5f64..40.0,
        1e-4f64..1e-2,
        1000.0f64..20_000.0,
        1e10f64..4e11,
    )
        .prop_map(
            |(length_m, area_m2, density_kg_m3, youngs_modulus_pa)| Section {
                length_m,
                area_m2,
                density_kg_m3,
                youngs_modulus_pa,
            },
        )
}

fn string() -> impl Strategy<Value = DrillString> {
    prop::collection::vec(section(), 1..6)
        .prop_map(|s| DrillString::new(s).expect("at least one section"))
}

fn mass_kind() -> impl Strategy<Value = MassMatrix> {
    prop_oneof![
        Just(MassMatrix::Consistent),
        Just(MassMatrix::Lumped),
        Just(MassMatrix::Mixed)
    ]
}

/// `L D L^T` pivots of a symmetric tridiagonal matrix given densely (row-major `n x n`).
fn ldl_pivots(a: &[f64], n: usize) -> Vec<f64> {
    let mut d = Vec::with_capacity(n);
    for i in 0..n {
        let off = if i == 0 { 0.0 } else { a[i * n + i - 1] };
        let prev = if i == 0 { 1.0 } else { d[i - 1] };
        d.push(a[i * n + i] - off * off / prev);
    }
    d
}

fn assert_tridiagonal_symmetric(a: &[f64], n: usize, what: &str) -> Result<(), TestCaseError> {
    for i in 0..n {
        for j in 0..n {
            prop_assert_eq!(
                a[i * n + j],
                a[j * n + i],
                "{} not symmetric at {},{}",
                what,
                i,
                j
            );
            if i.abs_diff(j) > 1 {
                prop_assert_eq!(a[i * n + j], 0.0, "{} not tridiagonal at {},{}", what, i, j);
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(500))]

    #[test]
    fn random_strings_give_symmetric_conservative_matrices_with_one_rigid_mode(
        string in string(),
        extra in 0usize..80,
        kind in mass_kind(),
        by_size in any::<bool>(),
    ) {
        let ns = string.sections().len();
        let resolution = if by_size {
            MeshResolution::ElementSize(string.length_m() / (ns + extra) as f64)
        } else {
            MeshResolution::Elements(ns + extra)
        };
        let mesh = Mesh::build(&string, resolution);
        // Section boundaries are nodes (each element lies in one section).
        for b in string.section_boundaries_m() {
            let near = mesh.nodes_m().iter().map(|x| (x - b).abs()).fold(f64::INFINITY, f64::min);
            prop_assert!(near <= 4.0 * EPS * string.length_m(), "boundary {b} m: nearest node {near} m away");
        }
        let model = FeModel::new(mesh.clone(), kind, TopBoundary::Free);
        let n = model.dof_count();
        prop_assert_eq!(n, mesh.node_count());
        let (k, m) = model.dense_matrices();
        assert_tridiagonal_symmetric(&k, n, "K")?;
        assert_tridiagonal_symmetric(&m, n, "M")?;
        if kind == MassMatrix::Lumped {
            for i in 0..n {
                for j in 0..n {
                    if i != j {
                        prop_assert_eq!(m[i * n + j], 0.0);
                    }
                }
            }
        }
        // Mass conservation: the sum of n² entries (3n - 2 nonzero) has relative rounding
        // below 3 n eps.
        let total: f64 = m.iter().sum();
        let expect = string.mass_kg();
        prop_assert!((total - expect).abs() <= 3.0 * n as f64 * EPS * expect, "1^T M 1 = {total}, sum rho S L = {expect}");
        prop_assert!((model.total_mass_kg() - expect).abs() <= 3.0 * n as f64 * EPS * expect);
        // M positive definite.
        for (i, d) in ldl_pivots(&m, n).iter().enumerate() {
            prop_assert!(*d > 0.0, "M pivot {i} = {d}");
        }
        // K: rigid-body null vector, K 1 = 0 row by row (two or three terms of size k_ii).
        let kmax = (0..n).map(|i| k[i * n + i]).fold(0.0, f64::max);
        for i in 0..n {
            let row: f64 = (0..n).map(|j| k[i * n + j]).sum();
            prop_assert!(row.abs() <= 4.0 * EPS * kmax, "K row {i} sums to {row}");
        }
        // ... and exactly one: n - 1 positive pivots (each an element stiffness E S / h, far
        // above the rounding), the last one zero to 4 n eps max k_ii (module doc).
        let d = ldl_pivots(&k, n);
        let tol = 4.0 * n as f64 * EPS * kmax;
        for (i, di) in d[..n - 1].iter().enumerate() {
            prop_assert!(*di > tol, "K pivot {i} = {di} (tol {tol})");
        }
        prop_assert!(d[n - 1].abs() <= tol, "last K pivot {} (tol {tol})", d[n - 1]);

        // A fixed or spring top removes the rigid-body mode: K positive definite.
        for top in [TopBoundary::Fixed, TopBoundary::Spring { stiffness_n_m: 1e-3 * kmax, damping_n_s_m: 0.0 }] {
            let constrained = FeModel::new(mesh.clone(), kind, top);
            let nc = constrained.dof_count();
            let (kc, _) = constrained.dense_matrices();
            for (i, di) in ldl_pivots(&kc, nc).iter().enumerate() {
                prop_assert!(*di > tol, "{top:?}: K pivot {i} = {di}");
            }
        }
    }
}

#[derive(Default)]
struct Memory {
    samples: Vec<Sample>,
}

impl Observer for Memory {
    fn sample(&mut self, s: &Sample) -> dthsim::solver::ObserverResult {
        self.samples.push(s.clone());
        Ok(())
    }
    fn field(&mut self, _f: &FieldFrame) -> dthsim::solver::ObserverResult {
        Ok(())
    }
}

/// A random piecewise-linear pulse: corners at whole steps, zero at both ends, forces up to
/// 1e6 N of either sign.
fn pulse() -> impl Strategy<Value = Vec<(u32, f64)>> {
    prop::collection::vec((1u32..12, -1e6f64..1e6), 1..8).prop_map(|segs| {
        let mut k = 0;
        let mut corners = vec![(0, 0.0)];
        for (len, f) in segs {
            k += len;
            corners.push((k, f));
        }
        corners.push((k + 3, 0.0));
        corners
    })
}

fn damping() -> impl Strategy<Value = Damping> {
    prop_oneof![
        Just(Damping::None),
        (1e-7f64..1e-5).prop_map(|beta_s| Damping::Rayleigh {
            alpha_per_s: 0.0,
            beta_s
        }),
        (0.0f64..0.05).prop_map(|ratio| Damping::Modal { ratio }),
    ]
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn momentum_equals_impulse_for_random_pulses(
        string in string(),
        extra in 0usize..40,
        corners in pulse(),
        damping in damping(),
    ) {
        let ns = string.sections().len();
        let model = FeModel::new(
            Mesh::build(&string, MeshResolution::Elements(ns + extra)),
            MassMatrix::Mixed,
            TopBoundary::Free,
        );
        let dt = 1e-5;
        let at = |t: f64| -> f64 {
            // Linear between corners (times k dt), zero outside.
            let s = t / dt;
            corners
                .windows(2)
                .find(|w| s >= w[0].0 as f64 && s <= w[1].0 as f64)
                .map(|w| {
                    let (k0, f0) = (w[0].0 as f64, w[0].1);
                    let (k1, f1) = (w[1].0 as f64, w[1].1);
                    f0 + (f1 - f0) * (s - k0) / (k1 - k0)
                })
                .unwrap_or(0.0)
        };
        // Exact impulse up to t = k dt, and the scale sum |F| dt for the tolerance.
        let impulse_to = |k: u32| -> f64 {
            corners.windows(2).map(|w| {
                let (k0, f0, k1, f1) = (w[0].0, w[0].1, w[1].0, w[1].1);
                if k <= k0 { 0.0 } else if k >= k1 {
                    (k1 - k0) as f64 * dt * 0.5 * (f0 + f1)
                } else {
                    let fk = f0 + (f1 - f0) * (k - k0) as f64 / (k1 - k0) as f64;
                    (k - k0) as f64 * dt * 0.5 * (f0 + fk)
                }
            }).sum()
        };
        let scale: f64 = corners.windows(2).map(|w| (w[1].0 - w[0].0) as f64 * dt * 0.5 * (w[0].1.abs() + w[1].1.abs())).sum();
        let steps = corners.last().map(|c| c.0).unwrap_or(0) + 20;
        let spec = RunSpec {
            method: AlphaParams::average_acceleration(),
            method_name: "average acceleration".into(),
            dt_s: dt,
            duration_s: steps as f64 * dt,
            sample_every: 1,
            field_every: 0,
            dense_from_s: f64::INFINITY,
            field_stride: 1,
            probes: vec![],
            damping,
            feed_force_n: 0.0,
        };
        let mut obs = Memory::default();
        let force = |t: f64| at(t);
        simulate(&model, &spec, &force, &mut obs, None).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(obs.samples.len() as u32 >= steps);
        // Rounding: each step's solve and the sum 1^T M v carry ~ n eps relative (n <= 45 DOF),
        // accumulated over <= 110 steps: 45 * 110 * 2.2e-16 = 1.1e-12; bound 1e-10 of the
        // absolute impulse leaves a factor ~100 for the modal transform's conditioning.
        let tol = 1e-10 * scale;
        let mass = string.mass_kg();
        for s in &obs.samples {
            let k = (s.t_s / dt).round() as u32;
            let want = impulse_to(k);
            prop_assert!((s.momentum_n_s - want).abs() <= tol,
                "{damping:?}: t = {} s: P = {} N s, impulse {} N s (tol {tol})", s.t_s, s.momentum_n_s, want);
            prop_assert!((s.rigid[1] - s.momentum_n_s / mass).abs() <= tol / mass,
                "rigid velocity {} vs P/m {}", s.rigid[1], s.momentum_n_s / mass);
        }
    }
}
