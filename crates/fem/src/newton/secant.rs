//! The per-Gauss-point Broyden secant of [`super::Tangent::Secant`].

use nalgebra::{Matrix2, Matrix4, Vector4};

use crate::material::MaterialResponse;

/// What [`super::Tangent::Secant`] remembers of one Gauss point within a sub-step.
#[derive(Clone, Copy, Debug)]
pub(super) struct SecantPoint {
    grad: Matrix2<f64>,
    stress: Matrix2<f64>,
    tangent: Matrix4<f64>,
}

impl SecantPoint {
    /// The memory at the committed state (G = 0).
    pub(super) fn committed(r: &MaterialResponse) -> Self {
        Self {
            grad: Matrix2::zeros(),
            stress: r.stress,
            tangent: r.tangent,
        }
    }

    /// Takes the new evaluation (G, σ, the material's tangent D_m) and
    /// returns the updated D.
    pub(super) fn update(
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
