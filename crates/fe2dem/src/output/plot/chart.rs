//! Line charts: curves and vertical marker lines.

use super::*;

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
