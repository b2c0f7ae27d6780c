//! `dthsim envelope FILE.mcap [-o out/envelope.svg]`: the stress envelope along the string
//! (max tension and max compression per field node over the run, the `/envelope` message of a
//! `dthsim run` file) as an SVG plot against depth. Implements no equation: it plots what the
//! solver recorded (`sigma = E u_x`, `docs/physics.md` §6). By default the envelope is taken
//! over the run's field snapshots (`[output] field_rate_hz`) at the field nodes; with
//! `dthsim run --exact-envelope` over every integration step at every node (`every_step = 1`
//! in the message); title and summary line say which. The probes' per-blow extrema over
//! every step are in `/extrema`.

use std::path::Path;

use super::outputs::claim_output;
use super::CommandError;
use crate::validation::plot::{line_plot, Curve};

/// Largest MCAP file read, bytes.
const MAX_FILE_BYTES: u64 = 4 << 30;

/// The envelope read from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope {
    /// Field node depths, m.
    pub depth_m: Vec<f64>,
    /// Max tension per node, Pa.
    pub max_tension_pa: Vec<f64>,
    /// Max compression per node (positive), Pa.
    pub max_compression_pa: Vec<f64>,
    /// Field snapshots of the run.
    pub snapshots: f64,
    /// Taken over every integration step (else over the field snapshots).
    pub every_step: bool,
    /// States it is taken over.
    pub steps: f64,
}

impl Envelope {
    /// What the envelope is taken over, for titles and summaries.
    pub fn over(&self) -> String {
        if self.every_step {
            format!("over every step, {} states", self.steps)
        } else {
            format!("over {} field snapshots", self.snapshots)
        }
    }
}

fn array(v: &serde_json::Value, key: &str, p: &str) -> Result<Vec<f64>, String> {
    v.get(key)
        .and_then(|a| a.as_array())
        .map(|a| a.iter().filter_map(|x| x.as_f64()).collect())
        .ok_or_else(|| format!("{p}: /envelope message without the array {key}"))
}

/// Reads the `/envelope` message of `path`.
pub fn read_envelope(path: &Path) -> Result<Envelope, String> {
    let p = path.display().to_string();
    let size = std::fs::metadata(path)
        .map_err(|e| format!("{p}: cannot read: {e}"))?
        .len();
    if size > MAX_FILE_BYTES {
        return Err(format!(
            "{p}: {size} bytes, at most {MAX_FILE_BYTES} are read for an envelope"
        ));
    }
    let buf = std::fs::read(path).map_err(|e| format!("{p}: cannot read: {e}"))?;
    let stream =
        mcap::MessageStream::new(&buf).map_err(|e| format!("{p}: not an MCAP file: {e}"))?;
    for (k, m) in stream.enumerate() {
        let m = m.map_err(|e| format!("{p}: bad MCAP record after {k} messages: {e}"))?;
        if m.channel.topic != "/envelope" {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&m.data)
            .map_err(|e| format!("{p}: /envelope message is not JSON: {e}"))?;
        let snapshots = v.get("snapshots").and_then(|x| x.as_f64()).unwrap_or(0.0);
        let e = Envelope {
            depth_m: array(&v, "depth_m", &p)?,
            max_tension_pa: array(&v, "max_tension_pa", &p)?,
            max_compression_pa: array(&v, "max_compression_pa", &p)?,
            snapshots,
            // files written before the every-step envelope have neither key: snapshots
            every_step: v.get("every_step").and_then(|x| x.as_f64()) == Some(1.0),
            steps: v.get("steps").and_then(|x| x.as_f64()).unwrap_or(snapshots),
        };
        let n = e.depth_m.len();
        if n == 0 || e.max_tension_pa.len() != n || e.max_compression_pa.len() != n {
            return Err(format!(
                "{p}: /envelope arrays have {n}, {} and {} values: they must be equal and non-empty",
                e.max_tension_pa.len(),
                e.max_compression_pa.len()
            ));
        }
        return Ok(e);
    }
    Err(format!(
        "{p}: no /envelope message (files of `dthsim run` with field snapshots have one; an interrupted or failed run has none)"
    ))
}

/// Plots the envelope of `file` to `output`; returns the summary line.
pub fn envelope_command(
    file: &Path,
    output: &Path,
    follow_symlinks: bool,
) -> Result<String, CommandError> {
    let env = read_envelope(file).map_err(CommandError::Io)?;
    let mut claimed = Vec::new();
    let pending = claim_output("--output", output, &mut claimed, follow_symlinks)?;
    let mpa = |v: &[f64]| -> Vec<(f64, f64)> {
        env.depth_m
            .iter()
            .zip(v)
            .map(|(&x, &s)| (x, s.max(0.0) * 1e-6))
            .collect()
    };
    let curves = [
        Curve {
            label: "max tension",
            points: mpa(&env.max_tension_pa),
            colour: 0,
            dashed: false,
        },
        Curve {
            label: "max compression",
            points: mpa(&env.max_compression_pa),
            colour: 1,
            dashed: false,
        },
    ];
    let title = format!(
        "Stress envelope along the string, {} ({})",
        file.display(),
        env.over()
    );
    line_plot(
        pending.write_path(),
        &title,
        "depth below the top, m",
        "stress, MPa",
        &curves,
        false,
    )
    .map_err(CommandError::Io)?;
    pending.commit("envelope plot")?;
    let at_max = |v: &[f64]| {
        let (i, s) =
            v.iter().enumerate().fold(
                (0, f64::NEG_INFINITY),
                |b, (i, &s)| if s > b.1 { (i, s) } else { b },
            );
        (s, env.depth_m[i])
    };
    let (t, xt) = at_max(&env.max_tension_pa);
    let (c, xc) = at_max(&env.max_compression_pa);
    Ok(format!(
        "envelope written to {} ({} nodes, {}): max tension {:.3} MPa at {:.3} m, max compression {:.3} MPa at {:.3} m",
        output.display(),
        env.depth_m.len(),
        env.over(),
        t * 1e-6,
        xt,
        c * 1e-6,
        xc
    ))
}
