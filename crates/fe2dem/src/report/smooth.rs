//! Smoothed contour maps: nodal values from the Gauss-point values,
//! interpolated over each element (`docs/cases.md`, "Outputs").
//!
//! The mesh comes from the Gauss-point file itself: its `element` column
//! groups the rows by element, and the sub-cell corners (`c0x … c3y`, each
//! sub-cell's corners counter-clockwise from its (−ξ, −η) corner) tile
//! every element as an m × m grid (m = 2 for the 2 × 2 rule, 3 for 3 × 3).
//! Which sub-cell is where in that grid follows from the corners the
//! sub-cells share, not from the row order. The grid's (m+1) × (m+1)
//! corner points lie on the element's Q8 map at the reference cuts
//! (−1, the midpoints between consecutive Gauss abscissae, 1); the
//! element's four corners are its corner nodes, which neighbouring elements
//! share (matched by position).
//!
//! - Nodal values: each element's m × m Gauss values are fitted by a
//!   bilinear function of (ξ, η) (least squares, separable: for the 2 × 2
//!   rule the fit passes through the four values, i.e. the inverse of
//!   evaluating the bilinear interpolant at ξ, η = ±1/√3) and extrapolated
//!   to its four corners; a node's value is the mean of the extrapolations
//!   of the elements sharing it (one at a specimen corner, two on an edge,
//!   four inside). A field bilinear in (ξ, η) is reproduced exactly.
//! - Mid-side nodes take the average of their two corner nodes, so the
//!   field over an element is the bilinear interpolant of its four nodal
//!   values (continuous across elements).
//! - Rendering: each element is split into k × k sub-quads; a sub-quad's
//!   value is the interpolated field at its centre, its corners are mapped
//!   onto the deformed element by the Lagrange interpolant of the corner
//!   grid, which reproduces the Q8 map exactly.
//!
//! An element with a non-finite Gauss value gives no nodal contribution
//! and is drawn without a value (grey).

use super::reader::GaussField;
use anyhow::bail;
use std::collections::{BTreeMap, HashMap};

/// Sub-quads per element side in the smoothed maps.
pub const SUBDIVISIONS: usize = 6;

/// One element of a [`NodalMesh`].
#[derive(Debug, Clone)]
struct Element {
    /// Its number (the `element` column).
    number: u64,
    /// The field's rows of its Gauss points, local order (ξ fastest).
    rows: Vec<usize>,
    /// The (m+1) × (m+1) sub-cell corners (deformed), ξ fastest.
    grid: Vec<[f64; 2]>,
    /// Its corner nodes at (−1, −1), (1, −1), (1, 1), (−1, 1).
    nodes: [usize; 4],
}

/// The elements and corner nodes of a Gauss-point field.
#[derive(Debug, Clone)]
pub struct NodalMesh {
    /// Gauss points per element side.
    m: usize,
    /// The rule's abscissae, ascending.
    abscissae: Vec<f64>,
    /// The reference cuts of the sub-cells, ascending (m + 1 of them).
    cuts: Vec<f64>,
    elements: Vec<Element>,
    /// Corner-node positions (deformed).
    nodes: Vec<[f64; 2]>,
}

fn close(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol
}

/// Lagrange basis on `nodes` at `x`.
fn lagrange(nodes: &[f64], x: f64) -> Vec<f64> {
    (0..nodes.len())
        .map(|i| {
            nodes
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, xj)| (x - xj) / (nodes[i] - xj))
                .product()
        })
        .collect()
}

/// Place the m² sub-cells of one element in their grid: `out[b·m + a]` is
/// the index (into `cells`) of the sub-cell in column a, row b.
fn grid_order(cells: &[[[f64; 2]; 4]], m: usize, tol: f64) -> Option<Vec<usize>> {
    let n = cells.len();
    let right = |y: usize| {
        (0..n).find(|&x| {
            x != y && close(cells[x][0], cells[y][1], tol) && close(cells[x][3], cells[y][2], tol)
        })
    };
    let up = |y: usize| {
        (0..n).find(|&x| {
            x != y && close(cells[x][0], cells[y][3], tol) && close(cells[x][1], cells[y][2], tol)
        })
    };
    let rights: Vec<Option<usize>> = (0..n).map(right).collect();
    let ups: Vec<Option<usize>> = (0..n).map(up).collect();
    let mut origin = (0..n).filter(|&c| !rights.contains(&Some(c)) && !ups.contains(&Some(c)));
    let first = origin.next()?;
    if origin.next().is_some() {
        return None;
    }
    let mut out = Vec::with_capacity(n);
    let mut row_start = Some(first);
    for _ in 0..m {
        let mut c = row_start?;
        row_start = ups[c];
        for a in 0..m {
            out.push(c);
            if a + 1 < m {
                c = rights[c]?;
            }
        }
    }
    let mut seen = out.clone();
    seen.sort_unstable();
    seen.dedup();
    (seen.len() == n).then_some(out)
}

impl NodalMesh {
    /// The elements and nodes of `f` (see the module documentation).
    pub fn of(f: &GaussField) -> anyhow::Result<NodalMesh> {
        let path = f.table.path.display();
        let Some(el) = f.table.col("element") else {
            bail!("{path}: no column `element`");
        };
        let mut by_element: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
        for (r, e) in el.iter().enumerate() {
            if !(e.is_finite() && *e >= 0.0 && e.fract() == 0.0) {
                bail!(
                    "{path}: row {}: element `{e}` is not an element number",
                    r + 1
                );
            }
            by_element.entry(*e as u64).or_default().push(r);
        }
        let Some(count) = by_element.values().next().map(Vec::len) else {
            bail!("{path}: no Gauss points");
        };
        let rule = match count {
            4 => fem::QuadratureRule::Reduced2x2,
            9 => fem::QuadratureRule::Full3x3,
            _ => bail!("{path}: {count} Gauss points per element (the rules have 4 or 9)"),
        };
        let mut abscissae: Vec<f64> = rule.one_dimensional().iter().map(|p| p.0).collect();
        abscissae.sort_by(f64::total_cmp);
        let m = abscissae.len();
        let mut cuts = vec![-1.0];
        cuts.extend(abscissae.windows(2).map(|w| 0.5 * (w[0] + w[1])));
        cuts.push(1.0);
        let mut elements = Vec::with_capacity(by_element.len());
        for (&number, rows) in &by_element {
            if rows.len() != count {
                bail!(
                    "{path}: element {number} has {} Gauss points, element {} has {count}",
                    rows.len(),
                    by_element.keys().next().unwrap_or(&0)
                );
            }
            let cells: Vec<[[f64; 2]; 4]> = rows.iter().map(|&r| f.cells[r]).collect();
            if cells.iter().flatten().flatten().any(|v| !v.is_finite()) {
                bail!("{path}: element {number}: a sub-cell corner is not a number");
            }
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for c in cells.iter().flatten() {
                for k in 0..2 {
                    lo[k] = lo[k].min(c[k]);
                    hi[k] = hi[k].max(c[k]);
                }
            }
            let tol = 1e-6 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
            let Some(order) = grid_order(&cells, m, tol) else {
                bail!("{path}: element {number}: its sub-cells do not tile it as a {m} × {m} grid");
            };
            let mut grid = vec![[f64::NAN; 2]; (m + 1) * (m + 1)];
            for b in 0..m {
                for a in 0..m {
                    let c = &cells[order[b * m + a]];
                    for (k, (da, db)) in [(0, 0), (1, 0), (1, 1), (0, 1)].into_iter().enumerate() {
                        grid[(b + db) * (m + 1) + a + da] = c[k];
                    }
                }
            }
            elements.push(Element {
                number,
                rows: order.iter().map(|&i| rows[i]).collect(),
                grid,
                nodes: [0; 4],
            });
        }
        // Corner nodes, matched by position (within 1e-6 of the smallest
        // element's size), numbered in order of first appearance.
        let size = elements
            .iter()
            .map(|e| {
                let (a, b) = (e.grid[0], e.grid[(m + 1) * (m + 1) - 1]);
                (a[0] - b[0]).abs().max((a[1] - b[1]).abs())
            })
            .fold(f64::INFINITY, f64::min);
        let tol = 1e-6 * size.max(1e-300);
        let key = |x: [f64; 2]| ((x[0] / tol).floor() as i64, (x[1] / tol).floor() as i64);
        let mut buckets: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        let mut nodes: Vec<[f64; 2]> = Vec::new();
        for e in &mut elements {
            let corners = [0, m, (m + 1) * (m + 1) - 1, m * (m + 1)].map(|i| e.grid[i]);
            for (k, x) in corners.into_iter().enumerate() {
                let (i, j) = key(x);
                let found = (-1..=1)
                    .flat_map(|di| (-1..=1).map(move |dj| (i + di, j + dj)))
                    .filter_map(|b| buckets.get(&b))
                    .flatten()
                    .copied()
                    .find(|&n| close(nodes[n], x, tol));
                e.nodes[k] = found.unwrap_or_else(|| {
                    nodes.push(x);
                    buckets.entry((i, j)).or_default().push(nodes.len() - 1);
                    nodes.len() - 1
                });
            }
        }
        Ok(NodalMesh {
            m,
            abscissae,
            cuts,
            elements,
            nodes,
        })
    }

    /// Number of elements.
    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }

    /// Number of corner nodes.
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Position (deformed) of corner node `n`.
    pub fn node_position(&self, n: usize) -> [f64; 2] {
        self.nodes[n]
    }

    /// The element numbers (the `element` column), ascending.
    pub fn element_numbers(&self) -> Vec<u64> {
        self.elements.iter().map(|e| e.number).collect()
    }

    /// The corner nodes of element `e` (index, not number) at (−1, −1),
    /// (1, −1), (1, 1), (−1, 1).
    pub fn element_nodes(&self, e: usize) -> [usize; 4] {
        self.elements[e].nodes
    }

    /// The number of elements sharing each node.
    pub fn sharing(&self) -> Vec<usize> {
        let mut c = vec![0; self.nodes.len()];
        for e in &self.elements {
            for n in e.nodes {
                c[n] += 1;
            }
        }
        c
    }

    /// Each element's bilinear fit of its Gauss values (`values`, one per
    /// row of the field) at its corners, in the order of
    /// [`element_nodes`](Self::element_nodes); NaN for an element with a
    /// non-finite value.
    pub fn corner_extrapolation(&self, values: &[f64]) -> Vec<[f64; 4]> {
        let m = self.m;
        let s2: f64 = self.abscissae.iter().map(|p| p * p).sum();
        // The 1D least-squares line through (p_a, v_a), at ξ = ∓1.
        let w = |s: f64| -> Vec<f64> {
            self.abscissae
                .iter()
                .map(|p| 1.0 / m as f64 + s * p / s2)
                .collect()
        };
        let (wm, wp) = (w(-1.0), w(1.0));
        self.elements
            .iter()
            .map(|e| {
                let v: Vec<f64> = e.rows.iter().map(|&r| values[r]).collect();
                if v.iter().any(|x| !x.is_finite()) {
                    return [f64::NAN; 4];
                }
                [(&wm, &wm), (&wp, &wm), (&wp, &wp), (&wm, &wp)].map(|(wa, wb)| {
                    let mut s = 0.0;
                    for b in 0..m {
                        for a in 0..m {
                            s += wa[a] * wb[b] * v[b * m + a];
                        }
                    }
                    s
                })
            })
            .collect()
    }

    /// Nodal values: the mean over the elements sharing each node of their
    /// [`corner_extrapolation`](Self::corner_extrapolation) (elements
    /// without a value left out; NaN where none has one).
    pub fn nodal_values(&self, values: &[f64]) -> Vec<f64> {
        let mut sum = vec![0.0; self.nodes.len()];
        let mut count = vec![0usize; self.nodes.len()];
        for (e, c) in self.elements.iter().zip(self.corner_extrapolation(values)) {
            for (n, v) in e.nodes.iter().zip(c) {
                if v.is_finite() {
                    sum[*n] += v;
                    count[*n] += 1;
                }
            }
        }
        sum.iter()
            .zip(&count)
            .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
            .collect()
    }

    /// The deformed position of reference point `xi` of element `e`.
    pub fn map_point(&self, e: usize, xi: [f64; 2]) -> [f64; 2] {
        let (la, lb) = (lagrange(&self.cuts, xi[0]), lagrange(&self.cuts, xi[1]));
        let grid = &self.elements[e].grid;
        let n = self.m + 1;
        let mut x = [0.0; 2];
        for (b, wb) in lb.iter().enumerate() {
            for (a, wa) in la.iter().enumerate() {
                let g = grid[b * n + a];
                x[0] += wa * wb * g[0];
                x[1] += wa * wb * g[1];
            }
        }
        x
    }

    /// The smoothed map of `values` (one per row of the field): k × k
    /// sub-quads per element (deformed, counter-clockwise) and the
    /// interpolated nodal field at each one's centre; NaN in an element
    /// with a non-finite Gauss value.
    pub fn smooth_cells(&self, values: &[f64], k: usize) -> (Vec<[[f64; 2]; 4]>, Vec<f64>) {
        let k = k.max(1);
        let nodal = self.nodal_values(values);
        let ext = self.corner_extrapolation(values);
        let t = |i: usize| -1.0 + 2.0 * i as f64 / k as f64;
        let mut polys = Vec::with_capacity(self.elements.len() * k * k);
        let mut vals = Vec::with_capacity(self.elements.len() * k * k);
        for (ei, e) in self.elements.iter().enumerate() {
            let nv = e.nodes.map(|n| nodal[n]);
            let has_value = ext[ei][0].is_finite();
            for j in 0..k {
                for i in 0..k {
                    let (x0, x1, y0, y1) = (t(i), t(i + 1), t(j), t(j + 1));
                    polys.push(
                        [[x0, y0], [x1, y0], [x1, y1], [x0, y1]].map(|c| self.map_point(ei, c)),
                    );
                    let (xi, eta) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
                    vals.push(if has_value {
                        bilinear(nv, [xi, eta])
                    } else {
                        f64::NAN
                    });
                }
            }
        }
        (polys, vals)
    }
}

/// The bilinear interpolant of corner values (−1, −1), (1, −1), (1, 1),
/// (−1, 1) at `xi`.
fn bilinear(v: [f64; 4], xi: [f64; 2]) -> f64 {
    let [x, y] = xi;
    0.25 * ((1.0 - x) * (1.0 - y) * v[0]
        + (1.0 + x) * (1.0 - y) * v[1]
        + (1.0 + x) * (1.0 + y) * v[2]
        + (1.0 - x) * (1.0 + y) * v[3])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::csv::{Table, push_num};
    use crate::output::vtk::gauss_subcells;
    use fem::{Mesh, QuadratureRule};
    use std::path::Path;

    /// The Gauss field of `mesh` (its current configuration) as `fe2dem run`
    /// writes it (rows in the global Gauss order, or reversed), with one
    /// column `v` = `field(x, y)`.
    fn field_of(mesh: &Mesh, field: impl Fn(f64, f64) -> f64, reversed: bool) -> GaussField {
        let xs = mesh.gauss_points();
        let cells = gauss_subcells(mesh);
        let ge = mesh.gauss_per_element();
        let mut s = String::from("g,element,x,y,c0x,c0y,c1x,c1y,c2x,c2y,c3x,c3y,v\n");
        let mut order: Vec<usize> = (0..xs.len()).collect();
        if reversed {
            order.reverse();
        }
        for g in order {
            s.push_str(&format!("{g},{}", g / ge));
            for c in xs[g]
                .iter()
                .chain(cells[g].iter().flatten())
                .chain([field(xs[g][0], xs[g][1])].iter())
            {
                s.push(',');
                push_num(&mut s, *c);
            }
            s.push('\n');
        }
        let table = Table::parse(&s, Path::new("step_0001.csv")).unwrap();
        let x = table.req("x").unwrap();
        let y = table.req("y").unwrap();
        let corner: Vec<(Vec<f64>, Vec<f64>)> = (0..4)
            .map(|k| {
                (
                    table.req(&format!("c{k}x")).unwrap(),
                    table.req(&format!("c{k}y")).unwrap(),
                )
            })
            .collect();
        GaussField {
            step: 1,
            points: x.iter().zip(&y).map(|(a, b)| [*a, *b]).collect(),
            cells: (0..table.rows.len())
                .map(|r| std::array::from_fn(|k| [corner[k].0[r], corner[k].1[r]]))
                .collect(),
            g: table.req("g").unwrap().iter().map(|v| *v as u32).collect(),
            table,
        }
    }

    fn bilinear_xy(x: f64, y: f64) -> f64 {
        3.0 + 40.0 * x - 25.0 * y + 900.0 * x * y
    }

    /// The node at position `p`.
    fn node_at(nm: &NodalMesh, p: [f64; 2]) -> usize {
        (0..nm.n_nodes())
            .find(|&n| close(nm.node_position(n), p, 1e-12))
            .unwrap_or_else(|| panic!("no node at {p:?}"))
    }

    /// A field bilinear in x, y on a regular mesh, sampled at the Gauss
    /// points: every nodal value is the field at the node (specimen
    /// corners, edge nodes, interior nodes), for both rules and either row
    /// order.
    #[test]
    fn bilinear_field_gives_exact_nodal_values() {
        for rule in [QuadratureRule::Reduced2x2, QuadratureRule::Full3x3] {
            for reversed in [false, true] {
                let (lx, ly, nx, ny) = (0.05, 0.04, 4, 3);
                let mesh = Mesh::rectangle(lx, ly, nx, ny).unwrap().with_rule(rule);
                let f = field_of(&mesh, bilinear_xy, reversed);
                let nm = NodalMesh::of(&f).unwrap();
                assert_eq!(nm.n_elements(), nx * ny);
                assert_eq!(nm.n_nodes(), (nx + 1) * (ny + 1));
                let v = f.values("v").unwrap();
                let nodal = nm.nodal_values(&v);
                let share = nm.sharing();
                for (n, val) in nodal.iter().enumerate() {
                    let [x, y] = nm.node_position(n);
                    let exact = bilinear_xy(x, y);
                    assert!(
                        (val - exact).abs() <= 1e-12 * exact.abs().max(1.0),
                        "{rule:?}: node {n} at ({x}, {y}) shared by {}: {val} vs {exact}",
                        share[n]
                    );
                }
                // Shared by 1 (corners), 2 (edges), 4 (inside).
                let count = |k| share.iter().filter(|&&s| s == k).count();
                assert_eq!(count(1), 4);
                assert_eq!(count(2), 2 * (nx - 1) + 2 * (ny - 1));
                assert_eq!(count(4), (nx - 1) * (ny - 1));
                assert_eq!(share[node_at(&nm, [0.0, 0.0])], 1);
                assert_eq!(share[node_at(&nm, [lx, ly])], 1);
                assert_eq!(share[node_at(&nm, [lx / nx as f64, 0.0])], 2);
                assert_eq!(share[node_at(&nm, [lx, ly / ny as f64])], 2);
                assert_eq!(share[node_at(&nm, [lx / nx as f64, ly / ny as f64])], 4);
                // The smoothed map is the field itself (bilinear in each
                // element) at every sub-quad centre.
                let (polys, vals) = nm.smooth_cells(&v, SUBDIVISIONS);
                assert_eq!(polys.len(), nx * ny * SUBDIVISIONS * SUBDIVISIONS);
                for (p, val) in polys.iter().zip(&vals) {
                    let c = [
                        0.25 * p.iter().map(|q| q[0]).sum::<f64>(),
                        0.25 * p.iter().map(|q| q[1]).sum::<f64>(),
                    ];
                    let exact = bilinear_xy(c[0], c[1]);
                    assert!((val - exact).abs() <= 1e-12 * exact.abs().max(1.0));
                }
            }
        }
    }

    /// A constant field gives a constant smoothed map, also on a distorted
    /// mesh.
    #[test]
    fn constant_field_gives_constant_map() {
        let mut mesh = Mesh::rectangle(1.0, 1.0, 3, 3).unwrap();
        let inner = mesh
            .reference_coordinates()
            .iter()
            .position(|x| close(*x, [1.0 / 3.0, 1.0 / 3.0], 1e-12))
            .unwrap();
        mesh.set_node(inner, [0.36, 0.31]).unwrap();
        mesh.check().unwrap();
        let f = field_of(&mesh, |_, _| 7.25, false);
        let nm = NodalMesh::of(&f).unwrap();
        let v = f.values("v").unwrap();
        for x in nm.nodal_values(&v) {
            assert!((x - 7.25).abs() <= 1e-12 * 7.25, "{x}");
        }
        let (_, vals) = nm.smooth_cells(&v, SUBDIVISIONS);
        for x in vals {
            assert!((x - 7.25).abs() <= 1e-12 * 7.25, "{x}");
        }
    }

    /// Specimen corner, edge and interior nodes average the elements that
    /// share them: a value per element gives the element's value at a
    /// specimen corner, the mean of two on an edge, of four inside.
    #[test]
    fn boundary_and_corner_nodes_average_their_elements() {
        let (nx, ny) = (3, 2);
        let mesh = Mesh::rectangle(3.0, 2.0, nx, ny).unwrap();
        let value = |x: f64, y: f64| {
            let (ex, ey) = (x.floor(), y.floor());
            1.0 + ex + 10.0 * ey
        };
        let f = field_of(&mesh, value, true);
        let nm = NodalMesh::of(&f).unwrap();
        let nodal = nm.nodal_values(&f.values("v").unwrap());
        let at = |x: f64, y: f64| nodal[node_at(&nm, [x, y])];
        assert!((at(0.0, 0.0) - 1.0).abs() < 1e-12);
        assert!((at(3.0, 2.0) - 13.0).abs() < 1e-12);
        assert!((at(0.0, 2.0) - 11.0).abs() < 1e-12);
        assert!((at(1.0, 0.0) - 1.5).abs() < 1e-12);
        assert!((at(3.0, 1.0) - 8.0).abs() < 1e-12);
        assert!((at(1.0, 1.0) - (1.0 + 2.0 + 11.0 + 12.0) / 4.0).abs() < 1e-12);
        assert_eq!(nm.element_numbers(), (0..6).collect::<Vec<u64>>());
    }

    /// The sub-quads follow the deformed Q8 map (a distorted mesh), cover
    /// the specimen, and an element with a NaN value is drawn without one
    /// and leaves its neighbours' nodes alone.
    #[test]
    fn geometry_follows_the_q8_map_and_nan_elements() {
        let mut mesh = Mesh::rectangle(1.0, 1.0, 2, 2).unwrap();
        // Move an inner mid-side node (curved element edges) and the
        // centre node.
        let e0 = mesh.elements()[0];
        mesh.set_node(e0[5], [0.53, 0.25]).unwrap();
        mesh.set_node(e0[2], [0.55, 0.45]).unwrap();
        mesh.check().unwrap();
        let f = field_of(&mesh, |x, y| x + y, false);
        let nm = NodalMesh::of(&f).unwrap();
        assert_eq!(nm.n_nodes(), 9);
        let coords = mesh.coordinates();
        for e in 0..mesh.n_elements() {
            let nodes = mesh.elements()[e];
            for xi in [[0.3, -0.7], [-1.0, 0.2], [0.9, 1.0], [0.0, 0.0]] {
                let n = fem::element::q8::shape(xi);
                let mut want = [0.0; 2];
                for a in 0..8 {
                    want[0] += n[a] * coords[nodes[a]][0];
                    want[1] += n[a] * coords[nodes[a]][1];
                }
                let got = nm.map_point(e, xi);
                assert!(close(got, want, 1e-14), "{e} {xi:?}: {got:?} vs {want:?}");
            }
        }
        let mut v = f.values("v").unwrap();
        let (polys, _) = nm.smooth_cells(&v, 5);
        let area: f64 = polys
            .iter()
            .map(|c| {
                0.5 * (0..4)
                    .map(|k| c[k][0] * c[(k + 1) % 4][1] - c[(k + 1) % 4][0] * c[k][1])
                    .sum::<f64>()
            })
            .sum();
        // Neighbours share the chords of their curved edges: the sub-quads
        // tile the unit square.
        assert!((area - 1.0).abs() < 1e-12, "{area}");
        let before = nm.nodal_values(&v);
        let row = f.row_of(0).unwrap();
        v[row] = f64::NAN;
        let after = nm.nodal_values(&v);
        let (_, vals) = nm.smooth_cells(&v, 5);
        assert!(vals[..25].iter().all(|x| x.is_nan()));
        assert!(vals[25..].iter().all(|x| x.is_finite()));
        // The specimen corner of element 0 has no value left; the others
        // shared with element 0 lose its contribution.
        let n0 = nm.element_nodes(0)[0];
        assert!(after[n0].is_nan());
        let n3 = nm.element_nodes(3)[2];
        assert_eq!(after[n3], before[n3]);
    }

    /// report.md's Methods name the subdivision used.
    #[test]
    fn methods_state_the_subdivision() {
        let k = SUBDIVISIONS;
        assert!(crate::report::markdown::METHODS.contains(&format!("{k} × {k} sub-quads")));
    }

    #[test]
    fn malformed_fields_are_named() {
        let mesh = Mesh::rectangle(1.0, 1.0, 2, 1).unwrap();
        let mut f = field_of(&mesh, |x, _| x, false);
        f.cells[2] = [[0.0; 2]; 4];
        let e = NodalMesh::of(&f).unwrap_err().to_string();
        assert!(e.contains("step_0001.csv: element 0"), "{e}");
        let f = field_of(&mesh, |x, _| x, false);
        let mut t = f.clone();
        t.table.header[1] = "el".into();
        let e = NodalMesh::of(&t).unwrap_err().to_string();
        assert!(e.contains("no column `element`"), "{e}");
    }
}
