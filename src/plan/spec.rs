//! The plan file (TOML, `deny_unknown_fields`), validated once into a [`PlanSpec`].
//!
//! ```toml
//! name = "paper-pipe-6m-rods"
//! scenario = "../string-with-hammer.toml"  # relative to this file; damping kind = "modal"
//! harmonics = 500                          # of the force series
//! depth_fraction = 0.3                     # probe at 0.3 l
//! string_points = 16                       # string maximum over x = l/16 .. l
//! output_dir = "out/plans/paper-pipe-6m-rods"
//! [rods]
//! rod_length_m = 6.0
//! counts = [1, 33]                         # or lengths_m = [...] (total string lengths)
//! [hammer]
//! f0_nominal_hz = 20.0
//! f0_min_hz = 17.0
//! f0_max_hz = 23.0
//! f0_step_hz = 0.1
//! blow_energy_j = 311.0                    # or piston_mass_kg and impact_velocity_m_s
//! [drilling]
//! rate_of_penetration_m_h = 30.0
//! [limits]
//! yield_strength_pa = 7.58e8
//! window_ptp_threshold_pa = 1.0e8
//! near_resonance_zeta = 10.0
//! [sn]                                     # required: no default curve
//! name = "DNV-RP-C203 (2016) Table 2-1, B1 in air"
//! knee_range_pa = 106.97e6
//! knee_cycles = 1e7
//! slope_m1 = 4.0
//! slope_m2 = 5.0
//! [time_domain]                            # optional: integrate these stays in time
//! rod_counts = [21]
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::PlanError;
use crate::fatigue::{SnCurve, SnSpec};
use crate::scenario::{Damping, Scenario};

/// Largest number of string lengths in a plan.
pub const MAX_LENGTHS: usize = 10_000;
/// Largest number of f0 grid points of the window scan.
pub const MAX_F0_POINTS: usize = 2_001;
/// Largest number of steady-state evaluations (lengths x (f0 points + 1)).
pub const MAX_EVALUATIONS: usize = 2_000_000;
/// Largest number of harmonics.
pub const MAX_HARMONICS: usize = 20_000;
/// Largest number of rod counts integrated in time (`[time_domain] rod_counts`).
pub const MAX_TIME_DOMAIN_ROWS: usize = 100;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanFile {
    name: String,
    description: Option<String>,
    scenario: String,
    harmonics: Option<usize>,
    depth_fraction: Option<f64>,
    string_points: Option<usize>,
    output_dir: Option<String>,
    rods: RodsFile,
    hammer: HammerFile,
    drilling: DrillingFile,
    limits: LimitsFile,
    sn: SnSpec,
    time_domain: Option<TimeDomainFile>,
}

/// `[time_domain]`: the rod counts whose stay is also integrated in time (`super::time_domain`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TimeDomainFile {
    rod_counts: Vec<i64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RodsFile {
    rod_length_m: f64,
    counts: Option<[i64; 2]>,
    lengths_m: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct HammerFile {
    f0_nominal_hz: f64,
    f0_min_hz: f64,
    f0_max_hz: f64,
    f0_step_hz: Option<f64>,
    blow_energy_j: Option<f64>,
    piston_mass_kg: Option<f64>,
    impact_velocity_m_s: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DrillingFile {
    rate_of_penetration_m_h: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LimitsFile {
    yield_strength_pa: f64,
    window_ptp_threshold_pa: f64,
    near_resonance_zeta: Option<f64>,
}

/// A validated plan.
#[derive(Debug, Clone)]
pub struct PlanSpec {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// The plan file.
    pub file: PathBuf,
    /// The base scenario (its top section takes the change of length).
    pub scenario: Scenario,
    /// Constant modal damping ratio of the scenario.
    pub zeta: f64,
    /// Harmonics of the force series.
    pub harmonics: usize,
    /// Probe depth as a fraction of the length.
    pub depth_fraction: f64,
    /// String points for the maximum along the string.
    pub string_points: usize,
    /// Output folder.
    pub output_dir: PathBuf,
    /// Rod length, m.
    pub rod_length_m: f64,
    /// `(rod count or 0 for explicit lengths, total string length in m)`, increasing length.
    pub lengths: Vec<(usize, f64)>,
    /// Nominal impact frequency, Hz.
    pub f0_nominal_hz: f64,
    /// Operating range of f0, Hz.
    pub f0_range_hz: (f64, f64),
    /// The f0 grid of the window scan, Hz.
    pub f0_grid_hz: Vec<f64>,
    /// Blow energy, J.
    pub blow_energy_j: f64,
    /// Rate of penetration, m/s.
    pub rop_m_s: f64,
    /// Yield strength, Pa.
    pub yield_strength_pa: f64,
    /// Threshold of the string peak-to-peak stress for the f0 window, Pa.
    pub window_ptp_threshold_pa: f64,
    /// `|detuning| / zeta` at or below which a length is near resonance.
    pub near_resonance_zeta: f64,
    /// S-N curve of the pipe.
    pub sn: SnCurve,
    /// Rod counts also integrated in time for their stay (`[time_domain] rod_counts`).
    pub time_domain_counts: Vec<usize>,
}

impl PlanSpec {
    /// Reads and validates a plan file.
    pub fn load(path: &Path) -> Result<Self, PlanError> {
        let text = std::fs::read_to_string(path).map_err(|e| PlanError::Syntax {
            file: path.to_path_buf(),
            message: format!("cannot read: {e}"),
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses and validates plan text; `file` names it in messages and anchors relative paths.
    pub fn from_toml(text: &str, file: &Path) -> Result<Self, PlanError> {
        let raw: PlanFile = toml::from_str(text).map_err(|e| PlanError::Syntax {
            file: file.to_path_buf(),
            message: e.to_string().replace('\n', " ").trim().to_string(),
        })?;
        let c = Ctx { file };
        let dir = file.parent().unwrap_or(Path::new(""));
        let scenario = Scenario::load(&dir.join(&raw.scenario))?;
        let zeta = c.scenario_zeta(&scenario, &raw.scenario)?;
        let harmonics = raw.harmonics.unwrap_or(500);
        if !(1..=MAX_HARMONICS).contains(&harmonics) {
            return Err(c.bad("harmonics", &harmonics, "an integer in 1..=20000"));
        }
        let depth_fraction = raw.depth_fraction.unwrap_or(0.3);
        if !(depth_fraction.is_finite() && (0.0..=1.0).contains(&depth_fraction)) {
            return Err(c.bad("depth_fraction", &depth_fraction, "a number in [0, 1]"));
        }
        let string_points = raw.string_points.unwrap_or(16);
        if !(1..=10_000).contains(&string_points) {
            return Err(c.bad("string_points", &string_points, "an integer in 1..=10000"));
        }
        let rod = c.positive("rods.rod_length_m", raw.rods.rod_length_m)?;
        let below: f64 = scenario.string.sections()[1..]
            .iter()
            .map(|s| s.length_m)
            .sum();
        let lengths = c.lengths(&raw.rods, rod, below)?;
        let hammer = c.hammer(&raw.hammer, lengths.len())?;
        let rop = c.positive(
            "drilling.rate_of_penetration_m_h",
            raw.drilling.rate_of_penetration_m_h,
        )? / 3600.0;
        let lim = &raw.limits;
        let yield_strength_pa = c.positive("limits.yield_strength_pa", lim.yield_strength_pa)?;
        let window_ptp_threshold_pa = c.positive(
            "limits.window_ptp_threshold_pa",
            lim.window_ptp_threshold_pa,
        )?;
        let near = lim.near_resonance_zeta.unwrap_or(10.0);
        c.positive("limits.near_resonance_zeta", near)?;
        let sn = raw
            .sn
            .curve()
            .map_err(|e| c.bad("sn", &e.key, &e.to_string()))?;
        let time_domain_counts = c.time_domain(raw.time_domain.as_ref(), &lengths)?;
        let output_dir = PathBuf::from(
            raw.output_dir
                .unwrap_or_else(|| format!("out/plans/{}", raw.name)),
        );
        Ok(Self {
            description: raw.description.unwrap_or_default(),
            name: raw.name,
            file: file.to_path_buf(),
            scenario,
            zeta,
            harmonics,
            depth_fraction,
            string_points,
            output_dir,
            rod_length_m: rod,
            lengths,
            f0_nominal_hz: hammer.f0,
            f0_range_hz: (hammer.f_lo, hammer.f_hi),
            f0_grid_hz: hammer.grid,
            blow_energy_j: hammer.blow_energy_j,
            rop_m_s: rop,
            yield_strength_pa,
            window_ptp_threshold_pa,
            near_resonance_zeta: near,
            sn,
            time_domain_counts,
        })
    }
}

/// The validated `[hammer]` table.
struct Hammer {
    f0: f64,
    f_lo: f64,
    f_hi: f64,
    grid: Vec<f64>,
    blow_energy_j: f64,
}

/// Messages of one plan file.
struct Ctx<'a> {
    file: &'a Path,
}

impl Ctx<'_> {
    fn bad(&self, key: &str, value: &dyn std::fmt::Display, allowed: &str) -> PlanError {
        PlanError::Invalid {
            file: self.file.to_path_buf(),
            key: key.into(),
            value: crate::scenario::bounds::one_line(value.to_string()),
            allowed: crate::scenario::bounds::one_line(allowed.into()),
        }
    }

    fn positive(&self, key: &str, v: f64) -> Result<f64, PlanError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.bad(key, &v, "a finite number > 0"))
        }
    }

    /// The constant modal damping ratio of a free-top scenario.
    fn scenario_zeta(&self, scenario: &Scenario, name: &str) -> Result<f64, PlanError> {
        let zeta = match scenario.damping {
            Damping::Modal { ratio } if ratio > 0.0 && ratio < 1.0 => ratio,
            _ => {
                return Err(self.bad(
                    "scenario",
                    &name,
                    "a scenario with damping kind = \"modal\" and 0 < ratio < 1 (the steady state needs constant modal damping)",
                ))
            }
        };
        if !matches!(scenario.top, crate::model::TopBoundary::Free) {
            return Err(self.bad("scenario", &name, "a scenario with top.kind = \"free\""));
        }
        Ok(zeta)
    }

    /// `(rod count or 0, total length)` of `[rods]`, increasing.
    fn lengths(
        &self,
        rods: &RodsFile,
        rod: f64,
        below: f64,
    ) -> Result<Vec<(usize, f64)>, PlanError> {
        Ok(match (&rods.counts, &rods.lengths_m) {
            (Some([a, b]), None) => {
                let (a, b) = (*a, *b);
                if a < 1 || b < a || (b - a) as u64 >= MAX_LENGTHS as u64 {
                    return Err(self.bad(
                        "rods.counts",
                        &format!("[{a}, {b}]"),
                        "[first, last] with 1 <= first <= last and at most 10000 counts",
                    ));
                }
                (a as usize..=b as usize)
                    .map(|k| (k, k as f64 * rod + below))
                    .collect()
            }
            (None, Some(list)) => {
                if list.is_empty() || list.len() > MAX_LENGTHS {
                    return Err(self.bad("rods.lengths_m", &list.len(), "1..=10000 lengths"));
                }
                let mut v = Vec::with_capacity(list.len());
                for (j, &l) in list.iter().enumerate() {
                    if !(l.is_finite() && l > below) || v.last().is_some_and(|&(_, p)| l <= p) {
                        return Err(self.bad(
                            &format!("rods.lengths_m[{j}]"),
                            &l,
                            &format!("increasing finite total lengths > {below} m (the sections below the top one)"),
                        ));
                    }
                    v.push((0, l));
                }
                v
            }
            _ => {
                return Err(self.bad(
                    "rods",
                    &"counts and lengths_m",
                    "exactly one of counts = [first, last] or lengths_m = [...]",
                ))
            }
        })
    }

    /// `[hammer]`: f0, its range and scan grid, the blow energy.
    fn hammer(&self, h: &HammerFile, lengths: usize) -> Result<Hammer, PlanError> {
        let f0 = self.positive("hammer.f0_nominal_hz", h.f0_nominal_hz)?;
        let f_lo = self.positive("hammer.f0_min_hz", h.f0_min_hz)?;
        let f_hi = self.positive("hammer.f0_max_hz", h.f0_max_hz)?;
        if !(f_lo <= f0 && f0 <= f_hi) {
            return Err(self.bad(
                "hammer.f0_nominal_hz",
                &f0,
                &format!("within the operating range [f0_min_hz, f0_max_hz] = [{f_lo}, {f_hi}]"),
            ));
        }
        let step = self.positive("hammer.f0_step_hz", h.f0_step_hz.unwrap_or(0.1))?;
        let points = ((f_hi - f_lo) / step + 1e-9).floor() + 1.0;
        if points.is_nan() || points > MAX_F0_POINTS as f64 {
            return Err(self.bad(
                "hammer.f0_step_hz",
                &step,
                "a step giving at most 2001 points over [f0_min_hz, f0_max_hz]",
            ));
        }
        let grid: Vec<f64> = (0..points as usize)
            .map(|j| f_lo + j as f64 * step)
            .collect();
        if lengths.saturating_mul(grid.len() + 1) > MAX_EVALUATIONS {
            return Err(self.bad(
                "hammer.f0_step_hz",
                &step,
                "lengths x f0 points <= 2000000 (coarser step or fewer lengths)",
            ));
        }
        let blow_energy_j =
            match (h.blow_energy_j, h.piston_mass_kg, h.impact_velocity_m_s) {
                (Some(e), None, None) => self.positive("hammer.blow_energy_j", e)?,
                (None, Some(m), Some(v)) => crate::analytic::energy::piston_blow_energy_j(
                    self.positive("hammer.piston_mass_kg", m)?,
                    self.positive("hammer.impact_velocity_m_s", v)?,
                ),
                _ => return Err(self.bad(
                    "hammer",
                    &"blow energy",
                    "blow_energy_j, or piston_mass_kg with impact_velocity_m_s (one of the two)",
                )),
            };
        Ok(Hammer {
            f0,
            f_lo,
            f_hi,
            grid,
            blow_energy_j,
        })
    }

    /// `[time_domain] rod_counts`: each a rod count of the plan, at most [`MAX_TIME_DOMAIN_ROWS`].
    fn time_domain(
        &self,
        t: Option<&TimeDomainFile>,
        lengths: &[(usize, f64)],
    ) -> Result<Vec<usize>, PlanError> {
        let Some(t) = t else { return Ok(Vec::new()) };
        if t.rod_counts.len() > MAX_TIME_DOMAIN_ROWS {
            return Err(self.bad(
                "time_domain.rod_counts",
                &t.rod_counts.len(),
                &format!("at most {MAX_TIME_DOMAIN_ROWS} rod counts"),
            ));
        }
        let mut out = Vec::with_capacity(t.rod_counts.len());
        for (j, &k) in t.rod_counts.iter().enumerate() {
            let ok = usize::try_from(k)
                .ok()
                .filter(|&k| k >= 1 && lengths.iter().any(|&(c, _)| c == k));
            match ok {
                Some(k) if !out.contains(&k) => out.push(k),
                _ => {
                    return Err(self.bad(
                        &format!("time_domain.rod_counts[{j}]"),
                        &k,
                        "a rod count of rods.counts, each once",
                    ))
                }
            }
        }
        Ok(out)
    }
}
