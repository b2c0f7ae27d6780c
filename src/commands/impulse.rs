//! `dthsim impulse SCENARIO [-n N] [--csv F] [--plot F]`: the excitation's mean force,
//! harmonics, peak and impulse per blow ([`crate::excitation::impulse_report`]), with the
//! spectrum as CSV and an SVG plot of the pulse and its Fourier synthesis.

use std::path::PathBuf;

use super::{CommandError, Print};

/// Largest number of harmonics `--harmonics` accepts.
pub const MAX_HARMONICS: usize = 1_000_000;

/// Prints the impulse report of `scenario` with `harmonics` terms and writes the optional
/// spectrum CSV and pulse plot (both checked before any work).
pub fn impulse(
    scenario: &std::path::Path,
    harmonics: usize,
    csv: &Option<PathBuf>,
    plot: &Option<PathBuf>,
    follow_symlinks: bool,
    print: Print,
) -> Result<(), CommandError> {
    if harmonics == 0 || harmonics > MAX_HARMONICS {
        return Err(CommandError::Usage {
            flag: "--harmonics".into(),
            value: harmonics.to_string(),
            allowed: "must be an integer in 1..=1000000".into(),
        });
    }
    let s = crate::scenario::Scenario::load(scenario)?;
    let (csv, plot) = super::outputs::claim_pair(&s, csv, plot, follow_symlinks)?;
    let report = crate::excitation::impulse_report(&s.excitation, harmonics)?;
    print(&report.to_string());
    if let Some(p) = csv {
        crate::excitation::write_spectrum_csv(&report.series, p.write_path())?;
        let shown = p.path().to_path_buf();
        p.commit("the spectrum CSV")?;
        print(&format!("spectrum written to {}\n", shown.display()));
    }
    if let Some(p) = plot {
        crate::excitation::write_pulse_plot(&s.excitation, harmonics, p.write_path())?;
        let shown = p.path().to_path_buf();
        p.commit("the pulse plot")?;
        print(&format!("plot written to {}\n", shown.display()));
    }
    Ok(())
}
