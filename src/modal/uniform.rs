//! Closed-form modes of a uniform chain (`docs/physics.md` §6 "Finite elements and time
//! integration"; paper Eqs. 15-16 for the semi-discrete system `M u'' + K u = 0` of Eq. 1).
//!
//! A mesh of `N` identical two-node elements (length `h`, axial stiffness `EA`, mass per length
//! `rho A`) has Toeplitz tridiagonal `K` and `M` whose end rows are halved. Their common
//! eigenvectors are discrete cosines (free top) or sines (fixed top), for the consistent, lumped
//! and mixed mass alike:
//!
//! * interior row: `(K phi)_i = (EA/h) 2 (1 - cos theta) phi_i` and
//!   `(M phi)_i = rho A h c_M(theta) phi_i` for `phi_i = cos(theta i + phase)`, with
//!   `c_M = (2 + cos theta)/3` (consistent), `1` (lumped), `(5 + cos theta)/6` (mixed);
//! * free end (halved row): the same relation holds when `phi` is symmetric about the end node,
//!   i.e. `phi_i = cos(theta (N - i))` at the bottom (node `N`) and `theta N = j pi` at the top;
//! * fixed top (node 0 removed, `phi_0 = 0`): `phi_i = sin(theta i)`, `theta = (2j+1) pi / (2N)`
//!   (symmetric about the free bottom node `N`).
//!
//! So `lambda_j = omega_j² = (EA / (rho A h²)) 4 sin²(theta_j / 2) / c_M(theta_j)` (increasing in
//! `theta`, so `j` is the ascending order), and, with the half-weighted end nodes,
//! `phi^T M phi = rho A h c_M(theta) N / 2` (`N` for the free chain's `theta = 0` and
//! `theta = pi`). Each vector is scaled M-orthonormal and positive at the bottom DOF, as the
//! general path of [`super::pencil`]. The values come from one table of `cos(pi r / N)` (free)
//! or `sin(pi r / (2N))` (fixed) indexed by an exact integer reduction of `theta_j i`, so every
//! entry is correctly rounded to about one ulp and a row costs one lookup per mode.
//!
//! Only exact uniformity qualifies: every element bitwise equal in length, `EA` and `rho A`
//! ([`Mesh::build`](crate::model::Mesh::build) gives one `h` per section), a free or fixed top (a
//! spring top breaks the symmetry). Anything else takes the general `O(n²)` path.

use crate::model::{FeModel, MassMatrix, TopBoundary};

/// A uniform chain: element count, `EA / (rho A h²)` and `rho A h`.
#[derive(Debug, Clone)]
pub(crate) struct UniformChain {
    elements: usize,
    fixed_top: bool,
    mass: MassMatrix,
    /// `EA / (rho A h²)` (1/s²).
    rate: f64,
    /// `rho A h` (kg).
    node_mass: f64,
    /// `cos(pi r / N)` for `r < 2N` (free) or `sin(pi r / (2N))` for `r < 4N` (fixed).
    table: Vec<f64>,
}

impl UniformChain {
    /// The closed form of `model`, if its elements are all equal and its top free or fixed.
    pub(crate) fn of(model: &FeModel) -> Option<Self> {
        let fixed_top = match model.top() {
            TopBoundary::Free => false,
            TopBoundary::Fixed => true,
            TopBoundary::Spring { .. } => return None,
        };
        let els = model.mesh().elements();
        let e0 = *els.first()?;
        let same = els.iter().all(|e| {
            e.length_m == e0.length_m
                && e.axial_stiffness_n == e0.axial_stiffness_n
                && e.mass_per_length_kg_m == e0.mass_per_length_kg_m
        });
        if !same {
            return None;
        }
        let n = els.len();
        let h = e0.length_m;
        let (len, scale) = if fixed_top {
            (4 * n, std::f64::consts::PI / (2 * n) as f64)
        } else {
            (2 * n, std::f64::consts::PI / n as f64)
        };
        let table = (0..len)
            .map(|r| {
                let x = scale * r as f64;
                if fixed_top {
                    x.sin()
                } else {
                    x.cos()
                }
            })
            .collect();
        Some(Self {
            elements: n,
            fixed_top,
            mass: model.mass_kind(),
            rate: e0.axial_stiffness_n / (e0.mass_per_length_kg_m * h * h),
            node_mass: e0.mass_per_length_kg_m * h,
            table,
        })
    }

    /// Number of modes (= DOFs).
    pub(crate) fn count(&self) -> usize {
        if self.fixed_top {
            self.elements
        } else {
            self.elements + 1
        }
    }

    /// `theta_j`.
    fn theta(&self, j: usize) -> f64 {
        let n = self.elements as f64;
        if self.fixed_top {
            (2 * j + 1) as f64 * std::f64::consts::PI / (2.0 * n)
        } else {
            j as f64 * std::f64::consts::PI / n
        }
    }

    fn mass_factor(&self, theta: f64) -> f64 {
        match self.mass {
            MassMatrix::Consistent => (2.0 + theta.cos()) / 3.0,
            MassMatrix::Lumped => 1.0,
            MassMatrix::Mixed => (5.0 + theta.cos()) / 6.0,
        }
    }

    /// `omega_j` (rad/s), ascending; the free chain's mode 0 is the rigid-body mode (0).
    pub(crate) fn omega(&self, j: usize) -> f64 {
        let th = self.theta(j);
        let s = (0.5 * th).sin();
        (self.rate * 4.0 * s * s / self.mass_factor(th)).sqrt()
    }

    /// The M-normalisation factor of mode `j` (positive at the bottom DOF).
    fn scale(&self, j: usize) -> f64 {
        let n = self.elements as f64;
        let th = self.theta(j);
        let ends = !self.fixed_top && (j == 0 || j == self.elements);
        let norm2 = self.node_mass * self.mass_factor(th) * if ends { n } else { 0.5 * n };
        let sign = if self.fixed_top && j % 2 == 1 {
            -1.0
        } else {
            1.0
        };
        sign / norm2.sqrt()
    }

    /// Value of the un-normalised mode `j` at DOF `d` (exact integer phase reduction).
    #[inline]
    fn raw(&self, j: usize, d: usize) -> f64 {
        let n = self.elements;
        if self.fixed_top {
            // node i = d + 1, sin((2j+1) pi i / (2N))
            self.table[((2 * j + 1) * (d + 1)) % (4 * n)]
        } else {
            // node i = d, cos(j pi (N - i) / N)
            self.table[(j * (n - d)) % (2 * n)]
        }
    }

    /// Mode `j` (M-normalised, positive at the bottom DOF) into `phi`.
    pub(crate) fn mode_into(&self, j: usize, phi: &mut [f64]) {
        let s = self.scale(j);
        for (d, p) in phi.iter_mut().enumerate() {
            *p = s * self.raw(j, d);
        }
    }

    /// The snapshot transform of a free chain ([`crate::solver`]'s field snapshots); `None`
    /// for a fixed top.
    pub(crate) fn field_transform(
        &self,
        model: &FeModel,
    ) -> Option<crate::solver::field_dct::DctField> {
        if self.fixed_top {
            return None;
        }
        let e = model.mesh().elements().first()?;
        let scale = (0..self.count()).map(|j| self.scale(j)).collect();
        crate::solver::field_dct::DctField::new(
            self.elements,
            scale,
            e.youngs_modulus_pa / e.length_m,
        )
    }

    /// Functional `fun` of mode `j`.
    pub(crate) fn functional(&self, j: usize, fun: &[(usize, f64)]) -> f64 {
        let s = self.scale(j);
        s * fun.iter().map(|&(d, w)| w * self.raw(j, d)).sum::<f64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{DrillString, Mesh, MeshResolution, Section};
    use crate::reference::paper_section;

    fn model(length_m: f64, n: usize, mass: MassMatrix, top: TopBoundary) -> FeModel {
        let string = DrillString::uniform(paper_section(length_m));
        FeModel::new(Mesh::build(&string, MeshResolution::Elements(n)), mass, top)
    }

    fn matvec(a: &sprs::CsMat<f64>, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; a.rows()];
        for (v, (r, c)) in a.iter() {
            y[r] += v * x[c];
        }
        y
    }

    /// `max |K phi - lambda M phi| / (||K||_inf ||phi||_inf)` over the modes, and the M-Gram
    /// matrix's worst entry off the identity, from the assembled CSR matrices.
    fn residuals(m: &FeModel, u: &UniformChain) -> (f64, f64) {
        let n = m.dof_count();
        let (k, mm) = (m.stiffness(), m.mass());
        let knorm = 4.0 * k.iter().map(|(v, _)| v.abs()).fold(0.0, f64::max);
        let mut phis = vec![vec![0.0; n]; n];
        let mut res = 0.0f64;
        for (j, phi) in phis.iter_mut().enumerate() {
            u.mode_into(j, phi);
            let lam = u.omega(j).powi(2);
            let (kp, mp) = (matvec(k, phi), matvec(mm, phi));
            let pmax = phi.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            for i in 0..n {
                res = res.max((kp[i] - lam * mp[i]).abs() / (knorm * pmax));
            }
        }
        let mut orth = 0.0f64;
        for (a, pa) in phis.iter().enumerate() {
            let mp = matvec(mm, pa);
            for (b, pb) in phis.iter().enumerate() {
                let g: f64 = (0..n).map(|i| mp[i] * pb[i]).sum();
                orth = orth.max((g - f64::from(u8::from(a == b))).abs());
            }
        }
        (res, orth)
    }

    #[test]
    fn closed_form_modes_are_eigenvectors_and_m_orthonormal() {
        for top in [TopBoundary::Free, TopBoundary::Fixed] {
            for mass in [
                MassMatrix::Consistent,
                MassMatrix::Lumped,
                MassMatrix::Mixed,
            ] {
                let m = model(37.0, 60, mass, top);
                let u = UniformChain::of(&m).expect("uniform");
                assert_eq!(u.count(), m.dof_count());
                let (res, orth) = residuals(&m, &u);
                // rounding of sums of a few O(1) terms per row, and of n-term Gram sums
                assert!(res < 1e-14, "{top:?} {mass:?}: residual {res:e}");
                assert!(orth < 1e-12, "{top:?} {mass:?}: M-orthonormality {orth:e}");
                let mut phi = vec![0.0; m.dof_count()];
                for j in 0..u.count() {
                    u.mode_into(j, &mut phi);
                    assert!(
                        phi[m.bottom_dof()] > 0.0,
                        "mode {j} not positive at the bottom"
                    );
                }
            }
        }
    }

    #[test]
    fn spring_tops_and_mixed_sections_take_the_general_path() {
        let spring = TopBoundary::Spring {
            stiffness_n_m: 1e6,
            damping_n_s_m: 0.0,
        };
        assert!(UniformChain::of(&model(10.0, 10, MassMatrix::Mixed, spring)).is_none());
        let body = Section {
            area_m2: 0.02,
            ..paper_section(1.0)
        };
        let string = DrillString::new(vec![paper_section(10.0), body]).unwrap();
        let m = FeModel::new(
            Mesh::build(&string, MeshResolution::Elements(22)),
            MassMatrix::Mixed,
            TopBoundary::Free,
        );
        assert!(UniformChain::of(&m).is_none());
    }
}
