//! Hypoelastic, updated-Lagrangian, plane-strain linear elasticity.
//!
//! With F = I + G (G = ∇Δu over the last converged configuration), the
//! polar decomposition F = R U = V R gives the rotation R and the left
//! stretch V = F Rᵀ. The trial stress is
//!
//! σ = R σₙ Rᵀ + C : (V − I),
//!
//! with C the isotropic plane-strain stiffness (Lamé λ, μ):
//! C : ε = λ tr(ε) I + 2μ ε. To first order V − I = sym G, so this is
//! σₙ rotated plus C : sym ∇Δu; using V − I instead of sym G makes a rigid
//! rotation of any size only rotate the stress (no spurious stress).
//!
//! 2D polar decomposition in closed form: R is the rotation by
//! θ = atan2(F₁₀ − F₀₁, F₀₀ + F₁₁).
//!
//! Tangent returned: D = C_G + D_spin, where C_G\[(2i+j, 2k+l)\] =
//! λ δᵢⱼ δₖₗ + μ (δᵢₖ δⱼₗ + δᵢₗ δⱼₖ) and the spin term linearises
//! R σₙ Rᵀ at the trial rotated stress σ̂ = R σₙ Rᵀ, W = skew dG:
//! dσ = W σ̂ − σ̂ W, i.e.
//! D_spin\[(ij),(kl)\] = ½ (δᵢₖ σ̂ₗⱼ − δᵢₗ σ̂ₖⱼ − σ̂ᵢₖ δⱼₗ + σ̂ᵢₗ δⱼₖ).
//! The tangent is exact at G = 0 and accurate to O(|G|) elsewhere (the
//! stretch's dependence on the rotation is left out); it vanishes for an
//! isotropic σ̂.

use nalgebra::{Matrix2, Matrix4};
use serde::{Deserialize, Serialize};

use crate::material::{BatchMaterial, MaterialError, MaterialResponse, check_batch, flat};

/// Lamé constants (λ, μ) of Young's modulus E and Poisson's ratio ν.
pub fn lame(youngs_modulus: f64, poisson_ratio: f64) -> (f64, f64) {
    let e = youngs_modulus;
    let nu = poisson_ratio;
    (
        e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
        e / (2.0 * (1.0 + nu)),
    )
}

/// The plane-strain isotropic stiffness in the full-gradient 4×4 form:
/// D\[(2i+j, 2k+l)\] = λ δᵢⱼ δₖₗ + μ (δᵢₖ δⱼₗ + δᵢₗ δⱼₖ).
pub fn plane_strain_stiffness(youngs_modulus: f64, poisson_ratio: f64) -> Matrix4<f64> {
    let (lambda, mu) = lame(youngs_modulus, poisson_ratio);
    let d = |a: usize, b: usize| if a == b { 1.0 } else { 0.0 };
    Matrix4::from_fn(|r, c| {
        let (i, j, k, l) = (r / 2, r % 2, c / 2, c % 2);
        lambda * d(i, j) * d(k, l) + mu * (d(i, k) * d(j, l) + d(i, l) * d(j, k))
    })
}

/// Rotation R of the polar decomposition F = R U of a 2×2 matrix with
/// det F > 0.
pub fn polar_rotation(f: &Matrix2<f64>) -> Matrix2<f64> {
    let theta = (f[(1, 0)] - f[(0, 1)]).atan2(f[(0, 0)] + f[(1, 1)]);
    let (s, c) = theta.sin_cos();
    Matrix2::new(c, -s, s, c)
}

/// Linear-elastic batch material (trial and committed stresses apart).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LinearElastic {
    youngs_modulus: f64,
    poisson_ratio: f64,
    stiffness: Matrix4<f64>,
    committed: Vec<Matrix2<f64>>,
    trial: Vec<Matrix2<f64>>,
}

impl LinearElastic {
    /// `n` Gauss points with zero initial stress. Requires E > 0 and
    /// −1 < ν < ½ for a positive-definite C (not checked: a bad C shows up
    /// as a singular tangent).
    pub fn new(n: usize, youngs_modulus: f64, poisson_ratio: f64) -> Self {
        Self::with_initial_stress(n, youngs_modulus, poisson_ratio, Matrix2::zeros())
    }

    /// `n` Gauss points all starting at the stress `sigma0` (tension
    /// positive). A specimen consolidated at σ₃ (compression positive)
    /// starts at `sigma0 = −σ₃ I`.
    pub fn with_initial_stress(
        n: usize,
        youngs_modulus: f64,
        poisson_ratio: f64,
        sigma0: Matrix2<f64>,
    ) -> Self {
        Self {
            youngs_modulus,
            poisson_ratio,
            stiffness: plane_strain_stiffness(youngs_modulus, poisson_ratio),
            committed: vec![sigma0; n],
            trial: vec![sigma0; n],
        }
    }

    /// Young's modulus E.
    pub fn youngs_modulus(&self) -> f64 {
        self.youngs_modulus
    }

    /// Poisson's ratio ν.
    pub fn poisson_ratio(&self) -> f64 {
        self.poisson_ratio
    }

    /// The committed Cauchy stresses (tension positive).
    pub fn committed_stress(&self) -> &[Matrix2<f64>] {
        &self.committed
    }

    /// Sets the committed (and trial) stress of Gauss point g.
    pub fn set_stress(&mut self, g: usize, sigma: Matrix2<f64>) {
        self.committed[g] = sigma;
        self.trial[g] = sigma;
    }

    /// Stress and tangent for a single point: the law itself.
    pub fn response(
        &self,
        sigma_n: &Matrix2<f64>,
        grad_du: &Matrix2<f64>,
    ) -> Option<MaterialResponse> {
        let f = Matrix2::identity() + grad_du;
        if f.determinant() <= 0.0 {
            return None;
        }
        // V − I = G Rᵀ + (Rᵀ − I), with cos θ − 1 = −2 sin²(θ/2): no
        // cancellation for small increments (F Rᵀ − I would lose
        // log10(1/|G|) digits).
        let theta =
            (grad_du[(1, 0)] - grad_du[(0, 1)]).atan2(2.0 + grad_du[(0, 0)] + grad_du[(1, 1)]);
        let (s, c) = theta.sin_cos();
        let r = Matrix2::new(c, -s, s, c);
        let cm1 = -2.0 * (0.5 * theta).sin().powi(2);
        let rt_minus_i = Matrix2::new(cm1, s, -s, cm1);
        let v_minus_i = grad_du * r.transpose() + rt_minus_i;
        let eps = 0.5 * (v_minus_i + v_minus_i.transpose());
        let (lambda, mu) = lame(self.youngs_modulus, self.poisson_ratio);
        let rotated = r * sigma_n * r.transpose();
        let stress = rotated + Matrix2::identity() * (lambda * eps.trace()) + eps * (2.0 * mu);
        let d = |a: usize, b: usize| if a == b { 1.0 } else { 0.0 };
        let mut tangent = self.stiffness;
        for i in 0..2 {
            for j in 0..2 {
                for k in 0..2 {
                    for l in 0..2 {
                        tangent[(flat(i, j), flat(k, l))] += 0.5
                            * (d(i, k) * rotated[(l, j)]
                                - d(i, l) * rotated[(k, j)]
                                - rotated[(i, k)] * d(j, l)
                                + rotated[(i, l)] * d(j, k));
                    }
                }
            }
        }
        Some(MaterialResponse { stress, tangent })
    }
}

impl BatchMaterial for LinearElastic {
    fn len(&self) -> usize {
        self.committed.len()
    }

    fn evaluate(
        &mut self,
        grad_du: &[Matrix2<f64>],
        out: &mut [MaterialResponse],
    ) -> Result<(), MaterialError> {
        check_batch(self.len(), grad_du, out)?;
        for (g, (grad, o)) in grad_du.iter().zip(out.iter_mut()).enumerate() {
            let resp =
                self.response(&self.committed[g], grad)
                    .ok_or_else(|| MaterialError::Failed {
                        gauss_point: g,
                        reason: format!(
                            "det(I + ∇Δu) = {:e} ≤ 0",
                            (Matrix2::identity() + grad).determinant()
                        ),
                    })?;
            self.trial[g] = resp.stress;
            *o = resp;
        }
        Ok(())
    }

    fn commit(&mut self) {
        self.committed.copy_from_slice(&self.trial);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Finite-difference check of the tangent at G = 0, where it is exact:
    /// central differences with h = 1e-7 have an error
    /// O(h²·|σ|) ≈ 1e-14·E, well inside the 1e-6·E tolerance.
    #[test]
    fn tangent_matches_finite_differences_at_zero_increment() {
        let m = LinearElastic::new(1, 100.0, 0.3);
        let s0 = Matrix2::new(-3.0, 1.5, 1.5, -7.0);
        let r0 = m.response(&s0, &Matrix2::zeros()).unwrap();
        let h = 1e-7;
        for c in 0..4 {
            let mut gp = Matrix2::zeros();
            gp[(c / 2, c % 2)] = h;
            let sp = m.response(&s0, &gp).unwrap().stress;
            let sm = m.response(&s0, &(-gp)).unwrap().stress;
            for r in 0..4 {
                let fd = (sp[(r / 2, r % 2)] - sm[(r / 2, r % 2)]) / (2.0 * h);
                assert!(
                    (fd - r0.tangent[(r, c)]).abs() < 1e-6 * 100.0,
                    "D[{r},{c}] {fd} vs {}",
                    r0.tangent[(r, c)]
                );
            }
        }
    }
}
