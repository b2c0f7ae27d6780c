//! Rainflow counting per ASTM E1049-85 (reapproved 2011), §5.4.4 "Rainflow Counting", with the
//! residue counted as half cycles.
//!
//! 1. Reduce the history to its reversals (peaks and valleys); the first and last points are
//!    kept as reversals, repeated equal values are one point.
//! 2. Read reversals one by one onto a stack. While the stack holds three or more points, let
//!    `X` be the range of the two most recent and `Y` of the two before (`|s[-1] - s[-2]|`,
//!    `|s[-2] - s[-3]|`). If `X < Y`, read the next point. If `Y` contains the starting point
//!    (the stack holds exactly three points), count `Y` as one half cycle and discard its first
//!    point. Otherwise count `Y` as one cycle and discard its two points.
//! 3. At the end, count each range of the residue as one half cycle.
//!
//! Worked example of the standard (its Fig. 6: -2, 1, -3, 5, -1, 3, -4, 4, -2): ranges
//! 3 (1/2), 4 (1 1/2), 6 (1/2), 8 (1), 9 (1/2) (tested in `tests/fatigue.rs`).

/// One counted cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cycle {
    /// Range `|s_a - s_b|` (pascals for stress histories).
    pub range: f64,
    /// Mean `(s_a + s_b) / 2`.
    pub mean: f64,
    /// 1 for a full cycle, 0.5 for a half cycle.
    pub count: f64,
    /// Sample index of the first reversal of the range.
    pub start: usize,
    /// Sample index of the second reversal of the range.
    pub end: usize,
}

/// The reversals `(index, value)` of `signal`: the first and last points and every point where
/// the slope changes sign (a plateau counts once, at its first sample). Non-finite values are
/// not allowed (the caller checks; they are skipped here so nothing panics).
pub fn reversals(signal: &[f64]) -> Vec<(usize, f64)> {
    let mut out = Vec::new();
    let mut it = signal
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, v)| v.is_finite());
    let Some(first) = it.next() else {
        return out;
    };
    out.push(first);
    let mut last = first; // the latest distinct point
    let mut slope = 0.0f64; // sign of the latest non-zero step
    for (i, v) in it {
        if v == last.1 {
            continue;
        }
        let d = v - last.1;
        if slope * d < 0.0 {
            out.push(last);
        }
        slope = d;
        last = (i, v);
    }
    // a history that is one value throughout is a single point: no ranges
    if last.0 != first.0 {
        out.push(last);
    }
    out
}

/// Rainflow cycles of `signal` in the order the three-point rule counts them (full cycles when
/// closed, the residue's half cycles last).
pub fn rainflow(signal: &[f64]) -> Vec<Cycle> {
    let points = reversals(signal);
    let mut cycles = Vec::with_capacity(points.len());
    let mut stack: Vec<(usize, f64)> = Vec::with_capacity(points.len());
    let mut first = 0; // stack[first..] is live; popping the front is advancing `first`
    let cycle = |a: (usize, f64), b: (usize, f64), count: f64| Cycle {
        range: (a.1 - b.1).abs(),
        mean: 0.5 * (a.1 + b.1),
        count,
        start: a.0,
        end: b.0,
    };
    for p in points {
        stack.push(p);
        while stack.len() - first >= 3 {
            let n = stack.len();
            let x = (stack[n - 1].1 - stack[n - 2].1).abs();
            let y = (stack[n - 2].1 - stack[n - 3].1).abs();
            if x < y {
                break;
            }
            if n - first == 3 {
                cycles.push(cycle(stack[first], stack[first + 1], 0.5));
                first += 1;
            } else {
                cycles.push(cycle(stack[n - 3], stack[n - 2], 1.0));
                let last = stack[n - 1];
                stack.truncate(n - 3);
                stack.push(last);
            }
        }
    }
    for k in first..stack.len().saturating_sub(1) {
        cycles.push(cycle(stack[k], stack[k + 1], 0.5));
    }
    cycles
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reversals_of_plateaus_and_short_signals() {
        assert!(reversals(&[]).is_empty());
        assert_eq!(reversals(&[1.0]), vec![(0, 1.0)]);
        assert_eq!(reversals(&[1.0, 1.0]), vec![(0, 1.0)]);
        assert_eq!(reversals(&[0.0, 2.0]), vec![(0, 0.0), (1, 2.0)]);
        assert_eq!(
            reversals(&[0.0, 1.0, 2.0, 2.0, 1.0, 3.0]),
            vec![(0, 0.0), (2, 2.0), (4, 1.0), (5, 3.0)]
        );
        assert!(rainflow(&[5.0; 4]).is_empty());
    }
}
