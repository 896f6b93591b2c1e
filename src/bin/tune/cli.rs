//! Command-line definitions (clap derive).

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Output formats shared by the subcommands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Aligned columns for people.
    Text,
    /// JSON for scripts.
    Json,
}

#[derive(Parser, Debug)]
#[command(
    name = "tune",
    version,
    about = "Structured H∞ tuning of geometric attitude controllers for multirotor drones",
    long_about = "attune computes the gains of a geometric attitude controller (the P/PID-like cascade or the \
geometric PI-like law) from an identified single-axis model, by structured H∞ synthesis:\n\
minimise ‖W_S S‖∞ subject to ‖W_R R‖∞ ≤ 1 on the linearised loop.\n\n\
Exit status: 0 success; 1 tuned but requirement not met (J_S > 1); 2 bad input; \
3 no feasible stabilising gains; 4 numerical failure or output not written.",
    propagate_version = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// H∞ norm, peak frequency and stability of LTI model files.
    ///
    /// Each FILE is a model file ([tf], [ss] or [zpk]); delays are ignored (they are all-pass).
    /// A bad file is reported on stderr and the others are still computed (exit status 2).
    Norm(NormArgs),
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
