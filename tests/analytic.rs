//! Reference checks of the analytic module: Fourier series of the paper's pulse (Eq. 23),
//! the three steady-state forms against each other at the paper's lengths (Eq. 25, §5),
//! mode-acceleration convergence, transient from rest against hand closed forms and against the
//! steady state, and the resonance condition (Eq. 27).
//!
//! Run with `cargo test --release --test analytic -- --nocapture` to see the measured figures.

use std::f64::consts::{PI, TAU};
use std::time::Instant;

use dthsim::analytic::{
    mode_acceleration_modes, peak_to_peak, resonant_lengths, FreeFreeRod, ModalDamping, Response,
    SteadyMethod, SteadyState, Transient,
};
use dthsim::excitation::{FourierSeries, PiecewisePolynomial, PolyPiece};
use nalgebra::Complex;

/// Paper Eq. 22 quartic, ascending powers of t (N, s).
use dthsim::reference::{
    paper_pulse_polynomial as paper_pulse, PAPER_COEFFICIENTS as QUARTIC,
    PAPER_PERIOD_S as PERIOD_S, PAPER_TAU_S as PULSE_S,
};
const ZETA: f64 = 0.001;
const PAPER_LENGTHS_M: [f64; 4] = [128.07, 85.38, 64.03, 60.0];

use dthsim::reference::paper_section as section;

/// `int_0^tau t^k e^{-i W t} dt` for k = 0..=4, exactly: power series of the exponential for
/// `W tau < 2` (the integration-by-parts recursion loses `(1/(W tau))^k` there), else the
/// recursion `I_k = (i/W) (tau^k e^{-i W tau} - k I_{k-1})`, stable for `W tau >= 2`.
fn moments(big_w: f64, tau: f64) -> [Complex<f64>; 5] {
    let mut out = [Complex::new(0.0, 0.0); 5];
    if big_w * tau < 2.0 {
        for (k, o) in out.iter_mut().enumerate() {
            // sum_j (-i W)^j / j! tau^{k+j+1} / (k+j+1); 40 terms: 2^40/40! < 1e-35
            let mut term = Complex::new(tau.powi(k as i32 + 1), 0.0);
            for j in 0..40 {
                *o += term / (k + j + 1) as f64;
                term *= Complex::new(0.0, -big_w * tau) / (j + 1) as f64;
            }
        }
    } else {
        let e = Complex::from_polar(1.0, -big_w * tau);
        let i_over_w = Complex::new(0.0, 1.0 / big_w);
        out[0] = i_over_w * (e - 1.0);
        for k in 1..5 {
            out[k] = i_over_w * (e * tau.powi(k as i32) - out[k - 1] * k as f64);
        }
    }
    out
}

/// Exact Fourier series of the paper's periodic pulse, `c_n = (2/T) int F e^{-i n w t} = a_n - i b_n`.
fn paper_series(harmonics: usize) -> FourierSeries {
    let omega = TAU / PERIOD_S;
    let a0 = QUARTIC
        .iter()
        .enumerate()
        .map(|(k, c)| c * PULSE_S.powi(k as i32 + 1) / (k + 1) as f64)
        .sum::<f64>()
        / PERIOD_S;
    let (mut a, mut b) = (Vec::with_capacity(harmonics), Vec::with_capacity(harmonics));
    for n in 1..=harmonics {
        let m = moments(n as f64 * omega, PULSE_S);
        let c: Complex<f64> = QUARTIC
            .iter()
            .zip(&m)
            .map(|(q, mk)| mk * *q)
            .sum::<Complex<f64>>()
            * (2.0 / PERIOD_S);
        a.push(c.re);
        b.push(-c.im);
    }
    FourierSeries {
        omega_rad_s: omega,
        a0,
        a,
        b,
    }
}

fn stress_pp(st: &SteadyState, x_m: f64, samples: usize) -> f64 {
    peak_to_peak(&st.stress_period(x_m, samples).unwrap())
}

/// docs/physics.md §3 table, printed to 0.01 N: tolerance 0.005 N plus the f64 rounding of the sums.
#[test]
fn fourier_series_of_paper_pulse() {
    let s = paper_series(1000);
    let amp = |n: usize| s.a[n - 1].hypot(s.b[n - 1]);
    println!(
        "a0 = {:.4} N (paper prints 2762.9 N), |c_1| = {:.4} N, |c_2| = {:.4}, |c_100| = {:.4}, |c_1000| = {:.4}",
        s.a0,
        amp(1),
        amp(2),
        amp(100),
        amp(1000)
    );
    for (got, want) in [
        (s.a0, 2608.30),
        (amp(1), 5216.37),
        (amp(2), 5215.67),
        (amp(3), 5214.51),
        (amp(10), 5193.37),
        (amp(100), 3257.86),
        (amp(1000), 41.16),
    ] {
        assert!((got - want).abs() <= 0.0051, "{got} vs {want}");
    }
}

/// The three steady forms at the paper's lengths; stress at x = 0.3 l.
#[test]
fn steady_forms_agree_at_paper_lengths() {
    let harmonics = 1000;
    let series = paper_series(harmonics);
    let damping = ModalDamping::Constant(ZETA);
    // 2^14 samples per period: dt = 3.05 us, 16 samples per period of the top harmonic (20 kHz)
    let samples = 1 << 14;
    let start = Instant::now();
    let mut worst_ma = 0.0f64;
    for l in PAPER_LENGTHS_M {
        let rod = section(l);
        let x = 0.3 * l;
        let hyst = SteadyState::new(
            &rod,
            &series,
            &damping,
            SteadyMethod::Hysteretic { harmonics },
        )
        .unwrap();
        let pp_h = stress_pp(&hyst, x, samples);
        // mode count from the a-priori tail bound, tolerance 1e-4 of the closed-form p-p
        let modes =
            mode_acceleration_modes(&rod, &series, &damping, harmonics, 1e-4 * pp_h).unwrap();
        let ma = SteadyState::new(
            &rod,
            &series,
            &damping,
            SteadyMethod::ModeAcceleration { modes, harmonics },
        )
        .unwrap();
        let pp_ma = stress_pp(&ma, x, samples);
        let tr = SteadyState::new(
            &rod,
            &series,
            &damping,
            SteadyMethod::Truncated {
                modes: 50,
                harmonics,
            },
        )
        .unwrap();
        let pp_tr = stress_pp(&tr, x, samples);
        let rel_ma = (pp_ma - pp_h) / pp_h;
        let rel_tr = (pp_tr - pp_h) / pp_h;
        println!(
            "l = {l:7.2} m: p-p stress at 0.3 l: hysteretic {:.4} MPa, mode-acc (M = {modes}) {:.4} MPa ({:+.4e}), truncated 50 modes {:.4} MPa ({:+.4e})",
            pp_h / 1e6,
            pp_ma / 1e6,
            rel_ma,
            pp_tr / 1e6,
            rel_tr
        );
        // displacement cross-check of the rigid-part removal: bottom relative displacement
        let d_h = peak_to_peak(
            &hyst
                .phasors(Response::DisplacementM { x_m: l })
                .unwrap()
                .period(samples),
        );
        let d_ma = peak_to_peak(
            &ma.phasors(Response::DisplacementM { x_m: l })
                .unwrap()
                .period(samples),
        );
        let e_h = peak_to_peak(&hyst.phasors(Response::ElongationM).unwrap().period(samples));
        let e_ma = peak_to_peak(&ma.phasors(Response::ElongationM).unwrap().period(samples));
        println!(
            "           p-p u(l) - rigid: hysteretic {:.6e} m, mode-acc {:.6e} m ({:+.3e}); p-p u(l)-u(0): {:.6e} m vs {:.6e} m ({:+.3e})",
            d_h,
            d_ma,
            (d_ma - d_h) / d_h,
            e_h,
            e_ma,
            (e_ma - e_h) / e_h
        );
        // project target: mode acceleration and closed form within 0.1 % in p-p stress
        assert!(rel_ma.abs() < 1e-3, "l {l}: {rel_ma}");
        // Displacements: hysteretic and viscous modal damping are different models. Per mode
        // H_hyst / H_visc - 1 = 2 i zeta w_i (w_i - W) / (w_i^2 (1 + 2 i zeta) - W^2), of modulus
        // <= 2 zeta (first order), so |y_h(t) - y_v(t)| <= 2 zeta sum_n |phasor_n| and p-p differs
        // by at most twice that. Off resonance (elongation at 85.38 m: only even modes resonate
        // and they do not stretch the rod) this is a 0.1 % effect, hence no 0.1 % assertion.
        for (resp, pp_h_, pp_ma_) in [
            (Response::DisplacementM { x_m: l }, d_h, d_ma),
            (Response::ElongationM, e_h, e_ma),
        ] {
            let amp: f64 = hyst
                .phasors(resp)
                .unwrap()
                .harmonics
                .iter()
                .map(|p| p.norm())
                .sum();
            let bound = 2.0 * 2.0 * ZETA * amp;
            assert!(
                (pp_ma_ - pp_h_).abs() < bound,
                "{resp:?}: {pp_ma_} vs {pp_h_}, bound {bound}"
            );
        }
        worst_ma = worst_ma.max(rel_ma.abs());
    }
    println!(
        "worst |mode-acc - hysteretic| = {worst_ma:.3e}; 4 lengths x 3 methods (+ displacements) took {:.2?}",
        start.elapsed()
    );
}

/// Timing of a full 4-length steady evaluation with the default (mode-acceleration) method.
#[test]
fn steady_timing_four_lengths() {
    let harmonics = 1000;
    let series = paper_series(harmonics);
    let damping = ModalDamping::Constant(ZETA);
    let start = Instant::now();
    let mut out = Vec::new();
    for l in PAPER_LENGTHS_M {
        let rod = section(l);
        let t0 = Instant::now();
        let st = SteadyState::new(
            &rod,
            &series,
            &damping,
            SteadyMethod::ModeAcceleration {
                modes: 2000,
                harmonics,
            },
        )
        .unwrap();
        let t_build = t0.elapsed();
        let t1 = Instant::now();
        let pp = stress_pp(&st, 0.3 * l, 1 << 14);
        let t_eval = t1.elapsed();
        out.push(pp);
        println!("l = {l}: M = 2000, N = 1000: build {t_build:.2?}, one depth (2^14 samples) {t_eval:.2?}");
    }
    let h0 = Instant::now();
    for l in PAPER_LENGTHS_M {
        let st = SteadyState::new(
            &section(l),
            &series,
            &damping,
            SteadyMethod::Hysteretic { harmonics },
        )
        .unwrap();
        out.push(stress_pp(&st, 0.3 * l, 1 << 14));
    }
    println!(
        "4-length steady evaluation: mode-acc (M = 2000) + hysteretic took {:.2?} (hysteretic alone {:.2?})",
        start.elapsed(),
        h0.elapsed()
    );
    assert!(out.iter().all(|v| v.is_finite() && *v > 0.0));
}

/// Quasi-static limit: one harmonic at w_1 / 1e4 gives sigma = F x / (S l) to O((W/w_1)^2).
#[test]
fn quasi_static_limit_all_forms() {
    let l = 85.38;
    let rod = section(l);
    let w1 = FreeFreeRod::new(&rod).unwrap().omega_rad_s(1);
    let series = FourierSeries {
        omega_rad_s: w1 * 1e-4,
        a0: 300.0,
        a: vec![0.0],
        b: vec![1.0e4],
    };
    let damping = ModalDamping::Constant(ZETA);
    for method in [
        SteadyMethod::Hysteretic { harmonics: 1 },
        SteadyMethod::ModeAcceleration {
            modes: 10,
            harmonics: 1,
        },
        SteadyMethod::Truncated {
            modes: 4000,
            harmonics: 1,
        },
    ] {
        let st = SteadyState::new(&rod, &series, &damping, method).unwrap();
        let quarter = 0.25 * TAU / series.omega_rad_s; // sin peaks here
        for x in [0.1 * l, 0.3 * l, 0.77 * l] {
            let got = st.stress_pa(x, quarter).unwrap();
            let want = (1.0e4 + 300.0) * x / (0.0057 * l);
            // dynamic error (W/w_1)^2 = 1e-8 and the 2 zeta phase of E* (2 zeta^2 = 2e-6);
            // truncated: x/l = (2/pi) sum (-1)^(i+1) sin(i theta)/i, theta = pi x/l; by Abel
            // summation its tail is <= (2/pi) / ((M+1) |cos(theta/2)|) of F/S
            let tol = match method {
                SteadyMethod::Truncated { modes, .. } => {
                    2.0 / (PI * (modes + 1) as f64 * (PI * x / l / 2.0).cos().abs()) * 1.03e4
                        / 0.0057
                }
                _ => 3e-6 * 1.03e4 / 0.0057,
            };
            assert!(
                (got - want).abs() < tol,
                "{method:?} x {x}: {got} vs {want}"
            );
        }
    }
}

/// Mode-acceleration convergence: stress time series at 60 m, x = 0.3 l, as M doubles.
/// Leading-order tail: R_i ~ W^2 / w_i^4 gives stress terms ~ 1/i^3 and a tail ~ 1/M^2
/// (change ratio 1/4 per doubling); the alternating sign of sin(i pi x / l)(-1)^i makes the tail
/// a smooth-kernel sum, which typically adds another 1/M (ratio 1/8). The damping part
/// `2 zeta W / w_i^3` gives stress terms ~ 1/i^2 (ratio 1/2..1/4), negligible here while
/// `2 zeta w_M < W`. The test asserts the slower of the two inertial rates, 1/4, with the
/// next-order factor ((M+1)/M)^2 <= 1.1 allowed for.
#[test]
fn mode_acceleration_converges_in_modes() {
    let harmonics = 1000;
    let series = paper_series(harmonics);
    let damping = ModalDamping::Constant(ZETA);
    let l = 60.0;
    let rod = section(l);
    let samples = 1 << 13;
    let series_for = |modes: usize, method: &dyn Fn(usize) -> SteadyMethod| {
        SteadyState::new(&rod, &series, &damping, method(modes))
            .unwrap()
            .stress_period(0.3 * l, samples)
            .unwrap()
    };
    let max_diff = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let ma = |m| SteadyMethod::ModeAcceleration {
        modes: m,
        harmonics,
    };
    let tr = |m| SteadyMethod::Truncated {
        modes: m,
        harmonics,
    };
    // w_M must exceed the top harmonic (1000 x 20 Hz = w_469 at 60 m) for the asymptotics
    let ms = [600, 1200, 2400, 4800];
    let runs: Vec<Vec<f64>> = ms.iter().map(|&m| series_for(m, &ma)).collect();
    let changes: Vec<f64> = runs.windows(2).map(|w| max_diff(&w[0], &w[1])).collect();
    let truncated: Vec<Vec<f64>> = ms.iter().map(|&m| series_for(m, &tr)).collect();
    let tr_changes: Vec<f64> = truncated
        .windows(2)
        .map(|w| max_diff(&w[0], &w[1]))
        .collect();
    for (k, c) in changes.iter().enumerate() {
        println!(
            "M {} -> {}: max |change| mode-acc {:.4e} Pa, plain truncated {:.4e} Pa",
            ms[k],
            ms[k + 1],
            c,
            tr_changes[k]
        );
    }
    for w in changes.windows(2) {
        let ratio = w[1] / w[0];
        println!("mode-acc change ratio per doubling: {ratio:.4}");
        assert!(ratio < 0.25 * 1.1, "ratio {ratio}");
    }
}

/// Undamped single mode (M = 1) against the hand closed form of a rectangular pulse, one-shot and
/// periodic: `eta = F0/w^2 (cos w (t - L) - cos w t)` after the pulse, superposed over periods.
/// Rigid body: `u0 = F0 L (t - L/2) / m`.
#[test]
fn undamped_single_mode_closed_form() {
    let l = 10.0;
    let rod = section(l);
    let ffr = FreeFreeRod::new(&rod).unwrap();
    let w = ffr.omega_rad_s(1);
    let f0 = 1.0e5;
    let len = 2.0e-3; // w L = 3.2: Taylor branch; 2.0e-2 tests the particular branch
    for pulse in [len, 10.0 * len] {
        for period in [None, Some(0.05)] {
            let force = PiecewisePolynomial {
                period_s: period,
                pieces: vec![PolyPiece {
                    t_start_s: 0.0,
                    t_end_s: pulse,
                    coeffs: vec![f0],
                }],
            };
            let tr = Transient::new(&rod, &force, &ModalDamping::Constant(0.0), 1).unwrap();
            let x = 0.5 * l; // sin(pi x / l) = 1
                             // E X_1'(l/2) X_1(l) = -(2E/m)(pi/l) sin(pi/2) (-1)^1
            let sw = 2.0 * rod.youngs_modulus_pa / rod.mass_kg() * PI / l;
            let times: Vec<f64> = (0..40).map(|k| 0.031 + 0.0123 * k as f64).collect();
            let s = tr.sample(x, &times).unwrap();
            for (j, &t) in times.iter().enumerate() {
                let periods = period.map_or(1, |p| (t / p).floor() as usize + 1);
                let (mut eta, mut u0) = (0.0, 0.0);
                for k in 0..periods {
                    let tk = t - k as f64 * period.unwrap_or(0.0);
                    eta += f0 / (w * w) * ((w * (tk - pulse)).cos() - (w * tk).cos());
                    u0 += f0 * pulse * (tk - pulse / 2.0) / rod.mass_kg();
                }
                let tau = period.map_or(t, |p| t - p * (t / p).floor());
                if tau < pulse {
                    continue; // force on: static correction active; checked by the steady test
                }
                let want = sw * eta;
                // rounding: ~1e-15 per operation, amplified by the number of periods
                let scale = (sw * f0 / (w * w)).abs() * 2.0 * periods as f64;
                assert!(
                    (s.stress_pa[j] - want).abs() < 1e-12 * scale,
                    "pulse {pulse} period {period:?} t {t}: {} vs {want}",
                    s.stress_pa[j]
                );
                assert!((s.rigid_displacement_m[j] - u0).abs() < 1e-12 * u0.abs().max(1e-9));
                assert_eq!(s.force_n[j], 0.0);
            }
        }
    }
}

/// Transient from rest at 60 m over 40 s (800 periods): the last period matches the steady
/// state of the same model (same modes, same static correction) at times away from the pulse.
///
/// Derived bound: (i) from rest = steady state minus a free vibration that starts from the
/// steady state; mode i decays as `e^{-zeta w_i t}`, so the residual is below
/// `e^{-zeta w_1 t} * 2 max|sigma_ss|` (2 for the velocity part of the initial state);
/// (ii) the steady reference uses N2 = 16000 harmonics; the rest is dominated by the jumps `dF`
/// of the force at the pulse ends: `sum_{n>N2} c_n e^{i n w t} ~ (dF/pi) sum sin(n w delta)/n`,
/// which by Abel summation is below `|dF| / (pi (N2+1) |sin(w delta / 2)|)`, seen through the
/// static stress weight `x/(S l) - sum_{i<=M} S_i(x)/w_i^2` of the truncated modes (kept modes
/// respond to W > w_M like `-1/W^2`: negligible); a factor 2 covers the kinks (O(1/N^2)).
#[test]
fn transient_tends_to_steady_state() {
    let l = 60.0;
    let rod = section(l);
    let x = 0.3 * l;
    let modes = 200;
    let damping = ModalDamping::Constant(ZETA);
    let periods = 800;
    let t0 = Instant::now();
    let tr = Transient::new(&rod, &paper_pulse(), &damping, modes).unwrap();
    let k_last = (periods - 1) as f64;
    let taus: Vec<f64> = (0..200).map(|j| 0.005 + 0.04 * j as f64 / 199.0).collect();
    // one sample per period for the whole run, then 200 in the last period
    let mut times: Vec<f64> = (0..periods - 1)
        .map(|k| k as f64 * PERIOD_S + 0.02)
        .collect();
    times.extend(taus.iter().map(|tau| k_last * PERIOD_S + tau));
    let s = tr.sample(x, &times).unwrap();
    println!(
        "transient: M = {modes}, {} samples over {periods} periods ({} s) in {:.2?}",
        times.len(),
        periods as f64 * PERIOD_S,
        t0.elapsed()
    );
    let steady = |harmonics| {
        SteadyState::new(
            &rod,
            &paper_series(harmonics),
            &damping,
            SteadyMethod::ModeAcceleration { modes, harmonics },
        )
        .unwrap()
        .phasors(Response::StressPa { x_m: x })
        .unwrap()
    };
    let n2 = 16000;
    let ph = steady(n2);
    let ph_1000 = steady(1000);
    let ss_max = ph.period(4096).iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let ffr = FreeFreeRod::new(&rod).unwrap();
    let t_end = times[times.len() - 1];
    let decay = (-ZETA * ffr.omega_rad_s(1) * t_end).exp() * 2.0 * ss_max;
    let static_corr = x / (rod.area_m2 * l)
        - (1..=modes)
            .map(|i| {
                let k = i as f64 * PI / l;
                let sign = if i.is_multiple_of(2) { 1.0 } else { -1.0 };
                -2.0 * rod.youngs_modulus_pa / rod.mass_kg() * sign * k * (k * x).sin()
                    / ffr.omega_rad_s(i).powi(2)
            })
            .sum::<f64>();
    let omega = TAU / PERIOD_S;
    let f_pulse_end: f64 = QUARTIC
        .iter()
        .enumerate()
        .map(|(k, c)| c * PULSE_S.powi(k as i32))
        .sum();
    let (mut worst, mut worst_abs, mut worst_1000) = (0.0f64, 0.0f64, 0.0f64);
    for (j, &tau) in taus.iter().enumerate() {
        let got = s.stress_pa[periods - 1 + j];
        let want = ph.at(tau);
        let abel = |dist: f64, jump: f64| {
            jump.abs() / (PI * (n2 + 1) as f64 * (omega * dist / 2.0).sin().abs())
        };
        let fourier =
            2.0 * static_corr.abs() * (abel(tau, QUARTIC[0]) + abel(tau - PULSE_S, f_pulse_end));
        let tol = decay + fourier;
        worst = worst.max((got - want).abs() / tol);
        worst_abs = worst_abs.max((got - want).abs());
        worst_1000 = worst_1000.max((got - ph_1000.at(tau)).abs());
        assert!(
            (got - want).abs() < tol,
            "tau {tau}: transient {got} vs steady {want}, tol {tol}"
        );
    }
    println!(
        "transient vs steady (N = {n2}) at {t_end:.3} s: max |diff| {worst_abs:.4e} Pa, worst |diff|/bound {worst:.3} (decay part {decay:.3e} Pa, steady max {ss_max:.4e} Pa); vs N = 1000: {worst_1000:.4e} Pa"
    );
}

/// Eq. 27 with a = sqrt(E / rho) = 5122.70 m/s, f0 = 20 Hz.
#[test]
fn resonant_lengths_eq27() {
    let a = section(1.0).wave_speed_m_s();
    let series = paper_series(10);
    let res = resonant_lengths(a, 20.0, 200.0, 10, &series);
    let find = |n, i| {
        res.iter()
            .find(|r| r.n == n && r.i == i)
            .map(|r| r.length_m)
            .unwrap_or(f64::NAN)
    };
    println!(
        "Eq. 27: (1,1) {:.4} m, (3,2) {:.4} m, (2,1) {:.4} m; top-ranked {:?}",
        find(1, 1),
        find(3, 2),
        find(2, 1),
        res.first()
    );
    assert!((find(1, 1) - 128.0675).abs() < 5e-5);
    assert!((find(3, 2) - 85.38).abs() < 5e-3);
    assert!((find(2, 1) - 64.03).abs() < 5e-3);
    assert_eq!(res.first().map(|r| (r.n, r.i)), Some((1, 1)));
    assert!(res.iter().all(|r| r.length_m <= 200.0));
}
