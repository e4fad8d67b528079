//! `fe2dem rve import | export | info` (and dispatch of the lab commands).

use super::{lab, load_packing, print_summary};
use clap::Subcommand;
use dem::homogenize;
use std::path::PathBuf;

/// `fe2dem rve …`
#[derive(Debug, Subcommand)]
pub enum RveCommand {
    /// Import a `.xyr` text packing into a native `.pack`.
    Import {
        /// The `.xyr` file.
        file: PathBuf,
        /// Material and DEM settings (TOML).
        #[arg(long)]
        material: Option<PathBuf>,
        /// Bond every overlapping pair instead of reading `bond` lines.
        #[arg(long)]
        cement: bool,
        /// The `.pack` to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Rewrite `.pack` files in the current format (with a checksum), in place.
    Upgrade {
        /// The `.pack` files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Export a `.pack` as `.xyr` text.
    Export {
        /// The `.pack` file.
        file: PathBuf,
        /// The `.xyr` to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Print particles, contacts, bonds, porosity, coordination, stress.
    Info {
        /// A `.pack` or `.xyr` file.
        file: PathBuf,
        /// Material for a `.xyr` file.
        #[arg(long)]
        material: Option<PathBuf>,
        /// One JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Prepare a dual-porosity cell (paper §2.1.2).
    Prepare(lab::PrepareArgs),
    /// Single-cell laboratory tests.
    #[command(subcommand)]
    Test(lab::TestCommand),
    /// A series of drained biaxial tests and the fitted yield envelope.
    Envelope(lab::EnvelopeArgs),
    /// Force chains and contact-normal roses (PNG).
    Plot {
        /// A `.pack` or `.xyr` file.
        file: PathBuf,
        /// Material for a `.xyr` file.
        #[arg(long)]
        material: Option<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Run an `rve` subcommand.
pub fn run(cmd: RveCommand) -> anyhow::Result<()> {
    match cmd {
        RveCommand::Import {
            file,
            material,
            cement,
            out,
        } => {
            let rve = super::import_xyr(&file, material.as_deref(), cement)?;
            dem::packing::save_pack(&rve, &out)?;
            print_summary(&homogenize::summary(&rve));
            Ok(())
        }
        RveCommand::Upgrade { files } => {
            for f in files {
                if super::packing_format(&f)? != super::PackingFormat::Pack {
                    return Err(super::bad(format!("{}: not a .pack file", f.display())));
                }
                let bytes = std::fs::read(&f).map_err(|err| dem::error::InputError::Io {
                    source_name: f.display().to_string(),
                    err,
                })?;
                let (rve, checked) =
                    dem::packing::decode_pack_checked(&bytes, &f.display().to_string())?;
                dem::packing::save_pack(&rve, &f)?;
                println!(
                    "{}: {} as .pack version {}",
                    f.display(),
                    if checked { "rewritten" } else { "upgraded" },
                    dem::packing::PACK_VERSION
                );
            }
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
