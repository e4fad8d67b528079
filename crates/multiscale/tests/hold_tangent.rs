//! The relaxed tangent within damped holds ([`multiscale::HoldTangent`],
//! `docs/model.md`, "Damped holds"): an attempt that asks for
//! `min_steps > 0` is a hold, and the cells compute its tangent once
//! ("pseudo_step"), keep the one from before the holds ("kept"), or follow
//! `per_iteration` as any other attempt ("evaluation"). Attempts that are
//! not holds are never affected. Checked on the perturbed-lattice test cell
//! (two radii, jittered: its relaxed tangent moves with its configuration,
//! so that a recomputed tangent differs from a reused one in its bits).

mod common;

use fem::{BatchMaterial, MaterialResponse};
use multiscale::{CellOptions, CellTangent, DemMaterial, HoldTangent};
use nalgebra::{Matrix2, Matrix4};

fn material(hold_tangent: HoldTangent) -> DemMaterial {
    let mut cell = common::small_cell().clone();
    cell.set_cohesion(5e9, 5e9);
    let mut mat = DemMaterial::new(vec![cell]);
    mat.set_options(CellOptions {
        tangent: CellTangent::Relaxed {
            sliding: dem::tangent::SlidingRule::Free,
            per_iteration: true,
        },
        hold_tangent,
        // Undamped attempts recompute at every evaluation, as the tests
        // below compare against (the on-change rule outside the holds has
        // its own test).
        tangent_on_change: false,
        ..CellOptions::default()
    });
    mat
}

fn tangent(mat: &mut DemMaterial, eyy: f64) -> Matrix4<f64> {
    let mut out = [MaterialResponse::zeros()];
    mat.evaluate(&[Matrix2::new(0.0, 0.0, 0.0, eyy)], &mut out)
        .expect("evaluation");
    out[0].tangent
}

/// The tangents of: an undamped attempt (two evaluations, the second
/// committed), then a hold (two evaluations), then the same hold's commit
/// and a second hold (one evaluation).
fn sequence(hold_tangent: HoldTangent) -> [Matrix4<f64>; 5] {
    let mut mat = material(hold_tangent);
    mat.begin_attempt(0);
    let a1 = tangent(&mut mat, -1e-3);
    let a2 = tangent(&mut mat, -1.2e-3);
    mat.commit();
    mat.begin_attempt(2);
    let h1 = tangent(&mut mat, -1e-4);
    let h2 = tangent(&mut mat, -2e-4);
    mat.commit();
    mat.begin_attempt(2);
    let h3 = tangent(&mut mat, -1e-4);
    [a1, a2, h1, h2, h3]
}

#[test]
fn a_hold_computes_its_tangent_as_its_policy_says_and_other_attempts_do_not_change() {
    let [a1, a2, h1, h2, h3] = sequence(HoldTangent::Evaluation);
    // The reference: recomputed at every evaluation, so every one differs.
    assert_ne!(a1, a2);
    assert_ne!(a2, h1);
    assert_ne!(h1, h2);
    assert_ne!(h2, h3);

    let [b1, b2, p1, p2, p3] = sequence(HoldTangent::PseudoStep);
    // Outside the holds nothing changes, bit for bit.
    assert_eq!((b1, b2), (a1, a2));
    // The hold's first evaluation computes it afresh (the same bits as the
    // reference, from the same state), the later ones reuse it.
    assert_eq!(p1, h1);
    assert_eq!(p2, p1);
    // A new pseudo-step computes its own.
    assert_ne!(p3, p2);

    let [c1, c2, k1, k2, k3] = sequence(HoldTangent::Kept);
    assert_eq!((c1, c2), (a1, a2));
    // The holds keep the tangent that the committed attempt ended with.
    assert_eq!(k1, a2);
    assert_eq!(k2, a2);
    assert_eq!(k3, a2);
}

/// A kept tangent does not leak into the next undamped attempt.
#[test]
fn an_undamped_attempt_after_kept_holds_computes_its_own_tangent() {
    let mut mat = material(HoldTangent::Kept);
    mat.begin_attempt(0);
    let a = tangent(&mut mat, -1e-3);
    mat.commit();
    mat.begin_attempt(2);
    assert_eq!(tangent(&mut mat, -1e-4), a);
    mat.commit();
    mat.begin_attempt(0);
    assert_ne!(tangent(&mut mat, -1e-3), a);
}

/// "on_change": a hold reuses the cell's last tangent of the sub-step while
/// every contact keeps its stiffness rule, and counts it; the first hold and
/// any attempt that is not a hold compute their own. The holds here move the
/// cell by 1e-6 (no contact forms, breaks or starts to slide; at 1e-4 one
/// new sliding contact forms on this cell, and the key sees it).
#[test]
fn on_change_reuses_the_last_hold_tangent_while_the_contacts_keep_their_rules() {
    let run = |rule| {
        let mut mat = material(rule);
        mat.begin_attempt(0);
        let a = tangent(&mut mat, -1.2e-3);
        mat.commit();
        mat.begin_attempt(2);
        let h1 = tangent(&mut mat, -1e-6);
        mat.commit();
        mat.begin_attempt(2);
        let h2 = tangent(&mut mat, -1e-6);
        mat.commit();
        mat.begin_attempt(0);
        let b = tangent(&mut mat, -1e-3);
        mat.commit();
        mat.begin_attempt(2);
        let h3 = tangent(&mut mat, -1e-6);
        ([a, h1, h2, b, h3], mat.tangents_reused())
    };
    let ([a, h1, h2, b, h3], n) = run(HoldTangent::PseudoStep);
    assert_eq!(n, 0);
    // Each hold's tangent differs in its bits: the geometry moved.
    assert_ne!(h2, h1);
    let ([oa, o1, o2, ob, o3], n) = run(HoldTangent::OnChange);
    // Outside the holds, and at the first hold of a sub-step, as before.
    assert_eq!((oa, o1, ob, o3), (a, h1, b, h3));
    // The second hold takes the first one's over.
    assert_eq!(o2, o1);
    assert_eq!(n, 1);
}

/// `hold_tangent_tolerance`: a hold that moves the cell by 2e-4 (enough
/// for a few contacts to change their rule, which the key sees) recomputes
/// its tangent with the tolerance at 0 or at 1e-6 (below one contact's
/// share), and takes the last one over with a tolerance of 0.05.
#[test]
fn a_tolerance_lets_a_hold_reuse_the_tangent_across_a_few_changed_contacts() {
    let run = |tolerance| {
        let mut mat = material(HoldTangent::OnChange);
        mat.set_options(CellOptions {
            hold_tangent_tolerance: tolerance,
            ..mat.options()
        });
        mat.begin_attempt(0);
        tangent(&mut mat, -1.2e-3);
        mat.commit();
        mat.begin_attempt(2);
        let h1 = tangent(&mut mat, -1e-6);
        mat.commit();
        mat.begin_attempt(2);
        let h2 = tangent(&mut mat, -2e-4);
        ([h1, h2], mat.tangents_reused())
    };
    let ([h1, h2], n) = run(0.0);
    assert_ne!(h2, h1);
    assert_eq!(n, 0);
    assert_eq!(run(1e-6), ([h1, h2], 0));
    let ([t1, t2], n) = run(0.05);
    assert_eq!(t1, h1);
    assert_eq!(t2, t1);
    assert_eq!(n, 1);
}

/// A tolerance outside [0, 1) is refused, naming the field.
#[test]
fn a_hold_tangent_tolerance_outside_its_range_is_refused() {
    for bad in [-0.1, 1.0, f64::NAN] {
        let options = CellOptions {
            hold_tangent_tolerance: bad,
            ..CellOptions::default()
        };
        assert_eq!(
            options.validate().map_err(|(k, _)| k),
            Err("hold_tangent_tolerance"),
            "{bad}"
        );
    }
}

/// `tangent_on_change` (`tangent_every = "on_change"`): an undamped
/// attempt's later iteration at a nearby iterate (no contact changes its
/// rule) reuses the attempt's first tangent, and counts it; without it the
/// tangent is recomputed (the geometry moved, so the bits differ); and the
/// next attempt's first evaluation computes its own either way.
#[test]
fn tangent_on_change_reuses_an_undamped_iterations_tangent_where_no_contact_changed() {
    let run = |on_change| {
        let mut mat = material(HoldTangent::OnChange);
        mat.set_options(CellOptions {
            tangent_on_change: on_change,
            ..mat.options()
        });
        mat.begin_attempt(0);
        let a1 = tangent(&mut mat, -1e-3);
        let a2 = tangent(&mut mat, -1e-3 - 1e-9);
        mat.commit();
        mat.begin_attempt(0);
        let b1 = tangent(&mut mat, -1e-3);
        ([a1, a2, b1], mat.tangents_reused())
    };
    let ([a1, a2, b1], n) = run(false);
    assert_ne!(a2, a1);
    assert_eq!(n, 0);
    let ([o1, o2, ob], n) = run(true);
    assert_eq!(o1, a1);
    assert_eq!(o2, o1);
    assert_eq!(ob, b1);
    assert_eq!(n, 1);
}
