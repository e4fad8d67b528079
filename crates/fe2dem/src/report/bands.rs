//! Localisation-band detection in a scalar Gauss-point field (ε_q or ε_v)
//! and each band's tilt, as in the paper's Table 3.
//!
//! Method (deterministic, std only):
//! 1. **Resample** the field onto a square grid (`grid` nodes along the
//!    longer side of the bounding box). With sub-cell polygons a node takes
//!    the value of the polygon containing it (nodes in no polygon are outside
//!    the specimen and ignored); without polygons it takes the nearest
//!    point's value, if that point is within two mean point spacings.
//! 2. **Soft threshold**: z = clamp((v − Q_lo) / (Q_hi − Q_lo), 0, 1) with
//!    Q_lo, Q_hi the `quantile` (0.75) and `top_quantile` (0.99) quantiles
//!    of the resampled values, so the background is 0 and the band ridges
//!    are near 1 whatever the field's units. A field whose contrast
//!    (Q_hi − median) is below `min_contrast` (5 %) of max(|Q_hi|, |median|)
//!    is uniform: no band.
//! 3. **Hough/Radon search**: for every line angle θ ∈ (−90°, 90°] in 0.5°
//!    steps, nodes are binned by their offset ρ = n·x (n = (−sin θ, cos θ),
//!    bin = grid spacing); the score of a strip of `strip_bins` bins is the
//!    sum of z over the strip divided by max(nodes in the strip, nodes of a
//!    strip of 0.8 × the specimen's smaller side) — the mean z along the
//!    strip, with short corner strips penalised.
//! 4. **Pick and remove** (matching pursuit): the best strip whose angle is
//!    ≥ `min_separation_deg` from every band already found is a band if its
//!    strength (score − mean z of the field) is ≥ `min_strength` and, after
//!    the first, ≥ `rel_strength` × the first band's strength. A strip that
//!    only cuts across a corner (its ends on adjacent sides, both nearer the
//!    shared corner than `corner_reach`, 0.7, of their side:
//!    [`Band::cuts_a_corner`]) is not a band: the triangle it cuts off, and
//!    the strip to twice its half-width inwards, are taken out of the
//!    specimen and the search starts again
//!    from step 2, so that the corner's values no longer set the soft
//!    threshold. Its width is
//!    the full width at half maximum of the cross-band profile; z is zeroed
//!    within ± that width of the line before the next search, so a wide band
//!    cannot reappear as a second band at a nearby angle.
//! 5. **Refine** each band by a z-weighted principal-axis fit of the nodes
//!    within ± its width of its line, leaving out the nodes near the other
//!    bands (a crossing's patch is symmetric about each band's axis), three
//!    times, re-centring the strip on the fit. The major axis gives the tilt.
//!
//! 6. **Bent bands** (only when steps 3–4 find no straight band): a band
//!    that is not straight scores low in every straight strip. In the
//!    paper's Case XI at ε1 = 3.5 % the band runs corner to corner (−45° as
//!    a whole), but its ends bend into short +41° streaks at the specimen's
//!    edges, which hold the field's top values, and its dotted middle runs
//!    at about −56°; the best strip is a corner streak at strength 0.27.
//!    Such a band is read as a human reads the map: the nodes at or above
//!    the `ridge_quantile` (0.8) quantile are grouped into 8-connected
//!    components on the grid, and the largest is a band if it is long
//!    (extent along its principal axis ≥ `ridge_span` × the specimen's
//!    smaller side), slender (principal-axis length ratio ≥
//!    `ridge_elongation`) and not the background (≤ `ridge_max_fraction` of
//!    the specimen). Its tilt is the principal axis, its width the FWHM of
//!    a Gaussian with the component's cross-axis spread, and its strength
//!    the mean z over the component above the field mean, as for a strip,
//!    at least `ridge_min_strength` (0.2; the XI band scores 0.28).
//!    It is marked `straight: false`. Noise does not pass: at 20 % of the
//!    nodes above the threshold, well under the 8-connected site
//!    percolation threshold (≈ 0.41), clusters stay a few spacings long.
//!    Crossing bands are left to the strips (a cross is not slender).
//!
//! Angles: tilt to the horizontal, counter-clockwise positive, reported in
//! (−90°, 90°]; σ1 is vertical, so the angle to σ1 is 90° − |tilt|.

/// A scalar field at scattered points, optionally with the sub-cell
/// polygon each point represents (counter-clockwise corners).
#[derive(Debug, Clone, Default)]
pub struct Field {
    /// Point positions.
    pub points: Vec<[f64; 2]>,
    /// Field value per point.
    pub values: Vec<f64>,
    /// The polygon (quadrilateral) each point represents, if known.
    pub cells: Option<Vec<[[f64; 2]; 4]>>,
}

impl Field {
    /// The box around the points, or around the sub-cell polygons if
    /// known: (lower corner, upper corner), or None for an empty field.
    pub fn bounding_box(&self) -> Option<([f64; 2], [f64; 2])> {
        let pts: Vec<[f64; 2]> = match &self.cells {
            Some(c) => c.iter().flatten().copied().collect(),
            None => self.points.clone(),
        };
        if pts.is_empty() {
            return None;
        }
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in &pts {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        Some((lo, hi))
    }
}

/// Detection settings (see the module documentation).
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// Grid nodes along the longer side.
    pub grid: usize,
    /// Lower quantile of the soft threshold (background level).
    pub quantile: f64,
    /// Upper quantile (ridge level).
    pub top_quantile: f64,
    /// Strip width of the Hough search in grid spacings.
    pub strip_bins: usize,
    /// Angle step of the search (degrees).
    pub angle_step_deg: f64,
    /// Smallest angle between two reported bands (degrees).
    pub min_separation_deg: f64,
    /// Most bands reported.
    pub max_bands: usize,
    /// A later band's strength relative to the first band's.
    pub rel_strength: f64,
    /// Smallest strength (mean z along the band above the field mean).
    pub min_strength: f64,
    /// Smallest contrast (Q_hi − median) / max(|Q_hi|, |median|) of a
    /// field with bands.
    pub min_contrast: f64,
    /// Threshold quantile of the bent-band search (step 6).
    pub ridge_quantile: f64,
    /// Smallest extent of a bent band along its axis, in units of the
    /// specimen's smaller side.
    pub ridge_span: f64,
    /// Smallest ratio of a bent band's principal-axis lengths.
    pub ridge_elongation: f64,
    /// Largest fraction of the specimen's nodes in a bent band.
    pub ridge_max_fraction: f64,
    /// Smallest strength of a bent band (lower than `min_strength`: its
    /// mean z runs over the whole component, edges down to the threshold
    /// included, where a strip's runs over its three-bin core).
    pub ridge_min_strength: f64,
    /// A strip whose ends lie on adjacent sides, both nearer the shared
    /// corner than this fraction of their side, is a corner strip
    /// ([`Band::cuts_a_corner`]): taken out of the field and the search
    /// started again (step 4), and no bent band either. 0 keeps them.
    pub corner_reach: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            grid: 96,
            quantile: 0.75,
            top_quantile: 0.99,
            strip_bins: 3,
            angle_step_deg: 0.5,
            min_separation_deg: 20.0,
            max_bands: 4,
            rel_strength: 0.35,
            min_strength: 0.3,
            min_contrast: 0.05,
            ridge_quantile: 0.8,
            ridge_span: 0.8,
            ridge_elongation: 3.0,
            ridge_max_fraction: 0.3,
            ridge_min_strength: 0.2,
            corner_reach: 0.7,
        }
    }
}

/// One detected band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// Tilt to the horizontal (degrees, CCW positive, in (−90, 90]).
    pub tilt_deg: f64,
    /// Angle to σ1 (vertical): 90° − |tilt|.
    pub to_sigma1_deg: f64,
    /// A point on the band's axis (weighted centroid).
    pub centre: [f64; 2],
    /// Full width at half maximum across the band (length units).
    pub width: f64,
    /// Mean normalised field along the band above the field mean (0–1).
    pub strength: f64,
    /// Found as a straight strip (steps 3–5); false for a bent band
    /// (step 6), whose tilt is that of the band as a whole.
    pub straight: bool,
}

impl Band {
    /// Whether the band's axis runs within one and a half elements (three
    /// Gauss sub-cells: the end row or column of elements and the half-width
    /// of a band one element wide) of one side of `field` over its whole
    /// length: a strip along a platen or a lateral edge, not a band through
    /// the specimen. The sub-cell size is the median one along each axis
    /// (without cells, the extent over √(points)).
    pub fn along_an_edge(&self, field: &Field) -> bool {
        let Some((lo, hi)) = field.bounding_box() else {
            return false;
        };
        // The median sub-cell extent along x and y.
        let sub: [f64; 2] = [0, 1].map(|k| match &field.cells {
            Some(c) => {
                let mut e: Vec<f64> = c
                    .iter()
                    .map(|q| {
                        let v = q.iter().map(|p| p[k]);
                        v.clone().fold(f64::NEG_INFINITY, f64::max)
                            - v.fold(f64::INFINITY, f64::min)
                    })
                    .collect();
                e.sort_by(f64::total_cmp);
                e[e.len() / 2]
            }
            None => (hi[k] - lo[k]) / (field.points.len() as f64).sqrt(),
        });
        let Some((a, b)) = self.segment_in(lo, hi) else {
            return false;
        };
        (0..2).any(|k| {
            let edge = 3.0 * sub[k];
            (a[k] - lo[k] < edge && b[k] - lo[k] < edge)
                || (hi[k] - a[k] < edge && hi[k] - b[k] < edge)
        })
    }

    /// Whether the band's axis only cuts across a corner of `field`'s
    /// bounding box: its two ends lie on adjacent sides, and neither is
    /// farther from the corner those sides share than `reach` of its side.
    /// Such a strip cuts off a triangle (in the Case II run with the
    /// shear-relaxed cell at 4.5 %, of legs 0.30 and 0.61 of the sides) and
    /// is not a band through the specimen: the paper's bands join opposite
    /// sides, or run from a corner (Figs. 7, 8, 10, 12, 14). A band near a
    /// platen that leaves through it, far along (a leg past `reach`), still
    /// crosses the specimen. An axis that ends in a corner, or lies along a
    /// side ([`Band::along_an_edge`]), is not a corner strip.
    pub fn cuts_a_corner(&self, field: &Field, reach: f64) -> bool {
        self.corner_cut(field, reach).is_some()
    }

    /// The corner that the band's axis cuts across
    /// ([`Band::cuts_a_corner`]), or None.
    pub fn corner_cut(&self, field: &Field, reach: f64) -> Option<[f64; 2]> {
        let (lo, hi) = field.bounding_box()?;
        let (a, b) = self.segment_in(lo, hi)?;
        // Sides: 0 left, 1 right, 2 bottom, 3 top; a clipped end lies on one
        // or two (a corner) to rounding.
        let tol = 1e-9 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let sides = |p: [f64; 2]| -> Vec<usize> {
            let d = [p[0] - lo[0], hi[0] - p[0], p[1] - lo[1], hi[1] - p[1]];
            (0..4).filter(|&s| d[s].abs() <= tol).collect()
        };
        let (sa, sb) = (sides(a), sides(b));
        let (&[s], &[t]) = (sa.as_slice(), sb.as_slice()) else {
            return None;
        };
        // Opposite sides (or the same one) are 0/1 and 2/3.
        if s / 2 == t / 2 {
            return None;
        }
        let corner = |s: usize, t: usize| {
            let (v, h) = if s < 2 { (s, t) } else { (t, s) };
            [
                if v == 0 { lo[0] } else { hi[0] },
                if h == 2 { lo[1] } else { hi[1] },
            ]
        };
        let c = corner(s, t);
        let leg = |p: [f64; 2], side: usize| {
            let len = if side < 2 {
                hi[1] - lo[1]
            } else {
                hi[0] - lo[0]
            };
            ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sqrt() / len
        };
        (leg(a, s).max(leg(b, t)) < reach).then_some(c)
    }

    /// The band axis clipped to a box: two end points, or None.
    pub fn segment_in(&self, lo: [f64; 2], hi: [f64; 2]) -> Option<([f64; 2], [f64; 2])> {
        let t = self.tilt_deg.to_radians();
        let d = [t.cos(), t.sin()];
        let c = self.centre;
        // Liang–Barsky clipping of c + s d.
        let (mut s0, mut s1) = (-1e300_f64, 1e300_f64);
        for k in 0..2 {
            if d[k].abs() < 1e-12 {
                if c[k] < lo[k] || c[k] > hi[k] {
                    return None;
                }
            } else {
                let a = (lo[k] - c[k]) / d[k];
                let b = (hi[k] - c[k]) / d[k];
                s0 = s0.max(a.min(b));
                s1 = s1.min(a.max(b));
            }
        }
        (s1 > s0).then(|| {
            (
                [c[0] + s0 * d[0], c[1] + s0 * d[1]],
                [c[0] + s1 * d[0], c[1] + s1 * d[1]],
            )
        })
    }
}

/// Map an angle in degrees to (−90, 90].
pub fn wrap_tilt(a: f64) -> f64 {
    let mut a = a % 180.0;
    if a <= -90.0 {
        a += 180.0;
    }
    if a > 90.0 {
        a -= 180.0;
    }
    a
}

/// Smallest difference between two line angles (degrees, 0–90).
pub fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(180.0);
    d.min(180.0 - d)
}

/// The `q`-quantile (0–1) of finite values (linear interpolation).
pub fn quantile(vals: &[f64], q: f64) -> Option<f64> {
    let mut v: Vec<f64> = vals.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let r = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let i = r.floor() as usize;
    let j = (i + 1).min(v.len() - 1);
    Some(v[i] + (r - i as f64) * (v[j] - v[i]))
}

fn in_quad(p: [f64; 2], q: &[[f64; 2]; 4]) -> bool {
    // Works for convex and mildly non-convex quads of either orientation:
    // even–odd ray casting.
    let mut inside = false;
    for k in 0..4 {
        let a = q[k];
        let b = q[(k + 1) % 4];
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// The resampled grid: node positions and values (NaN outside).
struct Grid {
    pos: Vec<[f64; 2]>,
    val: Vec<f64>,
    nx: usize,
    ny: usize,
    h: f64,
    short_side: f64,
}

fn resample(field: &Field, n: usize) -> Result<Grid, String> {
    if field.points.len() != field.values.len() {
        return Err(format!(
            "{} points but {} values",
            field.points.len(),
            field.values.len()
        ));
    }
    if let Some(c) = &field.cells
        && c.len() != field.points.len()
    {
        return Err(format!(
            "{} points but {} cells",
            field.points.len(),
            c.len()
        ));
    }
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let mut grow = |p: &[f64; 2]| {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    };
    match &field.cells {
        Some(cells) => cells.iter().flatten().for_each(&mut grow),
        None => field.points.iter().for_each(&mut grow),
    }
    let (w, hgt) = (hi[0] - lo[0], hi[1] - lo[1]);
    if !(w.is_finite() && hgt.is_finite()) || w <= 0.0 || hgt <= 0.0 {
        return Err("the field has no extent".into());
    }
    let n = n.max(8);
    let h = w.max(hgt) / n as f64;
    let nx = ((w / h).round() as usize).max(1);
    let ny = ((hgt / h).round() as usize).max(1);
    let hx = w / nx as f64;
    let hy = hgt / ny as f64;
    let mut pos = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            pos.push([lo[0] + (i as f64 + 0.5) * hx, lo[1] + (j as f64 + 0.5) * hy]);
        }
    }
    let mut val = vec![f64::NAN; nx * ny];
    match &field.cells {
        Some(cells) => {
            for (c, q) in cells.iter().enumerate() {
                let v = field.values[c];
                let (mut a, mut b) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                for p in q {
                    for k in 0..2 {
                        a[k] = a[k].min(p[k]);
                        b[k] = b[k].max(p[k]);
                    }
                }
                let i0 = (((a[0] - lo[0]) / hx - 0.5).floor().max(0.0)) as usize;
                let i1 = ((((b[0] - lo[0]) / hx - 0.5).ceil()) as usize).min(nx - 1);
                let j0 = (((a[1] - lo[1]) / hy - 0.5).floor().max(0.0)) as usize;
                let j1 = ((((b[1] - lo[1]) / hy - 0.5).ceil()) as usize).min(ny - 1);
                for j in j0..=j1 {
                    for i in i0..=i1 {
                        let k = j * nx + i;
                        if val[k].is_nan() && in_quad(pos[k], q) {
                            val[k] = v;
                        }
                    }
                }
            }
        }
        None => {
            let spacing = (w * hgt / field.points.len().max(1) as f64).sqrt();
            let cut2 = (2.0 * spacing).powi(2);
            for (k, p) in pos.iter().enumerate() {
                let mut best = (f64::INFINITY, f64::NAN);
                for (q, &v) in field.points.iter().zip(&field.values) {
                    let d2 = (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
                    if d2 < best.0 {
                        best = (d2, v);
                    }
                }
                if best.0 <= cut2 {
                    val[k] = best.1;
                }
            }
        }
    }
    Ok(Grid {
        pos,
        val,
        nx,
        ny,
        h: hx.max(hy),
        short_side: w.min(hgt),
    })
}

struct Line {
    theta: f64,
    rho: f64,
    half: f64,
}

fn normal(theta: f64) -> [f64; 2] {
    [-theta.sin(), theta.cos()]
}

/// Sums z and counts the active points in strips one grid spacing wide
/// across the direction n (bin b holds n·p in [b h − diag, (b + 1) h − diag)).
fn bin_across(
    g: &Grid,
    active: &[usize],
    z: &[f64],
    n: [f64; 2],
    diag: f64,
    sum: &mut [f64],
    cnt: &mut [f64],
) {
    sum.fill(0.0);
    cnt.fill(0.0);
    for &a in active {
        let p = g.pos[a];
        let r = n[0] * p[0] + n[1] * p[1];
        let b = ((r + diag) / g.h) as usize;
        if b < sum.len() {
            sum[b] += z[a];
            cnt[b] += 1.0;
        }
    }
}

/// Best strip over all allowed angles: (θ rad, ρ centre, score, profile
/// half-maximum width).
fn hough(
    g: &Grid,
    z: &[f64],
    active: &[usize],
    opts: &Options,
    taken: &[f64],
) -> Option<(f64, f64, f64, f64)> {
    let k = opts.strip_bins.max(1);
    let lref = 0.8 * g.short_side / g.h;
    let denom_min = lref * k as f64;
    let steps = (180.0 / opts.angle_step_deg).round() as usize;
    let diag = g
        .pos
        .iter()
        .map(|p| p[0].abs().max(p[1].abs()))
        .fold(0.0, f64::max)
        * 1.5
        + g.h;
    let nb = (2.0 * diag / g.h).ceil() as usize + 2;
    let mut best: Option<(f64, f64, f64, f64)> = None;
    let mut sum = vec![0.0_f64; nb];
    let mut cnt = vec![0.0_f64; nb];
    for s in 1..=steps {
        let deg = -90.0 + s as f64 * opts.angle_step_deg;
        if taken
            .iter()
            .any(|&t| angle_diff(t, deg) < opts.min_separation_deg)
        {
            continue;
        }
        let th = deg.to_radians();
        let n = normal(th);
        bin_across(g, active, z, n, diag, &mut sum, &mut cnt);
        let (mut ws, mut wc) = (0.0_f64, 0.0_f64);
        for b in 0..nb {
            ws += sum[b];
            wc += cnt[b];
            if b >= k {
                ws -= sum[b - k];
                wc -= cnt[b - k];
            }
            if b + 1 >= k && wc > 0.0 {
                let score = ws / wc.max(denom_min);
                if best.is_none_or(|x| score > x.2 + 1e-12) {
                    // Centre of the window: bins b+1-k ..= b.
                    let centre = (b as f64 + 1.0 - k as f64 / 2.0) * g.h - diag;
                    best = Some((th, centre, score, 0.0));
                }
            }
        }
    }
    let (th, rho, score, _) = best?;
    // Cross-band profile at the best angle, one bin per grid spacing.
    let n = normal(th);
    bin_across(g, active, z, n, diag, &mut sum, &mut cnt);
    let prof: Vec<f64> = (0..nb).map(|b| sum[b] / cnt[b].max(lref)).collect();
    let zbar = active.iter().map(|&a| z[a]).sum::<f64>() / active.len() as f64;
    let bc = (((rho + diag) / g.h) as usize).min(nb - 1);
    let peak = (bc.saturating_sub(k)..=(bc + k).min(nb - 1))
        .map(|b| prof[b])
        .fold(0.0, f64::max);
    let halfv = zbar + 0.5 * (peak - zbar);
    let mut lo = bc;
    while lo > 0 && prof[lo - 1] >= halfv {
        lo -= 1;
    }
    let mut hi = bc;
    while hi + 1 < nb && prof[hi + 1] >= halfv {
        hi += 1;
    }
    let fwhm = (hi + 1 - lo) as f64 * g.h;
    Some((th, rho, score, fwhm))
}

/// Find the bands of a field (strongest first).
pub fn detect(field: &Field, opts: &Options) -> Result<Vec<Band>, String> {
    let g = resample(field, opts.grid)?;
    Ok(detect_on(g, field, opts, 2 * opts.max_bands))
}

/// Steps 2–6 on the resampled grid; a corner strip's nodes are taken out
/// of the grid and the search starts again, at most `corners_left` times.
fn detect_on(mut g: Grid, field: &Field, opts: &Options, corners_left: usize) -> Vec<Band> {
    let active: Vec<usize> = (0..g.val.len()).filter(|&k| g.val[k].is_finite()).collect();
    if active.len() < 16 {
        return Vec::new();
    }
    let vals: Vec<f64> = active.iter().map(|&k| g.val[k]).collect();
    let qlo = quantile(&vals, opts.quantile).unwrap_or(0.0);
    let qhi = quantile(&vals, opts.top_quantile).unwrap_or(0.0);
    let qmed = quantile(&vals, 0.5).unwrap_or(0.0);
    let scale = qhi.abs().max(qmed.abs()).max(1e-300);
    // A (nearly) uniform field has no band, however its noise is scaled.
    if (qhi - qlo) <= 1e-12 * scale || (qhi - qmed) < opts.min_contrast * scale {
        return Vec::new();
    }
    let z0: Vec<f64> = g
        .val
        .iter()
        .map(|v| {
            if v.is_finite() {
                ((v - qlo) / (qhi - qlo)).clamp(0.0, 1.0)
            } else {
                0.0
            }
        })
        .collect();
    let mut z = z0.clone();
    let mut lines: Vec<Line> = Vec::new();
    let mut strengths: Vec<f64> = Vec::new();
    let mut taken: Vec<f64> = Vec::new();
    while lines.len() < opts.max_bands {
        let zbar = active.iter().map(|&a| z[a]).sum::<f64>() / active.len() as f64;
        let Some((th, rho, score, fwhm)) = hough(&g, &z, &active, opts, &taken) else {
            break;
        };
        let strength = score - zbar;
        if strength < opts.min_strength
            || strengths
                .first()
                .is_some_and(|&s1| strength < opts.rel_strength * s1)
        {
            break;
        }
        let half = fwhm.max(2.0 * g.h);
        let n = normal(th);
        for &a in &active {
            let p = g.pos[a];
            if (n[0] * p[0] + n[1] * p[1] - rho).abs() <= half {
                z[a] = 0.0;
            }
        }
        // The strip's line as a band (a point on it and its tilt), for the
        // corner test of step 4.
        let strip = Band {
            tilt_deg: th.to_degrees(),
            to_sigma1_deg: 0.0,
            centre: [rho * n[0], rho * n[1]],
            width: half,
            strength,
            straight: true,
        };
        if opts.corner_reach > 0.0
            && let Some(c) = strip.corner_cut(field, opts.corner_reach)
        {
            // The corner (the triangle the strip cuts off, and the strip to
            // twice its half-width inwards, so that its flank does not come
            // back as a strip beside it) is left out of the specimen for
            // the search, its top values out of the soft threshold, and the
            // search starts again, so that a weaker band through the
            // specimen is scaled against the rest of the field, not against
            // the corner.
            if corners_left == 0 {
                break;
            }
            let side = (n[0] * c[0] + n[1] * c[1] - rho).signum();
            for &a in &active {
                if side * (n[0] * g.pos[a][0] + n[1] * g.pos[a][1] - rho) >= -2.0 * half {
                    g.val[a] = f64::NAN;
                }
            }
            return detect_on(g, field, opts, corners_left - 1);
        }
        taken.push(th.to_degrees());
        strengths.push(strength);
        lines.push(Line {
            theta: th,
            rho,
            half,
        });
    }
    // Principal-axis refinement on the unmodified z.
    let mut bands = Vec::with_capacity(lines.len());
    for (i, l) in lines.iter().enumerate() {
        let (mut th, mut rho) = (l.theta, l.rho);
        let mut centre = [0.0; 2];
        for _ in 0..3 {
            let n = normal(th);
            let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
            let mut pts = Vec::new();
            for &a in &active {
                let p = g.pos[a];
                if (n[0] * p[0] + n[1] * p[1] - rho).abs() > l.half {
                    continue;
                }
                let near_other = lines.iter().enumerate().any(|(j, o)| {
                    let m = normal(o.theta);
                    j != i && (m[0] * p[0] + m[1] * p[1] - o.rho).abs() <= o.half
                });
                if near_other || z0[a] <= 0.0 {
                    continue;
                }
                let w = z0[a];
                sw += w;
                sx += w * p[0];
                sy += w * p[1];
                pts.push((p, w));
            }
            if sw <= 0.0 {
                break;
            }
            let c = [sx / sw, sy / sw];
            let (mut cxx, mut cyy, mut cxy) = (0.0, 0.0, 0.0);
            for (p, w) in &pts {
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                cxx += w * dx * dx;
                cyy += w * dy * dy;
                cxy += w * dx * dy;
            }
            th = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
            let n = normal(th);
            rho = n[0] * c[0] + n[1] * c[1];
            centre = c;
        }
        let tilt = wrap_tilt(th.to_degrees());
        bands.push(Band {
            tilt_deg: tilt,
            to_sigma1_deg: 90.0 - tilt.abs(),
            centre,
            width: l.half,
            strength: strengths[i],
            straight: true,
        });
    }
    if bands.is_empty()
        && let Some(b) = bent_band(&g, &z0, &active, opts)
        && !(opts.corner_reach > 0.0 && b.cuts_a_corner(field, opts.corner_reach))
    {
        bands.push(b);
    }
    bands
}

/// Step 6: the largest 8-connected component of the nodes at or above the
/// `ridge_quantile` quantile, if it is a long slender band.
fn bent_band(g: &Grid, z0: &[f64], active: &[usize], opts: &Options) -> Option<Band> {
    let vals: Vec<f64> = active.iter().map(|&k| g.val[k]).collect();
    let t = quantile(&vals, opts.ridge_quantile)?;
    let above = |k: usize| g.val[k].is_finite() && g.val[k] >= t;
    let mut label = vec![usize::MAX; g.val.len()];
    let mut best: Vec<usize> = Vec::new();
    let mut stack = Vec::new();
    for &start in active {
        if label[start] != usize::MAX || !above(start) {
            continue;
        }
        let mut comp = vec![start];
        label[start] = start;
        stack.push(start);
        while let Some(k) = stack.pop() {
            let (i, j) = ((k % g.nx) as isize, (k / g.nx) as isize);
            for dj in -1..=1_isize {
                for di in -1..=1_isize {
                    let (ii, jj) = (i + di, j + dj);
                    if ii < 0 || jj < 0 || ii >= g.nx as isize || jj >= g.ny as isize {
                        continue;
                    }
                    let m = jj as usize * g.nx + ii as usize;
                    if label[m] == usize::MAX && above(m) {
                        label[m] = start;
                        comp.push(m);
                        stack.push(m);
                    }
                }
            }
        }
        if comp.len() > best.len() {
            best = comp;
        }
    }
    let n = best.len() as f64;
    if best.len() < 16 || n > opts.ridge_max_fraction * active.len() as f64 {
        return None;
    }
    let c = best.iter().fold([0.0; 2], |c, &k| {
        [c[0] + g.pos[k][0] / n, c[1] + g.pos[k][1] / n]
    });
    let (mut cxx, mut cyy, mut cxy) = (0.0, 0.0, 0.0);
    for &k in &best {
        let (dx, dy) = (g.pos[k][0] - c[0], g.pos[k][1] - c[1]);
        cxx += dx * dx / n;
        cyy += dy * dy / n;
        cxy += dx * dy / n;
    }
    let th = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
    let mid = 0.5 * (cxx + cyy);
    let rad = (0.25 * (cxx - cyy).powi(2) + cxy * cxy).sqrt();
    let (l1, l2) = (mid + rad, (mid - rad).max(0.0));
    let d = [th.cos(), th.sin()];
    let (mut s0, mut s1) = (f64::INFINITY, f64::NEG_INFINITY);
    for &k in &best {
        let s = (g.pos[k][0] - c[0]) * d[0] + (g.pos[k][1] - c[1]) * d[1];
        s0 = s0.min(s);
        s1 = s1.max(s);
    }
    let span = s1 - s0 + g.h;
    if span < opts.ridge_span * g.short_side || l1 < opts.ridge_elongation.powi(2) * l2 {
        return None;
    }
    let zbar = active.iter().map(|&a| z0[a]).sum::<f64>() / active.len() as f64;
    let zc = best.iter().map(|&k| z0[k]).sum::<f64>() / n;
    let strength = zc - zbar;
    if strength < opts.ridge_min_strength {
        return None;
    }
    let tilt = wrap_tilt(th.to_degrees());
    Some(Band {
        tilt_deg: tilt,
        to_sigma1_deg: 90.0 - tilt.abs(),
        centre: c,
        width: (2.0 * (2.0 * 2f64.ln()).sqrt() * l2.sqrt()).max(g.h),
        strength,
        straight: false,
    })
}
