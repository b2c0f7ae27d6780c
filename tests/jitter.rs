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

// ---- wiring into scenarios, `dthsim run` and the case layer ([blow_timing]) ----

mod wiring {
    use std::collections::BTreeMap;
    use std::path::{Path, PathBuf};
    use std::process::Command;

    use dthsim::excitation::jitter::{JitterSpec, JitteredTrain};
    use dthsim::scenario::Scenario;

    fn dir() -> PathBuf {
        let d = std::env::temp_dir().join(format!("dthsim-jitter-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// A 30 m string with the paper's pulse and the given `[blow_timing]` table text.
    fn scenario(name: &str, blow_timing: &str) -> PathBuf {
        let text = format!(
            r#"name = "{name}"
[[string.sections]]
length_m = 30.0
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[mesh]
elements = 60
mass = "mixed"
[damping]
kind = "modal"
ratio = 0.01
[integration]
dt_s = 2e-5
[output]
sample_rate_hz = 2000.0
field_rate_hz = 20.0
{blow_timing}
"#
        );
        let p = dir().join(format!("{name}.toml"));
        std::fs::write(&p, text).unwrap();
        p
    }

    /// Payloads of the `/probes` channel (every message: log time and bytes).
    fn probe_payloads(path: &Path) -> BTreeMap<String, Vec<(u64, Vec<u8>)>> {
        let bytes = std::fs::read(path).unwrap();
        let mut out: BTreeMap<String, Vec<_>> = BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            out.entry(m.channel.topic.clone())
                .or_default()
                .push((m.log_time, m.data.into_owned()));
        }
        out
    }

    fn run(scenario: &Path, out: &Path) -> BTreeMap<String, Vec<(u64, Vec<u8>)>> {
        let o = Command::new(env!("CARGO_BIN_EXE_dthsim"))
            .args([
                "run",
                scenario.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ])
            .args(["--duration", "0.5"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        probe_payloads(out)
    }

    const JITTER: &str = "[blow_timing]\nseed = 7\nblow_time_std_s = 2e-3\nperiod_walk_std_s = 1e-4\namplitude_cv = 0.1\nf0_rate_hz_per_s = 0.5\n";

    /// Same seed: the same payloads on every data channel; another seed, or no table: others
    /// (so the table reaches the load the solver integrates).
    #[test]
    fn same_seed_same_payloads_other_seed_other_payloads() {
        let a = run(&scenario("jit-a", JITTER), &dir().join("a.mcap"));
        let b = run(&scenario("jit-a", JITTER), &dir().join("b.mcap"));
        let other = JITTER.replace("seed = 7", "seed = 8");
        let c = run(&scenario("jit-c", &other), &dir().join("c.mcap"));
        let d = run(&scenario("jit-d", ""), &dir().join("d.mcap"));
        let topics: Vec<_> = a
            .keys()
            .filter(|t| t.starts_with("/probe"))
            .cloned()
            .collect();
        assert!(!topics.is_empty(), "no probe channel in {:?}", a.keys());
        for t in &topics {
            assert!(a[t] == b[t], "{t}: same seed must give the same payloads");
            assert!(a[t] != c[t], "{t}: another seed gave the same payloads");
            assert!(a[t] != d[t], "{t}: the jitter did not reach the load");
        }
    }

    /// Stress samples of the `/probes` channel (JSON payloads).
    fn stresses(m: &BTreeMap<String, Vec<(u64, Vec<u8>)>>) -> Vec<f64> {
        m["/probes"]
            .iter()
            .flat_map(|(_, p)| {
                let v: serde_json::Value = serde_json::from_slice(p).unwrap();
                v["stress_pa"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    /// A table with every variability at zero is the regular train. Not bit for bit: the
    /// schedule's grid is a running sum of periods, `k T` to within `k` roundings (10 blows in
    /// 0.5 s: <= 10 ulp(0.5 s) ~ 1.1e-15 s); the pulse's steepest slope (1.35e10 N/s) turns that
    /// into <= 1.5e-5 N, 7e-10 of its 22 kN peak, and the linear response moves by at most that
    /// fraction of its largest value: tolerance 1e-8 of the largest |stress| (x14 margin).
    #[test]
    fn zero_variability_is_the_regular_train() {
        let a = stresses(&run(
            &scenario("jit-zero", "[blow_timing]\nseed = 3\n"),
            &dir().join("z.mcap"),
        ));
        let d = stresses(&run(&scenario("jit-none", ""), &dir().join("n.mcap")));
        assert_eq!(a.len(), d.len());
        let scale = d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let worst = a
            .iter()
            .zip(&d)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        println!("zero variability vs regular train: largest |stress| difference {worst:.3e} Pa of {scale:.3e} Pa");
        assert!(scale > 1e5 && worst <= 1e-8 * scale, "{worst} vs {scale}");
    }

    /// The train the case integrates: the pulse of the excitation at each scheduled blow,
    /// scaled by its amplitude (checked at the pulse's middle for the first 20 blows).
    #[test]
    fn train_is_the_pulse_at_each_blow() {
        let s = Scenario::load(&scenario("jit-train", JITTER)).unwrap();
        let spec = s.blow_timing.expect("blow_timing parsed");
        assert_eq!(
            spec,
            JitterSpec {
                seed: 7,
                time_jitter_s: 2e-3,
                period_walk_s: 1e-4,
                amplitude_scatter: 0.1,
                f0_drift_hz_per_s: 0.5
            }
        );
        let train = JitteredTrain::new(spec, &s.excitation, 1.0).unwrap();
        let tau = s.excitation.pulse_duration_s();
        let mid = s.excitation.force(0.5 * tau);
        assert!(train.blows().len() >= 20);
        for b in &train.blows()[..20] {
            let f = train.force(b.time_s + 0.5 * tau);
            assert!(
                (f - b.amplitude * mid).abs() <= 1e-9 * mid.abs(),
                "{b:?}: {f} vs {}",
                b.amplitude * mid
            );
        }
        // between blows the force is zero
        let (b0, b1) = (train.blows()[3], train.blows()[4]);
        assert_eq!(train.force(0.5 * (b0.time_s + tau + b1.time_s)), 0.0);
    }

    /// Bad values: file, key, value and what is allowed.
    #[test]
    fn bad_values_are_named() {
        for (table, key) in [
            (
                "[blow_timing]\nblow_time_std_s = 1e-3\n",
                "blow_timing.seed = (missing)",
            ),
            ("[blow_timing]\nseed = -1\n", "blow_timing.seed = -1"),
            (
                "[blow_timing]\nseed = 1\nblow_time_std_s = 0.02\n",
                "blow_timing.blow_time_std_s = 2e-2",
            ),
            (
                "[blow_timing]\nseed = 1\namplitude_cv = -0.1\n",
                "blow_timing.amplitude_cv = -1e-1",
            ),
            (
                "[blow_timing]\nseed = 1\nf0_rate_hz_per_s = nan\n",
                "blow_timing.f0_rate_hz_per_s = NaN",
            ),
            (
                "[blow_timing]\nseed = 1\nperiod_walk_std_s = 1.0\n",
                "blow_timing.period_walk_std_s = 1e0",
            ),
        ] {
            let p = scenario("jit-bad", table);
            let e = Scenario::load(&p)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            assert!(
                e.contains(key)
                    && e.contains("jit-bad.toml")
                    && (e.contains("must") || e.contains("required")),
                "{table}: {e}"
            );
        }
    }
}
