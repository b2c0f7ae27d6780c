//! Limits on what a scenario may ask for (issue 15, items 2, 5 and 7): magnitudes of physical
//! values and the sizes derived from them, checked before anything is allocated or looped.
//!
//! Implements no equation of the paper. Every SI value of a scenario that must be > 0 lies in
//! `[MIN_MAGNITUDE, MAX_MAGNITUDE]`; values that may be zero or negative are 0 or have a
//! magnitude in that window. The window holds every physical value of the problem by many
//! orders of magnitude (a 1 um length, a 1e15 N/m contact stiffness, a 1e-12 s step) and keeps
//! subnormal numbers (`1e-320`), which make divisions overflow and loops not end, out.
//!
//! [`one_line`] keeps a value taken from any input file on its error message's one line.

/// Smallest magnitude of a non-zero scenario value (SI units).
pub const MIN_MAGNITUDE: f64 = 1e-30;
/// Largest magnitude of a scenario value (SI units).
pub const MAX_MAGNITUDE: f64 = 1e30;

/// `None` when `v` is 0 or its magnitude is in `[MIN_MAGNITUDE, MAX_MAGNITUDE]`, else what is
/// wrong (for an error message after "must be a finite number ...").
pub fn magnitude_problem(v: f64) -> Option<String> {
    let a = v.abs();
    if v == 0.0 || (MIN_MAGNITUDE..=MAX_MAGNITUDE).contains(&a) {
        None
    } else {
        Some(format!(
            "of magnitude between {MIN_MAGNITUDE:e} and {MAX_MAGNITUDE:e} (SI units; subnormal or absurd values are refused)"
        ))
    }
}

/// `s` with its control characters escaped (`\n`, `\t`, `\u{1b}`): a value taken from an input
/// file cannot break an error's single line (every parser's invalid-value constructor).
pub fn one_line(s: String) -> String {
    if !s.chars().any(char::is_control) {
        return s;
    }
    s.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// The element count of the mesh the scenario's discretisation plan
/// ([`crate::discretisation::scenario_plan`]) would build, counted without building it
/// ([`crate::model::Mesh::section_counts`]): the one formula, so the bound and the mesh cannot
/// disagree. A test checks it against the built mesh for every shipped scenario.
pub fn automatic_mesh_elements(s: &super::Scenario) -> f64 {
    let plan = crate::discretisation::scenario_plan(s);
    crate::model::Mesh::section_counts(&s.string, plan.resolution)
        .iter()
        .map(|&n| n as f64)
        .sum()
}

/// Largest scenario file read, bytes (the shipped ones are 2-5 kB).
pub const MAX_SCENARIO_BYTES: u64 = 4 * 1024 * 1024;
/// Largest CSV force table read, bytes (1,000,000 rows of two numbers fit).
pub const MAX_CSV_BYTES: u64 = 64 * 1024 * 1024;
/// Most data rows of a CSV force table.
pub const MAX_CSV_ROWS: usize = 1_000_000;
/// Most data rows of a periodic CSV force table: its Fourier series (the automatic highest
/// frequency uses 20,000 harmonics) costs rows x harmonics evaluations: 500 rows take about
/// 2 s per series here, and `check` / `run` compute it twice.
pub const MAX_PERIODIC_CSV_ROWS: usize = 500;

/// Reads a text file of at most `limit` bytes. Only regular files are read (checked before
/// opening: a FIFO would block the open, `/dev/zero` never ends); a larger file is refused
/// after reading `limit + 1` bytes at most. Errors are `std::io::Error`s whose text says what
/// is wrong and what is allowed.
pub fn read_text_capped(path: &std::path::Path, limit: u64) -> std::io::Result<String> {
    use std::io::Read;
    let meta = std::fs::metadata(path)?;
    let ft = meta.file_type();
    if !ft.is_file() {
        use std::os::unix::fs::FileTypeExt;
        let what = if ft.is_dir() {
            "a folder"
        } else if ft.is_fifo() {
            "a FIFO"
        } else if ft.is_char_device() || ft.is_block_device() {
            "a device"
        } else {
            "not a regular file"
        };
        return Err(std::io::Error::other(format!(
            "is {what}; give a regular file"
        )));
    }
    if meta.len() > limit {
        return Err(std::io::Error::other(format!(
            "is {} bytes, larger than the limit of {limit} bytes",
            meta.len()
        )));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)?
        .take(limit + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(std::io::Error::other(format!(
            "is larger than the limit of {limit} bytes"
        )));
    }
    String::from_utf8(bytes).map_err(|_| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "stream did not contain valid UTF-8",
        )
    })
}
