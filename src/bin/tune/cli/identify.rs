//! `tune identify`'s arguments.

use super::{AxisArg, Format};
use clap::Args;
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
    /// The flight log: a PX4 ULog (.ulg) or a CSV with a header (time_s,u,y[,r] by default).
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
