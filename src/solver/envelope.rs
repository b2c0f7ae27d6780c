//! The stress envelope along the string (`/envelope`, issue 18 item 3): max tension and max
//! compression per node over the run, with their times. The nodal stress is the one of the
//! field snapshots, `sigma_i = E (u_{i+1} - u_{i-1}) / (2 h)` for equal elements, in general the
//! mean of the two adjacent element stresses `E_e (u_{e+1} - u_e) / L_e` (one-sided at the ends;
//! `docs/physics.md` §6 "Finite elements and time integration").
//!
//! Two ways to take it ([`EnvelopeRecord::every_step`]):
//!
//! * **Field snapshots** (the default): at the field nodes, at the field snapshot times only
//!   (`[output] field_rate_hz`); a peak between two snapshots is not seen.
//! * **Every step** ([`ExactEnvelope`], `dthsim run --exact-envelope`): the max / min over
//!   *every* integration step, at every node of the string where the formulation gives it:
//!   - physical coordinates: every element's stress from the displacements at every step
//!     (`O(nodes)` per step; the run is put in physical coordinates when its damping allows);
//!   - modal coordinates of a uniform free chain (the paper's constant modal damping needs
//!     modal coordinates): the engine jumps one step at a time and the nodal displacements
//!     of two consecutive steps come from one fast transform ([`super::field_dct`]: the first
//!     state in the real, the second in the imaginary part; the transform is real), i.e.
//!     `O(N log N)` per two steps;
//!   - other modal runs: the field nodes' stress rows at every step (`O(field nodes x modes)`).
//!
//!   The value at a node and step is the same quantity a field snapshot at that step would
//!   report, to the rounding of the transform (`tests/envelope_exact.rs`).

use super::field_dct::DctField;

/// Max tension and max compression per node over the run (the `/envelope` message).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EnvelopeRecord {
    /// Time of the message (end of the run), s.
    pub t_s: f64,
    /// Node index of each node of the envelope (the field nodes, or every node).
    pub node_index: Vec<usize>,
    /// Depth of each node below the top, m.
    pub depth_m: Vec<f64>,
    /// Largest stress (tension positive) per node, Pa (`<= 0` if never in tension).
    pub max_tension_pa: Vec<f64>,
    /// Its time, s.
    pub t_max_tension_s: Vec<f64>,
    /// Largest compression per node as a positive number, Pa (`-min stress`).
    pub max_compression_pa: Vec<f64>,
    /// Its time, s.
    pub t_max_compression_s: Vec<f64>,
    /// Field snapshots written during the run (in the default mode, the states the envelope
    /// is taken over).
    pub snapshots: u64,
    /// `true`: taken over every integration step (`ExactEnvelope`); `false`: over the
    /// field snapshots.
    pub every_step: bool,
    /// States the envelope is taken over (every step from the initial state on, or the
    /// snapshots).
    pub steps: u64,
}

impl EnvelopeRecord {
    /// An empty envelope over the nodes `node_index` at depths `depth_m`.
    pub fn new(node_index: Vec<usize>, depth_m: Vec<f64>, every_step: bool) -> Self {
        let n = node_index.len();
        Self {
            t_s: 0.0,
            node_index,
            depth_m,
            max_tension_pa: vec![f64::NEG_INFINITY; n],
            t_max_tension_s: vec![0.0; n],
            max_compression_pa: vec![f64::NEG_INFINITY; n],
            t_max_compression_s: vec![0.0; n],
            snapshots: 0,
            every_step,
            steps: 0,
        }
    }

    /// Takes the nodal stresses `stress_pa` (one per node, in `node_index` order) of the state
    /// at `t_s`. The first time of an extremum is kept.
    pub fn update(&mut self, t_s: f64, stress_pa: &[f64]) {
        let n = self.node_index.len();
        let it = stress_pa
            .iter()
            .zip(&mut self.max_tension_pa[..n])
            .zip(&mut self.t_max_tension_s[..n])
            .zip(&mut self.max_compression_pa[..n])
            .zip(&mut self.t_max_compression_s[..n]);
        for ((((&s, hi), thi), lo), tlo) in it {
            if s > *hi {
                *hi = s;
                *thi = t_s;
            }
            if -s > *lo {
                *lo = -s;
                *tlo = t_s;
            }
        }
        self.steps += 1;
        self.t_s = t_s;
    }
}

/// Where the stress at every step comes from.
#[derive(Debug, Clone)]
pub(super) enum Source {
    /// Physical displacements (`node_dof[i]`: the DOF of node `i`, `None` for a fixed node).
    Physical {
        node_dof: Vec<Option<usize>>,
        /// `E_e` and `L_e` of each element.
        young_pa: Vec<f64>,
        length_m: Vec<f64>,
        /// Element stresses of the step.
        elem_pa: Vec<f64>,
    },
    /// Modal coordinates of a uniform free chain: every node by the transform, two steps at
    /// a time (`held`: the modal displacements and time of a step not yet transformed).
    Dct {
        dct: Box<DctField>,
        held: Vec<f64>,
        held_t: Option<f64>,
        second: Vec<f64>,
    },
    /// Modal coordinates: the field nodes' stress rows (in the driver's reconstruction).
    Rows,
}

/// The envelope over every integration step: the driver builds it for its source
/// ([`ExactEnvelope::new_physical`], [`ExactEnvelope::new_dct`], [`ExactEnvelope::new_rows`])
/// and calls [`ExactEnvelope::observe`] with each state (after every step, and the initial
/// state), or hands it the field nodes' stresses ([`ExactEnvelope::stresses`]), and
/// [`ExactEnvelope::flush`] at the end. Buffers are allocated once.
#[derive(Debug, Clone)]
pub(super) struct ExactEnvelope {
    pub(super) source: Source,
    /// Nodal stresses of the step.
    pub(super) node_pa: Vec<f64>,
}

impl ExactEnvelope {
    /// From physical displacements, at every node.
    pub(super) fn new_physical(
        node_dof: Vec<Option<usize>>,
        elements: &[crate::model::mesh::Element],
    ) -> Self {
        let ne = elements.len();
        Self {
            source: Source::Physical {
                node_dof,
                young_pa: elements.iter().map(|e| e.youngs_modulus_pa).collect(),
                length_m: elements.iter().map(|e| e.length_m).collect(),
                elem_pa: vec![0.0; ne],
            },
            node_pa: vec![0.0; ne + 1],
        }
    }

    /// From modal coordinates by the transform `dct` over `nodes` nodes, at every node.
    pub(super) fn new_dct(dct: Box<DctField>, modes: usize, nodes: usize) -> Self {
        Self {
            source: Source::Dct {
                dct,
                held: vec![0.0; modes],
                held_t: None,
                second: vec![0.0; nodes],
            },
            node_pa: vec![0.0; nodes],
        }
    }

    /// From the field nodes' stress rows (the driver computes them into `node_pa`).
    pub(super) fn new_rows(field_nodes: usize) -> Self {
        Self {
            source: Source::Rows,
            node_pa: vec![0.0; field_nodes],
        }
    }

    /// Takes the state `(t, u)` (physical displacements or modal coordinates) into `rec`.
    /// Does nothing for [`Source::Rows`] (see [`ExactEnvelope::stresses`]).
    pub(super) fn observe(&mut self, t: f64, u: &[f64], rec: &mut EnvelopeRecord) {
        match &mut self.source {
            Source::Physical {
                node_dof,
                young_pa,
                length_m,
                elem_pa,
            } => {
                let at = |i: usize| node_dof[i].map_or(0.0, |d| u[d]);
                let ne = elem_pa.len();
                // the field snapshot's arithmetic (driver `field_into`), bit for bit
                for e in 0..ne {
                    elem_pa[e] = young_pa[e] * (at(e + 1) - at(e)) / length_m[e];
                }
                let s = &mut self.node_pa;
                s[0] = elem_pa[0];
                s[ne] = elem_pa[ne - 1];
                for i in 1..ne {
                    s[i] = 0.5 * (elem_pa[i - 1] + elem_pa[i]);
                }
                rec.update(t, s);
            }
            Source::Dct {
                dct,
                held,
                held_t,
                second,
            } => match held_t.take() {
                None => {
                    held.copy_from_slice(u);
                    *held_t = Some(t);
                }
                Some(t0) => {
                    dct.stress_pair_into(held, u, &mut self.node_pa, second);
                    rec.update(t0, &self.node_pa);
                    rec.update(t, second);
                }
            },
            Source::Rows => {}
        }
    }

    /// Takes the stresses the driver put into `node_pa` (field nodes, [`Source::Rows`]).
    pub(super) fn stresses(&mut self, t: f64, rec: &mut EnvelopeRecord) {
        rec.update(t, &self.node_pa);
    }

    /// Takes a state still held for the transform (the run's last, odd one).
    pub(super) fn flush(&mut self, rec: &mut EnvelopeRecord) {
        if let Source::Dct {
            dct,
            held,
            held_t,
            second,
        } = &mut self.source
        {
            if let Some(t0) = held_t.take() {
                dct.stress_pair_into(held, held, &mut self.node_pa, second);
                rec.update(t0, &self.node_pa);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two states per transform: each equals the nodal stress of its state by an `O(N²)`
    /// cosine sum (`u(i) = sum_{j >= 1} s_j q_j cos(pi j (N - i) / N)`, angles reduced exactly),
    /// to 1e-12 of the larger state's largest stress: the transform rounds at ~1e-15 of the
    /// whole complex input, so a second state much larger than the first leaks its rounding
    /// into it (consecutive steps are of one size; a snapshot's velocity part is not).
    #[test]
    fn paired_transform_equals_the_cosine_sum() {
        let n = 300;
        let scale: Vec<f64> = (0..=n).map(|j| 1.0 / (1.0 + j as f64).sqrt()).collect();
        let g = 5e12;
        let mut dct = DctField::new(n, scale.clone(), g).unwrap();
        let mut x = 12345u64;
        let mut rnd = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let direct = |q: &[f64]| -> Vec<f64> {
            let u: Vec<f64> = (0..=n)
                .map(|i| {
                    let m = n - i;
                    (1..=n)
                        .map(|j| {
                            let r = (j * m) % (2 * n);
                            scale[j] * q[j] * (std::f64::consts::PI * r as f64 / n as f64).cos()
                        })
                        .sum()
                })
                .collect();
            (0..=n)
                .map(|i| match i {
                    0 => g * (u[1] - u[0]),
                    i if i == n => g * (u[n] - u[n - 1]),
                    i => 0.5 * g * (u[i + 1] - u[i - 1]),
                })
                .collect()
        };
        let peak = |s: &[f64]| s.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for ratio in [1.0, 1e3] {
            let qa: Vec<f64> = (0..=n).map(|j| 1e-4 * rnd() / (1.0 + j as f64)).collect();
            let qb: Vec<f64> = (0..=n)
                .map(|j| ratio * 1e-4 * rnd() / (1.0 + j as f64))
                .collect();
            let (mut sa, mut sb) = (vec![0.0; n + 1], vec![0.0; n + 1]);
            dct.stress_pair_into(&qa, &qb, &mut sa, &mut sb);
            let (wa, wb) = (direct(&qa), direct(&qb));
            let scale = peak(&wa).max(peak(&wb));
            for (got, want) in [(&sa, &wa), (&sb, &wb)] {
                let worst = got
                    .iter()
                    .zip(want)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(
                    scale > 0.0 && worst <= 1e-12 * scale,
                    "ratio {ratio}: {worst:e} of {scale:e}"
                );
            }
        }
    }
}
