//! Shared set-up of the benches: the paper's rod (Table 1), its FE systems in physical and modal
//! coordinates, and the paper's pulse (Eq. 22) sampled at the step times.

#![allow(dead_code)]

use dthsim::excitation::Excitation;
use dthsim::model::{DrillString, FeModel, MassMatrix, Mesh, MeshResolution, TopBoundary};
use dthsim::solver::{LinearSystem, Tri};

/// String length of the benches, m (the paper's non-resonant case L4).
pub const LENGTH_M: f64 = 60.0;
/// Rayleigh coefficients: zeta = 0.001 at 20 Hz and about 0.001 at 2 kHz
/// (`zeta = alpha / (2 w) + beta w / 2`).
pub const RAYLEIGH_ALPHA_PER_S: f64 = 0.2488;
/// See [`RAYLEIGH_ALPHA_PER_S`].
pub const RAYLEIGH_BETA_S: f64 = 1.576e-7;
/// Constant modal damping ratio (paper Table 1).
pub const ZETA: f64 = 0.001;

/// The paper's section (Table 1) of length `length_m`.
pub use dthsim::reference::paper_section as section;

/// Bar wave speed `sqrt(E / rho)`, m/s.
pub fn wave_speed_m_s() -> f64 {
    section(1.0).wave_speed_m_s()
}

/// Free-free FE model of the bench rod with `elements` elements.
pub fn model(elements: usize, mass: MassMatrix) -> FeModel {
    FeModel::new(
        Mesh::build(
            &DrillString::uniform(section(LENGTH_M)),
            MeshResolution::Elements(elements),
        ),
        mass,
        TopBoundary::Free,
    )
}

/// Physical-coordinates system as `src/solver/driver.rs` assembles it: `C = alpha M + beta K`
/// (or zero), unit load shape at the bottom DOF, no feed force.
pub fn physical_system(model: &FeModel, rayleigh: Option<(f64, f64)>) -> LinearSystem {
    let n = model.dof_count();
    let m = Tri::from_csr(model.mass());
    let k = Tri::from_csr(model.stiffness());
    let c = match rayleigh {
        Some((alpha, beta)) => Tri::combine(alpha, &m, beta, &k),
        None => Tri::zeros(n),
    };
    let mut b = vec![0.0; n];
    b[model.bottom_dof()] = 1.0;
    LinearSystem {
        m,
        c,
        k,
        b,
        f_const: vec![0.0; n],
    }
}

/// Modal-coordinates system of the consistent-mass uniform chain with constant modal damping
/// `zeta`, built from the chain's closed-form eigenvalues instead of an eigensolver (a 100 000
/// element decomposition is out of reach of a bench): `omega_j² = (12 a² / h²) (1 - cos t) /
/// (2 + cos t)`, `t = j pi / N`, with the free-free shapes `cos(j pi x / l)` sampled at the
/// nodes (exact eigenvectors of the uniform chain), mass-normalised with the continuous factor
/// `sqrt(2 / m)` (the load values do not change the cost of a step). Structure as in the driver:
/// `M = I`, `C = diag(2 zeta omega)` (0 for the rigid mode), `K = diag(omega²)`.
pub fn modal_system(elements: usize, zeta: f64) -> LinearSystem {
    let n = elements + 1;
    let sec = section(LENGTH_M);
    let h = LENGTH_M / elements as f64;
    let a = sec.wave_speed_m_s();
    let mass = sec.mass_kg();
    let mut k = Tri::zeros(n);
    let mut c = Tri::zeros(n);
    let mut b = vec![0.0; n];
    for (j, ((kj, cj), bj)) in k
        .diag
        .iter_mut()
        .zip(c.diag.iter_mut())
        .zip(b.iter_mut())
        .enumerate()
    {
        let t = j as f64 * std::f64::consts::PI / elements as f64;
        let w2 = 12.0 * a * a / (h * h) * (1.0 - t.cos()) / (2.0 + t.cos());
        *kj = w2;
        *cj = if j == 0 { 0.0 } else { 2.0 * zeta * w2.sqrt() };
        let norm = if j == 0 {
            1.0 / mass.sqrt()
        } else {
            (2.0 / mass).sqrt()
        };
        *bj = norm * if j % 2 == 0 { 1.0 } else { -1.0 };
    }
    LinearSystem {
        m: Tri {
            diag: vec![1.0; n],
            off: vec![0.0; n - 1],
        },
        c,
        k,
        b,
        f_const: vec![0.0; n],
    }
}

/// The paper's pulse (Eq. 22, printed coefficients, positive part, T = 0.05 s).
pub fn paper_pulse() -> Excitation {
    // The spec is a constant: building it cannot fail except by a programming error.
    match dthsim::reference::paper_pulse(true) {
        Ok(e) => e,
        Err(e) => panic!("bench excitation: {e}"),
    }
}

/// `F(k dt)` for one period of steps, to cycle through in a bench (no force evaluation inside
/// the timed step).
pub fn force_table(dt: f64) -> Vec<f64> {
    let pulse = paper_pulse();
    let steps = (0.05 / dt).round() as usize;
    (0..steps.max(1))
        .map(|k| pulse.force(k as f64 * dt))
        .collect()
}

/// Time step of the implicit benches: Courant number `1 / sqrt(2)` of a consistent mesh.
pub fn implicit_dt(elements: usize) -> f64 {
    LENGTH_M / elements as f64 / wave_speed_m_s() / 2f64.sqrt()
}

/// Time step of the explicit benches: Courant number 0.9 (critical: 1 with lumped mass).
pub fn explicit_dt(elements: usize) -> f64 {
    0.9 * LENGTH_M / elements as f64 / wave_speed_m_s()
}
