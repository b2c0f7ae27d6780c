//! Energy consistency of a prescribed periodic force: the steady work done on the string per
//! blow (per period `T`) and the energy-limited amplitude bound (`docs/physics.md` §8; the
//! steady state of paper Eqs. 19-25).
//!
//! # Work per period
//!
//! With `F(t) = a0 + sum_n Re(c_n e^{i n w t})` on the bottom and the bottom velocity
//! `v(t) = sum_n Re(i n w U_n e^{i n w t})`, orthogonality of the harmonics over one period gives
//!
//! `W_T = int_0^T F v dt = (T / 2) sum_{n>=1} Re(conj(c_n) i n w U_n) = (T / 2) sum_n |c_n|^2 Re(i n w Y_n)`
//!
//! with the receptance `Y_n = U_n / c_n` of the bottom end. The rigid-body part of `U_n`
//! (`-c_n / (m (n w)^2)`, in phase with the force) does no work over a period, so `W_T` is the
//! same for the total and the relative motion. The mean force `a0` only accelerates the string
//! as a whole (its work goes into rigid-body kinetic energy, not into vibration) and is left out.
//! In the steady state `W_T` equals the energy dissipated per period.
//!
//! # Receptance of a stack of sections (hysteretic damping)
//!
//! Each section `j` (top to bottom) with the complex modulus `E*_j = E_j (1 + 2 i zeta)`, the
//! same model as the closed-form length map (`crate::sweep::engine`) and the FE frequency map,
//! has the wavenumber `k_j = W sqrt(rho_j / E*_j)` and carries the state `(U, N)`
//! (`N = E*_j S_j U_x`, the axial force) across its length `L_j` by
//!
//! `U' = cos(k L) U + sin(k L) / (E* S k) N`, `N' = -E* S k sin(k L) U + cos(k L) N`.
//!
//! A free top has `N(0) = 0`; starting from `(U, N) = (1, 0)` and carrying the state to the
//! bottom gives `Y = U(l) / N(l)`. The state is rescaled after every section (the ratio is
//! unchanged), so damped high harmonics cannot overflow. For one section this is the
//! closed form `Y = -i (1 + q) / (E* S k (1 - q))` + rigid part, `q = e^{-2 i k l}`.
//!
//! # Energy-limited bound
//!
//! If the hammer delivers at most `E_blow` per blow and the dissipation per period is quadratic
//! in the amplitude `A` (linear damping, fixed response shape: `D(A) = W_T (A / A_s)^2`), the
//! balance `D(A) <= E_blow` bounds the steady amplitude by `A_s sqrt(E_blow / W_T)` whenever
//! `W_T > E_blow`. The prescribed force is an unlimited energy source at resonance; the bound
//! is what a hammer with a finite blow energy can sustain at most.

use nalgebra::Complex;

use super::AnalyticError;
use crate::excitation::FourierSeries;
use crate::model::Section;
use crate::scenario::{Damping, Scenario};

type C64 = Complex<f64>;

/// Harmonics used by [`energy_report`] (the paper's pulse: `|c_n|^2` at `n = 2000` is below
/// 1e-6 of the first, and the resonant work falls with it).
pub const ENERGY_HARMONICS: usize = 2000;

/// Work per period of each harmonic of `series` on the bottom of a free-top string made of
/// `sections` (top first) with the hysteretic loss `2 zeta`, in joules: element `n - 1` is
/// `(T / 2) |c_n|^2 Re(i n w Y_n)`. Uses `harmonics` harmonics.
pub fn harmonic_work_per_period_j(
    sections: &[Section],
    series: &FourierSeries,
    zeta: f64,
    harmonics: usize,
) -> Result<Vec<f64>, AnalyticError> {
    let available = series.a.len().min(series.b.len());
    if harmonics == 0 || harmonics > available {
        return Err(AnalyticError::InvalidCount {
            what: "harmonics",
            value: harmonics,
            allowed: format!("1..={available} (the series length)"),
        });
    }
    if !(zeta.is_finite() && zeta > 0.0 && zeta < 1.0) {
        return Err(AnalyticError::InvalidDamping {
            mode: 0,
            zeta,
            allowed: "0 < zeta < 1 (an undamped string has no steady state at resonance)",
        });
    }
    if sections.is_empty() {
        return Err(AnalyticError::InvalidCount {
            what: "sections",
            value: 0,
            allowed: ">= 1".into(),
        });
    }
    for s in sections {
        for (field, value) in [
            ("length_m", s.length_m),
            ("area_m2", s.area_m2),
            ("density_kg_m3", s.density_kg_m3),
            ("youngs_modulus_pa", s.youngs_modulus_pa),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(AnalyticError::InvalidRod { field, value });
            }
        }
    }
    let w = series.omega_rad_s;
    if !(w.is_finite() && w > 0.0) {
        return Err(AnalyticError::InvalidExcitation {
            what: "omega_rad_s",
            value: w,
            allowed: "finite and > 0",
        });
    }
    let period = std::f64::consts::TAU / w;
    let mut out = Vec::with_capacity(harmonics);
    for n in 1..=harmonics {
        let big_w = n as f64 * w;
        let y = receptance(sections, zeta, big_w);
        let c2 = series.a[n - 1].powi(2) + series.b[n - 1].powi(2);
        let work = 0.5 * period * c2 * (C64::new(0.0, big_w) * y).re;
        if !work.is_finite() {
            return Err(AnalyticError::UndampedResonance {
                mode: 0,
                harmonic: n,
            });
        }
        out.push(work);
    }
    Ok(out)
}

/// Bottom receptance `Y = U(l) / N(l)` (m/N) at angular frequency `big_w` of a free-top stack.
fn receptance(sections: &[Section], zeta: f64, big_w: f64) -> C64 {
    let (mut u, mut f) = (C64::new(1.0, 0.0), C64::new(0.0, 0.0));
    for s in sections {
        let e_star = C64::new(s.youngs_modulus_pa, 2.0 * zeta * s.youngs_modulus_pa);
        let k = (C64::new(s.density_kg_m3, 0.0) / e_star).sqrt() * big_w;
        let z = e_star * s.area_m2 * k;
        let (c, sn) = ((k * s.length_m).cos(), (k * s.length_m).sin());
        let (u2, f2) = (c * u + sn / z * f, -z * sn * u + c * f);
        let scale = u2.norm().max(f2.norm() / z.norm());
        (u, f) = if scale > 0.0 && scale.is_finite() {
            (u2 / scale, f2 / scale)
        } else {
            (u2, f2)
        };
    }
    u / f
}

/// Steady work per period in joules: the sum of [`harmonic_work_per_period_j`].
pub fn steady_work_per_period_j(
    sections: &[Section],
    series: &FourierSeries,
    zeta: f64,
    harmonics: usize,
) -> Result<f64, AnalyticError> {
    Ok(
        harmonic_work_per_period_j(sections, series, zeta, harmonics)?
            .iter()
            .sum(),
    )
}

/// The amplitude factor of the energy-limited bound: `sqrt(E_blow / W_T)` when `W_T > E_blow`,
/// else 1 (the prescribed steady state is within the hammer's means).
pub fn energy_limited_factor(blow_energy_j: f64, steady_work_j: f64) -> f64 {
    if steady_work_j > blow_energy_j && steady_work_j > 0.0 {
        (blow_energy_j / steady_work_j).sqrt()
    } else {
        1.0
    }
}

/// The energy figures of a prescribed periodic force on a scenario's string.
#[derive(Debug, Clone, PartialEq)]
pub struct EnergyReport {
    /// String length in metres.
    pub length_m: f64,
    /// Period `T` of the force in seconds.
    pub period_s: f64,
    /// Harmonics summed.
    pub harmonics: usize,
    /// Steady work of the force on the string per period (= per blow), joules.
    pub steady_work_per_blow_j: f64,
    /// The blow energy declared by the hammer, joules, if any.
    pub blow_energy_j: Option<f64>,
}

impl EnergyReport {
    /// The amplitude factor of the energy-limited bound `sqrt(E_blow / W_T)` (1 when the blow
    /// energy covers the steady work, or none is given).
    pub fn amplitude_factor(&self) -> f64 {
        self.blow_energy_j.map_or(1.0, |e| {
            energy_limited_factor(e, self.steady_work_per_blow_j)
        })
    }

    /// `true` when the steady work per blow exceeds the blow energy.
    pub fn is_energy_limited(&self) -> bool {
        self.blow_energy_j
            .is_some_and(|e| self.steady_work_per_blow_j > e)
    }

    /// One line with the figures (always printed).
    pub fn line(&self) -> String {
        let mut s = format!(
            "steady work of the prescribed force per blow: {:.4} kJ at {} m, T = {} s ({} harmonics)",
            self.steady_work_per_blow_j / 1e3,
            self.length_m,
            self.period_s,
            self.harmonics
        );
        if let Some(e) = self.blow_energy_j {
            s.push_str(&format!(
                "; blow energy {:.1} J, ratio {:.2}",
                e,
                self.steady_work_per_blow_j / e
            ));
        }
        s
    }

    /// The warning when the steady work exceeds the blow energy, else `None`.
    pub fn warning(&self) -> Option<String> {
        let e = self.blow_energy_j?;
        if !self.is_energy_limited() {
            return None;
        }
        Some(format!(
            "warning: the prescribed force does {:.1} J of work per blow in the steady state, {:.1} times the hammer's blow energy of {:.1} J: a prescribed force is an unlimited energy source at resonance; a hammer of that blow energy sustains at most {:.3} times the steady amplitude (energy-limited bound sqrt(E_blow / W_steady), dissipation quadratic in amplitude, docs/physics.md §8)",
            self.steady_work_per_blow_j,
            self.steady_work_per_blow_j / e,
            e,
            self.amplitude_factor()
        ))
    }
}

/// The blow energy of a piston of `mass_kg` striking at `velocity_m_s`: `m v^2 / 2`, joules.
pub fn piston_blow_energy_j(mass_kg: f64, velocity_m_s: f64) -> f64 {
    0.5 * mass_kg * velocity_m_s * velocity_m_s
}

/// The energy report of the scenario's prescribed periodic excitation on its string
/// ([`ENERGY_HARMONICS`] harmonics, constant modal damping ratio as the hysteretic loss
/// `2 zeta`, free top). `blow_energy_j` is the hammer's blow energy if declared.
///
/// Errors: a non-periodic excitation, damping other than `kind = "modal"`, a top other than
/// free, a bad blow energy.
pub fn energy_report(
    s: &Scenario,
    blow_energy_j: Option<f64>,
) -> Result<EnergyReport, AnalyticError> {
    if let Some(e) = blow_energy_j {
        if !(e.is_finite() && e > 0.0) {
            return Err(AnalyticError::InvalidExcitation {
                what: "blow_energy_j",
                value: e,
                allowed: "finite and > 0 (joules)",
            });
        }
    }
    let zeta = match s.damping {
        Damping::Modal { ratio } => ratio,
        _ => {
            return Err(AnalyticError::HystereticNeedsConstantDamping {
                given: "a damping other than kind = \"modal\"",
            })
        }
    };
    if !matches!(s.top, crate::model::TopBoundary::Free) {
        return Err(AnalyticError::InvalidExcitation {
            what: "top boundary (only a free top)",
            value: f64::NAN,
            allowed: "top.kind = \"free\" for the steady work",
        });
    }
    let period = s
        .excitation
        .period_s()
        .ok_or(AnalyticError::InvalidExcitation {
            what: "excitation period",
            value: f64::INFINITY,
            allowed: "a periodic excitation",
        })?;
    let series =
        s.excitation
            .fourier(ENERGY_HARMONICS)
            .map_err(|_| AnalyticError::InvalidExcitation {
                what: "excitation Fourier series",
                value: period,
                allowed: "a periodic excitation with a Fourier series",
            })?;
    let work = steady_work_per_period_j(s.string.sections(), &series, zeta, ENERGY_HARMONICS)?;
    Ok(EnergyReport {
        length_m: s.string.length_m(),
        period_s: period,
        harmonics: ENERGY_HARMONICS,
        steady_work_per_blow_j: work,
        blow_energy_j,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rod(l: f64) -> Section {
        Section {
            length_m: l,
            area_m2: 0.0057,
            density_kg_m3: 7850.0,
            youngs_modulus_pa: 2.06e11,
        }
    }

    /// Splitting a uniform rod into pieces does not change the receptance (the transfer
    /// matrices compose exactly): rounding only, 1e-9 relative at a resonant harmonic.
    #[test]
    fn split_rod_has_the_same_receptance() {
        let w = std::f64::consts::TAU * 20.0;
        let one = receptance(&[rod(128.0675)], 0.001, 3.0 * w);
        let three = receptance(&[rod(40.0), rod(60.0), rod(28.0675)], 0.001, 3.0 * w);
        assert!((one - three).norm() <= 1e-9 * one.norm(), "{one} {three}");
    }

    /// Closed form of the uniform free-free rod (module doc) against the transfer matrix.
    #[test]
    fn uniform_receptance_matches_closed_form() {
        let r = rod(101.3);
        let zeta = 0.002;
        for big_w in [10.0, 314.0, 5000.0] {
            let e_star = C64::new(r.youngs_modulus_pa, 2.0 * zeta * r.youngs_modulus_pa);
            let k = (C64::new(r.density_kg_m3, 0.0) / e_star).sqrt() * big_w;
            let q = (C64::new(0.0, -2.0) * k * r.length_m).exp();
            // total motion (steady.rs: the relative one plus the rigid part -c / (m W^2))
            let closed = C64::new(0.0, -1.0) * (1.0 + q) / (e_star * r.area_m2 * k * (1.0 - q));
            let y = receptance(&[r], zeta, big_w);
            assert!(
                (y - closed).norm() <= 1e-9 * y.norm(),
                "{big_w}: {y} {closed}"
            );
        }
    }

    #[test]
    fn bound_factor() {
        assert_eq!(energy_limited_factor(311.0, 100.0), 1.0);
        assert!((energy_limited_factor(100.0, 400.0) - 0.5).abs() < 1e-15);
    }
}
