//! Integration tests of the excitation module through the public API: the paper's pulse
//! (Eq. 22) and its exact Fourier series (Eq. 23) against the reference numbers of
//! docs/physics.md §3, closed form against Gauss quadrature, the 1000-term synthesis, the other
//! histories, the report and the error messages.

mod common;

use std::path::{Path, PathBuf};

use dthsim::excitation::quadrature::{fourier_by_quadrature, GaussLegendre};
use dthsim::excitation::{
    impulse_report, write_pulse_plot, write_spectrum_csv, Excitation, ExcitationError,
    ExcitationSpec, FourierSeries, SpecContext,
};

const TAU_S: f64 = 3.5e-4;
const PERIOD_S: f64 = 0.05;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Scenario {
    #[serde(default)]
    excitation: ExcitationSpec,
}

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/excitation")
}

/// Parses `text` as a scenario file located in the test data directory and builds it.
fn build_toml(text: &str) -> Result<Excitation, ExcitationError> {
    let scenario: Scenario = toml::from_str(text).unwrap_or_else(|e| panic!("toml: {e}"));
    let file = data_dir().join("scenario.toml");
    scenario.excitation.build(&SpecContext {
        file: &file,
        key_prefix: "excitation",
    })
}

fn paper() -> Excitation {
    build_toml("").unwrap_or_else(|e| panic!("{e}"))
}

fn error_message(text: &str) -> String {
    match build_toml(text) {
        Ok(exc) => panic!("expected an error, got {}", exc.describe()),
        Err(e) => e.to_string(),
    }
}

/// Half a unit of the last printed digit: the reference numbers of docs/physics.md §3 are the exact
/// values rounded to that digit.
fn assert_printed(got: f64, printed: f64, half_unit: f64, what: &str) {
    println!("{what}: computed {got:.8}, reference {printed}");
    assert!(
        (got - printed).abs() <= half_unit,
        "{what}: {got} differs from {printed} by more than {half_unit}"
    );
}

#[test]
fn paper_pulse_reference_numbers() {
    let exc = paper();
    let report = impulse_report(&exc, 1000).unwrap_or_else(|e| panic!("{e}"));
    println!("{report}");
    // a0 to +-0.01 N as the issue asks (docs/physics.md prints 2608.30).
    assert_printed(report.a0_n, 2608.30, 0.01, "a0 (N)");
    assert_printed(report.series.amplitude_n(1), 5216.37, 0.005, "A_1 (N)");
    for (n, printed) in [
        (2, 5215.67),
        (3, 5214.51),
        (10, 5193.37),
        (100, 3257.86),
        (1000, 41.16),
    ] {
        assert_printed(
            report.series.amplitude_n(n),
            printed,
            0.005,
            &format!("A_{n} (N)"),
        );
    }
    assert_printed(report.peak_force_n * 1e-3, 621.9, 0.05, "peak (kN)");
    assert_printed(report.peak_time_s * 1e3, 0.1145, 0.00005, "peak time (ms)");
    assert_printed(
        report.impulse_per_blow_n_s,
        130.415,
        0.0005,
        "impulse (N s)",
    );
    assert_eq!(report.zero_crossings_s.len(), 2);
    assert_printed(
        report.zero_crossings_s[0] * 1e6,
        1.65,
        0.005,
        "1st zero (us)",
    );
    assert_printed(
        report.zero_crossings_s[1] * 1e6,
        348.6,
        0.05,
        "2nd zero (us)",
    );
    assert_eq!(report.a0_printed_in_paper_n, Some(2762.9));
    assert_eq!(exc.mean_force_n(), Some(report.a0_n));
    assert_eq!(exc.period_s(), Some(PERIOD_S));
    assert_eq!(exc.pulse_duration_s(), TAU_S);
    // F(0) and F(tau) of the printed polynomial (docs/physics.md §3), to the printed 0.01 kN.
    assert_printed(exc.force(0.0) * 1e-3, -22.09, 0.005, "F(0) (kN)");
    assert_printed(exc.force(TAU_S - 1e-15) * 1e-3, -3.84, 0.005, "F(tau) (kN)");
    assert_eq!(exc.force(TAU_S), 0.0);
    // Periodicity: the next blow. Reducing t by T costs ~1 ulp of T (7e-18 s), times
    // |F'| < 2e10 N/s: below 1e-6 N.
    assert!((exc.force(PERIOD_S + 1e-4) - exc.force(1e-4)).abs() < 1e-6);
    let text = report.to_string();
    assert!(text.contains("2608.30 N computed") && text.contains("2762.9 N printed"));
}

/// Largest |closed form - quadrature| over (a_n, b_n), normalised per the agreed rule:
/// `|err| / max(A_n, FLOOR * A_max)`, where FLOOR = 1e-6 and A_max is the largest amplitude.
/// The floor is where rounding of the quadrature reference itself (a sum of ~1e3-1e4 terms of
/// size ~A_max, error ~1e-14 A_max) would reach 1e-8 of the coefficient; below it the criterion
/// becomes absolute, 1e-15 A_max. Returns (worst normalised error, its n).
fn worst_normalised_error(exact: &FourierSeries, quad: &FourierSeries) -> (f64, usize) {
    const FLOOR: f64 = 1e-6;
    let a_max = (1..=exact.harmonics())
        .map(|n| exact.amplitude_n(n))
        .fold(0.0, f64::max);
    let mut worst = (
        (exact.a0 - quad.a0).abs() / exact.a0.abs().max(FLOOR * a_max),
        0,
    );
    for n in 1..=exact.harmonics() {
        let (ae, be) = exact.coefficient(n).unwrap_or_default();
        let (aq, bq) = quad.coefficient(n).unwrap_or_default();
        let norm = exact.amplitude_n(n).max(FLOOR * a_max);
        let err = (ae - aq).abs().max((be - bq).abs()) / norm;
        if err > worst.0 {
            worst = (err, n);
        }
    }
    worst
}

#[test]
fn closed_form_matches_gauss_quadrature_for_every_n_up_to_2000() {
    const N: usize = 2000;
    let exc = paper();
    let exact = exc.fourier(N).unwrap_or_else(|e| panic!("{e}"));
    // Independent reference: composite 20-point Gauss-Legendre, panels of <= half an
    // oscillation of the highest harmonic; the polynomial evaluated in absolute time.
    let c = dthsim::excitation::spec::PAPER_COEFFICIENTS;
    let f = |t: f64| c.iter().rev().fold(0.0, |acc, &ck| acc * t + ck);
    let quad = fourier_by_quadrature(f, PERIOD_S, &[(0.0, TAU_S)], N, &GaussLegendre::new(20));
    let (worst, n) = worst_normalised_error(&exact, &quad);
    println!("worst normalised error over n <= {N}: {worst:.3e} at n = {n}");
    assert!(worst <= 1e-9, "worst normalised error {worst:e} at n = {n}");
}

#[test]
fn closed_form_is_stable_up_to_n_20000() {
    // Same check up to n = 20000. The reference's cos/sin come from a rotation recurrence whose
    // error grows like n eps ~ 4e-12 (relative to A_max) at n = 20000, so the floor-normalised
    // criterion of 1e-9 still holds wherever the reference is meaningful.
    const N: usize = 20000;
    let exc = paper();
    let exact = exc.fourier(N).unwrap_or_else(|e| panic!("{e}"));
    let quad = fourier_by_quadrature(
        |t| exc.force(t),
        PERIOD_S,
        &[(0.0, TAU_S)],
        N,
        &GaussLegendre::new(20),
    );
    let (worst, n) = worst_normalised_error(&exact, &quad);
    println!(
        "worst normalised error over n <= {N}: {worst:.3e} at n = {n}; A_20000 = {:.6e} N",
        exact.amplitude_n(N)
    );
    assert!(worst <= 1e-9, "worst normalised error {worst:e} at n = {n}");
    // Every coefficient finite and the tail no larger than the jump-dominated envelope
    // 2 (|F(0)| + |F(tau)|) / (T n w) (first integration-by-parts term), times 1.01 for the
    // next term (~ F'/(F n w), below 1e-2 at n = 20000).
    let envelope = 2.0 * (22086.49 + 3840.0) / (PERIOD_S * N as f64 * exact.omega_rad_s);
    assert!(exact.a.iter().chain(&exact.b).all(|x| x.is_finite()));
    assert!(
        exact.amplitude_n(N) <= 1.01 * envelope,
        "{} vs {envelope}",
        exact.amplitude_n(N)
    );
}

#[test]
fn synthesis_with_1000_terms_reproduces_the_pulse() {
    const N: usize = 1000;
    let exc = paper();
    let series = exc.fourier(N).unwrap_or_else(|e| panic!("{e}"));
    let peak = impulse_report(&exc, 1)
        .unwrap_or_else(|e| panic!("{e}"))
        .peak_force_n;
    // Midpoint sampling of one period with 2^18 points (0.19 us, ~260 per period of the
    // highest harmonic): the sampled mean square is exact to far better than 1 %.
    let samples = 1usize << 18;
    let dt = PERIOD_S / samples as f64;
    let mut sum_sq = 0.0;
    for i in 0..samples {
        let t = (i as f64 + 0.5) * dt;
        let e = series.eval(t) - exc.force(t);
        sum_sq += e * e;
    }
    let rms = (sum_sq / samples as f64).sqrt();
    // Parseval, from the exact pieces: mean square error = (1/T) int F^2 - a0^2 - sum A_n^2 / 2.
    let pp = exc
        .as_piecewise_polynomial()
        .unwrap_or_else(|| panic!("pieces"));
    let square = dthsim::excitation::PiecewisePolynomial {
        period_s: pp.period_s,
        pieces: pp
            .pieces
            .iter()
            .map(|p| {
                let mut sq = vec![0.0; 2 * p.coeffs.len() - 1];
                for (i, a) in p.coeffs.iter().enumerate() {
                    for (j, b) in p.coeffs.iter().enumerate() {
                        sq[i + j] += a * b;
                    }
                }
                dthsim::excitation::PolyPiece {
                    coeffs: sq,
                    ..p.clone()
                }
            })
            .collect(),
    };
    let tail: f64 = square.integral_n_s() / PERIOD_S
        - series.a0 * series.a0
        - (1..=N)
            .map(|n| 0.5 * series.amplitude_n(n).powi(2))
            .sum::<f64>();
    let rms_parseval = tail.max(0.0).sqrt();
    println!(
        "1000-term synthesis: RMS error over a period {rms:.3} N sampled, {rms_parseval:.3} N by \
         Parseval = {:.4} % of the peak {peak:.1} N",
        100.0 * rms / peak
    );
    assert!(
        rms < 0.01 * peak,
        "RMS error {rms} N >= 1 % of peak {peak} N"
    );
    // The two estimates of the same number agree to the sampling accuracy (~1 %, the jumps at
    // 0 and tau are resolved to one sample of 0.19 us within a Gibbs width of ~25 us).
    assert!((rms - rms_parseval).abs() < 0.05 * rms_parseval);

    // The synthesis as a history of its own (kind = "fourier").
    let synth = build_toml("[excitation]\nkind = \"fourier\"\nharmonics = 1000\n")
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(synth.as_piecewise_polynomial().is_none());
    assert_eq!(synth.force(1e-4), series.eval(1e-4));
    assert!((synth.mean_force_n().unwrap_or(f64::NAN) - series.a0).abs() < 1e-12);
    assert_eq!(synth.pulse_duration_s(), TAU_S);
    let r = impulse_report(&synth, 10).unwrap_or_else(|e| panic!("{e}"));
    assert!((r.series.amplitude_n(1) - series.amplitude_n(1)).abs() < 1e-12);
    // The synthesis peak is within the RMS-level Gibbs error of the pulse's peak.
    assert!(
        (r.peak_force_n - peak).abs() < 0.01 * peak,
        "{} vs {peak}",
        r.peak_force_n
    );
}

#[test]
fn positive_part_only_clips_the_negative_ends() {
    let exc = build_toml("[excitation]\nkind = \"paper\"\npositive_part_only = true\n")
        .unwrap_or_else(|e| panic!("{e}"));
    let full = paper();
    let pp = exc
        .as_piecewise_polynomial()
        .unwrap_or_else(|| panic!("pieces"));
    assert_eq!(pp.pieces.len(), 1);
    let (t0, t1) = (pp.pieces[0].t_start_s, pp.pieces[0].t_end_s);
    println!("positive part on [{:.6} us, {:.6} us]", t0 * 1e6, t1 * 1e6);
    // The cut points are the roots: F there is zero to rounding of the quartic's terms
    // (largest term ~1e7 N at tau, so ~1e-8 N).
    assert!(full.force(t0).abs() < 1e-7 && pp.pieces[0].eval_local(t1 - t0).abs() < 1e-7);
    assert!((t0 * 1e6 - 1.65).abs() < 0.005 && (t1 * 1e6 - 348.6).abs() < 0.05);
    for i in 0..=1000 {
        let t = TAU_S * i as f64 / 1000.0;
        assert!(exc.force(t) >= 0.0);
        assert!((exc.force(t) - full.force(t).max(0.0)).abs() < 1e-7 * 621.9e3);
    }
    // The clipped lobes are two small triangles-ish: ~0.5 * 22 kN * 1.65 us + 0.5 * 3.8 kN *
    // 1.4 us = 0.021 N s; the exact difference must be positive and of that size.
    let added = exc.impulse_per_period_n_s() - full.impulse_per_period_n_s();
    println!("impulse added by clipping: {added:.6} N s");
    assert!(added > 0.0 && (added - 0.021).abs() < 0.005);
    // Still exact: closed form against quadrature on the new support.
    let exact = exc.fourier(500).unwrap_or_else(|e| panic!("{e}"));
    let quad = fourier_by_quadrature(
        |t| exc.force(t),
        PERIOD_S,
        &[(t0, t1)],
        500,
        &GaussLegendre::new(20),
    );
    let (worst, n) = worst_normalised_error(&exact, &quad);
    println!("positive part: worst normalised error {worst:.3e} at n = {n}");
    assert!(worst <= 1e-9);
}

#[test]
fn other_histories() {
    // Half-sine: numerical coefficients against the closed form
    // (2A/T) k (1 + e^{i W d}) / (k^2 - W^2), k = pi / d, W = n w (no harmonic at k here:
    // k / w = T / (2 d) = 25.5 is not an integer).
    let (a, d) = (1.0e5, 9.8039e-4);
    let exc = build_toml(&format!(
        "[excitation]\nkind = \"half_sine\"\namplitude_n = {a}\nduration_s = {d}\nperiod_s = 0.05\n"
    ))
    .unwrap_or_else(|e| panic!("{e}"));
    let s = exc.fourier(200).unwrap_or_else(|e| panic!("{e}"));
    let k = std::f64::consts::PI / d;
    let scale = 2.0 * a / PERIOD_S * k;
    for n in 1..=200 {
        let w = n as f64 * s.omega_rad_s;
        let denom = k * k - w * w;
        let want = (
            scale * (1.0 + (w * d).cos()) / denom,
            scale * (w * d).sin() / denom,
        );
        let (an, bn) = s.coefficient(n).unwrap_or_default();
        // Quadrature exact to rounding; the closed form loses ~k^2/|k^2 - W^2| ulps near k.
        let tol = 1e-12 * a * (k * k / denom.abs()).max(1.0);
        assert!(
            (an - want.0).abs() < tol && (bn - want.1).abs() < tol,
            "n = {n}"
        );
    }
    assert!((exc.impulse_per_period_n_s() - 2.0 * a * d / std::f64::consts::PI).abs() < 1e-12);
    let r = impulse_report(&exc, 5).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((r.peak_force_n, r.peak_time_s), (a, 0.5 * d));

    // Rectangular, one-shot: zero after, no Fourier series.
    let rect =
        build_toml("[excitation]\nkind = \"rectangular\"\namplitude_n = 50.0\nduration_s = 2e-3\n")
            .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((rect.force(1e-3), rect.force(3e-3)), (50.0, 0.0));
    assert_eq!(rect.period_s(), None);
    assert!(matches!(
        rect.fourier(3),
        Err(ExcitationError::NotPeriodic { .. })
    ));
    assert!((rect.impulse_per_period_n_s() - 0.1).abs() < 1e-15);

    // Piecewise polynomial with two pieces and a gap.
    let pw = build_toml(
        "[excitation]\nkind = \"piecewise_polynomial\"\nperiod_s = 0.01\n\
         [[excitation.pieces]]\nt_start_s = 0.0\nt_end_s = 1e-3\ncoefficients = [0.0, 1e6]\n\
         [[excitation.pieces]]\nt_start_s = 2e-3\nt_end_s = 3e-3\ncoefficients = [1000.0, -1e6]\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!((pw.force(0.5e-3) - 500.0).abs() < 1e-9 && pw.force(1.5e-3) == 0.0);
    assert!((pw.force(2.5e-3) - 500.0).abs() < 1e-9);
    assert!((pw.impulse_per_period_n_s() - 1.0).abs() < 1e-12);
    assert_eq!(pw.pulse_duration_s(), 3e-3);
}

#[test]
fn tabulated_csv_periodic() {
    let exc = build_toml(
        "[excitation]\nkind = \"csv\"\npath = \"triangle_periodic.csv\"\nperiodic = true\nperiod_s = 0.05\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    println!("{}", exc.describe());
    assert!((exc.force(0.5e-4) - 5.0e4).abs() < 1e-6);
    assert!((exc.force(PERIOD_S + 2.0e-4) - 5.0e4).abs() < 1e-6);
    // Triangle area 0.5 * 1e5 N * 3e-4 s = 15 N s.
    assert!((exc.impulse_per_period_n_s() - 15.0).abs() < 1e-12);
    let exact = exc.fourier(300).unwrap_or_else(|e| panic!("{e}"));
    let quad = fourier_by_quadrature(
        |t| exc.force(t),
        PERIOD_S,
        &[(0.0, 1e-4), (1e-4, 3e-4)],
        300,
        &GaussLegendre::new(20),
    );
    let (worst, n) = worst_normalised_error(&exact, &quad);
    println!("CSV triangle: worst normalised error {worst:.3e} at n = {n}");
    assert!(worst <= 1e-9);
    let r = impulse_report(&exc, 3).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((r.peak_force_n, r.peak_time_s), (1.0e5, 1.0e-4));

    // One-shot (default) table: zero after the last row.
    let once = build_toml("[excitation]\nkind = \"csv\"\npath = \"triangle_periodic.csv\"\n")
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(once.period_s(), None);
    assert_eq!(once.force(PERIOD_S + 0.5e-4), 0.0);
}

#[test]
fn report_files() {
    let exc = paper();
    let report = impulse_report(&exc, 1000).unwrap_or_else(|e| panic!("{e}"));
    let dir = common::temp_dir("exc-test");
    let csv = dir.join("spectrum.csv");
    write_spectrum_csv(&report.series, &csv).unwrap_or_else(|e| panic!("{e}"));
    let text = std::fs::read_to_string(&csv).unwrap_or_else(|e| panic!("{e}"));
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1 + 1 + 1000);
    assert!(lines[0].starts_with("n,frequency_hz,a_n_newton,b_n_newton,amplitude_newton,phase_deg"));
    let row1: Vec<f64> = lines[2]
        .split(',')
        .map(|c| c.parse().unwrap_or(f64::NAN))
        .collect();
    assert_eq!(row1[0], 1.0);
    assert!((row1[4] - report.series.amplitude_n(1)).abs() < 1e-9);
    // the phase in degrees, as the screen shows it
    let h1 = report
        .harmonic(1)
        .unwrap_or_else(|| panic!("no harmonic 1"));
    assert_eq!(row1[5], h1.phase_rad.to_degrees());
    let svg = dir.join("pulse.svg");
    write_pulse_plot(&exc, 1000, &svg).unwrap_or_else(|e| panic!("{e}"));
    let text = std::fs::read_to_string(&svg).unwrap_or_else(|e| panic!("{e}"));
    assert!(text.contains("<svg") && text.contains("time t (ms)") && text.contains("N = 1000"));
    // Writing into a missing directory is a clear error naming the path.
    let bad = dir.join("missing/spectrum.csv");
    let msg = write_spectrum_csv(&report.series, &bad)
        .err()
        .map(|e| e.to_string());
    assert!(msg.is_some_and(|m| m.contains("missing/spectrum.csv")));
    // For looking at the figure: DTHSIM_PLOT_DIR=/some/dir keeps copies there.
    if let Ok(keep) = std::env::var("DTHSIM_PLOT_DIR") {
        let keep = Path::new(&keep);
        write_pulse_plot(&exc, 1000, &keep.join("paper_pulse_1000.svg"))
            .unwrap_or_else(|e| panic!("{e}"));
        write_pulse_plot(&exc, 50, &keep.join("paper_pulse_50.svg"))
            .unwrap_or_else(|e| panic!("{e}"));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn errors_name_file_row_or_key() {
    let scenario = data_dir().join("scenario.toml");
    let scenario = scenario.display();
    let csv = |name: &str| data_dir().join(name).display().to_string();
    let cases: Vec<(String, String)> = vec![
        (
            "[excitation]\nkind = \"csv\"\npath = \"non_numeric.csv\"\n".into(),
            format!("{}: row 3: column 2 (force_n) = \"abc\": must be a finite number", csv("non_numeric.csv")),
        ),
        (
            "[excitation]\nkind = \"csv\"\npath = \"decreasing_time.csv\"\n".into(),
            format!(
                "{}: row 3: time_s = 0.0001: times must be strictly increasing (previous row has 0.0002)",
                csv("decreasing_time.csv")
            ),
        ),
        (
            "[excitation]\nkind = \"csv\"\npath = \"repeated_time.csv\"\n".into(),
            format!(
                "{}: row 3: time_s = 0.0001: times must be strictly increasing (previous row has 0.0001)",
                csv("repeated_time.csv")
            ),
        ),
        (
            "[excitation]\nkind = \"csv\"\npath = \"one_row.csv\"\n".into(),
            format!(
                "{}: 1 data row(s): a tabulated force history needs at least 2 rows (time_s, force_n)",
                csv("one_row.csv")
            ),
        ),
        (
            "[excitation]\nkind = \"paper\"\ntau_s = 0.05\n".into(),
            format!("{scenario}: excitation.tau_s = 0.05: must be > 0 and < period_s = 0.05"),
        ),
        (
            "[excitation]\nkind = \"paper\"\ntau_s = 0.06\n".into(),
            format!("{scenario}: excitation.tau_s = 0.06: must be > 0 and < period_s = 0.05"),
        ),
        (
            "[excitation]\nkind = \"paper\"\nperiod_s = 0.0\n".into(),
            format!("{scenario}: excitation.period_s = 0: must be finite and > 0"),
        ),
        (
            "[excitation]\nkind = \"paper\"\nperiod_s = -0.05\n".into(),
            format!("{scenario}: excitation.period_s = -0.05: must be finite and > 0"),
        ),
        (
            "[excitation]\nkind = \"paper\"\ncoefficients = [1.0, nan, 2.0]\n".into(),
            format!("{scenario}: excitation.coefficients[1] = NaN: must be finite"),
        ),
        (
            "[excitation]\nkind = \"piecewise_polynomial\"\n[[excitation.pieces]]\nt_start_s = 0.0\n\
             t_end_s = 1e-3\ncoefficients = [inf]\n"
                .into(),
            format!("{scenario}: excitation.pieces[0].coefficients[0] = inf: must be finite"),
        ),
        (
            "[excitation]\nkind = \"fourier\"\nharmonics = 10\n[excitation.of]\nkind = \"paper\"\ntau_s = -1.0\n"
                .into(),
            format!("{scenario}: excitation.of.tau_s = -1: must be > 0 and < period_s = 0.05"),
        ),
        (
            "[excitation]\nkind = \"half_sine\"\namplitude_n = 1.0\nduration_s = 0.1\nperiod_s = 0.05\n".into(),
            format!("{scenario}: excitation.period_s = 0.05: must be finite, > 0 and >= the end of the pulse (0.1 s)"),
        ),
    ];
    for (toml_text, want) in cases {
        let got = error_message(&toml_text);
        println!("{got}");
        assert_eq!(got, want);
        assert!(!got.contains('\n'));
    }
    // A missing CSV names the scenario file, the key and the resolved path.
    let got = error_message("[excitation]\nkind = \"csv\"\npath = \"no_such.csv\"\n");
    println!("{got}");
    assert!(
        got.starts_with(&format!("{scenario}: excitation.path = ")) && got.contains("no_such.csv")
    );
    // Unknown keys are rejected at the serde boundary.
    let err = toml::from_str::<Scenario>("[excitation]\nkind = \"paper\"\ntau = 1.0\n").err();
    let msg = err.map(|e| e.to_string()).unwrap_or_default();
    assert!(msg.contains("tau"), "{msg}");
}
