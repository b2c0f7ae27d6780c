//! What `dthsim check` prints about `[blow_timing]` (docs/physics.md §3.1): the seed, each
//! variability with its units, the mean impact energy of a contact run `E0 E[a²]`, and the
//! probability per blow that the jitter puts a blow at or before the previous one (a contact
//! run then launches it one step after the previous launch; a prescribed train sorts the blows
//! and superposes their pulses).
//!
//! ```text
//! E[a²] = (1 + s_a²)(1 - G(-1/s_a)) + s_a g(1/s_a)      (a = max(0, 1 + s_a z), z ~ N(0, 1))
//! P(t_{k+1} <= t_k) = G(-T / (sqrt(2) s_t))              (iid jitter: t_{k+1} - t_k ~ N(T, 2 s_t²))
//! ```
//!
//! `g`, `G`: the standard normal density and distribution.

use crate::scenario::Scenario;

/// Standard normal density.
fn density(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// Complementary error function, relative error below 1.2e-7 everywhere (the Chebyshev fit of
/// Numerical Recipes' `erfcc`).
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// Standard normal distribution `G(z)`.
pub fn normal_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

/// `E[a²]` of the amplitude factor `a = max(0, 1 + s_a z)` (docs/physics.md §3.1).
pub fn amplitude_second_moment(s_a: f64) -> f64 {
    if s_a <= 0.0 {
        return 1.0;
    }
    (1.0 + s_a * s_a) * (1.0 - normal_cdf(-1.0 / s_a)) + s_a * density(1.0 / s_a)
}

/// Probability per blow that iid jitter of standard deviation `s_t` puts a blow at or before
/// the previous one on a grid of period `period_s` (0 without jitter).
pub fn swap_probability(period_s: f64, s_t: f64) -> f64 {
    if s_t <= 0.0 {
        return 0.0;
    }
    normal_cdf(-period_s / (std::f64::consts::SQRT_2 * s_t))
}

/// The lines of `dthsim check` about `[blow_timing]`.
pub fn blow_timing_lines(s: &Scenario) -> Vec<String> {
    let Some(j) = s.blow_timing else {
        return vec![
            "blow timing: regular ([blow_timing] not given): every blow on the grid of the period"
                .into(),
        ];
    };
    let period = match &s.contact {
        Some(c) => Some(c.period_s),
        None => s.excitation.period_s(),
    };
    let what = if s.contact.is_some() {
        "impact velocity"
    } else {
        "force amplitude"
    };
    let mut out = vec![format!(
        "blow timing: seed {}; blow_time_std_s = {:e} s (independent jitter of each blow); period_walk_std_s = {:e} s per blow (random walk of the period); amplitude_cv = {} (of the {what}); f0_rate_hz_per_s = {} Hz/s (linear change of f0)",
        j.seed, j.time_jitter_s, j.period_walk_s, j.amplitude_scatter, j.f0_drift_hz_per_s
    )];
    let ea2 = amplitude_second_moment(j.amplitude_scatter);
    match &s.contact {
        Some(c) => {
            let e0 = 0.5 * c.piston.mass_kg() * c.impact_velocity_m_s.powi(2);
            out.push(format!(
                "blow timing: impact energy per blow a_k² E0, E0 = m v0²/2 = {e0:.4e} J; expected E0 E[a²] = {:.4e} J (E[a²] = {ea2:.6}, docs/physics.md §3.1)",
                e0 * ea2
            ));
        }
        None => out.push(format!(
            "blow timing: mean square amplitude factor E[a²] = {ea2:.6} (docs/physics.md §3.1)"
        )),
    }
    if let Some(t) = period {
        let p = swap_probability(t, j.time_jitter_s);
        let then = if s.contact.is_some() {
            "launched one step after the previous launch"
        } else {
            "sorted, its pulse superposed"
        };
        out.push(format!(
            "blow timing: probability per blow that the jitter puts a blow at or before the previous one, G(-T / (sqrt(2) s_t)) with T = {t:e} s: {p:.3e} ({then})"
        ));
    }
    out
}

/// Appends [`blow_timing_lines`] to the `check` report, one line each.
pub fn write_blow_timing(w: &mut String, s: &Scenario) {
    for line in blow_timing_lines(s) {
        w.push_str(&line);
        w.push('\n');
    }
}
