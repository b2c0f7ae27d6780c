//! The continuum string as a stack of uniform sections (hysteretic modulus
//! `E* = E (1 + 2 i zeta)`, free top), by transfer matrices (see
//! [`crate::analytic::energy`] for the matrices): natural frequencies of the undamped
//! free-free stack and the steady stress history over one period at a depth.

use nalgebra::Complex;

use crate::excitation::FourierSeries;
use crate::model::Section;
use crate::sweep::fft::Fft;

type C64 = Complex<f64>;

/// `N(l)` of the undamped stack started with `(U, N) = (1, 0)` at the free top, at angular
/// frequency `w`: zero at a free-free natural frequency.
fn bottom_force(sections: &[Section], w: f64) -> f64 {
    let (mut u, mut f) = (1.0f64, 0.0f64);
    for s in sections {
        let k = w * (s.density_kg_m3 / s.youngs_modulus_pa).sqrt();
        let z = s.youngs_modulus_pa * s.area_m2 * k;
        let (c, sn) = ((k * s.length_m).cos(), (k * s.length_m).sin());
        let u2 = c * u + sn / z * f;
        let f2 = -z * sn * u + c * f;
        let scale = u2.abs().max(f2.abs() / z).max(f64::MIN_POSITIVE);
        (u, f) = (u2 / scale, f2 / scale);
    }
    f
}

/// Natural frequencies in hertz of the elastic free-free modes of the stack below `f_max_hz`
/// (the rigid mode excluded): sign changes of `N(l)` on a grid of a sixteenth of the mean mode
/// spacing `1 / (2 sum_j L_j / a_j)` (the roots of a stack of sections are roughly one spacing
/// apart, so each is bracketed alone), refined by bisection to 1e-12 relative.
/// At most `max_modes` are returned.
pub fn natural_frequencies_hz(sections: &[Section], f_max_hz: f64, max_modes: usize) -> Vec<f64> {
    let l: f64 = sections.iter().map(|s| s.length_m).sum();
    let t_travel: f64 = sections
        .iter()
        .map(|s| s.length_m * (s.density_kg_m3 / s.youngs_modulus_pa).sqrt())
        .sum();
    let mut out = Vec::new();
    if !(l > 0.0 && t_travel > 0.0 && f_max_hz > 0.0) {
        return out;
    }
    // mode spacing of the stack ~ 1 / (2 t_travel)
    let step = 1.0 / (2.0 * t_travel) / 16.0;
    let tau = std::f64::consts::TAU;
    let mut f_lo = step * 0.5;
    let mut v_lo = bottom_force(sections, tau * f_lo);
    while f_lo < f_max_hz && out.len() < max_modes {
        let f_hi = f_lo + step;
        let v_hi = bottom_force(sections, tau * f_hi);
        if v_lo == 0.0 {
            out.push(f_lo);
        } else if v_lo * v_hi < 0.0 {
            let (mut a, mut b, mut va) = (f_lo, f_hi, v_lo);
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                let vm = bottom_force(sections, tau * m);
                if va * vm <= 0.0 {
                    b = m;
                } else {
                    a = m;
                    va = vm;
                }
                if b - a <= 1e-12 * b {
                    break;
                }
            }
            let root = 0.5 * (a + b);
            if root <= f_max_hz {
                out.push(root);
            }
        }
        f_lo = f_hi;
        v_lo = v_hi;
    }
    out
}

/// Steady stress in pascals at depth `x_m` over one period, at the `fft.size()` equal times
/// `t_j = j T / S`, into `out`: harmonics `1..=harmonics` of `series` on the stack with loss
/// `2 zeta`, plus the mean `a0 m_above(x) / (m S(x))` (inertia relief of the free string).
/// `phasors` receives the series `mean + sum_n Re(g_n e^{i n w t})`: `phasors[0]` is the mean
/// (real), `phasors[n]` is `g_n` (for the exact extremes, `crate::sweep::extremum`).
/// Returns `false` if a value is not finite (an overflowing stack: not for any realistic one).
#[allow(clippy::too_many_arguments)]
pub fn stress_period_into(
    sections: &[Section],
    series: &FourierSeries,
    zeta: f64,
    harmonics: usize,
    x_m: f64,
    fft: &Fft,
    z: &mut [C64],
    out: &mut [f64],
    phasors: &mut Vec<C64>,
) -> bool {
    let s_len = fft.size();
    if z.len() != s_len || out.len() != s_len || 2 * harmonics >= s_len {
        return false;
    }
    // section holding x (the last one for x = l), mass above x, area at x
    let total_mass: f64 = sections.iter().map(|s| s.mass_kg()).sum();
    let (mut top, mut mass_above, mut area) = (0.0, 0.0, sections[0].area_m2);
    for s in sections {
        area = s.area_m2;
        if x_m <= top + s.length_m {
            mass_above += s.mass_per_length_kg_m() * (x_m - top).max(0.0);
            break;
        }
        mass_above += s.mass_kg();
        top += s.length_m;
    }
    z.fill(C64::new(0.0, 0.0));
    z[0] = C64::new(series.a0 * mass_above / (total_mass * area), 0.0);
    phasors.clear();
    phasors.push(z[0]);
    for n in 1..=harmonics {
        let big_w = n as f64 * series.omega_rad_s;
        let (mut u, mut f) = (C64::new(1.0, 0.0), C64::new(0.0, 0.0));
        let mut at_x = None;
        let mut top = 0.0;
        for s in sections {
            let e_star = C64::new(s.youngs_modulus_pa, 2.0 * zeta * s.youngs_modulus_pa);
            let k = (C64::new(s.density_kg_m3, 0.0) / e_star).sqrt() * big_w;
            let zz = e_star * s.area_m2 * k;
            let step = |len: f64, u: C64, f: C64| {
                let (c, sn) = ((k * len).cos(), (k * len).sin());
                (c * u + sn / zz * f, -zz * sn * u + c * f)
            };
            if at_x.is_none() && x_m <= top + s.length_m {
                at_x = Some(step(x_m - top, u, f).1);
            }
            (u, f) = step(s.length_m, u, f);
            top += s.length_m;
        }
        let c_n = C64::new(series.a[n - 1], -series.b[n - 1]);
        let g = c_n * at_x.unwrap_or(f) / f / area;
        if !(g.re.is_finite() && g.im.is_finite()) {
            return false;
        }
        z[n] += 0.5 * g;
        z[s_len - n] += 0.5 * g.conj();
        phasors.push(g);
    }
    fft.inverse_in_place(z);
    for (o, v) in out.iter_mut().zip(z.iter()) {
        *o = v.re;
    }
    true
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

    /// The uniform free-free rod: `f_i = i a / (2 l)`, also when split into two pieces.
    #[test]
    fn uniform_frequencies_are_i_a_over_2l() {
        let a = (2.06e11f64 / 7850.0).sqrt();
        let mut b = rod(50.0);
        b.length_m = 78.07;
        for stack in [vec![rod(128.07)], vec![rod(50.0), b]] {
            let f = natural_frequencies_hz(&stack, 200.0, 100);
            assert_eq!(f.len(), (200.0 * 2.0 * 128.07 / a) as usize);
            for (i, fi) in f.iter().enumerate() {
                let exact = (i + 1) as f64 * a / (2.0 * 128.07);
                assert!((fi - exact).abs() <= 1e-9 * exact, "{i}: {fi} vs {exact}");
            }
        }
    }

    /// The stress history of a uniform rod split into two sections equals the sweep engine's
    /// closed form (same hysteretic model; rounding of 500 harmonics, ~1e-12 of the amplitude).
    #[test]
    fn stress_history_matches_the_closed_form_map() {
        use crate::sweep::{HystereticMap, MapSettings};
        let pp = crate::excitation::PiecewisePolynomial {
            period_s: Some(0.05),
            pieces: vec![crate::excitation::PolyPiece {
                t_start_s: 0.0,
                t_end_s: 3.5e-4,
                coeffs: vec![-22086.49, 1.35e10, -9.08e13, 2.13e17, -1.81e20],
            }],
        };
        let series = pp.fourier_series(500).unwrap();
        let l = 120.91;
        let map =
            HystereticMap::new(&rod(l), &series, 0.001, &MapSettings::with_harmonics(500)).unwrap();
        let mut ws = map.workspace();
        let s = map.samples_per_period();
        let mut want = vec![0.0; s];
        let fft = Fft::new(s).unwrap();
        let mut z = vec![C64::new(0.0, 0.0); s];
        let mut got = vec![0.0; s];
        let mut b = rod(50.0);
        b.length_m = l - 50.0;
        for x in [10.0, 36.27, 83.1, 119.0] {
            map.stress_period_into(l, x, &mut ws, &mut want).unwrap();
            assert!(stress_period_into(
                &[rod(50.0), b],
                &series,
                0.001,
                500,
                x,
                &fft,
                &mut z,
                &mut got,
                &mut Vec::new()
            ));
            let amp = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let err = want
                .iter()
                .zip(&got)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(err <= 1e-9 * amp, "x {x}: {err} of {amp}");
        }
    }
}
