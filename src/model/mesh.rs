//! Mesh of linear two-node bar elements along the string.
//!
//! Nodes are numbered from the top (node 0 at `x = 0`) to the bottom (node `n` at `x = l`).
//! Element `e` joins nodes `e` and `e + 1`. Section boundaries always fall on nodes, so every
//! element lies in exactly one section and carries that section's `E S` and `rho S`.

use super::section::DrillString;

/// How many elements to put along the string.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MeshResolution {
    /// A total element count, shared among the sections in proportion to their lengths
    /// (largest-remainder rounding, at least one element per section).
    Elements(usize),
    /// A target element size in metres: each section gets `ceil(L_s / h)` equal elements.
    ElementSize(f64),
    /// Element counts matched to a common time step `dt_s` (src/discretisation.rs, per-section
    /// discretisation): section `s` gets the count whose Courant number `a_s dt / h_s` is
    /// nearest `courant`, `n_s = max(1, round(L_s courant / (a_s dt)))`, with `a_s` its bar
    /// wave speed; with `at_most` the largest count whose Courant number does not exceed
    /// `courant` (`floor`, for explicit methods, whose stability needs it), at least one. The
    /// caller bounds the counts (see `Mesh::section_counts`).
    CourantMatched {
        /// The common time step in seconds.
        dt_s: f64,
        /// The Courant number every section should sit at.
        courant: f64,
        /// Round the counts down (no section above `courant`) instead of to the nearest.
        at_most: bool,
    },
}

/// One linear bar element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Element {
    /// Length `h` in metres.
    pub length_m: f64,
    /// Axial stiffness `E S` in newtons.
    pub axial_stiffness_n: f64,
    /// Mass per unit length `rho S` in kg/m.
    pub mass_per_length_kg_m: f64,
    /// Young's modulus `E` in Pa (stress = `E du/dx`).
    pub youngs_modulus_pa: f64,
    /// Index of the section the element belongs to.
    pub section: usize,
}

/// The mesh: node positions and elements.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    nodes_m: Vec<f64>,
    elements: Vec<Element>,
}

impl Mesh {
    /// Builds the mesh. `resolution` must be valid (count >= number of sections, size > 0);
    /// the scenario layer checks this and reports user errors.
    pub fn build(string: &DrillString, resolution: MeshResolution) -> Self {
        let sections = string.sections();
        let counts = Self::section_counts(string, resolution);
        let total: usize = counts.iter().sum();
        let mut nodes_m = Vec::with_capacity(total + 1);
        let mut elements = Vec::with_capacity(total);
        let mut x0 = 0.0;
        nodes_m.push(0.0);
        for (si, (s, &n)) in sections.iter().zip(&counts).enumerate() {
            let h = s.length_m / n as f64;
            for k in 1..=n {
                // Node positions from the section origin, so the section end is exact.
                let x = if k == n {
                    x0 + s.length_m
                } else {
                    x0 + h * k as f64
                };
                nodes_m.push(x);
                elements.push(Element {
                    length_m: h,
                    axial_stiffness_n: s.axial_stiffness_n(),
                    mass_per_length_kg_m: s.mass_per_length_kg_m(),
                    youngs_modulus_pa: s.youngs_modulus_pa,
                    section: si,
                });
            }
            x0 += s.length_m;
        }
        Self { nodes_m, elements }
    }

    /// The element count of each section (top first) that [`Mesh::build`] uses for
    /// `resolution`, without building the mesh (so callers can bound it first). Counts that
    /// overflow `usize` saturate.
    pub fn section_counts(string: &DrillString, resolution: MeshResolution) -> Vec<usize> {
        let sections = string.sections();
        match resolution {
            MeshResolution::Elements(total) => split_count(
                total.max(sections.len()),
                &sections.iter().map(|s| s.length_m).collect::<Vec<_>>(),
            ),
            MeshResolution::ElementSize(h) => sections
                .iter()
                .map(|s| ((s.length_m / h).ceil() as usize).max(1))
                .collect(),
            MeshResolution::CourantMatched {
                dt_s,
                courant,
                at_most,
            } => sections
                .iter()
                .map(|s| {
                    let ideal = s.length_m * courant / (s.wave_speed_m_s() * dt_s);
                    // floor with a relative allowance for the rounding of `ideal` itself, so
                    // a section whose ideal count is an integer gets it
                    let n = if at_most {
                        (ideal * (1.0 + 1e-12)).floor()
                    } else {
                        ideal.round()
                    };
                    (n as usize).max(1)
                })
                .collect(),
        }
    }

    /// Node depths `x` in metres, top to bottom.
    pub fn nodes_m(&self) -> &[f64] {
        &self.nodes_m
    }
    /// Elements, top to bottom.
    pub fn elements(&self) -> &[Element] {
        &self.elements
    }
    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes_m.len()
    }
    /// Number of elements.
    pub fn element_count(&self) -> usize {
        self.elements.len()
    }
    /// Total length in metres.
    pub fn length_m(&self) -> f64 {
        self.nodes_m[self.nodes_m.len() - 1]
    }
    /// Largest element length in metres.
    pub fn max_element_length_m(&self) -> f64 {
        self.elements.iter().map(|e| e.length_m).fold(0.0, f64::max)
    }
    /// Smallest element length in metres.
    pub fn min_element_length_m(&self) -> f64 {
        self.elements
            .iter()
            .map(|e| e.length_m)
            .fold(f64::INFINITY, f64::min)
    }
    /// The element containing depth `x` (the lower one at a node) and the local coordinate
    /// `xi` in `[0, 1]` within it; `None` outside `[0, l]`.
    pub fn locate(&self, x_m: f64) -> Option<(usize, f64)> {
        let l = self.length_m();
        if !(0.0..=l).contains(&x_m) {
            return None;
        }
        let e = match self.nodes_m.partition_point(|&xn| xn <= x_m) {
            0 => 0,
            k => (k - 1).min(self.elements.len() - 1),
        };
        let xi = (x_m - self.nodes_m[e]) / self.elements[e].length_m;
        Some((e, xi.clamp(0.0, 1.0)))
    }
}

impl Mesh {
    /// Weights for the stress at depth `x_m`: element stresses are second-order accurate at
    /// element midpoints, so the stress at `x` interpolates linearly between the two nearest
    /// midpoints of the same section (near the ends, or next to a section change where the
    /// stress itself jumps, the containing element's value alone). `None` outside `[0, l]`.
    pub fn stress_weights(&self, x_m: f64) -> Option<[(usize, f64); 2]> {
        let (e, xi) = self.locate(x_m)?;
        let ne = self.elements.len();
        let other = if xi < 0.5 {
            e.checked_sub(1)
        } else {
            (e + 1 < ne).then_some(e + 1)
        };
        match other {
            Some(o) if self.elements[o].section == self.elements[e].section => {
                let mid = |k: usize| 0.5 * (self.nodes_m[k] + self.nodes_m[k + 1]);
                let (me, mo) = (mid(e), mid(o));
                let w_o = (x_m - me) / (mo - me);
                Some([(e, 1.0 - w_o), (o, w_o)])
            }
            _ => Some([(e, 1.0), (e, 0.0)]),
        }
    }
}

/// Splits `total` elements among segments proportionally to `lengths` (largest remainder),
/// each getting at least one.
fn split_count(total: usize, lengths: &[f64]) -> Vec<usize> {
    let sum: f64 = lengths.iter().sum();
    let spare = total - lengths.len();
    let ideal: Vec<f64> = lengths.iter().map(|l| spare as f64 * l / sum).collect();
    let mut counts: Vec<usize> = ideal.iter().map(|v| v.floor() as usize + 1).collect();
    let mut left = total - counts.iter().sum::<usize>();
    let mut order: Vec<usize> = (0..lengths.len()).collect();
    order.sort_by(|&a, &b| {
        let ra = ideal[a] - ideal[a].floor();
        let rb = ideal[b] - ideal[b].floor();
        rb.total_cmp(&ra).then(a.cmp(&b))
    });
    for &i in order.iter().cycle() {
        if left == 0 {
            break;
        }
        counts[i] += 1;
        left -= 1;
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Section;

    fn sec(l: f64) -> Section {
        crate::reference::paper_section(l)
    }

    #[test]
    fn counts_follow_lengths_and_sum_up() {
        let s = DrillString::new(vec![sec(100.0), sec(20.0), sec(0.5)]).unwrap();
        let m = Mesh::build(&s, MeshResolution::Elements(100));
        assert_eq!(m.element_count(), 100);
        assert_eq!(m.node_count(), 101);
        assert!((m.length_m() - 120.5).abs() < 1e-12);
        // every section boundary is a node
        for b in s.section_boundaries_m() {
            assert!(m.nodes_m().iter().any(|&x| (x - b).abs() < 1e-9), "{b}");
        }
    }

    #[test]
    fn courant_matched_counts_put_each_section_at_the_courant_number() {
        // Same steel (a = 5122.70 m/s), 100 m and 1 m: dt = nu h / a with h = 0.04 m gives
        // 2500 and 25 elements, each at exactly nu.
        let steel = |l: f64, area: f64| Section {
            length_m: l,
            area_m2: area,
            density_kg_m3: 7850.0,
            youngs_modulus_pa: 2.06e11,
        };
        let s = DrillString::new(vec![steel(100.0, 0.0057), steel(1.0, 0.02)]).unwrap();
        let a = s.sections()[0].wave_speed_m_s();
        let nu = std::f64::consts::FRAC_1_SQRT_2;
        let res = MeshResolution::CourantMatched {
            dt_s: nu * 0.04 / a,
            courant: nu,
            at_most: false,
        };
        assert_eq!(Mesh::section_counts(&s, res), vec![2500, 25]);
        let m = Mesh::build(&s, res);
        assert_eq!(m.element_count(), 2525);
        assert!((m.length_m() - 101.0).abs() < 1e-12);
        // A section shorter than one element still gets one.
        let short = DrillString::new(vec![steel(10.0, 0.0057), steel(0.001, 0.02)]).unwrap();
        assert_eq!(Mesh::section_counts(&short, res)[1], 1);
        // Rounded down: 100 m at dt = h / a with h = 1 / 24.6 m gives floor(2460) = 2460 and
        // the 1 m body floor(24.6) = 24 (Courant number 0.984, not above 1).
        let down = MeshResolution::CourantMatched {
            dt_s: 1.0 / (24.6 * a),
            courant: 1.0,
            at_most: true,
        };
        assert_eq!(Mesh::section_counts(&s, down), vec![2460, 24]);
    }

    #[test]
    fn stress_weights_interpolate_between_midpoints() {
        let s = DrillString::uniform(sec(10.0));
        let m = Mesh::build(&s, MeshResolution::Elements(10));
        // x = 3.0 is the node between elements 2 (mid 2.5) and 3 (mid 3.5): half each.
        let w = m.stress_weights(3.0).unwrap();
        assert_eq!(w[0].0, 3);
        assert!((w[0].1 - 0.5).abs() < 1e-12 && (w[1].1 - 0.5).abs() < 1e-12 && w[1].0 == 2);
        // At an element midpoint: that element alone.
        let w = m.stress_weights(3.5).unwrap();
        assert!((w[0].1 - 1.0).abs() < 1e-12 && w[1].1.abs() < 1e-12);
        // Ends: the end element.
        assert_eq!(m.stress_weights(0.1).unwrap(), [(0, 1.0), (0, 0.0)]);
    }

    #[test]
    fn locate_finds_element_and_local_coordinate() {
        let s = DrillString::uniform(sec(10.0));
        let m = Mesh::build(&s, MeshResolution::Elements(10));
        assert_eq!(m.locate(0.0), Some((0, 0.0)));
        assert_eq!(m.locate(10.0), Some((9, 1.0)));
        let (e, xi) = m.locate(3.25).unwrap();
        assert_eq!(e, 3);
        assert!((xi - 0.25).abs() < 1e-12);
        assert_eq!(m.locate(-0.1), None);
        assert_eq!(m.locate(10.1), None);
    }
}
