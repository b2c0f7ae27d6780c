//! The `dthsim` command-line interface.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use dthsim::commands::{self, CommandError};
use dthsim::scenario::Scenario;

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

macro_rules! outln {
    ($($a:tt)*) => {{ emit(format_args!($($a)*)); emit(format_args!("\n")); }};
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
        #[arg(long, short = 'o', default_value = "out/xt.svg")]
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
    /// into plan.csv (missing shards are named).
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

fn run(cli: Cli) -> Result<(), CommandError> {
    let follow = cli.follow_symlinks;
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
            let mut claimed = vec![dthsim::output::safe::Claimed::new("the input file", &file)];
            let pending = commands::outputs::claim_output("-o", &output, &mut claimed, follow)?;
            let r = dthsim::output::recover::recover(&file, pending).map_err(CommandError::Io)?;
            let counts: Vec<String> = r.counts.iter().map(|(k, v)| format!("{k} {v}")).collect();
            outln!(
                "recovered {} into {}: messages up to t = {:.6} s ({}); {}",
                file.display(),
                output.display(),
                r.last_ns as f64 * 1e-9,
                counts.join(", "),
                match &r.stopped {
                    Some(why) => format!("reading stopped at the first incomplete record ({why})"),
                    None => "the input was complete".to_string(),
                }
            );
        }
        Command::Export { file, topic, csv } => {
            let mut claimed = vec![dthsim::output::safe::Claimed::new("the input file", &file)];
            let mut pending = commands::outputs::claim_output("--csv", &csv, &mut claimed, follow)?;
            let rows = {
                let f = pending
                    .file()
                    .map_err(|e| CommandError::Io(format!("{}: {e}", csv.display())))?;
                let mut w = std::io::BufWriter::new(f);
                commands::export::export_csv(&file, &topic, &mut w)?
            };
            pending.commit("CSV")?;
            outln!("{topic}: {rows} rows written to {}", csv.display());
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
            if harmonics == 0 || harmonics > 1_000_000 {
                return Err(CommandError::Usage {
                    flag: "--harmonics".into(),
                    value: harmonics.to_string(),
                    allowed: "must be an integer in 1..=1000000".into(),
                });
            }
            let s = Scenario::load(&scenario)?;
            let (csv, plot) = claim_pair(&s, &csv, &plot, follow)?;
            let report = dthsim::excitation::impulse_report(&s.excitation, harmonics)?;
            out!("{report}");
            if let Some(p) = csv {
                dthsim::excitation::write_spectrum_csv(&report.series, p.write_path())?;
                let shown = p.path().to_path_buf();
                p.commit("the spectrum CSV")?;
                outln!("spectrum written to {}", shown.display());
            }
            if let Some(p) = plot {
                dthsim::excitation::write_pulse_plot(&s.excitation, harmonics, p.write_path())?;
                let shown = p.path().to_path_buf();
                p.commit("the pulse plot")?;
                outln!("plot written to {}", shown.display());
            }
        }
        Command::Validate { quick, out } => {
            let t0 = std::time::Instant::now();
            let given = out.is_some();
            let dir = out.unwrap_or_else(|| {
                PathBuf::from(if quick {
                    "out/validation-quick"
                } else {
                    "validation"
                })
            });
            // Before minutes of computation: the report and figures must be writable.
            commands::check_output_dir(if given { "--out" } else { "--out (default)" }, &dir)?;
            let scenarios = dthsim::validation::paper_scenarios()?;
            let results =
                dthsim::validation::run_all(&scenarios, quick).map_err(CommandError::Validation)?;
            let cmd = format!(
                "cargo run --release -- validate{}",
                if quick { " --quick" } else { "" }
            );
            let conv = if quick {
                None
            } else {
                Some(
                    dthsim::validation::convergence(&scenarios)
                        .map_err(CommandError::Validation)?,
                )
            };
            let report = dthsim::validation::write_report(
                &results,
                conv.as_ref(),
                &dir,
                quick,
                &cmd,
                t0.elapsed().as_secs_f64(),
            )
            .map_err(CommandError::Validation)?;
            let path = dir.join("report.md");
            commands::outputs::claim_output("--out", &path, &mut Vec::new(), follow)?
                .write_all_and_commit(report.as_bytes(), "the validation report")?;
            out!("{report}");
            outln!("report written to {}", path.display());
            let failed: Vec<String> = dthsim::validation::accuracy_checks(&results, quick)
                .into_iter()
                .filter(|c| c.status == dthsim::validation::CheckStatus::Fail)
                .map(|c| format!("{} (measured {})", c.name, c.measured))
                .collect();
            if !failed.is_empty() {
                return Err(CommandError::Validation(format!(
                    "{} accuracy check(s) failed: {}",
                    failed.len(),
                    failed.join("; ")
                )));
            }
        }
        Command::Run {
            scenario,
            output,
            duration,
            dt,
            counts_json,
            live,
            live_wait,
            yes,
            allow_unresolved,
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
            let (stop, which) = stop_on_signals();
            let opts = commands::run::RunOptions {
                output,
                duration_s: duration,
                dt_s: dt,
                progress: true,
                counts_json,
                live,
                follow_symlinks: follow,
                yes,
                allow_unresolved,
            };
            let report = match commands::run::run(&s, &opts, Some(&stop)) {
                // stopped during setup: no file, the signal's exit code
                Err(CommandError::Interrupted) => {
                    let sig = which.load(std::sync::atomic::Ordering::SeqCst) as i32;
                    eprintln!(
                        "interrupted by {} during setup: no file written",
                        signal_name(sig)
                    );
                    return Err(CommandError::InterruptedBy(sig));
                }
                r => r?,
            };
            out!("{}", commands::run::summary(&report));
            if report.stats.interrupted {
                let sig = which.load(std::sync::atomic::Ordering::SeqCst) as i32;
                eprintln!(
                    "interrupted by {}: the file is finished and marked incomplete",
                    signal_name(sig)
                );
                return Err(CommandError::InterruptedBy(sig));
            }
        }
        Command::Xt {
            file,
            from,
            to,
            output,
        } => {
            // the window first (no file is touched for a bad one), then the output: the
            // default folder out/ is created, a folder the user names must exist
            if !(from.is_finite() && to.is_finite() && from >= 0.0 && from < to) {
                return Err(CommandError::Usage {
                    flag: "--from/--to".into(),
                    value: format!("{from} .. {to}"),
                    allowed: "both finite, 0 <= from < to (seconds)".into(),
                });
            }
            if output == std::path::Path::new("out/xt.svg") {
                std::fs::create_dir_all("out")
                    .map_err(|e| CommandError::Io(format!("cannot create out/: {e}")))?;
            }
            commands::check_output_path("--output", &output)?;
            let w = dthsim::output::xt::read_window(&file, from, to).map_err(CommandError::Io)?;
            let title = format!(
                "Stress over depth and time, {}, {from} .. {to} s",
                file.display()
            );
            dthsim::output::xt::write_svg(&w, &output, &title).map_err(CommandError::Io)?;
            outln!(
                "x-t diagram written to {} ({} snapshots x {} nodes, max |stress| {:.6} MPa)",
                output.display(),
                w.t_s.len(),
                w.depth_m.len(),
                w.max_abs_pa * 1e-6
            );
        }
        Command::Calibrate {
            scenario,
            evaluations,
            csv,
            plot,
            fit_bit_mass,
            no_fit,
        } => {
            if !(10..=100_000).contains(&evaluations) {
                return Err(CommandError::Usage {
                    flag: "--evaluations".into(),
                    value: evaluations.to_string(),
                    allowed: "must be an integer in 10..=100000".into(),
                });
            }
            let s = Scenario::load(&scenario)?;
            let (csv, plot) = claim_pair(&s, &csv, &plot, follow)?;
            let c = commands::calibrate::calibrate(
                &s,
                evaluations,
                if no_fit {
                    commands::calibrate::Fit::None
                } else if fit_bit_mass {
                    commands::calibrate::Fit::StiffnessesAndBitMass
                } else {
                    commands::calibrate::Fit::Stiffnesses
                },
            )?;
            out!("{}", commands::calibrate::report(&c));
            if let Some(p) = csv {
                let shown = p.path().to_path_buf();
                commands::calibrate::write_csv_to(&c, p)?;
                outln!("fitted blow written to {}", shown.display());
            }
            if let Some(p) = plot {
                commands::calibrate::write_plot(&c, p.write_path())?;
                let shown = p.path().to_path_buf();
                p.commit("the calibration plot")?;
                outln!("plot written to {}", shown.display());
            }
        }
    }
    Ok(())
}

/// The signals that end a run cleanly (the file is finished and marked interrupted): SIGINT,
/// SIGTERM, SIGHUP and SIGQUIT. The first sets the stop flag and records which signal it was
/// (the exit code is 128 + its number); a second one of them ends the process at once (exit 1)
/// if the run has not stopped yet, so a setup stage that does not poll can still be left.
fn stop_on_signals() -> (
    dthsim::solver::StopFlag,
    std::sync::Arc<std::sync::atomic::AtomicUsize>,
) {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGQUIT, SIGTERM};
    let stop: dthsim::solver::StopFlag = Default::default();
    let which = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    for sig in [SIGINT, SIGTERM, SIGHUP, SIGQUIT] {
        // Registration only fails for forbidden signals (SIGKILL, ...); these are allowed.
        // The order matters: the conditional shutdown sees the flag before this signal sets it.
        let _ = signal_hook::flag::register_conditional_shutdown(sig, 1, stop.clone());
        let _ = signal_hook::flag::register(sig, stop.clone());
        let _ = signal_hook::flag::register_usize(sig, which.clone(), sig as usize);
    }
    (stop, which)
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        signal_hook::consts::SIGINT => "SIGINT",
        signal_hook::consts::SIGTERM => "SIGTERM",
        signal_hook::consts::SIGHUP => "SIGHUP",
        signal_hook::consts::SIGQUIT => "SIGQUIT",
        _ => "a signal",
    }
}

/// The `--csv` and `--plot` outputs of `impulse` and `calibrate`, checked against the scenario's
/// inputs and each other before any work.
type OutputPair = (
    Option<dthsim::output::safe::PendingFile>,
    Option<dthsim::output::safe::PendingFile>,
);

fn claim_pair(
    s: &Scenario,
    csv: &Option<PathBuf>,
    plot: &Option<PathBuf>,
    follow: bool,
) -> Result<OutputPair, CommandError> {
    let mut claimed = commands::outputs::scenario_inputs(s);
    let mut claim = |flag: &str, p: &Option<PathBuf>| {
        p.as_ref()
            .map(|p| commands::outputs::claim_output(flag, p, &mut claimed, follow))
            .transpose()
    };
    let csv = claim("--csv", csv)?;
    let plot = claim("--plot", plot)?;
    Ok((csv, plot))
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
