//! Structured H∞ synthesis of the attitude gains (paper §VII).

pub mod axes;
pub mod closed_loop;
pub mod loops;
pub mod nyquist;
pub mod optimizer;
pub mod param;
pub mod plant;
pub mod problem;
pub mod qp;
pub mod robust;
pub mod tune;

pub use closed_loop::closed_loop;
pub use loops::{loop_point, loop_point_with_gradient, LoopGradient, LoopPoint};
pub use optimizer::{SqpOptions, Termination};
pub use param::Param;
pub use plant::{AngleResponse, AxisPlant, DelayModel};
pub use problem::{Channel, ChannelNorm, Norms, Peak, Problem, DEFAULT_PADE};
pub use tune::{
    analyze, heuristic_gains, multistart, nominal_gains, requested_bandwidth, tune, Analysis, MultiStart, StartSummary,
    TuneOptions, TuneResult,
};
