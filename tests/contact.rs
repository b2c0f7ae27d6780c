//! Piston-bit-rock contact model (project issue 6): closed-form reference cases, energy
//! conservation of the coupled scheme, and parameter errors.

mod common;
use dthsim::contact::{BodySpec, ContactLaw, ContactModel, ContactSpec, RockLaw, StringLoad};
use dthsim::model::{DrillString, FeModel, MassMatrix, Mesh, MeshResolution, Section, TopBoundary};
use dthsim::scenario::Damping;
use dthsim::solver::{
    simulate_driven, AlphaParams, BottomLoad, FieldFrame, Forcing, Observer, RunSpec, Sample,
};

const STEEL_RHO: f64 = 7850.0;
const STEEL_E: f64 = 2.06e11;

fn law(k: f64) -> ContactLaw {
    ContactLaw {
        stiffness_n_m: k,
        derived: false,
        gap_m: 0.0,
        damping_n_s_m: 0.0,
    }
}

fn rigid(m: f64) -> BodySpec {
    BodySpec::Rigid { mass_kg: m }
}

fn rod(length_m: f64, area_m2: f64, elements: usize) -> BodySpec {
    BodySpec::Rod {
        length_m,
        area_m2,
        density_kg_m3: STEEL_RHO,
        youngs_modulus_pa: STEEL_E,
        elements: Some(elements),
    }
}

fn spec(piston: BodySpec, bit: BodySpec, k_pb: f64, rock: RockLaw, period_s: f64) -> ContactSpec {
    ContactSpec {
        piston,
        bit,
        piston_bit: law(k_pb),
        string_load: StringLoad::Contact(law(1e9)),
        rock,
        impact_velocity_m_s: 7.2,
        period_s,
    }
}

/// Drives the model against a string that is a fixed wall at u = 0 (gu = gv = 0); calls
/// `each` after every step.
fn against_wall(m: &mut ContactModel, steps: usize, mut each: impl FnMut(&ContactModel)) {
    let dt = m.dt_s();
    m.solve(0.0, 0.0, 0.0, 0.0, 0.0).expect("initial solve");
    each(m);
    for n in 1..=steps {
        m.solve(n as f64 * dt, 0.0, 0.0, 0.0, 0.0).expect("step");
        each(m);
    }
}

/// Linear interpolation of the zero crossing of `y` between `(t0, y0)` and `(t1, y1)`.
fn crossing(t0: f64, y0: f64, t1: f64, y1: f64, level: f64) -> f64 {
    t0 + (level - y0) * (t1 - t0) / (y1 - y0)
}

#[test]
fn rigid_mass_on_a_linear_spring_gives_a_half_sine() {
    // Piston m1 on a free bit m2 through the piston-bit spring k: the relative motion is that
    // of the reduced mass mu = m1 m2 / (m1 + m2) on k, a half-sine of duration pi sqrt(mu/k)
    // and peak v sqrt(k mu). The rock is 1 m away, the string (wall) recedes.
    let (m1, m2, k, v): (f64, f64, f64, f64) = (10.0, 30.0, 1e9, 7.2);
    let mu = m1 * m2 / (m1 + m2);
    let duration = std::f64::consts::PI * (mu / k).sqrt();
    let peak = v * (k * mu).sqrt();
    let rock = RockLaw {
        loading_stiffness_n_m: 1e9,
        unloading_stiffness_n_m: 1e9,
        gap_m: 1.0,
    };
    let s = spec(rigid(m1), rigid(m2), k, rock, 1.0);
    // 1000 steps per pulse: Newmark's period error (omega dt)²/12 = 8e-7 and the linear
    // interpolation of the end crossing, O((omega dt)²), are far below the 0.5 % required.
    let dt = duration / 1000.0;
    let mut m = ContactModel::new(&s, dt).expect("model");
    let mut prev = (0.0, 0.0);
    let mut end = None;
    let mut f_max: f64 = 0.0;
    against_wall(&mut m, 1500, |m| {
        let st = m.state();
        let d = st.piston_u_m - st.bit_u_m;
        f_max = f_max.max(st.piston_bit_force_n);
        if end.is_none() && st.t_s > 0.0 && prev.1 > 0.0 && d <= 0.0 {
            end = Some(crossing(prev.0, prev.1, st.t_s, d, 0.0));
        }
        prev = (st.t_s, d);
    });
    let end = end.expect("the contact opened");
    let err_t = (end - duration) / duration;
    let err_f = (f_max - peak) / peak;
    println!(
        "half-sine: duration {end:.6e} s vs pi sqrt(mu/k) = {duration:.6e} s ({:+.3e}), peak {f_max:.6e} N vs {peak:.6e} N ({:+.3e})",
        err_t, err_f
    );
    assert!(err_t.abs() < 0.005, "duration error {err_t:e}");
    // The sampled maximum misses the peak by at most (omega dt)²/8 = 1.2e-6.
    assert!(err_f.abs() < 0.005, "peak error {err_f:e}");
    assert_eq!(m.stats().fallbacks, 0);
}

#[test]
fn elastic_striker_on_a_rod_of_equal_impedance_gives_a_rectangular_pulse() {
    // Striker of length L_s and a 5 L_s bit of the same steel and section: pulse Z v / 2 for
    // 2 L_s / a, then the striker is at rest and separates. Mesh h = L_s / 200 on both, time
    // step at Courant number 1/sqrt(2) (docs/physics.md §6); contact stiffness EA/h (one more element:
    // its rise time Z / (2 k) is one step and it adds about h/a to the duration, 0.25 % here).
    // A much stiffer penalty (10 EA/h) is not resolved by the step and chatters open/closed
    // every step with the non-dissipative average-acceleration scheme (the mean force is
    // still right).
    let (ls, area, v) = (0.2, 1e-3, 7.2);
    let a = (STEEL_E / STEEL_RHO).sqrt();
    let z = STEEL_RHO * a * area;
    let h = ls / 200.0;
    let dt = h / (a * std::f64::consts::SQRT_2);
    let k = STEEL_E * area / h;
    let rock = RockLaw {
        loading_stiffness_n_m: 1e9,
        unloading_stiffness_n_m: 1e9,
        gap_m: 1.0,
    };
    let s = spec(rod(ls, area, 200), rod(5.0 * ls, area, 1000), k, rock, 1.0);
    let mut m = ContactModel::new(&s, dt).expect("model");
    let t_pulse = 2.0 * ls / a;
    let amp = z * v / 2.0;
    let steps = (3.0 * t_pulse / dt) as usize; // the bit's far-end reflection returns at 10 L_s/a
    let mut hist: Vec<(f64, f64)> = Vec::with_capacity(steps + 1);
    let mut v_after = f64::NAN;
    let mut open_after = true;
    against_wall(&mut m, steps, |m| {
        let st = m.state();
        hist.push((st.t_s, st.piston_bit_force_n));
        if st.t_s > 1.2 * t_pulse {
            open_after &= st.piston_bit_force_n == 0.0;
        }
        v_after = m.piston_mean_velocity_m_s();
    });
    let plateau: Vec<f64> = hist
        .iter()
        .filter(|(t, _)| *t > 0.2 * t_pulse && *t < 0.8 * t_pulse)
        .map(|p| p.1)
        .collect();
    let mean = plateau.iter().sum::<f64>() / plateau.len() as f64;
    let (mut up, mut down) = (None, None);
    for w in hist.windows(2) {
        let ((t0, f0), (t1, f1)) = (w[0], w[1]);
        if up.is_none() && f0 < amp / 2.0 && f1 >= amp / 2.0 {
            up = Some(crossing(t0, f0, t1, f1, amp / 2.0));
        }
        if up.is_some() && down.is_none() && f0 >= amp / 2.0 && f1 < amp / 2.0 {
            down = Some(crossing(t0, f0, t1, f1, amp / 2.0));
        }
    }
    let duration = down.expect("pulse end") - up.expect("pulse start");
    let (e_amp, e_dur) = ((mean - amp) / amp, (duration - t_pulse) / t_pulse);
    println!(
        "striker: plateau {mean:.5e} N vs Zv/2 = {amp:.5e} N ({e_amp:+.3e}); duration {duration:.5e} s vs 2L/a = {t_pulse:.5e} s ({e_dur:+.3e}); piston mean velocity after {v_after:+.3e} m/s ({:+.3e} of v)",
        v_after / v
    );
    assert!(e_amp.abs() < 0.01, "amplitude error {e_amp:e}");
    assert!(e_dur.abs() < 0.01, "duration error {e_dur:e}");
    assert!(
        (v_after / v).abs() < 0.01,
        "piston not at rest: {v_after} m/s"
    );
    assert!(open_after, "the striker did not separate");
}

#[derive(Default)]
struct Energy {
    string_j: Vec<(f64, f64)>,
}

impl Observer for Energy {
    fn sample(&mut self, s: &Sample) -> dthsim::solver::ObserverResult {
        self.string_j
            .push((s.t_s, s.kinetic_relative_j + s.kinetic_rigid_j + s.strain_j));
        Ok(())
    }
    fn field(&mut self, _f: &FieldFrame) -> dthsim::solver::ObserverResult {
        Ok(())
    }
}

/// Wraps the model to record its stored energy and net input next to each string step.
struct Recorder<'a> {
    model: &'a mut ContactModel,
    log: Vec<(f64, f64, f64)>,
}

impl BottomLoad for Recorder<'_> {
    fn solve(&mut self, t: f64, u0: f64, gu: f64, v0: f64, gv: f64) -> Result<f64, String> {
        let f = self.model.solve(t, u0, gu, v0, gv)?;
        let l = self.model.ledger();
        self.log
            .push((t, self.model.stored_energy_j(), l.launched_j - l.removed_j));
        Ok(f)
    }
}

#[test]
fn elastic_system_conserves_energy_over_100_blows() {
    // 10 m string clamped at the top (so it stays on the bit), 100 elements, average
    // acceleration; elastic rock (k1 = k2), elastic contacts, no damping, T = 2 ms.
    // Energy in the system (string + bodies + springs + rock) must equal the launched energy
    // minus what the return strokes removed. Discrete error: each open/close event switches a
    // spring at a step end, at most k (v dt)² / 8 = (omega dt)²/4 of the colliding energy; at
    // dt = 2.5e-7 s and the stiffest pair (omega = sqrt(k/mu) = 1.7e4 rad/s) that is 5e-6 per
    // event, so even ~1000 same-signed events stay within the required 0.5 %.
    let section = Section {
        length_m: 10.0,
        area_m2: 0.0057,
        density_kg_m3: STEEL_RHO,
        youngs_modulus_pa: STEEL_E,
    };
    let model = FeModel::new(
        Mesh::build(
            &DrillString::uniform(section),
            MeshResolution::Elements(100),
        ),
        MassMatrix::Consistent,
        TopBoundary::Fixed,
    );
    let rock = RockLaw {
        loading_stiffness_n_m: 5e8,
        unloading_stiffness_n_m: 5e8,
        gap_m: 0.0,
    };
    let period = 2e-3;
    let s = spec(rigid(10.0), rigid(5.0), 1e9, rock, period);
    let dt = 2.5e-7;
    let mut contact = ContactModel::new(&s, dt).expect("model");
    let run = RunSpec {
        method: AlphaParams::average_acceleration(),
        method_name: "average acceleration".into(),
        dt_s: dt,
        duration_s: 100.0 * period - dt,
        sample_every: 1,
        field_every: 0,
        field_stride: 1,
        dense_from_s: f64::INFINITY,
        probes: vec![],
        damping: Damping::None,
        feed_force_n: 0.0,
    };
    let mut obs = Energy::default();
    let mut rec = Recorder {
        model: &mut contact,
        log: Vec::new(),
    };
    simulate_driven(
        &model,
        &run,
        None,
        Forcing::Coupled(&mut rec),
        &mut obs,
        None,
    )
    .expect("run");
    let log = std::mem::take(&mut rec.log);
    assert_eq!(log.len(), obs.string_j.len());
    let mut worst: f64 = 0.0;
    let mut last = 0.0;
    for ((t, stored, net), (ts, e_string)) in log.iter().zip(&obs.string_j) {
        assert!((t - ts).abs() < 1e-12);
        let err = (stored + e_string - net) / net;
        worst = worst.max(err.abs());
        last = err;
    }
    let st = contact.stats();
    println!(
        "energy: worst |E - E_in| / E_in = {worst:.3e}, at the end {last:+.3e}; blows {}, transitions {:?}, launches in contact {}, fallbacks {}",
        contact.blows().len() + 1,
        st.transitions,
        st.launches_in_contact,
        st.fallbacks
    );
    assert!(worst < 0.005, "energy error {worst:e}");
}

#[test]
fn penetration_per_blow_of_a_rigid_bit_on_bilinear_rock_matches_the_closed_form() {
    // Equal rigid piston and bit: the (stiff, elastic) collision hands the piston's velocity v
    // to the bit before it reaches the rock 5 mm below; the bit then penetrates at most
    // v sqrt(m/k1) and permanently v sqrt(m/k1) (1 - k1/k2), every blow on fresh rock.
    // Errors: each of the ~4 open/close events before the deepest point shifts the energy by
    // at most (omega dt)²/4 = 1.3e-5 (collision: omega dt = 7e-3), so the penetration is
    // within 1e-4; the test allows 1e-3.
    let (m_kg, v) = (8.0, 7.2);
    let rock = RockLaw {
        loading_stiffness_n_m: 2e8,
        unloading_stiffness_n_m: 1e9,
        gap_m: 5e-3,
    };
    let period = 0.01;
    let s = spec(rigid(m_kg), rigid(m_kg), 1e10, rock, period);
    let dt = 1e-7;
    let mut model = ContactModel::new(&s, dt).expect("model");
    let blows = 5;
    against_wall(
        &mut model,
        (blows as f64 * period / dt) as usize - 1,
        |_| {},
    );
    model.finish_blow();
    let (_, expected) = rock.rigid_blow_penetration_m(m_kg, v);
    let b = model.blows();
    assert_eq!(b.len(), blows);
    for blow in b {
        let err = (blow.penetration_m - expected) / expected;
        println!(
            "blow {}: penetration {:.6e} m vs closed form {expected:.6e} m ({err:+.2e}), depth {:.6e} m",
            blow.index, blow.penetration_m, blow.depth_m
        );
        assert!(err.abs() < 1e-3, "blow {}: error {err:e}", blow.index);
    }
    let depth = b[blows - 1].depth_m;
    assert!((depth - blows as f64 * expected).abs() < 1e-3 * blows as f64 * expected);
}

#[test]
fn bad_parameters_give_clear_errors() {
    let rock = RockLaw {
        loading_stiffness_n_m: 2e8,
        unloading_stiffness_n_m: 1e9,
        gap_m: 0.0,
    };
    let good = spec(rigid(8.0), rigid(5.0), 1e10, rock, 0.05);
    assert!(good.validate().is_ok());
    let cases: Vec<(ContactSpec, &str)> = vec![
        (
            ContactSpec {
                piston: rigid(0.0),
                ..good
            },
            "contact.piston.mass_kg = 0: must be a finite number > 0 (kg)",
        ),
        (
            ContactSpec {
                bit: rigid(-1.0),
                ..good
            },
            "contact.bit.mass_kg = -1: must be a finite number > 0 (kg)",
        ),
        (
            ContactSpec {
                piston_bit: ContactLaw {
                    stiffness_n_m: -5.0,
                    ..good.piston_bit
                },
                ..good
            },
            "contact.piston_bit.stiffness_n_m = -5: must be a finite number > 0 (N/m)",
        ),
        (
            ContactSpec {
                string_load: StringLoad::Contact(ContactLaw {
                    gap_m: -1e-3,
                    ..law(1e9)
                }),
                ..good
            },
            "contact.bit_string.gap_m = -0.001: must be a finite number >= 0 (m)",
        ),
        (
            ContactSpec {
                rock: RockLaw {
                    unloading_stiffness_n_m: 1e8,
                    ..rock
                },
                ..good
            },
            "contact.rock.unloading_stiffness_n_m = 100000000: must be >= contact.rock.loading_stiffness_n_m = 200000000",
        ),
        (
            ContactSpec {
                piston: rod(0.3, 0.0, 10),
                ..good
            },
            "contact.piston.area_m2 = 0: must be a finite number > 0 (m²)",
        ),
    ];
    for (s, expected) in cases {
        let e = s.validate().expect_err(expected).to_string();
        assert!(e.starts_with(expected), "got: {e}\nexpected: {expected}");
        assert!(!e.contains('\n'));
        // The model refuses it too.
        assert!(ContactModel::new(&s, 1e-6).is_err());
    }
}

#[test]
fn scenario_contact_table_errors_name_file_key_value_and_rule() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/contact-granite-4in.toml");
    let text = std::fs::read_to_string(&path).expect("preset");
    let s = dthsim::scenario::Scenario::from_toml(&text, &path).expect("preset is valid");
    assert!(s.contact.is_some());
    let bad = text.replace(
        "unloading_stiffness_n_m = 9.959e7",
        "unloading_stiffness_n_m = 1.0e7",
    );
    assert_ne!(bad, text, "the preset's k2 line changed: update the test");
    let e = dthsim::scenario::Scenario::from_toml(&bad, &path)
        .expect_err("softer unloading")
        .to_string();
    assert!(
        e.contains("contact-granite-4in.toml: contact.rock.unloading_stiffness_n_m = 10000000: must be >= contact.rock.loading_stiffness_n_m"),
        "{e}"
    );
    let bad = text.replace("mass_kg = 17.52", "mass_kg = -9.0");
    assert_ne!(
        bad, text,
        "the preset's bit mass line changed: update the test"
    );
    let e = dthsim::scenario::Scenario::from_toml(&bad, &path)
        .expect_err("negative mass")
        .to_string();
    assert!(
        e.contains("contact.bit.mass_kg = -9: must be a finite number > 0 (kg)"),
        "{e}"
    );
    assert!(!e.contains('\n'));
}

/// A minimal contact scenario (`bottom.kind = "contact"`) with `contact_extra` appended to the
/// `[contact]` table and `tables` after it.
fn contact_toml(contact_extra: &str, tables: &str) -> String {
    format!(
        r#"
[[string.sections]]
length_m = 20.0
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[bottom]
kind = "contact"
[damping]
kind = "none"
[integration]
dt_s = 1.0e-6
[contact]
impact_velocity_m_s = 7.2
{contact_extra}
[contact.piston]
kind = "rigid"
mass_kg = 12.0
[contact.bit]
kind = "rigid"
mass_kg = 13.0
[contact.piston_bit]
stiffness_n_m = 1.0e9
[contact.rock]
loading_stiffness_n_m = 6.0e8
unloading_stiffness_n_m = 1.2e9
{tables}
"#
    )
}

const BIT_STRING: &str = "[contact.bit_string]\nstiffness_n_m = 2.0e9\n";

#[test]
fn string_load_choices_and_their_tables_are_checked() {
    let path = std::path::Path::new("dir/load.toml");
    let load = |text: &str| dthsim::scenario::Scenario::from_toml(text, path);
    // default: the two-way contact, which needs its table
    let s = load(&contact_toml("", BIT_STRING)).expect("default contact");
    assert!(matches!(
        s.contact.expect("contact").string_load,
        StringLoad::Contact(_)
    ));
    let s = load(&contact_toml("string_load = \"net_force\"", "")).expect("net force");
    assert_eq!(
        s.contact.expect("contact").string_load,
        StringLoad::NetForce
    );
    let cases = [
        (
            contact_toml("", ""),
            "dir/load.toml: contact.bit_string = (missing): a [contact.bit_string] table is required with contact.string_load = \"contact\" (the default)",
        ),
        (
            contact_toml("string_load = \"net_force\"", BIT_STRING),
            "contact.bit_string = (table): not used with contact.string_load = \"net_force\"",
        ),
        (
            contact_toml("string_load = \"paper\"", BIT_STRING),
            "contact.string_load = \"paper\": must be \"contact\" (through the bit-string contact), \"net_force\"",
        ),
    ];
    for (text, expected) in cases {
        let e = load(&text).expect_err(expected).to_string();
        assert!(e.contains(expected), "{e}\nexpected: {expected}");
        assert!(!e.contains('\n'), "{e}");
    }
}

fn net_force_spec() -> ContactSpec {
    ContactSpec {
        string_load: StringLoad::NetForce,
        ..spec(
            rigid(12.0),
            rigid(13.0),
            1.2e9,
            RockLaw {
                loading_stiffness_n_m: 6e8,
                unloading_stiffness_n_m: 1.2e9,
                gap_m: 0.0,
            },
            0.01,
        )
    }
}

#[test]
fn net_force_is_the_positive_net_bit_force_and_does_not_feel_the_string() {
    // The paper's load path: F_string = -max(F_b - F_a, 0) at every step, whatever the string
    // does. Run the same train against a fixed wall and against a soft semi-infinite string
    // (impedance 2e4 N s/m, a tenth of the paper's): every force and the bit's motion must be
    // bit-for-bit identical (the string enters nowhere), and the bit's momentum must follow
    // the trapezoidal impulse of F_a - F_b exactly (average acceleration, rigid bit).
    let s = net_force_spec();
    let dt = 2e-7;
    let steps = 60_000; // 12 ms: a little more than one 10 ms blow period
    let z = 2e4;
    let mut wall = ContactModel::new(&s, dt).expect("model");
    let mut soft = ContactModel::new(&s, dt).expect("model");
    wall.solve(0.0, 0.0, 0.0, 0.0, 0.0).expect("start");
    soft.solve(0.0, 0.0, 0.0, 0.0, 0.0).expect("start");
    let (mut u, mut v) = (0.0, 0.0);
    let m_bit = 13.0;
    let mut prev = wall.state();
    let mut impulse = 0.0; // trapezoidal impulse of F_a - F_b on the bit within the blow
    let mut v0 = prev.bit_v_m_s;
    let (mut positive_steps, mut worst_momentum) = (0, 0.0f64);
    for n in 1..=steps {
        let t = n as f64 * dt;
        let fw = wall.solve(t, 0.0, 0.0, 0.0, 0.0).expect("wall step");
        let fs = soft
            .solve(t, u + 0.5 * dt * v, 0.5 * dt / z, 0.0, 1.0 / z)
            .expect("soft step");
        u += 0.5 * dt * (v + fs / z);
        v = fs / z;
        let (a, b) = (wall.state(), soft.state());
        assert_eq!(fw, fs, "step {n}: the string changed the force");
        assert_eq!(a.bit_u_m, b.bit_u_m, "step {n}: the string moved the bit");
        assert_eq!(a.piston_bit_force_n, b.piston_bit_force_n);
        assert_eq!(a.rock_force_n, b.rock_force_n);
        let net = (a.rock_force_n - a.piston_bit_force_n).max(0.0);
        assert_eq!(fw, -net, "step {n}: not -max(F_b - F_a, 0)");
        if net > 0.0 {
            positive_steps += 1;
        }
        if a.blow != prev.blow {
            // the bit is put back at rest on the hole bottom at a launch
            impulse = 0.0;
            v0 = a.bit_v_m_s;
        } else {
            impulse += 0.5
                * dt
                * ((prev.piston_bit_force_n - prev.rock_force_n)
                    + (a.piston_bit_force_n - a.rock_force_n));
            let err = (m_bit * (a.bit_v_m_s - v0) - impulse).abs();
            worst_momentum = worst_momentum.max(err);
        }
        prev = a;
    }
    println!(
        "net force: {positive_steps} steps with F_b > F_a; bit momentum vs impulse: worst {worst_momentum:.3e} N s"
    );
    assert!(
        positive_steps > 100,
        "no positive net force: {positive_steps}"
    );
    // round-off of ~1e5 sums of forces ~1e5 N times dt
    assert!(
        worst_momentum < 1e-8,
        "momentum theorem off by {worst_momentum:e} N s"
    );
    assert!(wall.stats().fallbacks == 0 && soft.stats().fallbacks == 0);
}

fn paper_string_impedance() -> f64 {
    0.0057 * (2.06e11f64 * 7850.0).sqrt()
}

#[test]
fn calibrate_recovers_a_pulse_the_model_itself_made() {
    // Target: one blow of a known net-force train (12 kg piston, 13 kg bit, k_a 1.2e9 N/m,
    // rock 6e8 / 1.2e9 N/m) against the paper's string, written as a CSV excitation. Started
    // from stiffnesses and bit mass a factor 2-3 off, the fit must find a pulse as good as the
    // truth. The truth itself scores only the sampling difference between the target grid
    // (dt_gen) and calibrate's grid (tau / 500), O((omega dt)²) ~ 1e-5 with omega dt ~ 2e-2;
    // the fit must come within 1e-3 of zero residual (features within ~2 %) from a start
    // scoring above 5e-2.
    let truth = net_force_spec();
    let z = paper_string_impedance();
    let dt_gen = 5e-7;
    let pulse = dthsim::commands::calibrate::blow_pulse(&truth, z, dt_gen, 20_000).expect("pulse");
    let first = pulse.iter().position(|&f| f > 0.0).expect("a pulse");
    let len = pulse[first..]
        .iter()
        .position(|&f| f <= 0.0)
        .expect("it ends");
    let dir = common::temp_dir("calibrate");
    let mut csv = String::from("time_s,force_n\n");
    for (k, f) in pulse[first - 1..=first + len].iter().enumerate() {
        csv.push_str(&format!("{:e},{:e}\n", k as f64 * dt_gen, f.max(0.0)));
    }
    std::fs::write(dir.join("target.csv"), csv).expect("csv");
    let scenario = |piston_bit: f64, k1: f64, k2: f64, bit: f64| {
        format!(
            r#"
[[string.sections]]
length_m = 128.07
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[bottom]
kind = "contact"
[damping]
kind = "none"
[integration]
dt_s = 1.0e-6
[excitation]
kind = "csv"
path = "target.csv"
[contact]
impact_velocity_m_s = 7.2
period_s = 0.01
string_load = "net_force"
[contact.piston]
kind = "rigid"
mass_kg = 12.0
[contact.bit]
kind = "rigid"
mass_kg = {bit}
[contact.piston_bit]
stiffness_n_m = {piston_bit:e}
[contact.rock]
loading_stiffness_n_m = {k1:e}
unloading_stiffness_n_m = {k2:e}
"#
        )
    };
    use dthsim::commands::calibrate::{calibrate, Fit};
    let path = dir.join("fit.toml");
    let load = |text: String| dthsim::scenario::Scenario::from_toml(&text, &path).expect("valid");
    let at_truth =
        calibrate(&load(scenario(1.2e9, 6e8, 1.2e9, 13.0)), 10, Fit::None).expect("score");
    let start = load(scenario(3.0e9, 2.5e8, 1.0e9, 30.0));
    let at_start = calibrate(&start, 10, Fit::None).expect("score");
    let fitted = calibrate(&start, 6000, Fit::StiffnessesAndBitMass).expect("fit");
    println!(
        "calibrate: residual at the truth {:.3e}, at the start {:.3e}, fitted {:.3e} ({} evaluations; bit {:.3} kg, k1 {:.4e}, k2 {:.4e}, k_a {:.4e})",
        at_truth.residual,
        at_start.residual,
        fitted.residual,
        fitted.evaluations,
        fitted.spec.bit.mass_kg(),
        fitted.spec.rock.loading_stiffness_n_m,
        fitted.spec.rock.unloading_stiffness_n_m,
        fitted.spec.piston_bit.stiffness_n_m
    );
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        at_truth.residual < 1e-4,
        "the truth scores {:e}",
        at_truth.residual
    );
    assert!(
        at_start.residual > 5e-2,
        "the start is too good: {:e}",
        at_start.residual
    );
    assert!(fitted.residual < 1e-3, "fit residual {:e}", fitted.residual);
    // The net-force pulse of rigid bodies pins every parameter (no flat direction, unlike the
    // two-way path, whose fits wander along a valley): each within 2 % of the truth.
    let f = &fitted.spec;
    for (name, got, want) in [
        ("bit mass", f.bit.mass_kg(), 13.0),
        ("k1", f.rock.loading_stiffness_n_m, 6e8),
        ("k2", f.rock.unloading_stiffness_n_m, 1.2e9),
        ("k_a", f.piston_bit.stiffness_n_m, 1.2e9),
    ] {
        assert!(
            ((got - want) / want).abs() < 0.02,
            "{name}: {got:e} vs {want:e}"
        );
    }
}

#[test]
fn calibrate_refuses_a_contact_the_run_cannot_resolve() {
    // k_a = 1e12 N/m between 12 and 13 kg: half period pi sqrt(mu / k) = 7.8e-6 s, so 50 steps
    // need dt <= 1.6e-7 s; the scenario runs at 1e-6 s.
    let text =
        contact_toml("", BIT_STRING).replace("stiffness_n_m = 1.0e9", "stiffness_n_m = 1.0e12");
    let s = dthsim::scenario::Scenario::from_toml(&text, std::path::Path::new("stiff.toml"))
        .expect("valid scenario");
    let e = dthsim::commands::calibrate::calibrate(&s, 10, dthsim::commands::calibrate::Fit::None)
        .expect_err("unresolved")
        .to_string();
    assert!(
        e.contains("stiff.toml") && e.contains("too stiff for the run's time step dt = 1e-6 s"),
        "{e}"
    );
}

/// The issue's chattering configuration: the striker of scenarios/contact-striker.toml with
/// k = 1e13 N/m (32 times the rod-on-rod law at the advised mesh, as `check` prints). `check`
/// warns that the step does not resolve the rod contact; `run` warns the same on stderr and in
/// /log before it starts, and after the blow that the contact chattered (more than
/// MAX_CLOSINGS_PER_BLOW closings in a blow). The default law (stiffness left out) warns of
/// neither.
#[test]
fn a_chattering_rod_contact_warns_in_check_and_run() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let preset = std::fs::read_to_string(root.join("scenarios/contact-striker.toml")).unwrap();
    let dir = common::temp_dir("chatter");
    let stiff = preset.replacen(
        "gap_m = 0.0                 # launched",
        "stiffness_n_m = 1.0e13\ngap_m = 0.0                 # launched",
        1,
    );
    assert_ne!(stiff, preset);
    let exe = env!("CARGO_BIN_EXE_dthsim");
    for (name, text, chatters) in [("stiff", &stiff, true), ("default", &preset, false)] {
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, text).unwrap();
        let check = std::process::Command::new(exe)
            .arg("check")
            .arg(&file)
            .output()
            .unwrap();
        let out = String::from_utf8_lossy(&check.stdout).to_string();
        let unresolved = "warning: the striker-string contact (rod on rod) has k = 1e13 N/m";
        assert_eq!(
            out.contains(unresolved),
            chatters,
            "{name}: check says\n{out}"
        );
        let mcap = dir.join(format!("{name}.mcap"));
        let run = std::process::Command::new(exe)
            .arg("run")
            .arg(&file)
            .arg("-o")
            .arg(&mcap)
            .output()
            .unwrap();
        assert!(run.status.success(), "{name}: {run:?}");
        let err = String::from_utf8_lossy(&run.stderr).to_string();
        let said = String::from_utf8_lossy(&run.stdout).to_string() + &err;
        let chatter = "the striker-string contact closed";
        assert_eq!(
            err.contains(&unresolved[9..]),
            chatters,
            "{name}: stderr\n{err}"
        );
        assert_eq!(err.contains(chatter), chatters, "{name}: stderr\n{err}");
        let bytes = std::fs::read(&mcap).unwrap();
        let mut log = String::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            if m.channel.topic == "/log" {
                log.push_str(&String::from_utf8_lossy(&m.data));
                log.push('\n');
            }
        }
        assert_eq!(log.contains(&unresolved[9..]), chatters, "{name}: /log");
        assert_eq!(log.contains(chatter), chatters, "{name}: /log");
        eprintln!(
            "{name}: {}",
            said.lines()
                .filter(|l| l.contains("warning") || l.contains("total energy"))
                .collect::<Vec<_>>()
                .join("\n")
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A contact scenario with an elastic bit (0.3 m of the string's section) whose bit-string
/// stiffness is left out (derived, rod on rod); `bit_string` replaces that table.
fn rod_bit_toml(bit_string: &str) -> String {
    format!(
        r#"
[[string.sections]]
length_m = 20.0
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[bottom]
kind = "contact"
[damping]
kind = "none"
[integration]
dt_s = 1.0e-6
[contact]
impact_velocity_m_s = 7.2
[contact.piston]
kind = "rigid"
mass_kg = 12.0
[contact.bit]
kind = "rod"
length_m = 0.3
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[contact.piston_bit]
stiffness_n_m = 1.0e9
[contact.rock]
loading_stiffness_n_m = 6.0e8
unloading_stiffness_n_m = 1.2e9
[contact.bit_string]
{bit_string}
"#
    )
}

/// `calibrate` of a contact whose rod-on-rod stiffness is derived (no `stiffness_n_m`): it
/// used to start the fit from `ln 0` and to score no pulse at all (the single blow had no
/// string end to derive the law from). Now it resolves the law as the run does: the value
/// equals the rod-on-rod formula of the bit's and the string's end elements (recomputed here
/// from the meshes, to 1e-12: the same formula, only `h = L / n` rounded differently);
/// `--no-fit` scores exactly what the scenario with that stiffness written out scores; a fit
/// starts from it and ends finite and no worse than its start.
#[test]
fn calibrate_resolves_a_derived_rod_on_rod_stiffness() {
    use dthsim::commands::calibrate::{calibrate, Fit};
    let load = |text: &str, name: &str| {
        dthsim::scenario::Scenario::from_toml(text, std::path::Path::new(name)).expect("valid")
    };
    let derived = load(&rod_bit_toml("gap_m = 0.0"), "derived.toml");
    let scored = calibrate(&derived, 10, Fit::None).expect("a derived law is scored");
    let [(key, k)] = scored.derived_stiffnesses[..] else {
        panic!("one derived law: {:?}", scored.derived_stiffnesses)
    };
    assert_eq!(key, "contact.bit_string.stiffness_n_m");
    // the formula from the two meshes
    let case = dthsim::case::Case::from_scenario(&derived).expect("case");
    let end = case.model.mesh().elements().last().expect("elements");
    let model = case.contact_model().expect("model").expect("contact");
    let bit_elements = (model.body_nodes().1 - 1) as f64;
    let ea = 2.06e11 * 0.0057;
    let k_formula =
        dthsim::contact::rod_on_rod_stiffness_n_m(ea, 0.3 / bit_elements, ea, end.length_m);
    assert!(
        ((k - k_formula) / k_formula).abs() < 1e-12,
        "{k:e} vs {k_formula:e}"
    );
    assert!(
        scored.residual.is_finite() && scored.fitted.impulse_n_s > 0.0,
        "{:?}",
        scored.fitted
    );
    // written out, the same stiffness scores the same (the run's law, not another)
    let explicit = load(
        &rod_bit_toml(&format!("gap_m = 0.0\nstiffness_n_m = {k:e}")),
        "explicit.toml",
    );
    let scored_explicit = calibrate(&explicit, 10, Fit::None).expect("explicit");
    assert!(scored_explicit.derived_stiffnesses.is_empty());
    assert_eq!(scored.residual, scored_explicit.residual);
    assert_eq!(scored.fitted, scored_explicit.fitted);
    let report = dthsim::commands::calibrate::report(&scored);
    assert!(
        report.contains("contact.bit_string.stiffness_n_m left out in the scenario"),
        "{report}"
    );
    // a short fit starts from it: finite, positive stiffnesses, no worse than the start
    let fitted = calibrate(&derived, 60, Fit::Stiffnesses).expect("fit");
    let law = fitted.spec.string_load.contact().expect("bit-string law");
    assert!(
        law.stiffness_n_m.is_finite() && law.stiffness_n_m > 0.0 && !law.derived,
        "{law:?}"
    );
    assert!(
        fitted.residual <= scored.residual,
        "{} > {}",
        fitted.residual,
        scored.residual
    );
}

/// The striker has no rock or bit contact to fit: `calibrate` refuses to fit it, naming
/// `contact.string_load`, and `--no-fit` scores its derived law (issue 17's preset).
#[test]
fn calibrate_scores_a_striker_and_refuses_to_fit_it() {
    use dthsim::commands::calibrate::{calibrate, Fit};
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let s = dthsim::scenario::Scenario::load(&root.join("scenarios/contact-striker.toml"))
        .expect("preset");
    let e = calibrate(&s, 10, Fit::Stiffnesses)
        .expect_err("nothing to fit")
        .to_string();
    assert!(
        e.contains("contact.string_load") && e.contains("striker") && e.contains("--no-fit"),
        "{e}"
    );
    let scored = calibrate(&s, 10, Fit::None).expect("scored");
    assert_eq!(
        scored.derived_stiffnesses.len(),
        1,
        "{:?}",
        scored.derived_stiffnesses
    );
    assert_eq!(
        scored.derived_stiffnesses[0].0,
        "contact.piston_string.stiffness_n_m"
    );
    // a striker of the string's impedance: the pulse lasts its two-way transit 2 L / a
    // (0.5 m at a = sqrt(E / rho): 195 us), measured on the single blow's grid of 0.7 us
    // (0.4 %) and widened by the contact spring's rise and fall, a few time constants
    // tau = Z / (2 k) = 2.29e5 / (2 x 2.25e11) = 0.5 us (3 tau: 0.8 %): 1.2 %, bound 2 %
    let two_way = 2.0 * 0.5 / (2.06e11f64 / 7850.0).sqrt();
    assert!(
        ((scored.fitted.duration_s - two_way) / two_way).abs() < 0.02,
        "{} vs {two_way}",
        scored.fitted.duration_s
    );
    // a matched striker gives the string all its energy, not more: no energy note
    let text = dthsim::commands::calibrate::report(&scored);
    let ratio = scored.fitted_string_energy_j / scored.piston_energy_j;
    assert!((ratio - 1.0).abs() < 1e-3, "energy ratio {ratio}");
    assert!(!text.contains("note:"), "{text}");
}
