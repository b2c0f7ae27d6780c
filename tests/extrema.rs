//! Per-blow probe extrema exact to the integration step (issue 17 item 1, `/extrema`).
//!
//! For each case two runs of the same scenario and engine: (A) the default probe rate (one
//! sample every ~18 steps) with the extrema tracker on, (B) a sample at *every* step (the
//! reference: its per-period max / min are taken here, from the samples, independently of the
//! tracker). Both integrate the same Newmark recurrence (B jumps one step at a time), so the
//! tracker's values must equal the reference's to the rounding of the recurrence (~1e-12
//! relative); asserted: the 0.05 % of the period's probe p2p (max - min) and 1e-9 of it. The
//! sparse samples of (A) alone miss by more than that in at least one case (shown and
//! asserted, so the test can fail if the tracker fell back to the samples).
//!
//! Cases: the four paper lengths (T = 0.05 s), 97 m and 102.45 m with T = 0.04 s (f0 = 25 Hz),
//! and the two-section string. Duration: 5 blow periods each (0.25 s, 0.2 s at T = 0.04 s), the
//! first five blows of the build-up, where the pulse's reflections already overlap; the
//! every-step reference run is the cost (the file runs in well under 60 s in release).

mod common;

use std::path::PathBuf;

use dthsim::case::{Case, RunSettings};
use dthsim::excitation::jitter::JitteredTrain;
use dthsim::scenario::Scenario;
use dthsim::solver::{verify_extrema_bounds, ExtremaRecord, FieldFrame, Observer, Sample};

/// `verify_extrema_bounds` is process-wide: the two tests run one at a time, so the exactness
/// test runs the tracker as shipped (skipping intervals).
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[derive(Default)]
struct Collect {
    period: Option<f64>,
    extrema: Vec<ExtremaRecord>,
    /// (t, stress per probe) of every sample.
    samples: Vec<(f64, Vec<f64>)>,
}

impl Observer for Collect {
    fn sample(&mut self, s: &Sample) -> dthsim::solver::ObserverResult {
        self.samples.push((s.t_s, s.probe_stress_pa.clone()));
        Ok(())
    }
    fn field(&mut self, _f: &FieldFrame) -> dthsim::solver::ObserverResult {
        Ok(())
    }
    fn extrema_period_s(&self) -> Option<f64> {
        self.period
    }
    fn extrema(&mut self, e: &ExtremaRecord) -> dthsim::solver::ObserverResult {
        self.extrema.push(e.clone());
        Ok(())
    }
}

/// Per-period (max, min) per probe of a sample list.
fn per_period(samples: &[(f64, Vec<f64>)], period: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    for (t, s) in samples {
        let k = (t / period + 1e-9).floor() as usize;
        while out.len() <= k {
            out.push(vec![(f64::NEG_INFINITY, f64::INFINITY); s.len()]);
        }
        for (p, &x) in s.iter().enumerate() {
            out[k][p].0 = out[k][p].0.max(x);
            out[k][p].1 = out[k][p].1.min(x);
        }
    }
    out
}

/// Worst relative deviation of (max, min, p2p) against the reference, over periods and probes,
/// relative to the reference's p2p of that period and probe, or of the period before where that
/// is larger (the run's last "period" is its single final step, whose p2p is 0).
fn worst(a: &[Vec<(f64, f64)>], r: &[Vec<(f64, f64)>]) -> f64 {
    let mut w: f64 = 0.0;
    for (k, (pa, pr)) in a.iter().zip(r).enumerate() {
        for (p, (&(xa, na), &(xr, nr))) in pa.iter().zip(pr).enumerate() {
            let before = k
                .checked_sub(1)
                .map_or(0.0, |j| (r[j][p].0 - r[j][p].1).abs());
            let scale = (xr - nr).abs().max(before).max(1.0);
            w = w
                .max((xa - xr).abs() / scale)
                .max((na - nr).abs() / scale)
                .max(((xa - na) - (xr - nr)).abs() / scale);
        }
    }
    w
}

/// Returns (tracker vs every step, sparse samples vs every step).
fn check(name: &str, text: &str, periods: f64) -> (f64, f64) {
    let dir = common::temp_dir("extrema");
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    let s = Scenario::load(&path).unwrap();
    let case = Case::from_scenario(&s).unwrap();
    let period = case.period_s().expect("periodic excitation");
    let settings = |every: u64| RunSettings {
        duration_s: periods * period,
        sample_every: every,
        field_every: 0,
        dense_from_s: f64::INFINITY,
        field_stride: 1,
    };
    let sparse_every = case.sample_every(None);
    assert!(
        sparse_every > 10,
        "{name}: default probe stride {sparse_every}"
    );
    let mut a = Collect {
        period: Some(period),
        ..Default::default()
    };
    case.simulate(&case.run_spec(&settings(sparse_every)), &mut a, None)
        .unwrap();
    let mut b = Collect::default();
    case.simulate(&case.run_spec(&settings(1)), &mut b, None)
        .unwrap();
    let reference = per_period(&b.samples, period);
    let tracked: Vec<Vec<(f64, f64)>> = a
        .extrema
        .iter()
        .map(|e| {
            e.max_stress_pa
                .iter()
                .zip(&e.min_stress_pa)
                .map(|(&x, &n)| (x, n))
                .collect()
        })
        .collect();
    assert_eq!(tracked.len(), reference.len(), "{name}: periods");
    for (k, e) in a.extrema.iter().enumerate() {
        assert_eq!(e.period, k as u64, "{name}");
        for p in 0..e.max_stress_pa.len() {
            // The times point at the extremum in the reference.
            let at = |t: f64| {
                b.samples
                    .iter()
                    .find(|(ts, _)| (ts - t).abs() < 1e-9)
                    .map(|(_, s)| s[p])
                    .unwrap()
            };
            let scale = (reference[k][p].0 - reference[k][p].1).abs().max(1.0);
            assert!(
                (at(e.t_max_s[p]) - e.max_stress_pa[p]).abs() <= 5e-4 * scale,
                "{name}"
            );
            assert!(
                (at(e.t_min_s[p]) - e.min_stress_pa[p]).abs() <= 5e-4 * scale,
                "{name}"
            );
        }
    }
    let w_tracked = worst(&tracked, &reference);
    let w_sparse = worst(&per_period(&a.samples, period), &reference);
    println!(
        "{name}: tracker vs every step {w_tracked:.3e}, sparse samples vs every step {w_sparse:.3e} (of the period p2p)"
    );
    assert!(w_tracked <= 5e-4, "{name}: {w_tracked:e}");
    // Stronger: the tracker evaluates the same recurrence at the same steps, so it equals the
    // every-step run to the rounding of the two recurrences (~1e-13 of the p2p measured; 1e-9
    // is the relative margin the tracker's bounds carry for that rounding).
    assert!(w_tracked <= 1e-9, "{name}: {w_tracked:e} is not rounding");
    (w_tracked, w_sparse)
}

fn scenario_text(file: &str) -> String {
    std::fs::read_to_string(root().join("scenarios").join(file)).unwrap()
}

/// The 128.07 m scenario at another length and T = 0.04 s.
fn at_25_hz(length: &str) -> String {
    let t = scenario_text("paper-l1-128m.toml");
    let t = t.replace("length_m = 128.07 ", &format!("length_m = {length} "));
    let t = t.replace("period_s = 0.05", "period_s = 0.04");
    assert!(t.contains(&format!("length_m = {length} ")) && t.contains("period_s = 0.04"));
    t
}

#[test]
fn extrema_equal_every_step_sampling() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut cases: Vec<(String, String, f64)> = [
        "paper-l1-128m.toml",
        "paper-l2-85m.toml",
        "paper-l3-64m.toml",
        "paper-l4-60m.toml",
        "two-section-body.toml",
    ]
    .iter()
    .map(|f| (f.to_string(), scenario_text(f), 5.0))
    .collect();
    cases.push(("97m-25hz".into(), at_25_hz("97.0"), 5.0));
    cases.push(("102.45m-25hz".into(), at_25_hz("102.45"), 5.0));
    let mut sparse_max: f64 = 0.0;
    for (name, text, periods) in &cases {
        let (_, sparse) = check(name, text, *periods);
        sparse_max = sparse_max.max(sparse);
    }
    // The sparse samples alone do not meet the target: the tracker is what does.
    assert!(
        sparse_max > 5e-4,
        "sparse samples already within 0.05 %: {sparse_max:e}"
    );
}

/// The bounds are bounds: with `verify_extrema_bounds(true)` every jumped interval is refined
/// and each of its steps compared with the interval's bound, with the per-step bound the
/// refinement skips steps by (exact low part, the high part's bound from the ends' block
/// sums and phasors) and with the Hermite pre-check bound that drops a probe before
/// stepping, on the paper cases and the two-section string: 20 blow periods of L1 (1 s of
/// the 10 s main job, whose amplitudes keep growing after it), 5 of the others.
#[test]
fn interval_bound_holds_at_every_step() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    verify_extrema_bounds(true);
    for (f, periods) in [
        ("paper-l1-128m.toml", 20.0),
        ("paper-l2-85m.toml", 5.0),
        ("paper-l3-64m.toml", 5.0),
        ("paper-l4-60m.toml", 5.0),
        ("two-section-body.toml", 5.0),
    ] {
        let s = Scenario::load(&root().join("scenarios").join(f)).unwrap();
        let case = Case::from_scenario(&s).unwrap();
        let period = case.period_s().expect("periodic excitation");
        let settings = RunSettings {
            duration_s: periods * period,
            sample_every: case.sample_every(None),
            field_every: 0,
            dense_from_s: f64::INFINITY,
            field_stride: 1,
        };
        let mut a = Collect {
            period: Some(period),
            ..Default::default()
        };
        let st = case
            .simulate(&case.run_spec(&settings), &mut a, None)
            .unwrap();
        println!(
            "{f}: {} checks of a probe-step against its interval's, its own and its pre-check bound, {} outside",
            st.extrema_bound_checks, st.extrema_bound_violations
        );
        assert!(
            st.extrema_bound_checks > 1000,
            "{f}: {}",
            st.extrema_bound_checks
        );
        assert_eq!(st.extrema_bound_violations, 0, "{f}");
    }
    verify_extrema_bounds(false);
}

/// `[blow_timing]`: the per-blow records follow the jittered blows, not the grid `k T`. Record
/// `k` starts at blow `k`'s time (the first at 0) and holds the max / min of every step up to
/// the next blow: equal to a run sampled at every step to 1e-9 of the blow's p2p (rounding).
#[test]
fn jittered_blows_delimit_the_extrema() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let text = scenario_text("paper-l4-60m.toml")
        + "\n[blow_timing]\nseed = 7\nblow_time_std_s = 2e-3\nperiod_walk_std_s = 1e-4\namplitude_cv = 0.1\n";
    let dir = common::temp_dir("extrema-jit");
    let path = dir.join("jit.toml");
    std::fs::write(&path, text).unwrap();
    let s = Scenario::load(&path).unwrap();
    let case = Case::from_scenario(&s).unwrap();
    let period = case.period_s().expect("periodic excitation");
    let duration = 6.0 * period;
    let settings = |every: u64| RunSettings {
        duration_s: duration,
        sample_every: every,
        field_every: 0,
        dense_from_s: f64::INFINITY,
        field_stride: 1,
    };
    let mut a = Collect {
        period: Some(period),
        ..Default::default()
    };
    case.simulate(
        &case.run_spec(&settings(case.sample_every(None))),
        &mut a,
        None,
    )
    .unwrap();
    let mut b = Collect::default();
    case.simulate(&case.run_spec(&settings(1)), &mut b, None)
        .unwrap();
    let train = JitteredTrain::new(s.blow_timing.unwrap(), &s.excitation, duration).unwrap();
    let mut starts: Vec<f64> = train.blows().iter().map(|b| b.time_s).collect();
    starts[0] = 0.0;
    let dt = case.run_spec(&settings(1)).dt_s;
    // The jitter moves the blows off the grid by many steps (else the test shows nothing).
    let off = starts[1..]
        .iter()
        .map(|t| (t - (t / period).round() * period).abs())
        .fold(0.0, f64::max);
    assert!(off > 20.0 * dt, "blows within {off} s of the grid");
    let within: Vec<f64> = starts.iter().copied().filter(|&t| t <= duration).collect();
    assert_eq!(a.extrema.len(), within.len(), "one record per blow");
    let mut worst: f64 = 0.0;
    for (k, e) in a.extrema.iter().enumerate() {
        assert_eq!(e.period, k as u64);
        assert_eq!(e.period_start_s, starts[k], "record {k}");
        let end = starts.get(k + 1).copied().unwrap_or(f64::INFINITY);
        let inside: Vec<&Vec<f64>> = b
            .samples
            .iter()
            .filter(|(t, _)| *t >= starts[k] - 1e-9 * dt && *t < end - 1e-9 * dt)
            .map(|(_, v)| v)
            .collect();
        assert!(!inside.is_empty(), "record {k}");
        for p in 0..e.max_stress_pa.len() {
            let x = inside
                .iter()
                .map(|v| v[p])
                .fold(f64::NEG_INFINITY, f64::max);
            let n = inside.iter().map(|v| v[p]).fold(f64::INFINITY, f64::min);
            let scale = (x - n).abs().max(1.0);
            worst = worst
                .max((e.max_stress_pa[p] - x).abs() / scale)
                .max((e.min_stress_pa[p] - n).abs() / scale);
        }
    }
    println!(
        "jittered blows: {} records, largest blow offset from the grid {off:.3e} s, tracker vs every step {worst:.3e} of the blow's p2p",
        a.extrema.len()
    );
    assert!(worst <= 1e-9, "{worst:e}");
}
