//! Input and output of packings in exchange formats.
//!
//! - [`xyr`]: the packing text format v1 (`.xyr`, `docs/cli.md`, "Packing text
//!   format v1").

pub(crate) mod pack_v2;
pub mod xyr;

pub use xyr::{PairLine, XyrPacking, parse_xyr, read_xyr, write_xyr, write_xyr_file};
