//! Robustness of the user-facing boundary (issue 10): malformed scenarios, CSV force tables,
//! command-line flags and output paths each give a one-line message naming the file, the key
//! or row, the value and what is allowed, with exit code 2 for bad input or usage and 1 for a
//! failure at run time; the numerical guards end a diverging run with a finished MCAP marked
//! failed; SIGTERM finishes the file; and bounded fuzzing (proptest) of the scenario parser and
//! the CSV loader never panics. Runs the real binary. Extends `tests/scenario_errors.rs` and
//! `tests/run_cli.rs` (their cases are not repeated here).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dthsim::excitation::tabulated::parse_force_table;
use dthsim::excitation::ExcitationError;
use dthsim::scenario::{Scenario, ScenarioError};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

/// A small, fast scenario (20 m, 40 elements, physical formulation).
const BASE: &str = r#"name = "robust"
[[string.sections]]
length_m = 20.0
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[mesh]
elements = 40
[damping]
kind = "rayleigh"
alpha_per_s = 1.0
beta_s = 1e-6
[integration]
dt_s = 2e-5
[output]
sample_rate_hz = 1000.0
field_rate_hz = 10.0
"#;

mod common;
use common::{bin, run};

fn tmp_dir() -> PathBuf {
    common::temp_dir("robustness")
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = tmp_dir().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

type Meta = BTreeMap<String, BTreeMap<String, String>>;

/// Per-channel counts from the summary and all metadata records of a finished MCAP file.
fn read_mcap(path: &Path) -> (BTreeMap<String, u64>, Meta) {
    let (counts, meta) = common::read_mcap(path);
    (counts, meta.into_iter().collect())
}

/// Last log time in seconds of the messages on `topic` (reads every message: the file must be
/// readable from start to end, not only its summary).
fn last_time_s(path: &Path, topic: &str) -> f64 {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| m.log_time as f64 * 1e-9)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// One malformed scenario or invocation.
struct Case {
    name: &'static str,
    /// Scenario text (written to `<name>.toml`; `{S}` in `args` is its path), or `None`.
    scenario: Option<String>,
    /// Arguments; `{S}` = scenario path, `{O}` = a fresh output path in the temp folder.
    args: Vec<&'static str>,
    code: i32,
    /// Fragments the first line of stderr must contain (`{S}` = the scenario path).
    want: Vec<&'static str>,
    /// Whether stderr must be exactly one line (clap's usage errors are not: see the report).
    one_line: bool,
    /// Whether the run may leave its output file (`--counts-json` is only checked after the
    /// run: see `counts_json_path_is_checked_before_the_run`).
    output_allowed: bool,
}

fn with(key_line: &str, replacement: &str) -> String {
    assert!(BASE.contains(key_line), "{key_line}");
    BASE.replace(key_line, replacement)
}

fn append(extra: &str) -> String {
    format!("{BASE}{extra}\n")
}

fn cases(dir: &Path) -> Vec<Case> {
    // CSV files next to the scenarios (paths resolve relative to the scenario's folder).
    for (name, text) in [
        ("notnum.csv", "time_s,force_n\n0,0\n1e-4,abc\n"),
        ("order.csv", "0,0\n1e-4,5\n5e-5,3\n"),
        ("one.csv", "0,0\n"),
        ("cols.csv", "0,0\n1e-4,5,6\n"),
        ("inf.csv", "0,1\n1e-4,inf\n"),
        ("negt.csv", "-1,0\n1e-4,5\n"),
        ("ok.csv", "0,0\n1e-3,5\n"),
    ] {
        std::fs::write(dir.join(name), text).unwrap();
    }
    std::fs::write(dir.join("binary.csv"), b"\xff\xfe0,0\n1,1\n").unwrap();
    let csv = |file: &str| append(&format!("[excitation]\nkind = \"csv\"\npath = \"{file}\""));
    let check = || vec!["check", "{S}"];
    let s = |text: String| Some(text);
    let c = |name, scenario, args, code, want: Vec<&'static str>| Case {
        name,
        scenario,
        args,
        code,
        want,
        one_line: true,
        output_allowed: false,
    };
    vec![
        // --- CSV force tables: the CSV file and the row are named ---
        c("csv-missing", s(csv("nope.csv")), check(), 2, vec!["{S}", "excitation.path", "nope.csv", "cannot read the CSV file"]),
        c("csv-not-a-number", s(csv("notnum.csv")), check(), 2, vec!["notnum.csv: row 3", "force_n", "\"abc\"", "finite number"]),
        c("csv-not-increasing", s(csv("order.csv")), check(), 2, vec!["order.csv: row 3", "0.00005", "strictly increasing", "0.0001"]),
        c("csv-one-row", s(csv("one.csv")), check(), 2, vec!["one.csv", "1 data row", "at least 2 rows"]),
        c("csv-three-columns", s(csv("cols.csv")), check(), 2, vec!["cols.csv: row 2", "\"1e-4,5,6\"", "expected 2", "found 3"]),
        c("csv-infinite", s(csv("inf.csv")), check(), 2, vec!["inf.csv: row 2", "\"inf\"", "finite number"]),
        c("csv-negative-time", s(csv("negt.csv")), check(), 2, vec!["negt.csv: row 1", "time_s = -1", ">= 0"]),
        c("csv-binary", s(csv("binary.csv")), check(), 2, vec!["{S}", "binary.csv", "valid UTF-8"]),
        c("csv-is-folder", s(csv(".")), check(), 2, vec!["{S}", "excitation.path", "cannot read the CSV file"]),
        c("csv-period-short", s(append("[excitation]\nkind = \"csv\"\npath = \"ok.csv\"\nperiodic = true\nperiod_s = 1e-4")), check(), 2, vec!["{S}", "excitation.period_s = 0.0001", ">= the end of the pulse (0.001 s)"]),
        c("csv-period-one-shot", s(append("[excitation]\nkind = \"csv\"\npath = \"ok.csv\"\nperiod_s = 1e-2")), check(), 2, vec!["{S}", "excitation.period_s = 0.01", "periodic = true"]),
        // --- other excitations ---
        c("paper-tau-above-period", s(append("[excitation]\nkind = \"paper\"\ntau_s = 0.06")), check(), 2, vec!["{S}", "excitation.tau_s = 0.06", "< period_s = 0.05"]),
        c("paper-no-coefficients", s(append("[excitation]\nkind = \"paper\"\ncoefficients = []")), check(), 2, vec!["{S}", "excitation.coefficients = []", "at least one"]),
        c("half-sine-zero-duration", s(append("[excitation]\nkind = \"half_sine\"\namplitude_n = 1e5\nduration_s = 0.0")), check(), 2, vec!["{S}", "excitation.duration_s = 0", "> 0"]),
        c("rectangular-nan", s(append("[excitation]\nkind = \"rectangular\"\namplitude_n = nan\nduration_s = 1e-3")), check(), 2, vec!["{S}", "excitation.amplitude_n = NaN", "finite"]),
        c("trapezoid-negative-rise", s(append("[excitation]\nkind = \"trapezoidal\"\namplitude_n = 1e5\nrise_s = -1e-4\nhold_s = 1e-4\nfall_s = 1e-4")), check(), 2, vec!["{S}", "excitation.rise_s = -0.0001", ">= 0"]),
        c("trapezoid-zero-length", s(append("[excitation]\nkind = \"trapezoidal\"\namplitude_n = 1e5\nrise_s = 0.0\nhold_s = 0.0\nfall_s = 0.0")), check(), 2, vec!["{S}", "rise_s + hold_s + fall_s = 0", "> 0"]),
        c("pieces-overlap", s(append("[excitation]\nkind = \"piecewise_polynomial\"\n[[excitation.pieces]]\nt_start_s = 0.0\nt_end_s = 2e-4\ncoefficients = [1.0]\n[[excitation.pieces]]\nt_start_s = 1e-4\nt_end_s = 3e-4\ncoefficients = [1.0]")), check(), 2, vec!["{S}", "excitation.pieces[1].t_start_s = 0.0001", "non-overlapping"]),
        c("fourier-zero-harmonics", s(append("[excitation]\nkind = \"fourier\"\nharmonics = 0")), check(), 2, vec!["{S}", "excitation.harmonics = 0", ">= 1 and <= 1000000"]),
        c("fourier-negative-harmonics", s(append("[excitation]\nkind = \"fourier\"\nharmonics = -3")), check(), 2, vec!["{S}", "excitation.harmonics = -3", "an integer >= 1 and <= 1000000"]),
        c("fourier-of-one-shot", s(append("[excitation]\nkind = \"fourier\"\nharmonics = 10\n[excitation.of]\nkind = \"half_sine\"\namplitude_n = 1.0\nduration_s = 1e-3")), check(), 2, vec!["{S}", "excitation.of", "must be periodic"]),
        c("excitation-kind", s(append("[excitation]\nkind = \"sawtooth\"")), check(), 2, vec!["{S}", "excitation.kind", "`sawtooth`", "`half_sine`"]),
        c("excitation-unknown-key", s(append("[excitation]\nkind = \"paper\"\ntua_s = 1e-4")), check(), 2, vec!["{S}", "excitation", "unknown field `tua_s`", "`tau_s`"]),
        // --- boundaries, probes, mesh, integration ---
        c("spring-negative", s(append("[top]\nkind = \"spring\"\nstiffness_n_m = -1e6")), check(), 2, vec!["{S}", "top.stiffness_n_m = -1000000", "> 0 (N/m)"]),
        c("dashpot-on-free-top", s(append("[top]\nkind = \"free\"\ndamping_n_s_m = 5.0")), check(), 2, vec!["{S}", "top.damping_n_s_m = 5", "only allowed with top.kind = \"spring\""]),
        c("feed-on-fixed-top", s(append("[top]\nkind = \"fixed\"\nfeed_force_n = 100.0")), check(), 2, vec!["{S}", "top.feed_force_n = 100", "fixed top takes no feed force"]),
        c("feed-infinite", s(append("[top]\nfeed_force_n = inf")), check(), 2, vec!["{S}", "top.feed_force_n = inf", "finite"]),
        c("probe-names-clash", s(append("[[output.probes]]\nname = \"a\"\ndepth_m = 1.0\n[[output.probes]]\nname = \"a\"\ndepth_m = 2.0")), check(), 2, vec!["{S}", "output.probes[1].name = \"a\"", "unique"]),
        c("probe-fraction", s(append("[[output.probes]]\ndepth_fraction = 1.5")), check(), 2, vec!["{S}", "output.probes[0].depth_fraction = 1.5", "[0, 1]"]),
        c("probe-two-depths", s(append("[[output.probes]]\ndepth_fraction = 0.5\ndepth_m = 1.0")), check(), 2, vec!["{S}", "output.probes[0].depth_m = 1", "not both"]),
        c("probe-no-depth", s(append("[[output.probes]]\nname = \"x\"")), check(), 2, vec!["{S}", "output.probes[0].depth_m = (missing)", "depth_fraction"]),
        c("sample-rate-zero", s(with("sample_rate_hz = 1000.0", "sample_rate_hz = 0.0")), check(), 2, vec!["{S}", "output.sample_rate_hz = 0", "> 0 (Hz)"]),
        c("elements-too-many", s(with("elements = 40", "elements = 100000000")), check(), 2, vec!["{S}", "mesh.elements = 100000000", "<= 200000"]),
        c("elements-float", s(with("elements = 40", "elements = 40.5")), check(), 2, vec!["{S}", ":8:", "mesh.elements", "40.5", "expected i64"]),
        c("element-size-tiny", s(with("elements = 40", "element_size_m = 1e-9")), check(), 2, vec!["{S}", "mesh.element_size_m = 0.000000001", "more than 200000 elements"]),
        c("rho-infinity", s(with("dt_s = 2e-5", "dt_s = 2e-5\nmethod = \"generalized_alpha\"\nrho_infinity = 2.0")), check(), 2, vec!["{S}", "integration.rho_infinity = 2", "[0, 1]"]),
        c("newmark-gamma", s(with("dt_s = 2e-5", "dt_s = 2e-5\nmethod = \"newmark\"\nbeta = 0.25\ngamma = 0.3")), check(), 2, vec!["{S}", "integration.gamma = 0.3", ">= 0.5"]),
        c("newmark-without-beta", s(with("dt_s = 2e-5", "dt_s = 2e-5\nmethod = \"newmark\"")), check(), 2, vec!["{S}", "integration.beta = (missing)", "required"]),
        c("explicit-consistent-mass", s(with("elements = 40", "elements = 40\nmass = \"consistent\"").replace("dt_s = 2e-5", "dt_s = 2e-5\nmethod = \"central_difference\"")), vec!["run", "{S}", "-o", "{O}", "--duration", "0.01"], 2, vec!["central difference needs mesh.mass = \"lumped\"", "\"consistent\""]),
        // --- duplicates: the line, the key path and where it was first given ---
        c("duplicate-table", s(append("[damping]\nkind = \"none\"")), check(), 2, vec!["{S}:18: damping: duplicate table (first at line 9)", "may be given only once"]),
        c("duplicate-subtable", s(append("[excitation]\nkind = \"fourier\"\nharmonics = 3\n[excitation.of]\nkind = \"paper\"\n[excitation.of]\nkind = \"paper\"")), check(), 2, vec!["{S}:23: excitation.of: duplicate table (first at line 21)", "may be given only once"]),
        c("duplicate-key", s(with("beta_s = 1e-6", "beta_s = 1e-6\nalpha_per_s = 2.0")), check(), 2, vec!["{S}:13: damping.alpha_per_s: duplicate key (first at line 11)", "may be given only once"]),
        c("duplicate-key-in-section", s(with("length_m = 20.0", "length_m = 20.0\nlength_m = 30.0")), check(), 2, vec!["{S}:4: string.sections[0].length_m: duplicate key (first at line 3)", "may be given only once"]),
        c("empty-file", s(String::new()), check(), 2, vec!["{S}:1:", "(top level)", "missing field `string`"]),
        c("scenario-is-folder", None, vec!["check", "/tmp"], 2, vec!["/tmp", "cannot read scenario file"]),
        // --- command-line flags and output paths ---
        c("modes-count-too-big", s(BASE.into()), vec!["modes", "{S}", "--count", "100001"], 2, vec!["--count", "100001", "1..=100000"]),
        c("harmonics-zero", s(BASE.into()), vec!["impulse", "{S}", "--harmonics", "0"], 2, vec!["--harmonics", "0", "1..=1000000"]),
        c("harmonics-too-many", s(BASE.into()), vec!["impulse", "{S}", "-n", "2000000"], 2, vec!["--harmonics", "2000000", "1..=1000000"]),
        c("spectrum-csv-no-folder", s(BASE.into()), vec!["impulse", "{S}", "--csv", "/nonexistent-dthsim/x.csv"], 2, vec!["--csv", "/nonexistent-dthsim/x.csv", "folder /nonexistent-dthsim does not exist"]),
        c("spectrum-csv-is-folder", s(BASE.into()), vec!["impulse", "{S}", "--csv", "/tmp"], 2, vec!["--csv", "/tmp", "is a folder"]),
        c("plot-no-folder", s(BASE.into()), vec!["impulse", "{S}", "--plot", "/nonexistent-dthsim/p.svg"], 2, vec!["--plot", "/nonexistent-dthsim/p.svg", "folder /nonexistent-dthsim does not exist"]),
        c("run-output-is-folder", s(BASE.into()), vec!["run", "{S}", "-o", "/tmp"], 2, vec!["-o", "/tmp", "is a folder"]),
        c("run-output-under-a-file", s(BASE.into()), vec!["run", "{S}", "-o", "{S}/x.mcap", "--duration", "0.01"], 2, vec!["-o", "{S}/x.mcap", "does not exist"]),
        c("run-duration-nan", s(BASE.into()), vec!["run", "{S}", "-o", "{O}", "--duration", "nan"], 2, vec!["--duration", "NaN", "finite"]),
        c("run-duration-inf", s(BASE.into()), vec!["run", "{S}", "-o", "{O}", "--duration", "inf"], 2, vec!["--duration", "inf", "finite"]),
        c("run-dt-nan", s(BASE.into()), vec!["run", "{S}", "-o", "{O}", "--dt", "nan"], 2, vec!["--dt", "NaN", "finite"]),
        Case { output_allowed: true, ..c("counts-json-no-folder", s(BASE.into()), vec!["run", "{S}", "-o", "{O}", "--duration", "0.01", "--counts-json", "/nonexistent-dthsim/c.json"], 2, vec!["--counts-json", "/nonexistent-dthsim/c.json", "folder /nonexistent-dthsim does not exist"]) },
        Case { output_allowed: true, ..c("counts-json-full-disk", s(BASE.into()), vec!["run", "{S}", "-o", "{O}", "--duration", "0.01", "--counts-json", "/dev/full"], 2, vec!["--counts-json", "/dev/full", "No space left"]) },
        // clap's own usage errors: exit 2, first line names the problem (multi-line: see report).
        Case { one_line: false, ..c("no-subcommand-arg", None, vec!["check"], 2, vec!["error:", "required arguments were not provided"]) },
        Case { one_line: false, ..c("unknown-subcommand", None, vec!["frobnicate"], 2, vec!["error:", "unrecognized subcommand 'frobnicate'"]) },
        Case { one_line: false, ..c("extra-argument", s(BASE.into()), vec!["check", "{S}", "extra"], 2, vec!["error:", "unexpected argument 'extra'"]) },
        Case { one_line: false, ..c("duration-not-a-number", s(BASE.into()), vec!["run", "{S}", "-o", "{O}", "--duration", "ten"], 2, vec!["error:", "'ten'", "--duration"]) },
        Case { one_line: false, ..c("unknown-flag", s(BASE.into()), vec!["run", "{S}", "--threads", "2"], 2, vec!["error:", "unexpected argument '--threads'"]) },
    ]
}

#[test]
fn malformed_scenarios_and_invocations_table() {
    let dir = tmp_dir().join("table");
    std::fs::create_dir_all(&dir).unwrap();
    let cases = cases(&dir);
    assert!(cases.len() >= 30, "{} cases", cases.len());
    let mut failures = vec![];
    for case in &cases {
        let scenario = case.scenario.as_ref().map(|text| {
            let p = dir.join(format!("{}.toml", case.name));
            std::fs::write(&p, text).unwrap();
            p.display().to_string()
        });
        let out = dir.join(format!("{}.mcap", case.name));
        let subst = |a: &str| {
            a.replace("{S}", scenario.as_deref().unwrap_or("{S}"))
                .replace("{O}", &out.display().to_string())
        };
        let args: Vec<String> = case.args.iter().map(|a| subst(a)).collect();
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, _, err) = run(&args);
        let first = err.lines().next().unwrap_or("");
        let mut problems = vec![];
        if code != case.code {
            problems.push(format!("exit {code}, expected {}", case.code));
        }
        if err.contains("panicked") {
            problems.push("panicked".into());
        }
        if case.one_line && err.lines().count() != 1 {
            problems.push(format!("{} lines", err.lines().count()));
        }
        if !first.starts_with("error: ") {
            problems.push("does not start with `error: `".into());
        }
        for w in &case.want {
            if !first.contains(&subst(w)) {
                problems.push(format!("`{}` missing", subst(w)));
            }
        }
        if out.exists() && !case.output_allowed {
            problems.push("an output file was created".into());
        }
        if !problems.is_empty() {
            failures.push(format!("{}: {}: {err}", case.name, problems.join("; ")));
        }
    }
    println!("{} malformed cases checked", cases.len());
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

/// `dthsim validate --out DIR` checks DIR before the validation starts (which takes minutes):
/// a path under a regular file, a regular file and (on Linux) a folder nobody can write to, even
/// root (`/proc`), each give one line naming `--out`, the path and the reason, exit code 2,
/// within seconds, and create nothing. The child is killed after 5 s, so a regression fails
/// quickly instead of running the whole validation.
#[test]
fn validate_out_is_checked_before_the_validation_starts() {
    let dir = tmp_dir().join("validate-out");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("a-file");
    std::fs::write(&file, "not a folder").unwrap();
    let under_file = file.join("x");
    let f = file.display().to_string();
    let mut cases = vec![
        (under_file.clone(), format!("{f} is not a folder")),
        (file.clone(), "is a file, not a folder".to_string()),
    ];
    if cfg!(target_os = "linux") && Path::new("/proc/self").is_dir() {
        cases.push((
            PathBuf::from("/proc/dthsim-validate-out"),
            "the folder /proc is not writable".to_string(),
        ));
    }
    for (out, reason) in cases {
        let o = out.display().to_string();
        let t0 = std::time::Instant::now();
        let mut child = bin()
            .args(["validate", "--out", &o])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break Some(status);
            }
            if t0.elapsed() > std::time::Duration::from_secs(5) {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        };
        let elapsed = t0.elapsed();
        let output = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&output.stderr);
        let status = status.unwrap_or_else(|| {
            panic!("validate --out {o} still running after {elapsed:?}: not checked up front")
        });
        assert_eq!(status.code(), Some(2), "{o}: {err}");
        assert_eq!(err.lines().count(), 1, "{o}: {err}");
        for want in [
            "error: invalid value for --out: ",
            o.as_str(),
            reason.as_str(),
        ] {
            assert!(err.contains(want), "{o}: `{want}` missing in: {err}");
        }
        assert!(!err.contains("panicked"), "{err}");
        assert!(output.stdout.is_empty(), "{o}: printed output");
        assert!(elapsed.as_secs_f64() < 5.0, "{o}: took {elapsed:?}");
    }
    // Nothing was created or changed.
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "not a folder");
    assert!(!Path::new("/proc/dthsim-validate-out").exists());
}

/// Parses the critical step out of the "use dt < X s" advice of an above-critical error.
fn advised_critical_step(stderr: &str) -> f64 {
    stderr
        .split("use dt < ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no critical step in: {stderr}"))
}

/// The time and step a guard message names (`... at t = T s (step N) ...`).
fn time_and_step(stderr: &str) -> (f64, u64) {
    let t = stderr
        .split("t = ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok());
    let n = stderr
        .split("(step ")
        .nth(1)
        .and_then(|r| r.split(')').next())
        .and_then(|v| v.parse().ok());
    match (t, n) {
        (Some(t), Some(n)) => (t, n),
        _ => panic!("no time and step in: {stderr}"),
    }
}

/// Checks a failed run: exit 1, one line naming time, step and a likely cause, and a finished
/// file whose `run_status` says failed at that time, holding the run up to that point.
fn assert_failed_run(code: i32, stderr: &str, out: &Path, dt: f64) -> (f64, u64, Meta) {
    assert_eq!(code, 1, "{stderr}");
    // one error line; `run` also repeats `check`'s warnings and its estimate before the run
    // (issue 15), each on its own `warning:` / `estimate` line
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    assert!(
        stderr.lines().all(|l| l.starts_with("error:")
            || l.starts_with("warning:")
            || l.starts_with("estimate ")
            || l.starts_with("setup [")
            || l.starts_with("progress: ")),
        "{stderr}"
    );
    assert!(stderr.contains("likely cause"), "{stderr}");
    let (t_fail, step) = time_and_step(errors[0]);
    // The named time is the named step's time (t = n dt, to the rounding of n additions).
    assert!(
        (t_fail - step as f64 * dt).abs() <= 1e-9 * t_fail.max(dt),
        "t = {t_fail}, step {step}, dt = {dt}"
    );
    let (counts, meta) = read_mcap(out);
    let status = &meta["run_status"];
    assert_eq!(status["status"], "failed", "{status:?}");
    assert_eq!(
        status["reason"],
        errors[0].trim().trim_start_matches("error: ")
    );
    let at: f64 = status["at_time_s"].parse().unwrap();
    assert_eq!(at, t_fail);
    assert!(counts["/probes"] > 0 && counts["/log"] > 0, "{counts:?}");
    for (topic, n) in &counts {
        // Optional channels (/contact) are registered always but counted only once written.
        let want = n.to_string();
        let got = status
            .get(&format!("count:{topic}"))
            .map(String::as_str)
            .unwrap_or("0");
        assert_eq!(got, want, "{topic}");
    }
    // Everything up to the failure is there, nothing after it (one sample period of slack;
    // log times are whole nanoseconds, rounded).
    let last = last_time_s(out, "/probes");
    assert!(
        last <= t_fail + 1e-9,
        "last sample {last} s after {t_fail} s"
    );
    assert!(
        last >= t_fail - 1e-3 - dt,
        "last sample {last} s, failure {t_fail} s"
    );
    (t_fail, step, meta)
}

fn explicit_scenario(beta_s: f64) -> String {
    BASE.replace("elements = 40", "elements = 40\nmass = \"lumped\"")
        .replace("alpha_per_s = 1.0", "alpha_per_s = 0.0")
        .replace("beta_s = 1e-6", &format!("beta_s = {beta_s:e}"))
        .replace("dt_s = 2e-5", "method = \"central_difference\"")
}

/// A deliberately unstable explicit step. The CLI refuses a step above the undamped critical
/// step `2 / omega_max` and advises `dt <=` it; at exactly that step the central difference
/// method is marginally unstable (double root -1 of its amplification matrix: the highest mode
/// grows linearly), and the energy guard must stop the run with a clean, finished file.
///
/// Not the brief's Rayleigh route: this code treats damping in the centred form
/// (`(M + dt/2 C) a = ...`), whose stability limit `omega dt <= 2` does not depend on the damping
/// ratio; `stiffness_proportional_damping_does_not_lower_the_explicit_limit` checks that.
#[test]
fn unstable_explicit_step_ends_with_a_finished_file_marked_failed() {
    let dir = tmp_dir();
    let sc = write("unstable.toml", &explicit_scenario(0.0));
    let sc = sc.to_str().unwrap();
    let probe = dir.join("unstable-probe.mcap");
    let (code, _, err) = run(&[
        "run",
        sc,
        "-o",
        probe.to_str().unwrap(),
        "--dt",
        "1e-3",
        "--duration",
        "0.1",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(!probe.exists());
    let dt = advised_critical_step(&err);
    let out = dir.join("unstable.mcap");
    let (code, _, err) = run(&[
        "run",
        sc,
        "-o",
        out.to_str().unwrap(),
        "--dt",
        &format!("{dt:e}"),
        "--duration",
        "3",
    ]);
    println!("critical step {dt:e} s: {err}");
    assert!(err.contains("energy balance residual"), "{err}");
    let (t, step, _) = assert_failed_run(code, &err, &out, dt);
    assert!(t < 3.0 && step > 0, "{err}");
}

/// A force that overflows the state: the non-finite guard stops the run with a finished file.
/// A force of 1e300 N used to run into the non-finite guard; since issue 15 it is refused when
/// the scenario is read (magnitudes above 1e30 in SI units), before any file. (The guard
/// itself is exercised by the unstable explicit step above.)
#[test]
fn overflowing_force_is_refused_before_the_run() {
    let sc = write(
        "overflow.toml",
        &append("[excitation]\nkind = \"rectangular\"\namplitude_n = 1e300\nduration_s = 1e-3\nperiod_s = 0.05"),
    );
    let out = tmp_dir().join("overflow.mcap");
    let _ = std::fs::remove_file(&out);
    let (code, _, err) = run(&[
        "run",
        sc.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--duration",
        "0.5",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("excitation.amplitude_n = 1e300") && err.contains("between 1e-30 and 1e30"),
        "{err}"
    );
    assert!(!out.exists());
}

/// Centred damping keeps the undamped limit: with stiffness-proportional Rayleigh damping
/// (`beta_s = 1e-5` s, damping ratio 0.10 in the highest mode) a step of 0.999 of the undamped
/// critical step runs to the end. (With a lagged velocity the limit would drop to
/// `2 (sqrt(1 + xi²) - xi) / omega_max` = 0.90 of it and the run would diverge.)
#[test]
fn stiffness_proportional_damping_does_not_lower_the_explicit_limit() {
    let sc = write("damped-explicit.toml", &explicit_scenario(1e-5));
    let sc = sc.to_str().unwrap();
    let (_, _, err) = run(&["run", sc, "-o", "/tmp/unused.mcap", "--dt", "1"]);
    let dt = 0.999 * advised_critical_step(&err);
    let out = tmp_dir().join("damped-explicit.mcap");
    let (code, stdout, err) = run(&[
        "run",
        sc,
        "-o",
        out.to_str().unwrap(),
        "--dt",
        &format!("{dt:e}"),
        "--duration",
        "2",
    ]);
    println!("{stdout}");
    assert_eq!(code, 0, "{err}");
    let (_, meta) = read_mcap(&out);
    assert_eq!(meta["run_status"]["status"], "complete");
}

/// On failure the `run_statistics` record should still count the steps taken before the guard
/// fired; today it holds `RunStats::default()` (steps 0, dofs 0, formulation "").
#[test]
fn failed_run_statistics_count_the_steps_taken() {
    let sc = write("unstable-stats.toml", &explicit_scenario(0.0));
    let sc = sc.to_str().unwrap();
    let (_, _, err) = run(&["run", sc, "-o", "/tmp/unused.mcap", "--dt", "1"]);
    let dt = advised_critical_step(&err);
    let out = tmp_dir().join("unstable-stats.mcap");
    let (code, _, err) = run(&[
        "run",
        sc,
        "-o",
        out.to_str().unwrap(),
        "--dt",
        &format!("{dt:e}"),
        "--duration",
        "3",
    ]);
    let (_, step, meta) = assert_failed_run(code, &err, &out, dt);
    let stats = &meta["run_statistics"];
    assert_eq!(stats["steps"], step.to_string(), "{stats:?}");
    assert_eq!(stats["dofs"], "41", "{stats:?}");
}

#[test]
fn sigterm_leaves_a_finished_file_marked_interrupted() {
    let sc = write("term.toml", BASE);
    let out = tmp_dir().join("term.mcap");
    let o = common::run_then_signal(
        &[
            "run",
            sc.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--duration",
            "100000",
            "--yes",
        ],
        "TERM",
        1500,
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    let stdout = String::from_utf8_lossy(&o.stdout);
    // 128 + 15: the shell convention for a process ended by SIGTERM (issue 19, item 10).
    assert_eq!(o.status.code(), Some(143), "{stderr}");
    assert!(
        stderr.contains("interrupted by SIGTERM") && !stderr.contains("panicked"),
        "{stderr}"
    );
    assert!(stdout.contains("INTERRUPTED"), "{stdout}");
    let (counts, meta) = read_mcap(&out);
    assert_eq!(meta["run_status"]["status"], "interrupted");
    let at: f64 = meta["run_status"]["at_time_s"].parse().unwrap();
    let last = last_time_s(&out, "/probes");
    assert!(
        counts["/probes"] > 10 && last <= at + 1e-9,
        "{counts:?} {last} {at}"
    );
}

/// Kills `child` if it has not ended within `limit`; returns whether it ended by itself.
fn ends_within(mut child: std::process::Child, limit: std::time::Duration) -> bool {
    let t0 = std::time::Instant::now();
    while t0.elapsed() < limit {
        if let Ok(Some(_)) = child.try_wait() {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let _ = child.kill();
    let _ = child.wait();
    false
}

/// `--dt 1e-300 --duration 1` asks for 1e300 steps: it should be refused up front (exit 2)
/// instead of running until killed.
#[test]
fn absurd_step_count_is_refused() {
    let sc = write("tiny-dt.toml", BASE);
    let out = tmp_dir().join("tiny-dt.mcap");
    let child = bin()
        .args([
            "run",
            sc.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--dt",
            "1e-300",
            "--duration",
            "1",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    assert!(
        ends_within(child, std::time::Duration::from_secs(10)),
        "still running after 10 s"
    );
}

/// The largest allowed mesh (`MAX_ELEMENTS`) answers `check` within seconds (10,000,000
/// elements used to be allowed and ran for minutes at 3 GB).
#[test]
fn check_of_the_largest_allowed_mesh_answers_quickly() {
    let sc = write(
        "huge-mesh.toml",
        &with(
            "elements = 40",
            &format!("elements = {}", dthsim::scenario::MAX_ELEMENTS),
        ),
    );
    let child = bin()
        .args(["check", sc.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    assert!(
        ends_within(child, std::time::Duration::from_secs(20)),
        "still running after 20 s"
    );
}

/// `outer_diameter_m = 1e308` is finite and > 0, so it passes validation, but the area
/// `pi/4 d²` overflows to inf and `check` / `modes` / `run` then hang (no output after 10 s;
/// one `check` was killed after more than 7 min of CPU). Found by `fuzz_mutated_scenarios`.
#[test]
fn huge_diameter_is_rejected_not_a_hang() {
    let sc = write(
        "huge-diameter.toml",
        &BASE.replace("area_m2 = 0.0057", "outer_diameter_m = 1e308"),
    );
    match Scenario::load(&sc) {
        Ok(s) => panic!("accepted, area = {} m²", s.string.sections()[0].area_m2),
        Err(e) => assert!(e.to_string().contains("outer_diameter_m"), "{e}"),
    }
    let child = bin()
        .args(["check", sc.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    assert!(
        ends_within(child, std::time::Duration::from_secs(10)),
        "still running after 10 s"
    );
}

/// A full disk is a failure at run time (exit 1), as for `run -o /dev/full`.
#[test]
fn full_disk_on_spectrum_csv_is_a_run_time_failure() {
    let sc = write("full.toml", BASE);
    let (code, _, err) = run(&["impulse", sc.to_str().unwrap(), "--csv", "/dev/full"]);
    assert!(
        err.contains("/dev/full") && err.contains("No space left"),
        "{err}"
    );
    assert_eq!(code, 1, "{err}");
}

/// A `--counts-json` path that cannot be written is bad input (exit 2), so it should be refused
/// before the run, like `-o`; today the whole run happens and its MCAP is left behind.
#[test]
fn counts_json_path_is_checked_before_the_run() {
    let sc = write("counts.toml", BASE);
    let out = tmp_dir().join("counts.mcap");
    let _ = std::fs::remove_file(&out);
    let (code, _, err) = run(&[
        "run",
        sc.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--duration",
        "0.01",
        "--counts-json",
        "/nonexistent-dthsim/c.json",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(!out.exists(), "the run went ahead: {err}");
}

/// Usage errors from the argument parser are one line, like every other error.
#[test]
fn usage_errors_are_one_line() {
    for args in [
        vec!["check"],
        vec!["frobnicate"],
        vec!["run", "x.toml", "--duration", "ten"],
    ] {
        let (code, _, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    }
}

// ---------------------------------------------------------------------------------------
// Bounded fuzzing (proptest): the scenario parser and the CSV loader.
// ---------------------------------------------------------------------------------------

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/robustness/corpus")
}

/// The seed scenarios the mutator starts from (one per file of the corpus).
fn corpus() -> Vec<String> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect()
}

/// Values a mutation may put in place of a right-hand side: boundaries, non-finite numbers,
/// wrong types, overflowing integers.
const VALUES: &[&str] = &[
    "0",
    "-0.0",
    "-1",
    "1e-320",
    "1e308",
    "1e309",
    "nan",
    "inf",
    "-inf",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "0.5",
    "1.0",
    "2",
    "1000000",
    "1000001",
    "\"\"",
    "\"x\"",
    "\"lumped\"",
    "\"spring\"",
    "\"csv\"",
    "\"fourier\"",
    "\"modal\"",
    "\"central_difference\"",
    "\"newmark\"",
    "\"generalized_alpha\"",
    "\"contact\"",
    "[]",
    "[1.0]",
    "[nan]",
    "{}",
    "true",
    "1979-05-27",
    "'''\n'''",
];

/// Lines a mutation may insert.
const LINES: &[&str] = &[
    "[mesh]",
    "[top]",
    "[bottom]",
    "[damping]",
    "[excitation]",
    "[excitation.of]",
    "[[excitation.pieces]]",
    "[[string.sections]]",
    "[[output.probes]]",
    "[integration]",
    "[output]",
    "kind = \"csv\"",
    "path = \"force.csv\"",
    "path = \"/dev/null\"",
    "periodic = true",
    "harmonics = 3",
    "elements = 1",
    "mass = \"lumped\"",
    "depth_m = 1e3",
    "t_start_s = 0.0",
    "t_end_s = 1e-4",
    "coefficients = [1e5]",
    "ratio = 0.999",
    "stiffness_n_m = 1e20",
    "name = \"\u{1F4A5}\"",
    "x = ",
    "[",
    "= 1",
    "\u{0}",
    "a.b.c = 1",
];

#[derive(Debug, Clone)]
enum Mutation {
    /// Replace the right-hand side of line `at` with a value of [`VALUES`].
    Value { at: usize, value: usize },
    /// Delete line `at`.
    Delete { at: usize },
    /// Duplicate line `at`.
    Duplicate { at: usize },
    /// Swap lines `at` and `other`.
    Swap { at: usize, other: usize },
    /// Insert a line of [`LINES`] before line `at`.
    Insert { at: usize, line: usize },
    /// Cut the text at byte `at` (on a character boundary).
    Truncate { at: usize },
    /// Replace character `at` with `c`.
    Char { at: usize, c: char },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let i = any::<usize>();
    prop_oneof![
        3 => (i, 0..VALUES.len()).prop_map(|(at, value)| Mutation::Value { at, value }),
        1 => i.prop_map(|at| Mutation::Delete { at }),
        1 => i.prop_map(|at| Mutation::Duplicate { at }),
        1 => (i, i).prop_map(|(at, other)| Mutation::Swap { at, other }),
        2 => (i, 0..LINES.len()).prop_map(|(at, line)| Mutation::Insert { at, line }),
        1 => i.prop_map(|at| Mutation::Truncate { at }),
        1 => (i, any::<char>()).prop_map(|(at, c)| Mutation::Char { at, c }),
    ]
}

fn mutate(seed: &str, mutations: &[Mutation]) -> String {
    let mut lines: Vec<String> = seed.lines().map(str::to_owned).collect();
    for m in mutations {
        let n = lines.len().max(1);
        match *m {
            Mutation::Value { at, value } => {
                if let Some(line) = lines.get_mut(at % n) {
                    if let Some((key, _)) = line.split_once('=') {
                        *line = format!("{key}= {}", VALUES[value]);
                    }
                }
            }
            Mutation::Delete { at } => {
                if !lines.is_empty() {
                    lines.remove(at % n);
                }
            }
            Mutation::Duplicate { at } => {
                if let Some(line) = lines.get(at % n).cloned() {
                    lines.insert(at % n, line);
                }
            }
            Mutation::Swap { at, other } => {
                if !lines.is_empty() {
                    lines.swap(at % n, other % n);
                }
            }
            Mutation::Insert { at, line } => {
                lines.insert(at % (lines.len() + 1), LINES[line].into())
            }
            Mutation::Truncate { at } => {
                let text = lines.join("\n");
                let cut = (0..=at % (text.len() + 1))
                    .rev()
                    .find(|&k| text.is_char_boundary(k))
                    .unwrap_or(0);
                lines = text[..cut].lines().map(str::to_owned).collect();
            }
            Mutation::Char { at, c } => {
                let text = lines.join("\n");
                let mut chars: Vec<char> = text.chars().collect();
                if !chars.is_empty() {
                    let k = at % chars.len();
                    chars[k] = c;
                }
                lines = chars
                    .into_iter()
                    .collect::<String>()
                    .lines()
                    .map(str::to_owned)
                    .collect();
            }
        }
    }
    lines.join("\n")
}

fn fuzz_config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/robustness.txt",
        ))),
        ..ProptestConfig::default()
    }
}

/// The contract of `Scenario::from_toml` on any text: no panic (proptest catches one as a
/// failure), and an error is one line naming the scenario file, or for a CSV table the CSV file.
fn check_scenario_result(text: &str, file: &Path) -> Result<(), TestCaseError> {
    match Scenario::from_toml(text, file) {
        Ok(s) => {
            // Validated means validated: the domain invariants hold.
            let l = s.string.length_m();
            prop_assert!(l.is_finite() && l > 0.0, "length {l}");
            for sec in s.string.sections() {
                prop_assert!(
                    sec.area_m2 > 0.0 && sec.density_kg_m3 > 0.0 && sec.youngs_modulus_pa > 0.0
                );
                prop_assert!(sec.area_m2.is_finite() && sec.youngs_modulus_pa.is_finite());
            }
            if let Some(dt) = s.integration.dt_s {
                prop_assert!(dt.is_finite() && dt > 0.0);
            }
            for p in &s.output.probes {
                prop_assert!((0.0..=l).contains(&p.depth_m));
            }
            prop_assert!(s.feed_force_n.is_finite());
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(!msg.contains('\n'), "not one line: {msg:?}");
            prop_assert!(!msg.trim().is_empty());
            let names_csv = matches!(
                e,
                ScenarioError::Excitation(
                    ExcitationError::CsvRow { .. } | ExcitationError::CsvTooFewRows { .. }
                )
            );
            prop_assert!(
                msg.starts_with(&file.display().to_string()) || names_csv,
                "file not named: {msg}"
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(fuzz_config(6000))]

    /// Mutated corpus scenarios (1 to 6 mutations each). The scenario "lives" in the corpus
    /// folder, so `path = "force.csv"` resolves to the committed table.
    #[test]
    fn fuzz_mutated_scenarios(seed in 0usize..64, mutations in prop::collection::vec(mutation(), 1..7)) {
        let seeds = corpus();
        let text = mutate(&seeds[seed % seeds.len()], &mutations);
        check_scenario_result(&text, &corpus_dir().join("fuzz.toml"))?;
    }

    /// Arbitrary text, and arbitrary text behind a valid header.
    #[test]
    fn fuzz_arbitrary_scenarios(text in "\\PC{0,200}", tail in "[a-z_\\[\\]=\"., 0-9\n-]{0,200}") {
        let file = Path::new("/nonexistent-dthsim/fuzz.toml");
        check_scenario_result(&text, file)?;
        check_scenario_result(&format!("{BASE}{tail}"), file)?;
    }
}

/// Cells a CSV row may be built from.
const CELLS: &[&str] = &[
    "0",
    "1e-4",
    "2e-4",
    "-1",
    "1e308",
    "1e309",
    "nan",
    "inf",
    "-inf",
    "0x10",
    "1,5",
    "",
    " ",
    "time_s",
    "force_n",
    "#",
    "1e-320",
    "+3",
    "-0",
    "5e-5",
    "\u{feff}0",
    "1_0",
    "١",
];

fn csv_text() -> impl Strategy<Value = String> {
    let cell = prop_oneof![
        3 => (0..CELLS.len()).prop_map(|i| CELLS[i].to_string()),
        1 => any::<f64>().prop_map(|v| format!("{v:e}")),
        1 => "\\PC{0,6}",
    ];
    let row = prop::collection::vec(cell, 0..4).prop_map(|cells| cells.join(","));
    prop::collection::vec(row, 0..8).prop_map(|rows| rows.join("\n"))
}

/// The contract of the CSV loader: `Ok` rows are at least two, finite, times `>= 0` and strictly
/// increasing; an error is one line naming the CSV file (and a row within the file).
fn check_csv(text: &str, csv: &Path) -> Result<(), TestCaseError> {
    match parse_force_table(text, csv) {
        Ok(rows) => {
            prop_assert!(rows.len() >= 2);
            for w in rows.windows(2) {
                prop_assert!(w[1].0 > w[0].0, "{rows:?}");
            }
            for (t, f) in &rows {
                prop_assert!(t.is_finite() && *t >= 0.0 && f.is_finite(), "{rows:?}");
            }
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(!msg.contains('\n'), "not one line: {msg:?}");
            prop_assert!(msg.starts_with(&csv.display().to_string()), "{msg}");
            if let ExcitationError::CsvRow { row, .. } = e {
                prop_assert!(
                    row >= 1 && row <= text.lines().count(),
                    "row {row}: {text:?}"
                );
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(fuzz_config(10000))]

    #[test]
    fn fuzz_csv_loader(text in csv_text(), raw in "\\PC{0,120}") {
        let csv = Path::new("/nonexistent-dthsim/force.csv");
        check_csv(&text, csv)?;
        check_csv(&raw, csv)?;
    }
}

proptest! {
    #![proptest_config(fuzz_config(300))]

    /// The CSV loader behind a scenario (`kind = "csv"`, periodic or not): the file is read,
    /// parsed and validated with the scenario; the same contract holds.
    #[test]
    fn fuzz_csv_through_the_scenario(text in csv_text(), periodic in any::<bool>(), case in any::<u64>()) {
        let dir = tmp_dir().join("csv-fuzz");
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join(format!("f{case:x}.csv"));
        std::fs::write(&csv, &text).unwrap();
        let scenario = append(&format!(
            "[excitation]\nkind = \"csv\"\npath = \"{}\"\nperiodic = {periodic}",
            csv.file_name().unwrap().to_string_lossy()
        ));
        check_scenario_result(&scenario, &dir.join("s.toml"))?;
        std::fs::remove_file(&csv).unwrap();
    }
}
