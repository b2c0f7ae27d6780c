//! Probe stresses at single steps of a force-free stretch from the modes' complex phasors: the
//! exact evaluation of the per-blow extrema's refinement (`super::extrema`; `docs/physics.md`
//! §6 "Finite elements and time integration", the Newmark recurrence of one mode).
//!
//! In a force-free stretch an oscillating mode follows `u_n = u_eq + Re(C lambda^n)` (the
//! module doc of `super::extrema`), `lambda = lr + i li` an eigenvalue of its one-step map
//! `[[uu, uv], [vu, vv]]`. From the map's entries, `lr = (uu + vv) / 2` and
//! `li² = -uv vu - ((uu - vv) / 2)²`: the same number as `det - tr² / 4`, but without its
//! cancellation, which for the slowest modes (`li ~ 1e-3`) would cost six digits of `li` and so
//! of the phase after thousands of steps. `C = x0 + i (x0 (vv - uu) / 2 - uv v) / li` from
//! `x0 = u - u_eq` and the velocity `v` (then `Re C = x0`, `Re(C lambda) = uu x0 + uv v`).
//!
//! The tables hold per mode `lambda^(k 32^i)` for the three base-32 digits `i` of an offset
//! (`k < 32`; digit 0's rows are the consecutive powers) and the squares `lambda^(2^l)` above
//! them (`15 <= l < levels`). A phasor `D = C lambda^a` of step `a` (the anchor) moves to
//! another step `b` by one complex product per nonzero digit of `b - a` (and per set bit above
//! them; a pass over the modes each), and the stress of a probe with stress row `r` at
//! `a + q`, `q < 32`, is one pass `sum_j r_j Re(D_j lambda_j^q)` that reads two table rows, `D`
//! and `r` and writes nothing: the refinement advances no state from step to step. The
//! rounding of the powers grows like `n eps` after `n` steps (the powers of the one-step maps,
//! which the advancing of a state uses, round the same way).

//! Modes that are no phasor (rigid-body, overdamped) have zero entries; the caller adds them.
//! Each pass has a baseline body and an AVX2 build (chosen at run time) of the same operations
//! in the same order, without fused multiply-adds: both builds give the same bits.

use super::dots::{reduce, LANES};

/// The eigenvalue `(lr, li)`, `li > 0`, of a one-step map `[[uu, uv], [vu, vv]]` with complex
/// eigenvalues, computed without cancellation (module doc); `None` when `li² <= 0`.
pub(super) fn eigenvalue(uu: f64, uv: f64, vu: f64, vv: f64) -> Option<(f64, f64)> {
    let h = 0.5 * (uu - vv);
    let li2 = -uv * vu - h * h;
    (li2 > 0.0 && li2.is_finite()).then(|| (0.5 * (uu + vv), li2.sqrt()))
}

/// Digits of an offset the tables take in one product each: three of [`RADIX`] (offsets
/// below `RADIX^3 = 32768` steps in at most three products).
const DIGITS: usize = 3;
/// The base of a digit.
pub(super) const RADIX: usize = 32;
const DIGIT_BITS: u32 = 5;

/// Power tables of the modes' eigenvalues (module doc).
#[derive(Debug, Clone)]
pub(super) struct Phasors {
    n: usize,
    /// `lambda_j^(k RADIX^i)` at `[(i RADIX + k) n + j]`, `i < DIGITS`, `k < RADIX` (row
    /// `k = 0` is 1): the consecutive powers are digit 0's rows. Digit 0's rows are built
    /// with the tables; a higher digit's rows `k < ready[i]` are built, the others when an
    /// offset first needs them ([`Phasors::ensure`]: the top digit's last rows stand for
    /// offsets longer than most stretches, and are never touched there).
    dg_re: Vec<f64>,
    dg_im: Vec<f64>,
    ready: [usize; DIGITS],
    /// Per digit `i`, its base `lambda_j^(RADIX^i)` at `[i n + j]` (a row is the one
    /// before times it).
    base_re: Vec<f64>,
    base_im: Vec<f64>,
    /// `lambda_j^(2^l)` at `[(l - 15) n + j]` for the bits above the digits, `15 <= l <
    /// levels` (the top one repeated above it).
    sq_re: Vec<f64>,
    sq_im: Vec<f64>,
    levels: usize,
}

impl Phasors {
    /// From each mode's eigenvalue (`None`: the mode is no phasor, its entries are 0);
    /// squares up to `2^(levels - 1)`, `levels > 15`.
    pub(super) fn new(lam: &[Option<(f64, f64)>], levels: usize) -> Self {
        let low_bits = DIGITS * DIGIT_BITS as usize;
        let (n, levels) = (lam.len(), levels.max(low_bits + 1));
        let rows = DIGITS * RADIX;
        // (zeroed blocks: the rows not built are never touched, `crate::alloc`)
        let mut dg_re = vec![0.0; rows * n];
        let dg_im = vec![0.0; rows * n];
        let mut base_re = vec![0.0; DIGITS * n];
        let mut base_im = vec![0.0; DIGITS * n];
        let high = levels - low_bits;
        let mut sq_re = vec![0.0; high * n];
        let mut sq_im = vec![0.0; high * n];
        // The base of digit i is lambda^(RADIX^i), by squaring; a mode that is no phasor
        // keeps 0.
        let mut br: Vec<f64> = lam.iter().map(|l| l.map_or(0.0, |x| x.0)).collect();
        let mut bi: Vec<f64> = lam.iter().map(|l| l.map_or(0.0, |x| x.1)).collect();
        let square = |br: &mut [f64], bi: &mut [f64]| {
            for (a, b) in br.iter_mut().zip(bi.iter_mut()) {
                (*a, *b) = (*a * *a - *b * *b, 2.0 * *a * *b);
            }
        };
        for i in 0..DIGITS {
            let at = i * RADIX * n;
            for (z, l) in dg_re[at..][..n].iter_mut().zip(lam) {
                *z = if l.is_some() { 1.0 } else { 0.0 };
            }
            base_re[i * n..][..n].copy_from_slice(&br);
            base_im[i * n..][..n].copy_from_slice(&bi);
            for _ in 0..DIGIT_BITS {
                square(&mut br, &mut bi);
            }
        }
        for l in 0..high {
            sq_re[l * n..][..n].copy_from_slice(&br);
            sq_im[l * n..][..n].copy_from_slice(&bi);
            square(&mut br, &mut bi);
        }
        let mut t = Self {
            n,
            dg_re,
            dg_im,
            ready: [1; DIGITS],
            base_re,
            base_im,
            sq_re,
            sq_im,
            levels,
        };
        t.build(0, RADIX - 1);
        t
    }

    /// Builds digit `i`'s rows up to row `last` (row by row over the modes, each row from the
    /// one before, a pass that vectorises; per mode the same products in the same order as a
    /// mode's own powers).
    fn build(&mut self, i: usize, last: usize) {
        let n = self.n;
        let at = i * RADIX * n;
        let (br, bi) = (&self.base_re[i * n..][..n], &self.base_im[i * n..][..n]);
        for k in self.ready[i]..=last {
            let (done_re, next_re) = self.dg_re[at..].split_at_mut(k * n);
            let (done_im, next_im) = self.dg_im[at..].split_at_mut(k * n);
            let (pr, pi) = (&done_re[(k - 1) * n..], &done_im[(k - 1) * n..]);
            mul_rows_from(&mut next_re[..n], &mut next_im[..n], pr, pi, br, bi);
        }
        self.ready[i] = self.ready[i].max(last + 1);
    }

    /// Builds the digits' rows an offset `d` takes.
    fn ensure(&mut self, d: u64) {
        for i in 1..DIGITS {
            let k = ((d >> (i as u32 * DIGIT_BITS)) as usize) & (RADIX - 1);
            if k >= self.ready[i] {
                self.build(i, k);
            }
        }
    }

    /// The consecutive powers kept: [`Phasors::stress`] takes `q < near`.
    pub(super) fn near(&self) -> usize {
        RADIX
    }

    /// The passes [`Phasors::rotate`] takes for an offset `d`.
    pub(super) fn products(&self, d: u64) -> u32 {
        let low_bits = DIGITS as u32 * DIGIT_BITS;
        let digits = (0..DIGITS as u32)
            .filter(|i| (d >> (i * DIGIT_BITS)) & (RADIX as u64 - 1) != 0)
            .count() as u32;
        let top = (self.levels - low_bits as usize - 1) as u32;
        let h = d >> low_bits;
        digits + (h >> top) as u32 + (h & ((1u64 << top) - 1)).count_ones()
    }

    /// `(re, im) *= lambda^d` per mode: one pass per nonzero digit of `d` and per set bit
    /// above them (the top square repeatedly above that).
    pub(super) fn rotate(&mut self, re: &mut [f64], im: &mut [f64], d: u64) {
        self.ensure(d);
        let n = self.n;
        for i in 0..DIGITS {
            let k = ((d >> (i as u32 * DIGIT_BITS)) as usize) & (RADIX - 1);
            if k != 0 {
                let at = (i * RADIX + k) * n;
                mul_rows(re, im, &self.dg_re[at..][..n], &self.dg_im[at..][..n]);
            }
        }
        let low_bits = DIGITS as u32 * DIGIT_BITS;
        let mut h = d >> low_bits;
        let top = self.levels - low_bits as usize - 1;
        let row = |l: usize| (&self.sq_re[l * n..][..n], &self.sq_im[l * n..][..n]);
        while top < 63 && h >= 1u64 << top {
            let (r, i) = row(top);
            mul_rows(re, im, r, i);
            h -= 1u64 << top;
        }
        for l in 0..top.min(63) {
            if (h >> l) & 1 == 1 {
                let (r, i) = row(l);
                mul_rows(re, im, r, i);
            }
        }
    }

    /// `(re, im) = (sre, sim) lambda^d` per mode: [`Phasors::rotate`] of a copy of `(sre,
    /// sim)`, its first product taken from the source (no copy; the same bits).
    pub(super) fn rotate_from(
        &mut self,
        re: &mut [f64],
        im: &mut [f64],
        sre: &[f64],
        sim: &[f64],
        d: u64,
    ) {
        self.ensure(d);
        let n = self.n;
        for i in 0..DIGITS {
            let k = ((d >> (i as u32 * DIGIT_BITS)) as usize) & (RADIX - 1);
            if k != 0 {
                let at = (i * RADIX + k) * n;
                mul_rows_from(
                    re,
                    im,
                    sre,
                    sim,
                    &self.dg_re[at..][..n],
                    &self.dg_im[at..][..n],
                );
                // the digits below i are 0: the rest is d without digit i
                let rest = d & !((RADIX as u64 - 1) << (i as u32 * DIGIT_BITS));
                self.rotate(re, im, rest);
                return;
            }
        }
        re.copy_from_slice(sre);
        im.copy_from_slice(sim);
        self.rotate(re, im, d);
    }

    /// `sum_j r_j Re(D_j lambda_j^q)`, `D = (re, im)`, `q < near`.
    pub(super) fn stress(&self, r: &[f64], re: &[f64], im: &[f64], q: usize) -> f64 {
        let n = self.n;
        let at = q.min(RADIX - 1) * n;
        let (pr, pi) = (&self.dg_re[at..][..n], &self.dg_im[at..][..n]);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present (checked at run time); the pass only reads slices.
            return unsafe { stress_avx2(r, re, im, pr, pi) };
        }
        stress_body(r, re, im, pr, pi)
    }
}

/// `(re, im) *= (r, i)` elementwise.
fn mul_rows(re: &mut [f64], im: &mut [f64], r: &[f64], i: &[f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is present (checked at run time); the pass touches only slices.
        unsafe { mul_rows_avx2(re, im, r, i) };
        return;
    }
    mul_rows_body(re, im, r, i);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn mul_rows_avx2(re: &mut [f64], im: &mut [f64], r: &[f64], i: &[f64]) {
    mul_rows_body(re, im, r, i);
}

#[inline(always)]
fn mul_rows_body(re: &mut [f64], im: &mut [f64], r: &[f64], i: &[f64]) {
    for (((a, b), c), d) in re.iter_mut().zip(im.iter_mut()).zip(r).zip(i) {
        let (x, y) = (*a, *b);
        *a = x * c - y * d;
        *b = x * d + y * c;
    }
}

/// `(re, im) = (x, y) (r, i)` elementwise (the products of [`mul_rows`]).
fn mul_rows_from(re: &mut [f64], im: &mut [f64], x: &[f64], y: &[f64], r: &[f64], i: &[f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is present (checked at run time); the pass touches only slices.
        unsafe { mul_rows_from_avx2(re, im, x, y, r, i) };
        return;
    }
    mul_rows_from_body(re, im, x, y, r, i);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn mul_rows_from_avx2(
    re: &mut [f64],
    im: &mut [f64],
    x: &[f64],
    y: &[f64],
    r: &[f64],
    i: &[f64],
) {
    mul_rows_from_body(re, im, x, y, r, i);
}

#[inline(always)]
fn mul_rows_from_body(re: &mut [f64], im: &mut [f64], x: &[f64], y: &[f64], r: &[f64], i: &[f64]) {
    let n = re.len().min(im.len()).min(x.len()).min(y.len());
    let n = n.min(r.len()).min(i.len());
    let (re, im, x, y, r, i) = (
        &mut re[..n],
        &mut im[..n],
        &x[..n],
        &y[..n],
        &r[..n],
        &i[..n],
    );
    for j in 0..n {
        let (a, b) = (x[j], y[j]);
        re[j] = a * r[j] - b * i[j];
        im[j] = a * i[j] + b * r[j];
    }
}

/// [`stress_body`] in AVX2 registers: lanes `4 k..4 k + 3` of the sixteen in register `k`,
/// the same products, differences and sums in the same order (the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn stress_avx2(r: &[f64], re: &[f64], im: &[f64], pr: &[f64], pi: &[f64]) -> f64 {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd, _mm256_storeu_pd,
        _mm256_sub_pd,
    };
    let n = common_len(&[r, re, im, pr, pi]);
    let lanes = n / LANES * LANES;
    let mut acc = [_mm256_setzero_pd(); 4];
    let p = [
        r.as_ptr(),
        re.as_ptr(),
        im.as_ptr(),
        pr.as_ptr(),
        pi.as_ptr(),
    ];
    let mut i = 0;
    while i < lanes {
        for (k, c) in acc.iter_mut().enumerate() {
            // SAFETY: i + 4 k + 3 < lanes <= n, inside the five slices.
            unsafe {
                let at = i + 4 * k;
                let ld = |s: usize| _mm256_loadu_pd(p[s].add(at));
                let t = _mm256_sub_pd(_mm256_mul_pd(ld(1), ld(3)), _mm256_mul_pd(ld(2), ld(4)));
                *c = _mm256_add_pd(*c, _mm256_mul_pd(ld(0), t));
            }
        }
        i += LANES;
    }
    let mut w = [0.0f64; LANES];
    for (k, c) in acc.iter().enumerate() {
        // SAFETY: `w` has 16 elements; 4 k + 3 < 16.
        unsafe { _mm256_storeu_pd(w.as_mut_ptr().add(4 * k), *c) };
    }
    reduce(&w) + stress_tail(r, re, im, pr, pi, lanes..n)
}

/// The length the stress pass covers: the shortest of its slices.
#[inline(always)]
fn common_len(s: &[&[f64]; 5]) -> usize {
    s.iter().map(|x| x.len()).min().unwrap_or(0)
}

/// The terms of the stress pass beyond the last full set of lanes, added in order.
#[inline(always)]
fn stress_tail(
    r: &[f64],
    re: &[f64],
    im: &[f64],
    pr: &[f64],
    pi: &[f64],
    js: std::ops::Range<usize>,
) -> f64 {
    let mut tail = 0.0;
    for j in js {
        tail += r[j] * (re[j] * pr[j] - im[j] * pi[j]);
    }
    tail
}

#[inline(always)]
fn stress_body(r: &[f64], re: &[f64], im: &[f64], pr: &[f64], pi: &[f64]) -> f64 {
    let n = common_len(&[r, re, im, pr, pi]);
    let (r, re, im, pr, pi) = (&r[..n], &re[..n], &im[..n], &pr[..n], &pi[..n]);
    let lanes = n / LANES * LANES;
    let mut acc = [0.0f64; LANES];
    for ((((w, a), b), c), d) in r[..lanes]
        .chunks_exact(LANES)
        .zip(re[..lanes].chunks_exact(LANES))
        .zip(im[..lanes].chunks_exact(LANES))
        .zip(pr[..lanes].chunks_exact(LANES))
        .zip(pi[..lanes].chunks_exact(LANES))
    {
        for l in 0..LANES {
            acc[l] += w[l] * (a[l] * c[l] - b[l] * d[l]);
        }
    }
    reduce(&acc) + stress_tail(r, re, im, pr, pi, lanes..n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A damped oscillator's map `[[uu, uv], [vu, vv]]` (average acceleration, unit mass).
    fn map(w: f64, zeta: f64, dt: f64) -> [f64; 4] {
        let (k, c) = (w * w, 2.0 * zeta * w);
        let den = 1.0 + 0.5 * c * dt + 0.25 * k * dt * dt;
        let step = |u: f64, v: f64| {
            let a0 = -k * u - c * v;
            let us = u + dt * v + 0.25 * dt * dt * a0;
            let vs = v + 0.5 * dt * a0;
            let a1 = (-k * us - c * vs) / den;
            (us + 0.25 * dt * dt * a1, vs + 0.5 * dt * a1)
        };
        let (uu, vu) = step(1.0, 0.0);
        let (uv, vv) = step(0.0, 1.0);
        [uu, uv, vu, vv]
    }

    /// The phasors reproduce the stepped recurrence of slow and fast modes (a slow mode's
    /// `li` from `tr² / 4 - det` would lose six digits) over 10^4 steps, from an anchor moved
    /// forward, to a few hundred roundings of the stress scale; the AVX2 and baseline passes
    /// give the same bits.
    #[test]
    fn phasors_follow_the_stepped_recurrence() {
        let dt = 5.6e-6;
        let ws = [2.0 * std::f64::consts::PI * 20.0, 3.1e3, 4.4e4, 3.3e5];
        let maps: Vec<[f64; 4]> = ws.iter().map(|&w| map(w, 1e-3, dt)).collect();
        let lam: Vec<_> = maps
            .iter()
            .map(|m| eigenvalue(m[0], m[1], m[2], m[3]))
            .collect();
        assert!(lam.iter().all(|l| l.is_some()));
        let mut ph = Phasors::new(&lam, 21);
        let (u0, v0) = ([1e-3, -2e-4, 3e-6, 1e-7], [0.5, -0.2, 0.1, 0.05]);
        let (mut cr, mut ci) = (vec![0.0; 4], vec![0.0; 4]);
        for j in 0..4 {
            let (lr, li) = lam[j].unwrap();
            let m = maps[j];
            cr[j] = u0[j];
            ci[j] = (u0[j] * 0.5 * (m[3] - m[0]) - m[1] * v0[j]) / li;
            assert!((u0[j] * lr - ci[j] * li - (m[0] * u0[j] + m[1] * v0[j])).abs() < 1e-15);
        }
        let r = [3.0f64, -1.0, 2.0, 0.5];
        let (mut u, mut v) = (u0, v0);
        // |C_j| bounds mode j's displacement over the stretch (it decays)
        let amp: Vec<f64> = (0..4).map(|j| cr[j].hypot(ci[j])).collect();
        let scale: f64 = (0..4).map(|j| r[j].abs() * amp[j]).sum();
        let (mut dr, mut di) = (cr.clone(), ci.clone());
        let mut anchor = 0u64;
        for n in 1..=10_000u64 {
            for j in 0..4 {
                let m = maps[j];
                (u[j], v[j]) = (m[0] * u[j] + m[1] * v[j], m[2] * u[j] + m[3] * v[j]);
            }
            if n - anchor >= RADIX as u64 {
                ph.rotate(&mut dr, &mut di, 29);
                anchor += 29;
            }
            let want: f64 = (0..4).map(|j| r[j] * u[j]).sum();
            let q = (n - anchor) as usize;
            let got = ph.stress(&r, &dr, &di, q);
            assert!(
                (got - want).abs() <= 1e-12 * scale,
                "step {n}: {got:e} vs {want:e} (scale {scale:e})"
            );
            assert_eq!(
                got.to_bits(),
                stress_body(
                    &r,
                    &dr,
                    &di,
                    &ph.dg_re[q * 4..][..4],
                    &ph.dg_im[q * 4..][..4]
                )
                .to_bits()
            );
        }
        // from the start in one rotation (three digits): the anchor moved by 29s to rounding;
        // beyond the digits (the squares) against the same offset in two halves
        let (mut er, mut ei) = (cr.clone(), ci.clone());
        ph.rotate(&mut er, &mut ei, anchor);
        for j in 0..4 {
            let (de, dd) = (er[j] - dr[j], ei[j] - di[j]);
            assert!(de.hypot(dd) <= 1e-12 * amp[j], "mode {j}");
        }
        let far = (1u64 << 20) + 3 * (1 << 17) + 12345;
        let (mut fr, mut fi) = (cr.clone(), ci.clone());
        ph.rotate(&mut fr, &mut fi, far);
        let (mut gr, mut gi) = (cr, ci);
        ph.rotate(&mut gr, &mut gi, far / 2);
        ph.rotate(&mut gr, &mut gi, far - far / 2);
        for j in 0..4 {
            let (de, dd) = (fr[j] - gr[j], fi[j] - gi[j]);
            assert!(
                de.hypot(dd) <= 1e-10 * amp[j],
                "mode {j} far: {de:e} {dd:e}"
            );
        }
    }

    /// The tables built row by row hold the bits of each mode's own powers (the products in
    /// the order of the recurrence `z <- z lambda`, the bases by squaring; a mode that is no
    /// phasor all 0), and a rotation from a source gives the bits of a rotation of its copy.
    #[test]
    fn tables_and_rotations_keep_the_per_mode_bits() {
        let dt = 5.6e-6;
        let ws = [
            2.0 * std::f64::consts::PI * 20.0,
            3.1e3,
            4.4e4,
            3.3e5,
            9.1e5,
        ];
        let mut lam: Vec<_> = ws
            .iter()
            .map(|&w| {
                let m = map(w, 1e-3, dt);
                eigenvalue(m[0], m[1], m[2], m[3])
            })
            .collect();
        lam.insert(2, None);
        let mut ph = Phasors::new(&lam, 21);
        // the higher digits' rows are built when an offset first needs them
        assert_eq!(ph.ready, [RADIX, 1, 1]);
        let mut lazy = ph.clone();
        for i in 1..DIGITS {
            ph.build(i, RADIX - 1);
        }
        let n = lam.len();
        for (j, l) in lam.iter().enumerate() {
            let (mut br, mut bi) = l.unwrap_or((0.0, 0.0));
            for i in 0..DIGITS {
                let (mut zr, mut zi): (f64, f64) =
                    if l.is_some() { (1.0, 0.0) } else { (0.0, 0.0) };
                for k in 0..RADIX {
                    let at = (i * RADIX + k) * n + j;
                    assert_eq!(
                        ph.dg_re[at].to_bits(),
                        zr.to_bits(),
                        "mode {j} digit {i} k {k}"
                    );
                    assert_eq!(
                        ph.dg_im[at].to_bits(),
                        zi.to_bits(),
                        "mode {j} digit {i} k {k}"
                    );
                    (zr, zi) = (zr * br - zi * bi, zr * bi + zi * br);
                }
                for _ in 0..DIGIT_BITS {
                    (br, bi) = (br * br - bi * bi, 2.0 * br * bi);
                }
            }
            for l in 0..21 - DIGITS * DIGIT_BITS as usize {
                assert_eq!(
                    ph.sq_re[l * n + j].to_bits(),
                    br.to_bits(),
                    "mode {j} square {l}"
                );
                assert_eq!(
                    ph.sq_im[l * n + j].to_bits(),
                    bi.to_bits(),
                    "mode {j} square {l}"
                );
                (br, bi) = (br * br - bi * bi, 2.0 * br * bi);
            }
        }
        let cr: Vec<f64> = (0..n).map(|j| 1e-3 / (1.0 + j as f64)).collect();
        let ci: Vec<f64> = (0..n).map(|j| -2e-4 * (1.0 + j as f64)).collect();
        for d in [
            0u64,
            1,
            31,
            32,
            33,
            1024,
            5 * 1024 + 7,
            32767,
            32768,
            1 << 20,
            (1 << 22) + 99,
        ] {
            let (mut ar, mut ai) = (cr.clone(), ci.clone());
            ph.rotate(&mut ar, &mut ai, d);
            let (mut br, mut bi) = (vec![9.0; n], vec![9.0; n]);
            ph.rotate_from(&mut br, &mut bi, &cr, &ci, d);
            // the tables built on demand give the same bits as the tables built in full
            let (mut lr, mut li) = (vec![9.0; n], vec![9.0; n]);
            lazy.rotate_from(&mut lr, &mut li, &cr, &ci, d);
            for j in 0..n {
                assert_eq!(ar[j].to_bits(), br[j].to_bits(), "offset {d} mode {j}");
                assert_eq!(ai[j].to_bits(), bi[j].to_bits(), "offset {d} mode {j}");
                assert_eq!(
                    lr[j].to_bits(),
                    br[j].to_bits(),
                    "offset {d} mode {j}, lazy"
                );
                assert_eq!(
                    li[j].to_bits(),
                    bi[j].to_bits(),
                    "offset {d} mode {j}, lazy"
                );
            }
        }
    }

    /// The stress pass over many modes (the lanes and the tail) in both builds: the same bits.
    #[test]
    fn stress_pass_builds_agree() {
        let n = 3149;
        let f = |s: f64| (0..n).map(|j| (j as f64 * s).sin()).collect::<Vec<f64>>();
        let (r, a, b, c, d) = (f(0.37), f(1.1), f(0.9), f(2.3), f(0.13));
        let base = stress_body(&r, &a, &b, &c, &d);
        let plain: f64 = (0..n).map(|j| r[j] * (a[j] * c[j] - b[j] * d[j])).sum();
        assert!((base - plain).abs() <= 1e-12 * n as f64);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present.
            let wide = unsafe { stress_avx2(&r, &a, &b, &c, &d) };
            assert_eq!(wide.to_bits(), base.to_bits());
        }
    }
}
