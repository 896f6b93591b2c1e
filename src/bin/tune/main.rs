//! `tune`: the command-line front end of attune. Parses arguments, reads files, prints, and
//! sets the exit status; every computation is in the library.

/// `eprintln!` that never panics: std's panics when standard error cannot be written (a full
/// disk, a closed pipe), which turned an error exit into exit 101. A message that cannot be
/// written is dropped; the exit status still says what happened. Defined before the modules so
/// that it shadows std's macro in all of them.
macro_rules! eprintln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

mod cli;
mod cmd;
mod emit;
mod exit;
mod fmt;
mod io;
mod logs;
mod output;
mod plots;
mod report;

use clap::Parser;
use exit::Exit;
use std::process::ExitCode;

fn run() -> anyhow::Result<Exit> {
    let cli = cli::Cli::parse();
    // Every file of a run is written at its end, all or none (a sweep appends its rows as they
    // finish, so that it can resume, and writes as it goes).
    if !matches!(cli.command, Some(cli::Command::Sweep(_))) {
        io::stage();
    }
    let status = match &cli.command {
        Some(cli::Command::Norm(a)) => cmd::norm::run(cli::norm::config(a)?),
        Some(cli::Command::Analyze(a)) => cmd::analyze::run(cli::analyze::config(a)?),
        Some(cli::Command::Simulate(a)) => cmd::simulate::run(cli::simulate::config(a)?),
        Some(cli::Command::Sweep(a)) => match &a.action {
            Some(cli::sweep::SweepAction::Merge(m)) => cmd::sweep::merge(m),
            None => cmd::sweep::run(cli::sweep::config(a)?),
        },
        Some(cli::Command::Identify(a)) => cmd::identify::run(cli::identify::config(a)?),
        Some(cli::Command::Review(a)) => cmd::review::run(cli::review::config(a)?),
        None if cli.tune.robust => cmd::robust::run(cli::robust::config(&cli.tune)?),
        None => cmd::tune::run(cli::tune::config(&cli.tune)?),
    }?;
    io::commit()?;
    Ok(status)
}

/// What `tune` with no arguments prints: enough to start, and where to look next.
const SHORT_USAGE: &str = "\
tune: structured H-infinity tuning of multirotor attitude controllers

  tune --arch cascade --req hbw MODEL.toml    tune one axis, e.g. data/pitch.toml
  tune analyze --gains FILE --req hbw MODEL   check given gains
  tune identify LOG.ulg --axis pitch -o M     a model from a flight log
  tune review LOG.ulg --axis pitch --model M  the flight against the model
  tune simulate | sweep | norm ...            see tune --help and tune help <command>

example: tune --arch cascade --req hbw data/pitch.toml -o gains.toml
";

fn main() -> ExitCode {
    if std::env::args_os().len() == 1 {
        eprint!("{SHORT_USAGE}");
        return Exit::BadInput.into();
    }
    match run() {
        Ok(code) => code.into(),
        Err(e) => {
            let code = exit::exit_of_error(&e);
            eprintln!("error: {e:#}");
            code.into()
        }
    }
}
