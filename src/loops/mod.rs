//! The single-axis plant and the closed loops around it: the layer below tuning, metrics and
//! responses, which all use it and which it uses none of.
//!
//! * [`plant`]: the axis plant `G(s)` (or measured `G(jω)`), its angle channel `G(s)/s` and delay
//!   models;
//! * [`point`]: `S`, `R`, `T` and the loop gain at one frequency, with gain derivatives;
//! * [`mod@closed_loop`]: the closed loop as a state-space model;
//! * [`nyquist`]: stability from frequency-response data.

pub mod closed_loop;
pub mod nyquist;
pub mod plant;
pub mod point;
pub mod sampled;

pub use closed_loop::closed_loop;
pub use plant::{AngleResponse, AxisPlant, DelayModel};
pub use point::{loop_point, loop_point_with_gradient, LoopGradient, LoopPoint};
