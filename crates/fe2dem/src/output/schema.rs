//! The columns of the run's CSV files: `global.csv` (one row per load
//! step) and the Gauss-point tables `gauss/step_NNNN.csv` and
//! `history/gp_G.csv` (`docs/cli.md`).

use super::csv::push_num;
use multiscale::{GaussPointOutput, StepRow};
use nalgebra::Matrix2;
use std::fmt::Write as _;

/// The per-Gauss-point quantities written to `gauss/*.csv`, histories and VTU.
pub const GAUSS_COLUMNS: [&str; 20] = [
    "eps_v",
    "eps_q",
    "gamma",
    "eps_xx",
    "eps_yy",
    "eps_xy",
    "sigma_xx",
    "sigma_yy",
    "sigma_xy",
    "p",
    "q",
    "porosity",
    "coordination",
    "fabric_c",
    "fabric_t",
    "theta",
    "debond_step",
    "debond_total",
    "cn",
    "unbalanced",
];

/// Gauss-point quantities (compression positive): ε_v = tr ε, ε_q = √(2 e:e)
/// with e = ε − ½ tr ε I (2D deviator), γ = 2|ε_xy|, p = ½ tr σ,
/// q = σ1 − σ3 (principal difference).
pub fn gauss_values(o: &GaussPointOutput) -> [f64; 20] {
    let e = o.strain;
    let s = o.stress;
    let ev = e[(0, 0)] + e[(1, 1)];
    let dev = e - Matrix2::identity() * (0.5 * ev);
    let eq = (2.0 * dev.iter().map(|v| v * v).sum::<f64>()).sqrt();
    let p = 0.5 * (s[(0, 0)] + s[(1, 1)]);
    let q = 2.0 * (0.25 * (s[(0, 0)] - s[(1, 1)]).powi(2) + s[(0, 1)].powi(2)).sqrt();
    [
        ev,
        eq,
        2.0 * e[(0, 1)].abs(),
        e[(0, 0)],
        e[(1, 1)],
        e[(0, 1)],
        s[(0, 0)],
        s[(1, 1)],
        s[(0, 1)],
        p,
        q,
        o.porosity,
        o.coordination,
        o.fabric_compressive,
        o.fabric_tensile,
        o.mean_rotation,
        o.debond_load_step.total() as f64,
        o.debond_total.total() as f64,
        o.normal_cohesion,
        o.unbalanced,
    ]
}

/// `global.csv`: one row per load step (`docs/cli.md`).
pub fn global_csv(rows: &[StepRow]) -> String {
    let mut s = String::from(
        "step,eps1,eps3,eps_v,porosity,sigma1,sigma3,p,q,debonded_total,debonded_step,newton_iterations,debonded_tension_step,debonded_shear_step,cuts,unconverged,force_ratio,cell_evaluations,dem_steps,holds\n",
    );
    for r in rows {
        let _ = write!(s, "{},", r.step);
        for v in [
            r.eps1,
            r.eps3,
            r.eps_v,
            r.mean_porosity,
            r.sigma1,
            r.sigma3,
            0.5 * (r.sigma1 + r.sigma3),
            r.q,
        ] {
            push_num(&mut s, v);
            s.push(',');
        }
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{:e},{},{},{}",
            r.debond_total.total(),
            r.debond_step.total(),
            r.newton_iterations,
            r.debond_step.tension,
            r.debond_step.shear,
            r.cuts,
            r.unconverged,
            r.force_ratio,
            r.cell_evaluations,
            r.dem_steps,
            r.holds
        );
    }
    s
}

/// Appends `,x,y`, the sub-cell corners and the [`GAUSS_COLUMNS`] of a
/// Gauss point to a CSV line.
pub fn push_gauss_row(
    line: &mut String,
    x: [f64; 2],
    corners: &[[f64; 2]; 4],
    o: &GaussPointOutput,
) {
    for v in [x[0], x[1]] {
        line.push(',');
        push_num(line, v);
    }
    for c in corners {
        for v in c {
            line.push(',');
            push_num(line, *v);
        }
    }
    for v in gauss_values(o) {
        line.push(',');
        push_num(line, v);
    }
}

/// The header of a Gauss-point table: `prefix`, the position, the
/// sub-cell corners and the [`GAUSS_COLUMNS`].
pub fn gauss_header(prefix: &str) -> String {
    let mut h = String::from(prefix);
    h.push_str("x,y,c0x,c0y,c1x,c1y,c2x,c2y,c3x,c3y");
    for c in GAUSS_COLUMNS {
        h.push(',');
        h.push_str(c);
    }
    h.push('\n');
    h
}
