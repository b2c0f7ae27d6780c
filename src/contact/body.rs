//! One body of the percussive train (piston or bit), integrated with the average-acceleration
//! Newmark method (`beta = 1/4`, `gamma = 1/2`), the same scheme as the string, so that the
//! coupled discrete energy balance stays exact for linear parts:
//!
//! ```text
//! M a_{n+1} + K u_{n+1} = e_top F_top + e_bot F_bot
//! u_{n+1} = u* + beta dt² a_{n+1},  u* = u_n + dt v_n + dt² (1/2 - beta) a_n
//! v_{n+1} = v* + gamma dt a_{n+1},  v* = v_n + dt (1 - gamma) a_n
//! ```
//!
//! A rigid mass is the one-node case (`M = [m]`, `K = [0]`). A rod uses linear two-node bar
//! elements with consistent mass (docs/physics.md §6). Within a step the end displacements are
//! affine in the two end forces: `u_end = base + beta dt² (S^-1 e_top F_top + S^-1 e_bot F_bot)`
//! with `S = M + beta dt² K` factorised once.

use super::spec::BodySpec;
use crate::solver::{Tri, TriLdl};

const BETA: f64 = 0.25;
const GAMMA: f64 = 0.5;

/// A body and its Newmark state.
#[derive(Debug, Clone)]
pub(crate) struct Body {
    m: Tri,
    k: Tri,
    s: TriLdl,
    dt: f64,
    /// Columns `S^-1 e_top`, `S^-1 e_bot`.
    g_top: Vec<f64>,
    g_bot: Vec<f64>,
    pub(crate) u: Vec<f64>,
    pub(crate) v: Vec<f64>,
    a: Vec<f64>,
    // step scratch: predictor and the zero-force acceleration
    us: Vec<f64>,
    vs: Vec<f64>,
    a0: Vec<f64>,
    total_mass_kg: f64,
    /// Axial stiffness `E A` (N) and element length `h` (m) of a rod's elements (`None` for a
    /// rigid mass).
    element: Option<(f64, f64)>,
}

/// Affine response of one end node within a step: `u = u0 + ct F_top + cb F_bot`,
/// `v = v0 + (gamma / (beta dt)) (u - u0)`.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct EndResponse {
    pub u0: f64,
    pub v0: f64,
    pub c_top: f64,
    pub c_bot: f64,
}

impl Body {
    /// Builds the body for time step `dt_s` (the rod's mesh is chosen from it when not given).
    pub(crate) fn new(spec: &BodySpec, dt_s: f64) -> Option<Self> {
        let mut element = None;
        let (m, k) = match *spec {
            BodySpec::Rigid { mass_kg } => (
                Tri {
                    diag: vec![mass_kg],
                    off: vec![],
                },
                Tri::zeros(1),
            ),
            BodySpec::Rod {
                length_m,
                area_m2,
                density_kg_m3,
                youngs_modulus_pa,
                elements,
            } => {
                let a = (youngs_modulus_pa / density_kg_m3).sqrt();
                let ne = elements.unwrap_or_else(|| {
                    // Courant number 1/sqrt(2): h = sqrt(2) a dt.
                    ((length_m / (std::f64::consts::SQRT_2 * a * dt_s)).round() as usize)
                        .clamp(1, 100_000)
                });
                let h = length_m / ne as f64;
                element = Some((youngs_modulus_pa * area_m2, h));
                let (me, ke) = (
                    density_kg_m3 * area_m2 * h / 6.0,
                    youngs_modulus_pa * area_m2 / h,
                );
                let mut m = Tri::zeros(ne + 1);
                let mut k = Tri::zeros(ne + 1);
                for e in 0..ne {
                    m.diag[e] += 2.0 * me;
                    m.diag[e + 1] += 2.0 * me;
                    m.off[e] += me;
                    k.diag[e] += ke;
                    k.diag[e + 1] += ke;
                    k.off[e] -= ke;
                }
                (m, k)
            }
        };
        let n = m.n();
        let s = TriLdl::new(&Tri::combine(1.0, &m, BETA * dt_s * dt_s, &k))?;
        let mut g_top = vec![0.0; n];
        g_top[0] = 1.0;
        s.solve_in_place(&mut g_top);
        let mut g_bot = vec![0.0; n];
        g_bot[n - 1] = 1.0;
        s.solve_in_place(&mut g_bot);
        Some(Self {
            m,
            k,
            s,
            dt: dt_s,
            g_top,
            g_bot,
            u: vec![0.0; n],
            v: vec![0.0; n],
            a: vec![0.0; n],
            us: vec![0.0; n],
            vs: vec![0.0; n],
            a0: vec![0.0; n],
            total_mass_kg: spec.mass_kg(),
            element,
        })
    }

    /// `(E A, h)` of a rod's elements, N and m (`None` for a rigid mass).
    pub(crate) fn element(&self) -> Option<(f64, f64)> {
        self.element
    }

    /// Number of nodes (1 for a rigid mass).
    pub(crate) fn nodes(&self) -> usize {
        self.u.len()
    }

    /// Predictor and zero-force acceleration of the coming step; returns the top and bottom
    /// end responses.
    pub(crate) fn predict(&mut self) -> (EndResponse, EndResponse) {
        let dt = self.dt;
        let n = self.nodes();
        let c_u = dt * dt * (0.5 - BETA);
        let c_v = dt * (1.0 - GAMMA);
        for i in 0..n {
            self.us[i] = self.u[i] + dt * self.v[i] + c_u * self.a[i];
            self.vs[i] = self.v[i] + c_v * self.a[i];
        }
        self.k.mul_into(&self.us, &mut self.a0);
        for x in self.a0.iter_mut() {
            *x = -*x;
        }
        self.s.solve_in_place(&mut self.a0);
        let bd = BETA * dt * dt;
        let end = |i: usize| EndResponse {
            u0: self.us[i] + bd * self.a0[i],
            v0: self.vs[i] + GAMMA * dt * self.a0[i],
            c_top: bd * self.g_top[i],
            c_bot: bd * self.g_bot[i],
        };
        (end(0), end(n - 1))
    }

    /// `gamma / (beta dt)`: velocity change per displacement change at an end within a step.
    pub(crate) fn velocity_per_displacement(&self) -> f64 {
        GAMMA / (BETA * self.dt)
    }

    /// Completes the step predicted by [`Body::predict`] with the end forces (along +x).
    pub(crate) fn commit(&mut self, f_top: f64, f_bot: f64) {
        let dt = self.dt;
        let bd = BETA * dt * dt;
        for i in 0..self.nodes() {
            let a = self.a0[i] + self.g_top[i] * f_top + self.g_bot[i] * f_bot;
            self.a[i] = a;
            self.u[i] = self.us[i] + bd * a;
            self.v[i] = self.vs[i] + GAMMA * dt * a;
        }
    }

    /// Kinetic plus strain energy, J.
    pub(crate) fn energy_j(&self) -> f64 {
        0.5 * self.m.bilinear(&self.v, &self.v) + 0.5 * self.k.bilinear(&self.u, &self.u)
    }

    /// Momentum `1^T M v`, N s.
    pub(crate) fn momentum_n_s(&self) -> f64 {
        let mut p = 0.0;
        let n = self.nodes();
        for i in 0..n {
            p += self.m.diag[i] * self.v[i];
            if i + 1 < n {
                p += self.m.off[i] * (self.v[i] + self.v[i + 1]);
            }
        }
        p
    }

    /// Resets the body to an unstrained translation `u = offset` everywhere, moving at `v`
    /// with zero acceleration (no end forces).
    pub(crate) fn launch(&mut self, offset_m: f64, velocity_m_s: f64) {
        self.u.fill(offset_m);
        self.v.fill(velocity_m_s);
        self.a.fill(0.0);
    }

    /// Total mass, kg.
    pub(crate) fn mass_kg(&self) -> f64 {
        self.total_mass_kg
    }
}
