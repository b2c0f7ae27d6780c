//! `dthsim modes` and `dthsim check`: the derived model and its natural frequencies.

use std::fmt::Write;

use crate::case::Case;
use crate::modal::{elastic_frequencies_hz, exact_frequencies_hz};
use crate::model::Damping;
use crate::model::{FeModel, TopBoundary};
use crate::scenario::{MethodChoice, Scenario};

use super::CommandError;

/// One row of the modal table.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeRow {
    /// Elastic mode number (1 = fundamental).
    pub mode: usize,
    /// FE frequency, Hz.
    pub fe_hz: f64,
    /// Exact frequency of the continuous rod, Hz (uniform strings only).
    pub exact_hz: Option<f64>,
}

impl ModeRow {
    /// Relative error of the FE frequency.
    pub fn relative_error(&self) -> Option<f64> {
        self.exact_hz.map(|e| (self.fe_hz - e) / e)
    }
}

/// The first `count` elastic modes of the scenario's FE model, with the exact frequencies where
/// the string is uniform.
pub fn mode_table(s: &Scenario, count: usize) -> Result<(FeModel, Vec<ModeRow>), CommandError> {
    let model = Case::from_scenario(s)?.model;
    let fe = elastic_frequencies_hz(&model, count);
    let exact = s
        .string
        .as_uniform()
        .map(|rod| exact_frequencies_hz(&rod, s.top, count));
    let rows = fe
        .iter()
        .take(count)
        .enumerate()
        .map(|(i, &f)| ModeRow {
            mode: i + 1,
            fe_hz: f,
            exact_hz: exact.as_ref().map(|e| e[i]),
        })
        .collect();
    Ok((model, rows))
}

/// The text of `dthsim modes`.
pub fn modes_report(s: &Scenario, count: usize) -> Result<String, CommandError> {
    if count == 0 || count > 100_000 {
        return Err(CommandError::Usage {
            flag: "--count".into(),
            value: count.to_string(),
            allowed: "must be an integer in 1..=100000".into(),
        });
    }
    let (model, rows) = mode_table(s, count)?;
    let mut out = String::new();
    let mesh = model.mesh();
    let _ = writeln!(
        out,
        "{}: {} elements, h = {:.4} m, {} mass, top {}; rigid-body mode: {}",
        s.name,
        mesh.element_count(),
        mesh.max_element_length_m(),
        model.mass_kind().name(),
        top_name(s.top),
        if model.has_rigid_body_mode() {
            "yes (f0 = 0, left out below)"
        } else {
            "none"
        }
    );
    let _ = writeln!(
        out,
        "{:>5}  {:>14}  {:>14}  {:>12}",
        "mode", "FE [Hz]", "exact [Hz]", "rel. error"
    );
    for r in &rows {
        match (r.exact_hz, r.relative_error()) {
            (Some(e), Some(err)) => {
                let _ = writeln!(
                    out,
                    "{:>5}  {:>14.6}  {:>14.6}  {:>+12.3e}",
                    r.mode, r.fe_hz, e, err
                );
            }
            _ => {
                let _ = writeln!(
                    out,
                    "{:>5}  {:>14.6}  {:>14}  {:>12}",
                    r.mode, r.fe_hz, "n/a", "n/a"
                );
            }
        }
    }
    if rows.len() < count {
        let _ = writeln!(out, "(the mesh has only {} elastic modes)", rows.len());
    }
    Ok(out)
}

fn top_name(t: TopBoundary) -> String {
    match t {
        TopBoundary::Free => "free (sliding)".into(),
        TopBoundary::Fixed => "fixed".into(),
        TopBoundary::Spring {
            stiffness_n_m,
            damping_n_s_m,
        } => format!("spring k = {stiffness_n_m:e} N/m, c = {damping_n_s_m:e} N s/m"),
    }
}

/// The text of `dthsim check`.
pub fn check_report(s: &Scenario) -> Result<String, CommandError> {
    let case = Case::from_scenario(s)?;
    let mut out = String::new();
    let w = &mut out;
    check_string(w, s);
    check_discretisation(w, s, &case);
    check_boundaries(w, s, &case.plan, &case.model);
    check_damping_and_integration(w, s);
    super::check_timing::write_blow_timing(w, s);
    check_frequencies(w, s, &case);
    Ok(out)
}

/// `check`: the scenario and its sections.
fn check_string(w: &mut String, s: &Scenario) {
    let _ = writeln!(w, "scenario {} ({}): valid", s.name, s.file.display());
    let _ = writeln!(
        w,
        "string: {} section(s), length {:.4} m, mass {:.2} kg",
        s.string.sections().len(),
        s.string.length_m(),
        s.string.mass_kg()
    );
    for (i, sec) in s.string.sections().iter().enumerate() {
        let _ = writeln!(
            w,
            "  section {i}: L = {} m, S = {:.6e} m², rho = {} kg/m³, E = {:e} Pa, a = {:.2} m/s, Z = {:.1} N s/m",
            sec.length_m,
            sec.area_m2,
            sec.density_kg_m3,
            sec.youngs_modulus_pa,
            sec.wave_speed_m_s(),
            sec.impedance_n_s_m()
        );
    }
}

/// `check`: the mesh, the time step, the discretisation error and the up-front estimate.
fn check_discretisation(w: &mut String, s: &Scenario, case: &Case) {
    let (plan, model) = (&case.plan, &case.model);
    let mesh = model.mesh();
    let _ = writeln!(
        w,
        "mesh: {} elements ({}), h = {:.4} .. {:.4} m, {} mass; FE total mass {:.2} kg",
        mesh.element_count(),
        if plan.automatic_mesh {
            "automatic"
        } else {
            "from the scenario"
        },
        mesh.min_element_length_m(),
        mesh.max_element_length_m(),
        model.mass_kind().name(),
        model.total_mass_kg()
    );
    let _ = writeln!(
        w,
        "time step: {:.4e} s ({}), {}; Courant number a dt / h = {}",
        plan.dt_s,
        if plan.automatic_dt {
            "automatic"
        } else {
            "from the scenario"
        },
        plan.method_name,
        plan.sections
            .iter()
            .map(|p| format!("{:.4}", p.courant))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        w,
        "discretisation: highest frequency of interest {:.0} Hz; estimated relative frequency error {:+.2e} (target {:.1e}: {})",
        plan.max_frequency_hz,
        plan.estimated_error,
        plan.target,
        if plan.estimated_error.abs() <= plan.target { "met" } else { "NOT met" }
    );
    if plan.sections.len() > 1 {
        for (i, p) in plan.sections.iter().enumerate() {
            let _ = writeln!(
                w,
                "  section {i}: {} elements, h = {:.5} m, Courant number {:.4}, estimated error {:+.2e} ({})",
                p.elements,
                p.element_size_m,
                p.courant,
                p.estimated_error,
                if p.estimated_error.abs() <= plan.target { "met" } else { "NOT met" }
            );
        }
    }
    for warning in &plan.warnings {
        let _ = writeln!(w, "warning: {warning}");
    }
    let duration = s
        .integration
        .duration_s
        .unwrap_or(super::run::DEFAULT_DURATION_S);
    let est = super::estimate::estimate(s, plan, duration);
    let _ = writeln!(w, "{}", est.line(duration));
    if let Err(e) = est.check(duration, false) {
        let _ = writeln!(w, "warning: run would refuse: {e}");
    }
}

/// `check`: the top and bottom boundaries (the excitation or the contact model).
fn check_boundaries(
    w: &mut String,
    s: &Scenario,
    plan: &crate::discretisation::Plan,
    model: &FeModel,
) {
    match &s.contact {
        None => {
            let _ = writeln!(
                w,
                "top: {}; feed force {} N; bottom: free, loaded by the excitation",
                top_name(s.top),
                s.feed_force_n
            );
            let _ = writeln!(w, "excitation: {}", s.excitation.describe());
        }
        Some(c) => {
            let _ = writeln!(
                w,
                "top: {}; feed force {} N; bottom: driven by the piston-bit-rock contact model",
                top_name(s.top),
                s.feed_force_n
            );
            for line in c.describe() {
                let _ = writeln!(w, "contact {line}");
            }
            for line in crate::contact::check_lines(
                c,
                plan.dt_s,
                crate::contact::StringEnd::of_model(model),
            ) {
                let _ = writeln!(w, "{line}");
            }
            let _ = writeln!(
                w,
                "excitation: not applied (the contact model drives the bottom); calibrate's target: {}",
                s.excitation.describe()
            );
        }
    }
}

/// `check`: the damping model and the integration method.
fn check_damping_and_integration(w: &mut String, s: &Scenario) {
    let _ = writeln!(
        w,
        "damping: {}",
        match s.damping {
            Damping::None => "none".to_string(),
            Damping::Modal { ratio } =>
                format!("constant modal ratio zeta = {ratio} for every elastic mode"),
            Damping::Rayleigh {
                alpha_per_s,
                beta_s,
            } => format!("Rayleigh alpha = {alpha_per_s} 1/s, beta = {beta_s} s"),
            Damping::Viscous { c_n_s_m2 } => format!("viscous c = {c_n_s_m2} N s/m² (Eq. 1)"),
        }
    );
    let _ = writeln!(
        w,
        "integration: {}; duration {}",
        match s.integration.method {
            MethodChoice::GeneralizedAlpha { rho_infinity } =>
                format!("generalised-alpha rho_inf = {rho_infinity}"),
            MethodChoice::CentralDifference => "central difference".to_string(),
            MethodChoice::Exact => "exact in time (modal, closed form)".to_string(),
            newmark => {
                let (beta, gamma) = newmark.newmark_beta_gamma().unwrap_or_default();
                format!("Newmark beta = {beta:.6}, gamma = {gamma}")
            }
        },
        s.integration
            .duration_s
            .map(|d| format!("{d} s"))
            .unwrap_or_else(|| "command default".into()),
    );
}

/// `check`: the probes, the first frequencies and the energy consistency of the forcing.
fn check_frequencies(w: &mut String, s: &Scenario, case: &Case) {
    let model = &case.model;
    let mesh = model.mesh();
    for p in &s.output.probes {
        let _ = writeln!(w, "probe {}: x = {:.4} m", p.name, p.depth_m);
    }
    if let Some(rod) = s.string.as_uniform() {
        let _ = writeln!(
            w,
            "uniform string: wave speed a = {:.2} m/s, a/2 = {:.2} m/s",
            rod.wave_speed_m_s(),
            rod.wave_speed_m_s() / 2.0
        );
    }
    let n_show = 5usize.min(mesh.element_count());
    let fe = elastic_frequencies_hz(model, n_show);
    let exact = s
        .string
        .as_uniform()
        .map(|rod| exact_frequencies_hz(&rod, s.top, n_show));
    let list: Vec<String> = fe
        .iter()
        .enumerate()
        .map(|(i, f)| match &exact {
            Some(e) => format!("{f:.4} ({:.4})", e[i]),
            None => format!("{f:.4}"),
        })
        .collect();
    let _ = writeln!(w, "first frequencies, FE (exact) [Hz]: {}", list.join(", "));
    // energy consistency of a prescribed periodic force (docs/physics.md §8)
    if matches!(case.forcing, crate::case::CaseForcing::Prescribed(_)) {
        if let Ok(e) = crate::analytic::energy::energy_report(s, s.blow_energy_j) {
            let _ = writeln!(w, "{}", e.line());
            if let Some(warning) = e.warning() {
                let _ = writeln!(w, "{warning}");
            }
        }
    }
}
