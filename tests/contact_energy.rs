//! The total energy ledger of a contact run (string + piston + bit + rock + contacts,
//! `crate::contact::TotalLedger`): over 100 blows of an elastic train (rigid piston and bit,
//! elastic rock, two-way bit-string contact, a feed force on the string) its residual stays
//! below 1e-6 of the work done. Average acceleration makes every body's energy change equal
//! the trapezoidal work of its end forces, the contacts' work is booked with the same
//! trapezoid, so the only residual is round-off: about 1e-16 per step and per term,
//! `~ 1e5 steps x 1e-16 x (energy / work) << 1e-6`.

use dthsim::case::{Case, RunSettings};
use dthsim::contact::{ContactRecord, StringEnergy, TotalLedger};
use dthsim::solver::{FieldFrame, Observer, Sample};

const SCENARIO: &str = r#"
name = "ledger"
[[string.sections]]
length_m = 12.0
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[mesh]
elements = 60
[top]
kind = "free"
feed_force_n = 1500.0
[bottom]
kind = "contact"
[damping]
kind = "none"
[integration]
dt_s = 2.0e-6
duration_s = 0.5
[contact]
impact_velocity_m_s = 7.2
period_s = 0.005
[contact.piston]
kind = "rigid"
mass_kg = 12.0
[contact.bit]
kind = "rigid"
mass_kg = 13.0
[contact.piston_bit]
stiffness_n_m = 1.0e9
[contact.bit_string]
stiffness_n_m = 2.0e9
[contact.rock]
loading_stiffness_n_m = 6.0e8
unloading_stiffness_n_m = 6.0e8
"#;

/// The contact figures reach the observer through the loop (`Observer::contact`, just before
/// the sample of the same step).
struct Ledger {
    worst: f64,
    last: TotalLedger,
    /// Contact records and samples seen (one record per sample).
    records: u64,
    samples: u64,
}

impl Observer for Ledger {
    fn contact(&mut self, s: &Sample, c: &ContactRecord<'_>) -> dthsim::solver::ObserverResult {
        assert_eq!(c.state.t_s, s.t_s, "the record is of the sample's step");
        let t = c.ledger.total(&StringEnergy {
            kinetic_j: s.kinetic_relative_j + s.kinetic_rigid_j,
            strain_j: s.strain_j,
            dissipated_j: s.dissipated_j,
            work_j: s.work_j,
        });
        self.worst = self.worst.max(t.relative_residual());
        self.last = t;
        self.records += 1;
        Ok(())
    }
    fn sample(&mut self, _s: &Sample) -> dthsim::solver::ObserverResult {
        self.samples += 1;
        Ok(())
    }
    fn field(&mut self, _f: &FieldFrame) -> dthsim::solver::ObserverResult {
        Ok(())
    }
}

#[test]
fn total_energy_residual_of_100_elastic_blows_is_below_1e_minus_6_of_the_work() {
    let path = std::path::Path::new("ledger.toml");
    let s = dthsim::scenario::Scenario::from_toml(SCENARIO, path).expect("valid");
    let case = Case::from_scenario(&s).expect("case");
    let mut m = case.contact_model().expect("model").expect("contact");
    let spec = case.run_spec(&RunSettings {
        duration_s: 0.5,
        sample_every: 50,
        field_every: 0,
        dense_from_s: f64::INFINITY,
        field_stride: 1,
    });
    let mut obs = Ledger {
        worst: 0.0,
        last: TotalLedger::default(),
        records: 0,
        samples: 0,
    };
    case.simulate_with(&spec, Some(&mut m), &mut obs, None)
        .expect("run");
    let blows = m.finish_blow().index;
    let l = obs.last;
    eprintln!("{blows} blows, {} samples: {}", obs.samples, l.line());
    eprintln!(
        "largest relative residual over the samples: {:.3e}",
        obs.worst
    );
    eprintln!("train residual {:.3e} J", m.ledger().train_residual_j());
    assert_eq!(blows, 100);
    // one record per sample: 0.5 s / (50 x 2e-6 s) = 5000 samples after the one at rest
    assert_eq!((obs.records, obs.samples), (5001, 5001));
    // the ledger is not trivially zero: energy went everywhere
    assert!(
        l.work_in_j > 100.0 * 0.5 * 12.0 * 7.2 * 7.2 * 0.99,
        "{}",
        l.line()
    );
    assert!(l.removed_j > 0.0 && l.stored_j > 0.0);
    assert!(
        obs.worst <= 1e-6,
        "largest relative residual {:e}",
        obs.worst
    );
}
