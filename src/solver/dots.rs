//! Dot products of the modal engine's output reconstruction (probe and field values
//! `sum_j phi_j(x) q_j`, `docs/physics.md` §6 "Finite elements and time integration"), which is
//! most of the jumped loop's time: a probe sample is a dozen dots over all modes.
//!
//! Sixteen independent partial sums (lane `i mod 16`), reduced by a fixed pairwise tree, then
//! the tail: the loop vectorises without one addition chaining on the previous, and the order
//! of the additions depends only on the length, so a result is reproducible bit for bit. The
//! same code is compiled twice, for the baseline target and with AVX2 enabled (chosen at run
//! time); both round every product and every addition in the same order (no fused multiply-add),
//! so they give identical bits and the wider registers only change the speed.

/// The partial sums of a dot (lane `i mod 16`; also `super::phasor`'s stress pass).
pub(super) const LANES: usize = 16;

/// The partial sums added pairwise (`l + 8`, then `l + 4`, ...).
#[inline(always)]
pub(super) fn reduce(p: &[f64; LANES]) -> f64 {
    let mut w = *p;
    let mut half = LANES / 2;
    while half > 0 {
        for l in 0..half {
            w[l] += w[l + half];
        }
        half /= 2;
    }
    w[0]
}

#[inline(always)]
fn dot_body(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; LANES];
    let lanes = n / LANES * LANES;
    for (x, y) in a[..lanes]
        .chunks_exact(LANES)
        .zip(b[..lanes].chunks_exact(LANES))
    {
        for l in 0..LANES {
            acc[l] += x[l] * y[l];
        }
    }
    let mut tail = 0.0;
    for (x, y) in a[lanes..].iter().zip(&b[lanes..]) {
        tail += x * y;
    }
    reduce(&acc) + tail
}

#[inline(always)]
fn dot2_body(a: &[f64], x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = a.len().min(x.len()).min(y.len());
    let (a, x, y) = (&a[..n], &x[..n], &y[..n]);
    let mut p = [0.0f64; LANES];
    let mut q = [0.0f64; LANES];
    let lanes = n / LANES * LANES;
    for ((r, s), t) in a[..lanes]
        .chunks_exact(LANES)
        .zip(x[..lanes].chunks_exact(LANES))
        .zip(y[..lanes].chunks_exact(LANES))
    {
        for l in 0..LANES {
            p[l] += r[l] * s[l];
            q[l] += r[l] * t[l];
        }
    }
    let (mut tp, mut tq) = (0.0, 0.0);
    for i in lanes..n {
        tp += a[i] * x[i];
        tq += a[i] * y[i];
    }
    (reduce(&p) + tp, reduce(&q) + tq)
}

#[inline(always)]
fn energies_body(k: &[f64], u: &[f64], v: &[f64]) -> (f64, f64) {
    let n = k.len().min(u.len()).min(v.len());
    let (k, u, v) = (&k[..n], &u[..n], &v[..n]);
    let mut p = [0.0f64; LANES];
    let mut q = [0.0f64; LANES];
    let lanes = n / LANES * LANES;
    for ((a, b), c) in k[..lanes]
        .chunks_exact(LANES)
        .zip(u[..lanes].chunks_exact(LANES))
        .zip(v[..lanes].chunks_exact(LANES))
    {
        for l in 0..LANES {
            p[l] += c[l] * c[l];
            q[l] += a[l] * b[l] * b[l];
        }
    }
    let (mut tp, mut tq) = (0.0, 0.0);
    for i in lanes..n {
        tp += v[i] * v[i];
        tq += k[i] * u[i] * u[i];
    }
    (reduce(&p) + tp, reduce(&q) + tq)
}

/// The AVX2 build: four 256-bit registers hold the sixteen lanes of each sum (register `r`,
/// element `e` is lane `4 r + e`), each product rounded and then added (`mul` then `add`, as
/// the baseline), so the bits are the baseline's.
#[cfg(target_arch = "x86_64")]
mod wide {
    use super::{reduce, LANES};
    use std::arch::x86_64::{
        __m256d, _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd, _mm256_storeu_pd,
    };

    #[target_feature(enable = "avx2")]
    unsafe fn lanes(acc: &[__m256d; 4]) -> [f64; LANES] {
        let mut out = [0.0f64; LANES];
        for (r, a) in acc.iter().enumerate() {
            // SAFETY: `out` has 16 elements; 4 r + 3 < 16.
            unsafe { _mm256_storeu_pd(out.as_mut_ptr().add(4 * r), *a) };
        }
        out
    }

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn dot(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len().min(b.len());
        let lanes_n = n / LANES * LANES;
        let mut acc = [_mm256_setzero_pd(); 4];
        let (pa, pb) = (a.as_ptr(), b.as_ptr());
        let mut i = 0;
        while i < lanes_n {
            for (r, c) in acc.iter_mut().enumerate() {
                // SAFETY: i + 4 r + 3 < lanes_n <= n, inside both slices.
                unsafe {
                    let x = _mm256_loadu_pd(pa.add(i + 4 * r));
                    let y = _mm256_loadu_pd(pb.add(i + 4 * r));
                    *c = _mm256_add_pd(*c, _mm256_mul_pd(x, y));
                }
            }
            i += LANES;
        }
        let mut tail = 0.0;
        for k in lanes_n..n {
            tail += a[k] * b[k];
        }
        // SAFETY: AVX2 is enabled for this function.
        reduce(&unsafe { lanes(&acc) }) + tail
    }

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn dot2(a: &[f64], x: &[f64], y: &[f64]) -> (f64, f64) {
        let n = a.len().min(x.len()).min(y.len());
        let lanes_n = n / LANES * LANES;
        let mut p = [_mm256_setzero_pd(); 4];
        let mut q = [_mm256_setzero_pd(); 4];
        let (pa, px, py) = (a.as_ptr(), x.as_ptr(), y.as_ptr());
        let mut i = 0;
        while i < lanes_n {
            for r in 0..4 {
                // SAFETY: i + 4 r + 3 < lanes_n <= n, inside the three slices.
                unsafe {
                    let w = _mm256_loadu_pd(pa.add(i + 4 * r));
                    let s = _mm256_loadu_pd(px.add(i + 4 * r));
                    let t = _mm256_loadu_pd(py.add(i + 4 * r));
                    p[r] = _mm256_add_pd(p[r], _mm256_mul_pd(w, s));
                    q[r] = _mm256_add_pd(q[r], _mm256_mul_pd(w, t));
                }
            }
            i += LANES;
        }
        let (mut tp, mut tq) = (0.0, 0.0);
        for k in lanes_n..n {
            tp += a[k] * x[k];
            tq += a[k] * y[k];
        }
        // SAFETY: AVX2 is enabled for this function.
        let (lp, lq) = unsafe { (lanes(&p), lanes(&q)) };
        (reduce(&lp) + tp, reduce(&lq) + tq)
    }

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn energies(k: &[f64], u: &[f64], v: &[f64]) -> (f64, f64) {
        let n = k.len().min(u.len()).min(v.len());
        let lanes_n = n / LANES * LANES;
        let mut p = [_mm256_setzero_pd(); 4];
        let mut q = [_mm256_setzero_pd(); 4];
        let (pk, pu, pv) = (k.as_ptr(), u.as_ptr(), v.as_ptr());
        let mut i = 0;
        while i < lanes_n {
            for r in 0..4 {
                // SAFETY: i + 4 r + 3 < lanes_n <= n, inside the three slices.
                unsafe {
                    let a = _mm256_loadu_pd(pk.add(i + 4 * r));
                    let b = _mm256_loadu_pd(pu.add(i + 4 * r));
                    let c = _mm256_loadu_pd(pv.add(i + 4 * r));
                    p[r] = _mm256_add_pd(p[r], _mm256_mul_pd(c, c));
                    q[r] = _mm256_add_pd(q[r], _mm256_mul_pd(_mm256_mul_pd(a, b), b));
                }
            }
            i += LANES;
        }
        let (mut tp, mut tq) = (0.0, 0.0);
        for i in lanes_n..n {
            tp += v[i] * v[i];
            tq += k[i] * u[i] * u[i];
        }
        // SAFETY: AVX2 is enabled for this function.
        let (lp, lq) = unsafe { (lanes(&p), lanes(&q)) };
        (reduce(&lp) + tp, reduce(&lq) + tq)
    }
}

#[inline]
fn wide() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `a . b` over the common length.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if wide() {
        // SAFETY: AVX2 is present (checked at run time); the function reads only the slices.
        return unsafe { wide::dot(a, b) };
    }
    dot_body(a, b)
}

/// `(a . x, a . y)` in one pass over `a`.
#[inline]
pub(crate) fn dot2(a: &[f64], x: &[f64], y: &[f64]) -> (f64, f64) {
    #[cfg(target_arch = "x86_64")]
    if wide() {
        // SAFETY: as in `dot`.
        return unsafe { wide::dot2(a, x, y) };
    }
    dot2_body(a, x, y)
}

/// `(v . v, sum k u²)` in one pass.
#[inline]
pub(crate) fn energies(k: &[f64], u: &[f64], v: &[f64]) -> (f64, f64) {
    #[cfg(target_arch = "x86_64")]
    if wide() {
        // SAFETY: as in `dot`.
        return unsafe { wide::energies(k, u, v) };
    }
    energies_body(k, u, v)
}

/// `out[l] = rows[l] . u` for `l < k` (`k <= 4`; the rows from `k` on are read and their
/// dots dropped), in one pass over `u` for the four rows: the probe stresses at every step
/// while the force acts (the extrema tracker), from the model's own stress rows. Mode `j` goes
/// to the partial sum `j mod 4` of each row (a product, then an addition: no fused
/// multiply-add), the four added pairwise at the end; the AVX2 build gives the baseline's bits.
pub(crate) fn dots4_into(rows: [&[f64]; 4], k: usize, u: &[f64], out: &mut [f64]) {
    let n = rows.iter().map(|r| r.len()).fold(u.len(), usize::min);
    let s = dots4_sums(rows, &u[..n]);
    for (o, sl) in out.iter_mut().zip(&s).take(k.min(4)) {
        *o = (sl[0] + sl[1]) + (sl[2] + sl[3]);
    }
}

/// The partial sums of [`dots4_into`] over the modes of `u` (no row shorter), from the AVX2
/// build where the processor has it.
#[inline]
fn dots4_sums(rows: [&[f64]; 4], u: &[f64]) -> [[f64; 4]; 4] {
    #[cfg(target_arch = "x86_64")]
    if wide() {
        // SAFETY: AVX2 is present (checked at run time); the pass only reads the first
        // `u.len()` entries of the rows (none is shorter) and of `u`.
        return unsafe { dots4_avx2(rows, u) };
    }
    dots4_body(rows, u)
}

/// The partial sums `s[l][j mod 4] += rows[l][j] u[j]` over the modes `j` of `u`.
#[inline(always)]
fn dots4_body(rows: [&[f64]; 4], u: &[f64]) -> [[f64; 4]; 4] {
    let mut s = [[0.0f64; 4]; 4];
    for (j, x) in u.iter().enumerate() {
        for (sl, r) in s.iter_mut().zip(&rows) {
            sl[j % 4] += r[j] * x;
        }
    }
    s
}

/// The AVX2 build of [`dots4_body`]: the four partial sums of a row in one register, `u`
/// loaded once for the four rows.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn dots4_avx2(rows: [&[f64]; 4], u: &[f64]) -> [[f64; 4]; 4] {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd, _mm256_storeu_pd,
    };
    let n = u.len();
    let q = n / 4 * 4;
    let mut acc = [_mm256_setzero_pd(); 4];
    let pr: [*const f64; 4] = std::array::from_fn(|l| rows[l].as_ptr());
    let pu = u.as_ptr();
    for j in (0..q).step_by(4) {
        // SAFETY: j + 3 < q <= n = u.len(), within u and every row (none shorter).
        unsafe {
            let x = _mm256_loadu_pd(pu.add(j));
            for (a, &p) in acc.iter_mut().zip(&pr) {
                *a = _mm256_add_pd(*a, _mm256_mul_pd(_mm256_loadu_pd(p.add(j)), x));
            }
        }
    }
    let mut s = [[0.0f64; 4]; 4];
    for (sl, a) in s.iter_mut().zip(&acc) {
        // SAFETY: sl holds 4 values.
        unsafe { _mm256_storeu_pd(sl.as_mut_ptr(), *a) };
    }
    for j in q..n {
        for (sl, r) in s.iter_mut().zip(&rows) {
            sl[j % 4] += r[j] * u[j];
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both builds of the four-row dots give the same bits, and each value equals the row's
    /// dot to the rounding of n terms (six rows: a full group of four and a partial one).
    #[test]
    fn four_row_dots_builds_agree_and_match_the_dots() {
        for n in [0usize, 1, 3, 4, 5, 17, 3149] {
            let rows: Vec<Vec<f64>> = (0..6)
                .map(|k| {
                    (0..n)
                        .map(|i| (((i + 31 * k) * 7919) % 1000) as f64 / 997.0 - 0.4)
                        .collect()
                })
                .collect();
            let u: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let (mut base, mut disp) = (vec![f64::NAN; 6], vec![f64::NAN; 6]);
            for g in [0, 4] {
                let k = (6 - g).min(4);
                let r: [&[f64]; 4] = std::array::from_fn(|l| rows[(g + l).min(5)].as_slice());
                let s = dots4_body(r, &u);
                for l in 0..k {
                    base[g + l] = (s[l][0] + s[l][1]) + (s[l][2] + s[l][3]);
                }
                dots4_into(r, k, &u, &mut disp[g..]);
            }
            for k in 0..6 {
                assert_eq!(base[k].to_bits(), disp[k].to_bits(), "n = {n}, row {k}");
                let exact: f64 = rows[k].iter().zip(&u).map(|(p, q)| p * q).sum();
                let bound = 2.0
                    * n as f64
                    * f64::EPSILON
                    * rows[k]
                        .iter()
                        .zip(&u)
                        .map(|(p, q)| (p * q).abs())
                        .sum::<f64>();
                assert!(
                    (base[k] - exact).abs() <= bound.max(f64::MIN_POSITIVE),
                    "n = {n}, row {k}: {} vs {exact}",
                    base[k]
                );
            }
        }
    }

    /// Both builds give the same bits, and the sums equal a compensated reference to the
    /// rounding of n terms.
    #[test]
    fn wide_and_baseline_builds_agree_bit_for_bit() {
        for n in [0usize, 1, 15, 16, 17, 33, 3149] {
            let a: Vec<f64> = (0..n)
                .map(|i| ((i * 7919) % 1000) as f64 / 997.0 - 0.4)
                .collect();
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let y: Vec<f64> = (0..n).map(|i| (i as f64 * 1.3).cos()).collect();
            let base = (
                dot_body(&a, &x),
                dot2_body(&a, &x, &y),
                energies_body(&a, &x, &y),
            );
            let disp = (dot(&a, &x), dot2(&a, &x, &y), energies(&a, &x, &y));
            assert_eq!(base.0.to_bits(), disp.0.to_bits(), "n = {n}");
            assert_eq!(base.1 .0.to_bits(), disp.1 .0.to_bits());
            assert_eq!(base.1 .1.to_bits(), disp.1 .1.to_bits());
            assert_eq!(base.2 .0.to_bits(), disp.2 .0.to_bits());
            assert_eq!(base.2 .1.to_bits(), disp.2 .1.to_bits());
            let exact: f64 = a.iter().zip(&x).map(|(p, q)| p * q).sum();
            let bound = 2.0
                * n as f64
                * f64::EPSILON
                * a.iter().zip(&x).map(|(p, q)| (p * q).abs()).sum::<f64>();
            assert!(
                (base.0 - exact).abs() <= bound.max(f64::MIN_POSITIVE),
                "n = {n}"
            );
        }
    }
}
