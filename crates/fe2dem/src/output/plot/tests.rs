//! Tests of the figures: sizes, strokes, labels, colour maps.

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
    let rve = crate::assets::reference_cell().unwrap();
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
