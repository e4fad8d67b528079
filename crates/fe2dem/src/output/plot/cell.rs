//! Pictures of one cell: force chains and contact-normal roses (paper
//! Figs. 3, 20, 21).

use super::*;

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
