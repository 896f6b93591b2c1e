//! Structured H∞ synthesis of the attitude gains (paper §VII).

pub mod axes;
pub mod optimizer;
pub mod param;
pub mod problem;
pub mod qp;
pub mod robust;
pub mod tune;
pub mod worst_case;

// The plant and loop layer lives in `crate::loops`; its names stay reachable from here.
pub use crate::loops::{closed_loop, nyquist, plant, point as loops};
pub use crate::loops::{loop_point, loop_point_with_gradient, LoopGradient, LoopPoint};
pub use crate::loops::{AngleResponse, AxisPlant, DelayModel};
pub use optimizer::{SqpOptions, Termination};
pub use param::Param;
pub use problem::{Channel, ChannelNorm, Norms, Peak, Problem, SampledCheck, DEFAULT_PADE};
pub use tune::{
    analyze, heuristic_gains, multistart, nominal_gains, requested_bandwidth, tune, Analysis, MultiStart, Outcome,
    StartSummary, TuneOptions, TuneResult,
};
