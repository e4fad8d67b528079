//! `report.json`: the report's numbers for scripts (the validation
//! campaign reads these). SI units (Pa, strains as fractions), null where a
//! quantity was not found. Keys:
//!
//! - `case`, `table2_case`;
//! - `stages`: `yield_strain`, `yield_q`, `n_peak_strain`, `n_peak` (null
//!   when the largest debonding count is not followed by a lower one),
//!   `n_max_strain`, `n_max` (the largest count, wherever it is),
//!   `n_rising_at_end` (true when there is debonding but no peak),
//!   `second_rise_strain`, `second_peak_strain`, `second_peak_q`
//!   ([`super::analysis::detect_stages`]);
//! - `p_star` (hydrostatic runs) and `c_star` (the others), with
//!   `onset_rule` naming the rule used;
//! - `corner_reach`: the corner-strip rule's reach
//!   ([`super::bands::Band::cuts_a_corner`]; reports written before the rule
//!   lack the key);
//! - `bands`: every band at every output step, `{step, eps1, field,
//!   tilt_deg, angle_to_sigma1_deg, strength, width, centre, straight}`
//!   (`straight` false: a bent band, its tilt that of the band as a whole);
//! - `clearest_band`, `band_at_paper_strain` (same fields) and
//!   `paper_strain`; `tilt_drift` (`first_eps1`, `first_tilt_deg`,
//!   `last_eps1`, `last_tilt_deg`, `min_tilt_deg`, `max_tilt_deg`);
//!   `clearest_band_family`: the clearest band's family over the run;
//! - `paper`: the paper's row for `table2_case` (Table 2, Table 3 and the
//!   numbers its text quotes; [`super::paper::PaperCase`], in the paper's
//!   units: MPa, GPa, degrees, percent), null without one.

use super::Onset;
use super::analysis::Stages;
use super::reader::RunDir;
use super::timeline::Timeline;
use serde_json::{Value, json};

fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// The `report.json` object of a run.
pub fn report_json(run: &RunDir, st: &Stages, on: &Onset, tl: &Timeline) -> Value {
    let g = &run.global;
    let at = |i: Option<usize>, col: &[f64]| {
        i.and_then(|i| col.get(i).copied()).map_or(Value::Null, num)
    };
    let band = |r: &super::timeline::BandRow| {
        json!({
            "step": r.step,
            "eps1": num(r.eps1),
            "field": r.field,
            "tilt_deg": num(r.tilt_deg),
            "angle_to_sigma1_deg": num(r.angle_to_sigma1_deg),
            "strength": num(r.strength),
            "width": num(r.width),
            "centre": [num(r.centre[0]), num(r.centre[1])],
            "straight": r.straight,
        })
    };
    let opt_band = |r: Option<super::timeline::BandRow>| r.as_ref().map_or(Value::Null, band);
    let p = on.p.map_or(Value::Null, num);
    let paper = run
        .case
        .table2_case
        .as_deref()
        .and_then(super::paper::case)
        .map_or(Value::Null, paper_json);
    json!({
        "case": run.case.name,
        "table2_case": run.case.table2_case,
        "stages": {
            "yield_strain": at(st.yield_at, &g.eps1),
            "yield_q": at(st.yield_at, &g.q),
            "n_peak_strain": at(st.debond_peak_at, &g.eps1),
            "n_peak": at(st.debond_peak_at, &g.debonded_step),
            "n_max_strain": at(st.debond_max_at, &g.eps1),
            "n_max": at(st.debond_max_at, &g.debonded_step),
            "n_rising_at_end": st.debond_rising_at_end(),
            "second_rise_strain": at(st.second_rise_at, &g.eps1),
            "second_peak_strain": at(st.second_peak_at, &g.eps1),
            "second_peak_q": at(st.second_peak_at, &g.q),
        },
        "p_star": if on.hydro { p.clone() } else { Value::Null },
        "c_star": if on.hydro { Value::Null } else { p },
        "onset_rule": on.rule,
        "band_fields": super::timeline::FIELDS,
        "corner_reach": super::bands::Options::default().corner_reach,
        "bands": tl.rows.iter().map(band).collect::<Vec<_>>(),
        "clearest_band": opt_band(tl.clearest),
        "clearest_band_family": tl.family.iter().map(band).collect::<Vec<_>>(),
        "tilt_drift": tl.drift.map_or(Value::Null, |d| json!({
            "first_eps1": num(d.first_eps1),
            "first_tilt_deg": num(d.first_tilt_deg),
            "last_eps1": num(d.last_eps1),
            "last_tilt_deg": num(d.last_tilt_deg),
            "min_tilt_deg": num(d.min_tilt_deg),
            "max_tilt_deg": num(d.max_tilt_deg),
        })),
        "paper_strain": tl.paper_eps1.map_or(Value::Null, num),
        "band_at_paper_strain": opt_band(tl.at_paper),
        "paper": paper,
    })
}

/// The paper's numbers of one case, for the campaign's comparison.
fn paper_json(c: &super::paper::PaperCase) -> Value {
    let opt = |v: Option<f64>| v.map_or(Value::Null, num);
    json!({
        "case": c.case,
        "sigma3_mpa": num(c.sigma3_mpa),
        "rve": c.rve,
        "cohesion_gpa": num(c.cohesion_gpa),
        "porosity": num(c.porosity),
        "contacts": c.contacts,
        "heterogeneity": c.heterogeneity,
        "band": c.band,
        "c_star_mpa": opt(c.c_star_mpa),
        "band_i_tilt_deg": opt(c.band_i),
        "band_ii_tilt_deg": opt(c.band_ii),
        "band_to_sigma1_deg": opt(c.to_sigma1),
        "yield_eps1_pct": opt(c.yield_eps1_pct),
        "debond_peak_eps1_pct": opt(c.debond_peak_eps1_pct),
        "band_eps1_pct": opt(c.band_eps1_pct),
        "map_eps1_pct": c.map_eps1_pct,
    })
}
