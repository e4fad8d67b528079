//! The parallel-bond model (Potyondy & Cundall 2004; `docs/model.md`,
//! "Parallel bond"): a finite-width cement bond between two disks, in
//! parallel with a frictional linear contact.
//!
//! The bond is a beam of half-width R̄ = λ̄ min(r_i, r_j) and the cell's
//! thickness t: area A = 2 R̄ t, second moment I = (2 R̄)³ t / 12, normal
//! and shear stiffnesses per unit area k̄_n = Ē_c / (r_i + r_j) and
//! k̄_s = ν̄ k̄_n. Per step it carries, incrementally,
//!
//! ```text
//! F̄_n ← F̄_n + k̄_n A Δu_n,   F̄_s ← F̄_s − k̄_s A Δu_t,   M̄ ← M̄ − k̄_n I Δθ,
//! ```
//!
//! (Δu_n closing positive, Δθ = (ω_j − ω_i) dt; M̄ acts on j, −M̄ on i). It
//! breaks when the largest tensile stress of its section,
//! σ̄ = −F̄_n / A + |M̄| R̄ / I, exceeds σ̄_c (tension), or else when
//! τ̄ = |F̄_s| / A exceeds τ̄_c (shear); the bond's forces then vanish.
//! The contact part acts while the disks overlap (δ > 0):
//! F_n^c = k_n δ, F_s^c = clamp(F_s^c − k_t Δu_t, ±F_n^c tan φ), with the
//! contact stiffnesses of the bonded linear law.
//!
//! Per pair, `an` and `at` hold σ̄_c and τ̄_c (Pa) and the bond state holds
//! (F_s^c, F̄_n, F̄_s, M̄); the stored F_n and F_s are the totals,
//! F_n^c + F̄_n and F_s^c + F̄_s.

use super::{ContactLaw, Event, Kinematics, LaneKin, LanePair, LawOut, PairForce};
use crate::contacts::PairState;
use crate::kernel::lane::{Lane, Mask};
use crate::material::Material;

/// The parallel-bond law over a frictional linear contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParallelBond {
    /// tan φ of the contact part.
    pub tan_phi: f64,
    /// λ̄, the bond radius multiplier: R̄ = λ̄ min(r_i, r_j).
    pub radius_multiplier: f64,
    /// Ē_c (Pa), the bond modulus: k̄_n = Ē_c / (r_i + r_j).
    pub modulus: f64,
    /// ν̄ = k̄_s / k̄_n.
    pub stiffness_ratio: f64,
    /// The cell's thickness t (m).
    pub thickness: f64,
}

/// The bond's section and stiffnesses for one or more pairs.
#[derive(Debug, Clone, Copy)]
pub struct Section<L> {
    /// R̄ (m).
    pub radius: L,
    /// A = 2 R̄ t (m²).
    pub area: L,
    /// I = (2 R̄)³ t / 12 = (2/3) R̄³ t (m⁴).
    pub inertia: L,
    /// k̄_n A (N/m).
    pub kn: L,
    /// k̄_s A (N/m).
    pub ks: L,
    /// k̄_n I (N m / rad).
    pub kb: L,
}

/// The trial state of a step: every candidate value, before the law
/// decides which to keep.
#[derive(Clone, Copy)]
struct Trial<L: Lane> {
    /// The disks do not overlap (δ ≤ 0): no contact part.
    apart: L::M,
    fnc: L,
    fsc: L,
    bfn: L,
    bfs: L,
    bm: L,
    /// Largest tensile stress of the section, σ̄ (Pa).
    sigma: L,
    /// Shear stress of the section, τ̄ (Pa).
    tau: L,
    /// A NaN in the contact or bond part.
    nan: L::M,
}

impl ParallelBond {
    /// The bond's section between disks of radii `ri` and `rj`.
    #[inline(always)]
    pub fn section<L: Lane>(&self, ri: L, rj: L) -> Section<L> {
        let radius = L::splat(self.radius_multiplier).mul(ri.min(rj));
        let t = L::splat(self.thickness);
        let area = L::splat(2.0).mul(radius).mul(t);
        let inertia = L::splat(2.0 / 3.0)
            .mul(radius)
            .mul(radius)
            .mul(radius)
            .mul(t);
        let k = L::splat(self.modulus).div(ri.add(rj));
        Section {
            radius,
            area,
            inertia,
            kn: k.mul(area),
            ks: k.mul(L::splat(self.stiffness_ratio)).mul(area),
            kb: k.mul(inertia),
        }
    }

    #[inline(always)]
    fn trial<L: Lane>(&self, k: &LaneKin<L>, p: &LanePair<L>) -> Trial<L> {
        let zero = L::splat(0.0);
        let apart = k.delta.le(zero);
        // Contact part (as the bonded linear law's frictional contact).
        let fnc = p.kn.mul(k.delta).zero_where(apart);
        let fsc_trial = p.bond[0].sub(p.kt.mul(k.dut));
        let fmax = fnc.mul(L::splat(self.tan_phi));
        let fsc = fmax.neg().max(fmax.min(fsc_trial)).zero_where(apart);
        // Bond part.
        let s = self.section(k.ri, k.rj);
        let bfn = p.bond[1].add(s.kn.mul(k.dun));
        let bfs = p.bond[2].sub(s.ks.mul(k.dut));
        let bm = p.bond[3].sub(s.kb.mul(k.dtheta));
        let sigma = bfn
            .neg()
            .div(s.area)
            .add(bm.abs().mul(s.radius).div(s.inertia));
        let tau = bfs.abs().div(s.area);
        Trial {
            apart,
            fnc,
            fsc,
            bfn,
            bfs,
            bm,
            sigma,
            tau,
            nan: fsc_trial.unord(fmax).or(sigma.unord(tau)),
        }
    }
}

impl ContactLaw for ParallelBond {
    const BOND_STATE: bool = true;

    fn new(m: &Material) -> Self {
        ParallelBond {
            tan_phi: m.tan_phi(),
            radius_multiplier: m.bond_radius,
            modulus: m.bond_modulus,
            stiffness_ratio: m.bond_stiffness_ratio,
            thickness: m.thickness,
        }
    }

    /// An intact bond that holds (σ̄ ≤ σ̄_c, τ̄ ≤ τ̄_c) and a frictional
    /// contact that stays (δ > 0). Rare: a bond that breaks, a frictional
    /// contact that goes, a NaN.
    #[inline(always)]
    fn lanes<L: Lane>(&self, k: &LaneKin<L>, p: &LanePair<L>) -> LawOut<L> {
        let t = self.trial(k, p);
        let zero = L::splat(0.0);
        let holds = t.sigma.le(p.an).and(t.tau.le(p.at));
        let rare = holds
            .andnot(p.bonded)
            .or(p.frictional.and(t.apart))
            .or(t.nan);
        let b = |v: L| L::select(p.bonded, v, zero);
        LawOut {
            f_n: L::select(p.bonded, t.fnc.add(t.bfn), t.fnc),
            f_s: L::select(p.bonded, t.fsc.add(t.bfs), t.fsc),
            bond: [t.fsc, b(t.bfn), b(t.bfs), b(t.bm)],
            rare,
        }
    }

    fn update(&self, kin: &Kinematics, pair: PairForce<'_>) -> (f64, Event) {
        let PairForce {
            kn,
            kt,
            an,
            at,
            state,
            fs,
            bond,
        } = pair;
        let lp = LanePair {
            kn,
            kt,
            an,
            at,
            fs0: *fs,
            fn0: 0.0,
            bond: *bond,
            open: false,
            bonded: *state == PairState::Bonded,
            frictional: *state == PairState::Frictional,
        };
        let t = self.trial(kin, &lp);
        let gone = |state: &mut PairState, fs: &mut f64, bond: &mut [f64; 4]| {
            *state = PairState::Open;
            *fs = 0.0;
            *bond = [0.0; 4];
        };
        match *state {
            PairState::Bonded => {
                let event = if t.sigma > an {
                    Event::BrokeTension
                } else if t.tau > at {
                    Event::BrokeShear
                } else {
                    *bond = [t.fsc, t.bfn, t.bfs, t.bm];
                    *fs = t.fsc + t.bfs;
                    return (t.fnc + t.bfn, Event::None);
                };
                // The bond is gone; the contact part stays while δ > 0.
                if kin.delta > 0.0 {
                    *state = PairState::Frictional;
                    *bond = [t.fsc, 0.0, 0.0, 0.0];
                    *fs = t.fsc;
                    (t.fnc, event)
                } else {
                    gone(state, fs, bond);
                    (0.0, event)
                }
            }
            PairState::Frictional => {
                if kin.delta <= 0.0 {
                    gone(state, fs, bond);
                    return (0.0, Event::None);
                }
                *bond = [t.fsc, 0.0, 0.0, 0.0];
                *fs = t.fsc;
                (t.fnc, Event::None)
            }
            PairState::Open => (0.0, Event::None),
        }
    }
}

/// Two standard normal numbers fixed by a pair's key (Box–Muller over a
/// SplitMix64 sequence seeded by the key): the scatter of its strengths,
/// the same for the same pair on every run and thread count.
pub fn pair_normals(key: u64) -> (f64, f64) {
    let mut s = key;
    let mut next = || {
        s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let unit = 1.0 / (1u64 << 53) as f64;
    // u1 in (0, 1], u2 in [0, 1).
    let u1 = ((next() >> 11) as f64 + 1.0) * unit;
    let u2 = (next() >> 11) as f64 * unit;
    let r = (-2.0 * u1.ln()).sqrt();
    let a = std::f64::consts::TAU * u2;
    (r * a.cos(), r * a.sin())
}

#[cfg(test)]
mod tests {
    //! Two disks of radius r = 0.01 m, thickness t = 0.1 m, λ̄ = 1:
    //! R̄ = 0.01 m, A = 2e-3 m², I = (2/3) R̄³ t = 6.67e-8 m⁴, and with
    //! Ē_c = 1e9 Pa, k̄_n = Ē_c / 2r = 5e10 Pa/m. The bond's forces are sums
    //! of equal increments, so they match the beam's closed forms to a few
    //! ulps: the tolerances (1e-12 relative) only absorb that rounding.
    use super::*;

    const R: f64 = 0.01;
    const KC: f64 = 1e6; // contact k_n (N/m)

    fn law() -> ParallelBond {
        ParallelBond {
            tan_phi: 0.5,
            radius_multiplier: 1.0,
            modulus: 1e9,
            stiffness_ratio: 0.5,
            thickness: 0.1,
        }
    }

    /// k̄_n from the modulus, and the beam's section, written out.
    const KBAR: f64 = 1e9 / (2.0 * R);
    const AREA: f64 = 2.0 * R * 0.1;
    const INERTIA: f64 = (2.0 * R) * (2.0 * R) * (2.0 * R) * 0.1 / 12.0;

    struct Pair {
        state: PairState,
        fs: f64,
        bond: [f64; 4],
    }

    impl Pair {
        fn bonded() -> Pair {
            Pair {
                state: PairState::Bonded,
                fs: 0.0,
                bond: [0.0; 4],
            }
        }

        /// One step with the given kinematics; σ̄_c = τ̄_c = 1e6 Pa.
        fn step(&mut self, delta: f64, dun: f64, dut: f64, dtheta: f64) -> (f64, Event) {
            let kin = Kinematics {
                delta,
                dut,
                dun,
                dtheta,
                nx: 1.0,
                ny: 0.0,
                ri: R,
                rj: R,
            };
            law().update(
                &kin,
                PairForce {
                    kn: KC,
                    kt: 0.8 * KC,
                    an: 1e6,
                    at: 1e6,
                    state: &mut self.state,
                    fs: &mut self.fs,
                    bond: &mut self.bond,
                },
            )
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs()
    }

    #[test]
    fn section_is_the_beams() {
        let s = law().section(R, 2.0 * R);
        // R̄ from the smaller disk; k̄_n from the sum of the radii.
        assert!(close(s.radius, R));
        assert!(close(s.area, AREA));
        assert!(close(s.inertia, INERTIA));
        assert!(close(s.kn, 1e9 / (3.0 * R) * AREA));
        assert!(close(s.ks, 0.5 * 1e9 / (3.0 * R) * AREA));
        assert!(close(s.kb, 1e9 / (3.0 * R) * INERTIA));
    }

    /// M̄ = −k̄_n I θ: the bending stiffness of the beam, and no force.
    #[test]
    fn bending_stiffness() {
        let mut p = Pair::bonded();
        for _ in 0..10 {
            let (f_n, e) = p.step(0.0, 0.0, 0.0, 1e-5);
            assert_eq!((f_n, e), (0.0, Event::None));
        }
        assert!(close(p.bond[3], -KBAR * INERTIA * 1e-4), "{}", p.bond[3]);
        assert_eq!(p.fs, 0.0);
    }

    /// Bending breaks the bond in tension when |M̄| R̄ / I = k̄_n R̄ θ
    /// exceeds σ̄_c, at θ_c = σ̄_c / (k̄_n R̄) = 2e-3 rad.
    #[test]
    fn bending_breaks_in_tension() {
        let mut p = Pair::bonded();
        for _ in 0..13 {
            assert_eq!(p.step(0.0, 0.0, 0.0, 1.5e-4).1, Event::None);
        }
        // θ = 1.95e-3 holds; 2.1e-3 breaks; δ = 0: nothing remains.
        assert_eq!(p.step(0.0, 0.0, 0.0, 1.5e-4).1, Event::BrokeTension);
        assert_eq!(p.state, PairState::Open);
        assert_eq!(p.bond, [0.0; 4]);
    }

    /// Pulling apart: F̄_n = −k̄_n A u, broken when k̄_n u > σ̄_c, at
    /// u_c = 2e-5 m.
    #[test]
    fn tension_breaks_the_beam() {
        let mut p = Pair::bonded();
        let mut delta = 0.0;
        for s in 1..=6 {
            delta -= 3e-6;
            let (f_n, e) = p.step(delta, -3e-6, 0.0, 0.0);
            assert_eq!(e, Event::None);
            assert!(close(f_n, -KBAR * AREA * 3e-6 * s as f64), "{f_n}");
        }
        delta -= 3e-6;
        assert_eq!(p.step(delta, -3e-6, 0.0, 0.0), (0.0, Event::BrokeTension));
        assert_eq!(p.state, PairState::Open);
    }

    /// Shearing an overlapping bonded pair: F̄_s = −k̄_s A u, broken when
    /// k̄_s u > τ̄_c (u_c = 4e-5 m); then the contact slides at
    /// |F_s| = F_n tan φ = k_n δ tan φ.
    #[test]
    fn shear_breaks_then_friction() {
        let mut p = Pair::bonded();
        let delta = 1e-3;
        for s in 1..=13 {
            let (f_n, e) = p.step(delta, 0.0, 3e-6, 0.0);
            assert_eq!(e, Event::None);
            assert!(close(f_n, KC * delta));
            // Contact part: −k_t u within the Coulomb limit (2.4e-5·s ≤ 500 N).
            let fsc = -0.8 * KC * 3e-6 * s as f64;
            let fsb = -0.5 * KBAR * AREA * 3e-6 * s as f64;
            assert!((p.fs - (fsc + fsb)).abs() <= 1e-9 * fsb.abs(), "{}", p.fs);
        }
        let (f_n, e) = p.step(delta, 0.0, 3e-6, 0.0);
        assert_eq!(e, Event::BrokeShear);
        assert_eq!(p.state, PairState::Frictional);
        assert!(close(f_n, KC * delta));
        // Shear on until the contact slides: the Coulomb limit, exactly.
        for _ in 0..20_000 {
            p.step(delta, 0.0, 3e-6, 0.0);
        }
        assert_eq!(p.fs, -(KC * delta * 0.5));
        assert_eq!(p.bond[1..], [0.0; 3]);
    }

    /// The scalar law and the lanes agree bit for bit where the lanes
    /// decide (the common case).
    #[test]
    fn lanes_match_the_scalar_law() {
        let mut p = Pair::bonded();
        for s in 0..50 {
            let x = s as f64;
            let kin = Kinematics {
                delta: 1e-4 * (x * 0.7).sin(),
                dut: 1e-7 * (x * 1.3).cos(),
                dun: 1e-7 * (x * 0.3).sin(),
                dtheta: 1e-6 * (x * 0.9).cos(),
                nx: 1.0,
                ny: 0.0,
                ri: R,
                rj: 1.5 * R,
            };
            let lp = LanePair {
                kn: KC,
                kt: 0.8 * KC,
                an: 1e6,
                at: 1e6,
                fs0: p.fs,
                fn0: 0.0,
                bond: p.bond,
                open: false,
                bonded: p.state == PairState::Bonded,
                frictional: p.state == PairState::Frictional,
            };
            let o = law().lanes(&kin, &lp);
            let (f_n, _) = law().update(
                &kin,
                PairForce {
                    kn: KC,
                    kt: 0.8 * KC,
                    an: 1e6,
                    at: 1e6,
                    state: &mut p.state,
                    fs: &mut p.fs,
                    bond: &mut p.bond,
                },
            );
            assert!(!o.rare, "step {s}");
            assert_eq!(f_n.to_bits(), o.f_n.to_bits());
            assert_eq!(p.fs.to_bits(), o.f_s.to_bits());
            assert_eq!(p.bond.map(f64::to_bits), o.bond.map(f64::to_bits));
        }
    }

    #[test]
    fn pair_normals_are_standard() {
        let n = 20_000u64;
        let (mut s1, mut s2) = (0.0, 0.0);
        for k in 0..n {
            let (a, b) = pair_normals(k * 7919);
            s1 += a + b;
            s2 += a * a + b * b;
        }
        let m = s1 / (2 * n) as f64;
        let v = s2 / (2 * n) as f64;
        // 4e4 samples: the mean within 4 standard errors (0.02), the
        // variance within 0.04.
        assert!(m.abs() < 0.02, "{m}");
        assert!((v - 1.0).abs() < 0.04, "{v}");
    }
}
