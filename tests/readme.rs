//! Every figure the README states is recomputed here (issue 19): each test runs the command or
//! spec the README names, formats the result the way the README prints it, and requires the
//! README to contain exactly that text (whitespace-normalised, so line breaks do not matter).
//! A README edit without the computation behind it, or a change of behaviour that moves a
//! figure, fails here.

mod common;

use std::path::PathBuf;
use std::process::Command;

use dthsim::sweep::{run_sweep, SweepSpec};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The README with every run of whitespace collapsed to one space.
fn readme() -> String {
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn assert_readme_says(phrase: &str) {
    let r = readme();
    assert!(
        r.contains(phrase),
        "README must state the computed figure:\n  {phrase}\n(it does not; update README.md or find what changed)"
    );
}

fn sweep(spec: &str) -> dthsim::sweep::SweepTable {
    let spec = SweepSpec::load(&root().join(spec)).unwrap();
    run_sweep(&spec, None).unwrap()
}

/// The row of the largest `ptp_stress_pa`: `(length_m, ptp in MPa)`.
fn max_ptp(t: &dthsim::sweep::SweepTable) -> (f64, f64) {
    let l = t.column("length_m").unwrap();
    let p = t.column("ptp_stress_pa").unwrap();
    let (i, v) = p
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    (l[i], v / 1e6)
}

fn dthsim(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_dthsim"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "dthsim {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// "At x = 0.3 l and 2000 harmonics the peak-to-peak stress is 1657 MPa at 128.07 m > ..."
/// (`dthsim sweep scenarios/sweeps/paper-lengths.toml`).
#[test]
fn paper_lengths_ordering() {
    let t = sweep("scenarios/sweeps/paper-lengths.toml");
    let l = t.column("length_m").unwrap();
    let p = t.column("ptp_stress_pa").unwrap();
    let mut rows: Vec<(f64, f64)> = l.into_iter().zip(p).collect();
    rows.sort_by(|a, b| b.1.total_cmp(&a.1));
    let phrase = rows
        .iter()
        .map(|(l, p)| format!("{:.0} MPa at {l} m", p / 1e6))
        .collect::<Vec<_>>()
        .join(" > ");
    assert_readme_says(&format!(
        "At x = 0.3 l and 2000 harmonics the peak-to-peak stress is {phrase}"
    ));
}

/// The hammer-body example (`dthsim sweep scenarios/sweeps/fe-hammer.toml`) against the
/// uniform string on the same grid, harmonics and probe.
#[test]
fn hammer_body_moves_the_first_resonance() {
    let (lh, ph) = max_ptp(&sweep("scenarios/sweeps/fe-hammer.toml"));
    // the uniform string on the same grid: the spec with the paper's scenario
    let dir = common::temp_dir("readme");
    let text = std::fs::read_to_string(root().join("scenarios/sweeps/fe-hammer.toml")).unwrap();
    let scen = root().join("scenarios/paper-l1-128m.toml");
    let text = text.replace(
        "scenario = \"../string-with-hammer.toml\"",
        &format!("scenario = {:?}", scen.display().to_string()),
    );
    assert!(text.contains("paper-l1-128m"), "spec changed");
    let p = dir.join("uniform.toml");
    std::fs::write(&p, text).unwrap();
    let spec = SweepSpec::load(&p).unwrap();
    let (lu, pu) = max_ptp(&run_sweep(&spec, None).unwrap());
    assert_readme_says(&format!(
        "the first resonance moves from {lu:.2} m to {lh:.2} m and its peak-to-peak stress at 0.3 l is {ph:.0} MPa against {pu:.0} MPa on the uniform string"
    ));
}

/// The automatic discretisation's figures for the paper's pulse (`dthsim check`).
#[test]
fn automatic_discretisation_figures() {
    let out = dthsim(&["check", "scenarios/paper-l1-128m.toml"]);
    let hz: f64 = out
        .split("highest frequency of interest ")
        .nth(1)
        .and_then(|r| r.split(" Hz").next())
        .and_then(|v| v.parse().ok())
        .expect("check prints the highest frequency");
    assert_readme_says(&format!(
        "{:.2} kHz for the paper's pulse",
        (hz / 1e3 * 100.0).round() / 100.0
    ));
    let elements: usize = out
        .split("mesh: ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .expect("check prints the element count");
    assert_readme_says(&format!("the {} DOFs of the 128 m default", elements + 1));
}

/// The time constant quoted for the main job: `1/(zeta omega_1)` at 128.07 m with zeta = 0.001
/// and the FE fundamental that `dthsim modes` prints.
#[test]
fn main_job_time_constant() {
    let out = dthsim(&["modes", "scenarios/paper-l1-128m.toml", "-k", "1"]);
    let f1: f64 = out
        .lines()
        .find_map(|l| {
            let mut w = l.split_whitespace();
            (w.next() == Some("1")).then(|| w.next()?.parse().ok())?
        })
        .expect("modes prints mode 1");
    let tau = 1.0 / (0.001 * 2.0 * std::f64::consts::PI * f1);
    assert_readme_says(&format!("(time constant `1/(zeta omega_1)` = {tau:.0} s)"));
}

/// The calibration figures of the three contact presets (`dthsim calibrate PRESET --no-fit`).
#[test]
fn contact_preset_calibration_table() {
    for preset in [
        "contact-paper-128m",
        "contact-paper-128m-net-force",
        "contact-granite-4in",
    ] {
        let out = dthsim(&["calibrate", &format!("scenarios/{preset}.toml"), "--no-fit"]);
        let pct = |name: &str| -> f64 {
            let line = out
                .lines()
                .find(|l| l.trim_start().starts_with(name))
                .unwrap_or_else(|| panic!("{name} row in\n{out}"));
            line.split_whitespace()
                .rev()
                .nth(1)
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| panic!("{line}"))
        };
        let shape: f64 = out
            .split("shape (relative L2 after aligning starts): ")
            .nth(1)
            .and_then(|r| r.split(" %").next())
            .and_then(|v| v.parse().ok())
            .expect("shape");
        let residual: f64 = out
            .split("residual (sum of squared relative errors): ")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .expect("residual");
        let res = if residual < 0.1 {
            format!("{residual:.2e}")
        } else {
            format!("{residual:.3}")
        };
        let phrase = format!(
            "duration {:+.1} %, peak {:+.1} %, impulse {:+.1} %, shape {shape:.1} %, residual {res} |",
            pct("duration"),
            pct("peak"),
            pct("impulse"),
        );
        assert_readme_says(&format!("`scenarios/{preset}.toml`"));
        assert_readme_says(&phrase);
    }
}

/// The "Planning a hole" example (`dthsim plan scenarios/plans/paper-pipe-6m-rods.toml`): every
/// table row the README shows and its counts line are lines of the plan's summary.
#[test]
fn planning_a_hole_example() {
    let spec =
        dthsim::plan::PlanSpec::load(&root().join("scenarios/plans/paper-pipe-6m-rods.toml"))
            .unwrap();
    let t = dthsim::plan::run_plan(&spec).unwrap();
    let summary = dthsim::plan::output::summary(
        &spec,
        &t,
        std::path::Path::new("plan.csv"),
        std::path::Path::new("plan.svg"),
    );
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    let section = text
        .split("## Planning a hole")
        .nth(1)
        .expect("README has the section");
    let rows: Vec<&str> = section
        .lines()
        .skip_while(|l| !l.starts_with("| rods |"))
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert!(rows.len() >= 4, "README shows the worst rows");
    for row in rows {
        assert!(
            summary.lines().any(|l| l == row),
            "README row not in the plan's summary:\n{row}\nsummary:\n{summary}"
        );
    }
    let counts = summary
        .lines()
        .find(|l| l.starts_with(&format!("{} lengths:", t.rows.len())))
        .expect("summary counts line");
    assert_readme_says(counts);
}

/// "At 128.07 m with the paper's pulse the steady work is ... kJ per blow against a 311 J blow
/// (bound factor ...)": the energy report of the paper scenario with the 12 kg piston at 7.2 m/s.
#[test]
fn steady_work_per_blow_at_the_first_resonance() {
    let s = dthsim::scenario::Scenario::load(&root().join("scenarios/paper-l1-128m.toml")).unwrap();
    let blow = dthsim::analytic::energy::piston_blow_energy_j(12.0, 7.2);
    let r = dthsim::analytic::energy::energy_report(&s, Some(blow)).unwrap();
    assert_readme_says(&format!(
        "the steady work is {:.3} kJ per blow against a {blow:.0} J blow (bound factor {:.3};",
        r.steady_work_per_blow_j / 1e3,
        r.amplitude_factor()
    ));
}
