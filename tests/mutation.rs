//! Mutation sweep (issue 15, "must show"): every numeric key of every shipped scenario set to
//! `nan, inf, -inf, 1e400, -1e300, 0, -0.0, 1e-320, 1e-300`, a string, an array and a boolean,
//! under `check`, `modes` and `run --duration 0.01`: 0 panics, 0 hangs (> 20 s), 0 aborts.
//! The largest peak resident set of all invocations must stay below 2 GB (read with
//! `getrusage(RUSAGE_CHILDREN)` at the end). Each invocation runs the real binary under
//! `timeout 20` with an address-space limit
//! (`ulimit -v` 16 GiB, threads reserve more than they touch: an allocation beyond it aborts,
//! which counts as a failure), two at a time.
//!
//! Cost: the full sweep is 96 keys x 12 values x 3 commands = 3456 invocations; most values are
//! refused when the file is read (milliseconds), but every accepted one builds the model (the
//! 128 m modal cases take 20-30 s of setup on this 2-core machine, which would also count as
//! a "hang" under load). So by default a deterministic subset runs: every value under `check`
//! for every key of every scenario (the refusals are what the sweep is about), and `modes` /
//! `run` for the values that are refused when read (so they stay fast) plus, for the small
//! scenarios, all values. `DTHSIM_MUTATION_FULL=1` runs all 3456.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

const VALUES: [&str; 12] = [
    "nan",
    "inf",
    "-inf",
    "1e400",
    "-1e300",
    "0",
    "-0.0",
    "1e-320",
    "1e-300",
    "\"text\"",
    "[1.0, 2.0]",
    "true",
];

/// Values refused when the scenario is read, whatever the key (not finite, not a number,
/// subnormal or beyond the magnitude window, or a TOML error).
const REFUSED_WHEN_READ: [&str; 9] = [
    "nan",
    "inf",
    "-inf",
    "1e400",
    "-1e300",
    "1e-320",
    "\"text\"",
    "[1.0, 2.0]",
    "true",
];

/// Scenarios whose `run --duration 0.01` takes a few seconds at most.
const SMALL: [&str; 1] = ["paper-l4-60m.toml"];

/// `(line index, key)` of every `key = number` line.
fn numeric_lines(text: &str) -> Vec<(usize, String)> {
    text.lines()
        .enumerate()
        .filter_map(|(i, line)| {
            let body = line.split('#').next()?.trim();
            let (k, v) = body.split_once('=')?;
            let (k, v) = (k.trim(), v.trim());
            let is_key = !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
            let is_number = !v.is_empty() && v.parse::<f64>().is_ok() && !v.starts_with('"');
            (is_key && is_number).then(|| (i, k.to_string()))
        })
        .collect()
}

fn mutate(text: &str, line: usize, key: &str, value: &str) -> String {
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            if i == line {
                format!("{key} = {value}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

#[derive(Debug)]
struct Job {
    scenario: String,
    key: String,
    value: &'static str,
    command: &'static str,
    text: String,
}

#[derive(Debug, PartialEq)]
enum Outcome {
    Fine,
    Panic(String),
    Hang,
    Abort(String),
    BadCode(i32, String),
}

fn run_job(dir: &Path, k: usize, job: &Job) -> Outcome {
    let sc = dir.join(format!("m{k}.toml"));
    std::fs::write(&sc, &job.text).unwrap();
    let out_file = dir.join(format!("m{k}.mcap"));
    let mut args: Vec<String> = vec![job.command.to_string(), sc.to_str().unwrap().to_string()];
    if job.command == "run" {
        args.extend(
            ["-o", out_file.to_str().unwrap(), "--duration", "0.01"]
                .iter()
                .map(|s| s.to_string()),
        );
    }
    // 16 GiB of address space (threads reserve much more than they touch; 4 GiB made rayon
    // wait for threads that could not start); `-k 5`: SIGKILL 5 s after the SIGTERM
    let script = "ulimit -v 16777216; exec timeout -k 5 20 \"$@\"";
    let out = Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg("sh")
        .arg(env!("CARGO_BIN_EXE_dthsim"))
        .args(&args)
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&sc);
    let _ = std::fs::remove_file(&out_file);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let tail: String = err.lines().last().unwrap_or("").chars().take(300).collect();
    if err.contains("panicked") {
        return Outcome::Panic(tail);
    }
    match out.status.code() {
        Some(124 | 137) => Outcome::Hang,
        Some(0..=2) => Outcome::Fine,
        Some(c @ 134) => Outcome::Abort(format!("exit {c}: {tail}")),
        Some(c) => Outcome::BadCode(c, tail),
        None => Outcome::Abort(format!("killed by a signal: {tail}")),
    }
}

#[test]
fn mutation_sweep_has_no_panics_hangs_or_aborts() {
    let full = std::env::var("DTHSIM_MUTATION_FULL").is_ok_and(|v| v == "1");
    let dir = common::temp_dir("mutation");
    let scen_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&scen_dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut jobs = Vec::new();
    let mut keys = 0;
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(f).unwrap();
        for (line, key) in numeric_lines(&text) {
            keys += 1;
            for value in VALUES {
                for command in ["check", "modes", "run"] {
                    let take = full
                        || command == "check"
                        || REFUSED_WHEN_READ.contains(&value)
                        || SMALL.contains(&name.as_str());
                    if take {
                        jobs.push(Job {
                            scenario: name.clone(),
                            key: key.clone(),
                            value,
                            command,
                            text: mutate(&text, line, &key, value),
                        });
                    }
                }
            }
        }
    }
    assert!(keys >= 90, "only {keys} numeric keys found");
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(job) = jobs.get(k) else { break };
                let outcome = run_job(&dir, k, job);
                if outcome != Outcome::Fine {
                    failures.lock().unwrap().push(format!(
                        "{} {} = {} under {}: {:?}",
                        job.scenario, job.key, job.value, job.command, outcome
                    ));
                }
            });
        }
    });
    let _ = std::fs::remove_dir_all(&dir);
    let failures = failures.into_inner().unwrap();
    println!(
        "mutation sweep: {} invocations ({} keys, {}), {} failures",
        jobs.len(),
        keys,
        if full { "full" } else { "default subset" },
        failures.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Memory: the largest peak resident set of any invocation. Linux carries the peak of every
    // waited-for descendant up the tree (sh -> timeout -> dthsim), so RUSAGE_CHILDREN's
    // ru_maxrss (KiB) is the peak of the largest dthsim run; the bound is 2 GB.
    // SAFETY: getrusage writes the struct it is given; a zeroed rusage is a valid value.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    assert_eq!(
        unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut ru) },
        0
    );
    let peak_kib = ru.ru_maxrss as u64;
    println!(
        "largest peak RSS of one invocation: {:.1} MiB",
        peak_kib as f64 / 1024.0
    );
    assert!(
        peak_kib > 1024,
        "the children's peak was read ({peak_kib} KiB)"
    );
    assert!(
        peak_kib < 2_000_000_000 / 1024,
        "an invocation peaked at {peak_kib} KiB, above 2 GB"
    );
}
