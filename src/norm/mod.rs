//! System norms.

pub mod hinf;
mod peak;

pub use hinf::{hinf_norm, HinfNorm, HinfOptions, Stability};
pub use peak::{refine_peak, refine_peak_tol, zpk_peak};
