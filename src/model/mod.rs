//! The drill-string model: sections, mesh, element matrices and global assembly (paper Eq. 1).

mod section;

pub use section::{DrillString, Section};
