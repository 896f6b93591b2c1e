//! Closed-loop figures of merit (with the exact delay, on a dense frequency grid).
//!
//! * `ω_DRB`: the first frequency where `|S(jω)|` rises through `1/√2` (−3 dB), the
//!   disturbance-rejection bandwidth of ADS-33;
//! * `ω_T`: the first frequency where `|T(jω)|` falls through `1/√2` (MATLAB's `bandwidth`);
//!   for the PI-like law `T` includes the `ω_d = s θ_d` feed-forward of the reference filter
//!   (eqs 49–51), the response the paper's Table 4 reports;
//! * DRP: the peak of `|S|` in dB (disturbance-rejection peak);
//! * gain and phase margins of the loop broken at the angle output (`S = 1/(1 + L)`); with
//!   several crossings the smallest margin is reported;
//! * closed-loop poles with damping and natural frequency (rational Padé model).

use crate::arch::ControlLaw;
use crate::error::Result;
use crate::linalg::C64;
use crate::loops::{loop_point, AngleResponse, AxisPlant, DelayModel, LoopPoint};
use crate::lti::log_grid;
use crate::norm::refine_peak;
use serde::Serialize;

/// A closed-loop pole.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PoleInfo {
    /// Real part (1/s).
    pub re: f64,
    /// Imaginary part (rad/s).
    pub im: f64,
    /// Natural frequency `|λ|` (rad/s).
    pub omega_n: f64,
    /// Damping ratio `−Re λ/|λ|`.
    pub damping: f64,
}

impl PoleInfo {
    /// From a pole.
    pub fn new(p: C64) -> PoleInfo {
        let w = p.norm();
        PoleInfo { re: p.re, im: p.im, omega_n: w, damping: if w > 0.0 { -p.re / w } else { 1.0 } }
    }
}

/// The figures of merit of one closed loop.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// Disturbance-rejection bandwidth ω_DRB (rad/s); `None` if `|S|` never rises through −3 dB.
    pub drb_rad_s: Option<f64>,
    /// Bandwidth of `T` (rad/s); `None` if `|T|` never falls through −3 dB.
    pub omega_t_rad_s: Option<f64>,
    /// Disturbance-rejection peak `max |S|` (dB).
    pub drp_db: f64,
    /// Frequency of the DRP (rad/s).
    pub drp_rad_s: f64,
    /// Gain margin (dB); `None` when the phase never crosses −180° with `|L| < 1`.
    pub gain_margin_db: Option<f64>,
    /// Phase-crossover frequency of that margin (rad/s).
    pub gain_margin_rad_s: Option<f64>,
    /// Phase margin (degrees); `None` without a gain crossover.
    pub phase_margin_deg: Option<f64>,
    /// Gain-crossover frequency of that margin (rad/s).
    pub phase_margin_rad_s: Option<f64>,
    /// Symmetric disk margin α = 1/‖S − 1/2‖∞ (MATLAB `diskmargin`, skew 0): the loop stays
    /// stable for every simultaneous gain and phase change `f` in the disk `|(f − 1)/(f + 1)| <
    /// α/2`. `None` when the loop is unstable.
    pub disk_alpha: Option<f64>,
    /// Frequency where the disk margin is attained (rad/s).
    pub disk_rad_s: Option<f64>,
    /// The disk margin of the loop broken at the plant input (the actuator):
    /// `α_u = 1/‖S_u − 1/2‖∞` with `S_u = 1/Δ`, `Δ = 1 − K y` the return difference there. Motor
    /// effectiveness (battery, props) varies at this point; the cascade's inner rate loop can be
    /// fragile here while the angle-output margins look generous.
    pub input_disk_alpha: Option<f64>,
    /// Frequency where the actuator-side disk margin is attained (rad/s).
    pub input_disk_rad_s: Option<f64>,
}

impl Metrics {
    /// The disk margin's equivalent gain margin, in dB: the gain may rise or fall by this
    /// factor (`(1 + α/2)/(1 − α/2)`, infinite for α ≥ 2).
    pub fn disk_gain_margin_db(&self) -> Option<f64> {
        self.disk_alpha.map(disk_gain_db)
    }

    /// The disk margin's equivalent phase margin, in degrees (`2 atan(α/2)`).
    pub fn disk_phase_margin_deg(&self) -> Option<f64> {
        self.disk_alpha.map(|a| (2.0 * (a / 2.0).atan()).to_degrees())
    }

    /// Keeps only what a closed loop that is not stable still has: the peak of |S|. Margins and
    /// bandwidths of an unstable loop describe no behaviour the vehicle will show.
    pub fn for_unstable_loop(self) -> Metrics {
        Metrics {
            drb_rad_s: None,
            omega_t_rad_s: None,
            gain_margin_db: None,
            gain_margin_rad_s: None,
            phase_margin_deg: None,
            phase_margin_rad_s: None,
            disk_alpha: None,
            disk_rad_s: None,
            input_disk_alpha: None,
            input_disk_rad_s: None,
            ..self
        }
    }

    /// The actuator-side disk margin's equivalent gain margin (dB).
    pub fn input_disk_gain_margin_db(&self) -> Option<f64> {
        self.input_disk_alpha.map(disk_gain_db)
    }
}

/// `20 log10((2 + α)/(2 − α))` (infinite for α ≥ 2).
fn disk_gain_db(a: f64) -> f64 {
    if a >= 2.0 {
        f64::INFINITY
    } else {
        20.0 * ((2.0 + a) / (2.0 - a)).log10()
    }
}

/// Evaluates the loops of `law` with `gains` on `plant`, exact delay.
pub struct LoopEvaluator<'a> {
    law: &'a ControlLaw,
    gains: [f64; 4],
    resp: AngleResponse,
}

impl<'a> LoopEvaluator<'a> {
    /// With the exact delay.
    pub fn new(plant: &AxisPlant, law: &'a ControlLaw, gains: &[f64; 4]) -> Result<Self> {
        Ok(LoopEvaluator { law, gains: *gains, resp: plant.angle_response(DelayModel::Exact)? })
    }
    /// With a chosen delay model.
    pub fn with_model(plant: &AxisPlant, law: &'a ControlLaw, gains: &[f64; 4], model: DelayModel) -> Result<Self> {
        Ok(LoopEvaluator { law, gains: *gains, resp: plant.angle_response(model)? })
    }
    /// The loops at `ω` rad/s.
    pub fn at(&mut self, omega: f64) -> LoopPoint {
        let s = C64::new(0.0, omega);
        loop_point(self.law, &self.gains, s, self.resp.eval(s))
    }
}

fn bisect(mut f: impl FnMut(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    // f(a) < 0 <= f(b) (or the reverse); bisection in ln ω.
    let fa = f(a);
    for _ in 0..100 {
        let m = (a * b).sqrt();
        if (b / a - 1.0).abs() < 1e-13 {
            break;
        }
        if (f(m) < 0.0) == (fa < 0.0) {
            a = m;
        } else {
            b = m;
        }
    }
    (a * b).sqrt()
}

/// Computes the figures of merit on `[lo, hi]` rad/s (4000-point log grid, refined).
pub fn metrics(plant: &AxisPlant, law: &ControlLaw, gains: &[f64; 4], lo: f64, hi: f64) -> Result<Metrics> {
    let mut ev = LoopEvaluator::new(plant, law, gains)?;
    let grid = log_grid(lo, hi, 4000);
    let pts: Vec<LoopPoint> = grid.iter().map(|&w| ev.at(w)).collect();
    let half = std::f64::consts::FRAC_1_SQRT_2;
    let step = (grid[1] / grid[0]).ln();

    let mut drb = None;
    for k in 0..grid.len() - 1 {
        if pts[k].sens.norm() < half && pts[k + 1].sens.norm() >= half {
            drb = Some(bisect(|w| ev.at(w).sens.norm() - half, grid[k], grid[k + 1]));
            break;
        }
    }
    let mut omega_t = None;
    for k in 0..grid.len() - 1 {
        if pts[k].comp.norm() >= half && pts[k + 1].comp.norm() < half {
            omega_t = Some(bisect(|w| ev.at(w).comp.norm() - half, grid[k], grid[k + 1]));
            break;
        }
    }
    // DRP.
    let (mut kbest, mut vbest) = (0, 0.0);
    for (k, p) in pts.iter().enumerate() {
        if p.sens.norm() > vbest {
            vbest = p.sens.norm();
            kbest = k;
        }
    }
    let (mut wpk, mut vpk) = (grid[kbest], vbest);
    if kbest > 0 && kbest + 1 < grid.len() {
        let (w, v, _) = refine_peak(|w| ev.at(w).sens.norm(), grid[kbest], 0.5 * step);
        if v > vpk {
            wpk = w;
            vpk = v;
        }
    }
    // Margins of L, with the phase unwrapped from the lowest frequency.
    let phase: Vec<f64> =
        crate::lti::frd::unwrapped_phase(pts.iter().map(|p| &p.open)).into_iter().map(f64::to_degrees).collect();
    let mut pm: Option<(f64, f64)> = None;
    let mut gm: Option<(f64, f64)> = None;
    for k in 0..grid.len() - 1 {
        let (m0, m1) = (pts[k].open.norm(), pts[k + 1].open.norm());
        if (m0 - 1.0) * (m1 - 1.0) <= 0.0 && m0 != m1 {
            let w = bisect(|w| ev.at(w).open.norm() - 1.0, grid[k], grid[k + 1]);
            let t = (w.ln() - grid[k].ln()) / step;
            let ph = phase[k] + t * (phase[k + 1] - phase[k]);
            // The phase change, of either sign, that puts L(jω) on −1: with several gain
            // crossings the smallest is the loop's phase margin (a stable loop's margin is a
            // distance, never negative).
            let margin = ((180.0 + ph + 180.0).rem_euclid(360.0) - 180.0).abs();
            if pm.is_none_or(|(m, _)| margin < m) {
                pm = Some((margin, w));
            }
        }
        // Phase crossings of −180° − 360°·j.
        let (p0, p1) = (phase[k], phase[k + 1]);
        let j0 = ((p0 + 180.0) / 360.0).floor();
        let j1 = ((p1 + 180.0) / 360.0).floor();
        if j0 != j1 {
            let target = 360.0 * j0.max(j1) - 180.0;
            let t = (target - p0) / (p1 - p0);
            let w = (grid[k].ln() + t * step).exp();
            let mag = ev.at(w).open.norm();
            if mag < 1.0 {
                let g = -20.0 * mag.log10();
                if gm.is_none_or(|(m, _)| g < m) {
                    gm = Some((g, w));
                }
            }
        }
    }
    // Disk margin: the peak of |S − 1/2|, refined.
    let (mut kd, mut vd) = (0, 0.0);
    for (k, p) in pts.iter().enumerate() {
        let v = (p.sens - 0.5).norm();
        if v > vd {
            vd = v;
            kd = k;
        }
    }
    let (mut wd, mut vdk) = (grid[kd], vd);
    if kd > 0 && kd + 1 < grid.len() {
        let (w, v, _) = refine_peak(|w| (ev.at(w).sens - 0.5).norm(), grid[kd], 0.5 * step);
        if v > vdk {
            wd = w;
            vdk = v;
        }
    }
    // The same at the plant input: |1/Δ − 1/2|.
    let su = |p: &LoopPoint| (C64::new(1.0, 0.0) / p.delta - 0.5).norm();
    let (mut ku, mut vu) = (0, 0.0);
    for (k, p) in pts.iter().enumerate() {
        if su(p) > vu {
            vu = su(p);
            ku = k;
        }
    }
    let (mut wu, mut vuk) = (grid[ku], vu);
    if ku > 0 && ku + 1 < grid.len() {
        let (w, v, _) = refine_peak(|w| su(&ev.at(w)), grid[ku], 0.5 * step);
        if v > vuk {
            wu = w;
            vuk = v;
        }
    }
    Ok(Metrics {
        input_disk_alpha: Some(1.0 / vuk),
        input_disk_rad_s: Some(wu),
        disk_alpha: Some(1.0 / vdk),
        disk_rad_s: Some(wd),
        drb_rad_s: drb,
        omega_t_rad_s: omega_t,
        drp_db: 20.0 * vpk.log10(),
        drp_rad_s: wpk,
        gain_margin_db: gm.map(|x| x.0),
        gain_margin_rad_s: gm.map(|x| x.1),
        phase_margin_deg: pm.map(|x| x.0),
        phase_margin_rad_s: pm.map(|x| x.1),
    })
}
