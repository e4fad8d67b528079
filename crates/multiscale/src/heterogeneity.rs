//! Bond-strength heterogeneity over the Gauss points (`docs/model.md`,
//! "Heterogeneity"; paper §2.2,
//! Fig. 5).
//!
//! Every variant yields, per Gauss point, the strengths (C_n, C_t) that its
//! cell's bonds get ([`dem::Rve::set_cohesion`]). Positions are those of the
//! Gauss points in the **reference** (initial) configuration.
//!
//! - [`Heterogeneity::Homogeneous`]: C = C̄ everywhere.
//! - [`Heterogeneity::Gaussian`]: C = C̄ (1 + c_v z), z standard normal and
//!   independent between Gauss points, both strengths scaled by the same
//!   factor (Fig. 5 shows a single field). The value is a function of the
//!   *position*, so that a refined mesh gets "exactly the same spatial
//!   distribution" (Case I, 14×14, against the 28×28 mesh): see
//!   [`GaussianField`].
//! - [`Heterogeneity::WeakPoints`]: chosen Gauss points with C_n = C_t = C_w
//!   (default 4.5 GPa), the rest C̄ (Cases IV–X, XII, XIII): see
//!   [`WeakPoints`].
//! - [`Heterogeneity::Correlated`]: beyond the paper (its future work), a
//!   spatially correlated Gaussian field with a correlation length: see
//!   [`CorrelatedField`].
//!
//! Random numbers: `rand_pcg::Pcg64` (O'Neill's PCG, 128-bit LCG state with
//! the XSL-RR 64-bit output function, `Lcg128Xsl64`) seeded with
//! `SeedableRng::seed_from_u64`, and `rand_distr::StandardNormal` (Ziggurat
//! method) for the normal values. The fields are reproducible for a given
//! seed as long as these algorithms are (rand_pcg 0.10, rand_distr 0.6).

use fem::Mesh;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::error::MultiscaleError;

/// Default strength of the weak points, C_n = C_t = 4.5 GPa (Table 2).
pub const WEAK_POINT_STRENGTH: f64 = 4.5e9;

/// Default number of Fourier modes of the correlated field.
pub const DEFAULT_MODES: usize = 256;

/// Most Fourier modes of the correlated field.
pub const MAX_MODES: usize = 100_000;

/// How the bond strengths vary over the specimen (the case file's
/// `[heterogeneity]` table, `kind = "homogeneous" | "gaussian" |
/// "weak_points" | "correlated"`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Heterogeneity {
    /// All cells at the mean strengths.
    #[default]
    Homogeneous,
    /// Independent normal values per Gauss point, by position.
    Gaussian(GaussianField),
    /// A few weak Gauss points.
    WeakPoints(WeakPoints),
    /// A spatially correlated Gaussian field.
    Correlated(CorrelatedField),
}

/// C = C̄ (1 + c_v z) with z standard normal, independent per Gauss point,
/// **defined by position** through a fixed lattice of seeded normal values.
///
/// The plane is divided into lattice cells of size `spacing` = (a_x, a_y)
/// with a corner at the origin; the lattice cell (i, j) =
/// (⌊x/a_x⌋, ⌊y/a_y⌋) holds the value
/// z(i, j) = first `StandardNormal` draw of `Pcg64::seed_from_u64(h)`,
/// h = SplitMix64-hash of (seed, i, j). A Gauss point reads the value of the
/// lattice cell it lies in. The lattice is infinite and its values do not
/// depend on the mesh, the specimen size, or the order of the points.
///
/// Default spacing: half an element of the mesh it is applied to,
/// (lx/(2 nx), ly/(2 ny)). Each of a Q8 element's 2×2 Gauss points then lies
/// in its own lattice cell (the element's quadrant), so the values are
/// independent per Gauss point, as the paper draws them.
///
/// Refinement (Case I, 14×14, against 28×28): give the refined mesh the
/// spacing of the coarse one (`spacing = [lx/28, ly/28]`, the 14×14
/// default). A 28×28 element is then exactly one lattice cell, i.e. the
/// quadrant of a 14×14 element that holds one coarse Gauss point, and all
/// four of its Gauss points read that coarse point's value: the refined
/// specimen has the same spatial distribution, each coarse value covering
/// the area of its quadrant.
///
/// Limits: the field is piecewise constant on the lattice (white noise at
/// the lattice scale), not a continuous field; a mesh coarser than twice the
/// lattice samples only some lattice cells; a mesh whose elements do not
/// nest in the lattice (e.g. 21×21 against a 14×14 lattice) mixes values
/// inside an element. Gauss points exactly on a lattice line are assigned
/// by the floor (never the case for nested meshes: the Gauss points sit
/// 0.21 of a lattice cell from its edges).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaussianField {
    /// `cv` — coefficient of variation c_v (0.05 in Cases I, II). ≥ 0.
    pub cv: f64,
    /// `seed` — seed of the lattice values.
    pub seed: u64,
    /// `spacing` — lattice cell size [a_x, a_y] (m); default half an element.
    #[serde(default)]
    pub spacing: Option<[f64; 2]>,
}

/// SplitMix64's finaliser (Steele, Lea & Flood 2014): a bijective mix of
/// 64 bits.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl GaussianField {
    /// The default lattice spacing for `mesh`: half an element.
    pub fn default_spacing(mesh: &Mesh) -> [f64; 2] {
        [
            mesh.lx() / (2 * mesh.nx()) as f64,
            mesh.ly() / (2 * mesh.ny()) as f64,
        ]
    }

    /// Lattice cell (i, j) of the point x for the spacing a.
    pub fn lattice_cell(x: [f64; 2], a: [f64; 2]) -> (i64, i64) {
        ((x[0] / a[0]).floor() as i64, (x[1] / a[1]).floor() as i64)
    }

    /// The standard-normal value of lattice cell (i, j).
    pub fn lattice_value(seed: u64, i: i64, j: i64) -> f64 {
        let h = splitmix64(splitmix64(splitmix64(seed) ^ i as u64) ^ j as u64);
        Pcg64::seed_from_u64(h).sample(StandardNormal)
    }

    /// z at the point x with lattice spacing a.
    pub fn z_at(&self, x: [f64; 2], a: [f64; 2]) -> f64 {
        let (i, j) = Self::lattice_cell(x, a);
        Self::lattice_value(self.seed, i, j)
    }

    fn validate(&self) -> Result<(), MultiscaleError> {
        check_cv(self.cv)?;
        if let Some(a) = self.spacing
            && !a.iter().all(|v| v.is_finite() && *v > 0.0)
        {
            return Err(MultiscaleError::InvalidParameter {
                what: "heterogeneity.spacing",
                reason: format!("{a:?} must be two positive lengths (m)"),
            });
        }
        Ok(())
    }
}

/// Weak Gauss points: C_n = C_t = `strength` at the chosen points, C̄
/// elsewhere.
///
/// `points` names positions (m, reference configuration); each selects the
/// Gauss point nearest to it (lowest index on a tie). Without `points`, the
/// default pair (`docs/model.md`, "Heterogeneity"): the Gauss point nearest the specimen centre
/// (lx/2, ly/2) among those strictly below-left of it, and the one nearest
/// among those strictly above-right. On a mesh with even nx and ny the
/// centre is a node, and these are the Gauss point of the lower-left element
/// at the centre node nearest to the centre (its upper-right point) and the
/// Gauss point of the upper-right element nearest to the centre (its
/// lower-left point): a diagonal pair 2·(1 − 1/√3)/2·h·√2 ≈ 0.60 h apart,
/// h the element size. On an odd mesh both lie in the central element.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeakPoints {
    /// `strength` — C_n = C_t of the weak points (Pa). Default 4.5e9.
    #[serde(default = "default_weak_strength")]
    pub strength: f64,
    /// `points` — positions [[x, y], …] (m); default the centre pair.
    #[serde(default)]
    pub points: Option<Vec<[f64; 2]>>,
}

fn default_weak_strength() -> f64 {
    WEAK_POINT_STRENGTH
}

impl Default for WeakPoints {
    fn default() -> Self {
        Self {
            strength: WEAK_POINT_STRENGTH,
            points: None,
        }
    }
}

fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// Index of the point of `pts` (with `keep`) nearest to `x`; lowest index
/// on ties.
fn nearest(pts: &[[f64; 2]], x: [f64; 2], keep: impl Fn([f64; 2]) -> bool) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (g, &p) in pts.iter().enumerate() {
        if !keep(p) {
            continue;
        }
        let d = dist2(p, x);
        if best.is_none_or(|(_, bd)| d < bd) {
            best = Some((g, d));
        }
    }
    best.map(|(g, _)| g)
}

impl WeakPoints {
    /// The Gauss points (global indices, in the order of `points`) made
    /// weak on `mesh`.
    pub fn resolve(&self, mesh: &Mesh) -> Result<Vec<usize>, MultiscaleError> {
        let pts = mesh.reference_gauss_points();
        match &self.points {
            Some(list) => list
                .iter()
                .map(|&x| {
                    if !x.iter().all(|v| v.is_finite()) {
                        return Err(MultiscaleError::InvalidParameter {
                            what: "heterogeneity.points",
                            reason: format!("{x:?} is not a finite position"),
                        });
                    }
                    nearest(&pts, x, |_| true).ok_or(MultiscaleError::InvalidParameter {
                        what: "heterogeneity.points",
                        reason: "the mesh has no Gauss points".into(),
                    })
                })
                .collect(),
            None => {
                let c = [0.5 * mesh.lx(), 0.5 * mesh.ly()];
                let ll = nearest(&pts, c, |p| p[0] < c[0] && p[1] < c[1]);
                let ur = nearest(&pts, c, |p| p[0] > c[0] && p[1] > c[1]);
                match (ll, ur) {
                    (Some(a), Some(b)) => Ok(vec![a, b]),
                    _ => Err(MultiscaleError::InvalidParameter {
                        what: "heterogeneity.points",
                        reason: "the mesh has no Gauss points on both sides of its centre".into(),
                    }),
                }
            }
        }
    }

    fn validate(&self) -> Result<(), MultiscaleError> {
        if !(self.strength.is_finite() && self.strength > 0.0) {
            return Err(MultiscaleError::InvalidParameter {
                what: "heterogeneity.strength",
                reason: format!("{} must be a positive strength (Pa)", self.strength),
            });
        }
        Ok(())
    }
}

/// A spatially correlated standard-normal field z(x), C = C̄ (1 + c_v z).
///
/// Randomisation (spectral) method, Shinozuka & Deodatis (1991):
/// z(x) = √(2/M) Σ_{m=1..M} cos(k_m · x + φ_m), with the wave vectors
/// k_m ~ N(0, I/ℓ²) (the Gaussian spectrum) and phases φ_m ~ U[0, 2π),
/// drawn in that order (k_x, k_y, φ per mode) from
/// `Pcg64::seed_from_u64(seed)`. Over realisations z has mean 0, variance
/// exactly 1 (the normalisation √(2/M)) and correlation
/// ρ(r) = E\[cos(k·r)\] = exp(−r²/(2ℓ²)), ℓ = `correlation_length`; for
/// large M it is Gaussian (central limit). The field is defined everywhere
/// in the plane, so every mesh of the same specimen samples the same
/// realisation. One realisation over a specimen of side L has a sample
/// variance close to 1 only when L ≫ ℓ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CorrelatedField {
    /// `cv` — coefficient of variation c_v. ≥ 0.
    pub cv: f64,
    /// `seed` — seed of the modes.
    pub seed: u64,
    /// `correlation_length` — ℓ (m), ρ(r) = exp(−r²/(2ℓ²)). > 0.
    pub correlation_length: f64,
    /// `modes` — number M of Fourier modes, 1 to 100 000. Default 256.
    #[serde(default = "default_modes")]
    pub modes: usize,
}

fn default_modes() -> usize {
    DEFAULT_MODES
}

/// The drawn modes of a [`CorrelatedField`], ready to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub struct CorrelatedSampler {
    /// (k_x, k_y, φ) per mode.
    modes: Vec<[f64; 3]>,
    scale: f64,
}

impl CorrelatedSampler {
    /// z(x).
    pub fn z(&self, x: [f64; 2]) -> f64 {
        self.scale
            * self
                .modes
                .iter()
                .map(|m| (m[0] * x[0] + m[1] * x[1] + m[2]).cos())
                .sum::<f64>()
    }
}

impl CorrelatedField {
    /// Draws the modes.
    pub fn sampler(&self) -> CorrelatedSampler {
        let mut rng = Pcg64::seed_from_u64(self.seed);
        let inv = 1.0 / self.correlation_length;
        let modes = (0..self.modes)
            .map(|_| {
                let kx: f64 = rng.sample(StandardNormal);
                let ky: f64 = rng.sample(StandardNormal);
                let phi = std::f64::consts::TAU * rng.random::<f64>();
                [kx * inv, ky * inv, phi]
            })
            .collect();
        CorrelatedSampler {
            modes,
            scale: (2.0 / self.modes as f64).sqrt(),
        }
    }

    fn validate(&self) -> Result<(), MultiscaleError> {
        check_cv(self.cv)?;
        if !(self.correlation_length.is_finite() && self.correlation_length > 0.0) {
            return Err(MultiscaleError::InvalidParameter {
                what: "heterogeneity.correlation_length",
                reason: format!("{} must be a positive length (m)", self.correlation_length),
            });
        }
        if self.modes == 0 || self.modes > MAX_MODES {
            return Err(MultiscaleError::InvalidParameter {
                what: "heterogeneity.modes",
                reason: format!("must be in 1..={MAX_MODES}, found {}", self.modes),
            });
        }
        Ok(())
    }
}

fn check_cv(cv: f64) -> Result<(), MultiscaleError> {
    if !(cv.is_finite() && cv >= 0.0) {
        return Err(MultiscaleError::InvalidParameter {
            what: "heterogeneity.cv",
            reason: format!("{cv} must be a finite number ≥ 0"),
        });
    }
    Ok(())
}

/// Scales the means by (1 + c_v z) per point; fails on a non-positive
/// strength.
fn scaled(mean: [f64; 2], cv: f64, z: &[f64]) -> Result<Vec<[f64; 2]>, MultiscaleError> {
    z.iter()
        .enumerate()
        .map(|(g, &z)| {
            let f = 1.0 + cv * z;
            let c = [mean[0] * f, mean[1] * f];
            // A factor ≤ 0 (or NaN) is only harmless when no bond has strength.
            let positive = f > 0.0 || (mean[0] <= 0.0 && mean[1] <= 0.0);
            if !positive {
                return Err(MultiscaleError::NonPositiveStrength {
                    gauss_point: g,
                    value: c[0].min(c[1]),
                    z,
                });
            }
            Ok(c)
        })
        .collect()
}

impl Heterogeneity {
    /// Checks the parameters' ranges.
    pub fn validate(&self) -> Result<(), MultiscaleError> {
        match self {
            Heterogeneity::Homogeneous => Ok(()),
            Heterogeneity::Gaussian(f) => f.validate(),
            Heterogeneity::WeakPoints(w) => w.validate(),
            Heterogeneity::Correlated(c) => c.validate(),
        }
    }

    /// The standard-normal value z of every Gauss point of `mesh` (reference
    /// positions, Gauss order); zeros for the deterministic variants.
    pub fn z_values(&self, mesh: &Mesh) -> Result<Vec<f64>, MultiscaleError> {
        self.validate()?;
        let pts = mesh.reference_gauss_points();
        Ok(match self {
            Heterogeneity::Homogeneous | Heterogeneity::WeakPoints(_) => vec![0.0; pts.len()],
            Heterogeneity::Gaussian(f) => {
                let a = f
                    .spacing
                    .unwrap_or_else(|| GaussianField::default_spacing(mesh));
                pts.iter().map(|&x| f.z_at(x, a)).collect()
            }
            Heterogeneity::Correlated(c) => {
                let s = c.sampler();
                pts.iter().map(|&x| s.z(x)).collect()
            }
        })
    }

    /// Bond strengths (C_n, C_t) (Pa) of every Gauss point of `mesh`, in
    /// Gauss order, for the mean strengths `mean` = (C̄_n, C̄_t).
    pub fn strengths(&self, mesh: &Mesh, mean: [f64; 2]) -> Result<Vec<[f64; 2]>, MultiscaleError> {
        self.validate()?;
        let n = mesh.n_gauss_points();
        match self {
            Heterogeneity::Homogeneous => Ok(vec![mean; n]),
            Heterogeneity::Gaussian(GaussianField { cv, .. })
            | Heterogeneity::Correlated(CorrelatedField { cv, .. }) => {
                scaled(mean, *cv, &self.z_values(mesh)?)
            }
            Heterogeneity::WeakPoints(w) => {
                let mut c = vec![mean; n];
                for g in w.resolve(mesh)? {
                    c[g] = [w.strength, w.strength];
                }
                Ok(c)
            }
        }
    }
}
