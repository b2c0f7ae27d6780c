//! The FE counterpart of the length map (`method = "fe_frequency"`): the periodic steady state
//! of the scenario's own FE model, harmonic by harmonic, for strings the closed form of
//! [`super::engine`] does not cover (several sections, a fixed or spring top) and to see the
//! mesh's effect on the map.
//!
//! For harmonic `Omega = n w` of the force series (`F_n = a_n - i b_n`, docs/physics.md §3) the
//! complex tridiagonal system
//!
//! ```text
//! (K* - Omega² M + i Omega C) U_n = e_bottom F_n
//! ```
//!
//! is solved directly (Gaussian elimination with partial pivoting, `O(N)` per harmonic), with
//! the damping of the scenario: a constant modal ratio `zeta` as the hysteretic stiffness
//! `K* = (1 + 2 i zeta) K` (the same model as the closed-form map: every mode loses
//! `2 zeta` at its own resonance), Rayleigh `C = alpha M + beta K`, or the top dashpot of a
//! spring top. Responses are relative to the rigid-body motion for a free top
//! (`U - 1 (1^T M U) / m`); stresses are `E* du/dx` (the axial force over the area, damping
//! stress included, as in the closed form), interpolated between element midpoints like the
//! solver's probes. The mean `a0` gives the inertia-relieved static part
//! `K u = a0 (e_bottom - M 1 / m)`.
//!
//! The swept length is the total string length: the top section (`string.sections[0]`, the
//! drill pipe added as the hole deepens) takes the change, the sections below it are kept.
//! The mesh and top boundary are those `dthsim check` prints for the case; the mass matrix is
//! the scenario's `mesh.mass`, or when that is automatic the mixed (fourth-order) one: this
//! solution is exact in time, so the consistent mass's stiffness error (which the time-domain
//! scheme's period error cancels, docs/physics.md §6) would be left uncancelled.

use nalgebra::Complex;

use super::engine::{LengthResponse, MapSettings};
use super::fft::Fft;
use super::SweepError;
use crate::case::Case;
use crate::discretisation::scenario_plan;
use crate::excitation::FourierSeries;
use crate::model::{FeModel, TopBoundary};
use crate::scenario::{Damping, Scenario};
use crate::solver::Tri;
use crate::validation::frequency::Functional;

type C64 = Complex<f64>;

/// The scenario at total string length `length_m` (the top section takes the change).
pub fn scenario_at_length(base: &Scenario, length_m: f64) -> Result<Scenario, SweepError> {
    let below: f64 = base.string.sections()[1..].iter().map(|s| s.length_m).sum();
    let top = length_m - below;
    if !(top.is_finite() && top > 0.0) {
        return Err(SweepError::invalid(
            "lengths",
            length_m,
            format!(
                "> {below} m, the sections below the top one (the top section takes the change of length)"
            ),
        ));
    }
    let value = toml::Value::Float(top);
    super::time_domain::derived_scenario(base, &[("string.sections[0].length_m", &value)])
}

/// Solves the complex tridiagonal system `(sub, diag, sup) x = b` in place of `b` (Gaussian
/// elimination with partial pivoting; `sub[i]` is row `i + 1`, column `i`; `sup2` is scratch
/// of length `n` for the second super-diagonal the row swaps create). Returns `false` if a
/// pivot vanishes or the solution is not finite.
fn solve_tridiagonal(
    sub: &mut [C64],
    diag: &mut [C64],
    sup: &mut [C64],
    sup2: &mut [C64],
    b: &mut [C64],
) -> bool {
    let n = diag.len();
    sup2.fill(C64::new(0.0, 0.0));
    for i in 0..n.saturating_sub(1) {
        if sub[i].norm() > diag[i].norm() {
            // swap rows i and i + 1
            std::mem::swap(&mut diag[i], &mut sub[i]);
            let (a, c) = (sup[i], diag[i + 1]);
            sup[i] = c;
            diag[i + 1] = a;
            if i + 1 < n - 1 {
                sup2[i] = sup[i + 1];
                sup[i + 1] = C64::new(0.0, 0.0);
            }
            b.swap(i, i + 1);
        }
        if diag[i].norm() == 0.0 {
            return false;
        }
        let m = sub[i] / diag[i];
        diag[i + 1] -= m * sup[i];
        if i + 1 < n - 1 {
            sup[i + 1] -= m * sup2[i];
        }
        let bi = b[i];
        b[i + 1] -= m * bi;
    }
    if diag[n - 1].norm() == 0.0 {
        return false;
    }
    b[n - 1] /= diag[n - 1];
    if n >= 2 {
        let v = (b[n - 2] - sup[n - 2] * b[n - 1]) / diag[n - 2];
        b[n - 2] = v;
    }
    for i in (0..n.saturating_sub(2)).rev() {
        let v = (b[i] - sup[i] * b[i + 1] - sup2[i] * b[i + 2]) / diag[i];
        b[i] = v;
    }
    b.iter().all(|z| z.re.is_finite() && z.im.is_finite())
}

/// `y = A x` for a real tridiagonal `A`.
fn tri_mul(a: &Tri, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; x.len()];
    a.mul_into(x, &mut y);
    y
}

/// Response functionals of one case: probe stress, string points, bottom displacement.
struct Outputs {
    probe: Functional,
    points: Vec<(f64, Functional)>,
    bottom: usize,
}

fn apply(f: &Functional, u: &[C64]) -> C64 {
    f.terms
        .iter()
        .map(|&(d, w)| u[d] * w)
        .fold(C64::new(0.0, 0.0), |a, b| a + b)
}

/// `(min, max)` of the real series with mean `mean` and phasors `g` (`x(t) = mean +
/// sum Re(g_n e^{i n w t})`): sampled on the transform's grid, then the exact extrema by
/// [`super::extremum::exact_extremes`] (issue 17 item 3).
fn extremes_of(fft: &Fft, z: &mut [C64], mean: f64, g: &[C64]) -> (f64, f64) {
    let s = z.len();
    z.fill(C64::new(0.0, 0.0));
    z[0] = C64::new(mean, 0.0);
    for (k, gn) in g.iter().enumerate() {
        let n = k + 1;
        z[n] += 0.5 * gn;
        z[s - n] += 0.5 * gn.conj();
    }
    fft.inverse_in_place(z);
    super::extremum::exact_extremes(mean, g, s, |j| z[j].re)
}

/// A real periodic response `x(t) = mean + sum_n Re(g_n e^{i n w t})`.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicSeries {
    /// The mean.
    pub mean: f64,
    /// Phasors `g_n`, `n = 1..=N`.
    pub g: Vec<C64>,
}

/// The steady-state series of one case of the FE map, before their extremes are taken.
#[derive(Debug, Clone, PartialEq)]
pub struct SteadySeries {
    /// Stress at the probe depth, Pa.
    pub probe_stress: PeriodicSeries,
    /// Bottom displacement (relative to the rigid-body motion for a free top), m.
    pub bottom_displacement: PeriodicSeries,
    /// Stress at the string points `(depth in m, series in Pa)`.
    pub points: Vec<(f64, PeriodicSeries)>,
    /// Probe depth, m.
    pub depth_m: f64,
    /// Elements of the mesh.
    pub elements: usize,
}

/// The steady state of the scenario's FE model at total length `length_m` for the force
/// series `series` (impact frequency `f0_hz` reported as given); every extreme is the exact
/// extremum of its series ([`super::extremum`]).
pub fn evaluate(
    base: &Scenario,
    length_m: f64,
    f0_hz: f64,
    series: &FourierSeries,
    settings: &MapSettings,
) -> Result<(LengthResponse, usize), SweepError> {
    let st = steady_series(base, length_m, series, settings)?;
    let h = st.probe_stress.g.len();
    let samples = match settings.samples_per_period {
        Some(s) => s,
        None => (2 * h + 1).next_power_of_two().max(4),
    };
    let fft = Fft::new(samples).ok_or_else(|| {
        SweepError::invalid(
            "samples_per_period",
            samples,
            "a power of two > 2 x harmonics",
        )
    })?;
    let mut z = vec![C64::new(0.0, 0.0); samples];
    let ext = |z: &mut [C64], p: &PeriodicSeries| extremes_of(&fft, z, p.mean, &p.g);
    let mut r = LengthResponse::at_probe(
        length_m,
        f0_hz,
        st.depth_m,
        ext(&mut z, &st.probe_stress),
        ext(&mut z, &st.bottom_displacement),
    );
    for (x, p) in &st.points {
        r.take_point(*x, ext(&mut z, p));
    }
    Ok((r, st.elements))
}

/// The mean response to the constant force `a0` at `bottom`: inertia-relieved (free top: the
/// rigid-body acceleration `a0 / m` taken off as `M 1 a0 / m`, the top node held, the mean
/// shift removed) or static.
#[allow(clippy::too_many_arguments)]
fn static_mean(
    k: &Tri,
    bottom: usize,
    a0: f64,
    free: bool,
    m_one: &[f64],
    mass_kg: f64,
    length_m: f64,
) -> Result<Vec<f64>, SweepError> {
    let n = k.diag.len();
    let mut rhs: Vec<f64> = vec![0.0; n];
    rhs[bottom] = a0;
    if free {
        for (r, mo) in rhs.iter_mut().zip(m_one) {
            *r -= a0 * mo / mass_kg;
        }
    }
    let mut sub: Vec<C64> = k.off.iter().map(|&v| C64::new(v, 0.0)).collect();
    let mut sup = sub.clone();
    let mut diag: Vec<C64> = k.diag.iter().map(|&v| C64::new(v, 0.0)).collect();
    let mut b: Vec<C64> = rhs.iter().map(|&v| C64::new(v, 0.0)).collect();
    if free {
        // fix the top node (stresses do not depend on which point is held)
        diag[0] = C64::new(1.0, 0.0);
        sup[0] = C64::new(0.0, 0.0);
        sub[0] = C64::new(0.0, 0.0);
        b[0] = C64::new(0.0, 0.0);
    }
    let mut sup2 = vec![C64::new(0.0, 0.0); n];
    if !solve_tridiagonal(&mut sub, &mut diag, &mut sup, &mut sup2, &mut b) {
        return Err(SweepError::invalid(
            "static system",
            length_m,
            "a non-singular stiffness",
        ));
    }
    let mut u: Vec<f64> = b.iter().map(|z| z.re).collect();
    if free {
        let shift = u.iter().zip(m_one).map(|(a, b)| a * b).sum::<f64>() / mass_kg;
        u.iter_mut().for_each(|x| *x -= shift);
    }
    Ok(u)
}

/// The steady-state series of the scenario's FE model at total length `length_m` for the
/// force series `series` (see the module docs).
pub fn steady_series(
    base: &Scenario,
    length_m: f64,
    series: &FourierSeries,
    settings: &MapSettings,
) -> Result<SteadySeries, SweepError> {
    let s = scenario_at_length(base, length_m)?;
    let mut plan = scenario_plan(&s);
    if s.mesh.mass.is_none() {
        // exact in time: the fourth-order mixed mass (the automatic consistent mass relies on
        // the time step's period error to cancel its own, which is absent here)
        plan.mass = crate::model::MassMatrix::Mixed;
    }
    let model: FeModel = Case::with_plan(&s, plan).model;
    let n = model.dof_count();
    let k = Tri::from_csr(model.stiffness());
    let m = Tri::from_csr(model.mass());
    let (loss, alpha, beta) = match s.damping {
        Damping::Modal { ratio } => (2.0 * ratio, 0.0, 0.0),
        Damping::Rayleigh {
            alpha_per_s,
            beta_s,
        } => (0.0, alpha_per_s, beta_s),
        Damping::None => (0.0, 0.0, 0.0),
        Damping::Viscous { .. } => {
            return Err(SweepError::invalid(
                "damping.kind",
                "\"viscous\"",
                "\"modal\" or \"rayleigh\" (or \"none\") for method = \"fe_frequency\"",
            ))
        }
    };
    let top_dashpot = match s.top {
        TopBoundary::Spring { damping_n_s_m, .. } => damping_n_s_m,
        _ => 0.0,
    };
    let free = model.has_rigid_body_mode();
    let mass_kg = model.total_mass_kg();
    let ones = vec![1.0; n];
    let m_one = tri_mul(&m, &ones); // M 1
    let depth_m = settings.depth_fraction * length_m;
    let stress = |x: f64| {
        Functional::stress_at(&model, x)
            .ok_or_else(|| SweepError::invalid("depth", x, format!("within [0, {length_m}] m")))
    };
    let p = settings.string_points;
    let out = Outputs {
        probe: stress(depth_m)?,
        points: (1..=p)
            .map(|j| {
                let x = j as f64 * length_m / p as f64;
                stress(x).map(|f| (x, f))
            })
            .collect::<Result<_, _>>()?,
        bottom: model.bottom_dof(),
    };

    // Mean: the inertia-relieved static response to a0 (free top) or the static one.
    let mean_u = static_mean(&k, out.bottom, series.a0, free, &m_one, mass_kg, length_m)?;
    let mean_c: Vec<C64> = mean_u.iter().map(|&x| C64::new(x, 0.0)).collect();
    let real_of = |f: &Functional| apply(f, &mean_c).re;

    // Harmonics.
    let h = series.a.len().min(settings.harmonics);
    let mut g_probe = Vec::with_capacity(h);
    let mut g_bottom = Vec::with_capacity(h);
    let mut g_points = vec![Vec::with_capacity(h); p];
    let k_star = C64::new(1.0, loss);
    let (mut sub, mut diag, mut sup, mut sup2, mut b) = (
        vec![C64::new(0.0, 0.0); n.saturating_sub(1)],
        vec![C64::new(0.0, 0.0); n],
        vec![C64::new(0.0, 0.0); n.saturating_sub(1)],
        vec![C64::new(0.0, 0.0); n],
        vec![C64::new(0.0, 0.0); n],
    );
    for j in 0..h {
        let om = (j + 1) as f64 * series.omega_rad_s;
        let io = C64::new(0.0, om);
        for ((d, &kd), &md) in diag.iter_mut().zip(&k.diag).zip(&m.diag) {
            *d = k_star * kd - om * om * md + io * (alpha * md + beta * kd);
        }
        if top_dashpot > 0.0 {
            diag[0] += io * top_dashpot;
        }
        for (i, (&ko, &mo)) in k.off.iter().zip(&m.off).enumerate() {
            let v = k_star * ko - om * om * mo + io * (alpha * mo + beta * ko);
            sub[i] = v;
            sup[i] = v;
        }
        b.fill(C64::new(0.0, 0.0));
        b[out.bottom] = C64::new(series.a[j], -series.b[j]);
        if !solve_tridiagonal(&mut sub, &mut diag, &mut sup, &mut sup2, &mut b) {
            return Err(SweepError::invalid(
                "harmonic",
                j + 1,
                "a non-singular dynamic stiffness (undamped resonance?)",
            ));
        }
        if free {
            let rb = b
                .iter()
                .zip(&m_one)
                .fold(C64::new(0.0, 0.0), |a, (u, mo)| a + u * *mo)
                / mass_kg;
            b.iter_mut().for_each(|u| *u -= rb);
        }
        g_probe.push(apply(&out.probe, &b) * k_star);
        g_bottom.push(b[out.bottom]);
        for (g, (_, f)) in g_points.iter_mut().zip(&out.points) {
            g.push(apply(f, &b) * k_star);
        }
    }

    Ok(SteadySeries {
        probe_stress: PeriodicSeries {
            mean: real_of(&out.probe),
            g: g_probe,
        },
        bottom_displacement: PeriodicSeries {
            mean: mean_u[out.bottom],
            g: g_bottom,
        },
        points: g_points
            .into_iter()
            .zip(&out.points)
            .map(|(g, (x, f))| {
                (
                    *x,
                    PeriodicSeries {
                        mean: real_of(f),
                        g,
                    },
                )
            })
            .collect(),
        depth_m,
        elements: model.mesh().element_count(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random complex tridiagonal system with small diagonal (pivoting needed) against a
    /// dense solve.
    #[test]
    fn tridiagonal_solve_with_pivoting_matches_dense_elimination() {
        let n = 9;
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let sub: Vec<C64> = (0..n - 1).map(|_| C64::new(rnd(), rnd())).collect();
        let sup: Vec<C64> = (0..n - 1).map(|_| C64::new(rnd(), rnd())).collect();
        let diag: Vec<C64> = (0..n)
            .map(|_| C64::new(1e-3 * rnd(), 1e-3 * rnd()))
            .collect();
        let x: Vec<C64> = (0..n).map(|_| C64::new(rnd(), rnd())).collect();
        let mut b = vec![C64::new(0.0, 0.0); n];
        for i in 0..n {
            b[i] = diag[i] * x[i];
            if i > 0 {
                b[i] += sub[i - 1] * x[i - 1];
            }
            if i + 1 < n {
                b[i] += sup[i] * x[i + 1];
            }
        }
        let (mut s, mut d, mut u) = (sub.clone(), diag.clone(), sup.clone());
        let mut scratch = vec![C64::new(0.0, 0.0); n];
        assert!(solve_tridiagonal(
            &mut s,
            &mut d,
            &mut u,
            &mut scratch,
            &mut b
        ));
        let err = x
            .iter()
            .zip(&b)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(err < 1e-10, "error {err:e}");
    }
}
