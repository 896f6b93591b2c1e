//! The peak searched again in double-double, for a realisation that double precision cannot
//! evaluate.
//!
//! The Hamiltonian iteration and the certificate rest on double-precision evaluations of
//! `σ_max(G(jω))`. When `jωI − A` is so ill-conditioned that iterative refinement does not
//! converge (a feedback-connected weighted sensitivity in coordinates of condition 1e5, say),
//! those evaluations are off by percent and the search follows them to a wrong peak: both
//! attune and AB13DD returned values 5 % low on such realisations, against a double-double
//! evaluation of the same matrices. Here every evaluation is in double-double
//! ([`crate::linalg::dd`]): ω = 0, every pole's natural and damped frequency, the previous
//! peak and a log grid of [`PER_DECADE`] points per decade from a decade below the slowest
//! pole to a decade above the fastest; the three largest local maxima are then refined by
//! golden-section search in `ln ω` to 1e-10 relative. A sharp peak sits at a lightly damped
//! pole's frequency, which is on the list; a broad one is on the grid.

use super::Evaluator;
use crate::linalg::C64;

/// Points per decade of the double-double grid.
const PER_DECADE: f64 = 10.0;
/// Relative bracket at which a golden-section refinement stops.
const BRACKET: f64 = 1e-10;

fn sigma(ev: &mut Evaluator, w: f64) -> f64 {
    ev.evaluations += 1;
    let v = crate::lti::sigma_max(&ev.fr.eval_rational_dd(C64::new(0.0, w)));
    if v.is_nan() {
        f64::INFINITY
    } else {
        v
    }
}

/// The largest `σ_max` found, as `(ω, value)`, with every evaluation in double-double.
pub(super) fn search(ev: &mut Evaluator, poles: &[C64], previous: f64) -> (f64, f64) {
    let mut pts: Vec<f64> = vec![0.0];
    if previous.is_finite() && previous > 0.0 {
        pts.push(previous);
    }
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for p in poles.iter().filter(|p| p.im >= 0.0) {
        let wn = p.norm();
        if wn > 0.0 {
            lo = lo.min(wn);
            hi = hi.max(wn);
            pts.push(wn);
            if p.im > 0.0 {
                pts.push(p.im);
            }
        }
    }
    if lo.is_finite() && hi > 0.0 {
        let (lo, hi) = (lo / 10.0, hi * 10.0);
        let k = ((hi / lo).log10() * PER_DECADE).ceil().clamp(2.0, 4000.0) as usize;
        let step = (hi / lo).ln() / k as f64;
        pts.extend((0..=k).map(|i| lo * (step * i as f64).exp()));
    }
    pts.sort_by(f64::total_cmp);
    pts.dedup();
    let vals: Vec<f64> = pts.iter().map(|&w| sigma(ev, w)).collect();
    // Local maxima, largest first.
    let mut maxima: Vec<usize> = (0..pts.len())
        .filter(|&i| (i == 0 || vals[i] >= vals[i - 1]) && (i + 1 == pts.len() || vals[i] >= vals[i + 1]))
        .collect();
    maxima.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
    let mut best = (pts[maxima[0]], vals[maxima[0]]);
    for &i in maxima.iter().take(3) {
        if !vals[i].is_finite() {
            return (pts[i], vals[i]);
        }
        let a = if i > 0 { pts[i - 1] } else { 0.0 };
        let Some(&b) = pts.get(i + 1) else { continue };
        let (w, v) = golden(ev, a, b);
        if v > best.1 {
            best = (w, v);
        }
    }
    best
}

/// Golden-section search for the maximum on `[a, b]`: in `ln ω`, or in ω when `a = 0`.
fn golden(ev: &mut Evaluator, a: f64, b: f64) -> (f64, f64) {
    let log = a > 0.0;
    type Map = fn(f64) -> f64;
    let (to, from): (Map, Map) = if log { (f64::ln, f64::exp) } else { (|x| x, |x| x) };
    let (mut lo, mut hi) = (to(a), to(b));
    let phi = (5f64.sqrt() - 1.0) / 2.0;
    let mut x1 = hi - phi * (hi - lo);
    let mut x2 = lo + phi * (hi - lo);
    let mut f1 = sigma(ev, from(x1));
    let mut f2 = sigma(ev, from(x2));
    for _ in 0..200 {
        let width = if log { hi - lo } else { (hi - lo) / b };
        if width <= BRACKET {
            break;
        }
        if f1 > f2 {
            (hi, x2, f2) = (x2, x1, f1);
            x1 = hi - phi * (hi - lo);
            f1 = sigma(ev, from(x1));
        } else {
            (lo, x1, f1) = (x1, x2, f2);
            x2 = lo + phi * (hi - lo);
            f2 = sigma(ev, from(x2));
        }
    }
    if f1 > f2 {
        (from(x1), f1)
    } else {
        (from(x2), f2)
    }
}
