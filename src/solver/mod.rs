//! Time-domain solver: integrates the FE model of Eq. (1) from rest under the bottom force
//! `F(t)` with the generalised-alpha family (Newmark, average acceleration by default; central
//! difference), and reports the motion relative to the rigid-body motion, stresses, probes and
//! the energy ledger to an [`Observer`].
//!
//! # Two formulations
//!
//! * **Physical coordinates** for no damping, Rayleigh damping `C = alpha M + beta K`, viscous
//!   damping (Eq. 1's `c`: `C = (c / (rho S)) M_consistent`) and a top dashpot: every matrix is
//!   tridiagonal, `S` is factorised once (`L D L^T`) and a step costs `O(n)`.
//! * **Modal coordinates** for the paper's constant modal damping ratio. `C = M Phi diag(2 zeta
//!   omega_j) Phi^T M` is dense, so the system is transformed with the *complete* set of FE modes
//!   (`u = Phi q`, `Phi^T M Phi = I`): `q'' + diag(2 zeta omega) q' + diag(omega²) q = Phi^T b F`.
//!   The same integrator then runs on a diagonal system, exactly equivalent to integrating the
//!   full physical system with that dense `C`. Every FE mode gets the ratio `zeta` (no
//!   truncation, so there are no modes "above" it); the rigid-body mode gets none. The basis
//!   comes from [`crate::modal::pencil`] in `O(n²)` time, keeping only the rows the output needs
//!   (probes, bottom, top, field nodes: `O(n)` per row per sample). Proportional damping
//!   (Rayleigh: mode `j` gets `alpha + beta omega_j²`; viscous with a consistent mass of uniform
//!   `rho S`: `c / (rho S)`; none) runs in modal coordinates too when the cost model of
//!   [`EngineOptions`] says it is cheaper; a top dashpot keeps the physical formulation.
//! * **Exact jumps** (`jump`, `docs/physics.md` §6 "Finite elements and time integration"): in
//!   modal coordinates under Newmark, while the prescribed force is zero at every step time,
//!   each mode follows a fixed affine 2x2 recurrence; the engine jumps from output to output
//!   with precomputed powers (energy ledger included) and steps only while the force acts.
//!   The prescribed history is scanned at the step times, which is exactly what the stepped
//!   run samples, so no support information is needed from the caller. Contact
//!   (`Forcing::Coupled`) steps every step.

//! # Relative motion
//!
//! With a free top the string moves as a whole under the mean force. The rigid-body
//! displacement is the mass-weighted mean `U = 1^T M u / m`; the relative motion is `u - U` and
//! the kinetic energy splits exactly into `m V² / 2` and the relative part.

mod dots;
mod driver;
mod envelope;
pub mod exact;
mod extrema;
mod extrema_kernels;
pub(crate) mod field_dct;
mod jump;
mod kernels;
mod phasor;
pub mod stepper;
pub mod tridiag;

pub use driver::{
    field_nodes, modal_setup_estimate, simulate, simulate_driven, simulate_engine,
    simulate_with_modes, validate, EngineOptions, EnvelopeRecord, ExtremaRecord, FieldFrame,
    Forcing, FormulationChoice, Observer, ObserverError, ObserverResult, ProbeSpec, RunSpec,
    RunStats, Sample, Simulation, SolverError, StopFlag, StopReason, ENERGY_GUARD, MAX_MODAL_DOFS,
};
pub use extrema::verify_extrema_bounds;
pub use stepper::{AlphaParams, BottomLoad, LinearSystem, Method, State, Stepper};
pub use tridiag::{Tri, TriLdl};
