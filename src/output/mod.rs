//! Output observers: MCAP streaming for Foxglove.
//!
//! The sink records what the time-domain solver computes for Eq. 1 of the paper,
//! `rho S u_tt + c u_t - E S u_xx = f(x,t)`, at the output cadence: the displacement `u` and
//! velocity `v = u_t` *relative* to the rigid-body motion (paper §2, "bulk motion is ignored"),
//! the axial stress `sigma = E u_x` (Eq. 24-25 give its steady form), the bit force `F(t)` of
//! Eq. 22 and the energy balance. Nothing here computes physics; it only encodes it.
//!
//! Sign conventions are the solver's: `x` (depth) runs from the top of the string (0) to the bit
//! (`l`), tension is positive stress, and forces are in newtons along `+x`.
//!
//! With `dthsim run --live` ([`LiveServer`], feature `live`) every message written to the file
//! is also sent, same topic, schema, bytes and log time, to a Foxglove WebSocket server.
//!
//! # File layout
//!
//! One MCAP file per run, written as the run goes (zstd chunks of [`CHUNK_SIZE_BYTES`], so memory
//! stays bounded whatever the duration). Log time = publish time = simulation time in
//! nanoseconds, never decreasing across the whole file. Channels (see [`topics`]):
//!
//! | topic | encoding | content |
//! |---|---|---|
//! | `/probes` | JSON | arrays indexed like `Layout::probe_names`: `depth_m[]`, `u_rel_m[]`, `v_rel_m_s[]`, `stress_pa[]` |
//! | `/field` | JSON | `depth_m[]`, `u_rel_m[]`, `v_rel_m_s[]`, `stress_pa[]` at every node (Plot: x axis "path (current)" = `/field.depth_m`) |
//! | `/force` | JSON | `bottom_force_n` |
//! | `/energy` | JSON | the six terms of [`EnergySample`] |
//! | `/rigid` | JSON | rigid-body displacement, velocity, acceleration |
//! | `/scene` | protobuf `foxglove.SceneUpdate` | the string drawn vertically, coloured by stress, hammer and bit below it |
//! | `/log` | protobuf `foxglove.Log` | events: blows, contact changes, warnings |
//! | `/contact` | JSON | the piston-bit-rock model ([`ContactSample`]); only runs with `bottom.kind = "contact"` write it, and it enters the message counts once written |
//! | `/extrema` | JSON | per blow period: `max_stress_pa[]`, `min_stress_pa[]`, `t_max_s[]`, `t_min_s[]` per probe, over every integration step ([`ExtremaSample`]) |
//! | `/envelope` | JSON | at the end: max tension and max compression (with times) per field node over the field snapshots, or per node over every step (`--exact-envelope`) ([`EnvelopeSample`]) |
//!
//! Probe values are arrays rather than per-name properties so that the layout in
//! `tools/foxglove/` works for any scenario (`/probes.stress_pa[0]` is the first probe); the
//! probe names are in the channel metadata and in the `layout` metadata record.
//!
//! Metadata records: `scenario` (name, path, full TOML), `dthsim` (version), `discretisation`,
//! `layout`, and at the end `run_status` (complete / interrupted / failed, message counts) and
//! `run_statistics` (the driver's figures; the only record that may hold wall-clock times).
//! The scenario file is attached as `scenario.toml`.

pub mod csv;
mod json;
#[cfg(feature = "live")]
mod live;
#[cfg(feature = "live")]
pub use live::LiveServer;
mod mcap_sink;
pub mod recover;
pub mod safe;
mod scene;
pub mod xt;

use std::collections::BTreeMap;

pub use mcap_sink::{EnvelopeSample, ExtremaSample, McapSink, CHUNK_SIZE_BYTES, CHUNK_SPAN_NS};

/// `error: cause: cause ...` on one line (the mcap crate's I/O errors hide the OS reason in
/// their source).
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut next = e.source();
    while let Some(cause) = next {
        text.push_str(": ");
        text.push_str(&cause.to_string());
        next = cause.source();
    }
    text
}

/// Errors of the output layer. Every message is one line and names the output file.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The output file could not be created (missing or unwritable directory, ...).
    #[error("cannot create MCAP output file {path}: {source}")]
    Create {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// Writing an MCAP record failed (disk full, I/O error, ...).
    #[error("writing MCAP output file {path} failed while {during}: {}", error_chain(.source))]
    Write {
        path: String,
        during: &'static str,
        #[source]
        source: mcap::McapError,
    },
    /// Flushing the buffered file to disk failed.
    #[error("flushing MCAP output file {path} failed: {source}")]
    Flush {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// A simulation time that is not finite, or outside `0 ..= u32::MAX` seconds (the range of
    /// a `foxglove.Timestamp`).
    #[error("MCAP output file {path}: time {t_s} s on topic {topic} is not a finite number in [0, 4294967295] s")]
    InvalidTime {
        path: String,
        topic: &'static str,
        t_s: f64,
    },
    /// A time earlier than a message already written (log time must never decrease).
    #[error("MCAP output file {path}: time {t_ns} ns on topic {topic} is earlier than the last written time {last_ns} ns")]
    TimeDecreased {
        path: String,
        topic: &'static str,
        t_ns: u64,
        last_ns: u64,
    },
    /// NaN or infinity in a value to record (JSON cannot hold it).
    #[error("MCAP output file {path}: {topic}.{field}[{index}] = {value} is not finite")]
    NonFinite {
        path: String,
        topic: &'static str,
        field: &'static str,
        index: usize,
        value: f64,
    },
    /// A sample slice whose length differs from the layout.
    #[error(
        "MCAP output file {path}: {topic}.{field} has {got} values, the layout has {expected}"
    )]
    LengthMismatch {
        path: String,
        topic: &'static str,
        field: &'static str,
        expected: usize,
        got: usize,
    },
    /// A layout that cannot be recorded (inconsistent lengths, non-finite depths, ...).
    #[error("MCAP output file {path}: invalid layout: {what}")]
    InvalidLayout { path: String, what: String },
    /// The live server could not start (address in use, bad host, ...).
    #[error("live server on {address}: {reason}")]
    Live { address: String, reason: String },
    /// A CSV table (`run --csv`) could not be created or written.
    #[error("CSV output file {path}: {source}")]
    Csv {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// Encoding a protobuf message failed (should not happen with an in-memory buffer).
    #[error("MCAP output file {path}: encoding a {topic} message failed: {reason}")]
    Encode {
        path: String,
        topic: &'static str,
        reason: String,
    },
}

/// What the run is: recorded as metadata, the scenario file also as an attachment.
#[derive(Debug, Clone, PartialEq)]
pub struct RunInfo {
    pub scenario_name: String,
    /// The scenario path as given by the user.
    pub scenario_path: String,
    /// Full text of the scenario file.
    pub scenario_toml: String,
    pub dthsim_version: String,
    /// Key/value pairs, e.g. `("elements", "1280")`, `("dt_s", "1e-5")`.
    pub discretisation: Vec<(String, String)>,
}

/// Where values are sampled; fixed for the run.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Length of the string in metres.
    pub string_length_m: f64,
    /// Depths of the field samples (nodes) in metres, top = 0, non-decreasing.
    pub node_depth_m: Vec<f64>,
    /// Depths of the probes in metres.
    pub probe_depth_m: Vec<f64>,
    /// One name per probe, same order as `probe_depth_m`.
    pub probe_names: Vec<String>,
}

/// Values at the probes, one per probe in `Layout` order.
#[derive(Debug, Clone, Copy)]
pub struct ProbeSample<'a> {
    /// Displacement relative to the rigid-body motion, metres.
    pub u_rel_m: &'a [f64],
    /// Velocity relative to the rigid-body motion, m/s.
    pub v_rel_m_s: &'a [f64],
    /// Axial stress, pascals (tension positive).
    pub stress_pa: &'a [f64],
}

/// Values at every node, one per node in `Layout` order.
#[derive(Debug, Clone, Copy)]
pub struct FieldSample<'a> {
    /// Displacement relative to the rigid-body motion, metres.
    pub u_rel_m: &'a [f64],
    /// Velocity relative to the rigid-body motion, m/s.
    pub v_rel_m_s: &'a [f64],
    /// Axial stress, pascals (tension positive).
    pub stress_pa: &'a [f64],
}

/// Energy balance terms, joules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergySample {
    pub kinetic_relative_j: f64,
    pub kinetic_rigid_j: f64,
    pub strain_j: f64,
    pub dissipated_j: f64,
    pub external_work_j: f64,
    /// Work minus stored and dissipated energy; zero for an exact integration.
    pub residual_j: f64,
}

/// Rigid-body motion of the string (the `i = 0` mode of §2 of the physics notes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidSample {
    pub displacement_m: f64,
    pub velocity_m_s: f64,
    pub acceleration_m_s2: f64,
}

/// The piston-bit-rock model's state (`/contact`), SI units, forces in newtons.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactSample {
    /// Piston-on-bit force `F_a`, compression positive.
    pub piston_bit_force_n: f64,
    /// Rock-on-bit force `F_b`, compression positive.
    pub rock_force_n: f64,
    /// Force on the string's bottom end along +x.
    pub force_on_string_n: f64,
    pub piston_displacement_m: f64,
    pub piston_velocity_m_s: f64,
    pub bit_displacement_m: f64,
    pub bit_velocity_m_s: f64,
    pub penetration_m: f64,
    pub depth_drilled_m: f64,
    /// Index of the current blow, 1-based.
    pub blow: f64,
    /// Total ledger (`crate::contact::TotalLedger`): energy in, J.
    pub energy_in_j: f64,
    /// Total ledger: stored, J.
    pub energy_stored_j: f64,
    /// Total ledger: removed by the return strokes, J.
    pub energy_removed_j: f64,
    /// Total ledger: dissipated, J.
    pub energy_dissipated_j: f64,
    /// Total ledger: residual, J.
    pub energy_residual_j: f64,
}

/// Severity of a `/log` event (maps onto `foxglove.Log.Level`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogLevel {
    Info,
    Warning,
    Error,
}

/// How the run ended; recorded in the `run_status` metadata record.
#[derive(Debug, Clone, PartialEq)]
pub enum RunStatus {
    Complete,
    /// Stopped by the user (signal); the file holds what was computed up to `at_time_s`.
    Interrupted {
        at_time_s: f64,
    },
    /// Stopped by an error at `at_time_s`.
    Failed {
        at_time_s: f64,
        reason: String,
    },
}

/// Messages written per topic.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ChannelCounts(pub BTreeMap<String, u64>);

/// Kind of a JSON property.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    /// A JSON number.
    Number,
    /// A JSON array of numbers.
    NumberArray,
    /// A field of a protobuf message; its type is given by the message's descriptor.
    Protobuf,
}

/// One property of a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldSpec {
    pub name: &'static str,
    pub kind: FieldKind,
    /// Meaning and unit.
    pub description: &'static str,
}

/// Encoding of a channel's messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TopicEncoding {
    /// JSON messages with a strict JSON schema built from `fields`.
    Json,
    /// Protobuf messages of a foxglove well-known type; `fields` lists its top-level fields.
    Protobuf,
}

/// A channel the sink writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicSpec {
    pub topic: &'static str,
    pub schema_name: &'static str,
    pub encoding: TopicEncoding,
    pub fields: &'static [FieldSpec],
}

/// Every channel the sink writes, in channel-id order, with the fields of its messages.
pub fn topics() -> &'static [TopicSpec] {
    &json::TOPICS
}
