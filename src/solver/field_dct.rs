//! Field snapshots of a uniform free chain by one fast transform (`docs/physics.md` §6 "Finite
//! elements and time integration"; the closed-form modes of `crate::modal` `uniform`).
//!
//! With the discrete-cosine modes `phi_j(node i) = s_j cos(pi j (N - i) / N)` of a free chain of
//! `N` equal elements, the nodal displacements from modal coordinates `q_j` are a type-I
//! discrete cosine transform of `c_j = s_j q_j`:
//!
//! ```text
//! u(m) = sum_{j=0}^{N} c_j cos(pi j m / N),   m = N - i
//! ```
//!
//! computed for all `N + 1` nodes at once from the DFT of the even extension of `c` (length
//! `L = 2N`): `Y_m = c_0 + (-1)^m c_N + 2 sum_{j=1}^{N-1} c_j cos(pi j m / N)`, so
//! `u(m) = (Y_m + c_0 + (-1)^m c_N) / 2`. Velocities ride along as the imaginary part (both are
//! real transforms). `L` is not a power of two, so the DFT is Bluestein's chirp-z
//! convolution (`km = (k² + m² - (m - k)²) / 2`) with two radix-2 transforms of `P >= 2L - 1`
//! points per snapshot, against `O(nodes x N)` dot products over rows streamed from memory.
//! The field stress is the nodes' element average, `E (u_{i+1} - u_{i-1}) / (2h)` (one-sided
//! at the ends), as the physical formulation's snapshots.

use nalgebra::Complex;

use crate::sweep::fft::Fft;

type C64 = Complex<f64>;

/// The transform's tables and scratch for one chain.
#[derive(Debug, Clone)]
pub(crate) struct DctField {
    elements: usize,
    /// `s_j` of each mode (M-normalisation, positive at the bottom).
    scale: Vec<f64>,
    /// `E / h`, Pa per m.
    e_over_h: f64,
    fft: Fft,
    /// `w_k = exp(-i pi k² / L)`, `k < L`.
    chirp: Vec<C64>,
    /// The forward transform of the conjugate chirp's circular extension (`P` points).
    kernel: Vec<C64>,
    /// Scratch of `P` points.
    buf: Vec<C64>,
    /// Nodal `(u, v)` by `m = N - i`.
    nodal: Vec<C64>,
}

impl DctField {
    /// Tables for `elements` equal elements with mode scales `scale` (length `elements + 1`)
    /// and `E / h`; `None` if the transform size would exceed the radix-2 transform's range.
    pub(crate) fn new(elements: usize, scale: Vec<f64>, e_over_h: f64) -> Option<Self> {
        if elements < 2 || scale.len() != elements + 1 {
            return None;
        }
        let l = 2 * elements;
        let p = (2 * l - 1).checked_next_power_of_two()?;
        let fft = Fft::new(p)?;
        let chirp: Vec<C64> = (0..l as u64)
            .map(|k| {
                // exact integer reduction: k² mod 2L, angle pi (k² mod 2L) / L
                let r = (k * k) % (2 * l as u64);
                C64::from_polar(1.0, -std::f64::consts::PI * r as f64 / l as f64)
            })
            .collect();
        let mut kernel = vec![C64::new(0.0, 0.0); p];
        kernel[0] = chirp[0].conj();
        for k in 1..l {
            kernel[k] = chirp[k].conj();
            kernel[p - k] = chirp[k].conj();
        }
        forward(&fft, &mut kernel);
        Some(Self {
            elements,
            scale,
            e_over_h,
            fft,
            chirp,
            kernel,
            buf: vec![C64::new(0.0, 0.0); p],
            nodal: vec![C64::new(0.0, 0.0); elements + 1],
        })
    }

    /// Computes every node's elastic `(u, v)` (all modes but the rigid-body mode 0, whose
    /// constant the caller adds) from the modal displacements `q` and velocities `qd`.
    /// Leaving the rigid drift out keeps the stress differences free of its cancellation.
    fn transform(&mut self, q: &[f64], qd: &[f64]) {
        let n = self.elements;
        let l = 2 * n;
        let p = self.buf.len();
        let c = |j: usize| {
            if j == 0 {
                C64::new(0.0, 0.0)
            } else {
                C64::new(self.scale[j] * q[j], self.scale[j] * qd[j])
            }
        };
        // a_k = y_k w_k with y the even extension of c, zero-padded to P
        self.buf.iter_mut().for_each(|x| *x = C64::new(0.0, 0.0));
        for k in 0..l {
            let j = if k <= n { k } else { l - k };
            self.buf[k] = c(j) * self.chirp[k];
        }
        forward(&self.fft, &mut self.buf);
        for (x, b) in self.buf.iter_mut().zip(&self.kernel) {
            *x *= b;
        }
        self.fft.inverse_in_place(&mut self.buf);
        let inv_p = 1.0 / p as f64;
        let (c0, cn) = (c(0), c(n));
        for m in 0..=n {
            let y = self.buf[m] * inv_p * self.chirp[m];
            let sign = if m % 2 == 0 { 1.0 } else { -1.0 };
            self.nodal[m] = (y + c0 + cn * sign) * 0.5;
        }
    }

    /// The snapshot at the nodes `node_index` (node 0 at the top): displacement and velocity
    /// relative to the rigid body `(ur, vr)`, and stress.
    #[allow(clippy::too_many_arguments)] // the snapshot's three output columns
    pub(crate) fn snapshot_into(
        &mut self,
        q: &[f64],
        qd: &[f64],
        (ur, vr): (f64, f64),
        node_index: &[usize],
        u_out: &mut [f64],
        v_out: &mut [f64],
        s_out: &mut [f64],
    ) {
        self.transform(q, qd);
        let n = self.elements;
        // the rigid-body mode's constant, relative to the rigid body's own motion
        let (du, dv) = (self.scale[0] * q[0] - ur, self.scale[0] * qd[0] - vr);
        let u = |i: usize| self.nodal[n - i].re;
        for (k, &i) in node_index.iter().enumerate() {
            let z = self.nodal[n - i];
            u_out[k] = z.re + du;
            v_out[k] = z.im + dv;
            s_out[k] = match i {
                0 => self.e_over_h * (u(1) - u(0)),
                i if i == n => self.e_over_h * (u(n) - u(n - 1)),
                i => 0.5 * self.e_over_h * (u(i + 1) - u(i - 1)),
            };
        }
    }
}

impl DctField {
    /// The stress at every node (node order, node 0 at the top) of two modal states at once:
    /// `q_a` rides in the real part, `q_b` in the imaginary part (the transform is real), so
    /// one transform serves two steps of the every-step envelope ([`super::envelope`]).
    pub(crate) fn stress_pair_into(
        &mut self,
        q_a: &[f64],
        q_b: &[f64],
        s_a: &mut [f64],
        s_b: &mut [f64],
    ) {
        self.transform(q_a, q_b);
        let (n, g) = (self.elements, self.e_over_h);
        let z = |i: usize| self.nodal[n - i];
        for i in 0..=n.min(s_a.len().min(s_b.len()).saturating_sub(1)) {
            let d = match i {
                0 => (z(1) - z(0)) * g,
                i if i == n => (z(n) - z(n - 1)) * g,
                i => (z(i + 1) - z(i - 1)) * (0.5 * g),
            };
            s_a[i] = d.re;
            s_b[i] = d.im;
        }
    }
}

/// The forward DFT (`e^{-2 pi i}`) by the conjugated inverse.
fn forward(fft: &Fft, x: &mut [C64]) {
    x.iter_mut().for_each(|z| *z = z.conj());
    fft.inverse_in_place(x);
    x.iter_mut().for_each(|z| *z = z.conj());
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against the direct sums, for an odd and an even element count.
    #[test]
    fn transform_equals_the_direct_cosine_sums() {
        for n in [7usize, 30, 101] {
            let scale: Vec<f64> = (0..=n).map(|j| 1.0 + 0.1 * j as f64).collect();
            let q: Vec<f64> = (0..=n)
                .map(|j| ((j * 37 % 11) as f64 - 5.0) / (j + 1) as f64)
                .collect();
            let qd: Vec<f64> = (0..=n).map(|j| (j as f64 * 0.7).sin()).collect();
            let mut f = DctField::new(n, scale.clone(), 3.0).unwrap();
            let nodes: Vec<usize> = (0..=n).collect();
            let (mut u, mut v, mut s) = (vec![0.0; n + 1], vec![0.0; n + 1], vec![0.0; n + 1]);
            f.snapshot_into(&q, &qd, (0.25, -0.5), &nodes, &mut u, &mut v, &mut s);
            let direct = |x: &[f64], i: usize| -> f64 {
                (0..=n)
                    .map(|j| {
                        let r = (j * (n - i)) % (2 * n);
                        scale[j] * x[j] * (std::f64::consts::PI * r as f64 / n as f64).cos()
                    })
                    .sum()
            };
            let mag: f64 = (0..=n).map(|j| scale[j] * (q[j].abs() + qd[j].abs())).sum();
            // rounding of two transforms of P points: a few eps log2(P) of the sum's magnitude
            let tol = 64.0 * f64::EPSILON * mag;
            for i in 0..=n {
                assert!((u[i] + 0.25 - direct(&q, i)).abs() < tol, "n {n} node {i}");
                assert!((v[i] - 0.5 - direct(&qd, i)).abs() < tol, "n {n} node {i}");
                let ds = match i {
                    0 => 3.0 * (direct(&q, 1) - direct(&q, 0)),
                    i if i == n => 3.0 * (direct(&q, n) - direct(&q, n - 1)),
                    i => 1.5 * (direct(&q, i + 1) - direct(&q, i - 1)),
                };
                assert!((s[i] - ds).abs() < 6.0 * tol, "n {n} node {i}");
            }
        }
    }
}

#[cfg(test)]
mod accuracy {
    use super::*;

    /// Neumaier-compensated sum.
    fn sum(xs: impl Iterator<Item = f64>) -> f64 {
        let (mut s, mut c) = (0.0f64, 0.0f64);
        for x in xs {
            let t = s + x;
            c += if s.abs() >= x.abs() {
                (s - t) + x
            } else {
                (x - t) + s
            };
            s = t;
        }
        s + c
    }

    /// The main job's chain (3148 elements) with a decaying modal spectrum: the snapshot
    /// stress against a compensated sum of the exact per-mode form
    /// `(E/h) sum c_j sin(theta_j) sin(theta_j m)`, beside the rows' way (per-mode stress
    /// functionals, sixteen-lane dot). Both are rounding-level: the bound is 1e-12 of the
    /// largest stress (measured 8e-14 and 4e-14).
    #[test]
    fn snapshot_stress_is_exact_to_rounding_on_a_fine_chain() {
        let n = 3148usize;
        let e_h = 2.06e11 / 0.0407;
        let scale = vec![1.0; n + 1];
        let mut x = 0.37f64;
        let q: Vec<f64> = (0..=n)
            .map(|j| {
                x = (x * 3.9 + 0.1).fract();
                (x - 0.5) * 0.08 / ((j + 1) as f64).powf(1.5)
            })
            .collect();
        let qd = vec![0.0; n + 1];
        let mut f = DctField::new(n, scale, e_h).unwrap();
        let nodes: Vec<usize> = (1..n).step_by(7).collect();
        let k = nodes.len();
        let (mut u, mut v, mut s) = (vec![0.0; k], vec![0.0; k], vec![0.0; k]);
        f.snapshot_into(&q, &qd, (0.0, 0.0), &nodes, &mut u, &mut v, &mut s);
        let pi = std::f64::consts::PI;
        let table: Vec<f64> = (0..2 * n)
            .map(|r| (pi * r as f64 / n as f64).cos())
            .collect();
        let (mut worst_dct, mut worst_rows, mut smax) = (0.0f64, 0.0f64, 0.0f64);
        for (idx, &i) in nodes.iter().enumerate() {
            let m = n - i;
            let exact = e_h
                * sum((1..n).map(|j| {
                    let th = pi * j as f64 / n as f64;
                    q[j] * th.sin() * (pi * ((j * m) % (2 * n)) as f64 / n as f64).sin()
                }));
            // the rows' way: per mode 0.5 E/h (phi(i+1) - phi(i) + phi(i) - phi(i-1)) terms
            let row = |j: usize| {
                let t = |ii: usize| table[(j * (n - ii)) % (2 * n)];
                (-0.5 * e_h) * t(i - 1)
                    + (0.5 * e_h) * t(i)
                    + (-0.5 * e_h) * t(i)
                    + (0.5 * e_h) * t(i + 1)
            };
            let mut acc = [0.0f64; 16];
            for j in 1..=n {
                acc[j % 16] += row(j) * q[j];
            }
            let rows: f64 = acc.iter().sum();
            worst_dct = worst_dct.max((s[idx] - exact).abs());
            worst_rows = worst_rows.max((rows - exact).abs());
            smax = smax.max(exact.abs());
        }
        println!("snapshot stress error {worst_dct:e}, rows {worst_rows:e}, of {smax:e} Pa");
        assert!(worst_dct < 1e-12 * smax, "{worst_dct} of {smax}");
        assert!(worst_rows < 1e-12 * smax, "{worst_rows} of {smax}");
    }
}
