//! Autopilot parameter files from tuned gains.

pub mod px4;
