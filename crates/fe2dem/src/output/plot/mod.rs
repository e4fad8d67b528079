//! Figures with plotters: line charts (curves with marked stages), force
//! chains of a cell and contact-normal rose diagrams (paper Figs. 3, 9, 12,
//! 20, 21). Text uses the bundled DejaVu Sans (no system font libraries).
//! The format follows the file extension: `.png` or `.svg`.
//!
//! Files: `chart` (line charts), `cell` (force chains, roses), `panels`
//! (multi-panel charts with markers), `maps` (contour maps of Gauss-point
//! fields with a fixed colour bar); here the font, the palette, the
//! backends and the curve drawing they share; `tests`.

mod cell;
mod chart;
mod maps;
mod panels;
#[cfg(test)]
mod tests;

pub use cell::*;
pub use chart::*;
pub use maps::*;
pub use panels::*;

use anyhow::Context;
use dem::Rve;
use dem::homogenize;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();
const DEJAVU: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");

/// Register the bundled font as "sans-serif" (idempotent).
pub fn init_font() {
    FONT.call_once(|| {
        // The bundled font is valid; a failure here would be a build defect.
        if plotters::style::register_font("sans-serif", FontStyle::Normal, DEJAVU).is_err() {
            tracing::warn!("could not register the bundled DejaVu font");
        }
    });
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
