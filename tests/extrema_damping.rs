//! The per-blow extrema's exact evaluation where modes are not phasors (`src/solver/phasor.rs`,
//! `src/solver/extrema.rs`): heavy Rayleigh damping makes the highest modes overdamped (real
//! eigenvalues, evaluated by their maps' powers), a feed force loads every mode (`u_eq != 0`)
//! and the free top's rigid-body mode moves quadratically. Two checks per case, on a 60 m
//! string of 240 elements (modal coordinates, jumps over the force-free time):
//!
//! * the verify mode (`verify_extrema_bounds`): every step of every jumped interval stepped
//!   and compared with the interval's bounds and with the phasors' value (no violation);
//! * the jumped run's `/extrema` against the same run stepped at every step (the tracker then
//!   sees every step): equal to 1e-9 of each period's p2p, or of its largest |stress| where
//!   that is larger (the two recurrences' rounding is relative to the state; the feed's static
//!   stress at the top varies little, and the run's last record holds one step).

use dthsim::model::{DrillString, FeModel, MassMatrix, Mesh, MeshResolution, Section, TopBoundary};
use dthsim::scenario::Damping;
use dthsim::solver::{
    simulate_engine, verify_extrema_bounds, AlphaParams, EngineOptions, ExtremaRecord, FieldFrame,
    Forcing, FormulationChoice, Observer, ObserverResult, ProbeSpec, RunSpec, RunStats, Sample,
};

const PERIOD: f64 = 0.02;

#[derive(Default)]
struct Collect {
    extrema: Vec<ExtremaRecord>,
}

impl Observer for Collect {
    fn sample(&mut self, _s: &Sample) -> ObserverResult {
        Ok(())
    }
    fn field(&mut self, _f: &FieldFrame) -> ObserverResult {
        Ok(())
    }
    fn extrema_period_s(&self) -> Option<f64> {
        Some(PERIOD)
    }
    fn extrema(&mut self, e: &ExtremaRecord) -> ObserverResult {
        self.extrema.push(e.clone());
        Ok(())
    }
}

fn model() -> FeModel {
    let string = DrillString::uniform(Section {
        length_m: 60.0,
        area_m2: 0.0057,
        density_kg_m3: 7850.0,
        youngs_modulus_pa: 2.06e11,
    });
    FeModel::new(
        Mesh::build(&string, MeshResolution::Elements(240)),
        MassMatrix::Consistent,
        TopBoundary::Free,
    )
}

fn run(damping: Damping, jumps: bool) -> (Collect, RunStats) {
    let m = model();
    let l = m.mesh().length_m();
    let spec = RunSpec {
        method: AlphaParams::average_acceleration(),
        method_name: "average acceleration".into(),
        dt_s: 4e-6,
        duration_s: 5.0 * PERIOD,
        sample_every: 18,
        field_every: 0,
        dense_from_s: f64::INFINITY,
        field_stride: 1,
        probes: [0.0, 0.37, 1.0]
            .iter()
            .map(|&x| ProbeSpec {
                name: format!("x{x}"),
                depth_m: x * l,
            })
            .collect(),
        damping,
        feed_force_n: 3.0e4,
    };
    let tau = 3.5e-4;
    let f = move |t: f64| {
        let s = t.rem_euclid(PERIOD);
        if t >= 0.0 && s < tau {
            -2.2e5 * (std::f64::consts::PI * s / tau).sin().powi(2)
        } else {
            0.0
        }
    };
    let opts = EngineOptions {
        formulation: FormulationChoice::Modal,
        jumps,
    };
    let mut obs = Collect::default();
    let st = simulate_engine(
        &m,
        &spec,
        None,
        Forcing::Prescribed(&f),
        &mut obs,
        None,
        &opts,
    )
    .unwrap();
    assert_eq!(st.formulation, "modal");
    (obs, st)
}

/// Rayleigh damping with beta = 1e-4 s: the modes above omega = 2 / beta = 2e4 rad/s are
/// overdamped; modal damping 2 % for comparison (every elastic mode a phasor).
fn cases() -> [(&'static str, Damping); 2] {
    [
        (
            "rayleigh beta 1e-4 s",
            Damping::Rayleigh {
                alpha_per_s: 0.0,
                beta_s: 1e-4,
            },
        ),
        ("modal 2 %", Damping::Modal { ratio: 0.02 }),
    ]
}

#[test]
fn overdamped_and_loaded_modes_keep_the_extrema_exact() {
    // one test: the verify flag is read when a tracker is built, so the runs are sequential
    verify_extrema_bounds(true);
    for (name, damping) in cases() {
        let (_, st) = run(damping, true);
        println!(
            "{name}: {} checks (bounds and phasors), {} outside",
            st.extrema_bound_checks, st.extrema_bound_violations
        );
        assert!(st.extrema_bound_checks > 1000, "{name}");
        assert_eq!(st.extrema_bound_violations, 0, "{name}");
    }
    verify_extrema_bounds(false);
    for (name, damping) in cases() {
        let ((a, sa), (b, _)) = (run(damping, true), run(damping, false));
        assert_eq!(a.extrema.len(), b.extrema.len(), "{name}");
        let mut worst: f64 = 0.0;
        for (x, y) in a.extrema.iter().zip(&b.extrema) {
            for p in 0..x.max_stress_pa.len() {
                // the p2p, or the stress itself where it hardly varies (the static feed
                // stress at the top; the run's last record holds one step, p2p 0)
                let (hi, lo) = (y.max_stress_pa[p], y.min_stress_pa[p]);
                let scale = (hi - lo).max(hi.abs()).max(lo.abs()).max(1.0);
                worst = worst.max((x.max_stress_pa[p] - hi).abs() / scale);
                worst = worst.max((x.min_stress_pa[p] - lo).abs() / scale);
            }
        }
        println!(
            "{name}: jumped against stepped extrema, worst {worst:.1e} of the scale ({} steps refined)",
            sa.extrema_refined_steps
        );
        assert!(worst <= 1e-9, "{name}: {worst:e}");
    }
}
