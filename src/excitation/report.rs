//! What `dthsim impulse` prints and writes: the pulse's characteristic numbers, its Fourier
//! spectrum (Eq. 23a-d: `a0`, `a_n`, `b_n`, amplitude `A_n = sqrt(a_n^2 + b_n^2)`, phase
//! `phi_n = atan2(b_n, a_n)` so that each term is `A_n cos(n w t - phi_n)`), a spectrum CSV and
//! an SVG figure in the manner of the paper's Figures 4 to 6 (pulse and N-term synthesis).

use std::fmt;
use std::io::Write as _;
use std::path::Path;

use super::error::ExcitationError;
use super::history::{Excitation, History};
use super::series::FourierSeries;

/// Harmonics used by `dthsim impulse` when `--harmonics` is not given (the paper's 1000).
pub const DEFAULT_HARMONICS: usize = 1000;

/// Samples per period of the highest harmonic when a non-polynomial history is searched for
/// its peak and zero crossings (then refined to f64 resolution by golden section/bisection).
const SAMPLES_PER_CYCLE: usize = 16;
/// Minimum number of samples for that search.
const MIN_SAMPLES: usize = 4096;
/// Refinement iterations: each shrinks the bracket by at least 0.618; 200 is far past f64.
const REFINE_STEPS: usize = 200;
/// Harmonics always listed by the text report, besides those up to 10.
const LISTED_HARMONICS: [usize; 8] = [20, 50, 100, 200, 500, 1000, 2000, 5000];
/// Zero crossings listed in full by the text report.
const LISTED_CROSSINGS: usize = 8;

/// One line of the spectrum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarmonicLine {
    /// Harmonic number `n >= 1`.
    pub n: usize,
    /// Frequency `n / T` in Hz.
    pub frequency_hz: f64,
    /// Cosine coefficient in newtons.
    pub a_n: f64,
    /// Sine coefficient in newtons.
    pub b_n: f64,
    /// Amplitude `sqrt(a_n^2 + b_n^2)` in newtons.
    pub amplitude_n: f64,
    /// Phase `atan2(b_n, a_n)` in radians.
    pub phase_rad: f64,
}

/// Everything `dthsim impulse` reports about a periodic force history.
#[derive(Debug, Clone, PartialEq)]
pub struct ImpulseReport {
    /// One-line description of the history.
    pub description: String,
    /// Period `T` in seconds.
    pub period_s: f64,
    /// Pulse duration (end of the last nonzero part) in seconds.
    pub pulse_duration_s: f64,
    /// Computed mean force `a0` in newtons.
    pub a0_n: f64,
    /// `a0` as printed in the paper (only for the paper's pulse), newtons.
    pub a0_printed_in_paper_n: Option<f64>,
    /// The Fourier series with the requested number of harmonics.
    pub series: FourierSeries,
    /// Largest force in newtons.
    pub peak_force_n: f64,
    /// Time of the largest force within the period, seconds.
    pub peak_time_s: f64,
    /// `int F dt` per blow (one period), N s.
    pub impulse_per_blow_n_s: f64,
    /// Times where `F` changes sign within one period (continuous crossings only), seconds.
    pub zero_crossings_s: Vec<f64>,
}

impl ImpulseReport {
    /// Spectrum line of harmonic `n` (`1 <= n <= N`).
    pub fn harmonic(&self, n: usize) -> Option<HarmonicLine> {
        let (a_n, b_n) = self.series.coefficient(n)?;
        Some(HarmonicLine {
            n,
            frequency_hz: n as f64 / self.period_s,
            a_n,
            b_n,
            amplitude_n: a_n.hypot(b_n),
            phase_rad: b_n.atan2(a_n),
        })
    }
}

/// Builds the report with `harmonics` terms; error for a one-shot history.
pub fn impulse_report(
    exc: &Excitation,
    harmonics: usize,
) -> Result<ImpulseReport, ExcitationError> {
    let series = exc.fourier(harmonics)?;
    let period_s = series.period_s();
    let (peak_time_s, peak_force_n, zero_crossings_s) = match exc.history() {
        History::Piecewise(p) => {
            let (t, f) = p.peak().unwrap_or((0.0, 0.0));
            (t, f, p.zero_crossings_s())
        }
        History::HalfSine {
            amplitude_n,
            duration_s,
            ..
        } => {
            if *amplitude_n > 0.0 {
                (0.5 * duration_s, *amplitude_n, Vec::new())
            } else {
                (*duration_s, 0.0, Vec::new())
            }
        }
        History::Synthesis { series: s, .. } => {
            let samples = (SAMPLES_PER_CYCLE * s.harmonics()).max(MIN_SAMPLES);
            sampled_peak_and_crossings(|t| s.eval(t), period_s, samples)
        }
    };
    Ok(ImpulseReport {
        description: exc.describe(),
        period_s,
        pulse_duration_s: exc.pulse_duration_s(),
        a0_n: series.a0,
        a0_printed_in_paper_n: exc.a0_printed_in_paper_n(),
        series,
        peak_force_n,
        peak_time_s,
        impulse_per_blow_n_s: exc.impulse_per_period_n_s(),
        zero_crossings_s,
    })
}

/// Peak `(t, F)` and sign changes of a smooth periodic `f` on `[0, T)`, from `samples`
/// uniform samples refined by golden section (peak) and bisection (crossings).
fn sampled_peak_and_crossings(
    f: impl Fn(f64) -> f64,
    period_s: f64,
    samples: usize,
) -> (f64, f64, Vec<f64>) {
    let dt = period_s / samples as f64;
    let mut best = (0.0, f(0.0), 0usize);
    let mut crossings = Vec::new();
    let mut prev = best.1;
    for i in 1..=samples {
        let t = i as f64 * dt;
        let v = f(t);
        if i < samples && v > best.1 {
            best = (t, v, i);
        }
        if (prev < 0.0 && v > 0.0) || (prev > 0.0 && v < 0.0) {
            let (mut lo, mut hi) = (t - dt, t);
            let lo_negative = prev < 0.0;
            for _ in 0..REFINE_STEPS {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if (f(mid) < 0.0) == lo_negative {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            crossings.push(0.5 * (lo + hi));
        }
        prev = v;
    }
    // Golden-section refinement of the maximum in the bracket around the best sample.
    let (mut a, mut b) = (best.0 - dt, best.0 + dt);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..REFINE_STEPS {
        if b - a <= 4.0 * f64::EPSILON * b.abs().max(dt) {
            break;
        }
        let (x1, x2) = (b - g * (b - a), a + g * (b - a));
        if f(x1) > f(x2) {
            b = x2;
        } else {
            a = x1;
        }
    }
    let t = 0.5 * (a + b);
    let v = f(t);
    let (t, v) = if v > best.1 { (t, v) } else { (best.0, best.1) };
    (t.rem_euclid(period_s), v, crossings)
}

impl fmt::Display for ImpulseReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "excitation: {}", self.description)?;
        writeln!(
            f,
            "  period T              {:.6} ms ({:.6} Hz)",
            self.period_s * 1e3,
            1.0 / self.period_s
        )?;
        writeln!(
            f,
            "  pulse duration        {:.6} ms",
            self.pulse_duration_s * 1e3
        )?;
        writeln!(
            f,
            "  peak force            {:.3} kN at t = {:.4} ms",
            self.peak_force_n * 1e-3,
            self.peak_time_s * 1e3
        )?;
        writeln!(
            f,
            "  impulse per blow      {:.3} N s",
            self.impulse_per_blow_n_s
        )?;
        let listed: Vec<String> = self
            .zero_crossings_s
            .iter()
            .take(LISTED_CROSSINGS)
            .map(|t| format!("{:.2} us", t * 1e6))
            .collect();
        let more = self.zero_crossings_s.len().saturating_sub(LISTED_CROSSINGS);
        writeln!(
            f,
            "  zero crossings        {}{}",
            if listed.is_empty() {
                "none".to_string()
            } else {
                listed.join(", ")
            },
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        )?;
        write!(f, "  a0 (Eq. 23b)          {:.2} N computed", self.a0_n)?;
        match self.a0_printed_in_paper_n {
            Some(p) => writeln!(
                f,
                "; {p:.1} N printed in the paper (computed/printed - 1 = {:+.2} %)",
                100.0 * (self.a0_n / p - 1.0)
            )?,
            None => writeln!(f)?,
        }
        let n_max = self.series.harmonics();
        writeln!(
            f,
            "harmonics, N = {n_max} (a_n cos(n w t) + b_n sin(n w t) = A_n cos(n w t - phi_n)):"
        )?;
        writeln!(
            f,
            "  {:>6} {:>12} {:>14} {:>14} {:>14} {:>10}",
            "n", "f (Hz)", "a_n (N)", "b_n (N)", "A_n (N)", "phi_n (deg)"
        )?;
        let listed = (1..=n_max.min(10)).chain(
            LISTED_HARMONICS
                .into_iter()
                .filter(|&n| n > 10 && n <= n_max),
        );
        for n in listed {
            if let Some(h) = self.harmonic(n) {
                writeln!(
                    f,
                    "  {:>6} {:>12.1} {:>14.4} {:>14.4} {:>14.4} {:>10.3}",
                    h.n,
                    h.frequency_hz,
                    h.a_n,
                    h.b_n,
                    h.amplitude_n,
                    h.phase_rad.to_degrees()
                )?;
            }
        }
        Ok(())
    }
}

/// Writes the spectrum as CSV: `n,frequency_hz,a_n_newton,b_n_newton,amplitude_newton,phase_deg`
/// (the cosine and sine coefficients and the amplitude `A_n` in newtons, the phase `phi_n` in
/// degrees as `dthsim impulse` prints it), the row `n = 0` holding `a0`.
pub fn write_spectrum_csv(series: &FourierSeries, path: &Path) -> Result<(), ExcitationError> {
    let write_err = |source| ExcitationError::Write {
        path: path.to_path_buf(),
        what: "spectrum CSV",
        source,
    };
    let file = std::fs::File::create(path).map_err(write_err)?;
    let mut out = std::io::BufWriter::new(file);
    let period = series.period_s();
    let body = (|| -> std::io::Result<()> {
        writeln!(
            out,
            "n,frequency_hz,a_n_newton,b_n_newton,amplitude_newton,phase_deg"
        )?;
        writeln!(
            out,
            "0,0,{:e},0,{:e},{}",
            series.a0,
            series.a0.abs(),
            if series.a0 < 0.0 { 180.0 } else { 0.0 }
        )?;
        for (k, (&a, &b)) in series.a.iter().zip(&series.b).enumerate() {
            let n = k + 1;
            writeln!(
                out,
                "{n},{:e},{a:e},{b:e},{:e},{:e}",
                n as f64 / period,
                a.hypot(b),
                b.atan2(a).to_degrees()
            )?;
        }
        out.flush()
    })();
    body.map_err(write_err)
}

/// Points per curve of the pulse plot.
const PLOT_POINTS: usize = 4000;

/// Writes an SVG figure like the paper's Figures 4 to 6: top, two periods of the force (Fig. 5);
/// bottom, one pulse (Fig. 4) with its `harmonics`-term Fourier synthesis overlaid (Fig. 6).
/// A one-shot history is drawn alone (no synthesis).
pub fn write_pulse_plot(
    exc: &Excitation,
    harmonics: usize,
    path: &Path,
) -> Result<(), ExcitationError> {
    let series = match exc.period_s() {
        Some(_) => Some(exc.fourier(harmonics)?),
        None => None,
    };
    draw_pulse_plot(exc, series.as_ref(), path).map_err(|e| ExcitationError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

type Curve = Vec<(f64, f64)>;

/// `(t in ms, F in kN)` samples of `f` on `[t0, t1]` seconds.
fn sample_curve(f: impl Fn(f64) -> f64, t0: f64, t1: f64, points: usize) -> Curve {
    (0..=points)
        .map(|i| {
            let t = t0 + (t1 - t0) * i as f64 / points as f64;
            (t * 1e3, f(t) * 1e-3)
        })
        .collect()
}

fn draw_pulse_plot(
    exc: &Excitation,
    series: Option<&FourierSeries>,
    path: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    use plotters::prelude::*;

    let d = exc.pulse_duration_s().max(f64::MIN_POSITIVE);
    let root = SVGBackend::new(path, (1000, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let title = match series {
        Some(s) => format!(
            "Impact force F(t) (Eq. 22) and its {}-term Fourier synthesis (Eq. 23a)",
            s.harmonics()
        ),
        None => "Impact force F(t)".to_string(),
    };
    let root = root.titled(&title, ("sans-serif", 24))?;
    let (upper, lower) = root.split_vertically(400);

    let mut panels: Vec<(
        DrawingArea<SVGBackend, plotters::coord::Shift>,
        String,
        f64,
        f64,
    )> = Vec::new();
    if let Some(period) = exc.period_s() {
        panels.push((
            upper,
            format!("two periods, T = {} ms", period * 1e3),
            0.0,
            2.0 * period,
        ));
    } else {
        panels.push((upper, "whole history".to_string(), 0.0, 1.2 * d));
    }
    panels.push((lower, "one pulse".to_string(), -0.15 * d, 1.15 * d));

    for (area, caption, t0, t1) in panels {
        let pulse = sample_curve(|t| exc.force(t), t0, t1, PLOT_POINTS);
        let synth = series.map(|s| sample_curve(|t| s.eval(t), t0, t1, PLOT_POINTS));
        let (mut lo, mut hi) = (0.0f64, 0.0f64);
        for &(_, v) in pulse.iter().chain(synth.iter().flatten()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        let pad = 0.06 * (hi - lo).max(1e-9);
        let mut chart = ChartBuilder::on(&area)
            .caption(caption, ("sans-serif", 18))
            .margin(12)
            .margin_right(30)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(t0 * 1e3..t1 * 1e3, (lo - pad)..(hi + pad))?;
        chart
            .configure_mesh()
            .x_desc("time t (ms)")
            .y_desc("force F (kN)")
            .label_style(("sans-serif", 14))
            .draw()?;
        chart
            .draw_series(LineSeries::new(pulse, BLUE.stroke_width(2)))?
            .label("F(t)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        if let (Some(points), Some(s)) = (synth, series) {
            chart
                .draw_series(LineSeries::new(points, RED.stroke_width(1)))?
                .label(format!("Fourier synthesis, N = {}", s.harmonics()))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(1)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()?;
    }
    root.present()?;
    Ok(())
}
