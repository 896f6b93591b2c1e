//! Attitude references: steps, doublets, frequency sweeps and large rest-to-rest rotations.

use super::so3::{exp, from_euler_zyx};
use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};

/// A reference attitude `R_d(t)` (before the reference filter).
#[derive(Clone, Debug, PartialEq)]
pub enum Scenario {
    /// A step of `amplitude` (rad) about the body axes in `axes` (0 roll, 1 pitch, 2 yaw,
    /// as ZYX Euler angles) at `t0`.
    Step {
        /// Axes commanded together.
        axes: Vec<usize>,
        /// Amplitude (rad).
        amplitude: f64,
        /// Start time (s).
        t0: f64,
    },
    /// `+A` for `T`, then `−A` for `T`, then 0 (the paper's doublets: `T = 0.5 s`).
    Doublet {
        /// Axes commanded together (the paper's 45° flight test: roll and pitch).
        axes: Vec<usize>,
        /// Amplitude (rad).
        amplitude: f64,
        /// Half-period `T` (s).
        half_period: f64,
        /// Start time (s).
        t0: f64,
    },
    /// `A sin φ(t)` with the frequency rising exponentially from `w1` to `w2` rad/s over
    /// `length` seconds (the paper: 1.4–14 rad/s at 10°).
    Sweep {
        /// Axes commanded together.
        axes: Vec<usize>,
        /// Amplitude (rad).
        amplitude: f64,
        /// Start frequency (rad/s).
        w1: f64,
        /// End frequency (rad/s).
        w2: f64,
        /// Sweep length (s).
        length: f64,
        /// Start time (s).
        t0: f64,
    },
    /// A rest-to-rest rotation by `angle` (rad) about the unit vector `axis` at `t0`.
    Rotation {
        /// Rotation axis (normalised).
        axis: [f64; 3],
        /// Angle (rad).
        angle: f64,
        /// Start time (s).
        t0: f64,
    },
}

impl Scenario {
    /// The raw reference attitude at `t`.
    pub fn attitude(&self, t: f64) -> Matrix3<f64> {
        match self {
            Scenario::Step { axes, amplitude, t0 } => {
                let a = if t >= *t0 { *amplitude } else { 0.0 };
                euler_on(axes, a)
            }
            Scenario::Doublet { axes, amplitude, half_period, t0 } => {
                let s = t - t0;
                let a = if s < 0.0 || s >= 2.0 * half_period {
                    0.0
                } else if s < *half_period {
                    *amplitude
                } else {
                    -amplitude
                };
                euler_on(axes, a)
            }
            Scenario::Sweep { axes, amplitude, w1, w2, length, t0 } => {
                let s = t - t0;
                let k = (w2 / w1).ln() / length;
                let a = if s < 0.0 || s > sweep_end(*w1, k, *length) {
                    0.0
                } else {
                    amplitude * (w1 / k * ((k * s).exp() - 1.0)).sin()
                };
                euler_on(axes, a)
            }
            Scenario::Rotation { axis, angle, t0 } => {
                if t >= *t0 {
                    exp(&(Vector3::new(axis[0], axis[1], axis[2]) * *angle))
                } else {
                    Matrix3::identity()
                }
            }
        }
    }

    /// Whether the reference jumps (steps, doublets, rotations): the simulation then holds it
    /// over each step, so that an edge enters the reference filter at the step it falls on
    /// (a Runge–Kutta stage at the step's end once let it in a sixth of a step early, on the
    /// edges that rounding put just inside the step).
    pub fn is_piecewise_constant(&self) -> bool {
        !matches!(self, Scenario::Sweep { .. })
    }

    /// The raw reference over the step that starts at `t`, at `s` into it: held at the
    /// step's start for a piecewise-constant reference (an edge within a millionth of a step of
    /// the start counts as reached), followed for a sweep.
    pub fn attitude_in_step(&self, t: f64, h: f64, s: f64) -> Matrix3<f64> {
        if self.is_piecewise_constant() {
            self.attitude(t + 1e-6 * h)
        } else {
            self.attitude(t + s)
        }
    }

    /// The instantaneous sweep frequency at `t` (rad/s), for sweeps.
    pub fn sweep_frequency(&self, t: f64) -> Option<f64> {
        match self {
            Scenario::Sweep { w1, w2, length, t0, .. } => {
                let s = (t - t0).clamp(0.0, *length);
                Some(w1 * ((w2 / w1).ln() * s / length).exp())
            }
            _ => None,
        }
    }

    /// A sensible simulation length.
    pub fn default_duration(&self) -> f64 {
        match self {
            Scenario::Step { t0, .. } | Scenario::Rotation { t0, .. } => t0 + 3.0,
            Scenario::Doublet { half_period, t0, .. } => t0 + 2.0 * half_period + 2.0,
            Scenario::Sweep { length, t0, .. } => t0 + length + 0.5,
        }
    }
}

fn euler_on(axes: &[usize], a: f64) -> Matrix3<f64> {
    let mut e = [0.0; 3];
    for &i in axes {
        e[i] = a;
    }
    from_euler_zyx(e)
}

/// Scenario options as the command line gives them.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// `step`, `doublet`, `sweep` or `rotation`.
    pub kind: String,
    /// Amplitude (degrees): steps, doublets, sweeps.
    pub amplitude_deg: Option<f64>,
    /// Axes (0 roll, 1 pitch, 2 yaw).
    pub axes: Vec<usize>,
    /// Doublet half-period (s).
    pub half_period: Option<f64>,
    /// Sweep start frequency (rad/s).
    pub w1: Option<f64>,
    /// Sweep end frequency (rad/s).
    pub w2: Option<f64>,
    /// Sweep length (s).
    pub length: Option<f64>,
    /// Rotation axis.
    pub axis: Option<[f64; 3]>,
    /// Rotation angle (degrees).
    pub angle_deg: Option<f64>,
    /// Start time (s).
    pub start: Option<f64>,
}

fn positive(name: &str, v: f64) -> Result<f64> {
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(Error::InvalidArgument(format!("{name} = {v} must be > 0")))
    }
}

/// Builds a scenario with the paper's defaults (doublet `T = 0.5 s`, `A = 10°`; sweep
/// 1.4–14 rad/s at 10° over 20 s; steps of 10°; rotations of 150° about pitch).
pub fn build(o: &Options) -> Result<Scenario> {
    let t0 = o.start.unwrap_or(0.1);
    if !(t0 >= 0.0 && t0.is_finite()) {
        return Err(Error::InvalidArgument(format!("start = {t0} s must be >= 0")));
    }
    let amp = o.amplitude_deg.unwrap_or(10.0).to_radians();
    let axes = if o.axes.is_empty() { vec![1] } else { o.axes.clone() };
    Ok(match o.kind.as_str() {
        "step" => Scenario::Step { axes, amplitude: amp, t0 },
        "doublet" => Scenario::Doublet {
            axes,
            amplitude: amp,
            half_period: positive("half_period", o.half_period.unwrap_or(0.5))?,
            t0,
        },
        "sweep" => {
            let w1 = positive("w1", o.w1.unwrap_or(1.4))?;
            let w2 = positive("w2", o.w2.unwrap_or(14.0))?;
            if w2 <= w1 {
                return Err(Error::InvalidArgument(format!("sweep needs w2 > w1 (got {w1}, {w2})")));
            }
            Scenario::Sweep { axes, amplitude: amp, w1, w2, length: positive("length", o.length.unwrap_or(20.0))?, t0 }
        }
        "rotation" => {
            let a = o.axis.unwrap_or([0.0, 1.0, 0.0]);
            let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            if !(n > 0.0 && n.is_finite()) {
                return Err(Error::InvalidArgument("rotation axis must be a nonzero vector".into()));
            }
            let angle = o.angle_deg.unwrap_or(150.0);
            if !(angle.abs() <= 180.0) {
                return Err(Error::InvalidArgument(format!("rotation angle {angle}° must be within ±180°")));
            }
            Scenario::Rotation { axis: [a[0] / n, a[1] / n, a[2] / n], angle: angle.to_radians(), t0 }
        }
        other => {
            return Err(Error::InvalidArgument(format!(
                "unknown scenario `{other}` (step, doublet, sweep or rotation)"
            )))
        }
    })
}

/// The end of a sweep of `length` (s) from `w1` (rad/s) at log rate `k`: its last zero
/// crossing, so that it ends at zero instead of on a step (the default sweep once ended on a
/// 4.9° jump back to 0).
fn sweep_end(w1: f64, k: f64, length: f64) -> f64 {
    let phase = w1 / k * ((k * length).exp() - 1.0);
    let n = (phase / std::f64::consts::PI).floor();
    if n < 1.0 {
        return length;
    }
    ((n * std::f64::consts::PI * k / w1) + 1.0).ln() / k
}
