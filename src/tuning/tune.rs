//! The multi-start driver: starts spread around the heuristic design ([`super::start`]), run
//! in lockstep with duplicates pruned, the best feasible one analysed ([`super::analysis`]);
//! and [`tune_exact_delay`], which makes the result feasible on the delay and the loop that fly.

use super::analysis::{analyze, Analysis};
use super::optimizer::{LocalResult, LocalRun, SqpOptions, Termination};
use super::param::{Param, DEFAULT_BOUNDS};
use super::problem::Problem;
use super::start::nominal_gains;
use super::verdict::{Outcome, FEAS_TOL};
use crate::arch::Gains;
use crate::error::{Error, Result};
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

/// Options of [`tune`].
#[derive(Clone, Debug, PartialEq)]
pub struct TuneOptions {
    /// Number of starting points (the first is a heuristic nominal design, the others are
    /// seeded random perturbations of it).
    pub starts: usize,
    /// Seed of the random starts.
    pub seed: u64,
    /// Gains held fixed (e.g. `kd = 0` for the paper's C_L^D0).
    pub fixed: [Option<f64>; 4],
    /// Bounds `(lo, hi)` of each gain.
    pub bounds: [(f64, f64); 4],
    /// Spread of the random starts around the nominal, in decades.
    pub spread_decades: f64,
    /// Options of each local run.
    pub sqp: SqpOptions,
    /// Run the starts in parallel (the result does not depend on it).
    pub parallel: bool,
}

impl Default for TuneOptions {
    fn default() -> Self {
        TuneOptions {
            starts: 8,
            seed: 1,
            fixed: [None; 4],
            bounds: [DEFAULT_BOUNDS; 4],
            spread_decades: 1.0,
            sqp: SqpOptions::default(),
            parallel: true,
        }
    }
}

/// One local run of a multi-start.
#[derive(Clone, Debug, PartialEq)]
pub struct StartSummary {
    /// Index of the start (0 is the nominal design).
    pub index: usize,
    /// The local result.
    pub result: LocalResult,
    /// Stable and `J_R ≤ 1 + feas_tol`.
    pub feasible: bool,
    /// The start this one was stopped as a duplicate of.
    pub duplicate_of: Option<usize>,
}

/// The outcome of [`tune`].
#[derive(Clone, Debug, PartialEq)]
pub struct TuneResult {
    /// The best feasible design (or, when none is, the least infeasible one).
    pub analysis: Analysis,
    /// A feasible design was found (the search's, and for [`tune_exact_delay`] also the
    /// verdict's: [`Analysis::feasible`]).
    pub feasible: bool,
    /// Iterations of the winning start.
    pub iterations: usize,
    /// Certified evaluations over all starts.
    pub evaluations: usize,
    /// Why the winning start stopped.
    pub termination: Termination,
    /// Every start.
    pub starts: Vec<StartSummary>,
    /// The feasible start with the lowest `J_S` (ties: the lowest index), if any.
    pub best_start: Option<usize>,
    /// How many starts ended feasible.
    pub feasible_starts: usize,
    /// The factor `W_R` was scaled by so that the loop as the autopilot samples it meets
    /// `J_R ≤ 1` (1: not scaled).
    pub wr_factor: f64,
}

impl TuneResult {
    /// The outcome of the returned design: [`Analysis::outcome`], except that a search that
    /// found no feasible start (by the optimiser's tighter `SqpOptions::feas_tol`, or failing
    /// the exact-delay check) is never better than infeasible.
    pub fn outcome(&self) -> Outcome {
        match self.analysis.outcome() {
            Outcome::Met | Outcome::NotMet if !self.feasible => Outcome::Infeasible,
            o => o,
        }
    }
}

/// Two starts closer than this in every log gain (about 5 %) are heading for the same minimum.
const DUPLICATE_RADIUS: f64 = 0.05;

/// Stops every running start that is a duplicate of a lower-index start (see [`tune`]).
fn prune_duplicates(runs: &mut [LocalRun], duplicate_of: &mut [Option<usize>]) {
    for j in 1..runs.len() {
        if runs[j].finished() {
            continue;
        }
        let twin = (0..j).find(|&i| {
            duplicate_of[i].is_none()
                && runs[i].merit().is_finite()
                // Strictly worse: two starts that have converged together both finish.
                && runs[j].merit() > runs[i].merit() * (1.0 + 1e-6)
                && runs[i].x().iter().zip(runs[j].x()).all(|(a, b)| (a - b).abs() < DUPLICATE_RADIUS)
        });
        if let Some(i) = twin {
            duplicate_of[j] = Some(i);
            runs[j].terminate(Termination::Duplicate);
        }
    }
}

/// [`tune`], made feasible on the delay that flies. While the design's `J_R` with the exact
/// delay exceeds `1 + FEAS_TOL` although it meets the constraint on its Padé model, the Padé
/// order is raised by two (up to 10) and the tuning repeated: the synthesis model then holds
/// the exact delay's phase further out, where the `J_R` peak sits. Returns the problem
/// actually used when its order changed (its `pade` is the order to report), and the result,
/// whose `feasible` also requires the exact-delay `J_R ≤ 1 + FEAS_TOL`.
pub fn tune_exact_delay(problem: &Problem, opts: &TuneOptions) -> Result<(Option<Problem>, TuneResult)> {
    let mut res = tune(problem, opts)?;
    let mut used: Option<Problem> = None;
    let exact_ok = |r: &TuneResult| r.analysis.exact_delay_ok() && r.analysis.disk_ok;
    while res.feasible && !exact_ok(&res) && problem.plant.delay() > 0.0 {
        let q = used.as_ref().map_or(problem.pade, |p| p.pade);
        if q >= crate::lti::pade::MAX_ORDER {
            break;
        }
        let next = problem.rebuilt((q + 2).min(crate::lti::pade::MAX_ORDER), problem.wr)?;
        res = tune(&next, opts)?;
        used = Some(next);
    }
    let base = used.clone().unwrap_or_else(|| problem.clone());
    // The loop as the autopilot samples it: while it misses J_R <= 1 where the continuous loop
    // meets it, tune again with W_R scaled up by the measured ratio of the two (J_R is linear
    // in W_R's gain), and report the figures on the requirement's own W_R.
    let mut factor = 1.0f64;
    for _ in 0..SAMPLED_RETUNES {
        let a = &res.analysis;
        let Some(f) = a.sampled else { break };
        if !res.feasible || !exact_ok(&res) || (f.stable && f.jr <= 1.0 + FEAS_TOL) {
            break;
        }
        let ratio = if f.stable && a.jr > 0.0 { f.jr / a.jr } else { 1.25 * factor };
        factor = (factor * 1.001).max(ratio * 1.002);
        let wr = crate::weights::Weight::new(base.wr.k * factor, base.wr.p, base.wr.z)?;
        let mut r = tune(&base.rebuilt(base.pade, wr)?, opts)?;
        r.analysis = analyze(&base, &r.analysis.gains)?;
        r.wr_factor = factor;
        res = r;
    }
    // Feasible as the verdict has it: on the exact delay and as sampled too.
    res.feasible &= res.analysis.feasible();
    Ok((used, res))
}

/// How many times [`tune_exact_delay`] tightens `W_R` for the sampled loop.
pub const SAMPLED_RETUNES: usize = 5;

/// Tunes the gains: multi-start SQP, best feasible start wins (ties: lowest index). The
/// result is the same for the same inputs whether or not the starts run in parallel.
pub fn tune(problem: &Problem, opts: &TuneOptions) -> Result<TuneResult> {
    let ms = multistart(std::slice::from_ref(problem), opts)?;
    let best = &ms.starts[ms.best];
    let gains = Gains::new(problem.law.arch, best.result.gains)?;
    let analysis = analyze(problem, &gains)?;
    let best_start = ms
        .starts
        .iter()
        .filter(|s| s.feasible)
        .min_by(|a, b| a.result.js.total_cmp(&b.result.js).then(a.index.cmp(&b.index)))
        .map(|s| s.index);
    let feasible_starts = ms.starts.iter().filter(|s| s.feasible).count();
    Ok(TuneResult {
        analysis,
        feasible: best.feasible,
        iterations: best.result.iterations,
        evaluations: ms.evaluations,
        termination: best.result.termination,
        starts: ms.starts,
        best_start,
        feasible_starts,
        wr_factor: 1.0,
    })
}

/// The outcome of [`multistart`].
#[derive(Clone, Debug, PartialEq)]
pub struct MultiStart {
    /// Index of the winning start in `starts`.
    pub best: usize,
    /// Every start.
    pub starts: Vec<StartSummary>,
    /// Evaluations over all starts.
    pub evaluations: usize,
}

/// The multi-start SQP on a family of members sharing the law and the weights (worst case
/// over the members; one member is the ordinary problem). The starts are spread around the
/// heuristic design of the first member. The best feasible start wins (ties: lowest index),
/// else the least infeasible one.
pub fn multistart(members: &[Problem], opts: &TuneOptions) -> Result<MultiStart> {
    opts.sqp.validate()?;
    if opts.starts == 0 {
        return Err(Error::InvalidArgument("at least one start is needed".into()));
    }
    let Some(problem) = members.first() else {
        return Err(Error::InvalidArgument("a family needs at least one member".into()));
    };
    let param = Param::new(opts.fixed, opts.bounds)?;
    let mut nominal = nominal_gains(problem);
    for i in 0..4 {
        if let Some(v) = opts.fixed[i] {
            nominal[i] = v;
        } else {
            nominal[i] = nominal[i].clamp(opts.bounds[i].0, opts.bounds[i].1);
        }
    }
    let x_nom = param.x_of(&nominal);
    let spread = opts.spread_decades * std::f64::consts::LN_10;
    let starts: Vec<Vec<f64>> = (0..opts.starts)
        .map(|k| {
            if k == 0 {
                return x_nom.clone();
            }
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
            rng.set_stream(k as u64);
            x_nom.iter().map(|&v| v + spread * (2.0 * rng.random::<f64>() - 1.0)).collect()
        })
        .collect();
    // The starts advance in lockstep, one SQP iteration per round; between rounds a start
    // that has come within `DUPLICATE_RADIUS` (in every log gain) of a lower-index start with
    // a better merit is stopped: it is heading for the same local minimum. The
    // decisions depend only on the iterates, never on timing, so the result does not depend
    // on the thread count.
    let mut runs: Vec<LocalRun> = if opts.parallel {
        starts.par_iter().map(|x0| LocalRun::new(members, &param, x0, &opts.sqp)).collect()
    } else {
        starts.iter().map(|x0| LocalRun::new(members, &param, x0, &opts.sqp)).collect()
    };
    let mut duplicate_of: Vec<Option<usize>> = vec![None; runs.len()];
    loop {
        if opts.parallel {
            runs.par_iter_mut().for_each(|r| {
                r.step();
            });
        } else {
            runs.iter_mut().for_each(|r| {
                r.step();
            });
        }
        prune_duplicates(&mut runs, &mut duplicate_of);
        if runs.iter().all(|r| r.finished()) {
            break;
        }
    }
    let summaries: Vec<StartSummary> = runs
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let result = r.result();
            let feasible = result.js.is_finite() && result.jr <= 1.0 + FEAS_TOL;
            StartSummary { index: k, result, feasible, duplicate_of: duplicate_of[k] }
        })
        .collect();
    let evaluations = summaries.iter().map(|s| s.result.evaluations).sum();
    let best = summaries
        .iter()
        .filter(|s| s.feasible)
        .min_by(|a, b| a.result.js.total_cmp(&b.result.js).then(a.index.cmp(&b.index)))
        .or_else(|| {
            summaries
                .iter()
                .filter(|s| s.result.js.is_finite())
                .min_by(|a, b| a.result.jr.total_cmp(&b.result.jr).then(a.index.cmp(&b.index)))
        })
        .map_or(0, |s| s.index);
    Ok(MultiStart { best, starts: summaries, evaluations })
}
