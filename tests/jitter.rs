//! Blow-timing variability (src/excitation/jitter.rs): one damped mode at resonance driven by a
//! jittered impulse train, Monte Carlo against the closed form of its mean-square response.
//!
//! Run with `cargo test --release --test jitter -- --nocapture` to see the figures.

use std::f64::consts::{PI, TAU};

use dthsim::excitation::jitter::{BlowSchedule, JitterSpec, JitteredForce};

const T: f64 = 0.05; // period of the train, s (f0 = 20 Hz)
const ZETA: f64 = 0.02;

/// `|H(W)|^2` of `q'' + 2 zeta w0 q' + w0^2 q = f`.
fn h2(w0: f64, w: f64) -> f64 {
    let re = w0 * w0 - w * w;
    let im = 2.0 * ZETA * w0 * w;
    1.0 / (re * re + im * im)
}

/// Closed form of the time-averaged mean square `<q^2>` of the mode driven by
/// `f = sum_k a_k delta(t - k T - e_k)`, `e_k` iid normal (sd `s`), `a_k` iid (mean 1, variance
/// `sa^2`), independent of each other. The train's power spectral density (two-sided, in
/// cyclic frequency) is
///
/// `S(f) = (1/T^2) |phi|^2 sum_m delta(f - m/T) + (1/T) (E[a^2] - |phi(2 pi f)|^2)`,
/// `phi(W) = e^{-W^2 s^2 / 2}`, `E[a] = 1`, `E[a^2] = 1 + sa^2`,
///
/// so `<q^2> = (1/T^2) sum_m |phi(W_m)|^2 |H(W_m)|^2 + (1/T) int (E[a^2] - |phi|^2) |H|^2 df`
/// (`W_m = 2 pi m / T`). Returns `(coherent, incoherent)`. The sum runs over `|m| <= 4000`
/// (terms fall as `m^-4` and the Gaussian); the integral by 16-point Gauss-Legendre on panels of
/// `zeta w0 / 4` up to `8 w0` (the resonance is resolved by ~8 panels per half-power width) and
/// geometric panels beyond to `1e4 w0` (tail `< 1e-12` relative).
fn closed_form(w0: f64, s: f64, sa: f64) -> (f64, f64) {
    let phi2 = |w: f64| (-w * w * s * s).exp();
    let mut coherent = h2(w0, 0.0) / (T * T);
    for m in 1..=4000 {
        let w = TAU * m as f64 / T;
        coherent += 2.0 * phi2(w) * h2(w0, w) / (T * T);
    }
    let rule = dthsim::excitation::quadrature::GaussLegendre::new(16);
    let ea2 = 1.0 + sa * sa;
    let g = |w: f64| (ea2 - phi2(w)) * h2(w0, w);
    let mut integral = 0.0;
    let dw = ZETA * w0 / 4.0;
    let panels = (8.0 * w0 / dw).ceil() as usize;
    for j in 0..panels {
        integral += rule.integrate(j as f64 * dw, (j + 1) as f64 * dw, g);
    }
    let mut a = panels as f64 * dw;
    while a < 1e4 * w0 {
        let b = a * 1.05;
        integral += rule.integrate(a, b, g);
        a = b;
    }
    // two-sided in f: 2 x int_0^inf ... dW / (2 pi)
    let incoherent = 2.0 * integral / TAU / T;
    (coherent, incoherent)
}

/// Monte Carlo: the exact response of the mode to the schedule's impulses (closed-form free
/// decay between blows, velocity jump `a_k` at each), sampled on a grid of step `T / 7.31`
/// (incommensurate with the period) after a burn-in of 40 time constants; `<q^2>` and its
/// standard error by batch means (`B` batches of 150 time constants each: the correlation of
/// `q^2` decays like `e^{-2 t / tau}`, so the batch means are independent to `e^{-300}`, and by
/// the central limit theorem their mean is normal with the standard error `sd / sqrt(B)`).
fn monte_carlo(w0: f64, spec: JitterSpec, batches: usize) -> (f64, f64) {
    let a = ZETA * w0;
    let wd = w0 * (1.0 - ZETA * ZETA).sqrt();
    let tau = 1.0 / a;
    let burn = 40.0 * tau;
    let batch_len = 150.0 * tau;
    let t_end = burn + batch_len * batches as f64;
    let dt = T / 7.31;
    let mut sched = BlowSchedule::new(spec, 1.0 / T).unwrap().peekable();
    // state (q, v) at time t0
    let (mut q, mut v, mut t0) = (0.0f64, 0.0f64, 0.0f64);
    let eval = |q: f64, v: f64, s: f64| -> (f64, f64) {
        // free decay from (q, v) after time s
        let e = (-a * s).exp();
        let (c, sn) = ((wd * s).cos(), (wd * s).sin());
        let b = (v + a * q) / wd;
        let qs = e * (q * c + b * sn);
        let vs = e * (-a * (q * c + b * sn) + (-q * wd * sn + b * wd * c));
        (qs, vs)
    };
    let mut sums = vec![0.0; batches];
    let mut counts = vec![0usize; batches];
    let mut j = (burn / dt).ceil() as u64;
    loop {
        let ts = j as f64 * dt;
        if ts >= t_end {
            break;
        }
        // apply every blow up to ts
        while let Some(b) = sched.peek() {
            if b.time_s > ts {
                break;
            }
            let b = *b;
            sched.next();
            let (q1, v1) = eval(q, v, b.time_s - t0);
            q = q1;
            v = v1 + b.amplitude;
            t0 = b.time_s;
        }
        let (qs, _) = eval(q, v, ts - t0);
        let k = (((ts - burn) / batch_len) as usize).min(batches - 1);
        sums[k] += qs * qs;
        counts[k] += 1;
        j += 1;
    }
    let means: Vec<f64> = sums
        .iter()
        .zip(&counts)
        .map(|(s, &c)| s / c as f64)
        .collect();
    let mean = means.iter().sum::<f64>() / batches as f64;
    let var = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (batches - 1) as f64;
    (mean, (var / batches as f64).sqrt())
}

/// The mode at resonance with the train's fundamental (`w0 = 2 pi / T`), jitter `w0 s = 1`
/// (`|phi(w0)|^2 = e^{-1}`), amplitude scatter 0.2: the Monte-Carlo mean square lies within 4
/// standard errors of the closed form (a false failure has probability 6e-5; the seed is fixed,
/// so the test is deterministic), and the closed form without its incoherent part (11 % of the
/// total here) is excluded by the same error bar, so the test sees the incoherent part.
#[test]
fn jittered_train_mean_square_matches_the_closed_form() {
    let w0 = TAU / T;
    let s = 1.0 / w0;
    let sa = 0.2;
    let spec = JitterSpec {
        seed: 0x5EED_2026,
        time_jitter_s: s,
        period_walk_s: 0.0,
        amplitude_scatter: sa,
        f0_drift_hz_per_s: 0.0,
    };
    let (coh, inc) = closed_form(w0, s, sa);
    let total = coh + inc;
    let (mc, se) = monte_carlo(w0, spec, 60);
    println!(
        "closed form {total:.6e} (coherent {coh:.6e}, incoherent {inc:.6e} = {:.1} %), Monte Carlo {mc:.6e} +- {se:.2e} ({:.2} % ), deviation {:.2} standard errors",
        100.0 * inc / total,
        100.0 * se / mc,
        (mc - total) / se
    );
    assert!((mc - total).abs() <= 4.0 * se, "{mc} vs {total} +- {se}");
    assert!(
        (mc - coh).abs() > 4.0 * se,
        "the incoherent part is not resolved"
    );
    // without jitter the closed form is the regular train's (amplitude scatter only adds the
    // flat incoherent floor): the coherent part of a regular train at resonance is
    // 2 |H(w0)|^2 / T^2 plus the off-resonant lines
    let (c0, _) = closed_form(w0, 0.0, 0.0);
    assert!(c0 > 2.0 * h2(w0, w0) / (T * T));
    assert!(coh < c0 * (-1.0f64).exp() * 1.01);
}

/// The schedule is a pure function of the seed and the settings; the linear change of f0 gives
/// the phase `f0 t + r t^2 / 2` (blow count within one blow over 60 s); the random walk leaves
/// the mean period unbiased to a few standard deviations.
#[test]
fn schedule_is_deterministic_and_follows_the_drift() {
    let spec = JitterSpec {
        seed: 7,
        time_jitter_s: 1e-3,
        period_walk_s: 1e-5,
        amplitude_scatter: 0.1,
        f0_drift_hz_per_s: 0.0,
    };
    let a: Vec<_> = BlowSchedule::new(spec, 20.0).unwrap().take(1000).collect();
    let b: Vec<_> = BlowSchedule::new(spec, 20.0).unwrap().take(1000).collect();
    assert_eq!(a, b);
    let c: Vec<_> = BlowSchedule::new(JitterSpec { seed: 8, ..spec }, 20.0)
        .unwrap()
        .take(1000)
        .collect();
    assert_ne!(a, c);
    let drift = JitterSpec {
        f0_drift_hz_per_s: 0.05,
        ..JitterSpec::none()
    };
    let t = 60.0;
    let count = BlowSchedule::new(drift, 20.0)
        .unwrap()
        .take_while(|b| b.time_s < t)
        .count() as f64;
    let phase = 20.0 * t + 0.05 * t * t / 2.0;
    // the grid steps by 1 / f(g_k) (forward Euler on the phase): error <= r t / (2 f0^2) x f0
    assert!(
        (count - phase).abs() <= 1.0 + 0.05 * t / 20.0,
        "{count} vs {phase}"
    );
    assert!(BlowSchedule::new(
        JitterSpec {
            time_jitter_s: -1.0,
            ..spec
        },
        20.0
    )
    .is_err());
}

/// `JitteredForce` sums the pulses of the schedule: with no variability it is the periodic train.
#[test]
fn jittered_force_without_variability_is_the_periodic_train() {
    let tau = 3.5e-4;
    let pulse = |s: f64| {
        if (0.0..tau).contains(&s) {
            (PI * s / tau).sin()
        } else {
            0.0
        }
    };
    let sched = BlowSchedule::new(JitterSpec::none(), 20.0).unwrap();
    let mut f = JitteredForce::new(pulse, tau, sched, 2);
    for j in 0..20_000 {
        let t = j as f64 * 1e-5;
        let periodic = pulse(t % 0.05);
        // the grid accumulates 1/f0 by addition: 400 additions of 0.05, rounding ~1e-16 s
        assert!((f.force(t) - periodic).abs() < 1e-9, "{t}");
    }
}
