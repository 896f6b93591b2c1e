//! Linear time-invariant models and their algebra.
//!
//! * [`StateSpace`]: MIMO `(A, B, C, D)` with input and output delays,
//! * [`TransferFunction`]: SISO `num/den · e^{−sτ}` (descending powers of `s`),
//! * [`Zpk`]: SISO zeros, poles and gain,
//! * conversions ([`TransferFunction::to_ss`], [`TransferFunction::from_ss`]), interconnections
//!   ([`series`], [`parallel`], [`feedback`]), Padé approximation ([`pade_tf`], [`pade_ss`],
//!   [`StateSpace::pade`]), frequency responses ([`FreqResponse`]) and transmission zeros,
//! * [`Frd`]: measured frequency-response data.

pub mod connect;
pub mod discrete;
pub mod frd;
pub mod freq;
pub mod pade;
pub mod poly;
pub mod sim;
pub mod ss;
pub mod tf;
pub mod zeros;
pub mod zpk;

pub use connect::{append, feedback, parallel, scale, series};
pub use frd::Frd;
pub use freq::{log_grid, sigma_max, FreqResponse};
pub use pade::{pade_ss, pade_tf};
pub use ss::StateSpace;
pub use tf::TransferFunction;
pub use zeros::transmission_zeros;
pub use zpk::Zpk;
