//! Output writers: figures (PNG/SVG).

pub mod plot;
pub mod vtk;
