//! A continuous transfer function with a pure delay fitted to a measured frequency response.
//!
//! The cost is CIFER's (Tischler & Remple, *Aircraft and Rotorcraft System Identification*,
//! ch. 11): over the band's points,
//! `J = (20/n) Σ W_γ [(|Ĝ|_dB − |G|_dB)² + 0.01745 (∠Ĝ − ∠G)²_deg]`, with the coherence weight
//! `W_γ = [1.58 (1 − e^{−γ²})]²`. `W_γ` is bounded, so no bin with coherence near 1 dominates
//! (pure inverse-variance weights picked 5/3 for a 3/1 plant in a prototype).
//!
//! Poles and zeros are second-order sections `s²/ω² + 2ζs/ω + 1` (ζ > 1: two real roots) and a
//! first-order `s/p + 1` for odd orders, all with positive `ω`, `ζ`, `p` (stable poles,
//! minimum-phase zeros: a right-half-plane zero near 100 rad/s with 3 ms of delay mimics a
//! plant with 12 ms). `G = K Π zeros / Π poles · e^{−sτ}`, parameters in logarithms, `τ ≥ 0`.
//!
//! The minimisation is Levenberg–Marquardt with an analytic Jacobian (each factor's logarithmic
//! derivative), from several starts per order. Written here rather than taken from the `levenberg-marquardt` crate, which
//! pins its own nalgebra version (a second copy in the build for a 60-line loop). The delay
//! starts from the phase slope left after the start's poles and zeros, then is fitted jointly.
//! Orders `np/nz` from 2/0 to 5/2 are compared by a Bayesian information criterion on the cost,
//! `n ln(J/n) + k ln n`, so an extra parameter must buy a real improvement.

use super::spectra::FrdPoint;
use crate::error::{Error, Result};
use crate::linalg::C64;
use crate::lti::TransferFunction;
use nalgebra::{DMatrix, DVector};

/// A model order: poles and zeros.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Order {
    /// Number of poles.
    pub poles: usize,
    /// Number of zeros.
    pub zeros: usize,
}

impl Order {
    /// The orders searched by `--order auto`.
    pub fn candidates() -> Vec<Order> {
        let mut v = Vec::new();
        for np in 2..=5 {
            for nz in 0..=2usize.min(np - 1) {
                v.push(Order { poles: np, zeros: nz });
            }
        }
        v
    }
    fn params(self) -> usize {
        // K, τ, and one parameter per root.
        2 + self.poles + self.zeros
    }
}

/// One fitted model.
#[derive(Clone, Debug, PartialEq)]
pub struct Fitted {
    /// The order.
    pub order: Order,
    /// `G(s)` with its delay.
    pub model: TransferFunction,
    /// CIFER's cost `J`.
    pub cost: f64,
    /// The information criterion that ranks the orders (lower is better).
    pub criterion: f64,
}

/// The band's data, prepared.
struct Data {
    w: Vec<f64>,
    mag_db: Vec<f64>,
    ph_deg: Vec<f64>,
    wt: Vec<f64>,
}

const PHASE_WEIGHT: f64 = 0.01745;

/// Levenberg–Marquardt iterations for a start that is being compared with the others, and for
/// the ones refined to convergence.
const PROBE_ITERS: usize = 25;
const MAX_ITERS: usize = 200;

/// The cost below which a better fit is not believed (see [`fit`]).
pub const J_FLOOR: f64 = 0.5;

/// Roots as sections: returns the polynomial (descending powers of s) with value 1 at s = 0.
fn section_poly(p: &[f64], n: usize) -> Vec<f64> {
    let mut poly = vec![1.0];
    let mut k = 0;
    for _ in 0..n / 2 {
        let (w, z) = (p[k].exp(), p[k + 1].exp());
        poly = crate::lti::poly::mul(&poly, &[1.0 / (w * w), 2.0 * z / w, 1.0]);
        k += 2;
    }
    if n % 2 == 1 {
        poly = crate::lti::poly::mul(&poly, &[1.0 / p[k].exp(), 1.0]);
    }
    poly
}

/// Parameter layout: `[ln K, τ, poles…, zeros…]`, each in sections (`ln ω, ln ζ` pairs, then
/// `ln p`); `sign` is the sign of `K`.
fn eval(p: &[f64], o: Order, sign: f64, w: f64) -> C64 {
    let ex: Vec<f64> = p.iter().map(|v| v.exp()).collect();
    eval_exp(&ex, p[1], o, sign, w, None)
}

/// [`eval`] with the parameters' exponentials computed once (`ex[k] = e^{p[k]}`) and the delay
/// `tau = p[1]`: the fit evaluates every point for each parameter vector, and the exponentials
/// were most of its time. With `dlog`, also `∂ ln G/∂p_k` for the root parameters (each factor
/// `f` contributes `±(∂f/∂p)/f`) and `∂ ln G/∂ ln K = 1`.
fn eval_exp(ex: &[f64], tau: f64, o: Order, sign: f64, w: f64, mut dlog: Option<&mut [C64]>) -> C64 {
    let s = C64::new(0.0, w);
    let mut h = C64::new(sign * ex[0], 0.0);
    if tau > 0.0 {
        h *= C64::from_polar(1.0, -w * tau);
    }
    if let Some(dl) = dlog.as_deref_mut() {
        dl[0] = C64::new(1.0, 0.0);
    }
    let mut k = 2;
    for (count, inv) in [(o.poles, true), (o.zeros, false)] {
        let sg = if inv { -1.0 } else { 1.0 };
        for _ in 0..count / 2 {
            let (wn, z) = (ex[k], ex[k + 1]);
            let q = s / wn;
            let f = q * q + q * (2.0 * z) + 1.0;
            h = if inv { h / f } else { h * f };
            if let Some(dl) = dlog.as_deref_mut() {
                // ∂f/∂ln ω = −2q² − 2ζq, ∂f/∂ln ζ = 2ζq.
                dl[k] = (q * q * -2.0 - q * (2.0 * z)) / f * sg;
                dl[k + 1] = q * (2.0 * z) / f * sg;
            }
            k += 2;
        }
        if count % 2 == 1 {
            let q = s / ex[k];
            let f = q + 1.0;
            h = if inv { h / f } else { h * f };
            if let Some(dl) = dlog.as_deref_mut() {
                dl[k] = -q / f * sg;
            }
            k += 1;
        }
    }
    h
}

fn residuals(p: &[f64], o: Order, sign: f64, d: &Data) -> DVector<f64> {
    let n = d.w.len();
    let mut r = DVector::zeros(2 * n);
    let ex: Vec<f64> = p.iter().map(|v| v.exp()).collect();
    let tau = p[1].max(0.0);
    for i in 0..n {
        let g = eval_exp(&ex, 0.0, o, sign, d.w[i], None);
        let (m, ph) = residual_pair(g, d.w[i], tau, d, i);
        r[2 * i] = m;
        r[2 * i + 1] = ph;
    }
    r
}

/// Point `i`'s weighted magnitude (dB) and phase (degrees) residuals for the rational part `g`.
/// The delay is a phase only: subtracted from the rational part's, not multiplied in.
fn residual_pair(g: C64, w: f64, tau: f64, d: &Data, i: usize) -> (f64, f64) {
    let mdb = 10.0 * g.norm_sqr().log10();
    let mut dph = g.arg().to_degrees() - (w * tau).to_degrees() - d.ph_deg[i];
    dph = (dph + 180.0).rem_euclid(360.0) - 180.0;
    let sw = d.wt[i].sqrt();
    (sw * (mdb - d.mag_db[i]), sw * PHASE_WEIGHT.sqrt() * dph)
}

/// The residuals and their Jacobian in one pass. Every factor `f` of `G` contributes
/// `±(∂f/∂p)/f` to `∂ ln G/∂p`, whose real part (times 20/ln 10) is the magnitude's derivative in
/// dB and whose imaginary part (in degrees) the phase's; the delay's column is `−ω` in the phase
/// only. Analytic, so one evaluation per iteration instead of one per parameter (a
/// forward-difference Jacobian was 90 % of `tune identify`'s time).
fn residuals_jac(p: &[f64], o: Order, sign: f64, d: &Data, free_tau: bool) -> (DVector<f64>, DMatrix<f64>) {
    let n = d.w.len();
    let k = p.len();
    let mut r = DVector::zeros(2 * n);
    let mut jac = DMatrix::zeros(2 * n, k);
    let ex: Vec<f64> = p.iter().map(|v| v.exp()).collect();
    let tau = p[1].max(0.0);
    let db = 20.0 / std::f64::consts::LN_10;
    let deg = 180.0 / std::f64::consts::PI;
    let pw = PHASE_WEIGHT.sqrt();
    let mut dlog = vec![C64::new(0.0, 0.0); k];
    for i in 0..n {
        let w = d.w[i];
        let h = eval_exp(&ex, 0.0, o, sign, w, Some(&mut dlog));
        let (ri, pi) = residual_pair(h, w, tau, d, i);
        r[2 * i] = ri;
        r[2 * i + 1] = pi;
        let sw = d.wt[i].sqrt();
        for (c, dl) in dlog.iter().enumerate() {
            if c == 1 {
                continue;
            }
            jac[(2 * i, c)] = sw * db * dl.re;
            jac[(2 * i + 1, c)] = sw * pw * deg * dl.im;
        }
        if free_tau {
            jac[(2 * i + 1, 1)] = -sw * pw * deg * w;
        }
    }
    (r, jac)
}

fn cost_of(r: &DVector<f64>, n: usize) -> f64 {
    20.0 / n as f64 * r.norm_squared()
}

/// Levenberg–Marquardt from `p0` (with `τ = p[1]` held when `free_tau` is false), for at most
/// `iters` iterations; also says whether it converged (a step that gains under 1e-10 relative,
/// or no step that gains at all).
fn minimise(mut p: Vec<f64>, o: Order, sign: f64, d: &Data, free_tau: bool, iters: usize) -> (Vec<f64>, f64, bool) {
    let n = d.w.len();
    let k = p.len();
    let mut r = residuals(&p, o, sign, d);
    let mut f = r.norm_squared();
    let mut lambda = 1e-2;
    let tau0 = p[1];
    let clamp = |p: &mut Vec<f64>| {
        p[1] = if free_tau { p[1].clamp(0.0, 0.2) } else { tau0 };
        for v in p.iter_mut().skip(2) {
            *v = v.clamp(-9.0, 9.0);
        }
    };
    for _ in 0..iters {
        let (_, jac) = residuals_jac(&p, o, sign, d, free_tau);
        let jt = jac.transpose();
        let a = &jt * &jac;
        let g = &jt * &r;
        let mut improved = false;
        for _ in 0..12 {
            let mut m = a.clone();
            for i in 0..k {
                m[(i, i)] += lambda * (a[(i, i)] + 1e-9);
            }
            let Some(step) = m.lu().solve(&(-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let mut q: Vec<f64> = p.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            clamp(&mut q);
            let rq = residuals(&q, o, sign, d);
            let fq = rq.norm_squared();
            if fq.is_finite() && fq < f {
                let rel = (f - fq) / f.max(1e-300);
                p = q;
                r = rq;
                f = fq;
                lambda = (lambda / 3.0).max(1e-9);
                improved = true;
                if rel < 1e-10 {
                    return (p, cost_of(&r, n), true);
                }
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            return (p, cost_of(&r, n), true);
        }
    }
    (p, cost_of(&r, n), false)
}

/// Starting parameters: roots spread over the band (scaled by `spread`), `K` from the band's
/// low end, `τ` from the remaining phase slope.
fn start(o: Order, d: &Data, spread: f64, sign: f64) -> Vec<f64> {
    let (lo, hi) = (d.w[0], d.w[d.w.len() - 1]);
    let mut p = vec![0.0, 0.0];
    let place = |p: &mut Vec<f64>, n: usize, lo: f64, hi: f64| {
        let secs = n / 2 + n % 2;
        for i in 0..secs {
            let t = (i as f64 + 0.5) / secs as f64;
            let w = (lo.ln() + t * (hi.ln() - lo.ln())).exp() * spread;
            if 2 * (i + 1) <= n {
                p.push(w.ln());
                p.push(0.7f64.ln());
            } else {
                p.push(w.ln());
            }
        }
    };
    place(&mut p, o.poles, lo, hi);
    place(&mut p, o.zeros, lo * 0.5, hi * 0.5);
    // Gain and delay from the residual at this shape.
    let shape: Vec<C64> = d.w.iter().map(|&w| eval(&p, o, sign, w)).collect();
    let m0 = d.mag_db[0] - 20.0 * shape[0].norm().log10();
    p[0] = m0 / 20.0 * std::f64::consts::LN_10;
    let res: Vec<(f64, f64)> =
        d.w.iter()
            .zip(&shape)
            .zip(&d.ph_deg)
            .map(|((&w, g), &ph)| (w, ((ph - g.arg().to_degrees() + 180.0).rem_euclid(360.0) - 180.0).to_radians()))
            .collect();
    let (sw, sp, sww, swp) =
        res.iter().fold((0.0, 0.0, 0.0, 0.0), |a, &(w, ph)| (a.0 + w, a.1 + ph, a.2 + w * w, a.3 + w * ph));
    let nn = res.len() as f64;
    let slope = (nn * swp - sw * sp) / (nn * sww - sw * sw);
    p[1] = (-slope).clamp(0.0, 0.1);
    p
}

fn to_tf(p: &[f64], o: Order, sign: f64) -> Result<TransferFunction> {
    let k = sign * p[0].exp();
    let den = section_poly(&p[2..], o.poles);
    let nz0 = 2 + o.poles / 2 * 2 + o.poles % 2;
    let num: Vec<f64> = section_poly(&p[nz0..], o.zeros).iter().map(|c| c * k).collect();
    // Monic denominator.
    let lead = den[0];
    TransferFunction::new(num.iter().map(|c| c / lead).collect(), den.iter().map(|c| c / lead).collect())?
        .with_delay(p[1].max(0.0))
}

/// A linear least-squares rational fit of `Ĝ(jω) e^{jωτ}` (Levy's method, re-weighted three
/// times as Sanathanan & Koerner): `N(jω) − H(jω)(D(jω) − (jω)^n) = H(jω)(jω)^n` with `D`
/// monic, each equation weighted by `√W_γ / |D_prev(jω)|`. Returns the start parameters, or
/// `None` when the system is singular.
fn levy_start(o: Order, d: &Data, pts_g: &[C64], tau: f64) -> Option<(Vec<f64>, f64)> {
    let n = o.poles;
    let m = o.zeros;
    let nu = (m + 1) + n; // num coefficients b_0..b_m, den a_0..a_{n-1}
    let mut wprev = vec![1.0; d.w.len()];
    let mut coef = DVector::zeros(nu);
    for _ in 0..3 {
        let mut a = DMatrix::<f64>::zeros(2 * d.w.len(), nu);
        let mut rhs = DVector::<f64>::zeros(2 * d.w.len());
        for (i, (&w, &g)) in d.w.iter().zip(pts_g).enumerate() {
            let s = C64::new(0.0, w);
            let h = g * C64::from_polar(1.0, w * tau);
            let wt = d.wt[i].sqrt() / wprev[i];
            let mut row = Vec::with_capacity(nu);
            for k in 0..=m {
                row.push(s.powi(k as i32));
            }
            for k in 0..n {
                row.push(-h * s.powi(k as i32));
            }
            let r = h * s.powi(n as i32);
            for (j, c) in row.iter().enumerate() {
                a[(2 * i, j)] = c.re * wt;
                a[(2 * i + 1, j)] = c.im * wt;
            }
            rhs[2 * i] = r.re * wt;
            rhs[2 * i + 1] = r.im * wt;
        }
        // Column scaling for conditioning.
        let scale: Vec<f64> = (0..nu).map(|j| a.column(j).norm().max(1e-300)).collect();
        for j in 0..nu {
            let c = a.column(j) / scale[j];
            a.set_column(j, &c);
        }
        let svd = a.svd(true, true);
        let x = svd.solve(&rhs, 1e-12).ok()?;
        coef = DVector::from_iterator(nu, (0..nu).map(|j| x[j] / scale[j]));
        for (i, &w) in d.w.iter().enumerate() {
            let s = C64::new(0.0, w);
            let mut den = s.powi(n as i32);
            for k in 0..n {
                den += s.powi(k as i32) * coef[m + 1 + k];
            }
            wprev[i] = den.norm().max(1e-300);
        }
    }
    // Descending-power polynomials.
    let num: Vec<f64> = (0..=m).rev().map(|k| coef[k]).collect();
    let mut den = vec![1.0];
    den.extend((0..n).rev().map(|k| coef[m + 1 + k]));
    let poles = crate::lti::poly::roots(&den).ok()?;
    let zeros = if m > 0 { crate::lti::poly::roots(&num).ok()? } else { Vec::new() };
    let mut p = vec![0.0, tau];
    p.extend(sections_of(&poles, n)?);
    p.extend(sections_of(&zeros, m)?);
    // Gain and sign from the data at the band's start.
    let sign = if (num[num.len() - 1] / den[den.len() - 1]) >= 0.0 { 1.0 } else { -1.0 };
    let g0 = eval(&p, o, sign, d.w[0]);
    p[0] = (d.mag_db[0] - 20.0 * g0.norm().log10()) / 20.0 * std::f64::consts::LN_10;
    Some((p, sign))
}

/// Roots as section parameters (`ln ω, ln ζ` per pair, `ln p` for an odd one), reflected into
/// the left half plane.
fn sections_of(roots: &[C64], n: usize) -> Option<Vec<f64>> {
    let mut reals: Vec<f64> = Vec::new();
    let mut pairs: Vec<C64> = Vec::new();
    for r in roots {
        let r = C64::new(-r.re.abs().max(1e-3 * r.norm().max(1e-3)), r.im);
        if r.im.abs() <= 1e-9 * r.norm() {
            reals.push(-r.re);
        } else if r.im > 0.0 {
            pairs.push(r);
        }
    }
    reals.sort_by(f64::total_cmp);
    let mut out = Vec::new();
    for c in pairs {
        let w = c.norm();
        out.push(w.ln());
        out.push((-c.re / w).max(1e-3).ln());
    }
    let odd = if n % 2 == 1 { reals.pop() } else { None };
    for pr in reals.chunks(2) {
        if pr.len() < 2 {
            return None;
        }
        let w = (pr[0] * pr[1]).sqrt();
        out.push(w.ln());
        out.push(((pr[0] + pr[1]) / (2.0 * w)).ln());
    }
    if let Some(p) = odd {
        out.push(p.ln());
    }
    (out.len() == n).then_some(out)
}

/// How the delay is found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DelaySpec {
    /// Fitted jointly (from the phase slope).
    Auto,
    /// Held at this value (s).
    Fixed(f64),
}

/// Fits `order` (or every candidate order) to the points of `pts` within `band`.
pub fn fit(pts: &[FrdPoint], band: (f64, f64), orders: &[Order], delay: DelaySpec) -> Result<Vec<Fitted>> {
    let sel: Vec<&FrdPoint> = pts.iter().filter(|p| p.omega >= band.0 && p.omega <= band.1).collect();
    if sel.len() < 8 {
        return Err(Error::InvalidArgument(format!(
            "{} points in the band {:.3}-{:.3} rad/s; a fit needs at least 8",
            sel.len(),
            band.0,
            band.1
        )));
    }
    let phase = crate::lti::frd::unwrapped_phase(sel.iter().map(|p| &p.g));
    let d = Data {
        w: sel.iter().map(|p| p.omega).collect(),
        mag_db: sel.iter().map(|p| 20.0 * p.g.norm().log10()).collect(),
        ph_deg: phase.iter().map(|p| p.to_degrees()).collect(),
        wt: sel.iter().map(|p| (1.58 * (1.0 - (-p.coherence * p.coherence).exp())).powi(2)).collect(),
    };
    let n = d.w.len();
    let g_sel: Vec<C64> = sel.iter().map(|p| p.g).collect();
    if let Some(o) = orders.iter().find(|o| o.zeros >= o.poles) {
        return Err(Error::InvalidArgument(format!(
            "order {}/{}: a rate model needs more poles than zeros",
            o.poles, o.zeros
        )));
    }
    // The orders are independent: fitted in parallel, collected in their given order (the
    // result does not depend on the thread count).
    use rayon::prelude::*;
    let out: Vec<Result<Fitted>> = orders.par_iter().map(|&o| fit_order(o, &d, &g_sel, n, delay)).collect();
    out.into_iter().collect()
}

/// One order's fit (see [`fit`]).
fn fit_order(o: Order, d: &Data, g_sel: &[C64], n: usize, delay: DelaySpec) -> Result<Fitted> {
    {
        let mut starts: Vec<(Vec<f64>, f64)> = Vec::new();
        // Linear fits over a grid of delays (0 to 40 ms), the best three refined.
        let taus: Vec<f64> = match delay {
            DelaySpec::Fixed(t) => vec![t],
            DelaySpec::Auto => (0..=40).map(|k| k as f64 * 1e-3).collect(),
        };
        let mut linear: Vec<(f64, Vec<f64>, f64)> = taus
            .iter()
            .filter_map(|&t| levy_start(o, d, g_sel, t))
            .map(|(p, sign)| (cost_of(&residuals(&p, o, sign, d), n), p, sign))
            .filter(|x| x.0.is_finite())
            .collect();
        linear.sort_by(|a, b| a.0.total_cmp(&b.0));
        starts.extend(linear.into_iter().take(3).map(|(_, p, sg)| (p, sg)));
        for sign in [1.0, -1.0] {
            for spread in [1.0, 0.25] {
                let mut p0 = start(o, d, spread, sign);
                if let DelaySpec::Fixed(t) = delay {
                    p0[1] = t;
                }
                starts.push((p0, sign));
            }
        }
        // Every start for a few iterations, then the two most promising to convergence: most
        // starts creep for the whole iteration budget toward a worse minimum (the pruning
        // halved the fit's time and chose the same models on the shared flights).
        let free = matches!(delay, DelaySpec::Auto);
        let mut runs: Vec<(Vec<f64>, f64, f64, bool)> = starts
            .into_iter()
            .map(|(p0, sign)| {
                let (p, j, done) = minimise(p0, o, sign, d, free, PROBE_ITERS);
                (p, if j.is_finite() { j } else { f64::INFINITY }, sign, done)
            })
            .collect();
        let mut order: Vec<usize> = (0..runs.len()).filter(|&i| runs[i].1.is_finite()).collect();
        order.sort_by(|&a, &b| runs[a].1.total_cmp(&runs[b].1));
        for &i in order.iter().take(2) {
            if !runs[i].3 {
                let (p, j, _) = minimise(runs[i].0.clone(), o, runs[i].2, d, free, MAX_ITERS);
                runs[i].0 = p;
                runs[i].1 = j;
            }
        }
        let best = order
            .iter()
            .map(|&i| &runs[i])
            .filter(|r| r.1.is_finite())
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|r| (r.0.clone(), r.1, r.2));
        let (p, _, sign) = best.ok_or_else(|| Error::InvalidArgument("the fit did not converge".into()))?;
        // One robust re-weighting: a point whose residual is over three times the median's
        // (a bin spoiled by a dropout or a leakage spike) counts a tenth, and the fit is redone
        // from the solution. The cost reported is over the re-weighted points.
        let r = residuals(&p, o, sign, d);
        let per: Vec<f64> = (0..n).map(|i| r[2 * i].powi(2) + r[2 * i + 1].powi(2)).collect();
        let mut sorted = per.clone();
        sorted.sort_by(f64::total_cmp);
        let med = sorted[n / 2].max(1e-12);
        let (p, j, d2) = if per.iter().any(|&v| v > 9.0 * med) {
            let d2 = Data {
                w: d.w.clone(),
                mag_db: d.mag_db.clone(),
                ph_deg: d.ph_deg.clone(),
                wt: d.wt.iter().zip(&per).map(|(&w, &v)| if v > 9.0 * med { 0.1 * w } else { w }).collect(),
            };
            let (p2, j2, _) = minimise(p, o, sign, &d2, matches!(delay, DelaySpec::Auto), MAX_ITERS);
            (p2, j2, Some(d2))
        } else {
            let j = cost_of(&r, n);
            (p, j, None)
        };
        let _ = d2;
        let k = o.params() - usize::from(matches!(delay, DelaySpec::Fixed(_)));
        let nres = 2 * n;
        // Below J_FLOOR differences are estimator noise, not fit (0.1 dB, 0.6°): orders that reach
        // it tie on the cost, and the fewer parameters win.
        let criterion = nres as f64 * (j.max(J_FLOOR) / 20.0).ln() + k as f64 * (nres as f64).ln();
        Ok(Fitted { order: o, model: to_tf(&p, o, sign)?, cost: j, criterion })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn points(g: &TransferFunction) -> Vec<FrdPoint> {
        crate::lti::log_grid(1.0, 150.0, 60)
            .into_iter()
            .map(|w| FrdPoint {
                omega: w,
                g: g.freqresp(w),
                coherence: 0.95,
                random_error: 0.01,
                excitation: 1.0,
                reference_ratio: 1.0,
                contrast: 1.0,
            })
            .collect()
    }

    #[test]
    fn the_analytic_jacobian_is_the_residuals_derivative() {
        let g = TransferFunction::new(vec![9216.69, 23244.8], vec![1.0, 20.8856, 110.458, 860.449]).unwrap();
        let pts = points(&g);
        let d = Data {
            w: pts.iter().map(|p| p.omega).collect(),
            mag_db: pts.iter().map(|p| 20.0 * p.g.norm().log10()).collect(),
            ph_deg: crate::lti::frd::unwrapped_phase(pts.iter().map(|p| &p.g)).iter().map(|p| p.to_degrees()).collect(),
            wt: vec![0.8; pts.len()],
        };
        // 3 poles (a pair and a real one), 2 zeros (a pair), all away from the data.
        let o = Order { poles: 3, zeros: 2 };
        let p = vec![2.0, 0.004, 3.2, (0.4f64).ln(), 2.5, 4.0, (0.9f64).ln()];
        let (r, jac) = residuals_jac(&p, o, 1.0, &d, true);
        assert_eq!(r, residuals(&p, o, 1.0, &d));
        for c in 0..p.len() {
            let h = 1e-6;
            let (mut a, mut b) = (p.clone(), p.clone());
            a[c] += h;
            b[c] -= h;
            let fd = (residuals(&a, o, 1.0, &d) - residuals(&b, o, 1.0, &d)) / (2.0 * h);
            let e = (&fd - jac.column(c)).amax() / fd.amax().max(1.0);
            assert!(e < 1e-6, "column {c}: {e}");
        }
        // A held delay has no column.
        let (_, held) = residuals_jac(&p, o, 1.0, &d, false);
        assert_eq!(held.column(1).amax(), 0.0);
    }

    #[test]
    fn exact_data_are_fitted_exactly_and_the_order_is_found() {
        let g = TransferFunction::new(vec![9216.69, 23244.8], vec![1.0, 20.8856, 110.458, 860.449])
            .unwrap()
            .with_delay(0.006943)
            .unwrap();
        let pts = points(&g);
        let fits = fit(&pts, (1.0, 150.0), &Order::candidates(), DelaySpec::Auto).unwrap();
        let best = fits.iter().min_by(|a, b| a.criterion.total_cmp(&b.criterion)).unwrap();
        assert_eq!(
            best.order,
            Order { poles: 3, zeros: 1 },
            "{:?}",
            fits.iter().map(|f| (f.order, f.cost)).collect::<Vec<_>>()
        );
        assert!(best.cost < 1e-3, "J = {}", best.cost);
        assert!((best.model.delay() - 0.006943).abs() < 1e-5, "τ = {}", best.model.delay());
        for p in &pts {
            let e = (best.model.freqresp(p.omega) - p.g).norm() / p.g.norm();
            assert!(e < 1e-3, "ω {}: {e}", p.omega);
        }
    }
}
