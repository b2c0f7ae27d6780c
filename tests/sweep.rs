//! Resonance map and sweeps (issue 8): the analytic length map against the analytic module,
//! Eq. 27, the paper's ordering, and determinism across threads and shards.

mod common;
use std::path::{Path, PathBuf};

use dthsim::analytic::{
    mode_acceleration_modes, peak_to_peak, ModalDamping, SteadyMethod, SteadyState,
};
use dthsim::scenario::Scenario;
use dthsim::sweep::{
    merge_parts, resonance_peaks, run_sweep, HystereticMap, MapSettings, Method, Shard, SweepError,
    SweepSpec,
};

const ZETA: f64 = 0.001;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn paper_scenario() -> Scenario {
    Scenario::load(&root().join("scenarios/paper-l1-128m.toml")).unwrap()
}

/// A spec file in a fresh temporary directory, pointing at the repository's scenarios.
fn spec_in_tmp(tag: &str, body: &str) -> (PathBuf, SweepSpec) {
    let dir =
        common::scratch_root().join(format!("dthsim-sweep-test-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("spec.toml");
    let text = body.replace("@SCEN@", &root().join("scenarios").display().to_string());
    std::fs::write(&path, text).unwrap();
    let spec = SweepSpec::load(&path).unwrap();
    (dir, spec)
}

fn map(harmonics: usize) -> HystereticMap {
    let s = paper_scenario();
    let rod = s.string.as_uniform().unwrap();
    let series = s.excitation.fourier(harmonics).unwrap();
    HystereticMap::new(&rod, &series, ZETA, &MapSettings::with_harmonics(harmonics)).unwrap()
}

/// The engine evaluates the same closed form as `SteadyMethod::Hysteretic`, by power
/// recurrences and an FFT instead of complex exponentials and a direct sum. Both round at
/// most ~`4 N eps` relative per term (N multiplications in a power, log2 S FFT stages), so the
/// samples agree to `4 N eps * sum_n |sigma_n|`.
#[test]
fn engine_matches_analytic_hysteretic_samples() {
    let s = paper_scenario();
    let n = 400;
    let m = map(n);
    let series = s.excitation.fourier(n).unwrap();
    let mut ws = m.workspace();
    let samples = m.samples_per_period();
    let mut out = vec![0.0; samples];
    for &l in &[60.0, 64.03, 85.38, 128.07, 10.3] {
        let mut rod = s.string.as_uniform().unwrap();
        rod.length_m = l;
        let st = SteadyState::new(
            &rod,
            &series,
            &ModalDamping::Constant(ZETA),
            SteadyMethod::Hysteretic { harmonics: n },
        )
        .unwrap();
        for &x in &[0.3 * l, 0.77 * l, l] {
            m.stress_period_into(l, x, &mut ws, &mut out).unwrap();
            let ph = st
                .phasors(dthsim::analytic::Response::StressPa { x_m: x })
                .unwrap();
            let reference = ph.period(samples);
            let l1: f64 = ph.mean.abs() + ph.harmonics.iter().map(|h| h.norm()).sum::<f64>();
            let tol = 4.0 * n as f64 * f64::EPSILON * l1;
            for (a, b) in out.iter().zip(&reference) {
                assert!((a - b).abs() <= tol, "l {l} x {x}: {a} vs {b} (tol {tol})");
            }
        }
    }
}

/// Check of the engine against the paper's constant-zeta model, by the mode-acceleration sum.
/// The two transfer functions differ only in the damping term off resonance: hysteretic loss
/// `2 zeta w_i^2` against viscous `2 zeta w_i W`; relative to `|w_i^2 - W^2|` the difference
/// is at most `2 zeta` (1 part in 500), and at resonance they coincide. The modal tail is
/// bounded by `mode_acceleration_modes` to 1e-4 of the response. Peak-to-peak values are taken
/// on the same sample grid.
#[test]
fn map_agrees_with_mode_acceleration() {
    let s = paper_scenario();
    let n = 1000;
    let m = map(n);
    let series = s.excitation.fourier(n).unwrap();
    let mut ws = m.workspace();
    let samples = m.samples_per_period();
    let mut out = vec![0.0; samples];
    for &l in &[128.07, 85.38, 64.03, 60.0] {
        let x = 0.3 * l;
        m.stress_period_into(l, x, &mut ws, &mut out).unwrap();
        let fast = peak_to_peak(&out);
        let mut rod = s.string.as_uniform().unwrap();
        rod.length_m = l;
        let damping = ModalDamping::Constant(ZETA);
        let modes = mode_acceleration_modes(&rod, &series, &damping, n, 1e-4 * fast).unwrap();
        let st = SteadyState::new(
            &rod,
            &series,
            &damping,
            SteadyMethod::ModeAcceleration {
                modes,
                harmonics: n,
            },
        )
        .unwrap();
        let slow = peak_to_peak(&st.stress_period(x, samples).unwrap());
        let rel = (fast - slow).abs() / slow;
        println!("l = {l} m: hysteretic {fast:.6e} Pa, mode acceleration ({modes} modes) {slow:.6e} Pa, rel {rel:.2e}");
        assert!(
            rel <= 2.0 * ZETA + 1e-4,
            "l {l}: {fast} vs {slow}, rel {rel}"
        );
    }
}

/// The paper's ordering (§5): the response at 128.07 m > 64.03 m > 85.38 m > 60 m, measured as
/// the steady peak-to-peak stress at x = 0.3 l (2000 harmonics).
#[test]
fn paper_ordering_at_0_3_l() {
    let spec = SweepSpec::load(&root().join("scenarios/sweeps/paper-lengths.toml")).unwrap();
    let t = run_sweep(&spec, None).unwrap();
    let l = t.column("length_m").unwrap();
    let ptp = t.column("ptp_stress_pa").unwrap();
    let at = |x: f64| ptp[l.iter().position(|&v| v == x).unwrap()];
    println!(
        "ptp stress at 0.3 l: 128.07 m {:.4e}, 64.03 m {:.4e}, 85.38 m {:.4e}, 60 m {:.4e} Pa",
        at(128.07),
        at(64.03),
        at(85.38),
        at(60.0)
    );
    assert!(at(128.07) > at(64.03));
    assert!(at(64.03) > at(85.38));
    assert!(at(85.38) > at(60.0));
}

/// Resonance peaks of a 10..200 m sweep at 0.01 m (500 harmonics) lie within one step of a
/// length of Eq. 27, and the families `i = 1` (harmonic n meets mode 1, and all their
/// multiples) for n = 1..=12 each show a peak within one step. A peak is a local maximum
/// clearly above the background (3x the median); with the half-power width `2 zeta l >= 0.02 m`
/// at l >= 10 m, a 0.01 m step samples every resonance.
#[test]
fn resonant_lengths_coincide_with_eq27() {
    let s = paper_scenario();
    let a = s.string.as_uniform().unwrap().wave_speed_m_s();
    let f0 = 20.0;
    let step = 0.01;
    let m = map(500);
    let mut ws = m.workspace();
    let lengths: Vec<f64> = (0..19_001).map(|k| 10.0 + k as f64 * step).collect();
    let ptp: Vec<f64> = lengths
        .iter()
        .map(|&l| m.evaluate(l, &mut ws).unwrap().ptp_stress_pa)
        .collect();
    let peaks = resonance_peaks(&lengths, &ptp, 3.0);
    assert!(!peaks.is_empty());
    let eq27 = |n: usize, l: f64| {
        let i = (l * 2.0 * n as f64 * f0 / a).round().max(1.0);
        (i * a / (2.0 * n as f64 * f0) - l).abs()
    };
    for p in &peaks {
        let d = (1..=500)
            .map(|n| eq27(n, p.x))
            .fold(f64::INFINITY, f64::min);
        assert!(
            d <= step,
            "peak at {} m is {d} m from every Eq. 27 length",
            p.x
        );
    }
    for n in 1..=12 {
        let l = a / (2.0 * n as f64 * f0);
        let d = peaks
            .iter()
            .map(|p| (p.x - l).abs())
            .fold(f64::INFINITY, f64::min);
        assert!(
            d <= step,
            "no peak within one step of l = {l} m (n = {n}, i = 1): nearest {d} m"
        );
    }
    println!("{} peaks; n = 1: {:.4} m", peaks.len(), a / (2.0 * f0));
}

const SMALL_ANALYTIC: &str = r#"
scenario = "@SCEN@/paper-l1-128m.toml"
harmonics = 200
string_points = 3
output = "unused.csv"
[lengths]
start_m = 10.0
stop_m = 60.0
step_m = 0.5
[frequencies]
values_hz = [19.0, 20.0, 21.5]
"#;

const SMALL_TIME_DOMAIN: &str = r#"
scenario = "@SCEN@/paper-l4-60m.toml"
method = "time_domain"
duration_s = 0.06
output = "unused.csv"
[[parameters]]
key = "excitation.period_s"
values = [0.05, 0.04]
[[parameters]]
key = "mesh.elements"
values = [30, 40]
[[parameters]]
key = "integration.method"
values = ["central_difference"]
[[parameters]]
key = "mesh.mass"
values = ["lumped"]
"#;

fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

fn check_deterministic(tag: &str, body: &str) {
    let (dir, spec) = spec_in_tmp(tag, body);
    let one = with_threads(1, || run_sweep(&spec, None).unwrap()).to_csv();
    let two = with_threads(2, || run_sweep(&spec, None).unwrap()).to_csv();
    assert_eq!(one, two, "1 vs 2 threads");
    // 1 shard merged and 3 shards merged, parts given out of order
    for n in [1usize, 3] {
        let mut paths = Vec::new();
        for k in (1..=n).rev() {
            let t = with_threads(2, || {
                run_sweep(&spec, Some(Shard { index: k, count: n })).unwrap()
            });
            let p = dir.join(format!("part-{k}-of-{n}.csv"));
            t.write(&p).unwrap();
            paths.push(p);
        }
        let merged = merge_parts(&paths).unwrap().to_csv();
        assert_eq!(merged, one, "{n} shards merged");
    }
    // an incomplete set of parts is refused
    let t = run_sweep(&spec, Some(Shard { index: 1, count: 3 })).unwrap();
    let p = dir.join("lonely.csv");
    t.write(&p).unwrap();
    assert!(matches!(merge_parts(&[p]), Err(SweepError::Part { .. })));
}

#[test]
fn analytic_sweep_is_deterministic_over_threads_and_shards() {
    check_deterministic("analytic", SMALL_ANALYTIC);
}

#[test]
fn time_domain_sweep_is_deterministic_over_threads_and_shards() {
    check_deterministic("time", SMALL_TIME_DOMAIN);
    let (_, spec) = spec_in_tmp("time-values", SMALL_TIME_DOMAIN);
    let t = run_sweep(&spec, None).unwrap();
    assert_eq!(t.rows.len(), 4);
    // the impact stress enters at the bottom: some stress reaches the probe at 0.3 l
    for v in t.column("ptp_stress_pa").unwrap() {
        assert!(v > 0.0 && v.is_finite());
    }
    let f0 = t.column("f0_hz").unwrap();
    assert_eq!(f0[0], 20.0);
    assert_eq!(f0[2], 25.0);
}

#[test]
fn spec_errors_name_the_key() {
    let bad = |tag: &str, body: &str| {
        let dir =
            common::scratch_root().join(format!("dthsim-sweep-bad-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("spec.toml");
        std::fs::write(
            &path,
            body.replace("@SCEN@", &root().join("scenarios").display().to_string()),
        )
        .unwrap();
        SweepSpec::load(&path).unwrap_err()
    };
    let e = bad(
        "unknown",
        "scenario = \"@SCEN@/paper-l1-128m.toml\"\noutput = \"x.csv\"\nharmonix = 3\n",
    );
    assert!(
        matches!(e, SweepError::SpecSyntax { .. }) && e.to_string().contains("harmonix"),
        "{e}"
    );
    let e = bad(
        "step",
        "scenario = \"@SCEN@/paper-l1-128m.toml\"\noutput = \"x.csv\"\n[lengths]\nstart_m = 10.0\nstop_m = 20.0\nstep_m = -1.0\n",
    );
    assert!(
        e.to_string().contains("lengths.step_m") && e.to_string().contains("-1"),
        "{e}"
    );
    let e = bad(
        "dup",
        "scenario = \"@SCEN@/paper-l1-128m.toml\"\noutput = \"x.csv\"\n[lengths]\nvalues_m = [60.0]\n[lengths]\nvalues_m = [61.0]\n",
    );
    assert!(
        matches!(e, SweepError::SpecSyntax { line: 5, .. })
            && e.to_string()
                .contains("key `lengths`: duplicate table (first at line 3)"),
        "{e}"
    );
    let e = bad("f0", "scenario = \"@SCEN@/paper-l1-128m.toml\"\noutput = \"x.csv\"\n[frequencies]\nvalues_hz = [5000.0]\n");
    assert!(
        e.to_string().contains("frequencies") && e.to_string().contains("5000"),
        "{e}"
    );
    assert!(
        Shard::parse("0/3").is_err() && Shard::parse("4/3").is_err() && Shard::parse("2/3").is_ok()
    );
    // shards cover the cases exactly once
    let total = 10;
    let mut covered = Vec::new();
    for k in 1..=3 {
        covered.extend(Shard { index: k, count: 3 }.range(total));
    }
    assert_eq!(covered, (0..total).collect::<Vec<_>>());
    let _ = Path::new("");
    let _ = Method::TimeDomain {
        parameters: vec![],
        duration_s: 1.0,
        depth_fraction: 0.3,
    };
}

/// Bad input exits with 2 (spec errors, missing files, bad shards), as the other commands do.
#[test]
fn command_exit_codes() {
    use dthsim::commands::sweep::sweep;
    let missing = sweep(Path::new("/nonexistent/spec.toml"), None, None).unwrap_err();
    assert_eq!(missing.exit_code(), 2, "{missing}");
    let spec = root().join("scenarios/sweeps/paper-lengths.toml");
    let shard = sweep(&spec, Some("4/3"), None).unwrap_err();
    assert_eq!(shard.exit_code(), 2, "{shard}");
    let (dir, _) = spec_in_tmp("exit", SMALL_ANALYTIC);
    let spec = dir.join("spec.toml");
    let out = dir.join("parts-unwritable/x.csv");
    // a part file in a directory that is a file: a run-time failure (exit 1)
    std::fs::write(dir.join("parts-unwritable"), "").unwrap();
    let e = sweep(&spec, Some("1/2"), Some(out)).unwrap_err();
    assert_eq!(e.exit_code(), 1, "{e}");
}

/// `method = "fe_frequency"` against the closed form on the paper's uniform string. The FE map
/// is exact in time and uses the mixed mass (fourth order in frequency); its stress recovery
/// between element midpoints is second order. So (a) at the default mesh (chosen for a 1e-4
/// frequency error up to 10 kHz) the peak-to-peak stress at 0.3 l is within 0.5 % of the
/// closed form at the four paper lengths, and (b) halving the element size at the
/// non-resonant 60 m (where the high harmonics dominate) cuts the difference at least 4-fold.
#[test]
fn fe_frequency_map_converges_to_the_closed_form() {
    let column = |spec: &SweepSpec, name: &str| -> Vec<f64> {
        run_sweep(spec, None).unwrap().column(name).unwrap()
    };
    let lengths = "[lengths]\nvalues_m = [128.07, 85.38, 64.03, 60.0]\n";
    let (d1, analytic) = spec_in_tmp(
        "fe-a",
        &format!("scenario = \"@SCEN@/paper-l1-128m.toml\"\noutput = \"x.csv\"\nharmonics = 2000\n{lengths}"),
    );
    let (d2, fe) = spec_in_tmp(
        "fe-f",
        &format!("scenario = \"@SCEN@/paper-l1-128m.toml\"\noutput = \"x.csv\"\nmethod = \"fe_frequency\"\nharmonics = 2000\n{lengths}"),
    );
    assert!(matches!(fe.method, Method::FeFrequency { .. }));
    let a = column(&analytic, "ptp_stress_pa");
    let f = column(&fe, "ptp_stress_pa");
    let elements = column(&fe, "elements");
    let ub_a = column(&analytic, "bottom_ptp_displacement_m");
    let ub_f = column(&fe, "bottom_ptp_displacement_m");
    for i in 0..4 {
        let rel = (f[i] - a[i]) / a[i];
        let rel_u = (ub_f[i] - ub_a[i]) / ub_a[i];
        println!(
            "FE ({} elements) vs closed form: p2p stress {:.6e} vs {:.6e} Pa ({rel:+.2e}), bottom p2p {rel_u:+.2e}",
            elements[i], f[i], a[i]
        );
        assert!(rel.abs() < 5e-3, "case {i}: {rel:e}");
        assert!(rel_u.abs() < 5e-3, "case {i}: bottom {rel_u:e}");
    }
    // (b) the 60 m case on its default mesh and on one twice as fine
    let e60 = (f[3] - a[3]).abs() / a[3];
    let n60 = elements[3] as usize;
    let scen = std::fs::read_to_string(root().join("scenarios/paper-l1-128m.toml")).unwrap();
    let fine = scen.replacen("[mesh]", &format!("[mesh]\nelements = {}", 2 * n60), 1);
    assert_ne!(fine, scen);
    std::fs::write(d2.join("fine.toml"), fine).unwrap();
    let spec = d2.join("fine-spec.toml");
    std::fs::write(
        &spec,
        "scenario = \"fine.toml\"\noutput = \"x.csv\"\nmethod = \"fe_frequency\"\nharmonics = 2000\n[lengths]\nvalues_m = [60.0]\n",
    )
    .unwrap();
    let fine_spec = SweepSpec::load(&spec).unwrap();
    let f_fine = column(&fine_spec, "ptp_stress_pa")[0];
    let e_fine = (f_fine - a[3]).abs() / a[3];
    println!(
        "60 m: {n60} elements {e60:.2e}, {} elements {e_fine:.2e} ({:.1}x)",
        2 * n60,
        e60 / e_fine
    );
    assert!(e_fine * 4.0 < e60, "no convergence: {e60:e} -> {e_fine:e}");
    let _ = std::fs::remove_dir_all(d1);
    let _ = std::fs::remove_dir_all(d2);
}

/// A string given as two sections of the same material must give the uniform string's FE map
/// (the top section takes the change of length), and a length at or below the lower sections
/// is refused with the spec key.
#[test]
fn fe_frequency_map_takes_several_sections() {
    let scen = std::fs::read_to_string(root().join("scenarios/paper-l1-128m.toml")).unwrap();
    let split = scen.replacen("length_m = 128.07", "length_m = 100.0", 1).replacen(
        "[mesh]",
        "[[string.sections]]\nlength_m = 28.0\narea_m2 = 0.0057\ndensity_kg_m3 = 7850.0\nyoungs_modulus_pa = 2.06e11\n[mesh]",
        1,
    );
    assert_ne!(split, scen);
    let dir =
        common::scratch_root().join(format!("dthsim-sweep-test-sections-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("one.toml"),
        scen.replacen("[mesh]", "[mesh]\nelement_size_m = 0.05", 1),
    )
    .unwrap();
    std::fs::write(
        dir.join("two.toml"),
        split.replacen("[mesh]", "[mesh]\nelement_size_m = 0.05", 1),
    )
    .unwrap();
    let spec = |name: &str, values: &str| {
        let p = dir.join(format!("{name}-spec.toml"));
        std::fs::write(
            &p,
            format!("scenario = \"{name}.toml\"\noutput = \"x.csv\"\nmethod = \"fe_frequency\"\nharmonics = 500\n[lengths]\nvalues_m = {values}\n"),
        )
        .unwrap();
        SweepSpec::load(&p)
    };
    let one = run_sweep(&spec("one", "[60.0, 128.0]").unwrap(), None).unwrap();
    let two = run_sweep(&spec("two", "[60.0, 128.0]").unwrap(), None).unwrap();
    for name in [
        "ptp_stress_pa",
        "string_peak_stress_pa",
        "bottom_ptp_displacement_m",
    ] {
        let (a, b) = (one.column(name).unwrap(), two.column(name).unwrap());
        for (x, y) in a.iter().zip(&b) {
            let rel = (x - y).abs() / x.abs();
            assert!(rel < 1e-9, "{name}: {x} vs {y}");
        }
    }
    // 20 m total would leave the 28 m lower section no room
    let e = run_sweep(&spec("two", "[20.0]").unwrap(), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("lengths") && e.contains("28"), "{e}");
    let _ = std::fs::remove_dir_all(dir);
}

/// `fe_frequency` with a fixed top (no rigid-body mode) against the closed form of a rod fixed
/// at the top and driven at its free bottom: harmonic `n` gives `u(l) = F_n tan(k l) / (E* S k)`
/// and `sigma(x) = F_n cos(k x) / (S cos(k l))`, `k = n w sqrt(rho / E*)`,
/// `E* = E (1 + 2 i zeta)`; the mean `a0` gives `u(l) = a0 l / (E S)`, `sigma = a0 / S`.
/// Same bound as for the free string (0.5 %, the FE map's spatial error at the default mesh).
/// Both sides sample the period at 8192 points: the 400-term series is truncated sharply and
/// its extremes need more than the default 1024 samples (seen: -0.7 % on the stress p2p).
#[test]
fn fe_frequency_map_with_a_fixed_top_matches_the_closed_form() {
    use nalgebra::Complex;
    let scen = std::fs::read_to_string(root().join("scenarios/paper-l1-128m.toml")).unwrap();
    let fixed = scen.replacen("[top]\nkind = \"free\"", "[top]\nkind = \"fixed\"", 1);
    assert_ne!(fixed, scen);
    let dir =
        common::scratch_root().join(format!("dthsim-sweep-test-fixed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("fixed.toml"), &fixed).unwrap();
    let harmonics = 400;
    let p = dir.join("spec.toml");
    std::fs::write(
        &p,
        format!("scenario = \"fixed.toml\"\noutput = \"x.csv\"\nmethod = \"fe_frequency\"\nharmonics = {harmonics}\nsamples_per_period = 8192\n[lengths]\nvalues_m = [60.0, 97.3]\n"),
    )
    .unwrap();
    let t = run_sweep(&SweepSpec::load(&p).unwrap(), None).unwrap();
    let s = Scenario::from_toml(&fixed, &dir.join("fixed.toml")).unwrap();
    let series = s.excitation.fourier(harmonics).unwrap();
    let (e, rho, area) = (2.06e11, 7850.0, 0.0057);
    let e_star = Complex::new(e, 2.0 * ZETA * e);
    let samples = 8192;
    let p2p = |v: &[f64]| {
        v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
    };
    for (i, &l) in [60.0, 97.3].iter().enumerate() {
        let x = 0.3 * l;
        let mut u = vec![l * series.a0 / (e * area); samples];
        let mut sig = vec![series.a0 / area; samples];
        for n in 1..=harmonics {
            let om = n as f64 * series.omega_rad_s;
            let k = (Complex::new(rho, 0.0) / e_star).sqrt() * om;
            let f = Complex::new(series.a[n - 1], -series.b[n - 1]);
            let un = f * (k * l).tan() / (e_star * area * k);
            let sn = f * (k * x).cos() / ((k * l).cos() * area);
            for j in 0..samples {
                let ph = Complex::new(0.0, std::f64::consts::TAU * (n * j) as f64 / samples as f64)
                    .exp();
                u[j] += (un * ph).re;
                sig[j] += (sn * ph).re;
            }
        }
        let (fe_u, fe_s) = (
            t.column("bottom_ptp_displacement_m").unwrap()[i],
            t.column("ptp_stress_pa").unwrap()[i],
        );
        let (ru, rs) = ((fe_u - p2p(&u)) / p2p(&u), (fe_s - p2p(&sig)) / p2p(&sig));
        println!("fixed top, l = {l} m: bottom p2p {fe_u:.6e} m ({ru:+.2e}), stress p2p {fe_s:.6e} Pa ({rs:+.2e})");
        assert!(
            ru.abs() < 5e-3 && rs.abs() < 5e-3,
            "l = {l}: {ru:e}, {rs:e}"
        );
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// `(min, max)` of the raw samples of `mean + sum Re(g_n e^{i n theta})` on `2^bits` phases
/// (brute force: a dense FFT, no refinement).
fn dense_extremes(mean: f64, g: &[nalgebra::Complex<f64>], bits: u32) -> (f64, f64) {
    use nalgebra::Complex;
    let s = 1usize << bits;
    let fft = dthsim::sweep::fft::Fft::new(s).unwrap();
    let mut z = vec![Complex::new(0.0, 0.0); s];
    z[0] = Complex::new(mean, 0.0);
    for (k, gn) in g.iter().enumerate() {
        z[k + 1] += 0.5 * gn;
        z[s - k - 1] += 0.5 * gn.conj();
    }
    fft.inverse_in_place(&mut z);
    z.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v.re), b.max(v.re))
        })
}

/// The exact extremum (issue 17 item 3) against brute force: a dense sampling `D` of a trig
/// polynomial of degree `N` on `2^bits` phases (`h_d = 2 pi / 2^bits`) lies below the exact
/// extremum `E` by at most `||x''|| h_d^2 / 8 <= N^2 ||x - mean|| h_d^2 / 8` (Taylor about the
/// extremum, Bernstein's inequality), with `||x - mean|| <= ptp`; and `E` can never be below a
/// sample (up to the FFT's rounding, `~log2(S) eps sum |g_n|`, far below 1e-10 ptp). So
/// `-1e-10 ptp <= E - D <= N^2 ptp h_d^2 / 8 + 1e-10 ptp`; with the sizes below the bound is
/// <= 4.5e-6 ptp, inside the issue's 1e-5 target. (The parabola through the default samples,
/// replaced by the exact extremum, missed by up to 8e-4 on the length map.)
fn check_exact(what: &str, (lo, hi): (f64, f64), (dlo, dhi): (f64, f64), n: usize, bits: u32) {
    let ptp = dhi - dlo;
    let hd = std::f64::consts::TAU / (1u64 << bits) as f64;
    let bound = (n * n) as f64 * ptp * hd * hd / 8.0 + 1e-10 * ptp;
    assert!(
        bound <= 1e-5 * ptp,
        "{what}: the brute force is not dense enough"
    );
    for (e, d, sign) in [(hi, dhi, 1.0), (lo, dlo, -1.0)] {
        let over = sign * (e - d);
        assert!(
            over >= -1e-10 * ptp && over <= bound,
            "{what}: exact {e} vs dense {d}: {over:e} outside [-1e-10, {bound:e}] x ptp"
        );
    }
    let rel = ((hi - lo) - ptp).abs() / ptp;
    assert!(
        rel <= 1e-5,
        "{what}: ptp {} vs dense {ptp}: {rel:e}",
        hi - lo
    );
    println!(
        "{what}: ptp exact {:.6} MPa, dense {:.6} MPa, rel {rel:.1e}",
        (hi - lo) * 1e-6,
        ptp * 1e-6
    );
}

/// Analytic map at the paper's four lengths, probe at 0.3 l, 2000 harmonics: `evaluate`
/// (default 4096 samples, exact extrema) against `stress_period_into` on 2^21 samples.
#[test]
fn analytic_extrema_are_exact() {
    let n = 2000;
    let coarse = map(n);
    let s = paper_scenario();
    let rod = s.string.as_uniform().unwrap();
    let series = s.excitation.fourier(n).unwrap();
    let bits = 21;
    let settings = MapSettings {
        samples_per_period: Some(1 << bits),
        ..MapSettings::with_harmonics(n)
    };
    let dense = HystereticMap::new(&rod, &series, ZETA, &settings).unwrap();
    let mut ws = coarse.workspace();
    let mut wd = dense.workspace();
    let mut out = vec![0.0; 1 << bits];
    for l in [128.07, 85.38, 64.03, 60.0] {
        let r = coarse.evaluate(l, &mut ws).unwrap();
        dense
            .stress_period_into(l, r.depth_m, &mut wd, &mut out)
            .unwrap();
        let (dlo, dhi) = out
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        // peak = max(hi, -lo), ptp = hi - lo: recover (lo, hi) with the dense signs
        let (lo, hi) = if dhi >= -dlo {
            (r.peak_stress_pa - r.ptp_stress_pa, r.peak_stress_pa)
        } else {
            (-r.peak_stress_pa, r.ptp_stress_pa - r.peak_stress_pa)
        };
        check_exact(&format!("analytic {l} m"), (lo, hi), (dlo, dhi), n, bits);
    }
}

/// `fe_frequency` on the paper's string (default mesh, 500 harmonics) at 128.07 m and 60 m:
/// every extreme `evaluate` reports (probe, bottom, string points) against the dense sampling
/// of the same series ([`dthsim::sweep::fe_map::steady_series`]).
#[test]
fn fe_frequency_extrema_are_exact() {
    use dthsim::sweep::fe_map::{evaluate, steady_series};
    let n = 500;
    let s = paper_scenario();
    let series = s.excitation.fourier(n).unwrap();
    let settings = MapSettings {
        string_points: 4,
        ..MapSettings::with_harmonics(n)
    };
    let bits = 20;
    for l in [128.07, 60.0] {
        let (r, _) = evaluate(&s, l, 20.0, &series, &settings).unwrap();
        let st = steady_series(&s, l, &series, &settings).unwrap();
        let (dlo, dhi) = dense_extremes(st.probe_stress.mean, &st.probe_stress.g, bits);
        let (lo, hi) = if dhi >= -dlo {
            (r.peak_stress_pa - r.ptp_stress_pa, r.peak_stress_pa)
        } else {
            (-r.peak_stress_pa, r.ptp_stress_pa - r.peak_stress_pa)
        };
        check_exact(&format!("fe probe {l} m"), (lo, hi), (dlo, dhi), n, bits);
        // the string's largest peak-to-peak stress over its points
        let best = st
            .points
            .iter()
            .map(|(_, p)| {
                let (a, b) = dense_extremes(p.mean, &p.g, bits);
                b - a
            })
            .fold(0.0, f64::max);
        let rel = (r.string_ptp_stress_pa - best).abs() / best;
        assert!(
            rel <= 1e-5,
            "fe string ptp {l} m: {} vs {best}: {rel:e}",
            r.string_ptp_stress_pa
        );
        let (ulo, uhi) =
            dense_extremes(st.bottom_displacement.mean, &st.bottom_displacement.g, bits);
        let rel = (r.bottom_ptp_displacement_m - (uhi - ulo)).abs() / (uhi - ulo);
        assert!(rel <= 1e-5, "fe bottom ptp {l} m: {rel:e}");
    }
}

/// `--estimate` computes nothing it writes: per shard the cases partition the sweep exactly as
/// `--shard` would, and the measured costs are positive and finite.
#[test]
fn estimate_covers_the_shards_and_writes_nothing() {
    use dthsim::sweep::estimate::estimate;
    for (tag, body) in [("est-a", SMALL_ANALYTIC), ("est-t", SMALL_TIME_DOMAIN)] {
        let (_, spec) = spec_in_tmp(tag, body);
        let _ = std::fs::remove_file(&spec.output);
        let e = estimate(&spec, 3, None, 2).unwrap();
        assert_eq!(e.shards.len(), 3);
        let mut next = 0;
        for s in &e.shards {
            let r = Shard {
                index: s.index,
                count: 3,
            }
            .range(spec.case_count());
            assert_eq!((r.start, r.len()), (next, s.cases), "{tag}");
            next = r.end;
            assert!(s.cpu_s.is_finite() && s.wall_s.is_finite() && s.memory_bytes > 0.0);
            assert!(s.wall_s <= s.cpu_s + 1e-12 || s.cases <= 1, "{tag}: {s:?}");
        }
        assert_eq!(next, spec.case_count());
        assert!(
            !spec.output.exists(),
            "{tag}: --estimate wrote {:?}",
            spec.output
        );
        let only = estimate(&spec, 3, Some(2), 2).unwrap();
        assert_eq!(only.shards.len(), 1);
        assert_eq!(only.shards[0].cases, e.shards[1].cases);
    }
}

/// The energy columns of a steady-state sweep: the steady work per blow is the energy layer's
/// `steady_work_per_period_j` of the same string, series and zeta (the same function: equal to
/// the bit after the CSV round trip), about 4.67 kJ at 128.07 m (issue 18), and the bound is the
/// string peak-to-peak times `sqrt(E_blow / W)` with the scenario's 311 J (12 kg at 7.2 m/s).
#[test]
fn sweep_reports_steady_work_and_energy_limited_bound() {
    let spec = SweepSpec::load(&root().join("scenarios/sweeps/paper-lengths.toml")).unwrap();
    let t = run_sweep(&spec, None).unwrap();
    let lengths = t.column("length_m").unwrap();
    let work = t.column("steady_work_per_blow_j").unwrap();
    let bound = t.column("energy_limited_string_ptp_pa").unwrap();
    let ptp = t.column("string_ptp_stress_pa").unwrap();
    let s = paper_scenario();
    let e = s.blow_energy_j.unwrap();
    assert!((e - 311.04).abs() < 1e-9, "{e}");
    let series = s.excitation.fourier(2000).unwrap();
    for j in 0..lengths.len() {
        let mut rod = s.string.as_uniform().unwrap();
        rod.length_m = lengths[j];
        let w = dthsim::analytic::energy::steady_work_per_period_j(&[rod], &series, ZETA, 2000)
            .unwrap();
        assert_eq!(work[j], w, "{} m", lengths[j]);
        let k = dthsim::analytic::energy::energy_limited_factor(e, w);
        assert_eq!(bound[j], ptp[j] * k, "{} m", lengths[j]);
        println!(
            "{} m: W = {:.1} J per blow, bound {:.1} MPa (steady {:.1} MPa)",
            lengths[j],
            w,
            bound[j] * 1e-6,
            ptp[j] * 1e-6
        );
    }
    assert!((work[0] - 4670.0).abs() < 10.0, "128.07 m: {} J", work[0]);
    // the figures README.md quotes ("Resonance map and sweeps")
    assert_eq!(
        format!("{:.0} J, {:.0} MPa", work[0], bound[0] * 1e-6),
        "4672 J, 444 MPa"
    );
    assert!(bound[0] < ptp[0] * 0.3);
}

/// `dthsim resonance` ranks by the steady string peak-to-peak stress, printed: the ranks are in
/// decreasing stress, and each printed stress is the sweep engine's at that length (3 decimals
/// of MPa as printed).
#[test]
fn resonance_ranked_by_steady_stress() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dthsim"))
        .args([
            "resonance",
            root()
                .join("scenarios/paper-l1-128m.toml")
                .to_str()
                .unwrap(),
        ])
        .args(["--max-length", "130"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(3)
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(rows.len() > 10);
    let m = map(500);
    let mut ws = m.workspace();
    for w in rows.windows(2) {
        assert!(w[0][5] >= w[1][5], "{:?} before {:?}", w[0], w[1]);
    }
    for r in &rows {
        let x = m.evaluate(r[3], &mut ws).unwrap();
        // printed length has 4 decimals: re-evaluate at the printed length only where the
        // stress is flat enough; compare with a tolerance of the print (0.0005 MPa) plus the
        // change over the rounding of the length (half-power width checked by the slope)
        let y = m.evaluate(r[3] + 5e-5, &mut ws).unwrap();
        let slope = (y.string_ptp_stress_pa - x.string_ptp_stress_pa).abs() * 1e-6;
        assert!(
            (x.string_ptp_stress_pa * 1e-6 - r[5]).abs() <= 5e-4 + slope,
            "{r:?}: {}",
            x.string_ptp_stress_pa * 1e-6
        );
    }
    assert_eq!((rows[0][1], rows[0][2]), (1.0, 1.0), "128.07 m first");
}

/// The time-domain sweep's energy columns against `dthsim run` of the same case: the paper's
/// pulse on 200 elements at 60 m and at the resonant 128.07 m for 0.2 s (4 blows).
/// `last_period_work_j` equals the run's work per blow over its last period, the external work
/// of `energy.csv` (every step sampled: `sample_rate_hz` above `1 / dt`) at the last step minus
/// at the first step at or after `t_end - T`, the window the sweep uses. Tolerance: both
/// integrate the same steps, but the sweep's sparse output lets the solver jump force-free
/// stretches in closed form, so the accumulated work may differ by the rounding of the sums,
/// `2 eps` per step of the largest |work| (`steps x 2.2e-16 x max |W|`, ~1e-9 J here).
/// `energy_limited_ptp_stress_pa` is the probe's p2p times `sqrt(E_blow / W)` (311 J; reached at
/// 128.07 m, where the last period's work already exceeds it) and is empty without `[hammer]`.
#[test]
fn time_domain_sweep_reports_last_period_work_as_the_run() {
    let dir = common::scratch_root().join(format!("dthsim-sweep-work-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let base = std::fs::read_to_string(root().join("scenarios/paper-l4-60m.toml"))
        .unwrap()
        .replace(
            "[mesh]",
            "[output]\nsample_rate_hz = 1e7\n[mesh]\nelements = 200",
        );
    let no_hammer = base[..base.find("[hammer]").unwrap()].to_string();
    std::fs::write(dir.join("l4.toml"), &base).unwrap();
    std::fs::write(dir.join("l4-no-hammer.toml"), &no_hammer).unwrap();
    let lengths = [60.0, 128.07];
    let spec_text = |scenario: &str| {
        format!(
            "name = \"work\"\nscenario = \"{scenario}\"\nmethod = \"time_domain\"\nduration_s = 0.2\ndepth_fraction = 0.3\noutput = \"w.csv\"\n[[parameters]]\nkey = \"string.sections[0].length_m\"\nvalues = [60.0, 128.07]\n"
        )
    };
    std::fs::write(dir.join("spec.toml"), spec_text("l4.toml")).unwrap();
    std::fs::write(dir.join("spec-nh.toml"), spec_text("l4-no-hammer.toml")).unwrap();
    let t = run_sweep(&SweepSpec::load(&dir.join("spec.toml")).unwrap(), None).unwrap();
    let work = t.column("last_period_work_j").unwrap();
    let ptp = t.column("ptp_stress_pa").unwrap();
    let bound = t.column("energy_limited_ptp_stress_pa").unwrap();
    let e_blow = 0.5 * 12.0 * 7.2 * 7.2;
    for (j, &l) in lengths.iter().enumerate() {
        let scen = dir.join(format!("run-{j}.toml"));
        std::fs::write(
            &scen,
            base.replace("length_m = 60.0", &format!("length_m = {l:?}")),
        )
        .unwrap();
        let csv = dir.join(format!("csv-{j}"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_dthsim"))
            .args(["run", scen.to_str().unwrap(), "--duration", "0.2", "--yes"])
            .args(["-o", dir.join(format!("run-{j}.mcap")).to_str().unwrap()])
            .args(["--csv", csv.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(csv.join("energy.csv")).unwrap();
        let mut lines = text.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let (ct, cw) = (
            head.iter().position(|h| *h == "t_s").unwrap(),
            head.iter().position(|h| *h == "external_work_j").unwrap(),
        );
        let rows: Vec<(f64, f64)> = lines
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[ct].parse().unwrap(), f[cw].parse().unwrap())
            })
            .collect();
        let steps = t.column("steps").unwrap()[j];
        assert_eq!(rows.len() as f64, steps + 1.0, "every step sampled");
        let first = rows.iter().find(|r| r.0 >= 0.2 - 0.05).unwrap();
        let last = rows.last().unwrap();
        let run_work = last.1 - first.1;
        let scale = rows.iter().fold(0.0f64, |m, r| m.max(r.1.abs()));
        let tol = steps * 2.0 * f64::EPSILON * scale;
        println!(
            "{l} m: sweep last-period work {:.6} J, run {run_work:.6} J (difference {:.2e} J, tolerance {tol:.2e} J); p2p {:.2} MPa, energy-limited {:.2} MPa",
            work[j],
            work[j] - run_work,
            ptp[j] * 1e-6,
            bound[j] * 1e-6
        );
        assert!(
            (work[j] - run_work).abs() <= tol,
            "{l} m: {} vs {run_work}",
            work[j]
        );
        assert!(run_work > 0.0);
        let k = dthsim::analytic::energy::energy_limited_factor(e_blow, work[j]);
        assert_eq!(bound[j], ptp[j] * k, "{l} m");
    }
    assert!(
        work[1] > e_blow && bound[1] < ptp[1],
        "the bound acts at 128.07 m"
    );
    assert!(work[0] < e_blow && bound[0] == ptp[0], "and not at 60 m");
    let nh_spec = SweepSpec::load(&dir.join("spec-nh.toml")).unwrap();
    let nh = run_sweep(&nh_spec, None).unwrap();
    assert_eq!(nh.column("last_period_work_j").unwrap(), work);
    let idx = nh
        .header
        .iter()
        .position(|h| h == "energy_limited_ptp_stress_pa")
        .unwrap();
    assert!(nh
        .rows
        .iter()
        .all(|(_, r)| r.split(',').nth(idx - 1) == Some("")));
    // the checked merge takes the new columns, and refuses a bound where no blow energy is
    // declared (naming the column)
    let parts: Vec<PathBuf> = (1..=2)
        .map(|k| {
            let p = dir.join(format!("nh-{k}.csv"));
            run_sweep(&nh_spec, Some(Shard { index: k, count: 2 }))
                .unwrap()
                .write(&p)
                .unwrap();
            p
        })
        .collect();
    assert_eq!(
        dthsim::sweep::merge_checked(&nh_spec, &parts)
            .unwrap()
            .to_csv(),
        nh.to_csv()
    );
    let text = std::fs::read_to_string(&parts[1]).unwrap();
    std::fs::write(&parts[1], text.replace(",\n", ",1\n")).unwrap();
    let e = dthsim::sweep::merge_checked(&nh_spec, &parts)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("energy_limited_ptp_stress_pa") && e.contains("no blow energy"),
        "{e}"
    );
}
