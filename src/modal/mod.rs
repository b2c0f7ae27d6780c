//! Modal analysis: natural frequencies and mass-normalised mode shapes.
//!
//! * [`fe`]: the generalised symmetric eigenproblem `K phi = omega² M phi` of the assembled FE
//!   system (faer), with `phi^T M phi = I` and the rigid-body mode identified.
//! * [`pencil`]: the same basis in `O(n²)` time by Sturm bisection and the twisted
//!   factorisation of the tridiagonal pencil, keeping only chosen functionals of each mode.
//! * [`exact`]: the continuous rod's frequencies for a uniform string (paper Eqs. 15 and 26:
//!   free-free `f_i = i a / (2 l)`), and for the fixed and spring tops.

pub mod exact;
pub mod fe;
pub mod pencil;
pub mod sturm;
pub(crate) mod uniform;

pub use exact::exact_frequencies_hz;
pub use fe::{FeModes, ModalError};
pub use sturm::lowest_eigenvalues;

/// The lowest `count` elastic natural frequencies of the FE model in Hz (rigid-body mode left
/// out), by Sturm bisection: `O(n)` per bisection step, accurate for the low modes of fine meshes.
pub fn elastic_frequencies_hz(model: &crate::model::FeModel, count: usize) -> Vec<f64> {
    let extra = usize::from(model.has_rigid_body_mode());
    let lams = lowest_eigenvalues(model, count + extra);
    lams.into_iter()
        .skip(extra)
        .map(|l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
        .collect()
}
