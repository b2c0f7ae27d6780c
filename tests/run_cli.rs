//! `dthsim run` end to end: output file, counts, memory bounded in duration, interruption,
//! and bad input rejected before any file is created.

use std::path::{Path, PathBuf};

mod common;
use common::{bin, read_mcap, run};

fn tmp(name: &str) -> PathBuf {
    common::temp_dir("run-cli").join(name)
}

/// A small, fast scenario: 20 m string, 40 elements, Rayleigh damping (physical formulation),
/// the paper's pulse, 1 ms steps would be too coarse for physics but fine for plumbing.
fn small(extra: &str) -> PathBuf {
    let text = format!(
        r#"
name = "small"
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
{extra}
"#
    );
    // One file per call: tests run in parallel threads, and rewriting a shared file while
    // another test's binary reads it would race.
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let p = tmp(&format!("small-{:x}-{k}.toml", fxhash(&text)));
    std::fs::write(&p, text).unwrap();
    p
}

fn fxhash(s: &str) -> u64 {
    s.bytes().fold(0xcbf29ce484222325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

#[test]
fn run_writes_a_finished_file_with_the_reported_counts() {
    let sc = small("");
    let out = tmp("ok.mcap");
    let cj = tmp("ok.json");
    let (code, stdout, err) = run(&[
        "run",
        sc.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--duration",
        "0.2",
        "--counts-json",
        cj.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("complete"), "{stdout}");
    let (counts, meta) = read_mcap(&out);
    // 0.2 s at 1 kHz: samples at steps 0, 50, ..., 10000 -> 201 per sample channel.
    assert_eq!(counts["/probes"], 201);
    assert_eq!(counts["/force"], 201);
    assert_eq!(counts["/energy"], 201);
    assert_eq!(counts["/field"], 3); // t = 0, 0.1, 0.2
    let status = meta
        .iter()
        .find(|(n, _)| n == "run_status")
        .expect("run_status");
    assert_eq!(
        status.1.get("status").map(String::as_str),
        Some("complete"),
        "{status:?}"
    );
    let j = std::fs::read_to_string(&cj).unwrap();
    assert!(j.contains("\"/probes\": 201"), "{j}");
}

fn peak_kib(stdout: &str) -> u64 {
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("peak memory (VmHWM): "))
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .expect("peak memory line")
}

/// The count of `topic`'s messages in a run's summary line `messages: /a N, /b M, ...`.
fn message_count(stdout: &str, topic: &str) -> u64 {
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("messages: "))
        .and_then(|l| {
            l.split(", ")
                .find_map(|kv| kv.strip_prefix(topic)?.strip_prefix(' ')?.parse().ok())
        })
        .unwrap_or_else(|| panic!("no {topic} count in: {stdout}"))
}

#[test]
fn peak_memory_does_not_grow_with_duration() {
    // The history is streamed, not kept. Kept, the 60 s run's extra probe samples alone would
    // hold at least 3 values (u, v, stress) of 8 bytes per probe (4 default probes) per
    // sample: 54,000 x 96 B = 5.2 MB more than the 6 s run's. The peak RSS varies by about
    // 0.5 MB from one run to the next (measured: 8.5-8.9 MB for the 6 s run, 9.0-9.4 MB for
    // the 60 s run, so a bound of 10 % failed once under the parallel tests' load), and the
    // MCAP summary grows with the chunks; so the 60 s run may add at most half of what keeping
    // the probe samples alone would.
    let sc = small("");
    let (c1, s1, e1) = run(&[
        "run",
        sc.to_str().unwrap(),
        "-o",
        tmp("m6.mcap").to_str().unwrap(),
        "--duration",
        "6",
    ]);
    assert_eq!(c1, 0, "{e1}");
    let (c2, s2, e2) = run(&[
        "run",
        sc.to_str().unwrap(),
        "-o",
        tmp("m60.mcap").to_str().unwrap(),
        "--duration",
        "60",
    ]);
    assert_eq!(c2, 0, "{e2}");
    let (m6, m60) = (peak_kib(&s1), peak_kib(&s2));
    let (n6, n60) = (message_count(&s1, "/probes"), message_count(&s2, "/probes"));
    assert!(n60 >= 9 * n6, "/probes: {n6} and {n60} messages");
    let kept_kib = (n60 - n6) * 4 * 3 * 8 / 1024;
    println!(
        "peak RSS: 6 s run {m6} KiB, 60 s run {m60} KiB; the extra probe samples kept: {kept_kib} KiB"
    );
    assert!(
        m60 <= m6 + kept_kib / 2,
        "6 s: {m6} KiB, 60 s: {m60} KiB: grew by more than half of the {kept_kib} KiB the \
         extra probe samples would take if kept"
    );
}

#[test]
fn sigint_leaves_a_finished_file_marked_interrupted() {
    let sc = small("");
    let out = tmp("int.mcap");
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
        "INT",
        1500,
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    // 128 + 2: the shell convention for a process ended by SIGINT (issue 19, item 10).
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted by SIGINT"), "{stderr}");
    let (counts, meta) = read_mcap(&out);
    assert!(counts["/probes"] > 10);
    let status = meta.iter().find(|(n, _)| n == "run_status").unwrap();
    assert_eq!(
        status.1.get("status").map(String::as_str),
        Some("interrupted"),
        "{status:?}"
    );
}

#[test]
fn bad_run_input_is_rejected_before_any_file_exists() {
    let sc = small("");
    let cd = small("").to_str().unwrap().to_string();
    let cd_file = {
        let text = std::fs::read_to_string(&cd)
            .unwrap()
            .replace(
                "[integration]\ndt_s = 2e-5",
                "[integration]\nmethod = \"central_difference\"\ndt_s = 1e-3",
            )
            .replace(
                "[mesh]\nelements = 40",
                "[mesh]\nelements = 40\nmass = \"lumped\"",
            );
        let p = tmp("cd.toml");
        std::fs::write(&p, text).unwrap();
        p
    };
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (vec!["--dt".into(), "0".into()], vec!["--dt", "> 0"]),
        (vec!["--dt=-1e-5".into()], vec!["--dt", "> 0"]),
        (
            vec!["--duration".into(), "1e-6".into()],
            vec!["--duration", ">= the time step"],
        ),
        (vec!["--duration=-3".into()], vec!["--duration", "> 0"]),
    ];
    for (i, (args, want)) in cases.iter().enumerate() {
        let out = tmp(&format!("bad{i}.mcap"));
        let mut a = vec![
            "run".to_string(),
            sc.to_str().unwrap().to_string(),
            "-o".into(),
            out.to_str().unwrap().to_string(),
        ];
        a.extend(args.iter().cloned());
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let (code, _, err) = run(&a);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        for w in want {
            assert!(err.contains(w), "{args:?}: `{w}` not in {err}");
        }
        assert!(!out.exists(), "{args:?}: output file created");
    }
    // Explicit step above critical: says what the critical step is.
    let out = tmp("cd.mcap");
    let (code, _, err) = run(&[
        "run",
        cd_file.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--duration",
        "0.1",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("above the critical step") && err.contains("use dt <"),
        "{err}"
    );
    assert!(!out.exists());
    // Unwritable output path.
    let (code, _, err) = run(&[
        "run",
        sc.to_str().unwrap(),
        "-o",
        "/nonexistent-dir/x.mcap",
        "--duration",
        "0.01",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("/nonexistent-dir") && err.contains("does not exist"),
        "{err}"
    );
    // Probe outside the string (scenario validation names the key).
    let p = small("[[output.probes]]\ndepth_m = 25.0\n");
    let out = tmp("probe.mcap");
    let (code, _, err) = run(&["run", p.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("output.probes[0].depth_m = 25"), "{err}");
    assert!(!out.exists());
    // A full disk: a clear error, exit 1, no panic.
    let (code, _, err) = run(&[
        "run",
        sc.to_str().unwrap(),
        "-o",
        "/dev/full",
        "--duration",
        "0.5",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("/dev/full") && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn a_closed_stdout_pipe_does_not_panic() {
    // `dthsim check ... | head -1`: the reader goes away; writing must end quietly (exit 0, no
    // panic message), as it did not before (`print!` panics on EPIPE).
    use std::process::Stdio;
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper-l1-128m.toml");
    for args in [
        vec!["check", scenario.to_str().expect("utf-8 path")],
        vec!["impulse", scenario.to_str().expect("utf-8 path")],
    ] {
        let mut child = bin()
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        drop(child.stdout.take()); // close the read end before the child writes
        let out = child.wait_with_output().expect("wait");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert_eq!(out.status.code(), Some(0), "{args:?}: {stderr}");
    }
}

#[test]
fn live_address_errors_come_before_any_file() {
    // `--live`: a malformed address, a port out of range and a port already taken are bad
    // input (exit 2, one line naming --live), and no MCAP file is created.
    let scenario = small("");
    let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let port = taken.local_addr().expect("addr").port();
    let busy = format!("127.0.0.1:{port}");
    for (address, expected) in [
        ("nohost", "must be HOST:PORT"),
        (
            "127.0.0.1:99999",
            "the port must be an integer in 0..=65535",
        ),
        (busy.as_str(), "Address already in use"),
    ] {
        let out_file = tmp(&format!("live-{}.mcap", address.replace([':', '.'], "-")));
        let _ = std::fs::remove_file(&out_file);
        let (code, _stdout, stderr) = run(&[
            "run",
            scenario.to_str().expect("utf-8"),
            "--duration",
            "0.01",
            "-o",
            out_file.to_str().expect("utf-8"),
            "--live",
            address,
            "--live-wait",
            "0",
        ]);
        assert_eq!(code, 2, "{address}: {stderr}");
        assert!(
            stderr.contains("invalid value for --live") && stderr.contains(expected),
            "{address}: {stderr}"
        );
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        assert!(!out_file.exists(), "{address}: a file was left");
    }
    drop(taken);
}
