//! `dthsim recover FILE -o OUT` (issue 15, item 9): rewrites an MCAP file whose writer was
//! killed (`SIGKILL`, power loss: no summary, the last chunk's length still the placeholder
//! `u64::MAX`) into a valid indexed file holding every complete chunk.
//!
//! Implements no equation. The input is read record by record (chunks unpacked) until the
//! first record that cannot be read; schemas, channels, metadata, the scenario attachment and
//! every message read so far are written to a new file through the same writer as a run
//! (zstd chunks, summary, indexes), with a `run_status` record `status = "recovered"`,
//! `complete = false` and the last recovered time. What is lost is at most the chunk being
//! written at the crash: [`super::CHUNK_SPAN_NS`] of simulated time (or
//! [`super::CHUNK_SIZE_BYTES`] of messages, whichever comes first).

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;

use mcap::read::{ChunkFlattener, Options};
use mcap::records::{MessageHeader, Metadata, Record};
use mcap::{Attachment, Compression, WriteOptions};

use super::safe::PendingFile;

/// Largest file `recover` reads into memory, bytes.
pub const MAX_RECOVER_BYTES: u64 = 8 * 1024 * 1024 * 1024;

/// What `recover` found and wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovered {
    /// Messages written, per topic.
    pub counts: BTreeMap<String, u64>,
    /// Last recovered log time, ns.
    pub last_ns: u64,
    /// Why reading stopped (`None`: the file was complete).
    pub stopped: Option<String>,
}

/// Rewrites `input` into `output` (see the module documentation). Errors are one line naming
/// the file.
pub fn recover(input: &Path, mut output: PendingFile) -> Result<Recovered, String> {
    let shown = input.display().to_string();
    let meta = std::fs::metadata(input).map_err(|e| format!("{shown}: cannot read: {e}"))?;
    if !meta.is_file() {
        return Err(format!("{shown}: is not a regular file"));
    }
    if meta.len() > MAX_RECOVER_BYTES {
        return Err(format!(
            "{shown}: {} bytes, larger than the {MAX_RECOVER_BYTES} bytes recover reads",
            meta.len()
        ));
    }
    let bytes = std::fs::read(input).map_err(|e| format!("{shown}: cannot read: {e}"))?;
    let out_shown = output.path().display().to_string();
    let werr = |e: mcap::McapError| format!("{out_shown}: cannot write: {e}");
    let file = output
        .file()
        .map_err(|e| format!("{out_shown}: cannot create: {e}"))?;
    let mut w = WriteOptions::new()
        .compression(Some(Compression::Zstd))
        .chunk_size(Some(super::CHUNK_SIZE_BYTES))
        .compression_threads(0)
        .profile("")
        .library(format!("dthsim {} recover", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(file))
        .map_err(werr)?;
    let reader = ChunkFlattener::new_with_options(&bytes, Options::IgnoreEndMagic.into())
        .map_err(|e| format!("{shown}: not an MCAP file: {e}"))?;
    let mut schemas: BTreeMap<u16, u16> = BTreeMap::new();
    let mut channels: BTreeMap<u16, (u16, String)> = BTreeMap::new();
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut last_ns = 0u64;
    let mut stopped = None;
    let mut status: Option<Metadata> = None;
    for rec in reader {
        match rec {
            Ok(Record::Schema { header, data }) => {
                if let std::collections::btree_map::Entry::Vacant(e) = schemas.entry(header.id) {
                    e.insert(
                        w.add_schema(&header.name, &header.encoding, &data)
                            .map_err(werr)?,
                    );
                }
            }
            Ok(Record::Channel(c)) => {
                if let std::collections::btree_map::Entry::Vacant(e) = channels.entry(c.id) {
                    let schema = schemas.get(&c.schema_id).copied().unwrap_or(0);
                    let id = w
                        .add_channel(schema, &c.topic, &c.message_encoding, &c.metadata)
                        .map_err(werr)?;
                    e.insert((id, c.topic.clone()));
                    counts.entry(c.topic.clone()).or_default();
                }
            }
            Ok(Record::Message { header, data }) => {
                let Some((id, topic)) = channels.get(&header.channel_id) else {
                    continue;
                };
                w.write_to_known_channel(
                    &MessageHeader {
                        channel_id: *id,
                        ..header
                    },
                    &data,
                )
                .map_err(werr)?;
                *counts.entry(topic.clone()).or_default() += 1;
                last_ns = last_ns.max(header.log_time);
            }
            Ok(Record::Metadata(m)) => {
                if m.name == "run_status" {
                    status = Some(m);
                } else {
                    w.write_metadata(&m).map_err(werr)?;
                }
            }
            Ok(Record::Attachment { header, data, .. }) => {
                w.attach(&Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data,
                })
                .map_err(werr)?;
            }
            Ok(Record::DataEnd(_)) => break,
            Ok(_) => {}
            Err(e) => {
                stopped = Some(e.to_string());
                break;
            }
        }
    }
    let mut m = BTreeMap::new();
    match (&status, &stopped) {
        // a finished file: its own status, and nothing lost
        (Some(s), None) => m = s.metadata.clone(),
        _ => {
            m.insert("status".to_string(), "recovered".to_string());
            m.insert("complete".to_string(), "false".to_string());
            m.insert("last_log_time_ns".to_string(), last_ns.to_string());
            m.insert(
                "reason".to_string(),
                stopped
                    .clone()
                    .unwrap_or_else(|| "no run_status record".to_string()),
            );
            for (topic, n) in &counts {
                m.insert(format!("count:{topic}"), n.to_string());
            }
        }
    }
    w.write_metadata(&Metadata {
        name: "run_status".to_string(),
        metadata: m,
    })
    .map_err(werr)?;
    w.finish().map_err(werr)?;
    let buffered = w.into_inner();
    buffered
        .into_inner()
        .map_err(|e| format!("{out_shown}: cannot write: {}", e.error()))?;
    output
        .commit("the recovered MCAP file")
        .map_err(|e| e.to_string())?;
    Ok(Recovered {
        counts,
        last_ns,
        stopped,
    })
}
