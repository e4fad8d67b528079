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
use plotters::coord::types::RangedCoordf64;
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
    /// (x, y) points, joined in order; a non-finite point is a gap.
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

/// The pieces a curve is drawn as, in order. A non-finite point ends a
/// piece (a gap in the data is not bridged) and a piece of one point is a
/// dot. In a bitmap every segment is a piece of its own: plotters fills a
/// path wider than 1 px as one polygon (its two offset sides), and where the
/// path turns back sharply or crosses itself that polygon crosses itself
/// (the inner corner of a near-reversal lies far beyond the path), so its
/// scanline fill draws straight strokes that are not in the data and thins
/// others. A two-point path is a rectangle, which fills exactly. In SVG the
/// viewer strokes the path itself, so each run of finite points is one
/// polyline.
pub fn stroke_pieces(points: &[(f64, f64)], bitmap: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    for run in points
        .split(|p| !(p.0.is_finite() && p.1.is_finite()))
        .filter(|r| !r.is_empty())
    {
        if bitmap && run.len() > 2 {
            out.extend(run.windows(2).map(|w| w.to_vec()));
        } else {
            out.push(run.to_vec());
        }
    }
    out
}

/// Draw a curve's pieces ([`stroke_pieces`]) on a chart: one series (one
/// legend entry), 2 px wide, dots of 4 px for isolated points.
fn draw_curve<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    points: &[(f64, f64)],
    color: RGBColor,
    bitmap: bool,
    name: &str,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing: {e:?}");
    let pieces = stroke_pieces(points, bitmap);
    chart
        .draw_series(
            pieces
                .iter()
                .filter(|p| p.len() >= 2)
                .map(|p| PathElement::new(p.clone(), color.stroke_width(2))),
        )
        .map_err(e)?
        .label(name.to_string())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    chart
        .draw_series(
            pieces
                .iter()
                .filter(|p| p.len() == 1)
                .map(|p| Circle::new(p[0], 4, color.filled())),
        )
        .map_err(e)?;
    Ok(())
}

fn draw_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &Chart,
    bitmap: bool,
) -> anyhow::Result<()>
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
        draw_curve(
            &mut chart,
            &s.points,
            PALETTE[k % PALETTE.len()],
            bitmap,
            &s.name,
        )?;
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
    with_backend(
        path,
        (900, 600),
        |r| draw_chart(r, c, true),
        |r| draw_chart(r, c, false),
    )
    .with_context(|| format!("writing {}", path.display()))
}

/// A round length (1, 2 or 5 × 10^k) at most `target`, for a scale bar.
pub fn round_length(target: f64) -> f64 {
    if !(target.is_finite() && target > 0.0) {
        return 1.0;
    }
    let mag = 10f64.powf(target.log10().floor());
    [1.0, 2.0, 5.0]
        .iter()
        .map(|f| f * mag)
        .rfind(|l| *l <= target)
        .unwrap_or(mag)
}

/// A round ring spacing (1, 2, 2.5 or 5 × 10^k) giving two to five rings up
/// to `max`.
pub fn ring_step(max: f64) -> f64 {
    if !(max.is_finite() && max > 0.0) {
        return 1.0;
    }
    let raw = max / 4.0;
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|f| f * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag)
}

/// A round number without trailing zeros (0.2, 50, 2.5e-3 as 0.0025).
pub fn short_number(v: f64) -> String {
    let r = (v * 1e9).round() / 1e9;
    format!("{r}")
}

/// A force in N, kN or MN with three significant figures.
pub fn force_label(f: f64) -> String {
    let (v, unit) = if f.abs() >= 1e6 {
        (f / 1e6, "MN")
    } else if f.abs() >= 1e3 {
        (f / 1e3, "kN")
    } else {
        (f, "N")
    };
    format!("{} {unit}", tick_label(v, v))
}

/// Line width (pixels) of a contact force of magnitude `f` in a picture
/// whose largest force is `fmax`: 1 px plus 6 px at `fmax`.
pub fn chain_width(f: f64, fmax: f64) -> u32 {
    (1.0 + 6.0 * (f.abs() / fmax.max(1e-300)).min(1.0)) as u32
}

/// Pixel layout of [`force_chains`]: canvas, title band, the cell's square
/// and the key below it.
const CHAINS_W: u32 = 900;
const CHAINS_TOP: u32 = 50;
const CHAINS_CELL: u32 = 840;
const CHAINS_KEY: u32 = 120;

/// Pixel size of a [`force_chains`] picture.
pub const fn force_chains_size() -> (u32, u32) {
    (CHAINS_W, CHAINS_TOP + CHAINS_CELL + CHAINS_KEY)
}

fn draw_chains<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, rve: &Rve) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing: {e:?}");
    root.fill(&WHITE).map_err(e)?;
    let compression = RGBColor(220, 20, 20);
    let tension = RGBColor(20, 60, 220);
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
    let size = CHAINS_CELL as f64;
    let (ox, oy) = (((CHAINS_W - CHAINS_CELL) / 2) as f64, CHAINS_TOP as f64);
    let scale = size / span;
    let px = |x: f64, y: f64| -> (i32, i32) {
        (
            (ox + (x - xmin) * scale) as i32,
            (oy + size - (y - ymin) * scale) as i32,
        )
    };
    let active: Vec<usize> = rve
        .pairs
        .active()
        .filter(|&p| rve.pairs.fn_[p] != 0.0)
        .collect();
    let n_comp = active.iter().filter(|&&p| rve.pairs.fn_[p] > 0.0).count();
    let fmax = active
        .iter()
        .map(|&p| rve.pairs.fn_[p].abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    root.draw(&Text::new(
        format!(
            "force chains: normal contact forces ({} disks; {} contacts in compression, {} in tension)",
            rve.len(),
            n_comp,
            active.len() - n_comp
        ),
        (12, 14),
        ("sans-serif", 20),
    ))
    .map_err(e)?;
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
    for &p in &active {
        let f = rve.pairs.fn_[p];
        let (l, _) = rve.geometry(p);
        let i = rve.pairs.i[p] as usize;
        let [x, y] = rve.parts.pos[i];
        let color = if f > 0.0 { compression } else { tension };
        root.draw(&PathElement::new(
            vec![px(x, y), px(x + l[0], y + l[1])],
            color.stroke_width(chain_width(f, fmax)),
        ))
        .map_err(e)?;
    }
    // Key: colours, line widths, length scale.
    let font = ("sans-serif", 16);
    let y0 = (CHAINS_TOP + CHAINS_CELL) as i32 + 28;
    let mut x = 20;
    for (color, label) in [(compression, "compression"), (tension, "tension")] {
        root.draw(&PathElement::new(
            vec![(x, y0), (x + 40, y0)],
            color.stroke_width(4),
        ))
        .map_err(e)?;
        root.draw(&Text::new(label, (x + 48, y0 - 9), font))
            .map_err(e)?;
        x += 170;
    }
    let y1 = y0 + 36;
    root.draw(&Text::new("line width ∝ |F_n|:", (20, y1 - 9), font))
        .map_err(e)?;
    let mut x = 190;
    for share in [0.25, 0.5, 1.0] {
        let f = share * fmax;
        root.draw(&PathElement::new(
            vec![(x, y1), (x + 40, y1)],
            BLACK.stroke_width(chain_width(f, fmax)),
        ))
        .map_err(e)?;
        let label = if share == 1.0 {
            format!("{} (largest)", force_label(f))
        } else {
            force_label(f)
        };
        root.draw(&Text::new(label, (x + 48, y1 - 9), font))
            .map_err(e)?;
        x += 170;
    }
    let len = round_length(span / 4.0);
    let y2 = y1 + 36;
    let x1 = 20 + (len * scale).round() as i32;
    root.draw(&PathElement::new(
        vec![(20, y2), (x1, y2)],
        BLACK.stroke_width(3),
    ))
    .map_err(e)?;
    for xe in [20, x1] {
        root.draw(&PathElement::new(
            vec![(xe, y2 - 6), (xe, y2 + 6)],
            BLACK.stroke_width(2),
        ))
        .map_err(e)?;
    }
    root.draw(&Text::new(
        format!("{} mm", short_number(1e3 * len)),
        (x1 + 10, y2 - 9),
        font,
    ))
    .map_err(e)?;
    Ok(())
}

/// Force chains of a cell: a line between disk centres per contact, width
/// ∝ |F_n|, red in compression, blue in tension, disks as grey outlines;
/// a title, a colour legend, a line-width key in force units and a length
/// scale bar.
pub fn force_chains(path: &Path, rve: &Rve) -> anyhow::Result<()> {
    with_backend(
        path,
        force_chains_size(),
        |r| draw_chains(r, rve),
        |r| draw_chains(r, rve),
    )
    .with_context(|| format!("writing {}", path.display()))
}

/// Second-order Fourier fit of a contact-normal density over [0, π):
/// E(θ) = (1/π)(1 + a cos 2(θ − θ_a)), with a = F_a (the fabric anisotropy,
/// paper Eq. 10) and θ_a the major fabric direction.
pub fn fourier_density(fabric: &homogenize::Fabric, theta: f64) -> f64 {
    (1.0 + fabric.anisotropy * (2.0 * (theta - fabric.direction)).cos()) / std::f64::consts::PI
}

/// Pixel size of a [`rose`] picture.
pub const ROSE_SIZE: (u32, u32) = (700, 760);

fn draw_rose<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    normals: &[[f64; 2]],
    fabric: &homogenize::Fabric,
    title: &str,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    use std::f64::consts::PI;
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("drawing: {e:?}");
    root.fill(&WHITE).map_err(e)?;
    let bins = 18;
    let hist = homogenize::rose(normals, bins);
    let total = normals.len().max(1) as f64;
    let width = PI / bins as f64;
    let dens: Vec<f64> = hist.iter().map(|&c| c as f64 / total / width).collect();
    let fit_ok =
        !normals.is_empty() && fabric.anisotropy.is_finite() && fabric.direction.is_finite();
    let top = dens.iter().cloned().fold(
        if fit_ok {
            fourier_density(fabric, fabric.direction)
        } else {
            0.0
        },
        f64::max,
    );
    // An empty family still gets a readable frame (isotropic density 1/π).
    let top = if top > 0.0 { top } else { 1.0 / PI };
    let step = ring_step(top);
    let rings = (top / step).ceil().max(1.0) as usize;
    let rmax = rings as f64 * step;
    let (w, _) = root.dim_in_pixel();
    let c = ((w / 2) as i32, 380);
    let rad = 270.0 / rmax;
    let pt = |r: f64, t: f64| {
        (
            c.0 + (r * rad * t.cos()).round() as i32,
            c.1 - (r * rad * t.sin()).round() as i32,
        )
    };
    root.draw(&Text::new(title.to_string(), (12, 12), ("sans-serif", 22)))
        .map_err(e)?;
    for (b, d) in dens.iter().enumerate() {
        for half in [0.0, PI] {
            let t0 = b as f64 * width + half;
            let t1 = t0 + width;
            let poly = vec![c, pt(*d, t0), pt(*d, 0.5 * (t0 + t1)), pt(*d, t1)];
            root.draw(&Polygon::new(poly, RGBColor(120, 160, 220).filled()))
                .map_err(e)?;
        }
    }
    // Spokes every 45° with their angles (counter-clockwise from x), rings
    // at round densities, both over the bars.
    let grey = RGBColor(150, 150, 150).mix(0.6);
    for k in 0..8 {
        let t = k as f64 * PI / 4.0;
        root.draw(&PathElement::new(
            vec![c, pt(rmax, t)],
            grey.stroke_width(1),
        ))
        .map_err(e)?;
        let (lx, ly) = pt(rmax * 1.09, t);
        let label = format!("{}°", 45 * k);
        let half = 5 * label.chars().count() as i32;
        root.draw(&Text::new(label, (lx - half, ly - 8), ("sans-serif", 16)))
            .map_err(e)?;
    }
    for k in 1..=rings {
        let r = k as f64 * step;
        root.draw(&Circle::new(
            c,
            (r * rad).round() as i32,
            grey.stroke_width(1),
        ))
        .map_err(e)?;
    }
    if fit_ok {
        let fit: Vec<(i32, i32)> = (0..=360)
            .map(|k| {
                let t = k as f64 / 360.0 * 2.0 * PI;
                pt(fourier_density(fabric, t), t)
            })
            .collect();
        root.draw(&PathElement::new(
            fit,
            RGBColor(200, 30, 30).stroke_width(2),
        ))
        .map_err(e)?;
    }
    // Ring values along 22.5°, on a white ground.
    for k in 1..=rings {
        let r = k as f64 * step;
        let label = short_number(r);
        let (lx, ly) = pt(r, PI / 8.0);
        let (x0, y0) = (lx + 3, ly - 17);
        let wl = 8 * label.chars().count() as i32 + 4;
        root.draw(&Rectangle::new(
            [(x0 - 2, y0 - 1), (x0 + wl, y0 + 16)],
            WHITE.mix(0.85).filled(),
        ))
        .map_err(e)?;
        root.draw(&Text::new(label, (x0, y0), ("sans-serif", 14)))
            .map_err(e)?;
    }
    let lines = [
        format!(
            "N = {} normals, F_a = {:.3}, major direction {:.1}°",
            normals.len(),
            fabric.anisotropy,
            fabric.direction.to_degrees()
        ),
        format!(
            "radius: density of normals per radian (rings every {}; isotropic = 1/π = 0.318)",
            short_number(step)
        ),
        "bars: 18 sectors of 10° (θ and θ + 180° alike); red: 2nd-order Fourier fit; 0° = x, 90° = y"
            .to_string(),
    ];
    for (k, l) in lines.iter().enumerate() {
        root.draw(&Text::new(
            l.clone(),
            (12, 690 + 22 * k as i32),
            ("sans-serif", 15),
        ))
        .map_err(e)?;
    }
    Ok(())
}

/// Rose diagram of contact normals (compressive or tensile family) with the
/// second-order Fourier fit, angle labels every 45° and labelled density
/// rings.
pub fn rose(path: &Path, rve: &Rve, compressive: bool) -> anyhow::Result<()> {
    let normals = homogenize::normals(rve, compressive);
    let (fc, ft) = homogenize::fabrics(rve);
    let fabric = if compressive { fc } else { ft };
    let title = if compressive {
        "compressive contact normals (F_n > 0)"
    } else {
        "tensile contact normals (F_n < 0)"
    };
    with_backend(
        path,
        ROSE_SIZE,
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
        assert_eq!(png_size(&files[0]), force_chains_size());
        assert_eq!(png_size(&files[1]), ROSE_SIZE);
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

    /// fig18_paths: a curve is never joined across a gap, and in a bitmap
    /// every segment is its own piece (never one polygon for a whole path).
    #[test]
    fn stroke_pieces_never_join_separate_paths() {
        let nan = f64::NAN;
        let pts = [
            (0.0, 0.0),
            (1.0, 1.0),
            (2.0, 0.5),
            (nan, nan),
            (3.0, 3.0),
            (4.0, 2.0),
            (5.0, nan),
            (6.0, 1.0),
        ];
        let svg = stroke_pieces(&pts, false);
        assert_eq!(
            svg,
            vec![
                vec![(0.0, 0.0), (1.0, 1.0), (2.0, 0.5)],
                vec![(3.0, 3.0), (4.0, 2.0)],
                vec![(6.0, 1.0)],
            ]
        );
        let png = stroke_pieces(&pts, true);
        assert_eq!(
            png,
            vec![
                vec![(0.0, 0.0), (1.0, 1.0)],
                vec![(1.0, 1.0), (2.0, 0.5)],
                vec![(3.0, 3.0), (4.0, 2.0)],
                vec![(6.0, 1.0)],
            ]
        );
        // Every bitmap piece joins two neighbours of the data, never two
        // points on either side of a gap.
        for p in &png {
            if p.len() == 2 {
                let i = pts.iter().position(|q| *q == p[0]).unwrap();
                assert_eq!(pts[i + 1], p[1]);
            }
        }
        assert!(stroke_pieces(&[], true).is_empty());
        assert!(stroke_pieces(&[(nan, 0.0)], true).is_empty());
    }

    /// fig18_paths drew straight strokes that are in neither the data nor
    /// the SVG: a wide path filled as one polygon, which crosses itself
    /// where the path turns back. Draw a path that turns back sharply and
    /// crosses itself into a bitmap, and require every pixel of its colour
    /// to lie within 3 px of one of its segments.
    #[test]
    fn bitmap_curve_has_no_stray_strokes() {
        let (w, h) = (400u32, 300u32);
        // A near-reversal, then a zigzag that crosses itself.
        let mut pts = vec![(0.05, 0.5), (0.95, 0.5), (0.05, 0.503)];
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) as f64) / (1u64 << 31) as f64
        };
        for _ in 0..40 {
            pts.push((0.05 + 0.9 * rnd(), 0.05 + 0.9 * rnd()));
        }
        let color = PALETTE[0];
        let mut buf = vec![255u8; (w * h * 3) as usize];
        let mut px_pts = Vec::new();
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            let mut chart = ChartBuilder::on(&root)
                .build_cartesian_2d(0.0..1.0, 0.0..1.0)
                .unwrap();
            draw_curve(&mut chart, &pts, color, true, "path").unwrap();
            px_pts.extend(pts.iter().map(|p| chart.backend_coord(p)));
            root.present().unwrap();
        }
        let dist = |x: f64, y: f64, a: (i32, i32), b: (i32, i32)| {
            let (ax, ay, bx, by) = (a.0 as f64, a.1 as f64, b.0 as f64, b.1 as f64);
            let (dx, dy) = (bx - ax, by - ay);
            let l2 = dx * dx + dy * dy;
            let t = if l2 > 0.0 {
                (((x - ax) * dx + (y - ay) * dy) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            ((x - ax - t * dx).powi(2) + (y - ay - t * dy).powi(2)).sqrt()
        };
        let mut drawn = 0;
        let mut stray = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let k = ((y * w + x) * 3) as usize;
                if buf[k..k + 3] != [color.0, color.1, color.2] {
                    continue;
                }
                drawn += 1;
                let near = px_pts
                    .windows(2)
                    .map(|s| dist(x as f64, y as f64, s[0], s[1]))
                    .fold(f64::INFINITY, f64::min);
                if near > 3.0 {
                    stray.push((x, y));
                }
            }
        }
        assert!(drawn > 2000, "the curve is drawn ({drawn} pixels)");
        assert!(
            stray.is_empty(),
            "{} pixels off the path, e.g. {:?}",
            stray.len(),
            &stray[..stray.len().min(5)]
        );
    }

    #[test]
    fn round_numbers_for_keys() {
        assert_eq!(round_length(0.3 / 4.0), 0.05);
        assert_eq!(round_length(0.0021), 0.002);
        assert_eq!(ring_step(0.62), 0.2);
        assert_eq!(ring_step(1.0 / std::f64::consts::PI), 0.1);
        assert_eq!(short_number(1e3 * 0.05), "50");
        assert_eq!(short_number(0.2), "0.2");
        assert_eq!(force_label(222.3e3), "222 kN");
        assert_eq!(force_label(55.6), "55.6 N");
        assert_eq!(chain_width(0.0, 10.0), 1);
        assert_eq!(chain_width(-10.0, 10.0), 7);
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

fn draw_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    p: &Panel,
    bitmap: bool,
) -> anyhow::Result<()>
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
        draw_curve(
            &mut chart,
            &s.points,
            PALETTE[k % PALETTE.len()],
            bitmap,
            &s.name,
        )?;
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
    bitmap: bool,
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
        draw_panel(a, p, bitmap)?;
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
        |r| draw_panels(r, panels, cols, true),
        |r| draw_panels(r, panels, cols, false),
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
    let len = round_length(span / 4.0);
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
