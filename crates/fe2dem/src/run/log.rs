//! `run.log`.

use anyhow::Context;
use std::io::Write as _;
use std::path::Path;

/// The run log (`run.log`), also echoed to stderr at `info`.
pub struct Log {
    file: std::fs::File,
    /// The progress bar, if one is shown: terminal lines go above it.
    pub(crate) bar: Option<indicatif::ProgressBar>,
}

impl Log {
    pub(crate) fn open(path: &Path, append: bool) -> anyhow::Result<Self> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(append)
            .write(true)
            .truncate(!append)
            .open(path)
            .with_context(|| format!("opening {}", path.display()))?;
        Ok(Self { file, bar: None })
    }

    /// Writes a line to the log and to the terminal.
    pub(crate) fn line(&mut self, s: &str) {
        let _ = writeln!(self.file, "{s}");
        match &self.bar {
            Some(b) => b.suspend(|| eprintln!("{s}")),
            None => eprintln!("{s}"),
        }
    }

    /// Writes a line to the log only.
    pub(crate) fn quiet(&mut self, s: &str) {
        let _ = writeln!(self.file, "{s}");
    }
}
