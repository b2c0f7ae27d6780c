//! Blow-timing variability (src/excitation/jitter.rs): one damped mode at resonance driven by a
//! jittered impulse train, Monte Carlo against the closed form of its mean-square response.
//!
//! Run with `cargo test --release --test jitter -- --nocapture` to see the figures.

mod common;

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
        super::common::temp_dir("jitter")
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

// ---- [blow_timing] with a contact model (the piston's launches, docs/physics.md §3.1) ----

mod contact {
    use std::collections::BTreeMap;
    use std::path::{Path, PathBuf};
    use std::process::Command;

    use dthsim::excitation::jitter::{BlowSchedule, JitterSpec};

    const DT: f64 = 4e-6;
    const V0: f64 = 7.2;
    const PISTON_KG: f64 = 12.0;

    fn dir() -> PathBuf {
        super::common::temp_dir("jitter-contact")
    }

    /// A 30 m string under the paper's one-way net force of the calibrated piston-bit-rock
    /// train of `scenarios/contact-paper-128m-net-force.toml`, blow period `period_s`, with the
    /// given `[blow_timing]` text (written to `file`, the scenario name is the same for all).
    fn scenario(file: &str, period_s: f64, blow_timing: &str) -> PathBuf {
        let text = format!(
            r#"name = "jitter-contact"
[[string.sections]]
length_m = 30.0
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[mesh]
elements = 60
mass = "mixed"
[top]
kind = "free"
[bottom]
kind = "contact"
[damping]
kind = "modal"
ratio = 0.01
[integration]
dt_s = {DT:e}
[output]
sample_rate_hz = 2000.0
field_rate_hz = 20.0
[contact]
impact_velocity_m_s = {V0}
period_s = {period_s}
string_load = "net_force"
[contact.piston]
kind = "rigid"
mass_kg = {PISTON_KG}
[contact.bit]
kind = "rigid"
mass_kg = 13.289
[contact.piston_bit]
stiffness_n_m = 1.1641e9
gap_m = 0.0
damping_n_s_m = 0.0
[contact.rock]
loading_stiffness_n_m = 5.9092e8
unloading_stiffness_n_m = 1.2599e9
gap_m = 0.0
{blow_timing}
"#
        );
        let d = dir().join(file);
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("jitter-contact.toml");
        std::fs::write(&p, text).unwrap();
        p
    }

    /// Runs `dthsim run` for `duration` s with the CSV tables; returns every channel's
    /// payloads and the rows of `blows.csv` (header, then columns by name).
    struct Run {
        channels: BTreeMap<String, Vec<(u64, Vec<u8>)>>,
        blows_csv: String,
    }

    fn run(scenario: &Path, duration: f64) -> Run {
        let d = scenario.parent().unwrap();
        let out = d.join("out.mcap");
        let csv = d.join("csv");
        let o = Command::new(env!("CARGO_BIN_EXE_dthsim"))
            .args([
                "run",
                scenario.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ])
            .args(["--duration", &duration.to_string(), "--yes"])
            .args(["--csv", csv.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(&out).unwrap();
        let mut channels: BTreeMap<String, Vec<_>> = BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            channels
                .entry(m.channel.topic.clone())
                .or_default()
                .push((m.log_time, m.data.into_owned()));
        }
        Run {
            channels,
            blows_csv: std::fs::read_to_string(csv.join("blows.csv")).unwrap(),
        }
    }

    /// `(start_s, piston_energy_j)` of every blow of `blows.csv`.
    fn launches(csv: &str) -> Vec<(f64, f64)> {
        let mut lines = csv.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
        let (s, e) = (col("start_s"), col("piston_energy_j"));
        lines
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[s].parse().unwrap(), f[e].parse().unwrap())
            })
            .collect()
    }

    fn table(seed: u64, spec: &JitterSpec) -> String {
        format!(
            "[blow_timing]\nseed = {seed}\nblow_time_std_s = {:e}\nperiod_walk_std_s = {:e}\namplitude_cv = {:e}\nf0_rate_hz_per_s = {:e}\n",
            spec.time_jitter_s, spec.period_walk_s, spec.amplitude_scatter, spec.f0_drift_hz_per_s
        )
    }

    const SPEC: JitterSpec = JitterSpec {
        seed: 7,
        time_jitter_s: 2e-3,
        period_walk_s: 1e-4,
        amplitude_scatter: 0.1,
        f0_drift_hz_per_s: 0.5,
    };

    /// Same seed: the same payloads on every channel; another seed: other ones on the data
    /// channels (the table reaches the contact model the solver integrates).
    #[test]
    fn same_seed_same_payloads() {
        let a = run(&scenario("same-a", 0.05, &table(7, &SPEC)), 0.5);
        let b = run(&scenario("same-b", 0.05, &table(7, &SPEC)), 0.5);
        let c = run(&scenario("same-c", 0.05, &table(8, &SPEC)), 0.5);
        for t in ["/contact", "/probes", "/force", "/energy"] {
            assert!(
                a.channels.contains_key(t),
                "no {t} in {:?}",
                a.channels.keys()
            );
            assert!(
                a.channels[t] == b.channels[t],
                "{t}: same seed, other payloads"
            );
            assert!(
                a.channels[t] != c.channels[t],
                "{t}: another seed, same payloads"
            );
        }
        assert_eq!(a.blows_csv, b.blows_csv);
        assert_ne!(a.blows_csv, c.blows_csv);
    }

    /// A table with every variability at zero launches at `k T` with `v0`: every channel
    /// (the `/log` included) and the blow table are byte for byte the regular run's. (The
    /// schedule's grid is a running sum of `1 / f0`, `k T` to within `k` roundings, far from
    /// the half step at which a launch would move by a step.)
    #[test]
    fn zero_variability_is_the_regular_contact_run_exactly() {
        let a = run(&scenario("zero-a", 0.05, "[blow_timing]\nseed = 3\n"), 0.5);
        let d = run(&scenario("zero-d", 0.05, ""), 0.5);
        assert_eq!(
            a.channels.keys().collect::<Vec<_>>(),
            d.channels.keys().collect::<Vec<_>>()
        );
        for (t, m) in &d.channels {
            assert!(
                a.channels[t] == *m,
                "{t}: zero variability differs from the regular run"
            );
        }
        assert_eq!(a.blows_csv, d.blows_csv);
        assert_eq!(launches(&d.blows_csv).len(), 10);
    }

    /// The launches of `blows.csv` follow the generator: blow `k` at the step nearest
    /// `max(t_k, 0)` for the first and `max(t_k, L_{k-1} + dt)` after (never before the
    /// previous launch), at `v0 a_k` (kinetic energy `m (v0 a_k)^2 / 2`, to round-off). The
    /// seed is chosen (from the generator alone) so that the first blow's time is negative
    /// and two blows of the first ten come out of order: both bounds are exercised.
    #[test]
    fn launch_times_and_velocities_follow_the_schedule() {
        let period = 0.05;
        let spec = JitterSpec {
            time_jitter_s: 0.25 * period,
            ..SPEC
        };
        let seed = (0..100_000u64)
            .find(|&s| {
                let b: Vec<_> = BlowSchedule::new(JitterSpec { seed: s, ..spec }, 1.0 / period)
                    .unwrap()
                    .take(10)
                    .collect();
                b[0].time_s < 0.0 && b.windows(2).any(|w| w[1].time_s <= w[0].time_s)
            })
            .expect("a seed with a swapped pair");
        let spec = JitterSpec { seed, ..spec };
        let r = run(&scenario("sched", period, &table(seed, &spec)), 0.5);
        let got = launches(&r.blows_csv);
        let want: Vec<_> = BlowSchedule::new(spec, 1.0 / period)
            .unwrap()
            .take(got.len())
            .collect();
        assert!(got.len() >= 8, "{} blows", got.len());
        let mut clamped = 0;
        let mut previous: Option<f64> = None;
        for (k, ((start, energy), b)) in got.iter().zip(&want).enumerate() {
            let target = match previous {
                None => b.time_s.max(0.0),
                Some(p) => b.time_s.max(p + DT),
            };
            if target != b.time_s {
                clamped += 1;
            }
            // the step grid: the launch is at the step within half a step of the target
            assert!(
                (start - target).abs() <= 0.5 * DT * (1.0 + 1e-6),
                "blow {k}: launched at {start} s, schedule {} s, target {target} s",
                b.time_s
            );
            let e = 0.5 * PISTON_KG * (V0 * b.amplitude).powi(2);
            assert!(
                (energy - e).abs() <= 1e-12 * e,
                "blow {k}: piston energy {energy} J, schedule {e} J"
            );
            previous = Some(*start);
        }
        assert!(clamped >= 2, "bounds exercised {clamped} times");
        // The per-blow extrema (`/extrema`) follow the launches: record k starts at launch k
        // (the first at 0, holding the steps before the first launch).
        let starts: Vec<f64> = r.channels["/extrema"]
            .iter()
            .map(|(_, d)| {
                let v: serde_json::Value = serde_json::from_slice(d).unwrap();
                v["period_start_s"].as_f64().unwrap()
            })
            .collect();
        assert_eq!(starts.len(), got.len(), "one /extrema record per launch");
        assert_eq!(starts[0], 0.0);
        for (k, (s, (l, _))) in starts.iter().zip(&got).enumerate().skip(1) {
            assert_eq!(s, l, "record {k} starts at {s} s, launch at {l} s");
        }
    }

    /// The bounds of a contact scenario's table are those of its launch period
    /// `contact.period_s` (named with the file, key and value); the table reaches the scenario.
    #[test]
    fn contact_bounds_follow_the_launch_period() {
        let p = scenario(
            "bad",
            0.05,
            "[blow_timing]\nseed = 1\nblow_time_std_s = 0.02\n",
        );
        let e = dthsim::scenario::Scenario::load(&p)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            e.contains("jitter-contact.toml")
                && e.contains("blow_timing.blow_time_std_s = 2e-2")
                && e.contains("contact.period_s"),
            "{e}"
        );
        let ok = scenario("ok", 0.05, &table(7, &SPEC));
        let s = dthsim::scenario::Scenario::load(&ok).unwrap();
        assert!(s.contact.is_some());
        assert_eq!(s.blow_timing, Some(SPEC));
    }

    /// The striker (`string_load = "striker"`) takes the same schedule, in the library: a rigid
    /// striker against a fixed string end (a wall) is launched at the schedule's steps at
    /// `v0 a_k` (energy `m (v0 a_k)^2 / 2`); a schedule whose first blow comes after `t = 0`
    /// launches nothing before it; a table set after the first step is refused.
    #[test]
    fn striker_launches_follow_the_schedule() {
        use dthsim::contact::{
            BodySpec, ContactLaw, ContactModel, ContactSpec, RockLaw, StringLoad,
        };
        use dthsim::solver::BottomLoad;
        let law = ContactLaw {
            stiffness_n_m: 1e9,
            derived: false,
            gap_m: 0.0,
            damping_n_s_m: 0.0,
        };
        let piston = BodySpec::Rigid { mass_kg: 5.0 };
        let c = ContactSpec {
            piston,
            bit: piston,
            piston_bit: law,
            string_load: StringLoad::Striker(law),
            rock: RockLaw {
                loading_stiffness_n_m: 1.0,
                unloading_stiffness_n_m: 1.0,
                gap_m: 0.0,
            },
            impact_velocity_m_s: 4.0,
            period_s: 0.01,
        };
        let dt = 1e-6;
        let spec = JitterSpec {
            seed: 0,
            time_jitter_s: 1e-3,
            period_walk_s: 0.0,
            amplitude_scatter: 0.2,
            f0_drift_hz_per_s: 0.0,
        };
        // a seed whose first blow comes after t = 0
        let seed = (0..1000u64)
            .find(|&s| {
                BlowSchedule::new(JitterSpec { seed: s, ..spec }, 100.0)
                    .unwrap()
                    .next()
                    .unwrap()
                    .time_s
                    > 1e-4
            })
            .unwrap();
        let spec = JitterSpec { seed, ..spec };
        let mut m = ContactModel::new(&c, dt)
            .unwrap()
            .with_blow_timing(Some(spec))
            .unwrap();
        let want: Vec<_> = BlowSchedule::new(spec, 100.0).unwrap().take(12).collect();
        m.solve(0.0, 0.0, 0.0, 0.0, 0.0).unwrap();
        assert_eq!(m.state().blow, 0, "nothing launched before the first blow");
        let steps = (0.1 / dt) as usize;
        for n in 1..=steps {
            m.solve(n as f64 * dt, 0.0, 0.0, 0.0, 0.0).unwrap();
        }
        m.finish_blow();
        let got = m.blows();
        assert!(got.len() >= 9, "{} blows", got.len());
        let mut previous: Option<f64> = None;
        for (b, w) in got.iter().zip(&want) {
            let target = previous.map_or(w.time_s.max(0.0), |p| w.time_s.max(p + dt));
            assert!(
                (b.start_s - target).abs() <= 0.5 * dt * (1.0 + 1e-6),
                "{b:?} vs {w:?}"
            );
            let e = 0.5 * 5.0 * (4.0 * w.amplitude).powi(2);
            assert!((b.piston_energy_j - e).abs() <= 1e-12 * e, "{b:?} vs {e}");
            previous = Some(b.start_s);
        }
        let mut started = ContactModel::new(&c, dt).unwrap();
        started.solve(0.0, 0.0, 0.0, 0.0, 0.0).unwrap();
        started.solve(dt, 0.0, 0.0, 0.0, 0.0).unwrap();
        let e = started
            .with_blow_timing(Some(spec))
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("blow_timing") && e.contains("before the first step"),
            "{e}"
        );
    }

    /// `E[a^2]` of `a = max(0, 1 + s Z)`: `int_{-1/s}^{inf} (1 + s z)^2 phi(z) dz` by
    /// 16-point Gauss-Legendre on 400 panels to `z = 12` (the tail beyond is < 1e-30).
    fn mean_square_amplitude(s: f64) -> f64 {
        let rule = dthsim::excitation::quadrature::GaussLegendre::new(16);
        let phi = |z: f64| (-0.5 * z * z).exp() / (std::f64::consts::TAU).sqrt();
        let (lo, hi) = (-1.0 / s, 12.0);
        let h = (hi - lo) / 400.0;
        (0..400)
            .map(|j| {
                let a = lo + j as f64 * h;
                rule.integrate(a, a + h, |z| (1.0 + s * z).powi(2) * phi(z))
            })
            .sum()
    }

    /// Over 2000 blows (a 5 ms period for a short run) the mean impact energy of the piston is
    /// `E0 E[a^2]` (`E0 = m v0^2 / 2`; `a_k` scales the velocity) within 4 standard errors of
    /// the sample mean (sample standard deviation / sqrt(n): a false failure has probability
    /// 6e-5, and the seed is fixed), and the regular `E0` is excluded by the same bar.
    #[test]
    fn mean_impact_energy_matches_its_expectation() {
        let period = 0.005;
        let cv = 0.3;
        let spec = JitterSpec {
            seed: 2026,
            time_jitter_s: 2e-4,
            period_walk_s: 0.0,
            amplitude_scatter: cv,
            f0_drift_hz_per_s: 0.0,
        };
        let r = run(&scenario("mean", period, &table(2026, &spec)), 10.0);
        let e: Vec<f64> = launches(&r.blows_csv).iter().map(|x| x.1).collect();
        let n = e.len() as f64;
        assert!(e.len() >= 1990, "{} blows", e.len());
        let mean = e.iter().sum::<f64>() / n;
        let sd = (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let se = sd / n.sqrt();
        let e0 = 0.5 * PISTON_KG * V0 * V0;
        let expected = e0 * mean_square_amplitude(cv);
        println!(
            "mean impact energy over {n} blows {mean:.3} J +- {se:.3} J, expected E0 E[a^2] = {expected:.3} J (E0 = {e0:.3} J), deviation {:.2} standard errors",
            (mean - expected) / se
        );
        assert!(
            (mean - expected).abs() <= 4.0 * se,
            "{mean} vs {expected} +- {se}"
        );
        assert!(
            (mean - e0).abs() > 4.0 * se,
            "the scatter's energy gain is not resolved"
        );
    }
}
