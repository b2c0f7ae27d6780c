//! The fast modal engine (issue 16): the `O(n²)` basis against the dense reference, and the
//! exact jumps over force-free intervals against stepping every step.

#![allow(clippy::needless_range_loop)] // small dense index arithmetic in the checks

use dthsim::modal::sturm::lowest_eigenvalues;
use dthsim::modal::FeModes;
use dthsim::model::{DrillString, FeModel, MassMatrix, Mesh, MeshResolution, Section, TopBoundary};
use dthsim::scenario::Damping;
use dthsim::solver::{
    simulate_engine, AlphaParams, EngineOptions, FieldFrame, Forcing, FormulationChoice, Observer,
    ProbeSpec, RunSpec, Sample, Tri,
};

fn section(l: f64, area: f64, rho: f64, e: f64) -> Section {
    Section {
        length_m: l,
        area_m2: area,
        density_kg_m3: rho,
        youngs_modulus_pa: e,
    }
}

fn paper(l: f64) -> Section {
    section(l, 0.0057, 7850.0, 2.06e11)
}

/// The three strings of the issue: uniform, multi-section (pipe, heavy collar, soft hammer
/// body: impedance steps and nearly decoupled high modes), spring top.
fn models(elements: usize, mass: MassMatrix) -> Vec<(&'static str, FeModel)> {
    let uniform = DrillString::uniform(paper(60.0));
    let multi = DrillString::new(vec![
        paper(40.0),
        section(8.0, 0.012, 7850.0, 2.06e11),
        section(3.0, 0.004, 2700.0, 0.7e11),
    ])
    .unwrap();
    let res = MeshResolution::Elements(elements);
    vec![
        (
            "uniform",
            FeModel::new(Mesh::build(&uniform, res), mass, TopBoundary::Free),
        ),
        (
            "multi-section",
            FeModel::new(Mesh::build(&multi, res), mass, TopBoundary::Free),
        ),
        (
            "spring-top",
            FeModel::new(
                Mesh::build(&uniform, res),
                mass,
                TopBoundary::Spring {
                    stiffness_n_m: 5e7,
                    damping_n_s_m: 0.0,
                },
            ),
        ),
        (
            "fixed-top multi-section",
            FeModel::new(Mesh::build(&multi, res), mass, TopBoundary::Fixed),
        ),
    ]
}

/// max |Phi^T M Phi - I| and max_j |K phi_j - lambda_j M phi_j| / (lambda_max |M phi_j|).
fn orthonormality_and_residual(model: &FeModel, modes: &FeModes) -> (f64, f64) {
    let k = Tri::from_csr(model.stiffness());
    let m = Tri::from_csr(model.mass());
    let phi = modes.shapes();
    let (n, c) = (phi.nrows(), phi.ncols());
    let cols: Vec<Vec<f64>> = (0..c)
        .map(|j| (0..n).map(|i| phi[(i, j)]).collect())
        .collect();
    let mut mcols = vec![vec![0.0; n]; c];
    for j in 0..c {
        m.mul_into(&cols[j], &mut mcols[j]);
    }
    let mut orth: f64 = 0.0;
    for a in 0..c {
        for b in a..c {
            let g: f64 = cols[a].iter().zip(&mcols[b]).map(|(x, y)| x * y).sum();
            let want = if a == b { 1.0 } else { 0.0 };
            orth = orth.max((g - want).abs());
        }
    }
    let lam_max = modes.omega_rad_s()[c - 1].powi(2);
    let mut kphi = vec![0.0; n];
    let mut res: f64 = 0.0;
    for j in 0..c {
        k.mul_into(&cols[j], &mut kphi);
        let lam = modes.omega_rad_s()[j].powi(2);
        let r = kphi
            .iter()
            .zip(&mcols[j])
            .map(|(a, b)| (a - lam * b).powi(2))
            .sum::<f64>()
            .sqrt();
        let mn = mcols[j].iter().map(|x| x * x).sum::<f64>().sqrt();
        res = res.max(r / (lam_max * mn));
    }
    (orth, res)
}

#[test]
fn pencil_basis_matches_the_dense_reference_and_is_m_orthonormal() {
    for mass in [MassMatrix::Consistent, MassMatrix::Lumped] {
        for (name, model) in models(300, mass) {
            let n = model.dof_count();
            let fast = FeModes::compute(&model, n).unwrap();
            let dense = FeModes::compute_dense(&model, n).unwrap();
            let sturm = lowest_eigenvalues(&model, n);
            let lam_max = sturm[n - 1];
            let (mut vs_sturm, mut vs_dense, mut vs_dense_abs): (f64, f64, f64) = (0.0, 0.0, 0.0);
            for j in 0..n {
                let a = fast.omega_rad_s()[j].powi(2);
                let b = dense.omega_rad_s()[j].powi(2);
                if Some(j) == fast.rigid_body() {
                    assert_eq!(a, 0.0);
                    assert_eq!(dense.rigid_body(), Some(j));
                    continue;
                }
                vs_sturm = vs_sturm.max((a - sturm[j]).abs() / sturm[j]);
                vs_dense = vs_dense.max((a - b).abs() / b);
                vs_dense_abs = vs_dense_abs.max((a - b).abs() / lam_max);
            }
            let (orth, res) = orthonormality_and_residual(&model, &fast);
            let (orth_d, res_d) = orthonormality_and_residual(&model, &dense);
            println!(
                "{name} {mass:?} n={n}: eigenvalues vs scalar Sturm {vs_sturm:.1e}, vs dense \
                 {vs_dense:.1e} relative ({vs_dense_abs:.1e} of lambda_max); M-orthonormality \
                 {orth:.1e} (dense {orth_d:.1e}); residual {res:.1e} (dense {res_d:.1e})"
            );
            // Both bisections stop at a bracket of 2 eps relative: they agree to a few eps
            // (the 1e-12 relative).
            assert!(vs_sturm < 1e-12, "{name}: {vs_sturm}");
            // The dense path is only as good as its own residual: an approximate eigenpair of
            // residual r (relative to lambda_max |M phi|) is within about r lambda_max cond(M)
            // (cond <= 3 for a consistent mass, 1 for lumped) of an eigenvalue.
            assert!(
                vs_dense_abs <= 3.0 * res_d.max(1e-14),
                "{name}: {vs_dense_abs} vs dense residual {res_d}"
            );
            assert!(orth < 1e-10, "{name}: {orth}");
            // A backward-stable eigenpair has a residual of a few eps lambda_max |M phi|.
            assert!(res < 1e-13, "{name}: {res}");
            // The rigid-body mode is exact: one constant, 1/sqrt(m) to the rounding of the two
            // mass sums (n terms each: n eps relative).
            if let Some(r) = fast.rigid_body() {
                let c = 1.0 / model.total_mass_kg().sqrt();
                let c0 = fast.shapes()[(0, r)];
                assert!((c0 - c).abs() <= n as f64 * f64::EPSILON * c, "{c0} vs {c}");
                for i in 0..n {
                    assert_eq!(fast.shapes()[(i, r)], c0);
                }
            }
        }
    }
}

#[test]
fn pencil_basis_stays_m_orthonormal_on_a_fine_mesh() {
    // 1500 elements: the consistent spectrum's top is clustered (gaps ~ 1e-6 lambda_max) and
    // the low modes' gaps are ~ 1e-6 lambda_max too; the clusters are re-orthogonalised.
    let model = FeModel::new(
        Mesh::build(
            &DrillString::uniform(paper(128.07)),
            MeshResolution::Elements(1500),
        ),
        MassMatrix::Consistent,
        TopBoundary::Free,
    );
    let n = model.dof_count();
    let fast = FeModes::compute(&model, n).unwrap();
    let (orth, res) = orthonormality_and_residual(&model, &fast);
    println!("n = {n}: M-orthonormality {orth:.1e}, residual {res:.1e}");
    assert!(orth < 1e-10, "{orth}");
    assert!(res < 1e-13, "{res}");
}

#[derive(Default)]
struct Memory {
    samples: Vec<Sample>,
    fields: Vec<FieldFrame>,
}

impl Observer for Memory {
    fn sample(&mut self, s: &Sample) -> dthsim::solver::ObserverResult {
        self.samples.push(s.clone());
        Ok(())
    }
    fn field(&mut self, f: &FieldFrame) -> dthsim::solver::ObserverResult {
        self.fields.push(f.clone());
        Ok(())
    }
}

/// A pulse train like the paper's: on for `tau` of every `period`, exactly zero elsewhere.
fn pulse(period: f64, tau: f64) -> impl Fn(f64) -> f64 + Sync {
    move |t: f64| {
        let s = t.rem_euclid(period);
        if t >= 0.0 && s < tau {
            -2.2e4 * (std::f64::consts::PI * s / tau).sin().powi(2) - 1.5e4
        } else {
            0.0
        }
    }
}

fn run(
    model: &FeModel,
    damping: Damping,
    feed: f64,
    opts: EngineOptions,
) -> (Memory, dthsim::solver::RunStats) {
    let l = model.mesh().length_m();
    let spec = RunSpec {
        method: AlphaParams::average_acceleration(),
        method_name: "average acceleration".into(),
        dt_s: 4e-6,
        duration_s: 0.06,
        sample_every: 7,
        field_every: 61,
        dense_from_s: 0.058,
        field_stride: 9,
        probes: vec![
            ProbeSpec {
                name: "top".into(),
                depth_m: 0.0,
            },
            ProbeSpec {
                name: "mid".into(),
                depth_m: 0.37 * l,
            },
            ProbeSpec {
                name: "bottom".into(),
                depth_m: l,
            },
        ],
        damping,
        feed_force_n: feed,
    };
    let f = pulse(0.02, 3.5e-4);
    let mut obs = Memory::default();
    let stats = simulate_engine(
        model,
        &spec,
        None,
        Forcing::Prescribed(&f),
        &mut obs,
        None,
        &opts,
    )
    .unwrap();
    (obs, stats)
}

type SampleChannel = Box<dyn Fn(&Sample) -> Vec<f64>>;
type FieldChannel = Box<dyn Fn(&FieldFrame) -> Vec<f64>>;

/// Largest difference of every output channel relative to that channel's largest magnitude.
fn channel_differences(a: &Memory, b: &Memory) -> Vec<(&'static str, f64)> {
    assert_eq!(a.samples.len(), b.samples.len());
    assert_eq!(a.fields.len(), b.fields.len());
    let mut out = vec![];
    let mut channel = |name: &'static str, x: Vec<f64>, y: Vec<f64>| {
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let d = x
            .iter()
            .zip(&y)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        out.push((name, if scale > 0.0 { d / scale } else { d }));
    };
    let s = |f: &dyn Fn(&Sample) -> Vec<f64>, m: &Memory| -> Vec<f64> {
        m.samples.iter().flat_map(f).collect()
    };
    let fr = |f: &dyn Fn(&FieldFrame) -> Vec<f64>, m: &Memory| -> Vec<f64> {
        m.fields.iter().flat_map(f).collect()
    };
    let chans: Vec<(&'static str, SampleChannel)> = vec![
        ("time", Box::new(|x: &Sample| vec![x.t_s])),
        ("force", Box::new(|x: &Sample| vec![x.force_n])),
        ("probe u", Box::new(|x: &Sample| x.probe_u_m.clone())),
        ("probe v", Box::new(|x: &Sample| x.probe_v_m_s.clone())),
        (
            "probe stress",
            Box::new(|x: &Sample| x.probe_stress_pa.clone()),
        ),
        ("bottom u", Box::new(|x: &Sample| vec![x.bottom_u_rel_m])),
        ("rigid", Box::new(|x: &Sample| x.rigid.to_vec())),
        (
            "kinetic rel",
            Box::new(|x: &Sample| vec![x.kinetic_relative_j]),
        ),
        (
            "kinetic rigid",
            Box::new(|x: &Sample| vec![x.kinetic_rigid_j]),
        ),
        ("strain", Box::new(|x: &Sample| vec![x.strain_j])),
        ("dissipated", Box::new(|x: &Sample| vec![x.dissipated_j])),
        ("work", Box::new(|x: &Sample| vec![x.work_j])),
        ("momentum", Box::new(|x: &Sample| vec![x.momentum_n_s])),
    ];
    for (name, f) in &chans {
        channel(name, s(f.as_ref(), a), s(f.as_ref(), b));
    }
    let fchans: Vec<(&'static str, FieldChannel)> = vec![
        ("field t", Box::new(|x: &FieldFrame| vec![x.t_s])),
        ("field u", Box::new(|x: &FieldFrame| x.u_rel_m.clone())),
        ("field v", Box::new(|x: &FieldFrame| x.v_rel_m_s.clone())),
        (
            "field stress",
            Box::new(|x: &FieldFrame| x.stress_pa.clone()),
        ),
    ];
    for (name, f) in &fchans {
        channel(name, fr(f.as_ref(), a), fr(f.as_ref(), b));
    }
    out
}

fn small_models() -> Vec<(&'static str, FeModel)> {
    models(240, MassMatrix::Consistent)
}

#[test]
fn jumped_run_equals_the_stepped_run_on_every_channel() {
    let jumps = EngineOptions::default();
    let modal_rayleigh = EngineOptions {
        formulation: FormulationChoice::Modal,
        ..EngineOptions::default()
    };
    let cases = [
        (Damping::Modal { ratio: 0.001 }, 0.0),
        (Damping::Modal { ratio: 0.02 }, 3.0e4),
        (
            Damping::Rayleigh {
                alpha_per_s: 0.5,
                beta_s: 2e-7,
            },
            3.0e4,
        ),
        (Damping::Viscous { c_n_s_m2: 40.0 }, 1e4),
        (Damping::None, 0.0),
    ];
    for (name, model) in small_models() {
        for (damping, feed) in &cases {
            let opts = if matches!(damping, Damping::Modal { .. }) {
                jumps
            } else {
                modal_rayleigh
            };
            if matches!(damping, Damping::Viscous { .. }) && name.contains("multi") {
                continue; // not proportional (rho S varies): physical coordinates, no jumps
            }
            let (a, sa) = run(&model, *damping, *feed, opts);
            let (b, sb) = run(
                &model,
                *damping,
                *feed,
                EngineOptions {
                    jumps: false,
                    ..opts
                },
            );
            assert_eq!(sa.formulation, "modal");
            assert_eq!(sb.formulation, "modal");
            assert_eq!(sa.steps, sb.steps);
            let worst = channel_differences(&a, &b)
                .into_iter()
                .fold(("", 0.0f64), |w, c| if c.1 > w.1 { c } else { w });
            println!(
                "{name}, {damping:?}, feed {feed} N: worst channel {} at {:.1e} ({} samples, {} fields)",
                worst.0,
                worst.1,
                a.samples.len(),
                a.fields.len()
            );
            // Rounding only: each jump applies ~log2(7) products of 3x3 maps whose entries are
            // O(1), so the jumped state differs by a few eps per sample, accumulating over the
            // ~2000 samples at most linearly: ~2000 * 10 eps ~ 5e-12 of the channel's scale.
            assert!(worst.1 < 1e-10, "{name} {damping:?}: {worst:?}");
        }
    }
}

#[test]
fn modal_rayleigh_equals_the_physical_formulation() {
    // The same Newmark equations in two bases: the difference is the basis' rounding
    // (M-orthonormal to ~1e-13 here) times the response; 1e-9 of each channel's scale leaves
    // two orders of margin over the measured difference and fails on any modelling slip
    // (a missed damping term changes the dissipated energy at O(1)).
    let modal = EngineOptions {
        formulation: FormulationChoice::Modal,
        ..EngineOptions::default()
    };
    let physical = EngineOptions {
        formulation: FormulationChoice::Physical,
        ..EngineOptions::default()
    };
    for (name, model) in small_models() {
        for (damping, feed) in [
            (
                Damping::Rayleigh {
                    alpha_per_s: 0.5,
                    beta_s: 2e-7,
                },
                3.0e4,
            ),
            (Damping::Viscous { c_n_s_m2: 40.0 }, 0.0),
        ] {
            if matches!(damping, Damping::Viscous { .. }) && name.contains("multi") {
                // Non-uniform rho S: viscous damping is not proportional; the engine must
                // fall back to physical coordinates.
                let (_, s) = run(&model, damping, feed, modal);
                assert_eq!(s.formulation, "physical");
                continue;
            }
            let (a, sa) = run(&model, damping, feed, modal);
            let (b, sb) = run(&model, damping, feed, physical);
            assert_eq!(sa.formulation, "modal");
            assert_eq!(sb.formulation, "physical");
            let diffs = channel_differences(&a, &b);
            // Strain energy is the one channel weighted by K, and it has two error sources. The
            // modal side: a basis error e = |Phi^T M Phi - I|
            // couples low and high modes in Phi^T K Phi at e lambda_max, against the strain of
            // the low modes that carry the response (~ lambda_1): bound 10 e lambda_max /
            // lambda_1, from this basis' measured e.
            let modes = FeModes::compute(&model, model.dof_count()).unwrap();
            let (orth, _) = orthonormality_and_residual(&model, &modes);
            let w = modes.omega_rad_s();
            let first = usize::from(modes.rigid_body().is_some());
            let basis_tol = 10.0 * orth.max(f64::EPSILON) * (w[w.len() - 1] / w[first]).powi(2);
            // The physical side holds absolute displacements (rigid drift U under the feed):
            // each step rounds every DOF at eps |u|, so after `steps` steps an element's
            // difference is off by at most 2 steps eps u_max (worst case, linear growth), and
            // |dS| <= d sum k_e |du_e| <= d sqrt(sum k_e) sqrt(2 S) (Cauchy-Schwarz).
            let u_max = b
                .samples
                .iter()
                .map(|x| x.rigid[0].abs() + x.bottom_u_rel_m.abs())
                .fold(0.0f64, f64::max);
            let k_sum: f64 = model
                .mesh()
                .elements()
                .iter()
                .map(|e| e.axial_stiffness_n / e.length_m)
                .sum();
            let s_max = b.samples.iter().map(|x| x.strain_j).fold(0.0f64, f64::max);
            let d = 2.0 * sb.steps as f64 * f64::EPSILON * u_max;
            let physical_tol = d * (2.0 * k_sum * s_max).sqrt() / s_max;
            let strain_tol = basis_tol + physical_tol;
            let worst = diffs
                .iter()
                .filter(|c| c.0 != "strain")
                .fold(("", 0.0f64), |w, c| if c.1 > w.1 { *c } else { w });
            let strain = diffs.iter().find(|c| c.0 == "strain").unwrap().1;
            println!(
                "{name}, {damping:?}: modal vs physical worst linear channel {} at {:.1e}; strain \
                 {strain:.1e} (bound {strain_tol:.1e})",
                worst.0, worst.1
            );
            assert!(worst.1 < 1e-9, "{name} {damping:?}: {diffs:?}");
            assert!(strain < strain_tol, "{name} {damping:?}: {diffs:?}");
        }
    }
}

#[test]
fn a_top_dashpot_keeps_the_physical_formulation() {
    let model = FeModel::new(
        Mesh::build(
            &DrillString::uniform(paper(30.0)),
            MeshResolution::Elements(60),
        ),
        MassMatrix::Consistent,
        TopBoundary::Spring {
            stiffness_n_m: 5e7,
            damping_n_s_m: 1e4,
        },
    );
    let opts = EngineOptions {
        formulation: FormulationChoice::Modal,
        ..EngineOptions::default()
    };
    let (_, s) = run(
        &model,
        Damping::Rayleigh {
            alpha_per_s: 0.5,
            beta_s: 2e-7,
        },
        0.0,
        opts,
    );
    assert_eq!(s.formulation, "physical");
}

/// The closed-form discrete-cosine basis of a uniform chain (`FeModes::compute` and the run's
/// rows take it) against the general Sturm + twisted-factorisation path on the same model.
#[test]
fn uniform_closed_form_equals_the_general_path() {
    for (top, mass, elements) in [
        (TopBoundary::Free, MassMatrix::Mixed, 3148),
        (TopBoundary::Free, MassMatrix::Consistent, 400),
        (TopBoundary::Fixed, MassMatrix::Lumped, 400),
    ] {
        let model = FeModel::new(
            Mesh::build(
                &DrillString::uniform(paper(128.07)),
                MeshResolution::Elements(elements),
            ),
            mass,
            top,
        );
        let n = model.dof_count();
        let mut general = vec![0.0; n * n];
        let (w_gen, rigid_gen) =
            dthsim::modal::pencil::for_each_mode_general(&model, |j, _, phi| {
                general[j * n..(j + 1) * n].copy_from_slice(phi);
            })
            .unwrap();
        let mut closed = vec![0.0; n * n];
        let (w_cf, rigid_cf) = dthsim::modal::pencil::for_each_mode(&model, |j, _, phi| {
            closed[j * n..(j + 1) * n].copy_from_slice(phi);
        })
        .unwrap();
        assert_eq!(rigid_gen, rigid_cf);
        // The general path brackets to 2 eps relative, but its counts come from the explicitly
        // formed K - sigma M, whose diagonal carries an absolute rounding of eps |K_ii|: its
        // eigenvalues are exact to about eps lambda_max absolute (Weyl), i.e. eps
        // lambda_max / lambda_j relative for the low modes of a fine mesh. The closed form is
        // exact to a few ulps (checked against a 40-digit bisection of the same f64 matrices:
        // 3.9e-16 and 5.2e-16 for modes 1 and 2 of the 3148-element mixed mesh).
        let lam_max = w_cf[n - 1].powi(2);
        let mut eig: f64 = 0.0;
        let mut worst = 0;
        let mut vec_err: f64 = 0.0;
        for j in 0..n {
            if Some(j) == rigid_cf {
                assert_eq!(w_cf[j], 0.0);
                continue;
            }
            let (a, b) = (w_cf[j].powi(2), w_gen[j].powi(2));
            let e = (a - b).abs() / b;
            if e > eig {
                eig = e;
                worst = j;
            }
            assert!(
                (a - b).abs() <= 1e-12 * b + 4.0 * f64::EPSILON * lam_max,
                "{top:?} {mass:?} mode {j}: {a} vs {b}"
            );
            let (a, b) = (&closed[j * n..(j + 1) * n], &general[j * n..(j + 1) * n]);
            let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let d = a
                .iter()
                .zip(b)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            vec_err = vec_err.max(d / scale);
        }
        println!(
            "{top:?} {mass:?} n={n}: eigenvalues {eig:.1e} relative (worst mode {worst}), \
             vectors {vec_err:.1e}"
        );
        // The general path's vector error along a neighbour is about eps lambda_max / gap
        // (pencil.rs): at 3148 elements the lowest gaps are ~1e-7 lambda_max, so ~1e-9.
        assert!(vec_err < 1e-8, "{vec_err}");
    }
}
