//! S-N curves: cycles to failure `N` at a stress range `Δσ` (pascals), given by the user
//! (there is no default curve).
//!
//! Two Basquin segments through the knee point `(Δσ_k, N_k)`:
//!
//! `N = N_k (Δσ_k / Δσ)^m1` for `Δσ >= Δσ_k`, `N = N_k (Δσ_k / Δσ)^m2` below the knee,
//!
//! and `N = infinity` below the optional endurance (cut-off) limit. This is the form of
//! DNV-RP-C203 (2016) §2.4.4, Table 2-1 (`log N = log a1 - m1 log Δσ` up to `N = 1e7`, then
//! `log a2 - m2 log Δσ`; the table's "fatigue limit at 10^7 cycles" is `Δσ_k`).
//!
//! Optional Goodman mean-stress correction: a cycle of range `Δσ` and tensile mean `σ_m > 0` is
//! counted as the zero-mean range `Δσ / (1 - σ_m / σ_u)` (`σ_u` the ultimate tensile
//! strength); compressive means are taken as zero (no credit, the usual conservative choice);
//! `σ_m >= σ_u` is failure (`N = 0`).

use serde::Deserialize;

/// Errors of an S-N specification: one line naming the key, the value and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("S-N curve `{curve}`: {key} = {value}; allowed: {allowed}")]
pub struct SnError {
    /// The curve's name.
    pub curve: String,
    /// The key.
    pub key: &'static str,
    /// The value given.
    pub value: String,
    /// What is allowed.
    pub allowed: &'static str,
}

/// Mean-stress correction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MeanStressCorrection {
    /// The range alone (as DNV-RP-C203 for welded details).
    None,
    /// Goodman with the ultimate tensile strength in pascals.
    Goodman {
        /// Ultimate tensile strength `σ_u`, pascals.
        ultimate_strength_pa: f64,
    },
}

/// An S-N curve as written in a file (`[sn]` or `[[sections]] sn = {...}`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SnSpec {
    /// Name with its source (standard, clause, table), e.g. "DNV-RP-C203 (2016) Table 2-1 B1".
    pub name: String,
    /// Stress range at the knee `Δσ_k`, pascals.
    pub knee_range_pa: f64,
    /// Cycles at the knee `N_k`.
    pub knee_cycles: f64,
    /// Inverse slope `m1` above the knee (short lives).
    pub slope_m1: f64,
    /// Inverse slope `m2` below the knee (long lives); equal to `m1` for one slope.
    pub slope_m2: f64,
    /// Endurance (cut-off) limit, pascals: ranges below it do no damage. Omit for none.
    pub endurance_limit_pa: Option<f64>,
    /// Ultimate tensile strength for the Goodman correction, pascals. Omit for none.
    pub goodman_ultimate_strength_pa: Option<f64>,
}

/// A validated S-N curve.
#[derive(Debug, Clone, PartialEq)]
pub struct SnCurve {
    /// Name with its source.
    pub name: String,
    knee_range_pa: f64,
    knee_cycles: f64,
    m1: f64,
    m2: f64,
    endurance_limit_pa: f64,
    correction: MeanStressCorrection,
}

impl SnSpec {
    /// Validates into a curve.
    pub fn curve(&self) -> Result<SnCurve, SnError> {
        let bad = |key: &'static str, value: f64, allowed: &'static str| SnError {
            curve: self.name.clone(),
            key,
            value: value.to_string(),
            allowed,
        };
        if self.name.trim().is_empty() {
            return Err(SnError {
                curve: String::new(),
                key: "name",
                value: "\"\"".into(),
                allowed: "the curve's name and source (standard, clause, table)",
            });
        }
        let pos = |key, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(bad(key, v, "a finite number > 0"))
            }
        };
        pos("knee_range_pa", self.knee_range_pa)?;
        pos("knee_cycles", self.knee_cycles)?;
        for (key, m) in [("slope_m1", self.slope_m1), ("slope_m2", self.slope_m2)] {
            if !(m.is_finite() && (1.0..=30.0).contains(&m)) {
                return Err(bad(key, m, "an inverse slope in [1, 30]"));
            }
        }
        let endurance = match self.endurance_limit_pa {
            Some(v) => pos("endurance_limit_pa", v)?,
            None => 0.0,
        };
        let correction = match self.goodman_ultimate_strength_pa {
            Some(v) => MeanStressCorrection::Goodman {
                ultimate_strength_pa: pos("goodman_ultimate_strength_pa", v)?,
            },
            None => MeanStressCorrection::None,
        };
        Ok(SnCurve {
            name: self.name.clone(),
            knee_range_pa: self.knee_range_pa,
            knee_cycles: self.knee_cycles,
            m1: self.slope_m1,
            m2: self.slope_m2,
            endurance_limit_pa: endurance,
            correction,
        })
    }
}

impl SnCurve {
    /// Example curve from a named standard: DNV-RP-C203 "Fatigue design of offshore steel
    /// structures" (April 2016), §2.4.4, Table 2-1 "S-N curves in air", curve B1 (non-welded
    /// base material): `m1 = 4`, `log a1 = 15.117` for `N <= 1e7`, `m2 = 5`, `log a2 = 17.146`,
    /// fatigue limit at `1e7` cycles 106.97 MPa (stresses in MPa in the table). No endurance
    /// limit (Table 2-1 continues with `m2`), no mean-stress correction. An example, not a
    /// default: use the curve of the pipe's own material and detail.
    pub fn dnv_b1_in_air() -> Self {
        SnSpec {
            name: "DNV-RP-C203 (2016) Table 2-1, curve B1 in air (example)".into(),
            knee_range_pa: 106.97e6,
            knee_cycles: 1e7,
            slope_m1: 4.0,
            slope_m2: 5.0,
            endurance_limit_pa: None,
            goodman_ultimate_strength_pa: None,
        }
        .curve()
        .unwrap_or_else(|_| unreachable!("constant, valid curve"))
    }

    /// The mean-stress correction.
    pub fn correction(&self) -> MeanStressCorrection {
        self.correction
    }

    /// Cycles to failure at range `range_pa` and mean `mean_pa` (`f64::INFINITY` below the
    /// endurance limit or at zero range; 0 when the Goodman mean reaches `σ_u`).
    pub fn cycles_to_failure(&self, range_pa: f64, mean_pa: f64) -> f64 {
        let range = match self.correction {
            MeanStressCorrection::None => range_pa,
            MeanStressCorrection::Goodman {
                ultimate_strength_pa,
            } => {
                let sm = mean_pa.max(0.0);
                if sm >= ultimate_strength_pa {
                    return 0.0;
                }
                range_pa / (1.0 - sm / ultimate_strength_pa)
            }
        };
        if range.is_nan() || range <= 0.0 || range < self.endurance_limit_pa {
            return f64::INFINITY;
        }
        let m = if range >= self.knee_range_pa {
            self.m1
        } else {
            self.m2
        };
        self.knee_cycles * (self.knee_range_pa / range).powf(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Table 2-1's intercepts: `log10 N = log a - m log10(Δσ / MPa)`.
    #[test]
    fn dnv_b1_reproduces_the_table_intercepts() {
        let c = SnCurve::dnv_b1_in_air();
        for (s_mpa, log_a, m) in [
            (200.0, 15.117, 4.0),
            (300.0, 15.117, 4.0),
            (60.0, 17.146, 5.0),
        ] {
            let expect = log_a - m * f64::log10(s_mpa);
            let got = c.cycles_to_failure(s_mpa * 1e6, 0.0).log10();
            // the table rounds log a to 3 decimals and the knee to 0.01 MPa: 1e-3 in log N
            assert!((got - expect).abs() < 1.5e-3, "{s_mpa}: {got} vs {expect}");
        }
    }
}
