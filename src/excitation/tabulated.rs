//! Tabulated force histories: a CSV file of `(time_s, force_n)` rows, linearly interpolated,
//!
//! ```text
//! F(t) = F_i + (F_{i+1} - F_i) (t - t_i) / (t_{i+1} - t_i),   t_i <= t < t_{i+1},
//! ```
//!
//! and zero before the first and after the last row. Linear interpolation is a piecewise
//! polynomial of degree 1, so the Fourier coefficients (Eq. 23) of a periodic table are exact.
//!
//! Format: one row per line, two comma-separated numbers; blank lines and lines starting with
//! `#` are ignored; the first row may be a header (no numeric cell). Times in seconds, `>= 0`
//! and strictly increasing; forces in newtons; at least two rows.

use std::path::Path;

use super::error::ExcitationError;
use super::series::{PiecewisePolynomial, PolyPiece};

/// Parses the text of a CSV force history; `csv` names the file in error messages.
pub fn parse_force_table(text: &str, csv: &Path) -> Result<Vec<(f64, f64)>, ExcitationError> {
    let row_error = |row: usize, problem: String| ExcitationError::CsvRow {
        csv: csv.to_path_buf(),
        row,
        problem,
    };
    let mut rows: Vec<(f64, f64)> = Vec::new();
    let mut seen_first = false;
    for (index, line) in text.lines().enumerate() {
        let row = index + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let is_first = !seen_first;
        seen_first = true;
        if is_first && cells.iter().all(|c| c.parse::<f64>().is_err()) {
            continue; // header
        }
        if cells.len() != 2 {
            return Err(row_error(
                row,
                format!(
                    "{:?}: expected 2 comma-separated columns (time_s, force_n), found {}",
                    line,
                    cells.len()
                ),
            ));
        }
        let mut values = [0.0; 2];
        for (column, (cell, name)) in cells.iter().zip(["time_s", "force_n"]).enumerate() {
            values[column] = match cell.parse::<f64>() {
                Ok(v) if v.is_finite() => v,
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
}
