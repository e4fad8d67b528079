//! Newton–Raphson per load step with step cutting (`docs/model.md`,
//! "Newton–Raphson").
//!
//! In a (sub-)step [s₀, s₁] the unknown is the displacement increment Δu
//! from the last converged configuration xₙ, over which everything is
//! integrated (updated Lagrangian, as the original Escript code):
//!
//! 1. Predictor: with the stress and tangent of the last converged state,
//!    solve K_t δu = R with δu = ū (the prescribed increments) on the
//!    Dirichlet dofs, R = f_ext(xₙ + Δu) − Σ Bᵀ σ w|J|.
//! 2. Iterate: Δu ← Δu + δu; the material evaluates the trial G = ∇Δu
//!    restarting from its committed state; re-assemble
//!    K_t = Σ Bᵀ D B w|J| − ∂f_ext/∂u and R; test convergence; solve
//!    K_t δu = R with δu = 0 on the Dirichlet dofs.
//!
//! Convergence: ‖δu‖/‖Δu‖ < tol (the original's test, 1e-2 by default;
//! ‖Δu‖ floored at 1e-10·max(lx, ly)·√n_dofs so that a step where nothing
//! moves converges)
//! and/or ‖R_free‖/max(‖f_int‖, ‖f_ext‖) < tol (2-norms; f_int over all
//! dofs, so the reactions make the scale). One material evaluation per
//! iteration.
//!
//! Step cutting: a sub-step that does not converge within
//! `max_iterations`, whose residual diverges, whose trial configuration
//! inverts a Gauss point, or at which the material reports
//! [`MaterialError::Failed`] is abandoned (the material restarts from its
//! committed state) and retried with half the size; after each converged
//! sub-step of the full current size the size doubles again (grow back),
//! up to the whole step; the size reached is kept in the state for the
//! next step. The
//! size is 2^−level, and a level above `max_cuts` is a clear failure
//! ([`NewtonError::StepFailed`]). Non-finite material output is not cured
//! by cutting: it stops the run with the Gauss point named.
//!
//! The linear solve is a sparse LU (faer, partial pivoting, COLAMD
//! ordering); the tangent is unsymmetric in general (follower pressure,
//! DEM tangents). The pattern keeps the Dirichlet dofs as identity rows so
//! the symbolic factorisation is computed once per [`Solver`] and reused by
//! every iteration of every step. The factorisation runs on one thread
//! (`Par::Seq`): the results are then bitwise reproducible.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SparseColMatRef;
use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::{Conj, MatMut, Par};
use nalgebra::{Matrix2, Matrix4, Vector4};
use serde::{Deserialize, Serialize};

use crate::assembly::{
    Geometry, SparsePattern, add_follower_pressure, assemble_internal, displacement_gradients,
};
use crate::bc::{LoadKind, LoadStep, apply_dirichlet, check_rigid_modes};
use crate::error::{NewtonError, StepFailure};
use crate::material::{BatchMaterial, MaterialError, MaterialResponse};
use crate::mesh::Mesh;

/// Convergence criterion of the Newton iteration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Criterion {
    /// ‖δu‖/‖Δu‖ < tol (the original code's test).
    Displacement {
        /// Tolerance (1e-2 in the original).
        tol: f64,
    },
    /// ‖R_free‖/max(‖f_int‖, ‖f_ext‖) < tol.
    Force {
        /// Tolerance.
        tol: f64,
    },
    /// Both ratios below their tolerances.
    Both {
        /// Displacement-ratio tolerance.
        displacement: f64,
        /// Force-ratio tolerance.
        force: f64,
    },
    /// One of the ratios below its tolerance: converged in the force sense
    /// or in the original code's displacement sense. With a tangent much
    /// stiffer than the material the displacement ratio understates the
    /// remaining error; the force ratio reached is recorded in every
    /// [`IterationRecord`] (and the run's global.csv).
    Either {
        /// Displacement-ratio tolerance.
        displacement: f64,
        /// Force-ratio tolerance.
        force: f64,
    },
}

impl Default for Criterion {
    /// Equilibrium: ‖R‖/‖f‖ < 1e-2.
    fn default() -> Self {
        Criterion::Force { tol: 1e-2 }
    }
}

impl Criterion {
    /// Whether the ratios satisfy the criterion.
    pub fn met(&self, displacement_ratio: f64, force_ratio: f64) -> bool {
        match *self {
            Criterion::Displacement { tol } => displacement_ratio < tol,
            Criterion::Force { tol } => force_ratio < tol,
            Criterion::Both {
                displacement,
                force,
            } => displacement_ratio < displacement && force_ratio < force,
            Criterion::Either {
                displacement,
                force,
            } => displacement_ratio < displacement || force_ratio < force,
        }
    }
}

/// Settings of the Newton driver.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NewtonSettings {
    /// Convergence criterion.
    pub criterion: Criterion,
    /// Iterations per (sub-)step before it counts as not converged.
    pub max_iterations: usize,
    /// Deepest halving: the smallest sub-step is 2^−max_cuts of a step.
    pub max_cuts: usize,
    /// Double the sub-step size after each converged sub-step.
    pub grow_back: bool,
    /// A force ratio above this (or non-finite) counts as divergence.
    pub divergence_limit: f64,
    /// Include the load stiffness of the follower pressure (unsymmetric).
    /// Without it Newton converges only linearly under pressure.
    pub load_stiffness: bool,
    /// Aitken's dynamic relaxation of the corrections (Irons–Tuck form):
    /// from the second iteration on, Δu += ω_k δu_k with
    /// ω_k = −ω_{k−1} δu_{k−1}·(δu_k − δu_{k−1}) / |δu_k − δu_{k−1}|²
    /// (free dofs only), clamped to [0.1, 10]. With a tangent much stiffer
    /// than the material (the DEM cells' affine tangent after yield) the
    /// plain iteration contracts by only ~0.9 per step; the relaxation
    /// extrapolates along the slow mode. Off: plain (quasi-)Newton. The
    /// displacement ratio of the convergence test is taken on the Newton
    /// correction before relaxation (ω < 1 must not make a step look
    /// converged).
    #[serde(default)]
    pub aitken: bool,
    /// Accept the last iterate of a sub-step that did not converge at the
    /// smallest sub-step size (2^−max_cuts) instead of failing — as the
    /// original code continues after its iteration limit. Never silent: each
    /// acceptance is logged as a warning and counted in
    /// [`StepReport::unconverged`]. Off by default.
    #[serde(default)]
    pub accept_unconverged: bool,
    /// Which tangent the iterations assemble (see [`Tangent`]).
    #[serde(default)]
    pub tangent: Tangent,
    /// Backtracking on the residual, used only when the full correction
    /// increases the force ratio: Δu ← Δu_prev + α δu with α from a
    /// quadratic model of ‖R(α)‖² (‖R(0)‖² and its slope −2‖R(0)‖² for a
    /// Newton direction, ‖R(1)‖²), clamped to [0.1, 0.5]; if that is still
    /// above ‖R(0)‖, once more with α/2. At most two extra evaluations; the
    /// last one is kept (the next iteration goes on from it).
    #[serde(default)]
    pub line_search: bool,
}

/// The tangent the Newton iterations assemble.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum Tangent {
    /// The material's own tangent at every iteration (for the DEM cells the
    /// affine contact-stiffness tangent, as the original code).
    #[default]
    Material,
    /// Per Gauss point Broyden (secant) updates of the tangent within a
    /// sub-step: after each evaluation, with s = G_k − G_{k−1} and
    /// y = σ_k − σ_{k−1} (k = 0 the committed state), D ← D + (y − D s) sᵀ/(sᵀs),
    /// so that D reproduces the material's observed response along the
    /// direction just probed and keeps its stiffness in the others. Every
    /// sub-step starts from the committed state's stored tangent. An update is
    /// skipped where |s| < `min_step`·|G_k| (a small s measures the material's
    /// noise, not its stiffness), and the stiffness along s is floored at
    /// `floor` times the material's own along s (a negative or vanishing
    /// secant of a softening or noisy cell would make K indefinite or
    /// singular). Needs no extra material evaluations.
    Secant {
        /// Floor of sᵀDs/sᵀs as a fraction of the material tangent's.
        floor: f64,
        /// Smallest |s|/|G_k| that updates D.
        min_step: f64,
    },
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            criterion: Criterion::default(),
            max_iterations: 25,
            max_cuts: 6,
            grow_back: true,
            divergence_limit: 1e6,
            load_stiffness: true,
            aitken: false,
            accept_unconverged: false,
            tangent: Tangent::Material,
            line_search: false,
        }
    }
}

/// Everything a checkpoint needs of the FEM side (plain data).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FemState {
    /// The mesh with the last converged configuration.
    pub mesh: Mesh,
    /// Total displacement from the initial configuration (dof-indexed).
    pub displacement: Vec<f64>,
    /// Converged load steps so far.
    pub step: usize,
    /// Sub-step size the next step starts with is 2^−substep_level
    /// (remembered so that a restart takes the same sub-steps).
    pub substep_level: u32,
    /// Stress and tangent of every Gauss point from the material's last
    /// converged evaluation: the predictor of the next step uses them.
    /// Kept in the state so that a resumed run takes bitwise the same
    /// iterations; `None` before the first step (the driver then evaluates
    /// the material at ∇Δu = 0).
    pub converged_response: Option<Vec<MaterialResponse>>,
}

impl FemState {
    /// The initial state of a mesh.
    pub fn new(mesh: Mesh) -> Self {
        let n = mesh.n_dofs();
        Self {
            mesh,
            displacement: vec![0.0; n],
            step: 0,
            substep_level: 0,
            converged_response: None,
        }
    }
}

/// One row of the convergence table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    /// Iteration number, from 1.
    pub iteration: usize,
    /// ‖δu‖/‖Δu‖.
    pub displacement_ratio: f64,
    /// ‖R_free‖/max(‖f_int‖, ‖f_ext‖) after the update.
    pub force_ratio: f64,
}

/// A converged sub-step [from, to] of a load step and its table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubStep {
    /// Start, as a fraction of the step.
    pub from: f64,
    /// End, as a fraction of the step.
    pub to: f64,
    /// Convergence table.
    pub iterations: Vec<IterationRecord>,
}

/// An abandoned attempt.
#[derive(Clone, Debug, PartialEq)]
pub struct FailedAttempt {
    /// Start, as a fraction of the step.
    pub from: f64,
    /// Intended end.
    pub to: f64,
    /// Why it was abandoned.
    pub reason: StepFailure,
    /// Its table up to the failure.
    pub iterations: Vec<IterationRecord>,
}

/// Specimen-scale response after a step. **Compression positive**
/// (geomechanics, as in the CSV outputs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GlobalResponse {
    /// Axial strain ε₁ = (H₀ − H)/H₀, H the mean top y minus the mean bottom y.
    pub eps1: f64,
    /// Axial stress σ₁: the reaction on the displacement-controlled edge
    /// (top for biaxial, bottom for hydrostatic) over its current length.
    pub sigma1: f64,
    /// Confining stress σ₃ applied on the sides.
    pub sigma3: f64,
    /// Lateral strain ε₃ = (W₀ − W)/W₀, W the mean right x minus the mean
    /// left x (negative when the specimen bulges).
    pub eps3: f64,
    /// Volumetric strain ε_v = (A₀ − A)/A₀ of the specimen area.
    pub eps_v: f64,
}

/// Report of one load step.
#[derive(Clone, Debug, PartialEq)]
pub struct StepReport {
    /// Step number (0-based; the state's counter before the step).
    pub step: usize,
    /// Newton iterations over all converged and abandoned sub-steps.
    pub iterations: usize,
    /// Cuts (halvings) taken.
    pub cuts: usize,
    /// Converged sub-steps with their tables.
    pub substeps: Vec<SubStep>,
    /// Abandoned attempts.
    pub failures: Vec<FailedAttempt>,
    /// Global response after the step.
    pub response: GlobalResponse,
    /// Sub-steps accepted without convergence
    /// ([`NewtonSettings::accept_unconverged`]).
    pub unconverged: usize,
}

impl StepReport {
    /// The largest force ratio ‖R‖/‖f‖ of the accepted iterates (the last
    /// row of each accepted sub-step): how far from equilibrium the step was
    /// left. 0 for a step with no sub-step.
    pub fn accepted_force_ratio(&self) -> f64 {
        self.substeps
            .iter()
            .filter_map(|s| s.iterations.last())
            .map(|r| r.force_ratio)
            .fold(0.0, f64::max)
    }
}

impl std::fmt::Display for StepReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = &self.response;
        writeln!(
            f,
            "load step {}: {} iterations, {} cuts; eps1 = {:.6e}, sigma1 = {:.6e}, sigma3 = {:.6e}, eps3 = {:.6e}, eps_v = {:.6e}",
            self.step + 1,
            self.iterations,
            self.cuts,
            r.eps1,
            r.sigma1,
            r.sigma3,
            r.eps3,
            r.eps_v
        )?;
        let table =
            |f: &mut std::fmt::Formatter<'_>, rows: &[IterationRecord]| -> std::fmt::Result {
                writeln!(f, "    iter   |du|/|Du|      |R|/|f|")?;
                for row in rows {
                    writeln!(
                        f,
                        "    {:4}   {:.4e}   {:.4e}",
                        row.iteration, row.displacement_ratio, row.force_ratio
                    )?;
                }
                Ok(())
            };
        for a in &self.failures {
            writeln!(f, "  abandoned [{:.6}, {:.6}]: {}", a.from, a.to, a.reason)?;
            table(f, &a.iterations)?;
        }
        for s in &self.substeps {
            writeln!(f, "  sub-step [{:.6}, {:.6}]", s.from, s.to)?;
            table(f, &s.iterations)?;
        }
        Ok(())
    }
}

/// Result of [`Solver::noise_probe`].
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseProbe {
    /// Force ratio after each Newton iteration taken first.
    pub iterations: Vec<f64>,
    /// ‖R(Δu)‖/‖f‖ at the probed iterate.
    pub force_ratio: f64,
    /// One row per ε.
    pub rows: Vec<NoiseRow>,
}

/// ‖R‖ at Δu + ε δu.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseRow {
    /// ε.
    pub eps: f64,
    /// ‖R(Δu + ε δu)‖/‖f‖.
    pub force_ratio: f64,
    /// ‖R(Δu + ε δu) − R(Δu)‖/‖f‖.
    pub change: f64,
}

/// Timings of one Newton iteration's parts (ms), for the benchmark.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct IterationTimes {
    pub assemble_ms: f64,
    pub factorise_ms: f64,
    pub solve_ms: f64,
}

/// Workspace of the driver: nothing here is state (that is [`FemState`]).
pub(crate) struct Scratch {
    pub pattern: SparsePattern,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    lu_mem: MemBuffer,
    solve_mem: MemBuffer,
    pub values: Vec<f64>,
    pub geom: Geometry,
    pub f_int: Vec<f64>,
    pub f_ext: Vec<f64>,
    rhs: Vec<f64>,
    pub du: Vec<f64>,
    constrained: Vec<bool>,
    prescribed: Vec<f64>,
    grads: Vec<Matrix2<f64>>,
    pub responses: Vec<MaterialResponse>,
    /// Secant memory per Gauss point: the last probed G and σ and the
    /// current D ([`Tangent::Secant`]).
    secant: Vec<SecantPoint>,
}

/// What [`Tangent::Secant`] remembers of one Gauss point within a sub-step.
#[derive(Clone, Copy, Debug)]
struct SecantPoint {
    grad: Matrix2<f64>,
    stress: Matrix2<f64>,
    tangent: Matrix4<f64>,
}

impl SecantPoint {
    /// The memory at the committed state (G = 0).
    fn committed(r: &MaterialResponse) -> Self {
        Self {
            grad: Matrix2::zeros(),
            stress: r.stress,
            tangent: r.tangent,
        }
    }

    /// Takes the new evaluation (G, σ, the material's tangent D_m) and
    /// returns the updated D.
    fn update(
        &mut self,
        grad: &Matrix2<f64>,
        r: &MaterialResponse,
        floor: f64,
        min_step: f64,
    ) -> Matrix4<f64> {
        let flat = |m: &Matrix2<f64>| Vector4::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
        let s = flat(grad) - flat(&self.grad);
        let ss = s.dot(&s);
        let g2 = flat(grad).norm_squared();
        if ss > 0.0 && ss >= min_step * min_step * g2 {
            let mut y = flat(&r.stress) - flat(&self.stress);
            let k_observed = s.dot(&y) / ss;
            let k_material = s.dot(&(r.tangent * s)) / ss;
            let k_min = floor * k_material;
            if k_observed < k_min {
                y += s * (k_min - k_observed);
            }
            let ds = self.tangent * s;
            self.tangent += (y - ds) * s.transpose() / ss;
            self.grad = *grad;
            self.stress = r.stress;
        }
        self.tangent
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Inner result of one attempt.
enum Attempt {
    Retry(StepFailure, Vec<IterationRecord>),
    Fatal(NewtonError),
}

impl Attempt {
    /// A retry carries the attempt's table so far.
    fn with_rows(self, rows: Vec<IterationRecord>) -> Self {
        match self {
            Attempt::Retry(r, _) => Attempt::Retry(r, rows),
            fatal => fatal,
        }
    }
}

impl From<NewtonError> for Attempt {
    fn from(e: NewtonError) -> Self {
        Attempt::Fatal(e)
    }
}

impl Scratch {
    pub fn new(mesh: &Mesh) -> Result<Self, NewtonError> {
        let pattern = SparsePattern::new(mesh);
        let symbolic =
            factorize_symbolic_lu(pattern.symbolic(), Default::default()).map_err(|e| {
                NewtonError::Singular {
                    detail: format!("symbolic LU failed: {e:?}"),
                }
            })?;
        let lu_req = symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default());
        let solve_req = symbolic.solve_in_place_scratch::<f64>(1, Par::Seq);
        let alloc = |r| {
            MemBuffer::try_new(r).map_err(|_| NewtonError::Singular {
                detail: "out of memory for the LU workspace".into(),
            })
        };
        let n = mesh.n_dofs();
        let ng = mesh.n_gauss_points();
        Ok(Self {
            values: vec![0.0; pattern.nnz()],
            lu_mem: alloc(lu_req)?,
            solve_mem: alloc(solve_req)?,
            pattern,
            symbolic,
            numeric: NumericLu::new(),
            geom: Geometry::default(),
            f_int: vec![0.0; n],
            f_ext: vec![0.0; n],
            rhs: vec![0.0; n],
            du: vec![0.0; n],
            constrained: vec![false; n],
            prescribed: vec![0.0; n],
            grads: vec![Matrix2::zeros(); ng],
            responses: vec![MaterialResponse::zeros(); ng],
            secant: Vec::new(),
        })
    }

    /// Constrained mask and prescribed increments of the sub-step, geometry
    /// of the converged configuration.
    pub fn prepare(
        &mut self,
        mesh: &Mesh,
        load: &LoadStep,
        s0: f64,
        s1: f64,
    ) -> Result<(), NewtonError> {
        self.constrained.fill(false);
        self.prescribed.fill(0.0);
        for d in &load.dirichlet {
            let dof = 2 * d.node + d.component;
            self.constrained[dof] = true;
            self.prescribed[dof] = (s1 - s0) * d.increment;
        }
        self.geom.update(mesh)?;
        self.du.fill(0.0);
        Ok(())
    }

    /// K_t, f_int and f_ext at the current Δu with `self.responses`.
    pub fn assemble(&mut self, mesh: &Mesh, load: &LoadStep, s1: f64, load_stiffness: bool) {
        assemble_internal(
            mesh,
            &self.geom,
            &self.pattern,
            &self.responses,
            &mut self.values,
            &mut self.f_int,
        );
        self.f_ext.fill(0.0);
        if let Some(nf) = &load.nodal_forces {
            for (f, (a, b)) in self
                .f_ext
                .iter_mut()
                .zip(nf.start.iter().zip(nf.end.iter()))
            {
                *f = a + s1 * (b - a);
            }
        }
        for p in &load.pressures {
            let pressure = p.start + s1 * (p.end - p.start);
            let tangent = load_stiffness.then_some((&self.pattern, &mut self.values[..]));
            add_follower_pressure(
                &p.edge,
                pressure,
                mesh.coordinates(),
                &self.du,
                &mut self.f_ext,
                tangent,
            );
        }
    }

    /// ‖R_free‖/max(‖f_int‖, ‖f_ext‖).
    pub fn force_ratio(&self) -> f64 {
        let mut r2 = 0.0;
        for i in 0..self.f_int.len() {
            if !self.constrained[i] {
                let r = self.f_ext[i] - self.f_int[i];
                r2 += r * r;
            }
        }
        let r = r2.sqrt();
        let scale = norm(&self.f_int).max(norm(&self.f_ext));
        if scale > 0.0 {
            r / scale
        } else if r == 0.0 {
            0.0
        } else {
            f64::INFINITY
        }
    }

    /// Applies the Dirichlet conditions and factorises K_t.
    pub fn factorise(&mut self) -> Result<(), NewtonError> {
        let n = self.pattern.n();
        let mut max_diag: f64 = 0.0;
        for i in 0..n {
            max_diag = max_diag.max(self.values[self.pattern.diag(i)].abs());
        }
        for i in 0..n {
            let v = self.values[self.pattern.diag(i)];
            if !self.constrained[i] && (!v.is_finite() || v.abs() <= 1e-13 * max_diag) {
                return Err(NewtonError::SingularDof {
                    node: i / 2,
                    component: i % 2,
                    value: v,
                });
            }
        }
        for i in 0..n {
            self.rhs[i] = self.f_ext[i] - self.f_int[i];
        }
        // δu_c = ū_c − Δu_c: the whole prescribed increment in the
        // predictor, zero afterwards.
        for i in 0..n {
            if self.constrained[i] {
                self.prescribed[i] -= self.du[i];
            }
        }
        apply_dirichlet(
            &self.pattern,
            &mut self.values,
            &mut self.rhs,
            &self.constrained,
            &self.prescribed,
        );
        for i in 0..n {
            if self.constrained[i] {
                self.prescribed[i] += self.du[i];
            }
        }
        let a = SparseColMatRef::new(self.pattern.symbolic(), &self.values);
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                a,
                Par::Seq,
                MemStack::new(&mut self.lu_mem),
                Default::default(),
            )
            .map_err(|e| NewtonError::Singular {
                detail: format!("LU factorisation failed: {e:?}"),
            })?;
        Ok(())
    }

    /// Solves for δu (left in `self.rhs`) after [`Scratch::factorise`].
    pub fn solve(&mut self) -> Result<(), NewtonError> {
        let n = self.pattern.n();
        let lu = LuRef::new_unchecked(&self.symbolic, &self.numeric);
        let rhs = MatMut::from_column_major_slice_mut(&mut self.rhs, n, 1);
        lu.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.solve_mem));
        if let Some(i) = self.rhs.iter().position(|v| !v.is_finite()) {
            return Err(NewtonError::Singular {
                detail: format!(
                    "non-finite correction at node {}, component {} (numerically singular tangent)",
                    i / 2,
                    i % 2
                ),
            });
        }
        Ok(())
    }

    /// Timed assemble + factorise + solve (for the benchmark).
    pub fn timed_iteration(
        &mut self,
        mesh: &Mesh,
        load: &LoadStep,
    ) -> Result<IterationTimes, NewtonError> {
        let t0 = std::time::Instant::now();
        self.assemble(mesh, load, 1.0, true);
        let t1 = std::time::Instant::now();
        self.factorise()?;
        let t2 = std::time::Instant::now();
        self.solve()?;
        let t3 = std::time::Instant::now();
        let ms = |a: std::time::Instant, b: std::time::Instant| (b - a).as_secs_f64() * 1e3;
        Ok(IterationTimes {
            assemble_ms: ms(t0, t1),
            factorise_ms: ms(t1, t2),
            solve_ms: ms(t2, t3),
        })
    }

    /// The material at the current Δu (secant-updated), then K_t, the
    /// forces and the force ratio.
    fn respond<M: BatchMaterial>(
        &mut self,
        mesh: &Mesh,
        load: &LoadStep,
        mat: &mut M,
        s1: f64,
        settings: NewtonSettings,
        secant: Option<(f64, f64)>,
    ) -> Result<f64, Attempt> {
        self.evaluate(mesh, mat)?;
        self.secant_update(secant);
        self.assemble(mesh, load, s1, settings.load_stiffness);
        Ok(self.force_ratio())
    }

    /// Replaces each response's tangent by its Broyden update
    /// ([`Tangent::Secant`]; `secant` = (floor, min_step), None: nothing).
    fn secant_update(&mut self, secant: Option<(f64, f64)>) {
        if let Some((floor, min_step)) = secant {
            for ((m, r), g) in self
                .secant
                .iter_mut()
                .zip(self.responses.iter_mut())
                .zip(&self.grads)
            {
                r.tangent = m.update(g, r, floor, min_step);
            }
        }
    }

    /// Evaluates the material at the current Δu into `self.responses`,
    /// checking the output.
    fn evaluate<M: BatchMaterial>(&mut self, mesh: &Mesh, mat: &mut M) -> Result<(), Attempt> {
        displacement_gradients(mesh, &self.geom, &self.du, &mut self.grads);
        for (g, grad) in self.grads.iter().enumerate() {
            let det = (Matrix2::identity() + grad).determinant();
            if det.is_nan() || det <= 0.0 {
                let (element, _) = mesh.gauss_location(g);
                return Err(Attempt::Retry(
                    StepFailure::Inverted {
                        gauss_point: g,
                        element,
                        det,
                    },
                    Vec::new(),
                ));
            }
        }
        evaluate_checked(mesh, mat, &self.grads, &mut self.responses)
    }
}

/// Calls the material and checks every stress and tangent for
/// non-finite values, naming the Gauss point.
fn evaluate_checked<M: BatchMaterial>(
    mesh: &Mesh,
    mat: &mut M,
    grads: &[Matrix2<f64>],
    out: &mut [MaterialResponse],
) -> Result<(), Attempt> {
    let non_finite = |g: usize, what: &'static str| {
        let (element, local) = mesh.gauss_location(g);
        Attempt::Fatal(NewtonError::NonFiniteMaterial {
            gauss_point: g,
            element,
            local,
            what,
        })
    };
    match mat.evaluate(grads, out) {
        Ok(()) => {}
        Err(e @ MaterialError::Failed { .. }) => {
            return Err(Attempt::Retry(StepFailure::Material(e), Vec::new()));
        }
        Err(MaterialError::NonFinite { gauss_point, what }) => {
            return Err(non_finite(gauss_point, what));
        }
        Err(e) => return Err(Attempt::Fatal(NewtonError::Material(e))),
    }
    for (g, r) in out.iter().enumerate() {
        if let Some(what) = r.non_finite_part() {
            return Err(non_finite(g, what));
        }
    }
    Ok(())
}

/// The Newton driver: settings and scratch, plus the [`FemState`] it
/// advances (public, plain data: serialise it to checkpoint, rebuild the
/// solver from it with [`Solver::from_state`]).
pub struct Solver {
    /// The state advanced by [`Solver::step`].
    pub state: FemState,
    settings: NewtonSettings,
    scratch: Scratch,
}

impl Solver {
    /// A solver for a fresh mesh (checked for bad elements).
    pub fn new(mesh: Mesh, settings: NewtonSettings) -> Result<Self, NewtonError> {
        Self::from_state(FemState::new(mesh), settings)
    }

    /// A solver resuming from a checkpointed state.
    pub fn from_state(state: FemState, settings: NewtonSettings) -> Result<Self, NewtonError> {
        state.mesh.check()?;
        if let Some(c) = &state.converged_response
            && c.len() != state.mesh.n_gauss_points()
        {
            return Err(NewtonError::Material(MaterialError::BatchSize {
                expected: state.mesh.n_gauss_points(),
                got: c.len(),
            }));
        }
        if state.displacement.len() != state.mesh.n_dofs() {
            return Err(NewtonError::InvalidLoad {
                reason: format!(
                    "state has {} displacement values for {} dofs",
                    state.displacement.len(),
                    state.mesh.n_dofs()
                ),
            });
        }
        let scratch = Scratch::new(&state.mesh)?;
        Ok(Self {
            state,
            settings,
            scratch,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &NewtonSettings {
        &self.settings
    }

    /// Changes the settings.
    pub fn set_settings(&mut self, settings: NewtonSettings) {
        self.settings = settings;
    }

    /// The mesh in its last converged configuration.
    pub fn mesh(&self) -> &Mesh {
        &self.state.mesh
    }

    /// Forgets the cached converged material response (call after swapping
    /// or editing the material outside [`Solver::step`]).
    pub fn invalidate_material_cache(&mut self) {
        self.state.converged_response = None;
    }

    /// Stress and tangent of every Gauss point at the last converged state
    /// (None before the first step).
    pub fn converged_responses(&self) -> Option<&[MaterialResponse]> {
        self.state.converged_response.as_deref()
    }

    /// Internal force of the last assembly (dof-indexed).
    pub fn internal_force(&self) -> &[f64] {
        &self.scratch.f_int
    }

    /// External force of the last assembly (dof-indexed).
    pub fn external_force(&self) -> &[f64] {
        &self.scratch.f_ext
    }

    /// Advances the state by one load step, cutting it as needed.
    pub fn step<M: BatchMaterial>(
        &mut self,
        load: &LoadStep,
        mat: &mut M,
    ) -> Result<StepReport, NewtonError> {
        let mesh = &self.state.mesh;
        load.validate(mesh)?;
        if mat.len() != mesh.n_gauss_points() {
            return Err(NewtonError::Material(MaterialError::BatchSize {
                expected: mesh.n_gauss_points(),
                got: mat.len(),
            }));
        }
        let mut constrained = vec![false; mesh.n_dofs()];
        for d in &load.dirichlet {
            constrained[2 * d.node + d.component] = true;
        }
        check_rigid_modes(mesh, &constrained)?;
        if self.state.converged_response.is_none() {
            self.scratch.grads.fill(Matrix2::zeros());
            match evaluate_checked(mesh, mat, &self.scratch.grads, &mut self.scratch.responses) {
                Ok(()) => {}
                Err(Attempt::Fatal(e)) => return Err(e),
                Err(Attempt::Retry(reason, _)) => {
                    return Err(NewtonError::StepFailed {
                        step: self.state.step,
                        cuts: 0,
                        fraction: 0.0,
                        at: 0.0,
                        last: reason,
                    });
                }
            }
            self.state.converged_response = Some(self.scratch.responses.clone());
        }

        let step = self.state.step;
        let mut report = StepReport {
            step,
            iterations: 0,
            cuts: 0,
            substeps: Vec::new(),
            failures: Vec::new(),
            response: GlobalResponse::default(),
            unconverged: 0,
        };
        let mut level = self.state.substep_level.min(self.settings.max_cuts as u32);
        let mut s = 0.0_f64;
        while s < 1.0 {
            let size = 0.5_f64.powi(level as i32);
            let to = (s + size).min(1.0);
            match self.attempt(load, s, to, mat) {
                Ok(rows) => {
                    report.iterations += rows.len();
                    self.commit(mat);
                    report.substeps.push(SubStep {
                        from: s,
                        to,
                        iterations: rows,
                    });
                    // Grow back only after a sub-step of the full current
                    // size (not one truncated by the end of the step).
                    let full = to - s == size;
                    s = to;
                    if self.settings.grow_back && level > 0 && full {
                        level -= 1;
                    }
                }
                Err(Attempt::Retry(reason, rows)) => {
                    report.iterations += rows.len();
                    let at_smallest = level as usize >= self.settings.max_cuts;
                    if at_smallest
                        && self.settings.accept_unconverged
                        && matches!(reason, StepFailure::NotConverged { .. })
                    {
                        tracing::warn!(
                            "load step {}: sub-step [{s:.6}, {to:.6}] ACCEPTED WITHOUT CONVERGENCE ({reason}; accept_unconverged, explained in README, \"Quick start\")",
                            step + 1
                        );
                        report.unconverged += 1;
                        self.commit(mat);
                        report.substeps.push(SubStep {
                            from: s,
                            to,
                            iterations: rows,
                        });
                        s = to;
                        continue;
                    }
                    tracing::warn!(
                        "load step {}: sub-step [{s:.6}, {to:.6}] abandoned: {reason}",
                        step + 1
                    );
                    report.cuts += 1;
                    report.failures.push(FailedAttempt {
                        from: s,
                        to,
                        reason: reason.clone(),
                        iterations: rows,
                    });
                    level += 1;
                    if level as usize > self.settings.max_cuts {
                        return Err(NewtonError::StepFailed {
                            step,
                            cuts: report.cuts,
                            fraction: to - s,
                            at: s,
                            last: reason,
                        });
                    }
                }
                Err(Attempt::Fatal(e)) => return Err(e),
            }
        }
        self.state.step += 1;
        self.state.substep_level = level;
        report.response = self.global_response(load);
        tracing::info!("{report}");
        Ok(report)
    }

    /// One attempt at the sub-step [s0, s1]; on success Δu is left in the
    /// scratch, uncommitted.
    fn attempt<M: BatchMaterial>(
        &mut self,
        load: &LoadStep,
        s0: f64,
        s1: f64,
        mat: &mut M,
    ) -> Result<Vec<IterationRecord>, Attempt> {
        let mesh = &self.state.mesh;
        let settings = self.settings;
        let sc = &mut self.scratch;
        sc.prepare(mesh, load, s0, s1)?;
        mat.begin_attempt();
        if let Some(c) = &self.state.converged_response {
            sc.responses.copy_from_slice(c);
        }
        let secant = match settings.tangent {
            Tangent::Material => None,
            Tangent::Secant { floor, min_step } => Some((floor, min_step)),
        };
        if secant.is_some() {
            sc.secant.clear();
            sc.secant
                .extend(sc.responses.iter().map(SecantPoint::committed));
        }
        sc.assemble(mesh, load, s1, settings.load_stiffness);
        let mut rows: Vec<IterationRecord> = Vec::new();
        let mut prev: Vec<f64> = Vec::new();
        let mut omega = 1.0f64;
        let mut du_prev: Vec<f64> = Vec::new();
        for iteration in 1..=settings.max_iterations {
            sc.factorise()?;
            sc.solve()?;
            // The convergence test takes the Newton correction itself: a
            // relaxation factor ω < 1 must not make a step look converged.
            let dnorm = norm(&sc.rhs);
            if settings.aitken && iteration >= 2 {
                if iteration >= 3 {
                    let (mut num, mut den) = (0.0, 0.0);
                    for ((r, p), c) in sc.rhs.iter().zip(&prev).zip(&sc.constrained) {
                        if !c {
                            let d = r - p;
                            num += p * d;
                            den += d * d;
                        }
                    }
                    if den > 0.0 {
                        omega = (-omega * num / den).clamp(0.1, 10.0);
                    }
                }
                prev.clear();
                prev.extend_from_slice(&sc.rhs);
                for d in sc.rhs.iter_mut() {
                    *d *= omega;
                }
            }
            if settings.line_search {
                du_prev.clear();
                du_prev.extend_from_slice(&sc.du);
            }
            for (u, d) in sc.du.iter_mut().zip(sc.rhs.iter()) {
                *u += d;
            }
            let unorm = norm(&sc.du);
            // Floor of the denominator: 1e-10 of the specimen size per dof,
            // so that a step in which nothing moves (‖Δu‖ at round-off)
            // does not read as ‖δu‖/‖Δu‖ ≈ 1.
            let floor = 1e-10 * mesh.lx().max(mesh.ly()) * (sc.du.len() as f64).sqrt();
            let displacement_ratio = dnorm / unorm.max(floor);
            let mut force_ratio = match sc.respond(mesh, load, mat, s1, settings, secant) {
                Ok(r) => r,
                Err(e) => return Err(e.with_rows(rows)),
            };
            if let (true, Some(r0)) = (settings.line_search, rows.last().map(|r| r.force_ratio))
                && force_ratio > r0
                && force_ratio.is_finite()
            {
                let mut alpha = (r0 * r0 / (force_ratio * force_ratio + r0 * r0)).clamp(0.1, 0.5);
                for _ in 0..2 {
                    for ((u, p), d) in sc.du.iter_mut().zip(&du_prev).zip(&sc.rhs) {
                        *u = p + alpha * d;
                    }
                    force_ratio = match sc.respond(mesh, load, mat, s1, settings, secant) {
                        Ok(r) => r,
                        Err(e) => return Err(e.with_rows(rows)),
                    };
                    tracing::debug!(
                        "  line search: alpha = {alpha:.3}, |R|/|f| = {force_ratio:.4e}"
                    );
                    if force_ratio <= r0 {
                        break;
                    }
                    alpha *= 0.5;
                }
            }
            let row = IterationRecord {
                iteration,
                displacement_ratio,
                force_ratio,
            };
            tracing::debug!(
                "  iteration {iteration}: |du|/|Du| = {displacement_ratio:.4e}, |R|/|f| = {force_ratio:.4e}"
            );
            rows.push(row);
            if !force_ratio.is_finite() || force_ratio > settings.divergence_limit {
                return Err(Attempt::Retry(
                    StepFailure::Diverged {
                        iteration,
                        force_ratio,
                    },
                    rows,
                ));
            }
            if settings.criterion.met(displacement_ratio, force_ratio) {
                return Ok(rows);
            }
        }
        let last = rows.last().copied().unwrap_or(IterationRecord {
            iteration: 0,
            displacement_ratio: f64::NAN,
            force_ratio: f64::NAN,
        });
        Err(Attempt::Retry(
            StepFailure::NotConverged {
                iterations: settings.max_iterations,
                displacement_ratio: last.displacement_ratio,
                force_ratio: last.force_ratio,
            },
            rows,
        ))
    }

    /// Measures the noise floor of the residual at the current state
    /// without advancing it: takes `iterations` Newton iterations of the
    /// whole next step (nothing committed), then the next correction δu, and
    /// evaluates R at Δu + ε δu for each ε. For a smooth response
    /// ‖R(Δu + ε δu) − R(Δu)‖ ≈ ε ‖R(Δu)‖ (K δu = R); what stays as ε → 0 is
    /// the floor that no solver can get below. The material is left with an
    /// uncommitted trial state (the next step restarts from the committed one).
    pub fn noise_probe<M: BatchMaterial>(
        &mut self,
        load: &LoadStep,
        mat: &mut M,
        iterations: usize,
        eps: &[f64],
    ) -> Result<NoiseProbe, NewtonError> {
        let settings = self.settings;
        let mesh = &self.state.mesh;
        load.validate(mesh)?;
        let Some(conv) = &self.state.converged_response else {
            return Err(NewtonError::InvalidLoad {
                reason: "the noise probe needs a converged state (run at least one step)".into(),
            });
        };
        let sc = &mut self.scratch;
        sc.prepare(mesh, load, 0.0, 1.0)?;
        mat.begin_attempt();
        sc.responses.copy_from_slice(conv);
        sc.assemble(mesh, load, 1.0, settings.load_stiffness);
        let fatal = |a: Attempt| match a {
            Attempt::Fatal(e) => e,
            Attempt::Retry(r, _) => NewtonError::InvalidLoad {
                reason: format!("noise probe: {r}"),
            },
        };
        let mut history = Vec::new();
        for _ in 0..iterations.max(1) {
            sc.factorise()?;
            sc.solve()?;
            for (u, d) in sc.du.iter_mut().zip(&sc.rhs) {
                *u += d;
            }
            sc.evaluate(mesh, mat).map_err(fatal)?;
            sc.assemble(mesh, load, 1.0, settings.load_stiffness);
            history.push(sc.force_ratio());
        }
        let residual = |sc: &Scratch| -> Vec<f64> {
            (0..sc.f_int.len())
                .map(|i| {
                    if sc.constrained[i] {
                        0.0
                    } else {
                        sc.f_ext[i] - sc.f_int[i]
                    }
                })
                .collect()
        };
        let r0 = residual(sc);
        let scale = norm(&sc.f_int).max(norm(&sc.f_ext));
        let u0 = sc.du.clone();
        sc.factorise()?;
        sc.solve()?;
        let delta = sc.rhs.clone();
        let mut rows = Vec::new();
        for &e in eps {
            for ((u, a), d) in sc.du.iter_mut().zip(&u0).zip(&delta) {
                *u = a + e * d;
            }
            sc.evaluate(mesh, mat).map_err(fatal)?;
            sc.assemble(mesh, load, 1.0, settings.load_stiffness);
            let r = residual(sc);
            let diff: Vec<f64> = r.iter().zip(&r0).map(|(a, b)| a - b).collect();
            rows.push(NoiseRow {
                eps: e,
                force_ratio: norm(&r) / scale,
                change: norm(&diff) / scale,
            });
        }
        Ok(NoiseProbe {
            iterations: history,
            force_ratio: norm(&r0) / scale,
            rows,
        })
    }

    fn commit<M: BatchMaterial>(&mut self, mat: &mut M) {
        mat.commit();
        let sc = &mut self.scratch;
        match &mut self.state.converged_response {
            Some(c) => c.copy_from_slice(&sc.responses),
            None => self.state.converged_response = Some(sc.responses.clone()),
        }
        for (u, d) in self.state.displacement.iter_mut().zip(sc.du.iter()) {
            *u += d;
        }
        self.state.mesh.advance(&sc.du);
    }

    /// Global response from the last converged assembly (reactions
    /// R = f_int − f_ext on the supported edges) and the current geometry.
    fn global_response(&self, load: &LoadStep) -> GlobalResponse {
        let mesh = &self.state.mesh;
        let b = mesh.boundary();
        let (x, x0) = (mesh.coordinates(), mesh.reference_coordinates());
        let mean = |nodes: &[usize], c: &[[f64; 2]], k: usize| {
            nodes.iter().map(|&n| c[n][k]).sum::<f64>() / nodes.len() as f64
        };
        let h = mean(&b.top.nodes, x, 1) - mean(&b.bottom.nodes, x, 1);
        let h0 = mean(&b.top.nodes, x0, 1) - mean(&b.bottom.nodes, x0, 1);
        let w = mean(&b.right.nodes, x, 0) - mean(&b.left.nodes, x, 0);
        let w0 = mean(&b.right.nodes, x0, 0) - mean(&b.left.nodes, x0, 0);
        let a = mesh.area_of(x);
        let a0 = mesh.area_of(x0);
        let sc = &self.scratch;
        let reaction_y = |nodes: &[usize]| {
            nodes
                .iter()
                .map(|&n| sc.f_int[2 * n + 1] - sc.f_ext[2 * n + 1])
                .sum::<f64>()
        };
        let length = |nodes: &[usize]| {
            let (p, q) = (x[nodes[0]], x[nodes[nodes.len() - 1]]);
            ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt()
        };
        let (sigma1, sigma3) = match load.kind {
            LoadKind::Biaxial(bx) => (
                -reaction_y(&b.top.nodes) / length(&b.top.nodes),
                bx.confining_pressure,
            ),
            LoadKind::Hydrostatic(hy) => (
                reaction_y(&b.bottom.nodes) / length(&b.bottom.nodes),
                hy.pressure_end,
            ),
            LoadKind::Custom => (-reaction_y(&b.top.nodes) / length(&b.top.nodes), 0.0),
        };
        GlobalResponse {
            eps1: (h0 - h) / h0,
            sigma1,
            sigma3,
            eps3: (w0 - w) / w0,
            eps_v: (a0 - a) / a0,
        }
    }
}
