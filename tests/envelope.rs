//! `/envelope` and `dthsim envelope` (issue 18 item 3): the envelope message of a run equals
//! the max tension and max compression taken here, independently, over the file's `/field`
//! snapshots (by default it is taken over the snapshots: see the channel doc; over every step
//! with `--exact-envelope`, tests/envelope_exact.rs), and the command plots it.

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

mod common;
use common::{json_array as arr, json_messages as messages};

#[test]
fn envelope_equals_the_snapshots_and_plots() {
    let dir = common::temp_dir("envelope");
    let text = std::fs::read_to_string(root().join("scenarios/paper-l4-60m.toml")).unwrap();
    let scenario = dir.join("l4.toml");
    std::fs::write(
        &scenario,
        format!("{text}\n[output]\nfield_rate_hz = 2000.0\n"),
    )
    .unwrap();
    let out = dir.join("l4.mcap");
    let bin = env!("CARGO_BIN_EXE_dthsim");
    let r = Command::new(bin)
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--duration",
            "0.2",
            "--exact-extrema",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let buf = std::fs::read(&out).unwrap();
    let env = messages(&buf, "/envelope");
    assert_eq!(env.len(), 1);
    let fields = messages(&buf, "/field");
    assert!(fields.len() > 100, "{} snapshots", fields.len());
    let n = arr(&fields[0], "stress_pa").len();
    let (mut hi, mut lo) = (vec![f64::NEG_INFINITY; n], vec![f64::INFINITY; n]);
    for f in &fields {
        for (j, s) in arr(f, "stress_pa").into_iter().enumerate() {
            hi[j] = hi[j].max(s);
            lo[j] = lo[j].min(s);
        }
    }
    let e = &env[0];
    assert_eq!(arr(e, "depth_m"), arr(&fields[0], "depth_m"));
    assert_eq!(arr(e, "max_tension_pa"), hi);
    assert_eq!(
        arr(e, "max_compression_pa"),
        lo.iter().map(|x| -x).collect::<Vec<_>>()
    );
    assert_eq!(e["snapshots"].as_f64().unwrap(), fields.len() as f64);
    // by default over the field snapshots (`--exact-envelope`: tests/envelope_exact.rs)
    assert_eq!(e["every_step"].as_f64(), Some(0.0));
    assert_eq!(e["steps"].as_f64().unwrap(), fields.len() as f64);
    // The extrema channel: one message per blow period (0.2 s at T = 0.05 s: 4).
    assert_eq!(messages(&buf, "/extrema").len(), 4);
    let svg = dir.join("env.svg");
    let r = Command::new(bin)
        .args(["envelope", out.to_str().unwrap(), "-o"])
        .arg(&svg)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let line = String::from_utf8_lossy(&r.stdout);
    assert!(line.contains("max tension"), "{line}");
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(plot.contains("<svg") && plot.contains("max compression"));
    // A file without an envelope: a clear error, no output.
    let bad = dir.join("none.mcap");
    std::fs::write(&bad, b"not mcap").unwrap();
    let r = Command::new(bin)
        .args(["envelope", bad.to_str().unwrap(), "-o"])
        .arg(dir.join("bad.svg"))
        .output()
        .unwrap();
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("none.mcap"));
    assert!(!dir.join("bad.svg").exists());
}

/// `string.sections[i].yield_strength_pa` (issue 18 item 3): the summary's margin of each
/// section is its yield strength over the largest |stress| of `/envelope` at the section's
/// field nodes (recomputed here from the file), a margin below 1 warns on stderr and in `/log`,
/// and a bad value is refused naming its key.
#[test]
fn yield_margins_come_from_the_envelope() {
    let dir = common::temp_dir("yield");
    let text = std::fs::read_to_string(root().join("scenarios/two-section-body.toml")).unwrap();
    // pipe (0-100 m): 900 MPa; hammer body (100-101 m): 1 MPa, certainly exceeded
    let mut k = 0;
    let with_yield: String = text
        .lines()
        .map(|l| {
            if l.starts_with("youngs_modulus_pa") {
                k += 1;
                let y = if k == 1 { "9e8" } else { "1e6" };
                format!("{l}\nyield_strength_pa = {y}\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    assert_eq!(k, 2);
    let scenario = dir.join("two.toml");
    std::fs::write(&scenario, &with_yield).unwrap();
    let out = dir.join("two.mcap");
    let bin = env!("CARGO_BIN_EXE_dthsim");
    let r = Command::new(bin)
        .args(["run", scenario.to_str().unwrap(), "--duration", "0.1", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&r.stdout);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{stderr}");
    let buf = std::fs::read(&out).unwrap();
    let env = &messages(&buf, "/envelope")[0];
    let (depth, ten, comp) = (
        arr(env, "depth_m"),
        arr(env, "max_tension_pa"),
        arr(env, "max_compression_pa"),
    );
    let worst = |a: f64, b: f64| {
        (0..depth.len())
            .filter(|&i| depth[i] >= a - 1e-9 && depth[i] <= b + 1e-9)
            .map(|i| ten[i].max(comp[i]))
            .fold(0.0f64, f64::max)
    };
    for (i, (a, b, y)) in [(0.0, 100.0, 9e8), (100.0, 101.0, 1e6)].iter().enumerate() {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(&format!("yield margin of section {i} ")))
            .unwrap_or_else(|| panic!("no margin line for section {i}: {stdout}"));
        let printed: f64 = line
            .split(" = ")
            .nth(1)
            .and_then(|t| t.split_whitespace().next())
            .unwrap()
            .parse()
            .unwrap();
        let margin = y / worst(*a, *b);
        // printed with 3 decimals
        assert!(
            (printed - margin).abs() <= 5e-4 * 1.0001,
            "{line}: {margin}"
        );
        assert_eq!(line.ends_with("EXCEEDED"), margin < 1.0, "{line}");
    }
    assert!(
        stderr.contains("warning: section 1 (100.00-101.00 m) exceeds its yield strength"),
        "{stderr}"
    );
    assert!(
        !stderr.contains("section 0 (0.00-100.00 m) exceeds"),
        "{stderr}"
    );
    let logs: Vec<String> = mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/log")
        .map(|m| {
            <foxglove::schemas::Log as foxglove::Decode>::decode(&m.data[..])
                .unwrap()
                .message
        })
        .collect();
    assert!(
        logs.iter()
            .any(|m| m.contains("exceeds its yield strength")),
        "{logs:?}"
    );
    // a bad value: refused before any file, naming file, key and value
    std::fs::write(
        &scenario,
        with_yield.replace("yield_strength_pa = 1e6", "yield_strength_pa = -5"),
    )
    .unwrap();
    let bad_out = dir.join("bad.mcap");
    let r = Command::new(bin)
        .args(["run", scenario.to_str().unwrap(), "-o"])
        .arg(&bad_out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("two.toml") && stderr.contains("string.sections[1].yield_strength_pa = -5"),
        "{stderr}"
    );
    assert!(!bad_out.exists());
}
