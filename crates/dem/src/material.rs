//! The material table and DEM settings (`docs/cli.md`, "Material table").
//!
//! A material file is TOML with two optional tables, `[material]` and `[dem]`;
//! every key is optional and takes the default documented on its field. Unknown
//! tables or keys are errors, and every error names the key and its line.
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
//! deserialise [`Material`] / [`DemSettings`] themselves and use
//! [`toml_error`], [`key_line`] and [`key_error`] to report problems with the
//! same line numbers.

use crate::error::InputError;
use serde::{Deserialize, Serialize};
use std::path::Path;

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

/// Parses a material file's text. `source` names it in error messages.
pub fn parse_material_toml(text: &str, source: &str) -> Result<MaterialFile, InputError> {
    let file: MaterialFile = toml::from_str(text).map_err(|e| toml_error(text, source, &e))?;
    if let Err((key, reason)) = file.material.validate() {
        return Err(key_error(text, source, "material", key, reason));
    }
    if let Err((key, reason)) = file.dem.validate() {
        return Err(key_error(text, source, "dem", key, reason));
    }
    Ok(file)
}

/// Reads and parses a material file.
pub fn load_material_file(path: &Path) -> Result<MaterialFile, InputError> {
    let text = crate::error::read_text(path)?;
    parse_material_toml(&text, &path.display().to_string())
}

/// Splits a TOML key path (`a . "b".c`) into its parts, unquoted.
fn key_parts(s: &str) -> Vec<String> {
    s.split('.')
        .map(|p| {
            let p = p.trim();
            let unquoted = p
                .strip_prefix('"')
                .and_then(|q| q.strip_suffix('"'))
                .or_else(|| p.strip_prefix('\'').and_then(|q| q.strip_suffix('\'')));
            unquoted.unwrap_or(p).to_string()
        })
        .collect()
}

/// What one line of TOML is, for locating keys (a light scan, not a parser).
enum LineKind {
    /// A `[table]` or `[[array]]` header, with the table's path.
    Header(Vec<String>),
    /// A `key = value` line, with the key's path (relative to the table).
    Key(Vec<String>),
    /// Anything else.
    Other,
}

fn classify(line: &str) -> LineKind {
    let t = line.trim_start();
    if let Some(rest) = t.strip_prefix('[') {
        let rest = rest.strip_prefix('[').unwrap_or(rest);
        if let Some(end) = rest.find(']') {
            return LineKind::Header(key_parts(&rest[..end]));
        }
        return LineKind::Other;
    }
    if t.is_empty() || t.starts_with('#') {
        return LineKind::Other;
    }
    match t.find('=') {
        Some(eq) if !t[..eq].trim().is_empty() => LineKind::Key(key_parts(&t[..eq])),
        _ => LineKind::Other,
    }
}

fn table_path(table: &str) -> Vec<String> {
    if table.trim().is_empty() {
        Vec::new()
    } else {
        key_parts(table)
    }
}

/// The 1-based line on which `key` of table `table` is written, e.g.
/// `key_line(text, "material", "density")`; `table` may be dotted
/// (`"cell.material"`) or empty for the top level. Dotted keys
/// (`material.density = …` at the top level) are found too; keys inside
/// inline tables are not. A light line scan, meant for error messages.
pub fn key_line(text: &str, table: &str, key: &str) -> Option<usize> {
    let mut want = table_path(table);
    want.extend(key_parts(key));
    let mut current: Vec<String> = Vec::new();
    for (idx, line) in text.lines().enumerate() {
        match classify(line) {
            LineKind::Header(path) => current = path,
            LineKind::Key(path) => {
                if current.len() + path.len() == want.len()
                    && current.iter().chain(path.iter()).eq(want.iter())
                {
                    return Some(idx + 1);
                }
            }
            LineKind::Other => {}
        }
    }
    None
}

/// The 1-based line of the header `[table]` (or of `table = {…}`), if any.
fn table_line(text: &str, table: &str) -> Option<usize> {
    let want = table_path(table);
    if want.is_empty() {
        return None;
    }
    for (idx, line) in text.lines().enumerate() {
        if let LineKind::Header(path) = classify(line)
            && path == want
        {
            return Some(idx + 1);
        }
    }
    let (last, parent) = want.split_last()?;
    key_line(text, &parent.join("."), last)
}

/// A validation error about `key` of `table`, located with [`key_line`]
/// (falling back to the table's line, else line 1). The error's key is
/// written with its table, `table.key`.
pub fn key_error(text: &str, source: &str, table: &str, key: &str, reason: String) -> InputError {
    let line = key_line(text, table, key)
        .or_else(|| table_line(text, table))
        .unwrap_or(1);
    let full = if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    };
    InputError::Key {
        source: source.to_string(),
        key: full,
        line,
        reason,
    }
}

/// 1-based line containing byte offset `pos` of `text`.
fn line_of_offset(text: &str, pos: usize) -> usize {
    let pos = pos.min(text.len());
    1 + text.as_bytes()[..pos]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

/// The first `backticked` word of a message.
fn backticked(msg: &str) -> Option<&str> {
    let start = msg.find('`')? + 1;
    let len = msg[start..].find('`')?;
    Some(&msg[start..start + len])
}

/// Converts a TOML (syntax or deserialisation) error into an [`InputError`]
/// with the line taken from the error's span. An unknown key becomes
/// "unknown key `xyz` in [table]"; a wrong type names the key on that line.
/// Use it for any TOML deserialised with serde, e.g. case files.
pub fn toml_error(text: &str, source: &str, err: &toml::de::Error) -> InputError {
    let msg = err
        .message()
        .trim()
        .replace('\n', "; ")
        .replace("expected f64", "expected a number");
    let Some(span) = err.span() else {
        return InputError::File {
            source: source.to_string(),
            reason: msg,
        };
    };
    let line = line_of_offset(text, span.start);
    // The table in effect on that line, and what the line itself is.
    let mut current: Vec<String> = Vec::new();
    let mut this = LineKind::Other;
    for (idx, l) in text.lines().enumerate() {
        if idx + 1 == line {
            this = classify(l);
            break;
        }
        if let LineKind::Header(path) = classify(l) {
            current = path;
        }
    }
    let table_name = |path: &[String]| {
        if path.is_empty() {
            "the top level".to_string()
        } else {
            format!("[{}]", path.join("."))
        }
    };
    let line_err = |reason: String| InputError::Line {
        source: source.to_string(),
        line,
        reason,
    };
    let unknown = msg
        .strip_prefix("unknown field")
        .and_then(backticked)
        .map(str::to_string);
    match (this, unknown) {
        (LineKind::Header(path), Some(name)) => {
            // An unknown table: `[foo]` (or `[material.foo]`).
            let parent = &path[..path.len().saturating_sub(1)];
            let expected = msg.split_once(", expected").map(|x| x.1).unwrap_or("");
            InputError::Key {
                source: source.to_string(),
                key: path.join("."),
                line,
                reason: format!(
                    "unknown table `{name}` in {}; expected{expected}",
                    table_name(parent)
                ),
            }
        }
        (LineKind::Key(path), Some(name)) => {
            let mut full = current.clone();
            full.extend(path.iter().cloned());
            let parent = &full[..full.len().saturating_sub(1)];
            let expected = msg.split_once(", expected").map(|x| x.1).unwrap_or("");
            InputError::Key {
                source: source.to_string(),
                key: full.join("."),
                line,
                reason: format!(
                    "unknown key `{name}` in {}; expected{expected}",
                    table_name(parent)
                ),
            }
        }
        (LineKind::Key(path), None) => {
            let mut full = current;
            full.extend(path);
            InputError::Key {
                source: source.to_string(),
                key: full.join("."),
                line,
                reason: msg,
            }
        }
        (LineKind::Header(path), None) => InputError::Key {
            source: source.to_string(),
            key: path.join("."),
            line,
            reason: msg,
        },
        (LineKind::Other, Some(name)) => line_err(format!("unknown key `{name}`: {msg}")),
        (LineKind::Other, None) => line_err(msg),
    }
}
