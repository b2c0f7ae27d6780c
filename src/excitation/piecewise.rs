//! Exact operations on a piecewise-polynomial force history: evaluation, integrals, roots,
//! extrema, the positive part, and the exact Fourier coefficients of Eq. (23).
//!
//! A piece is `F(t) = sum_k c_k s^k`, `s = t - t_start`, on `[t_start, t_start + L)`. Its
//! contribution to the Fourier coefficients (Eq. 23a convention, `w = 2 pi / T`, `W = n w`)
//!
//! ```text
//! a_n + i b_n = (2 / T) sum_pieces e^{i W t_start} sum_k c_k L^{k+1} M_k(W L),
//! M_k(theta)  = int_0^1 u^k e^{i theta u} du,
//! ```
//!
//! is evaluated in local time so that no large `t^k` cancels. `M_k` comes from the forward
//! recurrence `M_k = (e^{i theta} - k M_{k-1}) / (i theta)` (repeated integration by parts),
//! which damps rounding errors by `k / theta` per step and is therefore used only for
//! `theta >= k_max`; below that, where the recurrence would amplify errors (and integration by
//! parts cancels catastrophically, e.g. `k! / theta^k` terms of 1e11 for a result of 1e2 at the
//! paper's n = 1), `M_k` comes from a Gauss-Legendre rule that is exact to rounding for an
//! entire integrand of such low "frequency" (`theta < k_max`).

use nalgebra::Complex;

use super::quadrature::GaussLegendre;
use super::series::{FourierSeries, PiecewisePolynomial, PolyPiece};

/// Maximum bisection steps: 2^-200 of any interval is below the f64 resolution.
const MAX_BISECTION_STEPS: usize = 200;

/// `sum_k c[k] s^k` by Horner's rule.
pub fn poly_eval(c: &[f64], s: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ck| acc * s + ck)
}

/// Coefficients of the derivative of `sum_k c[k] s^k`.
pub fn poly_derivative(c: &[f64]) -> Vec<f64> {
    c.iter()
        .enumerate()
        .skip(1)
        .map(|(k, &ck)| k as f64 * ck)
        .collect()
}

/// Coefficients of `q(s) = p(s + d)` (Taylor shift by repeated synthetic division).
pub fn poly_shift(c: &[f64], d: f64) -> Vec<f64> {
    let mut q = c.to_vec();
    let n = q.len();
    for i in 0..n {
        for j in (i..n.saturating_sub(1)).rev() {
            q[j] += d * q[j + 1];
        }
    }
    q
}

/// Coefficients without trailing (highest-degree) zeros.
fn trimmed(c: &[f64]) -> &[f64] {
    let len = c.iter().rposition(|&x| x != 0.0).map_or(0, |i| i + 1);
    &c[..len]
}

/// Sign changes of `p` in the open interval `(a, b)`, in increasing order, located to full
/// f64 resolution. The interval is split at the sign changes of `p'` (found recursively, so any
/// degree works) and each monotone part holds at most one root, found by bisection. Roots of
/// even multiplicity (touching zero without a sign change) are not reported.
pub fn poly_sign_changes(c: &[f64], a: f64, b: f64) -> Vec<f64> {
    let c = trimmed(c);
    if c.len() < 2 || b <= a {
        return Vec::new();
    }
    let mut knots = vec![a];
    knots.extend(poly_sign_changes(&poly_derivative(c), a, b));
    knots.push(b);
    let mut roots = Vec::new();
    for w in knots.windows(2) {
        let (mut lo, mut hi) = (w[0], w[1]);
        let (f_lo, f_hi) = (poly_eval(c, lo), poly_eval(c, hi));
        if f_lo == 0.0 || f_hi == 0.0 || (f_lo > 0.0) == (f_hi > 0.0) {
            continue;
        }
        let lo_positive = f_lo > 0.0;
        for _ in 0..MAX_BISECTION_STEPS {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            let f_mid = poly_eval(c, mid);
            if f_mid == 0.0 {
                lo = mid;
                hi = mid;
                break;
            }
            if (f_mid > 0.0) == lo_positive {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        roots.push(0.5 * (lo + hi));
    }
    roots
}

/// `M_k(theta) = int_0^1 u^k e^{i theta u} du` for `k = 0..out.len()`, written into `out`.
fn unit_moments_into(theta: f64, out: &mut [Complex<f64>]) {
    let k_max = out.len().saturating_sub(1);
    if theta == 0.0 {
        for (k, m) in out.iter_mut().enumerate() {
            *m = Complex::new(1.0 / (k as f64 + 1.0), 0.0);
        }
        return;
    }
    if theta >= (k_max as f64).max(1.0) {
        // Forward recurrence, stable for theta >= k. `e^{i theta} - 1` is written with
        // half-angle sines so that it does not cancel for moderate theta.
        let (s, c) = theta.sin_cos();
        let e = Complex::new(c, s);
        let half = (0.5 * theta).sin();
        let mut m = Complex::new(s / theta, 2.0 * half * half / theta);
        let inv_i_theta = Complex::new(0.0, -1.0 / theta);
        for (k, slot) in out.iter_mut().enumerate() {
            if k > 0 {
                m = (e - m * k as f64) * inv_i_theta;
            }
            *slot = m;
        }
        return;
    }
    // theta < k_max: an m-point Gauss rule integrates u^k e^{i theta u} with error of order
    // (theta/2)^(2m) / (2m)!, far below rounding for m = k_max + 2 theta + 16 (theta < k_max).
    let points = k_max + 2 * (theta.ceil() as usize) + 16;
    for m in out.iter_mut() {
        *m = Complex::new(0.0, 0.0);
    }
    // The rules are memoised per point count (at most 3 k_max + 16 points here): building one
    // costs O(points^2) Newton steps, and a table of many short pieces asks for the same
    // few rules once per piece and harmonic (issue 15: a 2000-row periodic CSV took minutes).
    GAUSS_RULES.with(|cell| {
        let mut rules = cell.borrow_mut();
        if rules.len() <= points {
            rules.resize(points + 1, None);
        }
        let rule = rules[points].get_or_insert_with(|| GaussLegendre::new(points));
        for (&x, &w) in rule.nodes().iter().zip(rule.weights()) {
            let u = 0.5 * (x + 1.0);
            let (s, c) = (theta * u).sin_cos();
            let mut term = Complex::new(0.5 * w * c, 0.5 * w * s);
            for m in out.iter_mut() {
                *m += term;
                term *= u;
            }
        }
    });
}

thread_local! {
    /// Gauss-Legendre rules by point count (see `unit_moments_into`).
    static GAUSS_RULES: std::cell::RefCell<Vec<Option<GaussLegendre>>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

impl PolyPiece {
    /// Length `L = t_end - t_start` of the piece in seconds.
    pub fn length_s(&self) -> f64 {
        self.t_end_s - self.t_start_s
    }

    /// Force in newtons at local time `s = t - t_start` (seconds).
    pub fn eval_local(&self, s: f64) -> f64 {
        poly_eval(&self.coeffs, s)
    }

    /// `int F dt` over the piece in N s.
    pub fn integral_n_s(&self) -> f64 {
        let l = self.length_s();
        let mut lk1 = l;
        let mut sum = 0.0;
        for (k, &c) in self.coeffs.iter().enumerate() {
            sum += c * lk1 / (k as f64 + 1.0);
            lk1 *= l;
        }
        sum
    }

    /// `int_0^L p(s) e^{i W s} ds` (local time), using `moments` as scratch of length
    /// `coeffs.len()`.
    fn local_transform(&self, omega_rad_s: f64, moments: &mut [Complex<f64>]) -> Complex<f64> {
        let l = self.length_s();
        unit_moments_into(omega_rad_s * l, moments);
        let mut lk1 = l;
        let mut sum = Complex::new(0.0, 0.0);
        for (&c, &m) in self.coeffs.iter().zip(moments.iter()) {
            sum += m * (c * lk1);
            lk1 *= l;
        }
        sum
    }
}

impl PiecewisePolynomial {
    /// Force in newtons at time `t_s` (any real time; a periodic history repeats, a one-shot
    /// history is zero outside its pieces).
    pub fn eval(&self, t_s: f64) -> f64 {
        let t = match self.period_s {
            Some(period) => t_s.rem_euclid(period),
            None => t_s,
        };
        let idx = self.pieces.partition_point(|p| p.t_end_s <= t);
        match self.pieces.get(idx) {
            Some(p) if p.t_start_s <= t => p.eval_local(t - p.t_start_s),
            _ => 0.0,
        }
    }

    /// `int F dt` over all pieces (one period, or the whole one-shot history) in N s.
    pub fn integral_n_s(&self) -> f64 {
        self.pieces.iter().map(PolyPiece::integral_n_s).sum()
    }

    /// Largest polynomial degree over the pieces.
    pub fn max_degree(&self) -> usize {
        self.pieces
            .iter()
            .map(|p| trimmed(&p.coeffs).len().saturating_sub(1))
            .max()
            .unwrap_or(0)
    }

    /// End of the last piece that is not identically zero, in seconds (0 if none).
    pub fn support_end_s(&self) -> f64 {
        self.pieces
            .iter()
            .rev()
            .find(|p| !trimmed(&p.coeffs).is_empty())
            .map_or(0.0, |p| p.t_end_s)
    }

    /// `(int F cos(W t) dt, int F sin(W t) dt)` over the pieces, N s, exact (closed form).
    /// For a periodic history this is the integral over one period.
    pub fn cos_sin_integrals(&self, omega_rad_s: f64) -> (f64, f64) {
        let mut moments = vec![Complex::new(0.0, 0.0); self.max_degree() + 1];
        self.transform_with(omega_rad_s, |t| omega_rad_s * t, &mut moments)
    }

    fn transform_with(
        &self,
        omega_rad_s: f64,
        phase_of: impl Fn(f64) -> f64,
        moments: &mut Vec<Complex<f64>>,
    ) -> (f64, f64) {
        let mut total = Complex::new(0.0, 0.0);
        for p in &self.pieces {
            let coeffs = trimmed(&p.coeffs);
            if coeffs.is_empty() {
                continue;
            }
            moments.resize(coeffs.len(), Complex::new(0.0, 0.0));
            let local = p.local_transform(omega_rad_s, &mut moments[..coeffs.len()]);
            let (s, c) = phase_of(p.t_start_s).sin_cos();
            total += Complex::new(c, s) * local;
        }
        (total.re, total.im)
    }

    /// Exact Fourier coefficients `(a_n, b_n)` in newtons of harmonic `n >= 1` of a periodic
    /// history (Eq. 23a convention); `None` for a one-shot history.
    pub fn fourier_coefficients(&self, n: usize) -> Option<(f64, f64)> {
        let mut moments = Vec::new();
        self.fourier_coefficients_with(n, &mut moments)
    }

    fn fourier_coefficients_with(
        &self,
        n: usize,
        moments: &mut Vec<Complex<f64>>,
    ) -> Option<(f64, f64)> {
        let period = self.period_s?;
        let omega = n as f64 * std::f64::consts::TAU / period;
        // Phase n w t_start reduced exactly in cycles before multiplying by 2 pi.
        let phase = |t: f64| {
            let cycles = n as f64 * (t / period);
            std::f64::consts::TAU * (cycles - cycles.floor())
        };
        let (c, s) = self.transform_with(omega, phase, moments);
        Some((2.0 * c / period, 2.0 * s / period))
    }

    /// Exact Fourier series with `harmonics` terms (Eqs. 23a-d); `None` for a one-shot history.
    pub fn fourier_series(&self, harmonics: usize) -> Option<FourierSeries> {
        let period = self.period_s?;
        let mut moments = Vec::with_capacity(self.max_degree() + 1);
        let mut a = Vec::with_capacity(harmonics);
        let mut b = Vec::with_capacity(harmonics);
        for n in 1..=harmonics {
            let (an, bn) = self.fourier_coefficients_with(n, &mut moments)?;
            a.push(an);
            b.push(bn);
        }
        Some(FourierSeries {
            omega_rad_s: std::f64::consts::TAU / period,
            a0: self.integral_n_s() / period,
            a,
            b,
        })
    }

    /// Times in seconds where `F` changes sign inside a piece (jumps between pieces and at
    /// the ends of the support are not counted), increasing.
    pub fn zero_crossings_s(&self) -> Vec<f64> {
        self.pieces
            .iter()
            .flat_map(|p| {
                poly_sign_changes(&p.coeffs, 0.0, p.length_s())
                    .into_iter()
                    .map(move |s| p.t_start_s + s)
            })
            .collect()
    }

    /// The largest force and its time `(t_s, F_n)`, from the piece ends and the sign changes of
    /// `F'`. Gaps between pieces (and the rest of a period) count as `F = 0`. `None` without
    /// pieces.
    pub fn peak(&self) -> Option<(f64, f64)> {
        let mut best: Option<(f64, f64)> = None;
        let mut consider = |t: f64, f: f64| {
            if best.is_none_or(|(_, fb)| f > fb) {
                best = Some((t, f));
            }
        };
        let mut covered_until = 0.0;
        let mut has_gap = false;
        for p in &self.pieces {
            has_gap |= p.t_start_s > covered_until;
            covered_until = p.t_end_s;
            let l = p.length_s();
            consider(p.t_start_s, p.eval_local(0.0));
            consider(p.t_end_s, p.eval_local(l));
            for s in poly_sign_changes(&poly_derivative(&p.coeffs), 0.0, l) {
                consider(p.t_start_s + s, p.eval_local(s));
            }
        }
        if let Some(period) = self.period_s {
            has_gap |= covered_until < period;
        }
        if has_gap {
            consider(covered_until, 0.0);
        }
        best
    }

    /// `max(F, 0)`: each piece split at its sign changes, negative parts dropped. Still
    /// piecewise polynomial, re-expanded about each new piece start.
    pub fn positive_part(&self) -> PiecewisePolynomial {
        let mut pieces = Vec::with_capacity(self.pieces.len() + 2);
        for p in &self.pieces {
            let l = p.length_s();
            let mut knots = vec![0.0];
            knots.extend(poly_sign_changes(&p.coeffs, 0.0, l));
            knots.push(l);
            for w in knots.windows(2) {
                let (s0, s1) = (w[0], w[1]);
                if s1 <= s0 || p.eval_local(0.5 * (s0 + s1)) <= 0.0 {
                    continue;
                }
                let coeffs = if s0 == 0.0 {
                    p.coeffs.clone()
                } else {
                    poly_shift(&p.coeffs, s0)
                };
                pieces.push(PolyPiece {
                    t_start_s: p.t_start_s + s0,
                    t_end_s: p.t_start_s + s1,
                    coeffs,
                });
            }
        }
        PiecewisePolynomial {
            period_s: self.period_s,
            pieces,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quadratic_bump() -> PiecewisePolynomial {
        // F = 4 t (1 - t) on [0, 1), period 2: integral 2/3, peak 1 at t = 0.5.
        PiecewisePolynomial {
            period_s: Some(2.0),
            pieces: vec![PolyPiece {
                t_start_s: 0.0,
                t_end_s: 1.0,
                coeffs: vec![0.0, 4.0, -4.0],
            }],
        }
    }

    #[test]
    fn eval_integral_peak_of_a_quadratic() {
        let p = quadratic_bump();
        assert!((p.eval(0.25) - 0.75).abs() < 1e-15);
        assert!((p.eval(2.25) - 0.75).abs() < 1e-15);
        assert_eq!(p.eval(1.5), 0.0);
        assert!((p.integral_n_s() - 2.0 / 3.0).abs() < 1e-15);
        let (t, f) = p.peak().unwrap_or((f64::NAN, f64::NAN));
        assert!((t - 0.5).abs() < 1e-12 && (f - 1.0).abs() < 1e-15);
    }

    #[test]
    fn shift_reproduces_values() {
        let c = [1.0, -2.0, 3.0, 0.5];
        let q = poly_shift(&c, 0.7);
        for &s in &[0.0, 0.3, 1.1] {
            let lhs = poly_eval(&q, s);
            let rhs = poly_eval(&c, s + 0.7);
            assert!((lhs - rhs).abs() < 1e-13 * rhs.abs().max(1.0));
        }
    }

    #[test]
    fn sign_changes_of_a_cubic_with_known_roots() {
        // (s - 0.1)(s - 0.5)(s - 0.9) expanded.
        let c = [-0.045, 0.59, -1.5, 1.0];
        let r = poly_sign_changes(&c, 0.0, 1.0);
        assert_eq!(r.len(), 3);
        for (got, want) in r.iter().zip([0.1, 0.5, 0.9]) {
            assert!((got - want).abs() < 1e-14, "{got} vs {want}");
        }
        // A double root touches zero without a sign change: not reported.
        assert!(poly_sign_changes(&[0.25, -1.0, 1.0], 0.0, 1.0).is_empty());
    }

    #[test]
    fn fourier_of_a_quadratic_matches_closed_form() {
        // With T = 2, w = pi: int_0^1 4t(1-t) cos(n pi t) dt = -4 (1 + (-1)^n) / (n pi)^2,
        // int_0^1 4t(1-t) sin(n pi t) dt = 8 (1 - (-1)^n) / (n pi)^3; a_n, b_n = that * 2/T.
        let p = quadratic_bump();
        for n in [1usize, 2, 3, 10, 101, 20000] {
            let x = n as f64 * std::f64::consts::PI;
            let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
            let a_want = -4.0 * (1.0 + sign) / (x * x);
            let b_want = 8.0 * (1.0 - sign) / (x * x * x);
            let (a, b) = p.fourier_coefficients(n).unwrap_or((f64::NAN, f64::NAN));
            // Rounding only: a few ulps of the summed terms |c_k| |M_k| (sum |c_k| = 8,
            // |M_k| <= min(1, 2 / x)), times 16 for the handful of operations per term.
            let scale = 16.0 * f64::EPSILON * 8.0 * (2.0 / x).min(1.0);
            assert!((a - a_want).abs() <= scale, "n={n}: a {a} vs {a_want}");
            assert!((b - b_want).abs() <= scale, "n={n}: b {b} vs {b_want}");
        }
    }

    #[test]
    fn high_degree_moments_match_quadrature_in_all_regimes() {
        // Degree 10 on a 1 ms piece starting at 2 ms, T = 50 ms: theta = n w L runs from
        // 0.126 (Gauss branch, theta < 10) through the forward-recurrence branch (n >= 80).
        // Coefficients chosen so every monomial contributes ~1 N on the piece.
        let l: f64 = 1e-3;
        let coeffs: Vec<f64> = (0..=10)
            .map(|k| (if k % 2 == 0 { 1.0 } else { -1.5 }) / l.powi(k))
            .collect();
        let p = PiecewisePolynomial {
            period_s: Some(0.05),
            pieces: vec![PolyPiece {
                t_start_s: 2e-3,
                t_end_s: 3e-3,
                coeffs: coeffs.clone(),
            }],
        };
        let rule = super::super::quadrature::GaussLegendre::new(24);
        let f = |t: f64| p.eval(t);
        let quad =
            super::super::quadrature::fourier_by_quadrature(f, 0.05, &[(2e-3, 3e-3)], 400, &rule);
        let exact = p.fourier_series(400).unwrap_or_else(|| panic!("periodic"));
        // Scale: (2/T) int |F| <= (2/T) L sum|c_k| L^k = 0.04 * 13.5 N; both methods round
        // at ~1e-15 of that, so 1e-12 of the scale is a safe, still strict, bound.
        let scale = 2.0 / 0.05 * l * 13.5;
        for n in 1..=400 {
            let (ae, be) = exact.coefficient(n).unwrap_or_default();
            let (aq, bq) = quad.coefficient(n).unwrap_or_default();
            assert!((ae - aq).abs() < 1e-12 * scale, "n={n}: a {ae} vs {aq}");
            assert!((be - bq).abs() < 1e-12 * scale, "n={n}: b {be} vs {bq}");
        }
    }

    #[test]
    fn positive_part_clips_between_roots() {
        // F = t - 0.5 on [0, 1): positive part is t - 0.5 on [0.5, 1), integral 1/8.
        let p = PiecewisePolynomial {
            period_s: None,
            pieces: vec![PolyPiece {
                t_start_s: 0.0,
                t_end_s: 1.0,
                coeffs: vec![-0.5, 1.0],
            }],
        };
        let q = p.positive_part();
        assert_eq!(q.pieces.len(), 1);
        assert!((q.pieces[0].t_start_s - 0.5).abs() < 1e-15);
        assert!((q.integral_n_s() - 0.125).abs() < 1e-15);
        assert_eq!(q.eval(0.25), 0.0);
        assert!((q.eval(0.75) - 0.25).abs() < 1e-15);
    }
}
