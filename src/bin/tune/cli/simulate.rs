//! `tune simulate`'s arguments.

use super::{ArchArg, AutopilotArgs, Format};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// The rate model used for every axis not given by --roll/--pitch/--yaw.
    #[arg(value_name = "MODEL")]
    pub model: Option<PathBuf>,
    /// Roll rate model.
    #[arg(long, value_name = "MODEL")]
    pub roll: Option<PathBuf>,
    /// Pitch rate model.
    #[arg(long, value_name = "MODEL")]
    pub pitch: Option<PathBuf>,
    /// Yaw rate model.
    #[arg(long, value_name = "MODEL")]
    pub yaw: Option<PathBuf>,
    /// A gains file written by `tune` (one axis: used for all three; or [roll], [pitch], [yaw]).
    #[arg(long, value_name = "FILE")]
    pub gains: PathBuf,
    /// The law (default: the gains file's).
    #[arg(long, value_enum)]
    pub arch: Option<ArchArg>,
    /// step, doublet, sweep, rotation, or a scenario TOML file.
    #[arg(long, default_value = "doublet", value_name = "KIND|FILE")]
    pub scenario: String,
    /// Amplitude of steps, doublets and sweeps (degrees).
    #[arg(long, value_name = "DEG")]
    pub amplitude_deg: Option<f64>,
    /// Axes commanded together, e.g. `roll,pitch` (the paper's 45° flight test).
    #[arg(long, value_name = "AXES", default_value = "pitch")]
    pub axes: String,
    /// Doublet half-period T (s).
    #[arg(long, value_name = "S")]
    pub half_period: Option<f64>,
    /// Sweep start frequency (rad/s).
    #[arg(long, value_name = "RAD_S")]
    pub w1: Option<f64>,
    /// Sweep end frequency (rad/s).
    #[arg(long, value_name = "RAD_S")]
    pub w2: Option<f64>,
    /// Sweep length (s).
    #[arg(long, value_name = "S")]
    pub sweep_length: Option<f64>,
    /// Rotation axis `x,y,z` (body frame; normalised).
    #[arg(long, value_name = "X,Y,Z")]
    pub rotation_axis: Option<String>,
    /// Rotation angle (degrees, up to 180).
    #[arg(long, value_name = "DEG")]
    pub angle_deg: Option<f64>,
    /// Time of the command (s).
    #[arg(long, value_name = "S")]
    pub start: Option<f64>,
    /// Simulation length (s); default from the scenario.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Step of the simulation and rate of the controller (s); default 1 ms, or the autopilot's
    /// rate-loop period with --autopilot.
    #[arg(long, value_name = "S")]
    pub dt: Option<f64>,
    /// Reference filter natural frequency ω_n (rad/s), eqs 50-51.
    #[arg(long, default_value_t = 20.0, value_name = "RAD_S")]
    pub filter_wn: f64,
    /// Reference filter damping ξ.
    #[arg(long, default_value_t = 1.0, value_name = "XI")]
    pub filter_xi: f64,
    /// Saturation of the normalised torque, or `none`.
    #[arg(long, default_value = "1.0", value_name = "SAT|none")]
    pub saturation: String,
    /// Diagonal inertia `Jx,Jy,Jz` (model torque units per rad/s²) to add the gyroscopic
    /// coupling −ω×Jω; off by default.
    #[arg(long, value_name = "JX,JY,JZ")]
    pub inertia: Option<String>,
    /// Feed the filtered reference rate forward in the cascade (eq 34); the paper's tables
    /// use the law without it (eq 18).
    #[arg(long)]
    pub feedforward: bool,
    #[command(flatten)]
    pub ap: AutopilotArgs,
    /// Write the time series as CSV.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Write an SVG of reference, filtered reference and attitude per axis.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Summary format on standard output.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}
