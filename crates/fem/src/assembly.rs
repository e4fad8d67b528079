//! Sparse assembly of the tangent stiffness and the force vectors.
//!
//! Full-gradient B operator (4 × 16 per Q8 element at a Gauss point): with
//! the flattened index a = 2i + j of Gᵢⱼ = ∂Δuᵢ/∂xⱼ and the element dof
//! 2n + i (node n, component i), B\[(2i+j), (2n+i)\] = ∂Nₙ/∂xⱼ. Then
//!
//! - G = B Δuₑ,
//! - internal force f_int = Σ_g Bᵀ σ w |J|, i.e. f_int\[2n+i\] += σᵢⱼ ∂Nₙ/∂xⱼ w|J|,
//! - material stiffness K = Σ_g Bᵀ D B w |J|,
//!   K\[(2n+i),(2m+k)\] += ∂Nₙ/∂xⱼ D\[(2i+j),(2k+l)\] ∂Nₘ/∂xₗ w|J|,
//!
//! all over the last converged configuration (updated Lagrangian;
//! `docs/model.md`, "Residual and tangent").
//!
//! Follower pressure p on a boundary edge, integrated on the current edge
//! x = xₙ + Δu with the outward normal n ds = (y′, −x′) ds (edges run
//! counter-clockwise): f_ext\[(a, x)\] = −p ∫ Nₐ y′ ds,
//! f_ext\[(a, y)\] = +p ∫ Nₐ x′ ds (two-point Gauss: the integrand is cubic,
//! so the rule is exact). Its load stiffness ∂f_ext/∂u is unsymmetric:
//! ∂f_ext(a,x)/∂u(b,y) = −p ∫ Nₐ N′_b, ∂f_ext(a,y)/∂u(b,x) = +p ∫ Nₐ N′_b;
//! the tangent is K_t = K − ∂f_ext/∂u.

use faer::sparse::{SymbolicSparseColMat, SymbolicSparseColMatRef};
use nalgebra::Matrix2;

use crate::element::q8;
use crate::error::MeshError;
use crate::material::{MaterialResponse, flat};
use crate::mesh::{Mesh, element_det_ok};
use crate::quadrature::{GAUSS_1D_2, QuadratureRule};

/// Element dofs: 8 nodes × 2 components.
pub const ELEMENT_DOFS: usize = 2 * q8::NODES;

/// The compressed-column pattern of the global matrix (all dofs, Dirichlet
/// rows kept and replaced by identity rows, so the pattern never changes),
/// and the scatter map of every element matrix into it.
#[derive(Clone, Debug)]
pub struct SparsePattern {
    symbolic: SymbolicSparseColMat<usize>,
    diag: Vec<usize>,
    element_map: Vec<usize>,
}

impl SparsePattern {
    /// Builds the pattern of the mesh: dofs coupled when their nodes share
    /// an element.
    pub fn new(mesh: &Mesh) -> Self {
        let nn = mesh.n_nodes();
        let n = mesh.n_dofs();
        let mut adj: Vec<Vec<usize>> = vec![Vec::new(); nn];
        for el in mesh.elements() {
            for &a in el {
                adj[a].extend_from_slice(el);
            }
        }
        for a in &mut adj {
            a.sort_unstable();
            a.dedup();
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for a in adj.iter() {
            for _comp in 0..2 {
                for &m in a {
                    row_idx.push(2 * m);
                    row_idx.push(2 * m + 1);
                }
                col_ptr.push(row_idx.len());
            }
        }
        let find = |row: usize, col: usize| -> usize {
            let (s, e) = (col_ptr[col], col_ptr[col + 1]);
            s + row_idx[s..e].binary_search(&row).expect("row in pattern")
        };
        let diag: Vec<usize> = (0..n).map(|i| find(i, i)).collect();
        let mut element_map = Vec::with_capacity(mesh.n_elements() * ELEMENT_DOFS * ELEMENT_DOFS);
        for el in mesh.elements() {
            let dofs = element_dofs(el);
            for &r in &dofs {
                for &c in &dofs {
                    element_map.push(find(r, c));
                }
            }
        }
        let symbolic = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        Self {
            symbolic,
            diag,
            element_map,
        }
    }

    /// Matrix order (number of dofs).
    pub fn n(&self) -> usize {
        self.symbolic.nrows()
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.symbolic.row_idx().len()
    }

    /// faer's symbolic view.
    pub fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        self.symbolic.as_ref()
    }

    /// Column pointers.
    pub fn col_ptr(&self) -> &[usize] {
        self.symbolic.col_ptr()
    }

    /// Row indices.
    pub fn row_idx(&self) -> &[usize] {
        self.symbolic.row_idx()
    }

    /// Position of the diagonal entry (i, i) in the value array.
    pub fn diag(&self, i: usize) -> usize {
        self.diag[i]
    }

    /// Position of (row, col), if stored.
    pub fn find(&self, row: usize, col: usize) -> Option<usize> {
        let cp = self.col_ptr();
        let (s, e) = (cp[col], cp[col + 1]);
        self.row_idx()[s..e].binary_search(&row).ok().map(|k| s + k)
    }

    /// y = A x for the values `values` of this pattern.
    pub fn mul(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        let (cp, ri) = (self.col_ptr(), self.row_idx());
        for c in 0..self.n() {
            let xc = x[c];
            for k in cp[c]..cp[c + 1] {
                y[ri[k]] += values[k] * xc;
            }
        }
    }
}

/// Global dofs of an element in local order 2a + i.
#[inline]
pub fn element_dofs(el: &[usize; q8::NODES]) -> [usize; ELEMENT_DOFS] {
    std::array::from_fn(|k| 2 * el[k / 2] + k % 2)
}

/// Shape-function gradients and weights w|J| at every Gauss point of a
/// configuration (the last converged one during a load step).
#[derive(Clone, Debug, Default)]
pub struct Geometry {
    /// ∂Nₙ/∂xⱼ per global Gauss point.
    pub dndx: Vec<[[f64; 2]; q8::NODES]>,
    /// w |J| per global Gauss point.
    pub weight: Vec<f64>,
}

impl Geometry {
    /// Computes the geometry of `mesh` at its current configuration;
    /// fails on a degenerate or inverted element, naming it.
    pub fn compute(mesh: &Mesh) -> Result<Self, MeshError> {
        let mut g = Self::default();
        g.update(mesh)?;
        Ok(g)
    }

    /// Recomputes in place (no allocation after the first call).
    pub fn update(&mut self, mesh: &Mesh) -> Result<(), MeshError> {
        let pts = mesh.rule().points();
        let ng = mesh.n_gauss_points();
        self.dndx.clear();
        self.weight.clear();
        self.dndx.reserve(ng);
        self.weight.reserve(ng);
        for e in 0..mesh.n_elements() {
            let x = mesh.element_coordinates(e, mesh.coordinates());
            let scale = q8::det_scale(&x);
            for (q, p) in pts.iter().enumerate() {
                let pg = q8::gradients(&x, p.xi);
                element_det_ok(pg.det_j, scale).map_err(|kind| MeshError::BadElement {
                    element: e,
                    local: q,
                    gauss_point: mesh.gauss_index(e, q),
                    det_j: pg.det_j,
                    kind,
                })?;
                self.dndx.push(pg.dndx);
                self.weight.push(p.weight * pg.det_j);
            }
        }
        Ok(())
    }
}

/// G = ∇Δu at every Gauss point (Gᵢⱼ = Σₙ Δuₙᵢ ∂Nₙ/∂xⱼ).
pub fn displacement_gradients(mesh: &Mesh, geom: &Geometry, du: &[f64], out: &mut [Matrix2<f64>]) {
    let nq = mesh.gauss_per_element();
    for (e, el) in mesh.elements().iter().enumerate() {
        for q in 0..nq {
            let g = e * nq + q;
            let dn = &geom.dndx[g];
            let mut m = Matrix2::zeros();
            for (a, &node) in el.iter().enumerate() {
                let (ux, uy) = (du[2 * node], du[2 * node + 1]);
                m[(0, 0)] += ux * dn[a][0];
                m[(0, 1)] += ux * dn[a][1];
                m[(1, 0)] += uy * dn[a][0];
                m[(1, 1)] += uy * dn[a][1];
            }
            out[g] = m;
        }
    }
}

/// Assembles the material stiffness K = Σ Bᵀ D B w|J| into `values`
/// (overwritten) and the internal force f_int = Σ Bᵀ σ w|J| into `f_int`
/// (overwritten, length n_dofs).
pub fn assemble_internal(
    mesh: &Mesh,
    geom: &Geometry,
    pattern: &SparsePattern,
    responses: &[MaterialResponse],
    values: &mut [f64],
    f_int: &mut [f64],
) {
    values.fill(0.0);
    f_int.fill(0.0);
    let nq = mesh.gauss_per_element();
    let mut ke = [[0.0; ELEMENT_DOFS]; ELEMENT_DOFS];
    for (e, el) in mesh.elements().iter().enumerate() {
        for row in ke.iter_mut() {
            row.fill(0.0);
        }
        let dofs = element_dofs(el);
        for q in 0..nq {
            let g = e * nq + q;
            let dn = &geom.dndx[g];
            let w = geom.weight[g];
            let sigma = &responses[g].stress;
            let d = &responses[g].tangent;
            // T[n][i][c] = Σⱼ ∂Nₙ/∂xⱼ D[(2i+j), c] w
            let mut t = [[[0.0; 4]; 2]; q8::NODES];
            for n in 0..q8::NODES {
                for i in 0..2 {
                    for c in 0..4 {
                        t[n][i][c] =
                            w * (dn[n][0] * d[(flat(i, 0), c)] + dn[n][1] * d[(flat(i, 1), c)]);
                    }
                    f_int[dofs[2 * n + i]] +=
                        w * (sigma[(i, 0)] * dn[n][0] + sigma[(i, 1)] * dn[n][1]);
                }
            }
            for n in 0..q8::NODES {
                for i in 0..2 {
                    let tr = &t[n][i];
                    let row = &mut ke[2 * n + i];
                    for m in 0..q8::NODES {
                        let (dx, dy) = (dn[m][0], dn[m][1]);
                        row[2 * m] += tr[flat(0, 0)] * dx + tr[flat(0, 1)] * dy;
                        row[2 * m + 1] += tr[flat(1, 0)] * dx + tr[flat(1, 1)] * dy;
                    }
                }
            }
        }
        let map = &pattern.element_map
            [e * ELEMENT_DOFS * ELEMENT_DOFS..(e + 1) * ELEMENT_DOFS * ELEMENT_DOFS];
        for r in 0..ELEMENT_DOFS {
            for c in 0..ELEMENT_DOFS {
                values[map[r * ELEMENT_DOFS + c]] += ke[r][c];
            }
        }
    }
}

/// Adds the follower-pressure force of `pressure` on the quadratic edge
/// `edge` (counter-clockwise), on the current edge `coords + du`, to
/// `f_ext`, and, if given, subtracts its load stiffness ∂f_ext/∂u from the
/// tangent values (K_t = K − ∂f_ext/∂u).
pub fn add_follower_pressure(
    edge: &[usize; 3],
    pressure: f64,
    coords: &[[f64; 2]],
    du: &[f64],
    f_ext: &mut [f64],
    tangent: Option<(&SparsePattern, &mut [f64])>,
) {
    let x: [[f64; 2]; 3] = std::array::from_fn(|a| {
        [
            coords[edge[a]][0] + du[2 * edge[a]],
            coords[edge[a]][1] + du[2 * edge[a] + 1],
        ]
    });
    // m[a][b] = Σ_q w Nₐ N′_b
    let mut m = [[0.0; 3]; 3];
    for &(s, w) in &GAUSS_1D_2 {
        let (n, dn) = q8::edge_shape(s);
        for a in 0..3 {
            for b in 0..3 {
                m[a][b] += w * n[a] * dn[b];
            }
        }
    }
    for a in 0..3 {
        let mut xp = 0.0;
        let mut yp = 0.0;
        for b in 0..3 {
            xp += m[a][b] * x[b][0];
            yp += m[a][b] * x[b][1];
        }
        f_ext[2 * edge[a]] -= pressure * yp;
        f_ext[2 * edge[a] + 1] += pressure * xp;
    }
    if let Some((pattern, values)) = tangent {
        for a in 0..3 {
            for b in 0..3 {
                let v = pressure * m[a][b];
                // −∂f(a,x)/∂u(b,y) = +p m ; −∂f(a,y)/∂u(b,x) = −p m
                if let Some(k) = pattern.find(2 * edge[a], 2 * edge[b] + 1) {
                    values[k] += v;
                }
                if let Some(k) = pattern.find(2 * edge[a] + 1, 2 * edge[b]) {
                    values[k] -= v;
                }
            }
        }
    }
}

/// Consistent nodal forces of a body force b(x) per unit area over the
/// current configuration, ∫ Nₐ b dA (3×3 Gauss).
pub fn body_force(mesh: &Mesh, b: impl Fn([f64; 2]) -> [f64; 2]) -> Vec<f64> {
    let mut f = vec![0.0; mesh.n_dofs()];
    let pts = QuadratureRule::Full3x3.points();
    for (e, el) in mesh.elements().iter().enumerate() {
        let x = mesh.element_coordinates(e, mesh.coordinates());
        for p in &pts {
            let n = q8::shape(p.xi);
            let det = q8::gradients(&x, p.xi).det_j;
            let mut y = [0.0; 2];
            for (na, xa) in n.iter().zip(x.iter()) {
                y[0] += na * xa[0];
                y[1] += na * xa[1];
            }
            let bv = b(y);
            for (a, &node) in el.iter().enumerate() {
                f[2 * node] += n[a] * bv[0] * p.weight * det;
                f[2 * node + 1] += n[a] * bv[1] * p.weight * det;
            }
        }
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The follower-pressure load stiffness against central differences of
    /// f_ext. f_ext is quadratic in u, so central
    /// differences are exact up to round-off: tolerance 1e-8·p.
    #[test]
    fn follower_pressure_stiffness_matches_finite_differences() {
        let mesh = Mesh::rectangle(1.0, 1.0, 1, 1).unwrap();
        let pattern = SparsePattern::new(&mesh);
        let edge = mesh.boundary().right.edges[0];
        let n = mesh.n_dofs();
        let du: Vec<f64> = (0..n).map(|i| 0.01 * ((i * 7 % 5) as f64 - 2.0)).collect();
        let p = 3.0;
        let mut values = vec![0.0; pattern.nnz()];
        let mut f = vec![0.0; n];
        add_follower_pressure(
            &edge,
            p,
            mesh.coordinates(),
            &du,
            &mut f,
            Some((&pattern, &mut values)),
        );
        let h = 1e-6;
        for j in 0..n {
            let (mut up, mut um) = (du.clone(), du.clone());
            up[j] += h;
            um[j] -= h;
            let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
            add_follower_pressure(&edge, p, mesh.coordinates(), &up, &mut fp, None);
            add_follower_pressure(&edge, p, mesh.coordinates(), &um, &mut fm, None);
            for i in 0..n {
                let dfd = (fp[i] - fm[i]) / (2.0 * h);
                // values hold −∂f_ext/∂u.
                let k = pattern.find(i, j).map_or(0.0, |k| values[k]);
                assert!((dfd + k).abs() < 1e-8 * p, "({i},{j}): fd {dfd}, -K {}", -k);
            }
        }
        // The resultant of a uniform pressure on the straight right edge
        // of length 1 is −p in x.
        let mut f0 = vec![0.0; n];
        add_follower_pressure(&edge, p, mesh.coordinates(), &vec![0.0; n], &mut f0, None);
        let fx: f64 = f0.iter().step_by(2).sum();
        assert!((fx + p).abs() < 1e-14, "{fx}");
    }
}
