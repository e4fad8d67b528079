//! Reading packings and material files for the commands and the run:
//! `.pack` or `.xyr` told apart by content, a material file's thickness
//! adopted from the packing unless it sets one.

use crate::error::bad;
use crate::toml_lines::key_line;
use anyhow::Context;
use dem::Rve;
use dem::error::InputError;
use dem::material::MaterialFile;
use std::path::Path;

/// Read a material file; if it does not set `material.thickness`, adopt
/// `thickness` (the packing's) so that only an explicit mismatch is an error.
pub fn read_material(path: &Path, thickness: Option<f64>) -> anyhow::Result<MaterialFile> {
    let text = dem::error::read_text(path)?;
    let mut m = crate::toml_lines::parse_material_toml(&text, &path.display().to_string())?;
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
    let text = dem::error::read_text(path)?;
    let xyr = dem::io::parse_xyr(&text, &path.display().to_string())?;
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

/// Import a `.xyr` packing with the given material and DEM settings
/// (defaults where absent; without a material, the file's thickness).
pub fn import_xyr_with(
    path: &Path,
    material: Option<dem::Material>,
    dem_settings: Option<dem::DemSettings>,
) -> anyhow::Result<Rve> {
    let name = path.display().to_string();
    let text = dem::error::read_text(path)?;
    let xyr = dem::io::parse_xyr(&text, &name)?;
    let mat = material.unwrap_or(dem::Material {
        thickness: xyr.thickness,
        ..Default::default()
    });
    Ok(dem::packing::rve_from_xyr(
        &xyr,
        mat,
        dem_settings.unwrap_or_default(),
        false,
        &name,
    )?)
}

/// What a packing file holds, told by its first bytes (not its name).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PackingFormat {
    /// The native binary `.pack`.
    Pack,
    /// The packing text `.xyr`.
    Xyr,
}

/// The format of the packing at `path`, from its content: the `.pack`
/// magic, or the `.xyr` version line (after an optional byte-order mark).
pub fn packing_format(path: &Path) -> anyhow::Result<PackingFormat> {
    let name = path.display().to_string();
    if path.is_dir() {
        return Err(bad(format!("{name}: is a directory, not a packing file")));
    }
    let mut head = [0u8; 64];
    let n = {
        use std::io::Read;
        let mut f = std::fs::File::open(path).map_err(|err| InputError::Io {
            source_name: name.clone(),
            err,
        })?;
        let mut n = 0;
        while n < head.len() {
            match f.read(&mut head[n..]) {
                Ok(0) => break,
                Ok(k) => n += k,
                Err(err) => {
                    return Err(InputError::Io {
                        source_name: name.clone(),
                        err,
                    }
                    .into());
                }
            }
        }
        n
    };
    let head = &head[..n];
    if head.starts_with(dem::packing::PACK_MAGIC) {
        return Ok(PackingFormat::Pack);
    }
    let text = head.strip_prefix(&[0xef, 0xbb, 0xbf]).unwrap_or(head);
    if text.starts_with(b"# fe2dem packing text") {
        return Ok(PackingFormat::Xyr);
    }
    Err(bad(format!(
        "{name}: neither a .pack file (magic `FE2DEMPK`) nor a packing text (first line `{}`)",
        dem::io::xyr::XYR_VERSION_LINE
    )))
}

/// Read a `.pack` file; a version-1 file (no checksum) is read with a
/// warning on stderr, once per file.
pub fn read_pack(path: &Path) -> anyhow::Result<Rve> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|err| InputError::Io {
        source_name: name.clone(),
        err,
    })?;
    let (rve, checked) = dem::packing::decode_pack_checked(&bytes, &name)?;
    if !checked {
        static WARNED: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
        let mut w = WARNED.lock().unwrap_or_else(|e| e.into_inner());
        if !w.contains(&name) {
            eprintln!(
                "warning: {name}: a version-1 .pack without a checksum, read unchecked; `fe2dem rve upgrade {name}` rewrites it with one"
            );
            w.push(name);
        }
    }
    Ok(rve)
}

/// Load a packing: `.pack` (self-contained; `material` overrides its
/// settings) or `.xyr` (with `material`, default Table 1 values), told
/// apart by content. Every derived quantity must be finite.
pub fn load_packing(path: &Path, material: Option<&Path>) -> anyhow::Result<Rve> {
    let rve = match packing_format(path)? {
        PackingFormat::Xyr => import_xyr(path, material, false),
        PackingFormat::Pack => (|| {
            let mut rve = read_pack(path)?;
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
        })(),
    }
    .with_context(|| format!("loading packing {}", path.display()))?;
    rve.check_derived().map_err(|e| {
        bad(format!(
            "{}{}: {e}",
            path.display(),
            material
                .map(|m| format!(" with {}", m.display()))
                .unwrap_or_default()
        ))
    })?;
    Ok(rve)
}
