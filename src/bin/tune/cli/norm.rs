//! `tune norm`: the H∞ norm of LTI models.
//!
//! The arguments validated into a [`Config`] (files read, outputs checked) before any work.

use crate::cli::{Format, NormArgs};
use crate::exit::bad;
use anyhow::Context as _;
use anyhow::Result;
use attune::norm::HinfOptions;

/// The validated `tune norm`. The files are read one by one in the run: a bad one is reported
/// and the others are still computed.
pub struct Config<'a> {
    pub files: &'a [std::path::PathBuf],
    pub format: Format,
    pub opts: HinfOptions,
}

/// Validates the options of `tune norm`.
pub fn config(args: &NormArgs) -> Result<Config<'_>> {
    let opts = HinfOptions::with_rel_tol(args.tol).with_context(|| bad("--tol"))?;
    Ok(Config { files: &args.files, format: args.format, opts })
}
