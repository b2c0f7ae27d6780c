//! Helpers shared by the integration tests that run the real binary: spawning `dthsim`,
//! per-process temporary folders and reading back a finished MCAP file (with the `mcap`
//! crate, not the program's own reader). Each test file uses a part of them.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Per-channel message counts by topic.
pub type Counts = BTreeMap<String, u64>;
/// Metadata records in file order: `(name, key -> value)`.
pub type MetaRecords = Vec<(String, BTreeMap<String, String>)>;

/// The `dthsim` binary built for the tests.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dthsim"))
}

/// Runs `dthsim args...` to the end: `(exit code or -1 if killed, stdout, stderr)`.
pub fn run(args: &[&str]) -> (i32, String, String) {
    let out = bin().args(args).output().expect("the dthsim binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Starts `dthsim args...`, sends it `signal` (as `kill -SIGNAL`, e.g. "INT") after `after_ms`
/// milliseconds, and waits for it to end: its exit status and captured output.
pub fn run_then_signal(args: &[&str], signal: &str, after_ms: u64) -> std::process::Output {
    let child = bin()
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the dthsim binary starts");
    std::thread::sleep(std::time::Duration::from_millis(after_ms));
    let st = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(st.success(), "kill -{signal} failed");
    child.wait_with_output().expect("the run ends")
}

/// `<scratch>/dthsim-<tag>-<pid>`, created (one folder per test binary and process;
/// [`scratch_root`]).
pub fn temp_dir(tag: &str) -> PathBuf {
    let d = scratch_root().join(format!("dthsim-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Where the tests put their files: Cargo's `CARGO_TARGET_TMPDIR` (under `target/`, not the
/// system's temporary folder), named `dthsim-<tag>-<pid>[.ext]`. The first call of a test
/// process removes the entries of earlier test processes that have ended (Linux: no
/// `/proc/<pid>`), so they do not pile up from run to run; a failed run's files stay until
/// the next run.
pub fn scratch_root() -> PathBuf {
    static SWEPT: std::sync::Once = std::sync::Once::new();
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    SWEPT.call_once(|| sweep_ended(&root));
    root
}

/// Removes `root`'s `dthsim-...-<pid>[.ext]` entries whose process has ended.
fn sweep_ended(root: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(root) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix("dthsim-") else {
            continue;
        };
        let tail = rest.rsplit('-').next().unwrap_or("");
        let Ok(pid) = tail.split('.').next().unwrap_or("").parse::<u32>() else {
            continue;
        };
        if pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists() {
            continue;
        }
        let path = e.path();
        let _ = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
    }
}

/// Per-channel counts from the summary and every metadata record of a finished MCAP file.
pub fn read_mcap(path: &Path) -> (Counts, MetaRecords) {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a finished file has a summary");
    let stats = summary.stats.as_ref().expect("statistics");
    let counts = summary
        .channels
        .iter()
        .map(|(id, ch)| {
            (
                ch.topic.clone(),
                *stats.channel_message_counts.get(id).unwrap_or(&0),
            )
        })
        .collect();
    let meta = summary
        .metadata_indexes
        .iter()
        .map(|idx| {
            let m = mcap::read::metadata(&bytes, idx).unwrap();
            (m.name.clone(), m.metadata.clone())
        })
        .collect();
    (counts, meta)
}

/// The JSON messages of `topic` in an MCAP file's bytes, in file order.
pub fn json_messages(buf: &[u8], topic: &str) -> Vec<serde_json::Value> {
    mcap::MessageStream::new(buf)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect()
}

/// The number array `k` of a JSON message.
pub fn json_array(v: &serde_json::Value, k: &str) -> Vec<f64> {
    v[k].as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}
