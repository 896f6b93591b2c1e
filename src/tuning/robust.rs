//! Robust multi-model tuning (beyond the paper): one gain set for a family of plants.
//!
//! An identified model is uncertain: its gain (battery, payload, motor ageing), its delay
//! (ESC and filter settings) or its whole dynamics (operating points). The family is the
//! nominal plant, the further plants of the model file, and every plant at sampled points of
//! the gain and delay ranges (corners included). The problem becomes
//!
//! ```text
//! min_K max_i ‖W_S S_i‖∞   s.t.  max_i ‖W_R R_i‖∞ ≤ 1,  every closed loop stable
//! ```
//!
//! (the worst case over the members; `systune` does the same with model arrays), solved by the
//! same SQP on the union of the members' peaks ([`super::multistart`]). The result is then
//! re-checked on a dense sample of the ranges; a dense member that does worse than the
//! synthesis family (by more than [`RECHECK_TOL`]) joins the family and the tuning is
//! repeated, at most [`MAX_ROUNDS`] times.

use super::analysis::analyze;
use super::family::{Family, MemberSpec};
use super::problem::Problem;
use super::tune::{multistart, TuneOptions};
use super::verdict::{Outcome, FEAS_TOL};
use super::worst_case::{member_figures, search, RangeSearch};
use super::Termination;
use crate::arch::Gains;
use crate::error::Result;
use crate::weights::Weight;
use rayon::prelude::*;

/// Relative excess over the synthesis family's worst case that makes a dense member join it.
pub const RECHECK_TOL: f64 = 1e-3;

/// Synthesis rounds (the first, plus re-tunes with added members).
pub const MAX_ROUNDS: usize = 3;

/// Further rounds that raise the synthesis model's Padé order or scale its `W_R` for the
/// sampled loop (see [`tune_robust`]).
pub const FIX_ROUNDS: usize = 5;

/// One member's figures for a gain set.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MemberReport {
    /// The member's name.
    pub label: String,
    /// Relative gain.
    pub gain: f64,
    /// Delay (s), when the member's delay was set.
    pub delay_s: Option<f64>,
    /// `J_S` (`∞` if unstable).
    pub js: f64,
    /// `J_R`.
    pub jr: f64,
    /// `J_S` with the exact delay `e^{-jωτ}` on a dense grid (the synthesis uses the Padé
    /// approximant).
    pub js_exact: f64,
    /// `J_R` with the exact delay.
    pub jr_exact: f64,
    /// Achieved disturbance-rejection bandwidth (rad/s).
    pub drb_rad_s: Option<f64>,
    /// Complementary-sensitivity bandwidth (rad/s).
    pub omega_t_rad_s: Option<f64>,
    /// Closed loop stable.
    pub stable: bool,
    /// The symmetric disk margin with the exact delay (`None`: no finite margin).
    pub disk_alpha: Option<f64>,
    /// It meets the requirement's `disk_alpha_min` (true without one).
    pub disk_ok: bool,
    /// This member sets the worst `J_S`.
    pub active_js: bool,
    /// This member sets the worst `J_R`.
    pub active_jr: bool,
}

/// The dense re-check of a gain set.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DenseCheck {
    /// Members checked.
    pub members: usize,
    /// Worst `J_S` over them (`∞` if one is unstable).
    pub worst_js: f64,
    /// Who.
    pub worst_js_member: String,
    /// Worst `J_R`.
    pub worst_jr: f64,
    /// Who.
    pub worst_jr_member: String,
    /// Who, as a member.
    #[serde(skip)]
    pub worst_jr_spec: MemberSpec,
    /// Every checked loop is stable.
    pub all_stable: bool,
    /// The worst case over the continuous ranges, searched from the grid's worst points and
    /// every corner (`None` without ranges). The worst figures above include it.
    pub search: Option<RangeSearch>,
}

/// Worst `J_S` and `J_R` over members (`∞` when one is unstable).
pub fn worst_of(members: &[MemberReport]) -> (f64, f64) {
    let js = members.iter().map(|m| if m.stable { m.js } else { f64::INFINITY }).fold(0.0, f64::max);
    let jr = members.iter().map(|m| if m.stable { m.jr } else { f64::INFINITY }).fold(0.0, f64::max);
    (js, jr)
}

/// The robust [`Outcome`] of a gain set: over the synthesis members and the dense re-check
/// together, unstable if any loop is, infeasible if any `J_R > 1` (or, with a disk-margin
/// requirement, any member's margin below it: the check's constraint includes `J_D`), met when
/// every `J_S ≤ 1`.
pub fn robust_outcome(members: &[MemberReport], check: &DenseCheck) -> Outcome {
    let (js, jr) = worst_of(members);
    if !(check.all_stable && members.iter().all(|m| m.stable)) {
        Outcome::Unstable
    } else if jr.max(check.worst_jr) > 1.0 + FEAS_TOL || members.iter().any(|m| !m.disk_ok) {
        Outcome::Infeasible
    } else if js.max(check.worst_js) > 1.0 {
        Outcome::NotMet
    } else {
        Outcome::Met
    }
}

/// The outcome of [`tune_robust`].
#[derive(Clone, Debug, PartialEq)]
pub struct RobustResult {
    /// The gains.
    pub gains: Gains,
    /// Per synthesis member (the final family, re-check additions included).
    pub members: Vec<MemberReport>,
    /// Worst `J_S` over the synthesis members.
    pub worst_js: f64,
    /// Worst `J_R` over the synthesis members.
    pub worst_jr: f64,
    /// A start met `J_R ≤ 1` with every member stable.
    pub feasible: bool,
    /// Worst `J_S ≤ 1`, worst `J_R ≤ 1 + 1e-6` and every loop stable, on the synthesis
    /// members and on the dense re-check.
    pub met: bool,
    /// The dense re-check of the final gains.
    pub check: DenseCheck,
    /// Synthesis rounds.
    pub rounds: usize,
    /// Members the re-check added.
    pub added: Vec<String>,
    /// Index of the winning start (last round).
    pub best_start: usize,
    /// Feasible starts (last round).
    pub feasible_starts: usize,
    /// Iterations of the winning start (last round).
    pub iterations: usize,
    /// Evaluations over all rounds.
    pub evaluations: usize,
    /// Why the winning start stopped.
    pub termination: Termination,
    /// The Padé order of the synthesis model at the end (raised from the family's when the
    /// exact delay's worst case exceeded `J_R ≤ 1`).
    pub pade: usize,
    /// The factor on `W_R`'s gain that the synthesis used so that the loop as the autopilot
    /// samples it meets `J_R ≤ 1` (1 when it was not needed); the figures are on the
    /// requirement's own `W_R`.
    pub wr_factor: f64,
}

impl RobustResult {
    /// The robust outcome of the final gains ([`robust_outcome`]).
    pub fn outcome(&self) -> Outcome {
        robust_outcome(&self.members, &self.check)
    }
}

/// The per-member reports of `gains` on `members` (active flags set).
pub fn member_reports(family: &Family, members: &[MemberSpec], gains: &Gains) -> Result<Vec<MemberReport>> {
    let mut out: Vec<MemberReport> = members
        .par_iter()
        .map(|m| {
            let p = family.problem(m)?;
            let a = analyze(&p, gains)?;
            Ok(MemberReport {
                label: m.label.clone(),
                gain: m.gain,
                delay_s: m.delay,
                js: a.js,
                jr: a.jr,
                js_exact: a.js_exact,
                jr_exact: a.jr_exact,
                drb_rad_s: a.metrics.drb_rad_s,
                omega_t_rad_s: a.metrics.omega_t_rad_s,
                stable: a.stable,
                disk_alpha: a.metrics.disk_alpha,
                disk_ok: a.disk_ok,
                active_js: false,
                active_jr: false,
            })
        })
        .collect::<Result<_>>()?;
    let arg =
        |f: &dyn Fn(&MemberReport) -> f64| (0..out.len()).fold(0, |b, i| if f(&out[i]) > f(&out[b]) { i } else { b });
    let (i, j) = (arg(&|r| r.js), arg(&|r| r.jr));
    if !out.is_empty() {
        out[i].active_js = true;
        out[j].active_jr = true;
    }
    Ok(out)
}

/// `(J_S, J_R)` per member.
pub type NormPairs = Vec<(f64, f64)>;

/// `J_S`, `J_R` of `gains` on every member of `members`: the worst of the certified Padé
/// norms, the exact delay's and the sampled loop's (`∞` if unstable).
fn member_norms(family: &Family, members: &[MemberSpec], gains: &Gains) -> Result<NormPairs> {
    members.par_iter().map(|m| member_figures(family, m, gains)).collect()
}

/// The dense re-check: `J_S`, `J_R` and stability on `check_samples` points per range, then
/// the worst case over the continuous ranges ([`search`], from the grid's worst points and
/// every corner); also returns the dense members and their norms.
pub fn dense_check(family: &Family, gains: &Gains) -> Result<(DenseCheck, Vec<MemberSpec>, NormPairs)> {
    dense_check_if(family, gains, |_| true)
}

/// [`dense_check`], with the range search only when `searched` says so of the grid's result.
fn dense_check_if(
    family: &Family,
    gains: &Gains,
    searched: impl Fn(&DenseCheck) -> bool,
) -> Result<(DenseCheck, Vec<MemberSpec>, NormPairs)> {
    let members = family.check_members();
    let norms = member_norms(family, &members, gains)?;
    let worst =
        |f: fn(&(f64, f64)) -> f64| (0..norms.len()).fold(0, |b, i| if f(&norms[i]) > f(&norms[b]) { i } else { b });
    let (i, j) = (worst(|v| v.0), worst(|v| v.1));
    let mut check = DenseCheck {
        members: members.len(),
        worst_js: norms[i].0,
        worst_js_member: members[i].label.clone(),
        worst_jr: norms[j].1,
        worst_jr_member: members[j].label.clone(),
        worst_jr_spec: members[j].clone(),
        all_stable: norms.iter().all(|v| v.0.is_finite()),
        search: None,
    };
    if check.all_stable && searched(&check) {
        let seeds = [members[i].clone(), members[j].clone()];
        check.search = search(family, gains, &seeds, family.ranges.check_samples)?;
    }
    if let Some(s) = &check.search {
        if s.worst_js > check.worst_js {
            check.worst_js = s.worst_js;
            check.worst_js_member = s.worst_js_member.clone();
        }
        if s.worst_jr > check.worst_jr {
            check.worst_jr = s.worst_jr;
            check.worst_jr_member = s.worst_jr_member.clone();
            check.worst_jr_spec = s.worst_jr_spec.clone();
        }
        check.all_stable &= s.all_stable;
    }
    Ok((check, members, norms))
}

/// Tunes one gain set for the whole family (see the module documentation).
pub fn tune_robust(family: &Family, opts: &TuneOptions) -> Result<RobustResult> {
    // The synthesis family (its W_R scaled and its Padé order raised as needed) and the family
    // that judges it, as given (so that `tune analyze --robust` of the gains says the same).
    let (mut synth, judge) = (family.clone(), family);
    let mut specs = family.synthesis_members();
    let mut added = Vec::new();
    let mut evaluations = 0;
    let mut round = 0;
    let mut wr_factor = 1.0f64;
    loop {
        round += 1;
        let problems: Vec<Problem> = specs.par_iter().map(|m| synth.problem(m)).collect::<Result<_>>()?;
        let ms = multistart(&problems, opts)?;
        evaluations += ms.evaluations;
        let best = &ms.starts[ms.best];
        let gains = Gains::new(family.setup.loop_.law().arch, best.result.gains)?;
        // The range search where the grid holds J_R <= 1 (where it does not, the design is re-tuned
        // or fails on the grid alone).
        let (check, dense, norms) = dense_check_if(judge, &gains, |c| c.worst_jr <= 1.0 + FEAS_TOL)?;
        let members = member_reports(judge, &specs, &gains)?;
        let (worst_js, worst_jr) = worst_of(&members);
        // Dense members that do worse than the family (or break stability) join it.
        let mut joining: Vec<MemberSpec> = Vec::new();
        if round < MAX_ROUNDS && best.feasible {
            let js_lim = worst_js * (1.0 + RECHECK_TOL);
            let jr_lim = worst_jr.max(1.0) * (1.0 + RECHECK_TOL);
            let pick = |f: fn(&(f64, f64)) -> f64, lim: f64| {
                (0..norms.len()).filter(|&k| f(&norms[k]) > lim).max_by(|&a, &b| f(&norms[a]).total_cmp(&f(&norms[b])))
            };
            let mut candidates: Vec<MemberSpec> = [pick(|v| v.0, js_lim), pick(|v| v.1, jr_lim)]
                .into_iter()
                .flatten()
                .map(|k| dense[k].clone())
                .collect();
            // The worst cases between the samples join too.
            if let Some(s) = &check.search {
                if s.worst_js > js_lim {
                    candidates.push(s.worst_js_spec.clone());
                }
                if s.worst_jr > jr_lim {
                    candidates.push(s.worst_jr_spec.clone());
                }
            }
            for m in candidates {
                if !specs.contains(&m) && !joining.contains(&m) {
                    joining.push(m);
                }
            }
        }
        // A worst case over J_R <= 1 that the synthesis family already holds on its model: by
        // the exact delay, the Padé order is raised (as `tune_exact_delay` does for one plant);
        // by the sampled loop, W_R is scaled by the measured ratio (J_R is linear in W_R).
        if joining.is_empty() && best.feasible && check.worst_jr > 1.0 + FEAS_TOL && round < MAX_ROUNDS + FIX_ROUNDS {
            let parts = super::worst_case::member_parts(judge, &check.worst_jr_spec, &gains)?;
            // The constraint: J_R, and the disk channel with a disk-margin requirement.
            let (disk_pade, disk_exact) = parts.disk.unwrap_or((0.0, 0.0));
            let pade_jr = parts.pade.map_or(f64::INFINITY, |v| v.1.max(disk_pade));
            let exact = parts.exact.1.max(disk_exact);
            if exact > pade_jr * (1.0 + FEAS_TOL)
                && exact > 1.0 + FEAS_TOL
                && synth.setup.pade < crate::lti::pade::MAX_ORDER
            {
                synth.setup.pade = (synth.setup.pade + 2).min(crate::lti::pade::MAX_ORDER);
                continue;
            }
            // J_R alone for the sampled loop's ratio (the disk channel does not scale with W_R).
            let continuous = parts.pade.map_or(f64::INFINITY, |v| v.1).max(parts.exact.1);
            if let Some(f) =
                parts.sampled.filter(|f| f.stable && f.jr > continuous && parts.pade.is_some() && continuous > 0.0)
            {
                wr_factor = (wr_factor * 1.001).max(wr_factor * f.jr / continuous * 1.002);
                synth.setup.wr = Weight::new(family.setup.wr.k * wr_factor, family.setup.wr.p, family.setup.wr.z)?;
                continue;
            }
        }
        if joining.is_empty() {
            let met = best.feasible
                && members.iter().all(|m| m.disk_ok)
                && worst_js <= 1.0
                && check.all_stable
                && check.worst_js <= 1.0
                && check.worst_jr <= 1.0 + FEAS_TOL;
            return Ok(RobustResult {
                gains,
                members,
                worst_js,
                worst_jr,
                feasible: best.feasible,
                met,
                check,
                rounds: round,
                added,
                best_start: ms.best,
                feasible_starts: ms.starts.iter().filter(|s| s.feasible).count(),
                iterations: best.result.iterations,
                evaluations,
                termination: best.result.termination,
                pade: synth.setup.pade,
                wr_factor,
            });
        }
        added.extend(joining.iter().map(|m| m.label.clone()));
        specs.extend(joining);
    }
}
