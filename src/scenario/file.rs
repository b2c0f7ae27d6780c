//! The scenario file format (TOML), as serde types. Every table rejects unknown keys; units
//! are SI and written into the key names. Validation into domain types is in `super`.

use serde::Deserialize;

/// The whole scenario file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Short name of the scenario (default: the file stem).
    pub name: Option<String>,
    /// Free text.
    pub description: Option<String>,
    /// The drill string.
    pub string: StringFile,
    /// The mesh.
    #[serde(default)]
    pub mesh: MeshFile,
    /// Top boundary.
    #[serde(default)]
    pub top: TopFile,
    /// Bottom boundary.
    #[serde(default)]
    pub bottom: BottomFile,
    /// Damping model.
    pub damping: DampingFile,
    /// Excitation: the `[excitation]` table (default: the paper's pulse, T = 0.05 s).
    #[serde(default)]
    pub excitation: crate::excitation::ExcitationSpec,
    /// Time integration.
    #[serde(default)]
    pub integration: IntegrationFile,
    /// Output.
    #[serde(default)]
    pub output: OutputFile,
    // --- contact model (issue 6) ---
    /// The piston-bit-rock model (`bottom.kind = "contact"`).
    pub contact: Option<ContactFile>,
    // --- end contact model ---
    /// The hammer's blow energy, for the energy consistency of a prescribed force.
    pub hammer: Option<HammerFile>,
    /// Blow-timing variability of a prescribed force (`docs/physics.md` §3.1).
    pub blow_timing: Option<crate::excitation::jitter::BlowTimingFile>,
}

/// `[hammer]`: what one blow of the hammer can deliver (`docs/physics.md` §8): either
/// `blow_energy_j`, or `piston_mass_kg` with `impact_velocity_m_s` (`m v² / 2`).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HammerFile {
    /// Blow energy, J.
    pub blow_energy_j: Option<f64>,
    /// Piston mass, kg.
    pub piston_mass_kg: Option<f64>,
    /// Piston speed at impact, m/s.
    pub impact_velocity_m_s: Option<f64>,
}

/// `[string]`: the sections from top to bottom, `[[string.sections]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StringFile {
    /// Sections, top first.
    pub sections: Vec<SectionFile>,
}

/// `[[string.sections]]`: give either `area_m2` or `outer_diameter_m` (with optional
/// `inner_diameter_m`, default 0 = solid bar).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SectionFile {
    /// Optional label.
    pub name: Option<String>,
    /// Length in metres (> 0).
    pub length_m: f64,
    /// Cross-sectional area in m² (> 0).
    pub area_m2: Option<f64>,
    /// Outer diameter in metres (> 0).
    pub outer_diameter_m: Option<f64>,
    /// Inner diameter in metres (>= 0, < outer).
    pub inner_diameter_m: Option<f64>,
    /// Density in kg/m³ (> 0).
    pub density_kg_m3: f64,
    /// Young's modulus in Pa (> 0).
    pub youngs_modulus_pa: f64,
    /// Optional yield strength in Pa (> 0): `run` reports the margin yield / max |stress| of
    /// the section and warns when it is below 1.
    pub yield_strength_pa: Option<f64>,
}

/// `[mesh]`: `elements` or `element_size_m` (not both); both absent = automatic choice.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshFile {
    /// Total number of elements (>= number of sections).
    pub elements: Option<i64>,
    /// Target element size in metres (> 0).
    pub element_size_m: Option<f64>,
    /// `"consistent"`, `"lumped"` or `"mixed"`; absent = automatic choice.
    pub mass: Option<String>,
}

/// `[top]`: `kind = "free"` (default, the paper's sliding top), `"fixed"` or `"spring"`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TopFile {
    /// Boundary kind.
    #[serde(default = "default_free")]
    pub kind: String,
    /// Spring stiffness to the rig in N/m (`kind = "spring"`, > 0).
    pub stiffness_n_m: Option<f64>,
    /// Dashpot to the rig in N s/m (`kind = "spring"`, >= 0, default 0).
    pub damping_n_s_m: Option<f64>,
    /// Constant feed force on the top node along +x (downwards) in N (free or spring top).
    pub feed_force_n: Option<f64>,
}

impl Default for TopFile {
    fn default() -> Self {
        Self {
            kind: default_free(),
            stiffness_n_m: None,
            damping_n_s_m: None,
            feed_force_n: None,
        }
    }
}

/// `[bottom]`: the bottom end is free and loaded by the excitation (`kind = "free"`), or
/// coupled to the piston-bit-rock model (`kind = "contact"`, a later version).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BottomFile {
    /// Boundary kind.
    #[serde(default = "default_free")]
    pub kind: String,
}

impl Default for BottomFile {
    fn default() -> Self {
        Self {
            kind: default_free(),
        }
    }
}

fn default_free() -> String {
    "free".to_string()
}

/// `[damping]`: `kind = "modal"` (the paper's constant ratio for every mode, `ratio`),
/// `"rayleigh"` (`alpha_per_s`, `beta_s`), `"viscous"` (Eq. 1's `c`, `c_n_s_m2`) or `"none"`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DampingFile {
    /// Damping kind.
    pub kind: String,
    /// Modal damping ratio (dimensionless, 0 <= ratio < 1).
    pub ratio: Option<f64>,
    /// Rayleigh mass-proportional coefficient in 1/s (>= 0).
    pub alpha_per_s: Option<f64>,
    /// Rayleigh stiffness-proportional coefficient in s (>= 0).
    pub beta_s: Option<f64>,
    /// Viscous damping per unit length in N s/m² (>= 0).
    pub c_n_s_m2: Option<f64>,
}

/// `[integration]`: time integration (used by `dthsim run`).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegrationFile {
    /// `"average_acceleration"` (default), `"linear_acceleration"`, `"fox_goodwin"`,
    /// `"newmark"` (with `beta`, `gamma`), `"generalized_alpha"` (with `rho_infinity`) or
    /// `"central_difference"`.
    pub method: Option<String>,
    /// Newmark beta (`method = "newmark"`).
    pub beta: Option<f64>,
    /// Newmark gamma (`method = "newmark"`).
    pub gamma: Option<f64>,
    /// Spectral radius at infinite frequency, 0..=1 (`method = "generalized_alpha"`).
    pub rho_infinity: Option<f64>,
    /// Time step in seconds (absent = automatic choice).
    pub dt_s: Option<f64>,
    /// Simulated duration in seconds.
    pub duration_s: Option<f64>,
    /// Highest frequency of interest in Hz for the automatic discretisation.
    pub max_frequency_hz: Option<f64>,
    /// Target relative frequency error for the automatic discretisation (dimensionless).
    pub frequency_error_target: Option<f64>,
}

// --- contact model (issue 6) ---
/// `[contact]`: the piston-bit-rock model driving the bottom (`bottom.kind = "contact"`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactFile {
    /// Piston velocity at launch in m/s (> 0; paper: 7.2).
    pub impact_velocity_m_s: f64,
    /// Blow period in s (> 0; default 0.05 s, the paper's T).
    pub period_s: Option<f64>,
    /// `[contact.piston]`.
    pub piston: ContactBodyFile,
    /// `[contact.bit]` (not with `string_load = "striker"`).
    pub bit: Option<ContactBodyFile>,
    /// `[contact.piston_bit]` (not with `string_load = "striker"`).
    pub piston_bit: Option<ContactLawFile>,
    /// How the string is loaded: `"contact"` (default: through `[contact.bit_string]`),
    /// `"net_force"` (the paper's `max(F_b - F_a, 0)`, one-way) or `"striker"` (the piston
    /// strikes the string's bottom through `[contact.piston_string]`; no bit, no rock).
    pub string_load: Option<String>,
    /// `[contact.bit_string]` (required with `string_load = "contact"`, not used otherwise).
    pub bit_string: Option<ContactLawFile>,
    /// `[contact.piston_string]` (with `string_load = "striker"` only).
    pub piston_string: Option<ContactLawFile>,
    /// `[contact.rock]` (not with `string_load = "striker"`).
    pub rock: Option<RockFile>,
}

/// `[contact.piston]` / `[contact.bit]`: `kind = "rigid"` (`mass_kg`) or `"rod"` (`length_m`,
/// `area_m2`, `density_kg_m3`, `youngs_modulus_pa`, optional `elements`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactBodyFile {
    /// `"rigid"` or `"rod"`.
    pub kind: String,
    /// Mass in kg (rigid).
    pub mass_kg: Option<f64>,
    /// Length in m (rod).
    pub length_m: Option<f64>,
    /// Cross-section in m² (rod).
    pub area_m2: Option<f64>,
    /// Density in kg/m³ (rod).
    pub density_kg_m3: Option<f64>,
    /// Young's modulus in Pa (rod).
    pub youngs_modulus_pa: Option<f64>,
    /// Element count (rod; default from the time step at Courant number 1/sqrt(2)).
    pub elements: Option<i64>,
}

/// `[contact.piston_bit]` / `[contact.bit_string]`: a compression-only penalty contact.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactLawFile {
    /// Stiffness in N/m (> 0); may be left out between two rods (derived from their meshes).
    pub stiffness_n_m: Option<f64>,
    /// Initial gap in m (>= 0, default 0).
    pub gap_m: Option<f64>,
    /// Damping in N s/m (>= 0, default 0; never pulls).
    pub damping_n_s_m: Option<f64>,
}

/// `[contact.rock]`: Lundberg's bilinear law.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RockFile {
    /// Loading stiffness k1 in N/m (> 0).
    pub loading_stiffness_n_m: f64,
    /// Unloading stiffness k2 in N/m (>= k1).
    pub unloading_stiffness_n_m: f64,
    /// Initial stand-off of the bit above the hole bottom in m (>= 0, default 0).
    pub gap_m: Option<f64>,
}
// --- end contact model ---

/// `[output]`: what a run writes.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputFile {
    /// MCAP file path (relative to the working directory); the CLI `-o` overrides it.
    pub path: Option<String>,
    /// Folder of the CSV tables (`run --csv` overrides it; `crate::output::csv`).
    pub csv: Option<String>,
    /// Rate of probe, force and energy samples in Hz.
    pub sample_rate_hz: Option<f64>,
    /// Rate of full-field snapshots in Hz.
    pub field_rate_hz: Option<f64>,
    /// Probes at depths along the string.
    #[serde(default)]
    pub probes: Vec<ProbeFile>,
}

/// `[[output.probes]]`: give `depth_m` or `depth_fraction` (of the string length).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeFile {
    /// Label (default: from the depth).
    pub name: Option<String>,
    /// Depth from the top in metres.
    pub depth_m: Option<f64>,
    /// Depth as a fraction of the string length (0..=1).
    pub depth_fraction: Option<f64>,
}
