//! `dthsim xt FILE --from A --to B [-o OUT]`: the x-t diagram (stress over depth and time) of a
//! window of a run's MCAP file ([`crate::output::xt`]).

use std::path::Path;

use super::{CommandError, Print};

/// The default output of `xt` (its folder `out/` is created when missing).
pub const DEFAULT_XT_OUTPUT: &str = "out/xt.svg";

/// Writes the x-t diagram of `file` over `[from, to]` s to `output` and prints its size.
pub fn xt(
    file: &Path,
    from: f64,
    to: f64,
    output: &Path,
    print: Print,
) -> Result<(), CommandError> {
    // the window first (no file is touched for a bad one), then the output: the
    // default folder out/ is created, a folder the user names must exist
    if !(from.is_finite() && to.is_finite() && from >= 0.0 && from < to) {
        return Err(CommandError::Usage {
            flag: "--from/--to".into(),
            value: format!("{from} .. {to}"),
            allowed: "both finite, 0 <= from < to (seconds)".into(),
        });
    }
    if output == Path::new(DEFAULT_XT_OUTPUT) {
        std::fs::create_dir_all("out")
            .map_err(|e| CommandError::Io(format!("cannot create out/: {e}")))?;
    }
    super::check_output_path("--output", output)?;
    let w = crate::output::xt::read_window(file, from, to).map_err(CommandError::Io)?;
    let title = format!(
        "Stress over depth and time, {}, {from} .. {to} s",
        file.display()
    );
    crate::output::xt::write_svg(&w, output, &title).map_err(CommandError::Io)?;
    print(&format!(
        "x-t diagram written to {} ({} snapshots x {} nodes, max |stress| {:.6} MPa)\n",
        output.display(),
        w.t_s.len(),
        w.depth_m.len(),
        w.max_abs_pa * 1e-6
    ));
    Ok(())
}
