//! Symmetric tridiagonal matrices: the `K`, `M`, `C` of a bar chain (and diagonal modal
//! matrices as the special case `off = 0`). Products and an `L D L^T` solve, both `O(n)`,
//! allocation-free after construction.

/// A symmetric tridiagonal matrix: `diag[i] = A[i,i]`, `off[i] = A[i,i+1] = A[i+1,i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Tri {
    /// Main diagonal, length `n`.
    pub diag: Vec<f64>,
    /// Off-diagonal, length `n - 1` (all zeros for a diagonal matrix).
    pub off: Vec<f64>,
}

impl Tri {
    /// The zero matrix of size `n`.
    pub fn zeros(n: usize) -> Self {
        Self {
            diag: vec![0.0; n],
            off: vec![0.0; n.saturating_sub(1)],
        }
    }
    /// Extracts the tridiagonal part of a CSR matrix of the chain pattern.
    pub fn from_csr(a: &sprs::CsMat<f64>) -> Self {
        let t = crate::modal::sturm::Tridiagonal::from_csr(a);
        Self {
            diag: t.diag,
            off: t.off,
        }
    }
    /// Size.
    pub fn n(&self) -> usize {
        self.diag.len()
    }
    /// Whether all off-diagonal entries are zero.
    pub fn is_diagonal(&self) -> bool {
        self.off.iter().all(|&v| v == 0.0)
    }
    /// `a A + b B`.
    pub fn combine(a: f64, x: &Tri, b: f64, y: &Tri) -> Tri {
        Tri {
            diag: x
                .diag
                .iter()
                .zip(&y.diag)
                .map(|(p, q)| a * p + b * q)
                .collect(),
            off: x
                .off
                .iter()
                .zip(&y.off)
                .map(|(p, q)| a * p + b * q)
                .collect(),
        }
    }
    /// `out = A x`.
    #[inline]
    pub fn mul_into(&self, x: &[f64], out: &mut [f64]) {
        let n = self.diag.len();
        if n == 0 {
            return;
        }
        if n == 1 {
            out[0] = self.diag[0] * x[0];
            return;
        }
        let (d, o) = (&self.diag[..n], &self.off[..n - 1]);
        let (x, out) = (&x[..n], &mut out[..n]);
        out[0] = d[0] * x[0] + o[0] * x[1];
        for i in 1..n - 1 {
            out[i] = o[i - 1] * x[i - 1] + d[i] * x[i] + o[i] * x[i + 1];
        }
        out[n - 1] = o[n - 2] * x[n - 2] + d[n - 1] * x[n - 1];
    }
    /// `x^T A y`.
    pub fn bilinear(&self, x: &[f64], y: &[f64]) -> f64 {
        let n = self.diag.len();
        let mut s = 0.0;
        for i in 0..n {
            s += x[i] * self.diag[i] * y[i];
        }
        for i in 0..n.saturating_sub(1) {
            s += self.off[i] * (x[i] * y[i + 1] + x[i + 1] * y[i]);
        }
        s
    }
}

/// `L D L^T` factorisation of a symmetric tridiagonal matrix (no pivoting: for the positive
/// definite effective matrices of the integrators).
#[derive(Debug, Clone)]
pub struct TriLdl {
    /// Pivots `d_i`, stored inverted.
    inv_d: Vec<f64>,
    /// Sub-diagonal of the unit lower factor.
    l: Vec<f64>,
}

impl TriLdl {
    /// Factorises `a`; `None` if a pivot is not positive and finite (matrix not positive
    /// definite).
    pub fn new(a: &Tri) -> Option<Self> {
        let n = a.n();
        let mut inv_d = vec![0.0; n];
        let mut l = vec![0.0; n.saturating_sub(1)];
        let mut d_prev = 0.0;
        for i in 0..n {
            let d = if i == 0 {
                a.diag[0]
            } else {
                l[i - 1] = a.off[i - 1] / d_prev;
                a.diag[i] - l[i - 1] * a.off[i - 1]
            };
            if !(d.is_finite() && d > 0.0) {
                return None;
            }
            inv_d[i] = 1.0 / d;
            d_prev = d;
        }
        Some(Self { inv_d, l })
    }
    /// Inverted pivots `1 / d_i`.
    pub fn inv_pivots(&self) -> &[f64] {
        &self.inv_d
    }
    /// Sub-diagonal of the unit lower factor, `L[i+1, i]` (length `n - 1`).
    pub fn lower(&self) -> &[f64] {
        &self.l
    }

    /// Solves `A x = b` in place.
    #[inline]
    pub fn solve_in_place(&self, x: &mut [f64]) {
        let n = self.inv_d.len();
        let (l, inv_d, x) = (
            &self.l[..n.saturating_sub(1)],
            &self.inv_d[..n],
            &mut x[..n],
        );
        for i in 1..n {
            x[i] -= l[i - 1] * x[i - 1];
        }
        for i in 0..n {
            x[i] *= inv_d[i];
        }
        for i in (0..n.saturating_sub(1)).rev() {
            x[i] -= l[i] * x[i + 1];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solve_inverts_mul() {
        let a = Tri {
            diag: vec![4.0, 5.0, 6.0, 7.0],
            off: vec![1.0, -2.0, 0.5],
        };
        let x = [1.0, -2.0, 3.0, 0.25];
        let mut b = [0.0; 4];
        a.mul_into(&x, &mut b);
        let f = TriLdl::new(&a).unwrap();
        f.solve_in_place(&mut b);
        for (p, q) in b.iter().zip(&x) {
            assert!((p - q).abs() < 1e-14);
        }
        assert!(
            (a.bilinear(&x, &x) - {
                let mut y = [0.0; 4];
                a.mul_into(&x, &mut y);
                y.iter().zip(&x).map(|(p, q)| p * q).sum::<f64>()
            })
            .abs()
                < 1e-12
        );
    }
}
