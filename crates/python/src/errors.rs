//! Python exceptions for the library's errors: bad input (the CLI's exit
//! status 2) is `fe2dem.InputError`, a `ValueError`; case-file errors are
//! `fe2dem.CaseError` with the key and line as attributes; anything else
//! is a `RuntimeError`. The message is the CLI's.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    fe2dem,
    InputError,
    PyValueError,
    "Bad input: a malformed, damaged or missing file, or a value out of range. \
     The message names the file, line or key, as the command line's (exit status 2)."
);

pyo3::create_exception!(
    fe2dem,
    CaseError,
    InputError,
    "A case that does not validate. Attributes: ``key`` (e.g. ``\"specimen.nx\"``, \
     or None), ``line`` (1-based line in the case file, None for a case given as a dict)."
);

/// The library's error as a Python exception: `InputError` for bad input,
/// `RuntimeError` otherwise; the message is the whole chain (`{e:#}`).
pub fn to_py(e: anyhow::Error) -> PyErr {
    let msg = cli_names(&format!("{e:#}"));
    if fe2dem_lib::error::exit_code(&e) == 2 {
        InputError::new_err(msg)
    } else {
        PyRuntimeError::new_err(msg)
    }
}

/// A `ValueError` naming the argument.
pub fn arg_err(name: &str, reason: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{name}: {reason}"))
}

/// The CLI's option names in a message as the Python keyword arguments:
/// `--axial-strain` → `axial_strain`.
pub fn cli_names(msg: &str) -> String {
    let mut out = String::with_capacity(msg.len());
    let mut rest = msg;
    while let Some(k) = rest.find("--") {
        out.push_str(&rest[..k]);
        let after = &rest[k + 2..];
        let n = after
            .find(|c: char| !(c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-'))
            .unwrap_or(after.len());
        if n == 0 {
            out.push_str("--");
        } else {
            out.push_str(&after[..n].replace('-', "_"));
        }
        rest = &after[n..];
    }
    out.push_str(rest);
    out
}

/// A case error: the message, and the key and line read from the
/// library's message (`{source}: line {line}: key `{key}`: …` or
/// `{source}:{line}: …`). For a case given as a dict (`file` false) the
/// line, which is that of the TOML made from it, is dropped.
pub fn case_err(py: Python<'_>, e: anyhow::Error, source: &str, file: bool) -> PyErr {
    if fe2dem_lib::error::exit_code(&e) != 2 {
        return to_py(e);
    }
    let full = format!("{e:#}");
    let (mut line, mut key, mut reason) = (None, None, full.clone());
    if let Some(rest) = full.strip_prefix(source) {
        if let Some(r) = rest.strip_prefix(": line ") {
            let digits: String = r.chars().take_while(|c| c.is_ascii_digit()).collect();
            line = digits.parse::<usize>().ok();
            let r = &r[digits.len()..];
            if let Some(r) = r.strip_prefix(": key `")
                && let Some(end) = r.find('`')
            {
                key = Some(r[..end].to_string());
                reason = r[end + 1..].trim_start_matches(':').trim().to_string();
            } else {
                reason = r.trim_start_matches(':').trim().to_string();
            }
        } else if let Some(r) = rest.strip_prefix(':') {
            let digits: String = r.chars().take_while(|c| c.is_ascii_digit()).collect();
            line = digits.parse::<usize>().ok();
            reason = r[digits.len()..].trim_start_matches(':').trim().to_string();
        }
    }
    if key.is_none() {
        key = key_in(&reason);
    }
    let msg = if file {
        full
    } else {
        line = None;
        match &key {
            Some(k) if !reason.contains(k.as_str()) => format!("{source}: key `{k}`: {reason}"),
            _ => format!("{source}: {reason}"),
        }
    };
    let err = CaseError::new_err(msg);
    let v = err.value(py);
    let _ = v.setattr("key", key);
    let _ = v.setattr("line", line);
    err
}

/// The key a reason names: "unknown key `k` in [t]" → `t.k`; else the
/// first backticked word that looks like a dotted key.
fn key_in(reason: &str) -> Option<String> {
    let tick = |s: &str| -> Option<(String, usize)> {
        let a = s.find('`')?;
        let b = s[a + 1..].find('`')? + a + 1;
        Some((s[a + 1..b].to_string(), b + 1))
    };
    if let Some(r) = reason.strip_prefix("unknown key ")
        && let Some((k, end)) = tick(r)
    {
        let after = &r[end..];
        if let Some(t) = after.strip_prefix(" in [")
            && let Some(close) = t.find(']')
        {
            return Some(format!("{}.{k}", &t[..close]));
        }
        return Some(k);
    }
    let (k, _) = tick(reason)?;
    k.chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.')
        .then_some(k)
}
