//! Damped holds (`NewtonSettings::holds`, `docs/model.md`, "Damped holds"):
//! the fallback of a sub-step whose undamped iteration fails.
//!
//! With a linear material the damping η K_c is proportional to the
//! material's own stiffness, so the answer is known in closed form: a
//! damped pseudo-step solves (1 + η) K Δu = R₀ and leaves the undamped
//! residual R₀ − K Δu = η/(1 + η) R₀. From a state out of balance by R₀
//! the pseudo-steps therefore shrink the force ratio by c = η/(1 + η) each,
//! with η following the residual from the second hold on (η ← η·c, the
//! switched evolution relaxation of the driver, floored at η₀/64), and from
//! a state in balance the first pseudo-step lands on the static solution at
//! once. Within a sub-step the driver integrates over the
//! converged configuration, so the problem is exactly linear there; the
//! configuration moves between pseudo-steps by strains of 1e-10 here, and
//! the ratio's scale by < 1e-4 (the departure allowed below, relative).

mod common;

use common::FixedTangent;
use fem::material::{BatchMaterial, MaterialError, MaterialResponse};
use fem::materials::linear_elastic::plane_strain_stiffness;
use fem::{
    Biaxial, Criterion, HoldStart, Holds, LinearElastic, LoadStep, Mesh, NewtonError,
    NewtonSettings, Solver, StepFailure, StepReport,
};
use nalgebra::Matrix2;

const E: f64 = 1e12;
const SIGMA3: f64 = 1e6;

/// Fails every evaluation of the attempts numbered in `fail` (1: the
/// first; so that the undamped iteration gives up at once), and is `inner`
/// otherwise; records the least-step requests of the attempts.
struct FirstAttemptFails<M> {
    inner: M,
    attempts: usize,
    min_steps: Vec<u64>,
    fail: Vec<usize>,
}

impl<M: BatchMaterial> BatchMaterial for FirstAttemptFails<M> {
    fn len(&self) -> usize {
        self.inner.len()
    }
    fn evaluate(
        &mut self,
        grad_du: &[Matrix2<f64>],
        out: &mut [MaterialResponse],
    ) -> Result<(), MaterialError> {
        if self.fail.contains(&self.attempts) {
            return Err(MaterialError::Failed {
                gauss_point: 0,
                reason: "this attempt fails (test)".into(),
            });
        }
        self.inner.evaluate(grad_du, out)
    }
    fn commit(&mut self) {
        self.inner.commit();
    }
    fn begin_attempt(&mut self, min_steps: u64) {
        self.attempts += 1;
        self.min_steps.push(min_steps);
        self.inner.begin_attempt(min_steps);
    }
}

fn settings(eta: f64, tol: f64) -> NewtonSettings {
    NewtonSettings {
        criterion: Criterion::Force { tol },
        max_iterations: 5,
        max_cuts: 0,
        holds: Holds {
            damping: eta,
            max_holds: 60,
            min_steps: 37,
            iterations: 5,
            after: 5,
            stall: 0.0,
            start: HoldStart::Damped,
        },
        ..Default::default()
    }
}

/// A 4 × 4 specimen whose cells start at −`s0`·I under σ₃ on the sides and
/// a fixed platen: out of balance by (s0 − σ₃) unless s0 = σ₃.
fn setup(eta: f64, tol: f64, s0: f64) -> (Solver, FirstAttemptFails<LinearElastic>, LoadStep) {
    let mesh = Mesh::rectangle(0.05, 0.05, 4, 4).unwrap();
    let inner = LinearElastic::with_initial_stress(
        mesh.n_gauss_points(),
        E,
        0.25,
        -s0 * Matrix2::identity(),
    );
    let load = LoadStep::biaxial(&mesh, &Biaxial::from_strain_increment(&mesh, SIGMA3, 0.0));
    let mat = FirstAttemptFails {
        inner,
        attempts: 0,
        min_steps: Vec::new(),
        fail: vec![1],
    };
    (Solver::new(mesh, settings(eta, tol)).unwrap(), mat, load)
}

/// The undamped force ratio at the end of each pseudo-step, in order.
fn end_ratios(rep: &StepReport) -> Vec<f64> {
    rep.holds
        .iter()
        .chain(&rep.substeps)
        .map(|s| s.iterations.last().unwrap().force_ratio)
        .collect()
}

#[test]
fn each_pseudo_step_shrinks_the_residual_by_eta_over_one_plus_eta() {
    for eta in [1.0, 0.5] {
        // 1e-4 out of balance: the ratio's scale max(‖f_int‖, ‖f_ext‖) then
        // moves by < 1e-4 while the stresses relax to σ₃.
        let (mut solver, mut mat, load) = setup(eta, 1e-7, (1.0 + 1e-4) * SIGMA3);
        let rep = solver.step(&load, &mut mat).unwrap();
        println!("{rep}");
        let ratios = end_ratios(&rep);
        assert!(ratios.len() >= 3, "{ratios:?}");
        let mut e = eta;
        for (j, w) in ratios.windows(2).enumerate() {
            let c = w[1] / w[0];
            let q = e / (1.0 + e);
            assert!(
                (c - q).abs() < 1e-4 * q,
                "eta {eta}, hold {j}: contraction {c} against {q}"
            );
            e = (e * c).max(eta / 64.0);
        }
        // The last one is the first below the tolerance, and in substeps.
        assert_eq!(rep.substeps.len(), 1);
        assert!(*ratios.last().unwrap() < 1e-7);
        assert!(ratios[ratios.len() - 2] >= 1e-7);
        // Each damped pseudo-step converged its damped residual in one
        // iteration (the problem is linear within it).
        assert!(rep.holds.iter().all(|h| h.iterations.len() == 1));
        // The undamped attempt failed first; the holds asked for their
        // least step count, the first pseudo-step (which moves the
        // boundary) for none.
        assert_eq!(rep.failures.len(), 1);
        assert_eq!(mat.min_steps[0], 0);
        assert_eq!(mat.min_steps[1], 0);
        assert!(mat.min_steps[2..].iter().all(|&n| n == 37));
        assert_eq!(mat.min_steps.len(), 1 + ratios.len());
    }
}

#[test]
fn from_a_balanced_state_the_first_pseudo_step_is_the_static_solution() {
    // Platen moved by 1e-3 of the height from a balanced state: the damped
    // step must land on the undamped solution at once.
    let mesh = Mesh::rectangle(0.05, 0.05, 4, 4).unwrap();
    let load = LoadStep::biaxial(&mesh, &Biaxial::from_strain_increment(&mesh, SIGMA3, 1e-3));
    let elastic = || {
        LinearElastic::with_initial_stress(
            mesh.n_gauss_points(),
            1e9,
            0.25,
            -SIGMA3 * Matrix2::identity(),
        )
    };
    let mut plain = Solver::new(mesh.clone(), settings(1.0, 1e-10)).unwrap();
    let a = plain.step(&load, &mut elastic()).unwrap();
    assert!(a.holds.is_empty() && a.failures.is_empty());
    let mut damped = Solver::new(mesh.clone(), settings(1.0, 1e-10)).unwrap();
    let mut mat = FirstAttemptFails {
        inner: elastic(),
        attempts: 0,
        min_steps: Vec::new(),
        fail: vec![1],
    };
    let b = damped.step(&load, &mut mat).unwrap();
    assert!(b.holds.is_empty(), "{b}");
    assert_eq!(b.substeps.len(), 1);
    for (u, v) in plain
        .state
        .displacement
        .iter()
        .zip(&damped.state.displacement)
    {
        assert!((u - v).abs() <= 1e-9 * 5e-5, "{u} {v}");
    }
}

#[test]
fn holds_off_fail_as_before_and_the_hold_limit_is_a_clear_failure() {
    let (mut solver, mut mat, load) = setup(0.0, 1e-3, 1.5 * SIGMA3);
    let err = solver.step(&load, &mut mat).unwrap_err();
    assert!(matches!(
        err,
        NewtonError::StepFailed {
            last: StepFailure::Material(_),
            ..
        }
    ));
    // η = 10 contracts by 10/11, then 100/121, …: 2 holds cannot reach 1e-9.
    let (mut solver, mut mat, load) = setup(10.0, 1e-9, 1.5 * SIGMA3);
    let mut s = solver.settings().to_owned();
    s.holds.max_holds = 2;
    solver.set_settings(s);
    let err = solver.step(&load, &mut mat).unwrap_err();
    let text = err.to_string();
    assert!(
        matches!(
            err,
            NewtonError::StepFailed {
                last: StepFailure::Unbalanced { holds: 2, .. },
                ..
            }
        ),
        "{text}"
    );
    assert!(text.contains("max_holds"), "{text}");
}

#[test]
fn a_failed_pseudo_step_is_retried_with_four_times_the_damping() {
    // Attempts: 1 undamped (fails), 2 the first pseudo-step (η₀), 3 the
    // first hold (made to fail: nothing committed), 4 the same hold again
    // with 4 η₀, whose contraction is then 4η₀/(1 + 4η₀).
    let eta = 0.5;
    let (mut solver, mut mat, load) = setup(eta, 1e-7, (1.0 + 1e-4) * SIGMA3);
    mat.fail = vec![1, 3];
    let rep = solver.step(&load, &mut mat).unwrap();
    assert_eq!(rep.failures.len(), 2, "{rep}");
    assert_eq!(rep.substeps.len(), 1);
    let ratios = end_ratios(&rep);
    let c = ratios[1] / ratios[0];
    let q = 4.0 * eta / (1.0 + 4.0 * eta);
    assert!(
        (c - q).abs() < 1e-4 * q,
        "contraction after the retry {c} against {q}"
    );
    assert!(*ratios.last().unwrap() < 1e-7);
    // The retried hold asked for its least step count again.
    assert_eq!(&mat.min_steps[..4], &[0, 0, 37, 37]);
}

#[test]
fn a_first_pseudo_step_that_cannot_start_falls_back_to_cutting() {
    // Every attempt fails: the damped fallback retries η up to 64 η₀ and
    // then hands the sub-step back to the halving, which (max_cuts 0) fails
    // with the material's error, not with a hold failure.
    let (mut solver, mut mat, load) = setup(1.0, 1e-7, 1.5 * SIGMA3);
    mat.fail = (1..100).collect();
    let err = solver.step(&load, &mut mat).unwrap_err();
    assert!(
        matches!(
            err,
            NewtonError::StepFailed {
                last: StepFailure::Material(_),
                ..
            }
        ),
        "{err}"
    );
    // 1 undamped attempt, then η₀, 4η₀, 16η₀, 64η₀: 5 in all.
    assert_eq!(mat.attempts, 5);
}

/// With holds on, the undamped iteration gets `holds.after` iterations
/// before the holds take the sub-step over; with holds off it gets all of
/// `max_iterations` (and converges there, slowly: contraction 3/4 per
/// iteration with a tangent 4 × too stiff, so 0.75^3 ≈ 0.42 of the first
/// residual is left after 3 iterations, far above the 1e-3 test).
#[test]
fn the_undamped_iteration_hands_over_to_the_holds_after_its_own_limit() {
    let make = |damping: f64| scaled_tangent(4.0, damping, HoldStart::Damped);
    let (mut solver, mut mat, load) = make(0.5);
    let rep = solver.step(&load, &mut mat).unwrap();
    let first = &rep.failures[0];
    assert_eq!(first.iterations.len(), 3);
    assert!(
        matches!(
            first.reason,
            StepFailure::NotConverged { iterations: 3, .. }
        ),
        "{}",
        first.reason
    );
    assert!(!rep.holds.is_empty() || rep.substeps.len() == 1);
    assert!(rep.accepted_force_ratio() < 1e-3);

    let (mut solver, mut mat, load) = make(0.0);
    let rep = solver.step(&load, &mut mat).unwrap();
    assert!(rep.failures.is_empty(), "{:?}", rep.failures.len());
    let n = rep.substeps[0].iterations.len();
    assert!(n > 3 && n <= 60, "{n} iterations");
}

/// A specimen 50 % out of balance whose Newton iteration uses `scale` times
/// the material's stiffness, 3 undamped iterations (of at most 60) before
/// holds of damping `damping` (0: off), and the first pseudo-step as
/// `start` says.
fn scaled_tangent(
    scale: f64,
    damping: f64,
    start: HoldStart,
) -> (
    Solver,
    FirstAttemptFails<FixedTangent<LinearElastic>>,
    LoadStep,
) {
    stalling(scale, damping, start, 0.0, 3)
}

/// [`scaled_tangent`] with the undamped iteration's stall test at `stall`
/// and `after` undamped iterations.
fn stalling(
    scale: f64,
    damping: f64,
    start: HoldStart,
    stall: f64,
    after: usize,
) -> (
    Solver,
    FirstAttemptFails<FixedTangent<LinearElastic>>,
    LoadStep,
) {
    let mesh = Mesh::rectangle(0.05, 0.05, 4, 4).unwrap();
    let inner = LinearElastic::with_initial_stress(
        mesh.n_gauss_points(),
        E,
        0.25,
        -1.5 * SIGMA3 * Matrix2::identity(),
    );
    let load = LoadStep::biaxial(&mesh, &Biaxial::from_strain_increment(&mesh, SIGMA3, 0.0));
    let mut s = settings(damping, 1e-3);
    s.max_iterations = 60;
    s.holds.after = after;
    s.holds.start = start;
    s.holds.stall = stall;
    let mat = FirstAttemptFails {
        inner: FixedTangent {
            inner,
            d: scale * plane_strain_stiffness(E, 0.25),
        },
        attempts: 0,
        min_steps: Vec::new(),
        fail: Vec::new(),
    };
    (Solver::new(mesh, s).unwrap(), mat, load)
}

/// The undamped attempt asked for no least step count and every later
/// attempt (all holds: no damped first step) for the holds' 37; the step
/// balanced.
fn holds_only_after_the_undamped_attempt(rep: &StepReport, min_steps: &[u64]) {
    assert_eq!(min_steps[0], 0);
    assert!(min_steps[1..].iter().all(|&n| n == 37), "{min_steps:?}");
    assert!(rep.accepted_force_ratio() < 1e-3);
}

#[test]
fn an_undamped_start_commits_the_last_iterate_as_the_first_pseudo_step() {
    // A tangent 4× too stiff: each undamped correction leaves 3/4 of the
    // residual (R − K (4K)⁻¹ R), so the attempt fails after 3 iterations
    // with its ratio falling; that iterate is committed as it is. (The
    // ratio's scale max(‖f_int‖, ‖f_ext‖) falls as the stresses relax from
    // 1.5 σ₃ toward σ₃, so the ratio contracts by 0.78 per iteration here,
    // measured; ± 0.05 around 3/4 allows that.)
    let (mut solver, mut mat, load) = scaled_tangent(4.0, 0.5, HoldStart::Undamped);
    let rep = solver.step(&load, &mut mat).unwrap();
    assert!(rep.failures.is_empty(), "{}", rep.failures.len());
    let first = &rep.holds[0];
    assert_eq!((first.from, first.to), (0.0, 1.0));
    assert_eq!(first.iterations.len(), 3);
    for w in first.iterations.windows(2) {
        let c = w[1].force_ratio / w[0].force_ratio;
        assert!((c - 0.75).abs() < 0.05, "contraction {c}");
    }
    // Holds only after it.
    holds_only_after_the_undamped_attempt(&rep, &mat.min_steps);
    // The holds then start where the committed iterate left the residual:
    // the first hold's first iterate is below it (one damped correction).
    let left = first.iterations.last().unwrap().force_ratio;
    assert!(
        rep.holds
            .get(1)
            .map_or(rep.substeps[0].iterations[0].force_ratio, |h| h.iterations
                [0]
            .force_ratio)
            < left
    );

    // The default start solves a damped first pseudo-step instead.
    let (mut solver, mut mat, load) = scaled_tangent(4.0, 0.5, HoldStart::Damped);
    let rep = solver.step(&load, &mut mat).unwrap();
    assert_eq!(rep.failures.len(), 1);
    assert_eq!(&mat.min_steps[..2], &[0, 0]);
}

#[test]
fn an_undamped_start_that_drifted_away_falls_back_to_the_damped_one() {
    // A tangent 0.48 of the stiffness: each undamped correction overshoots
    // and leaves (1 − 1/0.48) R ≈ −1.08 R, so the last iterate is worse than
    // the first and is not kept; the damped first pseudo-step, whose own
    // iteration contracts by 1 − (1 + 0.5·0.48)/(1.5·0.48) ≈ −0.72, takes
    // over.
    let (mut solver, mut mat, load) = scaled_tangent(0.48, 0.5, HoldStart::Undamped);
    let rep = solver.step(&load, &mut mat).unwrap();
    assert_eq!(rep.failures.len(), 1);
    let rows = &rep.failures[0].iterations;
    assert!(rows.last().unwrap().force_ratio > rows[0].force_ratio);
    assert_eq!(&mat.min_steps[..2], &[0, 0]);
    assert!(rep.accepted_force_ratio() < 1e-3);
}

#[test]
fn an_undamped_any_start_keeps_a_drifted_iterate_and_the_holds_still_balance() {
    // The 0.48 soft tangent again: the drifted last iterate (worse than the
    // first) is committed all the same, and the first hold runs at η₀ —
    // adapting η from the drifted ratio would shrink it until the damped
    // iteration stopped contracting (docs/newton_study.md section 18).
    let (mut solver, mut mat, load) = scaled_tangent(0.48, 0.5, HoldStart::UndampedAny);
    let rep = solver.step(&load, &mut mat).unwrap();
    assert!(rep.failures.is_empty(), "{}", rep.failures.len());
    let first = &rep.holds[0];
    let rows = &first.iterations;
    assert!(rows.last().unwrap().force_ratio > rows[0].force_ratio);
    holds_only_after_the_undamped_attempt(&rep, &mat.min_steps);
    // Every hold's last iterate below the one before it: the holds contract
    // from the first on.
    let ends: Vec<f64> = rep
        .holds
        .iter()
        .chain(&rep.substeps)
        .map(|h| h.iterations.last().unwrap().force_ratio)
        .collect();
    assert!(ends.windows(2).skip(1).all(|w| w[1] < w[0]), "{ends:?}");
}

#[test]
fn a_stalled_undamped_iteration_is_handed_to_the_holds_at_once() {
    // hold_stall = 0.9, 5 undamped iterations: with the 0.48 soft tangent
    // the ratio falls once (0.44 → 0.27, measured: its scale changes as the
    // stresses move) and then grows (0.54), so the third iterate stalls and
    // the holds (from that iterate, kept by `UndampedAny`) take over after 3
    // of the 5; they balance as without the stall test.
    let (mut solver, mut mat, load) = stalling(0.48, 0.5, HoldStart::UndampedAny, 0.9, 5);
    let rep = solver.step(&load, &mut mat).unwrap();
    let r: Vec<f64> = rep.holds[0]
        .iterations
        .iter()
        .map(|r| r.force_ratio)
        .collect();
    assert_eq!(rep.holds[0].iterations.len(), 3, "{r:?}");
    assert!(rep.accepted_force_ratio() < 1e-3);
    // The 4× stiff tangent contracts by ≈ 0.78 per iteration, under 0.9:
    // no stall, all 5 undamped iterations run.
    let (mut solver, mut mat, load) = stalling(4.0, 0.5, HoldStart::UndampedAny, 0.9, 5);
    let rep = solver.step(&load, &mut mat).unwrap();
    assert_eq!(rep.holds[0].iterations.len(), 5);
    assert!(rep.accepted_force_ratio() < 1e-3);
}
