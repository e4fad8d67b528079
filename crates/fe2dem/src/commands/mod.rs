//! Command handlers, one module per command family.

pub mod bench;
pub mod lab;
pub mod rve;

use anyhow::Context;
use dem::Rve;
use dem::error::InputError;
use dem::material::{MaterialFile, key_line};
use std::path::Path;

/// A bad-input error (exit status 2): an impossible parameter or a malformed file.
#[derive(Debug)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

/// Exit status of an error: 2 for bad input, 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> i32 {
    for cause in e.chain() {
        if cause.is::<BadInput>() {
            return 2;
        }
        if let Some(ie) = cause.downcast_ref::<InputError>() {
            return if matches!(ie, InputError::Io { err, .. } if err.kind() != std::io::ErrorKind::NotFound)
            {
                1
            } else {
                2
            };
        }
        if cause.is::<clap::Error>() {
            return 2;
        }
    }
    1
}

/// Shorthand for a bad-input error.
pub fn bad(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(BadInput(msg.into()))
}

/// Read a material file; if it does not set `material.thickness`, adopt
/// `thickness` (the packing's) so that only an explicit mismatch is an error.
pub fn read_material(path: &Path, thickness: Option<f64>) -> anyhow::Result<MaterialFile> {
    let text = std::fs::read_to_string(path).map_err(|e| InputError::Io {
        source_name: path.display().to_string(),
        err: e,
    })?;
    let mut m = dem::material::parse_material_toml(&text, &path.display().to_string())?;
    if let Some(t) = thickness
        && key_line(&text, "material", "thickness").is_none()
    {
        m.material.thickness = t;
    }
    Ok(m)
}

/// Import a `.xyr` packing with `material` (default Table 1 values, the
/// file's thickness); `cement` bonds every overlapping pair instead of the
/// file's `bond` lines.
pub fn import_xyr(path: &Path, material: Option<&Path>, cement: bool) -> anyhow::Result<Rve> {
    let xyr = dem::io::read_xyr(path)?;
    let mat = match material {
        Some(m) => read_material(m, Some(xyr.thickness))?,
        None => {
            let mut m = MaterialFile::default();
            m.material.thickness = xyr.thickness;
            m
        }
    };
    Ok(dem::packing::rve_from_xyr(
        &xyr,
        mat.material,
        mat.dem,
        cement,
        &path.display().to_string(),
    )?)
}

/// Print a cell summary (what `rve info` shows).
pub fn print_summary(s: &dem::homogenize::Summary) {
    println!("particles:    {}", s.particles);
    println!("contacts:     {}", s.contacts);
    println!("bonds:        {}", s.bonds);
    println!("porosity:     {:.4}", s.porosity);
    println!("coordination: {:.3}", s.coordination);
    println!("rattlers:     {}", s.rattlers);
    println!(
        "stress (Pa, compression +): xx {:.4e}  yy {:.4e}  xy {:.4e}",
        s.stress[0][0], s.stress[1][1], s.stress[0][1]
    );
    println!("unbalanced:   {:.3e}", s.unbalanced);
    println!("thickness:    {} m", s.thickness);
    println!("cell:         {:?}", s.cell);
    println!(
        "broken bonds: tension {} shear {}",
        s.broken[0], s.broken[1]
    );
    println!("dt:           {:.3e} s", s.dt);
}

/// Load a packing: `.pack` (self-contained; `material` overrides its
/// settings) or `.xyr` (with `material`, default Table 1 values).
pub fn load_packing(path: &Path, material: Option<&Path>) -> anyhow::Result<Rve> {
    let is_xyr = path.extension().is_some_and(|e| e == "xyr");
    if is_xyr {
        import_xyr(path, material, false)
    } else {
        let mut rve = dem::packing::load_pack(path)?;
        if let Some(m) = material {
            let mat = read_material(m, Some(rve.material.thickness))?;
            if (mat.material.thickness - rve.material.thickness).abs() > 1e-12 {
                return Err(bad(format!(
                    "{}: material thickness {} m differs from the packing's {} m",
                    m.display(),
                    mat.material.thickness,
                    rve.material.thickness
                )));
            }
            rve.set_material(mat.material, mat.dem);
        }
        Ok(rve)
    }
    .with_context(|| format!("loading packing {}", path.display()))
}
