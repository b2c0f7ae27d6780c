//! Exact jumps over force-free intervals in modal coordinates (`docs/physics.md` §6 "Finite
//! elements and time integration"; the modal form of Eq. 1 under the Newmark family).
//!
//! In modal coordinates (`M = I`, `C = diag(c_j)`, `K = diag(k_j)`) one Newmark step of mode `j`
//! with the bottom force `F_n = F_{n+1} = 0` and the constant load `f_j` (the feed) is
//!
//! ```text
//! a_n = f - k u_n - c v_n                       (equilibrium at t_n, F_n = 0)
//! u* = u_n + dt v_n + dt² (1/2 - beta) a_n,  v* = v_n + dt (1 - gamma) a_n
//! a_{n+1} = (f - k u* - c v*) / (1 + gamma dt c + beta dt² k)
//! u_{n+1} = u* + beta dt² a_{n+1},           v_{n+1} = v* + gamma dt a_{n+1}
//! ```
//!
//! an affine map `z_{n+1} = H z_n` of `z = (u, v, 1)` (3 x 3, last row `(0, 0, 1)`). `m` steps
//! are `H^m`; the dissipation the stepper accumulates, `sum du c (v_n + v_{n+1}) / 2`, is a
//! quadratic form `z_0^T Q_m z_0` with `Q_1 = c (p r^T + r p^T) / 4`, `p = e_u^T (H - I)`,
//! `r = e_v^T (H + I)`, and `Q_{a+b} = Q_a + H_a^T Q_b H_a`; the work of the constant load
//! telescopes to `f (u_m - u_0)`. Powers `2^l` (and the sample stride) are built by doubling
//! once, so a jump of `m` steps costs one pass over the modes per set bit of `m` instead of `m`
//! steps. The result is the stepped Newmark solution to rounding (the stepper's `a_n` satisfies
//! the same equilibrium to rounding).

/// One mode's `H` (2 x 3, the affine rows) and `Q` (symmetric 3 x 3).
#[derive(Debug, Clone, Copy)]
struct Map {
    h: [[f64; 3]; 2],
    q: [[f64; 3]; 3],
}

impl Map {
    fn full_h(&self) -> [[f64; 3]; 3] {
        [self.h[0], self.h[1], [0.0, 0.0, 1.0]]
    }
    /// `self` then `next`.
    #[allow(clippy::needless_range_loop)] // small dense index arithmetic
    fn then(&self, next: &Map) -> Map {
        let a = self.full_h();
        let b = next.full_h();
        let mut h = [[0.0; 3]; 2];
        for (r, row) in h.iter_mut().enumerate() {
            for (c, x) in row.iter_mut().enumerate() {
                *x = (0..3).map(|k| b[r][k] * a[k][c]).sum();
            }
        }
        // Q = Q_a + A^T Q_b A
        let mut qb_a = [[0.0; 3]; 3];
        for r in 0..3 {
            for c in 0..3 {
                qb_a[r][c] = (0..3).map(|k| next.q[r][k] * a[k][c]).sum();
            }
        }
        let mut q = self.q;
        for r in 0..3 {
            for c in 0..3 {
                q[r][c] += (0..3).map(|k| a[k][r] * qb_a[k][c]).sum::<f64>();
            }
        }
        // Symmetrise against rounding.
        for r in 0..3 {
            for c in r + 1..3 {
                let s = 0.5 * (q[r][c] + q[c][r]);
                q[r][c] = s;
                q[c][r] = s;
            }
        }
        Map { h, q }
    }
}

/// A jump of a fixed number of steps for every mode, its coefficients interleaved by lanes of
/// four modes (vectorised pass): block `c` holds modes `4c..4c + 4`, component `k` of mode
/// `4c + l` at `coef[(c * width + k) * 4 + l]` (the last block padded with zeros). The pass then
/// streams three arrays (`u`, `v`, the coefficients) instead of nine or fourteen, so where each
/// table starts in its page no longer sets how the loads of one pass collide with its stores
/// (BENCHMARKS.md, "Turn 2, thirteenth session").
#[derive(Debug, Clone)]
struct Level {
    steps: u64,
    /// No constant load: every affine coefficient is zero ([`Level::unloaded`]); the blocks
    /// then hold [`UNLOADED`] components, else [`LOADED`].
    unloaded: bool,
    coef: Vec<f64>,
}

/// The components of an unloaded level's block: `huu, huv, hvu, hvv, quu, 2 quv, qvv`.
const UNLOADED: usize = 7;
/// The components of a loaded level's block: `huu, huv, hu1, hvu, hvv, hv1, quu, 2 quv,
/// 2 qu1, qvv, 2 qv1, q11`.
const LOADED: usize = 12;

impl Level {
    fn from_maps(steps: u64, maps: &[Map]) -> Self {
        // No constant load: the terms an unloaded pass leaves out are exact zeros.
        let unloaded = maps.iter().all(|m| {
            m.h[0][2] == 0.0
                && m.h[1][2] == 0.0
                && m.q[0][2] == 0.0
                && m.q[1][2] == 0.0
                && m.q[2][2] == 0.0
        });
        // A mode's loaded components; an unloaded block keeps those of `KEPT`.
        let comps = |m: &Map| -> [f64; LOADED] {
            [
                m.h[0][0],
                m.h[0][1],
                m.h[0][2],
                m.h[1][0],
                m.h[1][1],
                m.h[1][2],
                m.q[0][0],
                2.0 * m.q[0][1],
                2.0 * m.q[0][2],
                m.q[1][1],
                2.0 * m.q[1][2],
                m.q[2][2],
            ]
        };
        const KEPT: [usize; UNLOADED] = [0, 1, 3, 4, 6, 7, 9];
        let width = if unloaded { UNLOADED } else { LOADED };
        let blocks = maps.len().div_ceil(4);
        let mut coef = vec![0.0; blocks * width * 4];
        for (j, m) in maps.iter().enumerate() {
            let (c, l) = (j / 4, j % 4);
            let all = comps(m);
            for k in 0..width {
                coef[(c * width + k) * 4 + l] = if unloaded { all[KEPT[k]] } else { all[k] };
            }
        }
        Self {
            steps,
            unloaded,
            coef,
        }
    }

    /// Applies the jump to `(u, v)`; returns (work of the constant load, dissipation). The
    /// same code compiled for the baseline target and with AVX2 (chosen at run time; the
    /// unloaded pass there written in AVX2 registers, [`Level::apply_unloaded_avx2`]); no fused
    /// multiply-add, so both give the same bits.
    fn apply(&self, u: &mut [f64], v: &mut [f64], f: &[f64]) -> (f64, f64) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present (checked at run time); the pass only reads and writes
            // the slices it is given.
            return unsafe { self.apply_avx2(u, v, f) };
        }
        self.apply_body(u, v, f)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn apply_avx2(&self, u: &mut [f64], v: &mut [f64], f: &[f64]) -> (f64, f64) {
        if self.unloaded {
            // SAFETY: AVX2 is present (this build's caller checked it).
            return (0.0, unsafe { self.apply_unloaded_avx2(u, v) });
        }
        self.apply_body(u, v, f)
    }

    #[inline(always)]
    fn apply_body(&self, u: &mut [f64], v: &mut [f64], f: &[f64]) -> (f64, f64) {
        if self.unloaded {
            return (0.0, self.apply_unloaded(u, v));
        }
        self.apply_loaded(u, v, f)
    }

    /// [`Level::apply`] without the constant load: the dissipation.
    #[inline(always)]
    fn apply_unloaded(&self, u: &mut [f64], v: &mut [f64]) -> f64 {
        self.apply_unloaded_from(u, v, 0, [0.0; 4])
    }

    /// [`Level::apply_unloaded`] of the modes from `from` (a multiple of four) on, its
    /// dissipation's lanes starting from `diss` (those of the modes before).
    #[inline(always)]
    fn apply_unloaded_from(
        &self,
        u: &mut [f64],
        v: &mut [f64],
        from: usize,
        mut diss: [f64; 4],
    ) -> f64 {
        const W: usize = UNLOADED * 4;
        let n = u.len();
        let lanes = n / 4 * 4;
        {
            let it = u[from..lanes]
                .chunks_exact_mut(4)
                .zip(v[from..lanes].chunks_exact_mut(4))
                .zip(self.coef[from / 4 * W..].chunks_exact(W));
            for ((u4, v4), k) in it {
                let k: &[f64; W] = k.try_into().expect("a block of the level");
                for l in 0..4 {
                    let (x, y) = (u4[l], v4[l]);
                    let (a, b, e, g) = (k[l], k[4 + l], k[8 + l], k[12 + l]);
                    let (p, q, s) = (k[16 + l], k[20 + l], k[24 + l]);
                    diss[l] += x * (p * x + q * y) + y * (s * y);
                    u4[l] = a * x + b * y;
                    v4[l] = e * x + g * y;
                }
            }
        }
        if lanes < n {
            let k = &self.coef[lanes / 4 * W..][..W];
            for i in lanes..n {
                let l = i - lanes;
                let (x, y) = (u[i], v[i]);
                diss[0] += x * (k[16 + l] * x + k[20 + l] * y) + y * (k[24 + l] * y);
                u[i] = k[l] * x + k[4 + l] * y;
                v[i] = k[8 + l] * x + k[12 + l] * y;
            }
        }
        (diss[0] + diss[1]) + (diss[2] + diss[3])
    }

    /// [`Level::apply_unloaded`] written with AVX2 registers, one block of four modes to a
    /// register: its products and sums in its order (no fused multiply-add), so the same bits.
    /// The compiler's own vectorisation of the portable pass formed the dissipation two lanes
    /// at a time with shuffles and broadcasts: the cachegrind model counted 634 M instructions
    /// of the main job's 2 s in it against 350 M in this one (BENCHMARKS.md "Turn 2,
    /// eighteenth session").
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn apply_unloaded_avx2(&self, u: &mut [f64], v: &mut [f64]) -> f64 {
        use std::arch::x86_64::{
            _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd, _mm256_storeu_pd,
        };
        const W: usize = UNLOADED * 4;
        let n = u.len().min(v.len());
        let lanes = n / 4 * 4;
        assert!(
            self.coef.len() >= lanes / 4 * W,
            "the level's blocks cover the modes"
        );
        let (pu, pv, pk) = (u.as_mut_ptr(), v.as_mut_ptr(), self.coef.as_ptr());
        let mut diss = _mm256_setzero_pd();
        for j0 in (0..lanes).step_by(4) {
            // SAFETY: j0 + 3 < lanes <= the lengths of u and v, and block j0 / 4 lies in the
            // coefficients (asserted).
            unsafe {
                let k = pk.add(j0 / 4 * W);
                let (x, y) = (_mm256_loadu_pd(pu.add(j0)), _mm256_loadu_pd(pv.add(j0)));
                let ld = |c: usize| _mm256_loadu_pd(k.add(4 * c));
                let (a, b, e, g) = (ld(0), ld(1), ld(2), ld(3));
                let (p, q, s) = (ld(4), ld(5), ld(6));
                // diss += x (p x + q y) + y (s y)
                let dx = _mm256_mul_pd(x, _mm256_add_pd(_mm256_mul_pd(p, x), _mm256_mul_pd(q, y)));
                let dy = _mm256_mul_pd(y, _mm256_mul_pd(s, y));
                diss = _mm256_add_pd(diss, _mm256_add_pd(dx, dy));
                _mm256_storeu_pd(
                    pu.add(j0),
                    _mm256_add_pd(_mm256_mul_pd(a, x), _mm256_mul_pd(b, y)),
                );
                _mm256_storeu_pd(
                    pv.add(j0),
                    _mm256_add_pd(_mm256_mul_pd(e, x), _mm256_mul_pd(g, y)),
                );
            }
        }
        let mut d = [0.0f64; 4];
        // SAFETY: d holds 4 values.
        unsafe { _mm256_storeu_pd(d.as_mut_ptr(), diss) };
        // the modes past the last block of four, as the portable pass takes them
        self.apply_unloaded_from(u, v, lanes, d)
    }

    /// Lanes of four with independent partial sums, so the pass vectorises.
    #[inline(always)]
    fn apply_loaded(&self, u: &mut [f64], v: &mut [f64], f: &[f64]) -> (f64, f64) {
        const W: usize = LOADED * 4;
        let n = u.len();
        let mut work = [0.0f64; 4];
        let mut diss = [0.0f64; 4];
        let lanes = n / 4 * 4;
        // One mode's update from its block `k` at lane `l` (the same expression in the
        // vectorised lanes and the tail).
        #[inline(always)]
        fn one(k: &[f64], l: usize, x: f64, y: f64, fl: f64) -> (f64, f64, f64, f64) {
            let (a, b, d) = (k[l], k[4 + l], k[8 + l]);
            let (e, g, h) = (k[12 + l], k[16 + l], k[20 + l]);
            let (p, q, r) = (k[24 + l], k[28 + l], k[32 + l]);
            let (s, t, w) = (k[36 + l], k[40 + l], k[44 + l]);
            let diss = x * (p * x + q * y + r) + y * (s * y + t) + w;
            let xn = a * x + b * y + d;
            let yn = e * x + g * y + h;
            (xn, yn, fl * (xn - x), diss)
        }
        {
            let it = u[..lanes]
                .chunks_exact_mut(4)
                .zip(v[..lanes].chunks_exact_mut(4))
                .zip(f[..lanes].chunks_exact(4))
                .zip(self.coef.chunks_exact(W));
            for (((u4, v4), f4), k) in it {
                let k: &[f64; W] = k.try_into().expect("a block of the level");
                for l in 0..4 {
                    let (xn, yn, wk, ds) = one(k, l, u4[l], v4[l], f4[l]);
                    diss[l] += ds;
                    work[l] += wk;
                    u4[l] = xn;
                    v4[l] = yn;
                }
            }
        }
        if lanes < n {
            let k = &self.coef[lanes / 4 * W..][..W];
            for i in lanes..n {
                let (xn, yn, wk, ds) = one(k, i - lanes, u[i], v[i], f[i]);
                diss[0] += ds;
                work[0] += wk;
                u[i] = xn;
                v[i] = yn;
            }
        }
        (
            (work[0] + work[1]) + (work[2] + work[3]),
            (diss[0] + diss[1]) + (diss[2] + diss[3]),
        )
    }
}

/// Precomputed jumps for a diagonal Newmark system.
#[derive(Debug, Clone)]
pub(crate) struct Jumper {
    /// `2^l` steps, `l = 0, 1, ...` up to the longest jump needed.
    powers: Vec<Level>,
    /// The most frequent jump (the sample stride), if longer than one step.
    stride: Option<Level>,
    k: Vec<f64>,
    c: Vec<f64>,
    f: Vec<f64>,
}

impl Jumper {
    /// For modes with stiffness `k_j`, damping `c_j`, constant load `f_j` (unit modal mass),
    /// Newmark `beta`, `gamma`, step `dt`; jumps up to `max_steps` steps, `stride` the most
    /// frequent one.
    #[allow(clippy::too_many_arguments)] // the mode tables and the method's constants
    pub(crate) fn new(
        k: &[f64],
        c: &[f64],
        f: &[f64],
        beta: f64,
        gamma: f64,
        dt: f64,
        max_steps: u64,
        stride: u64,
    ) -> Self {
        let (c_u, c_v) = (dt * dt * (0.5 - beta), dt * (1.0 - gamma));
        let (bd, gd) = (beta * dt * dt, gamma * dt);
        let one: Vec<Map> = (0..k.len())
            .map(|j| {
                let (kj, cj, fj) = (k[j], c[j], f[j]);
                let inv_s = 1.0 / (1.0 + gd * cj + bd * kj);
                let step = |u: f64, v: f64, s: f64| -> (f64, f64) {
                    let a = s * fj - kj * u - cj * v;
                    let us = u + dt * v + c_u * a;
                    let vs = v + c_v * a;
                    let an = (s * fj - kj * us - cj * vs) * inv_s;
                    (us + bd * an, vs + gd * an)
                };
                let (uu, vu) = step(1.0, 0.0, 0.0);
                let (uv, vv) = step(0.0, 1.0, 0.0);
                let (u1, v1) = step(0.0, 0.0, 1.0);
                let h = [[uu, uv, u1], [vu, vv, v1]];
                let p = [uu - 1.0, uv, u1];
                let r = [vu, vv + 1.0, v1];
                let mut q = [[0.0; 3]; 3];
                for a in 0..3 {
                    for b in 0..3 {
                        q[a][b] = 0.25 * cj * (p[a] * r[b] + r[a] * p[b]);
                    }
                }
                Map { h, q }
            })
            .collect();
        let mut powers = vec![Level::from_maps(1, &one)];
        let mut maps = one;
        let mut all_maps = vec![maps.clone()];
        let mut steps = 1u64;
        while steps.saturating_mul(2) <= max_steps.max(1) {
            maps = maps.iter().map(|m| m.then(m)).collect();
            steps *= 2;
            powers.push(Level::from_maps(steps, &maps));
            all_maps.push(maps.clone());
        }
        let stride = (stride > 1 && stride <= max_steps).then(|| {
            let mut acc: Option<Vec<Map>> = None;
            for (l, lm) in all_maps.iter().enumerate() {
                if stride >> l & 1 == 1 {
                    acc = Some(match acc {
                        None => lm.clone(),
                        Some(a) => a.iter().zip(lm).map(|(x, y)| x.then(y)).collect(),
                    });
                }
            }
            Level::from_maps(stride, &acc.unwrap_or_default())
        });
        Self {
            powers,
            stride,
            k: k.to_vec(),
            c: c.to_vec(),
            f: f.to_vec(),
        }
    }

    /// Memory of the tables, bytes.
    pub(crate) fn bytes(k: usize, max_steps: u64) -> usize {
        let levels = 2 + (64 - max_steps.max(1).leading_zeros()) as usize;
        levels * 12 * 8 * k + 3 * 8 * k
    }

    /// The acceleration of mode `i` at a force-free state, by the equilibrium
    /// `a = f - k u - c v` (what the stepper's state satisfies to rounding).
    pub(crate) fn accel(&self, i: usize, u: f64, v: f64) -> f64 {
        self.f[i] - self.k[i] * u - self.c[i] * v
    }

    /// [`Jumper::accel`] for every mode.
    pub(crate) fn accel_into(&self, u: &[f64], v: &[f64], a: &mut [f64]) {
        for i in 0..u.len() {
            a[i] = self.f[i] - self.k[i] * u[i] - self.c[i] * v[i];
        }
    }

    /// Advances `(u, v)` by `m` force-free steps (any `m`; each set bit of `m` above the
    /// prepared powers costs one more pass) and returns (work of the constant load,
    /// dissipation). The accelerations are left to [`Jumper::accel_into`].
    pub(crate) fn jump(&self, u: &mut [f64], v: &mut [f64], m: u64) -> (f64, f64) {
        let (mut work, mut diss) = (0.0, 0.0);
        let mut rest = m;
        if let Some(s) = &self.stride {
            if rest == s.steps {
                let (w, d) = s.apply(u, v, &self.f);
                work += w;
                diss += d;
                rest = 0;
            }
        }
        for l in (0..self.powers.len()).rev() {
            let lv = &self.powers[l];
            while rest >= lv.steps {
                let (w, d) = lv.apply(u, v, &self.f);
                work += w;
                diss += d;
                rest -= lv.steps;
            }
        }
        (work, diss)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mode `j`'s map, arbitrary but distinct numbers (`loaded`: nonzero affine terms).
    fn map(j: usize, loaded: bool) -> Map {
        let x = |i: usize| 0.1 + 0.013 * (j * 12 + i) as f64 - 0.002 * ((j * 7 + i * 3) % 5) as f64;
        let z = |i: usize| if loaded { x(i) } else { 0.0 };
        let q01 = x(7);
        let (q02, q12) = (z(8), z(10));
        Map {
            h: [[x(0), x(1), z(2)], [x(3), x(4), z(5)]],
            q: [[x(6), q01, q02], [q01, x(9), q12], [q02, q12, z(11)]],
        }
    }

    /// The unloaded pass in AVX2 registers gives the portable pass's bits: the new state and
    /// the dissipation (its lanes added in the same order), whole blocks of four and a tail.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn unloaded_pass_builds_agree() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        for n in [1usize, 3, 4, 7, 13, 64, 67] {
            let maps: Vec<Map> = (0..n).map(|j| map(j, false)).collect();
            let level = Level::from_maps(3, &maps);
            assert!(level.unloaded);
            let u0: Vec<f64> = (0..n).map(|j| 0.3 - 0.05 * j as f64).collect();
            let v0: Vec<f64> = (0..n).map(|j| -0.7 + 0.011 * (j * j) as f64).collect();
            let (mut ua, mut va) = (u0.clone(), v0.clone());
            let (mut ub, mut vb) = (u0.clone(), v0.clone());
            let da = level.apply_unloaded(&mut ua, &mut va);
            // SAFETY: AVX2 is present (checked above).
            let db = unsafe { level.apply_unloaded_avx2(&mut ub, &mut vb) };
            assert_eq!(da.to_bits(), db.to_bits(), "dissipation, n {n}");
            for j in 0..n {
                assert_eq!(ua[j].to_bits(), ub[j].to_bits(), "u of mode {j}, n {n}");
                assert_eq!(va[j].to_bits(), vb[j].to_bits(), "v of mode {j}, n {n}");
            }
        }
    }

    /// The interleaved pass equals each mode's own affine map bit for bit (`u`, `v`), with a
    /// tail of modes beyond the last lane of four, loaded and unloaded; the work and the
    /// dissipation equal the per-mode sums to the rounding of their order.
    #[test]
    fn interleaved_level_is_each_modes_map() {
        for loaded in [false, true] {
            for n in [1usize, 4, 7, 13] {
                let maps: Vec<Map> = (0..n).map(|j| map(j, loaded)).collect();
                let level = Level::from_maps(3, &maps);
                assert_eq!(level.unloaded, !loaded);
                let u0: Vec<f64> = (0..n).map(|j| 0.3 - 0.05 * j as f64).collect();
                let v0: Vec<f64> = (0..n).map(|j| -0.7 + 0.11 * j as f64).collect();
                let f: Vec<f64> = (0..n).map(|j| 0.5 + 0.01 * j as f64).collect();
                let (mut u, mut v) = (u0.clone(), v0.clone());
                let (work, diss) = level.apply(&mut u, &mut v, &f);
                let (mut w_ref, mut d_ref, mut scale) = (0.0, 0.0, 0.0);
                for j in 0..n {
                    let (m, x, y) = (&maps[j], u0[j], v0[j]);
                    let xn = m.h[0][0] * x + m.h[0][1] * y + m.h[0][2];
                    let yn = m.h[1][0] * x + m.h[1][1] * y + m.h[1][2];
                    assert_eq!(u[j].to_bits(), xn.to_bits(), "u of mode {j}, n {n}");
                    assert_eq!(v[j].to_bits(), yn.to_bits(), "v of mode {j}, n {n}");
                    let z = [x, y, 1.0];
                    let d: f64 = (0..3)
                        .flat_map(|r| (0..3).map(move |c| (r, c)))
                        .map(|(r, c)| z[r] * m.q[r][c] * z[c])
                        .sum();
                    d_ref += d;
                    w_ref += f[j] * (xn - x);
                    scale += d.abs() + (f[j] * (xn - x)).abs();
                }
                let w_ref = if loaded { w_ref } else { 0.0 };
                assert!(
                    (work - w_ref).abs() <= 1e-14 * scale,
                    "work {work} vs {w_ref}"
                );
                assert!(
                    (diss - d_ref).abs() <= 1e-14 * scale,
                    "diss {diss} vs {d_ref}"
                );
            }
        }
    }
}
