//! Sweep results as CSV: one header, one row per case in case order. Numbers are written in
//! Rust's shortest round-trip form, so a value read back is bit-identical to the one computed.
//!
//! The first line is a comment naming the sweep, its case count and its fingerprint; a part
//! file of shard `K/N` says so in that line (`# dthsim sweep part K/N ...`), and
//! [`merge_parts`] checks that the parts belong to one spec and cover every case exactly once.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::SweepError;

/// The rows of a sweep (or of one shard of it).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepTable {
    /// Sweep name.
    pub name: String,
    /// Fingerprint of the spec and scenario.
    pub fingerprint: u64,
    /// Number of cases of the whole sweep.
    pub total_cases: usize,
    /// Column names; the first is `case`.
    pub header: Vec<String>,
    /// `(case index, row text without the index)` in case order.
    pub rows: Vec<(usize, String)>,
    /// The shard `(K, N)` this table holds, `None` for the whole sweep.
    pub shard: Option<(usize, usize)>,
}

impl SweepTable {
    /// The CSV text.
    pub fn to_csv(&self) -> String {
        let mut out = String::with_capacity(64 + self.rows.len() * 160);
        match self.shard {
            Some((k, n)) => {
                let _ = writeln!(
                    out,
                    "# dthsim sweep part {k}/{n}: {} of {} cases, sweep {}, fingerprint {:016x}",
                    self.rows.len(),
                    self.total_cases,
                    self.name,
                    self.fingerprint
                );
            }
            None => {
                let _ = writeln!(
                    out,
                    "# dthsim sweep {}: {} cases, fingerprint {:016x}",
                    self.name, self.total_cases, self.fingerprint
                );
            }
        }
        out.push_str(&self.header.join(","));
        out.push('\n');
        for (case, row) in &self.rows {
            let _ = writeln!(out, "{case},{row}");
        }
        out
    }

    /// Writes the CSV, creating the parent directory.
    pub fn write(&self, path: &Path) -> Result<(), SweepError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| SweepError::io("cannot create directory for", path, e))?;
        }
        std::fs::write(path, self.to_csv()).map_err(|e| SweepError::io("cannot write", path, e))
    }

    /// The values of a numeric column, in row order (`None` if there is no such column or a
    /// value is not a number).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let idx = self.header.iter().position(|h| h == name)?;
        if idx == 0 {
            return Some(self.rows.iter().map(|(c, _)| *c as f64).collect());
        }
        self.rows
            .iter()
            .map(|(_, row)| row.split(',').nth(idx - 1)?.parse().ok())
            .collect()
    }

    /// Parses the CSV text of a table or part file.
    pub fn parse(text: &str, file: &Path) -> Result<Self, SweepError> {
        let bad = |message: String| SweepError::Part {
            file: file.to_path_buf(),
            message,
        };
        let mut lines = text.lines();
        let first = lines.next().ok_or_else(|| bad("empty file".into()))?;
        let (shard, rest) = if let Some(r) = first.strip_prefix("# dthsim sweep part ") {
            let (kn, rest) = r
                .split_once(": ")
                .ok_or_else(|| bad("malformed first line".into()))?;
            let (k, n) = kn
                .split_once('/')
                .ok_or_else(|| bad("malformed shard".into()))?;
            let k: usize = k
                .parse()
                .map_err(|_| bad(format!("shard index {k:?} is not an integer")))?;
            let n: usize = n
                .parse()
                .map_err(|_| bad(format!("shard count {n:?} is not an integer")))?;
            (Some((k, n)), rest)
        } else {
            (
                None,
                first
                    .strip_prefix("# dthsim sweep ")
                    .ok_or_else(|| bad("not a dthsim sweep file (first line)".into()))?,
            )
        };
        let total = rest
            .split(" cases")
            .next()
            .and_then(|s| s.rsplit(' ').next())
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| bad("no case count on the first line".into()))?;
        let fingerprint = rest
            .rsplit("fingerprint ")
            .next()
            .and_then(|s| u64::from_str_radix(s.trim(), 16).ok())
            .ok_or_else(|| bad("no fingerprint on the first line".into()))?;
        let name = match shard {
            Some(_) => rest
                .split("sweep ")
                .nth(1)
                .and_then(|s| s.split(", fingerprint").next()),
            None => rest.split(':').next(),
        }
        .unwrap_or("")
        .to_string();
        let header: Vec<String> = lines
            .next()
            .ok_or_else(|| bad("no header line".into()))?
            .split(',')
            .map(str::to_string)
            .collect();
        if header.first().map(String::as_str) != Some("case") {
            return Err(bad("the header does not start with `case`".into()));
        }
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            let (case, row) = line
                .split_once(',')
                .ok_or_else(|| bad(format!("row {} has no fields", i + 1)))?;
            let case: usize = case
                .parse()
                .map_err(|_| bad(format!("row {}: case {case:?} is not an integer", i + 1)))?;
            if row.split(',').count() + 1 != header.len() {
                return Err(bad(format!(
                    "row {} has a different number of fields than the header",
                    i + 1
                )));
            }
            rows.push((case, row.to_string()));
        }
        Ok(Self {
            name,
            fingerprint,
            total_cases: total,
            header,
            rows,
            shard,
        })
    }
}

/// Joins part files into the whole sweep's table: same fingerprint, header, case count and
/// shard count; every case exactly once. The parts may be given in any order.
pub fn merge_parts(paths: &[PathBuf]) -> Result<SweepTable, SweepError> {
    let mut parts = Vec::with_capacity(paths.len());
    for p in paths {
        let text = std::fs::read_to_string(p).map_err(|e| SweepError::io("cannot read", p, e))?;
        parts.push((p.clone(), SweepTable::parse(&text, p)?));
    }
    let Some((first_path, first)) = parts.first() else {
        return Err(SweepError::invalid(
            "part files",
            "(none)",
            "give at least one part file",
        ));
    };
    let first_path = first_path.clone();
    let n = first.shard.map(|s| s.1);
    let mut seen = vec![false; n.unwrap_or(0)];
    let mut rows: Vec<(usize, String)> = Vec::with_capacity(first.total_cases);
    for (path, t) in &parts {
        let bad = |message: String| SweepError::Part {
            file: path.clone(),
            message,
        };
        let Some((k, nk)) = t.shard else {
            return Err(bad(
                "not a part file (no `part K/N` on the first line)".into()
            ));
        };
        if t.fingerprint != first.fingerprint || t.total_cases != first.total_cases {
            return Err(bad(format!(
                "belongs to another sweep than {} (fingerprint or case count differ)",
                first_path.display()
            )));
        }
        if Some(nk) != n || t.header != first.header {
            return Err(bad(format!(
                "shard count or columns differ from {}",
                first_path.display()
            )));
        }
        if k == 0 || k > nk {
            return Err(bad(format!("shard index {k} is outside 1..={nk}")));
        }
        if seen[k - 1] {
            return Err(bad(format!("shard {k}/{nk} is given twice")));
        }
        seen[k - 1] = true;
        rows.extend(t.rows.iter().cloned());
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(SweepError::Part {
            file: first_path,
            message: format!("shard {}/{} is missing", missing + 1, n.unwrap_or(0)),
        });
    }
    rows.sort_by_key(|r| r.0);
    let complete =
        rows.len() == first.total_cases && rows.iter().enumerate().all(|(i, r)| r.0 == i);
    if !complete {
        return Err(SweepError::Part {
            file: first_path,
            message: format!(
                "the parts hold {} rows, not the cases 0..{} once each",
                rows.len(),
                first.total_cases
            ),
        });
    }
    Ok(SweepTable {
        name: first.name.clone(),
        fingerprint: first.fingerprint,
        total_cases: first.total_cases,
        header: first.header.clone(),
        rows,
        shard: None,
    })
}
