//! Contour maps of Gauss-point fields on the deformed mesh with a fixed
//! colour bar.

use super::*;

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
