//! Per-section discretisation (issue 17 item 2, src/discretisation.rs "Several sections, one
//! step"): 100 m of the paper's pipe over 1 m of a 0.02 m² body of the same steel, the paper's
//! pulse at T = 0.05 s, constant zeta = 0.001, with the automatic mesh and step.
//!
//! The FE steady state is the average-acceleration scheme's own one on the plan's mesh and step
//! (the FE frequency domain at the warped frequencies `(2/dt) tan(Omega dt / 2)`, exact at the
//! step times: `validation::frequency`), which is what a time-domain run of the default
//! discretisation settles on (tests/validation.rs checks the time loop against it). The
//! reference is an independent continuum solution: per harmonic, the transfer matrix of each
//! section with the complex modulus `E (1 + 2 i zeta)` (written out here, not taken from the
//! crate), stress `N(x) / S(x)` for a unit force at the bottom of a free-top string.

use dthsim::analytic::{peak_to_peak, Phasors};
use dthsim::case::model_for;
use dthsim::discretisation::{scenario_plan, Plan};
use dthsim::modal::FeModes;
use dthsim::model::{FeModel, Mesh, MeshResolution, Section};
use dthsim::scenario::Scenario;
use dthsim::validation::frequency::{fe_steady_phasors, Functional};
use nalgebra::Complex;

type C64 = Complex<f64>;

/// Harmonics of the paper's pulse summed (to 20 kHz, twice the plan's `f_max` of 10 kHz, as
/// `dthsim validate` does); both solutions use the same ones.
const HARMONICS: usize = 1000;

/// Depths compared, m: three in the pipe (30.3 m is the depth of the issue's -0.25 %) and one
/// near the bottom of the pipe, 4 m above the body.
const DEPTHS_M: [f64; 4] = [10.0, 30.3, 60.0, 97.0];

fn scenario() -> Scenario {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/two-section-body.toml");
    Scenario::load(&path).unwrap()
}

/// Stress phasor per unit bottom force at depth `x_m` at angular frequency `big_w`: the state
/// `(U, N)` goes from the free top `(1, 0)` down the sections with
/// `U' = cos(kL) U + sin(kL) / (E* S k) N`, `N' = -E* S k sin(kL) U + cos(kL) N`, and the
/// stress at `x` is `N(x) / (S(x) N(l))`.
fn continuum_stress_per_force(sections: &[Section], zeta: f64, big_w: f64, x_m: f64) -> C64 {
    let (mut u, mut n) = (C64::new(1.0, 0.0), C64::new(0.0, 0.0));
    let mut at_x = None;
    let mut x0 = 0.0;
    for s in sections {
        let e_star = C64::new(s.youngs_modulus_pa, 2.0 * zeta * s.youngs_modulus_pa);
        let k = (C64::new(s.density_kg_m3, 0.0) / e_star).sqrt() * big_w;
        let z = e_star * s.area_m2 * k;
        let carry = |u: C64, n: C64, len: f64| {
            let (c, sn) = ((k * len).cos(), (k * len).sin());
            (c * u + sn / z * n, -z * sn * u + c * n)
        };
        if at_x.is_none() && x_m <= x0 + s.length_m {
            let (_, nx) = carry(u, n, x_m - x0);
            at_x = Some(nx / s.area_m2);
        }
        (u, n) = carry(u, n, s.length_m);
        x0 += s.length_m;
    }
    at_x.expect("depth inside the string") / n
}

/// p2p stress at the step times `k dt` over one period of both solutions, for the model and
/// step given.
fn p2p_fe_and_continuum(s: &Scenario, model: &FeModel, dt_s: f64) -> Vec<(f64, f64)> {
    let zeta = 0.001;
    let series = s.excitation.fourier(HARMONICS).unwrap();
    let modes = FeModes::compute(model, model.dof_count()).unwrap();
    let period = s.excitation.period_s().unwrap();
    let steps = (period / dt_s).ceil() as usize;
    let times: Vec<f64> = (0..steps).map(|k| k as f64 * dt_s).collect();
    DEPTHS_M
        .iter()
        .map(|&x| {
            let sx = Functional::stress_at(model, x).unwrap();
            let fe = fe_steady_phasors(model, &modes, zeta, &series, &sx, Some(dt_s));
            let harmonics = (0..HARMONICS)
                .map(|i| {
                    let w = (i + 1) as f64 * series.omega_rad_s;
                    let f = C64::new(series.a[i], -series.b[i]);
                    continuum_stress_per_force(s.string.sections(), zeta, w, x) * f
                })
                .collect();
            let cont = Phasors {
                omega_rad_s: series.omega_rad_s,
                mean: 0.0, // p2p does not see the mean
                harmonics,
            };
            let pp =
                |p: &Phasors| peak_to_peak(&times.iter().map(|&t| p.at(t)).collect::<Vec<_>>());
            (pp(&fe), pp(&cont))
        })
        .collect()
}

fn errors(pairs: &[(f64, f64)]) -> Vec<f64> {
    pairs.iter().map(|(fe, c)| fe / c - 1.0).collect()
}

/// The automatic plan puts both sections at the optimal Courant number and within the target.
#[test]
fn every_section_meets_the_target_at_the_optimal_courant_number() {
    let s = scenario();
    let plan = scenario_plan(&s);
    assert!(plan.automatic_mesh && plan.automatic_dt);
    assert_eq!(plan.sections.len(), 2);
    for p in &plan.sections {
        // Same steel: the 1 m body's 25 elements and the pipe's 2500 give the same h, so both
        // sit at 1/sqrt(2) up to rounding.
        assert!(
            (p.courant - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9,
            "{plan:?}"
        );
        assert!(p.estimated_error.abs() <= plan.target, "{plan:?}");
    }
    assert!(plan.warnings.is_empty(), "{:?}", plan.warnings);
}

/// The issue's "Must show": steady p2p at four depths within 0.1 % of the continuum.
///
/// Tolerance: the plan bounds every section's relative frequency error by the target 1e-4 =
/// zeta / 10 up to f_max; a harmonic detuned by `delta` changes its resonant response by at most
/// `delta / zeta` relative (`|dH / H| = 2 omega² delta / |omega² - Omega² + 2 i zeta omega Omega|`
/// `<= delta / zeta`), i.e. <= 10 % at f_max, but the error falls as `theta⁴ ~ f⁴` and the
/// pulse's stress harmonics fall with `n`, so the p2p error is far below that of its highest
/// harmonics: the uniform 128.07 m string's default plan is within 0.06 % of the continuum
/// (issue 17: a quarter of the two-section string's -0.25 %). 0.1 % is the issue's
/// requirement; the old single-size plan (rebuilt below on the same string) misses it, so the
/// comparison discriminates. The two damping models (hysteretic `E (1 + 2 i zeta)` in the
/// continuum, constant modal viscous ratio in FE) coincide at a resonance
/// (`omega_j² (1 + 2 i zeta) - Omega²` vs `omega_j² - Omega² + 2 i zeta omega_j Omega` at
/// `Omega = omega_j`); their difference off resonance is part of what this comparison measures.
#[test]
fn steady_p2p_matches_the_continuum_within_0p1_percent() {
    let s = scenario();
    let plan = scenario_plan(&s);
    let model = model_for(&s, &plan);
    let new = p2p_fe_and_continuum(&s, &model, plan.dt_s);
    let e_new = errors(&new);

    // The single-size plan of before: one element size for every section (the uniform string's
    // h from theta a / omega_max) and dt from the smallest element.
    let h0 = match scenario_plan(&uniform_of(&s)).resolution {
        MeshResolution::ElementSize(h) => h,
        r => panic!("uniform plan {r:?}"),
    };
    let old_mesh = Mesh::build(&s.string, MeshResolution::ElementSize(h0));
    assert_eq!(
        old_mesh.element_count(),
        2483,
        "reconstruction of the old plan"
    );
    let a = s.string.sections()[0].wave_speed_m_s();
    let old_dt = std::f64::consts::FRAC_1_SQRT_2 * old_mesh.min_element_length_m() / a;
    println!(
        "default plan: {} elements, dt = {:.4e} s; old plan: {} elements, dt = {old_dt:.4e} s",
        model.mesh().element_count(),
        plan.dt_s,
        old_mesh.element_count()
    );
    let old_plan = Plan {
        resolution: MeshResolution::ElementSize(h0),
        ..plan.clone()
    };
    let old_model = model_for(&s, &old_plan);
    let e_old = errors(&p2p_fe_and_continuum(&s, &old_model, old_dt));

    for (i, x) in DEPTHS_M.iter().enumerate() {
        println!(
            "x = {x:6.2} m: continuum p2p {:.4} MPa, FE default {:.4} MPa ({:+.4} %), old single-size plan {:+.4} %",
            new[i].1 / 1e6,
            new[i].0 / 1e6,
            100.0 * e_new[i],
            100.0 * e_old[i]
        );
    }
    for (i, e) in e_new.iter().enumerate() {
        assert!(
            e.abs() <= 1e-3,
            "x = {} m: {:+.4} %",
            DEPTHS_M[i],
            100.0 * e
        );
    }
    assert!(
        e_old.iter().any(|e| e.abs() > 1e-3),
        "the old plan should miss 0.1 % somewhere: {e_old:?}"
    );
}

/// The scenario with its sections replaced by one section of the pipe (same length), to read
/// the single-section element size the old plan used for every section.
fn uniform_of(s: &Scenario) -> Scenario {
    let mut u = s.clone();
    let pipe = s.string.sections()[0];
    u.string = dthsim::model::DrillString::uniform(Section {
        length_m: s.string.length_m(),
        ..pipe
    });
    u
}

/// A uniform string keeps the single-section plan: one element size `ceil(L / h)` and the
/// step `nu h / a` from it, exactly (existing tests and the validation figures rely on it;
/// `dthsim check scenarios/paper-l1-128m.toml` prints 3148 elements, dt = 5.6156e-6 s).
#[test]
fn uniform_string_plan_is_the_single_section_one() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper-l1-128m.toml");
    let s = Scenario::load(&path).unwrap();
    let plan = scenario_plan(&s);
    let h0 = match plan.resolution {
        MeshResolution::ElementSize(h) => h,
        r => panic!("uniform plan {r:?}"),
    };
    let sec = s.string.sections()[0];
    let n = (sec.length_m / h0).ceil() as usize;
    assert_eq!(plan.sections[0].elements, n);
    let dt = std::f64::consts::FRAC_1_SQRT_2 * (sec.length_m / n as f64) / sec.wave_speed_m_s();
    assert_eq!(plan.dt_s, dt);
    println!("uniform 128.07 m: {n} elements, dt = {:.4e} s", plan.dt_s);
}

/// Sections of different materials and lengths (steel pipe, a titanium-like middle section, a
/// short stiff body): the search still finds a common step at which every section is within
/// the target, each near the optimal Courant number.
#[test]
fn mixed_materials_meet_the_target_in_every_section() {
    let text = r#"
name = "mixed"
[[string.sections]]
length_m = 57.3
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[[string.sections]]
length_m = 13.1
area_m2 = 0.008
density_kg_m3 = 4430.0
youngs_modulus_pa = 1.14e11
[[string.sections]]
length_m = 0.73
area_m2 = 0.02
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.10e11
[damping]
kind = "modal"
ratio = 0.001
[excitation]
kind = "paper"
period_s = 0.05
"#;
    let s = Scenario::from_toml(text, std::path::Path::new("mixed.toml")).unwrap();
    let plan = scenario_plan(&s);
    for p in &plan.sections {
        println!("{p:?}");
        assert!(p.estimated_error.abs() <= plan.target, "{plan:?}");
    }
    assert!(plan.warnings.is_empty(), "{:?}", plan.warnings);
}

/// Central difference (lumped mass, exact at Courant number 1): the per-section counts are
/// rounded down, so no section exceeds the stability limit, and every section meets the target
/// (before: the pipe at 0.985, -3.14e-4).
#[test]
fn central_difference_sections_stay_at_or_below_courant_one() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/two-section-body.toml");
    let text = std::fs::read_to_string(path).unwrap().replace(
        "[damping]",
        "[integration]\nmethod = \"central_difference\"\n\n[damping]",
    );
    let s = Scenario::from_toml(&text, std::path::Path::new("two-cd.toml")).unwrap();
    let plan = scenario_plan(&s);
    for p in &plan.sections {
        // 1 + 1e-12: the rounding of a dt / h itself
        assert!(p.courant <= 1.0 + 1e-12, "{plan:?}");
        assert!(p.estimated_error.abs() <= plan.target, "{plan:?}");
    }
    assert!(plan.warnings.is_empty(), "{:?}", plan.warnings);
}
