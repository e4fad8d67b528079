//! Disks, one array per field (as LAMMPS keeps atoms).
//!
//! A disk is a cylinder of thickness t: m = ρ t π r², I = ½ m r² (`docs/model.md`,
//! "Disks").
//! Velocities stored here are the *fluctuations* about the affine field of the
//! cell (v = L·x + ṽ, ω = ω_affine + ω̃); the rotation θ is total.

use serde::{Deserialize, Serialize};

/// The disks of one cell. All vectors have the same length.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Particles {
    /// Centre positions (m), global frame; wrapped into the cell at each
    /// neighbour-list rebuild.
    pub pos: Vec<[f64; 2]>,
    /// Fluctuating velocity ṽ (m/s), at the half step.
    pub vel: Vec<[f64; 2]>,
    /// Fluctuating angular velocity ω̃ (rad/s), at the half step.
    pub ang_vel: Vec<f64>,
    /// Total rotation θ since the cell was made (rad, CCW positive), affine
    /// spin included.
    pub rot: Vec<f64>,
    /// Radius (m).
    pub radius: Vec<f64>,
    /// Mass (kg).
    pub mass: Vec<f64>,
    /// Moment of inertia about the axis (kg m²).
    pub inertia: Vec<f64>,
}

impl Particles {
    /// Disks at rest at `pos` with radii `radius`, density `density` (kg/m³)
    /// and out-of-plane thickness `thickness` (m).
    pub fn new(pos: Vec<[f64; 2]>, radius: Vec<f64>, density: f64, thickness: f64) -> Self {
        let n = pos.len();
        assert_eq!(n, radius.len());
        let mass: Vec<f64> = radius
            .iter()
            .map(|r| density * thickness * std::f64::consts::PI * r * r)
            .collect();
        let inertia = mass
            .iter()
            .zip(&radius)
            .map(|(m, r)| 0.5 * m * r * r)
            .collect();
        Self {
            pos,
            vel: vec![[0.0; 2]; n],
            ang_vel: vec![0.0; n],
            rot: vec![0.0; n],
            radius,
            mass,
            inertia,
        }
    }

    /// Number of disks.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no disks.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Recompute masses and inertias for a new density or thickness.
    pub fn set_density(&mut self, density: f64, thickness: f64) {
        for i in 0..self.len() {
            let r = self.radius[i];
            self.mass[i] = density * thickness * std::f64::consts::PI * r * r;
            self.inertia[i] = 0.5 * self.mass[i] * r * r;
        }
    }

    /// Keep only the disks for which `keep[i]` is true; returns the map from
    /// old to new index (`u32::MAX` for removed disks).
    pub fn retain(&mut self, keep: &[bool]) -> Vec<u32> {
        let mut map = vec![u32::MAX; self.len()];
        let mut n = 0usize;
        for i in 0..self.len() {
            if keep[i] {
                map[i] = n as u32;
                self.pos[n] = self.pos[i];
                self.vel[n] = self.vel[i];
                self.ang_vel[n] = self.ang_vel[i];
                self.rot[n] = self.rot[i];
                self.radius[n] = self.radius[i];
                self.mass[n] = self.mass[i];
                self.inertia[n] = self.inertia[i];
                n += 1;
            }
        }
        self.pos.truncate(n);
        self.vel.truncate(n);
        self.ang_vel.truncate(n);
        self.rot.truncate(n);
        self.radius.truncate(n);
        self.mass.truncate(n);
        self.inertia.truncate(n);
        map
    }

    /// Total solid area Σ π r² (m²).
    pub fn solid_area(&self) -> f64 {
        self.radius
            .iter()
            .map(|r| std::f64::consts::PI * r * r)
            .sum()
    }
}
