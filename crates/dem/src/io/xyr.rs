//! Packing text format v1 (`.xyr`, `docs/cli.md`, "Packing text format v1"),
//! for exchange with other codes.
//!
//! ```text
//! # fe2dem packing text v1        <- first line, exactly
//! cell <Hxx> <Hxy> <Hyx> <Hyy>    # H row-major; its columns are the base vectors (m)
//! thickness <t>                   # out-of-plane thickness (m)
//! <x> <y> <r>                     # one disk per line (m), numbered 0, 1, 2 … in file order
//! bond <i> <j> <kx> <ky> [<fsx> <fsy>]      # bonded pair; j's image shifted by H·k
//! contact <i> <j> <kx> <ky> <fsx> <fsy>     # unbonded contact's shear-force history
//! ```
//!
//! `#` starts a comment anywhere; blank lines are ignored. The branch vector
//! of a pair is x_j + H·k − x_i, and fs is the shear force on disk j (N,
//! global frame); it is 0 when a `bond` line omits it.
//!
//! Checks made by [`parse_xyr`] (each error gives the 1-based line and the
//! reason): the version line; exactly one `cell` line (4 finite numbers,
//! det H > 0) and one `thickness` line (finite, > 0); disk lines of 3 finite
//! numbers with r > 0, at least one disk; pair lines with the right number of
//! values, indices in range, no pair of a disk with itself at k = 0, no
//! duplicate pair ((i, j, k) and (j, i, −k) are the same pair, across `bond`
//! and `contact` lines); and the cell's perpendicular height along each axis,
//! det H / |other column|, must exceed 4 r_max (a disk may not touch its own
//! periodic image); no two disks closer (centre to centre, periodic images
//! included) than the larger radius (a duplicated line, or one disk's centre
//! inside another); a leading byte-order mark is dropped.
//!
//! [`write_xyr`] writes numbers in Rust's shortest round-trip form, so
//! writing and parsing again gives back the same bits.

use crate::error::InputError;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// The exact first line of a v1 packing text.
pub const XYR_VERSION_LINE: &str = "# fe2dem packing text v1";

/// A packing as written in a `.xyr` file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct XyrPacking {
    /// Cell matrix H row-major: `[Hxx, Hxy, Hyx, Hyy]` (m). Its columns
    /// (Hxx, Hyx) and (Hxy, Hyy) are the cell's base vectors.
    pub cell: [f64; 4],
    /// Out-of-plane thickness (m).
    pub thickness: f64,
    /// Disks `[x, y, r]` (m), numbered in this order.
    pub disks: Vec<[f64; 3]>,
    /// `bond` lines, in file order.
    pub bonds: Vec<PairLine>,
    /// `contact` lines, in file order.
    pub contacts: Vec<PairLine>,
    /// Header comments: the comment lines after the version line and before
    /// the first data line, without the leading `#` and one following space.
    pub comments: Vec<String>,
}

/// One `bond` or `contact` line.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PairLine {
    /// First disk (index in file order).
    pub i: usize,
    /// Second disk; its image is shifted by H·k.
    pub j: usize,
    /// Image shift k (integers): branch vector = x_j + H·k − x_i.
    pub k: [i32; 2],
    /// Shear force on disk j, global frame (N).
    pub fs: [f64; 2],
}

fn line_err(source: &str, line: usize, reason: String) -> InputError {
    InputError::Line {
        source: source.to_string(),
        line,
        reason,
    }
}

/// Shortens what was found for quoting in a message.
fn quote(s: &str) -> String {
    const MAX: usize = 60;
    if s.chars().count() > MAX {
        let short: String = s.chars().take(MAX).collect();
        format!("`{short}…`")
    } else {
        format!("`{s}`")
    }
}

/// Parses a finite f64; `what` names the value for the message.
fn num(tok: &str, what: &str) -> Result<f64, String> {
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) => Err(format!(
            "{what} must be a finite number, found {} ({v})",
            quote(tok)
        )),
        Err(_) => Err(format!("{what} must be a number, found {}", quote(tok))),
    }
}

fn index(tok: &str, what: &str) -> Result<usize, String> {
    tok.parse::<usize>().map_err(|_| {
        format!(
            "{what} must be a disk index (a non-negative integer), found {}",
            quote(tok)
        )
    })
}

fn shift(tok: &str, what: &str) -> Result<i32, String> {
    tok.parse::<i32>().map_err(|_| {
        format!(
            "{what} must be an integer image shift, found {}",
            quote(tok)
        )
    })
}

/// Parses the values of a `bond` (`with_fs_optional`) or `contact` line.
fn pair(kw: &str, vals: &[&str], fs_optional: bool) -> Result<PairLine, String> {
    let ok = vals.len() == 6 || (fs_optional && vals.len() == 4);
    if !ok {
        let expected = if fs_optional {
            "`bond <i> <j> <kx> <ky> [<fsx> <fsy>]` (4 or 6 values)"
        } else {
            "`contact <i> <j> <kx> <ky> <fsx> <fsy>` (6 values)"
        };
        return Err(format!(
            "wrong number of values on a `{kw}` line: expected {expected}, found {}",
            vals.len()
        ));
    }
    let mut p = PairLine {
        i: index(vals[0], "i")?,
        j: index(vals[1], "j")?,
        k: [shift(vals[2], "kx")?, shift(vals[3], "ky")?],
        fs: [0.0, 0.0],
    };
    if vals.len() == 6 {
        p.fs = [num(vals[4], "fsx")?, num(vals[5], "fsy")?];
    }
    Ok(p)
}

/// The canonical form of a pair: (i, j, k) and (j, i, −k) are the same.
fn canonical(p: &PairLine) -> (usize, usize, [i64; 2]) {
    let k = [i64::from(p.k[0]), i64::from(p.k[1])];
    let neg = [-k[0], -k[1]];
    if p.i < p.j || (p.i == p.j && k >= neg) {
        (p.i, p.j, k)
    } else {
        (p.j, p.i, neg)
    }
}

/// Parses a v1 packing text. `source` names it in error messages.
pub fn parse_xyr(text: &str, source: &str) -> Result<XyrPacking, InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let first = lines.next().map(|(_, l)| l);
    match first {
        Some(l) if l.trim_end() == XYR_VERSION_LINE => {}
        Some(l) => {
            return Err(line_err(
                source,
                1,
                format!(
                    "wrong or missing version line: expected exactly `{XYR_VERSION_LINE}`, found {}",
                    quote(l)
                ),
            ));
        }
        None => {
            return Err(line_err(
                source,
                1,
                format!("missing version line: expected `{XYR_VERSION_LINE}`, found an empty file"),
            ));
        }
    }

    let mut p = XyrPacking::default();
    let mut cell_line: Option<usize> = None;
    let mut thickness_line: Option<usize> = None;
    let mut in_header = true;
    let mut bond_lines: Vec<usize> = Vec::new();
    let mut contact_lines: Vec<usize> = Vec::new();
    let mut disk_lines: Vec<usize> = Vec::new();
    let mut last_line = 1;

    for (n, raw) in lines {
        last_line = n;
        let data = match raw.find('#') {
            Some(h) => {
                if in_header && raw[..h].trim().is_empty() {
                    let c = &raw[h + 1..];
                    let c = c.strip_prefix(' ').unwrap_or(c);
                    let c = c.strip_suffix('\r').unwrap_or(c);
                    p.comments.push(c.to_string());
                    continue;
                }
                &raw[..h]
            }
            None => raw,
        };
        let toks: Vec<&str> = data.split_whitespace().collect();
        let Some(&kw) = toks.first() else {
            continue;
        };
        in_header = false;
        let vals = &toks[1..];
        let e = |reason: String| line_err(source, n, reason);
        match kw {
            "cell" => {
                if let Some(prev) = cell_line {
                    return Err(e(format!(
                        "a second `cell` line (the first is on line {prev}); exactly one is allowed"
                    )));
                }
                if vals.len() != 4 {
                    return Err(e(format!(
                        "wrong number of values on the `cell` line: expected `cell <Hxx> <Hxy> <Hyx> <Hyy>` (4 values), found {}",
                        vals.len()
                    )));
                }
                let names = ["Hxx", "Hxy", "Hyx", "Hyy"];
                for (c, (tok, name)) in vals.iter().zip(names).enumerate() {
                    p.cell[c] = num(tok, name).map_err(e)?;
                }
                let [a, b, c, d] = p.cell;
                let det = a * d - b * c;
                if !(det.is_finite() && det > 0.0) {
                    return Err(e(format!(
                        "the cell matrix must have a positive determinant, found det H = Hxx·Hyy − Hxy·Hyx = {det}"
                    )));
                }
                cell_line = Some(n);
            }
            "thickness" => {
                if let Some(prev) = thickness_line {
                    return Err(e(format!(
                        "a second `thickness` line (the first is on line {prev}); exactly one is allowed"
                    )));
                }
                if vals.len() != 1 {
                    return Err(e(format!(
                        "wrong number of values on the `thickness` line: expected `thickness <t>` (1 value), found {}",
                        vals.len()
                    )));
                }
                let t = num(vals[0], "the thickness").map_err(e)?;
                if t <= 0.0 {
                    return Err(e(format!("the thickness must be positive, found {t}")));
                }
                p.thickness = t;
                thickness_line = Some(n);
            }
            "bond" => {
                p.bonds.push(pair(kw, vals, true).map_err(e)?);
                bond_lines.push(n);
            }
            "contact" => {
                p.contacts.push(pair(kw, vals, false).map_err(e)?);
                contact_lines.push(n);
            }
            _ => {
                let is_number = kw
                    .chars()
                    .next()
                    .is_some_and(|c| c.is_ascii_digit() || matches!(c, '+' | '-' | '.'))
                    || kw.parse::<f64>().is_ok();
                if !is_number {
                    return Err(e(format!(
                        "unknown keyword {}: expected `cell`, `thickness`, `bond`, `contact` or a disk line `<x> <y> <r>`",
                        quote(kw)
                    )));
                }
                if toks.len() != 3 {
                    return Err(e(format!(
                        "wrong number of values on a disk line: expected `<x> <y> <r>` (3 values), found {}",
                        toks.len()
                    )));
                }
                let x = num(toks[0], "x").map_err(e)?;
                let y = num(toks[1], "y").map_err(e)?;
                let r = num(toks[2], "the radius r").map_err(e)?;
                if r <= 0.0 {
                    return Err(e(format!(
                        "the radius must be positive, found r = {r} (disk {})",
                        p.disks.len()
                    )));
                }
                p.disks.push([x, y, r]);
                disk_lines.push(n);
            }
        }
    }

    let eof = |what: &str| {
        line_err(
            source,
            last_line,
            format!("end of file reached without {what}"),
        )
    };
    let Some(cell_line) = cell_line else {
        return Err(eof(
            "a `cell` line (expected `cell <Hxx> <Hxy> <Hyx> <Hyy>`)",
        ));
    };
    if thickness_line.is_none() {
        return Err(eof("a `thickness` line (expected `thickness <t>`)"));
    }
    if p.disks.is_empty() {
        return Err(eof("any disk line (expected `<x> <y> <r>`)"));
    }

    // The cell must be large enough that no disk touches its own image.
    let [hxx, hxy, hyx, hyy] = p.cell;
    let det = hxx * hyy - hxy * hyx;
    let r_max = p.disks.iter().map(|d| d[2]).fold(0.0_f64, f64::max);
    let need = 4.0 * r_max;
    for (axis, other) in [
        ("x (first column)", [hxy, hyy]),
        ("y (second column)", [hxx, hyx]),
    ] {
        let height = det / other[0].hypot(other[1]);
        let big_enough = height.is_finite() && height > need;
        if !big_enough {
            return Err(line_err(
                source,
                cell_line,
                format!(
                    "the cell is too small: its height along axis {axis}, det H / |other column| = {height}, must exceed 4·r_max = {need} (r_max = {r_max}) so that no disk touches its own periodic image"
                ),
            ));
        }
    }

    // No disk may sit on another (a duplicated line) or deep inside it.
    if let Some((a, b, d)) = deep_overlap(&p) {
        let (da, db) = (p.disks[a], p.disks[b]);
        return Err(line_err(
            source,
            disk_lines[b],
            format!(
                "disk {b} (x {:?}, y {:?}, r {:?}) {} disk {a} on line {} (x {:?}, y {:?}, r {:?}): centre distance {d:e} m is below the larger radius; coincident or deeply overlapping disks are not a packing",
                db[0],
                db[1],
                db[2],
                if d == 0.0 {
                    "coincides with"
                } else {
                    "lies deep inside"
                },
                disk_lines[a],
                da[0],
                da[1],
                da[2]
            ),
        ));
    }

    // Pairs: indices in range, no self-pair at k = 0, no duplicates.
    let n_disks = p.disks.len();
    let mut seen: HashMap<(usize, usize, [i64; 2]), usize> = HashMap::new();
    let all = p
        .bonds
        .iter()
        .zip(&bond_lines)
        .map(|(q, &l)| ("bond", q, l))
        .chain(
            p.contacts
                .iter()
                .zip(&contact_lines)
                .map(|(q, &l)| ("contact", q, l)),
        );
    for (kind, q, l) in all {
        for (name, idx) in [("i", q.i), ("j", q.j)] {
            if idx >= n_disks {
                return Err(line_err(
                    source,
                    l,
                    format!(
                        "{kind} disk index {name} = {idx} is out of range: the file has {n_disks} disks (0 to {})",
                        n_disks - 1
                    ),
                ));
            }
        }
        if q.i == q.j && q.k == [0, 0] {
            return Err(line_err(
                source,
                l,
                format!(
                    "a {kind} of disk {} with itself needs a nonzero image shift k",
                    q.i
                ),
            ));
        }
        if let Some(prev) = seen.insert(canonical(q), l) {
            return Err(line_err(
                source,
                l,
                format!(
                    "duplicate pair: disks {} and {} with image shift ({}, {}) are already paired on line {prev} ((i, j, k) and (j, i, −k) are the same pair)",
                    q.i, q.j, q.k[0], q.k[1]
                ),
            ));
        }
    }

    Ok(p)
}

/// The first pair of disks (a < b) whose centres are closer than the larger
/// radius (periodic images included), with the distance: the centre of one
/// lies inside the other. Bins in reduced coordinates, each at least
/// 2 r_max across, so that such a pair is in the same or adjacent bins. The
/// cell must already be checked (det H > 0, heights above 4 r_max).
fn deep_overlap(p: &XyrPacking) -> Option<(usize, usize, f64)> {
    let [hxx, hxy, hyx, hyy] = p.cell;
    let det = hxx * hyy - hxy * hyx;
    let inv = [hyy / det, -hxy / det, -hyx / det, hxx / det];
    let r_max = p.disks.iter().map(|d| d[2]).fold(0.0_f64, f64::max);
    let heights = [det / hxy.hypot(hyy), det / hxx.hypot(hyx)];
    let nb = heights.map(|h| ((h / (2.0 * r_max)).floor() as usize).clamp(1, 1024));
    let reduced = |d: &[f64; 3]| {
        let s = [inv[0] * d[0] + inv[1] * d[1], inv[2] * d[0] + inv[3] * d[1]];
        s.map(|v| v - v.floor())
    };
    let bin_of = |s: [f64; 2]| [0, 1].map(|a| ((s[a] * nb[a] as f64) as usize).min(nb[a] - 1));
    let mut bins: HashMap<[usize; 2], Vec<usize>> = HashMap::new();
    for (i, d) in p.disks.iter().enumerate() {
        bins.entry(bin_of(reduced(d))).or_default().push(i);
    }
    let mut found: Option<(usize, usize, f64)> = None;
    for (b, d) in p.disks.iter().enumerate() {
        let sb = reduced(d);
        let home = bin_of(sb);
        let mut near: Vec<[usize; 2]> = Vec::with_capacity(9);
        for dx in [nb[0] - 1, 0, 1] {
            for dy in [nb[1] - 1, 0, 1] {
                let c = [(home[0] + dx) % nb[0], (home[1] + dy) % nb[1]];
                if !near.contains(&c) {
                    near.push(c);
                }
            }
        }
        for c in near {
            for &a in bins.get(&c).map(Vec::as_slice).unwrap_or(&[]) {
                if a >= b {
                    continue;
                }
                let e = p.disks[a];
                let sa = reduced(&e);
                let limit = d[2].max(e[2]);
                for kx in -1..=1 {
                    for ky in -1..=1 {
                        let u = sa[0] - sb[0] + f64::from(kx);
                        let v = sa[1] - sb[1] + f64::from(ky);
                        let (lx, ly) = (hxx * u + hxy * v, hyx * u + hyy * v);
                        let dist = lx.hypot(ly);
                        if dist < limit && found.is_none_or(|f| (b, a) < (f.1, f.0)) {
                            found = Some((a, b, dist));
                        }
                    }
                }
            }
        }
        if found.is_some_and(|f| f.1 == b) {
            break;
        }
    }
    found
}

/// Reads and parses a v1 packing text file.
pub fn read_xyr(path: &Path) -> Result<XyrPacking, InputError> {
    let text = crate::error::read_text(path)?;
    parse_xyr(&text, &path.display().to_string())
}

/// Formats an f64 in Rust's shortest round-trip form: plain decimals for
/// ordinary magnitudes, exponent form for very small or large ones.
fn fmt_f64(out: &mut String, v: f64) {
    let a = v.abs();
    // Writing to a String cannot fail.
    if a == 0.0 || (1e-5..1e16).contains(&a) || !a.is_finite() {
        let _ = write!(out, "{v}");
    } else {
        let _ = write!(out, "{v:e}");
    }
}

/// Writes a packing as v1 text: version, header comments, `cell`,
/// `thickness`, the disks, then the `bond` and `contact` lines (with their
/// shear forces always written). A header comment containing line breaks is
/// written as several comment lines.
pub fn write_xyr(p: &XyrPacking) -> String {
    let mut s = String::with_capacity(64 * (p.disks.len() + p.bonds.len() + p.contacts.len() + 4));
    s.push_str(XYR_VERSION_LINE);
    s.push('\n');
    for c in &p.comments {
        for line in c.split('\n') {
            let line = line.strip_suffix('\r').unwrap_or(line);
            if line.is_empty() {
                s.push_str("#\n");
            } else {
                s.push_str("# ");
                s.push_str(line);
                s.push('\n');
            }
        }
    }
    s.push_str("cell");
    for &h in &p.cell {
        s.push(' ');
        fmt_f64(&mut s, h);
    }
    s.push_str("\nthickness ");
    fmt_f64(&mut s, p.thickness);
    s.push('\n');
    for d in &p.disks {
        fmt_f64(&mut s, d[0]);
        s.push(' ');
        fmt_f64(&mut s, d[1]);
        s.push(' ');
        fmt_f64(&mut s, d[2]);
        s.push('\n');
    }
    for (kw, list) in [("bond", &p.bonds), ("contact", &p.contacts)] {
        for q in list {
            let _ = write!(s, "{kw} {} {} {} {} ", q.i, q.j, q.k[0], q.k[1]);
            fmt_f64(&mut s, q.fs[0]);
            s.push(' ');
            fmt_f64(&mut s, q.fs[1]);
            s.push('\n');
        }
    }
    s
}

/// Writes a packing as v1 text to a file.
pub fn write_xyr_file(path: &Path, p: &XyrPacking) -> Result<(), InputError> {
    std::fs::write(path, write_xyr(p)).map_err(|err| InputError::Io {
        source_name: path.display().to_string(),
        err,
    })
}
