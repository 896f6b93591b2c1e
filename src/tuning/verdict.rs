//! The verdict on a design: what it amounts to ([`Outcome`]) and why ([`Cause`]), and the one
//! feasibility tolerance, [`FEAS_TOL`] (the optimiser aims inside it,
//! [`crate::tuning::SqpOptions::feas_tol`]). The decision itself is made in one place,
//! [`crate::tuning::Analysis::verdict`]; reports, sweeps, robust families and the export all
//! read it.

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
    /// [`crate::tuning::Analysis::axis_pole`]).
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
    /// A design that may fly ([`Outcome::Met`] or [`Outcome::NotMet`]).
    pub fn feasible(&self) -> bool {
        matches!(self.outcome, Outcome::Met | Outcome::NotMet)
    }
}
