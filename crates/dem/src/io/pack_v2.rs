//! The cell state of `.pack` version 2 (and 1): the layout before the
//! contact law became a material key (`[material] law`) and pairs kept a
//! law state. Read only, converted to the current [`Rve`] with the bonded
//! linear law and zero law state, which is what those cells ran.

use crate::cell::PeriodicCell;
use crate::contacts::{BondBreaks, PairState, Pairs};
use crate::material::{DemSettings, Material};
use crate::neighbor::Verlet;
use crate::particles::Particles;
use crate::rve::Rve;
use serde::Deserialize;

#[derive(Deserialize)]
struct MaterialV2 {
    density: f64,
    thickness: f64,
    contact_modulus: f64,
    stiffness_ratio: f64,
    friction_angle: f64,
    normal_cohesion: f64,
    shear_cohesion: f64,
}

#[derive(Deserialize)]
struct PairsV2 {
    i: Vec<u32>,
    j: Vec<u32>,
    k: Vec<[i32; 2]>,
    kn: Vec<f64>,
    kt: Vec<f64>,
    state: Vec<PairState>,
    fn_: Vec<f64>,
    fs: Vec<f64>,
    an: Vec<f64>,
    at: Vec<f64>,
}

#[derive(Deserialize)]
struct RveV2 {
    cell: PeriodicCell,
    parts: Particles,
    pairs: PairsV2,
    verlet: Verlet,
    material: MaterialV2,
    dem: DemSettings,
    dt: f64,
    steps: u64,
    breaks: BondBreaks,
    breaks_mark: BondBreaks,
    bonds_made: u64,
}

/// Decodes a version-2 (or 1) payload.
pub(crate) fn decode(payload: &[u8]) -> Result<Rve, postcard::Error> {
    let v: RveV2 = postcard::from_bytes(payload)?;
    let m = v.material;
    let n = v.pairs.i.len();
    Ok(Rve {
        cell: v.cell,
        parts: v.parts,
        pairs: Pairs {
            i: v.pairs.i,
            j: v.pairs.j,
            k: v.pairs.k,
            kn: v.pairs.kn,
            kt: v.pairs.kt,
            state: v.pairs.state,
            fn_: v.pairs.fn_,
            fs: v.pairs.fs,
            an: v.pairs.an,
            at: v.pairs.at,
            bond: vec![[0.0; 4]; n],
        },
        verlet: v.verlet,
        material: Material {
            density: m.density,
            thickness: m.thickness,
            contact_modulus: m.contact_modulus,
            stiffness_ratio: m.stiffness_ratio,
            friction_angle: m.friction_angle,
            normal_cohesion: m.normal_cohesion,
            shear_cohesion: m.shear_cohesion,
            ..Material::default()
        },
        dem: v.dem,
        dt: v.dt,
        steps: v.steps,
        breaks: v.breaks,
        breaks_mark: v.breaks_mark,
        bonds_made: v.bonds_made,
    })
}
