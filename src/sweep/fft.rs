//! Radix-2 complex FFT with precomputed twiddles and bit-reversal table, used to synthesise a
//! periodic response from its harmonics on an equally spaced time grid.
//!
//! Computes the unnormalised inverse transform `z_j = sum_{m=0}^{S-1} Z_m e^{+2 pi i m j / S}`
//! in place (iterative decimation in time). Two real series `y1(t) = mean1 + sum_n Re(G1_n
//! e^{i n w t})` and `y2` are synthesised together from the Hermitian packing
//! `Z_0 = mean1 + i mean2`, `Z_n = (G1_n + i G2_n) / 2`, `Z_{S-n} = (conj G1_n + i conj G2_n) / 2`
//! (`1 <= n < S/2`): then `y1(t_j) = Re z_j`, `y2(t_j) = Im z_j` at `t_j = j T / S`.
//! The transform allocates nothing; the order of operations is fixed, so results are
//! bit-identical from run to run and thread to thread.

use nalgebra::Complex;

type C64 = Complex<f64>;

/// A precomputed transform of one power-of-two size.
#[derive(Debug, Clone)]
pub struct Fft {
    size: usize,
    /// Per stage of half-width `h = 1, 2, 4, ..., S/2`, the twiddles `e^{+2 pi i k / (2 h)}`,
    /// `k = 0..h`, stored one stage after the other (`S - 1` values, read contiguously).
    twiddles: Vec<C64>,
    /// Bit-reversed index of each position.
    reversed: Vec<u32>,
}

impl Fft {
    /// A transform of `size` points; `None` unless `size` is a power of two in `2..=2^30`.
    pub fn new(size: usize) -> Option<Self> {
        if !size.is_power_of_two() || !(2..=1 << 30).contains(&size) {
            return None;
        }
        let bits = size.trailing_zeros();
        let mut twiddles = Vec::with_capacity(size - 1);
        let mut half = 1;
        while half < size {
            let stride = size / (2 * half);
            // the same angles as one table of S points, so every stage rounds alike
            twiddles.extend((0..half).map(|k| {
                C64::from_polar(
                    1.0,
                    std::f64::consts::TAU * (k * stride) as f64 / size as f64,
                )
            }));
            half *= 2;
        }
        let reversed = (0..size as u32)
            .map(|i| i.reverse_bits() >> (32 - bits))
            .collect();
        Some(Self {
            size,
            twiddles,
            reversed,
        })
    }

    /// Number of points `S`.
    pub fn size(&self) -> usize {
        self.size
    }

    /// In-place unnormalised inverse DFT of `data` (length `S`; other lengths are left alone).
    pub fn inverse_in_place(&self, data: &mut [C64]) {
        if data.len() != self.size {
            return;
        }
        for (i, &r) in self.reversed.iter().enumerate() {
            let r = r as usize;
            if i < r {
                data.swap(i, r);
            }
        }
        let mut half = 1;
        while half < self.size {
            let tw = &self.twiddles[half - 1..2 * half - 1];
            for block in data.chunks_exact_mut(2 * half) {
                let (lo, hi) = block.split_at_mut(half);
                for ((a, b), w) in lo.iter_mut().zip(hi.iter_mut()).zip(tw) {
                    let t = *b * *w;
                    *b = *a - t;
                    *a += t;
                }
            }
            half *= 2;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against the direct O(S^2) sum: both are exact up to rounding, which grows like
    /// `log2(S) eps` for the FFT and `S eps` for the direct sum, times the data's l1 norm.
    #[test]
    fn matches_direct_sum() {
        let s = 64;
        let fft = Fft::new(s).unwrap();
        let data: Vec<C64> = (0..s)
            .map(|k| C64::new((k as f64 * 0.37).sin(), (k as f64 * 1.3).cos() - 0.2))
            .collect();
        let mut out = data.clone();
        fft.inverse_in_place(&mut out);
        let l1: f64 = data.iter().map(|z| z.norm()).sum();
        for (j, o) in out.iter().enumerate() {
            let direct: C64 = data
                .iter()
                .enumerate()
                .map(|(m, z)| {
                    z * C64::from_polar(1.0, std::f64::consts::TAU * (m * j) as f64 / s as f64)
                })
                .sum();
            assert!((o - direct).norm() < 4.0 * s as f64 * f64::EPSILON * l1);
        }
        assert!(Fft::new(48).is_none());
    }
}
