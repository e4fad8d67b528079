//! The parallel bond (`docs/model.md`, "Parallel bond") through the whole
//! step: two disks in a big periodic cell (no image interacts) and the
//! reference cell, on every kernel path. The law's own two-disk tests
//! (bending stiffness, tension and shear breakage, friction after
//! breakage) are in `laws/parallel_bond.rs`.

mod common;

use common::{cell_of, load_reference, undamped};
use dem::kernel::Simd;
use dem::laws::ContactLaw;
use dem::material::Law;
use dem::{Material, PairState, Rve, Stepper};
use nalgebra::Matrix2;

const R: f64 = 5e-3;

fn pb() -> Material {
    Material {
        law: Law::ParallelBond,
        ..Material::default()
    }
}

/// Overlap of the pair (m).
const D: f64 = 1e-6;

/// Two disks along x overlapping by `D`, cemented; disk 1 spins at `w`.
fn spinning_pair(w: f64) -> Rve {
    let mut rve = cell_of(
        Matrix2::identity(),
        vec![[0.5, 0.5], [0.5 + 2.0 * R - D, 0.5]],
        vec![R, R],
        pb(),
        undamped(1e-7),
    );
    assert_eq!(rve.cement(), 1);
    rve.parts.ang_vel[1] = w;
    rve
}

/// Moment transfer: one step from a spinning disk 1 gives the bond
/// M̄ = −k̄_n I ω dt and a shear force; the torques the integration applied
/// are, from the angular velocities, −M̄ − a_0 F_s on disk 0 and
/// M̄ − a_1 F_s on disk 1 (a = r − δ/2). The only error is the rounding
/// of ω ← ω + τ dt / I: 1e-9 relative.
#[test]
fn moment_transfer() {
    for simd in [Simd::Off, Simd::best()] {
        let w = 2.0;
        let mut rve = spinning_pair(w);
        let mut st = Stepper::new();
        st.set_kernels(simd);
        st.step(&mut rve);
        let p = rve.pairs.find(0, 1, [0, 0]).expect("listed");
        assert_eq!(rve.pairs.state[p], PairState::Bonded);
        let m = rve.pairs.bond[p][3];
        let law = dem::laws::ParallelBond::new(&rve.material);
        let kb = law.section(R, R).kb;
        assert!(((m + kb * w * 1e-7) / m).abs() < 1e-12, "{m}");
        let f_s = rve.pairs.fs[p];
        assert!(f_s != 0.0);
        let i = rve.parts.inertia[0];
        let t0 = rve.parts.ang_vel[0] * i / 1e-7;
        let t1 = (rve.parts.ang_vel[1] - w) * i / 1e-7;
        let a = R - 0.5 * D;
        let want0 = -m - a * f_s;
        let want1 = m - a * f_s;
        assert!(
            ((t0 - want0) / want0).abs() < 1e-9,
            "{simd:?}: {t0} {want0}"
        );
        assert!(
            ((t1 - want1) / want1).abs() < 1e-9,
            "{simd:?}: {t1} {want1}"
        );
    }
}

/// The reference cell with the parallel bond, compressed until bonds
/// break: every kernel path gives the same bits.
#[test]
fn kernel_paths_agree() {
    let run = |simd: Simd| {
        let mut rve = load_reference();
        let material = Material {
            bond_tensile_strength: 3e7,
            bond_shear_strength: 3e7,
            bond_strength_scatter: 0.2,
            ..pb()
        };
        let material = Material {
            density: rve.material.density,
            thickness: rve.material.thickness,
            ..material
        };
        let dem = rve.dem;
        rve.set_material(material, dem);
        assert!(rve.cement() > 1000);
        rve.cell.vel_grad = Matrix2::new(0.3, 0.5, -0.2, -1.0);
        let mut st = Stepper::new();
        st.set_kernels(simd);
        st.run(&mut rve, 6000);
        rve
    };
    let a = run(Simd::Off);
    assert!(a.breaks.total() > 0, "bonds broke");
    assert!(a.pairs.count(PairState::Frictional) > 0);
    for simd in [Simd::Avx2, Simd::Avx512] {
        let b = run(simd);
        assert_eq!(a.pairs, b.pairs, "{simd:?}");
        assert_eq!(a.parts, b.parts, "{simd:?}");
        assert_eq!(a.breaks, b.breaks, "{simd:?}");
    }
}
