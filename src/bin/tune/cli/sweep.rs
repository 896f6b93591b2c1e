//! `tune sweep`'s arguments.

use super::{parse_threads, LoopArgs, SearchArgs};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

/// Sweep output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SweepFormat {
    /// Comma-separated values with a header.
    Csv,
    /// One JSON object per line.
    Jsonl,
}

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// The single-axis model (TOML model file).
    #[arg(value_name = "MODEL")]
    pub model: PathBuf,
    /// Laws, comma-separated: cascade, pi or cascade,pi.
    #[arg(long, value_name = "ARCH[,ARCH]", default_value = "cascade")]
    pub arch: String,
    /// Requirement files, or directories of them (*.toml, in name order). Takes every
    /// following word, so give MODEL before it.
    #[arg(long, value_name = "FILE|DIR", num_args = 1..)]
    pub reqs: Vec<PathBuf>,
    /// Base requirement for --grid when --reqs is not given (a shipped name or a file).
    #[arg(long, value_name = "NAME|FILE", default_value = "lbw")]
    pub req: String,
    /// A grid axis over a requirement key: `drb=2:12:0.5` (LO:HI:STEP) or `hf_db=3,6,8`.
    /// Keys: drb, hf_db, lf_db, sensitivity.k/p/z, control.k/p/z. Repeatable (cartesian product).
    #[arg(long, value_name = "KEY=SPEC")]
    pub grid: Vec<String>,
    /// A set of fixed gains, e.g. `kd=0`; `none` for none. Each occurrence is one set.
    #[arg(long, value_name = "SET")]
    pub fix: Vec<String>,
    #[command(flatten)]
    pub search: SearchArgs,
    #[command(flatten)]
    pub lp: LoopArgs,
    /// Results file (written as cases finish).
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: PathBuf,
    /// Format of the results; default from the extension (.jsonl), else csv.
    #[arg(long, value_enum)]
    pub format: Option<SweepFormat>,
    /// Skip the cases already in the output file and append the rest.
    #[arg(long)]
    pub resume: bool,
    /// Run only the cases with index ≡ I−1 (mod N), e.g. `--shard 2/3`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Worker threads, 1 to 256 (default: all cores).
    #[arg(long, value_name = "N", value_parser = parse_threads)]
    pub threads: Option<usize>,
    /// Draw the trade-off (drb.svg, js.svg) from the finished results file into DIR.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
}
