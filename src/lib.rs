//! dthsim: axial vibration of a down-the-hole hammer (DTH) drill string.
//!
//! The physics is that of Bu, Li, Sun and Xia, *Arithmetic solution for the axial vibration of
//! drill string coupling with a down-the-hole hammer in rock drilling*, J. Vibration and Control
//! 22(13), 2016: a free-free elastic rod (Eq. 1) struck at its bottom by a periodic impulse
//! (Eq. 22). The crate keeps model, excitation, method, driver and output apart.

pub mod analytic;
pub mod case;
pub mod commands;
pub mod contact;
pub mod discretisation;
pub mod excitation;
pub mod fatigue;
pub mod modal;
pub mod model;
pub mod optim;
pub mod output;
pub mod plan;
pub mod reference;
pub mod scenario;
pub mod solver;
pub mod sweep;
pub mod validation;

pub use case::{run, Case, Options, Results};
