//! `dthsim recover FILE -o OUT`: an MCAP file left unfinished by a crash rewritten into a valid
//! indexed file ([`crate::output::recover`]).

use std::path::Path;

use super::{CommandError, Print};

/// Recovers `file` into `output` and prints what was kept.
pub fn recover(
    file: &Path,
    output: &Path,
    follow_symlinks: bool,
    print: Print,
) -> Result<(), CommandError> {
    let mut claimed = vec![crate::output::safe::Claimed::new("the input file", file)];
    let pending = super::outputs::claim_output("-o", output, &mut claimed, follow_symlinks)?;
    let r = crate::output::recover::recover(file, pending).map_err(CommandError::Io)?;
    let counts: Vec<String> = r.counts.iter().map(|(k, v)| format!("{k} {v}")).collect();
    print(&format!(
        "recovered {} into {}: messages up to t = {:.6} s ({}); {}\n",
        file.display(),
        output.display(),
        r.last_ns as f64 * 1e-9,
        counts.join(", "),
        match &r.stopped {
            Some(why) => format!("reading stopped at the first incomplete record ({why})"),
            None => "the input was complete".to_string(),
        }
    ));
    Ok(())
}
