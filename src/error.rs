//! The crate's error type.

use crate::linalg::LinalgError;

/// A problem with one key of an input document (model, requirement, gains, scenario).
///
/// The library parses text and knows keys but not file names; the binary prefixes the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{reason}", if key.is_empty() { String::new() } else { format!("key `{key}`: ") })]
pub struct SpecError {
    /// Dotted path of the offending key (`tf.den`, `sensitivity.drb`), empty for the document.
    pub key: String,
    /// What is wrong and, where possible, how to fix it.
    pub reason: String,
}

impl SpecError {
    /// Builds an error for `key`.
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        SpecError { key: key.into(), reason: reason.into() }
    }
}

/// Everything that can go wrong in the library.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A numerical kernel failed (non-convergence, non-finite data).
    #[error(transparent)]
    Linalg(#[from] LinalgError),
    /// Matrix or vector sizes do not fit together.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// NaN or infinity in model data.
    #[error("non-finite value: {0}")]
    NonFinite(String),
    /// A transfer function or interconnection is not proper.
    #[error("improper system: {0}")]
    Improper(String),
    /// An argument is out of its domain.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// An operation would turn input/output delays into internal delays, which the
    /// representation does not hold; approximate them first with `pade`.
    #[error("delay would become internal: {0}")]
    InternalDelay(String),
    /// An input document is invalid.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// A tuning problem has no feasible (stabilising, constraint-satisfying) solution.
    #[error("infeasible: {0}")]
    Infeasible(String),
}

impl Error {
    /// The reason alone: without the kind's prefix for an invalid argument, whose message is
    /// for the user who gave it.
    pub fn reason(&self) -> String {
        match self {
            Error::InvalidArgument(m) => m.clone(),
            other => other.to_string(),
        }
    }
}

/// Why a pure derivative cannot act on a plant that is not strictly proper: one text for the
/// two places that check it (the problem, before any work, and the closed loop).
pub(crate) const IMPROPER_PURE_DERIVATIVE: &str = "the plant G(s) is not strictly proper, so a pure derivative \
     (N = infinity) makes the loop improper; give a finite derivative filter N";

/// Shorthand for results with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
