//! The outputs of a run, validated from the arguments before any work: where the report goes
//! (`-o`, `--format`, `--force`) and the figures (`--plot` and the step figure's options).

use crate::cli::{OutputArgs, PlotArgs};
use crate::exit::bad_input;
use crate::output::Output;
use crate::plots::{Plot, StepOptions};
use crate::report::ReportFormat;
use anyhow::Result;

/// The validated report options.
pub fn output(a: &OutputArgs) -> Output {
    Output { path: a.output.clone(), format: report_format(a), force: a.force }
}

/// The requested format: explicit, else from -o's extension, else text.
pub fn report_format(out: &OutputArgs) -> ReportFormat {
    if let Some(f) = out.format {
        return f;
    }
    match out.output.as_ref().and_then(|p| p.extension()).and_then(|e| e.to_str()) {
        Some("toml") => ReportFormat::Toml,
        Some("json") => ReportFormat::Json,
        _ => ReportFormat::Text,
    }
}

/// Validates `--plot` and the step-figure options (before any work: they were once checked
/// only after the tuning, whose report was then printed before the error).
pub fn plot(a: &PlotArgs) -> Result<Option<Plot>> {
    if !(a.filter_wn > 0.0 && a.filter_wn.is_finite()) {
        return Err(bad_input(format!("--filter-wn: {} rad/s must be > 0", a.filter_wn)));
    }
    if !(a.filter_xi > 0.0 && a.filter_xi.is_finite()) {
        return Err(bad_input(format!("--filter-xi: {} must be > 0", a.filter_xi)));
    }
    if !(a.step_time > 0.0 && a.step_time <= 1000.0) {
        return Err(bad_input(format!("--step-time: {} s must be in (0, 1000]", a.step_time)));
    }
    let Some(dir) = &a.plot else { return Ok(None) };
    Ok(Some(Plot { dir: dir.clone(), step: StepOptions { omega_n: a.filter_wn, xi: a.filter_xi, t_end: a.step_time } }))
}
