//! The synthesis problem of §VII.D: `min J_S = ‖W_S S‖∞` subject to `J_R = ‖W_R R‖∞ ≤ 1`
//! (eqs 54–58) and closed-loop stability, for one axis, one law and one requirement set.
//!
//! Norms are computed two ways:
//! * certified, on the closed loop with the Padé approximant of the delay, by the Hamiltonian
//!   method ([`hinf_norm`]); these are the values the optimiser accepts steps on;
//! * on a frequency grid with the same rational model, to find every local peak of
//!   `|W_S S(jω)|` and `|W_R R(jω)|` and its gradient with respect to the gains: at a peak
//!   `ω_i`, `∂|F|/∂g = Re(F̄ ∂F/∂g)/|F|` with `∂F/∂g` from [`loop_point_with_gradient`](crate::loops::loop_point_with_gradient); this is
//!   the subgradient of the H∞ norm formed from the (scalar) singular vectors at the peak.
//!   The certified peak is always among them, so a peak narrower than the grid is not missed.
//!
//! On a measured plant (frequency-response data) there is nothing to certify: the norms are
//! the maxima over the data's grid, the peaks are the grid's local maxima, and stability is
//! the Nyquist criterion on the data ([`crate::loops::nyquist`]).

use crate::loops::closed_loop::{closed_loop, input, output};
mod integrator;
mod peaks;

use crate::arch::ControlLaw;
use crate::error::{Error, Result};
use crate::linalg::C64;
use crate::loops::plant::{AngleResponse, AxisPlant, DelayModel};
use crate::loops::point::loop_point;
use crate::loops::sampled::Sampling;
use crate::lti::{log_grid, series, StateSpace};
use crate::norm::{hinf_norm, refine_peak_tol, HinfNorm, HinfOptions};
use crate::weights::Weight;

/// The two weighted channels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// `W_S S`.
    Sensitivity,
    /// `W_R R`.
    Control,
    /// `α_min (S − ½)`: `‖·‖∞ ≤ 1` is the requirement that the symmetric disk margin be at
    /// least `α_min` (present only when the requirement asks for one).
    Disk,
}

/// A local peak of a weighted channel and its gradient with respect to the four gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// Frequency (rad/s).
    pub omega: f64,
    /// `|W X(jω)|`.
    pub value: f64,
    /// `∂|W X(jω)|/∂g_i` at fixed `ω` (which equals the derivative of the peak value).
    pub grad: [f64; 4],
    /// The member of a family the peak belongs to (0 for a single problem).
    pub member: usize,
    /// The channel the peak is of.
    pub channel: Channel,
}

/// The norm of one weighted channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelNorm {
    /// `‖W X‖∞` (`+∞` if the loop is unstable).
    pub value: f64,
    /// Peak frequency (rad/s; `None`: ω → ∞ or unstable).
    pub peak_rad_s: Option<f64>,
}

impl ChannelNorm {
    fn of(h: &HinfNorm) -> ChannelNorm {
        ChannelNorm { value: h.value, peak_rad_s: h.peak_rad_s }
    }
    const UNSTABLE: ChannelNorm = ChannelNorm { value: f64::INFINITY, peak_rad_s: None };
}

/// The norms at one gain vector: certified (model), or maxima over the data (measured).
#[derive(Clone, Debug, PartialEq)]
pub struct Norms {
    /// `J_S = ‖W_S S‖∞`.
    pub js: ChannelNorm,
    /// `J_R = ‖W_R R‖∞`.
    pub jr: ChannelNorm,
    /// `J_D = α_min ‖S − ½‖∞` (value 0 without a disk-margin requirement).
    pub jd: ChannelNorm,
    /// The closed loop is stable (model: its poles; measured: the Nyquist criterion).
    pub stable: bool,
    /// Closed-loop poles of `W_S S` (model only; empty for measured data).
    pub poles: Vec<C64>,
    /// Not stable because a pole lies on the imaginary axis to within the numerical
    /// resolution of the eigenvalues (not certainly in the right half-plane): that pole.
    pub axis_pole: Option<C64>,
}

/// A single-axis synthesis problem.
#[derive(Clone, Debug)]
pub struct Problem {
    /// The plant.
    pub plant: AxisPlant,
    /// The law.
    pub law: ControlLaw,
    /// Sensitivity weight.
    pub ws: Weight,
    /// Control-sensitivity weight.
    pub wr: Weight,
    /// Padé order used for the delay.
    pub pade: usize,
    /// The disk margin the design must keep (`[margins] disk_alpha_min`), if any.
    pub disk_alpha_min: Option<f64>,
    /// How norms and stability are decided: chosen once, from the plant, in [`Problem::new`].
    evaluation: Evaluation,
    resp: AngleResponse,
    grid: Vec<f64>,
    /// Per grid point, the gain-independent factors of the loops.
    grid_pts: Vec<GridPoint>,
    hinf: HinfOptions,
    /// The loop as an autopilot samples it, checked by [`super::analysis::analyze`].
    pub sampled: Option<SampledCheck>,
}

/// An autopilot's sampled loop around a problem: the plant without the sampling delay the
/// problem's plant carries, and how the autopilot samples it ([`crate::loops::sampled`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SampledCheck {
    /// The model's plant (its own delay only).
    pub plant: AxisPlant,
    /// The autopilot's sampling.
    pub sampling: Sampling,
}

/// How a problem's norms and stability are decided. Every method that differs between a model
/// and measured data matches on this once.
#[derive(Clone, Debug)]
enum Evaluation {
    /// A rational loop: the angle channel realised with the Padé delay; norms certified by the
    /// Hamiltonian method, stability from the closed-loop poles, peaks refined between grid
    /// points.
    Certified { angle: StateSpace },
    /// A measured response: norms are maxima over the data's points (nothing is known between
    /// them), stability is the Nyquist criterion with the stated number of unstable plant poles.
    Measured { unstable_poles: usize },
}

/// Gain-independent quantities at one grid frequency.
#[derive(Clone, Copy, Debug)]
struct GridPoint {
    s: C64,
    inv_s: C64,
    /// `[g_θ, s g_θ, s² g_θ]`.
    y: [C64; 3],
    ws: C64,
    wr: C64,
}

/// Default Padé order: on the reference models order 3 matches the exact delay to 8e-11 (J_S,
/// `pitch.toml`) and to three digits of J_R on the 24 ms delay of `pitch-synth.toml`, where
/// order 1 is 20 % off (docs/reference-models.md).
pub const DEFAULT_PADE: usize = 3;

impl Problem {
    /// Prepares the problem (realisations, frequency grid, plant response on the grid).
    pub fn new(plant: AxisPlant, law: ControlLaw, ws: Weight, wr: Weight, pade: usize) -> Result<Problem> {
        if !(1..=crate::lti::pade::MAX_ORDER).contains(&pade) {
            return Err(Error::InvalidArgument(format!(
                "Padé order {pade} must be in 1..={}",
                crate::lti::pade::MAX_ORDER
            )));
        }
        if law.uses_rate_derivative() && !plant.rate_is_strictly_proper() {
            return Err(Error::Improper(crate::error::IMPROPER_PURE_DERIVATIVE.into()));
        }
        let evaluation = match plant.frd() {
            Some((_, unstable_poles)) => Evaluation::Measured { unstable_poles },
            None => Evaluation::Certified { angle: plant.angle_ss(Some(pade))? },
        };
        let mut resp = plant.angle_response(DelayModel::Pade(pade))?;
        let grid = match plant.frd() {
            Some((frd, _)) => frd.omega().to_vec(),
            None => frequency_grid(&plant, &ws, &wr, 320),
        };
        let grid_g: Vec<C64> = grid.iter().map(|&w| resp.eval(C64::new(0.0, w))).collect();
        let grid_pts = grid
            .iter()
            .zip(&grid_g)
            .map(|(&w, &g)| {
                let s = C64::new(0.0, w);
                GridPoint {
                    s,
                    inv_s: C64::new(0.0, -1.0 / w),
                    y: [g, s * g, s * s * g],
                    ws: ws.eval(s),
                    wr: wr.eval(s),
                }
            })
            .collect();
        Ok(Problem {
            plant,
            law,
            ws,
            wr,
            pade,
            disk_alpha_min: None,
            evaluation,
            resp,
            grid,
            grid_pts,
            hinf: HinfOptions::default(),
            sampled: None,
        })
    }

    /// Adds the requirement that the symmetric disk margin be at least `alpha_min` (0 < α ≤ 2):
    /// a third channel, `‖α_min (S − ½)‖∞ ≤ 1`, constrained like `J_R`.
    pub fn with_disk_margin(mut self, alpha_min: Option<f64>) -> Result<Problem> {
        if let Some(a) = alpha_min {
            if !(a > 0.0 && a <= 2.0) {
                return Err(Error::InvalidArgument(format!("disk margin α_min = {a} must be in (0, 2]")));
            }
        }
        self.disk_alpha_min = alpha_min;
        Ok(self)
    }

    /// Adds the check of the loop as an autopilot samples it: `plant` is the model's plant,
    /// without the half sample the problem's own plant adds for the hold.
    pub fn with_sampling(mut self, check: Option<SampledCheck>) -> Result<Problem> {
        if let Some(c) = &check {
            c.sampling.validate()?;
        }
        self.sampled = check;
        Ok(self)
    }

    /// The same problem at another Padé order, or with another `W_R` (the disk margin and the
    /// sampled check kept).
    pub fn rebuilt(&self, pade: usize, wr: Weight) -> Result<Problem> {
        Problem::new(self.plant.clone(), self.law, self.ws, wr, pade)?
            .with_disk_margin(self.disk_alpha_min)?
            .with_sampling(self.sampled.clone())
    }

    /// The constraint value of a design: `max(J_R, J_D)` (≤ 1 is feasible).
    pub fn constraint(n: &Norms) -> f64 {
        n.jr.value.max(n.jd.value)
    }

    /// The frequency grid (rad/s) used to locate peaks (the data's grid for a measured plant).
    pub fn grid(&self) -> &[f64] {
        &self.grid
    }

    /// True when the plant is measured data (norms on its grid only, no state space).
    pub fn is_measured(&self) -> bool {
        matches!(self.evaluation, Evaluation::Measured { .. })
    }

    /// The range (rad/s) the metrics (bandwidths, margins) are searched on: the data's for a
    /// measured plant, a decade beyond the grid either side for a model.
    pub fn metric_range(&self) -> (f64, f64) {
        let (lo, hi) = (self.grid[0], self.grid[self.grid.len() - 1]);
        match self.evaluation {
            Evaluation::Measured { .. } => (lo, hi),
            Evaluation::Certified { .. } => (lo / 10.0, hi * 10.0),
        }
    }

    /// The closed loop's poles (Padé delay); empty for measured data, which have none.
    pub fn loop_poles(&self, gains: &[f64; 4]) -> Result<Vec<C64>> {
        match self.evaluation {
            Evaluation::Measured { .. } => Ok(Vec::new()),
            Evaluation::Certified { .. } => self.closed_loop(gains)?.poles(),
        }
    }

    /// The frequency of the local peak of `|W X(jω)|` near `omega`, located to `tol` in `ln ω`
    /// (a measured response is known on its grid only: its peaks stay on their points, and so
    /// does a peak at the top of the grid or beyond).
    pub fn relocate_peak(&self, resp: &mut AngleResponse, ch: Channel, gains: &[f64; 4], omega: f64, tol: f64) -> f64 {
        let top = self.grid[self.grid.len() - 1];
        match self.evaluation {
            Evaluation::Measured { .. } => omega,
            Evaluation::Certified { .. } if omega >= top => omega,
            Evaluation::Certified { .. } => {
                refine_peak_tol(|w| self.peak_value(resp, ch, gains, w), omega, 1e-3, tol).0
            }
        }
    }

    /// The closed loop (inputs `[d, θ_d, ω_d]`, outputs `[θ + d, u, θ]`) with the Padé delay.
    /// An error for measured data.
    pub fn closed_loop(&self, gains: &[f64; 4]) -> Result<StateSpace> {
        match &self.evaluation {
            Evaluation::Certified { angle } => closed_loop(angle, &self.law, gains),
            Evaluation::Measured { .. } => {
                Err(Error::InvalidArgument("measured data have no closed-loop state-space model".into()))
            }
        }
    }

    /// `W_S S` and `W_R R` as state-space models.
    pub fn weighted_channels(&self, gains: &[f64; 4]) -> Result<(StateSpace, StateSpace)> {
        let cl = self.closed_loop(gains)?;
        let s = series(&cl.select(&[output::THETA_MEAS], &[input::D])?, &self.ws.to_ss())?;
        let r = series(&cl.select(&[output::U], &[input::D])?, &self.wr.to_ss())?;
        Ok((s, r))
    }

    /// Certified `J_S`, `J_R` (Hamiltonian method), with frequency hints for each; for
    /// measured data, the maxima over the data and the Nyquist criterion.
    pub fn norms(&self, gains: &[f64; 4], hints_s: &[f64], hints_r: &[f64]) -> Result<Norms> {
        if let Evaluation::Measured { unstable_poles } = self.evaluation {
            return Ok(self.measured_norms(gains, unstable_poles));
        }
        let (s, r) = self.weighted_channels(gains)?;
        let mut o = self.hinf.clone();
        o.hints = hints_s.to_vec();
        let js = hinf_norm(&s, &o)?;
        if !js.stability.is_stable() {
            // An integral gain too small for its pole to be resolved: stability by perturbation.
            if let crate::norm::Stability::ImaginaryAxisPole { .. } = js.stability {
                if let Some(n) = self.tiny_integrator_norms(gains)? {
                    return Ok(n);
                }
            }
            let u = ChannelNorm::UNSTABLE;
            let axis_pole = match js.stability {
                crate::norm::Stability::ImaginaryAxisPole { pole } => Some(pole),
                _ => None,
            };
            return Ok(Norms { js: u, jr: u, jd: u, stable: false, poles: js.poles, axis_pole });
        }
        o.hints = hints_r.to_vec();
        let jr = hinf_norm(&r, &o)?;
        let jd = match self.disk_alpha_min {
            Some(alpha) => {
                let cl = self.closed_loop(gains)?;
                let sens = cl.select(&[output::THETA_MEAS], &[input::D])?;
                let half = StateSpace::gain(nalgebra::DMatrix::from_element(1, 1, -0.5))?;
                let disk = crate::lti::scale(&crate::lti::parallel(&sens, &half)?, alpha);
                o.hints.clear();
                ChannelNorm::of(&hinf_norm(&disk, &o)?)
            }
            None => ChannelNorm { value: 0.0, peak_rad_s: None },
        };
        Ok(Norms {
            js: ChannelNorm::of(&js),
            jr: ChannelNorm::of(&jr),
            jd,
            stable: true,
            poles: js.poles,
            axis_pole: None,
        })
    }

    /// For measured data, the Nyquist verdict on the data with its reason when the data
    /// cannot decide (`None` for a parametric model).
    pub fn measured_verdict(&self, gains: &[f64; 4]) -> Option<crate::loops::nyquist::Verdict> {
        let Evaluation::Measured { unstable_poles } = self.evaluation else { return None };
        Some(self.nyquist_verdict(gains, unstable_poles))
    }

    fn nyquist_verdict(&self, gains: &[f64; 4], unstable_poles: usize) -> crate::loops::nyquist::Verdict {
        let deltas: Vec<C64> = (0..self.grid.len()).map(|k| self.return_difference(k, gains)).collect();
        crate::loops::nyquist::verdict(&self.law, gains, &self.grid, &deltas, unstable_poles)
    }

    /// For measured data, the loop gain `|L_u|` at the first and the last point (the Nyquist
    /// test needs them above 2 and below 1/2).
    pub fn measured_loop_ends(&self, gains: &[f64; 4]) -> Option<(f64, f64)> {
        if !self.is_measured() {
            return None;
        }
        let n = self.grid.len();
        let one = C64::new(1.0, 0.0);
        Some(((self.return_difference(0, gains) - one).norm(), (self.return_difference(n - 1, gains) - one).norm()))
    }

    fn measured_norms(&self, gains: &[f64; 4], unstable_poles: usize) -> Norms {
        if self.nyquist_verdict(gains, unstable_poles) != crate::loops::nyquist::Verdict::Stable {
            let u = ChannelNorm::UNSTABLE;
            return Norms { js: u, jr: u, jd: u, stable: false, poles: Vec::new(), axis_pole: None };
        }
        let zero = ChannelNorm { value: 0.0, peak_rad_s: None };
        let (mut js, mut jr, mut jd) = (zero, zero, zero);
        for k in 0..self.grid.len() {
            let (a, b) = self.grid_values(k, gains);
            if a > js.value {
                js = ChannelNorm { value: a, peak_rad_s: Some(self.grid[k]) };
            }
            if b > jr.value {
                jr = ChannelNorm { value: b, peak_rad_s: Some(self.grid[k]) };
            }
            if self.disk_alpha_min.is_some() {
                let c = self.grid_value(k, gains, Channel::Disk);
                if c > jd.value {
                    jd = ChannelNorm { value: c, peak_rad_s: Some(self.grid[k]) };
                }
            }
        }
        Norms { js, jr, jd, stable: true, poles: Vec::new(), axis_pole: None }
    }

    /// `Δ = 1 − K·y` at grid point `k`: the return difference at the plant input.
    #[inline]
    fn return_difference(&self, k: usize, gains: &[f64; 4]) -> C64 {
        let p = &self.grid_pts[k];
        let kr = self.law.row_value(p.inv_s, p.s, gains);
        C64::new(1.0, 0.0) - kr[0] * p.y[0] - kr[1] * p.y[1] - kr[2] * p.y[2]
    }

    /// A fresh evaluator of `g_θ(s)` (each thread needs its own).
    pub fn response(&self) -> AngleResponse {
        self.resp.clone()
    }

    /// `(|W_S S|, |W_R R|)` at grid point `k`: `Δ = 1 − K·y`, `R = K_θ/Δ`, `S = 1 + g_θ R`.
    #[inline]
    fn grid_values(&self, k: usize, gains: &[f64; 4]) -> (f64, f64) {
        let p = &self.grid_pts[k];
        let kr = self.law.row_value(p.inv_s, p.s, gains);
        let delta = C64::new(1.0, 0.0) - kr[0] * p.y[0] - kr[1] * p.y[1] - kr[2] * p.y[2];
        let r = kr[0] / delta;
        let sens = C64::new(1.0, 0.0) + p.y[0] * r;
        (crate::linalg::cabs(p.ws * sens), crate::linalg::cabs(p.wr * r))
    }

    /// `|W X|` of one channel at grid point `k`.
    #[inline]
    fn grid_value(&self, k: usize, gains: &[f64; 4], ch: Channel) -> f64 {
        match ch {
            Channel::Sensitivity => self.grid_values(k, gains).0,
            Channel::Control => self.grid_values(k, gains).1,
            Channel::Disk => {
                let p = &self.grid_pts[k];
                let kr = self.law.row_value(p.inv_s, p.s, gains);
                let delta = C64::new(1.0, 0.0) - kr[0] * p.y[0] - kr[1] * p.y[1] - kr[2] * p.y[2];
                let sens = C64::new(1.0, 0.0) + p.y[0] * (kr[0] / delta);
                self.disk_alpha_min.unwrap_or(0.0) * crate::linalg::cabs(sens - 0.5)
            }
        }
    }

    fn weighted(&self, ch: Channel, gains: &[f64; 4], s: C64, g: C64) -> C64 {
        self.weighted_at(ch, &loop_point(&self.law, gains, s, g), s)
    }

    /// Channel `ch` of a loop point `p` at `s`.
    fn weighted_at(&self, ch: Channel, p: &crate::loops::LoopPoint, s: C64) -> C64 {
        match ch {
            Channel::Sensitivity => self.ws.eval(s) * p.sens,
            Channel::Control => self.wr.eval(s) * p.ctrl,
            Channel::Disk => (p.sens - 0.5) * self.disk_alpha_min.unwrap_or(0.0),
        }
    }

    /// `|W X(jω)|` at one frequency (evaluating the plant there).
    pub fn peak_value(&self, resp: &mut AngleResponse, ch: Channel, gains: &[f64; 4], omega: f64) -> f64 {
        let s = C64::new(0.0, omega);
        crate::linalg::cabs(self.weighted(ch, gains, s, resp.eval(s)))
    }

    /// Lower bounds of `J_S` and `J_R`: the maxima of `|W_S S|` and `|W_R R|` over the grid
    /// (rational model). Cheap (no plant evaluations); an unstable loop is not detected.
    pub fn grid_norms(&self, gains: &[f64; 4]) -> (f64, f64) {
        let (mut js, mut jr) = (0.0f64, 0.0f64);
        for k in 0..self.grid.len() {
            let (a, b) = self.grid_values(k, gains);
            js = js.max(a);
            jr = jr.max(b);
        }
        (js, jr)
    }
}

/// A log grid spanning the plant's corner frequencies, the weights' corners and the delay.
fn frequency_grid(plant: &AxisPlant, ws: &Weight, wr: &Weight, n: usize) -> Vec<f64> {
    let mut corners: Vec<f64> = Vec::new();
    if let Some(tf) = plant.rate() {
        for z in tf.poles().unwrap_or_default().into_iter().chain(tf.zeros().unwrap_or_default()) {
            if z.norm() > 0.0 {
                corners.push(z.norm());
            }
        }
    }
    corners.extend([ws.p, ws.z, wr.p]);
    let mut hi_c = corners.iter().cloned().fold(1.0f64, f64::max);
    if plant.delay() > 0.0 {
        hi_c = hi_c.max(1.0 / plant.delay());
    }
    let lo_c = corners.iter().cloned().fold(f64::INFINITY, f64::min).min(1.0);
    log_grid(lo_c / 10.0, hi_c * 30.0, n)
}
