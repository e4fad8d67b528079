//! Numeric CSV, written and read: a number is written as `{:e}` (the
//! shortest form that reads back to the same bits); a [`Table`] is a
//! header line and rows of numbers, every error naming the file and line.

use crate::error::bad;
use anyhow::Context;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Appends `v` in the CSV number format.
pub fn push_num(out: &mut String, v: f64) {
    let _ = write!(out, "{v:e}");
}

/// A numeric CSV table with a header line.
#[derive(Debug, Clone)]
pub struct Table {
    /// Where it was read from.
    pub path: PathBuf,
    /// Column names.
    pub header: Vec<String>,
    /// Rows (empty or unparsable-as-number-but-"nan" cells are NaN).
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// Read a CSV file; every row must have the header's number of columns.
    pub fn read(path: &Path) -> anyhow::Result<Table> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::parse(&text, path)
    }

    /// Parse CSV text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> anyhow::Result<Table> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((_, head)) = lines.next() else {
            return Err(bad(format!(
                "{}: empty file (no header line)",
                path.display()
            )));
        };
        let header: Vec<String> = head.split(',').map(|s| s.trim().to_string()).collect();
        let mut rows = Vec::new();
        for (ln, l) in lines {
            let cells: Vec<&str> = l.split(',').collect();
            if cells.len() != header.len() {
                return Err(bad(format!(
                    "{} line {}: {} values, the header has {} columns",
                    path.display(),
                    ln + 1,
                    cells.len(),
                    header.len()
                )));
            }
            let mut row = Vec::with_capacity(cells.len());
            for (c, name) in cells.iter().zip(&header) {
                let c = c.trim();
                let v = if c.is_empty() {
                    f64::NAN
                } else {
                    c.parse::<f64>().map_err(|_| {
                        bad(format!(
                            "{} line {}: column `{name}`: `{c}` is not a number",
                            path.display(),
                            ln + 1
                        ))
                    })?
                };
                row.push(v);
            }
            rows.push(row);
        }
        Ok(Table {
            path: path.to_path_buf(),
            header,
            rows,
        })
    }

    /// Index of a column.
    pub fn idx(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// A column, or None if absent.
    pub fn col(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.idx(name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }

    /// A column that must be there.
    pub fn req(&self, name: &str) -> anyhow::Result<Vec<f64>> {
        self.col(name)
            .ok_or_else(|| bad(format!("{}: no column `{name}`", self.path.display())))
    }
}

/// Two columns (x, y) of a CSV file by name, from its first line: a
/// missing column is an error naming it and `hint`; blank lines are skipped;
/// a row without a number in either column is an error naming its line and
/// column. Other columns may be ragged or not numbers.
pub fn read_two_columns(
    path: &Path,
    (x, y): (&str, &str),
    hint: &str,
) -> anyhow::Result<Vec<(f64, f64)>> {
    let text = std::fs::read_to_string(path).map_err(|e| dem::error::InputError::Io {
        source_name: path.display().to_string(),
        err: e,
    })?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .collect();
    let col = |name: &str| {
        header.iter().position(|h| *h == name).ok_or_else(|| {
            bad(format!(
                "{}: no `{name}` column in the header {hint}",
                path.display()
            ))
        })
    };
    let (cx, cy) = (col(x)?, col(y)?);
    let mut out = Vec::new();
    for (i, l) in lines.enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let v: Vec<&str> = l.split(',').collect();
        let num = |c: usize| -> anyhow::Result<f64> {
            v.get(c).and_then(|t| t.trim().parse().ok()).ok_or_else(|| {
                bad(format!(
                    "{}:{}: not a number in column {}",
                    path.display(),
                    i + 2,
                    c + 1
                ))
            })
        };
        out.push((num(cx)?, num(cy)?));
    }
    Ok(out)
}
