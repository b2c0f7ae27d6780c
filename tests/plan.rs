//! Energy consistency (issue 18, part 1) and `dthsim plan`.
//!
//! Run with `cargo test --release --test plan -- --nocapture` to see the measured figures.

mod common;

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

// ---------------------------------------------------------------------------------------------
// dthsim plan

use dthsim::plan::{run_plan, PlanSpec, Verdict};
use dthsim::sweep::{run_sweep, SweepSpec};

fn plans_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join("plans")
}

/// The example plan with fewer rod counts and a coarser f0 grid (test time), as a spec.
fn example_plan(counts: &str, step: &str) -> PlanSpec {
    let file = plans_dir().join("paper-pipe-6m-rods.toml");
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace("counts = [1, 33]", &format!("counts = {counts}"))
        .replace("f0_step_hz = 0.25", &format!("f0_step_hz = {step}"));
    PlanSpec::from_toml(&text, &file).unwrap()
}

/// A sweep spec next to the plans (so `scenario` resolves the same way) over `lengths`.
fn sweep_for(method: &str, scenario: &str, harmonics: usize, lengths: &[f64]) -> SweepSpec {
    let text = format!(
        "name = \"t\"\nscenario = \"{scenario}\"\nmethod = \"{method}\"\nharmonics = {harmonics}\ndepth_fraction = 0.3\nstring_points = 16\noutput = \"out/t.csv\"\n[lengths]\nvalues_m = [{}]\n[frequencies]\nvalues_hz = [20.0]\n",
        lengths
            .iter()
            .map(|l| format!("{l:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    SweepSpec::from_toml(&text, &plans_dir().join("t.toml")).unwrap()
}

fn assert_rows_equal_sweep(plan: &dthsim::plan::PlanTable, sweep: &dthsim::sweep::SweepTable) {
    for (col, get) in [
        (
            "ptp_stress_pa",
            (|r: &dthsim::plan::PlanRow| r.steady.ptp_stress_pa) as fn(&_) -> f64,
        ),
        ("string_ptp_stress_pa", |r| r.steady.string_ptp_stress_pa),
        ("string_peak_stress_pa", |r| r.steady.string_peak_stress_pa),
        ("peak_stress_pa", |r| r.steady.peak_stress_pa),
    ] {
        let want = sweep.column(col).unwrap();
        assert_eq!(want.len(), plan.rows.len());
        for (r, w) in plan.rows.iter().zip(&want) {
            let got = get(r);
            // the same function on the same inputs; 1e-9 allows only the CSV round trip
            assert!(
                (got - w).abs() <= 1e-9 * w.abs(),
                "{col} at {}: {got} vs {w}",
                r.length_m
            );
        }
    }
}

/// The example (pipe + hammer body: FE frequency map) equals `dthsim sweep` with
/// `method = "fe_frequency"` at the same lengths.
#[test]
fn example_plan_steady_values_equal_the_fe_sweep() {
    let spec = example_plan("[20, 23]", "3.0");
    let table = run_plan(&spec).unwrap();
    assert!(!table.closed_form);
    let lengths: Vec<f64> = table.rows.iter().map(|r| r.length_m).collect();
    assert_eq!(lengths, vec![120.91, 126.91, 132.91, 138.91]);
    let sweep = run_sweep(
        &sweep_for("fe_frequency", "../string-with-hammer.toml", 500, &lengths),
        None,
    )
    .unwrap();
    assert_rows_equal_sweep(&table, &sweep);
    for r in &table.rows {
        println!(
            "{} rods {:.2} m: ({}, {}) detuning {:.2} zeta, steady p2p {:.2} MPa, continuum {:.2} MPa, work {:.1} J, reached {:.2} MPa, D/h {:.3e}, {}",
            r.rod_count,
            r.length_m,
            r.n,
            r.i,
            r.detuning_zeta,
            r.steady.string_ptp_stress_pa * 1e-6,
            r.continuum_ptp_pa * 1e-6,
            r.steady_work_per_blow_j,
            r.reached_ptp_pa * 1e-6,
            r.damage_per_hour,
            r.verdict.as_str()
        );
    }
}

/// A uniform string (the paper's, explicit lengths through the first resonance): the closed
/// form, equal to the analytic sweep; at 128.07 m the dominant resonance is (1, 1) within one
/// zeta, the work per blow is `energy_report`'s and exceeds the 311 J blow (energy-limited).
#[test]
fn uniform_plan_equals_the_analytic_sweep_and_flags_the_resonance() {
    let file = plans_dir().join("paper-pipe-6m-rods.toml");
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace("../string-with-hammer.toml", "../paper-l1-128m.toml")
        .replace(
            "counts = [1, 33]",
            "lengths_m = [110.0, 122.07, 128.07, 134.07]",
        )
        .replace("harmonics = 500", "harmonics = 2000")
        .replace("f0_step_hz = 0.25", "f0_step_hz = 0.5");
    let spec = PlanSpec::from_toml(&text, &file).unwrap();
    let table = run_plan(&spec).unwrap();
    assert!(table.closed_form);
    let lengths: Vec<f64> = table.rows.iter().map(|r| r.length_m).collect();
    let sweep = run_sweep(
        &sweep_for("analytic", "../paper-l1-128m.toml", 2000, &lengths),
        None,
    )
    .unwrap();
    assert_rows_equal_sweep(&table, &sweep);
    let r = &table.rows[2];
    assert_eq!((r.n, r.i), (1, 1));
    // 128.07 vs a / (2 f0) = 128.0675 m: detuning 2.0e-5 / zeta = 0.02
    assert!(r.detuning_zeta.abs() < 0.1, "{}", r.detuning_zeta);
    let w = energy_report(&paper_at(128.07, 0.05), None)
        .unwrap()
        .steady_work_per_blow_j;
    assert!((r.steady_work_per_blow_j - w).abs() <= 1e-9 * w);
    assert_eq!(r.verdict, Verdict::EnergyLimited);
    assert!((r.energy_factor - (311.04 / w).sqrt()).abs() < 1e-12);
    // at resonance the from-rest build-up is monotone: the envelope stays below 1
    assert!(r.buildup_factor <= 1.0 && r.buildup_factor > 0.99);
    assert!((r.tau_s - 1.0 / (0.001 * std::f64::consts::TAU * r.mode_frequency_hz)).abs() < 1e-12);
    // the continuum history is the closed form (same model, same samples, same parabolic
    // refinement of the extremes): equal to the rounding of 2000 harmonic terms, ~1e-12
    let d = (r.continuum_ptp_pa - r.steady.string_ptp_stress_pa).abs();
    println!(
        "continuum p2p {} vs map {}: {d:e}",
        r.continuum_ptp_pa, r.steady.string_ptp_stress_pa
    );
    assert!(d <= 1e-9 * r.continuum_ptp_pa);
}

#[test]
fn bad_plans_are_one_line_errors() {
    let file = plans_dir().join("paper-pipe-6m-rods.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    let err = |t: String| PlanSpec::from_toml(&t, &file).unwrap_err().to_string();
    let e = err(text.replace("counts = [1, 33]", "counts = [5, 2]"));
    assert!(e.contains("rods.counts = [5, 2]"), "{e}");
    let i = text.find("[sn]").unwrap();
    let e = err(text[..i].to_string());
    assert!(e.contains("sn"), "{e}");
    let e = err(text.replace("f0_nominal_hz = 20.0", "f0_nominal_hz = 30.0"));
    assert!(e.contains("hammer.f0_nominal_hz = 30"), "{e}");
    let e = err(text.replace("f0_step_hz = 0.25", "f0_step_hz = 1e-9"));
    assert!(e.contains("f0_step_hz"), "{e}");
    let e = err(text.replace("counts = [1, 33]", "counts = [1, 100000000]"));
    assert!(e.contains("at most 10000"), "{e}");
    assert!(!e.contains('\n'));
}

/// The command: a small plan writes its CSV, SVG and summary; a bad plan is one line on
/// standard error with exit code 2 and writes nothing.
#[test]
fn plan_command_writes_outputs_and_refuses_bad_input() {
    let dir = common::scratch_root().join(format!("dthsim-plan-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(plans_dir().join("paper-pipe-6m-rods.toml"))
        .unwrap()
        .replace("counts = [1, 33]", "counts = [21, 22]")
        .replace("f0_step_hz = 0.25", "f0_step_hz = 2.0")
        .replace(
            "\"../string-with-hammer.toml\"",
            &format!(
                "{:?}",
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("scenarios/string-with-hammer.toml")
                    .display()
                    .to_string()
            ),
        );
    let plan = dir.join("p.toml");
    std::fs::write(&plan, &text).unwrap();
    let out = dir.join("out");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_dthsim"))
        .args([
            "plan",
            plan.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("unlimited energy source at resonance"));
    let csv = std::fs::read_to_string(out.join("plan.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
    assert!(csv.starts_with("rod_count,length_m,f0_hz,n,i,"));
    assert!(out.join("plan.svg").exists() && out.join("summary.md").exists());

    std::fs::write(
        &plan,
        text.replace("rod_length_m = 6.0", "rod_length_m = -6.0"),
    )
    .unwrap();
    let out2 = dir.join("out2");
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_dthsim"))
        .args([
            "plan",
            plan.to_str().unwrap(),
            "--out",
            out2.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("rods.rod_length_m = -6"), "{err}");
    assert!(!out2.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Build-up estimate against the exact transient from rest (modal Duhamel, 400 modes with the
/// static correction, constant viscous zeta) at the depth of the largest steady p2p: the largest
/// p2p over one period reached up to `t_L` (= rod length / ROP, here set to a few time constants).
/// Measured: +9.1 % (resonant, t_L = 3 s), +1.5 % (resonant, 12 s), +1.8 % (detuned by -6 zeta,
/// 3 s, where both show the beat overshoot above the steady value). The estimate is not a proven
/// bound (the non-resonant modes are taken as settled); the assertion guards the measured
/// property that it errs on the safe side here: estimate >= exact within the 0.1 % by which the
/// viscous (transient) and hysteretic (plan) damping models differ near resonance.
#[test]
fn buildup_estimate_against_the_exact_transient() {
    use dthsim::analytic::Transient;
    let file = plans_dir().join("paper-pipe-6m-rods.toml");
    for (lengths, rop, label) in [
        ("[128.07]", 6.0 / 3.0 * 3600.0, "resonant, t_L = 3 s"),
        ("[128.07]", 6.0 / 12.0 * 3600.0, "resonant, t_L = 12 s"),
        ("[127.3]", 6.0 / 3.0 * 3600.0, "detuned, t_L = 3 s"),
    ] {
        let text = std::fs::read_to_string(&file)
            .unwrap()
            .replace("../string-with-hammer.toml", "../paper-l1-128m.toml")
            .replace("counts = [1, 33]", &format!("lengths_m = {lengths}"))
            .replace("f0_step_hz = 0.25", "f0_step_hz = 6.0")
            .replace(
                "rate_of_penetration_m_h = 30.0",
                &format!("rate_of_penetration_m_h = {rop}"),
            );
        let spec = PlanSpec::from_toml(&text, &file).unwrap();
        let table = run_plan(&spec).unwrap();
        let r = &table.rows[0];
        let mut rod = spec.scenario.string.as_uniform().unwrap();
        rod.length_m = r.length_m;
        let pp = spec.scenario.excitation.as_piecewise_polynomial().unwrap();
        let tr = Transient::new(&rod, pp, &ModalDamping::Constant(0.001), 400).unwrap();
        let per = 512;
        let t_l = r.time_at_length_s;
        let periods = (t_l / 0.05).round() as usize;
        let times: Vec<f64> = (0..periods * per)
            .map(|j| j as f64 * 0.05 / per as f64)
            .collect();
        let s = tr.sample(r.steady.string_ptp_depth_m, &times).unwrap();
        let best = s
            .stress_pa
            .chunks(per)
            .map(|c| {
                let (lo, hi) = c
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                        (a.min(v), b.max(v))
                    });
                hi - lo
            })
            .fold(0.0, f64::max);
        println!(
            "{label}: ({}, {}) detuning {:.2} zeta, tau {:.2} s, steady p2p {:.1} MPa, estimate {:.1} MPa, exact transient {:.1} MPa ({:+.1} %)",
            r.n,
            r.i,
            r.detuning_zeta,
            r.tau_s,
            r.steady.string_ptp_stress_pa * 1e-6,
            r.reached_ptp_pa * 1e-6,
            best * 1e-6,
            100.0 * (r.reached_ptp_pa / best - 1.0)
        );
        assert!(r.reached_ptp_pa >= best * (1.0 - 1e-3), "{label}");
        assert!(best <= r.steady.string_ptp_stress_pa * 1.5);
    }
}

/// Shards: the rows of `K/N` in `K` order are exactly the single run's (same CSV text).
#[test]
fn shards_join_to_the_single_run() {
    let spec = example_plan("[1, 5]", "6.0");
    let whole = dthsim::plan::output::to_csv(&spec, &run_plan(&spec).unwrap());
    let mut joined = String::new();
    for k in 1..=3 {
        let shard = dthsim::sweep::Shard::parse(&format!("{k}/3")).unwrap();
        let part = dthsim::plan::output::to_csv(
            &spec,
            &dthsim::plan::run_plan_shard(&spec, Some(shard)).unwrap(),
        );
        let mut lines = part.lines();
        let header = lines.next().unwrap();
        if k == 1 {
            joined.push_str(header);
            joined.push('\n');
        }
        for l in lines {
            joined.push_str(l);
            joined.push('\n');
        }
    }
    assert_eq!(joined, whole);
}

/// Plan = run: the time-domain figures of a `[time_domain]` row equal the case layer's run
/// (`dthsim::run`, the in-memory twin of `dthsim run`) of the same case, the plan's scenario at
/// that length (`dthsim::plan::time_domain::scenario_at`), for the time at the length.
///
/// Compared: the largest |stress| and the peak-to-peak (largest minus smallest sample) at the
/// plan's probe and the largest of both over the 16 string points, from the run's full
/// histories against the plan's streamed extremes. Tolerance: none (exact equality). Both
/// integrate the same case with the same step, formulation and sample cadence (`dthsim run`'s:
/// the scenario's rate and its field-snapshot steps), so the samples are the same floating-point
/// numbers, and a maximum or minimum of the same numbers is exact in any order.
/// Also printed: the build-up estimate (single mode from rest) against the run.
#[test]
fn plan_time_domain_figures_equal_the_case_run() {
    // 21 rods (126.91 m, next to the paper's 128.07 m resonance); 1 s at the length
    // (ROP = 6 m/s) keeps the test short.
    let file = plans_dir().join("paper-pipe-6m-rods.toml");
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace("counts = [1, 33]", "counts = [20, 21]")
        .replace("f0_step_hz = 0.25", "f0_step_hz = 6.0")
        .replace(
            "rate_of_penetration_m_h = 30.0",
            "rate_of_penetration_m_h = 21600.0",
        )
        + "\n[time_domain]\nrod_counts = [21]\n";
    let spec = PlanSpec::from_toml(&text, &file).unwrap();
    let table = run_plan(&spec).unwrap();
    assert!(table.rows[0].run.is_none(), "20 rods were not asked for");
    let row = &table.rows[1];
    let x = row.run.expect("21 rods integrated in time");
    assert_eq!(x.duration_s, 1.0);

    let s = dthsim::plan::time_domain::scenario_at(&spec, row.length_m).unwrap();
    let r = dthsim::run(
        &s,
        &dthsim::Options {
            duration_s: Some(x.duration_s),
            ..Default::default()
        },
    )
    .unwrap();
    let ptp = |i: usize| {
        let h = &r.stress_pa[i];
        h.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v))
            - h.iter().fold(f64::INFINITY, |m, &v| m.min(v))
    };
    let probe = r.probe_index("probe").unwrap();
    assert_eq!(r.probe_depth_m[probe], spec.depth_fraction * row.length_m);
    let points: Vec<usize> = (1..=spec.string_points)
        .map(|j| r.probe_index(&format!("s{j}")).unwrap())
        .collect();
    let string_peak = points
        .iter()
        .map(|&i| r.peak_abs_stress_pa(i))
        .fold(0.0, f64::max);
    let string_ptp = points.iter().map(|&i| ptp(i)).fold(0.0, f64::max);
    println!(
        "21 rods, {:.2} m, 1 s: run string p2p {:.3} MPa (plan {:.3}), string peak {:.3} MPa (plan {:.3}), probe p2p {:.3} MPa; build-up estimate: reached p2p {:.3} MPa, peak {:.3} MPa; steady p2p {:.3} MPa; {} steps",
        row.length_m,
        string_ptp * 1e-6,
        x.string_ptp_pa * 1e-6,
        string_peak * 1e-6,
        x.string_peak_pa * 1e-6,
        ptp(probe) * 1e-6,
        row.reached_ptp_pa * 1e-6,
        row.reached_peak_pa * 1e-6,
        row.steady.string_ptp_stress_pa * 1e-6,
        x.steps
    );
    assert_eq!(x.steps, r.stats.steps);
    assert_eq!(x.probe_peak_pa, r.peak_abs_stress_pa(probe));
    assert_eq!(x.probe_ptp_pa, ptp(probe));
    assert_eq!(x.string_peak_pa, string_peak);
    assert_eq!(x.string_ptp_pa, string_ptp);
    assert!(
        x.string_ptp_pa > 1e7,
        "a real response: {}",
        x.string_ptp_pa
    );
}

/// `[time_domain]`: a rod count outside the plan is refused with the key and value.
#[test]
fn time_domain_rod_count_outside_the_plan_is_refused() {
    let file = plans_dir().join("paper-pipe-6m-rods.toml");
    let text = std::fs::read_to_string(&file).unwrap() + "\n[time_domain]\nrod_counts = [34]\n";
    let e = PlanSpec::from_toml(&text, &file).err().unwrap().to_string();
    assert!(
        e.contains("time_domain.rod_counts[0] = 34") && e.contains("paper-pipe-6m-rods.toml"),
        "{e}"
    );
}

/// `dthsim plan-merge` writes the single run's outputs: the parts of `dthsim plan --shard K/3`
/// merge into `plan.csv` byte for byte, and `plan.svg` and `summary.md` drawn from the merged
/// rows equal the single run's; the only summary line that differs is the one naming the
/// output files (their folder; there is no timing line). A `[time_domain]` row is included so
/// its `run_*` columns take the way through the CSV too. Also in memory: the table parsed back
/// from `to_csv` writes the same CSV and the same summary.
#[test]
fn plan_merge_writes_the_single_runs_summary_and_plot() {
    use std::process::Command;
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = common::scratch_root().join(format!("dthsim-plan-merge-out-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(plans_dir().join("paper-pipe-6m-rods.toml"))
        .unwrap()
        .replace("counts = [1, 33]", "counts = [1, 5]")
        .replace("f0_step_hz = 0.25", "f0_step_hz = 6.0")
        .replace(
            "rate_of_penetration_m_h = 30.0",
            "rate_of_penetration_m_h = 216000.0",
        )
        .replace(
            "\"../string-with-hammer.toml\"",
            &format!(
                "{:?}",
                root.join("scenarios/string-with-hammer.toml")
                    .display()
                    .to_string()
            ),
        )
        + "\n[time_domain]\nrod_counts = [2]\n";
    let plan = dir.join("p.toml");
    std::fs::write(&plan, &text).unwrap();
    let bin = env!("CARGO_BIN_EXE_dthsim");
    let run = |args: &[&str]| {
        let o = Command::new(bin).args(args).output().unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let (p, whole, parts) = (plan.to_str().unwrap(), dir.join("whole"), dir.join("parts"));
    run(&["plan", p, "--out", whole.to_str().unwrap()]);
    for k in 1..=3 {
        run(&[
            "plan",
            p,
            "--out",
            parts.to_str().unwrap(),
            "--shard",
            &format!("{k}/3"),
        ]);
    }
    assert!(!parts.join("summary.md").exists() && !parts.join("plan.svg").exists());
    let printed = run(&[
        "plan-merge",
        p,
        "--shards",
        "3",
        "--out",
        parts.to_str().unwrap(),
    ]);
    let read = |d: &std::path::Path, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    let csv = read(&whole, "plan.csv");
    assert!(
        csv.lines().nth(2).unwrap().split(',').nth(33) != Some(""),
        "the time-domain row"
    );
    assert_eq!(read(&parts, "plan.csv"), csv);
    assert_eq!(read(&parts, "plan.svg"), read(&whole, "plan.svg"));
    let (a, b) = (read(&whole, "summary.md"), read(&parts, "summary.md"));
    assert!(printed.ends_with(&b), "plan-merge prints the summary");
    let (wd, pd) = (whole.display().to_string(), parts.display().to_string());
    let differing: Vec<(&str, &str)> = a.lines().zip(b.lines()).filter(|(x, y)| x != y).collect();
    assert_eq!(a.lines().count(), b.lines().count());
    assert_eq!(differing.len(), 1, "{differing:?}");
    assert!(differing[0].0.starts_with("Files: ") && differing[0].0.contains(&wd));
    assert_eq!(differing[0].0.replace(&wd, &pd), differing[0].1);
    assert!(
        a.contains("## Stays integrated in time"),
        "the time-domain table"
    );

    let spec = PlanSpec::load(&plan).unwrap();
    let table = run_plan(&spec).unwrap();
    let text = dthsim::plan::output::to_csv(&spec, &table);
    assert_eq!(text, csv);
    let parsed = dthsim::plan::merge::table_from_csv(&spec, &plan, &text).unwrap();
    assert_eq!(dthsim::plan::output::to_csv(&spec, &parsed), text);
    let (c, s) = (Path::new("plan.csv"), Path::new("plan.svg"));
    assert_eq!(
        dthsim::plan::output::summary(&spec, &parsed, c, s),
        dthsim::plan::output::summary(&spec, &table, c, s)
    );
    // a bad verdict is named with its file, line and column
    let col = dthsim::plan::output::COLUMNS
        .iter()
        .position(|c| *c == "verdict")
        .unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut f: Vec<String> = lines[2].split(',').map(String::from).collect();
    f[col] = "fine".into();
    lines[2] = f.join(",");
    let e = dthsim::plan::merge::table_from_csv(&spec, &plan, &(lines.join("\n") + "\n"))
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("p.toml") && e.contains("line 3, verdict") && e.contains("fine"),
        "{e}"
    );
}
