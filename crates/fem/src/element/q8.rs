//! Eight-node serendipity quadrilateral (Q8).
//!
//! Local node order (counter-clockwise corners, then mid-sides):
//!
//! ```text
//!   3 ---- 6 ---- 2
//!   |             |
//!   7             5        ξ →, η ↑
//!   |             |
//!   0 ---- 4 ---- 1
//! ```
//!
//! Shape functions, with (ξᵢ, ηᵢ) the reference coordinates of node i:
//! - corners: Nᵢ = ¼ (1 + ξξᵢ)(1 + ηηᵢ)(ξξᵢ + ηηᵢ − 1)
//! - mid-sides with ξᵢ = 0: Nᵢ = ½ (1 − ξ²)(1 + ηηᵢ)
//! - mid-sides with ηᵢ = 0: Nᵢ = ½ (1 + ξξᵢ)(1 − η²)
//!
//! Isoparametric map x(ξ) = Σ Nᵢ(ξ) xᵢ, Jacobian Jₖₗ = ∂xₖ/∂ξₗ and
//! ∂Nᵢ/∂xⱼ = Σₗ ∂Nᵢ/∂ξₗ (J⁻¹)ₗⱼ.

/// Number of nodes of the element.
pub const NODES: usize = 8;

/// Reference coordinates (ξᵢ, ηᵢ) of the eight nodes, in local order.
pub const NODE_XI: [[f64; 2]; NODES] = [
    [-1.0, -1.0],
    [1.0, -1.0],
    [1.0, 1.0],
    [-1.0, 1.0],
    [0.0, -1.0],
    [1.0, 0.0],
    [0.0, 1.0],
    [-1.0, 0.0],
];

/// Local nodes of the four edges, each `[start, middle, end]` walking
/// counter-clockwise (bottom, right, top, left).
pub const EDGES: [[usize; 3]; 4] = [[0, 4, 1], [1, 5, 2], [2, 6, 3], [3, 7, 0]];

/// Shape functions Nᵢ(ξ, η).
#[inline]
pub fn shape(xi: [f64; 2]) -> [f64; NODES] {
    let [x, y] = xi;
    let mut n = [0.0; NODES];
    for (i, &[xi_i, eta_i]) in NODE_XI.iter().enumerate() {
        n[i] = if i < 4 {
            0.25 * (1.0 + x * xi_i) * (1.0 + y * eta_i) * (x * xi_i + y * eta_i - 1.0)
        } else if xi_i == 0.0 {
            0.5 * (1.0 - x * x) * (1.0 + y * eta_i)
        } else {
            0.5 * (1.0 + x * xi_i) * (1.0 - y * y)
        };
    }
    n
}

/// Derivatives [∂Nᵢ/∂ξ, ∂Nᵢ/∂η] of the shape functions.
#[inline]
pub fn shape_derivatives(xi: [f64; 2]) -> [[f64; 2]; NODES] {
    let [x, y] = xi;
    let mut d = [[0.0; 2]; NODES];
    for (i, &[xi_i, eta_i]) in NODE_XI.iter().enumerate() {
        d[i] = if i < 4 {
            [
                0.25 * xi_i * (1.0 + y * eta_i) * (2.0 * x * xi_i + y * eta_i),
                0.25 * eta_i * (1.0 + x * xi_i) * (x * xi_i + 2.0 * y * eta_i),
            ]
        } else if xi_i == 0.0 {
            [-x * (1.0 + y * eta_i), 0.5 * (1.0 - x * x) * eta_i]
        } else {
            [0.5 * xi_i * (1.0 - y * y), -y * (1.0 + x * xi_i)]
        };
    }
    d
}

/// Quadratic shape functions of a three-node edge at s ∈ [−1, 1]
/// (start at −1, middle at 0, end at +1) and their derivatives d/ds.
#[inline]
pub fn edge_shape(s: f64) -> ([f64; 3], [f64; 3]) {
    (
        [0.5 * s * (s - 1.0), 1.0 - s * s, 0.5 * s * (s + 1.0)],
        [s - 0.5, -2.0 * s, s + 0.5],
    )
}

/// Spatial derivatives of the shape functions at one point of an element.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointGradients {
    /// [∂Nᵢ/∂x, ∂Nᵢ/∂y] for the eight nodes.
    pub dndx: [[f64; 2]; NODES],
    /// det J = det ∂x/∂ξ (negative for an inverted element).
    pub det_j: f64,
}

/// Shape-function gradients of the element with node coordinates `x` at the
/// reference point `xi`. `det_j` is returned as is (≤ 0 for degenerate or
/// inverted elements); when it is zero the gradients are not finite, so
/// callers check `det_j` first.
#[inline]
pub fn gradients(x: &[[f64; 2]; NODES], xi: [f64; 2]) -> PointGradients {
    let d = shape_derivatives(xi);
    let mut j = [[0.0; 2]; 2]; // j[k][l] = ∂x_k/∂ξ_l
    for (xn, dn) in x.iter().zip(d.iter()) {
        for k in 0..2 {
            for l in 0..2 {
                j[k][l] += xn[k] * dn[l];
            }
        }
    }
    let det_j = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    let inv = 1.0 / det_j;
    // (J⁻¹)_{lj}
    let jinv = [
        [j[1][1] * inv, -j[0][1] * inv],
        [-j[1][0] * inv, j[0][0] * inv],
    ];
    let mut dndx = [[0.0; 2]; NODES];
    for (out, dn) in dndx.iter_mut().zip(d.iter()) {
        for jj in 0..2 {
            out[jj] = dn[0] * jinv[0][jj] + dn[1] * jinv[1][jj];
        }
    }
    PointGradients { dndx, det_j }
}

/// A size scale for the degeneracy test: the largest squared distance
/// between two corners, divided by 4 (the area of the reference square), so
/// that `det_j / scale` is dimensionless and O(1) for a good element.
#[inline]
pub fn det_scale(x: &[[f64; 2]; NODES]) -> f64 {
    let mut m: f64 = 0.0;
    for a in 0..4 {
        for b in (a + 1)..4 {
            let dx = x[a][0] - x[b][0];
            let dy = x[a][1] - x[b][1];
            m = m.max(dx * dx + dy * dy);
        }
    }
    m / 4.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kronecker_partition_of_unity_and_derivatives() {
        for (i, &xi) in NODE_XI.iter().enumerate() {
            let n = shape(xi);
            for (k, v) in n.iter().enumerate() {
                assert!((v - if i == k { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
        let p = [0.3, -0.7];
        let n = shape(p);
        assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        let d = shape_derivatives(p);
        let h = 1e-6;
        for l in 0..2 {
            let mut pp = p;
            let mut pm = p;
            pp[l] += h;
            pm[l] -= h;
            let (np, nm) = (shape(pp), shape(pm));
            for i in 0..NODES {
                let fd = (np[i] - nm[i]) / (2.0 * h);
                assert!((fd - d[i][l]).abs() < 1e-8, "node {i} dir {l}");
            }
        }
    }

    #[test]
    fn gradients_of_affine_element() {
        // Element [0,2]×[0,1]: ∂N/∂x = ∂N/∂ξ, ∂N/∂y = 2 ∂N/∂η, det J = ½.
        let x: [[f64; 2]; NODES] =
            std::array::from_fn(|i| [NODE_XI[i][0] + 1.0, 0.5 * (NODE_XI[i][1] + 1.0)]);
        let g = gradients(&x, [0.2, 0.1]);
        let d = shape_derivatives([0.2, 0.1]);
        assert!((g.det_j - 0.5).abs() < 1e-14);
        for (gi, di) in g.dndx.iter().zip(d.iter()) {
            assert!((gi[0] - di[0]).abs() < 1e-14);
            assert!((gi[1] - 2.0 * di[1]).abs() < 1e-14);
        }
    }
}
