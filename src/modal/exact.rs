//! Exact natural frequencies of a uniform rod of length `l`, wave speed `a = sqrt(E / rho)`,
//! axial stiffness `E S`, free at the bottom.
//!
//! * free top (paper Eqs. 15, 26): `f_i = i a / (2 l)`, `i = 1, 2, ...` (the rigid-body mode
//!   `f_0 = 0` is not listed);
//! * fixed top: `f_i = (2 i - 1) a / (4 l)`;
//! * spring `k` to the rig: `u = cos(kappa x) + B sin(kappa x)`, and the conditions
//!   `E S u_x(0) = k u(0)`, `u_x(l) = 0` give `E S kappa tan(kappa l) = k`; root `i` lies in
//!   `((i - 1) pi, (i - 1/2) pi)` in `kappa l` and is found by bisection.

use crate::model::{Section, TopBoundary};

/// The first `count` elastic natural frequencies in Hz of the uniform rod `rod` (its
/// `length_m` is the whole string's length), free at the bottom, with the given top.
pub fn exact_frequencies_hz(rod: &Section, top: TopBoundary, count: usize) -> Vec<f64> {
    let a = rod.wave_speed_m_s();
    let l = rod.length_m;
    let to_hz = |kl: f64| kl * a / (2.0 * std::f64::consts::PI * l);
    let pi = std::f64::consts::PI;
    (1..=count)
        .map(|i| {
            let i = i as f64;
            match top {
                TopBoundary::Free => i * a / (2.0 * l),
                TopBoundary::Fixed => (2.0 * i - 1.0) * a / (4.0 * l),
                TopBoundary::Spring { stiffness_n_m, .. } => {
                    // g(z) = z tan z - k l / (E S), z = kappa l, increasing on each branch.
                    let beta = stiffness_n_m * l / rod.axial_stiffness_n();
                    let g = |z: f64| z * z.tan() - beta;
                    let (mut lo, mut hi) = ((i - 1.0) * pi, (i - 0.5) * pi);
                    // Stay inside the branch: g(lo) <= 0, g -> +inf at hi.
                    lo += 1e-15 * hi.max(1.0);
                    hi -= 1e-12 * hi.max(1.0);
                    for _ in 0..200 {
                        let mid = 0.5 * (lo + hi);
                        if g(mid) > 0.0 {
                            hi = mid;
                        } else {
                            lo = mid;
                        }
                    }
                    to_hz(0.5 * (lo + hi))
                }
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper(l: f64) -> Section {
        crate::reference::paper_section(l)
    }

    #[test]
    fn free_free_fundamental_is_2561_over_l() {
        let f = exact_frequencies_hz(&paper(128.07), TopBoundary::Free, 3);
        // a/2 = 2561.35 m/s (docs/physics.md §1); 2561.35 / 128.07 = 20.000 Hz.
        assert!((f[0] - 2561.35 / 128.07).abs() < 1e-3, "{}", f[0]);
        assert!((f[2] - 3.0 * f[0]).abs() < 1e-9);
    }

    #[test]
    fn spring_top_tends_to_free_and_fixed_limits() {
        let rod = paper(100.0);
        let free = exact_frequencies_hz(&rod, TopBoundary::Free, 4);
        let fixed = exact_frequencies_hz(&rod, TopBoundary::Fixed, 4);
        let soft = exact_frequencies_hz(
            &rod,
            TopBoundary::Spring {
                stiffness_n_m: 1e-3,
                damping_n_s_m: 0.0,
            },
            4,
        );
        let stiff = exact_frequencies_hz(
            &rod,
            TopBoundary::Spring {
                stiffness_n_m: 1e16,
                damping_n_s_m: 0.0,
            },
            4,
        );
        // Soft spring: root 1 is the spring-mass mode near 0, root i+1 is near free mode i.
        for i in 0..3 {
            assert!((soft[i + 1] - free[i]).abs() / free[i] < 1e-6);
        }
        for i in 0..4 {
            assert!((stiff[i] - fixed[i]).abs() / fixed[i] < 1e-4);
        }
    }
}
