//! The material table and DEM settings (`docs/cli.md`, "Material table").
//!
//! A material file is TOML with two optional tables, `[material]` and `[dem]`;
//! every key is optional and takes the default documented on its field. Unknown
//! tables or keys are errors ([`MaterialFile::from_toml_str`]): each carries
//! its TOML span or its key, which the front end places on a line of the file.
//!
//! ```toml
//! [material]
//! density = 2650.0          # kg/m3 (grain)
//! thickness = 0.1           # m, out of plane
//! contact_modulus = 88e9    # E_c (Pa): k_n = E_c * 2 r1 r2 / (r1 + r2)
//! stiffness_ratio = 0.8     # nu_c = k_t / k_n
//! friction_angle = 30.0     # degrees
//! normal_cohesion = 5e9     # C_n (Pa): a_n = C_n * min(r1, r2)^2 ; 0 = no bonds
//! shear_cohesion = 5e9      # C_t (Pa)
//! law = "bonded_linear"     # or "parallel_bond" (the bond_* keys below)
//! bond_radius = 1.0         # R_bar = bond_radius * min(r1, r2)
//! bond_modulus = 4e9        # E_bar (Pa): bond stiffness per area E_bar / (r1 + r2)
//! bond_stiffness_ratio = 0.8  # shear / normal bond stiffness
//! bond_tensile_strength = 1e8 # sigma_c (Pa)
//! bond_shear_strength = 1e8   # tau_c (Pa)
//! bond_strength_scatter = 0.0 # coefficient of variation of both strengths
//! [dem]
//! damping = 0.1             # local non-viscous damping coefficient
//! dt = 0.0                  # > 0: use it; 0: dt_safety * min sqrt(m / k_n)
//! dt_safety = 0.3
//! steps_per_strain = 1e5    # DEM steps per unit of max |grad du| (minimum 2)
//! ```
//!
//! Callers with their own TOML (case files that embed `[material]` and `[dem]`)
//! deserialise [`Material`] / [`DemSettings`] themselves and check them with
//! their `validate`.

use serde::{Deserialize, Serialize};

/// Grain and contact properties, the `[material]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// `density` — grain density ρ (kg/m³). A disk's mass is m = ρ t π r² and
    /// its moment of inertia I = ½ m r². Must be > 0. Default 2650.
    pub density: f64,
    /// `thickness` — out-of-plane thickness t of the cell (m); it enters the
    /// disk masses and divides the stress. Must be > 0. Default 0.1.
    pub thickness: f64,
    /// `contact_modulus` — contact modulus E_c (Pa): normal stiffness
    /// k_n = E_c · 2 r1 r2 / (r1 + r2) (N/m). Must be > 0. Default 88e9.
    pub contact_modulus: f64,
    /// `stiffness_ratio` — ν_c = k_t / k_n (dimensionless). Must be ≥ 0.
    /// Default 0.8.
    pub stiffness_ratio: f64,
    /// `friction_angle` — contact friction angle φ (degrees): Coulomb limit
    /// |F_t| ≤ F_n tan φ. Must be in [0, 90). Default 30.
    pub friction_angle: f64,
    /// `normal_cohesion` — normal bond strength C_n (Pa): a bond breaks in
    /// tension when −F_n > a_n = C_n · min(r1, r2)². 0 = no bonds. Must be ≥ 0.
    /// Default 5e9.
    pub normal_cohesion: f64,
    /// `shear_cohesion` — shear bond strength C_t (Pa): a bond breaks in shear
    /// when |F_t| > a_t + F_n tan φ, a_t = C_t · min(r1, r2)². Must be ≥ 0.
    /// Default 5e9.
    pub shear_cohesion: f64,
    /// `law` — the contact law: `"bonded_linear"` (the paper's, with
    /// `normal_cohesion` and `shear_cohesion`) or `"parallel_bond"` (a
    /// cement beam over a frictional contact, with the `bond_*` keys;
    /// `docs/model.md`, "Parallel bond"). Default `"bonded_linear"`.
    pub law: Law,
    /// `bond_radius` — parallel bond: radius multiplier λ̄, the bond's
    /// half-width R̄ = λ̄ min(r1, r2). Must be in (0, 1]. Default 1.
    pub bond_radius: f64,
    /// `bond_modulus` — parallel bond: modulus Ē_c (Pa), the bond's normal
    /// stiffness per unit area k̄_n = Ē_c / (r1 + r2). Must be > 0.
    /// Default 4e9.
    pub bond_modulus: f64,
    /// `bond_stiffness_ratio` — parallel bond: ν̄ = k̄_s / k̄_n. Must be ≥ 0.
    /// Default 0.8.
    pub bond_stiffness_ratio: f64,
    /// `bond_tensile_strength` — parallel bond: tensile strength σ̄_c (Pa)
    /// of the section, −F̄_n/A + |M̄| R̄/I ≤ σ̄_c. Must be ≥ 0. Default 1e8.
    pub bond_tensile_strength: f64,
    /// `bond_shear_strength` — parallel bond: shear strength τ̄_c (Pa),
    /// |F̄_s|/A ≤ τ̄_c. Must be ≥ 0. Default 1e8.
    pub bond_shear_strength: f64,
    /// `bond_strength_scatter` — parallel bond: coefficient of variation of
    /// both strengths; each bond draws σ̄_c (1 + c z₁) and τ̄_c (1 + c z₂),
    /// z normal and fixed by the pair (cut at 0). Must be in [0, 1].
    /// Default 0 (every bond the same).
    pub bond_strength_scatter: f64,
}

/// The contact law of a material (`[material] law`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Law {
    /// The bonded linear law (`docs/model.md`, "Contact law").
    #[default]
    BondedLinear,
    /// The parallel bond (`docs/model.md`, "Parallel bond").
    ParallelBond,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            density: 2650.0,
            thickness: 0.1,
            contact_modulus: 88e9,
            stiffness_ratio: 0.8,
            friction_angle: 30.0,
            normal_cohesion: 5e9,
            shear_cohesion: 5e9,
            law: Law::BondedLinear,
            bond_radius: 1.0,
            bond_modulus: 4e9,
            bond_stiffness_ratio: 0.8,
            bond_tensile_strength: 1e8,
            bond_shear_strength: 1e8,
            bond_strength_scatter: 0.0,
        }
    }
}

/// Integration settings of the DEM cell, the `[dem]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DemSettings {
    /// `damping` — Cundall local non-viscous damping coefficient
    /// (dimensionless), on the fluctuating velocities, per component:
    /// a ← a (1 − damping · sign(a (v + a dt/2))). Must be in [0, 1).
    /// Default 0.1.
    pub damping: f64,
    /// `dt` — time step (s). > 0: use it; 0: automatic,
    /// dt = dt_safety · min over disks of √(m / k_n). Must be ≥ 0. Default 0.
    pub dt: f64,
    /// `dt_safety` — safety factor of the automatic time step
    /// (dimensionless). Must be in (0, 1]. Default 0.3.
    pub dt_safety: f64,
    /// `steps_per_strain` — DEM steps per unit strain: a deformation increment
    /// ∇Δu is applied over n = max(⌊steps_per_strain · max|∇Δu_ij|⌋, 2) steps.
    /// Must be in [1, 1e12]. Default 1e5.
    pub steps_per_strain: f64,
}

impl Default for DemSettings {
    fn default() -> Self {
        DemSettings {
            damping: 0.1,
            dt: 0.0,
            dt_safety: 0.3,
            steps_per_strain: 1e5,
        }
    }
}

/// A material file: both tables optional, each with its defaults.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaterialFile {
    /// The `[material]` table.
    pub material: Material,
    /// The `[dem]` table.
    pub dem: DemSettings,
}

/// Checks a value is finite and satisfies `ok`; `what` describes the range.
fn check(
    key: &'static str,
    value: f64,
    ok: bool,
    what: &str,
) -> Result<(), (&'static str, String)> {
    if !value.is_finite() {
        Err((key, format!("must be a finite number, found {value:?}")))
    } else if !ok {
        Err((key, format!("must be {what}, found {value:?}")))
    } else {
        Ok(())
    }
}

impl Material {
    /// Checks every value's range. On failure returns the (bare) key and the
    /// reason, e.g. `("density", "must be > 0 (kg/m³), found -1")`.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let m = self;
        check("density", m.density, m.density > 0.0, "> 0 (kg/m³)")?;
        check("thickness", m.thickness, m.thickness > 0.0, "> 0 (m)")?;
        check(
            "contact_modulus",
            m.contact_modulus,
            m.contact_modulus > 0.0,
            "> 0 (Pa)",
        )?;
        check(
            "stiffness_ratio",
            m.stiffness_ratio,
            m.stiffness_ratio >= 0.0,
            ">= 0",
        )?;
        check(
            "friction_angle",
            m.friction_angle,
            (0.0..90.0).contains(&m.friction_angle),
            "in [0, 90) degrees",
        )?;
        check(
            "normal_cohesion",
            m.normal_cohesion,
            m.normal_cohesion >= 0.0,
            ">= 0 (Pa)",
        )?;
        check(
            "shear_cohesion",
            m.shear_cohesion,
            m.shear_cohesion >= 0.0,
            ">= 0 (Pa)",
        )?;
        check(
            "bond_radius",
            m.bond_radius,
            m.bond_radius > 0.0 && m.bond_radius <= 1.0,
            "in (0, 1]",
        )?;
        check(
            "bond_modulus",
            m.bond_modulus,
            m.bond_modulus > 0.0,
            "> 0 (Pa)",
        )?;
        check(
            "bond_stiffness_ratio",
            m.bond_stiffness_ratio,
            m.bond_stiffness_ratio >= 0.0,
            ">= 0",
        )?;
        check(
            "bond_tensile_strength",
            m.bond_tensile_strength,
            m.bond_tensile_strength >= 0.0,
            ">= 0 (Pa)",
        )?;
        check(
            "bond_shear_strength",
            m.bond_shear_strength,
            m.bond_shear_strength >= 0.0,
            ">= 0 (Pa)",
        )?;
        check(
            "bond_strength_scatter",
            m.bond_strength_scatter,
            (0.0..=1.0).contains(&m.bond_strength_scatter),
            "in [0, 1]",
        )?;
        Ok(())
    }

    /// tan φ, the friction coefficient (φ = `friction_angle` in degrees).
    pub fn tan_phi(&self) -> f64 {
        self.friction_angle.to_radians().tan()
    }
}

impl DemSettings {
    /// Checks every value's range. On failure returns the (bare) key and the
    /// reason, e.g. `("damping", "must be in [0, 1), found 1")`.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let d = self;
        check(
            "damping",
            d.damping,
            (0.0..1.0).contains(&d.damping),
            "in [0, 1)",
        )?;
        check("dt", d.dt, d.dt >= 0.0, ">= 0 (s; 0 = automatic)")?;
        check(
            "dt_safety",
            d.dt_safety,
            d.dt_safety > 0.0 && d.dt_safety <= 1.0,
            "in (0, 1]",
        )?;
        check(
            "steps_per_strain",
            d.steps_per_strain,
            (1.0..=1e12).contains(&d.steps_per_strain),
            "in [1, 1e12]",
        )?;
        Ok(())
    }
}

impl MaterialFile {
    /// Validates both tables; on failure returns the key with its table
    /// (`"material.density"`) and the reason.
    pub fn validate(&self) -> Result<(), (String, String)> {
        self.material
            .validate()
            .map_err(|(k, r)| (format!("material.{k}"), r))?;
        self.dem
            .validate()
            .map_err(|(k, r)| (format!("dem.{k}"), r))?;
        Ok(())
    }
}

/// Why a material file's text was refused ([`MaterialFile::from_toml_str`]).
#[derive(Debug)]
pub enum MaterialFileError {
    /// TOML syntax, an unknown key or a wrong type (with the span of the
    /// offending text).
    Toml(toml::de::Error),
    /// A value out of range: its table (`material` or `dem`), bare key and
    /// the reason.
    Value {
        /// `material` or `dem`.
        table: &'static str,
        /// The bare key, e.g. `density`.
        key: &'static str,
        /// What is wrong, in plain words.
        reason: String,
    },
}

impl std::fmt::Display for MaterialFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MaterialFileError::Toml(e) => write!(f, "{}", e.message().trim()),
            MaterialFileError::Value { table, key, reason } => {
                write!(f, "key `{table}.{key}`: {reason}")
            }
        }
    }
}

impl std::error::Error for MaterialFileError {}

impl MaterialFile {
    /// Parses and validates a material file's text. Errors carry the TOML
    /// error's span or the key; placing them on a line of the file is the
    /// front end's job (the CLI's messages name the file, key and line).
    pub fn from_toml_str(text: &str) -> Result<MaterialFile, MaterialFileError> {
        let file: MaterialFile = toml::from_str(text).map_err(MaterialFileError::Toml)?;
        if let Err((key, reason)) = file.material.validate() {
            return Err(MaterialFileError::Value {
                table: "material",
                key,
                reason,
            });
        }
        if let Err((key, reason)) = file.dem.validate() {
            return Err(MaterialFileError::Value {
                table: "dem",
                key,
                reason,
            });
        }
        Ok(file)
    }
}
