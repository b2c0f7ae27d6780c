//! Element matrices of the linear two-node bar (Galerkin discretisation of Eq. 1).
//!
//! Weak form of `rho S u_tt - (E S u_x)_x = f`: for test functions `w`,
//! `∫ rho S w u_tt dx + ∫ E S w_x u_x dx = ∫ w f dx + [w E S u_x]`. Linear shape functions on an
//! element of length `h` give
//!
//! * stiffness `K_e = (E S / h) [[1, -1], [-1, 1]]`,
//! * consistent mass `M_e = (rho S h / 6) [[2, 1], [1, 2]]`,
//! * lumped (row-sum) mass `M_e = (rho S h / 2) I`,
//! * mixed mass, the average of the two, `(rho S h / 12) [[5, 1], [1, 5]]`.
//!
//! Frequency errors of a wave with `theta = k h` (docs/physics.md §6): consistent `+theta²/24`,
//! lumped `-theta²/24`, mixed `-theta⁴/480`.

use nalgebra::Matrix2;

use super::mesh::Element;

/// Choice of element mass matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MassMatrix {
    /// Consistent (Galerkin) mass; frequencies too high by `theta²/24`.
    Consistent,
    /// Lumped (diagonal) mass; frequencies too low by `theta²/24`.
    Lumped,
    /// Average of consistent and lumped; fourth-order accurate frequencies.
    Mixed,
}

impl MassMatrix {
    /// Name as written in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            MassMatrix::Consistent => "consistent",
            MassMatrix::Lumped => "lumped",
            MassMatrix::Mixed => "mixed",
        }
    }
    /// Leading relative frequency error of a wave with `theta = k h` (dimensionless).
    pub fn dispersion_error(self, theta: f64) -> f64 {
        match self {
            MassMatrix::Consistent => theta * theta / 24.0,
            MassMatrix::Lumped => -theta * theta / 24.0,
            MassMatrix::Mixed => -theta.powi(4) / 480.0,
        }
    }
}

/// Element stiffness matrix in N/m.
pub fn stiffness(e: &Element) -> Matrix2<f64> {
    let k = e.axial_stiffness_n / e.length_m;
    Matrix2::new(k, -k, -k, k)
}

/// Element mass matrix in kg.
pub fn mass(e: &Element, kind: MassMatrix) -> Matrix2<f64> {
    let m = e.mass_per_length_kg_m * e.length_m;
    match kind {
        MassMatrix::Consistent => Matrix2::new(2.0, 1.0, 1.0, 2.0) * (m / 6.0),
        MassMatrix::Lumped => Matrix2::new(1.0, 0.0, 0.0, 1.0) * (m / 2.0),
        MassMatrix::Mixed => Matrix2::new(5.0, 1.0, 1.0, 5.0) * (m / 12.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_matrices_have_the_right_totals() {
        let e = Element {
            length_m: 2.0,
            axial_stiffness_n: 10.0,
            mass_per_length_kg_m: 3.0,
            youngs_modulus_pa: 1.0,
            section: 0,
        };
        for kind in [
            MassMatrix::Consistent,
            MassMatrix::Lumped,
            MassMatrix::Mixed,
        ] {
            let m = mass(&e, kind);
            assert!((m.sum() - 6.0).abs() < 1e-14, "{kind:?}");
            assert_eq!(m, m.transpose());
        }
        let k = stiffness(&e);
        assert!((k * nalgebra::Vector2::new(1.0, 1.0)).norm() == 0.0);
        assert_eq!(k[(0, 0)], 5.0);
    }
}
