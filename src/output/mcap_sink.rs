//! The MCAP sink: streams the run into one MCAP file that Foxglove opens directly.
//!
//! Implements no equation of the paper; it records the solution of Eq. 1 (see the module doc of
//! [`crate::output`] for channels and conventions). Times: `t_ns = round(t_s * 1e9)` (round
//! half away from zero, deterministic), used as both log and publish time, and required never
//! to decrease across the file; a decreasing or invalid time is an error and nothing is written.
//!
//! Memory: messages go through zstd chunks of [`CHUNK_SIZE_BYTES`] (uncompressed target)
//! straight into the file; the writer keeps only one chunk index per finished chunk (a few
//! hundred bytes), so memory grows by well under 1 kB per MiB of output.
//!
//! Determinism: message payloads depend only on the samples given; zstd runs single-threaded;
//! the attachment and all records carry no wall-clock time (the driver's `stats` in
//! `run_statistics` are the only place for those).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use foxglove::schemas::{log, Log, SceneUpdate, Timestamp};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, McapError, WriteOptions, Writer};

use super::json::{
    json_schema, JsonWriter, NonFinite, OPTIONAL_TOPICS, TOPICS, TOPIC_CONTACT, TOPIC_COUNT,
    TOPIC_ENERGY, TOPIC_ENVELOPE, TOPIC_EXTREMA, TOPIC_FIELD, TOPIC_FORCE, TOPIC_LOG, TOPIC_PROBES,
    TOPIC_RIGID, TOPIC_SCENE,
};
use super::scene::{SceneDrawer, DISPLAY_HEIGHT};
use super::{
    ChannelCounts, ContactSample, EnergySample, FieldSample, Layout, LogLevel, OutputError,
    ProbeSample, RigidSample, RunInfo, RunStatus, TopicEncoding,
};

/// Target uncompressed chunk size in bytes: large enough for good zstd ratios, small enough
/// that the chunk buffer and its message index stay a few MiB at most.
pub const CHUNK_SIZE_BYTES: u64 = 4 * 1024 * 1024;

/// Longest span of simulated time in one chunk, ns: a chunk is closed (and written to disk)
/// once its messages span this much, so that a crash (`SIGKILL`) loses at most this much
/// simulated time (`dthsim recover` keeps every complete chunk), or the last
/// [`CHUNK_SIZE_BYTES`] of messages if those come first.
pub const CHUNK_SPAN_NS: u64 = 100_000_000;

/// zstd level of the chunks: level 1 ("fast") compresses the main job's 140 MB of messages in
/// about half the CPU time of the library default (3), for a file a few per cent larger
/// (BENCHMARKS.md).
const ZSTD_LEVEL: u32 = 1;

/// Buffer between the MCAP writer and the file.
const FILE_BUFFER_BYTES: usize = 256 * 1024;

/// Largest recordable time: `foxglove.Timestamp` holds whole seconds in a `u32`.
const MAX_TIME_S: f64 = u32::MAX as f64;

type McapWriter = Writer<BufWriter<File>>;

/// The writer and its bookkeeping, separate from the reusable encode buffers so that a buffer
/// can be borrowed while the writer is used.
struct Output {
    path: String,
    writer: Option<McapWriter>,
    /// The temporary file renamed onto the target when the file is closed.
    pending: Option<super::safe::PendingFile>,
    /// The live server mirroring every message (`dthsim run --live`).
    #[cfg(feature = "live")]
    live: Option<super::live::LiveServer>,
    channel_ids: [u16; TOPIC_COUNT],
    sequences: [u32; TOPIC_COUNT],
    counts: ChannelCounts,
    last_ns: u64,
    /// Log time of the first message of the open chunk.
    chunk_start_ns: Option<u64>,
}

impl Output {
    fn mcap_error(&self, during: &'static str, source: McapError) -> OutputError {
        OutputError::Write {
            path: self.path.clone(),
            during,
            source,
        }
    }

    fn non_finite(&self, topic: usize, e: NonFinite) -> OutputError {
        OutputError::NonFinite {
            path: self.path.clone(),
            topic: TOPICS[topic].topic,
            field: e.field,
            index: e.index,
            value: e.value,
        }
    }

    fn check_len(
        &self,
        topic: usize,
        field: &'static str,
        expected: usize,
        got: usize,
    ) -> Result<(), OutputError> {
        if expected == got {
            Ok(())
        } else {
            Err(OutputError::LengthMismatch {
                path: self.path.clone(),
                topic: TOPICS[topic].topic,
                field,
                expected,
                got,
            })
        }
    }

    /// Converts and checks a time without recording it.
    fn time_ns(&self, topic: usize, t_s: f64) -> Result<u64, OutputError> {
        if !(t_s.is_finite() && (0.0..=MAX_TIME_S).contains(&t_s)) {
            return Err(OutputError::InvalidTime {
                path: self.path.clone(),
                topic: TOPICS[topic].topic,
                t_s,
            });
        }
        // In range: t_s * 1e9 <= 4.3e18 < u64::MAX.
        let t_ns = (t_s * 1e9).round() as u64;
        if t_ns < self.last_ns {
            return Err(OutputError::TimeDecreased {
                path: self.path.clone(),
                topic: TOPICS[topic].topic,
                t_ns,
                last_ns: self.last_ns,
            });
        }
        Ok(t_ns)
    }

    fn write(&mut self, topic: usize, t_ns: u64, data: &[u8]) -> Result<(), OutputError> {
        let header = MessageHeader {
            channel_id: self.channel_ids[topic],
            sequence: self.sequences[topic],
            log_time: t_ns,
            publish_time: t_ns,
        };
        // Close the chunk once it spans CHUNK_SPAN_NS of simulated time (bounded loss on a
        // crash); the message then starts the next chunk.
        let flush_first = self
            .chunk_start_ns
            .is_some_and(|t0| t_ns.saturating_sub(t0) >= CHUNK_SPAN_NS);
        let result = match self.writer.as_mut() {
            Some(w) => {
                let flushed = if flush_first { w.flush() } else { Ok(()) };
                flushed.and_then(|_| w.write_to_known_channel(&header, data))
            }
            None => Err(McapError::AttemptedWriteAfterFailure),
        };
        if flush_first || self.chunk_start_ns.is_none() {
            self.chunk_start_ns = Some(t_ns);
        }
        result.map_err(|e| self.mcap_error("writing a message", e))?;
        #[cfg(feature = "live")]
        if let Some(live) = &self.live {
            live.log(topic, t_ns, data);
        }
        self.sequences[topic] = self.sequences[topic].wrapping_add(1);
        self.last_ns = t_ns;
        if OPTIONAL_TOPICS.contains(&topic) {
            *self
                .counts
                .0
                .entry(TOPICS[topic].topic.to_string())
                .or_default() += 1;
        } else if let Some(c) = self.counts.0.get_mut(TOPICS[topic].topic) {
            *c += 1;
        }
        Ok(())
    }
}

/// Streams one run into an MCAP file. Create it with [`McapSink::create`], call the `write_*`
/// methods at the output cadence, and end with [`McapSink::finish`]; a sink dropped without
/// `finish` still finishes the file and marks it `unfinished` in its `run_status` record.
pub struct McapSink {
    out: Output,
    n_nodes: usize,
    n_probes: usize,
    node_depth_m: Vec<f64>,
    probe_depth_m: Vec<f64>,
    json: JsonWriter,
    proto: Vec<u8>,
    scene: SceneDrawer,
    log_msg: Log,
}

/// One blow period's probe extrema (`/extrema`), one value per probe in `Layout` order.
#[derive(Debug, Clone, Copy)]
pub struct ExtremaSample<'a> {
    /// End of the period (of the run for the last, partial one), s.
    pub t_s: f64,
    /// Start of the period, s.
    pub period_start_s: f64,
    /// Index of the period, 0-based.
    pub period: u64,
    /// Largest stress per probe over every integration step of the period, Pa.
    pub max_stress_pa: &'a [f64],
    /// Smallest stress per probe, Pa.
    pub min_stress_pa: &'a [f64],
    /// Times of the maxima, s.
    pub t_max_s: &'a [f64],
    /// Times of the minima, s.
    pub t_min_s: &'a [f64],
}

/// The stress envelope along the string (`/envelope`), one value per node of `depth_m`: the
/// field nodes (over the field snapshots) or every node (over every step).
#[derive(Debug, Clone, Copy)]
pub struct EnvelopeSample<'a> {
    /// End of the run, s.
    pub t_s: f64,
    /// Depth of each node below the top, m.
    pub depth_m: &'a [f64],
    /// Largest stress per node, Pa.
    pub max_tension_pa: &'a [f64],
    /// Its time, s.
    pub t_max_tension_s: &'a [f64],
    /// Largest compression per node (positive), Pa.
    pub max_compression_pa: &'a [f64],
    /// Its time, s.
    pub t_max_compression_s: &'a [f64],
    /// Field snapshots taken.
    pub snapshots: u64,
    /// Taken over every integration step (`true`) or over the field snapshots.
    pub every_step: bool,
    /// States it is taken over (every step from the initial state, or the snapshots).
    pub steps: u64,
}

fn string_map(pairs: impl IntoIterator<Item = (String, String)>) -> BTreeMap<String, String> {
    pairs.into_iter().collect()
}

fn validate_layout(path: &str, layout: &Layout) -> Result<(), OutputError> {
    let bad = |what: String| {
        Err(OutputError::InvalidLayout {
            path: path.to_string(),
            what,
        })
    };
    let l = layout.string_length_m;
    if !(l.is_finite() && l > 0.0) {
        return bad(format!("string_length_m = {l} must be finite and positive"));
    }
    if layout.node_depth_m.is_empty() {
        return bad("node_depth_m is empty, at least one node is needed".to_string());
    }
    for (i, &x) in layout.node_depth_m.iter().enumerate() {
        if !x.is_finite() {
            return bad(format!("node_depth_m[{i}] = {x} is not finite"));
        }
        if i > 0 && x < layout.node_depth_m[i - 1] {
            return bad(format!(
                "node_depth_m[{i}] = {x} m is above node_depth_m[{}] = {} m, depths must not decrease",
                i - 1,
                layout.node_depth_m[i - 1]
            ));
        }
    }
    if layout.probe_names.len() != layout.probe_depth_m.len() {
        return bad(format!(
            "{} probe names for {} probe depths",
            layout.probe_names.len(),
            layout.probe_depth_m.len()
        ));
    }
    for (i, &x) in layout.probe_depth_m.iter().enumerate() {
        if !x.is_finite() {
            return bad(format!("probe_depth_m[{i}] = {x} is not finite"));
        }
    }
    Ok(())
}

/// The schema of every topic, in [`TOPICS`] order: `(name, encoding, data)` (shared by the
/// file and the live server).
pub(crate) fn topic_schemas(path: &str) -> Result<Vec<(String, String, Vec<u8>)>, OutputError> {
    TOPICS
        .iter()
        .enumerate()
        .map(|(i, spec)| match spec.encoding {
            TopicEncoding::Json => Ok((
                spec.schema_name.to_string(),
                "jsonschema".to_string(),
                json_schema(spec).into_bytes(),
            )),
            TopicEncoding::Protobuf => {
                let schema = if i == TOPIC_SCENE {
                    <SceneUpdate as foxglove::Encode>::get_schema()
                } else {
                    <Log as foxglove::Encode>::get_schema()
                };
                let Some(schema) = schema else {
                    return Err(OutputError::Encode {
                        path: path.to_string(),
                        topic: spec.topic,
                        reason: "the foxglove crate provides no schema".to_string(),
                    });
                };
                Ok((schema.name, schema.encoding, schema.data.into_owned()))
            }
        })
        .collect()
}

/// Writes header records (schemas, channels, metadata, attachment). Returns the channel ids.
fn write_preamble(
    w: &mut McapWriter,
    path: &str,
    info: &RunInfo,
    layout: &Layout,
) -> Result<[u16; TOPIC_COUNT], OutputError> {
    let write_err = |during: &'static str| {
        move |source| OutputError::Write {
            path: path.to_string(),
            during,
            source,
        }
    };
    let mut ids = [0u16; TOPIC_COUNT];
    let schemas = topic_schemas(path)?;
    for (i, (spec, (name, schema_encoding, data))) in TOPICS.iter().zip(&schemas).enumerate() {
        let schema_id = w
            .add_schema(name, schema_encoding, data)
            .map_err(write_err("adding a schema"))?;
        let mut meta = BTreeMap::new();
        if i == TOPIC_PROBES {
            for (k, name) in layout.probe_names.iter().enumerate() {
                meta.insert(format!("probe_{k}_name"), name.clone());
            }
        }
        let encoding = match spec.encoding {
            TopicEncoding::Json => "json",
            TopicEncoding::Protobuf => "protobuf",
        };
        ids[i] = w
            .add_channel(schema_id, spec.topic, encoding, &meta)
            .map_err(write_err("adding a channel"))?;
    }

    let records = [
        Metadata {
            name: "scenario".to_string(),
            metadata: string_map([
                ("name".to_string(), info.scenario_name.clone()),
                ("path".to_string(), info.scenario_path.clone()),
                ("toml".to_string(), info.scenario_toml.clone()),
            ]),
        },
        Metadata {
            name: "dthsim".to_string(),
            metadata: string_map([("version".to_string(), info.dthsim_version.clone())]),
        },
        Metadata {
            name: "discretisation".to_string(),
            metadata: string_map(info.discretisation.iter().cloned()),
        },
        Metadata {
            name: "layout".to_string(),
            metadata: {
                let mut m = string_map([
                    (
                        "string_length_m".to_string(),
                        format!("{:?}", layout.string_length_m),
                    ),
                    (
                        "node_count".to_string(),
                        layout.node_depth_m.len().to_string(),
                    ),
                    (
                        "probe_count".to_string(),
                        layout.probe_depth_m.len().to_string(),
                    ),
                    (
                        "scene_height_units".to_string(),
                        format!("{DISPLAY_HEIGHT:?}"),
                    ),
                ]);
                for (k, (name, x)) in layout
                    .probe_names
                    .iter()
                    .zip(&layout.probe_depth_m)
                    .enumerate()
                {
                    m.insert(format!("probe_{k}_name"), name.clone());
                    m.insert(format!("probe_{k}_depth_m"), format!("{x:?}"));
                }
                m
            },
        },
    ];
    for r in &records {
        w.write_metadata(r)
            .map_err(write_err("writing a metadata record"))?;
    }
    w.attach(&Attachment {
        log_time: 0,
        create_time: 0,
        name: "scenario.toml".to_string(),
        media_type: "application/toml".to_string(),
        data: std::borrow::Cow::Borrowed(info.scenario_toml.as_bytes()),
    })
    .map_err(write_err("writing the scenario attachment"))?;
    // Surface an unwritable target now rather than at the first chunk.
    w.flush().map_err(write_err("flushing the header"))?;
    Ok(ids)
}

fn status_record(status: &RunStatus, counts: &ChannelCounts, last_ns: u64) -> Metadata {
    let mut m = BTreeMap::new();
    let (name, complete) = match status {
        RunStatus::Complete => ("complete", true),
        RunStatus::Interrupted { at_time_s } => {
            m.insert("at_time_s".to_string(), format!("{at_time_s:?}"));
            ("interrupted", false)
        }
        RunStatus::Failed { at_time_s, reason } => {
            m.insert("at_time_s".to_string(), format!("{at_time_s:?}"));
            m.insert("reason".to_string(), reason.clone());
            ("failed", false)
        }
    };
    m.insert("status".to_string(), name.to_string());
    m.insert("complete".to_string(), complete.to_string());
    m.insert("last_log_time_ns".to_string(), last_ns.to_string());
    for (topic, n) in &counts.0 {
        m.insert(format!("count:{topic}"), n.to_string());
    }
    Metadata {
        name: "run_status".to_string(),
        metadata: m,
    }
}

/// Writes the closing records, the summary, and flushes; consumes the writer.
fn close(
    mut w: McapWriter,
    path: &str,
    status: Metadata,
    stats: &[(String, String)],
    pending: Option<super::safe::PendingFile>,
) -> Result<(), OutputError> {
    let write_err = |during, source| OutputError::Write {
        path: path.to_string(),
        during,
        source,
    };
    let stats_record = Metadata {
        name: "run_statistics".to_string(),
        metadata: string_map(stats.iter().cloned()),
    };
    w.write_metadata(&stats_record)
        .map_err(|e| write_err("writing the run statistics", e))?;
    w.write_metadata(&status)
        .map_err(|e| write_err("writing the run status", e))?;
    w.finish()
        .map_err(|e| write_err("writing the summary", e))?;
    let buffered = w.into_inner();
    let file = buffered.into_inner().map_err(|e| OutputError::Flush {
        path: path.to_string(),
        source: e.into_error(),
    })?;
    // Devices (/dev/null, ...) do not support fsync; only regular files are synced.
    if file.metadata().map(|m| m.is_file()).unwrap_or(false) {
        file.sync_all().map_err(|source| OutputError::Flush {
            path: path.to_string(),
            source,
        })?;
    }
    drop(file);
    if let Some(p) = pending {
        p.commit("the MCAP file").map_err(|e| OutputError::Flush {
            path: path.to_string(),
            source: match e {
                super::safe::SafeError::Io { source, .. } => source,
                other => std::io::Error::other(other.to_string()),
            },
        })?;
    }
    Ok(())
}

impl McapSink {
    /// Creates `path` and writes schemas, channels, metadata and the scenario attachment. The
    /// file is written beside `path` under a temporary name and renamed onto `path` when it is
    /// finished ([`super::safe::PendingFile`]): on error nothing is left behind and a file that
    /// existed at `path` is untouched; a device such as `/dev/full` is written directly.
    pub fn create(path: &Path, info: &RunInfo, layout: &Layout) -> Result<Self, OutputError> {
        let pending = super::safe::PendingFile::unchecked(path).map_err(|e| match e {
            super::safe::SafeError::Io { source, .. } => OutputError::Create {
                path: path.display().to_string(),
                source,
            },
            super::safe::SafeError::Refused { why, .. } => OutputError::Create {
                path: path.display().to_string(),
                source: std::io::Error::other(why),
            },
        })?;
        Self::create_pending(pending, info, layout)
    }

    /// Like [`McapSink::create`] for an output already checked by the command
    /// ([`super::safe::PendingFile::create`]: not an input, not through a symbolic link).
    pub fn create_pending(
        mut pending: super::safe::PendingFile,
        info: &RunInfo,
        layout: &Layout,
    ) -> Result<Self, OutputError> {
        let path_str = pending.path().display().to_string();
        validate_layout(&path_str, layout)?;
        let file = pending.file().map_err(|source| OutputError::Create {
            path: path_str.clone(),
            source,
        })?;
        let options = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_level(ZSTD_LEVEL)
            .chunk_size(Some(CHUNK_SIZE_BYTES))
            .compression_threads(0)
            .profile("")
            .library(format!("dthsim {}", info.dthsim_version));
        let preamble = options
            .create(BufWriter::with_capacity(FILE_BUFFER_BYTES, file))
            .map_err(|source| OutputError::Write {
                path: path_str.clone(),
                during: "writing the file header",
                source,
            })
            .and_then(|mut w| write_preamble(&mut w, &path_str, info, layout).map(|ids| (w, ids)));
        // On error the failed writer was dropped inside the chain; dropping `pending` removes
        // the temporary file (never a device such as /dev/full).
        let (writer, channel_ids) = preamble?;
        let counts = ChannelCounts(
            TOPICS
                .iter()
                .enumerate()
                .filter(|(i, _)| !OPTIONAL_TOPICS.contains(i))
                .map(|(_, t)| (t.topic.to_string(), 0))
                .collect(),
        );
        let n_nodes = layout.node_depth_m.len();
        // Digits per value: at most 24 characters plus a comma, four arrays.
        let json_capacity = 128 + 4 * 25 * n_nodes.max(layout.probe_depth_m.len());
        Ok(Self {
            out: Output {
                path: path_str,
                writer: Some(writer),
                pending: Some(pending),
                #[cfg(feature = "live")]
                live: None,
                channel_ids,
                sequences: [0; TOPIC_COUNT],
                counts,
                last_ns: 0,
                chunk_start_ns: None,
            },
            n_nodes,
            n_probes: layout.probe_depth_m.len(),
            node_depth_m: layout.node_depth_m.clone(),
            probe_depth_m: layout.probe_depth_m.clone(),
            json: JsonWriter::with_capacity(json_capacity),
            proto: Vec::with_capacity(64 * n_nodes + 1024),
            scene: SceneDrawer::new(
                layout.string_length_m,
                &layout.node_depth_m,
                &info.scenario_name,
            ),
            log_msg: Log {
                timestamp: None,
                level: log::Level::Info as i32,
                message: String::with_capacity(256),
                name: "dthsim".to_string(),
                file: String::new(),
                line: 0,
            },
        })
    }

    /// Writes one `/probes` message (one value per probe in each slice).
    pub fn write_probes(&mut self, t_s: f64, s: &ProbeSample) -> Result<(), OutputError> {
        let topic = TOPIC_PROBES;
        let t_ns = self.out.time_ns(topic, t_s)?;
        for (field, len) in [
            ("u_rel_m", s.u_rel_m.len()),
            ("v_rel_m_s", s.v_rel_m_s.len()),
            ("stress_pa", s.stress_pa.len()),
        ] {
            self.out.check_len(topic, field, self.n_probes, len)?;
        }
        let j = &mut self.json;
        j.begin();
        j.number("t_s", t_s)
            .and_then(|_| j.array("depth_m", &self.probe_depth_m))
            .and_then(|_| j.array("u_rel_m", s.u_rel_m))
            .and_then(|_| j.array("v_rel_m_s", s.v_rel_m_s))
            .and_then(|_| j.array("stress_pa", s.stress_pa))
            .map_err(|e| self.out.non_finite(topic, e))?;
        self.out.write(topic, t_ns, self.json.end())
    }

    /// Writes one `/field` message (one value per node) and the matching `/scene` update.
    pub fn write_field(&mut self, t_s: f64, s: &FieldSample) -> Result<(), OutputError> {
        let topic = TOPIC_FIELD;
        let t_ns = self.out.time_ns(topic, t_s)?;
        for (field, len) in [
            ("u_rel_m", s.u_rel_m.len()),
            ("v_rel_m_s", s.v_rel_m_s.len()),
            ("stress_pa", s.stress_pa.len()),
        ] {
            self.out.check_len(topic, field, self.n_nodes, len)?;
        }
        let j = &mut self.json;
        j.begin();
        j.number("t_s", t_s)
            .and_then(|_| j.array("depth_m", &self.node_depth_m))
            .and_then(|_| j.array("u_rel_m", s.u_rel_m))
            .and_then(|_| j.array("v_rel_m_s", s.v_rel_m_s))
            .and_then(|_| j.array("stress_pa", s.stress_pa))
            .map_err(|e| self.out.non_finite(topic, e))?;
        // All values are finite now; encode the scene before writing either message so that a
        // failure leaves no half-written pair.
        self.proto.clear();
        let update = self.scene.update(t_ns, s.stress_pa);
        foxglove::Encode::encode(update, &mut self.proto).map_err(|e| OutputError::Encode {
            path: self.out.path.clone(),
            topic: TOPICS[TOPIC_SCENE].topic,
            reason: e.to_string(),
        })?;
        self.out.write(topic, t_ns, self.json.end())?;
        self.out.write(TOPIC_SCENE, t_ns, &self.proto)
    }

    /// Writes one `/force` message: the force on the bottom end, newtons.
    pub fn write_force(&mut self, t_s: f64, bottom_force_n: f64) -> Result<(), OutputError> {
        let topic = TOPIC_FORCE;
        let t_ns = self.out.time_ns(topic, t_s)?;
        let j = &mut self.json;
        j.begin();
        j.number("t_s", t_s)
            .and_then(|_| j.number("bottom_force_n", bottom_force_n))
            .map_err(|e| self.out.non_finite(topic, e))?;
        self.out.write(topic, t_ns, self.json.end())
    }

    /// Writes one `/energy` message.
    pub fn write_energy(&mut self, t_s: f64, e: &EnergySample) -> Result<(), OutputError> {
        let topic = TOPIC_ENERGY;
        let t_ns = self.out.time_ns(topic, t_s)?;
        let j = &mut self.json;
        j.begin();
        j.number("t_s", t_s)
            .and_then(|_| j.number("kinetic_relative_j", e.kinetic_relative_j))
            .and_then(|_| j.number("kinetic_rigid_j", e.kinetic_rigid_j))
            .and_then(|_| j.number("strain_j", e.strain_j))
            .and_then(|_| j.number("dissipated_j", e.dissipated_j))
            .and_then(|_| j.number("external_work_j", e.external_work_j))
            .and_then(|_| j.number("residual_j", e.residual_j))
            .map_err(|err| self.out.non_finite(topic, err))?;
        self.out.write(topic, t_ns, self.json.end())
    }

    /// Writes one `/rigid` message.
    pub fn write_rigid(&mut self, t_s: f64, r: &RigidSample) -> Result<(), OutputError> {
        let topic = TOPIC_RIGID;
        let t_ns = self.out.time_ns(topic, t_s)?;
        let j = &mut self.json;
        j.begin();
        j.number("t_s", t_s)
            .and_then(|_| j.number("displacement_m", r.displacement_m))
            .and_then(|_| j.number("velocity_m_s", r.velocity_m_s))
            .and_then(|_| j.number("acceleration_m_s2", r.acceleration_m_s2))
            .map_err(|e| self.out.non_finite(topic, e))?;
        self.out.write(topic, t_ns, self.json.end())
    }

    /// Writes one `/contact` message (piston-bit-rock model).
    pub fn write_contact(&mut self, t_s: f64, c: &ContactSample) -> Result<(), OutputError> {
        let topic = TOPIC_CONTACT;
        let t_ns = self.out.time_ns(topic, t_s)?;
        let j = &mut self.json;
        j.begin();
        j.number("t_s", t_s)
            .and_then(|_| j.number("piston_bit_force_n", c.piston_bit_force_n))
            .and_then(|_| j.number("rock_force_n", c.rock_force_n))
            .and_then(|_| j.number("force_on_string_n", c.force_on_string_n))
            .and_then(|_| j.number("piston_displacement_m", c.piston_displacement_m))
            .and_then(|_| j.number("piston_velocity_m_s", c.piston_velocity_m_s))
            .and_then(|_| j.number("bit_displacement_m", c.bit_displacement_m))
            .and_then(|_| j.number("bit_velocity_m_s", c.bit_velocity_m_s))
            .and_then(|_| j.number("penetration_m", c.penetration_m))
            .and_then(|_| j.number("depth_drilled_m", c.depth_drilled_m))
            .and_then(|_| j.number("blow", c.blow))
            .and_then(|_| j.number("energy_in_j", c.energy_in_j))
            .and_then(|_| j.number("energy_stored_j", c.energy_stored_j))
            .and_then(|_| j.number("energy_removed_j", c.energy_removed_j))
            .and_then(|_| j.number("energy_dissipated_j", c.energy_dissipated_j))
            .and_then(|_| j.number("energy_residual_j", c.energy_residual_j))
            .map_err(|e| self.out.non_finite(topic, e))?;
        self.out.write(topic, t_ns, self.json.end())
    }

    /// Writes one `/extrema` message: one blow period's probe extrema, exact to the step
    /// (one value per probe in each slice).
    pub fn write_extrema(&mut self, e: &ExtremaSample) -> Result<(), OutputError> {
        let topic = TOPIC_EXTREMA;
        let t_ns = self.out.time_ns(topic, e.t_s)?;
        for (field, len) in [
            ("max_stress_pa", e.max_stress_pa.len()),
            ("min_stress_pa", e.min_stress_pa.len()),
            ("t_max_s", e.t_max_s.len()),
            ("t_min_s", e.t_min_s.len()),
        ] {
            self.out.check_len(topic, field, self.n_probes, len)?;
        }
        let j = &mut self.json;
        j.begin();
        j.number("t_s", e.t_s)
            .and_then(|_| j.number("period_start_s", e.period_start_s))
            .and_then(|_| j.number("period", e.period as f64))
            .and_then(|_| j.array("max_stress_pa", e.max_stress_pa))
            .and_then(|_| j.array("min_stress_pa", e.min_stress_pa))
            .and_then(|_| j.array("t_max_s", e.t_max_s))
            .and_then(|_| j.array("t_min_s", e.t_min_s))
            .map_err(|err| self.out.non_finite(topic, err))?;
        self.out.write(topic, t_ns, self.json.end())
    }

    /// Writes the `/envelope` message (one value per node of `e.depth_m` in each slice).
    pub fn write_envelope(&mut self, e: &EnvelopeSample) -> Result<(), OutputError> {
        let topic = TOPIC_ENVELOPE;
        let t_ns = self.out.time_ns(topic, e.t_s)?;
        let n = e.depth_m.len();
        // at least one node (a run without field nodes has the field nodes' count, 0, here)
        if n == 0 {
            self.out.check_len(topic, "depth_m", self.n_nodes, n)?;
        }
        for (field, len) in [
            ("max_tension_pa", e.max_tension_pa.len()),
            ("t_max_tension_s", e.t_max_tension_s.len()),
            ("max_compression_pa", e.max_compression_pa.len()),
            ("t_max_compression_s", e.t_max_compression_s.len()),
        ] {
            self.out.check_len(topic, field, n, len)?;
        }
        let j = &mut self.json;
        j.begin();
        j.number("t_s", e.t_s)
            .and_then(|_| j.array("depth_m", e.depth_m))
            .and_then(|_| j.array("max_tension_pa", e.max_tension_pa))
            .and_then(|_| j.array("t_max_tension_s", e.t_max_tension_s))
            .and_then(|_| j.array("max_compression_pa", e.max_compression_pa))
            .and_then(|_| j.array("t_max_compression_s", e.t_max_compression_s))
            .and_then(|_| j.number("snapshots", e.snapshots as f64))
            .and_then(|_| j.number("every_step", f64::from(u8::from(e.every_step))))
            .and_then(|_| j.number("steps", e.steps as f64))
            .map_err(|err| self.out.non_finite(topic, err))?;
        self.out.write(topic, t_ns, self.json.end())
    }

    /// Writes one `/log` event (`foxglove.Log`): a blow, a contact change, a warning.
    pub fn log(&mut self, t_s: f64, level: LogLevel, message: &str) -> Result<(), OutputError> {
        let t_ns = self.out.time_ns(TOPIC_LOG, t_s)?;
        self.log_msg.timestamp = Some(Timestamp::new(
            (t_ns / 1_000_000_000) as u32,
            (t_ns % 1_000_000_000) as u32,
        ));
        self.log_msg.level = match level {
            LogLevel::Info => log::Level::Info,
            LogLevel::Warning => log::Level::Warning,
            LogLevel::Error => log::Level::Error,
        } as i32;
        self.log_msg.message.clear();
        self.log_msg.message.push_str(message);
        self.proto.clear();
        foxglove::Encode::encode(&self.log_msg, &mut self.proto).map_err(|e| {
            OutputError::Encode {
                path: self.out.path.clone(),
                topic: TOPICS[TOPIC_LOG].topic,
                reason: e.to_string(),
            }
        })?;
        self.out.write(TOPIC_LOG, t_ns, &self.proto)
    }

    /// Mirrors every message from now on to the live server (`dthsim run --live`).
    #[cfg(feature = "live")]
    pub fn attach_live(&mut self, server: super::live::LiveServer) {
        self.out.live = Some(server);
    }

    /// Messages written so far, per topic (every topic present, from 0).
    pub fn counts(&self) -> &ChannelCounts {
        &self.out.counts
    }

    /// Records `status` and `stats` (the driver's run statistics, the one place for wall-clock
    /// figures), writes the summary and indexes, and flushes the file to disk. Call it for an
    /// interrupted or failed run too: the file then holds what was computed and says so.
    pub fn finish(
        mut self,
        status: &RunStatus,
        stats: &[(String, String)],
    ) -> Result<ChannelCounts, OutputError> {
        let counts = self.out.counts.clone();
        let Some(writer) = self.out.writer.take() else {
            return Err(self
                .out
                .mcap_error("finishing", McapError::AttemptedWriteAfterFailure));
        };
        close(
            writer,
            &self.out.path,
            status_record(status, &counts, self.out.last_ns),
            stats,
            self.out.pending.take(),
        )?;
        Ok(counts)
    }
}

impl Drop for McapSink {
    /// A sink dropped without [`McapSink::finish`] (early return, panic unwinding) still leaves
    /// a readable file, marked `unfinished` and incomplete. Errors cannot be reported here.
    fn drop(&mut self) {
        if let Some(writer) = self.out.writer.take() {
            let mut status =
                status_record(&RunStatus::Complete, &self.out.counts, self.out.last_ns);
            status
                .metadata
                .insert("status".to_string(), "unfinished".to_string());
            status
                .metadata
                .insert("complete".to_string(), "false".to_string());
            let _ = close(writer, &self.out.path, status, &[], self.out.pending.take());
        }
    }
}
