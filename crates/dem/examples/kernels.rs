//! Times the force pass and integration of the reference cell (691 disks)
//! on each kernel path, interleaved so that the machine's load hits every
//! path alike, and checks that they end in the same state:
//!
//!     cargo run --release -p dem --example kernels [STEPS] [ROUNDS] [LAW]
//!
//! LAW is `bonded_linear` (default) or `parallel_bond`.

use dem::kernel::Simd;
use dem::material::{Law, MaterialFile};
use dem::packing::rve_from_xyr;
use dem::{Rve, Stepper};
use nalgebra::Matrix2;
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let steps: u64 = args.get(1).map_or(2000, |s| s.parse().expect("STEPS"));
    let rounds: usize = args.get(2).map_or(5, |s| s.parse().expect("ROUNDS"));
    let law = args.get(3).map_or("bonded_linear", |s| s.as_str());
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/yade-rve-A");
    let xyr = dem::io::read_xyr(&dir.join("packing.xyr")).expect("reference packing");
    let mut mat = MaterialFile::from_toml_str(
        &std::fs::read_to_string(dir.join("material.toml")).expect("reference material.toml"),
    )
    .expect("reference material");
    if law == "parallel_bond" {
        mat.material.law = Law::ParallelBond;
    }
    let mut base: Rve =
        rve_from_xyr(&xyr, mat.material, mat.dem, false, "packing.xyr").expect("import");
    if law == "parallel_bond" {
        base.cement();
    }
    base.cell.vel_grad = Matrix2::new(0.0, 0.0, 0.0, -1.0);
    let paths: Vec<Simd> = [Simd::Off, Simd::Avx2, Simd::Avx512]
        .into_iter()
        .filter(|s| s.supported() == *s)
        .collect();
    let mut best = vec![f64::INFINITY; paths.len()];
    let mut ends = vec![None; paths.len()];
    for _ in 0..rounds {
        for (k, &simd) in paths.iter().enumerate() {
            let mut rve = base.clone();
            let mut st = Stepper::new();
            st.set_kernels(simd);
            let t = Instant::now();
            st.run(&mut rve, steps);
            best[k] = best[k].min(t.elapsed().as_secs_f64() / steps as f64);
            ends[k] = Some(rve);
        }
    }
    for (k, simd) in paths.iter().enumerate() {
        let same = ends[k] == ends[0];
        println!(
            "{law} {simd:?}: {:.2} us/step (best of {rounds} x {steps} steps), same state as Off: {same}",
            best[k] * 1e6
        );
    }
}
