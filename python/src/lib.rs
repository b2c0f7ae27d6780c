//! `dthsim._native`: the PyO3 layer of the Python package `dthsim` (see `python/README.md`).
//!
//! Two functions, both returning plain Python containers that `dthsim/__init__.py` turns into
//! numpy arrays:
//! - `run(scenario, duration=None, dt=None, sample_rate=None)`: `dthsim::run` (the one-call
//!   library API, the same case, step and sampling as `dthsim run`), the GIL released while the
//!   solver runs; returns a dict of lists.
//! - `load_mcap(path)`: every JSON channel of a dthsim MCAP file as `{topic: {field: [values]}}`
//!   (one value per message, arrays as lists), plus the metadata records.
//!
//! Errors are Python exceptions carrying dthsim's one-line message: `ValueError` for bad input
//! (scenario, options, file contents), `OSError` for files that cannot be read, `RuntimeError`
//! for a run that failed.

use std::collections::BTreeMap;
use std::path::PathBuf;

use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Largest MCAP file `load_mcap` reads into memory, bytes (4 GiB).
const MAX_MCAP_BYTES: u64 = 4 << 30;

#[pyfunction]
#[pyo3(signature = (scenario, duration=None, dt=None, sample_rate=None))]
fn run<'py>(
    py: Python<'py>,
    scenario: PathBuf,
    duration: Option<f64>,
    dt: Option<f64>,
    sample_rate: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = dthsim::scenario::Scenario::load(&scenario)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let opts = dthsim::Options {
        duration_s: duration,
        dt_s: dt,
        sample_rate_hz: sample_rate,
    };
    let r = py
        .allow_threads(|| dthsim::run(&s, &opts))
        .map_err(|e| match e {
            dthsim::case::CaseError::Solver { .. } => PyRuntimeError::new_err(e.to_string()),
            _ => PyValueError::new_err(e.to_string()),
        })?;
    let d = PyDict::new(py);
    d.set_item("scenario", s.name.clone())?;
    d.set_item("t_s", r.t_s)?;
    d.set_item("probe_names", r.probe_names)?;
    d.set_item("probe_depth_m", r.probe_depth_m)?;
    d.set_item("stress_pa", r.stress_pa)?;
    d.set_item("u_rel_m", r.u_rel_m)?;
    d.set_item("v_rel_m_s", r.v_rel_m_s)?;
    d.set_item("force_n", r.force_n)?;
    d.set_item("kinetic_relative_j", r.kinetic_relative_j)?;
    d.set_item("kinetic_rigid_j", r.kinetic_rigid_j)?;
    d.set_item("strain_j", r.strain_j)?;
    d.set_item("dissipated_j", r.dissipated_j)?;
    d.set_item("work_j", r.work_j)?;
    d.set_item("residual_j", r.residual_j)?;
    d.set_item("dt_s", r.dt_s)?;
    d.set_item("elements", r.elements)?;
    d.set_item("steps", r.stats.steps)?;
    d.set_item("interrupted", r.stats.interrupted)?;
    d.set_item(
        "max_relative_energy_residual",
        r.stats.max_relative_residual,
    )?;
    Ok(d)
}

/// A JSON value as a Python object (numbers, strings, booleans, lists, dicts; null as None).
fn to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match n.as_i64() {
            Some(i) if !n.is_f64() => i.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let items: PyResult<Vec<Bound<'py, PyAny>>> = a.iter().map(|x| to_py(py, x)).collect();
            PyList::new(py, items?)?.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

#[pyfunction]
fn load_mcap<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let err = |what: String| PyOSError::new_err(format!("{}: {what}", path.display()));
    let meta = std::fs::metadata(&path).map_err(|e| err(e.to_string()))?;
    if !meta.is_file() {
        return Err(err("not a regular file".into()));
    }
    if meta.len() > MAX_MCAP_BYTES {
        return Err(err(format!(
            "{} bytes: larger than the {MAX_MCAP_BYTES} bytes load_mcap reads into memory",
            meta.len()
        )));
    }
    let buf = std::fs::read(&path).map_err(|e| err(e.to_string()))?;
    let bad = |what: String| PyValueError::new_err(format!("{}: {what}", path.display()));
    // topic -> field -> values, in message order
    let mut topics: BTreeMap<String, BTreeMap<String, Vec<serde_json::Value>>> = BTreeMap::new();
    let mut skipped: BTreeMap<String, u64> = BTreeMap::new();
    for m in mcap::MessageStream::new(&buf).map_err(|e| bad(e.to_string()))? {
        let m = m.map_err(|e| bad(e.to_string()))?;
        if m.channel.message_encoding != "json" {
            *skipped.entry(m.channel.topic.clone()).or_default() += 1;
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&m.data)
            .map_err(|e| bad(format!("{} message: {e}", m.channel.topic)))?;
        let serde_json::Value::Object(o) = v else {
            return Err(bad(format!(
                "{} message is not a JSON object",
                m.channel.topic
            )));
        };
        let t = topics.entry(m.channel.topic.clone()).or_default();
        for (k, x) in o {
            t.entry(k).or_default().push(x);
        }
    }
    let out = PyDict::new(py);
    for (topic, fields) in &topics {
        let d = PyDict::new(py);
        for (k, values) in fields {
            let items: PyResult<Vec<Bound<'py, PyAny>>> =
                values.iter().map(|x| to_py(py, x)).collect();
            d.set_item(k, PyList::new(py, items?)?)?;
        }
        out.set_item(topic, d)?;
    }
    // metadata records (scenario, discretisation, run_statistics, run_status, ...)
    let meta = PyDict::new(py);
    if let Ok(summary) = mcap::Summary::read(&buf) {
        if let Some(s) = summary {
            for idx in &s.metadata_indexes {
                if let Ok(m) = mcap::read::metadata(&buf, idx) {
                    meta.set_item(&m.name, m.metadata.into_pyobject(py)?)?;
                }
            }
        }
    }
    let result = PyDict::new(py);
    result.set_item("topics", out)?;
    result.set_item("metadata", meta)?;
    result.set_item("skipped_non_json", skipped.into_pyobject(py)?)?;
    Ok(result)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(load_mcap, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
