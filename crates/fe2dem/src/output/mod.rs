//! Output writers: the numeric CSV format, the run's CSV columns, VTU
//! fields and figures (PNG/SVG).

pub mod csv;
pub mod curve;
pub mod plot;
pub mod schema;
pub mod vtk;
