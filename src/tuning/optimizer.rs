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
//! with `B` a damped-BFGS approximation of the Hessian of the Lagrangian (multipliers from the
//! QP, peaks tracked from one iterate to the next). Steps are accepted on the exact penalty
//! `φ = J_S + μ max(0, J_R − 1)` computed with certified H∞ norms (an unstable trial point has
//! `φ = ∞` and is rejected, so stability is kept along the path); `μ` grows with the QP's
//! multipliers. A start that is not stabilising first goes through a stability phase that
//! minimises the spectral abscissa of the closed loop.

use super::param::Param;
use super::problem::{Channel, Norms, Peak, Problem};
use super::qp::solve_qp;
use super::AngleResponse;
use crate::norm::refine_peak_tol;
use nalgebra::{DMatrix, DVector};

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
        }
    }
}

/// Options of one local run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SqpOptions {
    /// Iteration cap.
    pub max_iter: usize,
    /// Relative tolerance on the predicted decrease.
    pub tol: f64,
    /// Relative tolerance on `J_R ≤ 1` for feasibility.
    pub feas_tol: f64,
    /// Relative decrease over five iterations below which the run has stalled.
    pub stall_tol: f64,
}

impl Default for SqpOptions {
    fn default() -> Self {
        SqpOptions { max_iter: 80, tol: 1e-9, feas_tol: 1e-7, stall_tol: 1e-5 }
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
    /// Peak frequency of `J_S` (`None`: ω → ∞).
    pub js_peak: Option<f64>,
    /// Peak frequency of `J_R`.
    pub jr_peak: Option<f64>,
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

struct Point {
    x: Vec<f64>,
    gains: [f64; 4],
    js: f64,
    jr: f64,
    js_peak: Option<f64>,
    jr_peak: Option<f64>,
    s_peaks: Vec<Peak>,
    r_peaks: Vec<Peak>,
}

struct Runner<'a> {
    problem: &'a Problem,
    param: &'a Param,
    resp: AngleResponse,
    evaluations: usize,
}

impl Runner<'_> {
    fn evaluate(&mut self, x: &[f64], hints: Option<&Point>) -> Point {
        let gains = self.param.gains(x);
        self.evaluations += 1;
        let (hs, hr): (Vec<f64>, Vec<f64>) = match hints {
            Some(p) => (p.s_peaks.iter().map(|q| q.omega).collect(), p.r_peaks.iter().map(|q| q.omega).collect()),
            None => (Vec::new(), Vec::new()),
        };
        let norms: Option<Norms> = self.problem.norms(&gains, &hs, &hr).ok();
        let Some(n) = norms.filter(|n| n.stable()) else {
            return Point {
                x: x.to_vec(),
                gains,
                js: f64::INFINITY,
                jr: f64::INFINITY,
                js_peak: None,
                jr_peak: None,
                s_peaks: Vec::new(),
                r_peaks: Vec::new(),
            };
        };
        let (js, jr) = (n.js.value, n.jr.value);
        let s_peaks =
            self.problem.peaks(&mut self.resp, Channel::Sensitivity, &gains, Some(n.js.peak_rad_s), 0.5 * js, 8);
        let r_peaks = self.problem.peaks(
            &mut self.resp,
            Channel::Control,
            &gains,
            Some(n.jr.peak_rad_s),
            0.5_f64.min(0.5 * jr),
            8,
        );
        Point { x: x.to_vec(), gains, js, jr, js_peak: n.js.peak_rad_s, jr_peak: n.jr.peak_rad_s, s_peaks, r_peaks }
    }

    fn spectral_abscissa(&mut self, x: &[f64]) -> f64 {
        let g = self.param.gains(x);
        self.problem.closed_loop(&g).and_then(|cl| cl.spectral_abscissa()).unwrap_or(f64::INFINITY)
    }

    /// Minimises the closed-loop spectral abscissa (BFGS, central differences) until the loop is
    /// stable; returns the stabilised `x` or `None`.
    fn stabilise(&mut self, x0: &[f64], iterations: &mut usize) -> Option<Vec<f64>> {
        let m = x0.len();
        let mut x = x0.to_vec();
        let mut fx = self.spectral_abscissa(&x);
        let target = |f: f64| f < 0.0;
        let grad = |me: &mut Self, x: &[f64]| -> Vec<f64> {
            (0..m)
                .map(|k| {
                    let h = 1e-6;
                    let (mut a, mut b) = (x.to_vec(), x.to_vec());
                    a[k] += h;
                    b[k] -= h;
                    (me.spectral_abscissa(&a) - me.spectral_abscissa(&b)) / (2.0 * h)
                })
                .collect()
        };
        let mut h = DMatrix::<f64>::identity(m, m); // inverse Hessian
        let mut g = grad(self, &x);
        for _ in 0..200 {
            if target(fx) {
                // A little margin makes the first H∞ evaluations well conditioned.
                return Some(x);
            }
            *iterations += 1;
            let gv = DVector::from_vec(g.clone());
            let mut d = -(&h * &gv);
            if d.dot(&gv) >= 0.0 {
                h = DMatrix::identity(m, m);
                d = -gv.clone();
            }
            let dn = d.amax();
            if dn > 1.0 {
                d /= dn;
            }
            let mut alpha = 1.0;
            let mut accepted = None;
            for _ in 0..30 {
                let xt: Vec<f64> =
                    (0..m).map(|k| (x[k] + alpha * d[k]).clamp(self.param.lo()[k], self.param.hi()[k])).collect();
                let ft = self.spectral_abscissa(&xt);
                if ft < fx - 1e-4 * alpha * (-d.dot(&gv)).max(0.0) {
                    accepted = Some((xt, ft));
                    break;
                }
                alpha *= 0.5;
            }
            let (xn, fnew) = accepted?;
            let gn = grad(self, &xn);
            let s = DVector::from_iterator(m, (0..m).map(|k| xn[k] - x[k]));
            let y = DVector::from_iterator(m, (0..m).map(|k| gn[k] - g[k]));
            let sy = s.dot(&y);
            if sy > 1e-12 {
                let rho = 1.0 / sy;
                let i = DMatrix::<f64>::identity(m, m);
                let a = &i - &s * y.transpose() * rho;
                h = &a * &h * a.transpose() + &s * s.transpose() * rho;
            }
            x = xn;
            fx = fnew;
            g = gn;
        }
        target(fx).then_some(x)
    }
}

/// A peak of the Lagrangian: channel, frequency, multiplier.
type Active = (Channel, f64, f64);

/// `∇_x Σ λ_i f_i(x)`, each `f_i` the local maximum of its channel tracked from `ω_i` (a narrow
/// Brent search around it), or the value at `ω_i` itself for a peak at the end of the axis.
fn lagrangian_gradient(
    problem: &Problem,
    param: &Param,
    resp: &mut AngleResponse,
    x: &[f64],
    active: &[Active],
) -> Vec<f64> {
    let m = param.dim();
    let gains = param.gains(x);
    let top = problem.grid()[problem.grid().len() - 1];
    let mut g = vec![0.0; m];
    for &(ch, omega, lam) in active {
        let w = if omega >= top {
            omega
        } else {
            let (w, _, _) = refine_peak_tol(|w| problem.peak_value(resp, ch, &gains, w), omega, 1e-3, 1e-5);
            w
        };
        let pk = problem.peak_at(resp, ch, &gains, w);
        let gx = param.chain(&gains, &pk.grad);
        for k in 0..m {
            g[k] += lam * gx[k];
        }
    }
    g
}

/// The Hessian of the Lagrangian by central differences of its analytic gradient, made
/// positive definite by lifting its eigenvalues (Newton-type SQP for minimax problems).
fn lagrangian_hessian(
    problem: &Problem,
    param: &Param,
    resp: &mut AngleResponse,
    x: &[f64],
    active: &[Active],
) -> DMatrix<f64> {
    let m = param.dim();
    let h = 1e-4;
    let mut hm = DMatrix::<f64>::zeros(m, m);
    for l in 0..m {
        let (mut a, mut b) = (x.to_vec(), x.to_vec());
        a[l] += h;
        b[l] -= h;
        let ga = lagrangian_gradient(problem, param, resp, &a, active);
        let gb = lagrangian_gradient(problem, param, resp, &b, active);
        for k in 0..m {
            hm[(k, l)] = (ga[k] - gb[k]) / (2.0 * h);
        }
    }
    let sym = (&hm + hm.transpose()) * 0.5;
    let eig = sym.symmetric_eigen();
    let top = eig.eigenvalues.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
    let floor = (1e-3 * top).max(1e-4);
    let lifted = eig.eigenvalues.map(|v| v.max(floor));
    &eig.eigenvectors * DMatrix::from_diagonal(&lifted) * eig.eigenvectors.transpose()
}

/// The tangent program at one iterate (see the module documentation).
struct Tangent<'a> {
    param: &'a Param,
    pt: &'a Point,
    x: &'a [f64],
    b: &'a DMatrix<f64>,
    mu: f64,
    radius: f64,
}

impl Tangent<'_> {
    /// Solves it with the given constant terms of the S and R peaks (their values at the
    /// iterate, or shifted values for a second-order correction).
    fn solve(&self, s_vals: &[f64], r_vals: &[f64]) -> Result<super::qp::QpSolution, super::qp::QpError> {
        let (param, pt, x, m) = (self.param, self.pt, self.x, self.param.dim());
        let (ns, nr) = (pt.s_peaks.len(), pt.r_peaks.len());
        let nv = m + 2; // d, t, r
        let nc = ns + nr + 1 + 2 * m;
        let eps_reg = 1e-7;
        let mut g = DMatrix::<f64>::zeros(nv, nv);
        g.view_mut((0, 0), (m, m)).copy_from(self.b);
        g[(m, m)] = eps_reg;
        g[(m + 1, m + 1)] = eps_reg;
        let mut c = DVector::<f64>::zeros(nv);
        c[m] = 1.0;
        c[m + 1] = self.mu;
        let mut a = DMatrix::<f64>::zeros(nv, nc);
        let mut bb = DVector::<f64>::zeros(nc);
        let mut col = 0;
        for (p, &v) in pt.s_peaks.iter().zip(s_vals) {
            let gx = param.chain(&pt.gains, &p.grad);
            for k in 0..m {
                a[(k, col)] = -gx[k];
            }
            a[(m, col)] = 1.0;
            bb[col] = v;
            col += 1;
        }
        for (p, &v) in pt.r_peaks.iter().zip(r_vals) {
            let gx = param.chain(&pt.gains, &p.grad);
            for k in 0..m {
                a[(k, col)] = -gx[k];
            }
            a[(m + 1, col)] = 1.0;
            bb[col] = v - 1.0;
            col += 1;
        }
        a[(m + 1, col)] = 1.0; // r ≥ 0
        col += 1;
        for k in 0..m {
            let lo = (param.lo()[k] - x[k]).max(-self.radius);
            let hi = (param.hi()[k] - x[k]).min(self.radius);
            a[(k, col)] = 1.0;
            bb[col] = lo;
            a[(k, col + 1)] = -1.0;
            bb[col + 1] = -hi;
            col += 2;
        }
        solve_qp(&g, &c, &a, &bb)
    }
}

/// The peak of `list` nearest to `omega` (within 0.1 in `ln ω`).
fn nearest(list: &[Peak], omega: f64) -> Option<&Peak> {
    list.iter()
        .filter(|p| (p.omega.ln() - omega.ln()).abs() < 0.1)
        .min_by(|a, b| (a.omega.ln() - omega.ln()).abs().total_cmp(&(b.omega.ln() - omega.ln()).abs()))
}

/// Runs the SQP method from `x0` (logarithms of the free gains).
pub fn run_local(problem: &Problem, param: &Param, x0: &[f64], opts: &SqpOptions) -> LocalResult {
    let mut rn = Runner { problem, param, resp: problem.response(), evaluations: 0 };
    let m = param.dim();
    let mut iterations = 0;
    let mut x: Vec<f64> = x0.iter().enumerate().map(|(k, &v)| v.clamp(param.lo()[k], param.hi()[k])).collect();
    let mut pt = rn.evaluate(&x, None);
    let mut trace: Vec<TraceRow> = Vec::new();
    let finish =
        |rn: &Runner, pt: &Point, iterations: usize, termination: Termination, trace: &[TraceRow]| LocalResult {
            gains: pt.gains,
            js: pt.js,
            jr: pt.jr,
            js_peak: pt.js_peak,
            jr_peak: pt.jr_peak,
            iterations,
            evaluations: rn.evaluations,
            termination,
            trace: trace.to_vec(),
        };
    if !pt.js.is_finite() {
        match rn.stabilise(&x, &mut iterations) {
            Some(xs) => {
                x = xs;
                pt = rn.evaluate(&x, None);
                if !pt.js.is_finite() {
                    return finish(&rn, &pt, iterations, Termination::NotStabilised, &trace);
                }
            }
            None => return finish(&rn, &pt, iterations, Termination::NotStabilised, &trace),
        }
    }
    let mut b = DMatrix::<f64>::identity(m, m);
    let mut active: Vec<Active> = Vec::new();
    let mut mu: f64 = 10.0;
    let mut radius: f64 = 2.0;
    let mut history: Vec<f64> = Vec::new();
    // An infeasible run that would stop raises the penalty tenfold (an exact penalty restores
    // feasibility once μ exceeds the multiplier) and gets a fresh budget, a few times.
    let mut budget = opts.max_iter;
    let mut escalations = 0;
    let mut sqp_iterations = 0;
    while sqp_iterations < budget {
        sqp_iterations += 1;
        iterations += 1;
        if !active.is_empty() {
            b = lagrangian_hessian(problem, param, &mut rn.resp, &x, &active);
        }
        // --- Tangent program ------------------------------------------------------------
        let ns = pt.s_peaks.len();
        let nr = pt.r_peaks.len();
        let s_vals: Vec<f64> = pt.s_peaks.iter().map(|p| p.value).collect();
        let r_vals: Vec<f64> = pt.r_peaks.iter().map(|p| p.value).collect();
        let tp = Tangent { param, pt: &pt, x: &x, b: &b, mu, radius };
        let sol = match tp.solve(&s_vals, &r_vals) {
            Ok(s) => s,
            Err(_) => return finish(&rn, &pt, iterations, Termination::NoProgress, &trace),
        };
        let d: Vec<f64> = (0..m).map(|k| sol.x[k]).collect();
        let (t, r) = (sol.x[m], sol.x[m + 1].max(0.0));
        let s_mult: Vec<(f64, f64)> =
            pt.s_peaks.iter().zip(&sol.multipliers[..ns]).map(|(p, &l)| (p.omega, l)).collect();
        let r_mult: Vec<(f64, f64)> =
            pt.r_peaks.iter().zip(&sol.multipliers[ns..ns + nr]).map(|(p, &l)| (p.omega, l)).collect();
        let nu: f64 = r_mult.iter().map(|x| x.1).sum();
        let phi = |js: f64, jr: f64, mu: f64| js + mu * (jr - 1.0).max(0.0);
        let phi0 = phi(pt.js, pt.jr, mu);
        // The model's value at d: max over the linearised S peaks, plus the penalty.
        let model = t + mu * r;
        let pred = phi0 - model;
        let dnorm = d.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
        let feasible = pt.jr <= 1.0 + opts.feas_tol;
        history.push(phi0);
        let stalled = history.len() > 5 && history[history.len() - 6] - phi0 <= opts.stall_tol * phi0;
        let stuck = pred <= opts.tol * phi0.max(1.0) || dnorm < 1e-10 || stalled;
        if !feasible && stuck && escalations < 4 {
            escalations += 1;
            mu *= 10.0;
            radius = radius.max(1.0);
            history.clear();
            budget = sqp_iterations + opts.max_iter / 2;
            continue;
        }
        if feasible && pred <= opts.tol * phi0.max(1.0) {
            return finish(&rn, &pt, iterations, Termination::Converged, &trace);
        }
        if dnorm < 1e-10 {
            return finish(&rn, &pt, iterations, Termination::StepTolerance, &trace);
        }
        if feasible && stalled {
            return finish(&rn, &pt, iterations, Termination::Stalled, &trace);
        }
        // --- Line search on the exact penalty, with a second-order correction ------------
        let mut alpha = 1.0;
        let mut accepted: Option<Point> = None;
        let clamp = |v: Vec<f64>| -> Vec<f64> {
            v.iter().enumerate().map(|(k, &z)| z.clamp(param.lo()[k], param.hi()[k])).collect()
        };
        for attempt in 0..16 {
            let xt = clamp((0..m).map(|k| x[k] + alpha * d[k]).collect());
            let trial = rn.evaluate(&xt, Some(&pt));
            let ft = phi(trial.js, trial.jr, mu);
            if ft.is_finite() && ft <= phi0 - 1e-4 * alpha * pred.max(0.0) {
                accepted = Some(trial);
                break;
            }
            if attempt == 0 && trial.js.is_finite() {
                // The full step was rejected: the peaks' curvature moved them off their
                // linearisation (the Maratos effect of exact penalties). Re-solve the tangent
                // program with the peak values seen at the trial point, shifted back by the
                // linear change, and try that corrected step once.
                let shift = |list: &[Peak], seen: &[Peak], ch: Channel, rn: &mut Runner| -> Vec<f64> {
                    list.iter()
                        .map(|p| {
                            let v = match nearest(seen, p.omega) {
                                Some(q) => q.value,
                                None => problem.peak_value(&mut rn.resp, ch, &trial.gains, p.omega),
                            };
                            let gx = param.chain(&pt.gains, &p.grad);
                            v - (0..m).map(|k| gx[k] * d[k]).sum::<f64>()
                        })
                        .collect()
                };
                let sv = shift(&pt.s_peaks, &trial.s_peaks, Channel::Sensitivity, &mut rn);
                let rv = shift(&pt.r_peaks, &trial.r_peaks, Channel::Control, &mut rn);
                let tp = Tangent { param, pt: &pt, x: &x, b: &b, mu, radius };
                if let Ok(soc) = tp.solve(&sv, &rv) {
                    let xs = clamp((0..m).map(|k| x[k] + soc.x[k]).collect());
                    let t2 = rn.evaluate(&xs, Some(&pt));
                    let f2 = phi(t2.js, t2.jr, mu);
                    if f2.is_finite() && f2 <= phi0 - 1e-4 * pred.max(0.0) {
                        accepted = Some(t2);
                        break;
                    }
                }
            }
            alpha *= 0.5;
        }
        trace.push(TraceRow {
            merit: phi0,
            js: pt.js,
            jr: pt.jr,
            predicted: pred,
            step: dnorm,
            alpha: if accepted.is_some() { alpha } else { 0.0 },
            mu,
        });
        let Some(next) = accepted else {
            radius = 0.25 * dnorm;
            if radius < 1e-9 {
                if pt.jr > 1.0 + opts.feas_tol && escalations < 4 {
                    escalations += 1;
                    mu *= 10.0;
                    radius = 1.0;
                    history.clear();
                    budget = sqp_iterations + opts.max_iter / 2;
                    continue;
                }
                return finish(&rn, &pt, iterations, Termination::NoProgress, &trace);
            }
            continue;
        };
        // --- Trust radius and penalty -----------------------------------------------------
        radius = if alpha == 1.0 {
            if dnorm >= 0.9 * radius {
                (2.0 * radius).min(8.0)
            } else {
                radius
            }
        } else {
            (alpha * dnorm).max(0.5 * radius).max(1e-6)
        };
        if nu + 0.1 > mu {
            mu = 2.0 * nu + 0.1;
        }
        if pt.jr > 1.0 + opts.feas_tol && next.jr > pt.jr {
            // The step traded feasibility for J_S: the penalty is too weak.
            mu *= 2.0;
        }
        active = s_mult
            .iter()
            .map(|&(w, l)| (Channel::Sensitivity, w, l))
            .chain(r_mult.iter().map(|&(w, l)| (Channel::Control, w, l)))
            .filter(|a| a.2 > 1e-10)
            .collect();
        x = next.x.clone();
        pt = next;
    }
    finish(&rn, &pt, iterations, Termination::MaxIterations, &trace)
}
