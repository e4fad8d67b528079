//! The periodic cell of bonded disks (the RVE of fe2dem): particles, contacts
//! with shear history and bonds, the bonded linear law, central-difference
//! integration with local damping, homogenisation, and packing files.
//!
//! Knows nothing about the FEM. Sign conventions: stresses returned by
//! [`homogenize`] are compression positive (geomechanics), as in every
//! input and output of fe2dem; the tangent is given for tension-positive
//! stress (mechanics), as the FEM uses it.

pub mod cell;
pub mod contacts;
pub mod control;
pub mod error;
pub mod frame;
pub mod homogenize;
pub mod io;
pub mod kernel;
pub mod labtest;
pub mod laws;
pub mod material;
pub mod neighbor;
pub mod onset;
pub mod packing;
pub mod particles;
pub mod prepare;
pub mod rve;
mod rve_check;
pub mod tangent;

pub use cell::PeriodicCell;
pub use contacts::{BondBreaks, PairState, Pairs};
pub use material::{DemSettings, Material, MaterialFile};
pub use particles::Particles;
pub use rve::{Rve, Stepper};
