//! A second estimate of the delay, from the measured phase alone: the fitted model's poles and
//! zeros play no part in it, so they cannot absorb a delay error unseen.
//!
//! Above the slowest dynamics the phase of `G(jω) = R(jω) e^{−jωτ}` is
//! `φ(ω) = a − ωτ + b/ω + c/ω³ + …`: every pole or zero well below ω contributes a constant and odd
//! powers of `1/ω` (`arctan(ω/p) = π/2 − p/ω + p³/(3ω³) − …`). Over the top half of the band (in
//! log frequency) the measured phase is fitted by weighted least squares to that form, each
//! point weighted by its phase variance (the random error from its coherence and averages);
//! `τ` is the slope. Its standard error is the larger of the weights' (scaled up by the
//! residual scatter when that is larger) and the jackknife's: over an octave or two, four
//! terms make the slope sensitive to single points, which the weights alone do not count.

//! Two things this cannot see, and the report says so where they matter:
//! - a pole or zero *above* the band is, inside the band, indistinguishable from delay
//!   (`arctan(ω/p) ≈ ω/p`): every estimate from in-band data, this one and the fit alike, counts
//!   it as `1/p` of delay;
//! - a lightly damped mode (ζ < 0.3) in the top half of the band turns the phase by 180° over a
//!   few points. The fitted model's own lightly damped poles and zeros are removed from the
//!   measured phase first; their frequency and damping are fixed by the magnitude peak, not by
//!   the phase slope. Where that leaves too few points or too large an error, the estimate is
//!   reported with it, and the comparison is said to be inconclusive.
//!
//! On the four independent flights of `docs/reference/identify.md` (true delays 4.5 and 15 ms)
//! it gives 4.49 ± 1.2, 2.57 ± 1.3, 51 ± 58 and 15.1 ± 12 ms: it resolves a disagreement of
//! about 2.5 ms on the best of them, and says when it cannot resolve 1 ms.

use super::spectra::FrdPoint;
use super::DELAY_AGREEMENT;
use crate::linalg::C64;
use crate::lti::TransferFunction;
use nalgebra::{DMatrix, DVector};

/// Standard errors a disagreement must exceed to be reported.
pub const SIGMAS: f64 = 2.0;
/// Modes with less damping than this are removed from the phase before its slope is taken.
pub const LIGHT_DAMPING: f64 = 0.3;
/// The fewest points the estimate is made from.
pub const MIN_POINTS: usize = 8;

/// The phase-slope estimate of the delay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DelayEstimate {
    /// The delay (s).
    pub delay: f64,
    /// Its standard error (s).
    pub sigma: f64,
    /// The frequencies (rad/s) it was taken over.
    pub band: (f64, f64),
    /// Points used.
    pub points: usize,
}

impl DelayEstimate {
    /// Whether it disagrees with `fitted` (s): by more than [`DELAY_AGREEMENT`] and more than
    /// [`SIGMAS`] standard errors.
    pub fn disagrees(&self, fitted: f64) -> bool {
        let d = (self.delay - fitted).abs();
        d > DELAY_AGREEMENT && d > SIGMAS * self.sigma
    }
    /// Whether it is too uncertain to show a [`DELAY_AGREEMENT`] at all.
    pub fn inconclusive(&self) -> bool {
        SIGMAS * self.sigma > DELAY_AGREEMENT
    }
}

/// The lightly damped poles and zeros of `model` (upper half plane only), as `(root, is_pole)`.
fn light_modes(model: &TransferFunction) -> Vec<(C64, bool)> {
    let mut out = Vec::new();
    for (p, roots) in [(true, model.poles()), (false, model.zeros())] {
        for r in roots.unwrap_or_default() {
            if r.im > 0.0 && r.norm() > 0.0 && -r.re / r.norm() < LIGHT_DAMPING {
                out.push((r, p));
            }
        }
    }
    out
}

/// The phase (rad) of the modes at `w`: a pole pair's `−∠((jω−p)(jω−p̄))`, a zero pair's `+`.
fn modes_phase(modes: &[(C64, bool)], w: f64) -> f64 {
    let s = C64::new(0.0, w);
    modes.iter().map(|&(r, pole)| ((s - r) * (s - r.conj())).arg() * if pole { -1.0 } else { 1.0 }).sum()
}

/// The delay from the measured phase's slope over the top half of `band` (see the module
/// doc), with `model`'s lightly damped modes removed; `None` with fewer than [`MIN_POINTS`]
/// points there.
pub fn phase_slope(frd: &[FrdPoint], band: (f64, f64), model: &TransferFunction) -> Option<DelayEstimate> {
    let lo = (band.0 * band.1).sqrt();
    let sel: Vec<&FrdPoint> = frd.iter().filter(|p| p.omega >= lo && p.omega <= band.1).collect();
    if sel.len() < MIN_POINTS {
        return None;
    }
    let modes = light_modes(model);
    // Modes' phase unwrapped along ω too, so the difference stays continuous through them.
    let measured = crate::lti::frd::unwrapped_phase(sel.iter().map(|p| &p.g));
    let mut mode_ph: Vec<f64> = Vec::with_capacity(sel.len());
    for p in &sel {
        let v = modes_phase(&modes, p.omega);
        mode_ph.push(mode_ph.last().map_or(v, |&prev| crate::lti::frd::unwrap_near(v, prev)));
    }
    let n = sel.len();
    // The phase's standard deviation (rad) is about |G|'s relative random error.
    let sd: Vec<f64> = sel.iter().map(|p| p.random_error.max(1e-4)).collect();
    let target: Vec<f64> = (0..n).map(|i| measured[i] - mode_ph[i]).collect();
    let (delay, sigma_ls) = weighted_fit(&sel, &target, &sd)?;
    // Over an octave or two, four terms make the slope sensitive to single points (a point at
    // the top that the excitation only leaks into moves it by milliseconds): the jackknife's
    // spread counts that, where the weights alone do not.
    let mut leave_one_out = Vec::with_capacity(n);
    for i in 0..n {
        let keep = |v: &[f64]| v.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, x)| *x).collect::<Vec<f64>>();
        let pts: Vec<&FrdPoint> = sel.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, p)| *p).collect();
        leave_one_out.push(weighted_fit(&pts, &keep(&target), &keep(&sd))?.0);
    }
    let mean = leave_one_out.iter().sum::<f64>() / n as f64;
    let jack = ((n - 1) as f64 / n as f64 * leave_one_out.iter().map(|t| (t - mean).powi(2)).sum::<f64>()).sqrt();
    let sigma = sigma_ls.max(jack);
    (delay.is_finite() && sigma.is_finite()).then_some(DelayEstimate {
        delay,
        sigma,
        band: (sel[0].omega, sel[n - 1].omega),
        points: n,
    })
}

/// Weighted least squares of `target` on `a − ωτ + b/ω + c/ω³` with standard deviations `sd`:
/// `(τ, τ's standard error)`, the error scaled up by the residual scatter when that is larger.
fn weighted_fit(sel: &[&FrdPoint], target: &[f64], sd: &[f64]) -> Option<(f64, f64)> {
    let (n, k) = (sel.len(), 4);
    let mut a = DMatrix::<f64>::zeros(n, k);
    let mut y = DVector::<f64>::zeros(n);
    for (i, p) in sel.iter().enumerate() {
        let w = p.omega;
        for (j, v) in [1.0, -w, 1.0 / w, 1.0 / (w * w * w)].iter().enumerate() {
            a[(i, j)] = v / sd[i];
        }
        y[i] = target[i] / sd[i];
    }
    // Columns scaled to unit norm, so the normal equations are well conditioned across the
    // powers of ω.
    let scale: Vec<f64> = (0..k).map(|j| a.column(j).norm().max(f64::MIN_POSITIVE)).collect();
    for (j, s) in scale.iter().enumerate() {
        a.column_mut(j).scale_mut(1.0 / s);
    }
    let x = a.clone().svd(true, true).solve(&y, 1e-12).ok()?;
    let r = &y - &a * &x;
    let s2 = (r.norm_squared() / (n - k).max(1) as f64).max(1.0);
    let cov = (a.transpose() * &a).try_inverse()?;
    Some((x[1] / scale[1], (cov[(1, 1)] * s2).sqrt() / scale[1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frd(g: &TransferFunction, w: &[f64], err: f64) -> Vec<FrdPoint> {
        w.iter()
            .map(|&w| FrdPoint {
                omega: w,
                g: g.freqresp(w),
                coherence: 0.99,
                random_error: err,
                excitation: 1.0,
                reference_ratio: f64::INFINITY,
                contrast: 100.0,
            })
            .collect()
    }

    fn log_grid(a: f64, b: f64, n: usize) -> Vec<f64> {
        (0..n).map(|i| a * (b / a).powf(i as f64 / (n - 1) as f64)).collect()
    }

    #[test]
    fn the_slope_finds_the_delay_of_a_rate_plant_without_its_poles() {
        // The independent flights' small quad (truth D): 3/1 with 4.5 ms.
        let g = TransferFunction::new(vec![3200.0, 16000.0], vec![1.0, 45.0, 260.0, 1200.0])
            .unwrap()
            .with_delay(0.0045)
            .unwrap();
        let e = phase_slope(&frd(&g, &log_grid(10.0, 150.0, 60), 0.01), (10.0, 150.0), &g).unwrap();
        assert!((e.delay - 0.0045).abs() < 0.5e-3, "{e:?}");
        assert!(!e.disagrees(0.0045));
        // A fit that put 2 ms of delay into poles and zeros is caught.
        assert!(e.disagrees(0.0015), "{e:?}");
    }

    #[test]
    fn a_lightly_damped_mode_in_the_band_is_removed_first() {
        // Truth E: a 60 rad/s frame mode (ζ 0.05) in the top of the band, 15 ms.
        let g = TransferFunction::new(vec![3_240_000.0], vec![1.0, 20.0, 3714.0, 50580.0, 108000.0])
            .unwrap()
            .with_delay(0.015)
            .unwrap();
        let e = phase_slope(&frd(&g, &log_grid(10.0, 110.0, 80), 0.01), (10.0, 110.0), &g).unwrap();
        assert!((e.delay - 0.015).abs() < 0.5e-3, "{e:?}");
        // Without the mode removed the slope is meaningless: the test would fail.
        let plain = TransferFunction::new(vec![1.0], vec![1.0, 1.0]).unwrap();
        let bad = phase_slope(&frd(&g, &log_grid(10.0, 110.0, 80), 0.01), (10.0, 110.0), &plain).unwrap();
        assert!((bad.delay - 0.015).abs() > 5e-3, "{bad:?}");
    }

    #[test]
    fn too_few_points_give_no_estimate() {
        let g = TransferFunction::new(vec![1.0], vec![1.0, 1.0, 0.0]).unwrap();
        assert!(phase_slope(&frd(&g, &log_grid(10.0, 100.0, 10), 0.01), (10.0, 100.0), &g).is_none());
    }
}
