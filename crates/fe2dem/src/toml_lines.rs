//! Where a key of a TOML file is written: the line of a key, a table or a
//! deserialisation error's span, for error messages that name the file, the
//! key and the line (`docs/cli.md`, "Errors"). A light line scan, not a
//! parser: the values are read by serde.

use dem::error::InputError;
use dem::material::{MaterialFile, MaterialFileError};
use std::path::Path;

/// Parses a material file's text, errors placed on their line. `source`
/// names it in error messages.
pub fn parse_material_toml(text: &str, source: &str) -> Result<MaterialFile, InputError> {
    MaterialFile::from_toml_str(text).map_err(|e| match e {
        MaterialFileError::Toml(e) => toml_error(text, source, &e),
        MaterialFileError::Value { table, key, reason } => {
            key_error(text, source, table, key, reason)
        }
    })
}

/// Reads and parses a material file.
pub fn load_material_file(path: &Path) -> Result<MaterialFile, InputError> {
    let text = dem::error::read_text(path)?;
    parse_material_toml(&text, &path.display().to_string())
}

/// Splits a TOML key path (`a . "b".c`) into its parts, unquoted.
fn key_parts(s: &str) -> Vec<String> {
    s.split('.')
        .map(|p| {
            let p = p.trim();
            let unquoted = p
                .strip_prefix('"')
                .and_then(|q| q.strip_suffix('"'))
                .or_else(|| p.strip_prefix('\'').and_then(|q| q.strip_suffix('\'')));
            unquoted.unwrap_or(p).to_string()
        })
        .collect()
}

/// What one line of TOML is, for locating keys (a light scan, not a parser).
enum LineKind {
    /// A `[table]` or `[[array]]` header, with the table's path.
    Header(Vec<String>),
    /// A `key = value` line, with the key's path (relative to the table).
    Key(Vec<String>),
    /// Anything else.
    Other,
}

fn classify(line: &str) -> LineKind {
    let t = line.trim_start();
    if let Some(rest) = t.strip_prefix('[') {
        let rest = rest.strip_prefix('[').unwrap_or(rest);
        if let Some(end) = rest.find(']') {
            return LineKind::Header(key_parts(&rest[..end]));
        }
        return LineKind::Other;
    }
    if t.is_empty() || t.starts_with('#') {
        return LineKind::Other;
    }
    match t.find('=') {
        Some(eq) if !t[..eq].trim().is_empty() => LineKind::Key(key_parts(&t[..eq])),
        _ => LineKind::Other,
    }
}

fn table_path(table: &str) -> Vec<String> {
    if table.trim().is_empty() {
        Vec::new()
    } else {
        key_parts(table)
    }
}

/// The 1-based line on which `key` of table `table` is written, e.g.
/// `key_line(text, "material", "density")`; `table` may be dotted
/// (`"cell.material"`) or empty for the top level. Dotted keys
/// (`material.density = …` at the top level) are found too; keys inside
/// inline tables are not. A light line scan, meant for error messages.
pub fn key_line(text: &str, table: &str, key: &str) -> Option<usize> {
    let mut want = table_path(table);
    want.extend(key_parts(key));
    let mut current: Vec<String> = Vec::new();
    for (idx, line) in text.lines().enumerate() {
        match classify(line) {
            LineKind::Header(path) => current = path,
            LineKind::Key(path) => {
                if current.len() + path.len() == want.len()
                    && current.iter().chain(path.iter()).eq(want.iter())
                {
                    return Some(idx + 1);
                }
            }
            LineKind::Other => {}
        }
    }
    None
}

/// The 1-based line of the header `[table]` (or of `table = {…}`), if any.
fn table_line(text: &str, table: &str) -> Option<usize> {
    let want = table_path(table);
    if want.is_empty() {
        return None;
    }
    for (idx, line) in text.lines().enumerate() {
        if let LineKind::Header(path) = classify(line)
            && path == want
        {
            return Some(idx + 1);
        }
    }
    let (last, parent) = want.split_last()?;
    key_line(text, &parent.join("."), last)
}

/// A validation error about `key` of `table`, located with [`key_line`]
/// (falling back to the table's line, else line 1). The error's key is
/// written with its table, `table.key`.
pub fn key_error(text: &str, source: &str, table: &str, key: &str, reason: String) -> InputError {
    let line = key_line(text, table, key)
        .or_else(|| table_line(text, table))
        .unwrap_or(1);
    let full = if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    };
    InputError::Key {
        source: source.to_string(),
        key: full,
        line,
        reason,
    }
}

/// 1-based line containing byte offset `pos` of `text`.
fn line_of_offset(text: &str, pos: usize) -> usize {
    let pos = pos.min(text.len());
    1 + text.as_bytes()[..pos]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

/// The first `backticked` word of a message.
fn backticked(msg: &str) -> Option<&str> {
    let start = msg.find('`')? + 1;
    let len = msg[start..].find('`')?;
    Some(&msg[start..start + len])
}

/// Converts a TOML (syntax or deserialisation) error into an [`InputError`]
/// with the line taken from the error's span. An unknown key becomes
/// "unknown key `xyz` in [table]"; a wrong type names the key on that line.
/// Use it for any TOML deserialised with serde, e.g. case files.
pub fn toml_error(text: &str, source: &str, err: &toml::de::Error) -> InputError {
    let msg = err
        .message()
        .trim()
        .replace('\n', "; ")
        .replace("expected f64", "expected a number");
    let Some(span) = err.span() else {
        return InputError::File {
            source: source.to_string(),
            reason: msg,
        };
    };
    let line = line_of_offset(text, span.start);
    // The table in effect on that line, and what the line itself is.
    let mut current: Vec<String> = Vec::new();
    let mut this = LineKind::Other;
    for (idx, l) in text.lines().enumerate() {
        if idx + 1 == line {
            this = classify(l);
            break;
        }
        if let LineKind::Header(path) = classify(l) {
            current = path;
        }
    }
    let table_name = |path: &[String]| {
        if path.is_empty() {
            "the top level".to_string()
        } else {
            format!("[{}]", path.join("."))
        }
    };
    let line_err = |reason: String| InputError::Line {
        source: source.to_string(),
        line,
        reason,
    };
    let unknown = msg
        .strip_prefix("unknown field")
        .and_then(backticked)
        .map(str::to_string);
    match (this, unknown) {
        (LineKind::Header(path), Some(name)) => {
            // An unknown table: `[foo]` (or `[material.foo]`).
            let parent = &path[..path.len().saturating_sub(1)];
            let expected = msg.split_once(", expected").map(|x| x.1).unwrap_or("");
            InputError::Key {
                source: source.to_string(),
                key: path.join("."),
                line,
                reason: format!(
                    "unknown table `{name}` in {}; expected{expected}",
                    table_name(parent)
                ),
            }
        }
        (LineKind::Key(path), Some(name)) => {
            let mut full = current.clone();
            full.extend(path.iter().cloned());
            let parent = &full[..full.len().saturating_sub(1)];
            let expected = msg.split_once(", expected").map(|x| x.1).unwrap_or("");
            InputError::Key {
                source: source.to_string(),
                key: full.join("."),
                line,
                reason: format!(
                    "unknown key `{name}` in {}; expected{expected}",
                    table_name(parent)
                ),
            }
        }
        (LineKind::Key(path), None) => {
            let mut full = current;
            full.extend(path);
            InputError::Key {
                source: source.to_string(),
                key: full.join("."),
                line,
                reason: msg,
            }
        }
        (LineKind::Header(path), None) => InputError::Key {
            source: source.to_string(),
            key: path.join("."),
            line,
            reason: msg,
        },
        (LineKind::Other, Some(name)) => line_err(format!("unknown key `{name}`: {msg}")),
        (LineKind::Other, None) => line_err(msg),
    }
}
