//! The complete modal basis of the tridiagonal pencil `(K, M)` in `O(n²)` time and
//! `O(n x rows)` memory (`docs/physics.md` §2 "Modes" and §6 "Finite elements and time
//! integration"; paper Eqs. 15-16 for the semi-discrete FE system `M u'' + K u = 0` of Eq. 1).
//!
//! * **Eigenvalues** `lambda_j = omega_j²` by Sturm bisection (see [`super::sturm`]): the number
//!   of negative pivots of `L D L^T = K - sigma M` is the number of eigenvalues below `sigma`.
//!   Eight shifts are bisected at once (independent recurrences, so the divisions overlap), each
//!   to full relative precision; counts at one lane's midpoint also narrow the brackets of the
//!   batch's other indices.
//! * **Vectors** by the twisted factorisation at `lambda_j` (Dhillon 1997, "getvec" of MRRR):
//!   with the top-down pivots `d+` and bottom-up pivots `d-` of `T = K - lambda_j M`, the twist
//!   index `r` minimises `|gamma_r| = |d+_r + d-_r - T_rr|`, and `z_r = 1`,
//!   `z_i = -(T_{i,i+1} / d+_i) z_{i+1}` above `r`, `z_i = -(T_{i-1,i} / d-_i) z_{i-1}` below,
//!   solves `T z = gamma_r e_r`: one `O(n)` pass per mode.
//! * **M-orthonormal**: `phi^T M phi = I`. The rigid-body mode of a free top is set exactly
//!   (`phi_0 = 1 / sqrt(m)` at every DOF) and every elastic vector is M-orthogonalised against
//!   it; vectors whose eigenvalues lie closer than [`CLUSTER_GAP`] `lambda_max` (the low modes of
//!   a fine mesh, the top of a consistent-mass spectrum, nearly decoupled sections) are
//!   re-orthogonalised (modified Gram-Schmidt in `M`, twice) against the earlier members of their
//!   cluster, since a vector's error along a neighbour is about `eps lambda_max / gap`.
//! * Signs: each mode is positive at the bottom DOF (as the dense path in [`super::fe`]).
//!
//! Only the requested linear functionals of each mode are kept (a probe's interpolated
//! displacement, an element's stress, a node's value): `rows x n` numbers, never the `n x n`
//! matrix. The dense reference path ([`super::fe::FeModes::compute_dense`]) is `O(n³)`.
//!
//! A mesh of identical elements with a free or fixed top has discrete-cosine (sine) modes in
//! closed form (`src/modal/uniform.rs`); [`for_each_mode`] and [`modal_rows`] use them there, at
//! `O(rows x n)` cost, and [`for_each_mode_general`] is the general path for every model.

use super::sturm::Tridiagonal;
use super::uniform::UniformChain;
use super::ModalError;
use crate::model::FeModel;

/// Eigenvalues closer than this fraction of `lambda_max` are one cluster for
/// re-orthogonalisation (a vector's error along a neighbour at gap `g` is about
/// `eps lambda_max / g`: `2e-16 / 1e-5 = 2e-11` outside a cluster).
pub const CLUSTER_GAP: f64 = 1e-5;

/// Longest cluster re-orthogonalised as one (bounds the work at `4 CLUSTER_MAX n` flops per
/// mode); longer chains (the low modes of meshes above ~3000 DOFs) are split, and the pair
/// across a split only meets the outside-cluster bound `eps lambda_max / gap`.
pub const CLUSTER_MAX: usize = 64;

/// Lanes of the batched bisection.
const LANES: usize = 8;

/// A linear functional of the DOF vector: `sum_k w_k x[dof_k]`.
pub type Functional = Vec<(usize, f64)>;

/// Frequencies and selected functionals of the complete modal basis.
#[derive(Debug, Clone)]
pub struct ModalRows {
    omega_rad_s: Vec<f64>,
    rigid_body: Option<usize>,
    /// `rows[f * count + j]`: functional `f` of mode `j`.
    rows: Vec<f64>,
    n_rows: usize,
}

impl ModalRows {
    /// Assembles from parts: `rows[f * omega.len() + j]` is functional `f` of mode `j`.
    pub fn from_parts(omega_rad_s: Vec<f64>, rigid_body: Option<usize>, rows: Vec<f64>) -> Self {
        let count = omega_rad_s.len().max(1);
        let n_rows = rows.len() / count;
        Self {
            omega_rad_s,
            rigid_body,
            rows,
            n_rows,
        }
    }
    /// Circular frequencies, rad/s, ascending.
    pub fn omega_rad_s(&self) -> &[f64] {
        &self.omega_rad_s
    }
    /// Index of the rigid-body mode.
    pub fn rigid_body(&self) -> Option<usize> {
        self.rigid_body
    }
    /// Number of modes.
    pub fn count(&self) -> usize {
        self.omega_rad_s.len()
    }
    /// Number of functionals kept.
    pub fn row_count(&self) -> usize {
        self.n_rows
    }
    /// Functional `f` over all modes.
    pub fn row(&self, f: usize) -> &[f64] {
        let c = self.count();
        &self.rows[f * c..(f + 1) * c]
    }
}

/// The pencil of a model.
fn pencil(model: &FeModel) -> (Tridiagonal, Tridiagonal) {
    (
        Tridiagonal::from_csr(model.stiffness()),
        Tridiagonal::from_csr(model.mass()),
    )
}

/// Sturm counts of eight shifts at once by the pivot recurrence of
/// [`super::sturm::count_below`] (`d_i = t_i - e_{i-1}² / d_{i-1}`): one division per pivot (the
/// minors' recurrence narrows brackets to 1e-6 relative and this one finishes). Both count the
/// explicitly formed `K - sigma M`, whose diagonal carries a rounding of `eps |K_ii|`, so the
/// eigenvalues are exact to about `eps lambda_max` absolute: measured 7.6e-11 relative for the
/// lowest elastic mode of a 3148-element free chain, whose closed form ([`super::uniform`]) is
/// exact to 4e-16 (`tests/modal_engine.rs`).
#[inline]
fn counts_below_ldl(k: &Tridiagonal, m: &Tridiagonal, sigma: &[f64; LANES]) -> [usize; LANES] {
    let n = k.diag.len();
    let mut neg = [0usize; LANES];
    let mut d = [0.0f64; LANES];
    for l in 0..LANES {
        let a = k.diag[0] - sigma[l] * m.diag[0];
        d[l] = if a == 0.0 {
            -f64::EPSILON * f64::MIN_POSITIVE
        } else {
            a
        };
        neg[l] += usize::from(d[l] < 0.0);
    }
    let (kd, md, ko, mo) = (
        &k.diag[1..n],
        &m.diag[1..n],
        &k.off[..n - 1],
        &m.off[..n - 1],
    );
    for i in 0..n - 1 {
        let (kdi, mdi, koi, moi) = (kd[i], md[i], ko[i], mo[i]);
        for l in 0..LANES {
            let a = kdi - sigma[l] * mdi;
            let b = koi - sigma[l] * moi;
            let x = a - b * b / d[l];
            let x = if x == 0.0 {
                -f64::EPSILON * (a.abs() + f64::MIN_POSITIVE)
            } else {
                x
            };
            d[l] = x;
            neg[l] += usize::from(x < 0.0);
        }
    }
    neg
}

/// Sturm counts of eight shifts at once, by the determinant recurrence of the leading minors
/// of `T = (K - sigma M) / s`, `p_i = t_i p_{i-1} - e_{i-1}² p_{i-2}`: the count is the number
/// of sign changes along `p` (the negative pivots `d_i = p_i / p_{i-1}` of
/// [`super::sturm::count_below`], same rounding model), without a division per pivot. `s`
/// bounds `|T|` so `|p|` grows at most 3x per row; every 32 rows both minors are rescaled by
/// their largest magnitude. An exact zero minor is taken as `-eps p_{i-1}` (a pivot of
/// `-eps`, as the pivot recurrence does).
#[inline]
fn counts_below_det(
    k: &Tridiagonal,
    m: &Tridiagonal,
    (kn, mn): (f64, f64),
    sigma: &[f64; LANES],
) -> [usize; LANES] {
    let n = k.diag.len();
    let mut neg = [0usize; LANES];
    let mut p1 = [1.0f64; LANES]; // p_{i-1}
    let mut p2 = [0.0f64; LANES]; // p_{i-2}
    let mut inv_s = [0.0f64; LANES];
    for l in 0..LANES {
        inv_s[l] = 1.0 / (kn + sigma[l].abs() * mn).max(f64::MIN_POSITIVE);
    }
    let mut i = 0;
    while i < n {
        let end = (i + 32).min(n);
        for r in i..end {
            let (kd, md) = (k.diag[r], m.diag[r]);
            let (ko, mo) = if r > 0 {
                (k.off[r - 1], m.off[r - 1])
            } else {
                (0.0, 0.0)
            };
            for l in 0..LANES {
                let t = (kd - sigma[l] * md) * inv_s[l];
                let e = (ko - sigma[l] * mo) * inv_s[l];
                let p = t * p1[l] - e * e * p2[l];
                let p = if p == 0.0 { -f64::EPSILON * p1[l] } else { p };
                neg[l] += usize::from((p < 0.0) != (p1[l] < 0.0));
                p2[l] = p1[l];
                p1[l] = p;
            }
        }
        for l in 0..LANES {
            let big = p1[l].abs().max(p2[l].abs());
            let sc = 1.0 / big;
            p1[l] *= sc;
            p2[l] *= sc;
        }
        i = end;
    }
    neg
}

/// `max_i (|A_ii| + 2 |A_i,i+1|)`, a bound of `|A|`.
fn norm_bound(a: &Tridiagonal) -> f64 {
    let d = a.diag.iter().fold(0.0f64, |x, v| x.max(v.abs()));
    let o = a.off.iter().fold(0.0f64, |x, v| x.max(v.abs()));
    d + 2.0 * o
}

/// Brackets `[lo, hi]` containing the whole spectrum.
fn spectrum_bounds(k: &Tridiagonal, m: &Tridiagonal) -> (f64, f64) {
    let n = k.diag.len();
    let scale: f64 = (0..n).map(|i| k.diag[i] / m.diag[i]).fold(0.0, f64::max);
    let mut hi = 4.0 * scale.max(1.0);
    while super::sturm::count_below(k, m, hi) < n {
        hi *= 2.0;
    }
    (-1e-6 * scale.max(1.0), hi)
}

/// All eigenvalues `omega²` (rad²/s²) of the pencil, ascending; a free top's rigid-body
/// eigenvalue (index 0) is exactly 0.
pub fn all_eigenvalues(model: &FeModel) -> Vec<f64> {
    let (k, m) = pencil(model);
    eigenvalues_of(&k, &m, model.has_rigid_body_mode())
}

fn eigenvalues_of(k: &Tridiagonal, m: &Tridiagonal, rigid: bool) -> Vec<f64> {
    let n = k.diag.len();
    let mut out = vec![0.0; n];
    if n == 0 {
        return out;
    }
    if n == 1 {
        out[0] = if rigid { 0.0 } else { k.diag[0] / m.diag[0] };
        return out;
    }
    let (lo_all, hi_all) = spectrum_bounds(k, m);
    let norms = (norm_bound(k), norm_bound(m));
    // Spectrum slicing: counts on a grid uniform in omega (a rod's frequencies are roughly
    // evenly spaced), about one shift per LANES eigenvalues, give every index a starting
    // bracket a few eigenvalues wide instead of the whole spectrum (about 10 bisection steps
    // fewer per eigenvalue, for n / LANES² extra passes).
    let g_n = (n / LANES).max(LANES).div_ceil(LANES) * LANES;
    let mut grid: Vec<(f64, usize)> = Vec::with_capacity(g_n + 2);
    grid.push((lo_all, 0));
    for g0 in (0..g_n).step_by(LANES) {
        let sig: [f64; LANES] = std::array::from_fn(|l| {
            let x = (g0 + l + 1) as f64 / (g_n + 1) as f64;
            hi_all * x * x
        });
        let c = counts_below_det(k, m, norms, &sig);
        for l in 0..LANES {
            grid.push((sig[l], c[l]));
        }
    }
    grid.push((hi_all, n));
    let bracket = |j: usize| -> (f64, f64) {
        // First grid point whose count exceeds j (counts are non-decreasing along the grid).
        let b = grid.partition_point(|&(_, c)| c <= j).min(grid.len() - 1);
        (grid[b.saturating_sub(1)].0, grid[b].0)
    };
    let first = usize::from(rigid);
    let mut floor = lo_all;
    let mut j0 = first;
    while j0 < n {
        let idx: [usize; LANES] = std::array::from_fn(|l| (j0 + l).min(n - 1));
        let mut lo = [floor; LANES];
        let mut hi = [hi_all; LANES];
        for l in 0..LANES {
            let (a, b) = bracket(idx[l]);
            lo[l] = lo[l].max(a);
            hi[l] = b;
        }
        // Phase 1: minors' recurrence down to 1e-6 relative; phase 2: pivots to 2 eps.
        let mut exact = false;
        loop {
            let mut mid = [0.0; LANES];
            let mut open = false;
            let rel = if exact { 2.0 * f64::EPSILON } else { 1e-6 };
            for l in 0..LANES {
                mid[l] = 0.5 * (lo[l] + hi[l]);
                let tol = rel * lo[l].abs().max(hi[l].abs());
                if hi[l] - lo[l] > tol && mid[l] > lo[l] && mid[l] < hi[l] {
                    open = true;
                }
            }
            if !open {
                if exact {
                    break;
                }
                // Widen by far more than the minors' error (~eps lambda_max), check the
                // brackets with the pivot counts, and fall back to the whole spectrum if not.
                for l in 0..LANES {
                    let pad = 1e-7 * lo[l].abs().max(hi[l].abs()) + 1e3 * f64::EPSILON * hi_all;
                    lo[l] = (lo[l] - pad).max(lo_all);
                    hi[l] = (hi[l] + pad).min(hi_all);
                }
                let c_lo = counts_below_ldl(k, m, &lo);
                let c_hi = counts_below_ldl(k, m, &hi);
                for l in 0..LANES {
                    if c_lo[l] > idx[l] || c_hi[l] <= idx[l] {
                        lo[l] = lo_all;
                        hi[l] = hi_all;
                    }
                }
                exact = true;
                continue;
            }
            let c = if exact {
                counts_below_ldl(k, m, &mid)
            } else {
                counts_below_det(k, m, norms, &mid)
            };
            // Every count informs every lane of the batch.
            for l in 0..LANES {
                for q in 0..LANES {
                    if c[l] > idx[q] {
                        if mid[l] < hi[q] {
                            hi[q] = mid[l];
                        }
                    } else if mid[l] > lo[q] {
                        lo[q] = mid[l];
                    }
                }
            }
        }
        for l in 0..LANES {
            out[idx[l]] = 0.5 * (lo[l] + hi[l]);
        }
        floor = lo[LANES - 1].min(out[idx[LANES - 1]]);
        j0 += LANES;
    }
    if rigid {
        out[0] = 0.0;
    }
    out
}

/// Scratch of the twisted factorisation.
struct Twist {
    /// `max_i (|T_ii| + 2 |T_i,i+1|)` bounds of `K` and `M`.
    k_norm: f64,
    m_norm: f64,
    lp: Vec<f64>,
    um: Vec<f64>,
    dp: Vec<f64>,
    dm: Vec<f64>,
}

impl Twist {
    fn new(k: &Tridiagonal, m: &Tridiagonal) -> Self {
        let n = k.diag.len();
        let norm = |a: &Tridiagonal| {
            let d = a.diag.iter().fold(0.0f64, |x, v| x.max(v.abs()));
            let o = a.off.iter().fold(0.0f64, |x, v| x.max(v.abs()));
            d + 2.0 * o
        };
        Self {
            k_norm: norm(k),
            m_norm: norm(m),
            lp: vec![0.0; n],
            um: vec![0.0; n],
            dp: vec![0.0; n],
            dm: vec![0.0; n],
        }
    }

    /// A null vector of `K - lambda M` into `z` (unnormalised, `z_r = 1`).
    fn vector_into(&mut self, k: &Tridiagonal, m: &Tridiagonal, lambda: f64, z: &mut [f64]) {
        let n = k.diag.len();
        let t = |i: usize| k.diag[i] - lambda * m.diag[i];
        let e = |i: usize| k.off[i] - lambda * m.off[i];
        // Pivots below eps ||T|| are set to +-eps ||T|| (a backward perturbation of the size of
        // the eigenvalue's own error): an exact zero (a diagonal that vanishes at lambda, e.g.
        // the middle mode of a uniform mesh) would otherwise give 0 * inf in the vector.
        let pivmin = f64::EPSILON * (self.k_norm + lambda.abs() * self.m_norm);
        let nz = |x: f64, _a: f64| {
            if x.abs() >= pivmin {
                x
            } else if x < 0.0 {
                -pivmin
            } else {
                pivmin
            }
        };
        // Top-down and bottom-up pivots, interleaved (independent chains).
        self.dp[0] = nz(t(0), t(0));
        self.dm[n - 1] = nz(t(n - 1), t(n - 1));
        for s in 1..n {
            let i = s;
            let ei = e(i - 1);
            self.lp[i - 1] = ei / self.dp[i - 1];
            self.dp[i] = nz(t(i) - ei * self.lp[i - 1], t(i));
            let j = n - 1 - s;
            let ej = e(j);
            self.um[j + 1] = ej / self.dm[j + 1];
            self.dm[j] = nz(t(j) - ej * self.um[j + 1], t(j));
        }
        let mut r = 0;
        let mut best = f64::INFINITY;
        for i in 0..n {
            let g = (self.dp[i] + self.dm[i] - t(i)).abs();
            if g < best {
                best = g;
                r = i;
            }
        }
        z[r] = 1.0;
        for i in (0..r).rev() {
            z[i] = -self.lp[i] * z[i + 1];
        }
        for i in r + 1..n {
            z[i] = -self.um[i] * z[i - 1];
        }
    }
}

/// `x^T M y` for the tridiagonal `M`.
fn m_dot(m: &Tridiagonal, x: &[f64], y: &[f64]) -> f64 {
    let n = m.diag.len();
    let mut s = 0.0;
    for i in 0..n {
        s += x[i] * m.diag[i] * y[i];
    }
    for i in 0..n.saturating_sub(1) {
        s += m.off[i] * (x[i] * y[i + 1] + x[i + 1] * y[i]);
    }
    s
}

/// Calls `sink(j, omega_j, phi_j)` for every mode in ascending order with the M-normalised
/// vector `phi_j` (length `n`, positive at the bottom DOF). Returns the frequencies and the
/// rigid-body index.
pub fn for_each_mode(
    model: &FeModel,
    mut sink: impl FnMut(usize, f64, &[f64]),
) -> Result<(Vec<f64>, Option<usize>), ModalError> {
    let Some(u) = UniformChain::of(model) else {
        return for_each_mode_general(model, sink);
    };
    let n = u.count();
    let mut phi = vec![0.0; n];
    let mut omega = Vec::with_capacity(n);
    for j in 0..n {
        u.mode_into(j, &mut phi);
        omega.push(u.omega(j));
        sink(j, omega[j], &phi);
    }
    Ok((omega, model.has_rigid_body_mode().then_some(0)))
}

/// [`for_each_mode`] by Sturm bisection and the twisted factorisation, for any chain (the
/// closed form of a uniform chain is checked against it in the tests).
pub fn for_each_mode_general(
    model: &FeModel,
    mut sink: impl FnMut(usize, f64, &[f64]),
) -> Result<(Vec<f64>, Option<usize>), ModalError> {
    let (k, m) = pencil(model);
    let n = k.diag.len();
    if m.diag.iter().any(|&d| !(d > 0.0 && d.is_finite())) {
        return Err(ModalError::MassNotPositiveDefinite);
    }
    let rigid = model.has_rigid_body_mode();
    let lams = eigenvalues_of(&k, &m, rigid);
    let lam_max = lams.last().copied().unwrap_or(0.0).max(f64::MIN_POSITIVE);
    let bottom = model.bottom_dof();
    let total_mass: f64 = m.diag.iter().sum::<f64>() + 2.0 * m.off.iter().sum::<f64>();
    // M 1 (row sums of M), for the projection on the rigid-body mode.
    let w: Vec<f64> = (0..n)
        .map(|i| {
            let mut s = m.diag[i];
            if i > 0 {
                s += m.off[i - 1];
            }
            if i + 1 < n {
                s += m.off[i];
            }
            s
        })
        .collect();
    let c_rigid = 1.0 / total_mass.sqrt();
    let mut twist = Twist::new(&k, &m);
    let mut z = vec![0.0; n];
    // Earlier members of the current cluster (M-normalised).
    let mut cluster: Vec<Vec<f64>> = Vec::new();
    let mut spare: Vec<Vec<f64>> = Vec::new();
    let mut omega = Vec::with_capacity(n);
    for (j, &lam) in lams.iter().enumerate() {
        if rigid && j == 0 {
            z.iter_mut().for_each(|x| *x = c_rigid);
            omega.push(0.0);
            sink(0, 0.0, &z);
            continue;
        }
        twist.vector_into(&k, &m, lam, &mut z);
        let new_cluster = cluster.is_empty()
            || lam - lams[j - 1] >= CLUSTER_GAP * lam_max
            || cluster.len() >= CLUSTER_MAX;
        if new_cluster {
            spare.append(&mut cluster);
        }
        for _pass in 0..2 {
            if rigid {
                let p: f64 = c_rigid * w.iter().zip(&z).map(|(a, b)| a * b).sum::<f64>();
                z.iter_mut().for_each(|x| *x -= p * c_rigid);
            }
            for q in &cluster {
                let p = m_dot(&m, q, &z);
                z.iter_mut().zip(q).for_each(|(x, y)| *x -= p * y);
            }
            let norm = m_dot(&m, &z, &z).sqrt();
            if !(norm.is_finite() && norm > 0.0) {
                return Err(ModalError::NoConvergence { dofs: n });
            }
            let s = if z[bottom] < 0.0 { -1.0 } else { 1.0 } / norm;
            z.iter_mut().for_each(|x| *x *= s);
        }
        omega.push(lam.max(0.0).sqrt());
        sink(j, omega[j], &z);
        let mut keep = spare.pop().unwrap_or_else(|| vec![0.0; n]);
        keep.copy_from_slice(&z);
        cluster.push(keep);
    }
    Ok((omega, rigid.then_some(0)))
}

/// The complete basis with only the given functionals of each mode kept.
pub fn modal_rows(model: &FeModel, functionals: &[Functional]) -> Result<ModalRows, ModalError> {
    let n = model.dof_count();
    if let Some(u) = UniformChain::of(model) {
        let mut rows = vec![0.0; functionals.len() * n];
        let omega: Vec<f64> = (0..n).map(|j| u.omega(j)).collect();
        for (f, fun) in functionals.iter().enumerate() {
            for (j, r) in rows[f * n..(f + 1) * n].iter_mut().enumerate() {
                *r = u.functional(j, fun);
            }
        }
        return Ok(ModalRows {
            omega_rad_s: omega,
            rigid_body: model.has_rigid_body_mode().then_some(0),
            rows,
            n_rows: functionals.len(),
        });
    }
    let mut rows = vec![0.0; functionals.len() * n];
    let (omega, rigid) = for_each_mode(model, |j, _, phi| {
        for (f, fun) in functionals.iter().enumerate() {
            rows[f * n + j] = fun.iter().map(|&(d, w)| w * phi[d]).sum();
        }
    })?;
    Ok(ModalRows {
        omega_rad_s: omega,
        rigid_body: rigid,
        rows,
        n_rows: functionals.len(),
    })
}

/// Estimated cost of the complete modal basis of an `n`-DOF model keeping `rows` functionals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetupEstimate {
    /// Equations.
    pub dofs: usize,
    /// CPU time, s (measured constant of this machine's release build; order of magnitude).
    pub time_s: f64,
    /// Memory of the basis kept (frequencies, rows, scratch), bytes.
    pub memory_bytes: f64,
    /// How the basis is computed: "closed form (uniform chain)" or "Sturm bisection and
    /// twisted factorisation".
    pub method: &'static str,
}

/// CPU time per kept value (`rows x n`) of the closed-form basis of a uniform chain (one table
/// lookup and a multiply-add per functional term): order of magnitude.
const NS_PER_CLOSED_FORM_VALUE: f64 = 20.0;

/// [`estimate_setup`] for `model`: the closed form's cost where it applies.
pub fn estimate_setup_for(model: &FeModel, rows: usize) -> SetupEstimate {
    let dofs = model.dof_count();
    if UniformChain::of(model).is_none() {
        return estimate_setup(dofs, rows);
    }
    let n = dofs as f64;
    SetupEstimate {
        dofs,
        time_s: NS_PER_CLOSED_FORM_VALUE * 1e-9 * n * rows as f64,
        memory_bytes: 8.0 * (n * rows as f64 + 4.0 * n),
        method: "closed form (uniform chain)",
    }
}

/// CPU time per n² of the whole basis, measured with `dthsim run ... --duration 0.001` on this
/// machine (`/usr/bin/time` user time): 0.66 s at 3149 DOFs, 1.69 s at 4917 DOFs (BENCHMARKS.md,
/// issue 16); wall time on a loaded machine is 2x to 3x more.
const NS_PER_DOF2: f64 = 70.0;

/// Estimates setup time and memory of the modal basis (`rows` functionals kept).
pub fn estimate_setup(dofs: usize, rows: usize) -> SetupEstimate {
    let n = dofs as f64;
    SetupEstimate {
        dofs,
        time_s: NS_PER_DOF2 * 1e-9 * n * n,
        memory_bytes: 8.0 * (n * rows as f64 + 16.0 * n + (CLUSTER_MAX.min(dofs) as f64) * n),
        method: "Sturm bisection and twisted factorisation",
    }
}
