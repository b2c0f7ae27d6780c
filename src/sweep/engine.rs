//! The length-map engine: periodic steady state of the free-free rod by the closed-form
//! hysteretic transfer function (docs/physics.md §4), `O(harmonics)` per length.
//!
//! With the complex modulus `E* = E (1 + 2 i zeta)` and `kappa = w sqrt(rho / E*)`
//! (`Im kappa < 0`), harmonic `n` has wavenumber `k_n = n kappa` and, relative to the rigid-body
//! motion (paper Eqs. 19-25 summed over all modes, errata applied):
//!
//! - stress `sigma_n(x) = c_n sin(k_n x) / (S sin(k_n l)) = g_n (a_x^n - b_x^n)` with
//!   `g_n = c_n / (S (1 - q^n))`, `q = e^{-2 i kappa l}`, `a_x = e^{i kappa (x - l)}`,
//!   `b_x = e^{-i kappa (x + l)}` (all of modulus <= 1, so nothing overflows);
//! - bottom displacement `u_n(l) = -i c_n (1 + q^n) / (E* S n kappa (1 - q^n)) + c_n / (m (n w)^2)`.
//!
//! The powers `a_x^n`, `b_x^n`, `q^n` are built by repeated multiplication (relative rounding
//! `<= n eps`, `2e-13` at `n = 2000`), so no trigonometry is evaluated per harmonic. A constant
//! modal damping ratio `zeta` and the hysteretic modulus give every mode the same loss at its
//! own resonance; at the paper's four lengths the peak-to-peak stress agrees with the
//! constant-zeta mode-acceleration sum to about 1e-4 (test `map_agrees_with_mode_acceleration`).
//!
//! Each response is synthesised on `S` equally spaced times over one period with the FFT of
//! [`super::fft`] (two real series per transform), and its extremes are the exact extrema of
//! the series: the roots of its derivative found by safeguarded Newton iteration from every
//! sample that a curvature bound admits ([`super::extremum`], issue 17 item 3).

use nalgebra::Complex;

use super::extremum::exact_extremes;
use super::fft::Fft;
use super::SweepError;
use crate::excitation::FourierSeries;
use crate::model::Section;

type C64 = Complex<f64>;

/// Settings of the length map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapSettings {
    /// Number of harmonics `N` of the force series.
    pub harmonics: usize,
    /// Response depth as a fraction of the length (default 0.3: off the stress node of the
    /// even modes at `l / 2`).
    pub depth_fraction: f64,
    /// Depths `x_j = j l / P`, `j = 1..=P`, over which the string maximum is taken.
    pub string_points: usize,
    /// Samples per period `S` (a power of two > `2 N`); `None` = the smallest such.
    pub samples_per_period: Option<usize>,
}

impl MapSettings {
    /// Defaults for `harmonics`: depth fraction 0.3, 16 string points, automatic samples.
    pub fn with_harmonics(harmonics: usize) -> Self {
        Self {
            harmonics,
            depth_fraction: 0.3,
            string_points: 16,
            samples_per_period: None,
        }
    }
}

/// Steady-state response at one length and impact frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LengthResponse {
    /// Rod length in metres.
    pub length_m: f64,
    /// Impact frequency `f0` in hertz.
    pub f0_hz: f64,
    /// Depth of the probe in metres (`depth_fraction * length`).
    pub depth_m: f64,
    /// Largest `|sigma|` over one period at the probe, in pascals.
    pub peak_stress_pa: f64,
    /// `max sigma - min sigma` over one period at the probe, in pascals.
    pub ptp_stress_pa: f64,
    /// Largest `|sigma|` over one period and over the string points, in pascals.
    pub string_peak_stress_pa: f64,
    /// Largest peak-to-peak stress over the string points, in pascals.
    pub string_ptp_stress_pa: f64,
    /// Depth in metres of the string point with the largest peak-to-peak stress.
    pub string_ptp_depth_m: f64,
    /// Peak-to-peak displacement of the bottom end relative to the rigid-body motion, in metres.
    pub bottom_ptp_displacement_m: f64,
}

impl LengthResponse {
    /// The response with the probe's stress extremes `(lo, hi)` and the bottom displacement's
    /// `(ulo, uhi)`; the string maximum starts at zero (see [`LengthResponse::take_point`]).
    pub(crate) fn at_probe(
        length_m: f64,
        f0_hz: f64,
        depth_m: f64,
        (lo, hi): (f64, f64),
        (ulo, uhi): (f64, f64),
    ) -> Self {
        Self {
            length_m,
            f0_hz,
            depth_m,
            peak_stress_pa: hi.max(-lo),
            ptp_stress_pa: hi - lo,
            string_peak_stress_pa: 0.0,
            string_ptp_stress_pa: 0.0,
            string_ptp_depth_m: 0.0,
            bottom_ptp_displacement_m: uhi - ulo,
        }
    }

    /// Folds the stress extremes `(lo, hi)` at string point `x_m` into the string maximum.
    pub(crate) fn take_point(&mut self, x_m: f64, (lo, hi): (f64, f64)) {
        self.string_peak_stress_pa = self.string_peak_stress_pa.max(hi.max(-lo));
        if hi - lo > self.string_ptp_stress_pa {
            self.string_ptp_stress_pa = hi - lo;
            self.string_ptp_depth_m = x_m;
        }
    }
}

/// Scratch space of one worker (reused across lengths; contents never affect results).
#[derive(Debug, Clone)]
pub struct Workspace {
    g: Vec<C64>,
    bottom: Vec<C64>,
    z: Vec<C64>,
    p1: Vec<C64>,
    p2: Vec<C64>,
}

/// Precomputed hysteretic steady state for one rod material, force series and damping.
#[derive(Debug, Clone)]
pub struct HystereticMap {
    area_m2: f64,
    density_kg_m3: f64,
    e_star: C64,
    /// `kappa = w sqrt(rho / E*)`, 1/m.
    kappa: C64,
    omega_rad_s: f64,
    a0_n: f64,
    c: Vec<C64>,
    depth_fraction: f64,
    string_points: usize,
    fft: Fft,
}

impl HystereticMap {
    /// Builds the map for the material of `section` (its length is ignored), the force series,
    /// the constant damping ratio `zeta > 0` and the settings.
    pub fn new(
        section: &Section,
        series: &FourierSeries,
        zeta: f64,
        settings: &MapSettings,
    ) -> Result<Self, SweepError> {
        let n = settings.harmonics;
        let available = series.harmonics();
        if n == 0 || n > available {
            return Err(SweepError::invalid(
                "harmonics",
                n,
                format!("an integer in 1..={available} (the series length)"),
            ));
        }
        if !(zeta.is_finite() && zeta > 0.0 && zeta < 1.0) {
            return Err(SweepError::invalid(
                "damping ratio",
                zeta,
                "0 < zeta < 1 (the closed form needs damping: an undamped resonance has no steady state)",
            ));
        }
        let f = settings.depth_fraction;
        if !(f.is_finite() && (0.0..=1.0).contains(&f)) {
            return Err(SweepError::invalid(
                "depth_fraction",
                f,
                "a number in [0, 1]",
            ));
        }
        if !(1..=10_000).contains(&settings.string_points) {
            return Err(SweepError::invalid(
                "string_points",
                settings.string_points,
                "an integer in 1..=10000",
            ));
        }
        let min_samples = (2 * n + 1).next_power_of_two();
        let samples = settings.samples_per_period.unwrap_or(min_samples);
        let fft = Fft::new(samples)
            .filter(|_| samples >= min_samples && samples <= 1 << 24)
            .ok_or_else(|| {
                SweepError::invalid(
                    "samples_per_period",
                    samples,
                    format!("a power of two in {min_samples}..=16777216 (> 2 x harmonics)"),
                )
            })?;
        for (what, v) in [
            ("area_m2", section.area_m2),
            ("density_kg_m3", section.density_kg_m3),
            ("youngs_modulus_pa", section.youngs_modulus_pa),
            ("omega_rad_s", series.omega_rad_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SweepError::invalid(what, v, "a finite number > 0"));
            }
        }
        let e = section.youngs_modulus_pa;
        let e_star = C64::new(e, 2.0 * zeta * e);
        let kappa = (C64::new(section.density_kg_m3, 0.0) / e_star).sqrt() * series.omega_rad_s;
        let c = (0..n)
            .map(|k| C64::new(series.a[k], -series.b[k]))
            .collect();
        Ok(Self {
            area_m2: section.area_m2,
            density_kg_m3: section.density_kg_m3,
            e_star,
            kappa,
            omega_rad_s: series.omega_rad_s,
            a0_n: series.a0,
            c,
            depth_fraction: f,
            string_points: settings.string_points,
            fft,
        })
    }

    /// Samples per period `S`.
    pub fn samples_per_period(&self) -> usize {
        self.fft.size()
    }

    /// Impact frequency `f0 = w / (2 pi)` in hertz.
    pub fn f0_hz(&self) -> f64 {
        self.omega_rad_s / std::f64::consts::TAU
    }

    /// Fresh scratch space for [`HystereticMap::evaluate`].
    pub fn workspace(&self) -> Workspace {
        Workspace {
            g: vec![C64::new(0.0, 0.0); self.c.len()],
            bottom: vec![C64::new(0.0, 0.0); self.c.len()],
            z: vec![C64::new(0.0, 0.0); self.fft.size()],
            p1: vec![C64::new(0.0, 0.0); self.c.len()],
            p2: vec![C64::new(0.0, 0.0); self.c.len()],
        }
    }

    fn check_length(&self, length_m: f64) -> Result<(), SweepError> {
        if length_m.is_finite() && length_m > 0.0 {
            Ok(())
        } else {
            Err(SweepError::invalid(
                "length_m",
                length_m,
                "a finite length > 0 (m)",
            ))
        }
    }

    /// Fills `g_n` and the bottom-displacement phasors for `length_m`.
    fn prepare(&self, length_m: f64, ws: &mut Workspace) {
        let one = C64::new(1.0, 0.0);
        let i1 = C64::new(0.0, 1.0);
        let q = (C64::new(0.0, -2.0) * self.kappa * length_m).exp();
        let mass = self.density_kg_m3 * self.area_m2 * length_m;
        let disp = -i1 / (self.e_star * self.area_m2 * self.kappa);
        let mut qn = one;
        for (n, ((g, u), &cn)) in ws.g.iter_mut().zip(&mut ws.bottom).zip(&self.c).enumerate() {
            qn *= q;
            let big_w = (n + 1) as f64 * self.omega_rad_s;
            let inv_d = one / (one - qn);
            *g = cn * inv_d / self.area_m2;
            *u = disp * cn * (one + qn) * inv_d / (n + 1) as f64 + cn / (mass * big_w * big_w);
        }
    }

    /// Stress phasor recurrence at depth `x_m`: `(a_x, b_x)`.
    fn depth_factors(&self, length_m: f64, x_m: f64) -> (C64, C64) {
        let i1 = C64::new(0.0, 1.0);
        (
            (i1 * self.kappa * (x_m - length_m)).exp(),
            (-i1 * self.kappa * (x_m + length_m)).exp(),
        )
    }

    /// Writes the Hermitian packing of two real series into `z` and transforms it.
    fn synthesise(
        &self,
        z: &mut [C64],
        first: (f64, &mut dyn FnMut(usize) -> C64),
        second: (f64, &mut dyn FnMut(usize) -> C64),
        harmonics: usize,
    ) {
        let s = z.len();
        z.fill(C64::new(0.0, 0.0));
        z[0] = C64::new(first.0, second.0);
        let (f1, f2) = (first.1, second.1);
        for n in 1..=harmonics {
            let g1 = f1(n);
            let g2 = f2(n);
            z[n] = C64::new(0.5 * (g1.re - g2.im), 0.5 * (g1.im + g2.re));
            z[s - n] = C64::new(0.5 * (g1.re + g2.im), 0.5 * (g2.re - g1.im));
        }
        self.fft.inverse_in_place(z);
    }

    /// Stress in pascals at depth `x_m` of a rod of `length_m`, at `t_j = j T / S`, into `out`
    /// (length `S`). For checks against [`crate::analytic::SteadyState`].
    pub fn stress_period_into(
        &self,
        length_m: f64,
        x_m: f64,
        ws: &mut Workspace,
        out: &mut [f64],
    ) -> Result<(), SweepError> {
        self.check_length(length_m)?;
        if !(x_m.is_finite() && (0.0..=length_m).contains(&x_m)) {
            return Err(SweepError::invalid(
                "depth",
                x_m,
                format!("within [0, {length_m}] m"),
            ));
        }
        if out.len() != self.fft.size() {
            return Err(SweepError::invalid(
                "output samples",
                out.len(),
                format!("exactly {} (samples per period)", self.fft.size()),
            ));
        }
        self.prepare(length_m, ws);
        let (a, b) = self.depth_factors(length_m, x_m);
        let mean = self.a0_n * x_m / (self.area_m2 * length_m);
        let (mut an, mut bn) = (C64::new(1.0, 0.0), C64::new(1.0, 0.0));
        let g = &ws.g;
        let mut stress = |n: usize| {
            an *= a;
            bn *= b;
            g[n - 1] * (an - bn)
        };
        let mut zero = |_n: usize| C64::new(0.0, 0.0);
        self.synthesise(
            &mut ws.z,
            (mean, &mut stress),
            (0.0, &mut zero),
            self.c.len(),
        );
        for (o, zj) in out.iter_mut().zip(&ws.z) {
            *o = zj.re;
        }
        Ok(())
    }

    /// The steady-state response at one length. Every extreme is the exact extremum of the
    /// series ([`super::extremum::exact_extremes`]), not a sampled one.
    pub fn evaluate(
        &self,
        length_m: f64,
        ws: &mut Workspace,
    ) -> Result<LengthResponse, SweepError> {
        self.check_length(length_m)?;
        self.prepare(length_m, ws);
        let harmonics = self.c.len();
        let depth_m = self.depth_fraction * length_m;
        let stress_mean = |x: f64| self.a0_n * x / (self.area_m2 * length_m);
        let bottom_mean = self.a0_n * length_m / (3.0 * self.e_star.re * self.area_m2);
        let Workspace {
            g,
            bottom,
            z,
            p1,
            p2,
        } = ws;
        // stress phasors g_n (a_x^n - b_x^n) at depth x into `p`
        let fill = |p: &mut [C64], x: f64| {
            let (a, b) = self.depth_factors(length_m, x);
            let (mut an, mut bn) = (C64::new(1.0, 0.0), C64::new(1.0, 0.0));
            for (pn, gn) in p.iter_mut().zip(g.iter()) {
                an *= a;
                bn *= b;
                *pn = gn * (an - bn);
            }
        };

        // probe stress and bottom displacement together
        fill(p1, depth_m);
        let m1 = stress_mean(depth_m);
        self.synthesise(
            z,
            (m1, &mut |n| p1[n - 1]),
            (bottom_mean, &mut |n| bottom[n - 1]),
            harmonics,
        );
        let s = z.len();
        let mut out = LengthResponse::at_probe(
            length_m,
            self.f0_hz(),
            depth_m,
            exact_extremes(m1, p1, s, |j| z[j].re),
            exact_extremes(bottom_mean, bottom, s, |j| z[j].im),
        );

        // string points two at a time
        let p = self.string_points;
        let x_of = |j: usize| j as f64 * length_m / p as f64;
        let mut j = 1;
        while j <= p {
            let x1 = x_of(j);
            let x2 = if j < p { Some(x_of(j + 1)) } else { None };
            fill(p1, x1);
            match x2 {
                Some(x) => fill(p2, x),
                None => p2.fill(C64::new(0.0, 0.0)),
            }
            let (m1, m2) = (stress_mean(x1), x2.map_or(0.0, stress_mean));
            self.synthesise(
                z,
                (m1, &mut |n| p1[n - 1]),
                (m2, &mut |n| p2[n - 1]),
                harmonics,
            );
            out.take_point(x1, exact_extremes(m1, p1, s, |j| z[j].re));
            if let Some(x2) = x2 {
                out.take_point(x2, exact_extremes(m2, p2, s, |j| z[j].im));
            }
            j += 2;
        }
        Ok(out)
    }
}
