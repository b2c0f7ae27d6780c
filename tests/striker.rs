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
        let line = lines
            .iter()
            .find(|l| l.starts_with("striker pulse:"))
            .expect("the striker's line");
        eprintln!("{line}");
        assert!(line.ends_with(": met"), "{line}");
        // the line names the derived parts (docs/physics.md §7.2)
        for part in ["rise", "fall", "release front", "ring"] {
            assert!(line.contains(part), "{part}: {line}");
        }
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
        samples: f.iter().take(down + 8).map(|x| (x.0, x.1.abs())).collect(),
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

/// The rule's prediction against a measured sequence of meshes (`n` elements over the striker,
/// the string's elements of the same size, Courant number `1/sqrt(2)`):
///
/// - the sampled force is the derived one ([`dthsim::contact::striker_force`], the exact
///   discrete interface problem) up to the contact solver's residual: the contact model accepts
///   forces whose relative law residual is below `1e-9`, and the string's and the striker's
///   solves add round-off (`1e-13`), so every sample up to the fall's crossing agrees within
///   `1e-9` of the plateau;
/// - hence the two edges agree within `2e-9 / s + 1e-12` steps, `s` the force's drop per step
///   across the crossing (relative to the plateau; a sample error `e` moves a linear crossing by
///   at most `e / s` per end) and `1e-12` the round-off of `k dt` and `2 L_s / (a dt)`; the
///   rise also with its closed form ([`dthsim::contact::striker_rise_steps`]);
/// - every measured duration error is within the predicted bound, the bound falls with `n`, and
///   the release front's part falls at its derived order `n^(-4/5)` (the quintic front,
///   docs/physics.md §7.2; the ratio over a doubling is `2^(-4/5)` up to the `theta^6` term of
///   the dispersion, 4 % at `n = 12` from the exact integral, less above).
#[test]
fn the_derived_edges_and_bound_hold_on_a_sequence_of_meshes() {
    let nu = std::f64::consts::FRAC_1_SQRT_2;
    let mut last: Option<(f64, f64)> = None;
    let meshes = [
        (12usize, 1.0),
        (24, 1.0),
        (48, 1.0),
        (96, 1.0),
        (192, 1.0),
        (24, 0.5),
        (96, 0.5),
    ];
    for (n, ratio) in meshes {
        let p = run_with(ratio, Some(n));
        let t_cf = 2.0 * p.striker_length_m / p.a;
        let e_t = p.duration_s / t_cf - 1.0;
        let plateau_cf = p.striker_z * p.string_z / (p.striker_z + p.string_z) * V;
        let z_ratio = p.striker_z / p.string_z;
        let derived = dthsim::contact::striker_force(n, nu, z_ratio).expect("a force");
        let err = dthsim::contact::striker_duration_error(n, nu, z_ratio).expect("edges");
        let (rise, fall) = (p.t_up / p.dt, (p.t_down - t_cf) / p.dt);
        // every sample up to the fall's crossing (the contact closed) against the derived force
        let down = p.samples.len() - 8;
        let worst = (0..=down).fold(0.0f64, |m, k| {
            m.max((p.samples[k].1 / plateau_cf - derived[k].max(0.0)).abs())
        });
        let drop = |k: usize| derived[k - 1] - derived[k];
        let up = (1..derived.len())
            .find(|&k| derived[k] >= 0.5)
            .expect("a rise");
        let (tol_up, tol_down) = (
            2e-9 / drop(up).abs() + 1e-12,
            2e-9 / drop(down).abs() + 1e-12,
        );
        eprintln!(
            "n = {n}, Z_s/Z = {z_ratio}: measured rise {rise:.9} dt, fall {fall:.9} dt; derived {:.9}, {:.9} (samples within {worst:.1e} of the plateau); duration {:+.4} %, derived {:+.4} %, bound {:.4} % (measured / bound {:.2}; release front {:+.4} %)",
            err.edges.rise_steps,
            err.edges.fall_steps,
            100.0 * e_t,
            100.0 * err.predicted,
            100.0 * err.bound,
            e_t.abs() / err.bound,
            100.0 * err.release
        );
        assert!(worst <= 1e-9, "n = {n}: samples off by {worst}");
        assert!(
            (rise - err.edges.rise_steps).abs() <= tol_up,
            "n = {n}: rise"
        );
        assert!(
            (fall - err.edges.fall_steps).abs() <= tol_down,
            "n = {n}: fall"
        );
        assert!(
            e_t.abs() <= err.bound,
            "n = {n}: {e_t} beyond {}",
            err.bound
        );
        if ratio != 1.0 {
            continue;
        }
        if let Some((b0, r0)) = last {
            assert!(err.bound < b0, "n = {n}: the bound does not fall");
            let order = err.release / r0 / 2f64.powf(-0.8);
            assert!((order - 1.0).abs() <= 0.04, "n = {n}: order ratio {order}");
        }
        last = Some((err.bound, err.release));
    }
}

/// The bound is not vacuous: it is the largest `|fall - rise|` over the two phases at the
/// release (of the step grid and of the interface's ring), and the neighbouring meshes
/// `n .. n + 32` (exact, [`dthsim::contact::striker_edges`], checked against the runs above)
/// meet the release at phases that cover both, so their largest error comes within
/// `(A / s) r_ring + r_grid` steps of it: `r_ring`, `r_grid` the covering radii of their phases
/// (half the largest gap, computed here), `A / s` the crossing's move per radian of ring phase
/// (ring amplitude over the smallest smooth drop per step across the crossing), and at most a
/// step per unit of grid phase.
#[test]
fn the_bound_is_reached_by_neighbouring_meshes() {
    let nu = std::f64::consts::FRAC_1_SQRT_2;
    let n0 = dthsim::contact::striker_elements();
    let err = dthsim::contact::striker_duration_error(n0, nu, 1.0).expect("edges");
    let envelope = err.bound * 2.0 * n0 as f64 / nu;
    let (amp, w) = dthsim::contact::striker_ring(nu);
    let (mut worst, mut s_min) = (0.0f64, f64::INFINITY);
    let (mut ring, mut grid) = (Vec::new(), Vec::new());
    for m in n0..n0 + 32 {
        let e = dthsim::contact::striker_edges(m, nu, 1.0).expect("edges");
        worst = worst.max((e.fall_steps - e.rise_steps).abs());
        let x = 2.0 * m as f64 / nu;
        ring.push((w * x).rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU);
        grid.push(x.fract());
        // the smooth part (ring removed) across its fall's crossing
        let f = dthsim::contact::striker_force(m, nu, 1.0).expect("a force");
        let s = |k: usize| f[k] - amp * (k as f64 * w).sin();
        let k = (x as usize..f.len()).find(|&k| s(k) < 0.5).expect("a fall");
        s_min = s_min.min(s(k - 1) - s(k));
    }
    let radius = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let wrap = 1.0 + v[0] - v[v.len() - 1];
        0.5 * v.windows(2).map(|p| p[1] - p[0]).fold(wrap, f64::max)
    };
    let (r_ring, r_grid) = (radius(ring) * std::f64::consts::TAU, radius(grid));
    let tol = amp / s_min * r_ring + r_grid;
    eprintln!(
        "n = {n0}: bound {envelope:.4} steps ({:.4} %), neighbours' largest {worst:.4} steps ({:.3} of it); ring radius {r_ring:.3} rad, grid radius {r_grid:.3}, smallest smooth drop {s_min:.3}: tolerance {tol:.3} steps",
        100.0 * err.bound,
        worst / envelope
    );
    assert!(worst >= envelope - tol, "{worst} < {envelope} - {tol}");
}
