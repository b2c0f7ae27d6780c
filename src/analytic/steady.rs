//! Periodic steady state of the free-free rod under a Fourier-series end force
//! (paper Eqs. 19-21, 24-25, with the errata of `docs/physics.md` §4).
//!
//! With `F(t) = a0 + sum_n Re(c_n e^{i n w t})`, `c_n = a_n - i b_n`, each harmonic `W = n w`
//! gives, relative to the rigid-body motion,
//!
//! `u_n(x) = c_n sum_{i>=1} X_i(x) X_i(l) H_i(W)`, `H_i(W) = 1 / (w_i^2 - W^2 + 2 i zeta_i w_i W)`
//!
//! and `sigma_n = E du_n/dx`. The complex `H_i` carries the erratum-corrected phase
//! `atan2(2 zeta_i w_i n w, w_i^2 - (n w)^2)` of Eq. 25 automatically.
//!
//! Three ways to sum it ([`SteadyMethod`]):
//!
//! - **Truncated** (Eq. 25 as printed, errata applied): modes `1..=M`, harmonics `1..=N`. The
//!   mean force `a0` is summed over the *same* modes `1..=M` of the static modal sum
//!   `a0 sum_i X_i(x) X_i(l) / w_i^2` (mode 0 left out). This is what the paper's truncation
//!   computes, so the difference from the other forms is the paper's truncation error alone.
//!   The `a0` term is constant in time: it shifts the mean, never the peak-to-peak.
//! - **Mode acceleration** (convergent default): `H_i = s(W) / w_i^2 + R_i(W)` with
//!   `s = 1 / (1 + i beta W)` (`beta` = Rayleigh stiffness coefficient, else 0). The first part,
//!   summed over *all* modes, is `s` times the quasi-static inertia-relieved response
//!   `w(x) = x^2 / (2 E S l) - l / (6 E S)`, `sigma = x / (S l)` per newton; only
//!   `R_i = (W^2 + i (beta w_i^2 - 2 zeta_i w_i) W) / (w_i^2 (1 + i beta W) D_i)` is summed over
//!   modes `1..=M`. `R_i ~ W^2 / w_i^4`, so stress terms fall as `1/i^3` (plus a damping part
//!   `~ 2 zeta W / (w_i i^2)`); see [`mode_acceleration_modes`] for the tail bound.
//!   The mean `a0` gives exactly the quasi-static inertia relief.
//! - **Hysteretic** closed form: complex modulus `E* = E (1 + 2 i zeta)`,
//!   `k = W sqrt(rho / E*)` (`Im k < 0`), `sigma_n(x) = c_n sin(k x) / (S sin(k l))` (this is the
//!   total stress `E* u_x`, which balances the end force exactly), and
//!   `u_n(x) = -c_n cos(k x) / (E* S k sin(k l)) + c_n / (m W^2)`. The last term removes the
//!   rigid-body part: a free rod under a harmonic force also oscillates as a whole, with
//!   length-mean displacement `-c_n / (m W^2)` (`m = rho S l`; from `m u_mean'' = F`), and that is
//!   the mode-0 component which the modal sums leave out. So for `n >= 1` there *is* a rigid
//!   part to remove, a bounded oscillation; only the `n = 0` rigid part is secular (`a0 t^2/2m`)
//!   and is replaced by the quasi-static relief. `u(l) - u(0)` is unaffected by it. Ratios of
//!   sines and cosines are evaluated in the form `e^{i k (x - l)} (1 -+ e^{-2 i k x}) /
//!   (1 - e^{-2 i k l})`, which cannot overflow for any length or damping.
//!
//! Evaluation: per-(harmonic, mode) complex factors `c_n K_i(W_n)` are computed once in
//! [`SteadyState::new`]; [`SteadyState::phasors`] folds them with the mode shapes at one depth
//! into one phasor per harmonic (`O(N M)`), and [`Phasors::period`] sums the phasors at equally
//! spaced times with a table of roots of unity (`O(N)` per sample, no trigonometry).

use nalgebra::Complex;

use super::{AnalyticError, FreeFreeRod, ModalDamping};
use crate::excitation::FourierSeries;
use crate::model::Section;

type C64 = Complex<f64>;

/// How the steady-state modal series is summed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SteadyMethod {
    /// Plain modal sum of Eq. 25 over modes `1..=modes` and harmonics `1..=harmonics`
    /// (the paper uses 50 modes, 1000 harmonics).
    Truncated {
        /// Number of elastic modes `M`.
        modes: usize,
        /// Number of harmonics `N`.
        harmonics: usize,
    },
    /// Mode-acceleration form: quasi-static part in closed form, dynamic remainder over
    /// modes `1..=modes`. Use [`mode_acceleration_modes`] to pick `modes` for a tolerance.
    ModeAcceleration {
        /// Number of elastic modes `M` in the dynamic remainder.
        modes: usize,
        /// Number of harmonics `N`.
        harmonics: usize,
    },
    /// Closed-form transfer function with the hysteretic modulus `E (1 + 2 i zeta)`; needs
    /// [`ModalDamping::Constant`].
    Hysteretic {
        /// Number of harmonics `N`.
        harmonics: usize,
    },
}

impl SteadyMethod {
    fn harmonics(&self) -> usize {
        match *self {
            Self::Truncated { harmonics, .. }
            | Self::ModeAcceleration { harmonics, .. }
            | Self::Hysteretic { harmonics } => harmonics,
        }
    }
    fn modes(&self) -> usize {
        match *self {
            Self::Truncated { modes, .. } | Self::ModeAcceleration { modes, .. } => modes,
            Self::Hysteretic { .. } => 0,
        }
    }
}

/// Which response quantity to evaluate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Response {
    /// Axial stress `sigma = E u_x` at depth `x_m` (metres from the top), in pascals.
    StressPa {
        /// Depth in metres.
        x_m: f64,
    },
    /// Displacement relative to the rigid-body motion at depth `x_m`, in metres.
    DisplacementM {
        /// Depth in metres.
        x_m: f64,
    },
    /// Elongation `u(l) - u(0)` in metres (independent of the rigid motion).
    ElongationM,
}

/// A periodic response as its mean and one complex phasor per harmonic:
/// `y(t) = mean + sum_{n>=1} Re(harmonics[n-1] e^{i n w t})`.
#[derive(Debug, Clone, PartialEq)]
pub struct Phasors {
    /// Fundamental angular frequency `w` in rad/s.
    pub omega_rad_s: f64,
    /// Mean value (the response to `a0`).
    pub mean: f64,
    /// Phasor of harmonic `n` at index `n - 1`.
    pub harmonics: Vec<C64>,
}

impl Phasors {
    /// Value at time `t_s` (seconds).
    pub fn at(&self, t_s: f64) -> f64 {
        let step = C64::from_polar(1.0, self.omega_rad_s * t_s);
        let mut rot = step;
        let mut sum = self.mean;
        for (n, h) in self.harmonics.iter().enumerate() {
            // re-anchor the rotation every 64 harmonics to stop rounding drift
            if n % 64 == 63 {
                rot = C64::from_polar(1.0, (n + 1) as f64 * self.omega_rad_s * t_s);
            }
            sum += (h * rot).re;
            rot *= step;
        }
        sum
    }

    /// Values at the `samples` equally spaced times `t_j = j T / samples`, `j = 0..samples`,
    /// over one period `T = 2 pi / w`.
    pub fn period(&self, samples: usize) -> Vec<f64> {
        let mut out = vec![0.0; samples];
        self.period_into(&mut out);
        out
    }

    /// As [`Phasors::period`], writing into `out` (its length is the number of samples).
    pub fn period_into(&self, out: &mut [f64]) {
        let s = out.len();
        if s == 0 {
            return;
        }
        let roots: Vec<C64> = (0..s)
            .map(|j| C64::from_polar(1.0, std::f64::consts::TAU * j as f64 / s as f64))
            .collect();
        for (j, o) in out.iter_mut().enumerate() {
            let mut sum = self.mean;
            let mut idx = 0usize;
            for h in &self.harmonics {
                idx += j;
                if idx >= s {
                    idx %= s;
                }
                sum += h.re * roots[idx].re - h.im * roots[idx].im;
            }
            *o = sum;
        }
    }
}

/// Precomputed periodic steady state for one rod, force series, damping and method.
#[derive(Debug, Clone)]
pub struct SteadyState {
    rod: FreeFreeRod,
    method: SteadyMethod,
    omega_rad_s: f64,
    a0_n: f64,
    /// `c_n = a_n - i b_n`, n = 1..=N.
    c: Vec<C64>,
    /// Modal methods: `c_n K_i(W_n)`, row-major `[n-1][i-1]`, N x M.
    factors: Vec<C64>,
    /// Modal methods: coefficient of the closed-form quasi-static part per harmonic
    /// (`c_n s(W_n)` for mode acceleration, zero for the truncated sum).
    static_factor: Vec<C64>,
    /// Hysteretic: wavenumber `k_n` per harmonic, in 1/m.
    k: Vec<C64>,
    /// Hysteretic: complex modulus `E*` in pascals.
    e_star: C64,
}

impl SteadyState {
    /// Builds the steady state. `rod.length_m` is the whole string's length.
    pub fn new(
        rod: &Section,
        series: &FourierSeries,
        damping: &ModalDamping,
        method: SteadyMethod,
    ) -> Result<Self, AnalyticError> {
        let rod = FreeFreeRod::new(rod)?;
        let harmonics = method.harmonics();
        validate_series(series, harmonics)?;
        let modes = method.modes();
        if !matches!(method, SteadyMethod::Hysteretic { .. }) && modes == 0 {
            return Err(AnalyticError::InvalidCount {
                what: "modes",
                value: 0,
                allowed: ">= 1".into(),
            });
        }
        let omega = series.omega_rad_s;
        let c: Vec<C64> = (0..harmonics)
            .map(|k| C64::new(series.a[k], -series.b[k]))
            .collect();
        let mut out = Self {
            rod,
            method,
            omega_rad_s: omega,
            a0_n: series.a0,
            c,
            factors: Vec::new(),
            static_factor: Vec::new(),
            k: Vec::new(),
            e_star: C64::new(rod.section().youngs_modulus_pa, 0.0),
        };
        match method {
            SteadyMethod::Hysteretic { .. } => {
                if !matches!(damping, ModalDamping::Constant(_)) {
                    return Err(AnalyticError::HystereticNeedsConstantDamping {
                        given: damping.name(),
                    });
                }
                let zeta = damping.zeta(1, rod.omega_rad_s(1))?;
                let s = rod.section();
                out.e_star = C64::new(s.youngs_modulus_pa, 2.0 * zeta * s.youngs_modulus_pa);
                let slowness = (C64::new(s.density_kg_m3, 0.0) / out.e_star).sqrt();
                out.k = (1..=harmonics)
                    .map(|n| slowness * (n as f64 * omega))
                    .collect();
                for (n, k) in out.k.iter().enumerate() {
                    let q = (C64::new(0.0, -2.0) * k * rod.length_m()).exp();
                    if (C64::new(1.0, 0.0) - q).norm() == 0.0 {
                        return Err(AnalyticError::UndampedResonance {
                            mode: 0,
                            harmonic: n + 1,
                        });
                    }
                }
            }
            SteadyMethod::Truncated { .. } | SteadyMethod::ModeAcceleration { .. } => {
                let accel = matches!(method, SteadyMethod::ModeAcceleration { .. });
                let beta = if accel {
                    damping.stiffness_beta_s()
                } else {
                    0.0
                };
                let omegas: Vec<f64> = (1..=modes).map(|i| rod.omega_rad_s(i)).collect();
                let zetas: Vec<f64> = omegas
                    .iter()
                    .enumerate()
                    .map(|(k, &w)| damping.zeta(k + 1, w))
                    .collect::<Result<_, _>>()?;
                out.factors = Vec::with_capacity(harmonics * modes);
                out.static_factor = Vec::with_capacity(harmonics);
                for (n, &cn) in out.c.iter().enumerate() {
                    let big_w = (n + 1) as f64 * omega;
                    let s = C64::new(1.0, 0.0) / C64::new(1.0, beta * big_w);
                    out.static_factor
                        .push(if accel { cn * s } else { C64::new(0.0, 0.0) });
                    for (i, (&w, &z)) in omegas.iter().zip(&zetas).enumerate() {
                        let w2 = w * w;
                        let d = C64::new(w2 - big_w * big_w, 2.0 * z * w * big_w);
                        if d.norm() == 0.0 {
                            return Err(AnalyticError::UndampedResonance {
                                mode: i + 1,
                                harmonic: n + 1,
                            });
                        }
                        let k = if accel {
                            // R_i written without cancellation: numerator w^2 (1 + i beta W) - D
                            let num = C64::new(big_w * big_w, (beta * w2 - 2.0 * z * w) * big_w);
                            num * s / (d * w2)
                        } else {
                            C64::new(1.0, 0.0) / d
                        };
                        out.factors.push(cn * k);
                    }
                }
            }
        }
        Ok(out)
    }

    /// The method this state was built with.
    pub fn method(&self) -> SteadyMethod {
        self.method
    }

    /// Period `T = 2 pi / w` in seconds.
    pub fn period_s(&self) -> f64 {
        std::f64::consts::TAU / self.omega_rad_s
    }

    /// The response as a mean plus one phasor per harmonic (`O(N M)`; evaluate it many times).
    pub fn phasors(&self, response: Response) -> Result<Phasors, AnalyticError> {
        let rod = &self.rod;
        let l = rod.length_m();
        if let Response::StressPa { x_m } | Response::DisplacementM { x_m } = response {
            rod.check_depth(x_m)?;
        }
        // closed-form quasi-static weight per newton
        let qs = match response {
            Response::StressPa { x_m } => rod.quasi_static_stress_per_n(x_m),
            Response::DisplacementM { x_m } => rod.quasi_static_displacement_per_n(x_m),
            Response::ElongationM => l / (2.0 * rod.section().axial_stiffness_n()),
        };
        let harmonics = match self.method {
            SteadyMethod::Hysteretic { .. } => self.hysteretic_phasors(response),
            _ => {
                let m = self.method.modes();
                let weights: Vec<f64> = (1..=m)
                    .map(|i| match response {
                        Response::StressPa { x_m } => rod.stress_weight(i, x_m),
                        Response::DisplacementM { x_m } => rod.displacement_weight(i, x_m),
                        Response::ElongationM => {
                            rod.displacement_weight(i, l) - rod.displacement_weight(i, 0.0)
                        }
                    })
                    .collect();
                self.factors
                    .chunks_exact(m)
                    .zip(&self.static_factor)
                    .map(|(row, sf)| {
                        row.iter()
                            .zip(&weights)
                            .fold(sf * qs, |acc, (f, w)| acc + f * *w)
                    })
                    .collect()
            }
        };
        let mean = match self.method {
            SteadyMethod::Truncated { modes, .. } => {
                self.a0_n
                    * (1..=modes)
                        .map(|i| {
                            let w = match response {
                                Response::StressPa { x_m } => rod.stress_weight(i, x_m),
                                Response::DisplacementM { x_m } => rod.displacement_weight(i, x_m),
                                Response::ElongationM => {
                                    rod.displacement_weight(i, l) - rod.displacement_weight(i, 0.0)
                                }
                            };
                            w / rod.omega_rad_s(i).powi(2)
                        })
                        .sum::<f64>()
            }
            _ => self.a0_n * qs,
        };
        Ok(Phasors {
            omega_rad_s: self.omega_rad_s,
            mean,
            harmonics,
        })
    }

    fn hysteretic_phasors(&self, response: Response) -> Vec<C64> {
        let s = self.rod.section();
        let l = self.rod.length_m();
        let area = s.area_m2;
        let mass = s.mass_kg();
        let i1 = C64::new(0.0, 1.0);
        let one = C64::new(1.0, 0.0);
        self.k
            .iter()
            .zip(&self.c)
            .enumerate()
            .map(|(n, (&k, &cn))| {
                let big_w = (n + 1) as f64 * self.omega_rad_s;
                let denom = one - (-2.0 * i1 * k * l).exp();
                // sin(kx)/sin(kl) and cos(kx)/sin(kl) in overflow-free form
                let sin_ratio =
                    |x: f64| (i1 * k * (x - l)).exp() * (one - (-2.0 * i1 * k * x).exp()) / denom;
                let cos_ratio = |x: f64| {
                    i1 * (i1 * k * (x - l)).exp() * (one + (-2.0 * i1 * k * x).exp()) / denom
                };
                let disp_scale = -cn / (self.e_star * area * k);
                match response {
                    Response::StressPa { x_m } => cn * sin_ratio(x_m) / area,
                    Response::DisplacementM { x_m } => {
                        disp_scale * cos_ratio(x_m) + cn / (mass * big_w * big_w)
                    }
                    Response::ElongationM => disp_scale * (cos_ratio(l) - cos_ratio(0.0)),
                }
            })
            .collect()
    }

    /// Stress in pascals at depth `x_m` and time `t_s`.
    pub fn stress_pa(&self, x_m: f64, t_s: f64) -> Result<f64, AnalyticError> {
        Ok(self.phasors(Response::StressPa { x_m })?.at(t_s))
    }

    /// Stress in pascals at depth `x_m` at `samples` equally spaced times over one period.
    pub fn stress_period(&self, x_m: f64, samples: usize) -> Result<Vec<f64>, AnalyticError> {
        Ok(self.phasors(Response::StressPa { x_m })?.period(samples))
    }

    /// Displacement relative to the rigid-body motion, in metres, at depth `x_m` and time `t_s`.
    pub fn relative_displacement_m(&self, x_m: f64, t_s: f64) -> Result<f64, AnalyticError> {
        Ok(self.phasors(Response::DisplacementM { x_m })?.at(t_s))
    }

    /// Relative displacement in metres at depth `x_m` over one period (`samples` times).
    pub fn displacement_period(&self, x_m: f64, samples: usize) -> Result<Vec<f64>, AnalyticError> {
        Ok(self
            .phasors(Response::DisplacementM { x_m })?
            .period(samples))
    }
}

fn validate_series(series: &FourierSeries, harmonics: usize) -> Result<(), AnalyticError> {
    let available = series.a.len().min(series.b.len());
    if harmonics == 0 || harmonics > available {
        return Err(AnalyticError::InvalidCount {
            what: "harmonics",
            value: harmonics,
            allowed: format!("1..={available} (the series length)"),
        });
    }
    if !(series.omega_rad_s.is_finite() && series.omega_rad_s > 0.0) {
        return Err(AnalyticError::InvalidExcitation {
            what: "omega_rad_s",
            value: series.omega_rad_s,
            allowed: "finite and > 0",
        });
    }
    let bad = std::iter::once(series.a0)
        .chain(series.a[..harmonics].iter().copied())
        .chain(series.b[..harmonics].iter().copied())
        .find(|v| !v.is_finite());
    if let Some(value) = bad {
        return Err(AnalyticError::InvalidExcitation {
            what: "Fourier coefficient",
            value,
            allowed: "finite",
        });
    }
    Ok(())
}

/// Number of modes `M` for [`SteadyMethod::ModeAcceleration`] such that the neglected modal
/// tail of the stress, summed in amplitude over harmonics `1..=harmonics`, is at most
/// `stress_tol_pa` at every depth.
///
/// Bound (derived in the module doc's notation, `w_i = i w_1`, `Omega = n w`): for
/// `w_i^2 >= 2 Omega^2`, `|D_i| >= w_i^2 / 2`, `|E X_i' X_i(l)| <= 2 w_i^2 / (pi S i)` and
/// `|w_i^2 R_i| <= 2 (Omega^2 + g_i Omega) / w_i^2` with `g_i = |2 zeta_i w_i - beta w_i^2|`
/// (`= alpha` for Rayleigh, `2 zeta w_i` for constant zeta). With `sum_{i>M} i^-3 <= 1/(2 M^2)`
/// and `sum_{i>M} i^-2 <= 1/M`:
/// `tail <= sum_n (4 |c_n| / (pi S)) [(Omega^2 + alpha Omega) / (2 M^2 w_1^2) + 2 zeta_c Omega / (w_1 M)]`,
/// `zeta_c` = the constant ratio (largest listed one for `PerMode`, 0 for Rayleigh). `M` is also
/// at least `sqrt(2)` times the index of the mode resonant with the top harmonic.
pub fn mode_acceleration_modes(
    rod: &Section,
    series: &FourierSeries,
    damping: &ModalDamping,
    harmonics: usize,
    stress_tol_pa: f64,
) -> Result<usize, AnalyticError> {
    let rod = FreeFreeRod::new(rod)?;
    validate_series(series, harmonics)?;
    if !(stress_tol_pa.is_finite() && stress_tol_pa > 0.0) {
        return Err(AnalyticError::InvalidExcitation {
            what: "stress_tol_pa",
            value: stress_tol_pa,
            allowed: "finite and > 0",
        });
    }
    let (alpha, zeta_c) = match damping {
        ModalDamping::Constant(z) => (0.0, *z),
        ModalDamping::Rayleigh { alpha_per_s, .. } => (alpha_per_s.abs(), 0.0),
        ModalDamping::PerMode(v) => (0.0, v.iter().copied().fold(0.0, f64::max)),
    };
    let w1 = rod.omega_rad_s(1);
    let scale = 4.0 / (std::f64::consts::PI * rod.section().area_m2);
    let (mut quad, mut lin) = (0.0, 0.0);
    for n in 1..=harmonics {
        let amp = series.a[n - 1].hypot(series.b[n - 1]);
        let big_w = n as f64 * series.omega_rad_s;
        quad += scale * amp * (big_w * big_w + alpha * big_w) / (2.0 * w1 * w1);
        lin += scale * amp * 2.0 * zeta_c * big_w / w1;
    }
    // smallest M with quad / M^2 + lin / M <= tol
    let m_tol = (lin + (lin * lin + 4.0 * stress_tol_pa * quad).sqrt()) / (2.0 * stress_tol_pa);
    let m_min = std::f64::consts::SQRT_2 * harmonics as f64 * series.omega_rad_s / w1;
    let m = m_tol.max(m_min).ceil();
    if !(m.is_finite() && m < 1e8) {
        return Err(AnalyticError::InvalidCount {
            what: "mode-acceleration modes needed",
            value: usize::MAX,
            allowed: "< 1e8 (loosen the tolerance)".into(),
        });
    }
    Ok((m as usize).max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section(l: f64) -> Section {
        crate::reference::paper_section(l)
    }

    /// One slow harmonic (W = w_1 / 1000): every form is quasi-static to O((W/w_1)^2) = 1e-6.
    #[test]
    fn slow_harmonic_is_quasi_static() {
        let l = 50.0;
        let rod = FreeFreeRod::new(&section(l)).unwrap();
        let w = rod.omega_rad_s(1) / 1000.0;
        let series = FourierSeries {
            omega_rad_s: w,
            a0: 0.0,
            a: vec![1000.0],
            b: vec![0.0],
        };
        let damping = ModalDamping::Constant(0.001);
        for method in [
            SteadyMethod::ModeAcceleration {
                modes: 20,
                harmonics: 1,
            },
            SteadyMethod::Hysteretic { harmonics: 1 },
        ] {
            let st = SteadyState::new(&section(l), &series, &damping, method).unwrap();
            for x in [0.0, 10.0, 37.0, 50.0] {
                let s = st.stress_pa(x, 0.0).unwrap();
                let expect = 1000.0 * x / (0.0057 * l);
                // (W/w_1)^2 = 1e-6 relative; the hysteretic E* phase adds 2 zeta^2 ~ 2e-6
                assert!(
                    (s - expect).abs() <= 1e-5 * 1000.0 / 0.0057,
                    "{method:?} x {x}: {s} vs {expect}"
                );
                let d = st.relative_displacement_m(x, 0.0).unwrap();
                let de = 1000.0 * rod.quasi_static_displacement_per_n(x);
                assert!((d - de).abs() <= 1e-5 * 1000.0 * l / 2.06e11 / 0.0057);
            }
        }
    }

    #[test]
    fn period_matches_pointwise() {
        let p = Phasors {
            omega_rad_s: 2.0,
            mean: 0.5,
            harmonics: (0..200)
                .map(|n| C64::new(1.0 / (n + 1) as f64, 0.3))
                .collect(),
        };
        let s = 37;
        let v = p.period(s);
        let t = std::f64::consts::TAU / 2.0;
        for (j, vj) in v.iter().enumerate() {
            let direct = p.at(t * j as f64 / s as f64);
            assert!((vj - direct).abs() < 1e-11, "{j}: {vj} vs {direct}");
        }
    }

    #[test]
    fn hysteretic_needs_constant_damping() {
        let series = FourierSeries {
            omega_rad_s: 1.0,
            a0: 0.0,
            a: vec![1.0],
            b: vec![0.0],
        };
        let r = SteadyState::new(
            &section(10.0),
            &series,
            &ModalDamping::PerMode(vec![0.1]),
            SteadyMethod::Hysteretic { harmonics: 1 },
        );
        assert!(matches!(
            r,
            Err(AnalyticError::HystereticNeedsConstantDamping { .. })
        ));
        let r = SteadyState::new(
            &section(10.0),
            &series,
            &ModalDamping::Constant(0.01),
            SteadyMethod::Truncated {
                modes: 3,
                harmonics: 2,
            },
        );
        assert!(matches!(r, Err(AnalyticError::InvalidCount { .. })));
    }
}
