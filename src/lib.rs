//! # attune
//!
//! Structured H∞ tuning of the geometric attitude controllers of multirotor drones, after
//! D. Invernizzi, M. Giurato, P. Gattazzo and M. Lovera, *Robust tuning of geometric attitude
//! controllers for multirotor UAVs*, J. Guidance, Control, and Dynamics 43(7), pp. 1332–1343, 2020,
//! doi:10.2514/1.G004457
//! ("the paper"; equation numbers below are the paper's).
//!
//! The crate computes; it reads no files and prints nothing. The `tune` binary owns I/O.
//!
//! The modules, each using only those above it (no cycles):
//!
//! * [`linalg`]: Hessenberg/QR kernels with iteration caps,
//! * [`lti`]: state space, transfer functions, zpk, interconnections, Padé, frequency response,
//!   discrete-to-continuous conversion,
//! * [`norm`]: the H∞ norm (Hamiltonian method of Boyd–Balakrishnan/Bruinsma–Steinbuch),
//! * [`arch`], [`weights`], [`axis`]: the two control laws with the autopilots' loop elements,
//!   the requirement weights, the body axes,
//! * [`loops`]: the axis plant, the closed loops around it, and the loop as an autopilot samples
//!   it ([`loops::sampled`]),
//! * [`metrics`], [`response`]: bandwidths, margins, time and frequency responses,
//! * [`tuning`]: the structured H∞ synthesis (the problem, the SQP optimiser, robust families
//!   and their worst case over the ranges),
//! * [`ident`]: identification of an axis model from flight data,
//! * [`autopilot`]: PX4 and ArduPilot profiles (their loops, defaults, ranges and parameter
//!   files),
//! * [`sim`]: simulation on SO(3),
//! * [`spec`]: the TOML documents (models, requirements, gains), converted into domain types
//!   (`tuning` still takes `spec::Uncertainty` from it),
//! * [`sweep`], [`plot`], [`export`]: batch runs, figures, and a design as an autopilot's
//!   parameters checked as it will fly.
//!
//! ```
//! use attune::lti::TransferFunction;
//! use attune::norm::{hinf_norm, HinfOptions};
//! // ‖1/(s² + 0.2 s + 1)‖∞ = 1/(2ζ√(1−ζ²)) with ζ = 0.1
//! let g = TransferFunction::new(vec![1.0], vec![1.0, 0.2, 1.0]).unwrap().to_ss();
//! let r = hinf_norm(&g, &HinfOptions::default()).unwrap();
//! assert!((r.value - 5.025189076).abs() < 1e-8);
//! ```

pub mod arch;
pub mod autopilot;
pub mod axis;
pub mod error;
pub mod export;
pub mod ident;
pub mod linalg;
pub mod loops;
pub mod lti;
pub mod metrics;
pub mod norm;
pub mod plot;
pub mod response;
pub mod review;
pub mod sim;
pub mod spec;
pub mod sweep;
pub mod tuning;
pub mod weights;

pub use error::{Error, Result, SpecError};

/// `x` with `sig` significant digits: fixed notation for magnitudes in [1e-3, 1e7), scientific
/// otherwise (used in labels).
pub fn fmt_num(x: f64, sig: usize) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "nan".into()
        } else if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    if x == 0.0 {
        return "0".into();
    }
    let mag = x.abs().log10().floor() as i32;
    if (-3..7).contains(&mag) {
        let decimals = (sig as i32 - 1 - mag).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{:.*e}", sig.saturating_sub(1), x)
    }
}

/// [`fmt_num`] without trailing zeros (`0.8`, `3.472`, `10.41`): for labels of sampled values.
pub fn fmt_short(x: f64, sig: usize) -> String {
    let s = fmt_num(x, sig);
    if s.contains('.') && !s.contains('e') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}
