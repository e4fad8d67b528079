//! Homogenised quantities of a cell, computed on demand (`docs/model.md`,
//! "Homogenisation").

use crate::contacts::PairState;
use crate::rve::{Rve, Stepper};
use nalgebra::{Matrix2, Matrix4};
use serde::{Deserialize, Serialize};

/// Volume of the cell, A·t (m³).
pub fn volume(rve: &Rve) -> f64 {
    rve.cell.area() * rve.material.thickness
}

/// Cauchy stress, **compression positive**:
/// σ_ij = (1/(A t)) Σ_c f_i l_j, symmetrised, with f the force on j and
/// l = x_j + H k − x_i the branch vector (Love–Weber; a compressive contact
/// pushes j away from i, so f ∥ l gives a positive σ).
pub fn stress(rve: &Rve) -> Matrix2<f64> {
    let mut s = Matrix2::zeros();
    for p in rve.pairs.active() {
        let (l, _) = rve.geometry(p);
        let d = (l[0] * l[0] + l[1] * l[1]).sqrt();
        let (nx, ny) = (l[0] / d, l[1] / d);
        let (fx, fy) = crate::kernel::force_on_j(rve.pairs.fn_[p], rve.pairs.fs[p], nx, ny);
        let f = [fx, fy];
        for a in 0..2 {
            for b in 0..2 {
                s[(a, b)] += f[a] * l[b];
            }
        }
    }
    let s = s / volume(rve);
    0.5 * (s + s.transpose())
}

/// Contact-stiffness tangent (Guo & Zhao; YADE `getStressAndTangent`):
/// D_ijkl = (1/(A t)) Σ_c (k_n n_i l_j n_k l_l + k_t s_i l_j s_k l_l),
/// symmetrised in (i,j) and (k,l), s = n turned by +90°. It relates the
/// tension-positive stress rate to the displacement-gradient rate,
/// dσ_ij = D_ijkl d(∇u)_kl, as a 4×4 matrix indexed a = 2i + j. It is the
/// affine (upper-bound) stiffness of the cell.
pub fn tangent(rve: &Rve) -> Matrix4<f64> {
    let mut d = Matrix4::zeros();
    for p in rve.pairs.active() {
        let (l, _) = rve.geometry(p);
        let len = (l[0] * l[0] + l[1] * l[1]).sqrt();
        let n = [l[0] / len, l[1] / len];
        let s = [-n[1], n[0]];
        let (kn, kt, _) = crate::laws::tangent_stiffness(rve, p);
        for i in 0..2 {
            for j in 0..2 {
                for k in 0..2 {
                    for m in 0..2 {
                        d[(2 * i + j, 2 * k + m)] +=
                            kn * n[i] * l[j] * n[k] * l[m] + kt * s[i] * l[j] * s[k] * l[m];
                    }
                }
            }
        }
    }
    let d = d / volume(rve);
    // Symmetrise in (i,j) and in (k,l).
    let mut out = Matrix4::zeros();
    let sym = |a: usize| -> usize { 2 * (a % 2) + a / 2 };
    for a in 0..4 {
        for b in 0..4 {
            out[(a, b)] =
                0.25 * (d[(a, b)] + d[(sym(a), b)] + d[(a, sym(b))] + d[(sym(a), sym(b))]);
        }
    }
    out
}

/// The first-order geometric (σ-dependent) part of the change of the
/// tension-positive stress under an affine ∇Δu = G, beside the stiffness
/// part D : G: the contact frames turn by dθ = t·G n, the
/// branches stretch to (I + G) l and the volume grows by tr G:
/// −[sym((1/V) Σ (F_n dθ t − F_s dθ n) ⊗ l + f ⊗ G l) − σ tr G].
///
/// Neither cell tangent includes it ([`tangent`],
/// [`crate::tangent::RelaxedTangent`]): it is O(|σ|/|D|), 0.3 % of the
/// affine and about 2 % of the relaxed modulus of the reference cell, far
/// below the tangents' own distance from the cell's dynamic response; it is
/// not objective on its own (a rigid rotation turns σ) and has no major
/// symmetry; and a consistent relaxed version would need the prestress
/// stiffness of every contact inside K_ff. The verification tests add it to
/// compare with finite differences of the stress.
pub fn geometric_term(rve: &Rve, g: &Matrix2<f64>) -> Matrix2<f64> {
    let mut m = Matrix2::zeros();
    for p in rve.pairs.active() {
        let (l, _) = rve.geometry(p);
        let l = nalgebra::Vector2::new(l[0], l[1]);
        let n = l / l.norm();
        let t = nalgebra::Vector2::new(-n[1], n[0]);
        let dtheta = t.dot(&(g * n));
        let (f_n, f_s) = (rve.pairs.fn_[p], rve.pairs.fs[p]);
        let f = f_n * n + f_s * t;
        m += (f_n * dtheta * t - f_s * dtheta * n) * l.transpose() + f * (g * l).transpose();
    }
    let sym = 0.5 * (m + m.transpose()) / volume(rve);
    -(sym - stress(rve) * g.trace())
}

/// Porosity (2D, area): 1 − Σ π r² / A.
pub fn porosity(rve: &Rve) -> f64 {
    1.0 - rve.parts.solid_area() / rve.cell.area()
}

/// Contacts of each disk (pairs that carry force).
pub fn contacts_per_particle(rve: &Rve) -> Vec<u32> {
    let mut c = vec![0u32; rve.len()];
    for p in rve.pairs.active() {
        c[rve.pairs.i[p] as usize] += 1;
        c[rve.pairs.j[p] as usize] += 1;
    }
    c
}

/// Fabric of one family of contacts (paper Eqs. 7–10).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Fabric {
    /// Number of contacts in the family.
    pub count: usize,
    /// φ = (1/N_c) Σ n⊗n.
    pub phi: [[f64; 2]; 2],
    /// Anisotropy F_a = √(½ F:F), F = 4(φ − ½ I).
    pub anisotropy: f64,
    /// Direction of the major principal axis of φ (rad, from x, in (−π/2, π/2]).
    pub direction: f64,
}

fn fabric_of(normals: impl Iterator<Item = [f64; 2]>) -> Fabric {
    let mut phi = [[0.0; 2]; 2];
    let mut count = 0;
    for n in normals {
        for a in 0..2 {
            for b in 0..2 {
                phi[a][b] += n[a] * n[b];
            }
        }
        count += 1;
    }
    if count == 0 {
        return Fabric::default();
    }
    for row in &mut phi {
        for v in row.iter_mut() {
            *v /= count as f64;
        }
    }
    let f = [
        [4.0 * (phi[0][0] - 0.5), 4.0 * phi[0][1]],
        [4.0 * phi[1][0], 4.0 * (phi[1][1] - 0.5)],
    ];
    let ff = f[0][0] * f[0][0] + f[0][1] * f[0][1] + f[1][0] * f[1][0] + f[1][1] * f[1][1];
    let direction = 0.5 * (2.0 * phi[0][1]).atan2(phi[0][0] - phi[1][1]);
    Fabric {
        count,
        phi,
        anisotropy: (0.5 * ff).sqrt(),
        direction,
    }
}

/// Unit contact normals of the contacts with F_n > 0 (`compressive`) or F_n < 0.
pub fn normals(rve: &Rve, compressive: bool) -> Vec<[f64; 2]> {
    rve.pairs
        .active()
        .filter(|&p| {
            if compressive {
                rve.pairs.fn_[p] > 0.0
            } else {
                rve.pairs.fn_[p] < 0.0
            }
        })
        .map(|p| {
            let (l, _) = rve.geometry(p);
            let d = (l[0] * l[0] + l[1] * l[1]).sqrt();
            [l[0] / d, l[1] / d]
        })
        .collect()
}

/// Fabric of the compressive (F_n > 0) and of the tensile (F_n < 0) contacts.
pub fn fabrics(rve: &Rve) -> (Fabric, Fabric) {
    (
        fabric_of(normals(rve, true).into_iter()),
        fabric_of(normals(rve, false).into_iter()),
    )
}

/// Rose data: counts of contact-normal directions in `bins` equal sectors
/// over [0, π) (a normal and its opposite are the same direction).
pub fn rose(normals: &[[f64; 2]], bins: usize) -> Vec<usize> {
    let mut h = vec![0usize; bins];
    for n in normals {
        let mut a = n[1].atan2(n[0]);
        if a < 0.0 {
            a += std::f64::consts::PI;
        }
        let b = ((a / std::f64::consts::PI * bins as f64) as usize).min(bins - 1);
        h[b] += 1;
    }
    h
}

/// Mean particle rotation θ̄ = Σ θ_p / N_p (rad, CCW positive, total).
pub fn mean_rotation(rve: &Rve) -> f64 {
    if rve.is_empty() {
        return 0.0;
    }
    rve.parts.rot.iter().sum::<f64>() / rve.len() as f64
}

/// Unbalanced-force ratio: mean |resultant| over the disks divided by the
/// mean |contact force| (0 for a cell without contacts).
pub fn unbalanced_ratio(rve: &Rve) -> f64 {
    let res = Stepper::resultants(rve);
    let mut fsum = 0.0;
    let mut nc = 0usize;
    for p in rve.pairs.active() {
        fsum += rve.pairs.fn_[p].hypot(rve.pairs.fs[p]);
        nc += 1;
    }
    if nc == 0 || fsum == 0.0 {
        return 0.0;
    }
    let rsum: f64 = res.iter().map(|f| f[0].hypot(f[1])).sum();
    (rsum / rve.len() as f64) / (fsum / nc as f64)
}

/// Inertial number I = ε̇ d̄ √(ρ / p) of a deformation at rate
/// `strain_rate` (1/s) under mean stress `p` (Pa), d̄ the mean diameter.
pub fn inertial_number(rve: &Rve, strain_rate: f64, p: f64) -> f64 {
    if p <= 0.0 || rve.is_empty() {
        return f64::INFINITY;
    }
    let dmean = 2.0 * rve.parts.radius.iter().sum::<f64>() / rve.len() as f64;
    strain_rate.abs() * dmean * (rve.material.density / p).sqrt()
}

/// A summary of the cell's state (what `rve info` prints).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Number of disks.
    pub particles: usize,
    /// Force-carrying contacts (overlapping pairs and bonded pairs in tension).
    pub contacts: usize,
    /// Intact bonds.
    pub bonds: usize,
    /// Area porosity.
    pub porosity: f64,
    /// Coordination number 2 N_c / N_p.
    pub coordination: f64,
    /// Disks with ≤ 1 contact.
    pub rattlers: usize,
    /// Cauchy stress, compression positive (Pa), rows [[σxx, σxy], [σyx, σyy]].
    pub stress: [[f64; 2]; 2],
    /// Out-of-plane thickness (m).
    pub thickness: f64,
    /// Cell matrix [[Hxx, Hxy], [Hyx, Hyy]] (m).
    pub cell: [[f64; 2]; 2],
    /// Unbalanced-force ratio.
    pub unbalanced: f64,
    /// Bonds broken since cementation (tension, shear).
    pub broken: [u64; 2],
    /// Mean rotation θ̄ (rad).
    pub mean_rotation: f64,
    /// Anisotropy of compressive and tensile contact normals.
    pub fabric_anisotropy: [f64; 2],
    /// Time step (s).
    pub dt: f64,
}

/// Compute the [`Summary`] of a cell.
pub fn summary(rve: &Rve) -> Summary {
    let s = stress(rve);
    let h = rve.cell.h;
    let cpp = contacts_per_particle(rve);
    let contacts = rve.pairs.active().count();
    let (fc, ft) = fabrics(rve);
    Summary {
        particles: rve.len(),
        contacts,
        bonds: rve.pairs.count(PairState::Bonded),
        porosity: porosity(rve),
        coordination: if rve.is_empty() {
            0.0
        } else {
            2.0 * contacts as f64 / rve.len() as f64
        },
        rattlers: cpp.iter().filter(|&&c| c <= 1).count(),
        stress: [[s[(0, 0)], s[(0, 1)]], [s[(1, 0)], s[(1, 1)]]],
        thickness: rve.material.thickness,
        cell: [[h[(0, 0)], h[(0, 1)]], [h[(1, 0)], h[(1, 1)]]],
        unbalanced: unbalanced_ratio(rve),
        broken: [rve.breaks.tension, rve.breaks.shear],
        mean_rotation: mean_rotation(rve),
        fabric_anisotropy: [fc.anisotropy, ft.anisotropy],
        dt: rve.dt,
    }
}
