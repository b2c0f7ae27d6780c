//! The damping model of the string: the `c u_t` term of Eq. 1 (`docs/physics.md` §1) and its
//! generalisations, as the FE model and the modal solutions use it. The scenario's `[damping]`
//! table is validated into this type (`crate::scenario`).

/// Damping model of the string (the `c` of Eq. 1 and its generalisations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Damping {
    /// Undamped.
    None,
    /// The paper's constant modal damping ratio `zeta` for every elastic mode.
    Modal {
        /// Ratio `zeta` (dimensionless).
        ratio: f64,
    },
    /// Rayleigh damping `C = alpha M + beta K`, `zeta(omega) = alpha/(2 omega) + beta omega/2`.
    Rayleigh {
        /// Mass-proportional coefficient in 1/s.
        alpha_per_s: f64,
        /// Stiffness-proportional coefficient in s.
        beta_s: f64,
    },
    /// Viscous damping `c` per unit length of Eq. 1 in N s/m², `C = (c / (rho S)) M_consistent`.
    Viscous {
        /// `c` in N s/m².
        c_n_s_m2: f64,
    },
}
