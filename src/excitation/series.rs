//! Data types shared by the excitation and the analytic solution.

/// One polynomial piece of a force history: `F(t) = sum_k coeffs[k] (t - t_start)^k` for
/// `t_start <= t < t_end` (times in seconds within one period, force in newtons).
#[derive(Debug, Clone, PartialEq)]
pub struct PolyPiece {
    /// Start of the piece in seconds.
    pub t_start_s: f64,
    /// End of the piece in seconds (exclusive).
    pub t_end_s: f64,
    /// Coefficients in ascending powers of the local time `t - t_start`, newtons per s^k.
    pub coeffs: Vec<f64>,
}

/// A piecewise-polynomial force history. Outside the pieces the force is zero. With a period
/// `T` the history repeats: `F(t + T) = F(t)`, and the pieces lie within `[0, T)`.
#[derive(Debug, Clone, PartialEq)]
pub struct PiecewisePolynomial {
    /// Period `T` in seconds, or `None` for a one-shot history.
    pub period_s: Option<f64>,
    /// Non-overlapping pieces in increasing time order.
    pub pieces: Vec<PolyPiece>,
}

/// Real Fourier series of a periodic force (Eq. 23a):
/// `F(t) = a0 + sum_{n>=1} (a_n cos(n w t) + b_n sin(n w t))`, `w = 2 pi / T`.
#[derive(Debug, Clone, PartialEq)]
pub struct FourierSeries {
    /// Fundamental angular frequency `w = 2 pi / T` in rad/s.
    pub omega_rad_s: f64,
    /// Mean force `a0` in newtons.
    pub a0: f64,
    /// Cosine coefficients: `a[k]` is `a_{k+1}`, newtons.
    pub a: Vec<f64>,
    /// Sine coefficients: `b[k]` is `b_{k+1}`, newtons.
    pub b: Vec<f64>,
}
