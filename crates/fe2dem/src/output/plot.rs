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
        .y_label_formatter(&|v| format!("{v:.3e}"))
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
