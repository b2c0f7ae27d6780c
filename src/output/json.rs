//! Channel catalogue, strict JSON schemas and a small allocation-free JSON writer.
//!
//! Implements no equation of the paper: it serialises the quantities of Eq. 1 (relative
//! displacement `u`, velocity `u_t`, stress `sigma = E u_x`), the bit force of Eq. 22 and the
//! energy balance. Schemas are strict so that Foxglove derives exact datatypes: the root is an
//! object, every property has exactly one type (`number` or `array` of `number`), every property
//! is required, no `null`, no `$ref`, no additional properties.
//!
//! Numbers are written with Rust's shortest round-trip formatting (`{:?}` of `f64`, the same
//! digits as `{}` but with an exponent for very large or small magnitudes, which keeps a value
//! at most 24 characters long). Non-finite values are rejected: JSON cannot hold them.

use std::fmt::Write as _;

use super::{FieldKind, FieldSpec, TopicEncoding, TopicSpec};

pub(crate) const TOPIC_PROBES: usize = 0;
pub(crate) const TOPIC_FIELD: usize = 1;
pub(crate) const TOPIC_FORCE: usize = 2;
pub(crate) const TOPIC_ENERGY: usize = 3;
pub(crate) const TOPIC_RIGID: usize = 4;
pub(crate) const TOPIC_SCENE: usize = 5;
pub(crate) const TOPIC_LOG: usize = 6;
pub(crate) const TOPIC_CONTACT: usize = 7;
pub(crate) const TOPIC_EXTREMA: usize = 8;
pub(crate) const TOPIC_ENVELOPE: usize = 9;
pub(crate) const TOPIC_COUNT: usize = 10;

/// Channels written only by some runs (`/contact`: runs with `bottom.kind = "contact"`); they
/// appear in the message counts once written.
pub(crate) const OPTIONAL_TOPICS: [usize; 3] = [TOPIC_CONTACT, TOPIC_EXTREMA, TOPIC_ENVELOPE];

const fn number(name: &'static str, description: &'static str) -> FieldSpec {
    FieldSpec {
        name,
        kind: FieldKind::Number,
        description,
    }
}

const fn array(name: &'static str, description: &'static str) -> FieldSpec {
    FieldSpec {
        name,
        kind: FieldKind::NumberArray,
        description,
    }
}

const fn proto(name: &'static str, description: &'static str) -> FieldSpec {
    FieldSpec {
        name,
        kind: FieldKind::Protobuf,
        description,
    }
}

const T_S: FieldSpec = number("t_s", "simulation time in seconds (equals the log time)");

/// The catalogue; the index of a topic is the `TOPIC_*` constant above.
pub(crate) static TOPICS: [TopicSpec; TOPIC_COUNT] = [
    TopicSpec {
        topic: "/probes",
        schema_name: "dthsim.Probes",
        encoding: TopicEncoding::Json,
        fields: &[
            T_S,
            array("depth_m", "probe depth below the top of the string, metres"),
            array(
                "u_rel_m",
                "displacement relative to the rigid-body motion, metres",
            ),
            array(
                "v_rel_m_s",
                "velocity relative to the rigid-body motion, metres per second",
            ),
            array("stress_pa", "axial stress, pascals, tension positive"),
        ],
    },
    TopicSpec {
        topic: "/field",
        schema_name: "dthsim.Field",
        encoding: TopicEncoding::Json,
        fields: &[
            T_S,
            array("depth_m", "node depth below the top of the string, metres"),
            array(
                "u_rel_m",
                "displacement relative to the rigid-body motion, metres",
            ),
            array(
                "v_rel_m_s",
                "velocity relative to the rigid-body motion, metres per second",
            ),
            array("stress_pa", "axial stress, pascals, tension positive"),
        ],
    },
    TopicSpec {
        topic: "/force",
        schema_name: "dthsim.Force",
        encoding: TopicEncoding::Json,
        fields: &[
            T_S,
            number(
                "bottom_force_n",
                "force on the bottom end of the string, newtons",
            ),
        ],
    },
    TopicSpec {
        topic: "/energy",
        schema_name: "dthsim.Energy",
        encoding: TopicEncoding::Json,
        fields: &[
            T_S,
            number(
                "kinetic_relative_j",
                "kinetic energy of the motion relative to the rigid body, joules",
            ),
            number(
                "kinetic_rigid_j",
                "kinetic energy of the rigid-body motion, joules",
            ),
            number("strain_j", "elastic strain energy, joules"),
            number("dissipated_j", "energy dissipated by damping, joules"),
            number("external_work_j", "work done by the bit force, joules"),
            number(
                "residual_j",
                "work minus stored and dissipated energy, joules",
            ),
        ],
    },
    TopicSpec {
        topic: "/rigid",
        schema_name: "dthsim.Rigid",
        encoding: TopicEncoding::Json,
        fields: &[
            T_S,
            number("displacement_m", "rigid-body displacement, metres"),
            number("velocity_m_s", "rigid-body velocity, metres per second"),
            number(
                "acceleration_m_s2",
                "rigid-body acceleration, metres per second squared",
            ),
        ],
    },
    TopicSpec {
        topic: "/scene",
        schema_name: "foxglove.SceneUpdate",
        encoding: TopicEncoding::Protobuf,
        fields: &[
            proto("deletions", "unused"),
            proto(
                "entities",
                "one entity `string`: the string coloured by stress, hammer, bit, labels",
            ),
        ],
    },
    TopicSpec {
        topic: "/log",
        schema_name: "foxglove.Log",
        encoding: TopicEncoding::Protobuf,
        fields: &[
            proto("timestamp", "simulation time"),
            proto("level", "INFO, WARNING or ERROR"),
            proto("message", "event text"),
            proto("name", "always `dthsim`"),
            proto("file", "empty"),
            proto("line", "0"),
        ],
    },
    TopicSpec {
        topic: "/contact",
        schema_name: "dthsim.Contact",
        encoding: TopicEncoding::Json,
        fields: &[
            T_S,
            number(
                "piston_bit_force_n",
                "piston-on-bit force F_a, newtons, compression positive",
            ),
            number(
                "rock_force_n",
                "rock-on-bit force F_b, newtons, compression positive",
            ),
            number(
                "force_on_string_n",
                "force on the string's bottom end along +x (down), newtons; the paper's F = F_b - F_a maps to its negative",
            ),
            number(
                "piston_displacement_m",
                "displacement of the piston's bottom face along +x, metres",
            ),
            number(
                "piston_velocity_m_s",
                "velocity of the piston's bottom face along +x, metres per second",
            ),
            number(
                "bit_displacement_m",
                "displacement of the bit's top face along +x, metres",
            ),
            number(
                "bit_velocity_m_s",
                "velocity of the bit's top face along +x, metres per second",
            ),
            number(
                "penetration_m",
                "bit bottom below the hole bottom of this blow, metres (negative: stand-off)",
            ),
            number("depth_drilled_m", "permanent depth drilled, metres"),
            number("blow", "index of the current blow, 1-based"),
            number(
                "energy_in_j",
                "total ledger: launches' kinetic energy plus other work on the string, joules",
            ),
            number(
                "energy_stored_j",
                "total ledger: kinetic, strain, spring and rock energy of string and train, joules",
            ),
            number(
                "energy_removed_j",
                "total ledger: energy removed by the return strokes, joules",
            ),
            number(
                "energy_dissipated_j",
                "total ledger: string damping, rock and contact losses, joules",
            ),
            number(
                "energy_residual_j",
                "total ledger: stored + removed + dissipated - in, joules",
            ),
        ],
    },
    TopicSpec {
        topic: "/extrema",
        schema_name: "dthsim.Extrema",
        encoding: TopicEncoding::Json,
        fields: &[
            number(
                "t_s",
                "end of the blow period (of the run, for the last partial period), seconds (equals the log time)",
            ),
            number("period_start_s", "start of the blow period, seconds"),
            number("period", "index of the blow period, 0-based"),
            array(
                "max_stress_pa",
                "largest axial stress per probe over every integration step of the period, pascals, tension positive",
            ),
            array(
                "min_stress_pa",
                "smallest axial stress per probe over every integration step of the period, pascals",
            ),
            array("t_max_s", "time of each maximum, seconds"),
            array("t_min_s", "time of each minimum, seconds"),
        ],
    },
    TopicSpec {
        topic: "/envelope",
        schema_name: "dthsim.Envelope",
        encoding: TopicEncoding::Json,
        fields: &[
            T_S,
            array(
                "depth_m",
                "node depth below the top of the string, metres: the field nodes (every_step = 0) or, over every step, every node (the field nodes where the formulation gives no more)",
            ),
            array(
                "max_tension_pa",
                "largest stress per node over the run's field snapshots (every_step = 0) or over every integration step (every_step = 1), pascals (<= 0: never in tension)",
            ),
            array("t_max_tension_s", "time of each max tension, seconds"),
            array(
                "max_compression_pa",
                "largest compression per node over the same states, pascals, as a positive number",
            ),
            array("t_max_compression_s", "time of each max compression, seconds"),
            number("snapshots", "number of field snapshots written during the run"),
            number(
                "every_step",
                "1: taken over every integration step (dthsim run --exact-envelope); 0: over the field snapshots only",
            ),
            number(
                "steps",
                "number of states the envelope is taken over (every step from t = 0, or the field snapshots)",
            ),
        ],
    },
];

/// Appends `s` as a JSON string literal (quotes and escapes included).
fn push_json_string(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

/// The strict JSON schema of a JSON topic.
pub(crate) fn json_schema(spec: &TopicSpec) -> String {
    let mut s = String::new();
    s.push_str("{\"title\":");
    push_json_string(&mut s, spec.schema_name);
    s.push_str(",\"description\":");
    push_json_string(&mut s, &format!("dthsim {} message, SI units", spec.topic));
    s.push_str(",\"type\":\"object\",\"properties\":{");
    for (i, f) in spec.fields.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        push_json_string(&mut s, f.name);
        s.push_str(":{");
        match f.kind {
            FieldKind::Number | FieldKind::Protobuf => s.push_str("\"type\":\"number\""),
            FieldKind::NumberArray => {
                s.push_str("\"type\":\"array\",\"items\":{\"type\":\"number\"}")
            }
        }
        s.push_str(",\"description\":");
        push_json_string(&mut s, f.description);
        s.push('}');
    }
    s.push_str("},\"required\":[");
    for (i, f) in spec.fields.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        push_json_string(&mut s, f.name);
    }
    s.push_str("],\"additionalProperties\":false}");
    s
}

/// A value that JSON cannot hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct NonFinite {
    pub field: &'static str,
    pub index: usize,
    pub value: f64,
}

/// Writes one JSON object at a time into a reused buffer.
#[derive(Default)]
pub(crate) struct JsonWriter {
    buf: String,
    empty: bool,
    ryu: ryu::Buffer,
}

impl std::fmt::Debug for JsonWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("JsonWriter")
            .field("buf", &self.buf)
            .field("empty", &self.empty)
            .finish_non_exhaustive()
    }
}

impl JsonWriter {
    pub fn with_capacity(bytes: usize) -> Self {
        Self {
            buf: String::with_capacity(bytes),
            empty: true,
            ryu: ryu::Buffer::new(),
        }
    }

    /// Starts a new object, discarding the previous one (the buffer keeps its capacity).
    pub fn begin(&mut self) {
        self.buf.clear();
        self.buf.push('{');
        self.empty = true;
    }

    fn key(&mut self, name: &str) {
        if !self.empty {
            self.buf.push(',');
        }
        self.empty = false;
        self.buf.push('"');
        self.buf.push_str(name);
        self.buf.push_str("\":");
    }

    fn push_f64(&mut self, field: &'static str, index: usize, value: f64) -> Result<(), NonFinite> {
        if !value.is_finite() {
            return Err(NonFinite {
                field,
                index,
                value,
            });
        }
        // Shortest round-trip digits (ryu, as serde_json), several times faster than
        // `{:?}` on the main job's 30 million numbers; the value parses back exactly.
        self.buf.push_str(self.ryu.format_finite(value));
        Ok(())
    }

    /// `"name":value`. Names are the catalogue's identifiers and need no escaping.
    pub fn number(&mut self, name: &'static str, value: f64) -> Result<(), NonFinite> {
        self.key(name);
        self.push_f64(name, 0, value)
    }

    /// `"name":[v0,v1,...]`.
    pub fn array(&mut self, name: &'static str, values: &[f64]) -> Result<(), NonFinite> {
        self.key(name);
        self.buf.push('[');
        for (i, &v) in values.iter().enumerate() {
            if i > 0 {
                self.buf.push(',');
            }
            self.push_f64(name, i, v)?;
        }
        self.buf.push(']');
        Ok(())
    }

    /// Closes the object and returns its bytes.
    pub fn end(&mut self) -> &[u8] {
        self.buf.push('}');
        self.buf.as_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writer_formats_numbers_and_arrays() {
        let mut w = JsonWriter::with_capacity(64);
        w.begin();
        w.number("a", 1.0).ok();
        w.array("b", &[1e-7, -2.5, 1e20]).ok();
        assert_eq!(w.end(), br#"{"a":1.0,"b":[1e-7,-2.5,1e20]}"#);
    }

    #[test]
    fn numbers_parse_back_exactly() {
        let mut w = JsonWriter::with_capacity(64);
        let mut x = 0.1234567890123f64;
        for k in 0..2000 {
            x = (x * 3.7 + 0.3).fract() * 10f64.powi((k % 40) - 20);
            for v in [x, -x, x.next_up(), f64::MIN_POSITIVE, f64::MAX] {
                w.begin();
                w.number("v", v).unwrap();
                let text = std::str::from_utf8(w.end()).unwrap().to_string();
                let back: serde_json::Value = serde_json::from_str(&text).unwrap();
                assert_eq!(back["v"].as_f64().unwrap().to_bits(), v.to_bits(), "{text}");
            }
        }
    }

    #[test]
    fn writer_rejects_non_finite() {
        let mut w = JsonWriter::with_capacity(64);
        w.begin();
        let err = w.array("b", &[0.0, f64::NAN]);
        assert!(matches!(
            err,
            Err(NonFinite {
                field: "b",
                index: 1,
                ..
            })
        ));
        assert!(w.number("c", f64::INFINITY).is_err());
    }

    #[test]
    fn json_strings_are_escaped() {
        let mut s = String::new();
        push_json_string(&mut s, "a\"b\\c\n\u{1}");
        assert_eq!(s, r#""a\"b\\c\n\u0001""#);
    }

    #[test]
    fn topic_constants_match_catalogue() {
        assert_eq!(TOPICS[TOPIC_PROBES].topic, "/probes");
        assert_eq!(TOPICS[TOPIC_FIELD].topic, "/field");
        assert_eq!(TOPICS[TOPIC_FORCE].topic, "/force");
        assert_eq!(TOPICS[TOPIC_ENERGY].topic, "/energy");
        assert_eq!(TOPICS[TOPIC_RIGID].topic, "/rigid");
        assert_eq!(TOPICS[TOPIC_SCENE].topic, "/scene");
        assert_eq!(TOPICS[TOPIC_LOG].topic, "/log");
    }
}
