//! The H∞ norm of a continuous-time LTI model.
//!
//! `‖G‖∞ = sup_ω σ_max(G(jω))` for a stable model, `+∞` otherwise.
//!
//! # Algorithm
//! Boyd & Balakrishnan (1990) showed that `γ` is a singular value of `G(jω)` exactly when
//! `jω` is an eigenvalue of the Hamiltonian
//!
//! ```text
//! H(γ) = [ A − B R⁻¹ Dᵀ C        −γ B R⁻¹ Bᵀ          ]     R = DᵀD − γ² I
//!        [ γ Cᵀ S⁻¹ C            −Aᵀ + Cᵀ D R⁻¹ Bᵀ    ]     S = DDᵀ − γ² I
//! ```
//!
//! Bruinsma & Steinbuch (1990) made the bisection quadratically convergent: from a lower bound
//! `γ_lb`, test `γ = (1 + 2 tol) γ_lb`; the imaginary eigenvalues `jω₁ < … < jω_k` of `H(γ)` bound
//! the intervals where `σ_max > γ`; evaluating `σ_max` at their midpoints raises `γ_lb`. The method
//! is the one behind SLICOT `AB13DD`. Four additions make it fast and robust:
//!
//! * a good first lower bound (`lower_bound.rs`): `σ_max` at `ω = 0`, `ω → ∞`, the poles'
//!   frequencies and any caller-supplied hints, with the best candidates refined by a local
//!   Brent search in `ln ω` (each evaluation is an `O(n²)` Hessenberg solve). The first
//!   Hamiltonian test then usually certifies the result, so most norms cost one `2n × 2n`
//!   eigenvalue problem;
//! * a generous imaginary-axis test (`crossings.rs`): an eigenvalue `μ = λ²` of the
//!   square-reduced Hamiltonian is a crossing candidate up to `100·2n·ε·‖H‖² + 10⁻⁵|μ|` off the
//!   negative real axis. Every candidate is verified by evaluating `σ_max` (a spurious one costs
//!   an evaluation, never a wrong answer), while a tight threshold — python-control's 10⁻⁸,
//!   ControlSystems.jl's — misses the crossings of a lightly damped mode, or of an
//!   ill-conditioned realisation, and returns a peak that is too low;
//! * a certificate after the iteration (`certificate.rs`): `σ_max` at 0, the poles' frequencies
//!   and a 3-per-decade log grid; a higher value sends the iteration back from there;
//! * a sharp peak (within 5 % of a pole) is re-located with refined evaluations, so that its
//!   value holds to 1e-9 relative.
//!
//! Stability is decided from the eigenvalues of the balanced `A`: a pole with
//! `Re λ > −4·n·ε·max(‖A‖₁, |λ|)` is unstable or numerically on the imaginary axis, and the norm
//! is then infinite (a value, reported with the offending pole, an eigenvalue of `A`).

use crate::error::{Error, Result};
use crate::linalg::hqr::{hqr, DEFAULT_MAX_ITER};
use crate::linalg::{self, C64};
use crate::lti::{FreqResponse, StateSpace};
use crate::norm::refine_peak_tol;
use nalgebra::DMatrix;

/// Final bracket of the local peak searches relative to the initial one: the peak frequency
/// to 1e-6 of the peak's width puts the value within ~1e-12 (the error is quadratic), well
/// inside the default tolerance; the reported value is re-evaluated with refinement anyway.
const REFINE_TOL: f64 = 1e-6;

/// Times the certificate may send the iteration back (each time from a strictly higher value).
const MAX_RESTARTS: usize = 4;

mod certificate;
mod crossings;
mod extended;
mod lower_bound;

/// Options of [`hinf_norm`].
#[derive(Clone, Debug, PartialEq)]
pub struct HinfOptions {
    /// Relative tolerance on the norm (default `1e-10`): the result `γ` satisfies
    /// `γ ≤ ‖G‖∞ ≤ (1 + 2·rel_tol)·γ`.
    pub rel_tol: f64,
    /// Cap on Hamiltonian eigenvalue problems (default 50).
    pub max_iter: usize,
    /// Frequencies (rad/s) where the peak is likely, e.g. the previous peak in an optimisation.
    pub hints: Vec<f64>,
    /// The system's poles when they are known exactly (a `[zpk]` file gives them): stability
    /// is decided on them, not on the realisation's computed eigenvalues, which a cluster of
    /// lightly damped poles moves by far more than its damping.
    pub known_poles: Option<Vec<C64>>,
}

impl Default for HinfOptions {
    fn default() -> Self {
        HinfOptions { rel_tol: 1e-10, max_iter: 50, hints: Vec::new(), known_poles: None }
    }
}

impl HinfOptions {
    /// Options with the given relative tolerance (validated: `1e-15 ≤ rel_tol < 1`).
    pub fn with_rel_tol(rel_tol: f64) -> Result<Self> {
        if !(1e-15..1.0).contains(&rel_tol) || !rel_tol.is_finite() {
            return Err(Error::InvalidArgument(format!("H∞ relative tolerance {rel_tol} must be in [1e-15, 1)")));
        }
        Ok(HinfOptions { rel_tol, ..Default::default() })
    }
}

/// Whether the model is stable, and if not, why.
#[derive(Clone, Debug, PartialEq)]
pub enum Stability {
    /// Every pole in the open left half-plane.
    Stable,
    /// A pole in the open right half-plane (the rightmost is given).
    Unstable {
        /// The rightmost pole.
        pole: C64,
    },
    /// A pole on the imaginary axis, within the numerical tolerance.
    ImaginaryAxisPole {
        /// The pole.
        pole: C64,
    },
}

impl Stability {
    /// True for [`Stability::Stable`].
    pub fn is_stable(&self) -> bool {
        matches!(self, Stability::Stable)
    }
}

/// The H∞ norm and where it is attained.
#[derive(Clone, Debug, PartialEq)]
pub struct HinfNorm {
    /// The norm (`+∞` unless stable). A value actually attained at [`peak_rad_s`](Self::peak_rad_s).
    pub value: f64,
    /// Upper bound certified by the last Hamiltonian test (`+∞` unless stable).
    pub upper: f64,
    /// Peak frequency in rad/s; `None` when the supremum is approached as `ω → ∞` (the norm is
    /// then `σ_max(D)`), for the zero system, or when the norm is infinite.
    pub peak_rad_s: Option<f64>,
    /// Number of Hamiltonian eigenvalue problems solved.
    pub iterations: usize,
    /// Number of frequency-response evaluations.
    pub evaluations: usize,
    /// Stability verdict.
    pub stability: Stability,
    /// Poles of the model.
    pub poles: Vec<C64>,
    /// Top left singular vector `u` of `G(jω*)` (`G v = σ u`); empty when the norm is infinite.
    pub u: Vec<C64>,
    /// Top right singular vector `v` of `G(jω*)`; empty when the norm is infinite.
    pub v: Vec<C64>,
    /// The realisation was too ill-conditioned for double precision (iterative refinement did
    /// not converge) and the peak was searched with every evaluation in double-double
    /// (`extended.rs`); [`upper`](Self::upper) is then `+∞`: no Hamiltonian test certified it.
    pub extended_precision: bool,
}

/// Evaluates `σ_max(G(jω))` on the Hessenberg form, counting evaluations.
struct Evaluator {
    fr: FreqResponse,
    sigma_inf: f64,
    evaluations: usize,
}

impl Evaluator {
    fn sigma(&mut self, omega: f64) -> f64 {
        self.evaluations += 1;
        if omega.is_infinite() {
            return self.sigma_inf;
        }
        let s = C64::new(0.0, omega);
        let v = if self.fr_is_siso() {
            linalg::cabs(self.fr.eval_rational_siso(s))
        } else {
            crate::lti::sigma_max(&self.fr.eval_rational(s))
        };
        if v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    }
    /// `σ_max` from a refined evaluation (compensated iterative refinement).
    fn sigma_refined(&mut self, omega: f64) -> f64 {
        self.evaluations += 1;
        crate::lti::sigma_max(&self.fr.eval_rational_refined(C64::new(0.0, omega)))
    }
    fn fr_is_siso(&self) -> bool {
        self.fr.b.ncols() == 1 && self.fr.c.nrows() == 1
    }
}

/// Computes the H∞ norm of `sys` (delays are ignored: they are all-pass).
pub fn hinf_norm(sys: &StateSpace, opts: &HinfOptions) -> Result<HinfNorm> {
    if !(opts.rel_tol > 0.0 && opts.rel_tol < 1.0) {
        return Err(Error::InvalidArgument(format!("H∞ relative tolerance {} must be in (0, 1)", opts.rel_tol)));
    }
    let n = sys.order();
    let d = sys.d();
    let sigma_inf = crate::lti::sigma_max(&d.map(|x| C64::new(x, 0.0)));
    if n == 0 {
        let (u, v) = top_singular_vectors(&d.map(|x| C64::new(x, 0.0)));
        return Ok(HinfNorm {
            value: sigma_inf,
            upper: sigma_inf,
            peak_rad_s: if sigma_inf > 0.0 { Some(0.0) } else { None },
            iterations: 0,
            evaluations: 0,
            stability: Stability::Stable,
            poles: Vec::new(),
            u,
            v,
            extended_precision: false,
        });
    }
    let fr = FreqResponse::new(sys);
    let mut hcopy = fr.h.clone();
    let known = opts.known_poles.as_ref().filter(|k| k.len() == n);
    let poles = match known {
        Some(k) => k.clone(),
        None => hqr(hcopy.as_mut_slice(), n, DEFAULT_MAX_ITER)?,
    };
    let norm_a = one_norm(&fr.h);
    // Stability with a tolerance scaled to the matrix.
    let mut rightmost: Option<C64> = None;
    for &p in &poles {
        if rightmost.is_none_or(|r| p.re > r.re) {
            rightmost = Some(p);
        }
    }
    if let Some(p) = rightmost {
        // The computed eigenvalues carry an error of about ε‖A‖ (times their condition): a pole
        // closer to the axis than a few of those is on it, numerically. The margin is kept
        // small (4nε‖A‖) so that a stiff model's slow poles (−1 beside −1e12) are not called
        // axis poles; an unstable verdict always names an eigenvalue of A.
        // Known poles are exact: the axis is the axis.
        let tol = if known.is_some() { 0.0 } else { 4.0 * n as f64 * f64::EPSILON * norm_a.max(p.norm()) };
        if p.re > tol || p.re >= -tol {
            let stability =
                if p.re > tol { Stability::Unstable { pole: p } } else { Stability::ImaginaryAxisPole { pole: p } };
            return Ok(HinfNorm {
                value: f64::INFINITY,
                upper: f64::INFINITY,
                peak_rad_s: None,
                iterations: 0,
                evaluations: 0,
                stability,
                poles,
                u: Vec::new(),
                v: Vec::new(),
                extended_precision: false,
            });
        }
    }

    let mut ev = Evaluator { fr, sigma_inf, evaluations: 0 };

    // --- Initial lower bound -------------------------------------------------------------
    let Some(lower_bound::Initial { mut best, at_zero: v_zero, seen }) =
        lower_bound::initial(&mut ev, &poles, opts, norm_a)
    else {
        return Ok(HinfNorm {
            value: 0.0,
            upper: 0.0,
            peak_rad_s: None,
            iterations: 0,
            evaluations: ev.evaluations,
            stability: Stability::Stable,
            poles,
            u: Vec::new(),
            v: Vec::new(),
            extended_precision: false,
        });
    };

    // --- Bruinsma–Steinbuch iteration, then the certificate --------------------------------
    let mut iterations = 0;
    let mut upper;
    let (bh, ch) = (ev.fr.b.clone(), ev.fr.c.clone());
    let hh = ev.fr.h.clone();
    let mut restarts = 0;
    loop {
        upper = f64::INFINITY;
        let mut budget_left = false;
        while iterations < opts.max_iter {
            budget_left = true;
            let gamma = best.1 * (1.0 + 2.0 * opts.rel_tol);
            let crossings = crossings::imaginary_crossings(&hh, &bh, &ch, d, gamma)?;
            iterations += 1;
            if crossings.is_empty() {
                upper = gamma;
                break;
            }
            // Evaluate at the crossings' midpoints (and the crossings, which costs little).
            let mut pts: Vec<(f64, f64)> = Vec::with_capacity(2 * crossings.len());
            for k in 0..crossings.len() {
                let w = crossings[k];
                pts.push((w, 1e-6));
                if k + 1 < crossings.len() {
                    let w2 = crossings[k + 1];
                    pts.push((0.5 * (w + w2), ((w2 - w) / (w2 + w).max(f64::MIN_POSITIVE)).max(1e-12)));
                }
            }
            let mut step_best = (f64::NAN, f64::NEG_INFINITY, 1.0);
            for &(w, width) in &pts {
                let v = ev.sigma(w);
                if v > step_best.1 {
                    step_best = (w, v, width);
                }
            }
            let (mut w_new, mut v_new) = (step_best.0, step_best.1);
            if w_new > 0.0 && v_new > best.1 {
                let (w, v, _) = refine_peak_tol(|w| ev.sigma(w), w_new, step_best.2, REFINE_TOL);
                if v > v_new {
                    w_new = w;
                    v_new = v;
                }
            }
            if v_new > best.1 * (1.0 + opts.rel_tol) {
                best = (w_new, v_new);
            } else {
                // No candidate interval holds a larger value: the candidates were spurious or the
                // improvement is within tolerance. The norm is at most gamma.
                if v_new > best.1 {
                    best = (w_new, v_new);
                }
                upper = gamma;
                break;
            }
        }
        // The certificate: σ_max at 0, at ∞, at the poles' frequencies and on a coarse log grid.
        // A value above the result means the Hamiltonian test missed a crossing (perturbed off
        // the axis in an ill-conditioned realisation): climb from there and test again.
        if !budget_left || restarts >= MAX_RESTARTS {
            break;
        }
        match certificate::violation(&mut ev, &poles, best.1, opts.rel_tol, &seen) {
            Some((w, v, width)) => {
                restarts += 1;
                let (w2, v2, _) = refine_peak_tol(|w| ev.sigma(w), w, width, REFINE_TOL);
                best = if v2 > v { (w2, v2) } else { (w, v) };
            }
            None => break,
        }
    }
    // Polish a sharp peak with refined evaluations: plain ones lose digits next to a lightly
    // damped pole, and a peak located from them can sit 1e-8 below the true maximum.
    if best.0.is_finite() && best.0 > 0.0 {
        let w = best.0;
        let width = poles.iter().map(|p| (C64::new(0.0, w) - p).norm() / w).fold(f64::INFINITY, f64::min);
        if width < 0.05 {
            let (w2, v2, _) = refine_peak_tol(|w| ev.sigma_refined(w), w, (0.1 * width).max(1e-13), 1e-4);
            if v2 > best.1 {
                best = (w2, v2);
            }
        }
    }
    // Double precision's limit: where refinement does not converge at the peak or at ω = 0,
    // the evaluations above were off and the search may have followed them; the peak is
    // searched again with every evaluation in double-double. The refined values at both points
    // are the ones reported otherwise (plain evaluations lose accuracy next to lightly damped
    // poles).
    let mut at_peak = (best.0.is_finite() && best.0 > 0.0).then(|| ev.fr.eval_rational_checked(C64::new(0.0, best.0)));
    // Where the plain value at the peak is off the refined one, the plain search located the
    // peak from inaccurate values (an ill-conditioned realisation, cond(A) = 3e11, put it 0.3 %
    // off in ω and 5e-7 low): it is located again with refined evaluations.
    if let Some((g, true)) = &at_peak {
        let vr = crate::lti::sigma_max(g);
        if (vr - best.1).abs() > 10.0 * opts.rel_tol * vr {
            let (w2, v2, _) = refine_peak_tol(|w| ev.sigma_refined(w), best.0, 0.1, 1e-6);
            if v2 > vr && w2.is_finite() && w2 > 0.0 {
                best = (w2, v2);
                at_peak = Some(ev.fr.eval_rational_checked(C64::new(0.0, w2)));
            }
        }
    }
    let (g_zero, zero_ok) = ev.fr.eval_rational_checked(C64::new(0.0, 0.0));
    ev.evaluations += 1 + at_peak.is_some() as usize;
    let extended_precision = !(zero_ok && at_peak.as_ref().is_none_or(|p| p.1));
    let (mut g, g_zero) = if extended_precision {
        let (w, v) = extended::search(&mut ev, &poles, best.0);
        best = if v > sigma_inf { (w, v) } else { (f64::INFINITY, sigma_inf) };
        upper = f64::INFINITY;
        ev.evaluations += 2;
        let g = if best.0.is_finite() { ev.fr.eval_rational_dd(C64::new(0.0, best.0)) } else { g_zero.clone() };
        (g, ev.fr.eval_rational_dd(C64::new(0.0, 0.0)))
    } else {
        (at_peak.map_or_else(|| g_zero.clone(), |p| p.0), g_zero)
    };
    // Prefer ω = 0 for a maximum that is flat there.
    let mut peak = if best.0.is_infinite() { None } else { Some(best.0) };
    if peak.is_none() {
        g = d.map(|x| C64::new(x, 0.0));
    } else {
        best.1 = crate::lti::sigma_max(&g);
        let v0 = crate::lti::sigma_max(&g_zero);
        if (v_zero >= best.1 * (1.0 - 1e-6) || extended_precision) && v0 >= best.1 * (1.0 - 1e-13) {
            peak = Some(0.0);
            best.1 = best.1.max(v0);
            g = g_zero;
        }
        if sigma_inf >= best.1 {
            peak = None;
            best.1 = sigma_inf;
            g = d.map(|x| C64::new(x, 0.0));
        }
    }
    let (u, v) = top_singular_vectors(&g);
    Ok(HinfNorm {
        value: best.1,
        upper: upper.max(best.1),
        peak_rad_s: peak,
        iterations,
        evaluations: ev.evaluations,
        stability: Stability::Stable,
        poles,
        u,
        v,
        extended_precision,
    })
}

fn one_norm(m: &DMatrix<f64>) -> f64 {
    (0..m.ncols()).map(|j| m.column(j).iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// Top singular pair `(u, v)` with `G v = σ u`.
fn top_singular_vectors(g: &DMatrix<C64>) -> (Vec<C64>, Vec<C64>) {
    if g.is_empty() {
        return (Vec::new(), Vec::new());
    }
    if g.nrows() == 1 && g.ncols() == 1 {
        let z = g[(0, 0)];
        let phase = if z.norm() > 0.0 { z / z.norm() } else { C64::new(1.0, 0.0) };
        return (vec![phase], vec![C64::new(1.0, 0.0)]);
    }
    let svd = g.clone().svd(true, true);
    let (mut k, mut smax) = (0, -1.0);
    for (i, &s) in svd.singular_values.iter().enumerate() {
        if s > smax {
            smax = s;
            k = i;
        }
    }
    let u = svd.u.expect("requested").column(k).iter().copied().collect();
    let v = svd.v_t.expect("requested").row(k).iter().map(|z| z.conj()).collect();
    (u, v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::TransferFunction;

    fn second_order(zeta: f64) -> StateSpace {
        TransferFunction::new(vec![1.0], vec![1.0, 2.0 * zeta, 1.0]).unwrap().to_ss()
    }

    #[test]
    fn analytic_second_order() {
        for &zeta in &[0.1, 0.3, 1e-3, 1e-5, 1e-7] {
            let r = hinf_norm(&second_order(zeta), &HinfOptions::default()).unwrap();
            let want = 1.0 / (2.0 * zeta * (1.0f64 - zeta * zeta).sqrt());
            assert!((r.value - want).abs() <= 1e-10 * want, "zeta {zeta}: {} vs {want}", r.value);
            let wpk = (1.0 - 2.0 * zeta * zeta).sqrt();
            assert!((r.peak_rad_s.unwrap() - wpk).abs() < 1e-5, "peak {:?}", r.peak_rad_s);
        }
        for &zeta in &[0.75, 1.0, 3.0] {
            let r = hinf_norm(&second_order(zeta), &HinfOptions::default()).unwrap();
            assert!((r.value - 1.0).abs() < 1e-12, "zeta {zeta}: {}", r.value);
            assert_eq!(r.peak_rad_s, Some(0.0));
        }
    }

    #[test]
    fn unstable_and_axis_poles_are_infinite() {
        let g = TransferFunction::new(vec![1.0], vec![1.0, -1.0]).unwrap().to_ss();
        let r = hinf_norm(&g, &HinfOptions::default()).unwrap();
        assert!(r.value.is_infinite());
        assert!(matches!(r.stability, Stability::Unstable { pole } if (pole.re - 1.0).abs() < 1e-12));
        let g = TransferFunction::new(vec![1.0], vec![1.0, 0.0, 1.0]).unwrap().to_ss();
        let r = hinf_norm(&g, &HinfOptions::default()).unwrap();
        assert!(r.value.is_infinite());
        assert!(matches!(r.stability, Stability::ImaginaryAxisPole { .. }));
        let g = TransferFunction::new(vec![1.0], vec![1.0, 0.0]).unwrap().to_ss();
        assert!(hinf_norm(&g, &HinfOptions::default()).unwrap().value.is_infinite());
    }

    #[test]
    fn static_gain_and_feedthrough() {
        let g = StateSpace::gain(DMatrix::from_row_slice(2, 2, &[3.0, 0.0, 0.0, -4.0])).unwrap();
        let r = hinf_norm(&g, &HinfOptions::default()).unwrap();
        assert!((r.value - 4.0).abs() < 1e-14);
        // (s + 2)/(s + 1): maximum 2 at ω = 0; (s + 1)/(s + 2): supremum 1 as ω → ∞.
        let g = TransferFunction::new(vec![1.0, 2.0], vec![1.0, 1.0]).unwrap().to_ss();
        let r = hinf_norm(&g, &HinfOptions::default()).unwrap();
        assert!((r.value - 2.0).abs() < 1e-12 && r.peak_rad_s == Some(0.0));
        let g = TransferFunction::new(vec![1.0, 1.0], vec![1.0, 2.0]).unwrap().to_ss();
        let r = hinf_norm(&g, &HinfOptions::default()).unwrap();
        assert!((r.value - 1.0).abs() < 1e-12 && r.peak_rad_s.is_none(), "{r:?}");
    }

    #[test]
    fn pencil_and_hamiltonian_agree() {
        // (s² + 0.1 s + 4)/(s² + 0.2 s + 1) + 0.5: crossings of γ = 1.5 from both formulations.
        let g = TransferFunction::new(vec![1.5, 0.2, 4.5], vec![1.0, 0.2, 1.0]).unwrap().to_ss();
        let fr = FreqResponse::new(&g);
        for gamma in [2.0, 5.0, 1.6] {
            let a = crossings::imaginary_crossings(&fr.h, &fr.b, &fr.c, g.d(), gamma).unwrap();
            let b = crossings::pencil_crossings(&fr.h, &fr.b, &fr.c, g.d(), gamma).unwrap();
            assert_eq!(a.len(), b.len(), "γ = {gamma}: {a:?} vs {b:?}");
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() < 1e-8 * (1.0 + x), "γ = {gamma}: {a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn zero_system() {
        let g = StateSpace::siso(&[-1.0], &[1.0], &[0.0], 0.0).unwrap();
        let r = hinf_norm(&g, &HinfOptions::default()).unwrap();
        assert_eq!(r.value, 0.0);
        assert_eq!(r.peak_rad_s, None);
    }
}
