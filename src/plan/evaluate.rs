//! Evaluation of a plan: one row per string length (see the module doc of [`super`]).

use nalgebra::Complex;
use rayon::prelude::*;

use super::continuum::{natural_frequencies_hz, stress_period_into};
use super::spec::PlanSpec;
use super::PlanError;
use crate::analytic::energy::{energy_limited_factor, steady_work_per_period_j};
use crate::excitation::FourierSeries;
use crate::fatigue::{miner_damage, rainflow};
use crate::model::Section;
use crate::sweep::cases::series_at;
use crate::sweep::fft::Fft;
use crate::sweep::{fe_map, HystereticMap, LengthResponse, MapSettings};

type C64 = Complex<f64>;

/// Harmonics searched for the dominant resonance `(n, i)`.
pub const RESONANCE_HARMONICS: usize = 20;

/// The verdict of one length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Nothing flagged.
    Ok,
    /// The dominant resonance is within `near_resonance_zeta` of exact resonance.
    NearResonance,
    /// The steady work per blow of the prescribed force exceeds the blow energy.
    EnergyLimited,
    /// The expected peak stress (the lesser of the reached and the energy-limited one) exceeds
    /// the yield strength.
    AboveYield,
}

impl Verdict {
    /// The text used in the CSV and the summary.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::NearResonance => "near resonance",
            Self::EnergyLimited => "energy-limited",
            Self::AboveYield => "above yield",
        }
    }
}

/// The answers at one string length.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRow {
    /// Rod count (0 for an explicit length).
    pub rod_count: usize,
    /// Total string length, m.
    pub length_m: f64,
    /// Dominant resonance: harmonic `n`.
    pub n: usize,
    /// Dominant resonance: elastic mode `i`.
    pub i: usize,
    /// Natural frequency of mode `i`, Hz.
    pub mode_frequency_hz: f64,
    /// `(n f0 / f_i - 1) / zeta`.
    pub detuning_zeta: f64,
    /// The steady state at the nominal f0 (sweep engine or FE map).
    pub steady: LengthResponse,
    /// Steady work of the prescribed force per blow, J.
    pub steady_work_per_blow_j: f64,
    /// `sqrt(E_blow / W)` or 1.
    pub energy_factor: f64,
    /// Build-up time constant `1 / (zeta w_i)`, s.
    pub tau_s: f64,
    /// Time at this length `L_rod / ROP`, s.
    pub time_at_length_s: f64,
    /// Largest envelope of the resonant mode during the stay, from rest.
    pub buildup_factor: f64,
    /// Single-mode estimate of the resonant peak-to-peak (clipped to the steady one), Pa.
    pub resonant_ptp_pa: f64,
    /// Estimated string peak-to-peak reached during the stay, Pa.
    pub reached_ptp_pa: f64,
    /// Estimated string peak |stress| reached during the stay, Pa.
    pub reached_peak_pa: f64,
    /// Energy-limited bound of the string peak-to-peak, Pa.
    pub energy_limited_ptp_pa: f64,
    /// Energy-limited bound of the string peak |stress|, Pa.
    pub energy_limited_peak_pa: f64,
    /// Peak-to-peak of the continuum stress history used for fatigue, Pa.
    pub continuum_ptp_pa: f64,
    /// Miner damage per hour at the steady state (prescribed force).
    pub damage_per_hour: f64,
    /// Miner damage over the stay at the reached amplitude (prescribed force).
    pub damage_at_length: f64,
    /// Miner damage over the stay at the lesser of the reached and energy-limited amplitudes.
    pub damage_at_length_energy_limited: f64,
    /// Widest f0 interval of the grid below the threshold, Hz (`None`: no grid point below).
    pub window_hz: Option<(f64, f64)>,
    /// Fraction of the f0 grid below the threshold.
    pub safe_fraction: f64,
    /// The verdict.
    pub verdict: Verdict,
    /// The time-domain figures of the stay (`[time_domain] rod_counts`), else `None`.
    pub run: Option<super::time_domain::RunFigures>,
}

/// The plan's rows in length order.
#[derive(Debug, Clone)]
pub struct PlanTable {
    /// Rows.
    pub rows: Vec<PlanRow>,
    /// Whether the closed form (uniform string) or the FE map was used.
    pub closed_form: bool,
}

enum Engine {
    Closed { maps: Vec<HystereticMap> },
    Fe,
}

/// Runs the plan on the current rayon pool (rows in parallel, each sequential).
pub fn run_plan(spec: &PlanSpec) -> Result<PlanTable, PlanError> {
    run_plan_shard(spec, None)
}

/// Runs only the lengths of `shard` (`K/N`: the contiguous slice `[(K-1) M / N, K M / N)` of
/// the `M` lengths, as `dthsim sweep --shard`), or all of them. Every row is computed by one
/// task from the same inputs, so the shards' rows are exactly the single run's.
pub fn run_plan_shard(
    spec: &PlanSpec,
    shard: Option<crate::sweep::Shard>,
) -> Result<PlanTable, PlanError> {
    let range = shard.map_or(0..spec.lengths.len(), |s| s.range(spec.lengths.len()));
    let settings = MapSettings {
        harmonics: spec.harmonics,
        depth_fraction: spec.depth_fraction,
        string_points: spec.string_points,
        samples_per_period: None,
    };
    // series at the nominal f0 (index 0) and at the grid
    let freqs: Vec<f64> = std::iter::once(spec.f0_nominal_hz)
        .chain(spec.f0_grid_hz.iter().copied())
        .collect();
    let series: Vec<FourierSeries> = freqs
        .par_iter()
        .map(|&f| series_at(&spec.scenario, f, spec.harmonics))
        .collect::<Result<_, _>>()?;
    let uniform = spec.scenario.string.as_uniform();
    let engine = match uniform {
        Some(rod) => Engine::Closed {
            maps: series
                .iter()
                .map(|s| HystereticMap::new(&rod, s, spec.zeta, &settings))
                .collect::<Result<_, _>>()?,
        },
        None => Engine::Fe,
    };
    let rows = spec.lengths[range]
        .par_iter()
        .map(|&(count, l)| row(spec, &settings, &engine, &freqs, &series, count, l))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(PlanTable {
        rows,
        closed_form: uniform.is_some(),
    })
}

fn steady_at(
    spec: &PlanSpec,
    settings: &MapSettings,
    engine: &Engine,
    f0: f64,
    series: &FourierSeries,
    k: usize,
    l: f64,
) -> Result<LengthResponse, PlanError> {
    Ok(match engine {
        Engine::Closed { maps } => {
            let map = &maps[k];
            let mut ws = map.workspace();
            let mut r = map.evaluate(l, &mut ws)?;
            r.f0_hz = f0;
            r
        }
        Engine::Fe => fe_map::evaluate(&spec.scenario, l, f0, series, settings)?.0,
    })
}

/// The sections of the string at total length `l` (the top one takes the change).
fn sections_at(spec: &PlanSpec, l: f64) -> Vec<Section> {
    let mut s = spec.scenario.string.sections().to_vec();
    let below: f64 = s[1..].iter().map(|x| x.length_m).sum();
    s[0].length_m = l - below;
    s
}

/// The dominant Eq. 27 resonance at one length: `(score, n, i, f_i)` (score `|c_n| A(r) / i`).
fn dominant_resonance(
    spec: &PlanSpec,
    sections: &[Section],
    series: &FourierSeries,
) -> (f64, usize, usize, f64) {
    let (zeta, f0) = (spec.zeta, spec.f0_nominal_hz);
    let nh = RESONANCE_HARMONICS.min(spec.harmonics);
    let modes = natural_frequencies_hz(sections, nh as f64 * f0 * 1.2 + 1.0, 100_000);
    let c_abs = |n: usize| series.a[n - 1].hypot(series.b[n - 1]);
    let mut best = (0.0f64, 1usize, 1usize, f64::NAN);
    for n in 1..=nh {
        let fn_ = n as f64 * f0;
        // the mode nearest to n f0
        let j = modes.partition_point(|&f| f < fn_);
        for jj in [j.wrapping_sub(1), j] {
            let Some(&fi) = modes.get(jj) else { continue };
            let r = fn_ / fi;
            let amp = 1.0 / C64::new(1.0 - r * r, 2.0 * zeta * r).norm();
            let score = c_abs(n) * amp / (jj + 1) as f64;
            if score > best.0 {
                best = (score, n, jj + 1, fi);
            }
        }
    }
    best
}

/// Largest envelope `b(t) = |1 - e^{-(zeta w_i + i (n w - w_i)) t}|` over `[0, t_l]`.
fn buildup_factor(zeta: f64, wi: f64, delta: f64, t_l: f64) -> f64 {
    let env = |t: f64| (C64::new(1.0, 0.0) - (C64::new(-zeta * wi, -delta) * t).exp()).norm();
    if !wi.is_finite() {
        return 1.0;
    }
    // the first beat holds the largest envelope (later ones are damped)
    let span = if delta != 0.0 {
        t_l.min(std::f64::consts::TAU / delta.abs())
    } else {
        t_l
    };
    let m = 4096;
    (0..=m)
        .map(|j| env(span * j as f64 / m as f64))
        .chain(std::iter::once(env(t_l)))
        .fold(0.0, f64::max)
}

/// Fatigue of the continuum stress period at `depth_m`: its peak-to-peak and the Miner damage
/// per period at the scales `1`, `k_reached`, `k_energy` (NaN where the history is unavailable).
fn fatigue(
    spec: &PlanSpec,
    sections: &[Section],
    series: &FourierSeries,
    depth_m: f64,
    k_reached: f64,
    k_energy: f64,
) -> Result<(f64, (f64, f64, f64)), PlanError> {
    let samples = (2 * spec.harmonics + 1).next_power_of_two().max(4);
    let fft = Fft::new(samples).ok_or_else(|| PlanError::Invalid {
        file: spec.file.clone(),
        key: "harmonics".into(),
        value: spec.harmonics.to_string(),
        allowed: "fewer harmonics (FFT size)".into(),
    })?;
    let mut z = vec![C64::new(0.0, 0.0); samples];
    let mut hist = vec![0.0; samples];
    let mut phasors = Vec::with_capacity(spec.harmonics + 1);
    let ok = stress_period_into(
        sections,
        series,
        spec.zeta,
        spec.harmonics,
        depth_m,
        &fft,
        &mut z,
        &mut hist,
        &mut phasors,
    );
    if !ok {
        return Ok((f64::NAN, (f64::NAN, f64::NAN, f64::NAN)));
    }
    // the exact extremes of the series, as the sweep engine (`crate::sweep::extremum`)
    let (lo, hi) =
        crate::sweep::extremum::exact_extremes(phasors[0].re, &phasors[1..], samples, |j| hist[j]);
    // a periodic record: start and end at the largest value, so every cycle closes
    let jmax = hist
        .iter()
        .enumerate()
        .fold(0, |m, (j, &v)| if v > hist[m] { j } else { m });
    let rotated: Vec<f64> = hist[jmax..].iter().chain(&hist[..=jmax]).copied().collect();
    let damage = |scale: f64| {
        let scaled: Vec<f64> = rotated.iter().map(|v| v * scale).collect();
        miner_damage(&rainflow(&scaled), &spec.sn)
    };
    Ok((hi - lo, (damage(1.0), damage(k_reached), damage(k_energy))))
}

/// The widest f0 interval of the grid whose steady string peak-to-peak is at or below the
/// threshold, and the fraction of the grid below it.
fn f0_window(
    spec: &PlanSpec,
    settings: &MapSettings,
    engine: &Engine,
    freqs: &[f64],
    series: &[FourierSeries],
    l: f64,
) -> Result<(Option<(f64, f64)>, f64), PlanError> {
    let mut safe = Vec::with_capacity(spec.f0_grid_hz.len());
    for (k, &f) in freqs.iter().enumerate().skip(1) {
        let r = steady_at(spec, settings, engine, f, &series[k], k, l)?;
        safe.push(r.string_ptp_stress_pa <= spec.window_ptp_threshold_pa);
    }
    let grid = &spec.f0_grid_hz;
    let mut window_hz = None;
    let mut widest = -1.0;
    let mut j = 0;
    while j < safe.len() {
        if safe[j] {
            let start = j;
            while j + 1 < safe.len() && safe[j + 1] {
                j += 1;
            }
            let w = grid[j] - grid[start];
            if w > widest {
                widest = w;
                window_hz = Some((grid[start], grid[j]));
            }
        }
        j += 1;
    }
    let safe_fraction = safe.iter().filter(|&&s| s).count() as f64 / safe.len().max(1) as f64;
    Ok((window_hz, safe_fraction))
}

#[allow(clippy::too_many_arguments)]
fn row(
    spec: &PlanSpec,
    settings: &MapSettings,
    engine: &Engine,
    freqs: &[f64],
    series: &[FourierSeries],
    rod_count: usize,
    l: f64,
) -> Result<PlanRow, PlanError> {
    let zeta = spec.zeta;
    let f0 = spec.f0_nominal_hz;
    let sections = sections_at(spec, l);
    let steady = steady_at(spec, settings, engine, f0, &series[0], 0, l)?;
    let ss = steady.string_ptp_stress_pa;

    let (score, n, i, fi) = dominant_resonance(spec, &sections, &series[0]);
    let (mode_frequency_hz, detuning_zeta) = if fi.is_finite() {
        (fi, (n as f64 * f0 / fi - 1.0) / zeta)
    } else {
        (f64::NAN, f64::NAN)
    };

    // energy
    let work = steady_work_per_period_j(&sections, &series[0], zeta, spec.harmonics)?;
    let energy_factor = energy_limited_factor(spec.blow_energy_j, work);

    // build-up of the resonant mode from rest
    let t_l = spec.rod_length_m / spec.rop_m_s;
    let wi = std::f64::consts::TAU * mode_frequency_hz;
    let tau_s = 1.0 / (zeta * wi);
    let delta = std::f64::consts::TAU * n as f64 * f0 - wi;
    let buildup_factor = buildup_factor(zeta, wi, delta, t_l);
    let area_top = sections[0].area_m2;
    let resonant_ptp_pa = (2.0 * score * 2.0 / (area_top * std::f64::consts::PI)).min(ss);
    let reached_ptp_pa = ss - resonant_ptp_pa + resonant_ptp_pa * buildup_factor;
    let ratio = if ss > 0.0 { reached_ptp_pa / ss } else { 1.0 };
    let reached_peak_pa = steady.string_peak_stress_pa * ratio;
    let energy_limited_ptp_pa = ss * energy_factor;
    let energy_limited_peak_pa = steady.string_peak_stress_pa * energy_factor;

    // fatigue: continuum history at the depth of the largest peak-to-peak
    let (continuum_ptp_pa, d_period) = fatigue(
        spec,
        &sections,
        &series[0],
        steady.string_ptp_depth_m,
        ratio,
        ratio.min(energy_factor),
    )?;
    let periods_at_length = t_l * f0;
    let (window_hz, safe_fraction) = f0_window(spec, settings, engine, freqs, series, l)?;
    let run = if rod_count > 0 && spec.time_domain_counts.contains(&rod_count) {
        Some(super::time_domain::run_at(spec, l)?)
    } else {
        None
    };

    let expected_peak = reached_peak_pa.min(energy_limited_peak_pa);
    let verdict = if expected_peak > spec.yield_strength_pa {
        Verdict::AboveYield
    } else if work > spec.blow_energy_j {
        Verdict::EnergyLimited
    } else if detuning_zeta.abs() <= spec.near_resonance_zeta {
        Verdict::NearResonance
    } else {
        Verdict::Ok
    };
    Ok(PlanRow {
        rod_count,
        length_m: l,
        n,
        i,
        mode_frequency_hz,
        detuning_zeta,
        steady,
        steady_work_per_blow_j: work,
        energy_factor,
        tau_s,
        time_at_length_s: t_l,
        buildup_factor,
        resonant_ptp_pa,
        reached_ptp_pa,
        reached_peak_pa,
        energy_limited_ptp_pa,
        energy_limited_peak_pa,
        continuum_ptp_pa,
        damage_per_hour: d_period.0 * 3600.0 * f0,
        damage_at_length: d_period.1 * periods_at_length,
        damage_at_length_energy_limited: d_period.2 * periods_at_length,
        window_hz,
        safe_fraction,
        verdict,
        run,
    })
}
