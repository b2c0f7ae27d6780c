//! The generalised-alpha family of one-step integrators (Chung and Hulbert 1993), which
//! contains Newmark-beta (`alpha_m = alpha_f = 0`) and, with `beta = 0`, the explicit central
//! difference method:
//!
//! ```text
//! M a_{n+1-am} + C v_{n+1-af} + K u_{n+1-af} = f_{n+1-af}
//! u_{n+1} = u_n + dt v_n + dt² ((1/2 - beta) a_n + beta a_{n+1})
//! v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1})
//! ```
//!
//! written in acceleration form with the effective matrix
//! `S = (1 - am) M + (1 - af) gamma dt C + (1 - af) beta dt² K`, factorised once. All matrices are
//! symmetric tridiagonal ([`Tri`]): the FE chain in physical coordinates, or diagonal in modal
//! coordinates. The load is `f(t) = b F(t) + f_const`. Each step is `O(n)` and allocates nothing.
//!
//! The stepper also accumulates the energy ledger with the midpoint rule that makes the average
//! acceleration method's discrete balance exact: work `+= du . (b (F_n + F_{n+1})/2 + f_const)`,
//! dissipation `+= du . C (v_n + v_{n+1})/2`, `du = u_{n+1} - u_n`.

use super::tridiag::{Tri, TriLdl};

/// The integration method, named as the scenario names it (`integration.method`) and carried
/// as this enum to the kernel: nothing downstream recognises a method by its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Newmark average acceleration (trapezoidal rule): beta = 1/4, gamma = 1/2.
    AverageAcceleration,
    /// Newmark linear acceleration: beta = 1/6, gamma = 1/2.
    LinearAcceleration,
    /// Newmark Fox-Goodwin: beta = 1/12, gamma = 1/2.
    FoxGoodwin,
    /// Newmark-beta with the given parameters.
    Newmark {
        /// beta.
        beta: f64,
        /// gamma.
        gamma: f64,
    },
    /// Generalised-alpha (Chung-Hulbert) with spectral radius at infinity `rho_infinity`.
    GeneralizedAlpha {
        /// rho_infinity in [0, 1].
        rho_infinity: f64,
    },
    /// Explicit central difference (Newmark beta = 0, gamma = 1/2).
    CentralDifference,
    /// The semi-discrete FE system integrated exactly in time, mode by mode
    /// (`crate::solver::exact`); the step only sets the output grid, planned as for average
    /// acceleration (its parameters are those of average acceleration where a stepper is asked for).
    Exact,
}

impl Method {
    /// The parameters of the method.
    pub fn params(self) -> AlphaParams {
        AlphaParams::of(self)
    }
    /// Newmark's `(beta, gamma)` for the members of the Newmark family, `None` for
    /// generalised-alpha.
    pub fn newmark_beta_gamma(self) -> Option<(f64, f64)> {
        match self {
            Method::AverageAcceleration => Some((0.25, 0.5)),
            Method::LinearAcceleration => Some((1.0 / 6.0, 0.5)),
            Method::FoxGoodwin => Some((1.0 / 12.0, 0.5)),
            Method::Newmark { beta, gamma } => Some((beta, gamma)),
            Method::CentralDifference => Some((0.0, 0.5)),
            Method::Exact => Some((0.25, 0.5)),
            Method::GeneralizedAlpha { .. } => None,
        }
    }
    /// Whether the method is explicit (central difference).
    pub fn is_explicit(self) -> bool {
        matches!(self, Method::CentralDifference)
    }
    /// The name printed by `check` and stored in outputs.
    pub fn name(self) -> String {
        match self {
            Method::AverageAcceleration => "Newmark average acceleration".into(),
            Method::LinearAcceleration => "Newmark linear acceleration".into(),
            Method::FoxGoodwin => "Newmark Fox-Goodwin".into(),
            Method::Newmark { beta, gamma } => format!("Newmark beta = {beta}, gamma = {gamma}"),
            Method::GeneralizedAlpha { rho_infinity } => {
                format!("generalised-alpha rho_inf = {rho_infinity}")
            }
            Method::CentralDifference => "central difference".into(),
            Method::Exact => "exact in time (modal, closed form)".into(),
        }
    }
}

/// Parameters of one member of the family, with the [`Method`] they come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlphaParams {
    /// Newmark beta.
    pub beta: f64,
    /// Newmark gamma.
    pub gamma: f64,
    /// alpha_m (0 for Newmark).
    pub alpha_m: f64,
    /// alpha_f (0 for Newmark).
    pub alpha_f: f64,
    /// The method (decides the kernel; never re-guessed from the numbers above).
    pub method: Method,
}

impl AlphaParams {
    /// The parameters of `method`.
    pub fn of(method: Method) -> Self {
        if let Method::GeneralizedAlpha { rho_infinity } = method {
            return Self::generalized_alpha(rho_infinity);
        }
        let (beta, gamma) = method.newmark_beta_gamma().unwrap_or((0.25, 0.5));
        Self {
            beta,
            gamma,
            alpha_m: 0.0,
            alpha_f: 0.0,
            method,
        }
    }
    /// Newmark-beta.
    pub fn newmark(beta: f64, gamma: f64) -> Self {
        Self::of(Method::Newmark { beta, gamma })
    }
    /// Average acceleration (trapezoidal rule): beta = 1/4, gamma = 1/2.
    pub fn average_acceleration() -> Self {
        Self::of(Method::AverageAcceleration)
    }
    /// Explicit central difference: beta = 0, gamma = 1/2.
    pub fn central_difference() -> Self {
        Self::of(Method::CentralDifference)
    }
    /// Generalised-alpha with spectral radius `rho_inf` at infinite frequency (second order,
    /// unconditionally stable, optimal high-frequency dissipation).
    pub fn generalized_alpha(rho_inf: f64) -> Self {
        let am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
        let af = rho_inf / (rho_inf + 1.0);
        let gamma = 0.5 - am + af;
        Self {
            beta: 0.25 * (1.0 - am + af).powi(2),
            gamma,
            alpha_m: am,
            alpha_f: af,
            method: Method::GeneralizedAlpha {
                rho_infinity: rho_inf,
            },
        }
    }
    /// Whether the method is a member of the Newmark family (`alpha_m = alpha_f = 0`).
    pub fn is_newmark(&self) -> bool {
        !matches!(self.method, Method::GeneralizedAlpha { .. })
    }
    /// Critical `omega dt` of an undamped mode (`f64::INFINITY` if unconditionally stable):
    /// `1 / sqrt(gamma/2 - beta)` for Newmark with `2 beta < gamma`.
    pub fn critical_omega_dt(&self) -> f64 {
        if self.is_newmark() && 2.0 * self.beta < self.gamma {
            1.0 / (0.5 * self.gamma - self.beta).sqrt()
        } else {
            f64::INFINITY
        }
    }
}

/// The linear system being integrated.
#[derive(Debug, Clone)]
pub struct LinearSystem {
    /// Mass matrix.
    pub m: Tri,
    /// Damping matrix.
    pub c: Tri,
    /// Stiffness matrix.
    pub k: Tri,
    /// Load shape of the excitation `F(t)`.
    pub b: Vec<f64>,
    /// Constant load.
    pub f_const: Vec<f64>,
}

/// State `(t, u, v, a)` plus the energy accumulators.
#[derive(Debug, Clone)]
pub struct State {
    /// Time in seconds.
    pub t: f64,
    /// Step count.
    pub step: u64,
    /// Displacements.
    pub u: Vec<f64>,
    /// Velocities.
    pub v: Vec<f64>,
    /// Accelerations.
    pub a: Vec<f64>,
    /// Excitation value `F(t)` at the current time.
    pub force: f64,
    /// Work of the external loads since the start, J.
    pub work: f64,
    /// Energy dissipated by `C` since the start, J.
    pub dissipated: f64,
}

/// A factorised integrator for one system and time step.
#[derive(Debug, Clone)]
pub struct Stepper {
    p: AlphaParams,
    dt: f64,
    sys: LinearSystem,
    s: TriLdl,
    damped: bool,
    /// The kernel of prescribed-force steps.
    kernel: Kernel,
    /// `g = S^-1 b` and `b^T g`, for steps with a motion-dependent bottom load.
    g: Vec<f64>,
    bg: f64,
    // scratch
    us: Vec<f64>,
    vs: Vec<f64>,
    tmp: Vec<f64>,
    rhs: Vec<f64>,
    cw: Vec<f64>,
    u_old: Vec<f64>,
    v_old: Vec<f64>,
    /// Tables of [`Stepper::free_bottom_bound`] (built at its first call).
    bound: Option<BoundTables>,
}

/// A bottom load that depends on the motion of the bottom node (a contact model), solved
/// together with the string within each step.
///
/// Within a step the string is linear, so the bottom node's displacement and velocity at
/// `t_{n+1}` are affine in the bottom force `F_{n+1}`: `u_b = u0 + gu F`, `v_b = v0 + gv F`
/// (`gu = (1 - alpha_f) beta dt² b^T S^-1 b`, the string's dynamic flexibility at the bottom for
/// this step). The load solves its own equations (e.g. Newton on the contact unknowns) for
/// the `F` consistent with them and returns it; the step then completes with that force. Sign:
/// `F` is the force on the string's bottom node along `+x`, as in `crate::excitation`.
pub trait BottomLoad {
    /// Returns `F_{n+1}` for the affine bottom response; `t_next_s` is `t_{n+1}`.
    fn solve(&mut self, t_next_s: f64, u0: f64, gu: f64, v0: f64, gv: f64) -> Result<f64, String>;
}

/// How the bottom force of a step is given.
enum Drive<'a> {
    Prescribed(f64),
    Coupled(&'a mut dyn BottomLoad),
}

/// The kernel that advances a step with a prescribed bottom force, chosen once from the
/// [`Method`] and the shape of the matrices.
#[derive(Debug, Clone)]
enum Kernel {
    /// Newmark on diagonal matrices (the modal formulation): one fused pass over the modes.
    Diagonal(DiagonalKernel),
    /// Central difference with a lumped (diagonal) mass on the FE chain.
    Explicit(super::kernels::DiagonalExplicit),
    /// Fused Newmark kernels for physical coordinates.
    Fused(super::kernels::FusedNewmark),
    /// The general generalised-alpha step (also every coupled step).
    General,
}

/// Precomputed inverse pivots of a diagonal Newmark system (one fused pass per step), and the
/// sums over the modes that the coupled step's energy increments need (see
/// [`Stepper::step_diagonal_coupled`]).
#[derive(Debug, Clone)]
struct DiagonalKernel {
    inv_s: Vec<f64>,
    /// `g . f_const` (`g = S^-1 b`).
    gf: f64,
    /// `sum c g²`.
    cgg: f64,
}

/// The blocks of four modes of [`Stepper::step_diagonal`] in AVX2 registers: the portable
/// loop's products and sums in its order (no fused multiply-add), so the same bits, and the
/// lanes of its work and dissipation. The compiler kept the portable loop on the baseline
/// target: 379 M instructions of 2 s of the main job, 48 per mode and step (the cachegrind
/// model, BENCHMARKS.md "Turn 2, eighteenth session").
struct DiagonalPass<'s> {
    /// `dt, c_u, c_v, beta dt², gamma dt, F_{n+1}, (F_n + F_{n+1}) / 2`.
    consts: [f64; 7],
    b: &'s [f64],
    fc: &'s [f64],
    k: &'s [f64],
    c: &'s [f64],
    inv_s: &'s [f64],
}

impl DiagonalPass<'_> {
    /// Every mode (`n` the common length); returns the lanes of the work and the
    /// dissipation. The blocks of four with AVX2 (chosen at run time)
    /// [`DiagonalPass::run_avx2`], else [`DiagonalPass::run_body`] (the same bits); the modes
    /// past the last block on lane 0.
    fn run(&self, u: &mut [f64], v: &mut [f64], a: &mut [f64]) -> ([f64; 4], [f64; 4]) {
        #[cfg(target_arch = "x86_64")]
        let (mut work, mut diss) = if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present (checked at run time); the pass reads and writes the
            // slices within their common length.
            unsafe { self.run_avx2(u, v, a) }
        } else {
            self.run_body(u, v, a)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let (mut work, mut diss) = self.run_body(u, v, a);
        let n = self.len(u, v, a);
        let [dt, c_u, c_v, bd, gd, force_next, f_mid] = self.consts;
        let (b, fc, k, c, inv_s) = (self.b, self.fc, self.k, self.c, self.inv_s);
        for i in n / 4 * 4..n {
            let us = u[i] + dt * v[i] + c_u * a[i];
            let vs = v[i] + c_v * a[i];
            let a_new = (b[i] * force_next + fc[i] - k[i] * us - c[i] * vs) * inv_s[i];
            let u_new = us + bd * a_new;
            let v_new = vs + gd * a_new;
            let du = u_new - u[i];
            work[0] += du * (b[i] * f_mid + fc[i]);
            diss[0] += du * c[i] * 0.5 * (v[i] + v_new);
            u[i] = u_new;
            v[i] = v_new;
            a[i] = a_new;
        }
        (work, diss)
    }

    /// The portable pass over the blocks of four: lanes with independent partial sums.
    fn run_body(&self, u: &mut [f64], v: &mut [f64], a: &mut [f64]) -> ([f64; 4], [f64; 4]) {
        let n = self.len(u, v, a);
        let lanes = n / 4 * 4;
        let [dt, c_u, c_v, bd, gd, force_next, f_mid] = self.consts;
        let (mut work, mut diss) = ([0.0f64; 4], [0.0f64; 4]);
        let it = u[..lanes]
            .chunks_exact_mut(4)
            .zip(v[..lanes].chunks_exact_mut(4))
            .zip(a[..lanes].chunks_exact_mut(4))
            .zip(self.b[..lanes].chunks_exact(4))
            .zip(self.fc[..lanes].chunks_exact(4))
            .zip(self.k[..lanes].chunks_exact(4))
            .zip(self.c[..lanes].chunks_exact(4))
            .zip(self.inv_s[..lanes].chunks_exact(4));
        for (((((((u4, v4), a4), b4), f4), k4), c4), s4) in it {
            for l in 0..4 {
                let us = u4[l] + dt * v4[l] + c_u * a4[l];
                let vs = v4[l] + c_v * a4[l];
                let a_new = (b4[l] * force_next + f4[l] - k4[l] * us - c4[l] * vs) * s4[l];
                let u_new = us + bd * a_new;
                let v_new = vs + gd * a_new;
                let du = u_new - u4[l];
                work[l] += du * (b4[l] * f_mid + f4[l]);
                diss[l] += du * c4[l] * 0.5 * (v4[l] + v_new);
                u4[l] = u_new;
                v4[l] = v_new;
                a4[l] = a_new;
            }
        }
        (work, diss)
    }

    /// The common length of the pass's slices.
    fn len(&self, u: &[f64], v: &[f64], a: &[f64]) -> usize {
        [u.len(), v.len(), a.len(), self.b.len(), self.fc.len()]
            .into_iter()
            .chain([self.k.len(), self.c.len(), self.inv_s.len()])
            .fold(usize::MAX, usize::min)
    }

    /// [`DiagonalPass::run_body`] in AVX2 registers, one block of four modes to a register.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(&self, u: &mut [f64], v: &mut [f64], a: &mut [f64]) -> ([f64; 4], [f64; 4]) {
        use std::arch::x86_64::{
            _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_setzero_pd,
            _mm256_storeu_pd, _mm256_sub_pd,
        };
        let n = self.len(u, v, a);
        let lanes = n / 4 * 4;
        let [dt, c_u, c_v, bd, gd, force, f_mid] = self.consts.map(|x| _mm256_set1_pd(x));
        let half = _mm256_set1_pd(0.5);
        let (pu, pv, pa) = (u.as_mut_ptr(), v.as_mut_ptr(), a.as_mut_ptr());
        let (pb, pf, pk, pc, ps) = (
            self.b.as_ptr(),
            self.fc.as_ptr(),
            self.k.as_ptr(),
            self.c.as_ptr(),
            self.inv_s.as_ptr(),
        );
        let (mut work, mut diss) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        for j in (0..lanes).step_by(4) {
            // SAFETY: j + 3 < lanes <= every slice's length.
            unsafe {
                let (x, y, z) = (
                    _mm256_loadu_pd(pu.add(j)),
                    _mm256_loadu_pd(pv.add(j)),
                    _mm256_loadu_pd(pa.add(j)),
                );
                let (b, f, k, c, s) = (
                    _mm256_loadu_pd(pb.add(j)),
                    _mm256_loadu_pd(pf.add(j)),
                    _mm256_loadu_pd(pk.add(j)),
                    _mm256_loadu_pd(pc.add(j)),
                    _mm256_loadu_pd(ps.add(j)),
                );
                // us = u + dt v + c_u a, vs = v + c_v a
                let us = _mm256_add_pd(
                    _mm256_add_pd(x, _mm256_mul_pd(dt, y)),
                    _mm256_mul_pd(c_u, z),
                );
                let vs = _mm256_add_pd(y, _mm256_mul_pd(c_v, z));
                // a' = (b F + f - k us - c vs) s
                let r = _mm256_sub_pd(
                    _mm256_sub_pd(
                        _mm256_add_pd(_mm256_mul_pd(b, force), f),
                        _mm256_mul_pd(k, us),
                    ),
                    _mm256_mul_pd(c, vs),
                );
                let an = _mm256_mul_pd(r, s);
                let un = _mm256_add_pd(us, _mm256_mul_pd(bd, an));
                let vn = _mm256_add_pd(vs, _mm256_mul_pd(gd, an));
                let du = _mm256_sub_pd(un, x);
                // work += du (b f_mid + f), diss += du c 0.5 (v + v')
                work = _mm256_add_pd(
                    work,
                    _mm256_mul_pd(du, _mm256_add_pd(_mm256_mul_pd(b, f_mid), f)),
                );
                diss = _mm256_add_pd(
                    diss,
                    _mm256_mul_pd(
                        _mm256_mul_pd(_mm256_mul_pd(du, c), half),
                        _mm256_add_pd(y, vn),
                    ),
                );
                _mm256_storeu_pd(pu.add(j), un);
                _mm256_storeu_pd(pv.add(j), vn);
                _mm256_storeu_pd(pa.add(j), an);
            }
        }
        let (mut w, mut d) = ([0.0f64; 4], [0.0f64; 4]);
        // SAFETY: w and d hold 4 values each.
        unsafe {
            _mm256_storeu_pd(w.as_mut_ptr(), work);
            _mm256_storeu_pd(d.as_mut_ptr(), diss);
        }
        (w, d)
    }
}

/// Pass 1 of [`Stepper::step_diagonal_coupled`] over the modes: the `F_{n+1} = 0` step and
/// its sums, in lanes of four (the same code for the baseline target and with AVX2, chosen at
/// run time; no fused multiply-add, so both give the same bits).
struct CoupledPass<'s> {
    dt: f64,
    c_u: f64,
    c_v: f64,
    bd: f64,
    gd: f64,
    c: &'s [f64],
    k: &'s [f64],
    b: &'s [f64],
    fc: &'s [f64],
    inv_s: &'s [f64],
    g: &'s [f64],
}

impl CoupledPass<'_> {
    /// Returns the lane sums of `b.u0`, `b.v0`, `b.du0`, `f.du0`, `sum c du0 (v_n + v0)`,
    /// `sum c g (beta dt² (v_n + v0) + gamma dt du0)`.
    fn run(&self, u: &mut [f64], v: &mut [f64], a: &mut [f64]) -> [[f64; 4]; 6] {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present (checked at run time); the pass only reads and writes
            // the slices it is given.
            return unsafe { self.run_avx2(u, v, a) };
        }
        self.body(u, v, a)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(&self, u: &mut [f64], v: &mut [f64], a: &mut [f64]) -> [[f64; 4]; 6] {
        self.body(u, v, a)
    }

    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // lanes of partial sums, indexed like the modes
    fn body(&self, u: &mut [f64], v: &mut [f64], a: &mut [f64]) -> [[f64; 4]; 6] {
        let n = u.len().min(v.len()).min(a.len()).min(self.g.len());
        let (c, k, b, fc, inv_s, g) = (
            &self.c[..n],
            &self.k[..n],
            &self.b[..n],
            &self.fc[..n],
            &self.inv_s[..n],
            &self.g[..n],
        );
        let (u, v, a) = (&mut u[..n], &mut v[..n], &mut a[..n]);
        let (dt, c_u, c_v, bd, gd) = (self.dt, self.c_u, self.c_v, self.bd, self.gd);
        let mut acc = [[0.0f64; 4]; 6];
        let lanes = n / 4 * 4;
        let mut i = 0;
        while i < n {
            // lanes of four, then the rest on lane 0
            let width = if i < lanes { 4 } else { 1 };
            for l in 0..width {
                let j = i + l;
                let us = u[j] + dt * v[j] + c_u * a[j];
                let vs = v[j] + c_v * a[j];
                let a0 = (fc[j] - k[j] * us - c[j] * vs) * inv_s[j];
                let u0 = us + bd * a0;
                let v0 = vs + gd * a0;
                let du0 = u0 - u[j];
                let vsum = v[j] + v0;
                acc[0][l] += b[j] * u0;
                acc[1][l] += b[j] * v0;
                acc[2][l] += b[j] * du0;
                acc[3][l] += fc[j] * du0;
                acc[4][l] += c[j] * du0 * vsum;
                acc[5][l] += c[j] * g[j] * (bd * vsum + gd * du0);
                u[j] = u0;
                v[j] = v0;
                a[j] = a0;
            }
            i += width;
        }
        acc
    }
}

/// An upper bound of the string's bottom displacement `u_b = b . u` at every step of a
/// force-free interval (`F = 0` at each step time) that starts from the state it was built
/// from ([`Stepper::free_bottom_bound`]), for average acceleration in modal coordinates.
///
/// With `F = 0` each elastic mode (`k > 0`, `c >= 0`) in `r = u - f/k` keeps
/// `E = v² + k r²` non-increasing: the trapezoidal rule gives `u_{n+1} - u_n = dt (v_n +
/// v_{n+1}) / 2` and `v_{n+1} - v_n = dt (a_n + a_{n+1}) / 2` with `a = -k r - c v`, so
/// `E_{n+1} - E_n = -c dt (v_n + v_{n+1})² / 2 <= 0`. Hence `|r_n| <= A = sqrt(E_0 / k)` and
/// `|u_n - u_0| <= min(2 A, n dt sqrt(k) A)` (each step moves `u` by at most
/// `dt max |v| <= dt sqrt(E_0)`). A mode with `k = 0` (the rigid body, `c = 0`) moves exactly
/// as `u_0 + v_0 t + f t² / 2`. Summing with `|b|`:
///
/// ```text
/// u_b(t) <= min( R(t) + C + sum |b| A ,
///                u_b(0) + (R(t) - R(0)) + t sum_{low} |b| sqrt(k) A + 2 sum_{high} |b| A )
/// ```
///
/// `R` the rigid modes' part, `C = sum b f/k`; "low" are the modes with `sqrt(k) horizon <= 2`.
/// A relative margin of 1e-9 of the magnitudes covers rounding (a step rounds at ~1e-16
/// relative, a jump at ~1e-15).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeBottomBound {
    base: f64,
    ur: f64,
    vr: f64,
    ar: f64,
    c: f64,
    c_abs: f64,
    r: f64,
    w_low: f64,
    r_high: f64,
}

impl FreeBottomBound {
    /// The bound at time `t_s` after the start of the interval.
    pub fn upper(&self, t_s: f64) -> f64 {
        let drift = self.vr * t_s + 0.5 * self.ar * t_s * t_s;
        let global = self.ur + drift + self.c + self.r;
        let local = self.base + drift + t_s * self.w_low + 2.0 * self.r_high;
        let scale = self.ur.abs()
            + self.base.abs()
            + self.vr.abs() * t_s
            + 0.5 * self.ar.abs() * t_s * t_s
            + self.c_abs
            + self.r
            + t_s * self.w_low
            + 2.0 * self.r_high;
        global.min(local) + 1e-9 * scale
    }
}

/// Per-mode tables of [`Stepper::free_bottom_bound`]: `ue = f/k`, `1/k`, `|b|`, and `|b| sqrt(k)`
/// for the modes bounded by their speed (`sqrt(k) horizon <= 2`, else `|b|` in `high`); zero
/// for the rigid modes, which are summed apart.
#[derive(Debug, Clone)]
struct BoundTables {
    horizon_s: f64,
    ue: Vec<f64>,
    inv_k: Vec<f64>,
    babs: Vec<f64>,
    low: Vec<f64>,
    high: Vec<f64>,
    rigid: Vec<usize>,
    c: f64,
    c_abs: f64,
}

impl BoundTables {
    fn new(sys: &LinearSystem, horizon_s: f64) -> Option<Self> {
        let n = sys.b.len();
        let mut t = Self {
            horizon_s,
            ue: vec![0.0; n],
            inv_k: vec![0.0; n],
            babs: vec![0.0; n],
            low: vec![0.0; n],
            high: vec![0.0; n],
            rigid: Vec::new(),
            c: 0.0,
            c_abs: 0.0,
        };
        for i in 0..n {
            let (b, k, c, f) = (sys.b[i], sys.k.diag[i], sys.c.diag[i], sys.f_const[i]);
            if !(k >= 0.0 && c >= 0.0 && k.is_finite() && b.is_finite() && f.is_finite()) {
                return None;
            }
            if k == 0.0 {
                if c != 0.0 {
                    return None;
                }
                t.rigid.push(i);
                continue;
            }
            t.ue[i] = f / k;
            t.inv_k[i] = 1.0 / k;
            t.babs[i] = b.abs();
            let omega = k.sqrt();
            if omega * horizon_s <= 2.0 {
                t.low[i] = b.abs() * omega;
            } else {
                t.high[i] = b.abs();
            }
            t.c += b * t.ue[i];
            t.c_abs += (b * t.ue[i]).abs();
        }
        Some(t)
    }

    /// `b.u`, `sum |b| A`, `sum_low |b| sqrt(k) A`, `sum_high |b| A` with
    /// `A = sqrt((u - ue)² + v²/k)`.
    fn sums(&self, b: &[f64], u: &[f64], v: &[f64]) -> [f64; 4] {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present (checked at run time); the pass only reads the slices.
            return unsafe { self.sums_avx2(b, u, v) };
        }
        self.sums_body(b, u, v)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn sums_avx2(&self, b: &[f64], u: &[f64], v: &[f64]) -> [f64; 4] {
        self.sums_body(b, u, v)
    }

    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // lanes of partial sums, indexed like the modes
    fn sums_body(&self, b: &[f64], u: &[f64], v: &[f64]) -> [f64; 4] {
        let n = self.ue.len().min(b.len()).min(u.len()).min(v.len());
        let (b, u, v) = (&b[..n], &u[..n], &v[..n]);
        let (ue, inv_k, babs, low, high) = (
            &self.ue[..n],
            &self.inv_k[..n],
            &self.babs[..n],
            &self.low[..n],
            &self.high[..n],
        );
        let mut acc = [[0.0f64; 4]; 4];
        let lanes = n / 4 * 4;
        let mut i = 0;
        while i < n {
            let width = if i < lanes { 4 } else { 1 };
            for l in 0..width {
                let j = i + l;
                let r = u[j] - ue[j];
                let amp = (r * r + v[j] * v[j] * inv_k[j]).sqrt();
                acc[0][l] += b[j] * u[j];
                acc[1][l] += babs[j] * amp;
                acc[2][l] += low[j] * amp;
                acc[3][l] += high[j] * amp;
            }
            i += width;
        }
        acc.map(|x| (x[0] + x[1]) + (x[2] + x[3]))
    }
}

/// The effective matrix is not positive definite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NotPositiveDefinite;

impl Stepper {
    /// Factorises the effective matrix.
    pub fn new(sys: LinearSystem, p: AlphaParams, dt: f64) -> Result<Self, NotPositiveDefinite> {
        let a_m = 1.0 - p.alpha_m;
        let a_c = (1.0 - p.alpha_f) * p.gamma * dt;
        let a_k = (1.0 - p.alpha_f) * p.beta * dt * dt;
        let mc = Tri::combine(a_m, &sys.m, a_c, &sys.c);
        let s = Tri::combine(1.0, &mc, a_k, &sys.k);
        let s = TriLdl::new(&s).ok_or(NotPositiveDefinite)?;
        let n = sys.m.n();
        let damped = sys.c.diag.iter().chain(&sys.c.off).any(|&v| v != 0.0);
        let newmark = p.is_newmark();
        let kernel = if newmark && sys.m.is_diagonal() && sys.c.is_diagonal() && sys.k.is_diagonal()
        {
            let inv_s: Vec<f64> = (0..n)
                .map(|i| 1.0 / (sys.m.diag[i] + a_c * sys.c.diag[i] + a_k * sys.k.diag[i]))
                .collect();
            Kernel::Diagonal(DiagonalKernel {
                inv_s,
                gf: 0.0,
                cgg: 0.0,
            })
        } else if let Some(k) = p
            .method
            .is_explicit()
            .then(|| super::kernels::DiagonalExplicit::new(&sys, dt))
            .flatten()
        {
            Kernel::Explicit(k)
        } else if let Some(k) = (newmark && n >= 2)
            .then(|| super::kernels::FusedNewmark::new(&sys, p.beta, p.gamma, dt))
            .flatten()
        {
            Kernel::Fused(k)
        } else {
            Kernel::General
        };
        let mut g = sys.b.clone();
        s.solve_in_place(&mut g);
        let bg = sys.b.iter().zip(&g).map(|(p, q)| p * q).sum();
        let mut kernel = kernel;
        if let Kernel::Diagonal(d) = &mut kernel {
            d.gf = g.iter().zip(&sys.f_const).map(|(p, q)| p * q).sum();
            d.cgg = g.iter().zip(&sys.c.diag).map(|(p, c)| c * p * p).sum();
        }
        Ok(Self {
            p,
            dt,
            sys,
            s,
            damped,
            kernel,
            g,
            bg,
            us: vec![0.0; n],
            vs: vec![0.0; n],
            tmp: vec![0.0; n],
            rhs: vec![0.0; n],
            cw: vec![0.0; n],
            u_old: vec![0.0; n],
            v_old: vec![0.0; n],
            bound: None,
        })
    }

    /// The system.
    pub fn system(&self) -> &LinearSystem {
        &self.sys
    }
    /// Time step in seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The bound of the bottom displacement over a force-free interval from `st`
    /// ([`FreeBottomBound`]); `horizon_s` picks the modes bounded by their speed (the tables
    /// are built at the first call). `None` unless the system is diagonal, integrated with
    /// average acceleration, `F = 0` at `st`, and every mode has `k >= 0`, `c >= 0` (`c = 0`
    /// where `k = 0`).
    pub fn free_bottom_bound(&mut self, st: &State, horizon_s: f64) -> Option<FreeBottomBound> {
        let average = self.p.is_newmark() && self.p.beta == 0.25 && self.p.gamma == 0.5;
        if !(matches!(self.kernel, Kernel::Diagonal(_)) && average && st.force == 0.0) {
            return None;
        }
        if self.bound.as_ref().is_none_or(|t| t.horizon_s != horizon_s) {
            self.bound = BoundTables::new(&self.sys, horizon_s);
        }
        let t = self.bound.as_ref()?;
        let mut out = FreeBottomBound {
            base: 0.0,
            ur: 0.0,
            vr: 0.0,
            ar: 0.0,
            c: t.c,
            c_abs: t.c_abs,
            r: 0.0,
            w_low: 0.0,
            r_high: 0.0,
        };
        [out.base, out.r, out.w_low, out.r_high] = t.sums(&self.sys.b, &st.u, &st.v);
        for &i in &t.rigid {
            out.ur += self.sys.b[i] * st.u[i];
            out.vr += self.sys.b[i] * st.v[i];
            out.ar += self.sys.b[i] * self.sys.f_const[i];
        }
        out.base.is_finite().then_some(out)
    }

    /// State at rest at `t = 0` with the consistent initial acceleration
    /// `M a_0 = b F(0) + f_const`.
    pub fn rest(&self, force0: f64) -> Result<State, NotPositiveDefinite> {
        let n = self.sys.m.n();
        let mut a: Vec<f64> = (0..n)
            .map(|i| self.sys.b[i] * force0 + self.sys.f_const[i])
            .collect();
        TriLdl::new(&self.sys.m)
            .ok_or(NotPositiveDefinite)?
            .solve_in_place(&mut a);
        Ok(State {
            t: 0.0,
            step: 0,
            u: vec![0.0; n],
            v: vec![0.0; n],
            a,
            force: force0,
            work: 0.0,
            dissipated: 0.0,
        })
    }

    /// Advances `st` by one step; `force_next` is `F(t + dt)`.
    #[inline]
    pub fn step(&mut self, st: &mut State, force_next: f64) {
        match &mut self.kernel {
            Kernel::Diagonal(_) => self.step_diagonal(st, force_next),
            Kernel::Explicit(k) => k.step(st, force_next),
            Kernel::Fused(k) => k.step(st, force_next),
            // A prescribed force cannot fail.
            Kernel::General => {
                let _ = self.step_general(st, Drive::Prescribed(force_next));
            }
        }
    }

    /// Advances `st` by one step with the bottom force given by `load` (solved with the step).
    pub fn step_coupled(
        &mut self,
        st: &mut State,
        load: &mut dyn BottomLoad,
    ) -> Result<(), String> {
        if matches!(self.kernel, Kernel::Diagonal(_)) {
            return self.step_diagonal_coupled(st, load);
        }
        self.step_general(st, Drive::Coupled(load))
    }

    /// [`Stepper::step_coupled`] through the general generalised-alpha step (the reference the
    /// fused diagonal kernel is tested against).
    #[doc(hidden)]
    pub fn step_coupled_general(
        &mut self,
        st: &mut State,
        load: &mut dyn BottomLoad,
    ) -> Result<(), String> {
        self.step_general(st, Drive::Coupled(load))
    }

    /// The coupled step of a diagonal Newmark system (the modal formulation) in two passes.
    ///
    /// Pass 1 advances every mode with `F_{n+1} = 0` (`a0 = (f - k u* - c v*) / s`,
    /// `u0 = u* + beta dt² a0`, `v0 = v* + gamma dt a0`), stores that state and sums the bottom
    /// functional `b . u0`, `b . v0` and the energy terms; the load then solves for `F` against
    /// `u_b = b . u0 + beta dt² (b . g) F`, `v_b = b . v0 + gamma dt (b . g) F`, and pass 2 (only
    /// for `F != 0`) adds `F g` to the accelerations (`beta dt² F g`, `gamma dt F g` to `u`, `v`).
    /// With `du = du0 + beta dt² F g` and `v_n + v_{n+1} = (v_n + v0) + gamma dt F g` the
    /// stepper's midpoint increments are polynomials in `F`:
    ///
    /// ```text
    /// work = f_mid (b.du0 + beta dt² F b.g) + f.du0 + beta dt² F g.f,   f_mid = (F_n + F) / 2
    /// diss = (sum c du0 (v_n + v0) + F sum c g (beta dt² (v_n + v0) + gamma dt du0)
    ///         + F² beta dt² gamma dt sum c g²) / 2
    /// ```
    ///
    /// The same arithmetic as the general step with zero off-diagonals, to rounding.
    fn step_diagonal_coupled(
        &mut self,
        st: &mut State,
        load: &mut dyn BottomLoad,
    ) -> Result<(), String> {
        let Kernel::Diagonal(kernel) = &self.kernel else {
            return Err("internal: the fused coupled step needs the diagonal kernel".into());
        };
        let AlphaParams { beta, gamma, .. } = self.p;
        let dt = self.dt;
        let n = st.u.len();
        let (c_u, c_v) = (dt * dt * (0.5 - beta), dt * (1.0 - gamma));
        let (bd, gd) = (beta * dt * dt, gamma * dt);
        let (c, k) = (&self.sys.c.diag[..n], &self.sys.k.diag[..n]);
        let (b, fc, inv_s, g) = (
            &self.sys.b[..n],
            &self.sys.f_const[..n],
            &kernel.inv_s[..n],
            &self.g[..n],
        );
        let (u, v, a) = (&mut st.u[..n], &mut st.v[..n], &mut st.a[..n]);
        let pass = CoupledPass {
            dt,
            c_u,
            c_v,
            bd,
            gd,
            c,
            k,
            b,
            fc,
            inv_s,
            g,
        };
        let acc = pass.run(u, v, a);
        let sum = |x: &[f64; 4]| (x[0] + x[1]) + (x[2] + x[3]);
        let [ub, vb, w_b, w_f, d0, d1] = acc.map(|x| sum(&x));
        let w = self.bg;
        let f = load.solve((st.step + 1) as f64 * dt, ub, bd * w, vb, gd * w)?;
        if !f.is_finite() {
            return Err(format!("the bottom load returned a non-finite force {f}"));
        }
        if f != 0.0 {
            let (ku, kv) = (bd * f, gd * f);
            for i in 0..n {
                a[i] += f * g[i];
                u[i] += ku * g[i];
                v[i] += kv * g[i];
            }
        }
        let f_mid = 0.5 * (st.force + f);
        st.work += f_mid * (w_b + bd * f * w) + w_f + bd * f * kernel.gf;
        st.dissipated += 0.5 * (d0 + f * d1 + f * f * bd * gd * kernel.cgg);
        st.force = f;
        st.step += 1;
        st.t = st.step as f64 * dt;
        Ok(())
    }

    fn step_general(&mut self, st: &mut State, drive: Drive<'_>) -> Result<(), String> {
        let force_next = match &drive {
            Drive::Prescribed(f) => *f,
            Drive::Coupled(_) => 0.0,
        };
        let AlphaParams {
            beta,
            gamma,
            alpha_m: am,
            alpha_f: af,
            ..
        } = self.p;
        let dt = self.dt;
        let n = st.u.len();
        let c_u = dt * dt * (0.5 - beta);
        let c_v = dt * (1.0 - gamma);
        self.u_old.copy_from_slice(&st.u);
        self.v_old.copy_from_slice(&st.v);
        for i in 0..n {
            self.us[i] = st.u[i] + dt * st.v[i] + c_u * st.a[i];
            self.vs[i] = st.v[i] + c_v * st.a[i];
        }
        let f_alpha = (1.0 - af) * force_next + af * st.force;
        // rhs = f - K[(1-af) u* + af u] - C[(1-af) v* + af v] - am M a
        for i in 0..n {
            self.tmp[i] = (1.0 - af) * self.us[i] + af * st.u[i];
        }
        self.sys.k.mul_into(&self.tmp, &mut self.rhs);
        for i in 0..n {
            self.rhs[i] = self.sys.b[i] * f_alpha + self.sys.f_const[i] - self.rhs[i];
        }
        if self.damped {
            for i in 0..n {
                self.tmp[i] = (1.0 - af) * self.vs[i] + af * st.v[i];
            }
            self.sys.c.mul_into(&self.tmp, &mut self.cw);
            for i in 0..n {
                self.rhs[i] -= self.cw[i];
            }
        }
        if am != 0.0 {
            self.sys.m.mul_into(&st.a, &mut self.tmp);
            for i in 0..n {
                self.rhs[i] -= am * self.tmp[i];
            }
        }
        self.s.solve_in_place(&mut self.rhs);
        let (bd, gd) = (beta * dt * dt, gamma * dt);
        let force_next = match drive {
            Drive::Prescribed(f) => f,
            Drive::Coupled(load) => {
                // rhs holds a0 (the step with F_{n+1} = 0); a = a0 + (1 - af) F g.
                let (mut u0, mut v0) = (0.0, 0.0);
                for i in 0..n {
                    u0 += self.sys.b[i] * (self.us[i] + bd * self.rhs[i]);
                    v0 += self.sys.b[i] * (self.vs[i] + gd * self.rhs[i]);
                }
                let w = (1.0 - af) * self.bg;
                let f = load.solve((st.step + 1) as f64 * dt, u0, bd * w, v0, gd * w)?;
                if !f.is_finite() {
                    return Err(format!("the bottom load returned a non-finite force {f}"));
                }
                let k = (1.0 - af) * f;
                for i in 0..n {
                    self.rhs[i] += k * self.g[i];
                }
                f
            }
        };
        let f_mid = 0.5 * (st.force + force_next);
        let mut work = 0.0;
        for i in 0..n {
            let a_new = self.rhs[i];
            let u_new = self.us[i] + bd * a_new;
            work += (u_new - self.u_old[i]) * (self.sys.b[i] * f_mid + self.sys.f_const[i]);
            st.a[i] = a_new;
            st.u[i] = u_new;
            st.v[i] = self.vs[i] + gd * a_new;
        }
        st.work += work;
        if self.damped {
            // dissipated += du . C (v_old + v_new)/2
            for i in 0..n {
                self.tmp[i] = 0.5 * (self.v_old[i] + st.v[i]);
                self.vs[i] = st.u[i] - self.u_old[i];
            }
            st.dissipated += self.sys.c.bilinear(&self.vs, &self.tmp);
        }
        st.force = force_next;
        st.step += 1;
        st.t = st.step as f64 * dt;
        Ok(())
    }

    /// One step for a diagonal Newmark system, fused into a single pass over the modes
    /// (arithmetically identical to [`Stepper::step`]'s general path with zero off-diagonals).
    #[inline]
    fn step_diagonal(&mut self, st: &mut State, force_next: f64) {
        let Kernel::Diagonal(kernel) = &self.kernel else {
            return;
        };
        let AlphaParams { beta, gamma, .. } = self.p;
        let dt = self.dt;
        let n = st.u.len();
        let (c_u, c_v) = (dt * dt * (0.5 - beta), dt * (1.0 - gamma));
        let (bd, gd) = (beta * dt * dt, gamma * dt);
        let f_mid = 0.5 * (st.force + force_next);
        let (c, k) = (&self.sys.c.diag[..n], &self.sys.k.diag[..n]);
        let (b, fc, inv_s) = (&self.sys.b[..n], &self.sys.f_const[..n], &kernel.inv_s[..n]);
        let (u, v, a) = (&mut st.u[..n], &mut st.v[..n], &mut st.a[..n]);
        // Lanes of four with independent partial sums for the energy increments (a single
        // running sum would fix the order of the additions).
        let pass = DiagonalPass {
            consts: [dt, c_u, c_v, bd, gd, force_next, f_mid],
            b,
            fc,
            k,
            c,
            inv_s,
        };
        let (work, diss) = pass.run(u, v, a);
        let work = (work[0] + work[1]) + (work[2] + work[3]);
        let diss = (diss[0] + diss[1]) + (diss[2] + diss[3]);
        st.work += work;
        st.dissipated += diss;
        st.force = force_next;
        st.step += 1;
        st.t = st.step as f64 * dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{BodySpec, ContactLaw, ContactModel, ContactSpec, RockLaw, StringLoad};

    /// The diagonal step's pass in AVX2 registers gives the portable pass's bits: the new
    /// state and the lanes of the work and the dissipation.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn diagonal_pass_builds_agree() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        for n in [3usize, 4, 9, 64, 67] {
            let x = |j: usize, i: usize| {
                0.1 + 0.37 * ((j * 7 + i * 13) % 11) as f64 - 0.9 * (i as f64).sin()
            };
            let col =
                |i: usize, f: fn(f64) -> f64| -> Vec<f64> { (0..n).map(|j| f(x(j, i))).collect() };
            let b = col(1, |y| y);
            let fc = col(2, |y| y);
            let k = col(3, |y| 1e6 * y.abs());
            let c = col(4, |y| 10.0 * y.abs());
            let inv_s = col(5, |y| 1.0 / (1.0 + y.abs()));
            let pass = DiagonalPass {
                consts: [2e-6, 1e-12, 1e-6, 1e-12, 1e-6, 123.4, 61.7],
                b: &b,
                fc: &fc,
                k: &k,
                c: &c,
                inv_s: &inv_s,
            };
            let state = |i: usize| -> Vec<f64> { (0..n).map(|j| x(j, 6 + i)).collect() };
            let (mut ua, mut va, mut aa) = (state(0), state(1), state(2));
            let (mut ub, mut vb, mut ab) = (state(0), state(1), state(2));
            let (wa, da) = pass.run_body(&mut ua, &mut va, &mut aa);
            // SAFETY: AVX2 is present (checked above).
            let (wb, db) = unsafe { pass.run_avx2(&mut ub, &mut vb, &mut ab) };
            let bits = |x: &[f64]| x.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&wa), bits(&wb), "work, n {n}");
            assert_eq!(bits(&da), bits(&db), "dissipation, n {n}");
            assert_eq!(bits(&ua), bits(&ub), "u, n {n}");
            assert_eq!(bits(&va), bits(&vb), "v, n {n}");
            assert_eq!(bits(&aa), bits(&ab), "a, n {n}");
            assert!(
                n < 4 || wa.iter().chain(&da).all(|w| *w != 0.0),
                "a pass that sums nothing"
            );
        }
    }

    /// The modal system of the paper's free-free string (128.07 m, Table 1, `zeta = 0.001`,
    /// the feed force 2608.3 N on the top) with `modes` modes: `M = I`, `K = omega²`,
    /// `C = 2 zeta omega`, `b = X(l)`, `f = X(0) F_feed` (docs/physics.md §2).
    fn paper_modes(modes: usize) -> LinearSystem {
        let (l, s, rho, e): (f64, f64, f64, f64) = (128.07, 0.0057, 7850.0, 2.06e11);
        let a = (e / rho).sqrt();
        let m = rho * s * l;
        let x_at = |i: usize, x: f64| {
            if i == 0 {
                1.0 / m.sqrt()
            } else {
                (2.0 / m).sqrt() * (i as f64 * std::f64::consts::PI * x / l).cos()
            }
        };
        let omega: Vec<f64> = (0..modes)
            .map(|i| i as f64 * std::f64::consts::PI * a / l)
            .collect();
        LinearSystem {
            m: Tri {
                diag: vec![1.0; modes],
                off: vec![0.0; modes - 1],
            },
            c: Tri {
                diag: omega.iter().map(|w| 2.0 * 0.001 * w).collect(),
                off: vec![0.0; modes - 1],
            },
            k: Tri {
                diag: omega.iter().map(|w| w * w).collect(),
                off: vec![0.0; modes - 1],
            },
            b: (0..modes).map(|i| x_at(i, l)).collect(),
            f_const: (0..modes).map(|i| x_at(i, 0.0) * 2608.3).collect(),
        }
    }

    /// The train of scenarios/contact-paper-128m.toml with the given string load.
    fn paper_train(string_load: StringLoad) -> ContactSpec {
        let law = |k: f64| ContactLaw {
            stiffness_n_m: k,
            derived: false,
            gap_m: 0.0,
            damping_n_s_m: 0.0,
        };
        ContactSpec {
            piston: BodySpec::Rigid { mass_kg: 12.0 },
            bit: BodySpec::Rigid { mass_kg: 22.44 },
            piston_bit: law(1.7909e9),
            string_load,
            rock: RockLaw {
                loading_stiffness_n_m: 4.4416e7,
                unloading_stiffness_n_m: 4.4491e7,
                gap_m: 0.0,
            },
            impact_velocity_m_s: 7.2,
            period_s: 0.05,
        }
    }

    fn max_abs(x: &[f64]) -> f64 {
        x.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    /// The fused coupled step of the diagonal kernel equals the general generalised-alpha step
    /// to rounding over 5000 steps (20 ms: the first blow, its rebounds and the bit resting on
    /// the string) for each string load. Tolerance 1e-12 relative to each quantity's largest
    /// magnitude: the two differ by the order of additions (a few ulps per step, ~1e-16
    /// relative), and the measured difference stays below ~1e-13 over these steps; a wrong
    /// gain or energy term shows at 1e-3 or more.
    #[test]
    fn fused_coupled_modal_step_equals_the_general_step() {
        let dt = 4e-6;
        let loads = [
            StringLoad::Contact(ContactLaw {
                stiffness_n_m: 2.4038e9,
                derived: false,
                gap_m: 0.0,
                damping_n_s_m: 0.0,
            }),
            StringLoad::NetForce,
            StringLoad::Striker(ContactLaw {
                stiffness_n_m: 2.4038e9,
                derived: false,
                gap_m: 0.0,
                damping_n_s_m: 50.0,
            }),
        ];
        for load in loads {
            let sys = paper_modes(301);
            let p = AlphaParams::average_acceleration();
            let mut fused = Stepper::new(sys.clone(), p, dt).expect("positive definite");
            let mut general = Stepper::new(sys, p, dt).expect("positive definite");
            assert!(matches!(fused.kernel, Kernel::Diagonal(_)));
            let spec = paper_train(load);
            let mut m1 = ContactModel::new(&spec, dt).expect("model");
            let mut m2 = ContactModel::new(&spec, dt).expect("model");
            let f0 = m1.solve(0.0, 0.0, 0.0, 0.0, 0.0).expect("start");
            assert_eq!(m2.solve(0.0, 0.0, 0.0, 0.0, 0.0).expect("start"), f0);
            let mut s1 = fused.rest(f0).expect("rest");
            let mut s2 = general.rest(f0).expect("rest");
            let (mut worst, mut f_peak, mut closed) = (0.0f64, 0.0f64, 0u32);
            for _ in 0..5000 {
                fused.step_coupled(&mut s1, &mut m1).expect("fused step");
                general
                    .step_coupled_general(&mut s2, &mut m2)
                    .expect("general step");
                f_peak = f_peak.max(s2.force.abs());
                closed += u32::from(s2.force != 0.0);
                for (x, y) in [(&s1.u, &s2.u), (&s1.v, &s2.v), (&s1.a, &s2.a)] {
                    let d: Vec<f64> = x.iter().zip(y.iter()).map(|(p, q)| p - q).collect();
                    worst = worst.max(max_abs(&d) / max_abs(y).max(1e-300));
                }
                for (x, y) in [(s1.work, s2.work), (s1.dissipated, s2.dissipated)] {
                    worst = worst.max((x - y).abs() / y.abs().max(1e-300));
                }
                worst = worst.max((s1.force - s2.force).abs() / f_peak.max(1e-300));
            }
            assert!(
                f_peak > 1e4 && closed > 20,
                "{load:?}: peak {f_peak} N, {closed} steps loaded"
            );
            assert!(worst < 1e-12, "{load:?}: fused vs general {worst:e}");
            eprintln!("{}: fused vs general {worst:.2e} (peak force {f_peak:.4e} N, {closed} loaded steps)", load.name());
        }
    }
}
