//! `dthsim run` under the process's signals: SIGINT, SIGTERM, SIGHUP and SIGQUIT end a run
//! cleanly (the file is finished and marked interrupted) with exit code 128 + the signal's
//! number. The run itself is [`super::run::run`].

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use super::run::{run, summary, RunOptions};
use super::{CommandError, Print};
use crate::scenario::Scenario;

/// Runs `s` with the stop flag raised by the signals above and prints the summary; a run
/// stopped by a signal (during setup or in the time loop) is [`CommandError::InterruptedBy`].
pub fn run_until_signalled(
    s: &Scenario,
    opts: &RunOptions,
    print: Print,
) -> Result<(), CommandError> {
    let (stop, which) = stop_on_signals();
    let report = match run(s, opts, Some(&stop)) {
        // stopped during setup: no file, the signal's exit code
        Err(CommandError::Interrupted) => {
            let sig = which.load(Ordering::SeqCst) as i32;
            eprintln!(
                "interrupted by {} during setup: no file written",
                signal_name(sig)
            );
            return Err(CommandError::InterruptedBy(sig));
        }
        r => r?,
    };
    print(&summary(&report));
    if report.stats.interrupted {
        let sig = which.load(Ordering::SeqCst) as i32;
        eprintln!(
            "interrupted by {}: the file is finished and marked incomplete",
            signal_name(sig)
        );
        return Err(CommandError::InterruptedBy(sig));
    }
    Ok(())
}

/// The signals that end a run cleanly (the file is finished and marked interrupted): SIGINT,
/// SIGTERM, SIGHUP and SIGQUIT. The first sets the stop flag and records which signal it was
/// (the exit code is 128 + its number); a second one of them ends the process at once (exit 1)
/// if the run has not stopped yet, so a setup stage that does not poll can still be left.
fn stop_on_signals() -> (crate::solver::StopFlag, Arc<AtomicUsize>) {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGQUIT, SIGTERM};
    let stop: crate::solver::StopFlag = Default::default();
    let which = Arc::new(AtomicUsize::new(0));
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
