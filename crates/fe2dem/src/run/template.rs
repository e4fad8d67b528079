//! The template cell of a run: loaded from the case's `[cell] packing`
//! with its `[material]` and `[dem]`, then consolidated to σ3 if asked.

use super::log::Log;
use crate::case::Case;
use crate::error::BadInput;
use crate::packing::{PackingFormat, import_xyr_with, load_packing, packing_format};
use dem::Rve;
use std::path::Path;
use std::time::Instant;

/// Load the cell named by the case with the case's `[material]` and
/// `[dem]` (not consolidated yet). An `.xyr` packing is imported with the
/// case's material, so that its contact forces are those of that material.
pub(crate) fn load_template(case: &Case, base: &Path) -> anyhow::Result<Rve> {
    let Some(cell) = &case.cell else {
        return Err(BadInput("the case has no [cell] table".into()).into());
    };
    let spec = &cell.packing;
    let mut rve = if spec == crate::assets::BUILTIN_CELL {
        crate::assets::reference_cell()?
    } else {
        let p = base.join(spec);
        if !p.exists() {
            return Err(BadInput(format!("[cell] packing: {} does not exist", p.display())).into());
        }
        match packing_format(&p)? {
            PackingFormat::Xyr if case.material.is_some() || case.dem.is_some() => {
                import_xyr_with(&p, case.material, case.dem)?
            }
            _ => load_packing(&p, None)?,
        }
    };
    let mut mat = rve.material;
    let mut dem_settings = rve.dem;
    if let Some(m) = case.material {
        mat = m;
    }
    if let Some(d) = case.dem {
        dem_settings = d;
    }
    if (mat.thickness - rve.material.thickness).abs() > 1e-12 {
        return Err(BadInput(format!(
            "[material] thickness {} m differs from the packing's {} m",
            mat.thickness, rve.material.thickness
        ))
        .into());
    }
    let cohesion_changed = mat.normal_cohesion != rve.material.normal_cohesion
        || mat.shear_cohesion != rve.material.shear_cohesion;
    rve.set_material(mat, dem_settings);
    if cohesion_changed {
        rve.set_cohesion(mat.normal_cohesion, mat.shear_cohesion);
    }
    rve.check_derived().map_err(|e| {
        BadInput(format!(
            "[cell] packing {spec} with the case's [material] and [dem]: {e}"
        ))
    })?;
    Ok(rve)
}

/// Bring the template cell to σ3 if the case asks.
pub(crate) fn consolidate(case: &Case, rve: &mut Rve, log: &mut Log) -> anyhow::Result<()> {
    if case.cell.as_ref().is_some_and(|c| c.consolidate) {
        let s3 = case.loading.confining_pressure;
        let mut st = dem::Stepper::new();
        let settings = dem::control::ServoSettings {
            tol_unbalanced: 1e-3,
            ..Default::default()
        };
        let t = Instant::now();
        let rep = dem::control::isotropic(rve, &mut st, s3, settings)
            .map_err(|e| anyhow::anyhow!("consolidating the cell to sigma3 = {s3:e} Pa: {e}"))?;
        log.line(&format!(
            "cell consolidated to sigma3 = {s3:e} Pa: {:?} ({:.1} s)",
            rep,
            t.elapsed().as_secs_f64()
        ));
    }
    rve.mark_increment();
    Ok(())
}
