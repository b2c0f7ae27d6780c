//! Fatigue: rainflow counting (ASTM E1049-85 §5.4.4), S-N curves and Palmgren-Miner damage.
//! The cross-check against the PyPI `rainflow` package on recorded probe signals is
//! `tools/rainflow_check.py`.

use dthsim::fatigue::{damage_per_hour, miner_damage, rainflow, SnCurve, SnSpec};

/// The worked example of ASTM E1049-85 (Fig. 6, counted in §5.4.4 / X1): ranges 3 (1/2),
/// 4 (1 1/2), 6 (1/2), 8 (1), 9 (1/2).
#[test]
fn astm_e1049_worked_example() {
    let c = rainflow(&[-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0]);
    let mut by_range: Vec<(f64, f64)> = Vec::new();
    for cy in &c {
        match by_range.iter_mut().find(|(r, _)| *r == cy.range) {
            Some((_, n)) => *n += cy.count,
            None => by_range.push((cy.range, cy.count)),
        }
    }
    by_range.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(
        by_range,
        vec![(3.0, 0.5), (4.0, 1.5), (6.0, 0.5), (8.0, 1.0), (9.0, 0.5)]
    );
    // the one full cycle is the range 4 between -1 and 3 (samples 4 and 5)
    let full: Vec<_> = c.iter().filter(|c| c.count == 1.0).collect();
    assert_eq!(full.len(), 1);
    assert_eq!((full[0].range, full[0].mean), (4.0, 1.0));
    assert_eq!((full[0].start, full[0].end), (4, 5));
}

fn curve(endurance: Option<f64>, goodman: Option<f64>) -> SnCurve {
    SnSpec {
        name: "test curve".into(),
        knee_range_pa: 100e6,
        knee_cycles: 1e7,
        slope_m1: 3.0,
        slope_m2: 5.0,
        endurance_limit_pa: endurance,
        goodman_ultimate_strength_pa: goodman,
    }
    .curve()
    .unwrap()
}

/// Constant-amplitude loading: `k` cycles of one range, counted by rainflow, give `D = n / N_f`
/// (the only rounding: the sum of `n` equal terms `1 / N_f`, `<= n eps` relative, and the
/// alternating signal's cycles all have exactly the same range and mean).
#[test]
fn constant_amplitude_damage_is_n_over_nf() {
    for (amp, mean) in [(80e6, 0.0), (150e6, 20e6), (30e6, -5e6)] {
        let k = 1000;
        let signal: Vec<f64> = (0..=2 * k)
            .map(|j| if j % 2 == 0 { mean - amp } else { mean + amp })
            .collect();
        let cycles = rainflow(&signal);
        let n: f64 = cycles.iter().map(|c| c.count).sum();
        // 2k ranges: the first and last are half cycles of the residue, 2k - 2 ranges pair up
        assert_eq!(n, k as f64);
        assert!(cycles
            .iter()
            .all(|c| c.range == 2.0 * amp && c.mean == mean));
        let c = curve(None, None);
        let nf = c.cycles_to_failure(2.0 * amp, mean);
        let d = miner_damage(&cycles, &c);
        assert!(
            (d - n / nf).abs() <= 2.0 * n * f64::EPSILON * (n / nf),
            "{d} vs {}",
            n / nf
        );
        // the two slopes by hand: N = N_k (Δσ_k / Δσ)^m
        let m = if 2.0 * amp >= 100e6 { 3.0 } else { 5.0 };
        let by_hand = 1e7 * (100e6 / (2.0 * amp)).powf(m);
        assert!((nf - by_hand).abs() <= 1e-12 * by_hand);
    }
}

#[test]
fn endurance_limit_goodman_and_per_hour() {
    let c = curve(Some(40e6), None);
    assert_eq!(c.cycles_to_failure(39e6, 0.0), f64::INFINITY);
    assert!(c.cycles_to_failure(41e6, 0.0).is_finite());
    let g = curve(None, Some(800e6));
    // tensile mean raises the range by 1 / (1 - sm / su); compressive mean: no credit
    let base = g.cycles_to_failure(200e6, 0.0);
    let r = g.cycles_to_failure(200e6, 400e6);
    assert!((r - g.cycles_to_failure(400e6, 0.0)).abs() <= 1e-12 * r);
    assert_eq!(g.cycles_to_failure(200e6, -300e6), base);
    assert_eq!(g.cycles_to_failure(200e6, 900e6), 0.0);
    assert_eq!(damage_per_hour(0.5, 1800.0), Some(1.0));
    assert_eq!(damage_per_hour(0.5, 0.0), None);
}

#[test]
fn bad_curves_are_one_line_errors() {
    let mut s = SnSpec {
        name: "x".into(),
        knee_range_pa: -1.0,
        knee_cycles: 1e7,
        slope_m1: 3.0,
        slope_m2: 5.0,
        endurance_limit_pa: None,
        goodman_ultimate_strength_pa: None,
    };
    let e = s.curve().unwrap_err().to_string();
    assert_eq!(
        e,
        "S-N curve `x`: knee_range_pa = -1; allowed: a finite number > 0"
    );
    s.knee_range_pa = 1e8;
    s.slope_m2 = f64::NAN;
    assert!(s.curve().unwrap_err().to_string().contains("slope_m2"));
    s.slope_m2 = 5.0;
    s.name = " ".into();
    assert!(s.curve().is_err());
}

/// Property: rainflow conserves the reversals' ranges in the sense that every reversal range
/// is either counted or paired, so the count-weighted number of ranges is half the reversals
/// minus one (each full cycle consumes two ranges, each half cycle one).
#[test]
fn counts_account_for_every_range() {
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let signal: Vec<f64> = (0..5000).map(|_| next()).collect();
    let revs = dthsim::fatigue::reversals(&signal).len();
    let cycles = rainflow(&signal);
    let ranges: f64 = cycles.iter().map(|c| 2.0 * c.count).sum();
    assert_eq!(ranges, (revs - 1) as f64);
}
