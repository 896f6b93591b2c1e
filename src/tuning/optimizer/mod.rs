//! A nonsmooth SQP method for `min J_S` subject to `J_R ≤ 1` (minimax over frequency).
//!
//! `J_S(x) = max_ω |W_S S(jω, x)|` is a max-function: at a point, a handful of local peaks
//! `ω_i` compete and the function is smooth only along directions that keep the same peak on
//! top. Following the approach of Apkarian & Noll (nonsmooth H∞ synthesis) and of SQP methods
//! for minimax problems (Han; MATLAB's `fminimax`), each iteration linearises every relevant
//! peak of both channels and solves the tangent program
//!
//! ```text
//! min_{d, t, r}  t + μ r + ½ dᵀ B d
//!   s.t.  f_S,i + g_S,iᵀ d ≤ t         (every S peak)
//!         f_R,j + g_R,jᵀ d ≤ 1 + r     (every R peak; r ≥ 0 keeps the QP feasible)
//!         bounds and a trust radius on d
//! ```
//!
//! with `B` the Hessian of the Lagrangian by finite differences of its analytic gradient
//! (multipliers from the QP, peaks tracked from one iterate to the next), made positive
//! definite. Steps are accepted on the exact penalty
//! `φ = J_S + μ max(0, J_R − 1)` computed with certified H∞ norms (an unstable trial point has
//! `φ = ∞` and is rejected, so stability is kept along the path); `μ` grows with the QP's
//! multipliers. A start that is not stabilising first goes through a stability phase that
//! minimises the spectral abscissa of the closed loop.
//!
//! The method works on a family of problems (members: plants that share the law and the
//! weights): `J_S` and `J_R` are then the worst cases over the members, and the tangent program
//! carries every member's peaks (robust tuning over model arrays, as `systune` does). A single
//! problem is a family of one.

mod evaluation;
mod lagrangian;
mod run;
mod tangent;

use evaluation::{Point, Runner};
use lagrangian::{lagrangian_hessian, Active};
pub use run::{run_local, LocalRun};
use tangent::{nearest, Tangent};

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Termination {
    /// The predicted decrease of the tangent program fell below the tolerance.
    Converged,
    /// The step became shorter than the step tolerance.
    StepTolerance,
    /// Five iterations together decreased the objective by less than the stall tolerance
    /// (a flat valley, typically a gain drifting towards a bound).
    Stalled,
    /// No step along the SQP direction decreased the merit function.
    NoProgress,
    /// The iteration cap was reached.
    MaxIterations,
    /// No stabilising gains were found from this start.
    NotStabilised,
    /// The run came within 5 % (in every gain) of a lower-index start with a clearly better
    /// merit, and was stopped as its duplicate.
    Duplicate,
}

impl Termination {
    /// A short name (`converged`, `step-tolerance`, …).
    pub fn name(self) -> &'static str {
        match self {
            Termination::Converged => "converged",
            Termination::StepTolerance => "step-tolerance",
            Termination::Stalled => "stalled",
            Termination::NoProgress => "no-progress",
            Termination::MaxIterations => "max-iterations",
            Termination::NotStabilised => "not-stabilised",
            Termination::Duplicate => "duplicate",
        }
    }
}

/// Options of one local run (the constants of the SQP iteration; faer's `*Params` style).
/// The defaults are the values every table in the manual (`docs/`) was produced with; change them only
/// to study the optimiser. [`SqpOptions::validate`] is called before any run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SqpOptions {
    /// Iteration cap.
    pub max_iter: usize,
    /// Relative tolerance on the predicted decrease.
    pub tol: f64,
    /// The optimiser's own tolerance on `J_R ≤ 1`: a decade inside the verdict's
    /// [`crate::tuning::FEAS_TOL`], so that its iterates are feasible by the verdict too.
    pub feas_tol: f64,
    /// Relative decrease over five iterations below which the run has stalled.
    pub stall_tol: f64,
    /// Initial weight `μ` of the exact penalty `J_S + μ max(0, J_R − 1)`.
    pub initial_penalty: f64,
    /// Factor by which `μ` grows when an infeasible run stalls (a penalty escalation).
    pub escalation_factor: f64,
    /// Escalations allowed before an infeasible run gives up.
    pub max_escalations: usize,
    /// Initial trust radius (in log-gain units, ∞-norm).
    pub initial_radius: f64,
    /// Largest trust radius.
    pub max_radius: f64,
    /// A radius below which a run with no acceptable step stops.
    pub min_radius: f64,
    /// Armijo fraction of the predicted decrease a step must achieve.
    pub armijo: f64,
    /// Step halvings tried per iteration.
    pub max_backtracks: usize,
    /// Step length (∞-norm of the log-gain step) below which the run stops.
    pub step_tol: f64,
    /// Multipliers below this are not kept in the active set.
    pub multiplier_tol: f64,
}

impl Default for SqpOptions {
    fn default() -> Self {
        SqpOptions {
            max_iter: 80,
            tol: 1e-9,
            feas_tol: crate::tuning::verdict::FEAS_TOL / 10.0,
            stall_tol: 1e-4,
            initial_penalty: 10.0,
            escalation_factor: 10.0,
            max_escalations: 4,
            initial_radius: 2.0,
            max_radius: 8.0,
            min_radius: 1e-9,
            armijo: 1e-4,
            max_backtracks: 16,
            step_tol: 1e-10,
            multiplier_tol: 1e-10,
        }
    }
}

impl SqpOptions {
    /// Checks every option: positive, finite, and consistent (`min_radius < initial_radius ≤
    /// max_radius`, the Armijo fraction in (0, ½), an escalation factor above 1).
    pub fn validate(&self) -> crate::error::Result<()> {
        let bad = |what: &str| Err(crate::error::Error::InvalidArgument(format!("SQP option {what}")));
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if self.max_iter == 0 || self.max_iter > 100_000 {
            return bad("max_iter must be in 1..=100000");
        }
        if self.max_backtracks == 0 || self.max_backtracks > 60 {
            return bad("max_backtracks must be in 1..=60");
        }
        for (name, v) in [
            ("tol", self.tol),
            ("feas_tol", self.feas_tol),
            ("stall_tol", self.stall_tol),
            ("initial_penalty", self.initial_penalty),
            ("step_tol", self.step_tol),
            ("multiplier_tol", self.multiplier_tol),
        ] {
            if !pos(v) {
                return bad(&format!("{name} = {v} must be finite and > 0"));
            }
        }
        if !(self.escalation_factor.is_finite() && self.escalation_factor > 1.0) {
            return bad("escalation_factor must be finite and > 1");
        }
        let radii_ok = pos(self.min_radius)
            && self.min_radius < self.initial_radius
            && self.initial_radius <= self.max_radius
            && self.max_radius.is_finite();
        if !radii_ok {
            return bad("radii must satisfy 0 < min_radius < initial_radius <= max_radius < inf");
        }
        if !(self.armijo > 0.0 && self.armijo < 0.5) {
            return bad("armijo must be in (0, 0.5)");
        }
        Ok(())
    }
}

/// The outcome of one local run.
#[derive(Clone, Debug, PartialEq)]
pub struct LocalResult {
    /// Final gains.
    pub gains: [f64; 4],
    /// Certified `J_S` (`∞` if unstable).
    pub js: f64,
    /// Certified `J_R` (`∞` if unstable).
    pub jr: f64,
    /// Peak frequency of `J_S` (`None`: ω → ∞), on the worst member.
    pub js_peak: Option<f64>,
    /// Peak frequency of `J_R`, on the worst member.
    pub jr_peak: Option<f64>,
    /// The member with the largest `J_S` (0 for a single problem).
    pub js_member: usize,
    /// The member with the largest `J_R`.
    pub jr_member: usize,
    /// SQP iterations (stability phase included).
    pub iterations: usize,
    /// Certified norm evaluations.
    pub evaluations: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// One row per SQP iteration.
    pub trace: Vec<TraceRow>,
}

/// The state of one SQP iteration (for diagnostics).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceRow {
    /// Merit `J_S + μ max(0, J_R − 1)` at the iterate.
    pub merit: f64,
    /// `J_S` at the iterate.
    pub js: f64,
    /// `J_R` at the iterate.
    pub jr: f64,
    /// Decrease predicted by the tangent program.
    pub predicted: f64,
    /// Largest step component (log gains).
    pub step: f64,
    /// Accepted step length (0 when rejected).
    pub alpha: f64,
    /// Penalty parameter.
    pub mu: f64,
}

#[cfg(test)]
mod tests {
    use super::SqpOptions;

    #[test]
    fn default_options_validate_and_bad_ones_are_refused() {
        SqpOptions::default().validate().unwrap();
        let bad = [
            SqpOptions { max_iter: 0, ..SqpOptions::default() },
            SqpOptions { tol: f64::NAN, ..SqpOptions::default() },
            SqpOptions { escalation_factor: 1.0, ..SqpOptions::default() },
            SqpOptions { initial_radius: 9.0, ..SqpOptions::default() },
            SqpOptions { min_radius: 0.0, ..SqpOptions::default() },
            SqpOptions { armijo: 0.5, ..SqpOptions::default() },
            SqpOptions { max_backtracks: 0, ..SqpOptions::default() },
        ];
        for o in bad {
            assert!(o.validate().is_err(), "{o:?}");
        }
    }
}
