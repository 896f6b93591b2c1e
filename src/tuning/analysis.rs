//! The evaluation of one gain set on one problem: certified norms on the Padé model, the
//! exact delay, the loop as the autopilot samples it, metrics and poles. What it amounts to is
//! decided by [`super::verdict`].

use super::problem::Problem;
use super::verdict::{Cause, Outcome, Verdict, FEAS_TOL};
use crate::arch::Gains;
use crate::error::{Error, Result};
use crate::linalg::C64;
use crate::loops::sampled::SampledFigures;
use crate::metrics::{metrics, Metrics, PoleInfo};

/// The evaluation of one gain set on one problem.
#[derive(Clone, Debug, PartialEq)]
pub struct Analysis {
    /// The gains.
    pub gains: Gains,
    /// Certified `J_S` on the rational (Padé) model; `∞` if unstable.
    pub js: f64,
    /// Certified `J_R` on the rational model.
    pub jr: f64,
    /// Peak frequency of `J_S` (rad/s; `None`: ω → ∞).
    pub js_peak_rad_s: Option<f64>,
    /// Peak frequency of `J_R`.
    pub jr_peak_rad_s: Option<f64>,
    /// `J_S` with the exact delay on a dense grid.
    pub js_exact: f64,
    /// `J_R` with the exact delay on a dense grid.
    pub jr_exact: f64,
    /// Closed loop stable (rational model).
    pub stable: bool,
    /// The disk margin meets the requirement's `disk_alpha_min` (true without one).
    pub disk_ok: bool,
    /// Feasible ([`Analysis::feasible`]) and `J_S ≤ 1`.
    pub met: bool,
    /// Figures of merit (exact delay).
    pub metrics: Metrics,
    /// Closed-loop poles (rational model).
    pub poles: Vec<PoleInfo>,
    /// When not stable only because a pole lies on the imaginary axis to within the numerical
    /// resolution of the eigenvalues (stability undecided in double precision, so not
    /// certified): that pole. `None` when stable, or when a pole is certainly unstable.
    pub axis_pole: Option<C64>,
    /// The loop as the autopilot samples it ([`Problem::sampled`]), when the problem has one and
    /// the continuous loop is stable.
    pub sampled: Option<SampledFigures>,
}

impl Analysis {
    /// What the design amounts to, and why: unstable (continuously, then as sampled) before any
    /// constraint, then `J_R` on the Padé model, with the exact delay, as sampled, then the
    /// disk margin, then `J_S`.
    pub fn verdict(&self) -> Verdict {
        let a = self;
        let over = |v: f64| v > 1.0 + FEAS_TOL;
        let (outcome, cause) = if !a.stable {
            (Outcome::Unstable, Cause::Unstable)
        } else if let Some(f) = a.sampled.filter(|f| !f.stable) {
            (Outcome::Unstable, Cause::UnstableSampled { spectral_radius: f.spectral_radius, at_rad_s: f.radius_rad_s })
        } else if over(a.jr) {
            (Outcome::Infeasible, Cause::Jr { jr: a.jr })
        } else if !a.exact_delay_ok() {
            (Outcome::Infeasible, Cause::JrExact { exact: a.jr_exact, pade: a.jr })
        } else if let Some(f) = a.sampled.filter(|f| over(f.jr)) {
            (Outcome::Infeasible, Cause::JrSampled { sampled: f.jr, continuous: a.jr })
        } else if !a.disk_ok {
            (Outcome::Infeasible, Cause::DiskMargin { alpha: a.metrics.disk_alpha })
        } else if a.js <= 1.0 {
            (Outcome::Met, Cause::Met)
        } else {
            (Outcome::NotMet, Cause::JsAbove { js: a.js })
        };
        Verdict { outcome, cause }
    }

    /// The design's [`Outcome`] (that of [`Analysis::verdict`]).
    pub fn outcome(&self) -> Outcome {
        self.verdict().outcome
    }

    /// A design that may fly: stable, `J_R ≤ 1 + FEAS_TOL` on the Padé model, with the exact
    /// delay and in the loop as the autopilot samples it, and the disk margin (when required)
    /// kept ([`Outcome::Met`] or [`Outcome::NotMet`]).
    pub fn feasible(&self) -> bool {
        matches!(self.outcome(), Outcome::Met | Outcome::NotMet)
    }

    /// `J_R ≤ 1 + FEAS_TOL` with the exact delay (or not evaluated: an unstable loop).
    pub fn exact_delay_ok(&self) -> bool {
        !self.jr_exact.is_finite() || self.jr_exact <= 1.0 + FEAS_TOL
    }

    /// The loop as sampled (when checked) is stable with `J_R ≤ 1 + FEAS_TOL`.
    pub fn sampled_ok(&self) -> bool {
        self.sampled.is_none_or(|f| f.stable && f.jr <= 1.0 + FEAS_TOL)
    }

    /// The integral gain behind an [`Analysis::axis_pole`] at the origin: a positive integral
    /// gain so small that its closed-loop pole (about `−ki·c` for a loop constant `c`) is
    /// below what the eigenvalues resolve next to the loop's other poles. Its name and value.
    pub fn weak_integrator(&self) -> Option<(&'static str, f64)> {
        let p = self.axis_pole?;
        // On the axis and at the origin (not an oscillation on the axis).
        if p.im.abs() > 1e-6 {
            return None;
        }
        let names = self.gains.arch.gain_names();
        (0..4)
            .filter(|&i| matches!(names[i], "ki" | "kwi") && self.gains.values[i] > 0.0)
            .map(|i| (names[i], self.gains.values[i]))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }
}

/// Evaluates a gain set: certified norms, exact-delay norms, metrics and poles.
pub fn analyze(problem: &Problem, gains: &Gains) -> Result<Analysis> {
    if gains.arch != problem.law.arch {
        return Err(Error::InvalidArgument(format!(
            "gains are for the {} law, the problem is for the {} law",
            gains.arch.name(),
            problem.law.arch.name()
        )));
    }
    let g = gains.values;
    let n = problem.norms(&g, &[], &[])?;
    let stable = n.stable;
    let (js_exact, jr_exact) = if stable { problem.exact_norms(&g)? } else { (f64::INFINITY, f64::INFINITY) };
    let (lo, hi) = problem.metric_range();
    let m = metrics(&problem.plant, &problem.law, &g, lo, hi)?;
    let m = if stable { m } else { m.for_unstable_loop() };
    // The disk margin on the exact delay, against the requirement.
    let disk_ok = problem.disk_alpha_min.is_none_or(|a| m.disk_alpha.is_some_and(|d| d >= a * (1.0 - FEAS_TOL)));
    // The loop's own poles (not those of the weighted channel, whose weight poles depend on the
    // requirement).
    let loop_poles = problem.loop_poles(&g)?;
    let mut poles: Vec<PoleInfo> = loop_poles.iter().map(|&p: &C64| PoleInfo::new(p)).collect();
    poles.sort_by(|a, b| a.omega_n.partial_cmp(&b.omega_n).unwrap_or(std::cmp::Ordering::Equal));
    let (js, jr) = (n.js.value, n.jr.value);
    let sampled = match &problem.sampled {
        Some(c) if stable => Some(c.sampling.evaluate(&c.plant, &g, &problem.ws, &problem.wr)?),
        _ => None,
    };
    let mut a = Analysis {
        gains: *gains,
        js,
        jr,
        js_peak_rad_s: n.js.peak_rad_s,
        jr_peak_rad_s: n.jr.peak_rad_s,
        js_exact,
        jr_exact,
        stable,
        met: false,
        disk_ok,
        metrics: m,
        poles,
        axis_pole: n.axis_pole,
        sampled,
    };
    // Met on the delay that flies as well as on its Padé model: the verdict decides.
    a.met = a.outcome() == Outcome::Met;
    Ok(a)
}
