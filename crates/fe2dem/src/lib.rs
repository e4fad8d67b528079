//! fe2dem as a library: everything the `fe2dem` binary does, which parses
//! its command line (`cli.rs`) and calls these (`docs/cli.md`).
//!
//! - [`case`]: the case file (serde TOML, one struct per table; the doc
//!   comments are the reference).
//! - [`run`]: the coupled run (`fe2dem run`, `fe2dem demo`): its output
//!   folder, checkpoints, log, progress and per-step outputs.
//! - [`output`]: the numeric CSV format, the run's CSV columns, VTU fields
//!   and figures.
//! - [`report`]: `fe2dem report`, figures and report.md of a run folder.
//! - [`commands`]: `fe2dem rve …` and `fe2dem bench …`, with their
//!   arguments.
//! - [`limits`] (memory and work estimates checked before a run),
//!   [`resume`] (which keys may change on `--resume`), [`packing`] (reading
//!   packings and material files), [`assets`] (the built-in cell),
//!   [`error`] (the exit status of an error).
//! - `mpi` (cargo feature `mpi`): the cells on MPI ranks under `mpirun`.

pub mod assets;
pub mod case;
pub mod commands;
pub mod error;
pub mod limits;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod output;
pub mod packing;
pub mod report;
pub mod resume;
pub mod run;
pub mod toml_lines;
