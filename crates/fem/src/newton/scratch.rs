//! The driver's workspace: the sparsity pattern and its LU, the forces, the
//! increment and the Gauss points' gradients and responses. Assembly, the
//! Dirichlet conditions, the solve and the checked material evaluation.

use nalgebra::Matrix2;

use super::attempt::Attempt;
use super::lu::Lu;
use super::secant::SecantPoint;
use crate::assembly::{
    Geometry, SparsePattern, add_follower_pressure, assemble_internal, displacement_gradients,
};
use crate::bc::{LoadStep, apply_dirichlet};
use crate::error::{NewtonError, StepFailure};
use crate::material::{BatchMaterial, MaterialError, MaterialResponse};
use crate::mesh::Mesh;

/// Timings of one Newton iteration's parts (ms), for the benchmark.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct IterationTimes {
    pub assemble_ms: f64,
    pub factorise_ms: f64,
    pub solve_ms: f64,
}

/// Workspace of the driver: nothing here is state (that is [`super::FemState`]).
pub(crate) struct Scratch {
    pub pattern: SparsePattern,
    lu: Lu,
    pub values: Vec<f64>,
    pub geom: Geometry,
    pub f_int: Vec<f64>,
    pub f_ext: Vec<f64>,
    /// R before [`Scratch::solve`], the correction δu after it.
    pub(super) rhs: Vec<f64>,
    pub du: Vec<f64>,
    pub(super) constrained: Vec<bool>,
    prescribed: Vec<f64>,
    pub(super) grads: Vec<Matrix2<f64>>,
    pub responses: Vec<MaterialResponse>,
    /// Secant memory per Gauss point: the last probed G and σ and the
    /// current D ([`super::Tangent::Secant`]).
    pub(super) secant: Vec<SecantPoint>,
    /// η K_c of a damped pseudo-step (same pattern as `values`; empty when
    /// undamped, [`super::Holds`]).
    pub(super) damp: Vec<f64>,
    /// The damping force η K_c Δu at the current Δu (zero when undamped).
    pub(super) damping_force: Vec<f64>,
}

/// The fixed inputs of every evaluation in one sub-step attempt.
#[derive(Clone, Copy)]
pub(super) struct Target<'a> {
    pub mesh: &'a Mesh,
    pub load: &'a LoadStep,
    /// End of the sub-step, as a fraction of the load step.
    pub s1: f64,
    /// [`super::NewtonSettings::load_stiffness`].
    pub load_stiffness: bool,
    /// (floor, min_step) of [`super::Tangent::Secant`]; None: the material's tangent.
    pub secant: Option<(f64, f64)>,
}

pub(super) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

impl Scratch {
    pub fn new(mesh: &Mesh) -> Result<Self, NewtonError> {
        let pattern = SparsePattern::new(mesh);
        let lu = Lu::new(&pattern)?;
        let n = mesh.n_dofs();
        let ng = mesh.n_gauss_points();
        Ok(Self {
            values: vec![0.0; pattern.nnz()],
            pattern,
            lu,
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
            damp: Vec::new(),
            damping_force: vec![0.0; n],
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
        self.damp.clear();
        self.damping_force.fill(0.0);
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
        self.ratio(false)
    }

    /// The same ratio of the damped residual R − η K_c Δu
    /// ([`super::Holds`]; equal to [`Scratch::force_ratio`] when undamped).
    pub(super) fn damped_ratio(&self) -> f64 {
        self.ratio(true)
    }

    /// Starts a damped pseudo-step: η K_c from the values just assembled at
    /// the committed state.
    pub(super) fn begin_damping(&mut self, eta: f64) {
        self.damp.clear();
        self.damp.extend(self.values.iter().map(|v| eta * v));
        self.damping_force.fill(0.0);
    }

    /// Adds η K_c to the assembled tangent and updates the damping force
    /// at the current Δu (nothing when undamped).
    pub(super) fn add_damping(&mut self) {
        if self.damp.is_empty() {
            return;
        }
        for (v, c) in self.values.iter_mut().zip(&self.damp) {
            *v += c;
        }
        self.pattern
            .mul(&self.damp, &self.du, &mut self.damping_force);
    }

    fn ratio(&self, damped: bool) -> f64 {
        let mut r2 = 0.0;
        for i in 0..self.f_int.len() {
            if !self.constrained[i] {
                let mut r = self.f_ext[i] - self.f_int[i];
                if damped {
                    r -= self.damping_force[i];
                }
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
            self.rhs[i] = self.f_ext[i] - self.f_int[i] - self.damping_force[i];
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
        self.lu.factorise(&self.pattern, &self.values)
    }

    /// Solves for δu (left in `self.rhs`) after [`Scratch::factorise`].
    pub fn solve(&mut self) -> Result<(), NewtonError> {
        self.lu.solve_in_place(&mut self.rhs);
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
    pub(super) fn respond<M: BatchMaterial>(
        &mut self,
        t: &Target,
        mat: &mut M,
    ) -> Result<f64, Attempt> {
        self.evaluate(t.mesh, mat)?;
        self.secant_update(t.secant);
        self.assemble(t.mesh, t.load, t.s1, t.load_stiffness);
        Ok(self.force_ratio())
    }

    /// Replaces each response's tangent by its Broyden update
    /// ([`super::Tangent::Secant`]; `secant` = (floor, min_step), None: nothing).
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
    pub(super) fn evaluate<M: BatchMaterial>(
        &mut self,
        mesh: &Mesh,
        mat: &mut M,
    ) -> Result<(), Attempt> {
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
pub(super) fn evaluate_checked<M: BatchMaterial>(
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
