//! A homogeneous specimen under biaxial compression deforms homogeneously:
//! every Gauss point's cell receives the same ∇Δu sequence (to round-off),
//! and one cell driven directly with that sequence, outside the FEM,
//! reproduces the coupled stresses (bitwise for the Gauss point whose
//! sequence it replays, to round-off for the others).
//!
//! Why it holds: with uniform material, the boundary conditions of
//! `docs/model.md`, "Boundary conditions" (smooth bottom, bottom-centre node fixed in x, uniform top displacement,
//! uniform follower pressure on the sides) admit an affine solution, which
//! Q8 represents exactly, and each Newton correction of a uniform tangent
//! under uniform-traction residuals is affine again. The cells therefore
//! differ only by round-off in ∇Δu while the bonds hold. Bond breaking is
//! a threshold and amplifies round-off: with breakage the uniformity is
//! loose, but the replay of each Gauss point's own sequence stays bitwise.

mod common;

use dem::{Rve, Stepper, homogenize};
use fem::{
    BatchMaterial, Biaxial, LoadStep, MaterialError, MaterialResponse, Mesh, NewtonSettings, Solver,
};
use multiscale::DemMaterial;
use nalgebra::Matrix2;

/// Forwards to a [`DemMaterial`] and records the ∇Δu of every commit.
struct Recording {
    inner: DemMaterial,
    last: Vec<Matrix2<f64>>,
    history: Vec<Vec<Matrix2<f64>>>,
}

impl BatchMaterial for Recording {
    fn len(&self) -> usize {
        self.inner.len()
    }
    fn evaluate(
        &mut self,
        grad_du: &[Matrix2<f64>],
        out: &mut [MaterialResponse],
    ) -> Result<(), MaterialError> {
        self.last.clear();
        self.last.extend_from_slice(grad_du);
        self.inner.evaluate(grad_du, out)
    }
    fn commit(&mut self) {
        self.history.push(self.last.clone());
        self.inner.commit();
    }
}

fn max_abs(m: &Matrix2<f64>) -> f64 {
    m.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

/// What a coupled run of the homogeneous 2×2 specimen measured.
struct Measured {
    /// max over commits and Gauss points of |G_g − G_0| / |G_0|.
    increments: f64,
    /// max over Gauss points of |σ_g − σ_lone| / |σ_lone|, σ_lone the lone
    /// replay of Gauss point 0's sequence.
    stresses: f64,
    /// Bonds broken per cell (Gauss point 0).
    breaks: dem::BondBreaks,
}

/// Axial strain per load step: 0.1555 %, so that the DEM step count
/// n = ⌊1e5 · max|∇Δu|⌋ ≈ 155.5 is far from an integer. At exactly 0.2 %,
/// max|∇Δu| = |G_yy| ≈ 2e-3 ± round-off, and n jumps between 199 and 200
/// from one Gauss point to the next: a different loading rate, a 1e-5
/// relative difference in the cell's response, and a non-uniform field.
const D_EPS1: f64 = 1.555e-3;

/// Runs 4 load steps of 0.1555 % on the homogeneous 2×2 specimen of
/// `template` cells with strengths C_n = C_t = `cohesion`, then replays
/// every Gauss point's own committed sequence on a lone cell (asserting
/// bitwise-equal stresses and break counts: restore/commit/sign plumbing),
/// and measures the uniformity.
fn run_and_replay(template: &Rve, cohesion: f64) -> Measured {
    let s0 = homogenize::stress(template);
    println!("template stress {s0:?}");
    let sigma3 = s0[(0, 0)];
    let mesh = Mesh::rectangle(0.05, 0.05, 2, 2).unwrap();
    let ng = mesh.n_gauss_points();
    let c = cohesion;
    let mut mat = Recording {
        inner: DemMaterial::from_template(template, &vec![[c, c]; ng]),
        last: Vec::new(),
        history: Vec::new(),
    };
    let mut solver = Solver::new(mesh, NewtonSettings::default()).unwrap();
    let load = LoadStep::biaxial(
        solver.mesh(),
        &Biaxial::from_strain_increment(solver.mesh(), sigma3, D_EPS1),
    );
    for _ in 0..4 {
        let r = solver.step(&load, &mut mat).unwrap();
        println!("{r}");
    }
    let history = &mat.history;
    assert!(history.len() >= 4);

    let mut increments = 0.0f64;
    for (k, grads) in history.iter().enumerate() {
        let scale = max_abs(&grads[0]);
        assert!(scale > 1e-4, "commit {k}: no deformation");
        let w = grads
            .iter()
            .map(|g| max_abs(&(g - grads[0])) / scale)
            .fold(0.0, f64::max);
        println!(
            "commit {k}: G_0 = {:?}, max |G_g - G_0| / |G_0| = {w:.3e}",
            grads[0].as_slice()
        );
        increments = increments.max(w);
    }

    // Every Gauss point replayed on a lone cell with its own sequence.
    let stresses = mat.inner.stresses();
    let mut stepper = Stepper::new();
    let mut lone0 = None;
    for g in 0..ng {
        let mut lone = template.clone();
        lone.set_cohesion(c, c);
        for grads in history {
            stepper.apply_increment(&mut lone, &grads[g]);
            lone.mark_increment();
        }
        assert_eq!(
            homogenize::stress(&lone),
            stresses[g],
            "Gauss point {g} differs from its replay"
        );
        assert_eq!(
            lone.breaks,
            mat.inner.cell(g).breaks,
            "Gauss point {g}: breaks differ from its replay"
        );
        if g == 0 {
            lone0 = Some(lone);
        }
    }
    let lone = lone0.unwrap();
    let s_lone = homogenize::stress(&lone);
    let mut worst_s = 0.0f64;
    for s in &stresses {
        worst_s = worst_s.max(max_abs(&(s - s_lone)) / max_abs(&s_lone));
    }
    println!("lone cell stress {s_lone:?}; max |sigma_g - sigma_lone| / |sigma| = {worst_s:.3e}");
    println!(
        "breaks per cell: {:?} of {} bonds",
        lone.breaks, lone.bonds_made
    );

    // Accumulated strain = Σ sym ∇Δu (compression positive in the output).
    let sum: Matrix2<f64> = history
        .iter()
        .map(|gr| 0.5 * (gr[0] + gr[0].transpose()))
        .sum();
    let out = mat.inner.output(0);
    assert!(
        max_abs(&(out.strain + sum)) < 1e-15,
        "strain {:?} vs {:?}",
        out.strain,
        -sum
    );
    assert_eq!(out.stress, s_lone);
    assert_eq!(out.debond_total, lone.breaks);
    // Work counters: every evaluation of every cell counted.
    let w = mat.inner.counters();
    assert_eq!(w.cell_evaluations % ng as u64, 0);
    assert_eq!(w.commits as usize, history.len());
    println!("{w:?}");
    Measured {
        increments,
        stresses: worst_s,
        breaks: lone.breaks,
    }
}

/// Intact bonds (C = 5 GPa): the deformation is homogeneous to round-off.
/// The cell is the mirror-symmetric perfect lattice (σ_xy = 0, no coupling
/// of σ_xy to the normal strains in its tangent). A cell without that
/// symmetry needs a shear strain, which the smooth top and bottom only
/// allow with a tilt of the sides, and the tilted follower pressure then
/// makes the exact solution non-affine (the perturbed lattice of the next
/// test deforms non-uniformly at the 1e-4 level).
#[test]
fn intact_cells_all_get_the_same_increments() {
    let m = run_and_replay(common::symmetric_cell(), 5e9);
    assert_eq!(
        m.breaks.total(),
        0,
        "bonds broke: not the elastic regime this test is about"
    );
    assert!(
        m.increments < 1e-12,
        "Gauss points received different increments: {:.3e}",
        m.increments
    );
    assert!(
        m.stresses < 1e-12,
        "stresses differ beyond round-off: {:.3e}",
        m.stresses
    );
}

/// Weak bonds (C = 0.02 GPa) on the perturbed lattice: bonds break in both
/// modes, the field is only near-uniform (see above; breaking thresholds
/// amplify differences), and every Gauss point's replay is still bitwise:
/// restore from the committed cell, trial increment, commit and the break
/// counters per increment are exact.
#[test]
fn breaking_cells_replay_bitwise() {
    let m = run_and_replay(common::small_cell(), common::TEST_COHESION);
    assert!(
        m.breaks.tension > 0 && m.breaks.shear > 0,
        "no bond broke in some mode: {:?}",
        m.breaks
    );
    assert!(
        m.increments < 1e-2,
        "increments far from uniform: {:.3e}",
        m.increments
    );
    assert!(
        m.stresses < 1e-2,
        "stresses far from uniform: {:.3e}",
        m.stresses
    );
}

/// The solver's first evaluation at ∇Δu = 0 gives the template's stress
/// and (relaxed) tangent back exactly (no DEM step), so the specimen starts in
/// equilibrium and a restart reads the committed response bitwise.
#[test]
fn zero_increment_returns_the_consolidated_stress() {
    let template = common::small_cell();
    let mut mat = DemMaterial::new(vec![template.clone(); 3]);
    let mut out = vec![MaterialResponse::zeros(); 3];
    mat.evaluate(&[Matrix2::zeros(); 3], &mut out).unwrap();
    // The default cell tangent is the relaxed one, of the committed cell.
    let relaxed = dem::tangent::RelaxedTangent::new()
        .compute(
            template,
            dem::tangent::SlidingRule::Free,
            &mut dem::tangent::TangentCache::new(),
        )
        .unwrap();
    for r in &out {
        assert_eq!(r.stress, -homogenize::stress(template));
        assert_eq!(r.tangent, relaxed);
    }
    assert_eq!(mat.last_evaluation_steps(), &[0, 0, 0]);
    mat.commit();
    assert_eq!(mat.cell(1), template);
    // Non-finite output is reported with the Gauss point.
    let mut bad = DemMaterial::new(vec![template.clone(); 2]);
    let g = [Matrix2::zeros(), Matrix2::new(f64::NAN, 0.0, 0.0, 0.0)];
    match bad.evaluate(&g, &mut out[..2]) {
        Err(MaterialError::NonFinite { gauss_point: 1, .. }) => {}
        other => panic!("expected NonFinite at Gauss point 1, got {other:?}"),
    }
}
