//! Analytic modal solution of the uniform free-free rod under a periodic end force
//! (paper Eqs. 15-18, 19-21, 24-25 and 27, with the errata of `docs/physics.md` §4).
//!
//! # Model and sign convention
//!
//! `rho S u_tt - E S u_xx = 0` on `0 < x < l` (top `x = 0`, bottom `x = l`), free top
//! `u_x(0, t) = 0` and natural bottom condition `E S u_x(l, t) = F(t)`: the force enters as `+F`
//! on the bottom, stress is `sigma = E u_x` (tension positive). Damping is modal:
//! `q_i'' + 2 zeta_i w_i q_i' + w_i^2 q_i = X_i(l) F(t)`.
//!
//! # Modes (Eqs. 15-18, 26)
//!
//! `w_i = i pi a / l`, `a = sqrt(E / rho)`, mass-normalised shapes
//! `X_i(x) = sqrt(2 / (rho S l)) cos(i pi x / l)` for `i >= 1` and the rigid-body mode
//! `X_0 = 1 / sqrt(rho S l)`, `w_0 = 0` ([`FreeFreeRod`]).
//!
//! # Relative motion
//!
//! Every displacement here is the motion *relative to the rigid-body motion* (mode 0 removed,
//! i.e. the length-mean of `u` subtracted). The mean force `a0` accelerates the rod as a whole;
//! relative to that it produces the quasi-static inertia-relieved deformation
//! `w(x) = F x^2 / (2 E S l) - F l / (6 E S)`, `sigma = F x / (S l)`, which is exactly the full
//! static modal sum `sum_{i>=1} X_i(x) X_i(l) F / w_i^2` ([`FreeFreeRod::quasi_static_displacement_per_n`]).
//!
//! # Contents
//!
//! - [`SteadyState`]: periodic steady state by the truncated modal sum of Eq. 25
//!   ([`SteadyMethod::Truncated`]), by the mode-acceleration form
//!   ([`SteadyMethod::ModeAcceleration`], the convergent default) and by the closed-form hysteretic
//!   transfer function ([`SteadyMethod::Hysteretic`]).
//! - [`Transient`]: the response from rest to a periodic piecewise-polynomial force, by exact
//!   modal Duhamel integration with a static correction for the truncated modes.
//! - [`resonant_lengths`]: the resonance condition of Eq. 27, `l = i a / (2 n f0)`.

pub mod energy;
mod steady;
mod transient;

pub use steady::{mode_acceleration_modes, Phasors, Response, SteadyMethod, SteadyState};
pub use transient::{Transient, TransientSamples};

use crate::excitation::FourierSeries;
use crate::model::Section;

/// Errors of the analytic layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalyticError {
    /// A rod property is not finite and positive.
    #[error("rod property `{field}` = {value} must be finite and > 0")]
    InvalidRod {
        /// Name of the `Section` field.
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A depth lies outside the rod.
    #[error("depth x = {x_m} m is outside the rod [0, {length_m}] m")]
    DepthOutsideRod {
        /// Requested depth in metres.
        x_m: f64,
        /// Rod length in metres.
        length_m: f64,
    },
    /// A damping ratio is not allowed.
    #[error("damping ratio of mode {mode} is {zeta}; allowed: finite, {allowed}")]
    InvalidDamping {
        /// Mode number (1-based, elastic modes).
        mode: usize,
        /// The damping ratio obtained.
        zeta: f64,
        /// What is allowed, e.g. "0 <= zeta < 1".
        allowed: &'static str,
    },
    /// `ModalDamping::PerMode` lists fewer modes than the method uses.
    #[error("per-mode damping lists {given} modes but {needed} are needed")]
    TooFewDampingRatios {
        /// Number of ratios given.
        given: usize,
        /// Number of modes used.
        needed: usize,
    },
    /// The hysteretic closed form needs one damping ratio for every mode.
    #[error("the hysteretic closed form needs ModalDamping::Constant, got {given}")]
    HystereticNeedsConstantDamping {
        /// The damping variant given.
        given: &'static str,
    },
    /// A count (modes, harmonics, samples) is out of range.
    #[error("{what} = {value}; allowed: {allowed}")]
    InvalidCount {
        /// What was counted.
        what: &'static str,
        /// The value given.
        value: usize,
        /// Allowed range.
        allowed: String,
    },
    /// A Fourier series or force history is malformed.
    #[error("invalid excitation: {what} = {value}; allowed: {allowed}")]
    InvalidExcitation {
        /// Which quantity.
        what: &'static str,
        /// The offending value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// An undamped mode is driven exactly at its natural frequency: no steady state exists.
    #[error("undamped mode {mode} is driven at resonance by harmonic {harmonic}: no steady state")]
    UndampedResonance {
        /// Mode number (1-based).
        mode: usize,
        /// Harmonic number.
        harmonic: usize,
    },
    /// Output times must be finite, non-negative and non-decreasing.
    #[error("output time #{index} = {t_s} s is not finite, >= 0 and >= the previous one")]
    InvalidTime {
        /// Index in the list.
        index: usize,
        /// The offending time in seconds.
        t_s: f64,
    },
}

/// Modal damping ratios `zeta_i` of the elastic modes `i >= 1`.
#[derive(Debug, Clone, PartialEq)]
pub enum ModalDamping {
    /// The same ratio for every mode (the paper's model, zeta = 0.001).
    Constant(f64),
    /// Rayleigh damping `C = alpha M + beta K`: `zeta_i = alpha / (2 w_i) + beta w_i / 2`.
    Rayleigh {
        /// Mass-proportional coefficient in 1/s.
        alpha_per_s: f64,
        /// Stiffness-proportional coefficient in s.
        beta_s: f64,
    },
    /// One ratio per elastic mode: element `k` is `zeta_{k+1}`.
    PerMode(Vec<f64>),
}

impl ModalDamping {
    /// Damping ratio of elastic mode `mode >= 1` with natural frequency `omega_rad_s`.
    pub fn zeta(&self, mode: usize, omega_rad_s: f64) -> Result<f64, AnalyticError> {
        let zeta = match self {
            Self::Constant(z) => *z,
            Self::Rayleigh {
                alpha_per_s,
                beta_s,
            } => alpha_per_s / (2.0 * omega_rad_s) + beta_s * omega_rad_s / 2.0,
            Self::PerMode(v) => {
                *v.get(mode.wrapping_sub(1))
                    .ok_or(AnalyticError::TooFewDampingRatios {
                        given: v.len(),
                        needed: mode,
                    })?
            }
        };
        if !zeta.is_finite() || zeta < 0.0 {
            return Err(AnalyticError::InvalidDamping {
                mode,
                zeta,
                allowed: "zeta >= 0",
            });
        }
        Ok(zeta)
    }

    /// The stiffness-proportional part `beta` in seconds (zero unless Rayleigh): the part of the
    /// damping that acts like a complex modulus and survives in the quasi-static limit.
    pub(crate) fn stiffness_beta_s(&self) -> f64 {
        match self {
            Self::Rayleigh { beta_s, .. } => *beta_s,
            _ => 0.0,
        }
    }

    /// Short name of the variant, for error messages.
    pub(crate) fn name(&self) -> &'static str {
        match self {
            Self::Constant(_) => "Constant",
            Self::Rayleigh { .. } => "Rayleigh",
            Self::PerMode(_) => "PerMode",
        }
    }
}

/// Modal data of the uniform free-free rod (Eqs. 15-18, 26). Validated on construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeFreeRod {
    section: Section,
}

impl FreeFreeRod {
    /// Wraps a section whose `length_m` is the whole string's length `l`.
    pub fn new(section: &Section) -> Result<Self, AnalyticError> {
        let fields = [
            ("length_m", section.length_m),
            ("area_m2", section.area_m2),
            ("density_kg_m3", section.density_kg_m3),
            ("youngs_modulus_pa", section.youngs_modulus_pa),
        ];
        for (field, value) in fields {
            if !(value.is_finite() && value > 0.0) {
                return Err(AnalyticError::InvalidRod { field, value });
            }
        }
        Ok(Self { section: *section })
    }

    /// The section (length = whole rod).
    pub fn section(&self) -> &Section {
        &self.section
    }

    /// Length `l` in metres.
    pub fn length_m(&self) -> f64 {
        self.section.length_m
    }

    /// Natural angular frequency `w_i = i pi a / l` in rad/s (`w_0 = 0`).
    pub fn omega_rad_s(&self, mode: usize) -> f64 {
        mode as f64 * std::f64::consts::PI * self.section.wave_speed_m_s() / self.length_m()
    }

    /// Mass-normalised shape `X_i(x)` in 1/sqrt(kg).
    pub fn shape(&self, mode: usize, x_m: f64) -> f64 {
        let m = self.section.mass_kg();
        if mode == 0 {
            1.0 / m.sqrt()
        } else {
            (2.0 / m).sqrt() * (mode as f64 * std::f64::consts::PI * x_m / self.length_m()).cos()
        }
    }

    /// `X_i(x) X_i(l)` for `i >= 1`, in 1/kg: the modal displacement weight of an end force.
    pub(crate) fn displacement_weight(&self, mode: usize, x_m: f64) -> f64 {
        let sign = if mode.is_multiple_of(2) { 1.0 } else { -1.0 };
        2.0 / self.section.mass_kg()
            * sign
            * (mode as f64 * std::f64::consts::PI * x_m / self.length_m()).cos()
    }

    /// `E X_i'(x) X_i(l)` for `i >= 1`, in Pa/(N s^2): the modal stress weight of an end force,
    /// `sigma(x) = sum_i stress_weight_i(x) eta_i` with `eta_i'' + ... + w_i^2 eta_i = F`.
    pub(crate) fn stress_weight(&self, mode: usize, x_m: f64) -> f64 {
        let l = self.length_m();
        let sign = if mode.is_multiple_of(2) { 1.0 } else { -1.0 };
        let k = mode as f64 * std::f64::consts::PI / l;
        -2.0 * self.section.youngs_modulus_pa / self.section.mass_kg() * sign * k * (k * x_m).sin()
    }

    /// Quasi-static inertia-relieved displacement per newton of end force,
    /// `x^2 / (2 E S l) - l / (6 E S)` in m/N (zero length-mean).
    pub fn quasi_static_displacement_per_n(&self, x_m: f64) -> f64 {
        let es = self.section.axial_stiffness_n();
        let l = self.length_m();
        x_m * x_m / (2.0 * es * l) - l / (6.0 * es)
    }

    /// Quasi-static stress per newton of end force, `x / (S l)` in Pa/N.
    pub fn quasi_static_stress_per_n(&self, x_m: f64) -> f64 {
        x_m / (self.section.area_m2 * self.length_m())
    }

    /// Checks that `x_m` lies on the rod.
    pub(crate) fn check_depth(&self, x_m: f64) -> Result<(), AnalyticError> {
        if x_m.is_finite() && (0.0..=self.length_m()).contains(&x_m) {
            Ok(())
        } else {
            Err(AnalyticError::DepthOutsideRod {
                x_m,
                length_m: self.length_m(),
            })
        }
    }
}

/// Peak-to-peak value `max - min` of a sample list (0 for an empty list).
pub fn peak_to_peak(samples: &[f64]) -> f64 {
    let (lo, hi) = peak_trough(samples);
    if samples.is_empty() {
        0.0
    } else {
        hi - lo
    }
}

/// `(trough, peak)` = `(min, max)` of a sample list (`(+inf, -inf)` for an empty list).
pub fn peak_trough(samples: &[f64]) -> (f64, f64) {
    samples
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}

/// One resonance of Eq. 27: harmonic `n f0` meets mode `i` at length `l = i a / (2 n f0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resonance {
    /// Harmonic number `n >= 1`.
    pub n: usize,
    /// Mode number `i >= 1`.
    pub i: usize,
    /// Resonant length in metres.
    pub length_m: f64,
    /// Amplitude `|c_n| = sqrt(a_n^2 + b_n^2)` of harmonic `n` in newtons.
    pub harmonic_amplitude_n: f64,
}

/// Resonant lengths of Eq. 27, `l = i a / (2 n f0) <= max_length_m`, for harmonics
/// `1 <= n <= max_harmonic` (and within the series), ranked by `|c_n|` (largest first, ties by
/// length, longest first).
///
/// Each length is listed once, with its lowest pair (`i`, `n` coprime): at that length every
/// multiple `(k i, k n)` resonates too (at 128.07 m, `n = i = 1` stands for all `n = i`).
pub fn resonant_lengths(
    a_m_s: f64,
    f0_hz: f64,
    max_length_m: f64,
    max_harmonic: usize,
    series: &FourierSeries,
) -> Vec<Resonance> {
    let mut out = Vec::new();
    if !(a_m_s > 0.0 && f0_hz > 0.0 && max_length_m > 0.0) {
        return out;
    }
    let n_max = max_harmonic.min(series.a.len()).min(series.b.len());
    for n in 1..=n_max {
        let amplitude = series.a[n - 1].hypot(series.b[n - 1]);
        let i_max = (max_length_m * 2.0 * n as f64 * f0_hz / a_m_s).floor() as usize;
        for i in 1..=i_max {
            if gcd(i, n) != 1 {
                continue;
            }
            out.push(Resonance {
                n,
                i,
                length_m: i as f64 * a_m_s / (2.0 * n as f64 * f0_hz),
                harmonic_amplitude_n: amplitude,
            });
        }
    }
    out.sort_by(|p, q| {
        q.harmonic_amplitude_n
            .total_cmp(&p.harmonic_amplitude_n)
            .then(q.length_m.total_cmp(&p.length_m))
    });
    out
}

fn gcd(mut a: usize, mut b: usize) -> usize {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rod(l: f64) -> FreeFreeRod {
        FreeFreeRod::new(&crate::reference::paper_section(l)).unwrap()
    }

    /// The modal static sum converges to the closed-form inertia relief: the tail of
    /// `sum (-1)^i cos(i t)/i^2` beyond M is below `sum_{i>M} 1/i^2 < 1/M`.
    #[test]
    fn static_modal_sum_is_inertia_relief() {
        let r = rod(60.0);
        let m = 20_000;
        for &x in &[0.0, 13.0, 30.0, 51.0, 60.0] {
            let sum: f64 = (1..=m)
                .map(|i| r.displacement_weight(i, x) / r.omega_rad_s(i).powi(2))
                .sum();
            let exact = r.quasi_static_displacement_per_n(x);
            let scale = 60.0 / r.section().axial_stiffness_n();
            // tail <= (2 l / (E S pi^2)) / M
            let tol = 2.0 * scale / (std::f64::consts::PI.powi(2) * m as f64);
            assert!((sum - exact).abs() < tol, "x {x}: {sum} vs {exact}");
        }
    }

    #[test]
    fn shapes_are_mass_normalised() {
        let r = rod(10.0);
        let n = 4000;
        let h = 10.0 / n as f64;
        let rho_s = r.section().mass_per_length_kg_m();
        for (i, j) in [(0, 0), (1, 1), (3, 3), (1, 2), (0, 2)] {
            // midpoint rule on cosines: error O(h^2 (i pi/l)^2) relative
            let s: f64 = (0..n)
                .map(|k| {
                    let x = (k as f64 + 0.5) * h;
                    rho_s * r.shape(i, x) * r.shape(j, x) * h
                })
                .sum();
            let expect = if i == j { 1.0 } else { 0.0 };
            assert!((s - expect).abs() < 1e-5, "({i},{j}) {s}");
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let mut s = *rod(1.0).section();
        s.area_m2 = -1.0;
        assert!(matches!(
            FreeFreeRod::new(&s),
            Err(AnalyticError::InvalidRod {
                field: "area_m2",
                ..
            })
        ));
        assert!(rod(5.0).check_depth(5.1).is_err());
        assert!(ModalDamping::PerMode(vec![0.01]).zeta(2, 1.0).is_err());
        assert!(ModalDamping::Constant(-0.1).zeta(1, 1.0).is_err());
    }

    #[test]
    fn gcd_and_peak_to_peak() {
        assert_eq!(gcd(12, 18), 6);
        assert_eq!(peak_to_peak(&[1.0, -2.0, 3.0]), 5.0);
        assert_eq!(peak_to_peak(&[]), 0.0);
    }
}
