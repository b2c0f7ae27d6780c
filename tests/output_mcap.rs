//! Tests of the MCAP sink: a synthetic run written and read back with the Rust `mcap` reader.
//!
//! No tolerances are needed: JSON numbers are written in Rust's shortest round-trip form, so
//! parsing them gives back the exact `f64` (serde_json with `float_roundtrip`, its default
//! parser may be off by one ulp); times are integers (nanoseconds).

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use dthsim::output::{
    topics, ChannelCounts, EnergySample, FieldKind, FieldSample, Layout, LogLevel, McapSink,
    OutputError, ProbeSample, RigidSample, RunInfo, RunStatus, TopicEncoding,
};
use foxglove::schemas::{Log, SceneUpdate};

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn temp_path(name: &str) -> PathBuf {
    let dir = common::temp_dir("output-mcap");
    dir.join(name)
}

fn info() -> RunInfo {
    RunInfo {
        scenario_name: "unit".to_string(),
        scenario_path: "scenarios/unit.toml".to_string(),
        scenario_toml: "name = \"unit\"\nlength_m = 64.03\n# \"quoted\" and unicode: σ\n"
            .to_string(),
        dthsim_version: "0.1.0-test".to_string(),
        discretisation: vec![
            ("elements".to_string(), "16".to_string()),
            ("dt_s".to_string(), "1e-5".to_string()),
        ],
    }
}

const NODES: usize = 17;
const LENGTH_M: f64 = 64.03;

fn layout() -> Layout {
    Layout {
        string_length_m: LENGTH_M,
        node_depth_m: (0..NODES)
            .map(|k| LENGTH_M * k as f64 / (NODES - 1) as f64)
            .collect(),
        probe_depth_m: vec![0.3 * LENGTH_M, LENGTH_M],
        probe_names: vec!["x0.3l".to_string(), "bottom".to_string()],
    }
}

/// Field values at output step `step`: arbitrary but reproducible, including values whose
/// decimal form needs 17 digits and exponents.
fn values(step: usize, n: usize, scale: f64) -> Vec<f64> {
    (0..n)
        .map(|k| scale * ((step * 31 + k * 7) as f64 * 0.123_456_789).sin() / 3.0)
        .collect()
}

/// Writes `steps` output steps (each: field + scene, probes, force, energy, rigid; a log
/// every 10 steps) and finishes with `status`. Returns what `finish` reported.
fn synthetic_run(path: &Path, steps: usize, status: &RunStatus) -> ChannelCounts {
    let mut sink = McapSink::create(path, &info(), &layout()).expect("create");
    for step in 0..steps {
        let t = step as f64 * 1e-4;
        let (u, v, s) = (
            values(step, NODES, 1e-5),
            values(step + 1, NODES, 0.1),
            values(step + 2, NODES, 1e8),
        );
        sink.write_field(
            t,
            &FieldSample {
                u_rel_m: &u,
                v_rel_m_s: &v,
                stress_pa: &s,
            },
        )
        .expect("field");
        let (pu, pv, ps) = (
            values(step, 2, 1e-5),
            values(step, 2, 0.1),
            values(step, 2, 1e8),
        );
        sink.write_probes(
            t,
            &ProbeSample {
                u_rel_m: &pu,
                v_rel_m_s: &pv,
                stress_pa: &ps,
            },
        )
        .expect("probes");
        sink.write_force(t, 6.2e5 * (step as f64).cos())
            .expect("force");
        sink.write_energy(
            t,
            &EnergySample {
                kinetic_relative_j: 1.0 + step as f64,
                kinetic_rigid_j: 2.0,
                strain_j: 3.0,
                dissipated_j: 4.0,
                external_work_j: 10.0 + step as f64,
                residual_j: 1e-12,
            },
        )
        .expect("energy");
        sink.write_rigid(
            t,
            &RigidSample {
                displacement_m: 1e-3 * step as f64,
                velocity_m_s: 0.01,
                acceleration_m_s2: -9.0,
            },
        )
        .expect("rigid");
        if step % 10 == 0 {
            let level = if step % 20 == 0 {
                LogLevel::Info
            } else {
                LogLevel::Warning
            };
            sink.log(t, level, &format!("blow {}", step / 10))
                .expect("log");
        }
    }
    let stats = vec![
        ("steps".to_string(), steps.to_string()),
        ("wall_time_s".to_string(), "0.5".to_string()),
    ];
    sink.finish(status, &stats).expect("finish")
}

fn metadata_by_name(buf: &[u8]) -> BTreeMap<String, BTreeMap<String, String>> {
    let summary = mcap::Summary::read(buf)
        .expect("summary readable")
        .expect("summary present");
    summary
        .metadata_indexes
        .iter()
        .map(|idx| {
            let m = mcap::read::metadata(buf, idx).expect("metadata record");
            (m.name, m.metadata)
        })
        .collect()
}

#[test]
fn synthetic_run_reads_back_with_schemas_counts_times_metadata_and_attachment() -> TestResult {
    let path = temp_path("readback.mcap");
    let steps = 60; // 60 * 6 + 6 logs = 366 messages
    let counts = synthetic_run(&path, steps, &RunStatus::Complete);
    let buf = std::fs::read(&path)?;

    // Counts reported by the sink.
    let expected: BTreeMap<String, u64> = [
        ("/field", steps as u64),
        ("/scene", steps as u64),
        ("/probes", steps as u64),
        ("/force", steps as u64),
        ("/energy", steps as u64),
        ("/rigid", steps as u64),
        ("/log", steps.div_ceil(10) as u64),
    ]
    .into_iter()
    .map(|(t, n)| (t.to_string(), n))
    .collect();
    assert_eq!(counts.0, expected);

    // Every message: channel, schema, decodable payload, monotonic time.
    let specs: BTreeMap<&str, _> = topics().iter().map(|t| (t.topic, t)).collect();
    let mut seen: BTreeMap<String, u64> = BTreeMap::new();
    let mut last_time = 0u64;
    let layout = layout();
    for message in mcap::MessageStream::new(&buf)? {
        let message = message?;
        let topic = message.channel.topic.as_str();
        let spec = specs.get(topic).ok_or("unknown topic")?;
        let schema = message.channel.schema.as_ref().ok_or("no schema")?;
        assert_eq!(schema.name, spec.schema_name, "{topic}");
        assert!(message.log_time >= last_time, "{topic}: log time decreased");
        assert_eq!(message.publish_time, message.log_time);
        last_time = message.log_time;
        *seen.entry(topic.to_string()).or_default() += 1;
        match spec.encoding {
            TopicEncoding::Json => {
                assert_eq!(message.channel.message_encoding, "json");
                assert_eq!(schema.encoding, "jsonschema");
                let value: serde_json::Value = serde_json::from_slice(&message.data)?;
                let object = value.as_object().ok_or("root not an object")?;
                let names: BTreeSet<&str> = object.keys().map(|k| k.as_str()).collect();
                let declared: BTreeSet<&str> = spec.fields.iter().map(|f| f.name).collect();
                assert_eq!(names, declared, "{topic}: properties");
                for f in spec.fields {
                    let v = &object[f.name];
                    match f.kind {
                        FieldKind::Number => assert!(v.is_f64(), "{topic}.{}", f.name),
                        FieldKind::NumberArray => {
                            let a = v.as_array().ok_or("not an array")?;
                            assert!(a.iter().all(|x| x.is_f64()), "{topic}.{}", f.name);
                        }
                        FieldKind::Protobuf => unreachable!("JSON topics have no protobuf fields"),
                    }
                }
                // t_s equals the log time (rounded to nanoseconds).
                let t_s = object["t_s"].as_f64().ok_or("t_s")?;
                assert_eq!((t_s * 1e9).round() as u64, message.log_time);
                if topic == "/field" {
                    let depth: Vec<f64> = serde_json::from_value(object["depth_m"].clone())?;
                    assert_eq!(depth, layout.node_depth_m);
                    // Exact round trip of the stress values of this step.
                    let step = (t_s / 1e-4).round() as usize;
                    let stress: Vec<f64> = serde_json::from_value(object["stress_pa"].clone())?;
                    assert_eq!(stress, values(step + 2, NODES, 1e8));
                }
            }
            TopicEncoding::Protobuf => {
                assert_eq!(message.channel.message_encoding, "protobuf");
                assert_eq!(schema.encoding, "protobuf");
                assert!(!schema.data.is_empty(), "descriptor set present");
                if topic == "/scene" {
                    let update = <SceneUpdate as foxglove::Decode>::decode(&message.data[..])?;
                    let entity = update.entities.first().ok_or("no entity")?;
                    assert_eq!(entity.frame_id, "world");
                    let line = entity.lines.first().ok_or("no line")?;
                    assert_eq!(line.points.len(), NODES);
                    assert_eq!(line.colors.len(), NODES);
                    assert_eq!(entity.cylinders.len(), 2, "hammer and bit");
                    let ts = entity.timestamp.ok_or("no timestamp")?;
                    assert_eq!(ts.total_nanos(), message.log_time);
                } else {
                    let log = <Log as foxglove::Decode>::decode(&message.data[..])?;
                    assert!(log.message.starts_with("blow "));
                    assert!(log.level == 2 || log.level == 3, "INFO or WARNING");
                }
            }
        }
    }
    assert_eq!(seen, expected, "messages in the file");

    // Summary statistics agree.
    let summary = mcap::Summary::read(&buf)?.ok_or("no summary")?;
    let stats = summary.stats.as_ref().ok_or("no statistics")?;
    assert_eq!(stats.message_count, expected.values().sum::<u64>());
    assert_eq!(stats.channel_count as usize, topics().len());
    assert_eq!(
        stats.message_end_time,
        ((steps - 1) as f64 * 1e-4 * 1e9).round() as u64
    );
    assert!(stats.chunk_count >= 1);

    // Metadata records.
    let meta = metadata_by_name(&buf);
    let names: BTreeSet<&str> = meta.keys().map(|k| k.as_str()).collect();
    let want: BTreeSet<&str> = [
        "scenario",
        "dthsim",
        "discretisation",
        "layout",
        "run_statistics",
        "run_status",
    ]
    .into_iter()
    .collect();
    assert_eq!(names, want);
    assert_eq!(meta["scenario"]["toml"], info().scenario_toml);
    assert_eq!(meta["scenario"]["path"], "scenarios/unit.toml");
    assert_eq!(meta["dthsim"]["version"], "0.1.0-test");
    assert_eq!(meta["discretisation"]["elements"], "16");
    assert_eq!(meta["layout"]["probe_1_name"], "bottom");
    assert_eq!(meta["run_statistics"]["wall_time_s"], "0.5");
    assert_eq!(meta["run_status"]["status"], "complete");
    assert_eq!(meta["run_status"]["complete"], "true");
    assert_eq!(meta["run_status"]["count:/field"], steps.to_string());

    // The scenario attachment.
    assert_eq!(summary.attachment_indexes.len(), 1);
    let attachment = mcap::read::attachment(&buf, &summary.attachment_indexes[0])?;
    assert_eq!(attachment.name, "scenario.toml");
    assert_eq!(&attachment.data[..], info().scenario_toml.as_bytes());
    Ok(())
}

#[test]
fn interrupted_run_has_valid_summary_and_status() -> TestResult {
    let path = temp_path("interrupted.mcap");
    let counts = synthetic_run(&path, 25, &RunStatus::Interrupted { at_time_s: 2.4e-3 });
    let buf = std::fs::read(&path)?;
    let summary = mcap::Summary::read(&buf)?.ok_or("no summary")?;
    let stats = summary.stats.ok_or("no statistics")?;
    assert_eq!(stats.message_count, counts.0.values().sum::<u64>());
    let meta = metadata_by_name(&buf);
    assert_eq!(meta["run_status"]["status"], "interrupted");
    assert_eq!(meta["run_status"]["complete"], "false");
    assert_eq!(meta["run_status"]["at_time_s"], "0.0024");
    // Every message is still readable.
    let n = mcap::MessageStream::new(&buf)?.count();
    assert_eq!(n as u64, stats.message_count);

    let path = temp_path("failed.mcap");
    let mut sink = McapSink::create(&path, &info(), &layout())?;
    sink.write_force(0.0, 1.0)?;
    sink.finish(
        &RunStatus::Failed {
            at_time_s: 0.0,
            reason: "solver diverged".to_string(),
        },
        &[],
    )?;
    let meta = metadata_by_name(&std::fs::read(&path)?);
    assert_eq!(meta["run_status"]["status"], "failed");
    assert_eq!(meta["run_status"]["reason"], "solver diverged");
    Ok(())
}

#[test]
fn dropped_sink_leaves_a_finished_file_marked_unfinished() -> TestResult {
    let path = temp_path("dropped.mcap");
    {
        let mut sink = McapSink::create(&path, &info(), &layout())?;
        sink.write_force(0.0, 1.0)?;
        sink.write_force(1e-3, 2.0)?;
    }
    let buf = std::fs::read(&path)?;
    let meta = metadata_by_name(&buf);
    assert_eq!(meta["run_status"]["status"], "unfinished");
    assert_eq!(meta["run_status"]["complete"], "false");
    assert_eq!(mcap::MessageStream::new(&buf)?.count(), 2);
    Ok(())
}

#[test]
fn same_inputs_give_identical_payloads_and_files() -> TestResult {
    let (a, b) = (temp_path("det_a.mcap"), temp_path("det_b.mcap"));
    synthetic_run(&a, 40, &RunStatus::Complete);
    synthetic_run(&b, 40, &RunStatus::Complete);
    let (ba, bb) = (std::fs::read(&a)?, std::fs::read(&b)?);
    let payloads = |buf: &[u8]| -> Result<Vec<(String, u64, Vec<u8>)>, mcap::McapError> {
        mcap::MessageStream::new(buf)?
            .map(|m| m.map(|m| (m.channel.topic.clone(), m.log_time, m.data.into_owned())))
            .collect()
    };
    assert_eq!(payloads(&ba)?, payloads(&bb)?);
    // Same stats given, single-threaded zstd, no clock: the files are byte-identical too.
    assert!(ba == bb, "files differ");
    Ok(())
}

/// Topic and first field of every message path in the layout (`/topic.field[...]...`).
fn layout_paths(value: &serde_json::Value, out: &mut Vec<(String, Option<String>)>) {
    match value {
        serde_json::Value::Object(map) => {
            for (key, v) in map {
                // 3D panel: `topics: { "/scene": {...} }`.
                if key == "topics" {
                    if let Some(t) = v.as_object() {
                        out.extend(t.keys().map(|k| (k.clone(), None)));
                    }
                }
                if key == "value" || key == "topicToRender" {
                    if let Some(s) = v.as_str() {
                        let (topic, rest) = s.split_once('.').unwrap_or((s, ""));
                        let field: String = rest
                            .chars()
                            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                            .collect();
                        out.push((topic.to_string(), (!field.is_empty()).then_some(field)));
                    }
                }
                layout_paths(v, out);
            }
        }
        serde_json::Value::Array(a) => a.iter().for_each(|v| layout_paths(v, out)),
        _ => {}
    }
}

fn foxglove_layout(name: &str) -> Result<serde_json::Value, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tools/foxglove")
            .join(name),
    )?;
    Ok(serde_json::from_str(&text)?)
}

/// The two layouts (prescribed force, contact model) name only topics and fields the sink
/// writes; together they show every channel; the prescribed one has no empty `/contact` panel;
/// the along-the-string plots select whole arrays (`[:]`) against depth. That the panels show
/// data from real runs is checked in CI by `tools/foxglove/check_layout.py`.
#[test]
fn foxglove_layouts_reference_only_written_topics_and_fields() -> TestResult {
    let mut used_topics = BTreeSet::new();
    for (name, contact) in [
        ("dthsim_layout.json", false),
        ("dthsim_contact_layout.json", true),
    ] {
        let layout = foxglove_layout(name)?;
        let mut paths = Vec::new();
        layout_paths(&layout, &mut paths);
        assert!(paths.len() >= 10, "{name} has {} paths", paths.len());
        for (topic, field) in &paths {
            let spec = topics()
                .iter()
                .find(|t| t.topic == topic)
                .ok_or_else(|| format!("{name} uses topic {topic} that the sink does not write"))?;
            if let Some(field) = field {
                assert!(
                    spec.fields.iter().any(|f| f.name == field),
                    "{name} uses {topic}.{field}, not a field of {}",
                    spec.schema_name
                );
            }
            used_topics.insert(topic.clone());
        }
        assert_eq!(
            paths.iter().any(|(t, _)| t == "/contact"),
            contact,
            "{name}: /contact panel only in the contact layout"
        );
        // The field plot uses "path (current)": whole arrays against depth.
        let field_plot = &layout["configById"]["Plot!dthsim_field"];
        assert_eq!(field_plot["xAxisVal"], "currentCustom");
        assert_eq!(field_plot["xAxisPath"]["value"], "/field.depth_m[:]");
        assert_eq!(field_plot["paths"][0]["value"], "/field.stress_pa[:]");
    }
    for t in topics() {
        assert!(
            used_topics.contains(t.topic),
            "{} not in either layout",
            t.topic
        );
    }
    Ok(())
}

#[test]
fn unwritable_paths_are_errors_and_leave_nothing() {
    let missing = temp_path("no/such/dir/out.mcap");
    match McapSink::create(&missing, &info(), &layout()) {
        Err(e @ OutputError::Create { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("no/such/dir/out.mcap"), "{msg}");
            assert!(!msg.contains('\n'));
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("created a file in a missing directory"),
    }
    assert!(!missing.exists());

    // A directory as target.
    let dir = temp_path("a_directory");
    std::fs::create_dir_all(&dir).expect("dir");
    assert!(matches!(
        McapSink::create(&dir, &info(), &layout()),
        Err(OutputError::Create { .. })
    ));

    // A full device: opening works, the first flush fails; the device is not removed.
    let full = Path::new("/dev/full");
    if full.exists() {
        match McapSink::create(full, &info(), &layout()) {
            Err(e @ OutputError::Write { .. }) => assert!(e.to_string().contains("/dev/full")),
            Err(e) => panic!("wrong error {e}"),
            Ok(_) => panic!("/dev/full accepted"),
        }
        assert!(full.exists());
    }
}

#[test]
fn invalid_samples_are_errors_and_write_nothing() -> TestResult {
    let path = temp_path("invalid.mcap");
    let mut sink = McapSink::create(&path, &info(), &layout())?;
    let ok = vec![0.0; NODES];
    let mut bad = ok.clone();
    bad[5] = f64::NAN;
    let err = sink
        .write_field(
            0.0,
            &FieldSample {
                u_rel_m: &ok,
                v_rel_m_s: &ok,
                stress_pa: &bad,
            },
        )
        .expect_err("NaN accepted");
    assert!(
        matches!(
            err,
            OutputError::NonFinite {
                topic: "/field",
                field: "stress_pa",
                index: 5,
                ..
            }
        ),
        "{err}"
    );
    let short = vec![0.0; NODES - 1];
    assert!(matches!(
        sink.write_field(
            0.0,
            &FieldSample {
                u_rel_m: &short,
                v_rel_m_s: &ok,
                stress_pa: &ok
            }
        ),
        Err(OutputError::LengthMismatch {
            expected: NODES,
            got,
            ..
        }) if got == NODES - 1
    ));
    assert!(matches!(
        sink.write_force(-1e-3, 0.0),
        Err(OutputError::InvalidTime { .. })
    ));
    assert!(matches!(
        sink.write_force(f64::NAN, 0.0),
        Err(OutputError::InvalidTime { .. })
    ));
    assert!(matches!(
        sink.write_force(0.0, f64::INFINITY),
        Err(OutputError::NonFinite { .. })
    ));
    sink.write_force(2e-3, 1.0)?;
    assert!(matches!(
        sink.write_energy(
            1e-3,
            &EnergySample {
                kinetic_relative_j: 0.0,
                kinetic_rigid_j: 0.0,
                strain_j: 0.0,
                dissipated_j: 0.0,
                external_work_j: 0.0,
                residual_j: 0.0
            }
        ),
        Err(OutputError::TimeDecreased {
            t_ns: 1_000_000,
            last_ns: 2_000_000,
            ..
        })
    ));
    // Same time again is allowed (several channels per output step).
    sink.write_force(2e-3, 1.0)?;
    let total: u64 = sink.counts().0.values().sum();
    assert_eq!(total, 2, "rejected calls wrote nothing");
    let counts = sink.finish(&RunStatus::Complete, &[])?;
    let buf = std::fs::read(&path)?;
    assert_eq!(
        mcap::MessageStream::new(&buf)?.count() as u64,
        counts.0["/force"]
    );

    // Inconsistent layouts are rejected before a file is created.
    let path = temp_path("bad_layout.mcap");
    let mut l = layout();
    l.probe_names.pop();
    assert!(matches!(
        McapSink::create(&path, &info(), &l),
        Err(OutputError::InvalidLayout { .. })
    ));
    let mut l = layout();
    l.node_depth_m.swap(1, 2);
    assert!(matches!(
        McapSink::create(&path, &info(), &l),
        Err(OutputError::InvalidLayout { .. })
    ));
    assert!(!path.exists());
    Ok(())
}
