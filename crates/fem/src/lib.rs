//! Plane-strain Q8 FEM (issue 4). Knows nothing about DEM.
