//! The TOML documents attune reads: models, requirements, gains.
//!
//! Every parser takes text (the binary reads the file) and returns a [`SpecError`] that names
//! the key and the reason on one line; unknown keys are errors, so a typo is never ignored.

pub mod frd;
pub mod gains;
pub mod model;
mod model_checks;
mod model_doc;
pub mod requirement;
pub mod scenario;

pub use frd::{parse_frd_csv, FrdData};
pub use gains::{GainsFile, GainsHeader};
pub use model::{Axis, Dynamics, FrdRef, InputKind, LtiModel, Model, ModelNorm, Uncertainty};
pub use requirement::{Requirement, SensitivitySpec};
pub use scenario::parse_scenario;

use crate::error::SpecError;
use serde::de::DeserializeOwned;

/// Deserialises `text` into `T`, turning syntax and type errors into one-line [`SpecError`]s
/// with the dotted key path and the line number.
pub fn parse_toml<T: DeserializeOwned>(text: &str) -> Result<T, SpecError> {
    let de = toml::Deserializer::parse(text).map_err(|e| toml_error(text, &e, String::new()))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        toml_error(text, e.inner(), path)
    })
}

fn toml_error(text: &str, e: &toml::de::Error, key: String) -> SpecError {
    let msg = e.message().lines().next().unwrap_or("invalid TOML").trim().to_string();
    let reason = match e.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            format!("{msg} (line {line})")
        }
        None => msg,
    };
    SpecError { key, reason }
}

/// Checks that a number is finite.
pub(crate) fn finite(key: &str, x: f64) -> Result<f64, SpecError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(SpecError::new(key, format!("{x} is not a finite number")))
    }
}

/// Checks that a number is finite and strictly positive.
pub(crate) fn positive(key: &str, x: f64) -> Result<f64, SpecError> {
    finite(key, x)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(SpecError::new(key, format!("{x} must be > 0")))
    }
}
