//! `fe2dem bench fem`: one Newton iteration (assemble, factorise, solve) on
//! an nx × ny Q8 mesh of the paper's 50 mm specimen, under the biaxial
//! boundary conditions, with the plane-strain elastic tangent (E = 1 GPa,
//! ν = 0.25) and the consolidation stress −σ₃ I (σ₃ = 10 MPa) at every
//! Gauss point. The material evaluation is not timed (the cells are the
//! cost of a coupled run and are benchmarked by `bench dem`). The symbolic
//! factorisation is done once per solver and reported apart.

use nalgebra::Matrix2;

use crate::bc::{Biaxial, LoadStep};
use crate::material::MaterialResponse;
use crate::materials::linear_elastic::plane_strain_stiffness;
use crate::mesh::Mesh;
use crate::newton::Scratch;

/// Timings of one Newton iteration (medians over the repeats, ms).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchFemReport {
    /// Assembly of K_t (material + follower-pressure load stiffness),
    /// f_int and f_ext.
    pub assemble_ms: f64,
    /// Dirichlet conditions and the numeric sparse LU.
    pub factorise_ms: f64,
    /// Forward/backward substitution.
    pub solve_ms: f64,
    /// Median of the per-repeat sums of the three.
    pub total_ms: f64,
    /// Number of degrees of freedom.
    pub dofs: usize,
    /// The one-off symbolic factorisation (pattern, COLAMD, supernodes),
    /// not part of `total_ms`.
    pub symbolic_ms: f64,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// One timed Newton iteration on an nx × ny mesh, `repeats` times (at least
/// once), one thread; medians reported. Panics only if the fixed benchmark
/// problem itself were singular, which it is not.
pub fn bench_newton_iteration(nx: usize, ny: usize, repeats: usize) -> BenchFemReport {
    let mesh = Mesh::rectangle(0.05, 0.05, nx.max(1), ny.max(1)).expect("valid benchmark mesh");
    let sigma3 = 10e6;
    let load = LoadStep::biaxial(&mesh, &Biaxial::from_strain_increment(&mesh, sigma3, 1e-3));
    let t0 = std::time::Instant::now();
    let mut sc = Scratch::new(&mesh).expect("benchmark pattern");
    let symbolic_ms = t0.elapsed().as_secs_f64() * 1e3;
    let resp = MaterialResponse {
        stress: Matrix2::identity() * -sigma3,
        tangent: plane_strain_stiffness(1e9, 0.25),
    };
    sc.responses.fill(resp);
    sc.prepare(&mesh, &load, 0.0, 1.0)
        .expect("benchmark mesh is valid");
    let (mut a, mut f, mut s, mut t) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for _ in 0..repeats.max(1) {
        let times = sc
            .timed_iteration(&mesh, &load)
            .expect("benchmark system is regular");
        a.push(times.assemble_ms);
        f.push(times.factorise_ms);
        s.push(times.solve_ms);
        t.push(times.assemble_ms + times.factorise_ms + times.solve_ms);
    }
    BenchFemReport {
        assemble_ms: median(&mut a),
        factorise_ms: median(&mut f),
        solve_ms: median(&mut s),
        total_ms: median(&mut t),
        dofs: mesh.n_dofs(),
        symbolic_ms,
    }
}
