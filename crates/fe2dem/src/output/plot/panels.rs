//! Multi-panel charts with point markers and horizontal lines (the
//! report's figures).

use super::*;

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
