//! CSV recorders (`dthsim run --csv DIR`, `[output] csv = "DIR"`): the probe, force and energy
//! time histories and one row per blow, as plain CSV tables for spreadsheets and pandas, beside
//! the MCAP file and with the same values.
//!
//! Like the rest of this layer nothing here computes physics: the tables hold the quantities of
//! Eq. 1 (`docs/physics.md` §1) that the solver samples, the displacement `u` and velocity
//! `u_t` relative to the rigid-body motion, the axial stress `sigma = E u_x` (tension positive),
//! the bottom force `F(t)` (along `+x`, newtons) and the energy balance (`docs/physics.md` §8),
//! at the sample cadence of the MCAP file.
//!
//! # Tables (one file each in DIR)
//!
//! | file | columns |
//! |---|---|
//! | `probes.csv` | `t_s`, then `u_rel_m[NAME]`, `v_rel_m_s[NAME]`, `stress_pa[NAME]` for every probe, in the order of `/probes` |
//! | `force.csv` | `t_s`, `bottom_force_n` |
//! | `energy.csv` | `t_s` and the six terms of `/energy` (joules) |
//! | `blows.csv` | prescribed force: `blow`, `start_s`, `end_s`, `complete` (1, or 0 for the last blow cut by the end of the run), the extremes of the bottom force and the largest `abs_stress_pa[NAME]` per probe over the blow; contact model: the per-blow figures of the `/log` blow lines at full precision |
//!
//! The header is the units row (`_s`, `_m`, `_pa`, `_n`, `_j` suffixes, SI units). Numbers are
//! written as the MCAP file writes them (Rust's shortest round-trip form, `{:?}` of `f64`), so
//! a value read from a CSV equals the MCAP file's to the last digit.
//!
//! # Safe output
//!
//! Each table is a [`PendingFile`]: written under a temporary name beside its target and
//! renamed onto it by [`CsvRecorder::finish`], so a table is complete or absent. A run stopped
//! by a signal finishes its tables like its MCAP file (they hold the rows up to the stop, the
//! last blow row has `complete = 0`); a run whose output failed leaves none.
//!
//! Rows are formatted into one reused line buffer and written through a buffered writer: no
//! allocation per sample once the first row has sized the buffer.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};

use super::safe::PendingFile;
use super::OutputError;

/// The table files, in the order of [`CsvFiles`].
pub const CSV_TABLES: [&str; 4] = ["probes.csv", "force.csv", "energy.csv", "blows.csv"];

/// The claimed (checked, reserved) files of the four tables.
pub struct CsvFiles {
    pub probes: PendingFile,
    pub force: PendingFile,
    pub energy: PendingFile,
    pub blows: PendingFile,
}

/// One table being written.
struct Table {
    pending: PendingFile,
    out: BufWriter<File>,
    line: String,
}

impl Table {
    fn open(mut pending: PendingFile, header: &[String]) -> Result<Self, OutputError> {
        let file = pending.file().map_err(|source| OutputError::Csv {
            path: pending.path().display().to_string(),
            source,
        })?;
        let mut t = Self {
            pending,
            out: BufWriter::with_capacity(1 << 16, file),
            line: String::with_capacity(256),
        };
        let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
        let head = w
            .write_record(header)
            .map_err(std::io::Error::other)
            .and_then(|_| {
                w.into_inner()
                    .map_err(|e| std::io::Error::other(e.to_string()))
            });
        match head {
            Ok(bytes) => t.out.write_all(&bytes).map_err(|e| t.error(e))?,
            Err(e) => return Err(t.error(e)),
        }
        Ok(t)
    }

    fn error(&self, source: std::io::Error) -> OutputError {
        OutputError::Csv {
            path: self.pending.path().display().to_string(),
            source,
        }
    }

    /// Starts a row with its first value.
    fn begin(&mut self, first: f64) {
        self.line.clear();
        let _ = write!(self.line, "{first:?}");
    }

    /// Starts a row with an integer (a blow index).
    fn begin_int(&mut self, first: u64) {
        self.line.clear();
        let _ = write!(self.line, "{first}");
    }

    fn push_int(&mut self, x: u64) {
        let _ = write!(self.line, ",{x}");
    }

    fn push(&mut self, x: f64) {
        let _ = write!(self.line, ",{x:?}");
    }

    fn push_all(&mut self, xs: &[f64]) {
        for &x in xs {
            self.push(x);
        }
    }

    fn end(&mut self) -> Result<(), OutputError> {
        self.line.push('\n');
        let r = self.out.write_all(self.line.as_bytes());
        r.map_err(|e| self.error(e))
    }

    fn commit(mut self) -> Result<(), OutputError> {
        let r = self.out.flush();
        r.map_err(|e| self.error(e))?;
        let path = self.pending.path().display().to_string();
        drop(self.out);
        self.pending
            .commit("a CSV table")
            .map_err(|e| OutputError::Csv {
                path,
                source: std::io::Error::other(e.to_string()),
            })
    }
}

/// What the blow table holds.
enum Blows {
    /// A prescribed periodic force: one row per period, extremes from the samples.
    Periodic {
        period_s: f64,
        /// 0-based index of the blow being accumulated.
        index: u64,
        force_max_n: f64,
        force_min_n: f64,
        peak_stress_pa: Vec<f64>,
        samples: u64,
    },
    /// The contact model's per-blow figures.
    Contact,
    /// A one-shot force: no blows (the table has its header only).
    None,
}

/// The CSV recorder of a run (see the module documentation).
pub struct CsvRecorder {
    probes: Table,
    force: Table,
    energy: Table,
    blows: Table,
    kind: Blows,
    n_probes: usize,
}

/// `NAME[probe]` for every probe.
fn per_probe(quantity: &str, names: &[String]) -> Vec<String> {
    names.iter().map(|n| format!("{quantity}[{n}]")).collect()
}

fn strings(xs: &[&str]) -> Vec<String> {
    xs.iter().map(|s| s.to_string()).collect()
}

/// The blow table's columns for a contact run.
pub const CONTACT_BLOW_COLUMNS: [&str; 13] = [
    "blow",
    "start_s",
    "end_s",
    "piston_energy_j",
    "rock_energy_j",
    "string_energy_j",
    "rebound_energy_j",
    "penetration_m",
    "depth_m",
    "peak_string_force_n",
    "peak_rock_force_n",
    "peak_piston_bit_force_n",
    "string_impulse_n_s",
];

impl CsvRecorder {
    /// Opens the four tables and writes their headers. `probe_names` in `/probes` order;
    /// `period_s` the impact period of a prescribed force (`None`: one-shot); `contact` for a
    /// run with the contact model (its blows come from [`CsvRecorder::contact_blow`]).
    pub fn create(
        files: CsvFiles,
        probe_names: &[String],
        period_s: Option<f64>,
        contact: bool,
    ) -> Result<Self, OutputError> {
        let mut head = vec!["t_s".to_string()];
        for q in ["u_rel_m", "v_rel_m_s", "stress_pa"] {
            head.extend(per_probe(q, probe_names));
        }
        let probes = Table::open(files.probes, &head)?;
        let force = Table::open(files.force, &strings(&["t_s", "bottom_force_n"]))?;
        let energy = Table::open(
            files.energy,
            &strings(&[
                "t_s",
                "kinetic_relative_j",
                "kinetic_rigid_j",
                "strain_j",
                "dissipated_j",
                "external_work_j",
                "residual_j",
            ]),
        )?;
        let kind = match (contact, period_s) {
            (true, _) => Blows::Contact,
            (false, Some(p)) if p.is_finite() && p > 0.0 => Blows::Periodic {
                period_s: p,
                index: 0,
                force_max_n: f64::NEG_INFINITY,
                force_min_n: f64::INFINITY,
                peak_stress_pa: vec![0.0; probe_names.len()],
                samples: 0,
            },
            _ => Blows::None,
        };
        let blow_head = match kind {
            Blows::Contact => strings(&CONTACT_BLOW_COLUMNS),
            _ => {
                let mut h = strings(&[
                    "blow",
                    "start_s",
                    "end_s",
                    "complete",
                    "max_bottom_force_n",
                    "min_bottom_force_n",
                ]);
                h.extend(per_probe("abs_stress_pa", probe_names));
                h
            }
        };
        let blows = Table::open(files.blows, &blow_head)?;
        Ok(Self {
            probes,
            force,
            energy,
            blows,
            kind,
            n_probes: probe_names.len(),
        })
    }

    /// Records one sample (the values of the `/probes`, `/force` and `/energy` messages).
    pub fn sample(&mut self, s: &crate::solver::Sample) -> Result<(), OutputError> {
        for (len, what) in [
            (s.probe_u_m.len(), "u_rel_m"),
            (s.probe_v_m_s.len(), "v_rel_m_s"),
            (s.probe_stress_pa.len(), "stress_pa"),
        ] {
            if len != self.n_probes {
                return Err(OutputError::LengthMismatch {
                    path: self.probes.pending.path().display().to_string(),
                    topic: "probes.csv",
                    field: what,
                    expected: self.n_probes,
                    got: len,
                });
            }
        }
        self.periodic_blow(s)?;
        let p = &mut self.probes;
        p.begin(s.t_s);
        p.push_all(&s.probe_u_m);
        p.push_all(&s.probe_v_m_s);
        p.push_all(&s.probe_stress_pa);
        p.end()?;
        self.force.begin(s.t_s);
        self.force.push(s.force_n);
        self.force.end()?;
        let e = &mut self.energy;
        e.begin(s.t_s);
        for x in [
            s.kinetic_relative_j,
            s.kinetic_rigid_j,
            s.strain_j,
            s.dissipated_j,
            s.work_j,
            s.residual_j,
        ] {
            e.push(x);
        }
        e.end()
    }

    /// Closes the blows that ended before `s` and accumulates `s` into the current one.
    fn periodic_blow(&mut self, s: &crate::solver::Sample) -> Result<(), OutputError> {
        let Blows::Periodic {
            period_s, index, ..
        } = self.kind
        else {
            return Ok(());
        };
        // the sample at t = k T belongs to blow k + 1 (the test of the "blow k + 1 at t" log
        // event); a sample step longer than the period closes blows with no sample (no row)
        let mut next = index + 1;
        while s.t_s >= next as f64 * period_s {
            self.write_periodic_blow(true)?;
            next += 1;
        }
        if let Blows::Periodic {
            force_max_n,
            force_min_n,
            peak_stress_pa,
            samples,
            ..
        } = &mut self.kind
        {
            *force_max_n = force_max_n.max(s.force_n);
            *force_min_n = force_min_n.min(s.force_n);
            for (p, x) in peak_stress_pa.iter_mut().zip(&s.probe_stress_pa) {
                *p = p.max(x.abs());
            }
            *samples += 1;
        }
        Ok(())
    }

    /// Writes the current periodic blow's row (if it has samples) and starts the next one.
    fn write_periodic_blow(&mut self, complete: bool) -> Result<(), OutputError> {
        let Blows::Periodic {
            period_s,
            index,
            force_max_n,
            force_min_n,
            peak_stress_pa,
            samples,
        } = &mut self.kind
        else {
            return Ok(());
        };
        if *samples > 0 {
            let b = &mut self.blows;
            b.begin_int(*index + 1);
            b.push(*index as f64 * *period_s);
            b.push((*index + 1) as f64 * *period_s);
            b.push_int(u64::from(complete));
            b.push(*force_max_n);
            b.push(*force_min_n);
            b.push_all(peak_stress_pa);
            b.end()?;
        }
        *index += 1;
        *force_max_n = f64::NEG_INFINITY;
        *force_min_n = f64::INFINITY;
        peak_stress_pa.iter_mut().for_each(|p| *p = 0.0);
        *samples = 0;
        Ok(())
    }

    /// Records one blow of the contact model.
    pub fn contact_blow(&mut self, b: &crate::contact::BlowSummary) -> Result<(), OutputError> {
        if !matches!(self.kind, Blows::Contact) {
            return Ok(());
        }
        let t = &mut self.blows;
        t.begin_int(b.index);
        for x in [
            b.start_s,
            b.end_s,
            b.piston_energy_j,
            b.rock_energy_j,
            b.string_energy_j,
            b.rebound_energy_j,
            b.penetration_m,
            b.depth_m,
            b.peak_string_force_n,
            b.peak_rock_force_n,
            b.peak_piston_bit_force_n,
            b.string_impulse_n_s,
        ] {
            t.push(x);
        }
        t.end()
    }

    /// Writes the last periodic blow, flushes every table and renames it onto its target.
    /// `t_end_s` is the end of the run, `dt_s` its step: the last blow is complete if it ends
    /// within half a step of the end (the loop's end time is a sum of steps).
    pub fn finish(mut self, t_end_s: f64, dt_s: f64) -> Result<(), OutputError> {
        if let Blows::Periodic {
            period_s, index, ..
        } = self.kind
        {
            let complete = (index + 1) as f64 * period_s <= t_end_s + 0.5 * dt_s;
            self.write_periodic_blow(complete)?;
        }
        self.probes.commit()?;
        self.force.commit()?;
        self.energy.commit()?;
        self.blows.commit()
    }
}
