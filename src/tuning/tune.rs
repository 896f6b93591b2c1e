//! Multi-start synthesis and the analysis of a gain set.

use super::optimizer::{LocalResult, LocalRun, SqpOptions, Termination};
use super::param::{Param, DEFAULT_BOUNDS};
use super::problem::Problem;
use crate::arch::{Arch, Gains};
use crate::error::{Error, Result};
use crate::linalg::C64;
use crate::loops::sampled::SampledFigures;
use crate::metrics::{metrics, Metrics, PoleInfo};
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

impl Analysis {
    /// The design's [`Outcome`].
    pub fn outcome(&self) -> Outcome {
        if !self.stable || self.sampled.is_some_and(|f| !f.stable) {
            Outcome::Unstable
        } else if !self.feasible() {
            Outcome::Infeasible
        } else if self.js <= 1.0 {
            Outcome::Met
        } else {
            Outcome::NotMet
        }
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

    /// Stable, `J_R ≤ 1 + FEAS_TOL` on the Padé model, with the exact delay and in the loop as
    /// the autopilot samples it, and the disk margin (when required) kept: a design that may fly.
    pub fn feasible(&self) -> bool {
        self.stable
            && self.jr <= 1.0 + FEAS_TOL
            && (!self.jr_exact.is_finite() || self.jr_exact <= 1.0 + FEAS_TOL)
            && self.disk_ok
            && self.sampled_ok()
    }

    /// The loop as sampled (when checked) is stable with `J_R ≤ 1 + FEAS_TOL`.
    pub fn sampled_ok(&self) -> bool {
        self.sampled.is_none_or(|f| f.stable && f.jr <= 1.0 + FEAS_TOL)
    }
}

/// The outcome of [`tune`].
#[derive(Clone, Debug, PartialEq)]
pub struct TuneResult {
    /// The best feasible design (or, when none is, the least infeasible one).
    pub analysis: Analysis,
    /// A feasible (stable, `J_R ≤ 1 + 1e-6`) design was found.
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

/// Frequency where `|W_S⁻¹(jω)| = −3 dB`, the bandwidth a requirement asks for.
pub fn requested_bandwidth(problem: &Problem) -> f64 {
    let target = crate::weights::db_to_mag(-3.0);
    let f = |w: f64| 1.0 / problem.ws.mag(w) - target;
    let (mut a, mut b) = (problem.ws.p.min(problem.ws.z) * 1e-3, problem.ws.p.max(problem.ws.z) * 1e3);
    if f(a) * f(b) > 0.0 {
        return problem.ws.z;
    }
    for _ in 0..200 {
        let m = (a * b).sqrt();
        if f(m) * f(a) > 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    (a * b).sqrt()
}

/// A heuristic first design: outer bandwidth near the requested ω_DRB, rate loop four times
/// faster, integral actions an octave below their loops.
pub fn nominal_gains(problem: &Problem) -> [f64; 4] {
    heuristic_gains(problem, requested_bandwidth(problem), 4.0)
}

/// The heuristic design of [`nominal_gains`] for an outer bandwidth `wb` (rad/s) and a rate
/// loop `ratio` times faster; the stability phase on measured data searches over both.
pub fn heuristic_gains(problem: &Problem, wb: f64, ratio: f64) -> [f64; 4] {
    let kr = 1.5 * wb;
    let wi = ratio * kr;
    let g = problem.plant.rate_response(wi).norm().max(1e-300);
    let kq = 0.7 / g;
    match problem.law.arch {
        Arch::Cascade => [kq, kq * kr / 2.0, 0.2 * kq / wi, kr],
        Arch::Pi => {
            let ki = wb / 2.0;
            [kq * kr, kq, ki, kq * wi / (5.0 * ki)]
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
    let sampled_ok = sampled.is_none_or(|f| f.stable && f.jr <= 1.0 + FEAS_TOL);
    Ok(Analysis {
        gains: *gains,
        js,
        jr,
        js_peak_rad_s: n.js.peak_rad_s,
        jr_peak_rad_s: n.jr.peak_rad_s,
        js_exact,
        jr_exact,
        stable,
        // Met on the delay that flies as well as on its Padé model.
        met: stable
            && jr <= 1.0 + FEAS_TOL
            && (!jr_exact.is_finite() || jr_exact <= 1.0 + FEAS_TOL)
            && disk_ok
            && sampled_ok
            && js <= 1.0,
        disk_ok,
        metrics: m,
        poles,
        axis_pole: n.axis_pole,
        sampled,
    })
}

/// The feasibility tolerance on `J_R`: a design is feasible when `J_R ≤ 1 + FEAS_TOL`.
pub const FEAS_TOL: f64 = 1e-6;

/// [`tune`], made feasible on the delay that flies. While the design's `J_R` with the exact
/// delay exceeds `1 + FEAS_TOL` although it meets the constraint on its Padé model, the Padé
/// order is raised by two (up to 10) and the tuning repeated: the synthesis model then holds
/// the exact delay's phase further out, where the `J_R` peak sits. Returns the problem
/// actually used when its order changed (its `pade` is the order to report), and the result,
/// whose `feasible` also requires the exact-delay `J_R ≤ 1 + FEAS_TOL`.
pub fn tune_exact_delay(problem: &Problem, opts: &TuneOptions) -> Result<(Option<Problem>, TuneResult)> {
    let mut res = tune(problem, opts)?;
    let mut used: Option<Problem> = None;
    let exact_ok = |r: &TuneResult| {
        (!r.analysis.jr_exact.is_finite() || r.analysis.jr_exact <= 1.0 + FEAS_TOL) && r.analysis.disk_ok
    };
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
    if !exact_ok(&res) || !res.analysis.sampled_ok() {
        res.feasible = false;
    }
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
