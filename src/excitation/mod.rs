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

mod series;

pub use series::{FourierSeries, PiecewisePolynomial, PolyPiece};
