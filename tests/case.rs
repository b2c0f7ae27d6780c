//! The case layer (issue 14): one path from scenario to run.
//!
//! * A time-domain sweep of a contact scenario integrates the contact model (it used to
//!   integrate the `[excitation]` table silently): two impact velocities give different rows,
//!   and a row equals `dthsim run` of the same scenario and duration.
//! * No module under `src/` other than `main.rs` names `crate::commands` (the studies and the
//!   lower layers do not reach up into the command layer; commands use `super::`).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use dthsim::sweep::{run_sweep, SweepSpec};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(tag: &str) -> PathBuf {
    common::temp_dir(&format!("case-{tag}"))
}

/// String length of the small contact case, m: the calibrated 128.07 m preset shortened so the
/// test stays cheap, with its element size kept (4420 elements over 128.07 m = 0.029 m, the
/// preset's Courant number 1/sqrt(2) at its dt = 4e-6 s).
const LENGTH_M: f64 = 20.0;
const ELEMENTS: usize = 690;
const DURATION_S: f64 = 0.1;

/// The contact preset at `LENGTH_M`, with every-step probe output at `0.3 l` (so the run's file
/// holds every sample the sweep's last-period window sees).
fn small_contact_scenario(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/contact-paper-128m.toml")).unwrap();
    let text = text
        .replace("length_m = 128.07 ", &format!("length_m = {LENGTH_M:?} "))
        .replace("elements = 4420 ", &format!("elements = {ELEMENTS} "))
        .replace(
            "duration_s = 1.0 ",
            &format!("duration_s = {DURATION_S:?} "),
        );
    assert!(
        text.contains(&format!("length_m = {LENGTH_M:?}")),
        "preset changed"
    );
    assert!(
        text.contains(&format!("elements = {ELEMENTS}")),
        "preset changed"
    );
    let depth = 0.3 * LENGTH_M;
    let text = format!(
        "{text}\n[output]\nsample_rate_hz = 250000.0\nprobes = [{{ name = \"p\", depth_m = {depth:?} }}]\n"
    );
    let p = dir.join("contact-small.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// `dthsim run SCENARIO [--duration D] -o OUT`, asserting success (stderr shown otherwise).
fn run_ok(scenario: &Path, duration: Option<&str>, out: &Path) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dthsim"));
    c.arg("run").arg(scenario);
    if let Some(d) = duration {
        c.args(["--duration", d]);
    }
    let st = c.arg("-o").arg(out).output().unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
}

fn probe_stress_from_mcap(path: &Path, from_s: f64) -> Vec<f64> {
    let buf = std::fs::read(path).unwrap();
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        if m.channel.topic != "/probes" {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        let t = v["t_s"].as_f64().unwrap();
        if t >= from_s {
            out.push(v["stress_pa"][0].as_f64().unwrap());
        }
    }
    out
}

#[test]
fn time_domain_sweep_of_a_contact_scenario_runs_the_contact_model_like_run() {
    let dir = tmp("contact-sweep");
    let scenario = small_contact_scenario(&dir);
    let spec_path = dir.join("spec.toml");
    std::fs::write(
        &spec_path,
        format!(
            "scenario = {:?}\nmethod = \"time_domain\"\nduration_s = {DURATION_S:?}\ndepth_fraction = 0.3\noutput = \"unused.csv\"\n[[parameters]]\nkey = \"contact.impact_velocity_m_s\"\nvalues = [7.2, 3.6]\n",
            scenario.display().to_string()
        ),
    )
    .unwrap();
    let spec = SweepSpec::load(&spec_path).unwrap();
    let table = run_sweep(&spec, None).unwrap();
    let ptp = table.column("ptp_stress_pa").unwrap();
    let peak = table.column("peak_stress_pa").unwrap();
    assert_eq!(ptp.len(), 2);
    // Half the impact velocity: a different blow (a prescribed force would give equal rows).
    assert!(
        (ptp[0] - ptp[1]).abs() > 0.05 * ptp[0],
        "rows must differ: {ptp:?}"
    );

    // `dthsim run` of the same scenario (7.2 m/s, the preset's) and duration.
    let mcap = dir.join("run.mcap");
    run_ok(&scenario, None, &mcap);
    // The sweep summarises t >= duration - T (T = the contact period, 0.05 s).
    let window = DURATION_S - 0.05;
    let stress = probe_stress_from_mcap(&mcap, window);
    assert!(stress.len() > 10_000, "{} samples", stress.len());
    let hi = stress.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let lo = stress.iter().cloned().fold(f64::INFINITY, f64::min);
    let (run_peak, run_ptp) = (hi.max(-lo), hi - lo);
    println!(
        "sweep rows p2p {:.6e} / {:.6e} Pa; run p2p {run_ptp:.6e} Pa, peak {run_peak:.6e} Pa",
        ptp[0], ptp[1]
    );
    // The same arithmetic on the same samples: equal to rounding of the JSON round trip
    // (shortest round-trip printing, exact), so 1e-12 relative is a bound with room.
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    assert!(
        rel(ptp[0], run_ptp) <= 1e-12,
        "p2p sweep {} vs run {run_ptp}",
        ptp[0]
    );
    assert!(
        rel(peak[0], run_peak) <= 1e-12,
        "peak sweep {} vs run {run_peak}",
        peak[0]
    );
}

/// Every `.rs` file under `src/` (recursively).
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn nothing_below_the_command_layer_imports_commands() {
    let src = root().join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    assert!(files.len() > 20, "found the sources");
    let mut offenders = Vec::new();
    for f in files {
        if f == src.join("main.rs") {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        for (i, line) in text.lines().enumerate() {
            if line.contains("crate::commands") || line.contains("dthsim::commands") {
                offenders.push(format!("{}:{}: {}", f.display(), i + 1, line.trim()));
            }
        }
    }
    assert!(offenders.is_empty(), "{}", offenders.join("\n"));
}

/// `dthsim::run` (the one-call API) returns the same probe values as the MCAP file of
/// `dthsim run` with the same scenario and duration: the same case, step and sampling, so the
/// values are equal to the JSON round trip (exact for shortest round-trip printing).
#[test]
fn one_call_api_equals_the_run_command() {
    let dir = tmp("api");
    let scenario = root().join("scenarios/paper-l4-60m.toml");
    let mcap = dir.join("run.mcap");
    run_ok(&scenario, Some("0.06"), &mcap);
    let s = dthsim::scenario::Scenario::load(&scenario).unwrap();
    let r = dthsim::run(
        &s,
        &dthsim::Options {
            duration_s: Some(0.06),
            ..Default::default()
        },
    )
    .unwrap();
    let buf = std::fs::read(&mcap).unwrap();
    let mut k = 0usize;
    let mut worst = 0.0f64;
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        if m.channel.topic != "/probes" {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        assert_eq!(v["t_s"].as_f64().unwrap(), r.t_s[k], "sample {k} time");
        for (i, x) in v["stress_pa"].as_array().unwrap().iter().enumerate() {
            let a = x.as_f64().unwrap();
            let b = r.stress_pa[i][k];
            worst = worst.max((a - b).abs() / b.abs().max(1.0));
        }
        k += 1;
    }
    assert_eq!(k, r.t_s.len(), "same number of samples");
    assert!(k > 500, "{k} samples");
    assert!(worst <= 1e-12, "largest relative difference {worst:e}");
}

/// `dthsim export FILE --topic /probes --csv OUT` writes the channel's values exactly (shortest
/// round-trip numbers), one row per message, and refuses to overwrite its input.
#[test]
fn export_writes_a_channel_as_csv_and_never_its_input() {
    let dir = tmp("export");
    let mcap = dir.join("run.mcap");
    let scenario = root().join("scenarios/paper-l4-60m.toml");
    let bin = env!("CARGO_BIN_EXE_dthsim");
    run_ok(&scenario, Some("0.02"), &mcap);
    let csv = dir.join("probes.csv");
    let st = Command::new(bin)
        .arg("export")
        .arg(&mcap)
        .args(["--topic", "/probes", "--csv"])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "stress_pa[1]").unwrap();
    let tcol = header.iter().position(|h| *h == "t_s").unwrap();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let buf = std::fs::read(&mcap).unwrap();
    let mut k = 0;
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        if m.channel.topic != "/probes" {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        assert_eq!(rows[k][tcol], v["t_s"].as_f64().unwrap());
        assert_eq!(rows[k][col], v["stress_pa"][1].as_f64().unwrap());
        k += 1;
    }
    assert_eq!(k, rows.len());
    // the input is never the output
    let before = std::fs::read(&mcap).unwrap();
    let st = Command::new(bin)
        .arg("export")
        .arg(&mcap)
        .args(["--topic", "/probes", "--csv"])
        .arg(&mcap)
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    assert_eq!(std::fs::read(&mcap).unwrap(), before, "input unchanged");
    // a protobuf channel or an unknown topic: a one-line error naming the JSON channels
    let st = Command::new(bin)
        .arg("export")
        .arg(&mcap)
        .args(["--topic", "/scene", "--csv"])
        .arg(dir.join("x.csv"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&st.stderr);
    assert_eq!(st.status.code(), Some(2), "{err}");
    assert!(err.contains("/probes") && err.lines().count() == 1, "{err}");
    assert!(!dir.join("x.csv").exists());
}

/// Issue 18: at 128.07 m with the paper's pulse and the scenario's 311 J blow (`[hammer]` 12 kg
/// at 7.2 m/s), `check` prints the steady work per blow and the energy-limited bound, and `run`
/// warns on stderr (and in /log); the figures are those of `dthsim::analytic::energy`.
#[test]
fn run_and_check_state_the_steady_work_per_blow_and_warn() {
    let scenario = root().join("scenarios/paper-l1-128m.toml");
    let s = dthsim::scenario::Scenario::load(&scenario).unwrap();
    assert_eq!(s.blow_energy_j, Some(0.5 * 12.0 * 7.2 * 7.2));
    let e = dthsim::analytic::energy::energy_report(&s, s.blow_energy_j).unwrap();
    // the issue quotes about 4.67 kJ (harmonic sum, zeta = 0.001, T = 0.05 s)
    assert!(
        (e.steady_work_per_blow_j - 4670.0).abs() < 10.0,
        "{}",
        e.steady_work_per_blow_j
    );
    let warning = e.warning().expect("4.67 kJ > 311 J: energy-limited");
    let bin = env!("CARGO_BIN_EXE_dthsim");
    let check = Command::new(bin)
        .arg("check")
        .arg(&scenario)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&check.stdout);
    assert!(out.contains(&e.line()) && out.contains(&warning), "{out}");
    let dir = tmp("energy");
    let run = Command::new(bin)
        .arg("run")
        .arg(&scenario)
        .args(["--duration", "0.01", "-o"])
        .arg(dir.join("r.mcap"))
        .output()
        .unwrap();
    assert!(run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains(&warning), "{err}");
    assert!(warning.contains("unlimited energy source") && warning.contains("0.258"));
}

/// A small two-way contact case (12 m, rigid piston and bit, 5 ms blow period).
const EXECUTOR_SCENARIO: &str = r#"
name = "executor"
[[string.sections]]
length_m = 12.0
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[mesh]
elements = 60
[top]
kind = "free"
[bottom]
kind = "contact"
[damping]
kind = "none"
[integration]
dt_s = 2.0e-6
duration_s = 0.02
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

/// Checks that the contact figures come through the loop, each just before its sample, and
/// fails on its `fail_at`-th sample (1: the one at rest; 0: never).
struct Watch {
    fail_at: u64,
    samples: u64,
    contact_pending: bool,
    blows: usize,
    events: usize,
}

impl dthsim::solver::Observer for Watch {
    fn contact(
        &mut self,
        s: &dthsim::solver::Sample,
        c: &dthsim::contact::ContactRecord<'_>,
    ) -> dthsim::solver::ObserverResult {
        assert!(!self.contact_pending, "one record per sample");
        assert_eq!(c.state.t_s, s.t_s, "the record is of the sample's step");
        self.contact_pending = true;
        self.blows += c.blows.len();
        self.events += c.events.len();
        Ok(())
    }
    fn sample(&mut self, _s: &dthsim::solver::Sample) -> dthsim::solver::ObserverResult {
        assert!(self.contact_pending, "the record comes before its sample");
        self.contact_pending = false;
        self.samples += 1;
        if self.samples == self.fail_at {
            // the observer's own error type, handed back typed to the caller
            return Err(dthsim::solver::ObserverError::new(std::io::Error::other(
                "observer stops here",
            )));
        }
        Ok(())
    }
    fn field(&mut self, _f: &dthsim::solver::FieldFrame) -> dthsim::solver::ObserverResult {
        Ok(())
    }
}

/// The executor (issue 14): `Case::execute` returns the simulation's stop reason and keeps its
/// statistics after a failure (here an observer error on the 11th sample: 10 samples written,
/// the loop stopped at the 11th sample's step and time); a finished run hands every finished
/// blow and every contact event to the observer through the loop (`Observer::contact`), the
/// same counts the model reports itself.
#[test]
fn execute_keeps_the_statistics_after_a_failure_and_delivers_contact_figures() {
    use dthsim::case::{Case, RunSettings};
    use dthsim::solver::{SolverError, StopReason};
    let s = dthsim::scenario::Scenario::from_toml(EXECUTOR_SCENARIO, Path::new("executor.toml"))
        .expect("valid");
    let case = Case::from_scenario(&s).expect("case");
    let every = 50;
    let spec = case.run_spec(&RunSettings {
        duration_s: 0.02,
        sample_every: every,
        field_every: 0,
        dense_from_s: f64::INFINITY,
        field_stride: 1,
    });
    let watch = |fail_at| Watch {
        fail_at,
        samples: 0,
        contact_pending: false,
        blows: 0,
        events: 0,
    };
    // a failure: the statistics are the loop's own, up to the failing sample
    let mut m = case.contact_model().expect("model").expect("contact");
    let mut obs = watch(11);
    let run = case.execute(&spec, Some(&mut m), &mut obs, None);
    match &run.reason {
        Err(SolverError::Observer(e)) => {
            let io = e
                .downcast_ref::<std::io::Error>()
                .expect("the io::Error, typed");
            assert_eq!(io.to_string(), "observer stops here");
        }
        other => panic!("an observer failure, got {other:?}"),
    }
    assert_eq!(run.stats.samples, 10);
    assert_eq!(run.stats.steps, 10 * every);
    assert_eq!(run.stats.t_end_s, (10 * every) as f64 * spec.dt_s);
    assert_eq!(run.stats.dofs, case.model.dof_count());
    assert!(!run.stats.formulation.is_empty() && run.stats.loop_s > 0.0);
    // finished: every blow closed before the last sample and every event came through
    let mut m = case.contact_model().expect("model").expect("contact");
    m.set_record_events(true);
    let mut obs = watch(0);
    let run = case.execute(&spec, Some(&mut m), &mut obs, None);
    assert!(
        matches!(run.reason, Ok(StopReason::Finished)),
        "{:?}",
        run.reason
    );
    let steps = (0.02 / spec.dt_s).round() as u64;
    assert_eq!(run.stats.steps, steps);
    assert_eq!(obs.samples, steps / every + 1);
    let last = m.finish_blow();
    // blows at 0, 5, 10, 15 ms: the first three closed by the launch of the next
    assert_eq!(last.index, 4);
    assert_eq!(obs.blows as u64, last.index - 1);
    let transitions: u64 = m.stats().transitions.iter().sum();
    assert!(transitions > 0);
    assert_eq!(obs.events as u64, transitions);
}
