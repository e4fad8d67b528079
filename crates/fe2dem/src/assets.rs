//! The data shipped inside the binary: the built-in reference cell
//! (`assets/yade-rve-A/`, its README says what it is).

use dem::Rve;

/// The YADE reference type-A cell (691 disks, 1155 bonds) and its material,
/// built into the binary so that the demo and `bench dem` run anywhere.
const REFERENCE_XYR: &str = include_str!("../assets/yade-rve-A/packing.xyr");
const REFERENCE_MATERIAL: &str = include_str!("../assets/yade-rve-A/material.toml");

/// The name of the built-in cell in a case's `[cell] packing`.
pub const BUILTIN_CELL: &str = "builtin:yade-rve-A";

/// The built-in reference cell.
pub fn reference_cell() -> anyhow::Result<Rve> {
    let xyr = dem::io::parse_xyr(REFERENCE_XYR, "reference packing.xyr")?;
    let mat =
        crate::toml_lines::parse_material_toml(REFERENCE_MATERIAL, "reference material.toml")?;
    Ok(dem::packing::rve_from_xyr(
        &xyr,
        mat.material,
        mat.dem,
        false,
        "reference packing.xyr",
    )?)
}

#[cfg(test)]
mod tests {
    use super::{REFERENCE_MATERIAL, REFERENCE_XYR};

    /// The shipped copy is the `dem` crate's YADE reference data, byte for
    /// byte: the built-in cell is the one the physics tests check.
    #[test]
    fn builtin_cell_matches_the_dem_reference_data() {
        let dir =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../dem/tests/data/yade-rve-A");
        for (name, shipped) in [
            ("packing.xyr", REFERENCE_XYR),
            ("material.toml", REFERENCE_MATERIAL),
        ] {
            let reference = std::fs::read_to_string(dir.join(name)).unwrap();
            assert!(
                reference == shipped,
                "assets/yade-rve-A/{name} differs from {}",
                dir.display()
            );
        }
    }
}
