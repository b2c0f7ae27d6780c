//! The validated force history `F(t)` applied at the bottom of the string (paper Eq. 22 and
//! its alternatives), ready for evaluation and for its Fourier series (Eq. 23). The sign
//! convention is the one of the module doc (`super`): `+F` acts along `+x`.

use super::error::ExcitationError;
use super::quadrature::{fourier_by_quadrature, GaussLegendre};
use super::series::{FourierSeries, PiecewisePolynomial};

/// Gauss points per half oscillation for numerical Fourier coefficients: the error of a
/// 16-point rule on half a cosine period of a smooth integrand is ~ (pi/2)^32 / 32!, ~1e-29.
const QUADRATURE_POINTS: usize = 16;

/// The kind of history, with its parameters (all validated).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum History {
    /// Exact pieces: the paper's pulse, piecewise polynomials, rectangular, trapezoidal, CSV.
    Piecewise(PiecewisePolynomial),
    /// `A sin(pi t / d)` on `[0, d)`, zero elsewhere, optionally repeated with a period.
    HalfSine {
        amplitude_n: f64,
        duration_s: f64,
        period_s: Option<f64>,
    },
    /// A truncated Fourier synthesis of another periodic history.
    Synthesis {
        series: FourierSeries,
        pulse_duration_s: f64,
    },
}

/// A validated force history: immutable, `Send + Sync`, cheap to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct Excitation {
    pub(crate) history: History,
    pub(crate) description: String,
    /// `a0` as printed in the paper (Eq. 23b), only for the paper's pulse.
    pub(crate) a0_printed_n: Option<f64>,
}

impl Excitation {
    pub(crate) fn new(history: History, description: String, a0_printed_n: Option<f64>) -> Self {
        Self {
            history,
            description,
            a0_printed_n,
        }
    }

    /// Force in newtons at time `t_s` (seconds). Valid for all `t >= 0`; a one-shot history
    /// is zero before its start and after its end.
    pub fn force(&self, t_s: f64) -> f64 {
        match &self.history {
            History::Piecewise(p) => p.eval(t_s),
            History::HalfSine {
                amplitude_n,
                duration_s,
                period_s,
            } => {
                let t = period_s.map_or(t_s, |p| t_s.rem_euclid(p));
                if (0.0..*duration_s).contains(&t) {
                    amplitude_n * (std::f64::consts::PI * t / duration_s).sin()
                } else {
                    0.0
                }
            }
            History::Synthesis { series, .. } => series.eval(t_s),
        }
    }

    /// Period `T` in seconds, `None` for a one-shot history.
    pub fn period_s(&self) -> Option<f64> {
        match &self.history {
            History::Piecewise(p) => p.period_s,
            History::HalfSine { period_s, .. } => *period_s,
            History::Synthesis { series, .. } => Some(series.period_s()),
        }
    }

    /// Mean force `a0 = (1/T) int_0^T F dt` in newtons for a periodic history.
    pub fn mean_force_n(&self) -> Option<f64> {
        match &self.history {
            History::Synthesis { series, .. } => Some(series.a0),
            _ => self
                .period_s()
                .map(|period| self.impulse_per_period_n_s() / period),
        }
    }

    /// Fourier series with `harmonics` terms: exact (closed form) for piecewise polynomials
    /// (including tabulated CSV histories, which are piecewise linear), numerical (Gauss
    /// quadrature) for the half-sine, the series itself (zero-padded) for a synthesis.
    /// Error for a one-shot history.
    pub fn fourier(&self, harmonics: usize) -> Result<FourierSeries, ExcitationError> {
        let not_periodic = || ExcitationError::NotPeriodic {
            what: self.description.clone(),
        };
        match &self.history {
            History::Piecewise(p) => p.fourier_series(harmonics).ok_or_else(not_periodic),
            History::HalfSine {
                amplitude_n,
                duration_s,
                period_s,
            } => {
                let period = period_s.ok_or_else(not_periodic)?;
                let rule = GaussLegendre::new(QUADRATURE_POINTS);
                let (a, d) = (*amplitude_n, *duration_s);
                let f = |t: f64| a * (std::f64::consts::PI * t / d).sin();
                Ok(fourier_by_quadrature(
                    f,
                    period,
                    &[(0.0, d)],
                    harmonics,
                    &rule,
                ))
            }
            History::Synthesis { series, .. } => {
                let mut out = series.truncated(harmonics);
                out.a.resize(harmonics, 0.0);
                out.b.resize(harmonics, 0.0);
                Ok(out)
            }
        }
    }

    /// The exact pieces, for exact Duhamel and work integrals; `None` for histories that are
    /// not piecewise polynomial (half-sine, Fourier synthesis).
    pub fn as_piecewise_polynomial(&self) -> Option<&PiecewisePolynomial> {
        match &self.history {
            History::Piecewise(p) => Some(p),
            _ => None,
        }
    }

    /// `int F dt` over one period (or over the whole one-shot history), N s.
    pub fn impulse_per_period_n_s(&self) -> f64 {
        match &self.history {
            History::Piecewise(p) => p.integral_n_s(),
            History::HalfSine {
                amplitude_n,
                duration_s,
                ..
            } => 2.0 * amplitude_n * duration_s / std::f64::consts::PI,
            History::Synthesis { series, .. } => series.a0 * series.period_s(),
        }
    }

    /// One line for `dthsim check`.
    pub fn describe(&self) -> String {
        self.description.clone()
    }

    /// End of the last nonzero part within a period (pulse duration) in seconds, for the
    /// choice of time step. For a synthesis, that of the history it synthesises.
    pub fn pulse_duration_s(&self) -> f64 {
        match &self.history {
            History::Piecewise(p) => p.support_end_s(),
            History::HalfSine { duration_s, .. } => *duration_s,
            History::Synthesis {
                pulse_duration_s, ..
            } => *pulse_duration_s,
        }
    }

    /// `a0` as printed in the paper (Eq. 23b, 2762.9 N), only for the paper's pulse.
    pub fn a0_printed_in_paper_n(&self) -> Option<f64> {
        self.a0_printed_n
    }

    pub(crate) fn history(&self) -> &History {
        &self.history
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_send_sync<T: Send + Sync>() {}

    #[test]
    fn excitation_is_send_sync() {
        assert_send_sync::<Excitation>();
    }

    #[test]
    fn half_sine_quadrature_matches_closed_form_mean() {
        let exc = Excitation::new(
            History::HalfSine {
                amplitude_n: 1000.0,
                duration_s: 1e-3,
                period_s: Some(0.05),
            },
            "half-sine".into(),
            None,
        );
        let s = exc.fourier(50).unwrap_or_else(|e| panic!("{e}"));
        let mean = exc.mean_force_n().unwrap_or(f64::NAN);
        // Both are 2 A d / (pi T); the quadrature is exact to rounding (see QUADRATURE_POINTS).
        assert!((s.a0 - mean).abs() < 1e-12 * mean, "{} vs {mean}", s.a0);
        assert!((exc.force(0.0505) - 1000.0).abs() < 1e-9);
        assert_eq!(exc.force(0.002), 0.0);
    }
}
