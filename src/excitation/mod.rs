//! Excitation: the force history `F(t)` that drives the bottom of the string (paper §3,
//! Eqs. 22-23).
//!
//! # Sign convention (the one place it is defined)
//!
//! `F(t)` is the paper's force: it enters the FE load vector as `+F(t)` on the bottom node, i.e.
//! along `+x` (downwards, `x` runs from the top of the string to the bottom). This is the
//! natural boundary condition `E S u_x(l, t) = F(t)` of the paper's Eq. (14): a positive force
//! produces positive (tensile, by the convention `sigma = E u_x`) stress at the bottom in the
//! quasi-static limit. Because the model is linear, reversing the sign of `F` reverses the
//! response and leaves every peak-to-peak figure unchanged.
//!
//! # Layout
//!
//! - `spec`: the `[excitation]` scenario table (serde) and its validation into an [`Excitation`].
//! - `history`: [`Excitation`], the validated history (evaluation, period, impulse, spectrum).
//! - `series` (shared contract), `piecewise`, `fourier`: piecewise polynomials with exact
//!   Fourier coefficients (Eq. 23) and the evaluation of a truncated series (Eq. 23a).
//! - `quadrature`: Gauss-Legendre rules and numerical Fourier coefficients.
//! - `tabulated`: CSV force tables, linearly interpolated.
//! - `report`: what `dthsim impulse` prints and writes.

mod error;
mod fourier;
mod history;
pub mod jitter;
mod piecewise;
pub mod quadrature;
pub mod report;
mod series;
pub mod spec;
pub mod tabulated;

pub use error::ExcitationError;
pub use history::Excitation;
pub use piecewise::{poly_derivative, poly_eval, poly_shift, poly_sign_changes};
pub use report::{
    impulse_report, write_pulse_plot, write_spectrum_csv, HarmonicLine, ImpulseReport,
    DEFAULT_HARMONICS,
};
pub use series::{FourierSeries, PiecewisePolynomial, PolyPiece};
pub use spec::{ExcitationSpec, PieceSpec, SpecContext};
