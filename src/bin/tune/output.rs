//! Where a report goes (`-o`, `--format`, `--force`), validated once per run, and the one rule
//! for the report of an unsafe design.

use crate::report::ReportFormat;
use anyhow::Result;
use std::path::{Path, PathBuf};

/// The validated report options.
#[derive(Clone, Debug)]
pub struct Output {
    /// `-o`: `None` or `-` is standard output.
    pub path: Option<PathBuf>,
    pub format: ReportFormat,
    /// `--force`: write the files of an unsafe design, marked UNSAFE.
    pub force: bool,
}

impl Output {
    /// The file `-o` names (`None` for standard output).
    pub fn file(&self) -> Option<&Path> {
        self.path.as_deref().filter(|p| *p != Path::new("-"))
    }

    /// Writes the report. For an unsafe design (`unsafe_why`: why it is, exit 3) no file is
    /// written unless `--force`, and then the file says UNSAFE first (JSON says it in its
    /// fields); without `--force` the report goes to standard output instead.
    pub fn write(&self, text: &str, unsafe_why: Option<&str>) -> Result<()> {
        match (unsafe_why, self.file()) {
            (Some(why), Some(p)) if !self.force => {
                eprintln!(
                    "error: not writing {}: {why} (exit 3); the report follows on standard output (--force writes it, marked UNSAFE)",
                    p.display()
                );
                crate::io::emit(None, text)
            }
            (Some(why), Some(p)) if self.format != ReportFormat::Json => {
                crate::io::emit(Some(p), &format!("# UNSAFE: {why} (exit 3); written because of --force\n{text}"))
            }
            _ => crate::io::emit(self.path.as_deref(), text),
        }
    }
}
