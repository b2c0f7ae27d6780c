//! The drill-string model: sections, mesh, element matrices and global assembly (paper Eq. 1,
//! `rho S u_tt + c u_t - E S u_xx = f(x, t)`, `x` from the top down, SI units).

pub mod assembly;
mod damping;
pub mod element;
pub mod mesh;
mod section;

pub use assembly::{FeModel, TopBoundary};
pub use damping::Damping;
pub use element::MassMatrix;
pub use mesh::{Element, Mesh, MeshResolution};
pub use section::{DrillString, Section};
