//! Evaluation of a truncated Fourier series (Eq. 23a):
//! `F_N(t) = a0 + sum_{n=1}^{N} (a_n cos(n w t) + b_n sin(n w t))`,
//! with amplitude `A_n = sqrt(a_n^2 + b_n^2)` and phase `phi_n = atan2(b_n, a_n)`, so that
//! each term is `A_n cos(n w t - phi_n)`.

use super::series::FourierSeries;

impl FourierSeries {
    /// Number of harmonics `N` (not counting `a0`).
    pub fn harmonics(&self) -> usize {
        self.a.len().min(self.b.len())
    }

    /// Period `T = 2 pi / w` in seconds.
    pub fn period_s(&self) -> f64 {
        std::f64::consts::TAU / self.omega_rad_s
    }

    /// Amplitude `A_n` in newtons of harmonic `n >= 1` (0 beyond the series).
    pub fn amplitude_n(&self, n: usize) -> f64 {
        self.coefficient(n).map_or(0.0, |(a, b)| a.hypot(b))
    }

    /// Phase `phi_n = atan2(b_n, a_n)` in radians of harmonic `n >= 1` (0 beyond the series).
    pub fn phase_rad(&self, n: usize) -> f64 {
        self.coefficient(n).map_or(0.0, |(a, b)| b.atan2(a))
    }

    /// `(a_n, b_n)` for `1 <= n <= N`.
    pub fn coefficient(&self, n: usize) -> Option<(f64, f64)> {
        let k = n.checked_sub(1)?;
        Some((*self.a.get(k)?, *self.b.get(k)?))
    }

    /// The first `harmonics` terms (all of them if the series is shorter).
    pub fn truncated(&self, harmonics: usize) -> FourierSeries {
        let n = harmonics.min(self.harmonics());
        FourierSeries {
            omega_rad_s: self.omega_rad_s,
            a0: self.a0,
            a: self.a[..n].to_vec(),
            b: self.b[..n].to_vec(),
        }
    }

    /// `F_N(t)` in newtons. `cos/sin(n w t)` come from rotating `e^{i w t}` (one `sin_cos`
    /// per call, no allocation); the phase `w t` is first reduced to one period.
    pub fn eval(&self, t_s: f64) -> f64 {
        let period = self.period_s();
        let theta = self.omega_rad_s * t_s.rem_euclid(period);
        let (s1, c1) = theta.sin_cos();
        let (mut c, mut s) = (c1, s1);
        let mut sum = self.a0;
        for (&an, &bn) in self.a.iter().zip(&self.b) {
            sum += an * c + bn * s;
            let c_next = c * c1 - s * s1;
            s = s * c1 + c * s1;
            c = c_next;
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eval_amplitude_phase() {
        let s = FourierSeries {
            omega_rad_s: 2.0,
            a0: 1.0,
            a: vec![3.0, 0.0],
            b: vec![4.0, -2.0],
        };
        assert_eq!(s.harmonics(), 2);
        assert!((s.amplitude_n(1) - 5.0).abs() < 1e-15);
        assert!((s.phase_rad(2) + std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(s.amplitude_n(3), 0.0);
        let t: f64 = 0.3;
        let want = 1.0 + 3.0 * (2.0 * t).cos() + 4.0 * (2.0 * t).sin() - 2.0 * (4.0 * t).sin();
        assert!((s.eval(t) - want).abs() < 1e-14);
        assert!((s.eval(t + s.period_s()) - want).abs() < 1e-13);
        assert_eq!(s.truncated(1).harmonics(), 1);
    }
}
