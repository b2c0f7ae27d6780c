//! The `dthsim` command-line interface.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use dthsim::commands::{self, CommandError};
use dthsim::scenario::Scenario;

/// dthsim: axial vibration of a down-the-hole hammer drill string (Bu et al. 2016).
#[derive(Parser)]
#[command(name = "dthsim", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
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
        /// Short runs (1 s per case): references and transient only, for a quick check.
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
    },
    /// Fit the rock and contact stiffnesses of the scenario's [contact] model so that the force
    /// on the string matches the target pulse (the scenario's excitation, default Eq. 22).
    Calibrate {
        /// Scenario file (TOML) with bottom.kind = "contact".
        scenario: PathBuf,
        /// Largest number of single-blow simulations.
        #[arg(long, default_value_t = 400)]
        evaluations: usize,
    },
}

fn run(cli: Cli) -> Result<(), CommandError> {
    match cli.command {
        Command::Modes { scenario, count } => {
            let s = Scenario::load(&scenario)?;
            print!("{}", commands::modes::modes_report(&s, count)?);
        }
        Command::Check { scenario } => {
            let s = Scenario::load(&scenario)?;
            print!("{}", commands::modes::check_report(&s)?);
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
            let report = dthsim::excitation::impulse_report(&s.excitation, harmonics)?;
            print!("{report}");
            if let Some(p) = csv {
                dthsim::excitation::write_spectrum_csv(&report.series, &p)?;
                println!("spectrum written to {}", p.display());
            }
            if let Some(p) = plot {
                dthsim::excitation::write_pulse_plot(&s.excitation, harmonics, &p)?;
                println!("plot written to {}", p.display());
            }
        }
        Command::Validate { quick, out } => {
            let t0 = std::time::Instant::now();
            let dir = out.unwrap_or_else(|| {
                PathBuf::from(if quick {
                    "out/validation-quick"
                } else {
                    "validation"
                })
            });
            let scenarios = dthsim::validation::paper_scenarios()?;
            let results =
                dthsim::validation::run_all(&scenarios, quick).map_err(CommandError::Validation)?;
            let cmd = format!(
                "cargo run --release -- validate{}",
                if quick { " --quick" } else { "" }
            );
            let report = dthsim::validation::write_report(
                &results,
                &dir,
                quick,
                &cmd,
                t0.elapsed().as_secs_f64(),
            )
            .map_err(CommandError::Validation)?;
            let path = dir.join("report.md");
            std::fs::write(&path, &report).map_err(|e| {
                CommandError::Validation(format!("{}: cannot write: {e}", path.display()))
            })?;
            print!("{report}");
            println!("report written to {}", path.display());
        }
        Command::Run {
            scenario,
            output,
            duration,
            dt,
            counts_json,
        } => {
            let s = Scenario::load(&scenario)?;
            let stop: dthsim::solver::StopFlag = Default::default();
            for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
                // Registration only fails for forbidden signals; these two are allowed.
                let _ = signal_hook::flag::register(sig, stop.clone());
            }
            let opts = commands::run::RunOptions {
                output,
                duration_s: duration,
                dt_s: dt,
                progress: true,
            };
            let report = commands::run::run(&s, &opts, Some(&stop))?;
            print!("{}", commands::run::summary(&report));
            if let Some(p) = counts_json {
                std::fs::write(&p, commands::run::counts_json(&report.counts)).map_err(|e| {
                    CommandError::Usage {
                        flag: "--counts-json".into(),
                        value: p.display().to_string(),
                        allowed: format!("must be a writable file ({e})"),
                    }
                })?;
            }
            if report.stats.interrupted {
                eprintln!("interrupted by a signal: the file is finished and marked incomplete");
                return Err(CommandError::Interrupted);
            }
        }
        Command::Calibrate {
            scenario,
            evaluations,
        } => {
            let s = Scenario::load(&scenario)?;
            let c = commands::calibrate::calibrate(&s, evaluations.clamp(10, 100_000))?;
            print!("{}", commands::calibrate::report(&c));
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
