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
    /// Validate a scenario and print the derived model.
    Check {
        /// Scenario file (TOML).
        scenario: PathBuf,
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
