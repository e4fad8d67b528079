//! Element formulations. Only the eight-node serendipity quadrilateral is
//! needed (`docs/model.md`, "Mesh, element and quadrature").

pub mod q8;
