//! Command-line definitions (clap derive).

pub mod analyze;
pub mod autopilot;
pub mod export;
pub mod identify;
pub mod models;
pub mod norm;
pub mod outputs;
pub mod review;
pub mod robust;
pub mod setup;
pub mod simulate;
pub mod sweep;
pub mod tune;

pub use identify::{ExcitationArg, IdentifyArgs};
pub use simulate::SimulateArgs;
pub use sweep::{SweepArgs, SweepFormat};

pub use crate::report::ReportFormat;
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// `--from`/`--to` of a log's segment: finite times >= 0, in order (checked before any work).
pub fn check_segment(from: Option<f64>, to: Option<f64>) -> anyhow::Result<()> {
    for (name, v) in [("--from", from), ("--to", to)] {
        if v.is_some_and(|x| !x.is_finite() || x < 0.0) {
            return Err(crate::exit::bad_input(format!("{name}: must be a finite time >= 0 s")));
        }
    }
    if let (Some(f), Some(t)) = (from, to) {
        if t <= f {
            return Err(crate::exit::bad_input(format!("--from {f} --to {t}: the segment is empty")));
        }
    }
    Ok(())
}

/// Output formats of `tune norm`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Aligned columns for people.
    Text,
    /// JSON for scripts.
    Json,
}

/// The control law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ArchArg {
    /// The P/PID-like cascade (gains kp, ki, kd, kr).
    Cascade,
    /// The geometric PI-like law (gains kr, kw, ki, kwi).
    Pi,
}

impl From<ArchArg> for attune::arch::Arch {
    fn from(a: ArchArg) -> Self {
        match a {
            ArchArg::Cascade => attune::arch::Arch::Cascade,
            ArchArg::Pi => attune::arch::Arch::Pi,
        }
    }
}

const LONG_ABOUT: &str = "\
attune computes the gains of a geometric attitude controller from an identified single-axis \
model of a drone's angular-rate dynamics (normalised moment -> body rate, with delay), by \
structured H-infinity synthesis on the linearised loop (Invernizzi et al., JGCD 2020):

    minimise J_S = ||W_S S||inf  subject to  J_R = ||W_R R||inf <= 1, closed loop stable.

Without a subcommand, `tune` tunes:

    tune --arch cascade --req hbw data/pitch.toml

The model is a transfer function, state space or zero-pole-gain model ([tf], [ss], [zpk]) or a \
measured frequency response ([frd], a CSV of magnitude and phase; results then hold on the \
measured grid). With an [uncertainty] table (gain and delay ranges, further models), --robust \
tunes one gain set for the whole family:

    tune --robust --arch cascade --req lbw data/pitch-uncertain.toml

--autopilot px4|ardupilot[@VERSION] tunes in the loop the autopilot runs (its gyro and D-term \
filters, where its D acts, its loop rates), with the vehicle's --params; --emit px4|ardupilot \
FILE writes the parameters, checked as they will fly:

    tune --arch cascade --req lbw --autopilot px4@1.15 data/pitch.toml --emit px4 pitch.params

Exit status: 0 success (requirement met); 1 tuned but requirement not met (J_S > 1); \
2 bad input; 3 no feasible stabilising gains; 4 numerical failure or output not written; \
5 interrupted (tune sweep: rerun with --resume).";

#[derive(Parser, Debug)]
#[command(
    name = "tune",
    version,
    about = "Structured H∞ tuning of geometric attitude controllers for multirotor drones",
    long_about = LONG_ABOUT,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    propagate_version = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub tune: TuneArgs,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// H∞ norm, peak frequency and stability of LTI model files.
    ///
    /// Each FILE is a model file ([tf], [ss] or [zpk]); delays are ignored (they are all-pass).
    /// A bad file is reported on stderr and the others are still computed (exit status 2).
    Norm(NormArgs),
    /// Tune over many requirement sets, architectures and fixed-gain sets; one row per case.
    ///
    /// Cases are requirement files (--reqs, files or directories) and/or a grid over
    /// requirement keys (--grid drb=2:12:0.5 --grid hf_db=3,6,8, cartesian product) on top of a
    /// base requirement (--req, default lbw), times --arch values, times --fix sets. Runs on
    /// all cores; every number is independent of the thread count. Rows are written as cases
    /// finish; an interrupted sweep keeps its complete rows and --resume continues it;
    /// --shard I/N runs every N-th case (for job arrays); shards concatenate into the table.
    ///
    ///     tune sweep --arch cascade,pi data/pitch.toml --grid drb=1:12:0.5 -o results.csv --plot figs
    ///
    /// Exit status: 0 all cases ran (whatever their status column says); 2 bad input or an
    /// existing output without --resume; 4 the output could not be written; 5 interrupted.
    Sweep(Box<SweepArgs>),
    /// Simulate the tuned gains in the nonlinear geometric law on SO(3).
    ///
    /// The attitude kinematics and the laws as the paper writes them (not their
    /// linearisations), driven by the identified rate models with their delays simulated
    /// exactly, through the geometric reference filter of eqs 50-51. MODEL applies to every
    /// axis unless --roll/--pitch/--yaw give another; the gains file may hold one axis or
    /// three. Example (the paper's large doublet):
    ///
    ///     tune simulate --gains c_h.toml data/pitch.toml --scenario doublet --amplitude-deg 30 -o run.csv --plot run.svg
    Simulate(Box<SimulateArgs>),
    /// Report J_S, J_R, bandwidths and margins for given gains (no tuning).
    ///
    /// This is how published gains are checked, e.g. Table 3's C_H:
    ///
    ///     tune analyze --arch cascade --req hbw --gains kp=0.142,ki=0.287,kd=0.00263,kr=12.5 data/pitch.toml
    ///
    /// Exit status: 0 stable with J_R <= 1 and J_S <= 1; 1 stable, J_R <= 1 but J_S > 1;
    /// 3 unstable or J_R > 1; 2 bad input.
    Analyze(Box<AnalyzeArgs>),
    /// Identify one axis's rate model from a flight log (PX4 ULog or CSV).
    ///
    /// The non-parametric frequency response (Welch spectra over several window lengths; with
    /// the logged rate setpoint r as instrument, G = Φ_ry/Φ_ru, unbiased under feedback), its
    /// coherence and valid band, then a transfer function with delay fitted on the band
    /// (CIFER's cost, stable poles, minimum-phase zeros, the order chosen by an information
    /// criterion), checked on the last 20 % of the segment. Fly a chirp on the rate setpoint of
    /// the axis in rate mode and log at full rate (PX4: SDLOG_PROFILE bits 3 or 4):
    ///
    ///     tune identify flight.ulg --axis pitch --from 20 --to 110 -o pitch.toml --plot figs
    ///
    /// Exit status: 0 model written; 2 bad input (a missing topic or column, an unreadable
    /// file); 3 the data cannot support a model (too little excitation or coherence, a sample
    /// rate too low for the band, too short a segment): the message says what to fly or log.
    Identify(Box<IdentifyArgs>),
    /// Review a flight: the measured step response against the model's prediction, and the noise.
    ///
    /// From any flight with stick or setpoint activity on the axis (no sweep), the closed-loop
    /// step response setpoint -> rate is measured by regularised (Wiener) deconvolution, with
    /// its spread and the band the setpoint excites. With --model, the model's step in the
    /// vehicle's loop (its gains, filters and loop rate from the parameters the log records,
    /// or --params) is compared with it: rise time, overshoot, settling, and the difference
    /// between the two curves. The noise report gives the rate's and the D term's spectra, their
    /// peaks, where a notch would help and whether the D term's noise is high:
    ///
    ///     tune review flight.ulg --axis pitch --model pitch.toml --plot figs
    ///
    /// Exit status: 0 measured (and predicted, with --model); 1 the model does not predict the
    /// flight; 2 bad input; 3 the log cannot support the estimate (too little stick activity, or
    /// an estimate too uncertain for a verdict): the message says what to fly.
    Review(Box<crate::cli::review::ReviewArgs>),
}

#[derive(Args, Debug)]
pub struct NormArgs {
    /// Model files (TOML).
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Relative tolerance of the norm.
    #[arg(long, default_value_t = 1e-10, value_name = "REL")]
    pub tol: f64,
}

/// What defines the synthesis problem (shared by `tune` and `tune analyze`).
#[derive(Args, Debug, Clone)]
pub struct ProblemArgs {
    /// The control law.
    #[arg(long, value_enum)]
    pub arch: Option<ArchArg>,
    /// Requirement set: a shipped name (hbw, lbw) or a requirement file.
    #[arg(long, value_name = "NAME|FILE")]
    pub req: Option<String>,
    #[command(flatten)]
    pub lp: LoopArgs,
}

/// How the loop around the plant is modelled (shared by `tune`, `tune analyze` and
/// `tune sweep`).
#[derive(Args, Debug, Clone)]
pub struct LoopArgs {
    /// Padé order of the delay approximant used for synthesis and stability (1-10).
    #[arg(long, default_value_t = attune::tuning::DEFAULT_PADE, value_name = "Q")]
    pub pade: usize,
    /// Derivative filter N in rad/s for the cascade's D(s) = K_D s/(1 + s/N). Default: pure
    /// derivative (N = infinity), which reproduces the paper's tables; needs a strictly proper
    /// plant.
    #[arg(long, value_name = "N", conflicts_with = "autopilot")]
    pub deriv_filter: Option<f64>,
    #[command(flatten)]
    pub ap: AutopilotArgs,
}

/// The autopilot profile (shared by `tune`, `tune analyze`, `tune sweep` and
/// `tune simulate`).
#[derive(Args, Debug, Clone)]
pub struct AutopilotArgs {
    /// Tune and check in an autopilot's own loop: `px4`, `px4@1.14`, `ardupilot`,
    /// `ardupilot@4.4`. The profile adds the autopilot's gyro and D-term filters, where its D
    /// term acts, its loop rates (hold and computation delay) and its limits, from the release's
    /// defaults, the vehicle's --params and --set overrides. Cascade law only.
    #[arg(long, value_name = "NAME[@VERSION]")]
    pub autopilot: Option<String>,
    /// The vehicle's parameter file (QGroundControl .params, or ArduPilot .param/.parm
    /// NAME,VALUE lines): its filters and rates replace the profile's defaults, and
    /// `tune analyze` without --gains reads the vehicle's current gains from it.
    #[arg(long, value_name = "FILE", requires = "autopilot")]
    pub params: Option<PathBuf>,
    /// Override one profile setting, e.g. `--set IMU_DGYRO_CUTOFF=20` or
    /// `--set compute_delay_ms=0.5`; repeatable or comma-separated. The report lists every
    /// setting and where its value came from.
    #[arg(long = "set", value_name = "NAME=VALUE", requires = "autopilot")]
    pub set: Vec<String>,
    /// The vehicle's MAVLink system id for `--emit px4` (QGroundControl refuses a file whose id
    /// differs from the vehicle's); default: the --params file's, else 1.
    #[arg(long, value_name = "ID", requires = "autopilot", value_parser = clap::value_parser!(u32).range(1..=255))]
    pub sysid: Option<u32>,
}

/// The multi-start search (shared by `tune` and `tune sweep`).
#[derive(Args, Debug, Clone)]
pub struct SearchArgs {
    /// Number of starting points (a nominal design plus seeded random perturbations), 1 to
    /// 10000.
    #[arg(long, default_value_t = 8, value_name = "N", value_parser = parse_starts)]
    pub starts: usize,
    /// Seed of the random starts (same seed, same input: same bits).
    #[arg(long, default_value_t = 1, value_name = "S")]
    pub seed: u64,
}

/// Figures (`--plot DIR`) and the reference filter of the step figure.
#[derive(Args, Debug, Clone)]
pub struct PlotArgs {
    /// Write sensitivity.svg, complementary.svg, control.svg, loop.svg and step.svg into DIR.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Natural frequency ω_n (rad/s) of the reference filter F_θ(s) of eq 49 (step figure).
    #[arg(long, default_value_t = 20.0, value_name = "RAD_S")]
    pub filter_wn: f64,
    /// Damping ξ of the reference filter.
    #[arg(long, default_value_t = 1.0, value_name = "XI")]
    pub filter_xi: f64,
    /// Length of the step response (s).
    #[arg(long, default_value_t = 2.0, value_name = "S")]
    pub step_time: f64,
}

/// Where and how to write the report.
#[derive(Args, Debug, Clone)]
pub struct OutputArgs {
    /// Output format; default: text, or inferred from -o's extension (.toml, .json).
    #[arg(long, value_enum)]
    pub format: Option<ReportFormat>,
    /// Write the report to FILE (atomically) instead of standard output; `-` is standard
    /// output. FILE may not be one of the inputs.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Write -o and --emit files even when no feasible stabilising design was found (exit 3).
    /// Without it nothing is written on exit 3; with it the files say UNSAFE and why.
    #[arg(long)]
    pub force: bool,
}

/// A body axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum AxisArg {
    Roll,
    Pitch,
    Yaw,
}

impl From<AxisArg> for attune::spec::Axis {
    fn from(a: AxisArg) -> Self {
        match a {
            AxisArg::Roll => attune::spec::Axis::Roll,
            AxisArg::Pitch => attune::spec::Axis::Pitch,
            AxisArg::Yaw => attune::spec::Axis::Yaw,
        }
    }
}

/// Autopilot export.
#[derive(Args, Debug, Clone)]
pub struct ExportArgs {
    /// Write the gains as autopilot parameters: `--emit px4 FILE.params` (QGroundControl),
    /// `--emit px4-shell FILE` (`param set` lines) or `--emit ardupilot FILE.param`. Needs the
    /// matching --autopilot (the gains must be tuned in that loop). Values outside the
    /// documented ranges are clamped and the design re-checked as it will fly; nothing is written
    /// for a design that is unstable or has J_R > 1 there, unless --force (then the file says
    /// UNSAFE). With --params only the changed parameters are written. Repeatable.
    #[arg(long, num_args = 2, value_names = ["FORMAT", "FILE"], action = clap::ArgAction::Append)]
    pub emit: Vec<String>,
    /// The axis of a single-axis model, for --emit (default: the model file's `axis` key).
    #[arg(long, value_enum)]
    pub axis: Option<AxisArg>,
}

#[derive(Args, Debug)]
pub struct TuneArgs {
    /// The identified single-axis model (TOML model file: [tf], [ss], [zpk] or measured [frd]
    /// data, optionally with an [uncertainty] table for --robust).
    #[arg(value_name = "MODEL", required_unless_present_any = ["roll", "pitch", "yaw"], conflicts_with_all = ["roll", "pitch", "yaw"])]
    pub model: Option<PathBuf>,
    /// Three-axis tuning: the roll model (with --pitch and --yaw). Writes one gains file with
    /// K̃_R per axis and the diagonal K_R of the nonlinear law.
    #[arg(long, value_name = "MODEL")]
    pub roll: Option<PathBuf>,
    /// Three-axis tuning: the pitch model.
    #[arg(long, value_name = "MODEL")]
    pub pitch: Option<PathBuf>,
    /// Three-axis tuning: the yaw model.
    #[arg(long, value_name = "MODEL")]
    pub yaw: Option<PathBuf>,
    /// Requirement of the roll axis (default: --req).
    #[arg(long, value_name = "NAME|FILE")]
    pub req_roll: Option<String>,
    /// Requirement of the pitch axis (default: --req).
    #[arg(long, value_name = "NAME|FILE")]
    pub req_pitch: Option<String>,
    /// Requirement of the yaw axis (default: --req).
    #[arg(long, value_name = "NAME|FILE")]
    pub req_yaw: Option<String>,
    #[command(flatten)]
    pub problem: ProblemArgs,
    /// Fix gains, e.g. `--fix kd=0` (the paper's C_L^D0); repeatable or comma-separated.
    #[arg(long, value_name = "GAIN=VALUE")]
    pub fix: Vec<String>,
    /// Bound gains, e.g. `--bound kr=1:20`; repeatable or comma-separated.
    #[arg(long, value_name = "GAIN=LO:HI")]
    pub bound: Vec<String>,
    #[command(flatten)]
    pub search: SearchArgs,
    /// Robust tuning over the family of the model file's [uncertainty] table (gain and delay
    /// ranges sampled at their corners and interior points, further models): minimise the
    /// worst J_S subject to the worst J_R <= 1 and every member stable; the result is
    /// re-checked on a dense sample. Single axis.
    #[arg(long)]
    pub robust: bool,
    #[command(flatten)]
    pub output: OutputArgs,
    #[command(flatten)]
    pub plot: PlotArgs,
    #[command(flatten)]
    pub export: ExportArgs,
}

#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    /// The single-axis model (TOML model file). After `--compare A B …`, the last file named is
    /// the model.
    #[arg(value_name = "MODEL")]
    pub model: Option<PathBuf>,
    /// Gains: a gains file written by `tune`, or inline `kp=..,ki=..,kd=..,kr=..`
    /// (cascade) / `kr=..,kw=..,ki=..,kwi=..` (PI-like).
    /// Without --gains, --autopilot with --params analyses the vehicle's own gains.
    #[arg(long, value_name = "FILE|NAME=VALUE,...")]
    pub gains: Option<String>,
    /// Further gains files to report and draw on the same figures (the paper's Figs 8–10
    /// compare C_L, C_L^D0, G_L and C_H); each is labelled by its file name.
    #[arg(long, value_name = "FILE", num_args = 1..)]
    pub compare: Vec<PathBuf>,
    /// Report the gains on every member of the model file's [uncertainty] family (worst
    /// cases, per-member table, dense re-check).
    #[arg(long)]
    pub robust: bool,
    #[command(flatten)]
    pub problem: ProblemArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    #[command(flatten)]
    pub plot: PlotArgs,
    #[command(flatten)]
    pub export: ExportArgs,
}

/// The largest `--starts`: each start holds its optimiser state, so the count bounds memory.
pub const MAX_STARTS: usize = 10_000;

fn parse_starts(s: &str) -> Result<usize, String> {
    let n: usize = s.parse().map_err(|_| format!("`{s}` is not a whole number"))?;
    if !(1..=MAX_STARTS).contains(&n) {
        return Err(format!("{n} is outside 1..={MAX_STARTS} (each start is a local optimisation; 8-64 is typical)"));
    }
    Ok(n)
}

fn parse_threads(s: &str) -> Result<usize, String> {
    let n: usize = s.parse().map_err(|_| format!("`{s}` is not a whole number"))?;
    if !(1..=256).contains(&n) {
        return Err(format!("{n} is outside 1..=256 (more threads than cores only adds overhead)"));
    }
    Ok(n)
}
