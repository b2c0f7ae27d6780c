//! `dthsim export FILE.mcap --topic T --csv OUT.csv`: one JSON channel of a dthsim MCAP file as
//! CSV, for spreadsheets and pandas without an MCAP reader.
//!
//! One row per message, in log-time order. Scalar fields are one column each; array fields one
//! column per element, named `field[i]` (for `/probes` and `/field` the element's depth is in
//! the `depth_m[i]` columns). Field names carry their units (`stress_pa`, `t_s`), so the header
//! is the units row. Numbers are printed in Rust's shortest round-trip form: reading the CSV back
//! gives the file's values exactly.

use std::io::Write;
use std::path::Path;

use super::CommandError;

/// Largest MCAP file `export` reads into memory, bytes (4 GiB).
pub const MAX_EXPORT_BYTES: u64 = 4 << 30;

fn usage(flag: &str, value: impl std::fmt::Display, allowed: &str) -> CommandError {
    CommandError::Usage {
        flag: flag.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

/// Columns of one message: `(name, value)` with arrays flattened to `name[i]`.
fn columns(v: &serde_json::Value) -> Option<Vec<(String, f64)>> {
    let o = v.as_object()?;
    let mut out = Vec::new();
    for (k, x) in o {
        match x {
            serde_json::Value::Number(n) => out.push((k.clone(), n.as_f64()?)),
            serde_json::Value::Array(a) => {
                for (i, y) in a.iter().enumerate() {
                    out.push((format!("{k}[{i}]"), y.as_f64()?));
                }
            }
            // strings and booleans (e.g. a blow's phase name) are not columns
            _ => {}
        }
    }
    Some(out)
}

/// Reads `input`, writes the channel `topic` as CSV to `out`; returns the rows written.
pub fn export_csv(input: &Path, topic: &str, out: &mut dyn Write) -> Result<u64, CommandError> {
    let bad = |what: String| usage("FILE", input.display(), &what);
    let meta =
        std::fs::metadata(input).map_err(|e| bad(format!("must be a readable file ({e})")))?;
    if !meta.is_file() {
        return Err(bad("must be a regular file".into()));
    }
    if meta.len() > MAX_EXPORT_BYTES {
        return Err(bad(format!(
            "{} bytes: at most {MAX_EXPORT_BYTES} bytes are read",
            meta.len()
        )));
    }
    let buf = std::fs::read(input).map_err(|e| bad(format!("must be a readable file ({e})")))?;
    let summary = mcap::Summary::read(&buf)
        .map_err(|e| {
            bad(format!(
                "must be an MCAP file with a summary ({e}); a crashed run's file: `dthsim recover`"
            ))
        })?
        .ok_or_else(|| bad("must be an MCAP file with a summary section".into()))?;
    let json_topics: Vec<&str> = summary
        .channels
        .values()
        .filter(|c| c.message_encoding == "json")
        .map(|c| c.topic.as_str())
        .collect();
    let channel = summary
        .channels
        .values()
        .find(|c| c.topic == topic)
        .ok_or_else(|| {
            usage(
                "--topic",
                topic,
                &format!(
                    "one of the file's JSON channels: {}",
                    json_topics.join(", ")
                ),
            )
        })?;
    if channel.message_encoding != "json" {
        return Err(usage(
            "--topic",
            topic,
            &format!(
                "a JSON channel ({} is {}); one of: {}",
                topic,
                channel.message_encoding,
                json_topics.join(", ")
            ),
        ));
    }
    let io = |e: std::io::Error| CommandError::Io(format!("CSV output: {e}"));
    let mut header: Option<Vec<String>> = None;
    let mut rows = 0u64;
    let mut line = String::new();
    for m in mcap::MessageStream::new(&buf).map_err(|e| bad(e.to_string()))? {
        let m = m.map_err(|e| bad(format!("damaged MCAP file ({e})")))?;
        if m.channel.topic != topic {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&m.data)
            .map_err(|e| bad(format!("{topic} message {rows} is not JSON ({e})")))?;
        let cols = columns(&v)
            .ok_or_else(|| bad(format!("{topic} message {rows} has a non-numeric array")))?;
        match &header {
            None => {
                let h: Vec<String> = cols.iter().map(|(k, _)| k.clone()).collect();
                writeln!(out, "{}", h.join(",")).map_err(io)?;
                header = Some(h);
            }
            Some(h) => {
                if h.len() != cols.len() || h.iter().zip(&cols).any(|(a, (b, _))| a != b) {
                    return Err(bad(format!(
                        "{topic} message {rows} has other fields than the first message"
                    )));
                }
            }
        }
        line.clear();
        for (i, (_, x)) in cols.iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            line.push_str(&format!("{x:?}"));
        }
        writeln!(out, "{line}").map_err(io)?;
        rows += 1;
    }
    out.flush().map_err(io)?;
    Ok(rows)
}

/// `dthsim export`: claims `csv` (never the input, never through a link unless
/// `follow_symlinks`), writes the channel `topic` of `file` into it and prints the row count.
pub fn export(
    file: &Path,
    topic: &str,
    csv: &Path,
    follow_symlinks: bool,
    print: super::Print,
) -> Result<(), CommandError> {
    let mut claimed = vec![crate::output::safe::Claimed::new("the input file", file)];
    let mut pending = super::outputs::claim_output("--csv", csv, &mut claimed, follow_symlinks)?;
    let rows = {
        let f = pending
            .file()
            .map_err(|e| CommandError::Io(format!("{}: {e}", csv.display())))?;
        let mut w = std::io::BufWriter::new(f);
        export_csv(file, topic, &mut w)?
    };
    pending.commit("CSV")?;
    print(&format!(
        "{topic}: {rows} rows written to {}\n",
        csv.display()
    ));
    Ok(())
}
