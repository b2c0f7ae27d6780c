//! A section of the drill string: a uniform bar segment.
//!
//! The string is the rod of the paper's Eq. (1), `rho S u_tt + c u_t - E S u_xx = f(x, t)`,
//! with `x` measured from the top (`x = 0`) downwards to the bottom (`x = l`). A string made
//! of several sections is piecewise uniform; each section carries its own `S`, `rho`, `E`.
//! All quantities are SI.

/// One uniform section of the string, validated (all fields finite and positive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    /// Length in metres.
    pub length_m: f64,
    /// Cross-sectional area `S` in square metres.
    pub area_m2: f64,
    /// Density `rho` in kg/m^3.
    pub density_kg_m3: f64,
    /// Young's modulus `E` in pascals.
    pub youngs_modulus_pa: f64,
}

impl Section {
    /// Bar wave speed `a = sqrt(E / rho)` in m/s.
    pub fn wave_speed_m_s(&self) -> f64 {
        (self.youngs_modulus_pa / self.density_kg_m3).sqrt()
    }
    /// Axial stiffness `E S` in newtons.
    pub fn axial_stiffness_n(&self) -> f64 {
        self.youngs_modulus_pa * self.area_m2
    }
    /// Mass per unit length `rho S` in kg/m.
    pub fn mass_per_length_kg_m(&self) -> f64 {
        self.density_kg_m3 * self.area_m2
    }
    /// Mass `rho S L` of the section in kg.
    pub fn mass_kg(&self) -> f64 {
        self.mass_per_length_kg_m() * self.length_m
    }
    /// Mechanical impedance `Z = rho a S` in N s/m.
    pub fn impedance_n_s_m(&self) -> f64 {
        self.mass_per_length_kg_m() * self.wave_speed_m_s()
    }
}

/// The drill string: sections listed from the top (x = 0) to the bottom (x = l).
#[derive(Debug, Clone, PartialEq)]
pub struct DrillString {
    sections: Vec<Section>,
}

impl DrillString {
    /// Builds a string from validated sections (at least one). Returns `None` for an empty list.
    pub fn new(sections: Vec<Section>) -> Option<Self> {
        if sections.is_empty() {
            None
        } else {
            Some(Self { sections })
        }
    }
    /// A uniform string of one section.
    pub fn uniform(section: Section) -> Self {
        Self {
            sections: vec![section],
        }
    }
    /// Sections from top to bottom.
    pub fn sections(&self) -> &[Section] {
        &self.sections
    }
    /// Total length `l` in metres.
    pub fn length_m(&self) -> f64 {
        self.sections.iter().map(|s| s.length_m).sum()
    }
    /// Total mass in kg.
    pub fn mass_kg(&self) -> f64 {
        self.sections.iter().map(Section::mass_kg).sum()
    }
    /// The single section if the string is uniform (one section, or all sections equal
    /// apart from their length), else `None`. The analytic modal solution needs this.
    pub fn as_uniform(&self) -> Option<Section> {
        let first = self.sections[0];
        let same = self.sections.iter().all(|s| {
            s.area_m2 == first.area_m2
                && s.density_kg_m3 == first.density_kg_m3
                && s.youngs_modulus_pa == first.youngs_modulus_pa
        });
        same.then(|| Section {
            length_m: self.length_m(),
            ..first
        })
    }
    /// Depth in metres of the top of each section and of the bottom, `sections().len() + 1` values.
    pub fn section_boundaries_m(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.sections.len() + 1);
        let mut x = 0.0;
        out.push(x);
        for s in &self.sections {
            x += s.length_m;
            out.push(x);
        }
        out
    }
}
