//! `dthsim check` describes `[blow_timing]` (issue 18; docs/physics.md §3.1): the seed and each
//! variability with its units, the expected impact energy of a contact run `E0 E[a²]`, and the
//! probability per blow that a blow is pushed to one step after the previous launch.
//!
//! The printed figures are checked against independent computations: `E[a²]` and the
//! probability by quadrature of the normal density (trapezoid, step 1e-4 over +-12 sd, error
//! far below the 4 printed digits), `E0` from the preset's piston. Tolerance: half a unit of
//! the last printed digit (`{:.4e}`: relative <= 5e-5, taken as 1e-4; the probability is printed
//! `{:.3e}`: <= 5e-4 / 2.339 = 2.1e-4, taken as 3e-4).

use std::path::Path;

fn preset(name: &str, extra: &str) -> dthsim::scenario::Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name);
    let text = std::fs::read_to_string(&path).expect("the preset exists") + extra;
    dthsim::scenario::Scenario::from_toml(&text, &path).expect("valid scenario")
}

fn density(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// `int_lo^hi f(z) g(z) dz` by the trapezoid rule.
fn quad(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let n = ((hi - lo) / 1e-4).ceil() as usize;
    let h = (hi - lo) / n as f64;
    let mut s = 0.5 * (f(lo) * density(lo) + f(hi) * density(hi));
    for i in 1..n {
        let z = lo + i as f64 * h;
        s += f(z) * density(z);
    }
    s * h
}

/// The number after `key` in `line` (up to the next space, comma, semicolon or parenthesis).
fn number_after(line: &str, key: &str) -> f64 {
    let at = line.find(key).unwrap_or_else(|| panic!("{key} in {line}")) + key.len();
    let rest = &line[at..];
    let end = rest.find([' ', ',', ';', ')']).unwrap_or(rest.len());
    rest[..end]
        .parse()
        .unwrap_or_else(|e| panic!("{key}: {e} in {line}"))
}

#[test]
fn check_prints_the_blow_timing_of_a_contact_run() {
    let (s_t, s_w, s_a, r) = (0.0125, 1e-4, 0.3, 0.5);
    let s = preset(
        "contact-paper-128m.toml",
        &format!("\n[blow_timing]\nseed = 42\nblow_time_std_s = {s_t}\nperiod_walk_std_s = {s_w}\namplitude_cv = {s_a}\nf0_rate_hz_per_s = {r}\n"),
    );
    let report = dthsim::commands::modes::check_report(&s).expect("check");
    let lines: Vec<&str> = report
        .lines()
        .filter(|l| l.starts_with("blow timing:"))
        .collect();
    eprintln!("{}", lines.join("\n"));
    assert_eq!(lines.len(), 3, "{report}");
    assert!(lines[0].contains("seed 42;"));
    assert_eq!(number_after(lines[0], "blow_time_std_s = "), s_t);
    assert!(lines[0].contains(&format!("blow_time_std_s = {s_t:e} s")));
    assert!(lines[0].contains(&format!("period_walk_std_s = {s_w:e} s per blow")));
    assert!(lines[0].contains(&format!("amplitude_cv = {s_a} (of the impact velocity)")));
    assert!(lines[0].contains(&format!("f0_rate_hz_per_s = {r} Hz/s")));
    // E[a²] with a = max(0, 1 + s_a z): the integrand vanishes below z = -1/s_a
    let ea2 = quad(-1.0 / s_a, 12.0, |z| (1.0 + s_a * z).powi(2));
    let c = s.contact.expect("a contact scenario");
    let e0 = 0.5 * c.piston.mass_kg() * c.impact_velocity_m_s.powi(2);
    let printed_e0 = number_after(lines[1], "m v0²/2 = ");
    let printed = number_after(lines[1], "E0 E[a²] = ");
    eprintln!(
        "E[a²] quadrature {ea2:.8}; E0 {e0} J; E0 E[a²] {:.6e} J",
        e0 * ea2
    );
    assert!(
        (printed_e0 / e0 - 1.0).abs() <= 1e-4,
        "{printed_e0} vs {e0}"
    );
    assert!(
        (printed / (e0 * ea2) - 1.0).abs() <= 1e-4,
        "{printed} vs {}",
        e0 * ea2
    );
    assert!(ea2 > 1.0 + s_a * s_a - 1e-3 && ea2 < 1.0 + s_a * s_a);
    // P(T + e_{k+1} - e_k <= 0), the difference normal with sd sqrt(2) s_t
    let x = c.period_s / (std::f64::consts::SQRT_2 * s_t);
    let p = quad(-12.0 - x, -x, |_| 1.0);
    let printed_p = number_after(lines[2], "T = 5e-2 s: ");
    eprintln!("swap probability quadrature {p:.6e}");
    assert!((printed_p / p - 1.0).abs() <= 3e-4, "{printed_p} vs {p}");
    assert!(lines[2].contains("launched one step after the previous launch"));
}

#[test]
fn check_says_when_the_blows_are_regular() {
    let s = preset("contact-paper-128m.toml", "");
    let report = dthsim::commands::modes::check_report(&s).expect("check");
    assert!(
        report
            .lines()
            .any(|l| l.starts_with("blow timing: regular ([blow_timing] not given)")),
        "{report}"
    );
}

#[test]
fn check_prints_the_blow_timing_of_a_prescribed_train() {
    let s = preset(
        "paper-l1-128m.toml",
        "\n[blow_timing]\nseed = 5\namplitude_cv = 0.1\n",
    );
    let report = dthsim::commands::modes::check_report(&s).expect("check");
    let lines: Vec<&str> = report
        .lines()
        .filter(|l| l.starts_with("blow timing:"))
        .collect();
    assert_eq!(lines.len(), 3, "{report}");
    assert!(lines[0].contains("amplitude_cv = 0.1 (of the force amplitude)"));
    let ea2 = quad(-10.0, 12.0, |z| (1.0 + 0.1 * z).powi(2));
    let printed = number_after(lines[1], "E[a²] = ");
    assert!((printed / ea2 - 1.0).abs() <= 1e-6, "{printed} vs {ea2}");
    // no jitter of the times: no blow can overtake the previous one
    assert_eq!(number_after(lines[2], "s: "), 0.0);
}

/// README's sweep "Output columns" paragraph lists the time-domain sweep's columns as the CSV
/// writes them (`dthsim::sweep::time_domain::TIME_DOMAIN_COLUMNS`), in order.
#[test]
fn readme_lists_the_time_domain_sweep_columns() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md"))
        .expect("README.md");
    let flat = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let listed = format!(
        "`{}`",
        dthsim::sweep::time_domain::TIME_DOMAIN_COLUMNS.join(", ")
    );
    assert!(flat.contains(&listed), "README does not list {listed}");
}
