//! Boundary conditions and load steps.
//!
//! A [`LoadStep`] says what changes over one load step: prescribed
//! displacement increments (Dirichlet), follower pressures on boundary edges
//! (ramped linearly from their start to their end value), and optional dead
//! nodal forces. When the driver cuts a step into sub-steps [s₀, s₁] ⊂ [0, 1]
//! the Dirichlet increments are scaled by s₁ − s₀ and the pressures/forces
//! take their value at s₁.
//!
//! Biaxial test (`docs/model.md`, "Boundary conditions"; paper Fig. 4):
//! bottom u_y = 0 (smooth), bottom-centre
//! node also u_x = 0, top u_y prescribed (displacement control, downward in
//! compression), left and right edges under the confining pressure σ₃ as a
//! follower traction. Hydrostatic test under pressure control: the same
//! bottom support, pressure on the left, right and top edges (the bottom
//! reaction supplies it on the bottom edge), ramped. Hydrostatic test under
//! strain control: no pressure; bottom u_y = 0 and left u_x = 0 (smooth
//! supports), top u_y and right u_x prescribed, both axes shortened by the
//! same strain per step.

use serde::{Deserialize, Serialize};

use crate::assembly::SparsePattern;
use crate::error::{NewtonError, RigidMode};
use crate::mesh::Mesh;

/// A prescribed displacement increment of one dof over the step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dirichlet {
    /// Node.
    pub node: usize,
    /// 0 = x, 1 = y.
    pub component: usize,
    /// Displacement increment over the whole step (m).
    pub increment: f64,
}

/// A follower pressure on one quadratic boundary edge (positive =
/// compression, pushing against the outward normal).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EdgePressure {
    /// `[start, middle, end]`, counter-clockwise around the domain.
    pub edge: [usize; 3],
    /// Pressure at the start of the step (Pa).
    pub start: f64,
    /// Pressure at the end of the step (Pa).
    pub end: f64,
}

/// Dead nodal forces (dof-indexed), ramped from `start` to `end`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NodalForces {
    /// Total forces at the start of the step.
    pub start: Vec<f64>,
    /// Total forces at the end of the step.
    pub end: Vec<f64>,
}

/// Which kind of test a step belongs to; decides how the global response
/// is measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum LoadKind {
    /// Biaxial compression: σ₁ from the top reaction.
    Biaxial(Biaxial),
    /// Hydrostatic loading: σ₁ from the bottom reaction.
    Hydrostatic(Hydrostatic),
    /// Anything else (σ₁ from the top reaction, σ₃ = 0).
    Custom,
    /// Hydrostatic loading under strain control: σ₁ from the top reaction,
    /// σ₃ from the right reaction. (Last, so that the other variants keep
    /// their serialised indices.)
    HydrostaticStrain(HydrostaticStrain),
}

/// Biaxial compression step (`docs/model.md`, "Boundary conditions").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Biaxial {
    /// σ₃ on the left and right edges, > 0 compression (Pa).
    pub confining_pressure: f64,
    /// Shortening of the specimen in this step (m, > 0 moves the top down).
    pub top_displacement_per_step: f64,
}

impl Biaxial {
    /// The step that shortens the specimen by Δε₁ · ly (Δε₁ = 1e-3 is the
    /// original's 0.1 % per step).
    pub fn from_strain_increment(mesh: &Mesh, confining_pressure: f64, d_eps1: f64) -> Self {
        Self {
            confining_pressure,
            top_displacement_per_step: d_eps1 * mesh.ly(),
        }
    }
}

/// Hydrostatic step: the pressure on the left, right and top edges goes
/// from `pressure_start` to `pressure_end` (Pa, compression positive).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hydrostatic {
    /// Pressure at the start of the step.
    pub pressure_start: f64,
    /// Pressure at the end of the step.
    pub pressure_end: f64,
}

impl Hydrostatic {
    /// A linear ramp from `p0` to `p1` in `steps` equal steps.
    pub fn ramp(p0: f64, p1: f64, steps: usize) -> Vec<Hydrostatic> {
        let n = steps.max(1);
        (0..n)
            .map(|k| Hydrostatic {
                pressure_start: p0 + (p1 - p0) * k as f64 / n as f64,
                pressure_end: p0 + (p1 - p0) * (k + 1) as f64 / n as f64,
            })
            .collect()
    }
}

/// Hydrostatic step under strain control (`docs/model.md`, "Boundary
/// conditions"): the top edge moves down and the right edge moves left,
/// both smooth, while the bottom and left edges are smooth supports, so
/// the specimen shrinks along both axes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HydrostaticStrain {
    /// Downward displacement of the top edge in this step (m, > 0 shrinks).
    pub top_displacement_per_step: f64,
    /// Leftward displacement of the right edge in this step (m, > 0 shrinks).
    pub right_displacement_per_step: f64,
}

impl HydrostaticStrain {
    /// The step that shortens the height by Δε · ly and the width by
    /// Δε · lx (the same strain Δε of the initial lengths on both axes).
    pub fn from_strain_increment(mesh: &Mesh, d_eps: f64) -> Self {
        Self {
            top_displacement_per_step: d_eps * mesh.ly(),
            right_displacement_per_step: d_eps * mesh.lx(),
        }
    }
}

/// Everything that changes over one load step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoadStep {
    /// Prescribed increments (each dof at most once).
    pub dirichlet: Vec<Dirichlet>,
    /// Follower pressures.
    pub pressures: Vec<EdgePressure>,
    /// Dead nodal forces, if any.
    pub nodal_forces: Option<NodalForces>,
    /// What is measured.
    pub kind: LoadKind,
}

fn bottom_support(mesh: &Mesh) -> Vec<Dirichlet> {
    let b = mesh.boundary();
    let mut d: Vec<Dirichlet> = b
        .bottom
        .nodes
        .iter()
        .map(|&node| Dirichlet {
            node,
            component: 1,
            increment: 0.0,
        })
        .collect();
    d.push(Dirichlet {
        node: b.bottom_centre,
        component: 0,
        increment: 0.0,
    });
    d
}

impl LoadStep {
    /// The biaxial step (`docs/model.md`, "Boundary conditions") on `mesh`.
    pub fn biaxial(mesh: &Mesh, b: &Biaxial) -> Self {
        let bd = mesh.boundary();
        let mut dirichlet = bottom_support(mesh);
        dirichlet.extend(bd.top.nodes.iter().map(|&node| Dirichlet {
            node,
            component: 1,
            increment: -b.top_displacement_per_step,
        }));
        let p = b.confining_pressure;
        let pressures = bd
            .left
            .edges
            .iter()
            .chain(bd.right.edges.iter())
            .map(|&edge| EdgePressure {
                edge,
                start: p,
                end: p,
            })
            .collect();
        Self {
            dirichlet,
            pressures,
            nodal_forces: None,
            kind: LoadKind::Biaxial(*b),
        }
    }

    /// The hydrostatic step: pressure on left, right and top, bottom
    /// supported.
    pub fn hydrostatic(mesh: &Mesh, h: &Hydrostatic) -> Self {
        let bd = mesh.boundary();
        let pressures = bd
            .left
            .edges
            .iter()
            .chain(bd.right.edges.iter())
            .chain(bd.top.edges.iter())
            .map(|&edge| EdgePressure {
                edge,
                start: h.pressure_start,
                end: h.pressure_end,
            })
            .collect();
        Self {
            dirichlet: bottom_support(mesh),
            pressures,
            nodal_forces: None,
            kind: LoadKind::Hydrostatic(*h),
        }
    }

    /// The hydrostatic step under strain control: bottom u_y = 0 and left
    /// u_x = 0 (smooth supports, which hold both translations and the
    /// rotation), the top nodes' u_y and the right nodes' u_x prescribed;
    /// no pressure. Every dof is prescribed once: a corner node has its
    /// x from a vertical edge and its y from a horizontal one.
    pub fn hydrostatic_strain(mesh: &Mesh, h: &HydrostaticStrain) -> Self {
        let bd = mesh.boundary();
        let edge = |nodes: &[usize], component: usize, increment: f64| {
            nodes
                .iter()
                .map(|&node| Dirichlet {
                    node,
                    component,
                    increment,
                })
                .collect::<Vec<_>>()
        };
        let mut dirichlet = edge(&bd.bottom.nodes, 1, 0.0);
        dirichlet.extend(edge(&bd.left.nodes, 0, 0.0));
        dirichlet.extend(edge(&bd.top.nodes, 1, -h.top_displacement_per_step));
        dirichlet.extend(edge(&bd.right.nodes, 0, -h.right_displacement_per_step));
        Self {
            dirichlet,
            pressures: Vec::new(),
            nodal_forces: None,
            kind: LoadKind::HydrostaticStrain(*h),
        }
    }

    /// A step with only Dirichlet conditions.
    pub fn displacement(dirichlet: Vec<Dirichlet>) -> Self {
        Self {
            dirichlet,
            pressures: Vec::new(),
            nodal_forces: None,
            kind: LoadKind::Custom,
        }
    }

    /// Checks indices and finiteness against the mesh.
    pub fn validate(&self, mesh: &Mesh) -> Result<(), NewtonError> {
        let bad = |reason: String| Err(NewtonError::InvalidLoad { reason });
        let mut seen = vec![false; mesh.n_dofs()];
        for d in &self.dirichlet {
            if d.node >= mesh.n_nodes() || d.component > 1 {
                return bad(format!(
                    "Dirichlet condition on node {} component {} is outside the mesh",
                    d.node, d.component
                ));
            }
            if !d.increment.is_finite() {
                return bad(format!(
                    "non-finite increment on node {} component {}",
                    d.node, d.component
                ));
            }
            let dof = 2 * d.node + d.component;
            if seen[dof] {
                return bad(format!(
                    "node {} component {} is prescribed twice",
                    d.node, d.component
                ));
            }
            seen[dof] = true;
        }
        for p in &self.pressures {
            if let Some(&n) = p.edge.iter().find(|&&n| n >= mesh.n_nodes()) {
                return bad(format!(
                    "pressure edge {:?} has node {n} outside the mesh",
                    p.edge
                ));
            }
            if !(p.start.is_finite() && p.end.is_finite()) {
                return bad(format!("non-finite pressure on edge {:?}", p.edge));
            }
        }
        if let Some(f) = &self.nodal_forces {
            for v in [&f.start, &f.end] {
                if v.len() != mesh.n_dofs() {
                    return bad(format!(
                        "nodal forces have length {}, the mesh has {} dofs",
                        v.len(),
                        mesh.n_dofs()
                    ));
                }
                if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                    return bad(format!(
                        "non-finite nodal force on node {} component {}",
                        k / 2,
                        k % 2
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Specimen-scale response after a step. **Compression positive**
/// (geomechanics, as in the CSV outputs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GlobalResponse {
    /// Axial strain ε₁ = (H₀ − H)/H₀, H the mean top y minus the mean bottom y.
    pub eps1: f64,
    /// Axial stress σ₁: the vertical reaction on the top edge (biaxial,
    /// hydrostatic under strain control) or the bottom edge (hydrostatic
    /// under pressure control) over its current length.
    pub sigma1: f64,
    /// Lateral stress σ₃: the confining pressure applied on the sides, or
    /// under hydrostatic strain control the horizontal reaction on the
    /// right edge over its current length.
    pub sigma3: f64,
    /// Lateral strain ε₃ = (W₀ − W)/W₀, W the mean right x minus the mean
    /// left x (negative when the specimen bulges).
    pub eps3: f64,
    /// Volumetric strain ε_v = (A₀ − A)/A₀ of the specimen area.
    pub eps_v: f64,
}

impl LoadStep {
    /// The specimen's response measured from an assembly's forces (reactions
    /// R = f_int − f_ext on the supported edges, dof-indexed) and the mesh's
    /// current geometry: σ₁ (and under hydrostatic strain control σ₃) from
    /// the reactions of the edges [`LoadKind`] names, the strains from the
    /// mean edge positions.
    pub fn global_response(&self, mesh: &Mesh, f_int: &[f64], f_ext: &[f64]) -> GlobalResponse {
        let b = mesh.boundary();
        let (x, x0) = (mesh.coordinates(), mesh.reference_coordinates());
        let mean = |nodes: &[usize], c: &[[f64; 2]], k: usize| {
            nodes.iter().map(|&n| c[n][k]).sum::<f64>() / nodes.len() as f64
        };
        let h = mean(&b.top.nodes, x, 1) - mean(&b.bottom.nodes, x, 1);
        let h0 = mean(&b.top.nodes, x0, 1) - mean(&b.bottom.nodes, x0, 1);
        let w = mean(&b.right.nodes, x, 0) - mean(&b.left.nodes, x, 0);
        let w0 = mean(&b.right.nodes, x0, 0) - mean(&b.left.nodes, x0, 0);
        let a = mesh.area_of(x);
        let a0 = mesh.area_of(x0);
        let reaction = |nodes: &[usize], c: usize| {
            nodes
                .iter()
                .map(|&n| f_int[2 * n + c] - f_ext[2 * n + c])
                .sum::<f64>()
        };
        let reaction_y = |nodes: &[usize]| reaction(nodes, 1);
        let length = |nodes: &[usize]| {
            let (p, q) = (x[nodes[0]], x[nodes[nodes.len() - 1]]);
            ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt()
        };
        let (sigma1, sigma3) = match self.kind {
            LoadKind::Biaxial(bx) => (
                -reaction_y(&b.top.nodes) / length(&b.top.nodes),
                bx.confining_pressure,
            ),
            LoadKind::Hydrostatic(hy) => (
                reaction_y(&b.bottom.nodes) / length(&b.bottom.nodes),
                hy.pressure_end,
            ),
            LoadKind::Custom => (-reaction_y(&b.top.nodes) / length(&b.top.nodes), 0.0),
            // Compression positive, as for the biaxial platen: a compressed
            // specimen's f_int points down on the top edge, left on the right.
            LoadKind::HydrostaticStrain(_) => (
                -reaction_y(&b.top.nodes) / length(&b.top.nodes),
                -reaction(&b.right.nodes, 0) / length(&b.right.nodes),
            ),
        };
        GlobalResponse {
            eps1: (h0 - h) / h0,
            sigma1,
            sigma3,
            eps3: (w0 - w) / w0,
            eps_v: (a0 - a) / a0,
        }
    }
}

/// Fails with the first rigid-body mode that the constrained dofs leave
/// free: the restrictions of the three modes (1, 0), (0, 1),
/// (−(y − ȳ), x − x̄)/L to the constrained dofs must be independent
/// (smallest eigenvalue of their Gram matrix > 1e-10 of the largest).
pub fn check_rigid_modes(mesh: &Mesh, constrained: &[bool]) -> Result<(), NewtonError> {
    let x = mesh.coordinates();
    let (mut xc, mut yc, mut cnt) = (0.0, 0.0, 0.0);
    for p in x {
        xc += p[0];
        yc += p[1];
        cnt += 1.0;
    }
    xc /= cnt;
    yc /= cnt;
    let l = mesh.lx().max(mesh.ly());
    let mut gram = nalgebra::Matrix3::<f64>::zeros();
    let (mut nxc, mut nyc) = (0usize, 0usize);
    for (dof, &c) in constrained.iter().enumerate() {
        if !c {
            continue;
        }
        let p = x[dof / 2];
        let v = if dof % 2 == 0 {
            nxc += 1;
            nalgebra::Vector3::new(1.0, 0.0, -(p[1] - yc) / l)
        } else {
            nyc += 1;
            nalgebra::Vector3::new(0.0, 1.0, (p[0] - xc) / l)
        };
        gram += v * v.transpose();
    }
    if nxc == 0 {
        return Err(NewtonError::Unconstrained(RigidMode::TranslationX));
    }
    if nyc == 0 {
        return Err(NewtonError::Unconstrained(RigidMode::TranslationY));
    }
    let eig = gram.symmetric_eigenvalues();
    let (min, max) = (eig.min(), eig.max());
    if min <= 1e-10 * max {
        return Err(NewtonError::Unconstrained(RigidMode::Rotation));
    }
    Ok(())
}

/// Imposes δu_c = `delta[c]` on the constrained dofs of the linear system
/// K δu = rhs: moves K_fc δu_c to the right-hand side, then replaces the
/// constrained rows and columns by identity rows/columns (the pattern is
/// kept, so the symbolic factorisation stays valid).
pub fn apply_dirichlet(
    pattern: &SparsePattern,
    values: &mut [f64],
    rhs: &mut [f64],
    constrained: &[bool],
    delta: &[f64],
) {
    let (cp, ri) = (pattern.col_ptr(), pattern.row_idx());
    for c in 0..pattern.n() {
        if constrained[c] {
            let dc = delta[c];
            for k in cp[c]..cp[c + 1] {
                let r = ri[k];
                if dc != 0.0 && !constrained[r] {
                    rhs[r] -= values[k] * dc;
                }
                values[k] = if r == c { 1.0 } else { 0.0 };
            }
            rhs[c] = dc;
        } else {
            for k in cp[c]..cp[c + 1] {
                if constrained[ri[k]] {
                    values[k] = 0.0;
                }
            }
        }
    }
}
