//! Energy consistency (issue 18, part 1) and `dthsim plan`.
//!
//! Run with `cargo test --release --test plan -- --nocapture` to see the measured figures.

use std::path::Path;

use dthsim::analytic::energy::{energy_report, steady_work_per_period_j, ENERGY_HARMONICS};
use dthsim::analytic::{ModalDamping, Response, SteadyMethod, SteadyState};
use dthsim::excitation::quadrature::GaussLegendre;
use dthsim::scenario::Scenario;

fn scenario(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name);
    Scenario::load(&path).unwrap()
}

/// The paper's scenario at `length_m` with period `period_s`.
fn paper_at(length_m: f64, period_s: f64) -> Scenario {
    let base = scenario("paper-l1-128m.toml");
    let text = base
        .text
        .replace("length_m = 128.07", &format!("length_m = {length_m}"))
        .replace("period_s = 0.05", &format!("period_s = {period_s}"));
    Scenario::from_toml(&text, &base.file).unwrap()
}

/// `int_0^T F v dt` by direct time quadrature: `F` is the scenario's pulse itself (not its
/// series) and `v` the bottom velocity of the steady state of `crate::analytic::steady` (its
/// own hysteretic closed form, relative to the rigid motion, differentiated phasor by phasor).
///
/// Why they must agree: `v` holds harmonics `1..=N` only, so by orthogonality the integral
/// picks exactly the first `N` exact Fourier coefficients of `F` (the same ones the harmonic
/// sum uses); the rigid-body part of the velocity is in quadrature with the force and does no
/// work. The quadrature is exact to rounding: Gauss-Legendre with 16 points on panels of a
/// tenth of the shortest period (`F` is a quartic, `v` a trigonometric polynomial; the 16-point
/// rule on `1/10` of an oscillation integrates `e^{i theta}` to ~1e-20). What remains is the
/// rounding of `N = 2000` phasor terms, `~N eps |v|` relative, so 1e-9 is a safe tolerance.
fn work_by_quadrature(s: &Scenario) -> f64 {
    let zeta = 0.001;
    let series = s.excitation.fourier(ENERGY_HARMONICS).unwrap();
    let rod = s.string.as_uniform().unwrap();
    let st = SteadyState::new(
        &rod,
        &series,
        &ModalDamping::Constant(zeta),
        SteadyMethod::Hysteretic {
            harmonics: ENERGY_HARMONICS,
        },
    )
    .unwrap();
    let ph = st
        .phasors(Response::DisplacementM { x_m: rod.length_m })
        .unwrap();
    let w = ph.omega_rad_s;
    let velocity = |t: f64| -> f64 {
        ph.harmonics
            .iter()
            .enumerate()
            .map(|(k, h)| {
                let big_w = (k + 1) as f64 * w;
                let rot = nalgebra::Complex::from_polar(1.0, big_w * t);
                (nalgebra::Complex::new(0.0, big_w) * h * rot).re
            })
            .sum()
    };
    let pp = s.excitation.as_piecewise_polynomial().unwrap();
    let rule = GaussLegendre::new(16);
    let panel = 0.1 * std::f64::consts::TAU / (ENERGY_HARMONICS as f64 * w);
    let mut total = 0.0;
    for piece in &pp.pieces {
        let len = piece.t_end_s - piece.t_start_s;
        let panels = (len / panel).ceil() as usize;
        let h = len / panels as f64;
        for j in 0..panels {
            let a = piece.t_start_s + j as f64 * h;
            total += rule.integrate(a, a + h, |t| s.excitation.force(t) * velocity(t));
        }
    }
    total
}

#[test]
fn steady_work_matches_time_quadrature_at_the_paper_resonances() {
    for (l, t) in [(128.07, 0.05), (102.45, 0.04), (85.38, 0.05)] {
        let s = paper_at(l, t);
        let r = energy_report(&s, Some(311.0)).unwrap();
        let q = work_by_quadrature(&s);
        let rel = (r.steady_work_per_blow_j - q).abs() / q.abs();
        println!(
            "l = {l} m, T = {t} s: harmonic sum {:.6} J, time quadrature {q:.6} J, rel {rel:.1e}; bound factor {:.4}",
            r.steady_work_per_blow_j,
            r.amplitude_factor()
        );
        println!("  {}", r.line());
        if let Some(w) = r.warning() {
            println!("  {w}");
        }
        assert!(rel <= 1e-9, "{l}: {} vs {q}", r.steady_work_per_blow_j);
    }
}

/// The issue's figures (computed elsewhere, quoted to three digits): 4.67 kJ at 128.07 m and
/// T = 0.05 s, 5.57 kJ at "102.45 m" and T = 0.04 s. The second is the first resonance of
/// Eq. 27 at f0 = 25 Hz, `l = a / (2 f0) = 102.454 m`, which the issue rounds; the peak is so
/// sharp (half-power width `2 zeta l` = 0.2 m) that at 102.45 m itself the work is 5.5625 kJ.
/// Tolerance: half a unit of the last quoted digit, 5 J.
#[test]
fn steady_work_reproduces_the_issue_figures() {
    let a = paper_at(128.07, 0.05)
        .string
        .as_uniform()
        .unwrap()
        .wave_speed_m_s();
    for (l, t, quoted) in [(128.07, 0.05, 4670.0), (a / (2.0 * 25.0), 0.04, 5570.0)] {
        let r = energy_report(&paper_at(l, t), Some(311.0)).unwrap();
        println!(
            "{l} m: {:.2} J (issue: about {quoted} J)",
            r.steady_work_per_blow_j
        );
        assert!((r.steady_work_per_blow_j - quoted).abs() <= 5.0);
        assert!(r.is_energy_limited());
        let f = r.amplitude_factor();
        assert!((f * f * r.steady_work_per_blow_j - 311.0).abs() < 1e-9);
        assert!(r.warning().unwrap().contains("unlimited energy source"));
    }
}

/// Off resonance the work per blow is far below resonance; with a large blow energy no warning.
#[test]
fn off_resonance_work_is_small_and_not_warned() {
    let on = energy_report(&paper_at(128.07, 0.05), Some(311.0)).unwrap();
    let off = energy_report(&paper_at(115.0, 0.05), Some(1e6)).unwrap();
    println!(
        "on {:.1} J, off {:.3} J",
        on.steady_work_per_blow_j, off.steady_work_per_blow_j
    );
    assert!(off.steady_work_per_blow_j < 0.1 * on.steady_work_per_blow_j);
    assert!(off.warning().is_none());
    assert_eq!(off.amplitude_factor(), 1.0);
    assert!(energy_report(&paper_at(128.07, 0.05), Some(-1.0)).is_err());
}

/// The stack of sections: a string with a hammer body is still passive (work >= 0 per harmonic)
/// and the uniform stack split in two gives the uniform figure.
#[test]
fn sections_stack() {
    let s = paper_at(128.07, 0.05);
    let series = s.excitation.fourier(500).unwrap();
    let rod = s.string.as_uniform().unwrap();
    let mut a = rod;
    a.length_m = 100.0;
    let mut b = rod;
    b.length_m = 28.07;
    let one = steady_work_per_period_j(&[rod], &series, 0.001, 500).unwrap();
    let two = steady_work_per_period_j(&[a, b], &series, 0.001, 500).unwrap();
    assert!((one - two).abs() <= 1e-9 * one);
    let hammer = scenario("string-with-hammer.toml");
    let per = dthsim::analytic::energy::harmonic_work_per_period_j(
        hammer.string.sections(),
        &series,
        0.001,
        500,
    )
    .unwrap();
    assert!(per.iter().all(|&w| w >= 0.0));
}

/// The paper's own damping model, constant modal `zeta` as a viscous modal term, summed mode by
/// mode: the dissipation `(T/2) |c_n|^2 W sum_i X_i(l)^2 2 zeta w_i W / |D_i|^2`
/// (`D_i = w_i^2 - W^2 + 2 i zeta w_i W`, `X_i(l)^2 = 2 / m`, modes `1..=4000`), against the
/// hysteretic receptance. The two models have the same loss at each mode's own resonance and
/// differ off it by the factor `W / w_i` in the loss term; the sum is dominated by the resonant
/// terms inside the half-power band, where `|W / w_i - 1| <~ zeta`, and terms outside it are down
/// by `(zeta / detuning)^2`, so the relative difference is `O(zeta)`: tolerance `zeta` = 1e-3.
/// The modal tail beyond 4000 modes (`w_i > 2 W_max`) falls as `1 / i^3` in the loss sum: < 1e-7.
#[test]
fn steady_work_equals_viscous_modal_dissipation() {
    let zeta = 0.001;
    for (l, t) in [(128.07, 0.05), (102.45, 0.04), (97.3, 0.05)] {
        let s = paper_at(l, t);
        let series = s.excitation.fourier(ENERGY_HARMONICS).unwrap();
        let rod = s.string.as_uniform().unwrap();
        let a = rod.wave_speed_m_s();
        let w = series.omega_rad_s;
        let x2 = 2.0 / rod.mass_kg();
        let mut modal = 0.0;
        for n in 1..=ENERGY_HARMONICS {
            let bw = n as f64 * w;
            let c2 = series.a[n - 1].powi(2) + series.b[n - 1].powi(2);
            let sum: f64 = (1..=4000usize)
                .map(|i| {
                    let wi = i as f64 * std::f64::consts::PI * a / l;
                    let d2 = (wi * wi - bw * bw).powi(2) + (2.0 * zeta * wi * bw).powi(2);
                    x2 * 2.0 * zeta * wi * bw / d2
                })
                .sum();
            modal += 0.5 * t * c2 * bw * sum;
        }
        let h = energy_report(&s, None).unwrap().steady_work_per_blow_j;
        let rel = (h - modal).abs() / modal;
        println!(
            "{l} m, T = {t} s: hysteretic {h:.4} J, viscous modal {modal:.4} J, rel {rel:.1e}"
        );
        assert!(rel <= zeta, "{l}: {h} vs {modal}");
    }
}
