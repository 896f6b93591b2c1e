//! Nonlinear validation of tuned gains: the attitude motion on SO(3) under the geometric laws
//! (paper §V–VI), driven by the identified single-axis rate dynamics.
//!
//! * Kinematics `Ṙ = R ω̂` (eq 2), integrated by a fourth-order Runge–Kutta–Munthe-Kaas method
//!   in exponential coordinates (`R(t) = R_k exp(ξ̂)`, `ξ̇ = dexp⁻¹_{−ξ} ω`), then re-orthonormalised:
//!   `R` stays in SO(3) to about 1e-15.
//! * Rate dynamics per axis from the model `G_i(s)` (torque command → body rate) with the delay
//!   simulated exactly as a transport delay ([`plant`]); optional gyroscopic coupling
//!   `−ω × Jω` through a diagonal inertia, and saturation of the normalised torque.
//! * The laws as the paper writes them ([`law`]), sampled at the simulation step.
//! * The reference passes through the geometric second-order filter of eqs 50–51,
//!   `Ṙ_d^f = R_d^f ω̂_d^f`, `ω̇_d^f = −ω_n² e_R(R_dᵀ R_d^f) − 2ξω_n ω_d^f` (with `K_R = I` in
//!   `e_R`, so that it linearises to `F_θ(s)` of eq 49).

pub mod law;
pub mod plant;
pub mod scenario;
pub mod so3;

pub use law::{Controller, LawGains, Measurement, SimAutopilot};
pub use scenario::Scenario;

use crate::error::{Error, Result};
use crate::lti::TransferFunction;
use nalgebra::{Matrix3, Vector3};
use plant::AxisDynamics;
use so3::{e_r, euler_zyx, exp, log, orthonormality_error, reorthonormalise};

/// One axis's rate dynamics.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisModel {
    /// `G(s)`: normalised torque command → body rate (rad/s), delay excluded.
    pub rate: TransferFunction,
    /// Input delay (s), simulated exactly.
    pub delay: f64,
}

/// Options of [`simulate`].
#[derive(Clone, Debug, PartialEq)]
pub struct SimOptions {
    /// Step (s); the controller runs at this rate too. Default 1 ms (1 kHz).
    pub dt: f64,
    /// Length (s).
    pub duration: f64,
    /// Natural frequency of the reference filter (rad/s).
    pub filter_wn: f64,
    /// Damping of the reference filter.
    pub filter_xi: f64,
    /// Torque saturation `±sat` (normalised units); `None` for none.
    pub saturation: Option<f64>,
    /// Diagonal inertia for the gyroscopic term `−ω × Jω`, in the model's torque units per
    /// rad/s²; `None` leaves the axes decoupled.
    pub inertia: Option<[f64; 3]>,
    /// An autopilot's loop (cascade only); `None` is the paper's law.
    pub autopilot: Option<law::SimAutopilot>,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            dt: 1e-3,
            duration: 3.0,
            filter_wn: 20.0,
            filter_xi: 1.0,
            saturation: Some(1.0),
            inertia: None,
            autopilot: None,
        }
    }
}

/// One recorded sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Raw reference, ZYX Euler angles (rad).
    pub reference: [f64; 3],
    /// Filtered reference, ZYX Euler angles (rad).
    pub filtered: [f64; 3],
    /// Attitude, ZYX Euler angles (rad).
    pub attitude: [f64; 3],
    /// Body rates (rad/s).
    pub rate: [f64; 3],
    /// Torque commands (normalised).
    pub torque: [f64; 3],
    /// Any axis saturated.
    pub saturated: bool,
    /// Geodesic distance between the raw reference and the attitude (rad).
    pub error: f64,
    /// Geodesic distance between the filtered reference and the attitude (rad): the tracking
    /// error on SO(3), free of the Euler angles' flips near 90° of pitch.
    pub tracking: f64,
}

/// Step-like figures of one axis.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct AxisSummary {
    /// The axis was commanded.
    pub commanded: bool,
    /// 10–90 % rise time of the first commanded edge (s).
    pub rise_time_s: Option<f64>,
    /// Overshoot of the first commanded edge (% of the command).
    pub overshoot_pct: Option<f64>,
    /// Time after the command until the angle stays within 2 % of it (s).
    pub settling_time_s: Option<f64>,
    /// RMS of the angle minus the filtered reference (deg).
    pub rms_error_deg: f64,
    /// Sweeps: largest |angle| over the largest |filtered reference| in the last quarter of the
    /// sweep (above 1: the response grows above the reference).
    pub end_amplitude_ratio: Option<f64>,
}

/// The outcome of [`simulate`].
#[derive(Clone, Debug, PartialEq)]
pub struct SimResult {
    /// Every step.
    pub samples: Vec<Sample>,
    /// Per axis (roll, pitch, yaw).
    pub axes: [AxisSummary; 3],
    /// Largest `‖RᵀR − I‖_F` seen.
    pub max_orthonormality_error: f64,
    /// Largest `|det R − 1|` seen.
    pub max_det_error: f64,
    /// Geodesic distance from the final reference at the end (deg).
    pub final_error_deg: f64,
    /// RMS over the run of the geodesic distance between the filtered reference and the
    /// attitude (deg): the tracking error beside the per-axis Euler-angle figures, which flip
    /// through 90° of pitch.
    pub tracking_rms_deg: f64,
    /// Time after the command until the geodesic error stays below 2 % of the commanded
    /// rotation (s), for steps and rotations.
    pub settling_time_s: Option<f64>,
    /// Fraction of steps with a saturated torque.
    pub saturated_fraction: f64,
    /// Fraction of steps whose rate setpoint the autopilot's rate limit clipped (0 without an
    /// autopilot loop).
    pub rate_limited_fraction: f64,
    /// When the state became non-finite or the body rate exceeded [`DIVERGED_RATE`], the time
    /// (s): the simulation stops there and the design does not fly.
    pub diverged_at_s: Option<f64>,
}

/// A body rate above this (rad/s, about 570 rev/s) is divergence, not a manoeuvre.
pub const DIVERGED_RATE: f64 = 1e4;

/// The most steps one simulation takes: every step is kept (about 150 bytes), so this bounds
/// memory near 750 MB.
pub const MAX_STEPS: usize = 5_000_000;

/// `dexp⁻¹_{−ξ}(ω) ≈ ω + ½ ξ×ω + (1/12) ξ×(ξ×ω)` (exact to the order RK4 needs).
fn dexpinv(xi: &Vector3<f64>, w: &Vector3<f64>) -> Vector3<f64> {
    let c = xi.cross(w);
    w + c * 0.5 + xi.cross(&c) / 12.0
}

/// One RKMK4 step of `Ṙ = R ω̂(t)` for a given `ω(t)` over `[0, h]`.
fn kinematics_step(r: &Matrix3<f64>, h: f64, w: impl Fn(f64) -> Vector3<f64>) -> Matrix3<f64> {
    let k1 = dexpinv(&Vector3::zeros(), &w(0.0));
    let x2 = k1 * (h / 2.0);
    let k2 = dexpinv(&x2, &w(h / 2.0));
    let x3 = k2 * (h / 2.0);
    let k3 = dexpinv(&x3, &w(h / 2.0));
    let x4 = k3 * h;
    let k4 = dexpinv(&x4, &w(h));
    let xi = (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    reorthonormalise(&(r * exp(&xi)))
}

/// The geometric reference filter (eqs 50–51).
#[derive(Clone, Debug)]
pub struct ReferenceFilter {
    /// `R_d^f`.
    pub r: Matrix3<f64>,
    /// `ω_d^f`.
    pub w: Vector3<f64>,
    wn: f64,
    xi: f64,
}

impl ReferenceFilter {
    /// At rest at the identity.
    pub fn new(wn: f64, xi: f64) -> ReferenceFilter {
        ReferenceFilter { r: Matrix3::identity(), w: Vector3::zeros(), wn, xi }
    }

    fn accel(&self, r: &Matrix3<f64>, w: &Vector3<f64>, rd: &Matrix3<f64>) -> Vector3<f64> {
        -e_r(&[1.0, 1.0, 1.0], &(rd.transpose() * r)) * (self.wn * self.wn) - w * (2.0 * self.xi * self.wn)
    }

    /// Advances by `h` with the raw reference `rd(t)` (RKMK4).
    pub fn step(&mut self, h: f64, rd: impl Fn(f64) -> Matrix3<f64>) {
        let (r, w) = (self.r, self.w);
        let (rd0, rd1, rd2) = (rd(0.0), rd(h / 2.0), rd(h));
        let d1 = dexpinv(&Vector3::zeros(), &w);
        let a1 = self.accel(&r, &w, &rd0);
        let x2 = d1 * (h / 2.0);
        let w2 = w + a1 * (h / 2.0);
        let r2 = r * exp(&x2);
        let d2 = dexpinv(&x2, &w2);
        let a2 = self.accel(&r2, &w2, &rd1);
        let x3 = d2 * (h / 2.0);
        let w3 = w + a2 * (h / 2.0);
        let r3 = r * exp(&x3);
        let d3 = dexpinv(&x3, &w3);
        let a3 = self.accel(&r3, &w3, &rd1);
        let x4 = d3 * h;
        let w4 = w + a3 * h;
        let r4 = r * exp(&x4);
        let d4 = dexpinv(&x4, &w4);
        let a4 = self.accel(&r4, &w4, &rd2);
        let xi = (d1 + d2 * 2.0 + d3 * 2.0 + d4) * (h / 6.0);
        self.r = reorthonormalise(&(r * exp(&xi)));
        self.w = w + (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
    }
}

/// Runs a scenario.
pub fn simulate(axes: &[AxisModel; 3], gains: LawGains, scenario: &Scenario, opts: &SimOptions) -> Result<SimResult> {
    let h = opts.dt;
    if !(1e-6..=0.02).contains(&h) {
        return Err(Error::InvalidArgument(format!("simulation step {h} s must be in [1e-6, 0.02]")));
    }
    if !(opts.duration > 0.0 && opts.duration <= 3600.0) {
        return Err(Error::InvalidArgument(format!("duration {} s must be in (0, 3600]", opts.duration)));
    }
    if opts.duration / h > MAX_STEPS as f64 {
        return Err(Error::InvalidArgument(format!(
            "{} s at {h} s is {:.0} steps, more than {MAX_STEPS}: use a larger step or a shorter duration",
            opts.duration,
            opts.duration / h
        )));
    }
    if !(opts.filter_wn > 0.0 && opts.filter_wn.is_finite() && opts.filter_xi > 0.0 && opts.filter_xi.is_finite()) {
        return Err(Error::InvalidArgument("reference filter needs finite ω_n > 0 and ξ > 0".into()));
    }
    if opts.filter_wn * h > 0.5 {
        return Err(Error::InvalidArgument(format!(
            "reference filter ω_n = {} rad/s is too fast for a {h} s step (ω_n·dt must be <= 0.5)",
            opts.filter_wn
        )));
    }
    if opts.saturation.is_some_and(|v| !(v > 0.0 && v.is_finite())) {
        return Err(Error::InvalidArgument("the torque saturation must be finite and > 0".into()));
    }
    match gains {
        LawGains::Cascade { k_r, .. } | LawGains::Pi { k_r, .. } => {
            if k_r.iter().any(|&k| !(k > 0.0)) {
                return Err(Error::InvalidArgument(format!("K_R = {k_r:?} must be positive definite")));
            }
        }
    }
    let mut plants: Vec<AxisDynamics> =
        axes.iter().map(|a| AxisDynamics::new(&a.rate, a.delay, h)).collect::<Result<_>>()?;
    let inertia = opts.inertia.map(|j| Matrix3::from_diagonal(&Vector3::new(j[0], j[1], j[2])));
    let inv_inertia = opts.inertia.map(|j| Vector3::new(1.0 / j[0], 1.0 / j[1], 1.0 / j[2]));
    let gyro = |w: &Vector3<f64>| -> Vector3<f64> {
        match (&inertia, &inv_inertia) {
            (Some(j), Some(ji)) => (-w.cross(&(j * w))).component_mul(ji),
            _ => Vector3::zeros(),
        }
    };
    let mut ctrl = Controller::new(gains, h, opts.saturation);
    if let Some(ap) = &opts.autopilot {
        if !matches!(gains, LawGains::Cascade { .. }) {
            return Err(Error::InvalidArgument("an autopilot loop runs the cascade law".into()));
        }
        for e in &ap.elements {
            e.validate()?;
        }
        if ap.deriv_filter.iter().any(|&n| !(n.is_finite() && n > 0.0)) {
            return Err(Error::InvalidArgument("the autopilot's D filter must be finite and > 0".into()));
        }
        ctrl = ctrl.with_autopilot(ap.clone());
    }
    let mut filt = ReferenceFilter::new(opts.filter_wn, opts.filter_xi);
    let mut r = Matrix3::<f64>::identity();
    let mut wg = Vector3::<f64>::zeros();
    let steps = (opts.duration / h).round() as usize + 1;
    let mut samples = Vec::with_capacity(steps);
    let (mut max_orth, mut max_det) = (0.0f64, 0.0f64);
    let mut saturated_steps = 0usize;
    let mut limited_steps = 0usize;
    let mut diverged_at = None;
    for k in 0..steps {
        let t = k as f64 * h;
        let w_lin = Vector3::new(plants[0].rate(), plants[1].rate(), plants[2].rate());
        let w = w_lin + wg;
        let w_dot = Vector3::new(plants[0].rate_derivative(), plants[1].rate_derivative(), plants[2].rate_derivative())
            + gyro(&w);
        let (tau, sat) = ctrl.torque(&Measurement { r: &r, w: &w, w_dot: &w_dot, r_d: &filt.r, w_d: &filt.w });
        if sat {
            saturated_steps += 1;
        }
        if ctrl.rate_limited() {
            limited_steps += 1;
        }
        let rd = scenario.attitude_in_step(t, h, 0.0);
        samples.push(Sample {
            t,
            reference: euler_zyx(&rd),
            filtered: euler_zyx(&filt.r),
            attitude: euler_zyx(&r),
            rate: [w[0], w[1], w[2]],
            torque: [tau[0], tau[1], tau[2]],
            saturated: sat,
            error: log(&(rd.transpose() * r)).norm(),
            tracking: log(&(filt.r.transpose() * r)).norm(),
        });
        max_orth = max_orth.max(orthonormality_error(&r));
        max_det = max_det.max((r.determinant() - 1.0).abs());
        let finite = r.iter().chain(w.iter()).chain(tau.iter()).all(|x| x.is_finite());
        if !finite || w.norm() > DIVERGED_RATE {
            diverged_at = Some(t);
            break;
        }
        if k + 1 == steps {
            break;
        }
        for i in 0..3 {
            plants[i].step(tau[i]);
        }
        let w_lin_next = Vector3::new(plants[0].rate(), plants[1].rate(), plants[2].rate());
        // Heun for the gyroscopic part of the rate.
        let f0 = gyro(&w);
        let wg_pred = wg + f0 * h;
        let f1 = gyro(&(w_lin_next + wg_pred));
        wg += (f0 + f1) * (h / 2.0);
        let w_next = w_lin_next + wg;
        r = kinematics_step(&r, h, |s| w + (w_next - w) * (s / h));
        filt.step(h, |s| scenario.attitude_in_step(t, h, s));
    }
    let axes_summary = summarise(scenario, &samples);
    let last = samples.last().expect("at least one sample");
    let (commanded_angle, t0) = match scenario {
        Scenario::Rotation { angle, t0, .. } => (Some(angle.abs()), *t0),
        Scenario::Step { amplitude, t0, axes } => (Some(amplitude.abs() * (axes.len() as f64).sqrt()), *t0),
        _ => (None, 0.0),
    };
    // Settled only if the run ends inside the band (a run that ends outside it — a tumbling
    // design, a 180° command the law cannot start — has not settled), and never after divergence.
    let settling = commanded_angle.filter(|_| diverged_at.is_none()).and_then(|a| {
        let band = 0.02 * a;
        match samples.iter().rposition(|s| s.t >= t0 && !(s.error <= band)) {
            Some(k) if k + 1 == samples.len() => None,
            Some(k) => Some(samples[k].t - t0 + h),
            None => Some(0.0),
        }
    });
    Ok(SimResult {
        axes: axes_summary,
        max_orthonormality_error: max_orth,
        max_det_error: max_det,
        final_error_deg: last.error.to_degrees(),
        tracking_rms_deg: (samples.iter().map(|s| s.tracking * s.tracking).sum::<f64>() / samples.len() as f64)
            .sqrt()
            .to_degrees(),
        settling_time_s: settling,
        saturated_fraction: saturated_steps as f64 / samples.len() as f64,
        rate_limited_fraction: limited_steps as f64 / samples.len() as f64,
        diverged_at_s: diverged_at,
        samples,
    })
}

fn summarise(scenario: &Scenario, s: &[Sample]) -> [AxisSummary; 3] {
    let mut out = [AxisSummary {
        commanded: false,
        rise_time_s: None,
        overshoot_pct: None,
        settling_time_s: None,
        rms_error_deg: 0.0,
        end_amplitude_ratio: None,
    }; 3];
    for i in 0..3 {
        let rms = (s.iter().map(|x| (x.attitude[i] - x.filtered[i]).powi(2)).sum::<f64>() / s.len() as f64).sqrt();
        out[i].rms_error_deg = rms.to_degrees();
    }
    let (axes, amp, t0, window): (Vec<usize>, f64, f64, Option<f64>) = match scenario {
        Scenario::Step { axes, amplitude, t0 } => (axes.clone(), *amplitude, *t0, None),
        Scenario::Doublet { axes, amplitude, half_period, t0 } => (axes.clone(), *amplitude, *t0, Some(*half_period)),
        Scenario::Sweep { axes, length, t0, .. } => {
            for &i in axes {
                out[i].commanded = true;
                let from = t0 + 0.75 * length;
                let to = t0 + length;
                let tail: Vec<&Sample> = s.iter().filter(|x| x.t >= from && x.t <= to).collect();
                let y = tail.iter().map(|x| x.attitude[i].abs()).fold(0.0, f64::max);
                let r = tail.iter().map(|x| x.filtered[i].abs()).fold(0.0, f64::max);
                if r > 0.0 {
                    out[i].end_amplitude_ratio = Some(y / r);
                }
            }
            return out;
        }
        Scenario::Rotation { .. } => return out,
    };
    for &i in &axes {
        let o = &mut out[i];
        o.commanded = true;
        let end = window.map_or(f64::INFINITY, |w| t0 + w);
        let seg: Vec<&Sample> = s.iter().filter(|x| x.t >= t0 && x.t < end).collect();
        if seg.is_empty() || amp == 0.0 {
            continue;
        }
        let sgn = amp.signum();
        let y = |x: &Sample| x.attitude[i] * sgn;
        let a = amp.abs();
        let t10 = seg.iter().find(|x| y(x) >= 0.1 * a).map(|x| x.t);
        let t90 = seg.iter().find(|x| y(x) >= 0.9 * a).map(|x| x.t);
        if let (Some(a10), Some(a90)) = (t10, t90) {
            o.rise_time_s = Some(a90 - a10);
        }
        let peak = seg.iter().map(|x| y(x)).fold(f64::NEG_INFINITY, f64::max);
        o.overshoot_pct = Some(((peak - a) / a * 100.0).max(0.0));
        if window.is_none() {
            // Not settled when the run ends outside the band.
            o.settling_time_s = match seg.iter().rposition(|x| !((y(x) - a).abs() <= 0.02 * a)) {
                Some(k) if k + 1 == seg.len() => None,
                Some(k) => Some(seg[k].t - t0),
                None => Some(0.0),
            };
        }
    }
    out
}
