//! The sweep spec file (TOML, `deny_unknown_fields`), parsed once and validated into a
//! [`SweepSpec`]. Every error is one line naming the file, the key, the value and what is
//! allowed. The scenario path is relative to the spec file; output paths are relative to the
//! working directory.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::engine::MapSettings;
use super::SweepError;
use crate::scenario::{Damping, Scenario};

/// Largest number of cases a spec may describe.
pub const MAX_CASES: usize = 50_000_000;

/// Largest sweep spec file in bytes (16 MiB: a `values` list of a million numbers fits).
pub const MAX_SPEC_BYTES: u64 = 16 * 1024 * 1024;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    name: Option<String>,
    scenario: String,
    method: Option<String>,
    harmonics: Option<usize>,
    depth_fraction: Option<f64>,
    string_points: Option<usize>,
    samples_per_period: Option<usize>,
    duration_s: Option<f64>,
    output: String,
    lengths: Option<RangeFile<LengthKeys>>,
    frequencies: Option<RangeFile<FrequencyKeys>>,
    #[serde(default)]
    parameters: Vec<ParameterFile>,
    #[serde(default)]
    plots: PlotsFile,
}

/// `[lengths]` keys: `start_m`, `stop_m`, `step_m` or `values_m`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct LengthKeys {
    start_m: Option<f64>,
    stop_m: Option<f64>,
    step_m: Option<f64>,
    values_m: Option<Vec<f64>>,
}

/// `[frequencies]` keys: `start_hz`, `stop_hz`, `step_hz` or `values_hz`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct FrequencyKeys {
    start_hz: Option<f64>,
    stop_hz: Option<f64>,
    step_hz: Option<f64>,
    values_hz: Option<Vec<f64>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(transparent)]
struct RangeFile<K>(K);

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ParameterFile {
    key: String,
    values: Option<Vec<toml::Value>>,
    start: Option<toml::Value>,
    stop: Option<toml::Value>,
    step: Option<toml::Value>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlotsFile {
    length: Option<String>,
    heatmap: Option<String>,
}

/// A swept scenario key and its values (time-domain sweeps).
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Key path in the scenario file, e.g. `excitation.period_s`, `mesh.elements`,
    /// `string.sections[0].length_m`.
    pub key: String,
    /// Values, in order.
    pub values: Vec<toml::Value>,
}

/// How the cases are computed.
#[derive(Debug, Clone, PartialEq)]
pub enum Method {
    /// Closed-form hysteretic steady state over lengths x impact frequencies.
    Analytic {
        /// Engine settings.
        settings: MapSettings,
        /// Lengths in metres.
        lengths_m: Vec<f64>,
        /// Impact frequencies in hertz.
        frequencies_hz: Vec<f64>,
    },
    /// The scenario's FE model in the frequency domain (hysteretic stiffness or Rayleigh
    /// damping, [`super::fe_map`]) over lengths x impact frequencies: any string and top.
    FeFrequency {
        /// Engine settings (as for the closed form).
        settings: MapSettings,
        /// Total string lengths in metres (the top section takes the change).
        lengths_m: Vec<f64>,
        /// Impact frequencies in hertz.
        frequencies_hz: Vec<f64>,
    },
    /// FE model integrated in time over the cartesian product of the parameters (first
    /// parameter outermost).
    TimeDomain {
        /// Swept keys.
        parameters: Vec<Parameter>,
        /// Simulated duration per case in seconds.
        duration_s: f64,
        /// Probe depth as a fraction of the length.
        depth_fraction: f64,
    },
}

/// Plot outputs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Plots {
    /// Amplitude against length (SVG).
    pub length: Option<PathBuf>,
    /// Heat map over (length, f0) with the Eq. 27 lines (SVG).
    pub heatmap: Option<PathBuf>,
}

/// A validated sweep spec.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    /// Name (default: the file stem).
    pub name: String,
    /// The spec file.
    pub file: PathBuf,
    /// The base scenario.
    pub scenario: Scenario,
    /// Method and swept values.
    pub method: Method,
    /// Output CSV path.
    pub output: PathBuf,
    /// Plot paths.
    pub plots: Plots,
    /// FNV-1a hash of the spec and scenario texts: part files of different specs never merge.
    pub fingerprint: u64,
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// 64-bit FNV-1a hash.
pub(crate) fn fnv1a(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for &b in *p {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        h ^= 0xff;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// `start + k step` for `k = 0..` while `<= stop` (with a relative slack of 1e-9 steps), each
/// value computed by one multiplication (no accumulated rounding).
fn range(
    err: &dyn Fn(&str, String, &str) -> SweepError,
    keys: [&str; 4],
    start: Option<f64>,
    stop: Option<f64>,
    step: Option<f64>,
    values: Option<Vec<f64>>,
    unit: &str,
) -> Result<Vec<f64>, SweepError> {
    let [k_start, k_stop, k_step, k_values] = keys;
    let out = match (values, start, stop, step) {
        (Some(v), None, None, None) => {
            if v.is_empty() {
                return Err(err(k_values, "[]".into(), "must list at least one value"));
            }
            v
        }
        (None, Some(a), Some(b), Some(h)) => {
            if !(h.is_finite() && h > 0.0) {
                return Err(err(
                    k_step,
                    h.to_string(),
                    &format!("must be a finite step > 0 ({unit})"),
                ));
            }
            if !(a.is_finite() && b.is_finite() && b >= a) {
                return Err(err(
                    k_stop,
                    b.to_string(),
                    &format!("must be finite and >= {k_start} = {a}"),
                ));
            }
            let count = ((b - a) / h + 1e-9).floor() + 1.0;
            if count > MAX_CASES as f64 {
                return Err(err(
                    k_step,
                    h.to_string(),
                    &format!("gives {count} values; at most {MAX_CASES} allowed"),
                ));
            }
            (0..count as usize).map(|k| a + k as f64 * h).collect()
        }
        (Some(v), ..) => {
            return Err(err(
                k_values,
                format!("{v:?}"),
                &format!("give either {k_values} or {k_start}, {k_stop} and {k_step}, not both"),
            ))
        }
        _ => {
            return Err(err(
                k_start,
                "(missing)".into(),
                &format!("give {k_start}, {k_stop} and {k_step} together, or {k_values}"),
            ))
        }
    };
    if let Some(v) = out.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        return Err(err(
            k_values,
            v.to_string(),
            &format!("every value must be finite and > 0 ({unit})"),
        ));
    }
    Ok(out)
}

impl SweepSpec {
    /// Reads, parses and validates a sweep spec file (and its base scenario). Refuses anything
    /// but a regular file (e.g. `/dev/zero`) and files over [`MAX_SPEC_BYTES`] before reading.
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        use std::io::Read;
        let meta = std::fs::metadata(path).map_err(|e| SweepError::io("cannot read", path, e))?;
        let refuse = |value: String, allowed: &str| SweepError::Spec {
            file: path.to_path_buf(),
            key: "(file)".into(),
            value,
            allowed: allowed.into(),
        };
        if !meta.is_file() {
            return Err(refuse(
                "(not a regular file)".into(),
                "give a sweep spec file (TOML), not a device, FIFO or folder",
            ));
        }
        if meta.len() > MAX_SPEC_BYTES {
            return Err(refuse(
                format!("{} bytes", meta.len()),
                &format!("a sweep spec holds at most {MAX_SPEC_BYTES} bytes"),
            ));
        }
        let mut text = String::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(MAX_SPEC_BYTES + 1).read_to_string(&mut text))
            .map_err(|e| SweepError::io("cannot read", path, e))?;
        if text.len() as u64 > MAX_SPEC_BYTES {
            return Err(refuse(
                "(grew while read)".into(),
                &format!("a sweep spec holds at most {MAX_SPEC_BYTES} bytes"),
            ));
        }
        Self::from_toml(&text, path)
    }

    /// Parses and validates spec text; `file` locates the scenario and names errors.
    pub fn from_toml(text: &str, file: &Path) -> Result<Self, SweepError> {
        let de =
            toml::Deserializer::parse(text).map_err(
                |e| match crate::scenario::duplicate_key_of(text, &e) {
                    Some((line, key, message)) => SweepError::SpecSyntax {
                        file: file.to_path_buf(),
                        line,
                        message: format!("key `{key}`: {message}"),
                    },
                    None => SweepError::SpecSyntax {
                        file: file.to_path_buf(),
                        line: e.span().map(|s| line_of(text, s.start)).unwrap_or(0),
                        message: e.message().trim().replace('\n', " "),
                    },
                },
            )?;
        let raw: SweepFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            let inner = e.into_inner();
            SweepError::SpecSyntax {
                file: file.to_path_buf(),
                line: inner.span().map(|s| line_of(text, s.start)).unwrap_or(0),
                message: format!(
                    "key `{}`: {}",
                    if key == "." {
                        "(top level)".into()
                    } else {
                        key
                    },
                    inner.message().trim().replace('\n', " ")
                ),
            }
        })?;
        let err = |key: &str, value: String, allowed: &str| SweepError::Spec {
            file: file.to_path_buf(),
            key: key.into(),
            value,
            allowed: allowed.into(),
        };
        let dir = file.parent().unwrap_or(Path::new("."));
        let scenario_path = dir.join(&raw.scenario);
        let scenario = Scenario::load(&scenario_path)?;
        let depth_fraction = raw.depth_fraction.unwrap_or(0.3);
        if !(depth_fraction.is_finite() && (0.0..=1.0).contains(&depth_fraction)) {
            return Err(err(
                "depth_fraction",
                depth_fraction.to_string(),
                "must be in [0, 1] (fraction of the length)",
            ));
        }
        let method_name = raw.method.as_deref().unwrap_or("analytic");
        let method = match method_name {
            "analytic" | "fe_frequency" => {
                steady_method(&raw, &scenario, file, depth_fraction, method_name)?
            }
            "time_domain" => time_domain_method(&raw, &scenario, file, depth_fraction)?,
            other => {
                return Err(err(
                    "method",
                    format!("{other:?}"),
                    "must be \"analytic\", \"fe_frequency\" or \"time_domain\"",
                ))
            }
        };
        if raw.plots.heatmap.is_some() || raw.plots.length.is_some() {
            if let Method::TimeDomain { .. } = method {
                return Err(err(
                    "plots",
                    "(given)".into(),
                    "plots are drawn for method = \"analytic\" and \"fe_frequency\" sweeps only",
                ));
            }
        }
        let name = raw.name.clone().unwrap_or_else(|| {
            file.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "sweep".into())
        });
        Ok(Self {
            name,
            file: file.to_path_buf(),
            fingerprint: fnv1a(&[text.as_bytes(), scenario.text.as_bytes()]),
            scenario,
            method,
            output: PathBuf::from(&raw.output),
            plots: Plots {
                length: raw.plots.length.map(PathBuf::from),
                heatmap: raw.plots.heatmap.map(PathBuf::from),
            },
        })
    }

    /// Number of cases.
    pub fn case_count(&self) -> usize {
        match &self.method {
            Method::Analytic {
                lengths_m,
                frequencies_hz,
                ..
            }
            | Method::FeFrequency {
                lengths_m,
                frequencies_hz,
                ..
            } => lengths_m.len() * frequencies_hz.len(),
            Method::TimeDomain { parameters, .. } => {
                parameters.iter().map(|p| p.values.len()).product()
            }
        }
    }
}

fn parameter_values(
    err: &dyn Fn(&str, String, &str) -> SweepError,
    k: &dyn Fn(&str) -> String,
    p: &ParameterFile,
) -> Result<Vec<toml::Value>, SweepError> {
    use toml::Value;
    if p.key.trim().is_empty() {
        return Err(err(
            &k("key"),
            "\"\"".into(),
            "must name a scenario key, e.g. \"excitation.period_s\"",
        ));
    }
    match (&p.values, &p.start, &p.stop, &p.step) {
        (Some(v), None, None, None) if !v.is_empty() => Ok(v.clone()),
        (Some(_), None, None, None) => Err(err(
            &k("values"),
            "[]".into(),
            "must list at least one value",
        )),
        (None, Some(Value::Integer(a)), Some(Value::Integer(b)), Some(Value::Integer(h))) => {
            if *h <= 0 || b < a || (b - a) / h >= MAX_CASES as i64 {
                return Err(err(
                    &k("step"),
                    h.to_string(),
                    "integer range needs step > 0, stop >= start and fewer than 5e7 values",
                ));
            }
            Ok((0..=(b - a) / h)
                .map(|j| Value::Integer(a + j * h))
                .collect())
        }
        (None, Some(a), Some(b), Some(h)) => {
            let f = |v: &Value, name: &str| match v {
                Value::Float(x) => Ok(*x),
                Value::Integer(i) => Ok(*i as f64),
                other => Err(err(&k(name), other.to_string(), "must be a number")),
            };
            let (a, b, h) = (f(a, "start")?, f(b, "stop")?, f(h, "step")?);
            if !(h.is_finite() && h > 0.0 && a.is_finite() && b.is_finite() && b >= a) {
                return Err(err(
                    &k("step"),
                    h.to_string(),
                    "needs finite start <= stop and step > 0",
                ));
            }
            let count = ((b - a) / h + 1e-9).floor() + 1.0;
            if count > MAX_CASES as f64 {
                return Err(err(
                    &k("step"),
                    h.to_string(),
                    "gives too many values (at most 5e7)",
                ));
            }
            Ok((0..count as usize)
                .map(|j| Value::Float(a + j as f64 * h))
                .collect())
        }
        _ => Err(err(
            &k("values"),
            "(missing)".into(),
            "give values = [...] or start, stop and step (not both)",
        )),
    }
}

/// The `method` of a sweep file ([`SweepSpec::from_toml`]).
fn steady_method(
    raw: &SweepFile,
    scenario: &Scenario,
    file: &Path,
    depth_fraction: f64,
    method_name: &str,
) -> Result<Method, SweepError> {
    let err = |key: &str, value: String, allowed: &str| SweepError::Spec {
        file: file.to_path_buf(),
        key: key.into(),
        value,
        allowed: allowed.into(),
    };
    let not_here = |key: &str, given: bool, why: &str| {
        if given {
            Err(err(key, "(given)".into(), why))
        } else {
            Ok(())
        }
    };

    let fe = method_name == "fe_frequency";
    not_here("parameters", !raw.parameters.is_empty(), "only with method = \"time_domain\" (the analytic and fe_frequency sweeps take [lengths] and [frequencies])")?;
    not_here(
        "duration_s",
        raw.duration_s.is_some(),
        "only with method = \"time_domain\"",
    )?;
    let uniform = scenario.string.as_uniform();
    if uniform.is_none() && !fe {
        return Err(err("scenario", format!("{:?}", raw.scenario), "the analytic sweep needs a uniform string (one section, or identical sections); method = \"fe_frequency\" takes any string"));
    }
    match scenario.damping {
            Damping::Modal { ratio } if ratio > 0.0 => {}
            Damping::Rayleigh { .. } if fe => {}
            _ if fe => {
                return Err(err(
                    "scenario",
                    format!("{:?}", raw.scenario),
                    "the fe_frequency sweep needs [damping] kind = \"modal\" with ratio > 0 (hysteretic stiffness) or kind = \"rayleigh\"",
                ))
            }
            _ => {
                return Err(err(
                    "scenario",
                    format!("{:?}", raw.scenario),
                    "the analytic sweep needs [damping] kind = \"modal\" with ratio > 0 (hysteretic closed form)",
                ))
            }
        }
    let period = scenario.excitation.period_s().ok_or_else(|| {
        err(
            "scenario",
            format!("{:?}", raw.scenario),
            "the analytic sweep needs a periodic excitation",
        )
    })?;
    let (lengths_m, frequencies_hz) = steady_grid(raw, scenario, file, period)?;
    let harmonics = raw.harmonics.unwrap_or(1000);
    if !(1..=200_000).contains(&harmonics) {
        return Err(err(
            "harmonics",
            harmonics.to_string(),
            "must be an integer in 1..=200000",
        ));
    }
    let string_points = raw.string_points.unwrap_or(16);
    if !(1..=10_000).contains(&string_points) {
        return Err(err(
            "string_points",
            string_points.to_string(),
            "must be an integer in 1..=10000",
        ));
    }
    if let Some(s) = raw.samples_per_period {
        if !s.is_power_of_two() || s <= 2 * harmonics || s > 1 << 24 {
            return Err(err(
                "samples_per_period",
                s.to_string(),
                &format!(
                    "must be a power of two > 2 x harmonics = {} and <= 16777216",
                    2 * harmonics
                ),
            ));
        }
    }
    if lengths_m.len().saturating_mul(frequencies_hz.len()) > MAX_CASES {
        return Err(err(
            "lengths",
            lengths_m.len().to_string(),
            &format!("lengths x frequencies must be <= {MAX_CASES} cases"),
        ));
    }
    let settings = MapSettings {
        harmonics,
        depth_fraction,
        string_points,
        samples_per_period: raw.samples_per_period,
    };
    Ok(if fe {
        Method::FeFrequency {
            settings,
            lengths_m,
            frequencies_hz,
        }
    } else {
        Method::Analytic {
            settings,
            lengths_m,
            frequencies_hz,
        }
    })
}

/// The lengths and impact frequencies of an analytic or fe_frequency sweep
/// ([`steady_method`]), checked against the scenario's excitation.
fn steady_grid(
    raw: &SweepFile,
    scenario: &Scenario,
    file: &Path,
    period: f64,
) -> Result<(Vec<f64>, Vec<f64>), SweepError> {
    let err = |key: &str, value: String, allowed: &str| SweepError::Spec {
        file: file.to_path_buf(),
        key: key.into(),
        value,
        allowed: allowed.into(),
    };
    let lengths_m = match &raw.lengths {
        Some(RangeFile(k)) => range(
            &err,
            [
                "lengths.start_m",
                "lengths.stop_m",
                "lengths.step_m",
                "lengths.values_m",
            ],
            k.start_m,
            k.stop_m,
            k.step_m,
            k.values_m.clone(),
            "m",
        )?,
        None => vec![scenario.string.length_m()],
    };
    let frequencies_hz = match &raw.frequencies {
        Some(RangeFile(k)) => range(
            &err,
            [
                "frequencies.start_hz",
                "frequencies.stop_hz",
                "frequencies.step_hz",
                "frequencies.values_hz",
            ],
            k.start_hz,
            k.stop_hz,
            k.step_hz,
            k.values_hz.clone(),
            "Hz",
        )?,
        None => vec![1.0 / period],
    };
    if frequencies_hz.iter().any(|&f| f != 1.0 / period)
        && scenario.excitation.as_piecewise_polynomial().is_none()
    {
        return Err(err(
                "frequencies",
                format!("{frequencies_hz:?}"),
                "other impact frequencies need a piecewise-polynomial excitation (paper, polynomial or tabulated)",
            ));
    }
    if let Some(pp) = scenario.excitation.as_piecewise_polynomial() {
        let end = pp.pieces.iter().map(|p| p.t_end_s).fold(0.0, f64::max);
        if let Some(f) = frequencies_hz.iter().find(|&&f| f * end > 1.0) {
            return Err(err(
                    "frequencies",
                    f.to_string(),
                    &format!("every f0 must be <= {} Hz: the period 1/f0 must hold the whole pulse ({end} s)", 1.0 / end),
                ));
        }
    }
    Ok((lengths_m, frequencies_hz))
}

/// The time-domain `method` of a sweep file ([`SweepSpec::from_toml`]).
fn time_domain_method(
    raw: &SweepFile,
    scenario: &Scenario,
    file: &Path,
    depth_fraction: f64,
) -> Result<Method, SweepError> {
    let err = |key: &str, value: String, allowed: &str| SweepError::Spec {
        file: file.to_path_buf(),
        key: key.into(),
        value,
        allowed: allowed.into(),
    };
    let not_here = |key: &str, given: bool, why: &str| {
        if given {
            Err(err(key, "(given)".into(), why))
        } else {
            Ok(())
        }
    };

    for (key, given) in [
        ("lengths", raw.lengths.is_some()),
        ("frequencies", raw.frequencies.is_some()),
        ("harmonics", raw.harmonics.is_some()),
        ("string_points", raw.string_points.is_some()),
        ("samples_per_period", raw.samples_per_period.is_some()),
    ] {
        not_here(key, given, "only with method = \"analytic\" (sweep lengths and periods with [[parameters]] keys string.sections[0].length_m, excitation.period_s)")?;
    }
    if raw.parameters.is_empty() {
        return Err(err(
            "parameters",
            "[]".into(),
            "time_domain needs at least one [[parameters]] table (key and values)",
        ));
    }
    let mut parameters = Vec::new();
    let mut count: usize = 1;
    for (i, p) in raw.parameters.iter().enumerate() {
        let k = |name: &str| format!("parameters[{i}].{name}");
        let values = parameter_values(&err, &k, p)?;
        count = count.saturating_mul(values.len());
        parameters.push(Parameter {
            key: p.key.clone(),
            values,
        });
    }
    if count > MAX_CASES {
        return Err(err(
            "parameters",
            count.to_string(),
            &format!("at most {MAX_CASES} cases"),
        ));
    }
    let duration_s = raw
        .duration_s
        .or(scenario.integration.duration_s)
        .ok_or_else(|| {
            err(
                "duration_s",
                "(missing)".into(),
                "required (s) unless the scenario sets integration.duration_s",
            )
        })?;
    if !(duration_s.is_finite() && duration_s > 0.0) {
        return Err(err(
            "duration_s",
            duration_s.to_string(),
            "must be a finite duration > 0 (s)",
        ));
    }
    Ok(Method::TimeDomain {
        parameters,
        duration_s,
        depth_fraction,
    })
}
