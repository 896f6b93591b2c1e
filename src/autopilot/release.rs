//! Which autopilot and which release: `px4`, `px4@1.15`, `ardupilot@4.5`, parsed and checked
//! against the releases whose defaults the profiles hold.

use super::{ardupilot, px4};
use crate::error::{Error, Result};

/// Which autopilot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Autopilot {
    /// PX4 (`mc_att_control`, `mc_rate_control`).
    Px4,
    /// ArduPilot Copter (`AC_AttitudeControl`, `AC_PID`).
    ArduPilot,
}

/// An airframe whose mixers are known well enough to convert one autopilot's normalised torque
/// into another's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Frame {
    /// A quadrotor in X: PX4's allocation drives each motor by ±0.707 of a roll or pitch command
    /// of 1, ArduPilot's by ±0.5.
    QuadX,
}

impl Frame {
    /// `quad-x`.
    pub fn name(self) -> &'static str {
        match self {
            Frame::QuadX => "quad-x",
        }
    }

    /// The factor that turns a model of `axis` normalised as `from`'s into one normalised as
    /// `to`'s (the same torque is a larger command where the mixer drives the motors less), or
    /// `None` where the frame does not fix it (yaw: the mixers' yaw scalings are not compared).
    pub fn conversion(self, from: Autopilot, to: Autopilot, axis: crate::axis::Axis) -> Option<f64> {
        if axis == crate::axis::Axis::Yaw {
            return None;
        }
        let per_motor = |a: Autopilot| match (self, a) {
            (Frame::QuadX, Autopilot::Px4) => std::f64::consts::FRAC_1_SQRT_2,
            (Frame::QuadX, Autopilot::ArduPilot) => 0.5,
        };
        Some(per_motor(to) / per_motor(from))
    }
}

impl Autopilot {
    /// `px4` or `ardupilot`.
    pub fn name(self) -> &'static str {
        match self {
            Autopilot::Px4 => "px4",
            Autopilot::ArduPilot => "ardupilot",
        }
    }
    /// The releases whose defaults the profile knows, oldest first.
    pub fn versions(self) -> &'static [&'static str] {
        match self {
            Autopilot::Px4 => px4::VERSIONS,
            Autopilot::ArduPilot => ardupilot::VERSIONS,
        }
    }
    /// The release assumed when none is named.
    pub fn default_version(self) -> &'static str {
        match self {
            Autopilot::Px4 => px4::DEFAULT_VERSION,
            Autopilot::ArduPilot => ardupilot::DEFAULT_VERSION,
        }
    }
    /// The display name (`PX4`, `ArduPilot`).
    pub fn display(self) -> &'static str {
        match self {
            Autopilot::Px4 => "PX4",
            Autopilot::ArduPilot => "ArduPilot",
        }
    }
}

/// `px4`, `px4@1.14`, `ardupilot@4.5`: an autopilot and the release whose defaults apply.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProfileSpec {
    /// The autopilot.
    pub autopilot: Autopilot,
    /// The release (one of [`Autopilot::versions`]).
    pub version: &'static str,
    /// True when the release was named (otherwise the default was assumed).
    pub version_given: bool,
}

impl ProfileSpec {
    /// Parses `NAME[@VERSION]`.
    pub fn parse(s: &str) -> Result<ProfileSpec> {
        let (name, ver) = match s.split_once('@') {
            Some((n, v)) => (n, Some(v)),
            None => (s, None),
        };
        let autopilot = match name.to_ascii_lowercase().as_str() {
            "px4" => Autopilot::Px4,
            "ardupilot" | "arducopter" => Autopilot::ArduPilot,
            other => {
                return Err(Error::InvalidArgument(format!("unknown autopilot `{other}` (use px4 or ardupilot)")));
            }
        };
        let known = autopilot.versions();
        let version = match ver {
            None => autopilot.default_version(),
            Some(v) => {
                let v = v.trim_start_matches('v');
                *known.iter().find(|k| **k == v).ok_or_else(|| {
                    // A patch release names its minor one: px4@1.15.2 is px4@1.15.
                    let minor: String = v.splitn(3, '.').take(2).collect::<Vec<_>>().join(".");
                    let hint = if minor != v && known.contains(&minor.as_str()) {
                        format!(" (releases are named by major.minor: write {}@{minor})", name.to_ascii_lowercase())
                    } else {
                        String::new()
                    };
                    Error::InvalidArgument(format!(
                        "{} release `{v}` is not known{hint}; known: {}",
                        autopilot.display(),
                        known.join(", ")
                    ))
                })?
            }
        };
        Ok(ProfileSpec { autopilot, version, version_given: ver.is_some() })
    }
}
