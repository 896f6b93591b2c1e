//! Structured H∞ synthesis of the attitude gains (paper §VII).

pub mod analysis;
pub mod axes;
pub mod family;
pub mod optimizer;
pub mod param;
pub mod problem;
pub mod robust;
pub mod setup;
pub mod start;
pub mod tune;
pub mod verdict;
pub mod worst_case;

pub use analysis::{analyze, Analysis};
pub use optimizer::{SqpOptions, Termination};
pub use param::Param;
pub use problem::{Channel, ChannelNorm, Norms, Peak, Problem, SampledCheck, DEFAULT_PADE};
pub use setup::{AutopilotLoop, Loop, Setup};
pub use start::{heuristic_gains, nominal_gains, requested_bandwidth};
pub use tune::{multistart, tune, MultiStart, StartSummary, TuneOptions, TuneResult};
pub use verdict::{Cause, Outcome, Verdict, FEAS_TOL};
