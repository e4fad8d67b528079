//! Helpers shared by the integration tests.
#![allow(dead_code)]

use fem::material::{BatchMaterial, MaterialError, MaterialResponse, check_batch, flat};
use fem::materials::linear_elastic::plane_strain_stiffness;
use nalgebra::{Matrix2, Matrix4};

/// Small-strain nonlinear elastic test material with its consistent
/// tangent:
/// σ = σ₀ + (1 + β ε:ε) C:ε, ε = εₙ + sym G,
/// D\[(ij),(kl)\] = (1 + β ε:ε) C\[(ij),(kl)\] + 2β (C:ε)ᵢⱼ εₖₗ.
/// β may differ per Gauss point (`beta[g]`), making the field
/// heterogeneous.
pub struct Nonlinear {
    pub c: Matrix4<f64>,
    pub beta: Vec<f64>,
    pub sigma0: Matrix2<f64>,
    pub committed: Vec<Matrix2<f64>>,
    pub trial: Vec<Matrix2<f64>>,
}

impl Nonlinear {
    pub fn new(n: usize, e: f64, nu: f64, beta: f64, sigma0: Matrix2<f64>) -> Self {
        Self {
            c: plane_strain_stiffness(e, nu),
            beta: vec![beta; n],
            sigma0,
            committed: vec![Matrix2::zeros(); n],
            trial: vec![Matrix2::zeros(); n],
        }
    }

    pub fn response(&self, g: usize, eps: &Matrix2<f64>) -> MaterialResponse {
        let ev = nalgebra::Vector4::new(eps[(0, 0)], eps[(0, 1)], eps[(1, 0)], eps[(1, 1)]);
        let ce = self.c * ev;
        let beta = self.beta[g];
        let s = 1.0 + beta * eps.norm_squared();
        let stress = self.sigma0 + Matrix2::new(ce[0], ce[1], ce[2], ce[3]) * s;
        let tangent = self.c * s + ce * ev.transpose() * (2.0 * beta);
        MaterialResponse { stress, tangent }
    }
}

impl BatchMaterial for Nonlinear {
    fn len(&self) -> usize {
        self.committed.len()
    }
    fn evaluate(
        &mut self,
        grad_du: &[Matrix2<f64>],
        out: &mut [MaterialResponse],
    ) -> Result<(), MaterialError> {
        check_batch(self.len(), grad_du, out)?;
        for g in 0..grad_du.len() {
            let eps = self.committed[g] + 0.5 * (grad_du[g] + grad_du[g].transpose());
            self.trial[g] = eps;
            out[g] = self.response(g, &eps);
        }
        Ok(())
    }
    fn commit(&mut self) {
        self.committed.copy_from_slice(&self.trial);
    }
}

/// Wraps a material and fails (MaterialError::Failed) at any Gauss point
/// whose strain increment |sym G|_max exceeds `limit`: a stand-in for a
/// DEM cell that cannot take too large an increment.
pub struct FailsAbove<M> {
    pub inner: M,
    pub limit: f64,
    pub failures: usize,
}

impl<M: BatchMaterial> BatchMaterial for FailsAbove<M> {
    fn len(&self) -> usize {
        self.inner.len()
    }
    fn evaluate(
        &mut self,
        grad_du: &[Matrix2<f64>],
        out: &mut [MaterialResponse],
    ) -> Result<(), MaterialError> {
        for (g, gr) in grad_du.iter().enumerate() {
            let e = 0.5 * (gr + gr.transpose());
            let m = e.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            if m > self.limit {
                self.failures += 1;
                return Err(MaterialError::Failed {
                    gauss_point: g,
                    reason: format!("strain increment {m:.3e} above {:.3e}", self.limit),
                });
            }
        }
        self.inner.evaluate(grad_du, out)
    }
    fn commit(&mut self) {
        self.inner.commit();
    }
}

/// Returns `bad` at Gauss point `at` in the stress (or the tangent).
pub struct Poisoned<M> {
    pub inner: M,
    pub at: usize,
    pub in_tangent: bool,
}

impl<M: BatchMaterial> BatchMaterial for Poisoned<M> {
    fn len(&self) -> usize {
        self.inner.len()
    }
    fn evaluate(
        &mut self,
        grad_du: &[Matrix2<f64>],
        out: &mut [MaterialResponse],
    ) -> Result<(), MaterialError> {
        self.inner.evaluate(grad_du, out)?;
        if self.in_tangent {
            out[self.at].tangent[(flat(1, 1), flat(0, 0))] = f64::INFINITY;
        } else {
            out[self.at].stress[(0, 1)] = f64::NAN;
        }
        Ok(())
    }
    fn commit(&mut self) {
        self.inner.commit();
    }
}

/// Zero stress and zero tangent everywhere.
pub struct Void(pub usize);

impl BatchMaterial for Void {
    fn len(&self) -> usize {
        self.0
    }
    fn evaluate(
        &mut self,
        _g: &[Matrix2<f64>],
        out: &mut [MaterialResponse],
    ) -> Result<(), MaterialError> {
        out.fill(MaterialResponse::zeros());
        Ok(())
    }
    fn commit(&mut self) {}
}

/// Deterministic pseudo-random numbers in [−1, 1) (a small LCG, so the
/// tests need no extra crate).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// Wraps a material and reports a fixed tangent `d` instead of its own: a
/// stand-in for the DEM cells' affine tangent, an upper bound of the
/// material's stiffness with which Newton converges only linearly.
pub struct FixedTangent<M> {
    pub inner: M,
    pub d: Matrix4<f64>,
}

impl<M: BatchMaterial> BatchMaterial for FixedTangent<M> {
    fn len(&self) -> usize {
        self.inner.len()
    }
    fn evaluate(
        &mut self,
        grad_du: &[Matrix2<f64>],
        out: &mut [MaterialResponse],
    ) -> Result<(), MaterialError> {
        self.inner.evaluate(grad_du, out)?;
        for r in out.iter_mut() {
            r.tangent = self.d;
        }
        Ok(())
    }
    fn commit(&mut self) {
        self.inner.commit();
    }
}
