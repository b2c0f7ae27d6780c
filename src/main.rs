//! The `dthsim` command-line interface.

#![warn(clippy::too_many_lines)]

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use dthsim::commands::{self, CommandError};
use dthsim::scenario::Scenario;

/// Wide blocks aligned to a cache line ([`dthsim::alloc`]): the engine's vectors load the same
/// way whatever was allocated before them.
#[global_allocator]
static ALLOC: dthsim::alloc::LineAligned = dthsim::alloc::LineAligned;

/// dthsim: axial vibration of a down-the-hole hammer drill string (Bu et al. 2016).
/// Writes to standard output without panicking when the reader has gone away (`dthsim ... |
/// head`): a closed pipe only ends the output, the work goes on (a run still finishes its
/// file); any other write error is reported once on standard error.
fn emit(args: std::fmt::Arguments) {
    use std::io::Write;
    static WARNED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|_| out.flush()) {
        if e.kind() != std::io::ErrorKind::BrokenPipe
            && !WARNED.swap(true, std::sync::atomic::Ordering::Relaxed)
        {
            eprintln!("warning: cannot write to standard output: {e}");
        }
    }
}

macro_rules! out {
    ($($a:tt)*) => { emit(format_args!($($a)*)) };
}

#[derive(Parser)]
#[command(name = "dthsim", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Write an output through a symbolic link at its path (replacing the file it points to);
    /// without it such an output is refused.
    #[arg(long, global = true)]
    follow_symlinks: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Natural frequencies of the FE model beside the exact ones of the continuous rod.
    Modes {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Number of elastic modes to list.
        #[arg(long, short = 'k', default_value_t = 10)]
        count: usize,
    },
    /// Validate a scenario and print the derived model and discretisation.
    Check {
        /// Scenario file (TOML).
        scenario: PathBuf,
    },
    /// The excitation: mean force, harmonics, peak, impulse per blow; spectrum CSV and plot.
    Impulse {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Number of harmonics of the Fourier series (listed: the first 10).
        #[arg(long, short = 'n', default_value_t = dthsim::excitation::DEFAULT_HARMONICS)]
        harmonics: usize,
        /// Write the spectrum (n, frequency, a_n, b_n, amplitude, phase) as CSV.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Write an SVG plot of the pulse and its Fourier synthesis.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Validate the time-domain solution against the analytic modal solution at the paper's
    /// four lengths; writes report.md and SVG figures.
    Validate {
        /// Short runs (0.5 s per case): references and transient only, for a quick check.
        #[arg(long)]
        quick: bool,
        /// Output folder (default: validation/, or out/validation-quick with --quick).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Integrate in time from rest and stream the result to an MCAP file (Foxglove).
    Run {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output MCAP file (default: output.path of the scenario, else out/<name>.mcap).
        #[arg(long, short = 'o')]
        output: Option<PathBuf>,
        /// Simulated duration in seconds (default: integration.duration_s, else 10 s).
        #[arg(long)]
        duration: Option<f64>,
        /// Time step in seconds (default: integration.dt_s, else automatic).
        #[arg(long)]
        dt: Option<f64>,
        /// Also write the per-channel message counts as JSON to this file (for checkers).
        #[arg(long)]
        counts_json: Option<PathBuf>,
        /// Also write probes.csv, force.csv, energy.csv and blows.csv into this folder
        /// (default: output.csv of the scenario, else none).
        #[arg(long, value_name = "DIR")]
        csv: Option<PathBuf>,
        /// Also stream the run live to Foxglove over WebSocket on HOST:PORT (default
        /// 127.0.0.1:8765; port 0 = any free port, printed on stderr).
        #[arg(long, num_args = 0..=1, default_missing_value = "127.0.0.1:8765", value_name = "HOST:PORT")]
        live: Option<String>,
        /// With --live: wait up to this many seconds for a viewer to subscribe before starting.
        #[arg(long, default_value_t = 30.0, requires = "live")]
        live_wait: f64,
        /// Run even when the up-front estimate is above the limits (1 h wall time, 8 GB
        /// memory, 20 GB output).
        #[arg(long)]
        yes: bool,
        /// Run a contact model although the step does not resolve its stiffest contact (the
        /// summary reports the energy the blows created).
        #[arg(long)]
        allow_unresolved: bool,
        /// Skip the per-blow probe extrema exact to the integration step (/extrema, and the
        /// summary's probe peak): the probe peak is then the samples' (BENCHMARKS.md gives
        /// the extrema's cost).
        #[arg(long)]
        no_exact_extrema: bool,
        /// The default since turn 2 (accepted for older scripts; see --no-exact-extrema).
        #[arg(long, hide = true, conflicts_with = "no_exact_extrema")]
        exact_extrema: bool,
        /// The stress envelope (/envelope) over every integration step at every node, instead
        /// of over the field snapshots at the field nodes (the default). The modal engine then
        /// goes one step at a time: much slower on modal runs (BENCHMARKS.md).
        #[arg(long)]
        exact_envelope: bool,
        /// With --live: allow an address other than loopback (prints a warning; the stream is
        /// not authenticated).
        #[arg(long, requires = "live")]
        live_public: bool,
    },
    /// Resonant lengths of Eq. 27 for the scenario's hammer frequency, ranked by harmonic amplitude.
    Resonance {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Longest length listed, m (default: the scenario's string length).
        #[arg(long)]
        max_length: Option<f64>,
        /// Highest harmonic n considered.
        #[arg(long, short = 'n', default_value_t = commands::sweep::DEFAULT_RESONANCE_HARMONICS)]
        harmonics: usize,
    },
    /// x-t diagram: stress over depth and time for a window of a run's MCAP file (SVG). Needs
    /// dense snapshots: set `[output] field_rate_hz` high (e.g. 20000 for a 10 ms window).
    Xt {
        /// MCAP file written by `dthsim run`.
        file: PathBuf,
        /// Window start, s.
        #[arg(long, default_value_t = 0.0)]
        from: f64,
        /// Window end, s.
        #[arg(long)]
        to: f64,
        /// Output SVG.
        #[arg(long, short = 'o', default_value = commands::xt::DEFAULT_XT_OUTPUT)]
        output: PathBuf,
    },
    /// Stress envelope along the string (max tension and max compression per field node over
    /// the run's field snapshots, the `/envelope` message of a `dthsim run` file) as SVG.
    Envelope {
        /// MCAP file written by `dthsim run`.
        file: PathBuf,
        /// Output SVG.
        #[arg(long, short = 'o', default_value = "out/envelope.svg")]
        output: PathBuf,
    },
    /// Steady-state or time-domain sweep from a sweep spec (TOML); CSV and SVG plots out.
    Sweep {
        /// Sweep spec file (TOML).
        spec: PathBuf,
        /// Compute only shard K of N (1-based) into a part file.
        #[arg(long)]
        shard: Option<String>,
        /// Part file of the shard (default: <output>.part-K-of-N.csv).
        #[arg(long, conflicts_with = "estimate")]
        part: Option<PathBuf>,
        /// Print per shard the cases, estimated wall time and memory (measured per-case
        /// costs), and exit without computing the sweep.
        #[arg(long)]
        estimate: bool,
        /// With --estimate: estimate every shard of N.
        #[arg(
            long,
            value_name = "N",
            requires = "estimate",
            conflicts_with = "shard"
        )]
        shards: Option<usize>,
    },
    /// Join the part files of a sharded sweep into its CSV and plots.
    Merge {
        /// Sweep spec file (TOML) the parts were computed from.
        spec: PathBuf,
        /// Part files (any order).
        #[arg(required_unless_present = "shards")]
        parts: Vec<PathBuf>,
        /// Merge the N default part files <output>.part-K-of-N.csv (instead of listing them).
        #[arg(long, value_name = "N", conflicts_with = "parts")]
        shards: Option<usize>,
        /// Output CSV (default: the spec's output).
        #[arg(long, short = 'o')]
        output: Option<PathBuf>,
    },
    /// Engineering answers for a hole drilled rod by rod: resonances, stresses, energy, fatigue
    /// and the safe f0 window per rod count (CSV, SVG and a markdown summary).
    Plan {
        /// Plan file (TOML).
        plan: PathBuf,
        /// Output folder (default: output_dir of the plan, else out/plans/<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Compute only shard K of N (1-based) of the lengths into plan.part-K-of-N.csv.
        #[arg(long)]
        shard: Option<String>,
    },
    /// Check the parts plan.part-K-of-N.csv of a sharded plan against the plan and merge them
    /// into plan.csv, plan.svg and summary.md (missing shards are named).
    PlanMerge {
        /// Plan file (TOML).
        plan: PathBuf,
        /// Number of shards N.
        #[arg(long)]
        shards: usize,
        /// Folder of the parts and of plan.csv (default: output_dir of the plan).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Rewrite an MCAP file left unfinished by a crash (SIGKILL, power loss; also the
    /// `.NAME.dthsim-PID-K.partial` file a killed run leaves beside its output) into a valid
    /// indexed file with every complete chunk (at most 0.1 s of simulated time is lost).
    Recover {
        /// The unfinished MCAP file.
        file: PathBuf,
        /// Output MCAP file.
        #[arg(long, short = 'o')]
        output: PathBuf,
    },
    /// One JSON channel of a dthsim MCAP file as CSV (one row per message; array fields as
    /// `field[i]` columns; units in the field names; shortest round-trip numbers).
    Export {
        /// The MCAP file.
        file: PathBuf,
        /// The channel, e.g. /probes, /force, /energy, /field, /contact.
        #[arg(long)]
        topic: String,
        /// Output CSV file.
        #[arg(long)]
        csv: PathBuf,
    },
    /// Fit the rock and contact stiffnesses of the scenario's [contact] model so that the force
    /// on the string matches the target pulse (the scenario's excitation, default Eq. 22).
    Calibrate {
        /// Scenario file (TOML) with bottom.kind = "contact".
        scenario: PathBuf,
        /// Largest number of single-blow simulations.
        #[arg(long, default_value_t = 6000)]
        evaluations: usize,
        /// Write the fitted blow (target, fitted, F_a, F_b against time) as CSV.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Write an SVG plot of the fitted blow against the target.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Also fit the mass of a rigid bit.
        #[arg(long, conflicts_with = "no_fit")]
        fit_bit_mass: bool,
        /// Fit nothing: only score the scenario's model against the target.
        #[arg(long)]
        no_fit: bool,
    },
}

/// Standard output as a command's [`commands::Print`].
fn stdout_print(text: &str) {
    out!("{text}");
}

fn run(cli: Cli) -> Result<(), CommandError> {
    let follow = cli.follow_symlinks;
    let print = &mut stdout_print;
    match cli.command {
        Command::Resonance {
            scenario,
            max_length,
            harmonics,
        } => {
            let s = Scenario::load(&scenario)?;
            commands::estimate::check_resonance(&s, max_length, harmonics)?;
            out!(
                "{}",
                commands::sweep::resonance_report(&s, max_length, harmonics)?
            );
        }
        Command::Sweep {
            spec,
            shard,
            part,
            estimate,
            shards,
        } => {
            if estimate {
                out!(
                    "{}",
                    commands::sweep::sweep_estimate(&spec, shard.as_deref(), shards)?
                );
            } else {
                out!("{}", commands::sweep::sweep(&spec, shard.as_deref(), part)?);
            }
        }
        Command::Plan { plan, out, shard } => {
            out!("{}", commands::plan::plan(&plan, out, shard.as_deref())?);
        }
        Command::PlanMerge { plan, shards, out } => {
            out!("{}", commands::plan::plan_merge(&plan, out, shards)?);
        }
        Command::Merge {
            spec,
            parts,
            shards,
            output,
        } => {
            out!(
                "{}",
                commands::sweep::merge_shards(&spec, &parts, shards, output)?
            );
        }
        Command::Recover { file, output } => {
            commands::recover::recover(&file, &output, follow, print)?;
        }
        Command::Export { file, topic, csv } => {
            commands::export::export(&file, &topic, &csv, follow, print)?;
        }
        Command::Modes { scenario, count } => {
            let s = Scenario::load(&scenario)?;
            out!("{}", commands::modes::modes_report(&s, count)?);
        }
        Command::Check { scenario } => {
            let s = Scenario::load(&scenario)?;
            out!("{}", commands::modes::check_report(&s)?);
        }
        Command::Impulse {
            scenario,
            harmonics,
            csv,
            plot,
        } => {
            commands::impulse::impulse(&scenario, harmonics, &csv, &plot, follow, print)?;
        }
        Command::Validate { quick, out } => {
            commands::validate::validate(quick, out, follow, print)?;
        }
        Command::Run {
            scenario,
            output,
            duration,
            dt,
            counts_json,
            csv,
            live,
            live_wait,
            yes,
            allow_unresolved,
            no_exact_extrema,
            exact_extrema: _,
            exact_envelope,
            live_public,
        } => {
            let live = live
                .map(|a| commands::run::LiveOptions::parse(&a, live_wait))
                .transpose()?
                .map(|mut l| {
                    l.public = live_public;
                    l
                });
            let s = Scenario::load(&scenario)?;
            let opts = commands::run::RunOptions {
                output,
                duration_s: duration,
                dt_s: dt,
                progress: true,
                csv_dir: csv,
                counts_json,
                live,
                follow_symlinks: follow,
                yes,
                allow_unresolved,
                exact_extrema: !no_exact_extrema,
                exact_envelope,
            };
            commands::signals::run_until_signalled(&s, &opts, print)?;
        }
        Command::Envelope { file, output } => {
            if output == std::path::Path::new("out/envelope.svg") {
                std::fs::create_dir_all("out")
                    .map_err(|e| CommandError::Io(format!("cannot create out/: {e}")))?;
            }
            let line = commands::envelope::envelope_command(&file, &output, follow)?;
            out!("{line}\n");
        }
        Command::Xt {
            file,
            from,
            to,
            output,
        } => {
            commands::xt::xt(&file, from, to, &output, print)?;
        }
        Command::Calibrate {
            scenario,
            evaluations,
            csv,
            plot,
            fit_bit_mass,
            no_fit,
        } => {
            let opts = commands::calibrate::CalibrateOptions {
                evaluations,
                csv,
                plot,
                fit: commands::calibrate::Fit::from_flags(no_fit, fit_bit_mass),
                follow_symlinks: follow,
            };
            commands::calibrate::calibrate_command(&scenario, &opts, print)?;
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            match e.kind() {
                ErrorKind::DisplayHelp
                | ErrorKind::DisplayVersion
                | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => e.exit(),
                _ => {
                    // One line, like every other error: clap's first line plus a pointer.
                    let text = e.to_string();
                    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
                    let mut first = lines.next().unwrap_or("invalid usage").to_string();
                    if first.ends_with(':') {
                        // "the following required arguments were not provided:" + the names
                        if let Some(next) = lines.next() {
                            first = format!("{first} {next}");
                        }
                    }
                    let first = first.trim_start_matches("error: ");
                    eprintln!("error: {first} (see dthsim --help)");
                    return ExitCode::from(2);
                }
            }
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
