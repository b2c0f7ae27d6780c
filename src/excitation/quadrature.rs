//! Gauss-Legendre quadrature and numerical Fourier coefficients (Eq. 23b-d by quadrature):
//!
//! ```text
//! a0  = (1/T) int_0^T F dt,
//! a_n = (2/T) int_0^T F cos(n w t) dt,   b_n = (2/T) int_0^T F sin(n w t) dt,   w = 2 pi / T.
//! ```
//!
//! Used for histories that are not piecewise polynomial (half-sine) and as the independent
//! cross-check of the closed-form coefficients. The integral is split at the history's
//! breakpoints and into panels of at most half an oscillation of `cos(n w t)`, each integrated
//! by an m-point Gauss rule (exact for polynomials of degree `2m - 1`).

use super::series::FourierSeries;

/// Newton iterations for the Legendre roots: quadratic convergence from the asymptotic guess
/// needs about 5; the cap only guards against an endless loop.
const MAX_NEWTON_STEPS: usize = 100;

/// An m-point Gauss-Legendre rule on `[-1, 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussLegendre {
    nodes: Vec<f64>,
    weights: Vec<f64>,
}

impl GaussLegendre {
    /// The `points`-point rule (at least 1), nodes by Newton's method on `P_m`.
    pub fn new(points: usize) -> Self {
        let m = points.max(1);
        let mut nodes = vec![0.0; m];
        let mut weights = vec![0.0; m];
        let mf = m as f64;
        for i in 0..m.div_ceil(2) {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (mf + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..MAX_NEWTON_STEPS {
                let (p, d) = legendre_and_derivative(m, x);
                dp = d;
                let dx = p / d;
                x -= dx;
                if dx.abs() <= 1e-16 * x.abs().max(1.0) {
                    let (_, d) = legendre_and_derivative(m, x);
                    dp = d;
                    break;
                }
            }
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            nodes[i] = -x;
            nodes[m - 1 - i] = x;
            weights[i] = w;
            weights[m - 1 - i] = w;
        }
        Self { nodes, weights }
    }

    /// Nodes in `[-1, 1]`, increasing.
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }

    /// Weights, summing to 2.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// `int_a^b f dt` by this rule on one panel.
    pub fn integrate(&self, a: f64, b: f64, mut f: impl FnMut(f64) -> f64) -> f64 {
        let half = 0.5 * (b - a);
        let mid = 0.5 * (a + b);
        let sum: f64 = self
            .nodes
            .iter()
            .zip(&self.weights)
            .map(|(&x, &w)| w * f(mid + half * x))
            .sum();
        sum * half
    }
}

/// `(P_m(x), P_m'(x))` by the three-term recurrence.
fn legendre_and_derivative(m: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=m {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    if m == 0 {
        return (1.0, 0.0);
    }
    let d = m as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, d)
}

/// Numerical Fourier series of a periodic force `f` (newtons) of period `period_s`, whose
/// support within `[0, T)` is the union of `intervals` (each `(start_s, end_s)`, `f` smooth
/// inside). Each interval is cut into panels of at most half an oscillation of the highest
/// harmonic and integrated with `rule`.
pub fn fourier_by_quadrature(
    f: impl Fn(f64) -> f64,
    period_s: f64,
    intervals: &[(f64, f64)],
    harmonics: usize,
    rule: &GaussLegendre,
) -> FourierSeries {
    let omega = std::f64::consts::TAU / period_s;
    let mut a = vec![0.0; harmonics];
    let mut b = vec![0.0; harmonics];
    let mut a0 = 0.0;
    for &(start, end) in intervals {
        let length = end - start;
        if length <= 0.0 {
            continue;
        }
        let half_cycles = harmonics as f64 * omega * length / std::f64::consts::PI;
        let panels = (half_cycles.ceil() as usize).max(1);
        let h = length / panels as f64;
        for j in 0..panels {
            let lo = start + j as f64 * h;
            let half = 0.5 * h;
            let mid = lo + half;
            for (&x, &w) in rule.nodes().iter().zip(rule.weights()) {
                let t = mid + half * x;
                let wf = w * half * f(t);
                a0 += wf;
                // cos/sin(n w t) by rotation: error grows like n eps, negligible here.
                let (s1, c1) = (omega * t).sin_cos();
                let (mut c, mut s) = (c1, s1);
                for n in 0..harmonics {
                    a[n] += wf * c;
                    b[n] += wf * s;
                    let c_next = c * c1 - s * s1;
                    s = s * c1 + c * s1;
                    c = c_next;
                }
            }
        }
    }
    let scale = 2.0 / period_s;
    a.iter_mut().for_each(|x| *x *= scale);
    b.iter_mut().for_each(|x| *x *= scale);
    FourierSeries {
        omega_rad_s: omega,
        a0: a0 / period_s,
        a,
        b,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rule_is_exact_for_degree_2m_minus_1() {
        for m in [1usize, 2, 5, 20, 64] {
            let rule = GaussLegendre::new(m);
            let wsum: f64 = rule.weights().iter().sum();
            assert!((wsum - 2.0).abs() < 1e-14 * m as f64, "m={m}: {wsum}");
            let k = 2 * m - 1;
            // int_0^1 t^k dt = 1/(k+1); error bound: rounding of m terms.
            let got = rule.integrate(0.0, 1.0, |t| t.powi(k as i32));
            assert!((got - 1.0 / (k as f64 + 1.0)).abs() < 1e-15 * m as f64);
        }
    }

    #[test]
    fn square_wave_coefficients() {
        // F = 1 on [0, T/2): a0 = 1/2, a_n = 0, b_n = 2/(n pi) for odd n, 0 for even.
        let rule = GaussLegendre::new(16);
        let s = fourier_by_quadrature(|_| 1.0, 1.0, &[(0.0, 0.5)], 9, &rule);
        assert!((s.a0 - 0.5).abs() < 1e-15);
        for n in 1..=9usize {
            let want = if n % 2 == 1 {
                2.0 / (n as f64 * std::f64::consts::PI)
            } else {
                0.0
            };
            assert!(s.a[n - 1].abs() < 1e-13, "a_{n} = {}", s.a[n - 1]);
            assert!((s.b[n - 1] - want).abs() < 1e-13, "b_{n}");
        }
    }
}
