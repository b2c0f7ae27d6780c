//! Transient response from rest to a (periodic) piecewise-polynomial end force, by exact modal
//! Duhamel integration (paper Eqs. 19-21 in the time domain; `docs/physics.md` §4).
//!
//! Elastic modes `i = 1..=M`: `u = sum_i X_i(x) X_i(l) eta_i`, `sigma = E sum_i X_i'(x) X_i(l) eta_i`
//! with `eta_i'' + 2 zeta_i w_i eta_i' + w_i^2 eta_i = F(t)`, `eta_i(0) = eta_i'(0) = 0`
//! (`0 <= zeta_i < 1`). The rigid mode `q_0'' = X_0(l) F` is reported separately as the rigid
//! displacement `u_0(t) = (1/m) int_0^t (t - s) F(s) ds` and velocity `(1/m) int_0^t F`.
//!
//! # Exact stepping
//!
//! Between piece boundaries the state `(eta, eta')` moves by the exact homogeneous transition
//! `Phi(tau)` (damped cosine/sine). Across a polynomial piece of length `L` the response from
//! rest `r(tau)` is exact:
//! - `w L <= 4`: Taylor series of the solution, `(m+2)(m+1) q_{m+2} = P_m - 2 zeta w (m+1) q_{m+1}
//!   - w^2 q_m`, in the scaled variable `tau / L` (entire function; with `w L <= 4` the terms peak
//!   near `4^4/4!` and 48 terms reach `4^48/48! < 1e-20`), free of the cancellation that the
//!   particular solution suffers for slow modes (`P^{(4)}/w^6` against `F L^2`);
//! - `w L > 4`: polynomial particular solution `p` (`w^2 p_k = P_k - 2 zeta w (k+1) p_{k+1} -
//!   (k+2)(k+1) p_{k+2}`, an expansion in `1/(w L)`) plus the homogeneous solution that starts
//!   at `-(p(0), p'(0))`.
//!
//! Over a period `T` the state maps as `s_{k+1} = Phi(T) s_k + g`, `g` the response from rest to
//! one period of force; inside a period the state is `Phi(tau - b) (Phi(b) s_k + G(b)) + r` with
//! `b` the last piece boundary before `tau`. All of this is precomputed per mode, so a sample
//! costs `O(M)` (one exponential and one sine/cosine pair per mode) and the whole run
//! `O(M (samples + periods))`.
//!
//! # Static correction of the truncated modes
//!
//! Modes above `M` respond quasi-statically, `eta_i ~ F(t) / w_i^2`; their sum is the closed-form
//! inertia relief minus the static part of the kept modes, so
//! `sigma(x, t) = sum_{i<=M} S_i(x) eta_i(t) + F(t) [x / (S l) - sum_{i<=M} S_i(x) / w_i^2]`
//! (likewise for displacement). This is the time-domain mode-acceleration method: the stress
//! converges like the steady [`super::SteadyMethod::ModeAcceleration`] (its periodic limit is the
//! same model), whereas the plain modal stress sum converges only like `1/M`.

use super::{AnalyticError, FreeFreeRod, ModalDamping};
use crate::excitation::PiecewisePolynomial;
use crate::model::Section;

/// Above this `w L` a piece uses the particular solution, below it the Taylor series.
const TAYLOR_LIMIT: f64 = 4.0;
/// Taylor terms: `4^48 / 48! < 1e-20`.
const TAYLOR_TERMS: usize = 48;

/// Sampled transient response.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TransientSamples {
    /// Output times in seconds.
    pub times_s: Vec<f64>,
    /// Stress `E u_x` at the requested depth, pascals.
    pub stress_pa: Vec<f64>,
    /// Displacement at the requested depth relative to the rigid-body motion, metres.
    pub relative_displacement_m: Vec<f64>,
    /// Displacement of the bottom `x = l` relative to the rigid-body motion, metres.
    pub bottom_relative_displacement_m: Vec<f64>,
    /// Rigid-body displacement `(1/m) int_0^t (t - s) F(s) ds`, metres.
    pub rigid_displacement_m: Vec<f64>,
    /// Rigid-body velocity `(1/m) int_0^t F`, m/s.
    pub rigid_velocity_m_s: Vec<f64>,
    /// The force `F(t)` in newtons.
    pub force_n: Vec<f64>,
}

/// Response from rest of a piece's polynomial, in local time `tau` in `[0, L]`.
#[derive(Debug, Clone)]
enum PieceResponse {
    /// `eta(tau) = sum_m c[m] (tau/L)^m`.
    Taylor { len_s: f64, c: Vec<f64> },
    /// `eta = p(tau) + Phi(tau) (-p(0), -p'(0))`, `p` in powers of `tau`.
    Particular { p: Vec<f64> },
}

/// Exact homogeneous transition of one damped oscillator.
#[derive(Debug, Clone, Copy)]
struct Oscillator {
    omega: f64,
    sigma: f64,
    omega_d: f64,
}

impl Oscillator {
    fn new(omega: f64, zeta: f64) -> Self {
        Self {
            omega,
            sigma: zeta * omega,
            omega_d: omega * (1.0 - zeta * zeta).sqrt(),
        }
    }
    /// `Phi(tau) s`.
    fn propagate(&self, tau: f64, s: [f64; 2]) -> [f64; 2] {
        self.matrix(tau).apply(s)
    }
    fn matrix(&self, tau: f64) -> Mat2 {
        let e = (-self.sigma * tau).exp();
        let (sn, cs) = (self.omega_d * tau).sin_cos();
        let sd = sn / self.omega_d;
        Mat2([
            [e * (cs + self.sigma * sd), e * sd],
            [
                -e * self.omega * self.omega * sd,
                e * (cs - self.sigma * sd),
            ],
        ])
    }
}

#[derive(Debug, Clone, Copy)]
struct Mat2([[f64; 2]; 2]);

impl Mat2 {
    fn apply(&self, s: [f64; 2]) -> [f64; 2] {
        [
            self.0[0][0] * s[0] + self.0[0][1] * s[1],
            self.0[1][0] * s[0] + self.0[1][1] * s[1],
        ]
    }
}

impl PieceResponse {
    fn new(osc: &Oscillator, zeta: f64, len_s: f64, poly: &[f64]) -> Self {
        let w = osc.omega;
        if w * len_s <= TAYLOR_LIMIT {
            let n = TAYLOR_TERMS.max(poly.len() + 3);
            let wl = w * len_s;
            let mut c = vec![0.0; n];
            for m in 0..n - 2 {
                let pm = poly.get(m).map_or(0.0, |p| p * len_s.powi(m as i32 + 2));
                let mf = m as f64;
                c[m + 2] = (pm - 2.0 * zeta * wl * (mf + 1.0) * c[m + 1] - wl * wl * c[m])
                    / ((mf + 2.0) * (mf + 1.0));
            }
            Self::Taylor { len_s, c }
        } else {
            let d = poly.len();
            let mut p = vec![0.0; d + 2];
            for k in (0..d).rev() {
                let kf = k as f64;
                p[k] = (poly[k]
                    - 2.0 * zeta * w * (kf + 1.0) * p[k + 1]
                    - (kf + 2.0) * (kf + 1.0) * p[k + 2])
                    / (w * w);
            }
            p.truncate(d.max(1));
            Self::Particular { p }
        }
    }

    /// `(eta, eta')` at local time `tau`.
    fn eval(&self, osc: &Oscillator, tau: f64) -> [f64; 2] {
        match self {
            Self::Taylor { len_s, c } => {
                let s = tau / len_s;
                let (mut q, mut dq) = (0.0, 0.0);
                for (m, cm) in c.iter().enumerate().rev() {
                    q = q * s + cm;
                    if m >= 1 {
                        dq = dq * s + m as f64 * cm;
                    }
                }
                [q, dq / len_s]
            }
            Self::Particular { p } => {
                let (v0, d0) = (p[0], p.get(1).copied().unwrap_or(0.0));
                let (mut q, mut dq) = (0.0, 0.0);
                for (k, pk) in p.iter().enumerate().rev() {
                    q = q * tau + pk;
                    if k >= 1 {
                        dq = dq * tau + k as f64 * pk;
                    }
                }
                let h = osc.propagate(tau, [-v0, -d0]);
                [q + h[0], dq + h[1]]
            }
        }
    }
}

/// Per-mode precomputed data.
#[derive(Debug, Clone)]
struct Mode {
    osc: Oscillator,
    /// Period map `Phi(T)` and from-rest period response `g` (periodic force only).
    period_map: Mat2,
    period_response: [f64; 2],
    /// Per boundary `b` (piece starts and ends, in order): `Phi(b)` and `G(b)`.
    boundary_phi: Vec<Mat2>,
    boundary_state: Vec<[f64; 2]>,
    pieces: Vec<PieceResponse>,
}

/// Modal Duhamel solution from rest; build once, sample many times.
#[derive(Debug, Clone)]
pub struct Transient {
    rod: FreeFreeRod,
    force: PiecewisePolynomial,
    modes: Vec<Mode>,
    /// Piece boundaries in period time: `[start_0, end_0, start_1, end_1, ...]`.
    boundaries: Vec<f64>,
    /// Rigid body: impulse and first moment `int s F ds` over each whole piece.
    piece_impulse: Vec<f64>,
    piece_moment: Vec<f64>,
}

impl Transient {
    /// Builds the solution with elastic modes `1..=modes` plus the static correction.
    pub fn new(
        rod: &Section,
        force: &PiecewisePolynomial,
        damping: &ModalDamping,
        modes: usize,
    ) -> Result<Self, AnalyticError> {
        let rod = FreeFreeRod::new(rod)?;
        validate_force(force)?;
        let mut boundaries = Vec::with_capacity(2 * force.pieces.len());
        for p in &force.pieces {
            boundaries.push(p.t_start_s);
            boundaries.push(p.t_end_s);
        }
        let mut out_modes = Vec::with_capacity(modes);
        for i in 1..=modes {
            let omega = rod.omega_rad_s(i);
            let zeta = damping.zeta(i, omega)?;
            if zeta >= 1.0 {
                return Err(AnalyticError::InvalidDamping {
                    mode: i,
                    zeta,
                    allowed: "0 <= zeta < 1 (underdamped) for the transient",
                });
            }
            let osc = Oscillator::new(omega, zeta);
            let pieces: Vec<PieceResponse> = force
                .pieces
                .iter()
                .map(|p| PieceResponse::new(&osc, zeta, p.t_end_s - p.t_start_s, &p.coeffs))
                .collect();
            let mut boundary_state = Vec::with_capacity(boundaries.len());
            let mut state = [0.0, 0.0];
            let mut last = 0.0;
            for (k, piece) in force.pieces.iter().enumerate() {
                state = osc.propagate(piece.t_start_s - last, state);
                boundary_state.push(state);
                let len = piece.t_end_s - piece.t_start_s;
                let r = pieces[k].eval(&osc, len);
                let h = osc.propagate(len, state);
                state = [h[0] + r[0], h[1] + r[1]];
                boundary_state.push(state);
                last = piece.t_end_s;
            }
            let (period_map, period_response) = match force.period_s {
                Some(t) => (osc.matrix(t), osc.propagate(t - last, state)),
                None => (Mat2([[1.0, 0.0], [0.0, 1.0]]), [0.0, 0.0]),
            };
            out_modes.push(Mode {
                osc,
                period_map,
                period_response,
                boundary_phi: boundaries.iter().map(|&b| osc.matrix(b)).collect(),
                boundary_state,
                pieces,
            });
        }
        let piece_impulse = force
            .pieces
            .iter()
            .map(|p| poly_integrals(&p.coeffs, p.t_end_s - p.t_start_s, p.t_start_s).0)
            .collect();
        let piece_moment = force
            .pieces
            .iter()
            .map(|p| poly_integrals(&p.coeffs, p.t_end_s - p.t_start_s, p.t_start_s).1)
            .collect();
        Ok(Self {
            rod,
            force: force.clone(),
            modes: out_modes,
            boundaries,
            piece_impulse,
            piece_moment,
        })
    }

    /// Number of elastic modes kept.
    pub fn modes(&self) -> usize {
        self.modes.len()
    }

    /// Samples the response at depth `x_m` at the non-decreasing times `times_s` (seconds, >= 0).
    pub fn sample(&self, x_m: f64, times_s: &[f64]) -> Result<TransientSamples, AnalyticError> {
        let rod = &self.rod;
        rod.check_depth(x_m)?;
        let l = rod.length_m();
        let mut prev = 0.0;
        for (index, &t_s) in times_s.iter().enumerate() {
            if !(t_s.is_finite() && t_s >= prev) {
                return Err(AnalyticError::InvalidTime { index, t_s });
            }
            prev = t_s;
        }
        let m = self.modes.len();
        let sw: Vec<f64> = (1..=m).map(|i| rod.stress_weight(i, x_m)).collect();
        let dw: Vec<f64> = (1..=m).map(|i| rod.displacement_weight(i, x_m)).collect();
        let bw: Vec<f64> = (1..=m).map(|i| rod.displacement_weight(i, l)).collect();
        // static part of the kept modes, removed from the closed-form quasi-static response
        let inv_w2: Vec<f64> = self.modes.iter().map(|md| md.osc.omega.powi(-2)).collect();
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let stress_corr = rod.quasi_static_stress_per_n(x_m) - dot(&sw, &inv_w2);
        let disp_corr = rod.quasi_static_displacement_per_n(x_m) - dot(&dw, &inv_w2);
        let bottom_corr = rod.quasi_static_displacement_per_n(l) - dot(&bw, &inv_w2);

        let n = times_s.len();
        let mut out = TransientSamples {
            times_s: times_s.to_vec(),
            stress_pa: Vec::with_capacity(n),
            relative_displacement_m: Vec::with_capacity(n),
            bottom_relative_displacement_m: Vec::with_capacity(n),
            rigid_displacement_m: Vec::with_capacity(n),
            rigid_velocity_m_s: Vec::with_capacity(n),
            force_n: Vec::with_capacity(n),
        };
        let mass = rod.section().mass_kg();
        let (period_impulse, period_moment) = (
            self.piece_impulse.iter().sum::<f64>(),
            self.piece_moment.iter().sum::<f64>(),
        );
        let mut period_state = vec![[0.0f64; 2]; m];
        let mut current_period = 0u64;
        for &t in times_s {
            let (k, tau) = match self.force.period_s {
                Some(period) => {
                    let k = (t / period).floor();
                    let tau = (t - k * period).clamp(0.0, period);
                    (k as u64, tau)
                }
                None => (0, t),
            };
            while current_period < k {
                for (s, md) in period_state.iter_mut().zip(&self.modes) {
                    let h = md.period_map.apply(*s);
                    *s = [h[0] + md.period_response[0], h[1] + md.period_response[1]];
                }
                current_period += 1;
            }
            // last boundary at or before tau; odd index = end of a piece (gap follows)
            let b = self.boundaries.partition_point(|&bt| bt <= tau);
            let force = self.force_in_period(tau, b);
            let (mut stress, mut disp, mut bottom) = (0.0, 0.0, 0.0);
            for (i, (md, s)) in self.modes.iter().zip(&period_state).enumerate() {
                let eta = if b == 0 {
                    md.osc.propagate(tau, *s)[0]
                } else {
                    let bi = b - 1;
                    let start = md.boundary_phi[bi].apply(*s);
                    let start = [
                        start[0] + md.boundary_state[bi][0],
                        start[1] + md.boundary_state[bi][1],
                    ];
                    let local = tau - self.boundaries[bi];
                    let mut e = md.osc.propagate(local, start)[0];
                    if bi.is_multiple_of(2) {
                        e += md.pieces[bi / 2].eval(&md.osc, local)[0];
                    }
                    e
                };
                stress += sw[i] * eta;
                disp += dw[i] * eta;
                bottom += bw[i] * eta;
            }
            out.stress_pa.push(stress + force * stress_corr);
            out.relative_displacement_m.push(disp + force * disp_corr);
            out.bottom_relative_displacement_m
                .push(bottom + force * bottom_corr);
            out.force_n.push(force);
            // rigid body
            let (j_tau, m_tau) = self.rigid_in_period(tau, b);
            let kf = k as f64;
            let period = self.force.period_s.unwrap_or(0.0);
            let v_k = kf * period_impulse / mass;
            let u_k = (0.5 * kf * (kf - 1.0) * period_impulse * period
                + kf * (period * period_impulse - period_moment))
                / mass;
            out.rigid_velocity_m_s.push(v_k + j_tau / mass);
            out.rigid_displacement_m
                .push(u_k + v_k * tau + (tau * j_tau - m_tau) / mass);
        }
        Ok(out)
    }

    /// `F` at period time `tau`, with `b` = number of boundaries `<= tau`.
    fn force_in_period(&self, tau: f64, b: usize) -> f64 {
        if !b.is_multiple_of(2) {
            let p = &self.force.pieces[b / 2];
            let s = tau - p.t_start_s;
            p.coeffs.iter().rev().fold(0.0, |acc, c| acc * s + c)
        } else {
            0.0
        }
    }

    /// Impulse `int_0^tau F` and moment `int_0^tau s F(s) ds` within one period.
    fn rigid_in_period(&self, tau: f64, b: usize) -> (f64, f64) {
        let full = b / 2;
        let mut j: f64 = self.piece_impulse[..full].iter().sum();
        let mut m: f64 = self.piece_moment[..full].iter().sum();
        if !b.is_multiple_of(2) {
            let p = &self.force.pieces[full];
            let (pj, pm) = poly_integrals(&p.coeffs, tau - p.t_start_s, p.t_start_s);
            j += pj;
            m += pm;
        }
        (j, m)
    }
}

/// For `F = sum c_k s^k` on local `[0, len]` starting at absolute time `t0`:
/// `(int F ds, int (t0 + s) F ds)`.
fn poly_integrals(coeffs: &[f64], len: f64, t0: f64) -> (f64, f64) {
    let mut j = 0.0;
    let mut m = 0.0;
    for (k, c) in coeffs.iter().enumerate() {
        j += c * len.powi(k as i32 + 1) / (k as f64 + 1.0);
        m += c * len.powi(k as i32 + 2) / (k as f64 + 2.0);
    }
    (j, m + t0 * j)
}

fn validate_force(force: &PiecewisePolynomial) -> Result<(), AnalyticError> {
    let bad = |what, value, allowed| {
        Err(AnalyticError::InvalidExcitation {
            what,
            value,
            allowed,
        })
    };
    if let Some(t) = force.period_s {
        if !(t.is_finite() && t > 0.0) {
            return bad("period_s", t, "finite and > 0");
        }
    }
    let mut last_end = 0.0;
    for p in &force.pieces {
        if !(p.t_start_s.is_finite() && p.t_start_s >= last_end) {
            return bad(
                "piece t_start_s",
                p.t_start_s,
                "finite, >= 0 and >= the previous piece's end",
            );
        }
        if !(p.t_end_s.is_finite() && p.t_end_s > p.t_start_s) {
            return bad("piece t_end_s", p.t_end_s, "finite and > t_start_s");
        }
        if let Some(t) = force.period_s {
            if p.t_end_s > t {
                return bad("piece t_end_s", p.t_end_s, "<= period_s");
            }
        }
        if let Some(c) = p.coeffs.iter().find(|c| !c.is_finite()) {
            return bad("piece coefficient", *c, "finite");
        }
        last_end = p.t_end_s;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ramp `F = t` from rest, undamped: `eta = (t - sin(w t)/w) / w^2`, on both branches.
    #[test]
    fn ramp_response_both_branches() {
        for (w, len) in [(100.0, 0.01), (3000.0, 0.01)] {
            let osc = Oscillator::new(w, 0.0);
            let piece = PieceResponse::new(&osc, 0.0, len, &[0.0, 1.0]);
            assert_eq!(
                matches!(piece, PieceResponse::Taylor { .. }),
                w * len <= TAYLOR_LIMIT
            );
            for k in 0..=10 {
                let t = len * k as f64 / 10.0;
                let exact = (t - (w * t).sin() / w) / (w * w);
                let got = piece.eval(&osc, t)[0];
                // scale t/w^2; f64 rounding of the O(1) Taylor terms
                assert!((got - exact).abs() < 1e-12 * len / (w * w), "w {w} t {t}");
            }
        }
    }

    /// At the branch switch both representations agree (damped quartic forcing).
    #[test]
    fn taylor_and_particular_agree() {
        let zeta = 0.05;
        let len = 3.5e-4;
        let w = TAYLOR_LIMIT / len;
        let osc = Oscillator::new(w, zeta);
        let poly = [-22086.49, 1.35e10, -9.08e13, 2.13e17, -1.81e20];
        let a = PieceResponse::new(&osc, zeta, len, &poly);
        let b = PieceResponse::Particular {
            p: match PieceResponse::new(&osc, zeta, len * 1.0001, &poly) {
                PieceResponse::Particular { p } => p,
                PieceResponse::Taylor { .. } => unreachable!("w L > limit"),
            },
        };
        let scale = 6.2e5 / (w * w);
        for k in 0..=7 {
            let t = len * k as f64 / 7.0;
            let (qa, qb) = (a.eval(&osc, t)[0], b.eval(&osc, t)[0]);
            // particular-solution cancellation at w L = 4: ~ (F^(4)/w^4)/F_peak ~ 1, times 1e-16
            assert!((qa - qb).abs() < 1e-12 * scale, "t {t}: {qa} vs {qb}");
        }
    }
}
