//! Tabulated force histories: a CSV file of `(time_s, force_n)` rows, linearly interpolated,
//!
//! ```text
//! F(t) = F_i + (F_{i+1} - F_i) (t - t_i) / (t_{i+1} - t_i),   t_i <= t < t_{i+1},
//! ```
//!
//! and zero before the first and after the last row. Linear interpolation is a piecewise
//! polynomial of degree 1, so the Fourier coefficients (Eq. 23) of a periodic table are exact.
//!
//! Format (read with the `csv` crate): two columns per row, separated by `,` or `;` (detected
//! from the first data line: `;` if it holds one, else `,`); cells may be quoted (`"1e-3"`);
//! a UTF-8 byte-order mark (as spreadsheets write) is skipped; blank lines and lines starting
//! with `#` are ignored; the first row may be a header (no numeric cell). With `;` as the
//! separator a decimal comma is accepted (`0,5` = 0.5), as a spreadsheet in a comma-decimal
//! locale writes it. Times in seconds, `>= 0` and strictly increasing; forces in newtons; at
//! least two rows. An error names the file, the line, the column and the value.

use std::path::Path;

use super::error::ExcitationError;
use super::series::{PiecewisePolynomial, PolyPiece};

/// The column names, in order.
const COLUMNS: [&str; 2] = ["time_s", "force_n"];

/// The separator of a table: `;` if the first data line (not blank, not a comment) holds one,
/// else `,`.
fn detect_delimiter(text: &str) -> u8 {
    let first = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'));
    match first {
        Some(l) if l.contains(';') => b';',
        _ => b',',
    }
}

/// A cell as a number: `f64` syntax, or with `;` as the separator a decimal comma. A quoted
/// cell after a blank (`1, "2"`, which CSV reads as the text `"2"` with its quotes) is unquoted.
fn parse_cell(cell: &str, delimiter: u8) -> Option<f64> {
    let cell = cell
        .strip_prefix('"')
        .and_then(|c| c.strip_suffix('"'))
        .map_or(cell, str::trim);
    cell.parse::<f64>().ok().or_else(|| {
        (delimiter == b';' && cell.matches(',').count() == 1 && !cell.contains('.'))
            .then(|| cell.replace(',', ".").parse::<f64>().ok())
            .flatten()
    })
}

/// Parses the text of a CSV force history; `csv` names the file in error messages.
pub fn parse_force_table(text: &str, csv: &Path) -> Result<Vec<(f64, f64)>, ExcitationError> {
    let row_error = |row: usize, problem: String| ExcitationError::CsvRow {
        csv: csv.to_path_buf(),
        row,
        problem,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let delimiter = detect_delimiter(text);
    let sep = if delimiter == b';' { "';'" } else { "','" };
    let mut reader = csv::ReaderBuilder::new()
        .delimiter(delimiter)
        .has_headers(false)
        .flexible(true)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut rows: Vec<(f64, f64)> = Vec::new();
    let mut seen_first = false;
    let mut record = csv::StringRecord::new();
    loop {
        let more = reader.read_record(&mut record).map_err(|e| {
            let row = e.position().map_or(0, |p| p.line() as usize);
            row_error(row, format!("not a readable CSV row ({e})"))
        })?;
        if !more {
            break;
        }
        let row = record.position().map_or(0, |p| p.line() as usize);
        if record.iter().all(str::is_empty) {
            continue; // a line of blanks
        }
        let is_first = !seen_first;
        seen_first = true;
        if is_first && record.iter().all(|c| parse_cell(c, delimiter).is_none()) {
            continue; // header
        }
        if record.len() != 2 {
            let cells: Vec<&str> = record.iter().collect();
            return Err(row_error(
                row,
                format!(
                    "{:?}: expected 2 columns (time_s, force_n) separated by {sep}, found {}",
                    cells.join(if delimiter == b';' { ";" } else { "," }),
                    record.len()
                ),
            ));
        }
        let mut values = [0.0; 2];
        for (column, (cell, name)) in record.iter().zip(COLUMNS).enumerate() {
            values[column] = match parse_cell(cell, delimiter) {
                Some(v) if v.is_finite() => v,
                _ => {
                    return Err(row_error(
                        row,
                        format!(
                            "column {} ({name}) = {cell:?}: must be a finite number",
                            column + 1
                        ),
                    ))
                }
            };
        }
        let [t, f] = values;
        for (column, (v, name)) in [(t, "time_s"), (f, "force_n")].into_iter().enumerate() {
            if let Some(why) = crate::scenario::bounds::magnitude_problem(v) {
                return Err(row_error(
                    row,
                    format!("column {} ({name}) = {v:e}: must be 0 or {why}", column + 1),
                ));
            }
        }
        if rows.len() >= crate::scenario::bounds::MAX_CSV_ROWS {
            return Err(row_error(
                row,
                format!(
                    "more than {} data rows; resample the table",
                    crate::scenario::bounds::MAX_CSV_ROWS
                ),
            ));
        }
        if t < 0.0 {
            return Err(row_error(row, format!("time_s = {t}: must be >= 0")));
        }
        if let Some(&(t_prev, _)) = rows.last() {
            if t <= t_prev {
                return Err(row_error(
                    row,
                    format!(
                        "time_s = {t}: times must be strictly increasing (previous row has {t_prev})"
                    ),
                ));
            }
        }
        rows.push((t, f));
    }
    if rows.len() < 2 {
        return Err(ExcitationError::CsvTooFewRows {
            csv: csv.to_path_buf(),
            rows: rows.len(),
        });
    }
    Ok(rows)
}

/// The linear interpolant of `rows` (validated by [`parse_force_table`]) as exact pieces,
/// repeating with `period_s` if given (the caller checks `period_s >=` the last time).
pub fn linear_interpolant(rows: &[(f64, f64)], period_s: Option<f64>) -> PiecewisePolynomial {
    let pieces = rows
        .windows(2)
        .map(|w| {
            let ((t0, f0), (t1, f1)) = (w[0], w[1]);
            PolyPiece {
                t_start_s: t0,
                t_end_s: t1,
                coeffs: vec![f0, (f1 - f0) / (t1 - t0)],
            }
        })
        .collect();
    PiecewisePolynomial { period_s, pieces }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_comments_and_interpolation() {
        let text = "time_s,force_n\n# comment\n0, 0\n\n1e-3, 100\n2e-3, 0\n";
        let rows = parse_force_table(text, Path::new("f.csv")).unwrap_or_default();
        assert_eq!(rows, vec![(0.0, 0.0), (1e-3, 100.0), (2e-3, 0.0)]);
        let p = linear_interpolant(&rows, None);
        assert!((p.eval(0.5e-3) - 50.0).abs() < 1e-12);
        assert!((p.integral_n_s() - 0.1).abs() < 1e-15);
        assert_eq!(p.eval(3e-3), 0.0);
    }

    #[test]
    fn wrong_column_count_names_the_row() {
        let err = parse_force_table("0,1\n1,2,3\n", Path::new("f.csv")).err();
        let msg = err.map(|e| e.to_string()).unwrap_or_default();
        assert!(
            msg.contains("f.csv: row 2") && msg.contains("found 3"),
            "{msg}"
        );
    }
    #[test]
    fn bom_semicolons_decimal_commas_and_quotes() {
        let expected = vec![(0.0, 0.0), (0.5e-3, 12.5), (1e-3, 0.0)];
        for text in [
            "\u{feff}time_s,force_n\n0,0\n0.5e-3,12.5\n1e-3,0\n",
            "\u{feff}\"time_s\";\"force_n\"\r\n0;0\r\n0,0005;12,5\r\n0,001;0\r\n",
            "# exported\n\"0\",\"0\"\n\"0.5e-3\", \"12.5\"\n1e-3,0\n",
            "t;F\n0;0\n0.0005;12.5\n1e-3;0\n",
        ] {
            let rows = parse_force_table(text, Path::new("f.csv"));
            assert_eq!(rows.as_ref().ok(), Some(&expected), "{text:?}: {rows:?}");
        }
    }

    #[test]
    fn bad_cell_names_row_column_and_value() {
        let err = parse_force_table("time_s;force_n\n0;0\n1e-3;12..5\n", Path::new("f.csv")).err();
        let msg = err.map(|e| e.to_string()).unwrap_or_default();
        assert!(
            msg.contains("f.csv: row 3")
                && msg.contains("column 2 (force_n)")
                && msg.contains("\"12..5\""),
            "{msg}"
        );
        // a decimal comma is not accepted with ',' as the separator: three cells
        let err = parse_force_table("0,0\n0,5,1\n", Path::new("f.csv")).err();
        let msg = err.map(|e| e.to_string()).unwrap_or_default();
        assert!(msg.contains("row 2") && msg.contains("found 3"), "{msg}");
    }
}
