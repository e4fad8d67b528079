//! DEM cells as the FEM batch material (issue 5).
