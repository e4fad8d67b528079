//! `rve prepare`: a dual-porosity cell by the recipe of its type.

use super::{PrepareArgs, RveType};
use crate::commands::{bad, read_material};
use dem::homogenize;
use std::time::Instant;

/// `rve prepare`.
pub fn prepare(a: PrepareArgs) -> anyhow::Result<()> {
    use dem::prepare::{CellType, Recipe};
    if !(a.pressure > 0.0 && a.pressure.is_finite()) {
        return Err(bad(format!(
            "--pressure must be a positive pressure in Pa, found {}",
            a.pressure
        )));
    }
    if let Some(p) = a.to_pressure
        && !(p > 0.0 && p.is_finite())
    {
        return Err(bad(format!(
            "--to-pressure must be a positive pressure in Pa, found {p}"
        )));
    }
    let kind = match a.kind {
        RveType::A => CellType::A,
        RveType::B => CellType::B,
    };
    let mut r = if a.calibrated {
        Recipe::calibrated(kind, a.pressure, a.seed)
    } else {
        Recipe::new(kind, a.pressure, a.seed)
    };
    if let Some(m) = &a.material {
        let m = read_material(m, None)?;
        r.material = m.material;
        r.dem = m.dem;
    }
    macro_rules! set {
        ($($field:ident).+ = $opt:expr) => {
            if let Some(v) = $opt {
                r.$($field).+ = v;
            }
        };
    }
    set!(particles = a.knobs.particles);
    set!(large_fraction = a.knobs.large_fraction);
    set!(large_radius = a.knobs.large_radius);
    set!(rmin = a.knobs.rmin);
    set!(rmax = a.knobs.rmax);
    set!(initial_solid_fraction = a.knobs.initial_solid_fraction);
    set!(compaction_friction = a.knobs.compaction_friction);
    set!(pre_fraction = a.knobs.pre_fraction);
    set!(damping = a.knobs.damping);
    set!(servo.tol_stress = a.knobs.tol_stress);
    set!(servo.tol_unbalanced = a.knobs.tol_unbalanced);
    set!(servo.max_rate = a.knobs.max_rate);
    set!(servo.gain = a.knobs.gain);
    set!(servo.max_steps = a.knobs.max_steps);
    set!(servo.relax_shear = a.knobs.relax_shear);
    r.validate().map_err(bad)?;
    let t0 = Instant::now();
    let (mut rve, report) = dem::prepare::prepare(&r, &mut |m| tracing::info!("{m}"))
        .map_err(|e| bad(e.to_string()))?;
    if let Some(p) = a.to_pressure {
        let mut stepper = dem::Stepper::new();
        let b0 = rve.breaks.total();
        let rep = dem::control::isotropic(&mut rve, &mut stepper, p, r.servo)
            .map_err(|e| bad(format!("bringing the prepared cell to {p:.4e} Pa: {e}")))?;
        tracing::info!(
            "brought to {p:.4e} Pa in {} steps, {} bonds broken",
            rep.steps,
            rve.breaks.total() - b0
        );
    }
    dem::packing::save_pack(&rve, &a.out)?;
    let s = homogenize::summary(&rve);
    tracing::info!(
        "prepared in {:.1} s ({} steps in all)",
        t0.elapsed().as_secs_f64(),
        rve.steps
    );
    if a.json {
        println!(
            "{}",
            serde_json::json!({"summary": s, "report": report, "recipe": r})
        );
    } else {
        crate::commands::print_summary(&s);
        println!(
            "removed:      {} placeholders, {} rattlers; compaction porosity {:.4}",
            report.large_removed, report.rattlers_removed, report.compaction_porosity
        );
    }
    Ok(())
}
