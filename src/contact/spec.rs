//! The validated parameters of the piston-bit-rock model (domain types). Validation happens
//! once, in [`ContactSpec::validate`]; the time loop never re-checks.

use super::ContactError;

/// A body of the percussive train: a rigid mass or an elastic rod.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BodySpec {
    /// A rigid mass.
    Rigid {
        /// Mass in kg (> 0).
        mass_kg: f64,
    },
    /// A uniform elastic rod, FE-discretised with linear bar elements and consistent mass.
    Rod {
        /// Length in m (> 0).
        length_m: f64,
        /// Cross-section in m² (> 0).
        area_m2: f64,
        /// Density in kg/m³ (> 0).
        density_kg_m3: f64,
        /// Young's modulus in Pa (> 0).
        youngs_modulus_pa: f64,
        /// Element count; `None` = from the time step at Courant number `a dt / h = 1/sqrt(2)`
        /// (docs/physics.md §6: with consistent mass and average acceleration the second-order
        /// dispersion errors cancel there).
        elements: Option<usize>,
    },
}

impl BodySpec {
    /// Total mass in kg.
    pub fn mass_kg(&self) -> f64 {
        match *self {
            BodySpec::Rigid { mass_kg } => mass_kg,
            BodySpec::Rod {
                length_m,
                area_m2,
                density_kg_m3,
                ..
            } => length_m * area_m2 * density_kg_m3,
        }
    }
    /// Axial impedance `Z = rho a A = A sqrt(E rho)` in N s/m (`None` for a rigid mass).
    pub fn impedance_n_s_m(&self) -> Option<f64> {
        match *self {
            BodySpec::Rigid { .. } => None,
            BodySpec::Rod {
                area_m2,
                density_kg_m3,
                youngs_modulus_pa,
                ..
            } => Some(area_m2 * (youngs_modulus_pa * density_kg_m3).sqrt()),
        }
    }
}

/// A unilateral (compression-only) penalty contact:
/// `F = max(0, k delta + c d(delta)/dt)` while `delta > 0`, else `F = 0`, with the closure
/// `delta = (approach of the two faces) - gap`. The damping term never pulls.
///
/// With `derived` set (the default of a scenario that gives no stiffness where both sides are
/// rods), `k` is not a parameter: the model takes the two half-elements that meet at the
/// interface in series, `k = 2 / (h_1/(E_1 A_1) + h_2/(E_2 A_2))` (docs/physics.md §7.2,
/// [`rod_on_rod_stiffness_n_m`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    /// Contact stiffness in N/m (> 0; not used when `derived`).
    pub stiffness_n_m: f64,
    /// Whether the stiffness is derived from the two rods' meshes (rod on rod only).
    pub derived: bool,
    /// Initial gap in m (>= 0).
    pub gap_m: f64,
    /// Contact damping in N s/m (>= 0).
    pub damping_n_s_m: f64,
}

/// Lundberg's bilinear force-penetration law of the rock (no tension).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RockLaw {
    /// Loading stiffness `k1` in N/m (> 0).
    pub loading_stiffness_n_m: f64,
    /// Unloading stiffness `k2` in N/m (>= `k1`; equal = elastic rock).
    pub unloading_stiffness_n_m: f64,
    /// Initial stand-off of the bit above the hole bottom, m (>= 0).
    pub gap_m: f64,
}

impl RockLaw {
    /// Closed form of one blow of a rigid mass `m` arriving at `v` on fresh rock:
    /// maximum penetration `v sqrt(m / k1)` and permanent penetration
    /// `v sqrt(m / k1) (1 - k1 / k2)`, in m.
    pub fn rigid_blow_penetration_m(&self, mass_kg: f64, velocity_m_s: f64) -> (f64, f64) {
        let d_max = velocity_m_s * (mass_kg / self.loading_stiffness_n_m).sqrt();
        (
            d_max,
            d_max * (1.0 - self.loading_stiffness_n_m / self.unloading_stiffness_n_m),
        )
    }
}

/// How the force on the string's bottom node comes out of the percussive train.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StringLoad {
    /// Two-way coupling through a unilateral penalty contact between the bit's top face and
    /// the string's bottom end (the chuck / casing shoulder): the string is loaded only where
    /// the bit is driven up against it, and the string's motion acts back on the bit. Momentum
    /// and energy are exchanged consistently.
    Contact(ContactLaw),
    /// The paper's definition (§3.1, docs/physics.md §7): the piston-bit-rock train runs on its own
    /// ("the length of drill string has no influence on it") and the string's bottom node
    /// carries the positive part of the net axial force on the bit, `F = max(F_b - F_a, 0)`,
    /// pushing the string up. One-way: the string does not act on the bit, so the work done on
    /// the string is not taken from the train (no energy balance across the interface). Between
    /// blows the bit is put back at rest on the hole bottom at each launch (the feed force that
    /// does this is not modelled); its leftover energy is counted as removed.
    NetForce,
    /// The piston strikes the string's bottom end directly (no bit, no rock), through this
    /// unilateral contact: the piston (striker) stands below the string's bottom face and is
    /// launched upwards (along -x) at the impact velocity. `bit`, `piston_bit` and `rock` of
    /// the [`ContactSpec`] are not used (the scenario reader fills them with the piston, this
    /// law and an untouched elastic rock).
    Striker(ContactLaw),
}

impl StringLoad {
    /// The law of the contact that loads the string: bit-string, or striker-string (`None`
    /// for the paper's net force).
    pub fn contact(&self) -> Option<&ContactLaw> {
        match self {
            StringLoad::Contact(l) | StringLoad::Striker(l) => Some(l),
            StringLoad::NetForce => None,
        }
    }
    /// The scenario name: `"contact"`, `"net_force"` or `"striker"`.
    pub fn name(&self) -> &'static str {
        match self {
            StringLoad::Contact(_) => "contact",
            StringLoad::NetForce => "net_force",
            StringLoad::Striker(_) => "striker",
        }
    }
    /// Whether the piston strikes the string directly.
    pub fn is_striker(&self) -> bool {
        matches!(self, StringLoad::Striker(_))
    }
}

/// The stiffness of the rod-on-rod contact law (docs/physics.md §7.2): the two half-elements
/// that meet at the interface in series, `k = 2 / (h_1/(E_1 A_1) + h_2/(E_2 A_2))`, in N/m,
/// from each side's axial stiffness `E A` (N) and end element length `h` (m). Equal rods give
/// the element stiffness `E A / h`; the spring's time constant between two impedances,
/// `tau = Z_1 Z_2 / ((Z_1 + Z_2) k)`, is then `h / (2 a)`, half an element's transit time.
pub fn rod_on_rod_stiffness_n_m(ea_1_n: f64, h_1_m: f64, ea_2_n: f64, h_2_m: f64) -> f64 {
    2.0 / (h_1_m / ea_1_n + h_2_m / ea_2_n)
}

/// The whole piston-bit-rock model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactSpec {
    /// The piston (striker).
    pub piston: BodySpec,
    /// The drill bit.
    pub bit: BodySpec,
    /// Piston-bit contact (closure: piston bottom below bit top).
    pub piston_bit: ContactLaw,
    /// How the string is loaded: the bit-string contact (closure: bit top above the string's
    /// bottom end) or the paper's net bit force.
    pub string_load: StringLoad,
    /// The rock under the bit.
    pub rock: RockLaw,
    /// Piston velocity at launch in m/s along +x (> 0; paper: 7.2 m/s).
    pub impact_velocity_m_s: f64,
    /// Blow period T in s (> 0; paper: 0.05 s).
    pub period_s: f64,
}

impl BodySpec {
    /// One-line description.
    pub fn describe(&self) -> String {
        match *self {
            BodySpec::Rigid { mass_kg } => format!("rigid mass {mass_kg} kg"),
            BodySpec::Rod {
                length_m,
                area_m2,
                density_kg_m3,
                youngs_modulus_pa,
                elements,
            } => format!(
                "elastic rod L = {length_m} m, A = {area_m2:e} m², rho = {density_kg_m3} kg/m³, E = {youngs_modulus_pa:e} Pa (mass {:.3} kg, {})",
                self.mass_kg(),
                match elements {
                    Some(n) => format!("{n} elements"),
                    None => "elements from the time step".into(),
                }
            ),
        }
    }
}

impl ContactLaw {
    /// One-line description.
    pub fn describe(&self) -> String {
        let k = if self.derived {
            "k derived from the two rods' meshes (rod on rod, docs/physics.md §7.2)".to_string()
        } else {
            format!("k = {:e} N/m", self.stiffness_n_m)
        };
        format!(
            "{k}, gap {} m, damping {} N s/m",
            self.gap_m, self.damping_n_s_m
        )
    }
}

impl ContactSpec {
    /// Lines describing the model (for `dthsim check`).
    pub fn describe(&self) -> Vec<String> {
        let r = &self.rock;
        if let StringLoad::Striker(l) = &self.string_load {
            return vec![
                format!(
                    "striker (the piston strikes the string's bottom end, no bit, no rock): {}, launched upwards at {} m/s every {} s (kinetic energy {:.1} J, momentum {:.2} N s)",
                    self.piston.describe(),
                    self.impact_velocity_m_s,
                    self.period_s,
                    0.5 * self.piston.mass_kg() * self.impact_velocity_m_s.powi(2),
                    self.piston.mass_kg() * self.impact_velocity_m_s
                ),
                format!("striker-string contact: {}", l.describe()),
            ];
        }
        vec![
            format!(
                "piston: {}, launched at {} m/s every {} s (kinetic energy {:.1} J, momentum {:.2} N s)",
                self.piston.describe(),
                self.impact_velocity_m_s,
                self.period_s,
                0.5 * self.piston.mass_kg() * self.impact_velocity_m_s.powi(2),
                self.piston.mass_kg() * self.impact_velocity_m_s
            ),
            format!("bit: {}", self.bit.describe()),
            format!("piston-bit contact: {}", self.piston_bit.describe()),
            match &self.string_load {
                StringLoad::Contact(l) => format!(
                    "string load: \"contact\", two-way through the bit-string contact: {}",
                    l.describe()
                ),
                StringLoad::NetForce => "string load: \"net_force\", the paper's max(F_b - F_a, 0), one-way".into(),
                StringLoad::Striker(_) => unreachable!("described above"),
            },
            format!(
                "rock: Lundberg bilinear, k1 = {:e} N/m, k2 = {:e} N/m (k2/k1 = {:.4}), stand-off {} m",
                r.loading_stiffness_n_m,
                r.unloading_stiffness_n_m,
                r.unloading_stiffness_n_m / r.loading_stiffness_n_m,
                r.gap_m
            ),
        ]
    }
}

fn positive(key: &str, v: f64, unit: &str) -> Result<(), ContactError> {
    if v.is_finite() && v > 0.0 {
        magnitude(key, v, "> 0", unit)
    } else {
        Err(ContactError::invalid(
            key,
            v,
            format!("must be a finite number > 0 ({unit})"),
        ))
    }
}

/// The magnitude window of [`crate::scenario::bounds`] (subnormal and absurd values refused).
fn magnitude(key: &str, v: f64, sign: &str, unit: &str) -> Result<(), ContactError> {
    match crate::scenario::bounds::magnitude_problem(v) {
        None => Ok(()),
        Some(why) => Err(ContactError::invalid(
            key,
            format!("{v:e}"),
            format!("must be a finite number {sign} {why} ({unit})"),
        )),
    }
}

fn non_negative(key: &str, v: f64, unit: &str) -> Result<(), ContactError> {
    if v.is_finite() && v >= 0.0 {
        magnitude(key, v, ">= 0", unit)
    } else {
        Err(ContactError::invalid(
            key,
            v,
            format!("must be a finite number >= 0 ({unit})"),
        ))
    }
}

impl BodySpec {
    fn validate(&self, key: &str) -> Result<(), ContactError> {
        match *self {
            BodySpec::Rigid { mass_kg } => positive(&format!("{key}.mass_kg"), mass_kg, "kg"),
            BodySpec::Rod {
                length_m,
                area_m2,
                density_kg_m3,
                youngs_modulus_pa,
                elements,
            } => {
                positive(&format!("{key}.length_m"), length_m, "m")?;
                positive(&format!("{key}.area_m2"), area_m2, "m²")?;
                positive(&format!("{key}.density_kg_m3"), density_kg_m3, "kg/m³")?;
                positive(&format!("{key}.youngs_modulus_pa"), youngs_modulus_pa, "Pa")?;
                match elements {
                    Some(n) if !(1..=100_000).contains(&n) => Err(ContactError::invalid(
                        format!("{key}.elements"),
                        n,
                        "must be an integer in 1..=100000",
                    )),
                    _ => Ok(()),
                }
            }
        }
    }
}

impl ContactLaw {
    /// `rods`: whether both sides of the interface are rods (the derived law needs that).
    fn validate(&self, key: &str, rods: bool) -> Result<(), ContactError> {
        if self.derived {
            if !rods {
                return Err(ContactError::invalid(
                    format!("{key}.stiffness_n_m"),
                    "(missing)",
                    "required where a side is a rigid mass (it may be left out only between two rods: the stiffness is then derived from their meshes)",
                ));
            }
        } else {
            positive(&format!("{key}.stiffness_n_m"), self.stiffness_n_m, "N/m")?;
        }
        non_negative(&format!("{key}.gap_m"), self.gap_m, "m")?;
        non_negative(&format!("{key}.damping_n_s_m"), self.damping_n_s_m, "N s/m")
    }
}

impl ContactSpec {
    /// Checks every parameter; the key paths are those of the scenario's `[contact]` table.
    pub fn validate(&self) -> Result<(), ContactError> {
        let rod = |b: &BodySpec| matches!(b, BodySpec::Rod { .. });
        self.piston.validate("contact.piston")?;
        if let StringLoad::Striker(law) = &self.string_load {
            law.validate("contact.piston_string", rod(&self.piston))?;
            positive(
                "contact.impact_velocity_m_s",
                self.impact_velocity_m_s,
                "m/s",
            )?;
            return positive("contact.period_s", self.period_s, "s");
        }
        self.bit.validate("contact.bit")?;
        self.piston_bit
            .validate("contact.piston_bit", rod(&self.piston) && rod(&self.bit))?;
        if let StringLoad::Contact(law) = &self.string_load {
            law.validate("contact.bit_string", rod(&self.bit))?;
        }
        let r = &self.rock;
        positive(
            "contact.rock.loading_stiffness_n_m",
            r.loading_stiffness_n_m,
            "N/m",
        )?;
        positive(
            "contact.rock.unloading_stiffness_n_m",
            r.unloading_stiffness_n_m,
            "N/m",
        )?;
        if r.unloading_stiffness_n_m < r.loading_stiffness_n_m {
            return Err(ContactError::invalid(
                "contact.rock.unloading_stiffness_n_m",
                r.unloading_stiffness_n_m,
                format!(
                    "must be >= contact.rock.loading_stiffness_n_m = {} (Lundberg's law unloads \
                     at least as steeply as it loads; equal = elastic rock)",
                    r.loading_stiffness_n_m
                ),
            ));
        }
        non_negative("contact.rock.gap_m", r.gap_m, "m")?;
        positive(
            "contact.impact_velocity_m_s",
            self.impact_velocity_m_s,
            "m/s",
        )?;
        positive("contact.period_s", self.period_s, "s")
    }
}
