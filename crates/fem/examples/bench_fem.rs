//! Prints the timings of one Newton iteration on the 28×28 mesh
//! (what `fe2dem bench fem` reports): `cargo run -p fem --release --example bench_fem`.
fn main() {
    let r = fem::bench::bench_newton_iteration(28, 28, 21);
    println!(
        "dofs: {}\nsymbolic-ms: {:.3}\nassemble-ms: {:.3}\nfactorise-ms: {:.3}\nsolve-ms: {:.3}\nnewton-iteration-ms: {:.3}",
        r.dofs, r.symbolic_ms, r.assemble_ms, r.factorise_ms, r.solve_ms, r.total_ms
    );
}
