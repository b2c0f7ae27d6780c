//! Fused kernels of the Newmark step (`alpha_m = alpha_f = 0`) for physical coordinates:
//!
//! ```text
//! u* = u + dt v + dt² (1/2 - beta) a,   v* = v + dt (1 - gamma) a
//! S a' = b F' + f_const - K u* - C v*,  S = M + gamma dt C + beta dt² K
//! u' = u* + beta dt² a',                v' = v* + gamma dt a'
//! work += du . (b (F + F')/2 + f_const), dissipated += du . C (v + v')/2,  du = u' - u
//! ```
//!
//! [`FusedNewmark`] builds the right-hand side inside the forward substitution of
//! `S = L D L^T` and completes the update (state and energy ledger) inside the backward
//! substitution: three passes over memory instead of about fourteen. [`DiagonalExplicit`] is the
//! central difference step when `S = M + dt/2 C` is diagonal (lumped mass, zero or diagonal
//! damping): one pass, no substitution. Zero ghost entries at both ends remove every special case
//! from the loops. Both are arithmetically the same step as `Stepper`'s general path (the
//! energy sums are accumulated in a different order); `tests/solver.rs` and the `step` bench
//! check them against it.

use super::stepper::LinearSystem;
use super::stepper::State;
use super::tridiag::{Tri, TriLdl};

/// Off-diagonal with a zero ghost on each side: `ext[i] = A[i-1, i]`, `ext[0] = ext[n] = 0`.
fn ghost_off(a: &Tri) -> Vec<f64> {
    let n = a.n();
    let mut v = vec![0.0; n + 1];
    v[1..n].copy_from_slice(&a.off);
    v
}

/// Fused physical-coordinates Newmark step (tridiagonal `M`, `C`, `K`).
#[derive(Debug, Clone)]
pub(super) struct FusedNewmark {
    dt: f64,
    c_u: f64,
    c_v: f64,
    bd: f64,
    gd: f64,
    kd: Vec<f64>,
    ko: Vec<f64>,
    cd: Vec<f64>,
    co: Vec<f64>,
    b: Vec<f64>,
    fc: Vec<f64>,
    inv_d: Vec<f64>,
    /// Sub-diagonal of the unit lower factor, with a leading zero ghost: `lg[i] = L[i, i-1]`.
    lg: Vec<f64>,
    /// Predictors with a zero ghost at each end (length `n + 2`).
    us: Vec<f64>,
    vs: Vec<f64>,
    /// Forward-substitution result `L^-1 r`.
    y: Vec<f64>,
}

impl FusedNewmark {
    /// Factorises `S`; `None` if it is not positive definite.
    pub(super) fn new(sys: &LinearSystem, beta: f64, gamma: f64, dt: f64) -> Option<Self> {
        let n = sys.m.n();
        let mc = Tri::combine(1.0, &sys.m, gamma * dt, &sys.c);
        let s = Tri::combine(1.0, &mc, beta * dt * dt, &sys.k);
        let f = TriLdl::new(&s)?;
        let (inv_d, l) = (f.inv_pivots().to_vec(), f.lower());
        let mut lg = vec![0.0; n + 1];
        lg[1..n].copy_from_slice(&l[..n - 1]);
        Some(Self {
            dt,
            c_u: dt * dt * (0.5 - beta),
            c_v: dt * (1.0 - gamma),
            bd: beta * dt * dt,
            gd: gamma * dt,
            kd: sys.k.diag.clone(),
            ko: ghost_off(&sys.k),
            cd: sys.c.diag.clone(),
            co: ghost_off(&sys.c),
            b: sys.b.clone(),
            fc: sys.f_const.clone(),
            inv_d,
            lg,
            us: vec![0.0; n + 2],
            vs: vec![0.0; n + 2],
            y: vec![0.0; n],
        })
    }

    /// One step; `force_next` is `F(t + dt)`.
    #[inline]
    pub(super) fn step(&mut self, st: &mut State, force_next: f64) {
        let n = self.kd.len();
        let (dt, c_u, c_v, bd, gd) = (self.dt, self.c_u, self.c_v, self.bd, self.gd);
        let (u, v, a) = (&mut st.u[..n], &mut st.v[..n], &mut st.a[..n]);
        let (kd, ko, cd, co) = (
            &self.kd[..n],
            &self.ko[..n + 1],
            &self.cd[..n],
            &self.co[..n + 1],
        );
        let (b, fc, inv_d, lg) = (
            &self.b[..n],
            &self.fc[..n],
            &self.inv_d[..n],
            &self.lg[..n + 1],
        );
        let (us, vs, y) = (
            &mut self.us[..n + 2],
            &mut self.vs[..n + 2],
            &mut self.y[..n],
        );
        // Pass 1 (vectorises): predictors into the ghosted buffers.
        for (((ui, vi), ai), (usi, vsi)) in u
            .iter()
            .zip(v.iter())
            .zip(a.iter())
            .zip(us[1..n + 1].iter_mut().zip(vs[1..n + 1].iter_mut()))
        {
            *usi = ui + dt * vi + c_u * ai;
            *vsi = vi + c_v * ai;
        }
        // Pass 2: right-hand side and forward substitution y = L^-1 r (one serial chain).
        let mut y_prev = 0.0;
        for i in 0..n {
            let ku = ko[i] * us[i] + kd[i] * us[i + 1] + ko[i + 1] * us[i + 2];
            let cv = co[i] * vs[i] + cd[i] * vs[i + 1] + co[i + 1] * vs[i + 2];
            let r = b[i] * force_next + fc[i] - ku - cv;
            let yi = r - lg[i] * y_prev;
            y[i] = yi;
            y_prev = yi;
        }
        // Pass 3: backward substitution a' = D^-1 y - L^T a', fused with the update and the
        // energy increments (the dissipation's off-diagonal term pairs DOF i with i + 1, which
        // the descending loop has just finished).
        let f_mid = 0.5 * (st.force + force_next);
        let (mut work, mut diss) = (0.0, 0.0);
        let (mut a_next, mut du_next, mut vm_next) = (0.0, 0.0, 0.0);
        for i in (0..n).rev() {
            let ai = y[i] * inv_d[i] - lg[i + 1] * a_next;
            let un = us[i + 1] + bd * ai;
            let vn = vs[i + 1] + gd * ai;
            let du = un - u[i];
            let vm = 0.5 * (v[i] + vn);
            work += du * (b[i] * f_mid + fc[i]);
            diss += cd[i] * du * vm + co[i + 1] * (du * vm_next + du_next * vm);
            u[i] = un;
            v[i] = vn;
            a[i] = ai;
            a_next = ai;
            du_next = du;
            vm_next = vm;
        }
        st.work += work;
        st.dissipated += diss;
        st.force = force_next;
        st.step += 1;
        st.t = st.step as f64 * dt;
    }
}

/// Explicit central difference with a diagonal effective matrix `S = M + dt/2 C` (lumped mass,
/// diagonal or zero damping): one pass, no substitution.
#[derive(Debug, Clone)]
pub(super) struct DiagonalExplicit {
    dt: f64,
    c_u: f64,
    c_v: f64,
    gd: f64,
    kd: Vec<f64>,
    ko: Vec<f64>,
    cd: Vec<f64>,
    b: Vec<f64>,
    fc: Vec<f64>,
    inv_s: Vec<f64>,
    us: Vec<f64>,
}

impl DiagonalExplicit {
    /// `None` unless `M` and `C` are diagonal and `S` positive.
    pub(super) fn new(sys: &LinearSystem, dt: f64) -> Option<Self> {
        if !(sys.m.is_diagonal() && sys.c.is_diagonal()) {
            return None;
        }
        let n = sys.m.n();
        let gamma = 0.5;
        let inv_s: Option<Vec<f64>> = (0..n)
            .map(|i| {
                let s = sys.m.diag[i] + gamma * dt * sys.c.diag[i];
                (s.is_finite() && s > 0.0).then(|| 1.0 / s)
            })
            .collect();
        Some(Self {
            dt,
            c_u: 0.5 * dt * dt,
            c_v: dt * (1.0 - gamma),
            gd: gamma * dt,
            kd: sys.k.diag.clone(),
            ko: ghost_off(&sys.k),
            cd: sys.c.diag.clone(),
            b: sys.b.clone(),
            fc: sys.f_const.clone(),
            inv_s: inv_s?,
            us: vec![0.0; n + 2],
        })
    }

    /// One step; `force_next` is `F(t + dt)`.
    #[inline]
    pub(super) fn step(&mut self, st: &mut State, force_next: f64) {
        let n = self.kd.len();
        let (dt, c_u, c_v, gd) = (self.dt, self.c_u, self.c_v, self.gd);
        let (u, v, a) = (&mut st.u[..n], &mut st.v[..n], &mut st.a[..n]);
        let (kd, ko, cd) = (&self.kd[..n], &self.ko[..n + 1], &self.cd[..n]);
        let (b, fc, inv_s) = (&self.b[..n], &self.fc[..n], &self.inv_s[..n]);
        let us = &mut self.us[..n + 2];
        for (((ui, vi), ai), usi) in u
            .iter()
            .zip(v.iter())
            .zip(a.iter())
            .zip(us[1..n + 1].iter_mut())
        {
            *usi = ui + dt * vi + c_u * ai;
        }
        let f_mid = 0.5 * (st.force + force_next);
        // Lanes of four with independent partial sums so the loop vectorises.
        let (mut work, mut diss) = ([0.0f64; 4], [0.0f64; 4]);
        for i in 0..n {
            let vs = v[i] + c_v * a[i];
            let ku = ko[i] * us[i] + kd[i] * us[i + 1] + ko[i + 1] * us[i + 2];
            let ai = (b[i] * force_next + fc[i] - ku - cd[i] * vs) * inv_s[i];
            let un = us[i + 1];
            let vn = vs + gd * ai;
            let du = un - u[i];
            work[i % 4] += du * (b[i] * f_mid + fc[i]);
            diss[i % 4] += du * cd[i] * 0.5 * (v[i] + vn);
            u[i] = un;
            v[i] = vn;
            a[i] = ai;
        }
        st.work += (work[0] + work[1]) + (work[2] + work[3]);
        st.dissipated += (diss[0] + diss[1]) + (diss[2] + diss[3]);
        st.force = force_next;
        st.step += 1;
        st.t = st.step as f64 * dt;
    }
}
