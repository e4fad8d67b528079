mod common;
use multiscale::*;
#[test]
fn probe() {
    let c = common::small_cell();
    let s3 = common::cell_sigma3();
    println!("sigma3 {s3:.4e} contacts {}", c.pairs.active().count());
    let cfg = BiaxialConfig {
        width: 0.05,
        height: 0.05,
        nx: 2,
        ny: 2,
        confining_pressure: s3,
        strain_increment: 2e-3,
        steps: 8,
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let run = run_biaxial(&cfg, c, |r, run| {
        println!("{r:?}\n{}", run.last_report.as_ref().unwrap())
    })
    .unwrap();
    println!("{:?} {:?}", run.material.counters(), t.elapsed());
}
