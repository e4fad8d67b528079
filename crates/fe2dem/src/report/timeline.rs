//! Bands over the whole run: the detector of [`super::bands`] at every
//! output step, on ε_q, on ε_v and on the mean particle rotation θ̄ (the
//! field of the paper's Figs. 12 and 15), and what the report says of them.
//!
//! θ̄ is searched twice, as `theta_ccw` (θ̄) and as `theta_cw` (−θ̄): the two
//! families of a cross pattern shear in opposite senses, so their disks
//! turn in opposite directions, and each family is the top of one of the
//! two fields. Searched as one field, the weaker family would sit at the
//! bottom of the range, where the detector does not look.
//!
//! - **Clearest band**: the detection with the largest strength over all
//!   steps and both fields (the earlier step on a tie).
//! - **Its family**: at every step, the band of the same field whose tilt is
//!   within [`FAMILY_DEG`] of the clearest band's (the nearest one); its
//!   strength and tilt over the run give "how the band grows" and "how
//!   the tilt drifts" (first, last, smallest and largest tilt).
//! - **At the paper's strain** (Case II 4.2 %, Case XI 3.4 %): the
//!   strongest band of the output step nearest that strain, if one lies
//!   within [`PAPER_STRAIN_TOL`]; without a paper strain, the clearest band.
//!
//! Angles as in [`super::bands`]: tilt to the horizontal, CCW positive, in
//! (−90°, 90°]; angle to σ1 (vertical) = 90° − |tilt|.

use super::bands::{self, Band};
use super::reader::{GaussField, RunDir};
use serde::Serialize;

/// Two detections belong to one band family when their tilts differ by
/// less than this (degrees): wider than the tilt noise between output
/// steps (a few degrees on the shipped cases), narrower than the smallest
/// separation the detector allows between two bands (20°).
pub const FAMILY_DEG: f64 = 15.0;

/// The output step read "at the paper's strain" must be this close to it
/// (ε1, absolute): the shipped cases write fields every 0.5 %.
pub const PAPER_STRAIN_TOL: f64 = 0.003;

/// One detected band at one output step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandRow {
    /// Load step of the field.
    pub step: u32,
    /// ε1 of that step (NaN if global.csv lacks it; written as null).
    pub eps1: f64,
    /// One of [`FIELDS`].
    pub field: &'static str,
    /// Tilt to the horizontal (degrees, CCW positive).
    pub tilt_deg: f64,
    /// Angle to σ1 (degrees).
    pub angle_to_sigma1_deg: f64,
    /// Strength (mean normalised field along the band above the mean, 0–1).
    pub strength: f64,
    /// Width (full width at half maximum, m).
    pub width: f64,
    /// A point on the band axis (m).
    pub centre: [f64; 2],
    /// A straight strip (false: a bent band, tilt of the band as a whole).
    pub straight: bool,
}

impl BandRow {
    fn new(step: u32, eps1: f64, field: &'static str, b: &Band) -> Self {
        BandRow {
            step,
            eps1,
            field,
            tilt_deg: b.tilt_deg,
            angle_to_sigma1_deg: b.to_sigma1_deg,
            strength: b.strength,
            width: b.width,
            centre: b.centre,
            straight: b.straight,
        }
    }
}

/// How the clearest band's tilt drifts over the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Drift {
    /// ε1 and tilt where the family is first found.
    pub first_eps1: f64,
    /// Tilt there (degrees).
    pub first_tilt_deg: f64,
    /// ε1 where it is last found.
    pub last_eps1: f64,
    /// Tilt there (degrees).
    pub last_tilt_deg: f64,
    /// Smallest tilt over the run (degrees).
    pub min_tilt_deg: f64,
    /// Largest tilt over the run (degrees).
    pub max_tilt_deg: f64,
}

/// The bands of a run.
#[derive(Debug, Clone, Default)]
pub struct Timeline {
    /// Every detection, by step then field then strength.
    pub rows: Vec<BandRow>,
    /// Steps searched.
    pub steps: Vec<u32>,
    /// The clearest band.
    pub clearest: Option<BandRow>,
    /// The clearest band's family over the run.
    pub family: Vec<BandRow>,
    /// Its tilt drift.
    pub drift: Option<Drift>,
    /// The paper's strain (ε1), if the case has one.
    pub paper_eps1: Option<f64>,
    /// The strongest band at the paper's strain (or the clearest band).
    pub at_paper: Option<BandRow>,
    /// Fields that could not be read or searched.
    pub problems: Vec<String>,
}

/// The fields searched: two strain measures and the rotation both ways.
pub const FIELDS: [&str; 4] = ["eps_q", "eps_v", "theta_ccw", "theta_cw"];

/// The values of a searched field: a column of the Gauss file, or θ̄ with
/// either sign.
fn field_values(f: &GaussField, field: &str) -> anyhow::Result<Vec<f64>> {
    Ok(match field {
        "theta_ccw" => f.values("theta")?,
        "theta_cw" => f.values("theta")?.into_iter().map(|v| -v).collect(),
        column => f.values(column)?,
    })
}

/// Bands of one field file (`column`: one of [`FIELDS`], or any column).
/// In θ̄ a strip along a side of the specimen ([`Band::along_an_edge`]) is
/// left out: in the campaign's runs the bottom row of elements turns apart
/// from the rest (Cases IV and XIII at 3 %, the only θ̄ bands of their
/// sense), and so does the left column early in the 28 × 28 Case I, where
/// neither strain field has a band; the paper's θ̄ bands cross the
/// specimen.
pub fn detect(f: &GaussField, column: &str) -> anyhow::Result<Vec<Band>> {
    let field = bands::Field {
        points: f.points.clone(),
        values: field_values(f, column)?,
        cells: Some(f.cells.clone()),
    };
    let mut found = bands::detect(&field, &bands::Options::default())
        .map_err(|e| anyhow::anyhow!("{}: {e}", f.table.path.display()))?;
    if column.starts_with("theta") {
        found.retain(|b| !b.along_an_edge(&field));
    }
    Ok(found)
}

/// Search every output step of `run`; `paper_eps1` is the paper's strain
/// for this case (ε1, not %), if any.
pub fn bands_over_run(run: &RunDir, paper_eps1: Option<f64>) -> Timeline {
    let mut t = Timeline {
        paper_eps1,
        ..Default::default()
    };
    for &step in run.gauss.keys() {
        let f = match run.field(step) {
            Ok(f) => f,
            Err(e) => {
                t.problems.push(format!("{e:#}"));
                continue;
            }
        };
        t.steps.push(step);
        let eps1 = run.eps1_at(step).unwrap_or(f64::NAN);
        for field in FIELDS {
            match detect(&f, field) {
                Ok(b) => t
                    .rows
                    .extend(b.iter().map(|b| BandRow::new(step, eps1, field, b))),
                Err(e) => t.problems.push(format!("bands in {field}: {e:#}")),
            }
        }
    }
    summarise(&mut t);
    t
}

/// Fill in the clearest band, its family, drift and the paper-strain band
/// from `t.rows` (separate from the search for the tests).
pub fn summarise(t: &mut Timeline) {
    t.clearest = t
        .rows
        .iter()
        .fold(None, |b: Option<&BandRow>, r| match b {
            Some(b) if b.strength >= r.strength => Some(b),
            _ => Some(r),
        })
        .copied();
    t.family.clear();
    t.drift = None;
    if let Some(c) = t.clearest {
        let mut steps: Vec<u32> = t.rows.iter().map(|r| r.step).collect();
        steps.dedup();
        for s in steps {
            let near = t
                .rows
                .iter()
                .filter(|r| r.step == s && r.field == c.field)
                .map(|r| (bands::angle_diff(r.tilt_deg, c.tilt_deg), r))
                .filter(|(d, _)| *d < FAMILY_DEG)
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((_, r)) = near {
                t.family.push(*r);
            }
        }
        if let (Some(a), Some(b)) = (t.family.first(), t.family.last()) {
            // Tilts of one family may straddle ±90° (near-vertical bands):
            // measure them as the clearest band's tilt plus a signed
            // difference.
            let unwrap = |x: f64| {
                let mut d = x - c.tilt_deg;
                while d > 90.0 {
                    d -= 180.0;
                }
                while d <= -90.0 {
                    d += 180.0;
                }
                c.tilt_deg + d
            };
            let tilts: Vec<f64> = t.family.iter().map(|r| unwrap(r.tilt_deg)).collect();
            t.drift = Some(Drift {
                first_eps1: a.eps1,
                first_tilt_deg: a.tilt_deg,
                last_eps1: b.eps1,
                last_tilt_deg: b.tilt_deg,
                min_tilt_deg: tilts.iter().copied().fold(f64::INFINITY, f64::min),
                max_tilt_deg: tilts.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            });
        }
    }
    t.at_paper = match t.paper_eps1 {
        None => t.clearest,
        Some(e) => {
            let mut steps: Vec<(u32, f64)> = t.rows.iter().map(|r| (r.step, r.eps1)).collect();
            steps.dedup();
            steps
                .iter()
                .filter(|(_, x)| (x - e).abs() <= PAPER_STRAIN_TOL)
                .min_by(|a, b| (a.1 - e).abs().total_cmp(&(b.1 - e).abs()))
                .and_then(|(s, _)| {
                    t.rows
                        .iter()
                        .filter(|r| r.step == *s)
                        .max_by(|a, b| a.strength.total_cmp(&b.strength))
                        .copied()
                })
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(step: u32, field: &'static str, tilt: f64, strength: f64) -> BandRow {
        BandRow {
            step,
            eps1: step as f64 * 1e-3,
            field,
            tilt_deg: tilt,
            angle_to_sigma1_deg: 90.0 - tilt.abs(),
            strength,
            width: 0.003,
            centre: [0.025, 0.025],
            straight: true,
        }
    }

    /// A band that steepens from 80° to −85° tilt (through vertical), the
    /// clearest at step 30, with a weaker cross band and an ε_v band that
    /// do not belong to its family.
    #[test]
    fn clearest_band_family_drift_and_paper_strain() {
        let mut t = Timeline {
            rows: vec![
                row(10, "eps_q", 80.0, 0.4),
                row(10, "eps_q", 20.0, 0.35),
                row(20, "eps_q", 88.0, 0.5),
                row(20, "eps_v", 85.0, 0.9),
                row(30, "eps_q", -85.0, 0.95),
                row(30, "eps_q", 10.0, 0.5),
                row(40, "eps_q", 40.0, 0.6),
            ],
            paper_eps1: Some(0.021),
            ..Default::default()
        };
        summarise(&mut t);
        let c = t.clearest.unwrap();
        assert_eq!((c.step, c.field, c.tilt_deg), (30, "eps_q", -85.0));
        // Family: same field, within 15° of −85° (80° and 88° are 15° and
        // 7° away through vertical: 80° is not within, 88° is); step 40's
        // 40° band is not.
        let fam: Vec<(u32, f64)> = t.family.iter().map(|r| (r.step, r.tilt_deg)).collect();
        assert_eq!(fam, vec![(20, 88.0), (30, -85.0)]);
        let d = t.drift.unwrap();
        assert_eq!((d.first_tilt_deg, d.last_tilt_deg), (88.0, -85.0));
        // Unwrapped about −85°: 88° is −92°.
        assert_eq!((d.min_tilt_deg, d.max_tilt_deg), (-92.0, -85.0));
        // Paper strain 2.1 %: step 20 (2.0 %), its strongest band (the ε_v one).
        let p = t.at_paper.unwrap();
        assert_eq!((p.step, p.field), (20, "eps_v"));
        // A paper strain with no output step within 0.3 %: none.
        t.paper_eps1 = Some(0.05);
        summarise(&mut t);
        assert_eq!(t.at_paper, None);
        // No paper strain: the clearest band stands for it.
        t.paper_eps1 = None;
        summarise(&mut t);
        assert_eq!(t.at_paper, t.clearest);
    }
}
