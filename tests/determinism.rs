//! Determinism (issue 10): the same scenario gives identical message payloads on every channel
//! (`/log` and `/scene` included) on rerun and with 1 or 2 rayon threads; wall-clock figures
//! appear only in the `run_statistics` metadata record, the one record allowed to differ.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = common::temp_dir("determinism");
    d.join(name)
}

/// A 30 m string with the paper's pulse; `damping` selects the formulation (modal damping runs
/// in modal coordinates, Rayleigh in physical ones).
fn scenario(name: &str, damping: &str) -> PathBuf {
    let text = format!(
        r#"name = "{name}"
[[string.sections]]
length_m = 30.0
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[mesh]
elements = 60
mass = "mixed"
[damping]
{damping}
[integration]
dt_s = 2e-5
[output]
sample_rate_hz = 2000.0
field_rate_hz = 20.0
"#
    );
    let p = tmp(&format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// One message: log time ns, publish time ns, sequence, payload.
type Message = (u64, u64, u32, Vec<u8>);

/// Everything a run wrote, by channel and by record name.
#[derive(Debug, PartialEq)]
struct Contents {
    /// Per topic: (log time ns, publish time ns, sequence, payload) in file order.
    messages: BTreeMap<String, Vec<Message>>,
    /// Metadata records by name.
    metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Attachments: (name, media type, data).
    attachments: Vec<(String, String, Vec<u8>)>,
}

fn contents(path: &Path) -> Contents {
    let bytes = std::fs::read(path).unwrap();
    let mut messages: BTreeMap<String, Vec<_>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        messages.entry(m.channel.topic.clone()).or_default().push((
            m.log_time,
            m.publish_time,
            m.sequence,
            m.data.into_owned(),
        ));
    }
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    let metadata = summary
        .metadata_indexes
        .iter()
        .map(|idx| {
            let m = mcap::read::metadata(&bytes, idx).unwrap();
            (m.name.clone(), m.metadata.clone())
        })
        .collect();
    let attachments = summary
        .attachment_indexes
        .iter()
        .map(|idx| {
            let a = mcap::read::attachment(&bytes, idx).unwrap();
            (a.name.clone(), a.media_type.clone(), a.data.into_owned())
        })
        .collect();
    Contents {
        messages,
        metadata,
        attachments,
    }
}

fn run(scenario: &Path, out: &Path, threads: usize) -> Contents {
    let o = Command::new(env!("CARGO_BIN_EXE_dthsim"))
        .env("RAYON_NUM_THREADS", threads.to_string())
        .args([
            "run",
            scenario.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .args(["--duration", "0.3"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    contents(out)
}

/// Compares two runs channel by channel and record by record, naming the first difference.
fn assert_same(a: &Contents, b: &Contents, what: &str) {
    assert_eq!(
        a.messages.keys().collect::<Vec<_>>(),
        b.messages.keys().collect::<Vec<_>>(),
        "{what}: channels"
    );
    for (topic, ma) in &a.messages {
        let mb = &b.messages[topic];
        assert_eq!(ma.len(), mb.len(), "{what}: {topic} message count");
        if let Some(i) = (0..ma.len()).find(|&i| ma[i] != mb[i]) {
            panic!(
                "{what}: {topic} message {i} differs (log time {} vs {} ns)",
                ma[i].0, mb[i].0
            );
        }
    }
    let names = |c: &Contents| c.metadata.keys().cloned().collect::<Vec<_>>();
    assert_eq!(names(a), names(b), "{what}: metadata records");
    for (name, ra) in &a.metadata {
        if name != "run_statistics" {
            assert_eq!(ra, &b.metadata[name], "{what}: metadata {name}");
        }
    }
    assert_eq!(a.attachments, b.attachments, "{what}: attachments");
}

/// Wall-clock and memory figures (machine dependent) live only in `run_statistics`.
fn assert_wall_clock_only_in_statistics(c: &Contents) {
    let machine_dependent =
        |k: &str| k.contains("wall") || k.contains("rss") || k.contains("ns_per");
    assert!(
        c.metadata["run_statistics"]
            .keys()
            .any(|k| machine_dependent(k)),
        "run_statistics has no wall-clock figure: {:?}",
        c.metadata["run_statistics"]
    );
    for (name, record) in &c.metadata {
        if name != "run_statistics" {
            for k in record.keys() {
                assert!(!machine_dependent(k), "{name}.{k} is machine dependent");
            }
        }
    }
    // The log channel carries simulated times only, no wall-clock text.
    for (_, _, _, data) in &c.messages["/log"] {
        let text = String::from_utf8_lossy(data);
        assert!(!text.contains("wall"), "/log: {text}");
    }
}

#[test]
fn reruns_and_thread_counts_give_identical_messages() {
    for (name, damping) in [
        ("modal", "kind = \"modal\"\nratio = 0.001"),
        (
            "rayleigh",
            "kind = \"rayleigh\"\nalpha_per_s = 1.0\nbeta_s = 1e-6",
        ),
    ] {
        let sc = scenario(name, damping);
        let first = run(&sc, &tmp(&format!("{name}-1a.mcap")), 1);
        let again = run(&sc, &tmp(&format!("{name}-1b.mcap")), 1);
        let two = run(&sc, &tmp(&format!("{name}-2.mcap")), 2);
        for topic in [
            "/log", "/scene", "/probes", "/field", "/energy", "/force", "/rigid",
        ] {
            assert!(
                first.messages.get(topic).is_some_and(|m| !m.is_empty()),
                "{name}: no messages on {topic}"
            );
        }
        assert_same(&first, &again, &format!("{name}: rerun"));
        assert_same(&first, &two, &format!("{name}: 1 vs 2 threads"));
        assert_wall_clock_only_in_statistics(&first);
        let total: usize = first.messages.values().map(Vec::len).sum();
        println!("{name}: {total} messages identical on rerun and with 2 threads");
    }
}
