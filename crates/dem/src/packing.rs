//! Converting between a cell and its files: the `.xyr` exchange text
//! (`docs/cli.md`, "Packing text format v1", via [`crate::io::xyr`]) and the native, versioned,
//! self-contained `.pack` file (the whole [`Rve`] state, postcard-encoded and
//! zstd-compressed behind a magic and version header).

use crate::cell::PeriodicCell;
use crate::contacts::{PairState, canonical};
use crate::error::InputError;
use crate::frame::{self, FrameSpec};
use crate::io::xyr::{PairLine, XyrPacking};
use crate::material::{DemSettings, Material};
use crate::particles::Particles;
use crate::rve::Rve;
use nalgebra::Matrix2;
use std::path::Path;

/// First bytes of a `.pack` file.
pub const PACK_MAGIC: &[u8; 8] = b"FE2DEMPK";
/// Current `.pack` format version (3: the material's contact law and the
/// pairs' law state; versions 2, with length and checksum, and 1, without,
/// are still read, as bonded linear cells).
pub const PACK_VERSION: u32 = 3;

/// Build a cell from an imported packing. Contacts are detected from
/// overlaps (normal forces from δ); `bond` lines make bonded contacts (also
/// in tension) with strengths from `material`; shear forces come from the
/// `bond`/`contact` lines, else zero. With `cement`, every overlapping pair
/// is bonded instead of the `bond` lines.
pub fn rve_from_xyr(
    xyr: &XyrPacking,
    material: Material,
    dem: DemSettings,
    cement: bool,
    source: &str,
) -> Result<Rve, InputError> {
    let err = |reason: String| InputError::File {
        source: source.to_string(),
        reason,
    };
    if (material.thickness - xyr.thickness).abs() > 1e-12 * xyr.thickness {
        return Err(err(format!(
            "the packing's thickness {} m differs from the material's thickness {} m",
            xyr.thickness, material.thickness
        )));
    }
    let c = xyr.cell;
    let cell = PeriodicCell::new(Matrix2::new(c[0], c[1], c[2], c[3]));
    let pos = xyr.disks.iter().map(|d| [d[0], d[1]]).collect();
    let radius = xyr.disks.iter().map(|d| d[2]).collect();
    let parts = Particles::new(pos, radius, material.density, material.thickness);
    let mut rve = Rve::new(cell, parts, material, dem);
    rve.detect_contacts();
    if cement {
        rve.cement();
        return Ok(rve);
    }
    let apply = |line: &PairLine, bonded: bool, rve: &mut Rve| -> Result<(), InputError> {
        let (i, j, k) = canonical(line.i as u32, line.j as u32, line.k);
        // The shear force is given on the file's j; in canonical orientation it is on j too
        // unless the pair was swapped (then the force on the new j is its opposite).
        let sign = if (i as usize, j as usize) == (line.i, line.j) {
            1.0
        } else {
            -1.0
        };
        let p = match rve.pairs.find(i, j, k) {
            Some(p) => p,
            None => rve.insert_pair(i, j, k),
        };
        let (l, delta) = rve.geometry(p);
        if !bonded && delta <= 0.0 {
            return Err(err(format!(
                "contact {} {} {} {}: the disks do not overlap (gap {:.3e} m); an unbonded contact needs overlap",
                line.i, line.j, line.k[0], line.k[1], -delta
            )));
        }
        let d = (l[0] * l[0] + l[1] * l[1]).sqrt();
        let t = [-l[1] / d, l[0] / d];
        if bonded {
            rve.bond_pair(p);
        } else {
            rve.pairs.state[p] = PairState::Frictional;
        }
        let fs = sign * (line.fs[0] * t[0] + line.fs[1] * t[1]);
        rve.pairs.fs[p] = fs;
        rve.pairs.fn_[p] = rve.pairs.kn[p] * delta;
        if bonded && rve.material.law == crate::material::Law::ParallelBond {
            // A bond line's forces are the cement's (docs/cli.md, packing
            // text): the beam carries the shear force and, apart, the
            // tension; the contact part starts with no shear, inside its
            // Coulomb cone. (F_s^c, F̄_n, F̄_s, M̄), laws/parallel_bond.rs.
            rve.pairs.bond[p] = [0.0, rve.pairs.fn_[p].min(0.0), fs, 0.0];
        }
        Ok(())
    };
    for b in &xyr.bonds {
        apply(b, true, &mut rve)?;
    }
    for c in &xyr.contacts {
        apply(c, false, &mut rve)?;
    }
    rve.bonds_made = xyr.bonds.len() as u64;
    Ok(rve)
}

/// The exchange text of a cell: positions, radii, cell, bonds and unbonded
/// contacts with their shear forces (global frame, force on j).
pub fn rve_to_xyr(rve: &Rve, comments: Vec<String>) -> XyrPacking {
    let h = rve.cell.h;
    let mut out = XyrPacking {
        cell: [h[(0, 0)], h[(0, 1)], h[(1, 0)], h[(1, 1)]],
        thickness: rve.material.thickness,
        disks: (0..rve.len())
            .map(|i| {
                [
                    rve.parts.pos[i][0],
                    rve.parts.pos[i][1],
                    rve.parts.radius[i],
                ]
            })
            .collect(),
        bonds: Vec::new(),
        contacts: Vec::new(),
        comments,
    };
    for p in rve.pairs.active() {
        let (l, delta) = rve.geometry(p);
        // A frictional contact whose disks separated in the last move carries
        // the force of the previous positions; the next force pass removes it.
        // It has no meaning as an unbonded contact of these positions.
        if rve.pairs.state[p] == PairState::Frictional && delta <= 0.0 {
            continue;
        }
        let d = (l[0] * l[0] + l[1] * l[1]).sqrt();
        let t = [-l[1] / d, l[0] / d];
        let fs = rve.pairs.fs[p];
        let line = PairLine {
            i: rve.pairs.i[p] as usize,
            j: rve.pairs.j[p] as usize,
            k: rve.pairs.k[p],
            fs: [fs * t[0], fs * t[1]],
        };
        match rve.pairs.state[p] {
            PairState::Bonded => out.bonds.push(line),
            PairState::Frictional => out.contacts.push(line),
            PairState::Open => {}
        }
    }
    out
}

/// The `.pack` frame: magic, version, length, checksum (see [`crate::frame`]).
pub const PACK_FRAME: FrameSpec = FrameSpec {
    magic: PACK_MAGIC,
    version: PACK_VERSION,
    what: "fe2dem .pack file",
};

/// Largest uncompressed cell state read from a `.pack` (256 MiB, about a
/// million disks); a larger one is refused before it is inflated.
pub const PACK_MAX_BYTES: u64 = 256 << 20;

/// Encode a cell as `.pack` bytes: the checksummed frame around
/// zstd(postcard(Rve)).
pub fn encode_pack(rve: &Rve) -> Vec<u8> {
    let raw = postcard::to_allocvec(rve).expect("serialising plain data cannot fail");
    frame::encode(&PACK_FRAME, &raw, 3)
}

/// Decode `.pack` bytes, checking the frame (magic, version, checksum, size
/// cap), the state's consistency and the embedded `[material]` and `[dem]`
/// exactly as a material file's.
pub fn decode_pack(bytes: &[u8], source: &str) -> Result<Rve, InputError> {
    decode_pack_checked(bytes, source).map(|(rve, _)| rve)
}

/// [`decode_pack`], also telling whether the file carried a checksum (false
/// for a version-1 file, read unchecked).
pub fn decode_pack_checked(bytes: &[u8], source: &str) -> Result<(Rve, bool), InputError> {
    let err = |reason: String| InputError::File {
        source: source.to_string(),
        reason,
    };
    let d = frame::decode_accepting(&PACK_FRAME, &[2], bytes, PACK_MAX_BYTES).map_err(err)?;
    let rve: Result<Rve, _> = if d.version == PACK_VERSION {
        postcard::from_bytes(&d.payload)
    } else {
        crate::io::pack_v2::decode(&d.payload)
    };
    let rve = rve.map_err(|e| err(format!("corrupt packing data: {e}")))?;
    validate_embedded(&rve).map_err(err)?;
    Ok((rve, d.checked))
}

/// The checks of a cell read from a file: the embedded material and DEM
/// settings as a material file's, the state's consistency, and finite
/// derived quantities.
pub fn validate_embedded(rve: &Rve) -> Result<(), String> {
    rve.material
        .validate()
        .map_err(|(k, r)| format!("embedded `material.{k}` {r}"))?;
    rve.dem
        .validate()
        .map_err(|(k, r)| format!("embedded `dem.{k}` {r}"))?;
    rve.check_consistency()?;
    rve.check_derived()
}

/// Write a `.pack` file atomically (temporary file, then rename).
pub fn save_pack(rve: &Rve, path: &Path) -> Result<(), InputError> {
    let bytes = encode_pack(rve);
    let tmp = path.with_extension("pack.tmp");
    let io = |e| InputError::Io {
        source_name: path.display().to_string(),
        err: e,
    };
    if let Err(e) = std::fs::write(&tmp, bytes) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    std::fs::rename(&tmp, path).map_err(io)
}

/// Read a `.pack` file.
pub fn load_pack(path: &Path) -> Result<Rve, InputError> {
    let bytes = std::fs::read(path).map_err(|e| InputError::Io {
        source_name: path.display().to_string(),
        err: e,
    })?;
    decode_pack(&bytes, &path.display().to_string())
}
