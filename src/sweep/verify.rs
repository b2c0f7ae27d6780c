//! Checks of part files against their spec before `dthsim merge` joins them (project issue 15
//! item 8, issue 20): a part must be a regular file of bounded size, hold exactly the cases of
//! its shard `K/N` (the slice of [`super::Shard::range`]) in order under the spec's header, and
//! every row must carry the case's own parameters, recomputed from the spec and the case index
//! (analytic and FE maps: `length_m = lengths[case % L]`, `f0_hz = frequencies[case / L]`,
//! `depth_m = depth_fraction * length_m`, bit for bit; time-domain sweeps: the swept values and
//! the derived scenario's length, `1 / period` and probe depth), with every result finite and
//! the amplitudes non-negative. The first mismatch is refused naming the file, its line and the
//! case.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use super::cases::{case_overrides, columns, override_texts, Shard};
use super::spec::{Method, SweepSpec};
use super::time_domain::derived_scenario;
use super::SweepError;

/// Bytes allowed per numeric field of a row: Rust's shortest round-trip form of an `f64` is at
/// most 24 characters (`-2.2250738585072014e-308`), a `usize` at most 20; plus the comma.
pub const FIELD_BYTES: u64 = 32;

/// Bytes allowed for the first line and the header beyond the spec's own name and keys.
pub const PREAMBLE_BYTES: u64 = 4096;

/// Upper bound on the bytes of one row of this spec's CSV.
pub fn row_bytes(spec: &SweepSpec) -> u64 {
    let header = columns(spec);
    match &spec.method {
        Method::TimeDomain { parameters, .. } => {
            let values: u64 = parameters
                .iter()
                .map(|p| {
                    p.values
                        .iter()
                        .map(|v| v.to_string().len() as u64 + 1)
                        .max()
                        .unwrap_or(1)
                })
                .sum();
            values + (header.len() - parameters.len()) as u64 * FIELD_BYTES
        }
        _ => header.len() as u64 * FIELD_BYTES,
    }
}

/// Largest size in bytes of a part (or whole) file of this spec holding `cases` rows: the first
/// line and header (name and keys plus [`PREAMBLE_BYTES`]) and `cases` rows of at most
/// [`row_bytes`] each.
pub fn file_limit(spec: &SweepSpec, cases: usize) -> u64 {
    let header: u64 = columns(spec).iter().map(|c| c.len() as u64 + 1).sum();
    PREAMBLE_BYTES + spec.name.len() as u64 + header + cases as u64 * row_bytes(spec)
}

/// Reads a part file of `spec`: refuses anything but a regular file (e.g. `/dev/zero`, a FIFO),
/// reads its first line (bounded) to learn its shard, and refuses a file larger than
/// [`file_limit`] for that shard's case count before reading the rest.
pub fn read_part(spec: &SweepSpec, path: &Path) -> Result<String, SweepError> {
    let bad = |message: String| SweepError::Part {
        file: path.to_path_buf(),
        message,
    };
    let meta = std::fs::metadata(path).map_err(|e| SweepError::io("cannot read", path, e))?;
    if !meta.is_file() {
        return Err(bad(
            "is not a regular file (a device, FIFO or folder); give a part file written by dthsim sweep --shard".into(),
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| SweepError::io("cannot read", path, e))?;
    let first_limit = PREAMBLE_BYTES + spec.name.len() as u64;
    let mut reader = BufReader::new(file);
    let mut first = String::new();
    (&mut reader)
        .take(first_limit)
        .read_line(&mut first)
        .map_err(|e| SweepError::io("cannot read", path, e))?;
    if !first.ends_with('\n') {
        return Err(bad(format!(
            "no complete first line within {first_limit} bytes: not a dthsim sweep part file"
        )));
    }
    let total = spec.case_count();
    let cases = match super::table::shard_of_first_line(&first) {
        Some((k, n)) if k >= 1 && k <= n => Shard { index: k, count: n }.range(total).len(),
        _ => total,
    };
    let limit = file_limit(spec, cases);
    if meta.len() > limit {
        return Err(bad(format!(
            "is {} bytes; a part of this spec with {cases} cases holds at most {limit} bytes ({} per row)",
            meta.len(),
            row_bytes(spec)
        )));
    }
    let mut text = first;
    (&mut reader)
        .take(limit + 1 - text.len() as u64)
        .read_to_string(&mut text)
        .map_err(|e| SweepError::io("cannot read", path, e))?;
    if text.len() as u64 > limit {
        return Err(bad(format!(
            "grew beyond {limit} bytes while being read (a part of this spec with {cases} cases holds at most that)"
        )));
    }
    Ok(text)
}

fn exact(name: &str, field: &str, expected: f64) -> Result<(), String> {
    match field.parse::<f64>() {
        Ok(v) if v == expected => Ok(()),
        _ => Err(format!(
            "`{name}` = {field} does not match the spec, which gives {expected} for this case"
        )),
    }
}

fn finite(name: &str, field: &str, non_negative: bool) -> Result<f64, String> {
    match field.parse::<f64>() {
        Ok(v) if v.is_finite() && (!non_negative || v >= 0.0) => Ok(v),
        Ok(v) if v.is_finite() => Err(format!("`{name}` = {field} is negative (an amplitude)")),
        _ => Err(format!("`{name}` = {field} is not a finite number")),
    }
}

fn count(name: &str, field: &str) -> Result<(), String> {
    match field.parse::<u64>() {
        Ok(v) if v >= 1 => Ok(()),
        _ => Err(format!("`{name}` = {field} is not an integer >= 1")),
    }
}

/// Checks one row (`fields` after the case index) of case `case` against the spec; the error
/// text names the column and the values.
pub fn check_row(spec: &SweepSpec, case: usize, fields: &[&str]) -> Result<(), String> {
    let header = columns(spec);
    if fields.len() + 1 != header.len() {
        return Err(format!(
            "{} fields, the spec's header has {}",
            fields.len() + 1,
            header.len()
        ));
    }
    let names = &header[1..];
    match &spec.method {
        Method::Analytic {
            settings,
            lengths_m,
            frequencies_hz,
        }
        | Method::FeFrequency {
            settings,
            lengths_m,
            frequencies_hz,
        } => {
            let nl = lengths_m.len();
            let l = lengths_m[case % nl];
            exact(&names[0], fields[0], l)?;
            exact(&names[1], fields[1], frequencies_hz[case / nl])?;
            exact(&names[2], fields[2], settings.depth_fraction * l)?;
            for k in 3..9 {
                let v = finite(&names[k], fields[k], true)?;
                if names[k] == "string_ptp_depth_m" && v > l {
                    return Err(format!(
                        "`{}` = {} is deeper than the string ({l} m)",
                        names[k], fields[k]
                    ));
                }
            }
            let mut k = 9;
            if let Method::FeFrequency { .. } = spec.method {
                count(&names[9], fields[9])?;
                k = 10;
            }
            finite(&names[k], fields[k], true)?;
            match spec.scenario.blow_energy_j {
                Some(_) => {
                    finite(&names[k + 1], fields[k + 1], true)?;
                }
                None if fields[k + 1].is_empty() => {}
                None => {
                    return Err(format!(
                        "`{}` = {} but the scenario declares no blow energy (expected empty)",
                        names[k + 1],
                        fields[k + 1]
                    ))
                }
            }
            Ok(())
        }
        Method::TimeDomain {
            parameters,
            depth_fraction,
            ..
        } => {
            let overrides = case_overrides(parameters, case);
            let texts = override_texts(&overrides);
            let np = texts.len();
            for (k, t) in texts.iter().enumerate() {
                if fields[k] != t {
                    return Err(format!(
                        "`{}` = {} does not match the spec, which gives {t} for this case",
                        names[k], fields[k]
                    ));
                }
            }
            let s = derived_scenario(&spec.scenario, &overrides).map_err(|e| e.to_string())?;
            let l = s.string.length_m();
            let period = s
                .excitation
                .period_s()
                .ok_or("the case's scenario has no periodic excitation")?;
            exact(&names[np], fields[np], l)?;
            exact(&names[np + 1], fields[np + 1], 1.0 / period)?;
            exact(&names[np + 2], fields[np + 2], depth_fraction * l)?;
            for k in np + 3..np + 6 {
                finite(&names[k], fields[k], true)?;
            }
            count(&names[np + 6], fields[np + 6])?;
            let dt = finite(&names[np + 7], fields[np + 7], true)?;
            if dt <= 0.0 {
                return Err(format!(
                    "`{}` = {} is not > 0",
                    names[np + 7],
                    fields[np + 7]
                ));
            }
            count(&names[np + 8], fields[np + 8])?;
            finite(&names[np + 9], fields[np + 9], false)?;
            match (s.blow_energy_j, fields[np + 10]) {
                (None, "") => Ok(()),
                (Some(_), f) => finite(&names[np + 10], f, true).map(|_| ()),
                (None, f) => Err(format!(
                    "`{}` = {f} but the scenario declares no blow energy (expected empty)",
                    names[np + 10]
                )),
            }
        }
    }
}
