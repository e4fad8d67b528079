//! Contact laws, one file per law (`docs/model.md`, "Contact law"). A law
//! is two functions over the kinematics the kernel computes once per pair:
//!
//! - [`ContactLaw::lanes`], the common case, branch-free and generic over
//!   [`Lane`] so that one body of code serves one pair (`f64`) and four or
//!   eight pairs (AVX2, AVX-512) with the same bits; it flags the pairs it
//!   does not cover as rare;
//! - [`ContactLaw::update`], the scalar law of one pair, which the kernel
//!   runs for the rare pairs (a bond that breaks, a contact that goes).
//!
//! The step loop is generic over the law (monomorphised, no run-time
//! dispatch in the inner loop); [`LawChoice`] picks the law once per force
//! pass.

pub mod bonded_linear;
pub mod parallel_bond;

pub use bonded_linear::BondedLinear;
pub use parallel_bond::ParallelBond;

use crate::contacts::PairState;
use crate::kernel::lane::Lane;
use crate::material::{Law, Material};

/// Kinematics of one pair in the current step (read-only input of the
/// scalar law): [`LaneKin`] of one lane.
pub type Kinematics = LaneKin<f64>;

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
    /// The law's own state ([`crate::Pairs::bond`]).
    pub bond: &'a mut [f64; 4],
}

/// The kinematics of one or more pairs (lanes) in the current step, from
/// the positions x_n and H_n and the velocities of the half step before
/// (`docs/model.md`, "Periodic cell and its kinematics").
#[derive(Debug, Clone, Copy)]
pub struct LaneKin<L> {
    /// Overlap δ = r_i + r_j − |l| (m), positive in compression.
    pub delta: L,
    /// Relative tangential displacement of j with respect to i at the
    /// contact point over this step, along t (m), rotations included.
    pub dut: L,
    /// Relative normal displacement over this step, closing positive (m):
    /// −(v_rel · n) dt.
    pub dun: L,
    /// Relative rotation over this step, (ω_j − ω_i) dt (rad).
    pub dtheta: L,
    /// Contact normal n = l/|l|.
    pub nx: L,
    /// See `nx`.
    pub ny: L,
    /// Radius of disk i (m).
    pub ri: L,
    /// Radius of disk j (m).
    pub rj: L,
}

impl Kinematics {
    /// Kinematics with overlap `delta` and tangential displacement `dut`
    /// only (no normal motion, no rotation; n = (1, 0), unit radii): what
    /// a law test along one axis needs.
    pub fn new(delta: f64, dut: f64) -> Self {
        LaneKin {
            delta,
            dut,
            dun: 0.0,
            dtheta: 0.0,
            nx: 1.0,
            ny: 0.0,
            ri: 1.0,
            rj: 1.0,
        }
    }
}

/// The stored state of one or more pairs (lanes), read by [`ContactLaw::lanes`].
#[derive(Clone, Copy)]
pub struct LanePair<L: Lane> {
    /// Normal stiffness (N/m).
    pub kn: L,
    /// Tangential stiffness (N/m).
    pub kt: L,
    /// Tensile bond strength (N).
    pub an: L,
    /// Shear bond strength (N).
    pub at: L,
    /// Shear force before the step (N).
    pub fs0: L,
    /// Normal force before the step (N).
    pub fn0: L,
    /// The law's own state before the step ([`crate::Pairs::bond`]; zeros
    /// unless [`ContactLaw::BOND_STATE`]).
    pub bond: [L; 4],
    /// The pair is open (no contact).
    pub open: L::M,
    /// The pair is bonded.
    pub bonded: L::M,
    /// The pair is a frictional contact.
    pub frictional: L::M,
}

/// What [`ContactLaw::lanes`] gives: the forces of the common case and the
/// lanes it does not cover. For an open pair the forces are ignored.
#[derive(Clone, Copy)]
pub struct LawOut<L: Lane> {
    /// Normal force (N, compression positive).
    pub f_n: L,
    /// Shear force on j along t (N).
    pub f_s: L,
    /// The law's own state after the step (ignored unless
    /// [`ContactLaw::BOND_STATE`]; the last value is the moment on j).
    pub bond: [L; 4],
    /// Lanes left to [`ContactLaw::update`].
    pub rare: L::M,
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

/// A contact law.
pub trait ContactLaw: Copy + Send + Sync + std::fmt::Debug {
    /// The law keeps its own per-pair state in [`crate::Pairs::bond`] and
    /// applies the moment stored there (the kernel reads and writes it only
    /// then).
    const BOND_STATE: bool = false;

    /// The law with the parameters of `material`.
    fn new(material: &Material) -> Self;

    /// The common case of bonded and frictional pairs, branch-free, for
    /// every lane of `L` with the same IEEE operations in the same order.
    /// Lanes it cannot decide without branching (and lanes with a NaN) are
    /// flagged `rare` and done by [`ContactLaw::update`]; open pairs are
    /// the kernel's (it flags those that start to touch).
    fn lanes<L: Lane>(&self, kin: &LaneKin<L>, pair: &LanePair<L>) -> LawOut<L>;

    /// The scalar law of one contact: given the kinematics, returns the
    /// normal force (N, compression positive) and updates the shear force
    /// and state in place. A state left at [`PairState::Open`] means the
    /// contact is removed (its forces are then zero). For a lane that
    /// [`ContactLaw::lanes`] does not flag, it gives the same bits.
    fn update(&self, kin: &Kinematics, pair: PairForce<'_>) -> (f64, Event);
}

/// How a stepper picks its law: every [`ContactLaw`] is a choice of itself
/// (the force pass monomorphised for it); [`ByMaterial`] picks the law of
/// the cell's material once per force pass.
pub trait LawChoice: Send + Sync + std::fmt::Debug {
    /// Run `pass` with the law of `material`.
    fn with_law<R>(material: &Material, pass: impl LawPass<R>) -> R;
}

/// A computation to run with a law (the force pass).
pub trait LawPass<R> {
    /// Run it with `law`.
    fn run<W: ContactLaw>(self, law: &W) -> R;
}

/// The law of the cell's material, picked once per force pass (the
/// default of [`crate::Stepper`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct ByMaterial;

impl LawChoice for ByMaterial {
    fn with_law<R>(material: &Material, pass: impl LawPass<R>) -> R {
        match material.law {
            Law::BondedLinear => pass.run(&BondedLinear::new(material)),
            Law::ParallelBond => pass.run(&ParallelBond::new(material)),
        }
    }
}

impl LawChoice for ParallelBond {
    fn with_law<R>(material: &Material, pass: impl LawPass<R>) -> R {
        pass.run(&ParallelBond::new(material))
    }
}

impl LawChoice for BondedLinear {
    fn with_law<R>(material: &Material, pass: impl LawPass<R>) -> R {
        pass.run(&BondedLinear::new(material))
    }
}

/// The stiffnesses with which pair `p` of `rve` enters the cell tangents
/// (`docs/model.md`, "Cell tangents"): normal, tangential (N/m) and
/// bending (N m/rad, on the relative rotation θ_j − θ_i). The bonded
/// linear law's pair springs k_n, k_t; under the parallel bond, a bond adds
/// its beam, k̄_n A, k̄_s A and k̄_n I, to the contact springs, which count
/// only while the disks overlap.
pub fn tangent_stiffness(rve: &crate::Rve, p: usize) -> (f64, f64, f64) {
    let (kn, kt) = (rve.pairs.kn[p], rve.pairs.kt[p]);
    if rve.material.law != Law::ParallelBond || rve.pairs.state[p] != PairState::Bonded {
        return (kn, kt, 0.0);
    }
    let (i, j) = (rve.pairs.i[p] as usize, rve.pairs.j[p] as usize);
    let s = ParallelBond::new(&rve.material).section(rve.parts.radius[i], rve.parts.radius[j]);
    let touching = if rve.geometry(p).1 > 0.0 { 1.0 } else { 0.0 };
    (touching * kn + s.kn, touching * kt + s.ks, s.kb)
}

/// The pair stiffnesses of a contact between disks of radii `ri`, `rj`:
/// k_n = E_c · 2 r_i r_j / (r_i + r_j), k_t = ν_c k_n (`docs/model.md`,
/// "Contact law"). The one place they are computed.
#[inline]
pub fn pair_stiffness(material: &Material, ri: f64, rj: f64) -> (f64, f64) {
    let kn = material.contact_modulus * 2.0 * ri * rj / (ri + rj);
    (kn, material.stiffness_ratio * kn)
}
