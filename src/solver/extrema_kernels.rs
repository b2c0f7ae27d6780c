//! Kernels of the extrema tracker (`super::extrema`, whose module doc states the bounds):
//! the low parts of the probe stresses and their derivatives at a state ([`LowForms`]), and the
//! block sums `sum_B g_B |S_B|` of the high part ([`block_sum`]).
//!
//! Both are written with lanes of four independent partial sums in a fixed order, and each is
//! compiled twice, for the baseline target and with AVX2 and FMA (chosen at run time). Every
//! product is added by a fused multiply-add, rounded once: the hardware's in the AVX2 build,
//! `f64::mul_add` (the correctly rounded `fma` of the C library) in the baseline one, in the same
//! order, so both builds give the same bits (the baseline build is slow, and is only taken where
//! the processor has neither). The values only bound (the tracker's relative margin covers
//! their rounding), but equal bits keep the tracker's decisions, and so its refinement path, the
//! same on every machine.

/// Probes per group of the low forms (the rows one pass over the state reads together).
const GROUP: usize = 4;
/// Independent sets of partial sums of the low forms (mode `j` goes to set `j mod SETS`):
/// enough to keep the adders busy.
const SETS: usize = 4;

/// The low forms of every probe: over the low modes `..nl` of the probes' stress rows (given
/// to [`LowForms::eval`]: the tracker's own, which its refinement reads too), read in groups
/// of four probes (a last group of fewer reads its last row again and drops it), and the
/// per-mode coefficients of the derivative `g_j'(0) = du_j x_j + dv_j v_j` (`super::extrema`'s
/// module doc), shared by every probe: `d_p = sum_j r_p,j w_j`, `w_j = du_j u_j + dv_j v_j`.
/// Mode `j` goes to the partial sums of set `j mod SETS`.
#[derive(Debug, Clone)]
pub(super) struct LowForms {
    nl: usize,
    du: Vec<f64>,
    dv: Vec<f64>,
}

/// AVX2 and FMA are both present (the fast builds of the kernels).
#[cfg(target_arch = "x86_64")]
#[inline]
fn wide() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// Group `g`'s four rows (the last row again where the probes end) and how many are real.
#[inline(always)]
fn group_rows(rows: &[Vec<f64>], g: usize) -> ([&[f64]; GROUP], usize) {
    let last = rows.len() - 1;
    let r = std::array::from_fn(|l| rows[(g * GROUP + l).min(last)].as_slice());
    (r, (rows.len() - g * GROUP).min(GROUP))
}

impl LowForms {
    /// From the derivative coefficients `du`, `dv` of the low modes `..nl` (each at least
    /// `nl` long).
    pub(super) fn new(du: &[f64], dv: &[f64], nl: usize) -> Self {
        Self {
            nl,
            du: du[..nl].to_vec(),
            dv: dv[..nl].to_vec(),
        }
    }

    /// `out[p] = (r_p . u, r_p . w)` over the low modes `..nl` of the rows `rows` and of `u`,
    /// `v`.
    pub(super) fn eval(&self, rows: &[Vec<f64>], u: &[f64], v: &[f64], out: &mut [(f64, f64)]) {
        if rows.is_empty() {
            return;
        }
        let nl = rows
            .iter()
            .map(|r| r.len())
            .fold(self.nl.min(u.len()).min(v.len()), usize::min);
        #[cfg(target_arch = "x86_64")]
        if wide() {
            // SAFETY: AVX2 and FMA are present (checked at run time); the pass only reads the
            // first `nl` entries of the slices (nl <= every length) and writes `out`.
            unsafe { self.eval_avx2(rows, u, v, nl, out) };
            return;
        }
        self.eval_body(rows, u, v, nl, out);
    }

    /// The AVX2 build of [`LowForms::eval_body`]: the same products and additions in the
    /// same order, the sets of four consecutive modes in the lanes of one register per probe
    /// (`u`, `v`, `du`, `dv` read and the derivative's `w` formed once for the group's four
    /// rows; no shuffles).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn eval_avx2(
        &self,
        rows: &[Vec<f64>],
        u: &[f64],
        v: &[f64],
        nl: usize,
        out: &mut [(f64, f64)],
    ) {
        use std::arch::x86_64::{
            _mm256_fmadd_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd, _mm256_storeu_pd,
        };
        let quads = nl / SETS * SETS;
        let (pu, pv, pdu, pdv) = (u.as_ptr(), v.as_ptr(), self.du.as_ptr(), self.dv.as_ptr());
        for g in 0..rows.len().div_ceil(GROUP) {
            let (rows, k) = group_rows(rows, g);
            let pr: [*const f64; GROUP] = std::array::from_fn(|l| rows[l].as_ptr());
            let z = _mm256_setzero_pd();
            // acc[l][k]: probe l's value (k = 0) and derivative (k = 1), lane = set
            let mut acc = [[z; 2]; GROUP];
            for j0 in (0..quads).step_by(SETS) {
                // SAFETY: j0 + 3 < nl <= the lengths of u, v, du, dv and of every row.
                unsafe {
                    let x = _mm256_loadu_pd(pu.add(j0));
                    let w = _mm256_fmadd_pd(
                        _mm256_loadu_pd(pdu.add(j0)),
                        x,
                        _mm256_mul_pd(_mm256_loadu_pd(pdv.add(j0)), _mm256_loadu_pd(pv.add(j0))),
                    );
                    for (a, &p) in acc.iter_mut().zip(&pr) {
                        let r = _mm256_loadu_pd(p.add(j0));
                        a[0] = _mm256_fmadd_pd(r, x, a[0]);
                        a[1] = _mm256_fmadd_pd(r, w, a[1]);
                    }
                }
            }
            // s[set][k][l], as the baseline build's
            let mut s = [[[0.0f64; GROUP]; 2]; SETS];
            let mut lanes = [0.0f64; SETS];
            for (l, al) in acc.iter().enumerate() {
                for (k, ak) in al.iter().enumerate() {
                    // SAFETY: lanes holds 4 values.
                    unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), *ak) };
                    for (set, x) in lanes.iter().enumerate() {
                        s[set][k][l] = *x;
                    }
                }
            }
            self.add_modes(&rows, u, v, quads..nl, &mut s);
            finish(g, k, &s, out);
        }
    }

    /// [`SETS`] sets of partial sums (mode `j` goes to set `j mod SETS`) of the values and
    /// the derivatives, one lane per probe of the group.
    #[inline(always)]
    fn eval_body(
        &self,
        rows: &[Vec<f64>],
        u: &[f64],
        v: &[f64],
        nl: usize,
        out: &mut [(f64, f64)],
    ) {
        for g in 0..rows.len().div_ceil(GROUP) {
            let (rows, k) = group_rows(rows, g);
            let mut s = [[[0.0f64; GROUP]; 2]; SETS];
            self.add_modes(&rows, u, v, 0..nl, &mut s);
            finish(g, k, &s, out);
        }
    }

    /// The modes `js` added, in order, into the sets `s[j mod SETS]` of a group's rows.
    #[inline(always)]
    fn add_modes(
        &self,
        rows: &[&[f64]; GROUP],
        u: &[f64],
        v: &[f64],
        js: std::ops::Range<usize>,
        s: &mut [[[f64; GROUP]; 2]; SETS],
    ) {
        for j in js {
            let set = &mut s[j % SETS];
            let (x, w) = (u[j], self.du[j].mul_add(u[j], self.dv[j] * v[j]));
            for (l, row) in rows.iter().enumerate() {
                set[0][l] = row[j].mul_add(x, set[0][l]);
                set[1][l] = row[j].mul_add(w, set[1][l]);
            }
        }
    }
}

/// The sets of group `g` (its first `k` probes) added pairwise into `out`.
#[inline(always)]
fn finish(g: usize, k: usize, s: &[[[f64; GROUP]; 2]; SETS], out: &mut [(f64, f64)]) {
    let add = |k: usize, l: usize| (s[0][k][l] + s[1][k][l]) + (s[2][k][l] + s[3][k][l]);
    for (l, o) in out.iter_mut().skip(g * GROUP).take(k).enumerate() {
        *o = (add(0, l), add(1, l));
    }
}

/// Modes per block of the high part (`super::extrema`'s module doc).
pub(super) const BLOCK: usize = 16;

/// The block data of one probe's high part for [`block_sum`]: from mode `nl` on, the stress
/// row `r`, the rows `ra`, `rb` of `r_j Im C_j = ra_j x_j + rb_j v_j` (in single precision:
/// a third less to read; the caller bounds what the rounding of the rows changes, and each
/// product and sum is taken in double precision), and per block the `u_eq` parts `bre`, `bim`
/// of `Re S_B`, `Im S_B` (with the same rows) and the growth factor `g_B`.
pub(super) struct BlockRows<'a> {
    pub r: &'a [f32],
    pub ra: &'a [f32],
    pub rb: &'a [f32],
    pub bre: &'a [f64],
    pub bim: &'a [f64],
    pub grow: &'a [f64],
}

/// `sum_B g_B |S_B|`, `S_B = sum_{j in B} r_j C_j`, over the blocks of [`BLOCK`] consecutive
/// high modes (the last one may be shorter) at the high state `u`, `v` (from mode `nl` on).
/// With `ph` (at least twice the blocks long) the phasors go there too: `Re S_B` at `ph[B]`,
/// `Im S_B` at `ph[nb + B]` (`nb` blocks).
pub(super) fn block_sum(b: &BlockRows<'_>, u: &[f64], v: &[f64], ph: Option<&mut [f64]>) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if wide() {
        // SAFETY: AVX2 and FMA are present (checked at run time); the pass reads slices and
        // writes `ph` within its checked length.
        return unsafe { block_sum_avx2(b, u, v, ph) };
    }
    block_sum_body(b, u, v, ph)
}

/// `ph` when it holds the phasors of `nb` blocks (else none).
#[inline(always)]
fn phasor_out(ph: Option<&mut [f64]>, nb: usize) -> Option<&mut [f64]> {
    ph.filter(|p| p.len() >= 2 * nb)
}

/// The AVX2 build of [`block_sum_body`]: the same products, additions and square roots in
/// the same order, four blocks to a register for the moduli.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn block_sum_avx2(b: &BlockRows<'_>, u: &[f64], v: &[f64], ph: Option<&mut [f64]>) -> f64 {
    use std::arch::x86_64::{
        __m256d, _mm256_add_pd, _mm256_cvtps_pd, _mm256_fmadd_pd, _mm256_hadd_pd, _mm256_loadu_pd,
        _mm256_mul_pd, _mm256_permute2f128_pd, _mm256_setzero_pd, _mm256_sqrt_pd, _mm256_storeu_pd,
        _mm256_sub_pd, _mm_loadu_ps,
    };
    let (n, nb, groups) = block_counts(b, u, v);
    let mut ph = phasor_out(ph, nb);
    // SAFETY (every load below): a group's blocks end at BLOCK * (4 g + 4) <= n, within r,
    // ra, rb, u and v, and 4 g + 3 < nb, within bre, bim and grow.
    let ld = |s: &[f64], i: usize| unsafe { _mm256_loadu_pd(s.as_ptr().add(i)) };
    // four single-precision row entries, widened exactly
    let ls = |s: &[f32], i: usize| unsafe { _mm256_cvtps_pd(_mm_loadu_ps(s.as_ptr().add(i))) };
    let hsum4 = |w: [__m256d; 4]| {
        let t0 = _mm256_hadd_pd(w[0], w[1]);
        let t1 = _mm256_hadd_pd(w[2], w[3]);
        _mm256_add_pd(
            _mm256_permute2f128_pd::<0x20>(t0, t1),
            _mm256_permute2f128_pd::<0x31>(t0, t1),
        )
    };
    let mut acc = _mm256_setzero_pd();
    for g in 0..groups {
        let mut re = [_mm256_setzero_pd(); 4];
        let mut im = [_mm256_setzero_pd(); 4];
        for l in 0..4 {
            let o = BLOCK * (4 * g + l);
            for k in 0..BLOCK / 4 {
                let i = o + 4 * k;
                let (x, y) = (ld(u, i), ld(v, i));
                re[l] = _mm256_fmadd_pd(ls(b.r, i), x, re[l]);
                im[l] = _mm256_fmadd_pd(ls(b.ra, i), x, _mm256_fmadd_pd(ls(b.rb, i), y, im[l]));
            }
        }
        let x = _mm256_sub_pd(hsum4(re), ld(b.bre, 4 * g));
        let y = _mm256_sub_pd(hsum4(im), ld(b.bim, 4 * g));
        if let Some(p) = ph.as_deref_mut() {
            // SAFETY: 4 g + 3 < nb and nb + 4 g + 3 < 2 nb <= p.len() (phasor_out)
            unsafe {
                _mm256_storeu_pd(p.as_mut_ptr().add(4 * g), x);
                _mm256_storeu_pd(p.as_mut_ptr().add(nb + 4 * g), y);
            }
        }
        let m = _mm256_sqrt_pd(_mm256_fmadd_pd(x, x, _mm256_mul_pd(y, y)));
        acc = _mm256_fmadd_pd(ld(b.grow, 4 * g), m, acc);
    }
    let mut lanes = [0.0f64; 4];
    // SAFETY: lanes holds 4 values.
    unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), acc) };
    hsum(&lanes) + block_tail(b, u, v, n, nb, groups, ph)
}

/// `(modes, blocks, groups of four full blocks)` of a block sum.
#[inline(always)]
fn block_counts(b: &BlockRows<'_>, u: &[f64], v: &[f64]) -> (usize, usize, usize) {
    let n =
        b.r.len()
            .min(b.ra.len())
            .min(b.rb.len())
            .min(u.len())
            .min(v.len());
    let nb = b
        .grow
        .len()
        .min(b.bre.len())
        .min(b.bim.len())
        .min(n.div_ceil(BLOCK));
    (n, nb, (n / BLOCK).min(nb) / 4)
}

/// Four lanes (`(p[0] + p[1]) + (p[2] + p[3])`).
#[inline(always)]
fn hsum(p: &[f64; 4]) -> f64 {
    (p[0] + p[1]) + (p[2] + p[3])
}

/// One full block from mode `o`: `(Re, Im)` of `sum r_j C_j` before the `u_eq` parts, as four
/// lanes each summed over the block's four chunks in order.
#[inline(always)]
fn block_lanes(b: &BlockRows<'_>, u: &[f64], v: &[f64], o: usize) -> ([f64; 4], [f64; 4]) {
    let mut re = [0.0f64; 4];
    let mut im = [0.0f64; 4];
    for k in 0..BLOCK / 4 {
        let i = o + 4 * k;
        let (r, ra, rb) = (&b.r[i..i + 4], &b.ra[i..i + 4], &b.rb[i..i + 4]);
        let (x, y) = (&u[i..i + 4], &v[i..i + 4]);
        for l in 0..4 {
            re[l] = f64::from(r[l]).mul_add(x[l], re[l]);
            im[l] = f64::from(ra[l]).mul_add(x[l], f64::from(rb[l]).mul_add(y[l], im[l]));
        }
    }
    (re, im)
}

/// Groups of four full blocks, one lane per block for the moduli; then the remaining blocks.
#[inline(always)]
fn block_sum_body(b: &BlockRows<'_>, u: &[f64], v: &[f64], ph: Option<&mut [f64]>) -> f64 {
    let (n, nb, groups) = block_counts(b, u, v);
    let mut ph = phasor_out(ph, nb);
    let mut acc = [0.0f64; 4];
    for g in 0..groups {
        let mut x = [0.0f64; 4];
        let mut y = [0.0f64; 4];
        for l in 0..4 {
            let blk = 4 * g + l;
            let (re, im) = block_lanes(b, u, v, BLOCK * blk);
            x[l] = hsum(&re) - b.bre[blk];
            y[l] = hsum(&im) - b.bim[blk];
            if let Some(p) = ph.as_deref_mut() {
                (p[blk], p[nb + blk]) = (x[l], y[l]);
            }
        }
        for l in 0..4 {
            let blk = 4 * g + l;
            acc[l] = b.grow[blk].mul_add(x[l].mul_add(x[l], y[l] * y[l]).sqrt(), acc[l]);
        }
    }
    hsum(&acc) + block_tail(b, u, v, n, nb, groups, ph)
}

/// The blocks after the groups of four.
#[inline(always)]
fn block_tail(
    b: &BlockRows<'_>,
    u: &[f64],
    v: &[f64],
    n: usize,
    nb: usize,
    groups: usize,
    mut ph: Option<&mut [f64]>,
) -> f64 {
    let mut e = 0.0;
    for blk in 4 * groups..nb {
        let (lo, hi) = (BLOCK * blk, (BLOCK * (blk + 1)).min(n));
        let (x, y) = if hi - lo == BLOCK {
            let (re, im) = block_lanes(b, u, v, lo);
            (hsum(&re), hsum(&im))
        } else {
            let (mut re, mut im) = (0.0, 0.0);
            for i in lo..hi {
                re = f64::from(b.r[i]).mul_add(u[i], re);
                im = f64::from(b.ra[i]).mul_add(u[i], f64::from(b.rb[i]).mul_add(v[i], im));
            }
            (re, im)
        };
        let (x, y) = (x - b.bre[blk], y - b.bim[blk]);
        if let Some(p) = ph.as_deref_mut() {
            (p[blk], p[nb + blk]) = (x, y);
        }
        e = b.grow[blk].mul_add(x.mul_add(x, y * y).sqrt(), e);
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic sequence in `[-1, 1)`.
    fn seq(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            })
            .collect()
    }

    /// The low forms against plain dot products, for probe counts that fill a group,
    /// leave one partly empty, and span two groups: equal to the rounding of sums of `nl`
    /// products (`nl eps sum |terms|`).
    #[test]
    fn low_forms_equal_the_dot_products() {
        for (probes, nl) in [(4usize, 347usize), (3, 10), (6, 101), (1, 2)] {
            // (longer than the low part, as the tracker's full rows are)
            let rows: Vec<Vec<f64>> = (0..probes).map(|p| seq(nl + 3, 1 + p as u64)).collect();
            let (du, dv) = (seq(nl, 11), seq(nl, 12));
            let (u, v) = (seq(nl + 5, 31), seq(nl + 5, 32));
            let lf = LowForms::new(&du, &dv, nl);
            let mut out = vec![(0.0, 0.0); probes];
            lf.eval(&rows, &u, &v, &mut out);
            let mut scalar = vec![(0.0, 0.0); probes];
            lf.eval_body(&rows, &u, &v, nl, &mut scalar);
            assert_eq!(out, scalar, "the AVX2 build differs from the baseline");
            // each result is a sum of nl products: within nl eps of the sum of |terms| (the
            // derivative's terms carry one more product and addition each: 3 eps more)
            for p in 0..probes {
                let (mut y, mut d, mut sy, mut sd) = (0.0, 0.0, 0.0, 0.0);
                for j in 0..nl {
                    let w = du[j] * u[j] + dv[j] * v[j];
                    y += rows[p][j] * u[j];
                    d += rows[p][j] * w;
                    sy += (rows[p][j] * u[j]).abs();
                    sd += rows[p][j].abs() * ((du[j] * u[j]).abs() + (dv[j] * v[j]).abs());
                }
                let tol = |s: f64| (2.0 * nl as f64 + 3.0) * f64::EPSILON * s;
                assert!(
                    (out[p].0 - y).abs() <= tol(sy),
                    "probe {p}: {} vs {y}",
                    out[p].0
                );
                assert!(
                    (out[p].1 - d).abs() <= tol(sd),
                    "probe {p}: {} vs {d}",
                    out[p].1
                );
            }
        }
    }

    /// The block sums against a plain per-block evaluation, for lengths with and without a
    /// short last block and with a number of blocks that is not a multiple of four.
    #[test]
    fn block_sums_equal_the_plain_sums() {
        for n in [16usize * 8, 2802, 16 * 5 + 3, 7] {
            let nb = n.div_ceil(BLOCK);
            let f32s = |x: Vec<f64>| x.iter().map(|&y| y as f32).collect::<Vec<f32>>();
            let (r32, ra32, rb32) = (f32s(seq(n, 41)), f32s(seq(n, 42)), f32s(seq(n, 43)));
            let f64s = |x: &[f32]| x.iter().map(|&y| f64::from(y)).collect::<Vec<f64>>();
            let (r, ra, rb) = (f64s(&r32), f64s(&ra32), f64s(&rb32));
            let (bre, bim, grow) = (seq(nb, 44), seq(nb, 45), seq(nb, 46));
            let grow: Vec<f64> = grow.iter().map(|g| 1.0 + g.abs()).collect();
            let (u, v) = (seq(n, 47), seq(n, 48));
            let rows = BlockRows {
                r: &r32,
                ra: &ra32,
                rb: &rb32,
                bre: &bre,
                bim: &bim,
                grow: &grow,
            };
            let (mut ph, mut ph_body) = (vec![0.0; 2 * nb], vec![0.0; 2 * nb]);
            let fast = block_sum(&rows, &u, &v, Some(&mut ph));
            assert_eq!(
                fast,
                block_sum_body(&rows, &u, &v, Some(&mut ph_body)),
                "n = {n}: builds differ"
            );
            assert_eq!(ph, ph_body, "n = {n}: the builds' phasors differ");
            assert_eq!(
                fast,
                block_sum(&rows, &u, &v, None),
                "n = {n}: phasors change the sum"
            );
            let mut plain = 0.0;
            let mut scale = 0.0;
            for b in 0..nb {
                let (lo, hi) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
                let re: f64 = (lo..hi).map(|i| r[i] * u[i]).sum::<f64>() - bre[b];
                let im: f64 = (lo..hi).map(|i| ra[i] * u[i] + rb[i] * v[i]).sum::<f64>() - bim[b];
                plain += grow[b] * re.hypot(im);
                // the phasors: sums of at most 2 BLOCK + 1 terms each
                let sre: f64 = (lo..hi).map(|i| (r[i] * u[i]).abs()).sum::<f64>() + bre[b].abs();
                let sim: f64 = (lo..hi)
                    .map(|i| (ra[i] * u[i]).abs() + (rb[i] * v[i]).abs())
                    .sum::<f64>()
                    + bim[b].abs();
                let ptol = 4.0 * BLOCK as f64 * f64::EPSILON;
                assert!((ph[b] - re).abs() <= ptol * sre, "n = {n}: Re S_{b}");
                assert!((ph[nb + b] - im).abs() <= ptol * sim, "n = {n}: Im S_{b}");
                scale += grow[b]
                    * ((lo..hi)
                        .map(|i| (r[i] * u[i]).abs() + (ra[i] * u[i]).abs() + (rb[i] * v[i]).abs())
                        .sum::<f64>()
                        + bre[b].abs()
                        + bim[b].abs());
            }
            let tol = 4.0 * BLOCK as f64 * f64::EPSILON * scale;
            assert!(
                (fast - plain).abs() <= tol,
                "n = {n}: {fast} vs {plain} (tol {tol})"
            );
        }
    }
}
