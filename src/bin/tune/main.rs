//! `tune`: the command-line front end of attune. Parses arguments, reads files, prints, and
//! sets the exit status; every computation is in the library.

mod cli;
mod cmd_analyze;
mod cmd_norm;
mod cmd_simulate;
mod cmd_sweep;
mod cmd_tune;
mod emit;
mod exit;
mod fmt;
mod io;
mod models;
mod plots;
mod report;
mod robust;
mod setup;

use clap::Parser;
use exit::{CliError, Exit};
use std::process::ExitCode;

fn run() -> anyhow::Result<Exit> {
    let cli = cli::Cli::parse();
    match &cli.command {
        Some(cli::Command::Norm(a)) => cmd_norm::run(a),
        Some(cli::Command::Analyze(a)) => cmd_analyze::run(a),
        Some(cli::Command::Simulate(a)) => cmd_simulate::run(a),
        Some(cli::Command::Sweep(a)) => cmd_sweep::run(a),
        None => cmd_tune::run(&cli.tune),
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code.into(),
        Err(e) => {
            let code = e.downcast_ref::<CliError>().map_or(Exit::Failure, |c| c.exit);
            eprintln!("error: {e:#}");
            code.into()
        }
    }
}
