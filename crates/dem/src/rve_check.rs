//! The checks of a cell state read from a file or derived from its
//! material: invariants of the arrays, finite values, a cell large enough
//! for its disks, finite stiffnesses, forces and stress.

use crate::rve::{MAX_BINS, Rve};

impl Rve {
    /// Check the invariants of a state read from a file: array lengths, indices,
    /// finite values, positive radii and cell area. Returns the reason on failure.
    pub fn check_consistency(&self) -> Result<(), String> {
        let n = self.parts.len();
        let p = &self.parts;
        if [
            p.vel.len(),
            p.ang_vel.len(),
            p.rot.len(),
            p.radius.len(),
            p.mass.len(),
            p.inertia.len(),
        ]
        .iter()
        .any(|&l| l != n)
        {
            return Err("particle arrays of different lengths".into());
        }
        let q = &self.pairs;
        let np = q.len();
        if [
            q.j.len(),
            q.k.len(),
            q.kn.len(),
            q.kt.len(),
            q.state.len(),
            q.fn_.len(),
            q.fs.len(),
            q.an.len(),
            q.at.len(),
            q.bond.len(),
        ]
        .iter()
        .any(|&l| l != np)
        {
            return Err("pair arrays of different lengths".into());
        }
        if q.i.iter().chain(&q.j).any(|&x| x as usize >= n) {
            return Err("a pair refers to a disk that does not exist".into());
        }
        if p.radius.iter().any(|r| !(r.is_finite() && *r > 0.0)) {
            return Err("a disk has a non-positive or non-finite radius".into());
        }
        if p.pos
            .iter()
            .flatten()
            .chain(p.vel.iter().flatten())
            .chain(&p.ang_vel)
            .chain(&p.rot)
            .any(|v| !v.is_finite())
        {
            return Err("a disk has a non-finite position or velocity".into());
        }
        let v = &self.verlet;
        if !(v.pos_ref.is_empty() || v.pos_ref.len() == n)
            || !(v.skin.is_finite() && v.skin >= 0.0)
            || v.pos_ref.iter().flatten().any(|x| !x.is_finite())
        {
            return Err("the neighbour-list state does not match the disks".into());
        }
        let area = self.cell.area();
        if area.is_nan() || area <= 0.0 || self.cell.h.iter().any(|v| !v.is_finite()) {
            return Err("the cell matrix is degenerate or non-finite".into());
        }
        if self.cell.vel_grad.iter().any(|v| !v.is_finite())
            || self.cell.vel_grad.abs().max() * self.dt > 1e-2
        {
            return Err(
                "the cell's velocity gradient is not finite, or strains it by more than 1 % per DEM step"
                    .into(),
            );
        }
        // The neighbour search needs the cell taller than 4 r_max along
        // each axis (no disk meets its own image) and at most MAX_BINS bins
        // of the cut-off 2 r_max + skin.
        let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
        let heights = self.cell.perpendicular_heights();
        if n > 0 && !heights.iter().all(|h| h.is_finite() && *h > 4.0 * r_max) {
            return Err(format!(
                "the cell (heights {:e}, {:e} m) is too small for its largest disk (r {r_max:e} m): a disk would touch its own image",
                heights[0], heights[1]
            ));
        }
        let cut = 2.0 * r_max + self.verlet.skin;
        let bins = (heights[0] / cut).floor() * (heights[1] / cut).floor();
        if n > 0 && (bins.is_nan() || bins > MAX_BINS) {
            return Err(format!(
                "the cell is {bins:e} neighbour bins of its largest disk, above {MAX_BINS:e}: a cell this large for its disks is not supported"
            ));
        }
        if q.k.iter().flatten().any(|k| k.unsigned_abs() > 1 << 20) {
            return Err("a pair has an image shift beyond 2^20 cells".into());
        }
        if self.dt.is_nan() || self.dt <= 0.0 || !self.dt.is_finite() {
            return Err(format!("the time step {} is not positive", self.dt));
        }
        Ok(())
    }

    /// Checks the quantities derived from the state and the material: disk
    /// masses, pair stiffnesses, forces, bond strengths, the time step and
    /// the homogenised stress must be finite. The message names the likely
    /// source (a material value too large, or a damaged state).
    pub fn check_derived(&self) -> Result<(), String> {
        let m = &self.material;
        let p = &self.parts;
        if p.mass
            .iter()
            .chain(&p.inertia)
            .any(|v| !(v.is_finite() && *v > 0.0))
        {
            return Err(format!(
                "a disk mass or moment of inertia is not a positive finite number (material.density = {:e}, material.thickness = {:e})",
                m.density, m.thickness
            ));
        }
        let q = &self.pairs;
        if q.kn.iter().chain(&q.kt).any(|v| !v.is_finite()) {
            return Err(format!(
                "a contact stiffness is not finite (material.contact_modulus = {:e}, material.stiffness_ratio = {:e})",
                m.contact_modulus, m.stiffness_ratio
            ));
        }
        if q.an.iter().chain(&q.at).any(|v| !v.is_finite()) {
            return Err(format!(
                "a bond strength is not finite (material.normal_cohesion = {:e}, material.shear_cohesion = {:e})",
                m.normal_cohesion, m.shear_cohesion
            ));
        }
        if q.fn_.iter().chain(&q.fs).any(|v| !v.is_finite()) {
            return Err(format!(
                "a contact force is not finite (material.contact_modulus = {:e})",
                m.contact_modulus
            ));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(format!(
                "the time step {:e} s is not a positive finite number (dem.dt = {:e}, dem.dt_safety = {:e}, material.contact_modulus = {:e})",
                self.dt, self.dem.dt, self.dem.dt_safety, m.contact_modulus
            ));
        }
        let s = crate::homogenize::stress(self);
        if s.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "the cell's stress is not finite: the contact forces overflow (material.contact_modulus = {:e})",
                m.contact_modulus
            ));
        }
        Ok(())
    }
}
