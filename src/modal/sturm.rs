//! Eigenvalues of the tridiagonal pencil `(K, M)` by Sturm-sequence bisection.
//!
//! For symmetric `K` and symmetric positive definite `M`, Sylvester's law of inertia says the
//! number of negative pivots of the `L D L^T` factorisation of `K - sigma M` equals the number of
//! eigenvalues `omega²` below `sigma`. For the tridiagonal matrices of a bar chain each count
//! costs `O(n)`, so any eigenvalue is found by bisection in `O(n log(1/eps))`, with an absolute
//! error of order `n eps ||K - sigma M||` (far smaller than the dense reduction's error for the
//! low modes of a fine mesh). Used for frequency tables; mode shapes come from [`super::fe`].

use crate::model::FeModel;

/// Diagonals of a symmetric tridiagonal matrix: `diag[i]`, `off[i] = A[i, i+1]`.
#[derive(Debug, Clone)]
pub struct Tridiagonal {
    /// Main diagonal.
    pub diag: Vec<f64>,
    /// First super-diagonal.
    pub off: Vec<f64>,
}

impl Tridiagonal {
    /// Extracts the tridiagonal part of a CSR matrix of the chain pattern.
    pub fn from_csr(a: &sprs::CsMat<f64>) -> Self {
        let n = a.rows();
        let mut diag = vec![0.0; n];
        let mut off = vec![0.0; n.saturating_sub(1)];
        for (v, (r, c)) in a.iter() {
            if r == c {
                diag[r] = *v;
            } else if c == r + 1 {
                off[r] = *v;
            }
        }
        Self { diag, off }
    }
}

/// Number of eigenvalues of `(K, M)` below `sigma`.
pub fn count_below(k: &Tridiagonal, m: &Tridiagonal, sigma: f64) -> usize {
    let n = k.diag.len();
    let mut neg = 0;
    let mut d = 0.0;
    for i in 0..n {
        let a = k.diag[i] - sigma * m.diag[i];
        d = if i == 0 {
            a
        } else {
            let b = k.off[i - 1] - sigma * m.off[i - 1];
            a - b * b / d
        };
        if d == 0.0 {
            // Perturb an exact zero pivot by a relative epsilon (standard in bisection codes).
            d = -f64::EPSILON * (a.abs() + f64::MIN_POSITIVE);
        }
        if d < 0.0 {
            neg += 1;
        }
    }
    neg
}

/// The lowest `count` eigenvalues `omega²` of the model's pencil (rad²/s²), ascending.
pub fn lowest_eigenvalues(model: &FeModel, count: usize) -> Vec<f64> {
    let k = Tridiagonal::from_csr(model.stiffness());
    let m = Tridiagonal::from_csr(model.mass());
    let n = k.diag.len();
    let count = count.min(n);
    // An upper bound: double until every wanted eigenvalue lies below.
    let scale: f64 = (0..n).map(|i| k.diag[i] / m.diag[i]).fold(0.0, f64::max);
    let mut hi_all = 4.0 * scale.max(1.0);
    while count_below(&k, &m, hi_all) < count {
        hi_all *= 2.0;
    }
    // K is positive semi-definite: no eigenvalue below -tiny.
    let lo_all = -1e-6 * scale.max(1.0);
    (0..count)
        .map(|j| {
            let (mut lo, mut hi) = (lo_all, hi_all);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if count_below(&k, &m, mid) > j {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            0.5 * (lo + hi)
        })
        .collect()
}

/// The highest eigenvalue `omega_max²` of the model's pencil (rad²/s²), by bisection.
pub fn highest_eigenvalue(model: &FeModel) -> f64 {
    let k = Tridiagonal::from_csr(model.stiffness());
    let m = Tridiagonal::from_csr(model.mass());
    let n = k.diag.len();
    let scale: f64 = (0..n).map(|i| k.diag[i] / m.diag[i]).fold(0.0, f64::max);
    let mut hi = 4.0 * scale.max(1.0);
    while count_below(&k, &m, hi) < n {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if count_below(&k, &m, mid) >= n {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}
