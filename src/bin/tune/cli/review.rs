//! `tune review`: its arguments, validated before any work.

use crate::cli::{AxisArg, Format};
use crate::exit::{bad, bad_input};
use crate::logs::{log_kind, LogKind};
use anyhow::Context as _;
use anyhow::Result;
use attune::autopilot::{ParamFile, ProfileSpec};
use clap::Args;
use std::path::PathBuf;

/// The figures `--plot` writes.
pub const FIGURES: [&str; 2] = ["review.svg", "noise.svg"];

#[derive(Args, Debug)]
pub struct ReviewArgs {
    /// The flight log: a PX4 ULog (.ulg), an ArduPilot DataFlash log (.bin), or a CSV with
    /// time_s,u,y,r columns (u the controller's output, y the rate, r the rate setpoint).
    #[arg(value_name = "LOG")]
    pub log: PathBuf,
    /// The axis to review.
    #[arg(long, value_enum)]
    pub axis: AxisArg,
    /// The model the gains were tuned on: its step response in the vehicle's loop is compared
    /// with the flight's. Without it, the measured step and the noise are reported.
    #[arg(long, value_name = "MODEL.toml")]
    pub model: Option<PathBuf>,
    /// The vehicle's loop: px4 or ardupilot, with @VERSION; default: the log's autopilot at its
    /// profile's default release (a CSV needs it for the prediction and the D term).
    #[arg(long, value_name = "NAME[@VERSION]")]
    pub autopilot: Option<String>,
    /// The vehicle's parameters (a parameter file or a flight log); default: those the log
    /// itself records, the vehicle's at the time of the flight.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Override one profile setting (NAME=VALUE), e.g. --set compute_delay_ms=0.5; repeatable.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Start of the segment: seconds from the log's first sample.
    #[arg(long, value_name = "S")]
    pub from: Option<f64>,
    /// End of the segment: seconds from the log's first sample.
    #[arg(long, value_name = "S")]
    pub to: Option<f64>,
    /// Length of the step response (s), 0.1 to 2.
    #[arg(long, value_name = "S", default_value_t = 0.5)]
    pub length: f64,
    /// Write review.svg (the measured and the predicted step) and noise.svg (the spectra with
    /// the configured filters) into DIR.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Report format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// The validated configuration.
pub struct Config<'a> {
    pub a: &'a ReviewArgs,
    pub axis: attune::spec::Axis,
    pub kind: LogKind,
    /// The loop: given, or the log's autopilot.
    pub spec: Option<ProfileSpec>,
    /// The parameters and where they came from.
    pub params: Option<(PathBuf, ParamFile)>,
    pub sets: Vec<(String, f64)>,
    /// `--model`, read and checked.
    pub model: Option<(PathBuf, crate::cli::setup::Loaded)>,
}

/// Validates the arguments and reads the small inputs (the model is read by the run).
pub fn config(a: &ReviewArgs) -> Result<Config<'_>> {
    crate::io::check_outputs(&[], a.plot.as_deref().map(|d| (d, &FIGURES[..])), &[a.log.as_path()])?;
    crate::cli::check_segment(a.from, a.to)?;
    if !(0.1..=2.0).contains(&a.length) {
        return Err(bad_input(format!("--length: {} s must be within 0.1 to 2 s", a.length)));
    }
    let kind = log_kind(&a.log)?;
    let spec = match (&a.autopilot, kind) {
        (Some(n), _) => Some(ProfileSpec::parse(n).with_context(|| bad("--autopilot"))?),
        (None, LogKind::Ulog) => Some(ProfileSpec::parse("px4")?),
        (None, LogKind::DataFlash) => Some(ProfileSpec::parse("ardupilot")?),
        (None, LogKind::Csv) => None,
    };
    if spec.is_none() && (a.model.is_some() || a.params.is_some() || !a.set.is_empty()) {
        return Err(bad_input(
            "a CSV log names no autopilot: give --autopilot px4 or ardupilot for --model, --params or --set",
        ));
    }
    let params = match (&a.params, kind) {
        (Some(p), _) => Some((p.clone(), crate::cli::autopilot::read_param_source(p)?)),
        (None, LogKind::Csv) => None,
        (None, _) => Some((a.log.clone(), crate::cli::autopilot::read_param_source(&a.log)?)),
    };
    if let Some((p, f)) = &params {
        for w in &f.warnings {
            eprintln!("warning: {}: {w}", p.display());
        }
    }
    let sets = crate::cli::autopilot::parse_sets(&a.set)?;
    let model = match &a.model {
        None => None,
        Some(m) if !m.is_file() => return Err(bad_input(format!("--model {}: no such file", m.display()))),
        Some(m) => {
            let loaded = crate::cli::setup::load_plant(m)?;
            if loaded.plant.is_measured() {
                return Err(bad_input(format!(
                    "--model {}: measured frequency-response data have no step response; give a [tf], [ss] or [zpk] \
                     model",
                    m.display()
                )));
            }
            if params.is_none() {
                return Err(bad_input("--model: the vehicle's gains are needed: give --params"));
            }
            Some((m.clone(), loaded))
        }
    };
    Ok(Config { a, axis: a.axis.into(), kind, spec, params, sets, model })
}
