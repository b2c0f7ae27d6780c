//! The exact extremes of a real periodic series (issue 17 item 3), used by the analytic and
//! `fe_frequency` maps for every peak and peak-to-peak value they report.
//!
//! The series `x(theta) = mean + sum_{n=1}^{N} Re(g_n e^{i n theta})`, `theta = w t`, is known
//! on the `S` equally spaced phases `theta_j = 2 pi j / S` (from the FFT, [`super::fft`]).
//! Every sampled local maximum `x_{j-1} <= x_j >= x_{j+1}` brackets a local maximum of the
//! series in `(theta_{j-1}, theta_{j+1})`. The parabola through the three samples rises
//! `curv / 8` above `x_j` (`curv = 2 x_j - x_{j-1} - x_{j+1}`); a sampled local maximum is
//! refined if `x_j + curv / 2` (four times that rise) reaches the largest sample, at most
//! [`MAX_CANDIDATES`] of them (the highest reaches). On its bracket the maximum is the root of
//! `x'(theta) = -sum n Im(g_n e^{i n theta})`, found by Newton's method with
//! `x'' = -sum n^2 Re(g_n e^{i n theta})` from the parabola's vertex (converged when the step
//! is below 1e-4 of the bracket; the value is then the vertex of Newton's quadratic model,
//! exact to < 1e-10 of the series' scale),
//! falling back to Newton safeguarded by bisection where `x'` changes sign from `+` to `-`.
//! The largest value found is the maximum; the minimum is the maximum of `-x`.
//!
//! Each evaluation costs `O(N)` (powers of `e^{i theta}` by repeated multiplication, relative
//! rounding `<= N eps`); a candidate typically takes two. Not a proof: a maximum of the
//! series between two samples neither of which is a sampled local maximum near the top (a
//! feature narrower than the sample spacing, which at `S > 2 N` needs the highest harmonics to
//! dominate) is not searched. Tests `analytic_extrema_are_exact` and
//! `fe_frequency_extrema_are_exact` (`tests/sweep.rs`) check the result against brute-force
//! dense sampling with a derived bound (agreement 1e-12..4e-9 at the paper's lengths).
//!
//! Replaces the parabola through the largest sample and its two neighbours, which overstated
//! the `fe_frequency` peak-to-peak stress by 0.03-0.40 % (issue 17 item 3).

use nalgebra::Complex;

type C64 = Complex<f64>;

/// Largest number of samples refined per extremum.
pub const MAX_CANDIDATES: usize = 16;

/// `(x, dx/dtheta, d2x/dtheta2)` of the series at phase `theta`.
pub fn evaluate_series(mean: f64, g: &[C64], theta: f64) -> (f64, f64, f64) {
    let e = C64::from_polar(1.0, theta);
    let mut p = C64::new(1.0, 0.0);
    let (mut x, mut d1, mut d2) = (mean, 0.0, 0.0);
    for (k, gn) in g.iter().enumerate() {
        let n = (k + 1) as f64;
        p *= e;
        let v = gn * p;
        x += v.re;
        d1 -= n * v.im;
        d2 -= n * n * v.re;
    }
    (x, d1, d2)
}

/// The maximum of `sign * x` on `[a, b]` (with `sign * x` evaluated there), started from
/// `theta0` in `[a, b]`.
fn max_on(mean: f64, g: &[C64], sign: f64, a: f64, b: f64, theta0: f64) -> f64 {
    let f = |t: f64| {
        let (x, d1, d2) = evaluate_series(mean, g, t);
        (sign * x, sign * d1, sign * d2)
    };
    // plain Newton from the start (the parabola's vertex, close to the root): converged when
    // the step is below 1e-4 of the interval; the value is then the Newton model's vertex
    // `v - x'^2 / (2 x'')`, off by at most |x'''| step^3 / 6, which for a series of degree N
    // on an interval of 2 h = 4 pi / S is ~(N 2e-4 h)^3 ||x|| / 6 < 1e-10 ||x|| for S > 2 N
    let mut best = f64::NEG_INFINITY;
    let mut t = theta0;
    for _ in 0..8 {
        let (v, d, dd) = f(t);
        best = best.max(v);
        if dd >= 0.0 {
            break;
        }
        let step = -d / dd;
        if !(t + step > a && t + step < b) {
            break;
        }
        if step.abs() <= 1e-4 * (b - a) {
            return best.max(v + 0.5 * d * step);
        }
        t += step;
    }
    // safeguarded: Newton inside the bracket where x' changes sign, else the larger end
    let (fa, da, _) = f(a);
    let (fb, db, _) = f(b);
    let (f0, mut d, mut dd) = f(theta0);
    best = best.max(fa).max(fb).max(f0);
    if !(da > 0.0 && db < 0.0) {
        // no interior maximum bracketed: the larger end value (or the start)
        return best;
    }
    let (mut lo, mut hi) = (a, b); // d(lo) > 0 > d(hi)
    let mut t = theta0;
    for _ in 0..60 {
        if d > 0.0 {
            lo = t;
        } else {
            hi = t;
        }
        let newton = t - d / dd;
        let next = if dd < 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        let step = (next - t).abs();
        t = next;
        let (v, d1, d2) = f(t);
        best = best.max(v);
        d = d1;
        dd = d2;
        if step <= 4.0 * f64::EPSILON * t.abs().max(1.0) || hi - lo <= f64::EPSILON * 8.0 {
            break;
        }
    }
    best
}

/// `(min, max)` of the series `mean + sum Re(g_n e^{i n theta})` given its `s` samples
/// `sample(j) = x(2 pi j / s)` (see the module docs).
pub fn exact_extremes(mean: f64, g: &[C64], s: usize, sample: impl Fn(usize) -> f64) -> (f64, f64) {
    if s < 3 {
        let (lo, hi) = (0..s)
            .map(&sample)
            .fold((mean, mean), |(a, b), v| (a.min(v), b.max(v)));
        return (lo, hi);
    }
    let h = std::f64::consts::TAU / s as f64;
    let mut out = [0.0; 2];
    // (reach, j): sampled local maxima and how high the series may rise near them
    let mut cand: Vec<(f64, usize)> = Vec::with_capacity(MAX_CANDIDATES);
    for (slot, sign) in [(0usize, -1.0f64), (1, 1.0)] {
        let y = |j: usize| sign * sample(j % s);
        let mut top = f64::NEG_INFINITY;
        cand.clear();
        let (mut prev, mut cur) = (y(s - 1), y(0));
        for j in 0..s {
            let next = y(j + 1);
            top = top.max(cur);
            if cur >= prev && cur >= next && (cur > prev || cur > next) {
                // a parabola through the three samples rises curv / 8 above the middle one
                // at most; admit four times that
                let reach = cur + 0.5 * (2.0 * cur - prev - next);
                if cand.len() < MAX_CANDIDATES {
                    cand.push((reach, j));
                } else if let Some((k, _)) = cand
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| c.0 < reach)
                    .min_by(|p, q| p.1 .0.total_cmp(&q.1 .0))
                {
                    cand[k] = (reach, j);
                }
            }
            prev = cur;
            cur = next;
        }
        if !top.is_finite() {
            out[slot] = sign * top;
            continue;
        }
        let mut best = top;
        for &(reach, j) in &cand {
            if reach < top {
                continue; // cannot rise above the largest sample
            }
            let (y0, y1, y2) = (y(j + s - 1), y(j), y(j + 1));
            let curv = 2.0 * y1 - y0 - y2;
            let shift = if curv > 0.0 {
                (0.5 * (y2 - y0) / curv).clamp(-0.9, 0.9)
            } else {
                0.0
            };
            let tj = j as f64 * h;
            best = best.max(max_on(mean, g, sign, tj - h, tj + h, tj + shift * h));
        }
        out[slot] = sign * best;
    }
    (out[0], out[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `x = cos(3 theta + 0.37)`: exactly 1 and -1, whatever the sampling.
    #[test]
    fn a_single_harmonic_is_exact() {
        let g = vec![
            C64::new(0.0, 0.0),
            C64::new(0.0, 0.0),
            C64::from_polar(1.0, 0.37),
        ];
        let s = 8;
        let (lo, hi) = exact_extremes(0.0, &g, s, |j| {
            (3.0 * std::f64::consts::TAU * j as f64 / s as f64 + 0.37).cos()
        });
        // Newton converges to the rounding of the phase: error <= (4 eps)^2 / 2 * 9, below
        // one ulp; evaluation rounding <= 3 eps
        assert!((hi - 1.0).abs() <= 4.0 * f64::EPSILON, "{hi}");
        assert!((lo + 1.0).abs() <= 4.0 * f64::EPSILON, "{lo}");
    }
}
