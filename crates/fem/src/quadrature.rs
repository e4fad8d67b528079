//! Gauss–Legendre rules on the reference square [−1, 1]² and on the
//! reference edge [−1, 1].
//!
//! Ordering inside an element (this is the Gauss-point numbering the whole
//! crate uses): ξ runs fastest, η slowest, both from −1 towards +1, so with
//! `n` points per direction the local index is `q = iη · n + iξ`. For the
//! default 2×2 rule that is
//!
//! ```text
//!   2 (−a,+a)   3 (+a,+a)
//!   0 (−a,−a)   1 (+a,−a)        a = 1/√3
//! ```

use serde::{Deserialize, Serialize};

/// 1/√3, the abscissa of the two-point Gauss rule.
const G2: f64 = 0.577_350_269_189_625_8;
/// √(3/5), the outer abscissa of the three-point Gauss rule.
const G3: f64 = 0.774_596_669_241_483_4;

/// One-dimensional two-point Gauss rule (exact for cubics): (abscissa, weight).
pub const GAUSS_1D_2: [(f64, f64); 2] = [(-G2, 1.0), (G2, 1.0)];
/// One-dimensional three-point Gauss rule (exact for quintics): (abscissa, weight).
pub const GAUSS_1D_3: [(f64, f64); 3] = [(-G3, 5.0 / 9.0), (0.0, 8.0 / 9.0), (G3, 5.0 / 9.0)];

/// The area rule used for the element integrals (stiffness, internal force,
/// the material's Gauss points).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum QuadratureRule {
    /// 2×2 Gauss points, reduced integration of Q8 (the default; `docs/model.md`,
    /// "Mesh, element and quadrature").
    #[default]
    Reduced2x2,
    /// 3×3 Gauss points, full integration of Q8.
    Full3x3,
}

/// A quadrature point of the reference square: coordinates (ξ, η) and weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadraturePoint {
    /// Reference coordinates (ξ, η).
    pub xi: [f64; 2],
    /// Weight w (the weights of a rule sum to 4, the area of [−1, 1]²).
    pub weight: f64,
}

impl QuadratureRule {
    /// The one-dimensional rule the tensor product is built from.
    pub fn one_dimensional(self) -> &'static [(f64, f64)] {
        match self {
            QuadratureRule::Reduced2x2 => &GAUSS_1D_2,
            QuadratureRule::Full3x3 => &GAUSS_1D_3,
        }
    }

    /// Number of Gauss points per element (4 or 9).
    pub fn points_per_element(self) -> usize {
        let n = self.one_dimensional().len();
        n * n
    }

    /// The points in the crate's order (ξ fastest, see the module docs).
    pub fn points(self) -> Vec<QuadraturePoint> {
        let rule = self.one_dimensional();
        let mut out = Vec::with_capacity(rule.len() * rule.len());
        for &(eta, we) in rule {
            for &(xi, wx) in rule {
                out.push(QuadraturePoint {
                    xi: [xi, eta],
                    weight: wx * we,
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_sum_to_area_and_integrate_polynomials() {
        for rule in [QuadratureRule::Reduced2x2, QuadratureRule::Full3x3] {
            let pts = rule.points();
            assert_eq!(pts.len(), rule.points_per_element());
            let area: f64 = pts.iter().map(|p| p.weight).sum();
            assert!((area - 4.0).abs() < 1e-14);
            // ∫∫ ξ²η² = 4/9, exact for both rules.
            let m: f64 = pts
                .iter()
                .map(|p| p.weight * (p.xi[0] * p.xi[1]).powi(2))
                .sum();
            assert!((m - 4.0 / 9.0).abs() < 1e-14);
        }
        // Ordering: ξ fastest.
        let p = QuadratureRule::Reduced2x2.points();
        assert!(p[0].xi[0] < 0.0 && p[0].xi[1] < 0.0);
        assert!(p[1].xi[0] > 0.0 && p[1].xi[1] < 0.0);
        assert!(p[2].xi[0] < 0.0 && p[2].xi[1] > 0.0);
    }
}
