//! `tune identify`'s arguments.
//!
//! The arguments, and their validation into a [`Config`] (files read, outputs checked) before any work.

use super::{AxisArg, Format};
use crate::exit::bad_input;
use anyhow::Result;
use attune::ident::{DelaySpec, IdentifyOptions, Order};
use clap::Args;
use std::path::Path;
use std::path::PathBuf;

/// `--excitation`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExcitationArg {
    Auto,
    Setpoint,
    Command,
}

impl From<ExcitationArg> for attune::ident::Excitation {
    fn from(e: ExcitationArg) -> Self {
        match e {
            ExcitationArg::Auto => attune::ident::Excitation::Auto,
            ExcitationArg::Setpoint => attune::ident::Excitation::Setpoint,
            ExcitationArg::Command => attune::ident::Excitation::Command,
        }
    }
}

#[derive(Args, Debug)]
pub struct IdentifyArgs {
    /// The flight log: a PX4 ULog (.ulg), an ArduPilot DataFlash log (.bin) or a CSV with a header
    /// (time_s,u,y[,r] by default).
    #[arg(value_name = "LOG")]
    pub log: PathBuf,
    /// The axis to identify.
    #[arg(long, value_enum)]
    pub axis: AxisArg,
    /// Start of the segment: seconds from the log's first sample (ULog and CSV alike).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub from: Option<f64>,
    /// End of the segment: seconds from the log's first sample.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub to: Option<f64>,
    /// The fit band LO:HI (rad/s); default: where the coherence is >= 0.6, below Nyquist/3.
    #[arg(long, value_name = "LO:HI", allow_hyphen_values = true)]
    pub band: Option<String>,
    /// Model order: auto (search 2/0 ... 5/2) or NP/NZ, e.g. 3/1.
    #[arg(long, default_value = "auto", value_name = "auto|NP/NZ")]
    pub order: String,
    /// Delay: auto (fitted) or a value in seconds.
    #[arg(long, default_value = "auto", value_name = "auto|SECONDS", allow_negative_numbers = true)]
    pub delay: String,
    /// Where the sweep entered: auto decides from the data (the share of the rate setpoint that is
    /// the attitude loop's feedback); setpoint uses the logged rate setpoint as the instrument;
    /// command (a sweep added to the torque command, as system-identification modes inject it)
    /// uses the direct estimate.
    #[arg(long, value_enum, default_value_t = ExcitationArg::Auto)]
    pub excitation: ExcitationArg,
    /// CSV column names: time=..,u=..,y=..,r=..,d=.. (defaults time_s, u, y, r). d, when mapped, is
    /// the logged injection signal (the sweep added to the command, as an identification mode
    /// logs it): it becomes the instrument, Φ_dy/Φ_du.
    #[arg(long, value_name = "time=..,u=..,y=..,r=..,d=..")]
    pub columns: Option<String>,
    /// Write the model file (what `tune` reads); `-` writes it to standard output, and the report
    /// then goes to standard error.
    #[arg(short = 'o', long = "output", value_name = "MODEL.toml")]
    pub output: Option<PathBuf>,
    /// Write the measured response as an [frd] CSV (omega_rad_s, mag_db, phase_deg, coherence).
    #[arg(long, value_name = "FRD.csv")]
    pub frd: Option<PathBuf>,
    /// Write bode.svg and validation.svg into DIR.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Report format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

pub fn parse_band(s: &str) -> Result<(f64, f64)> {
    let (a, b) = s.split_once(':').ok_or_else(|| bad_input(format!("--band: expected LO:HI in rad/s, got `{s}`")))?;
    let (a, b): (f64, f64) = (
        a.trim().parse().map_err(|_| bad_input(format!("--band: `{a}` is not a number")))?,
        b.trim().parse().map_err(|_| bad_input(format!("--band: `{b}` is not a number")))?,
    );
    if !(a > 0.0 && b > a && b.is_finite()) {
        return Err(bad_input(format!("--band: need 0 < LO < HI, got {a}:{b}")));
    }
    Ok((a, b))
}

pub fn parse_order(s: &str) -> Result<Option<Order>> {
    if s == "auto" {
        return Ok(None);
    }
    let bad = || bad_input(format!("--order: expected auto or NP/NZ (e.g. 3/1, poles 1-8, fewer zeros), got `{s}`"));
    let (p, z) = s.split_once('/').ok_or_else(bad)?;
    let (p, z): (usize, usize) = (p.trim().parse().map_err(|_| bad())?, z.trim().parse().map_err(|_| bad())?);
    if !(1..=8).contains(&p) || z >= p {
        return Err(bad());
    }
    Ok(Some(Order { poles: p, zeros: z }))
}

pub fn parse_delay(s: &str) -> Result<DelaySpec> {
    if s == "auto" {
        return Ok(DelaySpec::Auto);
    }
    let v: f64 = s.parse().map_err(|_| bad_input(format!("--delay: expected auto or seconds, got `{s}`")))?;
    if !(v.is_finite() && (0.0..=0.2).contains(&v)) {
        let hint = if v > 0.2 && v <= 200.0 { " (milliseconds typed as seconds?)" } else { "" };
        return Err(bad_input(format!("--delay: {v} s must be in [0, 0.2]{hint}")));
    }
    Ok(DelaySpec::Fixed(v))
}

/// The files `--plot DIR` writes.
pub const FIGURES: [&str; 2] = ["bode.svg", "validation.svg"];

/// The validated `tune identify`: the options parsed and the log's kind known, before the log
/// is read.
pub struct Config<'a> {
    pub a: &'a IdentifyArgs,
    pub axis: attune::spec::Axis,
    pub opts: IdentifyOptions,
    pub kind: crate::logs::LogKind,
}

/// Validates the arguments of `tune identify` (the log is only opened to read its magic bytes).
pub fn config(a: &IdentifyArgs) -> Result<Config<'_>> {
    let outputs: Vec<&Path> =
        [a.output.as_deref(), a.frd.as_deref()].into_iter().flatten().filter(|p| *p != Path::new("-")).collect();
    crate::io::check_outputs(&outputs, a.plot.as_deref().map(|d| (d, &FIGURES[..])), &[a.log.as_path()])?;
    let band = a.band.as_deref().map(parse_band).transpose()?;
    let order = parse_order(&a.order)?;
    let delay = parse_delay(&a.delay)?;
    crate::cli::check_segment(a.from, a.to)?;
    let kind = crate::logs::log_kind(&a.log)?;
    if kind != crate::logs::LogKind::Csv && a.columns.is_some() {
        return Err(bad_input(
            "--columns applies to CSV logs; a ULog's topics and a DataFlash log's messages are fixed",
        ));
    }
    let maps_d = a.columns.as_deref().is_some_and(|c| c.split(',').any(|i| i.trim().starts_with("d=")));
    if maps_d && a.excitation != crate::cli::ExcitationArg::Auto {
        return Err(bad_input(
            "--columns d=... gives the logged injection, which is the instrument: leave --excitation at auto",
        ));
    }
    let opts = IdentifyOptions { band, order, delay, excitation: a.excitation.into(), ..IdentifyOptions::default() };
    Ok(Config { a, axis: a.axis.into(), opts, kind })
}

impl IdentifyArgs {
    pub fn axis_name(&self) -> &'static str {
        attune::spec::Axis::from(self.axis).name()
    }
}
