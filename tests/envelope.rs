//! `/envelope` and `dthsim envelope` (issue 18 item 3): the envelope message of a run equals
//! the max tension and max compression taken here, independently, over the file's `/field`
//! snapshots (it is defined over the snapshots: see the channel doc), and the command plots it.

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn messages(buf: &[u8], topic: &str) -> Vec<serde_json::Value> {
    mcap::MessageStream::new(buf)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect()
}

fn arr(v: &serde_json::Value, k: &str) -> Vec<f64> {
    v[k].as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn envelope_equals_the_snapshots_and_plots() {
    let dir = std::env::temp_dir().join(format!("dthsim-envelope-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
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
