//! Contact laws, one file per law. A law reads the kinematics of one contact
//! and updates that contact's force state; the step loop is generic over the
//! law (monomorphised, no run-time dispatch in the inner loop).

pub mod bonded_linear;

pub use bonded_linear::BondedLinear;

use crate::contacts::PairState;

/// Kinematics of one touching pair in the current step (read-only input of a law).
#[derive(Debug, Clone, Copy)]
pub struct Kinematics {
    /// Overlap δ = r_i + r_j − |l| (m), positive in compression.
    pub delta: f64,
    /// Relative tangential displacement of j with respect to i at the contact
    /// point over this step, along t (m), both rotations included.
    pub dut: f64,
}

/// Per-pair constants and mutable state a law works on.
#[derive(Debug)]
pub struct PairForce<'a> {
    /// Normal stiffness (N/m).
    pub kn: f64,
    /// Tangential stiffness (N/m).
    pub kt: f64,
    /// Tensile bond strength (N).
    pub an: f64,
    /// Shear bond strength (N).
    pub at: f64,
    /// Contact state.
    pub state: &'a mut PairState,
    /// Shear force on j along t (N).
    pub fs: &'a mut f64,
}

/// What happened to a contact in a force update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// Nothing of note.
    None,
    /// The bond broke in tension; the contact is gone.
    BrokeTension,
    /// The bond broke in shear; a frictional contact remains (or is removed
    /// if it is in tension).
    BrokeShear,
}

/// A contact law: given the kinematics, returns the normal force (N,
/// compression positive) and updates the shear force and state in place.
/// A state left at [`PairState::Open`] means the contact is removed (its
/// forces are then zero).
pub trait ContactLaw {
    /// Update one contact.
    fn update(&self, kin: Kinematics, pair: PairForce<'_>) -> (f64, Event);
}
