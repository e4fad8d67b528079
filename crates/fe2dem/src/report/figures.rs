//! The report's figures, each written as PNG and SVG.

use super::analysis::Stages;
use super::bands::Band;
use super::reader::{GaussField, RunDir, Table};
use super::smooth::{self, NodalMesh};
use crate::output::plot::{self, Chart, ColorMap, ContourMap, MapPanel, Marker, Panel, Series};
use anyhow::Context;
use std::path::{Path, PathBuf};

/// Write `dir/name.png` and `dir/name.svg` with `draw`.
pub fn both(
    dir: &Path,
    name: &str,
    draw: impl Fn(&Path) -> anyhow::Result<()>,
) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for ext in ["png", "svg"] {
        let p = dir.join(format!("{name}.{ext}"));
        draw(&p)?;
        out.push(p);
    }
    Ok(out)
}

/// Percent.
pub fn pct(v: f64) -> f64 {
    100.0 * v
}

/// MPa.
pub fn mpa(v: f64) -> f64 {
    v / 1e6
}

/// A curve of the points (x, y) in order; a row with a non-finite value is
/// a gap in the curve (the drawing does not bridge it: [`plot::stroke_pieces`]).
fn series(name: &str, x: &[f64], y: &[f64]) -> Series {
    Series {
        name: name.to_string(),
        points: x
            .iter()
            .zip(y)
            .map(|(a, b)| {
                if a.is_finite() && b.is_finite() {
                    (*a, *b)
                } else {
                    (f64::NAN, f64::NAN)
                }
            })
            .collect(),
    }
}

/// Stage lines (ε1 in %) of a q–ε1 curve.
pub fn stage_lines(eps1: &[f64], st: &Stages) -> Vec<(f64, String)> {
    let mut v = Vec::new();
    for (i, label) in [
        (st.yield_at, "yield (I|II)"),
        (st.second_rise_at, "2nd rise (II|III)"),
        (st.second_peak_at, "2nd peak (III|IV)"),
    ] {
        if let Some(i) = i {
            v.push((pct(eps1[i]), label.to_string()));
        }
    }
    v
}

/// One run's global curves for an overlay.
pub struct GlobalCurves<'a> {
    /// Legend name.
    pub name: String,
    /// The run.
    pub run: &'a RunDir,
    /// Its stages.
    pub stages: Stages,
}

/// Fig. 6 (or Fig. 23 with two runs): q–ε1 above N–ε1, stages marked,
/// the strains of the contour maps as open circles.
pub fn fig_q_n(
    dir: &Path,
    name: &str,
    runs: &[GlobalCurves<'_>],
    map_steps: &[u32],
) -> anyhow::Result<Vec<PathBuf>> {
    let mut q = Panel {
        chart: Chart {
            title: "deviatoric stress q versus axial strain".into(),
            x_label: "axial strain ε1 (%)".into(),
            y_label: "q (MPa)".into(),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut n = Panel {
        chart: Chart {
            title: "debonding N per load step versus axial strain".into(),
            x_label: "axial strain ε1 (%)".into(),
            y_label: "N (bonds broken)".into(),
            ..Default::default()
        },
        ..Default::default()
    };
    for r in runs {
        let g = &r.run.global;
        let e: Vec<f64> = g.eps1.iter().map(|v| pct(*v)).collect();
        let qq: Vec<f64> = g.q.iter().map(|v| mpa(*v)).collect();
        q.chart.series.push(series(&r.name, &e, &qq));
        n.chart.series.push(series(&r.name, &e, &g.debonded_step));
    }
    if runs.len() == 1 {
        let g = &runs[0].run.global;
        q.chart.vlines = stage_lines(&g.eps1, &runs[0].stages);
        n.chart.vlines = q.chart.vlines.clone();
        if let Some(i) = runs[0].stages.debond_peak_at {
            n.markers.push(Marker {
                x: pct(g.eps1[i]),
                y: g.debonded_step[i],
                label: format!("N peak at {:.2} %", pct(g.eps1[i])),
            });
        }
        for (k, s) in map_steps.iter().enumerate() {
            if let Some(i) = g.row_of_step(*s) {
                q.markers.push(Marker {
                    x: pct(g.eps1[i]),
                    y: mpa(g.q[i]),
                    label: format!("{}", (b'a' + k as u8) as char),
                });
            }
        }
    }
    let panels = [q, n];
    both(dir, name, |p| plot::panel_chart(p, &panels, 1))
}

/// Fig. 9: p versus porosity reduction with C* (or P*) marked.
pub fn fig_p_porosity(
    dir: &Path,
    name: &str,
    runs: &[(String, &RunDir, Option<usize>, bool)],
) -> anyhow::Result<Vec<PathBuf>> {
    let mut panel = Panel {
        chart: Chart {
            title: "mean stress p versus porosity reduction".into(),
            x_label: "porosity reduction φ0 − φ (–)".into(),
            y_label: "p (MPa)".into(),
            ..Default::default()
        },
        ..Default::default()
    };
    for (label, run, onset, hydro) in runs {
        let g = &run.global;
        let phi0 = g.porosity.first().copied().unwrap_or(f64::NAN);
        let d: Vec<f64> = g.porosity.iter().map(|v| phi0 - v).collect();
        let p: Vec<f64> = g.p.iter().map(|v| mpa(*v)).collect();
        panel.chart.series.push(series(label, &d, &p));
        if let Some(i) = onset {
            let star = if *hydro { "P*" } else { "C*" };
            panel.markers.push(Marker {
                x: d[*i],
                y: p[*i],
                label: format!("{star} = {:.1} MPa", p[*i]),
            });
        }
    }
    let panels = [panel];
    both(dir, name, |p| plot::panel_chart(p, &panels, 1))
}

/// A mapped quantity.
#[derive(Debug, Clone, Copy)]
pub struct Quantity {
    /// Column of the Gauss files.
    pub column: &'static str,
    /// Figure file stem.
    pub file: &'static str,
    /// Title.
    pub title: &'static str,
    /// Colour-bar label.
    pub label: &'static str,
    /// Colour map (Diverging: limits symmetric about 0).
    pub cmap: ColorMap,
    /// Lower limit fixed at 0.
    pub from_zero: bool,
}

/// The contour-mapped quantities (Figs. 7, 8, 10, 11, 14, 22, 24).
pub const MAPPED: [Quantity; 4] = [
    Quantity {
        column: "eps_v",
        file: "map_eps_v",
        title: "volumetric strain ε_v (compression +)",
        label: "ε_v (–)",
        cmap: ColorMap::Jet,
        from_zero: false,
    },
    Quantity {
        column: "eps_q",
        file: "map_eps_q",
        title: "deviatoric strain ε_q",
        label: "ε_q (–)",
        cmap: ColorMap::Jet,
        from_zero: true,
    },
    Quantity {
        column: "debond_step",
        file: "map_N",
        title: "debonding N (bonds broken in the load step)",
        label: "N",
        cmap: ColorMap::Jet,
        from_zero: true,
    },
    Quantity {
        column: "theta",
        file: "map_theta",
        title: "mean particle rotation θ̄ (CCW +)",
        label: "θ̄ (rad)",
        cmap: ColorMap::Diverging,
        from_zero: false,
    },
];

/// Colour-bar limits over every panel of a series (fixed across it).
pub fn limits(q: &Quantity, values: &[Vec<f64>]) -> (f64, f64) {
    let all = values.iter().flatten().copied().filter(|v| v.is_finite());
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in all {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if q.cmap == ColorMap::Diverging {
        let m = lo.abs().max(hi.abs());
        return if m > 0.0 { (-m, m) } else { (-1.0, 1.0) };
    }
    if q.from_zero {
        lo = lo.min(0.0);
    }
    if hi - lo <= 1e-300 {
        hi = lo + if lo.abs() > 0.0 { lo.abs() } else { 1.0 };
    }
    (lo, hi)
}

/// A contour-map series of one quantity over several (run label, field,
/// ε1) panels, with marked Gauss points and band lines: each Gauss point's
/// value on its sub-cell (PNG and SVG).
pub fn fig_maps(
    dir: &Path,
    name: &str,
    q: &Quantity,
    fields: &[(String, &GaussField)],
    marks: &[(u32, String)],
    lines: &[Vec<([f64; 2], [f64; 2])>],
) -> anyhow::Result<Vec<PathBuf>> {
    let m = map_series(q, fields, marks, lines, None)?;
    both(dir, name, |p| plot::contour_map(p, &m))
}

/// [`fig_maps`] smoothed: nodal values interpolated over
/// [`smooth::SUBDIVISIONS`]² sub-quads per element ([`smooth`]), the colour
/// bar's limits those of the Gauss values (the patch map's). PNG only: an
/// SVG of every sub-quad would be several times the patch map's.
pub fn fig_maps_smooth(
    dir: &Path,
    name: &str,
    q: &Quantity,
    fields: &[(String, &GaussField)],
    marks: &[(u32, String)],
    lines: &[Vec<([f64; 2], [f64; 2])>],
) -> anyhow::Result<Vec<PathBuf>> {
    let m = map_series(q, fields, marks, lines, Some(smooth::SUBDIVISIONS))?;
    let p = dir.join(format!("{name}.png"));
    plot::contour_map(&p, &m)?;
    Ok(vec![p])
}

/// The panels of a map series: Gauss sub-cells (`smooth` None) or `k` × `k`
/// smoothed sub-quads per element (`Some(k)`).
fn map_series(
    q: &Quantity,
    fields: &[(String, &GaussField)],
    marks: &[(u32, String)],
    lines: &[Vec<([f64; 2], [f64; 2])>],
    smooth: Option<usize>,
) -> anyhow::Result<ContourMap> {
    let mut values = Vec::new();
    for (_, f) in fields {
        values.push(f.values(q.column)?);
    }
    let lim = limits(q, &values);
    let mut panels = Vec::with_capacity(fields.len());
    for (k, ((title, f), v)) in fields.iter().zip(values).enumerate() {
        let (polys, values) = match smooth {
            None => (f.cells.clone(), v),
            Some(n) => NodalMesh::of(f)?.smooth_cells(&v, n),
        };
        panels.push(MapPanel {
            title: title.clone(),
            polys,
            values,
            lines: lines.get(k).cloned().unwrap_or_default(),
            marks: marks
                .iter()
                .filter_map(|(g, l)| f.row_of(*g).map(|r| (f.points[r], l.clone())))
                .collect(),
        });
    }
    Ok(ContourMap {
        title: match smooth {
            None => q.title.to_string(),
            Some(_) => format!("{}, smoothed (nodal values)", q.title),
        },
        label: q.label.to_string(),
        limits: lim,
        cmap: q.cmap,
        panels,
    })
}

/// A Gauss point's history with its label.
pub struct History {
    /// Legend label.
    pub label: String,
    /// The table.
    pub table: Table,
}

fn hist_panel(
    hs: &[History],
    title: &str,
    x: (&str, &str, f64),
    y: (&str, &str, f64),
) -> anyhow::Result<Panel> {
    let mut p = Panel {
        chart: Chart {
            title: title.into(),
            x_label: x.1.into(),
            y_label: y.1.into(),
            ..Default::default()
        },
        ..Default::default()
    };
    for h in hs {
        let xs: Vec<f64> = h.table.req(x.0)?.iter().map(|v| v * x.2).collect();
        let ys: Vec<f64> = h.table.req(y.0)?.iter().map(|v| v * y.2).collect();
        p.chart.series.push(series(&h.label, &xs, &ys));
    }
    Ok(p)
}

/// Figs. 17, 18, 19 at the chosen Gauss points.
pub fn fig_histories(dir: &Path, hs: &[History]) -> anyhow::Result<Vec<PathBuf>> {
    let e1 = ("eps1", "axial strain ε1 (%)", 100.0);
    let mut out = Vec::new();
    let f17 = [
        hist_panel(hs, "shear strain γ = 2|ε_xy|", e1, ("gamma", "γ (–)", 1.0))?,
        hist_panel(hs, "volumetric strain ε_v", e1, ("eps_v", "ε_v (–)", 1.0))?,
    ];
    out.extend(both(dir, "fig17_gamma_eps_v", |p| {
        plot::panel_chart(p, &f17, 2)
    })?);
    let eq = ("eps_q", "ε_q (–)", 1.0);
    let f18 = [
        hist_panel(
            hs,
            "stress path",
            ("p", "p (MPa)", 1e-6),
            ("q", "q (MPa)", 1e-6),
        )?,
        hist_panel(hs, "q versus ε_q", eq, ("q", "q (MPa)", 1e-6))?,
        hist_panel(hs, "ε_v versus ε_q", eq, ("eps_v", "ε_v (–)", 1.0))?,
    ];
    out.extend(both(dir, "fig18_paths", |p| plot::panel_chart(p, &f18, 3))?);
    let f19 = [
        hist_panel(
            hs,
            "compressive fabric anisotropy F_a^c",
            e1,
            ("fabric_c", "F_a^c (–)", 1.0),
        )?,
        hist_panel(
            hs,
            "tensile fabric anisotropy F_a^t",
            e1,
            ("fabric_t", "F_a^t (–)", 1.0),
        )?,
        hist_panel(
            hs,
            "debonding per load step",
            e1,
            ("debond_step", "N (bonds broken)", 1.0),
        )?,
    ];
    out.extend(both(dir, "fig19_fabric_debond", |p| {
        plot::panel_chart(p, &f19, 3)
    })?);
    Ok(out)
}

/// Figs. 20, 21: force chains and both roses of a cell snapshot, PNG and
/// SVG, into `dir`.
pub fn fig_cell(dir: &Path, pack: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let rve =
        dem::packing::load_pack(pack).with_context(|| format!("reading {}", pack.display()))?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut out = plot::cell_pictures(dir, &rve)?;
    for (stem, k) in [
        ("force_chains", 0),
        ("rose_compressive", 1),
        ("rose_tensile", 2),
    ] {
        let p = dir.join(format!("{stem}.svg"));
        match k {
            0 => plot::force_chains(&p, &rve)?,
            1 => plot::rose(&p, &rve, true)?,
            _ => plot::rose(&p, &rve, false)?,
        }
        out.push(p);
    }
    Ok(out)
}

/// Band axes clipped to a field's bounding box.
pub fn band_lines(f: &GaussField, bands: &[Band]) -> Vec<([f64; 2], [f64; 2])> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for c in f.cells.iter().flatten() {
        for k in 0..2 {
            lo[k] = lo[k].min(c[k]);
            hi[k] = hi[k].max(c[k]);
        }
    }
    bands.iter().filter_map(|b| b.segment_in(lo, hi)).collect()
}
