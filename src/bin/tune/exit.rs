//! Exit statuses and the error type that carries one.

use std::fmt;
use std::process::ExitCode;

/// The documented exit statuses of `tune` (`docs/reference/exit-codes.md`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exit {
    /// Success (tuned and J_S ≤ 1; every norm computed).
    Ok = 0,
    /// Tuned, but the performance requirement is not met (J_S > 1).
    NotMet = 1,
    /// Bad input: usage, unreadable or invalid file, unknown requirement.
    BadInput = 2,
    /// No feasible, stabilising gains were found.
    Infeasible = 3,
    /// A numerical failure or an output file that could not be written.
    Failure = 4,
    /// A sweep was interrupted (SIGINT/SIGTERM); its complete rows are kept, `--resume`
    /// continues it.
    Interrupted = 5,
}

impl From<Exit> for ExitCode {
    fn from(e: Exit) -> ExitCode {
        ExitCode::from(e as u8)
    }
}

/// An error with the exit status it implies.
#[derive(Debug)]
pub struct CliError {
    pub exit: Exit,
    pub message: String,
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for CliError {}

/// The context of an error that is bad input (exit 2): `what` names the file or the option,
/// and the error it wraps says why. Used as `.with_context(|| bad(path.display()))`, so that
/// the message is `what: cause` and the cause stays in the chain.
pub fn bad(what: impl fmt::Display) -> CliError {
    CliError { exit: Exit::BadInput, message: what.to_string() }
}

/// The context of an error that is a failure (exit 4), e.g. an output that cannot be written.
pub fn failed(what: impl fmt::Display) -> CliError {
    CliError { exit: Exit::Failure, message: what.to_string() }
}

/// The exit status of an error: the outermost [`CliError`]'s, else the library error's in
/// its chain ([`exit_for`]), else a failure.
pub fn exit_of_error(e: &anyhow::Error) -> Exit {
    if let Some(c) = e.downcast_ref::<CliError>() {
        return c.exit;
    }
    e.chain().find_map(|c| c.downcast_ref::<attune::Error>()).map_or(Exit::Failure, exit_for)
}

/// A bad-input error (exit 2).
pub fn bad_input(message: impl Into<String>) -> anyhow::Error {
    CliError { exit: Exit::BadInput, message: message.into() }.into()
}

/// A failure (exit 4).
pub fn failure(message: impl Into<String>) -> anyhow::Error {
    CliError { exit: Exit::Failure, message: message.into() }.into()
}

/// The exit status a library error implies: a numerical failure is not bad input.
pub fn exit_for(e: &attune::Error) -> Exit {
    match e {
        attune::Error::Linalg(_) => Exit::Failure,
        attune::Error::Infeasible(_) => Exit::Infeasible,
        _ => Exit::BadInput,
    }
}

/// The exit status of a design's outcome: met 0, not met 1, infeasible or unstable 3.
pub fn exit_of_outcome(o: attune::tuning::Outcome) -> Exit {
    match o {
        attune::tuning::Outcome::Met => Exit::Ok,
        attune::tuning::Outcome::NotMet => Exit::NotMet,
        attune::tuning::Outcome::Infeasible | attune::tuning::Outcome::Unstable => Exit::Infeasible,
    }
}

/// The more severe of two statuses of designs (success < not met < infeasible < the rest).
pub fn worst(a: Exit, b: Exit) -> Exit {
    let rank = |e: Exit| match e {
        Exit::Ok => 0,
        Exit::NotMet => 1,
        Exit::Infeasible => 2,
        _ => 3,
    };
    if rank(b) > rank(a) {
        b
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exit_status_survives_context_and_the_message_keeps_its_cause() {
        use anyhow::Context as _;
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "gone");
        let e = Err::<(), _>(io).with_context(|| bad("m.toml")).context("while loading").unwrap_err();
        assert_eq!(exit_of_error(&e), Exit::BadInput);
        assert_eq!(format!("{e:#}"), "while loading: m.toml: gone");
        // A library error keeps its own status under a plain context.
        let lin = attune::Error::Linalg(attune::linalg::LinalgError::NoConvergence { n: 4, max_iter: 30 });
        let e = Err::<(), _>(lin).context("pitch.toml").unwrap_err();
        assert_eq!(exit_of_error(&e), Exit::Failure);
        let e = Err::<(), _>(attune::Error::InvalidArgument("x".into())).context("pitch.toml").unwrap_err();
        assert_eq!(exit_of_error(&e), Exit::BadInput);
        assert_eq!(format!("{e:#}"), "pitch.toml: invalid argument: x");
    }

    #[test]
    fn a_numerical_failure_is_not_bad_input() {
        let lin = attune::Error::Linalg(attune::linalg::LinalgError::NoConvergence { n: 4, max_iter: 30 });
        assert!(matches!(exit_for(&lin), Exit::Failure));
        assert!(matches!(exit_for(&attune::Error::Infeasible("x".into())), Exit::Infeasible));
        assert!(matches!(exit_for(&attune::Error::InvalidArgument("x".into())), Exit::BadInput));
    }
}
