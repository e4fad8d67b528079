//! The output folder: the rules for a fresh run (README, "Output folder and
//! resume"), the default folder name and `case.toml`.

use super::RunOptions;
use crate::case::Case;
use anyhow::Context;
use std::path::Path;

/// True when `dir` holds an fe2dem run (its `case.toml` and `run.log`).
pub(crate) fn is_run_folder(dir: &Path) -> bool {
    dir.join("case.toml").is_file() && dir.join("run.log").is_file()
}

/// Makes `out` ready for a fresh run: absent or empty is fine; a folder
/// holding an fe2dem run is cleared with `overwrite`; anything else is
/// refused (exit 2) naming `--resume`, a new `--out` and `--overwrite`.
pub(crate) fn prepare_out_dir(out: &Path, opts: &RunOptions) -> anyhow::Result<()> {
    if out.exists() && !out.is_dir() {
        return Err(crate::error::bad(format!(
            "--out {}: exists and is not a folder",
            out.display()
        )));
    }
    let mut entries = match std::fs::read_dir(out) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(anyhow::Error::new(e).context(format!("reading {}", out.display()))),
    };
    if entries.next().is_none() {
        return Ok(());
    }
    let run = is_run_folder(out);
    if opts.overwrite {
        if !run {
            return Err(crate::error::bad(format!(
                "--overwrite: {} is not an fe2dem run folder (no case.toml and run.log); it is left as it is: choose another --out",
                out.display()
            )));
        }
        for e in std::fs::read_dir(out)? {
            let p = e?.path();
            let r = if p.is_dir() && !p.is_symlink() {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
            r.with_context(|| format!("--overwrite: removing {}", p.display()))?;
        }
        return Ok(());
    }
    let what = if !run {
        "holds files that are not an fe2dem run".to_string()
    } else if out.join("checkpoint.bin").is_file() {
        "holds an earlier run (with a checkpoint)".to_string()
    } else {
        "holds an earlier run".to_string()
    };
    Err(crate::error::bad(format!(
        "--out {}: the folder {what}; a new run does not mix with it: continue it with `--resume`, write to a new `--out`, or clear it with `--overwrite` (only an fe2dem run folder is cleared)",
        out.display()
    )))
}

/// A case name as a single, safe folder name: letters, digits, `-`, `_`
/// and inner `.` kept, anything else (`/`, `..`, spaces) made `_`.
pub fn folder_name(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    while s.starts_with('.') {
        s.replace_range(..1, "_");
    }
    if s.is_empty() {
        s.push_str("case");
    }
    s.truncate(128);
    s
}

/// Writes `case.toml`: the case as run, every default resolved.
pub(crate) fn write_case_toml(out: &Path, case: &Case) -> anyhow::Result<()> {
    let mut header = format!(
        "# fe2dem {} — the case as run (every default resolved)\n",
        env!("CARGO_PKG_VERSION")
    );
    header.push_str(&case.to_toml());
    std::fs::write(out.join("case.toml"), header).context("writing case.toml")
}
