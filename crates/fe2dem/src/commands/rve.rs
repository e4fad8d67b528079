//! `fe2dem rve import | export | info` (and dispatch of the lab commands).

use super::{lab, load_packing, read_material};
use crate::cli::RveCommand;
use dem::homogenize;
use dem::material::MaterialFile;

/// Run an `rve` subcommand.
pub fn run(cmd: RveCommand) -> anyhow::Result<()> {
    match cmd {
        RveCommand::Import {
            file,
            material,
            cement,
            out,
        } => {
            let xyr = dem::io::read_xyr(&file)?;
            let mat = match &material {
                Some(m) => read_material(m, Some(xyr.thickness))?,
                None => {
                    let mut m = MaterialFile::default();
                    m.material.thickness = xyr.thickness;
                    m
                }
            };
            let rve = dem::packing::rve_from_xyr(
                &xyr,
                mat.material,
                mat.dem,
                cement,
                &file.display().to_string(),
            )?;
            dem::packing::save_pack(&rve, &out)?;
            print_summary(&homogenize::summary(&rve));
            Ok(())
        }
        RveCommand::Export { file, out } => {
            let rve = load_packing(&file, None)?;
            let xyr = dem::packing::rve_to_xyr(
                &rve,
                vec![format!("exported by fe2dem {}", env!("CARGO_PKG_VERSION"))],
            );
            dem::io::write_xyr_file(&out, &xyr)?;
            Ok(())
        }
        RveCommand::Info {
            file,
            material,
            json,
        } => {
            let rve = load_packing(&file, material.as_deref())?;
            let s = homogenize::summary(&rve);
            if json {
                println!("{}", serde_json::to_string(&s)?);
            } else {
                print_summary(&s);
            }
            Ok(())
        }
        RveCommand::Prepare(a) => lab::prepare(a),
        RveCommand::Test(t) => lab::test(t),
        RveCommand::Envelope(a) => lab::envelope(a),
        RveCommand::Plot {
            file,
            material,
            out,
        } => plot(&file, material.as_deref(), &out),
    }
}

/// `rve plot`: force chains and compressive/tensile contact-normal roses.
fn plot(
    file: &std::path::Path,
    material: Option<&std::path::Path>,
    out: &std::path::Path,
) -> anyhow::Result<()> {
    let rve = load_packing(file, material)?;
    for f in crate::output::plot::cell_pictures(out, &rve)? {
        println!("wrote {}", f.display());
    }
    Ok(())
}

fn print_summary(s: &homogenize::Summary) {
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
