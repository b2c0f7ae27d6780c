//! The exact time integrator (`integration.method = "exact"`, `docs/physics.md` §6.1): the FE
//! semi-discrete system `M u'' + C u' + K u = b F(t) + f_feed` integrated with no time error,
//! mode by mode, for a prescribed history that is piecewise polynomial (the paper's pulse,
//! any `kind = "piecewise"` table, rectangular and trapezoidal pulses, a CSV table linearly
//! interpolated).
//!
//! # Equations
//!
//! With the complete M-orthonormal FE basis (`u = Phi q`, [`crate::modal::pencil`]) and a
//! proportional damping (`c_j = 2 zeta omega_j`, `alpha + beta omega_j²` or `c / (rho S)`),
//! every mode obeys `q'' + c q' + omega² q = b_j F(t) + g_j` (`b_j = phi_j(bottom)`,
//! `g_j = phi_j(top) f_feed`). Let `r1, r2` be the roots of `s² + c s + omega² = 0`. The
//! characteristic variables `y1 = q' - r2 q`, `y2 = q' - r1 q` decouple it:
//! `y_i' = r_i y_i + P(s)`, where `P` is the mode's forcing on an interval of length `h` in
//! the local time `s` (a polynomial: `b_j` times the piece of `F` shifted to the interval's
//! start, plus `g_j`). Exactly (variation of constants, `phi_k` the exponential-integrator
//! functions `phi_0 = e^z`, `phi_{k+1}(z) = (phi_k(z) - 1/k!) / z`):
//!
//! ```text
//! y_i(h) = e^{r_i h} y_i(0) + sum_k P_k k! h^{k+1} phi_{k+1}(r_i h),
//! q = (y1 - y2) / (r1 - r2),   q' = (r1 y1 - r2 y2) / (r1 - r2).
//! ```
//!
//! An underdamped mode has `r2 = conj(r1)`, so `y2 = conj(y1)`: one complex number per mode,
//! `q = Im(y1) / Im(r1)`, `q' = Im(r1 y1) / Im(r1)`. A mode with `omega = c = 0` (the
//! rigid-body mode under modal damping or none) has `q'' = P`: integrated as a polynomial. A
//! mode within `1e-6` (relative) of critical damping is refused (the formula divides by
//! `r1 - r2`).
//!
//! While `F = 0` the map over `m` grid steps is the same affine map every time: it is
//! computed once per distinct `m` (the sample interval, one step in a dense window) and the
//! integrator jumps from output to output in `O(modes)` per output. Intervals that start or
//! end at a piece boundary get their own map. The same holds where `F` acts: on an interval
//! of `m` whole grid steps the update is linear in the Taylor-shifted coefficients `S_k` of
//! the piece, `y <- e^{r h} y + g_j h phi_1 + b_j sum_k S_k k! h^{k+1} phi_{k+1}(r h)`, so the
//! per-mode factors (and the work's, summed over the modes where they do not involve the
//! state) are computed once per `(m, coefficient count)` and reused for every pulse, whatever
//! its offset on the grid; intervals that start or end inside an output interval are
//! evaluated afresh. `phi_k(z)` is summed as a Taylor series for `|z| <= 2` (25 terms,
//! truncation below 1e-17) and by the upward recurrence above for `|z| > 2` (where it is
//! stable).
//!
//! # Energy ledger
//!
//! Kinetic and strain energies are the modal sums `q'²/2`, `omega² q²/2`. The work of `F` is
//! exact: `int F q' ds` over each interval where `F` acts, from the closed-form moments
//! `int_0^h s^i e^{r s} ds` and `int_0^h s^i s^{k+1} phi_{k+1}(r s) ds` (series for
//! `|r h| <= 2`, recurrence above); the feed force's work is `f_feed (u_top(t) - u_top(0))`.
//! The dissipated energy is the exact identity `work - kinetic - strain` (every mode's
//! energy equation holds exactly for the exact solution), so the residual column is rounding
//! only and carries no check of its own; the checks of this integrator are its agreement with
//! the FE frequency domain and the Newmark runs (`tests/exact_method.rs`).
//!
//! Output times are the run's step grid (`t = k dt`, the plan's step), so samples and field
//! frames come at the same times as a Newmark run of the same plan; `dt` carries no error.

use std::sync::atomic::Ordering;
use std::time::Instant;

use nalgebra::Complex;

use super::driver::{
    field_nodes, FieldFrame, Observer, RunSpec, RunStats, Sample, SolverError, StopFlag,
    MAX_MODAL_DOFS,
};
use crate::excitation::PiecewisePolynomial;
use crate::modal::pencil::{modal_rows, Functional, ModalRows};
use crate::model::{FeModel, MassMatrix, TopBoundary};
use crate::scenario::Damping;

type C = Complex<f64>;

/// Highest polynomial degree of a piece the exact integrator accepts.
pub const MAX_EXACT_DEGREE: usize = 8;
const NK: usize = MAX_EXACT_DEGREE + 2;
/// `|z|` up to which `phi_k(z)` and the moments are summed as series.
const SERIES_RADIUS: f64 = 2.0;
const SERIES_TERMS: usize = 25;

fn unsupported(what: impl Into<String>, allowed: &str) -> SolverError {
    SolverError::ExactUnsupported {
        what: what.into(),
        allowed: allowed.into(),
    }
}

/// How a mode is integrated.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// Complex conjugate roots (underdamped or undamped): `y2 = conj(y1)`.
    Pair,
    /// Distinct real roots (overdamped; a damped rigid-body mode).
    Real,
    /// `omega = c = 0`: `q'' = P`.
    Double0,
}

#[derive(Debug, Clone, Copy)]
struct ModeC {
    r1: C,
    r2: C,
    kind: Kind,
    /// `phi_j(bottom)`.
    b: f64,
    /// `phi_j(top) f_feed`.
    g: f64,
    w2: f64,
    c: f64,
    /// `1 / Im(r1)` (pairs).
    inv_im: f64,
}

/// The modal damping `c_j` of each mode, or an error naming the damping that is not
/// proportional (the same cases as the Newmark engine: a top dashpot, viscous damping with a
/// non-consistent mass or a varying `rho S`).
fn modal_damping(
    model: &FeModel,
    damping: &Damping,
    w: &[f64],
    rigid: Option<usize>,
) -> Result<Vec<f64>, SolverError> {
    let allowed = "a proportional damping: modal, rayleigh, none, or viscous with mesh.mass = \"consistent\" and one rho S";
    if let TopBoundary::Spring { damping_n_s_m, .. } = model.top() {
        if damping_n_s_m != 0.0 && !matches!(damping, Damping::Modal { .. }) {
            return Err(unsupported(
                format!("top damping {damping_n_s_m} N s/m is not proportional"),
                allowed,
            ));
        }
    }
    let per = |f: &dyn Fn(f64, bool) -> f64| -> Vec<f64> {
        w.iter()
            .enumerate()
            .map(|(j, &wj)| f(wj, Some(j) == rigid))
            .collect()
    };
    Ok(match *damping {
        Damping::Modal { ratio } => per(&|wj, r| if r { 0.0 } else { 2.0 * ratio * wj }),
        Damping::None => per(&|_, _| 0.0),
        Damping::Rayleigh {
            alpha_per_s,
            beta_s,
        } => per(&|wj, _| alpha_per_s + beta_s * wj * wj),
        Damping::Viscous { c_n_s_m2 } => {
            let els = model.mesh().elements();
            let rho_s = els.first().map_or(0.0, |e| e.mass_per_length_kg_m);
            let uniform = els
                .iter()
                .all(|e| (e.mass_per_length_kg_m - rho_s).abs() <= 1e-12 * rho_s.abs());
            if !(model.mass_kind() == MassMatrix::Consistent && uniform && rho_s > 0.0) {
                return Err(unsupported(
                    format!(
                        "viscous damping with mesh.mass = \"{}\"{} is not proportional",
                        model.mass_kind().name(),
                        if uniform { "" } else { " and a varying rho S" }
                    ),
                    allowed,
                ));
            }
            per(&|_, _| c_n_s_m2 / rho_s)
        }
    })
}

/// Roots and kind of each mode.
fn mode_constants(
    w: &[f64],
    c: &[f64],
    rigid: Option<usize>,
    rows: &ModalRows,
    feed: f64,
) -> Result<Vec<ModeC>, SolverError> {
    let mut out = Vec::with_capacity(w.len());
    for j in 0..w.len() {
        let wj = if Some(j) == rigid { 0.0 } else { w[j] };
        let (w2, cj) = (wj * wj, c[j]);
        let (b, g) = (rows.row(0)[j], rows.row(1)[j] * feed);
        let disc = cj * cj - 4.0 * w2;
        let (r1, r2, kind) = if w2 == 0.0 && cj == 0.0 {
            (C::new(0.0, 0.0), C::new(0.0, 0.0), Kind::Double0)
        } else if disc < 0.0 {
            let im = 0.5 * (-disc).sqrt();
            (C::new(-0.5 * cj, im), C::new(-0.5 * cj, -im), Kind::Pair)
        } else {
            let a = -0.5 * (cj + disc.sqrt());
            (
                C::new(a, 0.0),
                C::new(if a != 0.0 { w2 / a } else { 0.0 }, 0.0),
                Kind::Real,
            )
        };
        if kind != Kind::Double0 && (r1 - r2).norm() <= 1e-6 * r1.norm().max(r2.norm()) {
            return Err(unsupported(
                format!(
                    "mode {j} ({:.4} Hz, c = {cj:e} 1/s) is critically damped to 1e-6",
                    wj / (2.0 * std::f64::consts::PI)
                ),
                "damping that keeps every mode away from critical (c != 2 omega)",
            ));
        }
        out.push(ModeC {
            r1,
            r2,
            kind,
            b,
            g,
            w2,
            c: cj,
            inv_im: if kind == Kind::Pair { 1.0 / r1.im } else { 0.0 },
        });
    }
    Ok(out)
}

/// `phi_0(z) ..= phi_kmax(z)` into `out`.
fn phis(z: C, kmax: usize, out: &mut [C; NK + 1]) {
    if z.norm() <= SERIES_RADIUS {
        // phi_k(z) = sum_m z^m / (m + k)!, from the powers of z (real-coefficient sums).
        let zp = powers(z);
        for (k, o) in out.iter_mut().enumerate().take(kmax + 1) {
            *o = series(&zp, &PHI_COEF[k]);
        }
    } else {
        let iz = z.inv();
        out[0] = z.exp();
        for k in 0..kmax {
            out[k + 1] = (out[k] - RECIP_FACT[k]) * iz;
        }
    }
}

/// `1 / k!` for `k < 48`.
const RECIP_FACT: [f64; 48] = {
    let mut t = [1.0; 48];
    let mut k = 1;
    while k < 48 {
        t[k] = t[k - 1] / k as f64;
        k += 1;
    }
    t
};

/// Series coefficients of `phi_k`: `PHI_COEF[k][m] = 1 / (m + k)!`.
const PHI_COEF: [[f64; SERIES_TERMS]; NK + 1] = {
    let mut t = [[0.0; SERIES_TERMS]; NK + 1];
    let mut k = 0;
    while k <= NK {
        let mut m = 0;
        while m < SERIES_TERMS {
            t[k][m] = RECIP_FACT[m + k];
            m += 1;
        }
        k += 1;
    }
    t
};

/// Series coefficients of the moments: `JM_COEF[i][m] = 1 / (m! (m + i + 1))` and
/// `IM_COEF[i][k][m] = 1 / ((m + k + 1)! (m + k + i + 2))` (see [`moments`]).
const JM_COEF: [[f64; SERIES_TERMS]; NK] = {
    let mut t = [[0.0; SERIES_TERMS]; NK];
    let mut i = 0;
    while i < NK {
        let mut m = 0;
        while m < SERIES_TERMS {
            t[i][m] = RECIP_FACT[m] / (m + i + 1) as f64;
            m += 1;
        }
        i += 1;
    }
    t
};

static IM_COEF: [[[f64; SERIES_TERMS]; NK]; NK] = {
    let mut t = [[[0.0; SERIES_TERMS]; NK]; NK];
    let mut i = 0;
    while i < NK {
        let mut k = 0;
        while k < NK {
            let mut m = 0;
            while m < SERIES_TERMS {
                t[i][k][m] = RECIP_FACT[m + k + 1] / (m + k + i + 2) as f64;
                m += 1;
            }
            k += 1;
        }
        i += 1;
    }
    t
};

/// `z^0 ..= z^(SERIES_TERMS - 1)`, split into real and imaginary parts.
#[inline]
fn powers(z: C) -> ([f64; SERIES_TERMS], [f64; SERIES_TERMS]) {
    let (mut re, mut im) = ([0.0; SERIES_TERMS], [0.0; SERIES_TERMS]);
    let mut zm = C::new(1.0, 0.0);
    for m in 0..SERIES_TERMS {
        re[m] = zm.re;
        im[m] = zm.im;
        zm *= z;
    }
    (re, im)
}

/// `sum_m c[m] z^m` from the powers of `z`.
#[inline]
fn series(zp: &([f64; SERIES_TERMS], [f64; SERIES_TERMS]), c: &[f64; SERIES_TERMS]) -> C {
    let (mut re, mut im) = (0.0, 0.0);
    for ((&cm, &zr), &zi) in c.iter().zip(&zp.0).zip(&zp.1) {
        re += cm * zr;
        im += cm * zi;
    }
    C::new(re, im)
}

#[inline]
fn factorial(k: usize) -> f64 {
    FACTORIALS[k]
}

/// `k!` for `k < 48`.
const FACTORIALS: [f64; 48] = {
    let mut t = [1.0; 48];
    let mut k = 1;
    while k < 48 {
        t[k] = t[k - 1] * k as f64;
        k += 1;
    }
    t
};

/// Scaled moments for `z = r h` (`ez = e^z`): `jm[i] = h^{-(i+1)} int_0^h s^i e^{r s} ds` and
/// `im[i][k] = h^{-(i+k+2)} int_0^h s^i s^{k+1} phi_{k+1}(r s) ds`, `i, k <= deg`.
#[allow(clippy::needless_range_loop)]
fn moments(z: C, ez: C, deg: usize, jm: &mut [C; NK], im: &mut [[C; NK]; NK]) {
    if z.norm() <= SERIES_RADIUS {
        let zp = powers(z);
        for i in 0..=deg {
            // sum_m z^m / (m! (m + i + 1))
            jm[i] = series(&zp, &JM_COEF[i]);
            for k in 0..=deg {
                // sum_m z^m / ((m + k + 1)! (m + k + i + 2))
                im[i][k] = series(&zp, &IM_COEF[i][k]);
            }
        }
    } else {
        let iz = z.inv();
        jm[0] = (ez - 1.0) * iz;
        for i in 1..=deg {
            jm[i] = (ez - jm[i - 1] * i as f64) * iz;
        }
        for i in 0..=deg {
            let mut izk1 = iz; // z^{-(k+1)}
            let mut head = C::new(0.0, 0.0);
            let mut zm = C::new(1.0, 0.0);
            for k in 0..=deg {
                head += zm * (RECIP_FACT[k] / (k + i + 1) as f64);
                zm *= z;
                im[i][k] = (jm[i] - head) * izk1;
                izk1 *= iz;
            }
        }
    }
}

/// Integration of one channel `y' = r y + P(s)` over `h` (and, when `phat` is not empty, the
/// integral `int_0^h phat(s) y(s) ds`). Returns `(y(h), integral)`.
#[allow(clippy::too_many_arguments)]
fn channel(
    r: C,
    y0: C,
    p: &[f64],
    phat: &[f64],
    h: f64,
    ph: &mut [C; NK + 1],
    jm: &mut [C; NK],
    im: &mut [[C; NK]; NK],
) -> (C, C) {
    let z = r * h;
    let deg = p.len().max(phat.len()).saturating_sub(1);
    phis(z, deg + 1, ph);
    let mut y = ph[0] * y0;
    let mut hk1 = h; // h^{k+1}
    for (k, &pk) in p.iter().enumerate() {
        y += ph[k + 1] * (pk * factorial(k) * hk1);
        hk1 *= h;
    }
    if phat.is_empty() {
        return (y, C::new(0.0, 0.0));
    }
    moments(z, ph[0], deg, jm, im);
    let mut a = C::new(0.0, 0.0);
    let mut hi1 = h;
    for (i, &pi) in phat.iter().enumerate() {
        a += y0 * jm[i] * (pi * hi1);
        let mut hik2 = hi1 * h;
        for (k, &pk) in p.iter().enumerate() {
            a += im[i][k] * (pk * factorial(k) * pi * hik2);
            hik2 *= h;
        }
        hi1 *= h;
    }
    (y, a)
}

/// Advances mode `m`'s state `(y1, y2)` over `h` under the polynomial forcing `p` (the mode's
/// whole forcing); `phat` is `b_j F` on the interval (empty where `F = 0`). Returns the work of
/// `F` on the mode, `int b_j F q' ds`.
#[allow(clippy::too_many_arguments)]
fn advance_mode(
    m: &ModeC,
    y1: &mut C,
    y2: &mut C,
    p: &[f64],
    phat: &[f64],
    h: f64,
    ws: &mut Scratch,
) -> f64 {
    match m.kind {
        Kind::Double0 => {
            let (q0, v0) = (y1.re, y2.re);
            let (mut q, mut v) = (q0 + v0 * h, v0);
            let mut hk = h;
            for (k, &pk) in p.iter().enumerate() {
                v += pk * hk / (k + 1) as f64;
                q += pk * hk * h / ((k + 1) * (k + 2)) as f64;
                hk *= h;
            }
            let mut work = 0.0;
            let mut hi1 = h;
            for (i, &pi) in phat.iter().enumerate() {
                work += v0 * pi * hi1 / (i + 1) as f64;
                let mut hik2 = hi1 * h;
                for (k, &pk) in p.iter().enumerate() {
                    work += pi * pk / (k + 1) as f64 * hik2 / (i + k + 2) as f64;
                    hik2 *= h;
                }
                hi1 *= h;
            }
            *y1 = C::new(q, 0.0);
            *y2 = C::new(v, 0.0);
            work
        }
        Kind::Pair => {
            let (y, a) = channel(m.r1, *y1, p, phat, h, &mut ws.ph, &mut ws.jm, &mut ws.im);
            *y1 = y;
            *y2 = y.conj();
            (m.r1 * a).im / m.r1.im
        }
        Kind::Real => {
            let (ya, a1) = channel(m.r1, *y1, p, phat, h, &mut ws.ph, &mut ws.jm, &mut ws.im);
            let (yb, a2) = channel(m.r2, *y2, p, phat, h, &mut ws.ph, &mut ws.jm, &mut ws.im);
            *y1 = ya;
            *y2 = yb;
            ((m.r1 * a1 - m.r2 * a2) / (m.r1 - m.r2)).re
        }
    }
}

/// `(q, q')` of a mode from its characteristic variables.
#[inline]
fn displacement_velocity(m: &ModeC, y1: C, y2: C) -> (f64, f64) {
    match m.kind {
        Kind::Double0 => (y1.re, y2.re),
        Kind::Pair => (y1.im * m.inv_im, (m.r1 * y1).im * m.inv_im),
        Kind::Real => {
            let d = m.r1 - m.r2;
            (((y1 - y2) / d).re, ((m.r1 * y1 - m.r2 * y2) / d).re)
        }
    }
}

struct Scratch {
    ph: [C; NK + 1],
    jm: [C; NK],
    im: [[C; NK]; NK],
    /// The mode's forcing polynomial and `b_j F` on the current interval.
    p: [f64; NK],
    phat: [f64; NK],
}

impl Scratch {
    fn new() -> Self {
        let z = C::new(0.0, 0.0);
        Self {
            ph: [z; NK + 1],
            jm: [z; NK],
            im: [[z; NK]; NK],
            p: [0.0; NK],
            phat: [0.0; NK],
        }
    }
}

/// Advances every mode over `h` under `F = ` the polynomial `s` (coefficients in the local
/// time, `len` of them), evaluating each mode's phi functions and moments (the uncached path).
/// Returns the work of `F`.
fn evaluate_forced(
    modes: &[ModeC],
    y1: &mut [C],
    y2: &mut [C],
    s: &[f64],
    h: f64,
    ws: &mut Scratch,
) -> f64 {
    let mut work = 0.0;
    for (j, m) in modes.iter().enumerate() {
        work += advance_forced(m, &mut y1[j], &mut y2[j], s, h, ws);
    }
    work
}

/// One mode of [`evaluate_forced`].
#[inline]
fn advance_forced(m: &ModeC, y1: &mut C, y2: &mut C, s: &[f64], h: f64, ws: &mut Scratch) -> f64 {
    let len = s.len();
    for (k, &sk) in s.iter().enumerate() {
        ws.phat[k] = m.b * sk;
        ws.p[k] = ws.phat[k];
    }
    ws.p[0] += m.g;
    let (p, phat) = (ws.p, ws.phat);
    advance_mode(m, y1, y2, &p[..len], &phat[..len], h, ws)
}

/// The modes that are not complex pairs (the rigid-body mode, overdamped modes): the maps
/// below handle pairs in one branch-free loop and these apart.
fn special_modes(modes: &[ModeC]) -> Vec<usize> {
    (0..modes.len())
        .filter(|&j| modes[j].kind != Kind::Pair)
        .collect()
}

/// The affine map of every mode over a force-free interval of `h` (only the feed force acts):
/// `y_i <- e[i] y_i + d[i]`, for both channels. Pairs in `e1, d1`; the special modes
/// ([`special_modes`]) have the identity there and their own map in `sp` (`e1, d1, e2, d2`).
struct FreeMap {
    e1: Vec<C>,
    d1: Vec<C>,
    sp: Vec<[C; 4]>,
}

impl FreeMap {
    fn new(n: usize, n_special: usize) -> Self {
        let z = C::new(0.0, 0.0);
        Self {
            e1: vec![z; n],
            d1: vec![z; n],
            sp: vec![[z; 4]; n_special],
        }
    }

    fn fill(&mut self, modes: &[ModeC], special: &[usize], h: f64, ws: &mut Scratch) {
        let (one, zero) = (C::new(1.0, 0.0), C::new(0.0, 0.0));
        for (j, m) in modes.iter().enumerate() {
            if m.kind == Kind::Pair {
                phis(m.r1 * h, 1, &mut ws.ph);
                self.e1[j] = ws.ph[0];
                self.d1[j] = ws.ph[1] * (m.g * h);
            } else {
                self.e1[j] = one;
                self.d1[j] = zero;
            }
        }
        for (s, &j) in special.iter().enumerate() {
            let m = &modes[j];
            self.sp[s] = if m.kind == Kind::Double0 {
                // Double0 keeps (q, q') in (y1.re, y2.re): a 2x2 map, see `apply`.
                [
                    C::new(h, 0.0),
                    C::new(0.5 * m.g * h * h, 0.0),
                    one,
                    C::new(m.g * h, 0.0),
                ]
            } else {
                phis(m.r1 * h, 1, &mut ws.ph);
                let (e1, d1) = (ws.ph[0], ws.ph[1] * (m.g * h));
                phis(m.r2 * h, 1, &mut ws.ph);
                [e1, d1, ws.ph[0], ws.ph[1] * (m.g * h)]
            };
        }
    }

    #[inline]
    fn apply(&self, modes: &[ModeC], special: &[usize], y1: &mut [C], y2: &mut [C]) {
        // y2 = conj(y1) is never read for a pair.
        for ((y, &e), &d) in y1.iter_mut().zip(&self.e1).zip(&self.d1) {
            *y = e * *y + d;
        }
        for (s, &j) in special.iter().enumerate() {
            let [e1, d1, e2, d2] = self.sp[s];
            if modes[j].kind == Kind::Double0 {
                let (q, v) = (y1[j].re, y2[j].re);
                y1[j] = C::new(q + e1.re * v + d1.re, 0.0);
                y2[j] = C::new(v + d2.re, 0.0);
            } else {
                y1[j] = e1 * y1[j] + d1;
                y2[j] = e2 * y2[j] + d2;
            }
        }
    }
}

/// The map of every pair over a forced interval of `h` whose force is a polynomial of `len`
/// coefficients `S_k` in the local time (any shift of the piece: the map does not depend on
/// it). Mode `j` (a pair): `y <- e y + d + sum_k S_k F'_k`, `F'_k = b_j k! h^{k+1}
/// phi_{k+1}(r h)`, `d = g_j h phi_1(r h)`; the work of `F` is
/// `Im(y0 sum_i S_i A'_i) + S^T B S + S . G`, `A'_i = b_j r h^{i+1} jm_i / Im(r)`, with the
/// mode-independent parts summed over the modes once:
/// `B_ik = sum_j b_j² Im(r im_ik) k! h^{i+k+2} / Im(r)`,
/// `G_i = sum_j b_j g_j Im(r im_i0) h^{i+2} / Im(r)` (the same terms as [`channel`],
/// regrouped). The special modes are left to [`advance_forced`].
struct ForcedMap {
    /// Steps of the interval and coefficient count: the cache key.
    key: (u64, usize),
    e: Vec<C>,
    d: Vec<C>,
    /// Per mode: `F'_0 .. F'_{len-1}`, then `A'_0 .. A'_{len-1}`.
    fa: Vec<C>,
    b: [[f64; NK]; NK],
    g: [f64; NK],
}

impl ForcedMap {
    fn new(modes: &[ModeC], key: (u64, usize), h: f64, ws: &mut Scratch) -> Self {
        let (nm, len) = (modes.len(), key.1);
        let z = C::new(0.0, 0.0);
        let mut map = Self {
            key,
            e: vec![C::new(1.0, 0.0); nm],
            d: vec![z; nm],
            fa: vec![z; nm * 2 * len],
            b: [[0.0; NK]; NK],
            g: [0.0; NK],
        };
        let deg = len - 1;
        for (j, m) in modes.iter().enumerate() {
            if m.kind != Kind::Pair {
                continue;
            }
            let zh = m.r1 * h;
            phis(zh, deg + 1, &mut ws.ph);
            moments(zh, ws.ph[0], deg, &mut ws.jm, &mut ws.im);
            map.e[j] = ws.ph[0];
            map.d[j] = ws.ph[1] * (m.g * h);
            let row = &mut map.fa[j * 2 * len..(j + 1) * 2 * len];
            let rs = m.r1 * (m.inv_im * m.b);
            let mut hk1 = h; // h^{k+1}
            for k in 0..len {
                row[k] = ws.ph[k + 1] * (m.b * factorial(k) * hk1);
                row[len + k] = ws.jm[k] * rs * hk1;
                hk1 *= h;
            }
            let mut hi1 = h;
            for i in 0..len {
                let mut hik2 = hi1 * h;
                for k in 0..len {
                    let t = (m.r1 * ws.im[i][k]).im * m.inv_im * factorial(k) * hik2;
                    map.b[i][k] += m.b * m.b * t;
                    if k == 0 {
                        map.g[i] += m.b * m.g * t;
                    }
                    hik2 *= h;
                }
                hi1 *= h;
            }
        }
        map
    }

    /// Applies the map with the local force coefficients `s` (`len` of them) and advances the
    /// special modes by evaluation; returns the work of `F`.
    #[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
    fn apply(
        &self,
        s: &[f64],
        h: f64,
        modes: &[ModeC],
        special: &[usize],
        y1: &mut [C],
        y2: &mut [C],
        ws: &mut Scratch,
    ) -> f64 {
        let len = self.key.1;
        let s = &s[..len];
        let mut work = 0.0;
        for (j, row) in self.fa.chunks_exact(2 * len).enumerate() {
            let y0 = y1[j];
            let (mut u, mut w) = (self.d[j], C::new(0.0, 0.0));
            for k in 0..len {
                u += row[k] * s[k];
                w += row[len + k] * s[k];
            }
            work += (y0 * w).im;
            y1[j] = self.e[j] * y0 + u;
        }
        for i in 0..len {
            let mut bi = self.g[i];
            for k in 0..len {
                bi += self.b[i][k] * s[k];
            }
            work += s[i] * bi;
        }
        for &j in special {
            work += advance_forced(&modes[j], &mut y1[j], &mut y2[j], s, h, ws);
        }
        work
    }
}

/// Where the force stands at the integrator's time: a cursor over the pieces of a periodic or
/// one-shot piecewise polynomial (period index and piece index, never re-derived from a
/// rounded time, so boundaries are crossed exactly once).
struct Cursor<'a> {
    f: &'a PiecewisePolynomial,
    period: u64,
    piece: usize,
    /// Inside piece `piece` (else in the gap before it).
    inside: bool,
}

impl Cursor<'_> {
    fn offset(&self) -> f64 {
        self.f.period_s.map_or(0.0, |t| self.period as f64 * t)
    }

    /// The current segment: `(start, end, coefficients or None for F = 0)`.
    fn segment(&self) -> (f64, f64, Option<&[f64]>) {
        let o = self.offset();
        let ps = &self.f.pieces;
        if self.piece >= ps.len() {
            // After the last piece of a one-shot history (periodic ones wrap in `advance`).
            return (f64::NEG_INFINITY, f64::INFINITY, None);
        }
        let p = &ps[self.piece];
        if self.inside {
            let c = &p.coeffs;
            let nonzero = c.iter().any(|&x| x != 0.0);
            (
                o + p.t_start_s,
                o + p.t_end_s,
                nonzero.then_some(c.as_slice()),
            )
        } else {
            let prev_end = if self.piece == 0 {
                o - self
                    .f
                    .period_s
                    .map_or(f64::INFINITY, |t| t - ps.last().map_or(0.0, |l| l.t_end_s))
            } else {
                o + ps[self.piece - 1].t_end_s
            };
            (prev_end, o + p.t_start_s, None)
        }
    }

    fn advance(&mut self) {
        if self.inside {
            self.inside = false;
            self.piece += 1;
            if self.piece >= self.f.pieces.len() && self.f.period_s.is_some() {
                self.piece = 0;
                self.period += 1;
            }
        } else if self.piece < self.f.pieces.len() {
            self.inside = true;
        }
    }
}

/// Coefficients of `p(s + d)` (Taylor shift) into `out`, zero-padded.
fn shift_into(c: &[f64], d: f64, out: &mut [f64; NK]) {
    *out = [0.0; NK];
    out[..c.len()].copy_from_slice(c);
    let n = c.len();
    // Repeated synthetic division (Horner's scheme for the shift).
    for i in 0..n {
        for k in (i..n - 1).rev() {
            out[k] += d * out[k + 1];
        }
    }
}

/// The functionals of the run (bottom, top, per probe, per field node): the modal engine's
/// (`super::driver::modal_functionals`), so both formulations read the same quantities.
fn functionals(
    model: &FeModel,
    spec: &RunSpec,
    fnodes: &[usize],
) -> Result<Vec<Functional>, SolverError> {
    let probes = super::driver::check_spec(model, spec)?;
    let node_dof: Vec<Option<usize>> = (0..model.mesh().node_count())
        .map(|i| model.pattern().dof_of_node(i))
        .collect();
    Ok(super::driver::modal_functionals(
        model, &probes, fnodes, &node_dof,
    ))
}

/// Modal state, output buffers and the energy bookkeeping of an exact run.
struct Output {
    rows: ModalRows,
    modes: Vec<ModeC>,
    n_probes: usize,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// Per mode `(qc, vc)`: `q = Re(qc y1)`, `q' = Re(vc y1)` for a pair (zero otherwise).
    qv: Vec<(C, C)>,
    /// `omega²` per mode.
    w2: Vec<f64>,
    /// [`special_modes`].
    special: Vec<usize>,
    sample: Sample,
    frame: FieldFrame,
    total_mass: f64,
    has_rigid: bool,
    feed: f64,
    energy_scale: f64,
}

impl Output {
    /// `a . b` with four independent partial sums (so the loop vectorises; deterministic: the
    /// order of the additions depends only on the length).
    #[inline]
    fn dot(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len().min(b.len());
        let (a, b) = (&a[..n], &b[..n]);
        let lanes = n / 4 * 4;
        let mut acc = [0.0f64; 4];
        for (x, y) in a[..lanes].chunks_exact(4).zip(b[..lanes].chunks_exact(4)) {
            for l in 0..4 {
                acc[l] += x[l] * y[l];
            }
        }
        let tail: f64 = a[lanes..].iter().zip(&b[lanes..]).map(|(x, y)| x * y).sum();
        (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
    }

    /// Fills `q, q'` from `(y1, y2)` and returns `[kinetic, strain, u_bottom, u_top]`
    /// (`sum q'²/2`, `sum omega² q²/2`, rows 0 and 1 dotted with `q`) in one pass: pairs
    /// branch-free (`q = Re(qc y1)`, `q' = Re(vc y1)`, four partial sums), then the special
    /// modes.
    #[inline]
    #[allow(clippy::needless_range_loop)]
    fn modal_state(&mut self, y1: &[C], y2: &[C]) -> [f64; 4] {
        let n = self.q.len();
        let (q, qd, qv, w2) = (
            &mut self.q[..n],
            &mut self.qd[..n],
            &self.qv[..n],
            &self.w2[..n],
        );
        let (rb, rt) = (&self.rows.row(0)[..n], &self.rows.row(1)[..n]);
        let y1 = &y1[..n];
        let mut acc = [[0.0f64; 4]; 4];
        for c in 0..n / 4 {
            for l in 0..4 {
                let j = 4 * c + l;
                let (y, (qc, vc)) = (y1[j], qv[j]);
                let (qj, vj) = (y.re * qc.re - y.im * qc.im, y.re * vc.re - y.im * vc.im);
                q[j] = qj;
                qd[j] = vj;
                acc[0][l] += vj * vj;
                acc[1][l] += w2[j] * qj * qj;
                acc[2][l] += rb[j] * qj;
                acc[3][l] += rt[j] * qj;
            }
        }
        let mut tail = [0.0f64; 4];
        let mut add = |j: usize, qj: f64, vj: f64| {
            tail[0] += vj * vj;
            tail[1] += w2[j] * qj * qj;
            tail[2] += rb[j] * qj;
            tail[3] += rt[j] * qj;
        };
        for j in n / 4 * 4..n {
            let (y, (qc, vc)) = (y1[j], qv[j]);
            q[j] = y.re * qc.re - y.im * qc.im;
            qd[j] = y.re * vc.re - y.im * vc.im;
            add(j, q[j], qd[j]);
        }
        for &j in &self.special {
            // Zero in the loops above (qc = vc = 0).
            let (qj, vj) = displacement_velocity(&self.modes[j], y1[j], y2[j]);
            q[j] = qj;
            qd[j] = vj;
            add(j, qj, vj);
        }
        let sum = |a: &[f64; 4], t: f64| (a[0] + a[1]) + (a[2] + a[3]) + t;
        [
            0.5 * sum(&acc[0], tail[0]),
            0.5 * sum(&acc[1], tail[1]),
            sum(&acc[2], tail[2]),
            sum(&acc[3], tail[3]),
        ]
    }

    /// `(a . u, a . v)` in one pass (lanes as [`Self::dot`]).
    #[inline]
    fn dot2(a: &[f64], u: &[f64], v: &[f64]) -> (f64, f64) {
        let n = a.len().min(u.len()).min(v.len());
        let (a, u, v) = (&a[..n], &u[..n], &v[..n]);
        let lanes = n / 4 * 4;
        let (mut p, mut r) = ([0.0f64; 4], [0.0f64; 4]);
        for ((x, y), z) in a[..lanes]
            .chunks_exact(4)
            .zip(u[..lanes].chunks_exact(4))
            .zip(v[..lanes].chunks_exact(4))
        {
            for l in 0..4 {
                p[l] += x[l] * y[l];
                r[l] += x[l] * z[l];
            }
        }
        let (mut tp, mut tr) = (0.0, 0.0);
        for j in lanes..n {
            tp += a[j] * u[j];
            tr += a[j] * v[j];
        }
        (
            (p[0] + p[1]) + (p[2] + p[3]) + tp,
            (r[0] + r[1]) + (r[2] + r[3]) + tr,
        )
    }

    /// Emits the sample (and the field frame) at `t` from the state `(y1, y2)`.
    #[allow(clippy::too_many_arguments)]
    fn emit(
        &mut self,
        t: f64,
        force: f64,
        y1: &[C],
        y2: &[C],
        work_f: f64,
        field: bool,
        observer: &mut dyn Observer,
        stats: &mut RunStats,
    ) -> Result<(), SolverError> {
        let [kin, strain, u_bottom, u_top] = self.modal_state(y1, y2);
        if !(kin.is_finite() && strain.is_finite()) {
            return Err(SolverError::NonFinite {
                time_s: t,
                step: stats.steps,
            });
        }
        let (ur, vr, ar) = match self.rows.rigid_body() {
            Some(r) => {
                let s = 1.0 / self.total_mass.sqrt();
                let m = &self.modes[r];
                let acc = m.b * force + m.g - m.c * self.qd[r];
                (self.q[r] * s, self.qd[r] * s, acc * s)
            }
            None => (0.0, 0.0, 0.0),
        };
        let s = &mut self.sample;
        for k in 0..self.n_probes {
            let (pu, pv) = Self::dot2(self.rows.row(2 + 2 * k), &self.q, &self.qd);
            s.probe_u_m[k] = pu - ur;
            s.probe_v_m_s[k] = pv - vr;
            s.probe_stress_pa[k] = Self::dot(self.rows.row(3 + 2 * k), &self.q);
            stats.peak_probe_stress_pa = stats.peak_probe_stress_pa.max(s.probe_stress_pa[k].abs());
        }
        let work = work_f + self.feed * u_top;
        let kin_rigid = if self.has_rigid {
            0.5 * self.total_mass * vr * vr
        } else {
            0.0
        };
        s.t_s = t;
        s.force_n = force;
        s.bottom_u_rel_m = u_bottom - ur;
        s.rigid = [ur, vr, ar];
        s.kinetic_rigid_j = kin_rigid;
        s.kinetic_relative_j = kin - kin_rigid;
        s.strain_j = strain;
        // The exact solution satisfies every mode's energy equation exactly (module doc).
        s.dissipated_j = work - kin - strain;
        s.work_j = work;
        s.residual_j = kin + strain + s.dissipated_j - work;
        s.momentum_n_s = vr * self.total_mass;
        self.energy_scale = self.energy_scale.max(kin + strain).max(work.abs());
        if self.energy_scale > 0.0 {
            stats.last_relative_residual = s.residual_j.abs() / self.energy_scale;
            stats.max_relative_residual = stats
                .max_relative_residual
                .max(stats.last_relative_residual);
        }
        observer.sample(s).map_err(SolverError::Observer)?;
        observer.progress(t);
        stats.samples += 1;
        if field {
            let base = 2 + 2 * self.n_probes;
            let f = &mut self.frame;
            f.t_s = t;
            for j in 0..f.node_index.len() {
                let (pu, pv) = Self::dot2(self.rows.row(base + 2 * j), &self.q, &self.qd);
                f.u_rel_m[j] = pu - ur;
                f.v_rel_m_s[j] = pv - vr;
                f.stress_pa[j] = Self::dot(self.rows.row(base + 2 * j + 1), &self.q);
                stats.peak_field_stress_pa = stats.peak_field_stress_pa.max(f.stress_pa[j].abs());
            }
            observer.field(f).map_err(SolverError::Observer)?;
            stats.fields += 1;
        }
        Ok(())
    }
}

/// Integrates `model` from rest for `spec` exactly in time under the piecewise-polynomial
/// bottom force `force` (`None`: the scenario's history is not piecewise polynomial, an
/// error). Same outputs, cadence and stats as [`super::simulate`].
pub fn simulate_exact(
    model: &FeModel,
    spec: &RunSpec,
    force: Option<&PiecewisePolynomial>,
    observer: &mut dyn Observer,
    stop: Option<&StopFlag>,
) -> Result<RunStats, SolverError> {
    simulate_exact_with(model, spec, force, observer, stop, true)
}

/// [`simulate_exact`]; `reuse = false` evaluates every forced interval afresh (the reference
/// for the cached maps, `tests` below).
fn simulate_exact_with(
    model: &FeModel,
    spec: &RunSpec,
    force: Option<&PiecewisePolynomial>,
    observer: &mut dyn Observer,
    stop: Option<&StopFlag>,
    reuse: bool,
) -> Result<RunStats, SolverError> {
    let t_setup = Instant::now();
    super::validate(model, spec)?;
    let force = force.ok_or_else(|| unsupported("the bottom force is not piecewise polynomial (a half-sine or a Fourier synthesis)", "a piecewise-polynomial history: the paper's pulse, kind = \"piecewise\", \"rectangular\", \"trapezoidal\" or \"csv\""))?;
    if let Some(p) = force
        .pieces
        .iter()
        .find(|p| p.coeffs.len() > MAX_EXACT_DEGREE + 1)
    {
        return Err(unsupported(
            format!(
                "a piece of degree {} at t = {} s",
                p.coeffs.len() - 1,
                p.t_start_s
            ),
            &format!("pieces of degree <= {MAX_EXACT_DEGREE}"),
        ));
    }
    let n = model.dof_count();
    if n > MAX_MODAL_DOFS {
        return Err(SolverError::ModalTooLarge {
            dofs: n,
            max: MAX_MODAL_DOFS,
        });
    }
    let nn = model.mesh().node_count();
    let fnodes = if spec.field_every > 0 {
        field_nodes(nn, spec.field_stride)
    } else {
        Vec::new()
    };
    let funs = functionals(model, spec, &fnodes)?;
    let rows = modal_rows(model, &funs)?;
    let w = rows.omega_rad_s().to_vec();
    let c = modal_damping(model, &spec.damping, &w, rows.rigid_body())?;
    let modes = mode_constants(&w, &c, rows.rigid_body(), &rows, spec.feed_force_n)?;
    let (np, nf, nm) = (spec.probes.len(), fnodes.len(), modes.len());
    let qv = modes
        .iter()
        .map(|m| match m.kind {
            // Im(y) / Im(r) and Im(r y) / Im(r).
            Kind::Pair => (
                C::new(0.0, -m.inv_im),
                C::new(m.r1.im * m.inv_im, -m.r1.re * m.inv_im),
            ),
            _ => (C::new(0.0, 0.0), C::new(0.0, 0.0)),
        })
        .collect();
    let mut out = Output {
        rows,
        qv,
        w2: modes.iter().map(|m| m.w2).collect(),
        special: special_modes(&modes),
        modes,
        n_probes: np,
        q: vec![0.0; nm],
        qd: vec![0.0; nm],
        sample: Sample {
            probe_u_m: vec![0.0; np],
            probe_v_m_s: vec![0.0; np],
            probe_stress_pa: vec![0.0; np],
            ..Default::default()
        },
        frame: FieldFrame {
            node_index: fnodes,
            u_rel_m: vec![0.0; nf],
            v_rel_m_s: vec![0.0; nf],
            stress_pa: vec![0.0; nf],
            ..Default::default()
        },
        total_mass: model.total_mass_kg(),
        has_rigid: model.has_rigid_body_mode(),
        feed: spec.feed_force_n,
        energy_scale: 0.0,
    };
    let mut stats = RunStats {
        dofs: n,
        formulation: "exact (modal)".into(),
        ..Default::default()
    };
    stats.setup_s = t_setup.elapsed().as_secs_f64();
    let t_loop = Instant::now();
    run_loop(spec, force, &mut out, observer, stop, &mut stats, reuse)?;
    stats.loop_s = t_loop.elapsed().as_secs_f64();
    stats.ns_per_dof_step = if stats.steps > 0 {
        stats.loop_s * 1e9 / (stats.steps as f64 * n as f64)
    } else {
        0.0
    };
    Ok(stats)
}

/// The first grid step at or after `dense_from_s` (`u64::MAX`: never), as the Newmark engine.
fn dense_step(spec: &RunSpec) -> u64 {
    if !spec.dense_from_s.is_finite() {
        return u64::MAX;
    }
    let dt = spec.dt_s;
    let mut kd = (spec.dense_from_s / dt).floor().max(0.0) as u64;
    while (kd as f64) * dt < spec.dense_from_s {
        kd += 1;
    }
    while kd > 0 && ((kd - 1) as f64) * dt >= spec.dense_from_s {
        kd -= 1;
    }
    kd
}

/// Maps cached per run: force-free ones keyed by the step count, forced ones by step count and
/// coefficient count (at most [`MAP_CACHE`] of each; beyond, maps are evaluated per use).
struct Maps {
    free: Vec<(u64, FreeMap)>,
    scratch: FreeMap,
    forced: Vec<ForcedMap>,
    /// Reuse forced maps (`false`: evaluate every forced interval, the reference path).
    reuse: bool,
}

const MAP_CACHE: usize = 4;

/// Advances every mode over the force-free interval `[t, t + h]`; `whole`: the interval is
/// `m` whole grid steps (`h = m dt`, a cacheable map).
#[allow(clippy::too_many_arguments)]
fn free_interval(
    maps: &mut Maps,
    out: &Output,
    whole: Option<u64>,
    h: f64,
    dt: f64,
    y1: &mut [C],
    y2: &mut [C],
    ws: &mut Scratch,
) {
    let (modes, special) = (&out.modes, &out.special);
    let map = match whole {
        Some(m) => match maps.free.iter().position(|(k, _)| *k == m) {
            Some(i) => &maps.free[i].1,
            None if maps.free.len() < MAP_CACHE => {
                let mut fm = FreeMap::new(modes.len(), special.len());
                fm.fill(modes, special, m as f64 * dt, ws);
                maps.free.push((m, fm));
                &maps.free[maps.free.len() - 1].1
            }
            None => {
                maps.scratch.fill(modes, special, m as f64 * dt, ws);
                &maps.scratch
            }
        },
        None => {
            maps.scratch.fill(modes, special, h, ws);
            &maps.scratch
        }
    };
    map.apply(modes, special, y1, y2);
}

/// Advances every mode over a forced interval of `h` under the local polynomial `s` (`len`
/// coefficients); `whole` as in [`free_interval`]. Returns the work of `F`.
#[allow(clippy::too_many_arguments)]
fn forced_interval(
    maps: &mut Maps,
    out: &Output,
    whole: Option<u64>,
    s: &[f64],
    h: f64,
    y1: &mut [C],
    y2: &mut [C],
    ws: &mut Scratch,
) -> f64 {
    let (modes, special) = (&out.modes, &out.special);
    if let Some(m) = whole.filter(|_| maps.reuse) {
        let key = (m, s.len());
        let hit = maps.forced.iter().position(|f| f.key == key);
        let i = match hit {
            Some(i) => Some(i),
            None if maps.forced.len() < MAP_CACHE => {
                maps.forced.push(ForcedMap::new(modes, key, h, ws));
                Some(maps.forced.len() - 1)
            }
            None => None,
        };
        if let Some(i) = i {
            return maps.forced[i].apply(s, h, modes, special, y1, y2, ws);
        }
    }
    evaluate_forced(modes, y1, y2, s, h, ws)
}

/// The time loop: from output to output, interval by interval (force-free jumps with cached
/// maps, polynomial pieces in closed form, with cached maps over whole grid intervals when
/// `reuse`).
fn run_loop(
    spec: &RunSpec,
    force: &PiecewisePolynomial,
    out: &mut Output,
    observer: &mut dyn Observer,
    stop: Option<&StopFlag>,
    stats: &mut RunStats,
    reuse: bool,
) -> Result<(), SolverError> {
    let dt = spec.dt_s;
    let nm = out.modes.len();
    let steps_total = (spec.duration_s / dt).round() as u64;
    let sample_every = spec.sample_every.max(1);
    let dense = dense_step(spec);
    let next_event = |s: u64| -> u64 {
        let mut e = (s / sample_every + 1) * sample_every;
        if let Some(q) = s.checked_div(spec.field_every) {
            e = e.min((q + 1) * spec.field_every);
        }
        e.min(steps_total).min(dense.max(s + 1))
    };
    let sampled = |t: f64| {
        let delta = (1e-10 * dt).max(8.0 * f64::EPSILON * t.abs());
        0.5 * (force.eval(t - delta) + force.eval(t + delta))
    };
    let (mut y1, mut y2) = (vec![C::new(0.0, 0.0); nm], vec![C::new(0.0, 0.0); nm]);
    let mut ws = Scratch::new();
    let mut maps = Maps {
        free: Vec::with_capacity(MAP_CACHE),
        scratch: FreeMap::new(nm, out.special.len()),
        forced: Vec::with_capacity(MAP_CACHE),
        reuse,
    };
    let mut cursor = Cursor {
        f: force,
        period: 0,
        piece: 0,
        inside: false,
    };
    let (mut t_cur, mut grid, mut step, mut work_f) = (0.0f64, Some(0u64), 0u64, 0.0f64);
    out.emit(
        0.0,
        sampled(0.0),
        &y1,
        &y2,
        0.0,
        spec.field_every > 0,
        observer,
        stats,
    )?;
    while step < steps_total {
        if stop.is_some_and(|f| f.load(Ordering::Relaxed)) {
            stats.interrupted = true;
            break;
        }
        let s_next = next_event(step);
        let t_target = s_next as f64 * dt;
        while t_cur < t_target {
            let (a, b, coeffs) = cursor.segment();
            if t_cur >= b {
                cursor.advance();
                continue;
            }
            let t_next = b.min(t_target);
            // Whole grid intervals are `m dt` exactly (the same length every time).
            let whole = grid.filter(|_| t_next == t_target).map(|g| s_next - g);
            let h = whole.map_or(t_next - t_cur, |m| m as f64 * dt);
            match coeffs {
                None => free_interval(&mut maps, out, whole, h, dt, &mut y1, &mut y2, &mut ws),
                Some(cf) => {
                    let mut shifted = [0.0; NK];
                    shift_into(cf, t_cur - a, &mut shifted);
                    work_f += forced_interval(
                        &mut maps,
                        out,
                        whole,
                        &shifted[..cf.len()],
                        h,
                        &mut y1,
                        &mut y2,
                        &mut ws,
                    );
                }
            }
            grid = (t_next == t_target).then_some(s_next);
            t_cur = t_next;
        }
        step = s_next;
        stats.steps = step;
        let f_due = spec.field_every > 0 && step.is_multiple_of(spec.field_every);
        out.emit(
            t_target,
            sampled(t_target),
            &y1,
            &y2,
            work_f,
            f_due,
            observer,
            stats,
        )?;
    }
    stats.steps = step;
    stats.t_end_s = step as f64 * dt;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::{Case, RunSettings};
    use crate::excitation::PolyPiece;
    use crate::scenario::Scenario;

    /// Every sample's columns (stress, velocity, displacements, energies) and the count of
    /// forced intervals the run crossed.
    #[derive(Default)]
    struct Rec {
        v: Vec<[f64; 8]>,
    }

    impl Observer for Rec {
        fn sample(&mut self, s: &Sample) -> crate::solver::ObserverResult {
            self.v.push([
                s.probe_stress_pa[0],
                s.probe_u_m[0],
                s.probe_v_m_s[0],
                s.bottom_u_rel_m,
                s.work_j,
                s.kinetic_relative_j,
                s.strain_j,
                s.dissipated_j,
            ]);
            Ok(())
        }
        fn field(&mut self, _f: &FieldFrame) -> crate::solver::ObserverResult {
            Ok(())
        }
    }

    /// A 10 m string of the paper's section (81 elements: 82 modes, one rigid) with the
    /// paper's damping (a probe at 3 m is added to the run).
    fn case() -> Case {
        let text = r#"
name = "exact-cache"
[[string.sections]]
length_m = 10.0
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[mesh]
elements = 81
[damping]
kind = "modal"
ratio = 0.001
[excitation]
kind = "paper"
"#;
        let s = Scenario::from_toml(text, std::path::Path::new("cache.toml")).expect("scenario");
        Case::from_scenario(&s).expect("case")
    }

    /// The paper's quartic pulse (0.35 ms) at the given start times, one shot.
    fn train(starts: &[f64]) -> PiecewisePolynomial {
        let c = vec![-22086.49, 1.35e10, -9.08e13, 2.13e17, -1.81e20];
        PiecewisePolynomial {
            period_s: None,
            pieces: starts
                .iter()
                .map(|&t| PolyPiece {
                    t_start_s: t,
                    t_end_s: t + 3.5e-4,
                    coeffs: c.clone(),
                })
                .collect(),
        }
    }

    /// Cached forced maps (`reuse`) against evaluating every forced interval, for a pulse train
    /// whose offsets on the sample grid repeat (starts on multiples of the sample interval)
    /// and one whose offsets do not (irregular starts, as with blow-timing jitter).
    ///
    /// Tolerance: the two paths form the same terms in another grouping (per mode and forced
    /// interval, about `2 len + 2 = 12` rounded operations on terms no larger than the
    /// state), so each interval adds at most `~12 eps` of the state's size per mode; the
    /// states are propagated by maps of modulus <= 1 and summed over 82 modes into each
    /// output, so the difference is bounded by `12 eps * intervals * modes` of the largest
    /// output (the bound is pessimistic: the errors are random in sign).
    #[test]
    fn cached_forced_maps_equal_the_evaluation() {
        let case = case();
        let dt = case.plan.dt_s;
        // Four steps per output: a pulse spans about five whole output intervals.
        let every = 4u64;
        let spec = case.run_spec_with_probes(
            &RunSettings {
                duration_s: 0.2,
                sample_every: every,
                field_every: 0,
                dense_from_s: 0.15,
                field_stride: 1,
            },
            vec![super::super::ProbeSpec {
                name: "p".into(),
                depth_m: 3.0,
            }],
        );
        let grid = every as f64 * dt;
        let repeating: Vec<f64> = (0..20).map(|k| (k * 37) as f64 * grid).collect();
        let irregular: Vec<f64> = (0..20)
            .map(|k| k as f64 * 0.01 + 1.3e-4 * ((k * 7919) % 13) as f64 / 13.0 + 1e-7)
            .collect();
        for (name, starts) in [("repeating", repeating), ("irregular", irregular)] {
            let f = train(&starts);
            let (mut a, mut b) = (Rec::default(), Rec::default());
            simulate_exact_with(&case.model, &spec, Some(&f), &mut a, None, true).expect("run");
            simulate_exact_with(&case.model, &spec, Some(&f), &mut b, None, false).expect("run");
            assert_eq!(a.v.len(), b.v.len());
            // Forced intervals: at most 62 steps per pulse, each its own output in the dense
            // window, plus the partial intervals at both ends.
            let intervals = (starts.len() * 64) as f64;
            let modes = case.model.dof_count() as f64;
            let tol = 12.0 * f64::EPSILON * intervals * modes;
            for c in 0..8 {
                let scale = b.v.iter().fold(0.0f64, |m, x| m.max(x[c].abs()));
                assert!(scale > 0.0, "{name}: column {c} is zero");
                let d =
                    a.v.iter()
                        .zip(&b.v)
                        .fold(0.0f64, |m, (x, y)| m.max((x[c] - y[c]).abs()));
                assert!(
                    d <= tol * scale,
                    "{name}: column {c}: max difference {:.3e} of {scale:.3e} (tolerance {tol:.1e})",
                    d / scale
                );
                eprintln!("{name}: column {c}: relative difference {:.3e}", d / scale);
            }
        }
    }
}
