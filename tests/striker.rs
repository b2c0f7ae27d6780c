//! A piston striking the string's bottom end directly (`contact.string_load = "striker"`,
//! scenarios/contact-striker.toml), default contact law (rod on rod, derived from the meshes),
//! automatic mesh and step (the plan takes the step `check` advises, docs/physics.md §7.2),
//! against the closed form of an
//! impact between two elastic rods (docs/physics.md §7.3, wave reflection at the impedance
//! step): plateau `F = Z_s Z v / (Z_s + Z)` for `2 L_s / a`, after which the striker moves at
//! `v (Z - Z_s) / (Z_s + Z)` back (at rest for `Z_s = Z`; `v / 3` back for `Z_s = Z / 2`).
//!
//! Tolerances: the brief's 0.5 % on the plateau and on the duration. The striker's final
//! velocity follows from the impulse `I = F T` through momentum, `v_after = v - I / m`; with
//! `F` and `T` each within 0.5 %, `I` is within 1 %, so `v_after` within `0.01 v` of its
//! closed form.

use dthsim::case::{Case, RunSettings};
use dthsim::solver::{FieldFrame, Observer, Sample};

const V: f64 = 7.2;

struct Force(Vec<(f64, f64)>);

impl Observer for Force {
    fn sample(&mut self, s: &Sample) -> dthsim::solver::ObserverResult {
        self.0.push((s.t_s, s.force_n));
        Ok(())
    }
    fn field(&mut self, _f: &FieldFrame) -> dthsim::solver::ObserverResult {
        Ok(())
    }
}

struct Pulse {
    plateau_n: f64,
    ripple: f64,
    duration_s: f64,
    striker_velocity_m_s: f64,
    closings: u64,
    striker_z: f64,
    string_z: f64,
    striker_length_m: f64,
    a: f64,
    dt: f64,
    /// Half-plateau crossings of the rise and of the fall, s.
    t_up: f64,
    t_down: f64,
    /// The sampled force `(t, |F|)` over the pulse and a few steps after it.
    samples: Vec<(f64, f64)>,
}

/// Time at which `|F|` crosses `level` between samples `i - 1` and `i` (linear).
fn crossing(f: &[(f64, f64)], i: usize, level: f64) -> f64 {
    let (t0, f0) = (f[i - 1].0, f[i - 1].1.abs());
    let (t1, f1) = (f[i].0, f[i].1.abs());
    t0 + (level - f0) / (f1 - f0) * (t1 - t0)
}

fn run(area_factor: f64) -> Pulse {
    run_with(area_factor, None)
}

/// The preset; with `elements = Some(n)`,
/// the string's elements of size `L_s / n` and the step at the Courant number `1/sqrt(2)` (the
/// striker's mesh follows the step: `n` elements); `None` keeps the preset's (automatic) mesh.
fn scenario_text(elements: Option<usize>) -> String {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/contact-striker.toml");
    let mut text = std::fs::read_to_string(&path).expect("the preset exists");
    if let Some(n) = elements {
        let a = (2.06e11f64 / 7850.0).sqrt();
        let h = 0.5 / n as f64;
        let dt = h / (std::f64::consts::SQRT_2 * a);
        text.push_str(&format!("\n[mesh]\nelements = {}\n", (10.0 / h).round()));
        text = text.replacen(
            "[integration]\n",
            &format!("[integration]\ndt_s = {dt:e}\n"),
            1,
        );
    }
    text
}

fn run_with(area_factor: f64, elements: Option<usize>) -> Pulse {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/contact-striker.toml");
    let text = scenario_text(elements);
    let a_s = 0.0057 * area_factor;
    let text = text.replacen(
        "length_m = 0.5\narea_m2 = 0.0057",
        &format!("length_m = 0.5\narea_m2 = {a_s}"),
        1,
    );
    let s = dthsim::scenario::Scenario::from_toml(&text, &path).expect("valid scenario");
    let case = Case::from_scenario(&s).expect("case");
    // the mesh is what `check` advises for the striker's pulse
    let c = s.contact.expect("a contact scenario");
    let end = dthsim::contact::StringEnd::of_model(&case.model).expect("a mesh");
    let lines = dthsim::contact::check_lines(&c, case.plan.dt_s, Some(end));
    if elements.is_none() {
        // the automatic mesh: what `check` advises, and `check` says the target is met
        assert!(case.plan.automatic_mesh && case.plan.automatic_dt);
        let (_, dt_max) = dthsim::contact::striker_advice(&c).expect("an elastic striker");
        assert!(case.plan.dt_s <= dt_max, "{} > {dt_max}", case.plan.dt_s);
        assert!(
            lines
                .iter()
                .any(|l| l.starts_with("striker pulse:") && l.ends_with(": met")),
            "{lines:?}"
        );
    }
    let mut m = case
        .contact_model()
        .expect("model")
        .expect("a contact case");
    let spec = case.run_spec(&RunSettings {
        duration_s: s.integration.duration_s.expect("the preset's duration"),
        sample_every: 1,
        field_every: 0,
        dense_from_s: f64::INFINITY,
        field_stride: 1,
    });
    let mut obs = Force(Vec::new());
    case.simulate_with(&spec, Some(&mut m), &mut obs, None)
        .expect("run");
    let (rho, e) = (7850.0f64, 2.06e11f64);
    let a = (e / rho).sqrt();
    let string_z = 0.0057 * (e * rho).sqrt();
    let striker_z = a_s * (e * rho).sqrt();
    let f = &obs.0;
    let peak = f.iter().fold(0.0f64, |m, x| m.max(x.1.abs()));
    // the closed-form plateau sets the half level (the measured peak carries the front's
    // overshoot)
    let plateau_cf = striker_z * string_z / (striker_z + string_z) * V;
    let half = 0.5 * plateau_cf;
    let up = (1..f.len())
        .find(|&i| f[i].1.abs() >= half)
        .expect("a pulse");
    let down = (up..f.len())
        .find(|&i| f[i].1.abs() < half)
        .expect("the pulse ends");
    let (t_up, t_down) = (crossing(f, up, half), crossing(f, down, half));
    let duration = t_down - t_up;
    // the plateau: mean over the middle half of the pulse
    let mid: Vec<f64> = f
        .iter()
        .filter(|x| x.0 > t_up + 0.25 * duration && x.0 < t_down - 0.25 * duration)
        .map(|x| x.1.abs())
        .collect();
    let plateau = mid.iter().sum::<f64>() / mid.len() as f64;
    let ripple = mid.iter().fold(0.0f64, |r, x| r.max((x - plateau).abs())) / plateau;
    eprintln!("peak {peak:.6e} N");
    Pulse {
        plateau_n: plateau,
        ripple,
        duration_s: duration,
        // along +x: the striker was launched at -V (upwards)
        striker_velocity_m_s: m.piston_mean_velocity_m_s(),
        closings: m.stats().transitions[1].div_ceil(2),
        striker_z,
        string_z,
        striker_length_m: 0.5,
        a,
        dt: case.plan.dt_s,
        t_up,
        t_down,
        samples: f
            .iter()
            .take(down + 8)
            .map(|x| (x.0, x.1.abs()))
            .collect(),
    }
}

fn check(p: &Pulse, label: &str) {
    let (zs, z) = (p.striker_z, p.string_z);
    let plateau_cf = zs * z / (zs + z) * V;
    let duration_cf = 2.0 * p.striker_length_m / p.a;
    // along +x: launched at -V (upwards), leaves at V (Z - Zs) / (Z + Zs) (downwards, back)
    let v_after_cf = V * (z - zs) / (zs + z);
    let e_f = p.plateau_n / plateau_cf - 1.0;
    let e_t = p.duration_s / duration_cf - 1.0;
    eprintln!(
        "{label}: dt = {:.4e} s; plateau {:.6e} N vs {plateau_cf:.6e} N ({:+.3} %), ripple {:.3} %; duration {:.6e} s vs {duration_cf:.6e} s ({:+.3} %); striker after {:+.4} m/s vs {v_after_cf:+.4} m/s; striker-string closings {}",
        p.dt,
        p.plateau_n,
        100.0 * e_f,
        100.0 * p.ripple,
        p.duration_s,
        100.0 * e_t,
        p.striker_velocity_m_s,
        p.closings
    );
    assert!(e_f.abs() <= 0.005, "{label}: plateau {:+.3} %", 100.0 * e_f);
    assert!(
        e_t.abs() <= 0.005,
        "{label}: duration {:+.3} %",
        100.0 * e_t
    );
    assert!(
        (p.striker_velocity_m_s - v_after_cf).abs() <= 0.01 * V,
        "{label}: striker leaves at {} m/s, closed form {v_after_cf} m/s",
        p.striker_velocity_m_s
    );
}

#[test]
fn striker_of_the_strings_impedance_gives_de_saint_venants_pulse_and_stops() {
    let p = run(1.0);
    check(&p, "Z_s = Z");
}

#[test]
fn striker_of_half_the_strings_impedance_matches_the_impedance_step() {
    let p = run(0.5);
    check(&p, "Z_s = Z/2");
}

#[test]
fn edges_measure() {
    let t0 = std::time::Instant::now();
    eprintln!("elements {} in {:?}", dthsim::contact::striker_elements(), t0.elapsed());
    let nu = std::f64::consts::FRAC_1_SQRT_2;
    for n in [12usize, 24, 48, 96, 192] {
        let p = run_with(1.0, Some(n));
        let t_cf = 2.0 * p.striker_length_m / p.a;
        let e = dthsim::contact::striker_duration_error(n, nu, 1.0).unwrap();
        eprintln!(
            "n = {n}: T/dt = {:.4}, rise {:.9} dt, fall {:.9} dt; derived {:.9} {:.9}; pred {:+.4} % bound {:.4} % release {:+.4} % measured {:+.4} %",
            t_cf / p.dt,
            p.t_up / p.dt,
            (p.t_down - t_cf) / p.dt,
            e.edges.rise_steps,
            e.edges.fall_steps,
            100.0 * e.predicted,
            100.0 * e.bound,
            100.0 * e.release,
            100.0 * (p.duration_s / t_cf - 1.0),
        );
        let _ = &p.samples;
    }
}

#[test]
fn edges_scan() {
    let nu = std::f64::consts::FRAC_1_SQRT_2;
    let t0 = std::time::Instant::now();
    let mut line = String::new();
    for n in (12usize..=400).step_by(1) {
        let e = dthsim::contact::striker_edges(n, nu, 1.0).unwrap();
        let tr = dthsim::contact::striker_release_delay(n as f64, nu) / nu;
        let x = 2.0 * n as f64 / nu;
        line.push_str(&format!("{n} {:.4} {:.4} {:.4} {:.4}\n", e.fall_steps, tr, e.fall_steps - tr, x.fract()));
    }
    std::fs::write("/tmp/scan.txt", line).unwrap();
    eprintln!("{:?}", t0.elapsed());
    let t0 = std::time::Instant::now();
    for n in 160..192 { dthsim::contact::striker_edges(n, nu, 1.0).unwrap(); }
    eprintln!("32 edges at 160..192 {:?}", t0.elapsed());
    let t0 = std::time::Instant::now();
    for n in 160..192 { dthsim::contact::striker_release_delay(n as f64, nu); }
    eprintln!("32 t_r at 160..192 {:?}", t0.elapsed());
}

#[test]
fn edges_phase_scan() {
    let nu0 = std::f64::consts::FRAC_1_SQRT_2;
    for n0 in [24usize, 64, 131, 172, 300] {
        let rise = 0.547202558;
        let mut w32 = 0.0f64;
        let mut fine = 0.0f64;
        let mut w64 = 0.0f64;
        for n in n0..n0 + 64 {
            let f = dthsim::contact::striker_edges(n, nu0, 1.0).unwrap().fall_steps - rise;
            if n < n0 + 32 { w32 = w32.max(f); }
            w64 = w64.max(f);
            if n < n0 + 32 {
                let x = 2.0 * n as f64 / nu0;
                for j in 0..8 {
                    let nu = 2.0 * n as f64 / (x.floor() + (j as f64 + 0.5) / 8.0);
                    let e = dthsim::contact::striker_edges(n, nu, 1.0).unwrap();
                    fine = fine.max(e.fall_steps - e.rise_steps);
                }
            }
        }
        eprintln!("n0 {n0}: window32 {w32:.4} window64 {w64:.4} fine32x8 {fine:.4}");
    }
}
