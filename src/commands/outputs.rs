//! The output files of the commands, checked before any work (issue 15, item 1): never one of
//! the command's inputs or another of its outputs, never through a symbolic link unless
//! `--follow-symlinks`, written under a temporary name and renamed when complete
//! ([`crate::output::safe`]). Default names come from the sanitised scenario name and always
//! land in `out/`.

use std::path::{Path, PathBuf};

use crate::output::safe::{default_output_name, Claimed, OutputPolicy, PendingFile, SafeError};
use crate::scenario::Scenario;

use super::run::RunOptions;
use super::CommandError;

impl From<SafeError> for CommandError {
    fn from(e: SafeError) -> Self {
        match e {
            SafeError::Refused { flag, path, why } => CommandError::Usage {
                flag,
                value: path,
                allowed: why,
            },
            e @ SafeError::Io { .. } => CommandError::Io(e.to_string()),
        }
    }
}

/// The default output folder of `run`.
pub const DEFAULT_OUTPUT_DIR: &str = "out";

/// The scenario's input files as claimed paths (the scenario file, its CSV tables).
pub fn scenario_inputs(s: &Scenario) -> Vec<Claimed> {
    s.input_files
        .iter()
        .map(|p| {
            Claimed::new(
                if p == &s.file {
                    "the scenario file"
                } else {
                    "an input file of the scenario"
                },
                p,
            )
        })
        .collect()
}

/// The default MCAP path of a scenario: `out/<sanitised name>.mcap`.
pub fn default_run_path(s: &Scenario) -> PathBuf {
    Path::new(DEFAULT_OUTPUT_DIR).join(format!("{}.mcap", default_output_name(&s.name)))
}

/// Checks one output of a command against the scenario's inputs and the outputs already
/// claimed (`claimed` grows by this one).
pub fn claim_output(
    flag: &str,
    path: &Path,
    claimed: &mut Vec<Claimed>,
    follow_symlinks: bool,
) -> Result<PendingFile, CommandError> {
    let policy = OutputPolicy {
        claimed: claimed.clone(),
        follow_symlinks,
    };
    let p = PendingFile::create(flag, path, &policy)?;
    claimed.push(Claimed::new(format!("the {flag} output"), path));
    Ok(p)
}

/// The MCAP file and the optional counts file of `dthsim run`, checked and reserved.
pub fn prepare_run_outputs(
    s: &Scenario,
    opts: &RunOptions,
) -> Result<(PendingFile, Option<PendingFile>), CommandError> {
    let mut claimed = scenario_inputs(s);
    let (path, flag) = match (&opts.output, &s.output.path) {
        (Some(p), _) => (p.clone(), "-o"),
        (None, Some(p)) => (p.clone(), "output.path"),
        (None, None) => {
            let p = default_run_path(s);
            std::fs::create_dir_all(DEFAULT_OUTPUT_DIR).map_err(|e| CommandError::Usage {
                flag: "-o (default)".into(),
                value: p.display().to_string(),
                allowed: format!("cannot create folder {DEFAULT_OUTPUT_DIR}: {e}"),
            })?;
            (p, "-o (default)")
        }
    };
    let mcap = claim_output(flag, &path, &mut claimed, opts.follow_symlinks)?;
    let counts = match &opts.counts_json {
        Some(p) => {
            let c = claim_output("--counts-json", p, &mut claimed, opts.follow_symlinks)?;
            if c.is_device() {
                // A device cannot be tried with a temporary file: try a write now.
                std::fs::write(p, "{}\n").map_err(|e| CommandError::Usage {
                    flag: "--counts-json".into(),
                    value: p.display().to_string(),
                    allowed: format!("must be a writable file ({e})"),
                })?;
            }
            Some(c)
        }
        None => None,
    };
    Ok((mcap, counts))
}

/// The `--csv` and `--plot` outputs of `impulse` and `calibrate`, checked against the scenario's
/// inputs and each other before any work.
pub type OutputPair = (Option<PendingFile>, Option<PendingFile>);

/// Claims the optional `--csv` and `--plot` outputs of a scenario command.
pub fn claim_pair(
    s: &Scenario,
    csv: &Option<PathBuf>,
    plot: &Option<PathBuf>,
    follow: bool,
) -> Result<OutputPair, CommandError> {
    let mut claimed = scenario_inputs(s);
    let mut claim = |flag: &str, p: &Option<PathBuf>| {
        p.as_ref()
            .map(|p| claim_output(flag, p, &mut claimed, follow))
            .transpose()
    };
    let csv = claim("--csv", csv)?;
    let plot = claim("--plot", plot)?;
    Ok((csv, plot))
}
