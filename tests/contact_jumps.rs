//! Contact runs in modal coordinates jump the string over the steps where it carries no force
//! (issue 16): the jumped run equals the stepped one (`EngineOptions { jumps: false }`, every
//! step a coupled step) in every output channel to 1e-10 relative, the issue's criterion, for
//! the three string loads: the one-way net force (the train stepped alone, the string jumped
//! while `max(F_b - F_a, 0) = 0`), the two-way bit-string contact and the striker (jumped only
//! where a bound of the string's bottom proves the contact open). Both runs track the per-blow
//! extrema, as `dthsim run` does by default: over every step in the stepped run, by the
//! tracker's bounds and refinement over the jumped intervals in the other.
//!
//! Each channel's difference is taken against the largest magnitude of its group (a probe
//! array, a field array, an energy; the residuals against the work done, as the energy
//! guard reads them). The two runs differ by rounding: the jump's closed form against the
//! stepped recurrence (~1e-15 relative per jump), carried through the contact laws. The
//! chattering two-way contact amplifies such differences (the stepped fused and general
//! kernels part by 3e-11 after 0.2 s of the paper's run, 2e-9 after 0.3 s), so the runs here
//! are short: 0.06 s (two blows) of the paper's string, and one striker blow.

use dthsim::case::{Case, RunSettings};
use dthsim::contact::ContactRecord;
use dthsim::solver::{
    simulate_engine, EngineOptions, ExtremaRecord, FieldFrame, Forcing, Observer, ObserverResult,
    RunStats, Sample,
};

/// Every figure the observers are given, in order.
#[derive(Default)]
struct Record {
    samples: Vec<Sample>,
    fields: Vec<FieldFrame>,
    contact: Vec<[f64; 16]>,
    /// The blow period the per-blow extrema are asked for (as `dthsim run` does by default),
    /// and the records.
    period: Option<f64>,
    extrema: Vec<ExtremaRecord>,
}

impl Observer for Record {
    fn sample(&mut self, s: &Sample) -> ObserverResult {
        self.samples.push(s.clone());
        Ok(())
    }
    fn field(&mut self, f: &FieldFrame) -> ObserverResult {
        self.fields.push(f.clone());
        Ok(())
    }
    fn extrema_period_s(&self) -> Option<f64> {
        self.period
    }
    fn extrema(&mut self, e: &ExtremaRecord) -> ObserverResult {
        self.extrema.push(e.clone());
        Ok(())
    }
    fn contact(&mut self, _s: &Sample, c: &ContactRecord<'_>) -> ObserverResult {
        let (st, l) = (c.state, c.ledger);
        self.contact.push([
            st.t_s,
            st.piston_bit_force_n,
            st.rock_force_n,
            st.bit_string_force_n,
            st.piston_u_m,
            st.piston_v_m_s,
            st.bit_u_m,
            st.bit_v_m_s,
            st.penetration_m,
            st.stored_energy_j,
            l.launched_j,
            l.removed_j,
            l.string_work_j,
            l.rock_work_j,
            l.contact_work_j,
            l.bodies_j,
        ]);
        Ok(())
    }
}

fn run(text: &str, duration_s: f64, jumps: bool) -> (Record, RunStats) {
    let s = dthsim::scenario::Scenario::from_toml(text, std::path::Path::new("jumps.toml"))
        .expect("valid scenario");
    let case = Case::from_scenario(&s).expect("case");
    let mut m = case
        .contact_model()
        .expect("model")
        .expect("a contact case");
    let spec = case.run_spec(&RunSettings {
        duration_s,
        sample_every: 25,
        field_every: 500,
        dense_from_s: f64::INFINITY,
        field_stride: 20,
    });
    let mut rec = Record {
        period: case.period_s(),
        ..Record::default()
    };
    assert!(rec.period.is_some(), "a blow period");
    let opts = EngineOptions {
        jumps,
        ..EngineOptions::default()
    };
    let stats = simulate_engine(
        &case.model,
        &spec,
        None,
        Forcing::Contact(&mut m),
        &mut rec,
        None,
        &opts,
    )
    .expect("run");
    (rec, stats)
}

/// Largest difference of the groups of values `get` extracts, relative to the largest
/// magnitude in the stepped run.
fn group_diff<T>(a: &[T], b: &[T], get: impl Fn(&T) -> Vec<f64>) -> f64 {
    assert_eq!(
        a.len(),
        b.len(),
        "the runs wrote the same number of messages"
    );
    let scale = a
        .iter()
        .flat_map(&get)
        .fold(0.0f64, |m, x| m.max(x.abs()))
        .max(1e-300);
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| get(x).into_iter().zip(get(y)).map(|(p, q)| (p - q).abs()))
        .fold(0.0f64, f64::max)
        / scale
}

/// Compares every channel; returns the largest relative difference and its channel.
fn compare(a: &Record, b: &Record) -> (f64, String) {
    let mut worst = (0.0f64, String::new());
    let mut put = |name: &str, d: f64| {
        if d > worst.0 || d.is_nan() {
            worst = (d, name.to_string());
        }
    };
    let (sa, sb) = (&a.samples, &b.samples);
    put("t", group_diff(sa, sb, |s| vec![s.t_s]));
    put("force", group_diff(sa, sb, |s| vec![s.force_n]));
    put("probe u", group_diff(sa, sb, |s| s.probe_u_m.clone()));
    put("probe v", group_diff(sa, sb, |s| s.probe_v_m_s.clone()));
    put(
        "probe stress",
        group_diff(sa, sb, |s| s.probe_stress_pa.clone()),
    );
    put("bottom u", group_diff(sa, sb, |s| vec![s.bottom_u_rel_m]));
    for k in 0..3 {
        put("rigid", group_diff(sa, sb, |s| vec![s.rigid[k]]));
    }
    put(
        "kinetic rel",
        group_diff(sa, sb, |s| vec![s.kinetic_relative_j]),
    );
    put(
        "kinetic rigid",
        group_diff(sa, sb, |s| vec![s.kinetic_rigid_j]),
    );
    put("strain", group_diff(sa, sb, |s| vec![s.strain_j]));
    put("dissipated", group_diff(sa, sb, |s| vec![s.dissipated_j]));
    put("work", group_diff(sa, sb, |s| vec![s.work_j]));
    put("momentum", group_diff(sa, sb, |s| vec![s.momentum_n_s]));
    // the residual against the work done (its own magnitude is round-off)
    let work = sa.iter().fold(0.0f64, |m, s| m.max(s.work_j.abs()));
    let res = sa.iter().zip(sb).fold(0.0f64, |m, (x, y)| {
        m.max((x.residual_j - y.residual_j).abs())
    });
    put("residual / work", res / work.max(1e-300));
    let (fa, fb) = (&a.fields, &b.fields);
    put("field u", group_diff(fa, fb, |f| f.u_rel_m.clone()));
    put("field v", group_diff(fa, fb, |f| f.v_rel_m_s.clone()));
    put("field stress", group_diff(fa, fb, |f| f.stress_pa.clone()));
    for k in 0..16 {
        put(
            &format!("contact[{k}]"),
            group_diff(&a.contact, &b.contact, |c| vec![c[k]]),
        );
    }
    // The per-blow extrema: over every step in the stepped run, by the tracker's bounds and
    // refinement over the jumps in the other.
    let (ea, eb) = (&a.extrema, &b.extrema);
    put(
        "extrema max",
        group_diff(ea, eb, |e| e.max_stress_pa.clone()),
    );
    put(
        "extrema min",
        group_diff(ea, eb, |e| e.min_stress_pa.clone()),
    );
    put(
        "extrema start",
        group_diff(ea, eb, |e| vec![e.period_start_s]),
    );
    worst
}

fn check(label: &str, text: &str, duration_s: f64, min_jumped: f64) {
    let (stepped, s0) = run(text, duration_s, false);
    let (jumped, s1) = run(text, duration_s, true);
    assert_eq!(s0.contact_jumped_steps, 0, "{label}: the stepped run steps");
    let fraction = s1.contact_jumped_steps as f64 / s1.steps as f64;
    let (d, channel) = compare(&stepped, &jumped);
    eprintln!(
        "{label}: {} of {} steps jumped ({:.1} %), {} samples, {} fields; largest difference {d:.2e} ({channel})",
        s1.contact_jumped_steps,
        s1.steps,
        100.0 * fraction,
        jumped.samples.len(),
        jumped.fields.len()
    );
    assert!(
        fraction >= min_jumped,
        "{label}: only {:.1} % of the steps jumped",
        100.0 * fraction
    );
    assert!(!stepped.contact.is_empty() && !stepped.fields.is_empty());
    assert!(!stepped.extrema.is_empty(), "{label}: per-blow extrema");
    assert!(
        d < 1e-10,
        "{label}: jumped vs stepped differ by {d:e} in {channel}"
    );
}

fn scenario(name: &str) -> String {
    let path = format!("{}/scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).expect("scenario file")
}

#[test]
fn net_force_jumped_equals_stepped() {
    // the string carries the net force for ~0.6 % of the steps (the blows' pulses)
    check(
        "net_force",
        &scenario("contact-paper-128m-net-force.toml"),
        0.06,
        0.9,
    );
}

#[test]
fn two_way_contact_jumped_equals_stepped() {
    check("contact", &scenario("contact-paper-128m.toml"), 0.06, 0.9);
}

#[test]
fn striker_jumped_equals_stepped() {
    // The striker of the string's section on the paper's 128 m string (modal damping, so
    // the modal engine runs): one blow, the striker falls away and the string rings.
    let text = r#"
name = "striker-jumps"
[[string.sections]]
length_m = 128.07
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[mesh]
elements = 4420
[top]
kind = "free"
[bottom]
kind = "contact"
[damping]
kind = "modal"
ratio = 0.001
[integration]
dt_s = 4.0e-6
duration_s = 0.02
[contact]
impact_velocity_m_s = 7.2
period_s = 1.0
string_load = "striker"
[contact.piston]
kind = "rod"
length_m = 0.5
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[contact.piston_string]
gap_m = 0.0
"#;
    check("striker", text, 0.02, 0.9);
}
