//! Export safety: a design as an autopilot's parameters, checked as it will fly.
//!
//! [`check`] turns tuned gains into the profile's parameters (clamped to their documented
//! ranges, rounded as the file writes them), analyses the gains that will actually fly in the
//! autopilot's loop (on the exact delay and as the autopilot samples it) and, for a robust
//! design, on every member of the family's dense grid, corners included. It says whether the
//! file is safe, and why not. Writing the file is the caller's: the library does no I/O.

use crate::arch::Gains;
use crate::autopilot::{ExportParam, Profile};
use crate::error::Result;
use crate::tuning::family::Family;
use crate::tuning::robust::{dense_check, DenseCheck};
use crate::tuning::{analyze, Analysis, Problem, Verdict, FEAS_TOL};

/// Why a file would be unsafe to fly.
#[derive(Clone, Debug, PartialEq)]
pub enum Unsafe {
    /// The gains that will fly fail on the (nominal) model: the verdict says how.
    Flown(Verdict),
    /// A member of the family is unstable as it will fly.
    MemberUnstable {
        /// Members checked.
        members: usize,
    },
    /// A member of the family has `J_R > 1` as it will fly.
    MemberJr {
        /// The worst member.
        member: String,
        /// Its `J_R`.
        jr: f64,
        /// Members checked.
        members: usize,
    },
}

/// One axis's export, checked.
#[derive(Clone, Debug)]
pub struct Checked {
    /// The parameters, as they will be written.
    pub params: Vec<ExportParam>,
    /// The gains those parameters give (clamped and rounded).
    pub flown_gains: Gains,
    /// The analysis of the tuned gains, when clamping changed them (to show the change).
    pub tuned: Option<Analysis>,
    /// The analysis of the gains that will fly.
    pub flown: Analysis,
    /// For a robust design: the gains that will fly over the family's dense grid.
    pub family: Option<DenseCheck>,
    /// Why the file is unsafe (empty: it is safe): the nominal verdict first, then the family's.
    pub unsafe_reasons: Vec<Unsafe>,
}

impl Checked {
    /// Some parameter was clamped to its documented range.
    pub fn clamped(&self) -> bool {
        self.params.iter().any(|p| p.clamped_from.is_some())
    }

    /// The file is safe to fly.
    pub fn safe(&self) -> bool {
        self.unsafe_reasons.is_empty()
    }
}

/// Checks one axis's export: `gains` tuned in `problem` (the profile's loop on the model),
/// `nm_per_unit` N·m per normalised unit of the model's input, and, for a robust design, the
/// `family` whose every member the file must be safe for.
pub fn check(
    profile: &Profile,
    gains: &Gains,
    nm_per_unit: f64,
    problem: &Problem,
    family: Option<&Family>,
) -> Result<Checked> {
    let ex = profile.export(gains, nm_per_unit)?;
    let clamped = ex.clamped();
    let flown = analyze(problem, &ex.flown)?;
    let tuned = if clamped { Some(analyze(problem, gains)?) } else { None };
    let verdict = flown.verdict();
    let mut unsafe_reasons: Vec<Unsafe> = (!verdict.feasible()).then_some(Unsafe::Flown(verdict)).into_iter().collect();
    let family = match family {
        Some(fam) => {
            let (c, _, _) = dense_check(fam, &ex.flown)?;
            if !c.all_stable {
                unsafe_reasons.push(Unsafe::MemberUnstable { members: c.members });
            } else if c.worst_jr > 1.0 + FEAS_TOL {
                unsafe_reasons.push(Unsafe::MemberJr {
                    member: c.worst_jr_member.clone(),
                    jr: c.worst_jr,
                    members: c.members,
                });
            }
            Some(c)
        }
        None => None,
    };
    Ok(Checked { params: ex.params, flown_gains: ex.flown, tuned, flown, family, unsafe_reasons })
}
