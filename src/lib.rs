//! dthsim: axial vibration of a down-the-hole hammer (DTH) drill string.
//!
//! The physics is that of Bu, Li, Sun and Xia, *Arithmetic solution for the axial vibration of
//! drill string coupling with a down-the-hole hammer in rock drilling*, J. Vibration and Control
//! 22(13), 2016: a free-free elastic rod (Eq. 1) struck at its bottom by a periodic impulse
//! (Eq. 22). The physics and numerics the code relies on are in `docs/physics.md`.
//!
//! # Structure
//!
//! The modules follow the path from a scenario file to a result:
//!
//! * **input**: [`scenario`] parses and validates a TOML file into domain types (one function
//!   per table); [`excitation`] holds the force histories and their Fourier series.
//! * **case**: [`case`] is the one place where a [`scenario::Scenario`] becomes something
//!   runnable (`Case::from_scenario`: the discretisation plan of [`discretisation`], the FE
//!   model, the forcing — prescribed history or contact model — and the probes). Every command
//!   and study builds its run through it; [`run`] is the one-call API.
//! * **model**: [`model`] (sections, mesh, element matrices, assembly, the damping model),
//!   [`modal`] (FE and exact modes), [`contact`] (the piston-bit-rock model).
//! * **solver**: [`solver`] integrates in time; the integration method is one enum,
//!   [`solver::Method`], from the scenario to the kernel, and the stepper's kernel is one enum.
//!   [`analytic`] holds the analytic modal solutions the solver is checked against.
//! * **studies**: [`sweep`], [`validation`], [`plan`] with [`fatigue`], and [`optim`] (the
//!   minimiser of `calibrate`) run many cases, each through [`case`].
//! * **output**: [`output`] writes MCAP files (Foxglove), safe output files, the x-t diagram and
//!   the live stream.
//! * **commands**: [`commands`] holds one module per subcommand (what the CLI prints, as library
//!   functions); `main.rs` is only the clap parser. Nothing below the command layer imports it.
//!
//! [`alloc`] holds the global allocator the binaries install (blocks of 1 KiB and more aligned
//! to a cache line, so the engine's vector loads do not depend on what was allocated first).
//!
//! [`reference`](mod@reference) holds the reference problems (the paper's rod and pulse, d'Alembert's
//! half-sine) shared by the unit tests, the integration tests and the benches.

#![warn(clippy::too_many_lines)]

pub mod alloc;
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
