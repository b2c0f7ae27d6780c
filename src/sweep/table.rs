//! Sweep results as CSV: one header, one row per case in case order. Numbers are written in
//! Rust's shortest round-trip form, so a value read back is bit-identical to the one computed.
//!
//! The first line is a comment naming the sweep, its case count and its fingerprint; a part
//! file of shard `K/N` says so in that line (`# dthsim sweep part K/N ...`), and
//! [`merge_parts`] checks that the parts belong to one spec and cover every case exactly once.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::cases::{columns, Shard};
use super::spec::SweepSpec;
use super::verify::{check_row, read_part};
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

    /// Writes the CSV, creating the parent directory: into a temporary file next to `path`,
    /// renamed over `path` once complete, so that a task killed while writing never leaves a
    /// truncated part file under the final name.
    pub fn write(&self, path: &Path) -> Result<(), SweepError> {
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
        if let Some(dir) = dir {
            std::fs::create_dir_all(dir)
                .map_err(|e| SweepError::io("cannot create directory for", path, e))?;
        }
        let name = path
            .file_name()
            .ok_or_else(|| SweepError::io("cannot write", path, "no file name"))?;
        let mut tmp_name = std::ffi::OsString::from(".");
        tmp_name.push(name);
        tmp_name.push(format!(".tmp-{}", std::process::id()));
        let tmp = dir.map_or_else(|| PathBuf::from(&tmp_name), |d| d.join(&tmp_name));
        let result = std::fs::write(&tmp, self.to_csv())
            .and_then(|()| std::fs::rename(&tmp, path))
            .map_err(|e| SweepError::io("cannot write", path, e));
        if result.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        result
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

/// The default part file of shard `s`: `<output>.part-K-of-N.csv`.
pub fn default_part_path(output: &Path, s: Shard) -> PathBuf {
    let mut name = output.as_os_str().to_owned();
    name.push(format!(".part-{}-of-{}.csv", s.index, s.count));
    PathBuf::from(name)
}

/// `(K, N)` of a part file's first line `# dthsim sweep part K/N: ...` (`None` otherwise).
pub fn shard_of_first_line(first: &str) -> Option<(usize, usize)> {
    let (kn, _) = first
        .strip_prefix("# dthsim sweep part ")?
        .split_once(": ")?;
    let (k, n) = kn.split_once('/')?;
    Some((k.parse().ok()?, n.parse().ok()?))
}

/// Joins part files into the whole sweep's table: same fingerprint, header, case count and
/// shard count; every case exactly once. The parts may be given in any order. The rows are not
/// checked against a spec: [`merge_checked`] does that.
pub fn merge_parts(paths: &[PathBuf]) -> Result<SweepTable, SweepError> {
    let mut parts = Vec::with_capacity(paths.len());
    for p in paths {
        let text = std::fs::read_to_string(p).map_err(|e| SweepError::io("cannot read", p, e))?;
        parts.push((p.clone(), SweepTable::parse(&text, p)?));
    }
    join(parts, None)
}

/// Joins the part files of `spec` after checking each against it ([`super::verify`]): a
/// regular file within the size limit, computed from this spec and scenario (fingerprint), the
/// spec's header and case count, exactly the cases of its shard in order, and every row's
/// parameters recomputed from the spec and its case index, every value finite. Refuses on the
/// first mismatch naming the file, its line and the case; a missing shard is named with its
/// default part file.
pub fn merge_checked(spec: &SweepSpec, paths: &[PathBuf]) -> Result<SweepTable, SweepError> {
    let header = columns(spec);
    let total = spec.case_count();
    let mut parts = Vec::with_capacity(paths.len());
    for p in paths {
        let bad = |message: String| SweepError::Part {
            file: p.clone(),
            message,
        };
        let text = read_part(spec, p)?;
        let t = SweepTable::parse(&text, p)?;
        if t.fingerprint != spec.fingerprint {
            return Err(bad(format!(
                "was computed from another spec or scenario than {} (fingerprint {:016x}, the spec's is {:016x})",
                spec.file.display(),
                t.fingerprint,
                spec.fingerprint
            )));
        }
        if t.total_cases != total || t.header != header {
            return Err(bad(format!(
                "its case count ({}) or columns differ from the spec's ({total} cases, {})",
                t.total_cases,
                header.join(",")
            )));
        }
        let Some((k, n)) = t.shard else {
            return Err(bad(
                "not a part file (no `part K/N` on the first line)".into()
            ));
        };
        if k == 0 || k > n {
            return Err(bad(format!("shard index {k} is outside 1..={n}")));
        }
        let range = Shard { index: k, count: n }.range(total);
        for (i, (case, row)) in t.rows.iter().enumerate() {
            let line = i + 3;
            let expected = range.start + i;
            if *case != expected || expected >= range.end {
                return Err(bad(format!(
                    "line {line}: case {case}, but shard {k}/{n} holds the cases {}..{} in order (case {expected} expected here)",
                    range.start, range.end
                )));
            }
            let fields: Vec<&str> = row.split(',').collect();
            check_row(spec, *case, &fields)
                .map_err(|m| bad(format!("line {line} (row of case {case}): {m}")))?;
        }
        if t.rows.len() != range.len() {
            return Err(bad(format!(
                "holds {} rows; shard {k}/{n} of {total} cases has {} (cases {}..{}): truncated?",
                t.rows.len(),
                range.len(),
                range.start,
                range.end
            )));
        }
        parts.push((p.clone(), t));
    }
    join(parts, Some(&spec.output))
}

/// Joins parsed parts (see [`merge_parts`]); `output` names the default part file of a
/// missing shard.
fn join(
    parts: Vec<(PathBuf, SweepTable)>,
    output: Option<&Path>,
) -> Result<SweepTable, SweepError> {
    let Some((first_path, first)) = parts.first() else {
        return Err(SweepError::invalid(
            "part files",
            "(none)",
            "give at least one part file",
        ));
    };
    let first_path = first_path.clone();
    let n = first.shard.map(|s| s.1);
    // shard indices given (no allocation sized by a count read from a file)
    let mut given: Vec<usize> = Vec::with_capacity(parts.len());
    let mut rows: Vec<(usize, String)> =
        Vec::with_capacity(parts.iter().map(|p| p.1.rows.len()).sum());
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
        given.push(k);
        rows.extend(t.rows.iter().cloned());
    }
    given.sort_unstable();
    if let Some(w) = given.windows(2).find(|w| w[0] == w[1]) {
        let k = w[0];
        let file = parts
            .iter()
            .filter(|(_, t)| t.shard.map(|s| s.0) == Some(k))
            .nth(1)
            .map_or_else(|| first_path.clone(), |(p, _)| p.clone());
        return Err(SweepError::Part {
            file,
            message: format!("shard {k}/{} is given twice", n.unwrap_or(0)),
        });
    }
    let count = n.unwrap_or(0);
    // the first index 1..=count not given (the given ones are distinct and in 1..=count)
    let missing = given
        .iter()
        .enumerate()
        .find(|&(i, &k)| k != i + 1)
        .map(|(i, _)| i)
        .or((given.len() < count).then_some(given.len()));
    if let Some(missing) = missing {
        let shard = Shard {
            index: missing + 1,
            count,
        };
        return Err(SweepError::Part {
            file: first_path,
            message: match output {
                Some(o) => format!(
                    "shard {}/{count} is missing: its part {} was not given (failed or cancelled? recompute it with --shard {}/{count})",
                    missing + 1,
                    default_part_path(o, shard).display(),
                    missing + 1
                ),
                None => format!("shard {}/{count} is missing", missing + 1),
            },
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
