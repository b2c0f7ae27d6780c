//! Reference problems, one home for the unit tests, the integration tests and the benches:
//!
//! * the paper's rod (Table 1; `docs/physics.md` §1): steel, `S = 0.0057 m²`,
//!   `rho = 7850 kg/m³`, `E = 2.06e11 Pa`, bar wave speed `a = sqrt(E / rho) = 5122.70 m/s`;
//! * the paper's pulse (Eq. 22, `docs/physics.md` §3): the printed quartic on `[0, tau]`,
//!   `tau = 0.35 ms`, repeated every `T = 0.05 s`;
//! * d'Alembert's solution for a force `F(t)` on the bottom (`x = l`) of a free rod, exact before
//!   the wave reflected at the top comes back to the bottom (`t < 2 l / a`):
//!   `sigma(x, t) = [F(t - (l - x)/a) - F(t - (l + x)/a)] / S` (tension positive; the free top
//!   reflects the wave with the opposite sign), with the half-sine pulse
//!   `F(t) = p sin(pi t / tau)` on `(0, tau)` as its usual drive.
//!
//! The values are the paper's, not fitted; the functions allocate nothing in a time loop.

use crate::excitation::{Excitation, ExcitationError, ExcitationSpec, PiecewisePolynomial};
use crate::excitation::{PolyPiece, SpecContext};
use crate::model::{DrillString, Section};

pub use crate::excitation::spec::{PAPER_COEFFICIENTS, PAPER_PERIOD_S, PAPER_TAU_S};

/// Cross-section area of the paper's rod, m².
pub const PAPER_AREA_M2: f64 = 0.0057;
/// Density of the paper's rod, kg/m³.
pub const PAPER_DENSITY_KG_M3: f64 = 7850.0;
/// Young's modulus of the paper's rod, Pa.
pub const PAPER_YOUNGS_MODULUS_PA: f64 = 2.06e11;

/// The paper's section (Table 1) of length `length_m`.
pub fn paper_section(length_m: f64) -> Section {
    Section {
        length_m,
        area_m2: PAPER_AREA_M2,
        density_kg_m3: PAPER_DENSITY_KG_M3,
        youngs_modulus_pa: PAPER_YOUNGS_MODULUS_PA,
    }
}

/// The paper's uniform rod of length `length_m`.
pub fn paper_rod(length_m: f64) -> DrillString {
    DrillString::uniform(paper_section(length_m))
}

/// Bar wave speed of the paper's rod `sqrt(E / rho)`, m/s (computed, not rounded).
pub fn paper_wave_speed_m_s() -> f64 {
    (PAPER_YOUNGS_MODULUS_PA / PAPER_DENSITY_KG_M3).sqrt()
}

/// The paper's pulse as a periodic piecewise polynomial (the printed quartic, not clipped).
pub fn paper_pulse_polynomial() -> PiecewisePolynomial {
    PiecewisePolynomial {
        period_s: Some(PAPER_PERIOD_S),
        pieces: vec![PolyPiece {
            t_start_s: 0.0,
            t_end_s: PAPER_TAU_S,
            coeffs: PAPER_COEFFICIENTS.to_vec(),
        }],
    }
}

/// The paper's pulse as an [`Excitation`]; `positive_part_only` clips the printed quartic's
/// small negative ends (as the benches and `kind = "paper"` with that flag do).
pub fn paper_pulse(positive_part_only: bool) -> Result<Excitation, ExcitationError> {
    ExcitationSpec::Paper {
        coefficients: PAPER_COEFFICIENTS.to_vec(),
        tau_s: PAPER_TAU_S,
        period_s: PAPER_PERIOD_S,
        positive_part_only,
    }
    .build(&SpecContext {
        file: std::path::Path::new("(reference)"),
        key_prefix: "excitation",
    })
}

/// The half-sine pulse `F(t) = peak sin(pi t / tau)` on `(0, tau)`, zero elsewhere, N.
pub fn half_sine(peak_n: f64, tau_s: f64, t_s: f64) -> f64 {
    if t_s > 0.0 && t_s < tau_s {
        peak_n * (std::f64::consts::PI * t_s / tau_s).sin()
    } else {
        0.0
    }
}

/// d'Alembert's stress at depth `x_m` and time `t_s` in a free rod of length `l_m`, wave speed
/// `a_m_s` and area `area_m2` driven at the bottom by `f` (zero before `t = 0`); exact while
/// `t < 2 l / a` (see the module doc), Pa.
pub fn dalembert_stress(
    f: &dyn Fn(f64) -> f64,
    l_m: f64,
    a_m_s: f64,
    area_m2: f64,
    x_m: f64,
    t_s: f64,
) -> f64 {
    let g = |s: f64| if s > 0.0 { f(s) } else { 0.0 };
    (g(t_s - (l_m - x_m) / a_m_s) - g(t_s - (l_m + x_m) / a_m_s)) / area_m2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_rod_has_the_papers_wave_speed_and_pulse() {
        // a = sqrt(2.06e11 / 7850) = 5122.70 m/s (docs/physics.md §1, to the printed 0.01).
        assert!((paper_wave_speed_m_s() - 5122.70).abs() < 0.005);
        let s = paper_section(128.07);
        assert_eq!(s.wave_speed_m_s(), paper_wave_speed_m_s());
        // The polynomial and the excitation agree inside the pulse, and repeat with T. `t + T`
        // is rounded to ~T eps = 1e-17 s; with |dF/dt| < 1e11 N/s that moves F by < 1e-6 N,
        // below 1e-10 of the forces here (> 1e4 N).
        let p = paper_pulse_polynomial();
        let e = paper_pulse(false).unwrap();
        for t in [1e-5, 1e-4, 2e-4, 3e-4] {
            let f = p.eval(t);
            assert!(f > 1e4, "{f}");
            assert!((f - p.eval(t + PAPER_PERIOD_S)).abs() <= 1e-10 * f);
            assert!((p.eval(t) - e.force(t)).abs() <= 1e-9 * p.eval(t).abs());
        }
    }

    #[test]
    fn dalembert_is_the_incident_wave_then_its_reflection() {
        let (l, a, s) = (100.0, 5000.0, 0.01);
        let f = |t: f64| half_sine(1e5, 1e-3, t);
        // Mid-pulse at the bottom: only the incident wave, F / S = 1e7 Pa (a few roundings).
        let at_bottom = dalembert_stress(&f, l, a, s, l, 0.5e-3);
        assert!((at_bottom - 1e5 / s).abs() <= 1e-12 * 1e7, "{at_bottom}");
        // At the free top the incident and reflected waves cancel exactly (same argument).
        let at_top = dalembert_stress(&f, l, a, s, 0.0, l / a + 0.5e-3);
        assert_eq!(at_top, 0.0);
        // A quarter of the way up, before the reflection arrives: the incident wave alone.
        let x = 75.0;
        let t = (l - x) / a + 0.25e-3;
        let expected = half_sine(1e5, 1e-3, 0.25e-3) / s;
        assert!((dalembert_stress(&f, l, a, s, x, t) - expected).abs() <= 1e-12 * 1e7);
    }
}
