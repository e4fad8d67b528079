//! Element formulations. Only the eight-node serendipity quadrilateral is
//! needed (SPEC §2).

pub mod q8;
