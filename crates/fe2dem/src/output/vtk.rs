//! ParaView output, hand-written: one `.vtu` (VTKFile version 1.0,
//! UnstructuredGrid, ascii data) per output step and a `.pvd` time series.
//!
//! Each Gauss point is drawn as the quadrilateral sub-cell of its element
//! that it represents: the element's reference square is split at the
//! midpoints between consecutive Gauss abscissae (at ξ, η = 0 for the 2×2
//! rule, i.e. the four quadrants), and the sub-cell corners are mapped with
//! the Q8 shape functions onto the deformed mesh. Gauss-point fields are
//! cell data; the nodal displacement, interpolated with the shape functions,
//! is point data.

use fem::Mesh;
use fem::element::q8;
use std::fmt::Write as _;
use std::path::Path;

/// Reference-square corners of the sub-cell of every local Gauss point of
/// the mesh's rule, in the rule's order (ξ fastest), counter-clockwise.
fn subcell_reference(mesh: &Mesh) -> Vec<[[f64; 2]; 4]> {
    let pts: Vec<f64> = mesh.rule().one_dimensional().iter().map(|p| p.0).collect();
    let m = pts.len();
    let mut cuts = vec![-1.0];
    for k in 0..m - 1 {
        cuts.push(0.5 * (pts[k] + pts[k + 1]));
    }
    cuts.push(1.0);
    let mut out = Vec::with_capacity(m * m);
    for b in 0..m {
        for a in 0..m {
            let (x0, x1, y0, y1) = (cuts[a], cuts[a + 1], cuts[b], cuts[b + 1]);
            out.push([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]);
        }
    }
    out
}

/// Map a reference point of element `e` with nodal values `vals`.
fn interp(mesh: &Mesh, e: usize, vals: &[[f64; 2]], xi: [f64; 2]) -> [f64; 2] {
    let n = q8::shape(xi);
    let nodes = &mesh.elements()[e];
    let mut x = [0.0; 2];
    for a in 0..q8::NODES {
        x[0] += n[a] * vals[nodes[a]][0];
        x[1] += n[a] * vals[nodes[a]][1];
    }
    x
}

/// Deformed corners of every Gauss point's sub-cell, in the global Gauss
/// order (the mesh's current configuration).
pub fn gauss_subcells(mesh: &Mesh) -> Vec<[[f64; 2]; 4]> {
    let refc = subcell_reference(mesh);
    let coords = mesh.coordinates();
    let mut out = Vec::with_capacity(mesh.n_gauss_points());
    for e in 0..mesh.n_elements() {
        for c in &refc {
            out.push([0, 1, 2, 3].map(|k| interp(mesh, e, coords, c[k])));
        }
    }
    out
}

/// A named scalar field with one value per Gauss point.
pub struct Field<'a> {
    /// ParaView name.
    pub name: &'a str,
    /// Values, global Gauss order.
    pub values: Vec<f64>,
}

fn num(out: &mut String, v: f64) {
    // Shortest round-trip form: the file is exact and deterministic.
    let v = if v.is_finite() { v } else { f64::NAN };
    let _ = write!(out, "{v:e} ");
}

/// Write one `.vtu` of Gauss-point fields on the deformed mesh, with the
/// nodal `displacement` (dof-indexed: u_x, u_y per node) as point data.
pub fn write_vtu(
    path: &Path,
    mesh: &Mesh,
    displacement: &[f64],
    fields: &[Field<'_>],
) -> std::io::Result<()> {
    let refc = subcell_reference(mesh);
    let coords = mesh.coordinates();
    let disp: Vec<[f64; 2]> = displacement.chunks(2).map(|c| [c[0], c[1]]).collect();
    let ng = mesh.n_gauss_points();
    let mut pts = String::new();
    let mut du = String::new();
    for e in 0..mesh.n_elements() {
        for c in &refc {
            for xi in c {
                let x = interp(mesh, e, coords, *xi);
                let u = interp(mesh, e, &disp, *xi);
                num(&mut pts, x[0]);
                num(&mut pts, x[1]);
                pts.push_str("0 ");
                num(&mut du, u[0]);
                num(&mut du, u[1]);
                du.push_str("0 ");
            }
            pts.push('\n');
            du.push('\n');
        }
    }
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n");
    s.push_str("<UnstructuredGrid>\n");
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">",
        4 * ng,
        ng
    );
    s.push_str(
        "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    s.push_str(&pts);
    s.push_str("</DataArray>\n</Points>\n");
    s.push_str("<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for g in 0..ng {
        let _ = writeln!(s, "{} {} {} {}", 4 * g, 4 * g + 1, 4 * g + 2, 4 * g + 3);
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for g in 0..ng {
        let _ = write!(s, "{} ", 4 * (g + 1));
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..ng {
        s.push_str("9 ");
    }
    s.push_str("\n</DataArray>\n</Cells>\n");
    s.push_str("<PointData Vectors=\"displacement\">\n");
    s.push_str("<DataArray type=\"Float64\" Name=\"displacement\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    s.push_str(&du);
    s.push_str("</DataArray>\n</PointData>\n<CellData>\n");
    for f in fields {
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" Name=\"{}\" format=\"ascii\">",
            f.name
        );
        for v in &f.values {
            num(&mut s, *v);
        }
        s.push_str("\n</DataArray>\n");
    }
    s.push_str("</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    std::fs::write(path, s)
}

/// Write the `.pvd` time series of `(time, relative file)` entries.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> std::io::Result<()> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n<Collection>\n",
    );
    for (t, f) in entries {
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>"
        );
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    std::fs::write(path, s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subcells_tile_the_specimen() {
        // The sub-cells of a 3×2 mesh cover the rectangle exactly: their
        // areas add up to lx·ly (shoelace formula).
        let mesh = Mesh::rectangle(0.05, 0.04, 3, 2).unwrap();
        let cells = gauss_subcells(&mesh);
        assert_eq!(cells.len(), mesh.n_gauss_points());
        let area: f64 = cells
            .iter()
            .map(|c| {
                0.5 * (0..4)
                    .map(|k| c[k][0] * c[(k + 1) % 4][1] - c[(k + 1) % 4][0] * c[k][1])
                    .sum::<f64>()
            })
            .sum();
        assert!((area - 0.05 * 0.04).abs() < 1e-15, "{area}");
        // Each Gauss point lies inside its own sub-cell.
        for (g, x) in mesh.gauss_points().iter().enumerate() {
            let c = &cells[g];
            assert!(
                c[0][0] < x[0] && x[0] < c[2][0] && c[0][1] < x[1] && x[1] < c[2][1],
                "gp {g}"
            );
        }
    }

    #[test]
    fn vtu_is_well_formed() {
        let mesh = Mesh::rectangle(1.0, 1.0, 2, 2).unwrap();
        let ng = mesh.n_gauss_points();
        let path = std::env::temp_dir().join(format!("fe2dem-vtu-{}.vtu", std::process::id()));
        let u = vec![0.0; mesh.n_dofs()];
        write_vtu(
            &path,
            &mesh,
            &u,
            &[Field {
                name: "p",
                values: vec![1.0; ng],
            }],
        )
        .unwrap();
        let s = std::fs::read_to_string(&path).unwrap();
        assert!(s.starts_with("<?xml version=\"1.0\"?>"));
        assert!(s.contains(&format!("NumberOfCells=\"{ng}\"")));
        assert_eq!(
            s.matches("<DataArray").count(),
            s.matches("</DataArray>").count()
        );
    }
}
