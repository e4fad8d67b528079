//! The bonded linear contact law of the paper (§2.1.1, Fig. 2; `docs/model.md`,
//! "Contact law"),
//! as YADE's `Law2_ScGeom6D_CohFrictPhys_CohesionMoment` with fragile bonds
//! and no moment transfer.
//!
//! - F_n = k_n δ (compression positive). An unbonded contact exists only while
//!   δ > 0; a bonded one may carry tension.
//! - F_t ← F_t − k_t Δu_t (incremental, in the rotating contact frame).
//! - Bond breaks in tension when −F_n > a_n (the contact is deleted), in
//!   shear when |F_t| > a_t + F_n tan φ; the contact is then frictional:
//!   |F_t| ≤ F_n tan φ, sliding at the limit. A frictional contact in tension
//!   (a shear break with δ < 0) is removed at once.

use super::{ContactLaw, Event, Kinematics, LaneKin, LanePair, LawOut, PairForce};
use crate::contacts::PairState;
use crate::kernel::lane::{Lane, Mask};
use crate::material::Material;

/// Bonded linear law with Coulomb friction.
#[derive(Debug, Clone, Copy)]
pub struct BondedLinear {
    /// tan φ, the inter-particle friction coefficient.
    pub tan_phi: f64,
}

impl ContactLaw for BondedLinear {
    fn new(material: &Material) -> Self {
        BondedLinear {
            tan_phi: material.tan_phi(),
        }
    }

    /// The intact bond that holds and the frictional contact that stays:
    /// F_n = k_n δ, F_s* = F_s − k_t Δu_t; a bond keeps F_s*, a frictional
    /// contact F_s* clamped to ±F_n tan φ. Rare: a bond with −F_n > a_n or
    /// |F_s*| > max(a_t + F_n tan φ, 0) (it breaks), a frictional contact
    /// with δ ≤ 0 (it goes), a NaN.
    #[inline(always)]
    fn lanes<L: Lane>(&self, kin: &LaneKin<L>, p: &LanePair<L>) -> LawOut<L> {
        let tan_phi = L::splat(self.tan_phi);
        let zero = L::splat(0.0);
        let f_n = p.kn.mul(kin.delta);
        let trial = p.fs0.sub(p.kt.mul(kin.dut));
        let fmax = f_n.mul(tan_phi);
        // The clamp as x86 min/max: it agrees with the scalar law's
        // `trial.min(fmax).max(-fmax)` unless an operand is NaN, and such a
        // lane is rare (`nan`; a NaN limit fails `bond_ok`).
        let fric = fmax.neg().max(fmax.min(trial));
        let limit = zero.max(p.at.add(f_n.mul(tan_phi)));
        let nan = trial.unord(fmax);
        // The law's break tests negated: −F_n ≤ a_n and |F_s*| ≤ limit.
        let bond_ok = f_n.neg().le(p.an).and(trial.abs().le(limit));
        let gone = kin.delta.le(zero);
        let rare = bond_ok.andnot(p.bonded).or(p.frictional.and(gone)).or(nan);
        LawOut {
            f_n,
            f_s: L::select(p.bonded, trial, fric),
            bond: p.bond,
            rare,
        }
    }

    #[inline(always)]
    fn update(&self, kin: &Kinematics, pair: PairForce<'_>) -> (f64, Event) {
        let PairForce {
            kn,
            kt,
            an,
            at,
            state,
            fs,
            ..
        } = pair;
        let fn_ = kn * kin.delta;
        match *state {
            PairState::Bonded => {
                if -fn_ > an {
                    *state = PairState::Open;
                    *fs = 0.0;
                    return (0.0, Event::BrokeTension);
                }
                let trial = *fs - kt * kin.dut;
                let limit = at + fn_ * self.tan_phi;
                if trial.abs() > limit.max(0.0) {
                    // Shear break: what remains is frictional.
                    if fn_ < 0.0 {
                        *state = PairState::Open;
                        *fs = 0.0;
                        return (0.0, Event::BrokeShear);
                    }
                    *state = PairState::Frictional;
                    let fmax = fn_ * self.tan_phi;
                    *fs = fmax.copysign(trial);
                    return (fn_, Event::BrokeShear);
                }
                *fs = trial;
                (fn_, Event::None)
            }
            PairState::Frictional => {
                if kin.delta <= 0.0 {
                    *state = PairState::Open;
                    *fs = 0.0;
                    return (0.0, Event::None);
                }
                let trial = *fs - kt * kin.dut;
                let fmax = fn_ * self.tan_phi;
                // In 2D, scaling the shear force back onto the Coulomb limit
                // is a clamp (fmax ≥ 0 here since δ > 0).
                *fs = trial.min(fmax).max(-fmax);
                (fn_, Event::None)
            }
            PairState::Open => (0.0, Event::None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(state: &mut PairState, fs: &mut f64, delta: f64, dut: f64) -> (f64, Event) {
        BondedLinear { tan_phi: 0.5 }.update(
            &Kinematics::new(delta, dut),
            PairForce {
                kn: 100.0,
                kt: 80.0,
                an: 10.0,
                at: 5.0,
                state,
                fs,
                bond: &mut [0.0; 4],
            },
        )
    }

    #[test]
    fn tension_break_exactly_at_an() {
        let (mut s, mut fs) = (PairState::Bonded, 0.0);
        // −F_n = 10 = a_n: holds.
        assert_eq!(run(&mut s, &mut fs, -0.1, 0.0), (-10.0, Event::None));
        assert_eq!(s, PairState::Bonded);
        let (f, e) = run(&mut s, &mut fs, -0.100001, 0.0);
        assert_eq!((f, e), (0.0, Event::BrokeTension));
        assert_eq!(s, PairState::Open);
    }

    #[test]
    fn shear_break_then_slide() {
        let (mut s, mut fs) = (PairState::Bonded, 0.0);
        // δ = 0.1 → F_n = 10; limit a_t + F_n tanφ = 5 + 5 = 10; k_t Δu = 8.
        run(&mut s, &mut fs, 0.1, 0.1);
        assert_eq!(s, PairState::Bonded);
        assert!((fs + 8.0).abs() < 1e-12);
        // Another 8: trial −16 > 10 → breaks, slides at F_n tanφ = 5.
        let (_, e) = run(&mut s, &mut fs, 0.1, 0.1);
        assert_eq!(e, Event::BrokeShear);
        assert_eq!(s, PairState::Frictional);
        assert!((fs + 5.0).abs() < 1e-12);
    }
}
