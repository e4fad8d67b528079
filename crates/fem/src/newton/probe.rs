//! The noise probe: ‖R‖ along the next correction at a converged state
//! (`fe2dem bench noise`; `docs/model.md`, the noise floor).

use super::Solver;
use super::attempt::Attempt;
use super::report::{NoiseProbe, NoiseRow};
use super::scratch::{Scratch, norm};
use crate::bc::LoadStep;
use crate::error::NewtonError;
use crate::material::BatchMaterial;

impl Solver {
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
        mat.begin_attempt(0);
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
}
