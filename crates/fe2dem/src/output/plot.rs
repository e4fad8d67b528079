//! Figures with plotters: line charts (curves with marked stages), force
//! chains of a cell and contact-normal rose diagrams (paper Figs. 3, 9, 12,
//! 20, 21). Text uses the bundled DejaVu Sans (no system font libraries).
//! The format follows the file extension: `.png` or `.svg`.
// The chart API serves the lab-test and report commands as they land.
#![allow(dead_code)]

use anyhow::Context;
use dem::Rve;
use dem::homogenize;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();
const DEJAVU: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Register the bundled font as "sans-serif" (idempotent).
pub fn init_font() {
    FONT.call_once(|| {
        // The bundled font is valid; a failure here would be a build defect.
        if plotters::style::register_font("sans-serif", FontStyle::Normal, DEJAVU).is_err() {
            tracing::warn!("could not register the bundled DejaVu font");
        }
    });
}

/// One curve of a line chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub name: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
}

/// A line chart: curves and vertical marker lines (e.g. stage boundaries).
#[derive(Debug, Clone, Default)]
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
    /// Vertical dashed lines at x with a label.
    pub vlines: Vec<(f64, String)>,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

fn with_backend(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> anyhow::Result<()>,
    draw_svg: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    init_font();
    let svg = path.extension().is_some_and(|e| e == "svg");
    if svg {
        let root = SVGBackend::new(path, size).into_drawing_area();
        draw_svg(&root)?;
        root.present().map_err(|e| anyhow::anyhow!("{e}"))?;
    } else {
        let root = BitMapBackend::new(path, size).into_drawing_area();
        draw(&root)?;
        root.present().map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    Ok(())
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-300 {
        let pad = if lo.abs() > 0.0 { 0.05 * lo.abs() } else { 1.0 };
        return (lo - pad, hi + pad);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

fn draw_chart<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, c: &Chart) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing: {e:?}");
    root.fill(&WHITE).map_err(e)?;
    let (x0, x1) = range(c.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let (y0, y1) = range(c.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let mut chart = ChartBuilder::on(root)
        .caption(&c.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(c.x_label.as_str())
        .y_desc(c.y_label.as_str())
        .label_style(("sans-serif", 14))
        .x_label_formatter(&|v| tick_label(*v, x1 - x0))
        .y_label_formatter(&|v| tick_label(*v, y1 - y0))
        .draw()
        .map_err(e)?;
    for (x, label) in &c.vlines {
        let style = ShapeStyle::from(&BLACK.mix(0.5)).stroke_width(1);
        chart
            .draw_series(LineSeries::new(vec![(*x, y0), (*x, y1)], style))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.clone(),
                (*x, y1),
                ("sans-serif", 13),
            )))
            .map_err(e)?;
    }
    for (k, s) in c.series.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                s.points.iter().cloned(),
                color.stroke_width(2),
            ))
            .map_err(e)?
            .label(s.name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    if c.series.len() > 1 {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// Draw a line chart to `path` (PNG or SVG by extension).
pub fn line_chart(path: &Path, c: &Chart) -> anyhow::Result<()> {
    with_backend(path, (900, 600), |r| draw_chart(r, c), |r| draw_chart(r, c))
        .with_context(|| format!("writing {}", path.display()))
}

fn draw_chains<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rve: &Rve,
    size: u32,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing: {e:?}");
    root.fill(&WHITE).map_err(e)?;
    let h = rve.cell.h;
    // Bounding box of the cell parallelogram.
    let corners = [
        [0.0, 0.0],
        [h[(0, 0)], h[(1, 0)]],
        [h[(0, 1)], h[(1, 1)]],
        [h[(0, 0)] + h[(0, 1)], h[(1, 0)] + h[(1, 1)]],
    ];
    let (xmin, xmax) = range(corners.iter().map(|c| c[0]));
    let (ymin, ymax) = range(corners.iter().map(|c| c[1]));
    let span = (xmax - xmin).max(ymax - ymin);
    let px = |x: f64, y: f64| -> (i32, i32) {
        let s = size as f64 / span;
        (
            ((x - xmin) * s) as i32,
            (size as f64 - (y - ymin) * s) as i32,
        )
    };
    let scale = size as f64 / span;
    // Cell outline.
    let outline: Vec<(i32, i32)> = [corners[0], corners[1], corners[3], corners[2], corners[0]]
        .iter()
        .map(|c| px(c[0], c[1]))
        .collect();
    root.draw(&PathElement::new(outline, BLACK.stroke_width(1)))
        .map_err(e)?;
    // Disks (grey outlines): macro-pores show as large empty regions.
    for i in 0..rve.len() {
        let [x, y] = rve.parts.pos[i];
        let r = (rve.parts.radius[i] * scale).max(1.0) as i32;
        root.draw(&Circle::new(
            px(x, y),
            r,
            RGBColor(170, 170, 170).stroke_width(1),
        ))
        .map_err(e)?;
    }
    let fmax = rve
        .pairs
        .active()
        .map(|p| rve.pairs.fn_[p].abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    for p in rve.pairs.active() {
        let f = rve.pairs.fn_[p];
        if f == 0.0 {
            continue;
        }
        let (l, _) = rve.geometry(p);
        let i = rve.pairs.i[p] as usize;
        let [x, y] = rve.parts.pos[i];
        let w = (1.0 + 6.0 * f.abs() / fmax) as u32;
        let color = if f > 0.0 {
            RGBColor(220, 20, 20)
        } else {
            RGBColor(20, 60, 220)
        };
        root.draw(&PathElement::new(
            vec![px(x, y), px(x + l[0], y + l[1])],
            color.stroke_width(w),
        ))
        .map_err(e)?;
    }
    Ok(())
}

/// Force chains of a cell: a line between disk centres per contact, width
/// ∝ |F_n|, red in compression, blue in tension, disks as grey outlines.
pub fn force_chains(path: &Path, rve: &Rve) -> anyhow::Result<()> {
    let size = 900;
    with_backend(
        path,
        (size, size),
        |r| draw_chains(r, rve, size),
        |r| draw_chains(r, rve, size),
    )
    .with_context(|| format!("writing {}", path.display()))
}

/// Second-order Fourier fit of a contact-normal density over [0, π):
/// E(θ) = (1/π)(1 + a cos 2(θ − θ_a)), with a = F_a (the fabric anisotropy,
/// paper Eq. 10) and θ_a the major fabric direction.
pub fn fourier_density(fabric: &homogenize::Fabric, theta: f64) -> f64 {
    (1.0 + fabric.anisotropy * (2.0 * (theta - fabric.direction)).cos()) / std::f64::consts::PI
}

fn draw_rose<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    normals: &[[f64; 2]],
    fabric: &homogenize::Fabric,
    title: &str,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing: {e:?}");
    root.fill(&WHITE).map_err(e)?;
    let bins = 18;
    let hist = homogenize::rose(normals, bins);
    let total = normals.len().max(1) as f64;
    let width = std::f64::consts::PI / bins as f64;
    let dens: Vec<f64> = hist.iter().map(|&c| c as f64 / total / width).collect();
    let rmax = dens
        .iter()
        .cloned()
        .fold(fourier_density(fabric, fabric.direction), f64::max)
        .max(1e-12)
        * 1.1;
    let (w, h) = root.dim_in_pixel();
    let c = ((w / 2) as i32, (h / 2) as i32 + 10);
    let rad = (w.min(h) as f64 * 0.4) / rmax;
    let pt = |r: f64, t: f64| {
        (
            c.0 + (r * rad * t.cos()) as i32,
            c.1 - (r * rad * t.sin()) as i32,
        )
    };
    root.draw(&Text::new(title.to_string(), (10, 10), ("sans-serif", 20)))
        .map_err(e)?;
    root.draw(&Circle::new(
        c,
        (rmax / 1.1 * rad) as i32,
        RGBColor(200, 200, 200).stroke_width(1),
    ))
    .map_err(e)?;
    for (b, d) in dens.iter().enumerate() {
        for half in [0.0, std::f64::consts::PI] {
            let t0 = b as f64 * width + half;
            let t1 = t0 + width;
            let poly = vec![c, pt(*d, t0), pt(*d, 0.5 * (t0 + t1)), pt(*d, t1)];
            root.draw(&Polygon::new(poly, RGBColor(120, 160, 220).filled()))
                .map_err(e)?;
        }
    }
    let fit: Vec<(i32, i32)> = (0..=360)
        .map(|k| {
            let t = k as f64 / 360.0 * 2.0 * std::f64::consts::PI;
            pt(fourier_density(fabric, t), t)
        })
        .collect();
    root.draw(&PathElement::new(
        fit,
        RGBColor(200, 30, 30).stroke_width(2),
    ))
    .map_err(e)?;
    let label = format!(
        "N = {}, F_a = {:.3}, direction {:.1} deg",
        normals.len(),
        fabric.anisotropy,
        fabric.direction.to_degrees()
    );
    root.draw(&Text::new(label, (10, h as i32 - 25), ("sans-serif", 16)))
        .map_err(e)?;
    Ok(())
}

/// Rose diagram of contact normals (compressive or tensile family) with the
/// second-order Fourier fit.
pub fn rose(path: &Path, rve: &Rve, compressive: bool) -> anyhow::Result<()> {
    let normals = homogenize::normals(rve, compressive);
    let (fc, ft) = homogenize::fabrics(rve);
    let fabric = if compressive { fc } else { ft };
    let title = if compressive {
        "compressive contact normals"
    } else {
        "tensile contact normals"
    };
    with_backend(
        path,
        (700, 700),
        |r| draw_rose(r, &normals, &fabric, title),
        |r| draw_rose(r, &normals, &fabric, title),
    )
    .with_context(|| format!("writing {}", path.display()))
}

/// Force chains and both roses of a cell into `dir` (PNG).
pub fn cell_pictures(dir: &Path, rve: &Rve) -> anyhow::Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let files = vec![
        dir.join("force_chains.png"),
        dir.join("rose_compressive.png"),
        dir.join("rose_tensile.png"),
    ];
    force_chains(&files[0], rve)?;
    rose(&files[1], rve, true)?;
    rose(&files[2], rve, false)?;
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Width and height from a PNG's IHDR chunk.
    fn png_size(path: &Path) -> (u32, u32) {
        let b = std::fs::read(path).unwrap();
        assert_eq!(&b[1..4], b"PNG", "{} is not a PNG", path.display());
        let w = u32::from_be_bytes([b[16], b[17], b[18], b[19]]);
        let h = u32::from_be_bytes([b[20], b[21], b[22], b[23]]);
        (w, h)
    }

    #[test]
    fn cell_pictures_of_reference_cell() {
        let rve = crate::commands::bench::reference_cell().unwrap();
        let dir = std::env::temp_dir().join(format!("fe2dem-plot-{}", std::process::id()));
        let files = cell_pictures(&dir, &rve).unwrap();
        assert_eq!(png_size(&files[0]), (900, 900));
        assert_eq!(png_size(&files[1]), (700, 700));
        // A picture with 1155 contacts drawn is far from an empty image.
        assert!(std::fs::metadata(&files[0]).unwrap().len() > 20_000);
    }

    #[test]
    fn line_chart_png_and_svg() {
        let dir = std::env::temp_dir().join(format!("fe2dem-chart-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let c = Chart {
            title: "q versus axial strain".into(),
            x_label: "eps1".into(),
            y_label: "q (Pa)".into(),
            series: vec![Series {
                name: "q".into(),
                points: (0..50)
                    .map(|i| (i as f64 * 1e-3, (i as f64).sqrt() * 1e6))
                    .collect(),
            }],
            vlines: vec![(0.02, "yield".into())],
        };
        line_chart(&dir.join("c.png"), &c).unwrap();
        assert_eq!(png_size(&dir.join("c.png")), (900, 600));
        line_chart(&dir.join("c.svg"), &c).unwrap();
        let svg = std::fs::read_to_string(dir.join("c.svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("yield"));
    }

    #[test]
    fn fourier_density_integrates_to_one() {
        let f = homogenize::Fabric {
            anisotropy: 0.4,
            direction: 0.3,
            ..Default::default()
        };
        let n = 10_000;
        let s: f64 = (0..n)
            .map(|k| fourier_density(&f, (k as f64 + 0.5) / n as f64 * std::f64::consts::PI))
            .sum::<f64>()
            * std::f64::consts::PI
            / n as f64;
        assert!((s - 1.0).abs() < 1e-9);
    }
}

// ---------------------------------------------------------------------------
// Report figures (issue 6): multi-panel charts with markers, contour maps of
// Gauss-point fields on the deformed mesh with a fixed colour bar.
// ---------------------------------------------------------------------------

/// A labelled point drawn on a chart panel (e.g. C*, a chosen map strain).
#[derive(Debug, Clone)]
pub struct Marker {
    /// Position in data coordinates.
    pub x: f64,
    /// Position in data coordinates.
    pub y: f64,
    /// Text next to the point.
    pub label: String,
}

/// One panel of a multi-panel chart: a line chart plus point markers and
/// horizontal dashed lines.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Curves, vertical lines, title and axis labels.
    pub chart: Chart,
    /// Labelled points (open circles).
    pub markers: Vec<Marker>,
    /// Horizontal lines at y with a label.
    pub hlines: Vec<(f64, String)>,
}

/// Size of one panel of [`panel_chart`] (pixels).
pub const PANEL_SIZE: (u32, u32) = (900, 380);

/// A tick label with as many decimals as the axis span needs.
pub fn tick_label(v: f64, span: f64) -> String {
    let a = span.abs().max(v.abs() * 1e-12);
    if a == 0.0 || !a.is_finite() {
        return format!("{v}");
    }
    if !(1e-3..1e6).contains(&a) {
        return format!("{v:.2e}");
    }
    let d = (2.0 - a.log10().floor()).clamp(0.0, 6.0) as usize;
    let s = format!("{v:.d$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

fn draw_panel<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, p: &Panel) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing: {e:?}");
    let c = &p.chart;
    let xs = c
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.0))
        .chain(p.markers.iter().map(|m| m.x))
        .chain(c.vlines.iter().map(|v| v.0));
    let (x0, x1) = range(xs);
    let ys = c
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.1))
        .chain(p.markers.iter().map(|m| m.y))
        .chain(p.hlines.iter().map(|h| h.0));
    let (y0, y1) = range(ys);
    let mut chart = ChartBuilder::on(root)
        .caption(&c.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    let (xs, ys) = (x1 - x0, y1 - y0);
    chart
        .configure_mesh()
        .x_desc(c.x_label.as_str())
        .y_desc(c.y_label.as_str())
        .label_style(("sans-serif", 14))
        .x_label_formatter(&|v| tick_label(*v, xs))
        .y_label_formatter(&|v| tick_label(*v, ys))
        .draw()
        .map_err(e)?;
    let grey = ShapeStyle::from(&BLACK.mix(0.5)).stroke_width(1);
    for (x, label) in &c.vlines {
        chart
            .draw_series(DashedLineSeries::new(vec![(*x, y0), (*x, y1)], 6, 4, grey))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.clone(),
                (*x, y1),
                ("sans-serif", 13),
            )))
            .map_err(e)?;
    }
    for (y, label) in &p.hlines {
        chart
            .draw_series(DashedLineSeries::new(vec![(x0, *y), (x1, *y)], 6, 4, grey))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.clone(),
                (x0, *y),
                ("sans-serif", 13),
            )))
            .map_err(e)?;
    }
    for (k, s) in c.series.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|q| q.0.is_finite() && q.1.is_finite())
            .collect();
        let single = pts.len() == 1;
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(e)?
            .label(s.name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        if single {
            chart
                .draw_series(pts.iter().map(|q| Circle::new(*q, 4, color.filled())))
                .map_err(e)?;
        }
    }
    for m in &p.markers {
        if !(m.x.is_finite() && m.y.is_finite()) {
            continue;
        }
        chart
            .draw_series(std::iter::once(Circle::new(
                (m.x, m.y),
                6,
                BLACK.stroke_width(2),
            )))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((m.x, m.y))
                    + Text::new(m.label.clone(), (8, -18), ("sans-serif", 14)),
            ))
            .map_err(e)?;
    }
    if c.series.len() > 1 {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

fn draw_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[Panel],
    cols: usize,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing: {e:?}");
    root.fill(&WHITE).map_err(e)?;
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let areas = root.split_evenly((rows, cols));
    for (p, a) in panels.iter().zip(areas.iter()) {
        draw_panel(a, p)?;
    }
    Ok(())
}

/// Pixel size of a [`panel_chart`] of `n` panels in `cols` columns.
pub fn panel_chart_size(n: usize, cols: usize) -> (u32, u32) {
    let cols = cols.max(1);
    let rows = n.div_ceil(cols).max(1);
    (
        PANEL_SIZE.0 * cols.min(n.max(1)) as u32,
        PANEL_SIZE.1 * rows as u32,
    )
}

/// Panels in a grid of `cols` columns (PNG or SVG by extension).
pub fn panel_chart(path: &Path, panels: &[Panel], cols: usize) -> anyhow::Result<()> {
    let size = panel_chart_size(panels.len(), cols);
    let cols = cols.clamp(1, panels.len().max(1));
    with_backend(
        path,
        size,
        |r| draw_panels(r, panels, cols),
        |r| draw_panels(r, panels, cols),
    )
    .with_context(|| format!("writing {}", path.display()))
}

/// Colour maps of [`contour_map`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorMap {
    /// Blue–cyan–yellow–red ("jet"), for non-negative fields.
    Jet,
    /// Blue–white–red, for signed fields centred on zero.
    Diverging,
}

impl ColorMap {
    /// The colour at t ∈ [0, 1].
    pub fn color(self, t: f64) -> RGBColor {
        let t = if t.is_finite() {
            t.clamp(0.0, 1.0)
        } else {
            0.5
        };
        let c = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        match self {
            ColorMap::Jet => RGBColor(
                c(1.5 - (4.0 * t - 3.0).abs()),
                c(1.5 - (4.0 * t - 2.0).abs()),
                c(1.5 - (4.0 * t - 1.0).abs()),
            ),
            ColorMap::Diverging => {
                if t < 0.5 {
                    let s = t / 0.5;
                    RGBColor(c(0.2 + 0.8 * s), c(0.3 + 0.7 * s), c(0.8 + 0.2 * s))
                } else {
                    let s = (t - 0.5) / 0.5;
                    RGBColor(c(1.0 - 0.2 * s), c(1.0 - 0.8 * s), c(1.0 - 0.8 * s))
                }
            }
        }
    }
}

/// One panel of a contour map: filled polygons (the Gauss sub-cells on the
/// deformed mesh), optional lines (e.g. detected bands) and marked points.
#[derive(Debug, Clone, Default)]
pub struct MapPanel {
    /// Text above the panel (e.g. "ε1 = 2.5 %").
    pub title: String,
    /// Polygons (counter-clockwise corners).
    pub polys: Vec<[[f64; 2]; 4]>,
    /// One value per polygon.
    pub values: Vec<f64>,
    /// Line segments drawn over the map.
    pub lines: Vec<([f64; 2], [f64; 2])>,
    /// Marked points (a cross and a label).
    pub marks: Vec<([f64; 2], String)>,
}

/// A series of contour maps sharing one colour bar (fixed limits) and one
/// length scale.
#[derive(Debug, Clone)]
pub struct ContourMap {
    /// Title of the figure.
    pub title: String,
    /// Colour-bar label (quantity and unit).
    pub label: String,
    /// Colour-bar limits (values outside are clamped).
    pub limits: (f64, f64),
    /// Colour map.
    pub cmap: ColorMap,
    /// The panels, left to right.
    pub panels: Vec<MapPanel>,
}

/// Side of one contour-map panel (pixels).
pub const MAP_PANEL: u32 = 380;
const MAP_BAR: u32 = 150;
const MAP_TOP: u32 = 70;

/// Pixel size of a [`contour_map`] of `n` panels.
pub fn contour_map_size(n: usize) -> (u32, u32) {
    (
        MAP_PANEL * n.max(1) as u32 + MAP_BAR,
        MAP_PANEL + MAP_TOP + 20,
    )
}

fn draw_map<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    m: &ContourMap,
    bitmap: bool,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing: {e:?}");
    root.fill(&WHITE).map_err(e)?;
    root.draw(&Text::new(m.title.clone(), (12, 10), ("sans-serif", 22)))
        .map_err(e)?;
    // One length scale for every panel.
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &m.panels {
        for q in p.polys.iter().flatten() {
            for k in 0..2 {
                if q[k].is_finite() {
                    lo[k] = lo[k].min(q[k]);
                    hi[k] = hi[k].max(q[k]);
                }
            }
        }
    }
    if !(lo[0].is_finite() && lo[1].is_finite()) {
        lo = [0.0, 0.0];
        hi = [1.0, 1.0];
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-300);
    let inner = (MAP_PANEL - 30) as f64;
    let scale = inner / span;
    let (vlo, vhi) = m.limits;
    let dv = if vhi > vlo { vhi - vlo } else { 1.0 };
    for (k, p) in m.panels.iter().enumerate() {
        let ox = (k as u32 * MAP_PANEL + 15) as f64;
        let oy = (MAP_TOP + 15) as f64;
        let px = |x: f64, y: f64| -> (i32, i32) {
            (
                (ox + (x - lo[0]) * scale).round() as i32,
                (oy + inner - (y - lo[1]) * scale).round() as i32,
            )
        };
        root.draw(&Text::new(
            p.title.clone(),
            (ox as i32, MAP_TOP as i32 - 28),
            ("sans-serif", 17),
        ))
        .map_err(e)?;
        for (q, v) in p.polys.iter().zip(&p.values) {
            let color = if v.is_finite() {
                m.cmap.color((v - vlo) / dv)
            } else {
                RGBColor(190, 190, 190)
            };
            let pts: Vec<(i32, i32)> = q.iter().map(|c| px(c[0], c[1])).collect();
            root.draw(&Polygon::new(pts.clone(), color.filled()))
                .map_err(e)?;
            if bitmap {
                // Close the seams between neighbouring cells.
                let mut ring = pts;
                ring.push(ring[0]);
                root.draw(&PathElement::new(ring, color.stroke_width(1)))
                    .map_err(e)?;
            }
        }
        for (a, b) in &p.lines {
            root.draw(&PathElement::new(
                vec![px(a[0], a[1]), px(b[0], b[1])],
                BLACK.stroke_width(2),
            ))
            .map_err(e)?;
        }
        for (c, label) in &p.marks {
            let (x, y) = px(c[0], c[1]);
            for (dx, dy) in [(-6, -6), (-6, 6)] {
                root.draw(&PathElement::new(
                    vec![(x + dx, y + dy), (x - dx, y - dy)],
                    BLACK.stroke_width(2),
                ))
                .map_err(e)?;
            }
            root.draw(&Text::new(
                label.clone(),
                (x + 8, y - 16),
                ("sans-serif", 14),
            ))
            .map_err(e)?;
        }
    }
    // Colour bar.
    let bx = (m.panels.len().max(1) as u32 * MAP_PANEL + 15) as i32;
    let (by0, by1) = ((MAP_TOP + 15) as i32, (MAP_TOP + MAP_PANEL - 15) as i32);
    let nseg = 100;
    for s in 0..nseg {
        let t0 = s as f64 / nseg as f64;
        let ya = by1 - ((by1 - by0) as f64 * (s + 1) as f64 / nseg as f64).round() as i32;
        let yb = by1 - ((by1 - by0) as f64 * s as f64 / nseg as f64).round() as i32;
        root.draw(&Rectangle::new(
            [(bx, ya), (bx + 22, yb)],
            m.cmap.color(t0 + 0.5 / nseg as f64).filled(),
        ))
        .map_err(e)?;
    }
    root.draw(&Rectangle::new(
        [(bx, by0), (bx + 22, by1)],
        BLACK.stroke_width(1),
    ))
    .map_err(e)?;
    for t in 0..=4 {
        let v = vlo + dv * t as f64 / 4.0;
        let y = by1 - ((by1 - by0) as f64 * t as f64 / 4.0).round() as i32;
        root.draw(&PathElement::new(
            vec![(bx + 22, y), (bx + 28, y)],
            BLACK.stroke_width(1),
        ))
        .map_err(e)?;
        root.draw(&Text::new(
            tick_label(v, dv),
            (bx + 31, y - 7),
            ("sans-serif", 13),
        ))
        .map_err(e)?;
    }
    root.draw(&Text::new(
        m.label.clone(),
        (bx - 10, by0 - 28),
        ("sans-serif", 15),
    ))
    .map_err(e)?;
    // Length scale bar: a round length near a quarter of the span.
    let target = span / 4.0;
    let mag = 10f64.powf(target.log10().floor());
    let len = [1.0, 2.0, 5.0]
        .iter()
        .map(|f| f * mag)
        .rfind(|l| *l <= target)
        .unwrap_or(mag);
    let y = (MAP_TOP + MAP_PANEL + 5) as i32;
    let x0 = 15;
    let x1 = x0 + (len * scale).round() as i32;
    root.draw(&PathElement::new(
        vec![(x0, y), (x1, y)],
        BLACK.stroke_width(3),
    ))
    .map_err(e)?;
    root.draw(&Text::new(
        format!("{} m", tick_label(len, len)),
        (x1 + 8, y - 8),
        ("sans-serif", 13),
    ))
    .map_err(e)?;
    Ok(())
}

/// Contour maps (PNG or SVG by extension), panels side by side with one
/// colour bar of fixed limits and one length scale.
pub fn contour_map(path: &Path, m: &ContourMap) -> anyhow::Result<()> {
    let size = contour_map_size(m.panels.len());
    with_backend(
        path,
        size,
        |r| draw_map(r, m, true),
        |r| draw_map(r, m, false),
    )
    .with_context(|| format!("writing {}", path.display()))
}
