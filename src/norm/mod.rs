//! System norms.

pub mod hinf;
mod peak;

pub use hinf::{hinf_norm, HinfNorm, HinfOptions, Stability};
pub use peak::{horner_jw, refine_peak, refine_peak_tol, tf_peak, zpk_peak};
