//! Blow-timing variability (issue 18, part 2): a seeded, deterministic schedule of blow times
//! and amplitudes for a train of identical pulses (to be folded into `docs/physics.md` §3,
//! "Excitation"; the paper's Eq. 22 pulse repeated at `f0`, here not exactly periodically).
//!
//! Blow `k` (k = 0, 1, ...) happens at `t_k = g_k + e_k` with amplitude `a_k`:
//!
//! - grid `g_0 = 0`, `g_{k+1} = g_k + P_k`; the period `P_k = 1 / f(g_k) + w_k` follows the
//!   slow linear change of the impact frequency `f(t) = f0 + r t` plus a random walk
//!   `w_k = w_{k-1} + s_w xi_k` (`w_0 = 0`; `P_k` is kept above a tenth of `1 / f0`);
//! - independent jitter about the grid `e_k = s_t eta_k` (each blow on its own, no memory);
//! - amplitude `a_k = max(0, 1 + s_a zeta_k)` (blow-to-blow scatter of the force, or with a
//!   contact model of the impact velocity);
//!
//! with `xi_k, eta_k, zeta_k` independent standard normal draws from one SplitMix64 stream of
//! the seed (Box-Muller pairs), drawn in a fixed order per blow, so the schedule depends only on
//! the seed and the settings. The force is `F(t) = sum_k a_k p(t - t_k)` with `p` one pulse.
//!
//! Spectrum of a jittered train (used by `tests/jitter.rs`): for iid jitter with characteristic
//! function `phi(W) = E e^{-i W e}` (`= e^{-W^2 s_t^2 / 2}` for a normal jitter) and iid
//! amplitudes, the force has the lines of the regular train reduced by `|phi|^2` (coherent part,
//! times `E[a]^2`) plus a continuous part `(E[a^2] - E[a]^2 |phi|^2) |P(W)|^2 / T` (incoherent).

/// The settings of the variability (all zero = the regular train).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JitterSpec {
    /// Seed of the random stream.
    pub seed: u64,
    /// Standard deviation `s_t` of the independent jitter of each blow time, seconds.
    pub time_jitter_s: f64,
    /// Standard deviation `s_w` of the per-blow increment of the random walk of the period, s.
    pub period_walk_s: f64,
    /// Relative standard deviation `s_a` of the blow amplitude.
    pub amplitude_scatter: f64,
    /// Rate `r` of the linear change of f0, Hz/s.
    pub f0_drift_hz_per_s: f64,
}

impl JitterSpec {
    /// The regular train (no variability).
    pub fn none() -> Self {
        Self {
            seed: 0,
            time_jitter_s: 0.0,
            period_walk_s: 0.0,
            amplitude_scatter: 0.0,
            f0_drift_hz_per_s: 0.0,
        }
    }

    /// Checks the settings: `(key, value, allowed)` of the first bad one.
    pub fn validate(&self, f0_hz: f64) -> Result<(), (&'static str, f64, &'static str)> {
        if !(f0_hz.is_finite() && f0_hz > 0.0) {
            return Err(("f0_hz", f0_hz, "finite and > 0"));
        }
        for (k, v) in [
            ("time_jitter_s", self.time_jitter_s),
            ("period_walk_s", self.period_walk_s),
            ("amplitude_scatter", self.amplitude_scatter),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((k, v, "finite and >= 0"));
            }
        }
        if !self.f0_drift_hz_per_s.is_finite() {
            return Err(("f0_drift_hz_per_s", self.f0_drift_hz_per_s, "finite"));
        }
        Ok(())
    }
}

/// SplitMix64 (Steele, Lea and Flood 2014): a 64-bit state, full period, passes BigCrush.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
    spare: Option<f64>,
}

impl SplitMix64 {
    /// The stream of `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            state: seed,
            spare: None,
        }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `(0, 1)` (53 bits, never 0).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal by Box-Muller (pairs; the second is kept for the next call).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        let th = std::f64::consts::TAU * u2;
        self.spare = Some(r * th.sin());
        r * th.cos()
    }
}

/// One blow: time in seconds and amplitude factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blow {
    /// Index `k`.
    pub index: u64,
    /// Time `t_k` in seconds (can be slightly negative for the first blow with jitter).
    pub time_s: f64,
    /// Amplitude factor `a_k`.
    pub amplitude: f64,
}

/// The blow schedule as an endless iterator (no allocation; `take_while` a time to stop).
#[derive(Debug, Clone)]
pub struct BlowSchedule {
    spec: JitterSpec,
    f0_hz: f64,
    rng: SplitMix64,
    grid_s: f64,
    walk_s: f64,
    index: u64,
}

impl BlowSchedule {
    /// The schedule at nominal impact frequency `f0_hz` (validated with [`JitterSpec::validate`]).
    pub fn new(spec: JitterSpec, f0_hz: f64) -> Result<Self, (&'static str, f64, &'static str)> {
        spec.validate(f0_hz)?;
        Ok(Self {
            spec,
            f0_hz,
            rng: SplitMix64::new(spec.seed),
            grid_s: 0.0,
            walk_s: 0.0,
            index: 0,
        })
    }
}

impl Iterator for BlowSchedule {
    type Item = Blow;

    fn next(&mut self) -> Option<Blow> {
        // fixed draw order per blow: jitter, amplitude, walk
        let (eta, zeta, xi) = (self.rng.normal(), self.rng.normal(), self.rng.normal());
        let s = &self.spec;
        let blow = Blow {
            index: self.index,
            time_s: self.grid_s + s.time_jitter_s * eta,
            amplitude: (1.0 + s.amplitude_scatter * zeta).max(0.0),
        };
        let nominal = 1.0 / self.f0_hz;
        let f = self.f0_hz + s.f0_drift_hz_per_s * self.grid_s;
        let base = if f > 0.0 { 1.0 / f } else { 10.0 * nominal };
        self.walk_s += s.period_walk_s * xi;
        self.grid_s += (base + self.walk_s).max(0.1 * nominal);
        self.index += 1;
        Some(blow)
    }
}

/// `F(t) = sum_k a_k p(t - t_k)` for a pulse `p` of finite duration, evaluated at
/// non-decreasing times with a cursor (the blows that overlap `t` are kept in a list allocated
/// once; no allocation per call unless more blows overlap than its capacity).
#[derive(Debug, Clone)]
pub struct JitteredForce<P: Fn(f64) -> f64> {
    pulse: P,
    duration_s: f64,
    schedule: BlowSchedule,
    active: Vec<Blow>,
    pending: Option<Blow>,
}

impl<P: Fn(f64) -> f64> JitteredForce<P> {
    /// A force from `pulse` (zero outside `[0, duration_s)`) and the schedule, with room for
    /// `capacity` overlapping blows (pulses shorter than the smallest spacing need 1; more
    /// overlapping blows are still all summed, the list then grows once).
    pub fn new(pulse: P, duration_s: f64, schedule: BlowSchedule, capacity: usize) -> Self {
        Self {
            pulse,
            duration_s,
            schedule,
            active: Vec::with_capacity(capacity.max(1)),
            pending: None,
        }
    }

    /// The force at `t_s` (call with non-decreasing times).
    pub fn force(&mut self, t_s: f64) -> f64 {
        let d = self.duration_s;
        self.active.retain(|b| t_s < b.time_s + d);
        loop {
            let b = match self.pending.take() {
                Some(b) => b,
                None => match self.schedule.next() {
                    Some(b) => b,
                    None => break,
                },
            };
            if b.time_s > t_s {
                self.pending = Some(b);
                break;
            }
            if t_s < b.time_s + d {
                self.active.push(b);
            }
        }
        self.active
            .iter()
            .map(|b| b.amplitude * (self.pulse)(t_s - b.time_s))
            .sum()
    }
}

/// Largest number of blows a jittered run may schedule (24 bytes each: 96 MB), checked before
/// the schedule is allocated.
pub const MAX_BLOWS: u64 = 4_000_000;

/// The `[blow_timing]` table of a scenario file (serde boundary): the variability of the blows
/// of a prescribed pulse train, or of the contact model's launches (`docs/physics.md` §3.1).
/// Every key but `seed` defaults to 0.
#[derive(Debug, Clone, Default, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlowTimingFile {
    /// Seed of the random stream (required: a jittered run is reproducible only with it).
    pub seed: Option<i64>,
    /// Standard deviation of the independent jitter of each blow time about the grid, s.
    #[serde(default)]
    pub blow_time_std_s: f64,
    /// Standard deviation of the per-blow increment of the random walk of the period, s.
    #[serde(default)]
    pub period_walk_std_s: f64,
    /// Coefficient of variation of the blow amplitude (relative standard deviation).
    #[serde(default)]
    pub amplitude_cv: f64,
    /// Linear change of the impact frequency over the run, Hz/s.
    #[serde(default)]
    pub f0_rate_hz_per_s: f64,
}

impl BlowTimingFile {
    /// Validates the table for a scenario driven by `excitation`, or, where the scenario has a
    /// contact model, by its launches every `contact_period_s` (`contact.period_s`): the
    /// table then jitters the piston's (striker's) launches and scatters its impact velocity
    /// (`docs/physics.md` §3.1). Errors name the file, key, value and what is allowed.
    pub fn validate(
        &self,
        file: &std::path::Path,
        excitation: &super::Excitation,
        contact_period_s: Option<f64>,
    ) -> Result<JitterSpec, super::ExcitationError> {
        let bad =
            |key: &str, value: String, allowed: String| super::ExcitationError::InvalidValue {
                file: file.to_path_buf(),
                key: format!("blow_timing.{key}"),
                value,
                allowed,
            };
        let (period, period_key) = match contact_period_s {
            Some(p) => (p, "contact.period_s"),
            None => {
                let Some(p) = excitation.period_s() else {
                    return Err(bad(
                        "seed",
                        "(table)".into(),
                        "needs a periodic excitation (set excitation.period_s)".into(),
                    ));
                };
                if matches!(
                    excitation.history(),
                    super::history::History::Synthesis { .. }
                ) {
                    return Err(bad("seed", "(table)".into(), "needs a train of pulses; a kind = \"fourier\" synthesis is not one (use the pulse itself)".into()));
                }
                (p, "excitation.period_s")
            }
        };
        let seed = match self.seed {
            Some(s) if s >= 0 => s as u64,
            Some(s) => return Err(bad("seed", s.to_string(), "must be an integer >= 0".into())),
            None => {
                return Err(bad(
                    "seed",
                    "(missing)".into(),
                    "is required (an integer >= 0; the same seed gives the same run)".into(),
                ))
            }
        };
        let f0 = 1.0 / period;
        let within = |key: &str, v: f64, lo: f64, hi: f64, what: &str| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(v)
            } else {
                Err(bad(
                    key,
                    format!("{v:e}"),
                    format!("must be finite and in [{lo:e}, {hi:e}] ({what})"),
                ))
            }
        };
        Ok(JitterSpec {
            seed,
            time_jitter_s: within(
                "blow_time_std_s",
                self.blow_time_std_s,
                0.0,
                0.25 * period,
                &format!("s; at most a quarter of the period {period_key}"),
            )?,
            period_walk_s: within(
                "period_walk_std_s",
                self.period_walk_std_s,
                0.0,
                0.01 * period,
                "s per blow; at most 1 % of the period",
            )?,
            amplitude_scatter: within(
                "amplitude_cv",
                self.amplitude_cv,
                0.0,
                1.0,
                "relative standard deviation",
            )?,
            f0_drift_hz_per_s: within(
                "f0_rate_hz_per_s",
                self.f0_rate_hz_per_s,
                -f0,
                f0,
                &format!("Hz/s; at most f0 = 1 / {period_key} per second"),
            )?,
        })
    }
}

/// A jittered train of the pulses of a periodic [`super::Excitation`] over a run: the blows of
/// a [`BlowSchedule`] up to the end of the run, sorted by time, allocated once before the time
/// loop; `force(t)` is stateless (a binary search), so the solver may evaluate it at any time
/// and from any thread.
#[derive(Debug, Clone)]
pub struct JitteredTrain {
    excitation: super::Excitation,
    pulse_s: f64,
    blows: Vec<Blow>,
}

impl JitteredTrain {
    /// The train of `excitation`'s pulse (one period of it, `[0, pulse_duration_s)`) over
    /// `[0, duration_s]`. Error (text) when the excitation is not periodic or the run would
    /// need more than [`MAX_BLOWS`] blows.
    pub fn new(
        spec: JitterSpec,
        excitation: &super::Excitation,
        duration_s: f64,
    ) -> Result<Self, String> {
        let period = excitation
            .period_s()
            .ok_or("blow timing needs a periodic excitation")?;
        // The grid spacing is kept >= period / 10 (see `BlowSchedule`), and the jitter is at
        // most a quarter period: a bound on the count before anything is allocated.
        let bound = (duration_s.max(0.0) / (0.1 * period)).ceil() + 30.0;
        if bound.is_nan() || bound > MAX_BLOWS as f64 {
            return Err(format!(
                "blow timing: a run of {duration_s} s may need {bound:.3e} blows, more than {MAX_BLOWS}; shorten the run"
            ));
        }
        let schedule = BlowSchedule::new(spec, 1.0 / period)
            .map_err(|(k, v, a)| format!("blow timing: {k} = {v}: must be {a}"))?;
        let pulse_s = excitation.pulse_duration_s().min(period);
        let horizon = duration_s + 0.25 * period + spec.time_jitter_s * 8.0;
        let mut blows = Vec::with_capacity(bound as usize);
        for b in schedule {
            // grid times only grow; stop once the grid (hence every later blow) is past the run
            if b.time_s - 8.0 * spec.time_jitter_s > horizon || blows.len() as f64 >= bound {
                break;
            }
            blows.push(b);
        }
        blows.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        Ok(Self {
            excitation: excitation.clone(),
            pulse_s,
            blows,
        })
    }

    /// The blows of the run, in time order.
    pub fn blows(&self) -> &[Blow] {
        &self.blows
    }

    /// `F(t) = sum_k a_k p(t - t_k)`, `p` the excitation on `[0, pulse)`, zero elsewhere.
    pub fn force(&self, t_s: f64) -> f64 {
        let first = self
            .blows
            .partition_point(|b| b.time_s + self.pulse_s <= t_s);
        self.blows[first..]
            .iter()
            .take_while(|b| b.time_s <= t_s)
            .filter(|b| t_s - b.time_s < self.pulse_s)
            .map(|b| b.amplitude * self.excitation.force(t_s - b.time_s))
            .sum()
    }
}
