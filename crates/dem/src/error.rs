//! Errors of reading input files (packings, material tables).
//!
//! Every message names the file and, where there is one, the 1-based line,
//! followed by the reason in plain words.

use std::fmt;

/// A problem with an input file.
///
/// `Display` and `std::error::Error` are implemented by hand rather than with
/// `thiserror`: `thiserror` treats any field called `source` as the error's
/// cause, and here `source` is the file's name.
#[derive(Debug)]
pub enum InputError {
    /// A problem on a given line of a text file: `{source}:{line}: {reason}`.
    Line {
        /// The file's name (or another label for the text).
        source: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong, in plain words.
        reason: String,
    },
    /// A bad key in a TOML table: `{source}: line {line}: key `{key}`: {reason}`.
    Key {
        /// The file's name (or another label for the text).
        source: String,
        /// The key, with its table, e.g. `material.density`.
        key: String,
        /// 1-based line number of the key (or of its table when the key is not
        /// written out).
        line: usize,
        /// What is wrong, in plain words.
        reason: String,
    },
    /// Anything else about a file: `{source}: {reason}`.
    File {
        /// The file's name (or another label for the text).
        source: String,
        /// What is wrong, in plain words.
        reason: String,
    },
    /// The file could not be read: `{source_name}: {err}`.
    Io {
        /// The file's name.
        source_name: String,
        /// The operating system's error.
        err: std::io::Error,
    },
}

impl InputError {
    /// The file's name (or other label) the error is about.
    pub fn source_name(&self) -> &str {
        match self {
            InputError::Line { source, .. }
            | InputError::Key { source, .. }
            | InputError::File { source, .. } => source,
            InputError::Io { source_name, .. } => source_name,
        }
    }

    /// The 1-based line the error is about, where there is one.
    pub fn line(&self) -> Option<usize> {
        match self {
            InputError::Line { line, .. } | InputError::Key { line, .. } => Some(*line),
            _ => None,
        }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InputError::Line {
                source,
                line,
                reason,
            } => write!(f, "{source}:{line}: {reason}"),
            InputError::Key {
                source,
                key,
                line,
                reason,
            } => write!(f, "{source}: line {line}: key `{key}`: {reason}"),
            InputError::File { source, reason } => write!(f, "{source}: {reason}"),
            InputError::Io { source_name, err } => write!(f, "{source_name}: {err}"),
        }
    }
}

/// `Display` already includes the operating system's error of
/// [`InputError::Io`], so no cause is chained (it would be printed twice).
impl std::error::Error for InputError {}

impl InputError {
    /// True when the error is the input's fault (exit status 2): anything
    /// but an I/O failure of an existing, readable file.
    pub fn is_bad_input(&self) -> bool {
        match self {
            InputError::Io { err, .. } => {
                use std::io::ErrorKind as K;
                matches!(
                    err.kind(),
                    K::NotFound
                        | K::InvalidData
                        | K::IsADirectory
                        | K::NotADirectory
                        | K::PermissionDenied
                        | K::InvalidInput
                )
            }
            _ => true,
        }
    }
}

/// Reads a text file: UTF-8 (an invalid byte is an error naming its line),
/// a leading byte-order mark dropped; a directory is an error of its own.
pub fn read_text(path: &std::path::Path) -> Result<String, InputError> {
    let name = path.display().to_string();
    if path.is_dir() {
        return Err(InputError::File {
            source: name,
            reason: "is a directory, not a file".into(),
        });
    }
    let bytes = std::fs::read(path).map_err(|err| InputError::Io {
        source_name: name.clone(),
        err,
    })?;
    text_from_bytes(bytes, &name)
}

/// UTF-8 text of `bytes` without a leading byte-order mark; `source` names
/// it in the error.
pub fn text_from_bytes(bytes: Vec<u8>, source: &str) -> Result<String, InputError> {
    match String::from_utf8(bytes) {
        Ok(mut s) => {
            if s.starts_with('\u{feff}') {
                s.drain(..'\u{feff}'.len_utf8());
            }
            Ok(s)
        }
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let bytes = e.as_bytes();
            let line = 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count();
            Err(InputError::Line {
                source: source.to_string(),
                line,
                reason: format!(
                    "not UTF-8 text: invalid byte 0x{:02x} at byte offset {at}",
                    bytes[at]
                ),
            })
        }
    }
}
