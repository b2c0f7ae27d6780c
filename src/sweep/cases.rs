//! Case enumeration and evaluation. Analytic cases are `(f0, l)` pairs, frequency outermost;
//! time-domain cases are the cartesian product of the swept keys, the first key outermost.
//! Each case is one rayon task; results are collected in case order.

use rayon::prelude::*;

use super::engine::{HystereticMap, LengthResponse};
use super::spec::{Method, Parameter, SweepSpec};
use super::table::SweepTable;
use super::time_domain::{derived_scenario, run_case};
use super::SweepError;
use crate::excitation::FourierSeries;
use crate::scenario::{Damping, Scenario};

/// A deterministic slice of the cases: shard `index` of `count` (1-based) holds the cases
/// `[(index-1) M / count, index M / count)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based shard index `K`.
    pub index: usize,
    /// Number of shards `N`.
    pub count: usize,
}

impl Shard {
    /// Parses `K/N` with `1 <= K <= N`.
    pub fn parse(text: &str) -> Result<Self, SweepError> {
        let bad =
            || SweepError::invalid("--shard", text, "K/N with integers 1 <= K <= N, e.g. 2/8");
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// The case range of this shard among `total` cases.
    pub fn range(&self, total: usize) -> std::ops::Range<usize> {
        let edge = |k: usize| ((k as u128 * total as u128) / self.count as u128) as usize;
        edge(self.index - 1)..edge(self.index)
    }
}

/// Column names of an analytic sweep.
pub const ANALYTIC_COLUMNS: [&str; 10] = [
    "case",
    "length_m",
    "f0_hz",
    "depth_m",
    "peak_stress_pa",
    "ptp_stress_pa",
    "string_peak_stress_pa",
    "string_ptp_stress_pa",
    "string_ptp_depth_m",
    "bottom_ptp_displacement_m",
];

/// Energy columns of the steady-state methods, after the others: the steady work of the
/// prescribed force per blow (`crate::analytic::energy`, `docs/physics.md` §8) and, where the
/// scenario declares the blow energy (`[hammer]`), the energy-limited bound of the string
/// peak-to-peak, `string_ptp sqrt(E_blow / W)` when `W > E_blow` (else the steady value);
/// empty without a declared blow energy.
pub const ENERGY_COLUMNS: [&str; 2] = ["steady_work_per_blow_j", "energy_limited_string_ptp_pa"];

/// The sections of the scenario's string at total length `l` (the top one takes the change,
/// as the FE map and `dthsim plan`).
pub(crate) fn sections_at(s: &Scenario, l: f64) -> Vec<crate::model::Section> {
    let mut v = s.string.sections().to_vec();
    let below: f64 = v[1..].iter().map(|x| x.length_m).sum();
    v[0].length_m = l - below;
    v
}

/// The energy columns of one steady-state row (see [`ENERGY_COLUMNS`]).
pub(crate) fn energy_fields(
    s: &Scenario,
    r: &LengthResponse,
    series: &FourierSeries,
    zeta: f64,
    harmonics: usize,
) -> Result<String, SweepError> {
    let sections = sections_at(s, r.length_m);
    let work =
        crate::analytic::energy::steady_work_per_period_j(&sections, series, zeta, harmonics)
            .map_err(|e| SweepError::invalid("length_m", r.length_m, e.to_string()))?;
    let bound = s.blow_energy_j.map_or(String::new(), |e| {
        (r.string_ptp_stress_pa * crate::analytic::energy::energy_limited_factor(e, work))
            .to_string()
    });
    Ok(format!("{work},{bound}"))
}

/// The Fourier series of the scenario's excitation repeated at `f0_hz` (the pulse shape kept,
/// the period `1 / f0`).
pub fn series_at(s: &Scenario, f0_hz: f64, harmonics: usize) -> Result<FourierSeries, SweepError> {
    let period = 1.0 / f0_hz;
    if s.excitation.period_s() == Some(period) {
        return Ok(s.excitation.fourier(harmonics)?);
    }
    let pp = s.excitation.as_piecewise_polynomial().ok_or_else(|| {
        SweepError::invalid(
            "f0_hz",
            f0_hz,
            "the scenario's own f0 (other frequencies need a piecewise-polynomial excitation)",
        )
    })?;
    let end = pp.pieces.iter().map(|p| p.t_end_s).fold(0.0, f64::max);
    if end > period {
        return Err(SweepError::invalid(
            "f0_hz",
            f0_hz,
            format!(
                "<= {} Hz: the period 1/f0 must hold the whole pulse ({end} s)",
                1.0 / end
            ),
        ));
    }
    let mut repeated = pp.clone();
    repeated.period_s = Some(period);
    repeated
        .fourier_series(harmonics)
        .ok_or_else(|| SweepError::invalid("f0_hz", f0_hz, "a periodic excitation"))
}

pub use super::time_domain::TIME_DOMAIN_COLUMNS;

/// The CSV header of the spec's sweep (the first column is `case`).
pub fn columns(spec: &SweepSpec) -> Vec<String> {
    let mut header: Vec<String> = Vec::new();
    match &spec.method {
        Method::Analytic { .. } => {
            header.extend(ANALYTIC_COLUMNS.iter().map(|s| s.to_string()));
            header.extend(ENERGY_COLUMNS.iter().map(|s| s.to_string()));
        }
        Method::FeFrequency { .. } => {
            header.extend(ANALYTIC_COLUMNS.iter().map(|s| s.to_string()));
            header.push("elements".into());
            header.extend(ENERGY_COLUMNS.iter().map(|s| s.to_string()));
        }
        Method::TimeDomain { parameters, .. } => {
            header.push("case".into());
            header.extend(parameters.iter().map(|p| p.key.replace(',', ";")));
            header.extend(TIME_DOMAIN_COLUMNS.iter().map(|s| s.to_string()));
        }
    }
    header
}

/// The `(key, value)` overrides of time-domain case `case` (mixed radix, last parameter
/// fastest).
pub fn case_overrides(parameters: &[Parameter], case: usize) -> Vec<(&str, &toml::Value)> {
    let mut rest = case;
    let mut picks = vec![0usize; parameters.len()];
    for (k, p) in parameters.iter().enumerate().rev() {
        picks[k] = rest % p.values.len();
        rest /= p.values.len();
    }
    parameters
        .iter()
        .zip(&picks)
        .map(|(p, &j)| (p.key.as_str(), &p.values[j]))
        .collect()
}

/// The CSV texts of a case's override values (commas replaced by `;`).
pub fn override_texts(overrides: &[(&str, &toml::Value)]) -> Vec<String> {
    overrides
        .iter()
        .map(|(_, v)| v.to_string().replace(',', ";"))
        .collect()
}

fn format_analytic(r: &LengthResponse) -> String {
    format!(
        "{},{},{},{},{},{},{},{},{}",
        r.length_m,
        r.f0_hz,
        r.depth_m,
        r.peak_stress_pa,
        r.ptp_stress_pa,
        r.string_peak_stress_pa,
        r.string_ptp_stress_pa,
        r.string_ptp_depth_m,
        r.bottom_ptp_displacement_m
    )
}

/// The analytic (closed-form) map's inputs from the base scenario: the loss ratio `zeta` (the
/// constant modal ratio; 0 for other damping) and the uniform rod (an error otherwise).
pub(crate) fn analytic_inputs(s: &Scenario) -> Result<(f64, crate::model::Section), SweepError> {
    let zeta = match s.damping {
        Damping::Modal { ratio } => ratio,
        _ => 0.0,
    };
    let rod = s
        .string
        .as_uniform()
        .ok_or_else(|| SweepError::invalid("string", "non-uniform", "a uniform string"))?;
    Ok((zeta, rod))
}

/// Runs the sweep (or one shard of it) on the current rayon pool.
pub fn run_sweep(spec: &SweepSpec, shard: Option<Shard>) -> Result<SweepTable, SweepError> {
    let total = spec.case_count();
    let range = shard.map_or(0..total, |s| s.range(total));
    let (header, rows) = match &spec.method {
        Method::Analytic {
            settings,
            lengths_m,
            frequencies_hz,
        } => {
            let (zeta, rod) = analytic_inputs(&spec.scenario)?;
            let nl = lengths_m.len();
            // only the frequencies this shard touches
            let (f_lo, f_hi) = if range.is_empty() {
                (0, 0)
            } else {
                (range.start / nl, (range.end - 1) / nl + 1)
            };
            let series: Vec<FourierSeries> = frequencies_hz[f_lo..f_hi]
                .par_iter()
                .map(|&f0| series_at(&spec.scenario, f0, settings.harmonics))
                .collect::<Result<_, _>>()?;
            let maps: Vec<HystereticMap> = series
                .par_iter()
                .map(|series| HystereticMap::new(&rod, series, zeta, settings))
                .collect::<Result<_, _>>()?;
            let rows: Vec<(usize, String)> = match maps.first() {
                None => Vec::new(),
                Some(first) => range
                    .clone()
                    .into_par_iter()
                    .map_init(
                        || first.workspace(),
                        |ws, case| {
                            let map = &maps[case / nl - f_lo];
                            let mut r = map.evaluate(lengths_m[case % nl], ws)?;
                            // the requested value, not its round trip through w = 2 pi / T
                            r.f0_hz = frequencies_hz[case / nl];
                            let e = energy_fields(
                                &spec.scenario,
                                &r,
                                &series[case / nl - f_lo],
                                zeta,
                                settings.harmonics,
                            )?;
                            Ok::<_, SweepError>((case, format!("{},{e}", format_analytic(&r))))
                        },
                    )
                    .collect::<Result<_, _>>()?,
            };
            (columns(spec), rows)
        }
        Method::FeFrequency {
            settings,
            lengths_m,
            frequencies_hz,
        } => {
            let nl = lengths_m.len();
            let (f_lo, f_hi) = if range.is_empty() {
                (0, 0)
            } else {
                (range.start / nl, (range.end - 1) / nl + 1)
            };
            let fe_zeta = match spec.scenario.damping {
                Damping::Modal { ratio } => ratio,
                _ => 0.0,
            };
            let series: Vec<FourierSeries> = frequencies_hz[f_lo..f_hi]
                .iter()
                .map(|&f0| series_at(&spec.scenario, f0, settings.harmonics))
                .collect::<Result<_, _>>()?;
            let rows: Vec<(usize, String)> = range
                .clone()
                .into_par_iter()
                .map(|case| {
                    let f0 = frequencies_hz[case / nl];
                    super::fe_map::evaluate(
                        &spec.scenario,
                        lengths_m[case % nl],
                        f0,
                        &series[case / nl - f_lo],
                        settings,
                    )
                    .and_then(|(r, elements)| {
                        let e = energy_fields(
                            &spec.scenario,
                            &r,
                            &series[case / nl - f_lo],
                            fe_zeta,
                            settings.harmonics,
                        )?;
                        Ok((case, format!("{},{elements},{e}", format_analytic(&r))))
                    })
                })
                .collect::<Result<_, _>>()?;
            (columns(spec), rows)
        }
        Method::TimeDomain {
            parameters,
            duration_s,
            depth_fraction,
        } => {
            let header = columns(spec);
            let rows: Vec<(usize, String)> = range
                .clone()
                .into_par_iter()
                .map(|case| {
                    let overrides = case_overrides(parameters, case);
                    let values = override_texts(&overrides);
                    let s = derived_scenario(&spec.scenario, &overrides)?;
                    let r = run_case(&s, *duration_s, *depth_fraction).map_err(|message| {
                        SweepError::Case {
                            case,
                            values: values.join(" "),
                            message,
                        }
                    })?;
                    Ok((case, format!("{},{}", values.join(","), r.csv_fields())))
                })
                .collect::<Result<_, SweepError>>()?;
            (header, rows)
        }
    };
    Ok(SweepTable {
        name: spec.name.replace([',', ':'], "_"),
        fingerprint: spec.fingerprint,
        total_cases: total,
        header,
        rows,
        shard: shard.map(|s| (s.index, s.count)),
    })
}
