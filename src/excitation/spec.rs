//! The `[excitation]` table of a scenario file (serde boundary) and its validation into an
//! [`Excitation`]. The default is the paper's fitted pulse (Eq. 22) with its printed
//! coefficients, `tau = 0.35 ms`, `T = 0.05 s`.

use std::path::{Path, PathBuf};

use super::error::ExcitationError;
use super::history::{Excitation, History};
use super::series::{PiecewisePolynomial, PolyPiece};
use super::tabulated::{linear_interpolant, parse_force_table};

/// The paper's quartic (Eq. 22) in ascending powers of `t`, newtons per s^k:
/// `F = -22086.49 + 1.35e10 t - 9.08e13 t^2 + 2.13e17 t^3 - 1.81e20 t^4`.
pub const PAPER_COEFFICIENTS: [f64; 5] = [-22086.49, 1.35e10, -9.08e13, 2.13e17, -1.81e20];
/// The paper's pulse duration `tau` in seconds.
pub const PAPER_TAU_S: f64 = 3.5e-4;
/// The paper's impact period `T` in seconds (20 Hz).
pub const PAPER_PERIOD_S: f64 = 0.05;
/// `a0` as printed in the paper (Eq. 23b) in newtons; the printed polynomial gives 2608.30 N
/// (docs/physics.md §3, erratum 23b).
pub const PAPER_A0_PRINTED_N: f64 = 2762.9;
/// Largest number of harmonics accepted for a Fourier synthesis.
pub const MAX_HARMONICS: usize = 1_000_000;

fn paper_coefficients() -> Vec<f64> {
    PAPER_COEFFICIENTS.to_vec()
}
fn paper_tau_s() -> f64 {
    PAPER_TAU_S
}
fn paper_period_s() -> f64 {
    PAPER_PERIOD_S
}

/// The `[excitation]` table: the force history `F(t)` at the bottom of the string. Selected by
/// `kind`; all keys carry SI units in their names; times are within one period and start at
/// `t = 0` (the first blow). A positive force acts along `+x` (see the module doc).
///
/// * `kind = "paper"` (the default): the paper's fitted pulse, Eq. (22).
///   - `coefficients`: polynomial in ascending powers of `t`, N/s^k (default: the printed
///     quartic, [`PAPER_COEFFICIENTS`]); every value finite, at least one.
///   - `tau_s`: pulse duration, `0 < tau_s < period_s` (default 3.5e-4).
///   - `period_s`: impact period `T > 0` (default 0.05).
///   - `positive_part_only`: keep only `max(F, 0)`, the paper's "effective impact"
///     (default `false`: the polynomial as printed, which dips below zero at both ends).
/// * `kind = "piecewise_polynomial"`: any piecewise polynomial.
///   - `pieces`: array of tables `[[excitation.pieces]]` with `t_start_s`, `t_end_s` and
///     `coefficients` (ascending powers of the LOCAL time `t - t_start_s`, N/s^k). Pieces are
///     in increasing, non-overlapping order with `0 <= t_start_s < t_end_s`; zero between.
///     Keys in messages are 0-based: `excitation.pieces[0].t_end_s`.
///   - `period_s`: period `T >= ` the last `t_end_s`; absent = one-shot.
///   - `positive_part_only`: as for `paper` (default `false`).
/// * `kind = "half_sine"`: `amplitude_n * sin(pi t / duration_s)` on `[0, duration_s)`.
///   - `amplitude_n` (finite), `duration_s > 0`, `period_s >= duration_s` (absent = one-shot).
/// * `kind = "rectangular"`: `amplitude_n` on `[0, duration_s)`; keys as for `half_sine`.
/// * `kind = "trapezoidal"`: linear rise over `rise_s`, plateau `amplitude_n` for `hold_s`,
///   linear fall over `fall_s` (each `>= 0`, sum `> 0`); `period_s >=` the sum (absent =
///   one-shot).
/// * `kind = "csv"`: tabulated `(time_s, force_n)` rows, linearly interpolated (format in
///   [`super::tabulated`]).
///   - `path`: CSV file, relative to the scenario file's directory.
///   - `periodic`: repeat the table (default `false`: one-shot, zero after the last row).
///   - `period_s`: only with `periodic = true`; `>=` the last time (default: the last time).
/// * `kind = "fourier"`: the `harmonics`-term Fourier synthesis (Eq. 23a) of the periodic
///   history in the sub-table `of` (`[excitation.of]`, default: the paper's pulse);
///   `1 <= harmonics <= 1e6`.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ExcitationSpec {
    /// The paper's fitted pulse (Eq. 22).
    Paper {
        /// Ascending powers of `t`, N/s^k.
        #[serde(default = "paper_coefficients")]
        coefficients: Vec<f64>,
        /// Pulse duration in seconds.
        #[serde(default = "paper_tau_s")]
        tau_s: f64,
        /// Impact period in seconds.
        #[serde(default = "paper_period_s")]
        period_s: f64,
        /// Keep only `max(F, 0)`.
        #[serde(default)]
        positive_part_only: bool,
    },
    /// Any piecewise polynomial.
    PiecewisePolynomial {
        /// The pieces, in increasing time order.
        pieces: Vec<PieceSpec>,
        /// Period in seconds; `None` = one-shot.
        period_s: Option<f64>,
        /// Keep only `max(F, 0)`.
        #[serde(default)]
        positive_part_only: bool,
    },
    /// A half-sine pulse.
    HalfSine {
        /// Peak force in newtons.
        amplitude_n: f64,
        /// Pulse duration in seconds.
        duration_s: f64,
        /// Period in seconds; `None` = one-shot.
        period_s: Option<f64>,
    },
    /// A rectangular pulse.
    Rectangular {
        /// Force in newtons.
        amplitude_n: f64,
        /// Pulse duration in seconds.
        duration_s: f64,
        /// Period in seconds; `None` = one-shot.
        period_s: Option<f64>,
    },
    /// A trapezoidal pulse.
    Trapezoidal {
        /// Plateau force in newtons.
        amplitude_n: f64,
        /// Rise time in seconds.
        rise_s: f64,
        /// Plateau duration in seconds.
        hold_s: f64,
        /// Fall time in seconds.
        fall_s: f64,
        /// Period in seconds; `None` = one-shot.
        period_s: Option<f64>,
    },
    /// A tabulated CSV history, linearly interpolated.
    Csv {
        /// CSV file, relative to the scenario file's directory.
        path: PathBuf,
        /// Repeat the table.
        #[serde(default)]
        periodic: bool,
        /// Period in seconds (only with `periodic`); default the last time.
        period_s: Option<f64>,
    },
    /// Fourier synthesis with `harmonics` terms of another periodic history.
    Fourier {
        /// Number of harmonics `N`, `1..=`[`MAX_HARMONICS`]. Signed on purpose: the enum is
        /// internally tagged, so serde buffers the table and a type error (a negative value
        /// into an unsigned field) would lose its key path; a signed field takes any TOML
        /// integer and [`ExcitationSpec::build`] names `excitation.harmonics` and the value.
        harmonics: i64,
        /// The history to synthesise.
        #[serde(default)]
        of: Box<ExcitationSpec>,
    },
}

/// One piece of a `piecewise_polynomial` history.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PieceSpec {
    /// Start of the piece in seconds.
    pub t_start_s: f64,
    /// End of the piece in seconds.
    pub t_end_s: f64,
    /// Ascending powers of the local time `t - t_start_s`, N/s^k.
    pub coefficients: Vec<f64>,
}

impl Default for ExcitationSpec {
    fn default() -> Self {
        ExcitationSpec::Paper {
            coefficients: paper_coefficients(),
            tau_s: PAPER_TAU_S,
            period_s: PAPER_PERIOD_S,
            positive_part_only: false,
        }
    }
}

/// Where a spec comes from: the scenario file (for messages and for resolving relative CSV
/// paths) and the key path of the table (`"excitation"`).
#[derive(Debug, Clone, Copy)]
pub struct SpecContext<'a> {
    /// Scenario file.
    pub file: &'a Path,
    /// Key path of the excitation table, e.g. `excitation`.
    pub key_prefix: &'a str,
}

impl SpecContext<'_> {
    fn key(&self, name: &str) -> String {
        format!("{}.{name}", self.key_prefix)
    }

    fn invalid(
        &self,
        key: String,
        value: impl ToString,
        allowed: impl Into<String>,
    ) -> ExcitationError {
        ExcitationError::InvalidValue {
            file: self.file.to_path_buf(),
            key,
            value: crate::scenario::bounds::one_line(value.to_string()),
            allowed: crate::scenario::bounds::one_line(allowed.into()),
        }
    }

    /// The magnitude window of [`crate::scenario::bounds`] (subnormal and absurd refused).
    fn magnitude(&self, name: &str, v: f64, sign: &str) -> Result<f64, ExcitationError> {
        match crate::scenario::bounds::magnitude_problem(v) {
            None => Ok(v),
            Some(why) => Err(self.invalid(
                self.key(name),
                format!("{v:e}"),
                format!("must be finite and {sign} {why}"),
            )),
        }
    }

    fn positive(&self, name: &str, v: f64) -> Result<f64, ExcitationError> {
        if v.is_finite() && v > 0.0 {
            self.magnitude(name, v, "> 0")
        } else {
            Err(self.invalid(self.key(name), v, "must be finite and > 0"))
        }
    }

    fn non_negative(&self, name: &str, v: f64) -> Result<f64, ExcitationError> {
        if v.is_finite() && v >= 0.0 {
            self.magnitude(name, v, ">= 0")
        } else {
            Err(self.invalid(self.key(name), v, "must be finite and >= 0"))
        }
    }

    fn finite(&self, name: &str, v: f64) -> Result<f64, ExcitationError> {
        if v.is_finite() {
            self.magnitude(name, v, "(0 allowed)")
        } else {
            Err(self.invalid(self.key(name), v, "must be finite"))
        }
    }

    fn coefficients(&self, name: &str, c: &[f64]) -> Result<Vec<f64>, ExcitationError> {
        if c.is_empty() {
            return Err(self.invalid(self.key(name), "[]", "needs at least one coefficient"));
        }
        for (k, &v) in c.iter().enumerate() {
            if !v.is_finite() {
                return Err(self.invalid(self.key(&format!("{name}[{k}]")), v, "must be finite"));
            }
        }
        Ok(c.to_vec())
    }

    /// Validates an optional period against the end of the pulse.
    fn period(
        &self,
        period_s: Option<f64>,
        pulse_end_s: f64,
    ) -> Result<Option<f64>, ExcitationError> {
        match period_s {
            None => Ok(None),
            Some(t) if t.is_finite() && t > 0.0 && t >= pulse_end_s => Ok(Some(t)),
            Some(t) => Err(self.invalid(
                self.key("period_s"),
                t,
                format!("must be finite, > 0 and >= the end of the pulse ({pulse_end_s} s)"),
            )),
        }
    }
}

fn single_piece(t_end_s: f64, coeffs: Vec<f64>) -> PolyPiece {
    PolyPiece {
        t_start_s: 0.0,
        t_end_s,
        coeffs,
    }
}

fn period_text(period_s: Option<f64>) -> String {
    period_s.map_or_else(
        || "one-shot".to_string(),
        |t| format!("T = {} ms ({:.6} Hz)", t * 1e3, 1.0 / t),
    )
}

impl ExcitationSpec {
    /// The files this excitation reads (CSV tables, relative to `scenario`'s folder), so that
    /// commands never write an output over them.
    pub fn input_files(&self, scenario: &Path) -> Vec<PathBuf> {
        match self {
            ExcitationSpec::Csv { path, .. } => {
                vec![scenario
                    .parent()
                    .unwrap_or_else(|| Path::new(""))
                    .join(path)]
            }
            ExcitationSpec::Fourier { of, .. } => of.input_files(scenario),
            _ => Vec::new(),
        }
    }

    /// Validates the spec into an [`Excitation`]. Errors name the file, key and value.
    pub fn build(&self, ctx: &SpecContext) -> Result<Excitation, ExcitationError> {
        match self {
            ExcitationSpec::Paper {
                coefficients,
                tau_s,
                period_s,
                positive_part_only,
            } => build_paper(ctx, coefficients, tau_s, period_s, positive_part_only),
            ExcitationSpec::PiecewisePolynomial {
                pieces,
                period_s,
                positive_part_only,
            } => build_piecewise_polynomial(ctx, pieces, period_s, positive_part_only),
            ExcitationSpec::HalfSine {
                amplitude_n,
                duration_s,
                period_s,
            } => build_half_sine(ctx, amplitude_n, duration_s, period_s),
            ExcitationSpec::Rectangular {
                amplitude_n,
                duration_s,
                period_s,
            } => build_rectangular(ctx, amplitude_n, duration_s, period_s),
            ExcitationSpec::Trapezoidal {
                amplitude_n,
                rise_s,
                hold_s,
                fall_s,
                period_s,
            } => build_trapezoidal(ctx, amplitude_n, rise_s, hold_s, fall_s, period_s),
            ExcitationSpec::Csv {
                path,
                periodic,
                period_s,
            } => build_csv(ctx, path, periodic, period_s),
            ExcitationSpec::Fourier { harmonics, of } => build_fourier(ctx, harmonics, of),
        }
    }
}

/// [`ExcitationSpec::build`] of `kind = "paper"`.
#[allow(clippy::too_many_arguments)]
fn build_paper(
    ctx: &SpecContext,
    coefficients: &[f64],
    tau_s: &f64,
    period_s: &f64,
    positive_part_only: &bool,
) -> Result<Excitation, ExcitationError> {
    let period = ctx.positive("period_s", *period_s)?;
    if !(tau_s.is_finite() && *tau_s > 0.0 && *tau_s < period) {
        return Err(ctx.invalid(
            ctx.key("tau_s"),
            tau_s,
            format!("must be > 0 and < period_s = {period}"),
        ));
    }
    let coeffs = ctx.coefficients("coefficients", coefficients)?;
    let printed = coeffs == PAPER_COEFFICIENTS;
    let mut pp = PiecewisePolynomial {
        period_s: Some(period),
        pieces: vec![single_piece(*tau_s, coeffs)],
    };
    if *positive_part_only {
        pp = pp.positive_part();
    }
    let description = format!(
        "paper fitted pulse (Eq. 22), degree-{} polynomial ({}), tau = {} ms, {}, {}",
        coefficients.len() - 1,
        if printed {
            "printed coefficients"
        } else {
            "custom coefficients"
        },
        tau_s * 1e3,
        period_text(Some(period)),
        if *positive_part_only {
            "positive part only"
        } else {
            "as printed"
        },
    );
    Ok(Excitation::new(
        History::Piecewise(pp),
        description,
        Some(PAPER_A0_PRINTED_N),
    ))
}

/// [`ExcitationSpec::build`] of `kind = "piecewise_polynomial"`.
#[allow(clippy::too_many_arguments)]
fn build_piecewise_polynomial(
    ctx: &SpecContext,
    pieces: &[PieceSpec],
    period_s: &Option<f64>,
    positive_part_only: &bool,
) -> Result<Excitation, ExcitationError> {
    if pieces.is_empty() {
        return Err(ctx.invalid(ctx.key("pieces"), "[]", "needs at least one piece"));
    }
    let mut out = Vec::with_capacity(pieces.len());
    let mut previous_end = 0.0;
    for (i, p) in pieces.iter().enumerate() {
        let name = |field: &str| format!("pieces[{i}].{field}");
        let t0 = ctx.non_negative(&name("t_start_s"), p.t_start_s)?;
        if t0 < previous_end {
            return Err(ctx.invalid(
                            ctx.key(&name("t_start_s")),
                            t0,
                            format!("must be >= the previous piece's t_end_s = {previous_end} (pieces in increasing, non-overlapping order)"),
                        ));
        }
        let t1 = ctx.finite(&name("t_end_s"), p.t_end_s)?;
        if t1 <= t0 {
            return Err(ctx.invalid(
                ctx.key(&name("t_end_s")),
                t1,
                format!("must be > t_start_s = {t0}"),
            ));
        }
        previous_end = t1;
        out.push(PolyPiece {
            t_start_s: t0,
            t_end_s: t1,
            coeffs: ctx.coefficients(&name("coefficients"), &p.coefficients)?,
        });
    }
    let period = ctx.period(*period_s, previous_end)?;
    let mut pp = PiecewisePolynomial {
        period_s: period,
        pieces: out,
    };
    if *positive_part_only {
        pp = pp.positive_part();
    }
    let description = format!(
        "piecewise polynomial, {} piece(s) up to degree {}, {}{}",
        pp.pieces.len(),
        pp.max_degree(),
        period_text(period),
        if *positive_part_only {
            ", positive part only"
        } else {
            ""
        },
    );
    Ok(Excitation::new(History::Piecewise(pp), description, None))
}

/// [`ExcitationSpec::build`] of `kind = "half_sine"`.
#[allow(clippy::too_many_arguments)]
fn build_half_sine(
    ctx: &SpecContext,
    amplitude_n: &f64,
    duration_s: &f64,
    period_s: &Option<f64>,
) -> Result<Excitation, ExcitationError> {
    let a = ctx.finite("amplitude_n", *amplitude_n)?;
    let d = ctx.positive("duration_s", *duration_s)?;
    let period = ctx.period(*period_s, d)?;
    let description = format!(
        "half-sine pulse, {} kN for {} ms, {}",
        a * 1e-3,
        d * 1e3,
        period_text(period)
    );
    Ok(Excitation::new(
        History::HalfSine {
            amplitude_n: a,
            duration_s: d,
            period_s: period,
        },
        description,
        None,
    ))
}

/// [`ExcitationSpec::build`] of `kind = "rectangular"`.
#[allow(clippy::too_many_arguments)]
fn build_rectangular(
    ctx: &SpecContext,
    amplitude_n: &f64,
    duration_s: &f64,
    period_s: &Option<f64>,
) -> Result<Excitation, ExcitationError> {
    let a = ctx.finite("amplitude_n", *amplitude_n)?;
    let d = ctx.positive("duration_s", *duration_s)?;
    let period = ctx.period(*period_s, d)?;
    let pp = PiecewisePolynomial {
        period_s: period,
        pieces: vec![single_piece(d, vec![a])],
    };
    let description = format!(
        "rectangular pulse, {} kN for {} ms, {}",
        a * 1e-3,
        d * 1e3,
        period_text(period)
    );
    Ok(Excitation::new(History::Piecewise(pp), description, None))
}

/// [`ExcitationSpec::build`] of `kind = "trapezoidal"`.
#[allow(clippy::too_many_arguments)]
fn build_trapezoidal(
    ctx: &SpecContext,
    amplitude_n: &f64,
    rise_s: &f64,
    hold_s: &f64,
    fall_s: &f64,
    period_s: &Option<f64>,
) -> Result<Excitation, ExcitationError> {
    let a = ctx.finite("amplitude_n", *amplitude_n)?;
    let rise = ctx.non_negative("rise_s", *rise_s)?;
    let hold = ctx.non_negative("hold_s", *hold_s)?;
    let fall = ctx.non_negative("fall_s", *fall_s)?;
    let total = rise + hold + fall;
    if total <= 0.0 {
        return Err(ctx.invalid(ctx.key("rise_s + hold_s + fall_s"), total, "must be > 0"));
    }
    let period = ctx.period(*period_s, total)?;
    let mut pieces = Vec::with_capacity(3);
    if rise > 0.0 {
        pieces.push(single_piece(rise, vec![0.0, a / rise]));
    }
    if hold > 0.0 {
        pieces.push(PolyPiece {
            t_start_s: rise,
            t_end_s: rise + hold,
            coeffs: vec![a],
        });
    }
    if fall > 0.0 {
        pieces.push(PolyPiece {
            t_start_s: rise + hold,
            t_end_s: total,
            coeffs: vec![a, -a / fall],
        });
    }
    let description = format!(
        "trapezoidal pulse, {} kN, rise {} ms, hold {} ms, fall {} ms, {}",
        a * 1e-3,
        rise * 1e3,
        hold * 1e3,
        fall * 1e3,
        period_text(period)
    );
    let pp = PiecewisePolynomial {
        period_s: period,
        pieces,
    };
    Ok(Excitation::new(History::Piecewise(pp), description, None))
}

/// [`ExcitationSpec::build`] of `kind = "csv"`.
#[allow(clippy::too_many_arguments)]
fn build_csv(
    ctx: &SpecContext,
    path: &Path,
    periodic: &bool,
    period_s: &Option<f64>,
) -> Result<Excitation, ExcitationError> {
    let base = ctx.file.parent().unwrap_or_else(|| Path::new(""));
    let csv = base.join(path);
    let text =
        crate::scenario::bounds::read_text_capped(&csv, crate::scenario::bounds::MAX_CSV_BYTES)
            .map_err(|source| ExcitationError::CsvRead {
                file: ctx.file.to_path_buf(),
                key: ctx.key("path"),
                csv: csv.clone(),
                source,
            })?;
    let rows = parse_force_table(&text, &csv)?;
    if *periodic && rows.len() > crate::scenario::bounds::MAX_PERIODIC_CSV_ROWS {
        return Err(ctx.invalid(
                        ctx.key("path"),
                        csv.display(),
                        format!(
                            "has {} data rows; a periodic table may have at most {} (its Fourier series is computed), resample it",
                            rows.len(),
                            crate::scenario::bounds::MAX_PERIODIC_CSV_ROWS
                        ),
                    ));
    }
    let last = rows.last().map_or(0.0, |r| r.0);
    let period = match (periodic, period_s) {
        (false, None) => None,
        (false, Some(t)) => {
            return Err(ctx.invalid(
                ctx.key("period_s"),
                t,
                "is only allowed with periodic = true",
            ))
        }
        (true, given) => ctx.period(Some(given.unwrap_or(last)), last)?,
    };
    let pp = linear_interpolant(&rows, period);
    let description = format!(
        "tabulated CSV {} ({} rows, linear interpolation, {} ms), {}",
        csv.display(),
        rows.len(),
        last * 1e3,
        period_text(period)
    );
    Ok(Excitation::new(History::Piecewise(pp), description, None))
}

/// [`ExcitationSpec::build`] of `kind = "fourier"`.
#[allow(clippy::too_many_arguments)]
fn build_fourier(
    ctx: &SpecContext,
    harmonics: &i64,
    of: &ExcitationSpec,
) -> Result<Excitation, ExcitationError> {
    let harmonics = usize::try_from(*harmonics)
        .ok()
        .filter(|n| (1..=MAX_HARMONICS).contains(n))
        .ok_or_else(|| {
            ctx.invalid(
                ctx.key("harmonics"),
                harmonics,
                format!("must be an integer >= 1 and <= {MAX_HARMONICS}"),
            )
        })?;
    let of_prefix = ctx.key("of");
    let inner_ctx = SpecContext {
        file: ctx.file,
        key_prefix: &of_prefix,
    };
    let inner = of.build(&inner_ctx)?;
    if inner.period_s().is_none() {
        return Err(ctx.invalid(
            of_prefix,
            inner.describe(),
            "must be periodic (set period_s, or periodic = true for a CSV)",
        ));
    }
    let series = inner.fourier(harmonics)?;
    let description = format!(
        "Fourier synthesis (Eq. 23a), {harmonics} harmonics, of: {}",
        inner.describe()
    );
    Ok(Excitation::new(
        History::Synthesis {
            series,
            pulse_duration_s: inner.pulse_duration_s(),
        },
        description,
        inner.a0_printed_in_paper_n(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctx() -> SpecContext<'static> {
        SpecContext {
            file: Path::new("scenarios/x.toml"),
            key_prefix: "excitation",
        }
    }

    #[test]
    fn tau_beyond_period_message() {
        let spec = ExcitationSpec::Paper {
            coefficients: paper_coefficients(),
            tau_s: 0.06,
            period_s: 0.05,
            positive_part_only: false,
        };
        let msg = spec
            .build(&ctx())
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert_eq!(
            msg,
            "scenarios/x.toml: excitation.tau_s = 0.06: must be > 0 and < period_s = 0.05"
        );
    }

    #[test]
    fn trapezoid_integral() {
        let spec = ExcitationSpec::Trapezoidal {
            amplitude_n: 10.0,
            rise_s: 1.0,
            hold_s: 2.0,
            fall_s: 1.0,
            period_s: Some(8.0),
        };
        let exc = spec.build(&ctx()).unwrap_or_else(|e| panic!("{e}"));
        // Area = A (hold + (rise + fall) / 2) = 30 N s; mean 30 / 8.
        assert!((exc.impulse_per_period_n_s() - 30.0).abs() < 1e-13);
        assert!((exc.force(3.5) - 5.0).abs() < 1e-13);
        assert!((exc.mean_force_n().unwrap_or(f64::NAN) - 3.75).abs() < 1e-14);
        assert_eq!(exc.pulse_duration_s(), 4.0);
    }
}
