//! FE modal analysis: `K phi = omega² M phi` with `M = L L^T` (Cholesky), reduced to the
//! standard symmetric problem `(L^-1 K L^-T) y = omega² y`, `phi = L^-T y`, so that the modes
//! come out mass-normalised (`phi_i^T M phi_j = delta_ij`).
//!
//! [`FeModes::compute`] uses the `O(n²)` tridiagonal path of [`super::pencil`] and stores the
//! `n x count` matrix; [`FeModes::compute_dense`] is the dense `O(n³)` reference (Cholesky
//! reduction and faer's symmetric eigensolver), kept for tests: its eigenpairs have residuals
//! of 1e-8 to 1e-6 of `lambda_max |M phi|` on 300-element meshes, the pencil path's 1e-14. The rigid-body mode of a free string (`omega = 0`,
//! `phi = 1 / sqrt(m_total)`) is identified by `omega_i² < 1e-9 omega_max²`-style tolerance (the
//! eigenvalue of a singular `K` is zero up to rounding `~ eps * omega_max²`).

use faer::{Mat, Side};
use thiserror::Error;

use crate::model::FeModel;

/// Errors of the modal layer.
#[derive(Debug, Error)]
pub enum ModalError {
    /// The mass matrix is not positive definite.
    #[error(
        "the mass matrix is not positive definite (Cholesky failed); check densities and areas"
    )]
    MassNotPositiveDefinite,
    /// The eigen solver did not converge.
    #[error("the symmetric eigen solver did not converge for {dofs} equations")]
    NoConvergence {
        /// Number of equations.
        dofs: usize,
    },
}

/// Natural modes of the FE system, in increasing frequency.
#[derive(Debug, Clone)]
pub struct FeModes {
    omega_rad_s: Vec<f64>,
    /// Column `j` is mode `j`, `dofs x count`, mass-normalised.
    shapes: Mat<f64>,
    rigid_body: Option<usize>,
}

impl FeModes {
    /// Computes all modes of `model` and keeps the lowest `count` (all if `count` exceeds the
    /// number of equations), by the `O(n²)` tridiagonal path ([`super::pencil`]: Sturm
    /// bisection and twisted factorisation); memory is the `n x count` matrix kept.
    pub fn compute(model: &FeModel, count: usize) -> Result<Self, ModalError> {
        let n = model.dof_count();
        let keep = count.min(n);
        let mut y = Mat::<f64>::zeros(n, keep);
        let (omega, rigid_body) = super::pencil::for_each_mode(model, |j, _, phi| {
            if j < keep {
                for (i, &p) in phi.iter().enumerate() {
                    y[(i, j)] = p;
                }
            }
        })?;
        let mut omega = omega;
        omega.truncate(keep);
        Ok(Self {
            omega_rad_s: omega,
            shapes: y,
            rigid_body: rigid_body.filter(|&r| r < keep),
        })
    }

    /// The dense `O(n³)` reference path (faer's symmetric eigensolver after the Cholesky
    /// reduction), kept for tests against [`FeModes::compute`].
    pub fn compute_dense(model: &FeModel, count: usize) -> Result<Self, ModalError> {
        let n = model.dof_count();
        let (kd, md) = model.dense_matrices();
        let k = Mat::from_fn(n, n, |i, j| kd[i * n + j]);
        let m = Mat::from_fn(n, n, |i, j| md[i * n + j]);
        let llt = m
            .llt(Side::Lower)
            .map_err(|_| ModalError::MassNotPositiveDefinite)?;
        let l = llt.L();
        // X = L^-1 K ; A = L^-1 X^T = L^-1 K L^-T (K symmetric).
        let mut x = k.clone();
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(
            l,
            x.as_mut(),
            faer::Par::Seq,
        );
        let mut a = x.transpose().to_owned();
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(
            l,
            a.as_mut(),
            faer::Par::Seq,
        );
        // Symmetrise against rounding.
        let a = Mat::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
        let evd = a
            .self_adjoint_eigen(Side::Lower)
            .map_err(|_| ModalError::NoConvergence { dofs: n })?;
        let keep = count.min(n);
        let s = evd.S().column_vector();
        let mut y = evd.U().subcols(0, keep).to_owned();
        faer::linalg::triangular_solve::solve_upper_triangular_in_place(
            l.transpose(),
            y.as_mut(),
            faer::Par::Seq,
        );
        let lambda_max = s[n - 1].abs().max(f64::MIN_POSITIVE);
        let mut omega = Vec::with_capacity(keep);
        let mut rigid_body = None;
        for i in 0..keep {
            let lam = s[i];
            if model.has_rigid_body_mode() && rigid_body.is_none() && lam.abs() < 1e-9 * lambda_max
            {
                rigid_body = Some(i);
                omega.push(0.0);
            } else {
                omega.push(lam.max(0.0).sqrt());
            }
        }
        // The rigid-body mode is known exactly: phi_0 = 1 / sqrt(m) at every DOF. The dense
        // solver returns it only to ~1e-6 (it mixes in elastic modes through the reduction's
        // rounding), and that error times the rigid displacement, which grows as t² under the
        // mean force, would pollute the relative motion. Set it exactly and M-orthogonalise the
        // other modes against it.
        if let Some(r) = rigid_body {
            let mass: f64 = md.iter().sum();
            let c = 1.0 / mass.sqrt();
            for i in 0..n {
                y[(i, r)] = c;
            }
            // w = M 1 (row sums of M)
            let w: Vec<f64> = (0..n)
                .map(|i| md[i * n..(i + 1) * n].iter().sum())
                .collect();
            for j in (0..keep).filter(|&j| j != r) {
                let proj: f64 = (0..n).map(|i| w[i] * c * y[(i, j)]).sum();
                for i in 0..n {
                    y[(i, j)] -= proj * c;
                }
                // Renormalise in M (tridiagonal: use the dense rows).
                let mut norm2 = 0.0;
                for i in 0..n {
                    let lo = i.saturating_sub(1);
                    let hi = (i + 2).min(n);
                    let mut mi = 0.0;
                    for k in lo..hi {
                        mi += md[i * n + k] * y[(k, j)];
                    }
                    norm2 += y[(i, j)] * mi;
                }
                let s = 1.0 / norm2.sqrt();
                for i in 0..n {
                    y[(i, j)] *= s;
                }
            }
        }
        // Fix the sign of each mode: positive at the bottom node (deterministic output).
        let bottom = model.bottom_dof();
        for j in 0..keep {
            if y[(bottom, j)] < 0.0 {
                for i in 0..n {
                    y[(i, j)] = -y[(i, j)];
                }
            }
        }
        Ok(Self {
            omega_rad_s: omega,
            shapes: y,
            rigid_body,
        })
    }

    /// Circular frequencies in rad/s, ascending (the rigid-body mode, if any, is exactly 0).
    pub fn omega_rad_s(&self) -> &[f64] {
        &self.omega_rad_s
    }
    /// Frequencies in Hz.
    pub fn frequencies_hz(&self) -> Vec<f64> {
        self.omega_rad_s
            .iter()
            .map(|w| w / (2.0 * std::f64::consts::PI))
            .collect()
    }
    /// Index of the rigid-body mode, if the string has one.
    pub fn rigid_body(&self) -> Option<usize> {
        self.rigid_body
    }
    /// Frequencies of the elastic modes only (rigid-body mode left out), Hz.
    pub fn elastic_frequencies_hz(&self) -> Vec<f64> {
        self.frequencies_hz()
            .into_iter()
            .enumerate()
            .filter(|(i, _)| Some(*i) != self.rigid_body)
            .map(|(_, f)| f)
            .collect()
    }
    /// Mode shapes, one mass-normalised column per mode (`dofs x count`).
    pub fn shapes(&self) -> faer::MatRef<'_, f64> {
        self.shapes.as_ref()
    }
    /// Number of modes kept.
    pub fn count(&self) -> usize {
        self.omega_rad_s.len()
    }
}
