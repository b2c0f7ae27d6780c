//! `dthsim sweep --estimate`: per shard, the cases, the estimated CPU and wall time and the
//! memory, so that a user can size a Slurm job array (`--array`, `--cpus-per-task`) before
//! computing anything (issue 20).
//!
//! The cost of a case is measured at start-up on cases of the spec itself, then extrapolated
//! with a stated model:
//!
//! - **analytic**: one impact frequency's map is built and timed (`t_map`), then up to 8 lengths
//!   spread over the sweep are evaluated and timed (`t_case`, the cost does not depend on the
//!   length: `O(harmonics)` plus `string_points / 2 + 1` FFTs). A shard costs
//!   `frequencies x t_map + cases x t_case` CPU seconds.
//! - **fe_frequency**: up to 8 lengths spread over the sweep are evaluated and timed; the cost
//!   of the tridiagonal solves is `O(elements x harmonics)`, with elements proportional to the
//!   length, so a case of length `l` costs `t_mean l / l_mean`.
//! - **time_domain**: every case's plan (time step, elements; up to 1000 cases sampled evenly
//!   per shard and scaled) gives its steps and degrees of freedom; the case with the most
//!   degrees of freedom is run (after a warm-up) for a quarter of its steps (at most 100) and
//!   for all of them (at most 20,000), which gives the set-up time and the
//!   time per step; both are scaled linearly with the degrees of freedom (the Newmark step on
//!   the tridiagonal model is `O(DOF)`; a set-up with a modal decomposition grows faster, so
//!   scaling down from the largest case overestimates the smaller ones: conservative).
//!
//! Wall time with `T` threads is `CPU / min(T, cases)`, and never below the costliest case
//! (one case is one task). Memory is this process's resident size before the measurement plus
//! the engine's buffers (computed from harmonics, samples, elements) per thread and the rows
//! held twice (rows and CSV text) at the largest row size [`super::verify::row_bytes`]; for
//! time-domain cases the measured growth of the peak resident size during the calibration
//! run, scaled with the degrees of freedom, per thread.

use std::fmt::Write as _;
use std::time::Instant;

use super::cases::{analytic_inputs, case_overrides, series_at, Shard};
use super::engine::HystereticMap;
use super::spec::{Method, SweepSpec};
use super::time_domain::{derived_scenario, run_case};
use super::verify::row_bytes;
use super::SweepError;
use crate::discretisation::scenario_plan;
use crate::model::Mesh;

/// Most cases whose plan is evaluated per shard of a time-domain sweep.
pub const PLAN_SAMPLES: usize = 1000;

/// The estimate of one shard.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardEstimate {
    /// 1-based shard index.
    pub index: usize,
    /// Cases of the shard.
    pub cases: usize,
    /// CPU seconds (one thread).
    pub cpu_s: f64,
    /// Wall seconds with the estimate's thread count.
    pub wall_s: f64,
    /// Peak memory in bytes.
    pub memory_bytes: f64,
}

/// The estimate of a sweep in `count` shards.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Number of shards `N`.
    pub count: usize,
    /// Threads per shard assumed for the wall time.
    pub threads: usize,
    /// The shards (all, or the one asked for).
    pub shards: Vec<ShardEstimate>,
    /// How the figures were derived (with the measured costs).
    pub derivation: String,
}

/// `(VmRSS, VmHWM)` of this process in bytes (Linux; 0 elsewhere).
fn resident() -> (f64, f64) {
    let text = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
            .map_or(0.0, |kb| kb * 1024.0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

/// Per-shard model: `cpu(range)`, `mem(range)`, and the costliest single case of the range.
type ShardModel<'a> =
    Box<dyn Fn(std::ops::Range<usize>) -> Result<(f64, f64, f64), SweepError> + 'a>;

/// The shard model of an analytic sweep (one map per f0, measured here).
fn analytic_model<'a>(
    spec: &'a SweepSpec,
    settings: &crate::sweep::MapSettings,
    lengths_m: &[f64],
    frequencies_hz: &[f64],
    (base_rss, threads): (f64, usize),
    derivation: &mut String,
) -> Result<ShardModel<'a>, SweepError> {
    let rows_bytes = move |cases: usize| 2.0 * cases as f64 * (row_bytes(spec) as f64 + 64.0);
    let mib = |b: f64| b / (1024.0 * 1024.0);
    let (zeta, rod) = analytic_inputs(&spec.scenario)?;
    let t0 = Instant::now();
    let series = series_at(&spec.scenario, frequencies_hz[0], settings.harmonics)?;
    let map = HystereticMap::new(&rod, &series, zeta, settings)?;
    let t_map = t0.elapsed().as_secs_f64();
    let mut ws = map.workspace();
    map.evaluate(lengths_m[0], &mut ws)?; // warm-up
    let k = lengths_m.len().min(8);
    let t1 = Instant::now();
    for i in 0..k {
        map.evaluate(lengths_m[i * lengths_m.len() / k], &mut ws)?;
    }
    let t_case = t1.elapsed().as_secs_f64() / k as f64;
    let (n, s) = (settings.harmonics as f64, map.samples_per_period() as f64);
    let map_bytes = n * 16.0 + s * 20.0;
    let ws_bytes = (4.0 * n + s) * 16.0;
    let nl = lengths_m.len();
    let _ = write!(
        *derivation,
        "measured here: one f0's map built in {:.3} ms, {k} lengths evaluated in {:.3} ms each; \
         shard CPU = f0 values x build + cases x case; memory = resident size at start ({:.1} MiB) \
         + {:.2} MiB per f0 map + {:.2} MiB per thread + the rows twice (<= {} bytes each)",
        t_map * 1e3,
        t_case * 1e3,
        mib(base_rss),
        mib(map_bytes),
        mib(ws_bytes),
        row_bytes(spec)
    );
    Ok(Box::new(move |r: std::ops::Range<usize>| {
        if r.is_empty() {
            return Ok((0.0, base_rss, 0.0));
        }
        let nf = (r.end - 1) / nl - r.start / nl + 1;
        let cpu = nf as f64 * t_map + r.len() as f64 * t_case;
        let mem = base_rss
            + nf as f64 * map_bytes
            + threads.min(r.len()) as f64 * ws_bytes
            + rows_bytes(r.len());
        Ok((cpu, mem, t_case + t_map))
    }))
}

/// The shard model of an FE frequency-domain sweep (cost per metre of string, measured here).
fn fe_model<'a>(
    spec: &'a SweepSpec,
    settings: &crate::sweep::MapSettings,
    lengths_m: &[f64],
    frequencies_hz: &[f64],
    (base_rss, threads): (f64, usize),
    derivation: &mut String,
) -> Result<ShardModel<'a>, SweepError> {
    let rows_bytes = move |cases: usize| 2.0 * cases as f64 * (row_bytes(spec) as f64 + 64.0);
    let mib = |b: f64| b / (1024.0 * 1024.0);
    let series = series_at(&spec.scenario, frequencies_hz[0], settings.harmonics)?;
    let k = lengths_m.len().min(8);
    let (mut t_sum, mut l_sum, mut el_sum) = (0.0, 0.0, 0.0);
    for i in 0..k {
        let l = lengths_m[i * lengths_m.len() / k];
        let t = Instant::now();
        let (_, elements) =
            super::fe_map::evaluate(&spec.scenario, l, frequencies_hz[0], &series, settings)?;
        t_sum += t.elapsed().as_secs_f64();
        l_sum += l;
        el_sum += elements as f64;
    }
    let per_m = t_sum / l_sum;
    let el_per_m = el_sum / l_sum;
    let n = settings.harmonics as f64;
    let p = settings.string_points as f64;
    let _ = write!(
        *derivation,
        "measured here: {k} lengths spread over the sweep evaluated in {:.3} ms on average \
         ({:.3} ms per metre of string, cost ~ elements x harmonics, elements ~ length); \
         memory = resident size at start ({:.1} MiB) + per thread (string points + 2) x harmonics \
         phasors and ~12 complex values per element + the rows twice (<= {} bytes each)",
        t_sum / k as f64 * 1e3,
        per_m * 1e3,
        mib(base_rss),
        row_bytes(spec)
    );
    let lengths = lengths_m.to_vec();
    let nl = lengths.len();
    Ok(Box::new(move |r: std::ops::Range<usize>| {
        let (mut cpu, mut worst, mut longest) = (0.0f64, 0.0f64, 0.0f64);
        for case in r.clone() {
            let l = lengths[case % nl];
            cpu += per_m * l;
            worst = worst.max(per_m * l);
            longest = longest.max(l);
        }
        let ws = (p + 2.0) * n * 16.0 + 12.0 * 16.0 * el_per_m * longest;
        let mem = base_rss + threads.min(r.len().max(1)) as f64 * ws + rows_bytes(r.len());
        Ok((cpu, mem, worst))
    }))
}

/// The estimate of each shard (`only` one, or all `count`) from the shard model.
fn shard_estimates(
    model: &ShardModel,
    count: usize,
    only: Option<usize>,
    total: usize,
    threads: usize,
) -> Result<Vec<ShardEstimate>, SweepError> {
    let indices: Vec<usize> = match only {
        Some(k) => vec![k],
        None => (1..=count).collect(),
    };
    let mut shards = Vec::with_capacity(indices.len());
    for index in indices {
        let r = Shard { index, count }.range(total);
        let cases = r.len();
        let (cpu_s, memory_bytes, worst) = model(r)?;
        let wall_s = (cpu_s / threads.min(cases.max(1)) as f64).max(worst);
        shards.push(ShardEstimate {
            index,
            cases,
            cpu_s,
            wall_s,
            memory_bytes,
        });
    }
    Ok(shards)
}

/// Estimates the sweep in `count` shards (only shard `only` if given) for `threads` threads
/// per shard. Computes a few cases to measure their cost; writes nothing.
pub fn estimate(
    spec: &SweepSpec,
    count: usize,
    only: Option<usize>,
    threads: usize,
) -> Result<Estimate, SweepError> {
    let total = spec.case_count();
    let threads = threads.max(1);
    let (base_rss, _) = resident();
    let rows_bytes = |cases: usize| 2.0 * cases as f64 * (row_bytes(spec) as f64 + 64.0);
    let mib = |b: f64| b / (1024.0 * 1024.0);
    let mut derivation = String::new();
    let model: ShardModel = match &spec.method {
        Method::Analytic {
            settings,
            lengths_m,
            frequencies_hz,
        } => analytic_model(
            spec,
            settings,
            lengths_m,
            frequencies_hz,
            (base_rss, threads),
            &mut derivation,
        )?,
        Method::FeFrequency {
            settings,
            lengths_m,
            frequencies_hz,
        } => fe_model(
            spec,
            settings,
            lengths_m,
            frequencies_hz,
            (base_rss, threads),
            &mut derivation,
        )?,
        Method::TimeDomain {
            parameters,
            duration_s,
            depth_fraction,
        } => {
            let duration_s = *duration_s;
            let depth_fraction = *depth_fraction;
            // (dof, steps, last-period steps) of a case from its plan
            let plan_of = move |case: usize| -> Result<(f64, f64, f64), SweepError> {
                let overrides = case_overrides(parameters, case);
                let s = derived_scenario(&spec.scenario, &overrides)?;
                let plan = scenario_plan(&s);
                let elements = Mesh::build(&s.string, plan.resolution).element_count();
                let period = s.excitation.period_s().unwrap_or(duration_s);
                Ok((
                    (elements + 1) as f64,
                    (duration_s / plan.dt_s).ceil(),
                    period.min(duration_s) / plan.dt_s,
                ))
            };
            // the calibration case: the most degrees of freedom among a sample of all cases
            // (scaled down linearly to the others: conservative where set-up and memory grow
            // faster than linearly)
            let stride = total.div_ceil(PLAN_SAMPLES).max(1);
            let mut cal = (0, f64::NEG_INFINITY);
            for case in (0..total).step_by(stride) {
                let (dof, _, _) = plan_of(case)?;
                if dof > cal.1 {
                    cal = (case, dof);
                }
            }
            let (cal_case, dof0) = cal;
            let overrides = case_overrides(parameters, cal_case);
            let s = derived_scenario(&spec.scenario, &overrides)?;
            let dt = scenario_plan(&s).dt_s;
            let (_, hwm0) = resident();
            let timed = |steps: f64| -> Result<f64, SweepError> {
                let t = Instant::now();
                run_case(&s, steps * dt, depth_fraction).map_err(|message| SweepError::Case {
                    case: cal_case,
                    values: "(calibration for --estimate)".into(),
                    message,
                })?;
                Ok(t.elapsed().as_secs_f64())
            };
            // a warm-up, then a quarter of the case's steps (at most 100) and all of them (at
            // most 20,000): never beyond the case's own duration
            let (_, cal_steps, _) = plan_of(cal_case)?;
            let n2 = cal_steps.clamp(1.0, 20_000.0);
            let n1 = (n2 / 4.0).floor().clamp(1.0, 100.0);
            timed(n1.min(10.0))?;
            let t1 = timed(n1)?;
            let t2 = timed(n2)?;
            let (_, hwm1) = resident();
            let per_step = if n2 > n1 {
                ((t2 - t1) / (n2 - n1)).max(0.0) / dof0
            } else {
                t2 / n2 / dof0
            };
            let setup = (t1 - n1 * per_step * dof0).max(0.0) / dof0;
            let case_bytes = (hwm1 - hwm0).max(0.0) / dof0;
            let _ = write!(
                derivation,
                "measured here on case {cal_case} ({dof0} DOF, the most): set-up {:.3} ms, {:.3} us per step \
                 (runs of {n1} and {n2} steps); each case's steps and DOF from its plan, time scaled linearly \
                 with DOF (a modal set-up grows faster); memory = resident size at start ({:.1} MiB) + per \
                 running case the peak growth measured ({:.2} MiB at {dof0} DOF, scaled with DOF) and its \
                 last-period samples",
                setup * dof0 * 1e3,
                per_step * dof0 * 1e6,
                mib(base_rss),
                mib(case_bytes * dof0)
            );
            Box::new(move |r: std::ops::Range<usize>| {
                let n = r.len();
                if n == 0 {
                    return Ok((0.0, base_rss, 0.0));
                }
                let stride = n.div_ceil(PLAN_SAMPLES).max(1);
                let (mut cpu, mut worst, mut mem_case, mut sampled) = (0.0, 0.0f64, 0.0f64, 0);
                for case in r.clone().step_by(stride) {
                    let (dof, steps, window) = plan_of(case)?;
                    let c = dof * (setup + steps * per_step);
                    cpu += c;
                    worst = worst.max(c);
                    mem_case = mem_case.max(dof * case_bytes + window * 16.0);
                    sampled += 1;
                }
                let cpu = cpu * n as f64 / sampled as f64;
                let mem = base_rss + threads.min(n) as f64 * mem_case + rows_bytes(n);
                Ok((cpu, mem, worst))
            })
        }
    };
    let shards = shard_estimates(&model, count, only, total, threads)?;
    Ok(Estimate {
        count,
        threads,
        shards,
        derivation,
    })
}

impl Estimate {
    /// The table printed by `dthsim sweep --estimate`.
    pub fn report(&self, spec: &SweepSpec) -> String {
        let mut out = String::new();
        let method = match spec.method {
            Method::Analytic { .. } => "analytic",
            Method::FeFrequency { .. } => "fe_frequency",
            Method::TimeDomain { .. } => "time_domain",
        };
        let _ = writeln!(
            out,
            "estimate for sweep {} ({} cases, method {method}) in {} shard(s), {} thread(s) per shard \
             (RAYON_NUM_THREADS; in a job array set it to --cpus-per-task):",
            spec.name,
            spec.case_count(),
            self.count,
            self.threads
        );
        let _ = writeln!(
            out,
            "{:>12}  {:>10}  {:>12}  {:>12}  {:>12}",
            "shard", "cases", "CPU [s]", "wall [s]", "memory [MiB]"
        );
        for s in &self.shards {
            let _ = writeln!(
                out,
                "{:>12}  {:>10}  {:>12.2}  {:>12.2}  {:>12.1}",
                format!("{}/{}", s.index, self.count),
                s.cases,
                s.cpu_s,
                s.wall_s,
                s.memory_bytes / (1024.0 * 1024.0)
            );
        }
        let _ = writeln!(out, "how derived: {}", self.derivation);
        let _ = writeln!(
            out,
            "wall = CPU / min(threads, cases), at least the costliest case; nothing else was computed or written"
        );
        out
    }
}
