//! Foundation tests: FE matrices, modal analysis against the exact rod, convergence orders.

use dthsim::commands::modes::mode_table;
use dthsim::modal::{elastic_frequencies_hz, exact_frequencies_hz, FeModes};
use dthsim::model::{DrillString, FeModel, MassMatrix, Mesh, MeshResolution, Section, TopBoundary};
use dthsim::scenario::Scenario;
use faer::{Mat, Side};

const KINDS: [MassMatrix; 3] = [
    MassMatrix::Consistent,
    MassMatrix::Lumped,
    MassMatrix::Mixed,
];

use dthsim::reference::paper_section as paper_rod;

fn model(string: &DrillString, n: usize, kind: MassMatrix, top: TopBoundary) -> FeModel {
    FeModel::new(Mesh::build(string, MeshResolution::Elements(n)), kind, top)
}

fn multi_section() -> DrillString {
    DrillString::new(vec![
        paper_rod(40.0),
        Section {
            length_m: 7.5,
            area_m2: 0.012,
            density_kg_m3: 7800.0,
            youngs_modulus_pa: 2.1e11,
        },
        Section {
            length_m: 3.0,
            area_m2: 0.02,
            density_kg_m3: 8000.0,
            youngs_modulus_pa: 1.9e11,
        },
    ])
    .unwrap()
}

#[test]
fn paper_l1_fundamental_is_20_hz() {
    let s = Scenario::load(std::path::Path::new("scenarios/paper-l1-128m.toml")).unwrap();
    let (_, rows) = mode_table(&s, 10).unwrap();
    let f1 = rows[0].fe_hz;
    // The paper's f1 = a / (2 l) = 2561.35 / 128.07 = 20.00 Hz (printed to 0.01 Hz).
    assert!((f1 - 20.00).abs() < 0.005, "f1 = {f1}");
    let exact = 2561.35 / 128.07;
    assert!((rows[0].exact_hz.unwrap() - exact).abs() / exact < 1e-5);
    // The default discretisation is consistent mass (its time integration cancels the
    // spatial error, see discretisation.rs): the FE modes alone are too high by theta²/24
    // (next term O(theta⁴), negligible at theta < 0.05), theta = i pi h / l.
    let plan = dthsim::discretisation::scenario_plan(&s);
    assert_eq!(plan.mass, MassMatrix::Consistent);
    let (model, _) = mode_table(&s, 1).unwrap();
    let h = model.mesh().max_element_length_m();
    for r in &rows {
        let theta = r.mode as f64 * std::f64::consts::PI * h / 128.07;
        let e = r.relative_error().unwrap();
        let lead = theta * theta / 24.0;
        assert!(
            e > 0.0 && (e - lead).abs() < 0.01 * lead + 1e-11,
            "{r:?}: {e} vs {lead}"
        );
    }
    // Space and time together meet the target zeta / 10 up to f_max.
    assert!(plan.estimated_error.abs() <= plan.target, "{plan:?}");
}

/// Observed order of the frequency error of modes 1..=10 from three meshes `8i, 16i, 32i`
/// elements (the same `theta = k h = pi/8, pi/16, pi/32` for every mode, so all modes are in
/// the asymptotic range and above rounding: the smallest error, mixed mass at `pi/32`, is
/// `theta^4/480 = 1.9e-7`, while Sturm bisection is accurate to ~1e-12).
fn observed_orders(kind: MassMatrix) -> Vec<(f64, f64)> {
    let l = 100.0;
    let rod = paper_rod(l);
    let s = DrillString::uniform(rod);
    (1..=10)
        .map(|i| {
            let exact = exact_frequencies_hz(&rod, TopBoundary::Free, i)[i - 1];
            let errs: Vec<f64> = [8, 16, 32]
                .iter()
                .map(|m| {
                    let f = elastic_frequencies_hz(&model(&s, m * i, kind, TopBoundary::Free), i);
                    (f[i - 1] - exact) / exact
                })
                .collect();
            // Least-squares slope of log|e| against log h over the three meshes (h halves).
            let y: Vec<f64> = errs.iter().map(|e| e.abs().ln()).collect();
            let x = [0.0, -(2f64.ln()), -2.0 * 2f64.ln()];
            let xm = x.iter().sum::<f64>() / 3.0;
            let ym = y.iter().sum::<f64>() / 3.0;
            let slope = x
                .iter()
                .zip(&y)
                .map(|(a, b)| (a - xm) * (b - ym))
                .sum::<f64>()
                / x.iter().map(|a| (a - xm).powi(2)).sum::<f64>();
            (slope, errs[0])
        })
        .collect()
}

#[test]
fn frequency_error_converges_at_the_theoretical_orders() {
    // Theory (docs/physics.md §6): consistent +theta²/24, lumped -theta²/24, mixed -theta⁴/480.
    // Tolerance ±0.2 on the order: the next term of each dispersion series is O(theta²)
    // relative to the leading one, i.e. a few per cent at theta = pi/8, which shifts the
    // fitted slope by well under 0.1.
    for (kind, order, sign) in [
        (MassMatrix::Consistent, 2.0, 1.0),
        (MassMatrix::Lumped, 2.0, -1.0),
        (MassMatrix::Mixed, 4.0, -1.0),
    ] {
        for (i, (p, e)) in observed_orders(kind).into_iter().enumerate() {
            assert!(
                (p - order).abs() <= 0.2,
                "{kind:?} mode {}: order {p}",
                i + 1
            );
            assert_eq!(e.signum(), sign, "{kind:?} mode {}: error {e}", i + 1);
        }
    }
}

#[test]
fn lumped_mass_matches_the_discrete_dispersion_relation() {
    // A uniform free-free chain with lumped mass has the modes cos(i pi x_j / l) at the nodes
    // and omega_i = (2 a / h) sin(theta_i / 2), theta_i = i pi h / l, exactly.
    let rod = paper_rod(60.0);
    let s = DrillString::uniform(rod);
    let n = 50;
    let h = 60.0 / n as f64;
    let f = elastic_frequencies_hz(&model(&s, n, MassMatrix::Lumped, TopBoundary::Free), 20);
    for (i, fi) in f.iter().enumerate() {
        let theta = (i + 1) as f64 * std::f64::consts::PI * h / 60.0;
        let w = 2.0 * rod.wave_speed_m_s() / h * (theta / 2.0).sin();
        let expect = w / (2.0 * std::f64::consts::PI);
        assert!(
            (fi - expect).abs() / expect < 1e-11,
            "mode {}: {fi} vs {expect}",
            i + 1
        );
    }
}

fn dense(a: &sprs::CsMat<f64>) -> Mat<f64> {
    let mut m = Mat::zeros(a.rows(), a.cols());
    for (v, (r, c)) in a.iter() {
        m[(r, c)] = *v;
    }
    m
}

#[test]
fn matrices_conserve_mass_are_symmetric_and_have_the_rigid_null_vector() {
    for string in [DrillString::uniform(paper_rod(128.07)), multi_section()] {
        for kind in KINDS {
            let m = model(&string, 37, kind, TopBoundary::Free);
            let (kd, md) = (dense(m.stiffness()), dense(m.mass()));
            let n = m.dof_count();
            // Total mass 1^T M 1 = sum rho S l (relative rounding ~ n eps).
            let total: f64 = m.mass().iter().map(|(v, _)| *v).sum();
            let expect = string.mass_kg();
            assert!(
                (total - expect).abs() / expect < 1e-13,
                "{kind:?}: {total} vs {expect}"
            );
            let kmax = (0..n).map(|i| kd[(i, i)].abs()).fold(0.0, f64::max);
            for i in 0..n {
                // K 1 = 0: the rigid-body null vector, to rounding of the row sums.
                let row: f64 = (0..n).map(|j| kd[(i, j)]).sum();
                assert!(row.abs() <= 1e-12 * kmax, "K row {i} sums to {row}");
                for j in 0..n {
                    assert_eq!(kd[(i, j)], kd[(j, i)]);
                    assert_eq!(md[(i, j)], md[(j, i)]);
                }
            }
            // M positive definite: Cholesky succeeds and every pivot is positive.
            let llt = md.llt(Side::Lower).expect("M must be SPD");
            for i in 0..n {
                assert!(llt.L()[(i, i)] > 0.0);
            }
        }
    }
}

#[test]
fn multi_section_modes_are_mass_orthonormal() {
    let string = multi_section();
    for kind in KINDS {
        let m = model(&string, 60, kind, TopBoundary::Free);
        let modes = FeModes::compute(&m, 61).unwrap();
        assert_eq!(modes.rigid_body(), Some(0));
        let phi = modes.shapes();
        let md = dense(m.mass());
        let g = phi.transpose() * &md * phi;
        for i in 0..g.nrows() {
            for j in 0..g.ncols() {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!(
                    (g[(i, j)] - want).abs() < 1e-10,
                    "{kind:?} ({i},{j}) = {}",
                    g[(i, j)]
                );
            }
        }
        // Rigid-body mode: constant, 1 / sqrt(m_total).
        let c = 1.0 / string.mass_kg().sqrt();
        for i in 0..phi.nrows() {
            assert!((phi[(i, 0)] - c).abs() < 1e-8 * c);
        }
        // Dense and Sturm frequencies agree.
        let sturm = elastic_frequencies_hz(&m, 20);
        let densef = modes.elastic_frequencies_hz();
        for (a, b) in sturm.iter().zip(&densef) {
            assert!((a - b).abs() / a < 1e-8, "{a} vs {b}");
        }
    }
}

#[test]
fn fixed_and_spring_tops_match_their_exact_frequencies() {
    let rod = paper_rod(80.0);
    let s = DrillString::uniform(rod);
    for top in [
        TopBoundary::Fixed,
        TopBoundary::Spring {
            stiffness_n_m: 5e7,
            damping_n_s_m: 0.0,
        },
    ] {
        let m = model(&s, 2000, MassMatrix::Mixed, top);
        assert!(!m.has_rigid_body_mode());
        let fe = elastic_frequencies_hz(&m, 5);
        let ex = exact_frequencies_hz(&rod, top, 5);
        let h = 80.0 / 2000.0;
        for (a, b) in fe.iter().zip(&ex) {
            let theta = 2.0 * std::f64::consts::PI * b * h / rod.wave_speed_m_s();
            let err = (a - b).abs() / b;
            // Fixed top: the interior fourth-order error theta^4/480 (< 1e-11 here), bounded
            // by 1e-9 for the bisection of the exact root. A spring at the top node breaks
            // the mixed mass's fourth-order cancellation at the boundary, leaving an
            // O(theta²) error; it must stay below the second-order bound theta²/24.
            let bound = match top {
                TopBoundary::Fixed => 1e-9,
                _ => theta * theta / 24.0,
            };
            assert!(
                err < bound,
                "{top:?}: {a} vs {b}, error {err:e} > {bound:e}"
            );
        }
    }
}
