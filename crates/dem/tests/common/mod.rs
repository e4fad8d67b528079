//! Helpers shared by the verification tests of the DEM cell.
#![allow(dead_code)]

use dem::io::xyr::read_xyr;
use dem::material::MaterialFile;
use dem::packing::rve_from_xyr;
use dem::{DemSettings, Material, Particles, PeriodicCell, Rve, Stepper};
use nalgebra::{Matrix2, Matrix4};
use std::path::PathBuf;

/// The in-repo copy of the YADE type-A reference cell.
pub fn reference_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/yade-rve-A")
}

/// The bonded YADE reference cell (691 disks, 1155 bonds), as imported.
pub fn load_reference() -> Rve {
    let dir = reference_dir();
    let xyr = read_xyr(&dir.join("packing.xyr")).expect("reference packing");
    let mat = MaterialFile::from_toml_str(
        &std::fs::read_to_string(dir.join("material.toml")).expect("reference material.toml"),
    )
    .expect("reference material");
    rve_from_xyr(&xyr, mat.material, mat.dem, false, "packing.xyr").expect("import")
}

/// Undamped integration with an explicit time step.
pub fn undamped(dt: f64) -> DemSettings {
    DemSettings {
        damping: 0.0,
        dt,
        dt_safety: 0.3,
        steps_per_strain: 1e5,
    }
}

/// A cell `h` holding the disks at `pos` with radii `radius`.
pub fn cell_of(
    h: Matrix2<f64>,
    pos: Vec<[f64; 2]>,
    radius: Vec<f64>,
    material: Material,
    dem: DemSettings,
) -> Rve {
    let parts = Particles::new(pos, radius, material.density, material.thickness);
    Rve::new(PeriodicCell::new(h), parts, material, dem)
}

/// dσ = D : G with D indexed 2i + j (as `homogenize::tangent`).
pub fn contract(d: &Matrix4<f64>, g: &Matrix2<f64>) -> Matrix2<f64> {
    let mut s = Matrix2::zeros();
    for i in 0..2 {
        for j in 0..2 {
            for k in 0..2 {
                for l in 0..2 {
                    s[(i, j)] += d[(2 * i + j, 2 * k + l)] * g[(k, l)];
                }
            }
        }
    }
    s
}

/// Rotation matrix of angle `a` (CCW).
pub fn rotation(a: f64) -> Matrix2<f64> {
    Matrix2::new(a.cos(), -a.sin(), a.sin(), a.cos())
}

/// A small deterministic generator (SplitMix64), uniform in [−1, 1).
pub struct Rng(pub u64);

impl Rng {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0
    }
}

/// Runs `rve` with H held (damping 0.7) until the unbalanced ratio is
/// below `tol`; the steps taken.
pub fn relax(rve: &mut Rve, tol: f64) -> u64 {
    let mut st = Stepper::new();
    rve.dem.damping = 0.7;
    let mut steps = 0;
    while dem::homogenize::unbalanced_ratio(rve) > tol {
        st.run(rve, 500);
        steps += 500;
        assert!(steps < 400_000, "no equilibrium after {steps} steps");
    }
    steps
}
