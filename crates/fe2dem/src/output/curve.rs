//! `curve.csv` of the lab tests (`rve test`, `rve envelope`): one row per
//! recorded state of a cell (`docs/cli.md`, "Outputs").

use dem::labtest::Row;
use std::fmt::Write as _;

/// Header of `curve.csv`.
pub const CURVE_HEADER: &str = "eps1,sigma1,sigma3,p,q,porosity,debonded,eps3,eps_v,sigma_xy,\
debonded_tension,debonded_shear,contacts,bonds,unbalanced";

/// A row as a CSV line (no newline); numbers in Rust's shortest
/// round-trip form, so reruns compare byte for byte.
pub fn curve_row(r: &Row) -> String {
    format!(
        "{:e},{:e},{:e},{:e},{:e},{:e},{},{:e},{:e},{:e},{},{},{},{},{:e}",
        r.eps1,
        r.sigma1,
        r.sigma3,
        r.p,
        r.q,
        r.porosity,
        r.debonded,
        r.eps3,
        r.eps_v,
        r.sigma_xy,
        r.debonded_tension,
        r.debonded_shear,
        r.contacts,
        r.bonds,
        r.unbalanced
    )
}

/// The whole CSV text of a curve.
pub fn curve_csv(rows: &[Row]) -> String {
    let mut s = String::with_capacity(160 * (rows.len() + 1));
    s.push_str(CURVE_HEADER);
    s.push('\n');
    for r in rows {
        let _ = writeln!(s, "{}", curve_row(r));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The header names the columns the rows write, one each.
    #[test]
    fn rows_have_one_value_per_column() {
        let r = Row {
            eps1: 1e-3,
            sigma1: 2e7,
            sigma3: 1e7,
            p: 1.5e7,
            q: 1e7,
            porosity: 0.2,
            debonded: 3,
            eps3: -2e-4,
            eps_v: 8e-4,
            sigma_xy: 0.0,
            debonded_tension: 2,
            debonded_shear: 1,
            contacts: 1200,
            bonds: 1100,
            unbalanced: 1e-4,
        };
        let text = curve_csv(&[r, r]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("eps1,sigma1,sigma3,p,q,porosity,debonded"));
        let n = lines[0].split(',').count();
        assert!(lines[1..].iter().all(|l| l.split(',').count() == n));
        assert_eq!(lines[1].split(',').next(), Some("1e-3"));
    }
}
