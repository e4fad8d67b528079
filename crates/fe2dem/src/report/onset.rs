//! C* (P* for a hydrostatic run) and the stages of the q–ε1 curve.

use super::Onset;
use super::analysis::{self, Stages};
use super::reader::RunDir;

/// C* / P* by the rules of `dem::onset`: P* of a hydrostatic run by the
/// offset knee; C* by the departure from `reference` (p, porosity) when
/// one is given, else by the initial linear trend ([`analysis::compaction_onset`]).
pub(super) fn onset_of(
    run: &RunDir,
    reference: Option<&(Vec<f64>, Vec<f64>)>,
) -> anyhow::Result<Onset> {
    let (idx, hydro) = onset(run);
    let g = &run.global;
    let phi0 = g.porosity.first().copied().unwrap_or(f64::NAN);
    let d: Vec<f64> = g.porosity.iter().map(|v| phi0 - v).collect();
    if hydro {
        let k = dem::onset::knee(&g.p, &d, &dem::onset::KneeRule::default())
            .ok()
            .flatten();
        return Ok(Onset {
            index: k.map(|k| k.index),
            hydro,
            p: k.map(|k| k.p_star),
            rule: "offset knee: inelastic porosity reduction 0.005 (dem::onset::knee)".into(),
        });
    }
    if let Some((rp, rphi)) = reference {
        let r0 = rphi.first().copied().unwrap_or(f64::NAN);
        let rd: Vec<f64> = rphi.iter().map(|v| r0 - v).collect();
        let dep = dem::onset::departure(&g.p, &d, (rp, &rd), &dem::onset::DepartureRule::default())
            .map_err(|e| anyhow::anyhow!("C* against the hydrostatic curve: {e}"))?;
        return Ok(Onset {
            index: dep.map(|x| x.index),
            hydro,
            p: dep.map(|x| x.p),
            rule: "departure from the hydrostatic curve, tolerance max(5e-4, 0.25 × its porosity \
                   reduction) sustained to the end (dem::onset::departure)"
                .into(),
        });
    }
    Ok(Onset {
        index: idx,
        hydro,
        p: idx.map(|i| g.p[i]),
        rule: "departure from the run's own initial linear trend (no hydrostatic curve given)"
            .into(),
    })
}

/// Onset of accelerated compaction: (row, hydrostatic?).
pub(super) fn onset(run: &RunDir) -> (Option<usize>, bool) {
    let g = &run.global;
    let phi0 = g.porosity.first().copied().unwrap_or(f64::NAN);
    let d: Vec<f64> = g.porosity.iter().map(|v| phi0 - v).collect();
    let pmax = g.p.iter().copied().fold(0.0, f64::max);
    let qmax = g.q.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let hydro = run
        .case
        .kind
        .as_deref()
        .is_some_and(|k| k.contains("hydro") || k.contains("isotropic"))
        || (pmax > 0.0 && qmax < 0.05 * pmax);
    (analysis::compaction_onset(&g.p, &d, 0.10), hydro)
}

/// The stages of the run's q–ε1 curve ([`analysis::detect_stages`]).
pub(super) fn stages_of(run: &RunDir) -> Stages {
    let g = &run.global;
    analysis::detect_stages(&g.eps1, &g.q, &g.debonded_step)
}
