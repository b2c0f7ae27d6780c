//! `integration.method = "exact"` (issue 16): the FE semi-discrete system integrated exactly in
//! time, mode by mode (`src/solver/exact.rs`, `docs/physics.md` §6.1). Three statements:
//!
//! 1. its periodic steady state is the FE frequency-domain solution on the same mesh, to 1e-8;
//! 2. its difference from the analytic (continuum) Duhamel transient is the mesh's alone: it
//!    does not change when the output grid `dt` is halved (no time error) and it falls as `h²`
//!    when the mesh is refined (consistent mass);
//! 3. the Newmark (average acceleration) run on the same mesh converges to it as `dt²`.

use dthsim::analytic::{ModalDamping, Transient};
use dthsim::case::{Case, RunSettings};
use dthsim::modal::FeModes;
use dthsim::scenario::Scenario;
use dthsim::solver::{FieldFrame, Observer, Sample};
use dthsim::validation::frequency::{fe_steady_phasors, Functional};

/// A 10 m string of the paper's section; `extra` goes into the file as it is.
fn scenario(excitation: &str, damping: &str, mesh: &str, integration: &str) -> Scenario {
    let text = format!(
        r#"
name = "exact-10m"
[[string.sections]]
length_m = 10.0
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[mesh]
{mesh}
[damping]
{damping}
[excitation]
{excitation}
[integration]
{integration}
"#
    );
    Scenario::from_toml(&text, std::path::Path::new("exact.toml")).expect("scenario")
}

/// A smooth blow: `F = A s (tau - s)` on `[0, tau)`, tau = 0.4 ms, peak 200 kN (kinks at both
/// ends, no jump), every 50 ms.
const SMOOTH: &str = r#"kind = "piecewise_polynomial"
period_s = 0.05
[[excitation.pieces]]
t_start_s = 0.0
t_end_s = 4e-4
coefficients = [0.0, 2.0e9, -5.0e12]"#;

/// A C¹ blow: `F = A s² (tau - s)²` on `[0, tau)`, tau = 0.4 ms, peak 200 kN, every 50 ms
/// (the stress wave it sends has a continuous slope, so sampling it between element midpoints
/// is second order in `h`; a kinked blow would make that locally first order).
const C1: &str = r#"kind = "piecewise_polynomial"
period_s = 0.05
[[excitation.pieces]]
t_start_s = 0.0
t_end_s = 4e-4
coefficients = [0.0, 0.0, 2.0e13, -1.0e17, 1.25e20]"#;

#[derive(Default)]
struct Collect {
    t: Vec<f64>,
    stress: Vec<f64>,
    disp: Vec<f64>,
    residual: f64,
}

impl Observer for Collect {
    fn sample(&mut self, s: &Sample) -> dthsim::solver::ObserverResult {
        self.t.push(s.t_s);
        self.stress.push(s.probe_stress_pa[1]);
        self.disp.push(s.bottom_u_rel_m);
        self.residual = self.residual.max(s.residual_j.abs());
        Ok(())
    }
    fn field(&mut self, _f: &FieldFrame) -> dthsim::solver::ObserverResult {
        Ok(())
    }
}

fn run(s: &Scenario, duration_s: f64, sample_every: u64, dense_from_s: f64) -> (Case, Collect) {
    let case = Case::from_scenario(s).expect("case");
    let spec = case.run_spec(&RunSettings {
        duration_s,
        sample_every,
        field_every: 0,
        dense_from_s,
        field_stride: 1,
    });
    let mut obs = Collect::default();
    case.simulate(&spec, &mut obs, None).expect("run");
    (case, obs)
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, b| a.max(b.abs()))
}

#[test]
fn steady_state_is_the_fe_frequency_domain_to_1e_8() {
    // zeta = 0.05 on 10 m: the slowest elastic mode decays as exp(-zeta omega_1 t), zeta
    // omega_1 = 80.5 1/s, so after 8 periods (0.4 s) the transient is exp(-32) = 1e-14 of
    // its size: the last period is the steady state to far below 1e-8.
    let s = scenario(
        "kind = \"paper\"\nperiod_s = 0.05",
        "kind = \"modal\"\nratio = 0.05",
        "elements = 50",
        "method = \"exact\"\ndt_s = 1e-5",
    );
    let (case, obs) = run(&s, 0.4, 5, f64::INFINITY);
    let model = &case.model;
    let modes = FeModes::compute(model, model.dof_count()).expect("modes");
    let x = 0.3 * 10.0;
    let sx = Functional::stress_at(model, x).expect("probe");
    let ub = Functional::displacement_at(model, 10.0).expect("bottom");
    let last: Vec<usize> = (0..obs.t.len()).filter(|&i| obs.t[i] > 0.35).collect();
    assert!(
        last.len() >= 1000,
        "{} samples in the last period",
        last.len()
    );
    // The frequency-domain series is truncated: the difference between N and 2N harmonics
    // bounds its tail (measured: the displacement's falls 8x per doubling, 7.1e-8, 8.9e-9,
    // 1.1e-9 at N = 20k, 40k, 80k; the stress's is at rounding from N = 10k). At N = 80k the
    // tail is below 1e-8, so a difference below 1e-8 from FD(160k) is the exact method's.
    for (what, fun, td) in [
        ("stress", &sx, &obs.stress),
        ("displacement", &ub, &obs.disp),
    ] {
        let fd = |h: usize| {
            let series = s.excitation.fourier(h).expect("series");
            let p = fe_steady_phasors(model, &modes, 0.05, &series, fun, None);
            last.iter().map(|&i| p.at(obs.t[i])).collect::<Vec<f64>>()
        };
        let (a, b) = (fd(80_000), fd(160_000));
        let scale = max_abs(&b);
        let tail = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
            / scale;
        let err = last
            .iter()
            .zip(&b)
            .map(|(&i, y)| (td[i] - y).abs())
            .fold(0.0, f64::max)
            / scale;
        println!("{what}: exact vs FE-FD max |diff| / max |FD| = {err:.3e} (FD tail {tail:.3e})");
        assert!(tail < 1e-8, "{what}: FD truncation {tail:e}");
        assert!(err < 1e-8, "{what}: exact vs FE-FD {err:e}");
    }
}

/// Largest |a - b| over the samples of `a` at the times of `b` (b's grid is a subset of a's:
/// `a` sampled every `ratio` of b's samples), relative to max |b|.
fn grid_diff(a: &[f64], b: &[f64], ratio: usize) -> f64 {
    let d = b
        .iter()
        .enumerate()
        .map(|(i, y)| (a[i * ratio] - y).abs())
        .fold(0.0, f64::max);
    d / max_abs(b)
}

#[test]
fn difference_from_the_analytic_transient_is_the_mesh_alone() {
    // From rest, 0.1 s (2 blows) of the C¹ blow, zeta = 0.02, probes at 0.3 l and the
    // bottom. The analytic transient (continuum modes, exact Duhamel per piece) with 4000
    // modes (up to 1 MHz; the blow's spectrum falls as 1/f³ above 1/tau = 2.5 kHz): its
    // truncation is far below the mesh errors measured (2e-3 and up). Tolerances: the
    // two grids agree to rounding (1e-10: the closed forms are good to ~1e-13 of the
    // response); consistent mass has a theta²/24 frequency error, so the observed order
    // log2(e_h / e_{h/2}) must be 2 (1.7 ..= 2.5 allows the pre-asymptotic first pair).
    let damping = "kind = \"modal\"\nratio = 0.02";
    let rod = scenario(C1, damping, "elements = 25", "dt_s = 1e-5")
        .string
        .as_uniform()
        .expect("uniform");
    let pp = scenario(C1, damping, "elements = 25", "dt_s = 1e-5")
        .excitation
        .as_piecewise_polynomial()
        .expect("pieces")
        .clone();
    let transient =
        Transient::new(&rod, &pp, &ModalDamping::Constant(0.02), 4000).expect("transient");
    let mut errors = Vec::new();
    for elements in [100usize, 200, 400] {
        let mesh = format!("elements = {elements}\nmass = \"consistent\"");
        // No time error: the same mesh on a grid of dt and of dt / 3 (three closed-form maps
        // where the other takes one) gives the same samples at the common times.
        let (_, a) = run(
            &scenario(C1, damping, &mesh, "method = \"exact\"\ndt_s = 1e-5"),
            0.1,
            1,
            f64::INFINITY,
        );
        let (_, b) = run(
            &scenario(
                C1,
                damping,
                &mesh,
                "method = \"exact\"\ndt_s = 3.3333333333333333e-6",
            ),
            0.1,
            1,
            f64::INFINITY,
        );
        assert_eq!(b.t.len(), 3 * a.t.len() - 2);
        let same = grid_diff(&b.stress, &a.stress, 3).max(grid_diff(&b.disp, &a.disp, 3));
        let an = transient.sample(3.0, &a.t).expect("analytic");
        let err = |td: &[f64], r: &[f64]| {
            td.iter()
                .zip(r)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
                / max_abs(r)
        };
        let es = err(&a.stress, &an.stress_pa);
        let ed = err(&a.disp, &an.bottom_relative_displacement_m);
        println!("elements {elements}: dt vs dt/3 {same:.3e}; vs analytic: stress {es:.4e}, displacement {ed:.4e}; ledger residual {:.3e} J", a.residual);
        assert!(
            same < 1e-10,
            "{elements} elements: dt vs dt/3 differ by {same:e}"
        );
        errors.push((es, ed));
    }
    for w in errors.windows(2) {
        let (os, od) = ((w[0].0 / w[1].0).log2(), (w[0].1 / w[1].1).log2());
        println!("observed spatial order: stress {os:.2}, displacement {od:.2}");
        assert!(
            (1.7..2.5).contains(&os) && (1.7..2.5).contains(&od),
            "orders {os}, {od}"
        );
    }
}

#[test]
fn newmark_converges_to_it_as_dt_squared() {
    // The same mesh (50 elements on 10 m: highest mode 14 kHz, omega_max dt <= 0.18 here, in
    // the asymptotic range) under the smooth blow (tau = 0.4 ms: its kinks fall on every grid
    // below, so the trapezoidal rule keeps its order), 0.02 s, zeta = 0.02. The error of the
    // average acceleration method is (omega dt)²/12 in phase per mode: the observed order
    // log2(e_dt / e_{dt/2}) must be 2 (measured 1.993 ..= 2.000; 1.9 ..= 2.1 allowed).
    let damping = "kind = \"modal\"\nratio = 0.02";
    let mesh = "elements = 50\nmass = \"consistent\"";
    let dts = [2e-6, 1e-6, 5e-7];
    let (_, ex) = run(
        &scenario(SMOOTH, damping, mesh, "method = \"exact\"\ndt_s = 5e-7"),
        0.02,
        1,
        f64::INFINITY,
    );
    let mut errors = Vec::new();
    for (k, dt) in dts.iter().enumerate() {
        let ratio = 1usize << (2 - k);
        let ig = format!("method = \"average_acceleration\"\ndt_s = {dt:e}");
        let (_, nm) = run(
            &scenario(SMOOTH, damping, mesh, &ig),
            0.02,
            1,
            f64::INFINITY,
        );
        let es = grid_diff(&ex.stress, &nm.stress, ratio);
        let ed = grid_diff(&ex.disp, &nm.disp, ratio);
        println!("dt = {dt:e}: Newmark vs exact: stress {es:.4e}, displacement {ed:.4e}");
        errors.push((es, ed));
    }
    for w in errors.windows(2) {
        let (os, od) = ((w[0].0 / w[1].0).log2(), (w[0].1 / w[1].1).log2());
        println!("observed time order: stress {os:.3}, displacement {od:.3}");
        assert!(
            (1.9..2.1).contains(&os) && (1.9..2.1).contains(&od),
            "orders {os}, {od}"
        );
    }
}

#[test]
fn unsupported_runs_get_a_clear_error() {
    let exact = "method = \"exact\"\ndt_s = 1e-5";
    let cases = [
        (
            "kind = \"half_sine\"\namplitude_n = 1e5\nduration_s = 4e-4\nperiod_s = 0.05",
            "kind = \"modal\"\nratio = 0.02",
            "elements = 20",
            "not piecewise polynomial",
        ),
        (
            SMOOTH,
            "kind = \"viscous\"\nc_n_s_m2 = 100.0",
            "elements = 20\nmass = \"lumped\"",
            "is not proportional",
        ),
    ];
    for (excitation, damping, mesh, want) in cases {
        let case = Case::from_scenario(&scenario(excitation, damping, mesh, exact)).expect("case");
        let spec = case.run_spec(&RunSettings {
            duration_s: 0.01,
            sample_every: 10,
            field_every: 0,
            dense_from_s: f64::INFINITY,
            field_stride: 1,
        });
        let msg = case
            .simulate(&spec, &mut Collect::default(), None)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            msg.contains("integration.method = \"exact\"") && msg.contains(want),
            "{msg}"
        );
    }
}
