//! FE steady state in the frequency domain: for each harmonic `Omega = n w` of the force,
//! `(K - Omega² M + i Omega C) U_n = b F_n`, solved in the coordinates of the complete set of FE
//! modes with the constant modal ratio `zeta` (the same mesh, mass matrix and damping as a
//! time-domain run, but exact in time):
//!
//! `U_n = sum_j phi_j phi_j(bottom) F_n / (omega_j² - Omega² + 2 i zeta omega_j Omega)`,
//!
//! rigid-body mode left out (relative motion), `F_n = a_n - i b_n` (so that
//! `F(t) = a0 + sum Re(F_n e^{i n w t})`). The mean `a0` gives the inertia-relieved quasi-static
//! part `sum_j phi_j phi_j(bottom) a0 / omega_j²`. Comparing a time-domain steady state with
//! this separates the time-integration error from the spatial error.
//!
//! With `warp_dt = Some(dt)` the transfer function is evaluated at the warped frequency
//! `Omega' = (2/dt) tan(Omega dt / 2)`: the exact steady state of the average acceleration method
//! (the trapezoidal rule, i.e. the bilinear map `s = (2/dt)(z-1)/(z+1)`) at the step times, for a
//! force sampled at the steps. A time-domain run must then agree with it up to its decayed
//! transient and rounding: a check of the time loop itself.

use nalgebra::Complex;

use crate::analytic::Phasors;
use crate::excitation::FourierSeries;
use crate::modal::FeModes;
use crate::model::FeModel;

/// A linear functional of the nodal displacement vector: a row `r` with value `r . u`.
#[derive(Debug, Clone)]
pub struct Functional {
    /// `(dof, weight)` pairs.
    pub terms: Vec<(usize, f64)>,
}

impl Functional {
    /// Stress `E du/dx` at depth `x_m`, interpolated between element midpoints like the
    /// solver's probes (`Mesh::stress_weights`); `None` outside the string.
    pub fn stress_at(model: &FeModel, x_m: f64) -> Option<Self> {
        let mut terms = vec![];
        for (e, w) in model.mesh().stress_weights(x_m)? {
            if w == 0.0 {
                continue;
            }
            let el = model.mesh().elements()[e];
            let g = w * el.youngs_modulus_pa / el.length_m;
            if let Some(d) = model.pattern().dof_of_node(e + 1) {
                terms.push((d, g));
            }
            if let Some(d) = model.pattern().dof_of_node(e) {
                terms.push((d, -g));
            }
        }
        Some(Self { terms })
    }
    /// Displacement at depth `x_m` (linear interpolation).
    pub fn displacement_at(model: &FeModel, x_m: f64) -> Option<Self> {
        let (e, xi) = model.mesh().locate(x_m)?;
        let mut terms = vec![];
        if let Some(d) = model.pattern().dof_of_node(e) {
            terms.push((d, 1.0 - xi));
        }
        if let Some(d) = model.pattern().dof_of_node(e + 1) {
            terms.push((d, xi));
        }
        Some(Self { terms })
    }
    fn of_mode(&self, modes: &FeModes, j: usize) -> f64 {
        let phi = modes.shapes();
        self.terms.iter().map(|&(d, w)| w * phi[(d, j)]).sum()
    }
}

/// The periodic steady response of `what` (relative to the rigid-body motion) as phasors.
pub fn fe_steady_phasors(
    model: &FeModel,
    modes: &FeModes,
    zeta: f64,
    series: &FourierSeries,
    what: &Functional,
    warp_dt: Option<f64>,
) -> Phasors {
    let bottom = model.bottom_dof();
    let phi = modes.shapes();
    let w0 = series.omega_rad_s;
    let elastic: Vec<(f64, f64)> = (0..modes.count())
        .filter(|&j| Some(j) != modes.rigid_body())
        .map(|j| {
            (
                modes.omega_rad_s()[j],
                what.of_mode(modes, j) * phi[(bottom, j)],
            )
        })
        .collect();
    let mean = elastic.iter().map(|(w, g)| g * series.a0 / (w * w)).sum();
    let harmonics = (0..series.a.len())
        .map(|k| {
            let om_true = (k + 1) as f64 * w0;
            let om = match warp_dt {
                Some(dt) => 2.0 / dt * (om_true * dt / 2.0).tan(),
                None => om_true,
            };
            let f = Complex::new(series.a[k], -series.b[k]);
            let mut h = Complex::new(0.0, 0.0);
            for &(w, g) in &elastic {
                h += Complex::new(g, 0.0) / Complex::new(w * w - om * om, 2.0 * zeta * w * om);
            }
            h * f
        })
        .collect();
    Phasors {
        omega_rad_s: w0,
        mean,
        harmonics,
    }
}
