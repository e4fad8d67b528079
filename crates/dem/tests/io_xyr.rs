//! Packing text format v1 (`.xyr`): the reference cell, exact round trips,
//! and the error messages of malformed files.

use dem::io::xyr::{PairLine, XyrPacking, parse_xyr, write_xyr};
use proptest::prelude::*;
use std::path::PathBuf;

/// A file of the YADE reference folder, `tests/data/yade-rve-A`.
fn reference_file(name: &str) -> Option<PathBuf> {
    // The YADE reference data supplied with the project brief live in the
    // repository (tests/data/yade-rve-A), so that
    // these tests always run (never skip) on a fresh clone.
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/yade-rve-A")
        .join(name);
    assert!(p.is_file(), "reference file {} missing", p.display());
    Some(p)
}

fn reference_text() -> Option<String> {
    match reference_file("packing.xyr") {
        Some(p) => Some(std::fs::read_to_string(p).unwrap()),
        None => {
            eprintln!("SKIPPED: reference/yade-rve-A/packing.xyr not found");
            None
        }
    }
}

/// Bitwise equality of two packings (so that -0.0 ≠ 0.0 and NaN would be caught).
fn assert_bits_eq(a: &XyrPacking, b: &XyrPacking) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.cell), bits(&b.cell), "cell");
    assert_eq!(a.thickness.to_bits(), b.thickness.to_bits(), "thickness");
    assert_eq!(a.disks.len(), b.disks.len());
    for (d, e) in a.disks.iter().zip(&b.disks) {
        assert_eq!(bits(d), bits(e), "disk {d:?} vs {e:?}");
    }
    for (la, lb) in [(&a.bonds, &b.bonds), (&a.contacts, &b.contacts)] {
        assert_eq!(la.len(), lb.len());
        for (p, q) in la.iter().zip(lb) {
            assert_eq!((p.i, p.j, p.k), (q.i, q.j, q.k));
            assert_eq!(bits(&p.fs), bits(&q.fs), "fs {p:?} vs {q:?}");
        }
    }
    assert_eq!(a.comments, b.comments);
}

#[test]
fn reference_packing_parses() {
    let Some(text) = reference_text() else { return };
    let p = parse_xyr(&text, "packing.xyr").unwrap();
    assert_eq!(p.disks.len(), 691);
    assert_eq!(p.bonds.len(), 1155);
    assert_eq!(p.contacts.len(), 0);
    assert_eq!(p.thickness, 0.1);
    assert_eq!(p.cell, [0.2995207927713651, 0.0, 0.0, 0.3003223777551533]);
    assert_eq!(
        p.disks[0],
        [
            0.1381498528331622,
            0.12157010671624012,
            0.004523224268498633
        ]
    );
    assert_eq!(
        p.bonds[0],
        PairLine {
            i: 127,
            j: 137,
            k: [0, 0],
            fs: [16980.405827543826, 1061.1797407367565]
        }
    );
    // Some bonds cross the periodic boundary.
    assert!(p.bonds.iter().any(|b| b.k != [0, 0]));
    assert_eq!(p.comments.len(), 1);
    assert!(p.comments[0].starts_with("type-A cell prepared with YADE"));
}

#[test]
fn reference_packing_round_trips_exactly() {
    let Some(text) = reference_text() else { return };
    let p = parse_xyr(&text, "packing.xyr").unwrap();
    let written = write_xyr(&p);
    let q = parse_xyr(&written, "written").unwrap();
    assert_eq!(p, q);
    assert_bits_eq(&p, &q);
    // Writing again is a fixed point.
    assert_eq!(write_xyr(&q), written);
}

fn small(extra: &str) -> String {
    format!(
        "# fe2dem packing text v1\n\
         cell 1 0 0 1\n\
         thickness 0.1\n\
         0.1 0.1 0.05\n\
         0.2 0.1 0.05\n\
         0.5 0.5 0.05\n\
         {extra}"
    )
}

#[test]
fn small_file_features() {
    let text = "# fe2dem packing text v1\n\
                # first comment\n\
                #\n\
                #   indented\n\
                \n\
                thickness 0.2   # trailing comment\n\
                cell 1 0.1 0 1\n\
                # a comment in the body is not a header comment\n\
                0.1 0.1 0.05\n\
                \t 0.2 0.1 0.05 \n\
                bond 0 1 0 0\n\
                bond 1 1 1 0 1.5 -2.5\n\
                contact 1 0 0 1 3 4 # history\n";
    let p = parse_xyr(text, "t").unwrap();
    assert_eq!(p.comments, vec!["first comment", "", "  indented"]);
    assert_eq!(p.cell, [1.0, 0.1, 0.0, 1.0]);
    assert_eq!(p.thickness, 0.2);
    assert_eq!(p.disks.len(), 2);
    assert_eq!(p.bonds[0].fs, [0.0, 0.0]);
    assert_eq!(p.bonds[1].fs, [1.5, -2.5]);
    assert_eq!(p.bonds[1].k, [1, 0]);
    assert_eq!(p.contacts[0].k, [0, 1]);
    let q = parse_xyr(&write_xyr(&p), "w").unwrap();
    assert_bits_eq(&p, &q);
}

/// Asserts that parsing fails with a message naming `line` and containing
/// every word of `words`.
#[track_caller]
fn expect_err(text: &str, line: usize, words: &[&str]) {
    let err = parse_xyr(text, "f.xyr").expect_err("should fail");
    let msg = err.to_string();
    assert!(
        msg.starts_with(&format!("f.xyr:{line}: ")),
        "expected line {line}: {msg}"
    );
    assert_eq!(err.line(), Some(line), "{msg}");
    for w in words {
        assert!(msg.contains(w), "expected `{w}` in: {msg}");
    }
}

#[test]
fn malformed_version() {
    expect_err("", 1, &["version", "empty"]);
    expect_err("cell 1 0 0 1\n", 1, &["version", "`cell 1 0 0 1`"]);
    expect_err(
        "# fe2dem packing text v2\ncell 1 0 0 1\n",
        1,
        &["version", "v2"],
    );
    let text = small("").replacen("# fe2dem packing text v1\n", "\n", 1);
    expect_err(&text, 1, &["version"]);
}

#[test]
fn malformed_cell_and_thickness() {
    let no_cell = small("").replace("cell 1 0 0 1\n", "");
    expect_err(&no_cell, 5, &["without a `cell` line"]);
    let no_t = small("").replace("thickness 0.1\n", "");
    expect_err(&no_t, 5, &["without a `thickness` line"]);
    expect_err(&small("cell 1 0 0 1\n"), 7, &["second `cell`", "line 2"]);
    expect_err(
        &small("thickness 1\n"),
        7,
        &["second `thickness`", "line 3"],
    );
    let sing = small("").replace("cell 1 0 0 1", "cell 1 1 1 1");
    expect_err(&sing, 2, &["determinant"]);
    let neg = small("").replace("cell 1 0 0 1", "cell 0 1 1 0");
    expect_err(&neg, 2, &["determinant"]);
    let three = small("").replace("cell 1 0 0 1", "cell 1 0 1");
    expect_err(&three, 2, &["cell", "4 values", "found 3"]);
    let t0 = small("").replace("thickness 0.1", "thickness 0");
    expect_err(&t0, 3, &["thickness", "positive"]);
    let tn = small("").replace("thickness 0.1", "thickness -0.1");
    expect_err(&tn, 3, &["thickness", "positive"]);
    let tnan = small("").replace("thickness 0.1", "thickness nan");
    expect_err(&tnan, 3, &["thickness", "finite"]);
    let cinf = small("").replace("cell 1 0 0 1", "cell inf 0 0 1");
    expect_err(&cinf, 2, &["Hxx", "finite"]);
}

#[test]
fn malformed_disks() {
    expect_err(&small("0.7 0.7 0\n"), 7, &["radius", "positive"]);
    expect_err(&small("0.7 0.7 -0.01\n"), 7, &["radius", "positive"]);
    expect_err(&small("0.7 NaN 0.01\n"), 7, &["y", "finite", "NaN"]);
    expect_err(&small("0.7 0.7 inf\n"), 7, &["radius", "finite"]);
    expect_err(&small("0.7 0.7\n"), 7, &["3 values", "found 2"]);
    expect_err(&small("0.7 0.7 0.01 0.3\n"), 7, &["3 values", "found 4"]);
    expect_err(&small("0.7 0.7x 0.01\n"), 7, &["number", "0.7x"]);
    expect_err(
        &small("disk 0.7 0.7 0.01\n"),
        7,
        &["unknown keyword", "disk"],
    );
    let none = "# fe2dem packing text v1\ncell 1 0 0 1\nthickness 0.1\n";
    expect_err(none, 3, &["disk"]);
}

#[test]
fn cell_too_small() {
    // r_max = 0.3 needs a height > 1.2; the cell is 1 × 2.
    let text = "# fe2dem packing text v1\ncell 1 0 0 2\nthickness 0.1\n0.5 0.5 0.3\n";
    expect_err(text, 2, &["too small", "x", "1.2"]);
    let text = "# fe2dem packing text v1\ncell 2 0 0 1\nthickness 0.1\n0.5 0.5 0.3\n";
    expect_err(text, 2, &["too small", "axis y", "1.2"]);
    // A sheared cell: heights det/|col|; columns (1,0) and (3,1), det 1.
    let text = "# fe2dem packing text v1\ncell 1 3 0 1\nthickness 0.1\n0.5 0.5 0.2\n";
    expect_err(text, 2, &["too small", "axis x"]);
}

#[test]
fn malformed_pairs() {
    expect_err(&small("bond 0 3 0 0\n"), 7, &["out of range", "3 disks"]);
    expect_err(
        &small("bond 0 1 0 0\ncontact 7 1 0 0 0 0\n"),
        8,
        &["out of range", "i = 7"],
    );
    expect_err(&small("bond -1 1 0 0\n"), 7, &["disk index", "-1"]);
    expect_err(&small("bond 0 1 0.5 0\n"), 7, &["integer", "kx"]);
    expect_err(&small("bond 0 0 0 0\n"), 7, &["itself"]);
    expect_err(
        &small("bond 0 1 0 0\nbond 0 1 0 0\n"),
        8,
        &["duplicate", "line 7"],
    );
    expect_err(
        &small("bond 0 1 1 0\n\nbond 1 0 -1 0\n"),
        9,
        &["duplicate", "line 7"],
    );
    expect_err(
        &small("bond 2 2 1 0\nbond 2 2 -1 0\n"),
        8,
        &["duplicate", "line 7"],
    );
    expect_err(
        &small("bond 0 1 0 0\ncontact 1 0 0 0 1 1\n"),
        8,
        &["duplicate", "line 7"],
    );
    // Not duplicates: a different image.
    parse_xyr(&small("bond 0 1 0 0\nbond 0 1 1 0\nbond 1 0 1 0\n"), "ok").unwrap();
    expect_err(&small("bond 0 1 0\n"), 7, &["4 or 6 values", "found 3"]);
    expect_err(&small("bond 0 1 0 0 1\n"), 7, &["4 or 6 values", "found 5"]);
    expect_err(&small("contact 0 1 0 0\n"), 7, &["6 values", "found 4"]);
    expect_err(&small("bond 0 1 0 0 nan 0\n"), 7, &["fsx", "finite"]);
    expect_err(&small("contact 0 1 0 0 0 -inf\n"), 7, &["fsy", "finite"]);
    expect_err(
        &small("bond 0 1 0 99999999999 0 0\n"),
        7,
        &["ky", "integer"],
    );
}

#[test]
fn extreme_shifts_do_not_overflow() {
    let p = parse_xyr(
        &small("bond 0 1 -2147483648 2147483647\nbond 1 0 -2147483648 2147483647\n"),
        "x",
    )
    .unwrap();
    assert_eq!(p.bonds.len(), 2);
}

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>().prop_filter("finite", |v| v.is_finite()),
        -1e3..1e3f64,
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE),
        Just(5e-324),
        Just(f64::MAX),
    ]
}

fn pair(n: usize) -> impl Strategy<Value = PairLine> {
    (0..n, 0..n, any::<[i32; 2]>(), [finite(), finite()]).prop_map(|(i, j, k, fs)| PairLine {
        i,
        j,
        k,
        fs,
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// write → parse returns identical bits for any finite values. The cell
    /// is always valid (big diagonal), the rest is random.
    #[test]
    fn write_parse_round_trip(
        diag in [1e3..1e12f64, 1e3..1e12f64],
        off in [-1.0..1.0f64, -1.0..1.0f64],
        thickness in prop_oneof![1e-300..1e300f64, Just(5e-324), Just(0.1)],
        disks in prop::collection::vec(([finite(), finite()], prop_oneof![1e-300..100.0f64, Just(5e-324)]), 1..20),
        bonds in prop::collection::vec(pair(20), 0..20),
        contacts in prop::collection::vec(pair(20), 0..20),
        comments in prop::collection::vec("[ -~]{0,20}", 0..3),
    ) {
        let n = disks.len();
        let fix = |v: Vec<PairLine>| -> Vec<PairLine> {
            v.into_iter().map(|mut p| { p.i %= n; p.j %= n; p }).collect()
        };
        let p = XyrPacking {
            cell: [diag[0], off[0], off[1], diag[1]],
            thickness,
            disks: disks.iter().map(|([x, y], r)| [*x, *y, *r]).collect(),
            bonds: fix(bonds),
            contacts: fix(contacts),
            comments,
        };
        // Duplicate or self pairs may be generated; those are rejected by the
        // parser, which is tested above, so the round trip is checked only on
        // the disk part when that happens.
        let text = write_xyr(&p);
        match parse_xyr(&text, "rt") {
            Ok(q) => assert_bits_eq(&p, &q),
            Err(e) if e.to_string().contains("coincides with") || e.to_string().contains("deep inside") => {
                // Coincident disks (both at 0, say, or a cell vector apart)
                // are not a packing; the named tests check that rule.
            }
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.contains("duplicate") || msg.contains("itself"), "{}", msg);
                let mut p2 = p.clone();
                p2.bonds.clear();
                p2.contacts.clear();
                let q = parse_xyr(&write_xyr(&p2), "rt2").unwrap();
                assert_bits_eq(&p2, &q);
            }
        }
    }

    /// Random text never panics.
    #[test]
    fn garbage_never_panics(s in "\\PC{0,300}") {
        let _ = parse_xyr(&s, "g");
        let _ = parse_xyr(&format!("# fe2dem packing text v1\n{s}"), "g");
    }

    /// Random lines of the right vocabulary never panic, and every error
    /// names a line within the file.
    #[test]
    fn garbled_lines_never_panic(
        lines in prop::collection::vec(
            prop::collection::vec(
                prop_oneof![
                    Just("cell".to_string()), Just("thickness".to_string()),
                    Just("bond".to_string()), Just("contact".to_string()),
                    Just("#".to_string()), Just("nan".to_string()), Just("-inf".to_string()),
                    Just("-0".to_string()), Just("1e309".to_string()), Just("-2147483648".to_string()),
                    Just("18446744073709551616".to_string()),
                    (0usize..5).prop_map(|v| v.to_string()),
                    (-2.0..2.0f64).prop_map(|v| v.to_string()),
                    "[ -~]{1,4}",
                ],
                0..8,
            ).prop_map(|t| t.join(" ")),
            0..30,
        )
    ) {
        let text = format!("# fe2dem packing text v1\n{}", lines.join("\n"));
        let n_lines = text.lines().count().max(1);
        if let Err(e) = parse_xyr(&text, "g") {
            let l = e.line().unwrap();
            prop_assert!(l >= 1 && l <= n_lines, "line {} of {}: {}", l, n_lines, e);
        }
    }
}
