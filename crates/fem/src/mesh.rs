//! Structured rectangular meshes of Q8 elements.
//!
//! Numbering (stable, relied upon by the multiscale crate):
//! - Nodes live on a (2nx+1) × (2ny+1) grid of half-element spacing, without
//!   the element centres; they are numbered row by row from the bottom-left,
//!   x fastest. Node n has the dofs 2n (x) and 2n+1 (y).
//! - Element e = ey·nx + ex (row-major from the bottom-left), local nodes as
//!   in [`crate::element::q8`].
//! - Gauss point g = e·n_q + q, with q the local index of
//!   [`crate::quadrature`] (ξ fastest). n_q = 4 for the default 2×2 rule.
//!
//! Axes: x lateral, y axial. The mesh keeps both the initial (reference)
//! coordinates and the coordinates of the last converged configuration,
//! which the updated-Lagrangian driver integrates over.

use serde::{Deserialize, Serialize};

use crate::element::q8;
use crate::error::MeshError;
use crate::quadrature::QuadratureRule;

/// Relative det J below which an element counts as degenerate
/// (det J / scale, see [`q8::det_scale`]; a square element gives ¼·½ = 0.125).
pub const DEGENERATE_DET_RATIO: f64 = 1e-10;

/// One side of the rectangle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Side {
    /// Nodes on the side, ordered by increasing coordinate along it
    /// (x for bottom/top, y for left/right), corners included.
    pub nodes: Vec<usize>,
    /// Quadratic edges `[start, middle, end]`, oriented counter-clockwise
    /// around the domain, so the outward normal is the travel direction
    /// turned clockwise: n ds = (dy, −dx).
    pub edges: Vec<[usize; 3]>,
}

/// Named boundary node and edge sets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Boundary {
    /// y = 0.
    pub bottom: Side,
    /// x = lx.
    pub right: Side,
    /// y = ly.
    pub top: Side,
    /// x = 0.
    pub left: Side,
    /// The node at the middle of the bottom edge (x = lx/2, y = 0).
    pub bottom_centre: usize,
}

/// A structured Q8 mesh with its current (last converged) configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mesh {
    lx: f64,
    ly: f64,
    nx: usize,
    ny: usize,
    rule: QuadratureRule,
    reference: Vec<[f64; 2]>,
    current: Vec<[f64; 2]>,
    elements: Vec<[usize; q8::NODES]>,
    boundary: Boundary,
}

impl Mesh {
    /// A rectangle [0, lx] × [0, ly] split into nx × ny Q8 elements, with
    /// the default 2×2 rule.
    pub fn rectangle(lx: f64, ly: f64, nx: usize, ny: usize) -> Result<Self, MeshError> {
        if !(lx.is_finite() && ly.is_finite() && lx > 0.0 && ly > 0.0) {
            return Err(MeshError::InvalidSize {
                reason: format!("lx = {lx}, ly = {ly} must be positive and finite"),
            });
        }
        if nx == 0 || ny == 0 || nx > 100_000 || ny > 100_000 {
            return Err(MeshError::InvalidSize {
                reason: format!("nx = {nx}, ny = {ny} must be between 1 and 100000"),
            });
        }
        let (gx, gy) = (2 * nx + 1, 2 * ny + 1);
        let mut id = vec![usize::MAX; gx * gy];
        let mut reference = Vec::new();
        for j in 0..gy {
            for i in 0..gx {
                if i % 2 == 1 && j % 2 == 1 {
                    continue;
                }
                id[j * gx + i] = reference.len();
                reference.push([
                    lx * i as f64 / (2 * nx) as f64,
                    ly * j as f64 / (2 * ny) as f64,
                ]);
            }
        }
        let node = |i: usize, j: usize| id[j * gx + i];
        let mut elements = Vec::with_capacity(nx * ny);
        for ey in 0..ny {
            for ex in 0..nx {
                let (i, j) = (2 * ex, 2 * ey);
                elements.push([
                    node(i, j),
                    node(i + 2, j),
                    node(i + 2, j + 2),
                    node(i, j + 2),
                    node(i + 1, j),
                    node(i + 2, j + 1),
                    node(i + 1, j + 2),
                    node(i, j + 1),
                ]);
            }
        }
        let side = |pts: Vec<(usize, usize)>, ccw_reversed: bool| {
            let nodes: Vec<usize> = pts.iter().map(|&(i, j)| node(i, j)).collect();
            let mut edges: Vec<[usize; 3]> = (0..(nodes.len() - 1) / 2)
                .map(|k| [nodes[2 * k], nodes[2 * k + 1], nodes[2 * k + 2]])
                .collect();
            if ccw_reversed {
                edges.reverse();
                for e in &mut edges {
                    e.reverse();
                }
            }
            Side { nodes, edges }
        };
        let boundary = Boundary {
            bottom: side((0..gx).map(|i| (i, 0)).collect(), false),
            right: side((0..gy).map(|j| (gx - 1, j)).collect(), false),
            top: side((0..gx).map(|i| (i, gy - 1)).collect(), true),
            left: side((0..gy).map(|j| (0, j)).collect(), true),
            bottom_centre: node(nx, 0),
        };
        Ok(Self {
            lx,
            ly,
            nx,
            ny,
            rule: QuadratureRule::default(),
            current: reference.clone(),
            reference,
            elements,
            boundary,
        })
    }

    /// The same mesh with another Gauss rule.
    pub fn with_rule(mut self, rule: QuadratureRule) -> Self {
        self.rule = rule;
        self
    }

    /// Initial width lx.
    pub fn lx(&self) -> f64 {
        self.lx
    }
    /// Initial height ly.
    pub fn ly(&self) -> f64 {
        self.ly
    }
    /// Elements in x.
    pub fn nx(&self) -> usize {
        self.nx
    }
    /// Elements in y.
    pub fn ny(&self) -> usize {
        self.ny
    }
    /// The Gauss rule of the element integrals.
    pub fn rule(&self) -> QuadratureRule {
        self.rule
    }
    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.reference.len()
    }
    /// Number of degrees of freedom (2 per node).
    pub fn n_dofs(&self) -> usize {
        2 * self.reference.len()
    }
    /// Number of elements.
    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }
    /// Gauss points per element.
    pub fn gauss_per_element(&self) -> usize {
        self.rule.points_per_element()
    }
    /// Total number of Gauss points (the batch size of the material).
    pub fn n_gauss_points(&self) -> usize {
        self.elements.len() * self.gauss_per_element()
    }
    /// Element index of the element in column ex, row ey.
    pub fn element_index(&self, ex: usize, ey: usize) -> usize {
        ey * self.nx + ex
    }
    /// Global Gauss point q of element e.
    pub fn gauss_index(&self, element: usize, local: usize) -> usize {
        element * self.gauss_per_element() + local
    }
    /// (element, local point) of the global Gauss point g.
    pub fn gauss_location(&self, g: usize) -> (usize, usize) {
        (g / self.gauss_per_element(), g % self.gauss_per_element())
    }
    /// Connectivity: eight global nodes per element, local Q8 order.
    pub fn elements(&self) -> &[[usize; q8::NODES]] {
        &self.elements
    }
    /// Initial coordinates of the nodes.
    pub fn reference_coordinates(&self) -> &[[f64; 2]] {
        &self.reference
    }
    /// Coordinates of the last converged configuration.
    pub fn coordinates(&self) -> &[[f64; 2]] {
        &self.current
    }
    /// Named boundary sets.
    pub fn boundary(&self) -> &Boundary {
        &self.boundary
    }

    /// Node coordinates of element e in `coords` (reference or current).
    pub fn element_coordinates(&self, e: usize, coords: &[[f64; 2]]) -> [[f64; 2]; q8::NODES] {
        std::array::from_fn(|a| coords[self.elements[e][a]])
    }

    /// Coordinates of all Gauss points in the current configuration, in
    /// the global Gauss order.
    pub fn gauss_points(&self) -> Vec<[f64; 2]> {
        self.gauss_points_of(&self.current)
    }

    /// Coordinates of all Gauss points in the reference configuration.
    pub fn reference_gauss_points(&self) -> Vec<[f64; 2]> {
        self.gauss_points_of(&self.reference)
    }

    fn gauss_points_of(&self, coords: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let pts = self.rule.points();
        let mut out = Vec::with_capacity(self.n_gauss_points());
        for e in 0..self.n_elements() {
            let x = self.element_coordinates(e, coords);
            for p in &pts {
                let n = q8::shape(p.xi);
                let mut y = [0.0; 2];
                for (na, xa) in n.iter().zip(x.iter()) {
                    y[0] += na * xa[0];
                    y[1] += na * xa[1];
                }
                out.push(y);
            }
        }
        out
    }

    /// Moves node n in both the reference and the current configuration:
    /// for building distorted meshes before any load step.
    pub fn set_node(&mut self, node: usize, x: [f64; 2]) -> Result<(), MeshError> {
        if node >= self.n_nodes() {
            return Err(MeshError::NoSuchNode {
                node,
                nodes: self.n_nodes(),
            });
        }
        if !(x[0].is_finite() && x[1].is_finite()) {
            return Err(MeshError::NonFiniteCoordinate { node, x });
        }
        self.reference[node] = x;
        self.current[node] = x;
        Ok(())
    }

    /// Moves the current configuration by the displacement increment `du`
    /// (dof-indexed, length [`Mesh::n_dofs`]): called after a converged step.
    pub fn advance(&mut self, du: &[f64]) {
        for (x, d) in self.current.iter_mut().zip(du.chunks_exact(2)) {
            x[0] += d[0];
            x[1] += d[1];
        }
    }

    /// Checks every element of the current configuration at every Gauss
    /// point: det J must be positive and not degenerate.
    pub fn check(&self) -> Result<(), MeshError> {
        self.check_coordinates(&self.current)
    }

    /// The same check on arbitrary nodal coordinates.
    pub fn check_coordinates(&self, coords: &[[f64; 2]]) -> Result<(), MeshError> {
        for (node, x) in coords.iter().enumerate() {
            if !(x[0].is_finite() && x[1].is_finite()) {
                return Err(MeshError::NonFiniteCoordinate { node, x: *x });
            }
        }
        let pts = self.rule.points();
        for e in 0..self.n_elements() {
            let x = self.element_coordinates(e, coords);
            let scale = q8::det_scale(&x);
            for (q, p) in pts.iter().enumerate() {
                let det_j = q8::gradients(&x, p.xi).det_j;
                element_det_ok(det_j, scale).map_err(|kind| MeshError::BadElement {
                    element: e,
                    local: q,
                    gauss_point: self.gauss_index(e, q),
                    det_j,
                    kind,
                })?;
            }
        }
        Ok(())
    }

    /// Area of the configuration `coords` (3×3 Gauss, exact for Q8 maps).
    pub fn area_of(&self, coords: &[[f64; 2]]) -> f64 {
        let pts = QuadratureRule::Full3x3.points();
        let mut a = 0.0;
        for e in 0..self.n_elements() {
            let x = self.element_coordinates(e, coords);
            for p in &pts {
                a += p.weight * q8::gradients(&x, p.xi).det_j;
            }
        }
        a
    }
}

/// Classifies det J: Ok, or Err("inverted" / "degenerate").
pub(crate) fn element_det_ok(det_j: f64, scale: f64) -> Result<(), &'static str> {
    if !det_j.is_finite() || scale <= 0.0 || !scale.is_finite() {
        Err("degenerate")
    } else if det_j <= -DEGENERATE_DET_RATIO * scale {
        Err("inverted")
    } else if det_j <= DEGENERATE_DET_RATIO * scale {
        Err("degenerate")
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_sets_and_orientation() {
        let m = Mesh::rectangle(2.0, 1.0, 3, 2).unwrap();
        // (2nx+1)(ny+1) + (nx+1) ny nodes.
        assert_eq!(m.n_nodes(), 7 * 3 + 4 * 2);
        assert_eq!(m.n_elements(), 6);
        assert_eq!(m.n_gauss_points(), 24);
        let b = m.boundary();
        assert_eq!(b.bottom.nodes.len(), 7);
        assert_eq!(b.left.nodes.len(), 5);
        assert_eq!(b.bottom.edges.len(), 3);
        let x = m.coordinates();
        assert_eq!(x[b.bottom_centre], [1.0, 0.0]);
        // Counter-clockwise: the outward normal (dy, −dx) of each edge.
        let normal = |e: &[usize; 3]| {
            let (a, c) = (x[e[0]], x[e[2]]);
            [c[1] - a[1], -(c[0] - a[0])]
        };
        assert!(b.bottom.edges.iter().all(|e| normal(e)[1] < 0.0));
        assert!(b.right.edges.iter().all(|e| normal(e)[0] > 0.0));
        assert!(b.top.edges.iter().all(|e| normal(e)[1] > 0.0));
        assert!(b.left.edges.iter().all(|e| normal(e)[0] < 0.0));
        m.check().unwrap();
        assert!((m.area_of(m.coordinates()) - 2.0).abs() < 1e-14);
        // Gauss point 0 of element 0 is the (−,−) point.
        let g = m.gauss_points();
        let a = 1.0 / 3f64.sqrt();
        assert!((g[0][0] - (1.0 - a) / 3.0).abs() < 1e-14);
        assert!((g[0][1] - (1.0 - a) / 4.0).abs() < 1e-14);
    }

    #[test]
    fn inverted_element_is_named() {
        let mut m = Mesh::rectangle(1.0, 1.0, 2, 2).unwrap();
        // Corner 2 of element 0 (the centre node) pushed behind its corner 0.
        let centre = m.elements()[0][2];
        m.set_node(centre, [-0.5, -0.5]).unwrap();
        match m.check() {
            Err(MeshError::BadElement { element, kind, .. }) => {
                assert_eq!(element, 0);
                assert_eq!(kind, "inverted");
            }
            other => panic!("expected BadElement, got {other:?}"),
        }
    }
}
