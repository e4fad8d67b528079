//! The periodic cell: its matrix H and the imposed velocity gradient L
//! (after YADE's `Cell`).
//!
//! The columns of `H` are the cell's base vectors. A homogeneous deformation is
//! imposed through L: dH/dt = L H, discretised per step as
//! H_{n+1} = (I + L dt) H_n (YADE's update; a constant L over n steps then
//! ends at (I + L dt)^n H, which equals exp(L n dt) H to second order).
//! Particle velocities are split into the affine part L·x and a fluctuation;
//! a disk's angular velocity into the affine spin ½(L_yx − L_xy) and a
//! fluctuation.

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

/// Periodic cell geometry and its imposed velocity gradient.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PeriodicCell {
    /// Cell matrix; columns are the base vectors (m).
    pub h: Matrix2<f64>,
    /// Velocity gradient L (1/s) imposed on the cell: dH/dt = L H.
    pub vel_grad: Matrix2<f64>,
}

impl PeriodicCell {
    /// An axis-aligned cell of size `lx` × `ly`, at rest.
    pub fn rectangle(lx: f64, ly: f64) -> Self {
        Self::new(Matrix2::new(lx, 0.0, 0.0, ly))
    }

    /// A cell with matrix `h`, at rest.
    pub fn new(h: Matrix2<f64>) -> Self {
        Self {
            h,
            vel_grad: Matrix2::zeros(),
        }
    }

    /// Area A = det H (m²).
    pub fn area(&self) -> f64 {
        self.h.determinant()
    }

    /// Inverse of H (maps positions to reduced coordinates s = H⁻¹ x).
    pub fn h_inv(&self) -> Matrix2<f64> {
        let det = self.area();
        Matrix2::new(
            self.h[(1, 1)],
            -self.h[(0, 1)],
            -self.h[(1, 0)],
            self.h[(0, 0)],
        ) / det
    }

    /// Perpendicular heights of the cell: the distance between the two
    /// faces spanned by the other base vector, for axis 0 and axis 1
    /// (det H / |other column|). Neighbour bins must be at least the cut-off
    /// in these heights for a sheared cell.
    pub fn perpendicular_heights(&self) -> [f64; 2] {
        let a = self.area();
        let c0 = self.h.column(0).norm();
        let c1 = self.h.column(1).norm();
        [a / c1, a / c0]
    }

    /// Image shift H·k for the integer image vector k.
    #[inline(always)]
    pub fn shift(&self, k: [i32; 2]) -> Vector2<f64> {
        self.h * Vector2::new(k[0] as f64, k[1] as f64)
    }

    /// The affine spin ω = ½(L_yx − L_xy) (rad/s, CCW positive).
    pub fn spin(&self) -> f64 {
        0.5 * (self.vel_grad[(1, 0)] - self.vel_grad[(0, 1)])
    }

    /// Advance H by one step: H ← (I + L dt) H.
    pub fn advance(&mut self, dt: f64) {
        self.h += self.vel_grad * self.h * dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heights_of_sheared_cell() {
        // A cell sheared by 0.5 along x keeps height 1 in y and loses width
        // perpendicular to the inclined second base vector.
        let c = PeriodicCell::new(Matrix2::new(1.0, 0.5, 0.0, 1.0));
        let [hx, hy] = c.perpendicular_heights();
        assert!((hy - 1.0).abs() < 1e-15);
        assert!((hx - 1.0 / (1.25f64).sqrt()).abs() < 1e-15);
        let inv = c.h_inv() * c.h;
        assert!((inv - Matrix2::identity()).norm() < 1e-15);
    }
}
