//! Global assembly of the FE system `M u'' + C u' + K u = f` (Eq. 1 discretised).
//!
//! The matrices are tridiagonal (two-node elements in a chain). The sparsity pattern (CSR,
//! `sprs`) is built once; each element owns four slots in the value array, so re-assembly
//! after a parameter change only refills values (`assemble_into`).
//!
//! Boundary conditions at the top (`x = 0`):
//! * free (the paper's sliding top, Eq. 14): nothing is added;
//! * fixed: node 0 is removed from the system (its displacement is zero);
//! * spring and dashpot to the rig: `k_top` is added to `K[0,0]` and `c_top` to the damping
//!   matrix `C[0,0]`; an optional constant feed force acts on node 0 along `+x`.
//!
//! The bottom node is free and carries the excitation `F(t)` (see `crate::excitation`).

use sprs::CsMat;

use super::element::{self, MassMatrix};
use super::mesh::Mesh;

/// Boundary condition at the top of the string.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TopBoundary {
    /// Free to slide along the mast (the paper's case).
    Free,
    /// Displacement held at zero.
    Fixed,
    /// Linear spring (N/m) and dashpot (N s/m) to the rig.
    Spring {
        /// Spring stiffness in N/m (> 0).
        stiffness_n_m: f64,
        /// Dashpot coefficient in N s/m (>= 0).
        damping_n_s_m: f64,
    },
}

/// Sparsity pattern of a chain of two-node elements plus each element's value slots.
#[derive(Debug, Clone)]
pub struct ChainPattern {
    indptr: Vec<usize>,
    indices: Vec<usize>,
    /// For element `e`: slots of (local 0,0), (0,1), (1,0), (1,1) in the value array;
    /// `None` where a local DOF is constrained.
    slots: Vec<[Option<usize>; 4]>,
    /// Equation number of each node (`None` if constrained).
    dof_of_node: Vec<Option<usize>>,
}

impl ChainPattern {
    /// Builds the pattern for `nodes` nodes in a chain; `fixed_top` removes node 0.
    pub fn new(nodes: usize, fixed_top: bool) -> Self {
        let dof_of_node: Vec<Option<usize>> = (0..nodes)
            .map(|n| match (fixed_top, n) {
                (true, 0) => None,
                (true, n) => Some(n - 1),
                (false, n) => Some(n),
            })
            .collect();
        let ndof = dof_of_node.iter().flatten().count();
        let mut indptr = Vec::with_capacity(ndof + 1);
        let mut indices = Vec::with_capacity(3 * ndof);
        indptr.push(0);
        for r in 0..ndof {
            if r > 0 {
                indices.push(r - 1);
            }
            indices.push(r);
            if r + 1 < ndof {
                indices.push(r + 1);
            }
            indptr.push(indices.len());
        }
        let slot = |r: usize, c: usize| -> usize {
            let row = &indices[indptr[r]..indptr[r + 1]];
            indptr[r] + row.iter().position(|&j| j == c).unwrap_or(usize::MAX)
        };
        let slots = (0..nodes.saturating_sub(1))
            .map(|e| {
                let (a, b) = (dof_of_node[e], dof_of_node[e + 1]);
                [
                    a.map(|a| slot(a, a)),
                    a.zip(b).map(|(a, b)| slot(a, b)),
                    a.zip(b).map(|(a, b)| slot(b, a)),
                    b.map(|b| slot(b, b)),
                ]
            })
            .collect();
        Self {
            indptr,
            indices,
            slots,
            dof_of_node,
        }
    }

    /// Number of equations.
    pub fn dof_count(&self) -> usize {
        self.indptr.len() - 1
    }
    /// Equation number of a node, `None` if the node is constrained.
    pub fn dof_of_node(&self, node: usize) -> Option<usize> {
        self.dof_of_node[node]
    }
    /// Number of stored values.
    pub fn nnz(&self) -> usize {
        self.indices.len()
    }

    /// Adds the element matrices given by `local(e)` into `values` (zeroed first).
    pub fn assemble_into(&self, values: &mut [f64], mut local: impl FnMut(usize) -> [f64; 4]) {
        values.iter_mut().for_each(|v| *v = 0.0);
        for (e, slots) in self.slots.iter().enumerate() {
            let m = local(e);
            for (s, v) in slots.iter().zip(m) {
                if let Some(s) = s {
                    values[*s] += v;
                }
            }
        }
    }

    /// A CSR matrix with this pattern and the given values.
    pub fn to_csr(&self, values: Vec<f64>) -> CsMat<f64> {
        let n = self.dof_count();
        CsMat::new((n, n), self.indptr.clone(), self.indices.clone(), values)
    }
}

/// The assembled FE model of the string: immutable, `Sync`.
#[derive(Debug, Clone)]
pub struct FeModel {
    mesh: Mesh,
    mass_kind: MassMatrix,
    top: TopBoundary,
    pattern: ChainPattern,
    stiffness: CsMat<f64>,
    mass: CsMat<f64>,
}

impl FeModel {
    /// Assembles `K` and `M` for the mesh, mass matrix kind and top boundary.
    pub fn new(mesh: Mesh, mass_kind: MassMatrix, top: TopBoundary) -> Self {
        let pattern = ChainPattern::new(mesh.node_count(), top == TopBoundary::Fixed);
        let mut kv = vec![0.0; pattern.nnz()];
        let mut mv = vec![0.0; pattern.nnz()];
        let els = mesh.elements();
        pattern.assemble_into(&mut kv, |e| {
            let k = element::stiffness(&els[e]);
            [k[(0, 0)], k[(0, 1)], k[(1, 0)], k[(1, 1)]]
        });
        pattern.assemble_into(&mut mv, |e| {
            let m = element::mass(&els[e], mass_kind);
            [m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]]
        });
        let mut stiffness = pattern.to_csr(kv);
        if let TopBoundary::Spring { stiffness_n_m, .. } = top {
            if let Some(v) = stiffness.get_mut(0, 0) {
                *v += stiffness_n_m;
            }
        }
        let mass = pattern.to_csr(mv);
        Self {
            mesh,
            mass_kind,
            top,
            pattern,
            stiffness,
            mass,
        }
    }

    /// The mesh.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }
    /// The mass matrix kind.
    pub fn mass_kind(&self) -> MassMatrix {
        self.mass_kind
    }
    /// The top boundary.
    pub fn top(&self) -> TopBoundary {
        self.top
    }
    /// Sparsity pattern and DOF numbering.
    pub fn pattern(&self) -> &ChainPattern {
        &self.pattern
    }
    /// Global stiffness matrix `K` (N/m), CSR.
    pub fn stiffness(&self) -> &CsMat<f64> {
        &self.stiffness
    }
    /// Global mass matrix `M` (kg), CSR.
    pub fn mass(&self) -> &CsMat<f64> {
        &self.mass
    }
    /// Number of equations.
    pub fn dof_count(&self) -> usize {
        self.pattern.dof_count()
    }
    /// Equation number of the bottom node (where `F(t)` acts).
    pub fn bottom_dof(&self) -> usize {
        self.dof_count() - 1
    }
    /// Whether the system has a rigid-body mode (free top: `K` is singular).
    pub fn has_rigid_body_mode(&self) -> bool {
        self.top == TopBoundary::Free
    }
    /// Total mass `1^T M 1` in kg, summed over all nodes (constrained ones included).
    pub fn total_mass_kg(&self) -> f64 {
        self.mesh
            .elements()
            .iter()
            .map(|e| element::mass(e, self.mass_kind).sum())
            .sum()
    }
    /// Dense copies of `K` and `M` (row-major `n x n`), for modal analysis.
    pub fn dense_matrices(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.dof_count();
        let mut k = vec![0.0; n * n];
        let mut m = vec![0.0; n * n];
        for (v, (r, c)) in self.stiffness.iter() {
            k[r * n + c] = *v;
        }
        for (v, (r, c)) in self.mass.iter() {
            m[r * n + c] = *v;
        }
        (k, m)
    }
}
