//! The verdict on a design: the one place where "feasible", "met" and the reason a design is
//! not are decided. Reports, sweeps, robust families and the export all read it from here, and
//! the one feasibility tolerance is [`FEAS_TOL`] (the optimiser aims inside it,
//! [`crate::tuning::SqpOptions::feas_tol`]).

use super::analysis::Analysis;

/// The feasibility tolerance on `J_R`: a design is feasible when `J_R ≤ 1 + FEAS_TOL`.
pub const FEAS_TOL: f64 = 1e-6;

/// What a design amounts to, in one word: the classification every report and exit status
/// is made from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Feasible and `J_S ≤ 1`.
    Met,
    /// Feasible, but `J_S > 1`.
    NotMet,
    /// Stable, but a constraint is violated (`J_R > 1` on the Padé model or the exact delay, or
    /// the disk margin below the requirement's).
    Infeasible,
    /// The closed loop is not stable (or, on measured data, not verified stable).
    Unstable,
}

/// Why a design has its [`Outcome`]: the first of these that holds, in this order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cause {
    /// The continuous closed loop is not stable (or, on measured data, not verified stable;
    /// or a pole is on the imaginary axis to within the eigenvalues' resolution:
    /// [`Analysis::axis_pole`]).
    Unstable,
    /// Stable continuously, unstable as the autopilot samples the loop.
    UnstableSampled {
        /// Spectral radius of the sampled loop.
        spectral_radius: f64,
        /// Frequency of its largest eigenvalue (rad/s).
        at_rad_s: f64,
    },
    /// `J_R > 1 + FEAS_TOL` on the Padé model.
    Jr {
        /// `J_R`.
        jr: f64,
    },
    /// `J_R > 1 + FEAS_TOL` with the exact delay only.
    JrExact {
        /// With the exact delay.
        exact: f64,
        /// On the Padé model.
        pade: f64,
    },
    /// `J_R > 1 + FEAS_TOL` as the autopilot samples the loop only.
    JrSampled {
        /// As sampled.
        sampled: f64,
        /// On the continuous (Padé) model.
        continuous: f64,
    },
    /// The disk margin is below the requirement's.
    DiskMargin {
        /// The design's (none: no finite margin).
        alpha: Option<f64>,
    },
    /// Feasible, `J_S > 1`.
    JsAbove {
        /// `J_S`.
        js: f64,
    },
    /// Feasible with `J_S ≤ 1`.
    Met,
}

/// An [`Outcome`] with its [`Cause`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Verdict {
    /// What the design amounts to.
    pub outcome: Outcome,
    /// Why.
    pub cause: Cause,
}

impl Verdict {
    /// The verdict on an analysis: unstable (continuously, then as sampled) before any
    /// constraint, then `J_R` on the Padé model, with the exact delay, as sampled, then the
    /// disk margin, then `J_S`.
    pub fn of(a: &Analysis) -> Verdict {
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

    /// A design that may fly ([`Outcome::Met`] or [`Outcome::NotMet`]).
    pub fn feasible(&self) -> bool {
        matches!(self.outcome, Outcome::Met | Outcome::NotMet)
    }
}
