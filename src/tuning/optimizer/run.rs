//! One local run: the SQP state machine (iterate, accept on the exact penalty, terminate).

use super::*;
use crate::tuning::param::Param;
use crate::tuning::problem::{Channel, Peak, Problem};
use nalgebra::DMatrix;

/// Runs the SQP method from `x0` (logarithms of the free gains) on a family of members (one
/// problem: a slice of one).
pub fn run_local(members: &[Problem], param: &Param, x0: &[f64], opts: &SqpOptions) -> LocalResult {
    let mut run = LocalRun::new(members, param, x0, opts);
    while run.step() {}
    run.result()
}

/// One SQP run as a resumable state machine: [`LocalRun::step`] performs one iteration, so
/// several starts can advance in lockstep and be compared between iterations.
pub struct LocalRun<'a> {
    pub(super) rn: Runner<'a>,
    pub(super) opts: &'a SqpOptions,
    pub(super) x: Vec<f64>,
    pub(super) pt: Point,
    pub(super) b: DMatrix<f64>,
    pub(super) active: Vec<Active>,
    pub(super) mu: f64,
    pub(super) radius: f64,
    pub(super) history: Vec<f64>,
    // An infeasible run that would stop raises the penalty tenfold (an exact penalty restores
    // feasibility once μ exceeds the multiplier) and gets a fresh budget, a few times.
    pub(super) budget: usize,
    pub(super) escalations: usize,
    pub(super) sqp_iterations: usize,
    pub(super) iterations: usize,
    pub(super) trace: Vec<TraceRow>,
    pub(super) done: Option<Termination>,
}

impl<'a> LocalRun<'a> {
    /// Evaluates the start (stabilising it first if its closed loop is unstable).
    ///
    /// # Panics
    /// If `members` is empty.
    pub fn new(members: &'a [Problem], param: &'a Param, x0: &[f64], opts: &'a SqpOptions) -> Self {
        assert!(!members.is_empty(), "a family needs a member");
        let resp = members.iter().map(|p| p.response()).collect();
        let mut rn = Runner { members, param, resp, evaluations: 0 };
        let m = param.dim();
        let mut iterations = 0;
        let mut x: Vec<f64> = x0.iter().enumerate().map(|(k, &v)| v.clamp(param.lo()[k], param.hi()[k])).collect();
        let mut pt = rn.evaluate(&x, None);
        let mut done = None;
        if !pt.js.is_finite() {
            match rn.stabilise(&x, &mut iterations) {
                Some(xs) => {
                    x = xs;
                    pt = rn.evaluate(&x, None);
                    if !pt.js.is_finite() {
                        done = Some(Termination::NotStabilised);
                    }
                }
                None => done = Some(Termination::NotStabilised),
            }
        }
        LocalRun {
            rn,
            opts,
            x,
            pt,
            b: DMatrix::<f64>::identity(m, m),
            active: Vec::new(),
            mu: opts.initial_penalty,
            radius: opts.initial_radius,
            history: Vec::new(),
            budget: opts.max_iter,
            escalations: 0,
            sqp_iterations: 0,
            iterations,
            trace: Vec::new(),
            done,
        }
    }

    /// The current iterate (log gains).
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// The exact-penalty merit `J_S + μ max(0, J_R − 1)` at the current iterate.
    pub fn merit(&self) -> f64 {
        self.pt.js + self.mu * (self.pt.jr - 1.0).max(0.0)
    }

    /// Whether the run has stopped.
    pub fn finished(&self) -> bool {
        self.done.is_some()
    }

    /// Stops the run from outside (e.g. a duplicate of a better start).
    pub fn terminate(&mut self, why: Termination) {
        if self.done.is_none() {
            self.done = Some(why);
        }
    }

    pub(super) fn stop(&mut self, why: Termination) {
        self.done = Some(why);
    }

    /// The outcome so far.
    pub fn result(&self) -> LocalResult {
        let ws = self.pt.worst(Channel::Sensitivity);
        let wr = self.pt.worst(Channel::Control);
        LocalResult {
            gains: self.pt.gains,
            js: self.pt.js,
            jr: self.pt.jr,
            js_peak: ws.and_then(|w| w.1.js_peak),
            jr_peak: wr.and_then(|w| w.1.jr_peak),
            js_member: ws.map_or(0, |w| w.0),
            jr_member: wr.map_or(0, |w| w.0),
            iterations: self.iterations,
            evaluations: self.rn.evaluations,
            termination: self.done.unwrap_or(Termination::MaxIterations),
            trace: self.trace.clone(),
        }
    }

    /// One SQP iteration; returns whether the run goes on.
    pub fn step(&mut self) -> bool {
        if self.done.is_none() {
            if self.sqp_iterations < self.budget {
                self.iterate();
            } else {
                self.done = Some(Termination::MaxIterations);
            }
        }
        self.done.is_none()
    }

    pub(super) fn iterate(&mut self) {
        let (members, param, opts) = (self.rn.members, self.rn.param, self.opts);
        let m = param.dim();
        self.sqp_iterations += 1;
        self.iterations += 1;
        if !self.active.is_empty() {
            self.b = lagrangian_hessian(members, param, &mut self.rn.resp, &self.x, &self.active);
        }
        // --- Tangent program ------------------------------------------------------------
        let ns = self.pt.s_peaks.len();
        let nr = self.pt.r_peaks.len();
        let s_vals: Vec<f64> = self.pt.s_peaks.iter().map(|p| p.value).collect();
        let r_vals: Vec<f64> = self.pt.r_peaks.iter().map(|p| p.value).collect();
        let tp = Tangent { param, pt: &self.pt, x: &self.x, b: &self.b, mu: self.mu, radius: self.radius };
        let sol = match tp.solve(&s_vals, &r_vals) {
            Ok(s) => s,
            Err(_) => return self.stop(Termination::NoProgress),
        };
        let d: Vec<f64> = (0..m).map(|k| sol.x[k]).collect();
        let (t, r) = (sol.x[m], sol.x[m + 1].max(0.0));
        let s_mult: Vec<Active> = self
            .pt
            .s_peaks
            .iter()
            .zip(&sol.multipliers[..ns])
            .map(|(p, &l)| (p.member, p.channel, p.omega, l))
            .collect();
        let r_mult: Vec<Active> = self
            .pt
            .r_peaks
            .iter()
            .zip(&sol.multipliers[ns..ns + nr])
            .map(|(p, &l)| (p.member, p.channel, p.omega, l))
            .collect();
        let nu: f64 = r_mult.iter().map(|v| v.3).sum();
        let phi = |js: f64, jr: f64, mu: f64| js + mu * (jr - 1.0).max(0.0);
        let phi0 = phi(self.pt.js, self.pt.jr, self.mu);
        // The model's value at d: max over the linearised S peaks, plus the penalty.
        let model = t + self.mu * r;
        let pred = phi0 - model;
        let dnorm = d.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
        let feasible = self.pt.jr <= 1.0 + opts.feas_tol;
        self.history.push(phi0);
        let stalled = self.history.len() > 5 && self.history[self.history.len() - 6] - phi0 <= opts.stall_tol * phi0;
        let stuck = pred <= opts.tol * phi0.max(1.0) || dnorm < opts.step_tol || stalled;
        if !feasible && stuck && self.escalate(self.radius.max(1.0)) {
            return;
        }
        if feasible && pred <= opts.tol * phi0.max(1.0) {
            return self.stop(Termination::Converged);
        }
        if dnorm < opts.step_tol {
            return self.stop(Termination::StepTolerance);
        }
        if feasible && stalled {
            return self.stop(Termination::Stalled);
        }
        // --- Line search on the exact penalty, with a second-order correction ------------
        let mut alpha = 1.0;
        let mut accepted: Option<Point> = None;
        let clamp = |v: Vec<f64>| -> Vec<f64> {
            v.iter().enumerate().map(|(k, &z)| z.clamp(param.lo()[k], param.hi()[k])).collect()
        };
        for attempt in 0..opts.max_backtracks {
            let xt = clamp((0..m).map(|k| self.x[k] + alpha * d[k]).collect());
            let target = phi0 - opts.armijo * alpha * pred.max(0.0);
            // The grid maxima bound the norms from below, so a trial they already reject is
            // rejected without certified norms (unless it is the full step, whose peaks the
            // second-order correction needs).
            let gt = param.gains(&xt);
            let gx = members
                .iter()
                .map(|p| p.grid_norms(&gt))
                .fold((0.0, 0.0), |a, b| (f64::max(a.0, b.0), f64::max(a.1, b.1)));
            if attempt > 0 && phi(gx.0, gx.1, self.mu) > target {
                alpha *= 0.5;
                continue;
            }
            let mut trial = self.rn.evaluate_norms(&xt, Some(&self.pt));
            let ft = phi(trial.js, trial.jr, self.mu);
            if ft.is_finite() && ft <= target {
                self.rn.add_peaks(&mut trial);
                accepted = Some(trial);
                break;
            }
            if attempt == 0 && trial.js.is_finite() {
                self.rn.add_peaks(&mut trial);
                // The full step was rejected: the peaks' curvature moved them off their
                // linearisation (the Maratos effect of exact penalties). Re-solve the tangent
                // program with the peak values seen at the trial point, shifted back by the
                // linear change, and try that corrected step once.
                let shift = |list: &[Peak], seen: &[Peak], rn: &mut Runner| -> Vec<f64> {
                    list.iter()
                        .map(|p| {
                            let v = match nearest(seen, p.member, p.omega) {
                                Some(q) => q.value,
                                None => members[p.member].peak_value(
                                    &mut rn.resp[p.member],
                                    p.channel,
                                    &trial.gains,
                                    p.omega,
                                ),
                            };
                            let gx = param.chain(&self.pt.gains, &p.grad);
                            v - (0..m).map(|k| gx[k] * d[k]).sum::<f64>()
                        })
                        .collect()
                };
                let sv = shift(&self.pt.s_peaks, &trial.s_peaks, &mut self.rn);
                let rv = shift(&self.pt.r_peaks, &trial.r_peaks, &mut self.rn);
                let tp = Tangent { param, pt: &self.pt, x: &self.x, b: &self.b, mu: self.mu, radius: self.radius };
                if let Ok(soc) = tp.solve(&sv, &rv) {
                    let xs = clamp((0..m).map(|k| self.x[k] + soc.x[k]).collect());
                    let mut t2 = self.rn.evaluate_norms(&xs, Some(&self.pt));
                    let f2 = phi(t2.js, t2.jr, self.mu);
                    if f2.is_finite() && f2 <= phi0 - opts.armijo * pred.max(0.0) {
                        self.rn.add_peaks(&mut t2);
                        accepted = Some(t2);
                        break;
                    }
                }
            }
            alpha *= 0.5;
        }
        self.trace.push(TraceRow {
            merit: phi0,
            js: self.pt.js,
            jr: self.pt.jr,
            predicted: pred,
            step: dnorm,
            alpha: if accepted.is_some() { alpha } else { 0.0 },
            mu: self.mu,
        });
        let Some(next) = accepted else {
            self.radius = 0.25 * dnorm;
            if self.radius < opts.min_radius {
                if self.pt.jr > 1.0 + opts.feas_tol && self.escalate(1.0) {
                    return;
                }
                return self.stop(Termination::NoProgress);
            }
            return;
        };
        // --- Trust radius and penalty -----------------------------------------------------
        self.radius = if alpha == 1.0 {
            if dnorm >= 0.9 * self.radius {
                (2.0 * self.radius).min(opts.max_radius)
            } else {
                self.radius
            }
        } else {
            (alpha * dnorm).max(0.5 * self.radius).max(1e-6)
        };
        if nu + 0.1 > self.mu {
            self.mu = 2.0 * nu + 0.1;
        }
        if self.pt.jr > 1.0 + opts.feas_tol && next.jr > self.pt.jr {
            // The step traded feasibility for J_S: the penalty is too weak.
            self.mu *= 2.0;
        }
        self.active = s_mult.iter().chain(&r_mult).copied().filter(|a| a.3 > opts.multiplier_tol).collect();
        self.x = next.x.clone();
        self.pt = next;
    }

    /// A penalty escalation for an infeasible run that has stopped making progress: `μ` grows
    /// by the escalation factor, the trust radius is set to `radius`, and the run gets half its
    /// iteration budget again. False when the escalations are used up.
    fn escalate(&mut self, radius: f64) -> bool {
        if self.escalations >= self.opts.max_escalations {
            return false;
        }
        self.escalations += 1;
        self.mu *= self.opts.escalation_factor;
        self.radius = radius;
        self.history.clear();
        self.budget = self.sqp_iterations + self.opts.max_iter / 2;
        true
    }
}
