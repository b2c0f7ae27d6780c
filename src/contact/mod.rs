//! The piston-bit-rock contact model at the bottom node (paper §3.1; docs/physics.md §7): the
//! force on the string comes out of a one-dimensional percussive model solved together with
//! the string in every time step, instead of the prescribed Eq. 22.
//!
//! # The model
//!
//! Three bodies along `x` (downwards, as the string): the **piston** (striker), the **bit**
//! and the **rock**; the string's bottom end sits on the bit's top face (the hammer casing /
//! chuck shoulder). Each body is a rigid mass or an elastic rod (FE, consistent mass), all
//! integrated with average-acceleration Newmark like the string (`body`). Interfaces:
//!
//! ```text
//! piston-bit:  delta_a  = u_piston,bottom - u_bit,top - gap_a   F_a  = max(0, k_a delta_a  + c_a d(delta_a)/dt)  if delta_a  > 0
//! bit-string:  delta_bs = u_string,bottom - u_bit,top - gap_bs  F_bs = max(0, k_bs delta_bs + c_bs d(delta_bs)/dt) if delta_bs > 0
//! bit-rock:    w = u_bit,bottom, Lundberg's bilinear law F_b(w) with permanent penetration (see rock)
//! ```
//!
//! The bit carries `+F_a` and `+F_bs` (downwards) on its top face and `-F_b` on its bottom face;
//! the piston carries `-F_a`; the string's bottom node carries `-F_bs`.
//!
//! # Sign convention and the paper's force
//!
//! The value returned to the solver is the force ON the string's bottom node along `+x`
//! (docs/physics.md §3, `crate::excitation`): `F_string = -F_bs <= 0`, the bit pushing the string
//! up. The paper's effective force is `F = F_b - F_a` (rock force minus piston force, positive
//! when the bit is driven into the bottom of the string), and only its positive part acts. For a
//! point-mass bit, `F_bs = F_b - F_a - m_bit a_bit` and, where the bit's inertia is negligible,
//! `F_bs ~ max(F_b - F_a, 0)`: the paper's positive `F(t)` corresponds to `-F_string` here. The
//! string is linear, so the opposite sign only mirrors the response (the peak-to-peak figures
//! are equal); `calibrate` compares `-F_string` with Eq. 22.
//!
//! # Two ways to load the string (`contact.string_load`)
//!
//! - `"contact"` (default, [`StringLoad::Contact`]): two-way, through the bit-string penalty
//!   contact above. The string feels the bit only where the bit is driven up against it, i.e.
//!   on the bit's rebound from the rock, and the string's motion acts back on the bit; momentum
//!   and energy balance across the interface.
//! - `"net_force"` ([`StringLoad::NetForce`]): the paper's own definition (§3.1). The train
//!   runs without the string ("for a certain piston-bit-rock system and impact frequency, the
//!   length of drill string has no influence on it") and the string's bottom node carries the
//!   positive part of the net axial force on the bit, `F_bs = max(F_b - F_a, 0)`, upwards.
//!   One-way: the bit does not feel the string, so the work done on the string is not taken
//!   from the train; `[contact.bit_string]` is not used. The bit rebounds freely after the blow
//!   and is put back at rest on the (advanced) hole bottom at the next launch; its remaining
//!   energy is booked as removed like the piston's.
//!
//! With the paper's own rigid bit, the net force is `m_bit a_bit`: its positive part is the
//! rock stopping the bit and throwing it back, so its impulse can reach twice the bit's
//! momentum, where the shoulder contact only passes on the rebound. This is why the paper's
//! pulse (130 N s from a piston of about 75 N s) is reachable with `"net_force"` and not with
//! `"contact"` (see `dthsim calibrate`).
//!
//! # Blows and the return stroke
//!
//! Blow `n` (1-based) starts at `t = (n - 1) T`. The return stroke is not simulated: at each
//! launch the piston's remaining kinetic and strain energy (its rebound, reported per blow) is
//! removed, and the piston is placed as an unstrained body with its bottom face at the closure
//! `delta_a = -gap_a` from the bit's current top face, moving at the impact velocity (paper:
//! 7.2 m/s). This stands for the air cycle that stops the rebounding piston, drives it back
//! up and accelerates it again; its duration and the air pressure on the casing are not
//! modelled. At the same instant the rock under the bit is renewed (Lundberg's indexing): the
//! hole bottom advances to the permanent penetration of the previous blow.
//!
//! # Coupling
//!
//! Within a step the string's bottom node is affine in its force (`u = u0 + gu F`,
//! `crate::solver::BottomLoad`), so the whole step is a piecewise-linear problem in the three
//! forces, solved exactly by an active-set iteration ([`model`]). With average acceleration
//! for the string too, the discrete energy balance of the linear parts is exact (trapezoidal
//! work of the contact forces); an opening or closing inside a step costs at most
//! `k (v dt)² / 8` of energy (the penalty spring switched at a step end instead of at the
//! crossing).

mod body;
pub mod check;
mod error;
pub mod model;
mod rock;
pub mod spec;

pub use check::{
    check_lines, resolution_warnings, striker_advice, striker_duration_error, striker_edges,
    striker_elements, striker_force, striker_mesh, striker_release_delay, striker_ring,
    striker_rise_steps,
};
pub use error::ContactError;
pub use model::{
    BlowSummary, ContactEvent, ContactLedger, ContactModel, ContactRecord, ContactState,
    ContactStats, Interface, StringEnd, StringEnergy, TotalLedger, MAX_CLOSINGS_PER_BLOW,
};
pub use spec::{rod_on_rod_stiffness_n_m, BodySpec, ContactLaw, ContactSpec, RockLaw, StringLoad};
