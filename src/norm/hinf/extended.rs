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
//! Brent's search in `ln ω`, to 1e-8 of the bracket between their neighbours. A sharp peak sits at a lightly damped
//! pole's frequency, which is on the list; a broad one is on the grid.

use super::Evaluator;
use crate::linalg::C64;
use crate::norm::refine_peak_tol;

/// Points per decade of the double-double grid.
const PER_DECADE: f64 = 5.0;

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
        if pts[i] == 0.0 {
            continue;
        }
        // Bracketed by the neighbours; Brent's search in ln ω to 1e-8 of that.
        let lo = if i > 0 && pts[i - 1] > 0.0 { pts[i - 1] } else { pts[i] / 2.0 };
        let hi = pts.get(i + 1).copied().unwrap_or(2.0 * pts[i]);
        let width = 0.5 * (hi / lo).ln();
        let (w, v, _) = refine_peak_tol(|w| sigma(ev, w), pts[i], width, 1e-8);
        if v > best.1 {
            best = (w, v);
        }
    }
    best
}
