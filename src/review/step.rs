//! The closed-loop step response, setpoint → rate, measured from an ordinary flight by
//! regularised deconvolution.
//!
//! The rate is modelled as the setpoint through an unknown impulse response of `m` taps
//! (`length_s`), `y_k = Σ_j h_j r_{k−j} + v_k`. The finite-impulse-response Wiener filter
//! solves the normal equations `(R + λI) h = p`, `R` the setpoint's autocorrelation (Toeplitz)
//! and `p` its cross-correlation with the rate, both summed over the windows in which the
//! setpoint moves ([`StepOptions::min_activity`]); `λ` (Tikhonov, relative to `R`'s diagonal)
//! keeps the solve from inventing what the setpoint does not excite. The step response is the
//! running sum of `h`. Flight Review and PID-Analyzer deconvolve window by window in the
//! frequency domain (`H = Y R*/(|R|² + λ)`, tapered); the time-domain normal equations need no
//! taper and no circular wrap, and give the same estimator for long windows.
//!
//! The confidence comes from two places:
//! * **the spread:** the active windows are split into groups, and the step is solved again
//!   with each group left out (the jackknife); its standard deviation, per time, is the
//!   estimate's random error;
//! * **the setpoint's spectrum:** `excited_hz`, up to which the setpoint's coherence with the
//!   rate stays above 0.5 (and its power within 50 dB of its peak). A step response needs
//!   content beyond the loop's bandwidth (`0.35/t_rise`): the simulated stick flights of the
//!   tests, excited to 1.8 times it, measure their true step to within 0.02 rms.
//!
//! Written here because no crate estimates step responses from flight data; the solve is
//! nalgebra's Cholesky.

use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Options of [`measured_step`].
#[derive(Clone, Debug, PartialEq)]
pub struct StepOptions {
    /// Length of the windows that are kept or dropped by their activity (s).
    pub window_s: f64,
    /// Length of the step response (s): the impulse response's taps.
    pub length_s: f64,
    /// A window is used when its setpoint's standard deviation is at least this (rad/s).
    pub min_activity: f64,
    /// Fewer active windows than this is no estimate.
    pub min_windows: usize,
    /// `λ` relative to the mean of `R`'s diagonal.
    pub regularisation: f64,
}

impl Default for StepOptions {
    fn default() -> Self {
        // 5 deg/s: below it a stick input is lost in the loop's own disturbances; PID-Analyzer
        // separates its low- and high-input responses at 500 deg/s of setpoint, far above.
        StepOptions {
            window_s: 2.0,
            length_s: 0.5,
            min_activity: 5f64.to_radians(),
            min_windows: 4,
            regularisation: 1e-3,
        }
    }
}

/// Rise time, overshoot, settling of a step response.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StepFigures {
    /// The value it settles at: the mean over the last fifth of the response.
    pub final_value: f64,
    /// 10 % → 90 % of the final value (s).
    pub rise_s: Option<f64>,
    /// To 10 % of the final value (s): the delay and the first lag.
    pub delay_s: Option<f64>,
    /// `(max − final)/final` (%), 0 without overshoot.
    pub overshoot_pct: f64,
    /// The last time it is outside ±5 % of the final value (s).
    pub settling_s: Option<f64>,
}

/// Band of [`StepFigures::settling_s`].
pub const SETTLING_BAND: f64 = 0.05;

impl StepFigures {
    /// The figures of `y` sampled at `t`.
    pub fn of(t: &[f64], y: &[f64]) -> StepFigures {
        let n = y.len().min(t.len());
        if n == 0 {
            return StepFigures { final_value: 0.0, rise_s: None, delay_s: None, overshoot_pct: 0.0, settling_s: None };
        }
        let (t, y) = (&t[..n], &y[..n]);
        let tail = &y[n - (n / 5).max(1)..];
        let fin = tail.iter().sum::<f64>() / tail.len() as f64;
        let cross = |level: f64| -> Option<f64> {
            let target = level * fin;
            if (y[0] - target) * fin.signum() >= 0.0 {
                return Some(t[0]);
            }
            (1..n).find(|&k| (y[k] - target) * fin.signum() >= 0.0).map(|k| {
                let (a, b) = (y[k - 1], y[k]);
                let f = if b != a { ((target - a) / (b - a)).clamp(0.0, 1.0) } else { 0.0 };
                t[k - 1] + f * (t[k] - t[k - 1])
            })
        };
        let (t10, t90) = (cross(0.1), cross(0.9));
        let peak = y.iter().map(|v| v * fin.signum()).fold(f64::NEG_INFINITY, f64::max) * fin.signum();
        let overshoot = if fin != 0.0 { ((peak - fin) / fin * 100.0).max(0.0) } else { 0.0 };
        // The time after the last sample outside the band; none when the last one is (it has not
        // settled), the start when none is.
        let settling = if fin != 0.0 {
            match (0..n).rev().find(|&k| (y[k] - fin).abs() > SETTLING_BAND * fin.abs()) {
                None => Some(t[0]),
                Some(k) if k + 1 < n => Some(t[k + 1]),
                Some(_) => None,
            }
        } else {
            None
        };
        StepFigures {
            final_value: fin,
            rise_s: t10.zip(t90).map(|(a, b)| b - a),
            delay_s: t10,
            overshoot_pct: overshoot,
            settling_s: settling,
        }
    }

    /// The loop's bandwidth that the rise time implies (Hz), `0.35/t_rise`.
    pub fn bandwidth_hz(&self) -> Option<f64> {
        self.rise_s.filter(|&r| r > 0.0).map(|r| 0.35 / r)
    }
}

/// How far the estimate can be trusted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Confidence {
    /// Spread ≤ [`SPREAD_GOOD`] and the setpoint excites [`EXCITED_GOOD`] times the loop's
    /// bandwidth.
    Good,
    /// Spread ≤ [`SPREAD_USABLE`] and the setpoint excites the loop's bandwidth.
    Marginal,
    /// Neither: no verdict can rest on it.
    Poor,
}

/// A good estimate's setpoint excites this many times the loop's bandwidth.
pub const EXCITED_GOOD: f64 = 1.5;
/// Root-mean-square jackknife spread (of a unit step) of a good estimate.
pub const SPREAD_GOOD: f64 = 0.05;
/// And of a usable one.
pub const SPREAD_USABLE: f64 = 0.1;
/// The setpoint's "excited" band ends where its power is this far below its peak (dB)…
pub const EXCITED_DB: f64 = 50.0;
/// …or where its coherence with the rate falls below this: above it the rate is mostly what
/// the setpoint did not cause (noise, disturbances).
pub const EXCITED_COHERENCE: f64 = 0.5;

/// A measured step response.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeasuredStep {
    /// Times from the step (s).
    pub t: Vec<f64>,
    /// The response to a unit setpoint step.
    pub y: Vec<f64>,
    /// Its jackknife standard deviation, per time.
    pub spread: Vec<f64>,
    /// The spread's root mean square.
    pub spread_rms: f64,
    /// Windows used (the setpoint moved) and windows in the record.
    pub windows_used: usize,
    pub windows: usize,
    /// The setpoint's standard deviation over the used windows (rad/s).
    pub activity: f64,
    /// The top of the band the setpoint excites (Hz): coherence ≥ [`EXCITED_COHERENCE`].
    pub excited_hz: f64,
    pub figures: StepFigures,
    pub confidence: Confidence,
    /// Why the confidence is not good, in a sentence.
    pub confidence_reason: Option<String>,
}

/// The outcome of [`measured_step`].
#[derive(Clone, Debug, PartialEq)]
pub enum StepEstimate {
    Measured(MeasuredStep),
    /// The record cannot support an estimate: why, and what to fly.
    Refused(String),
}

/// The step response of the loop from setpoint `r` to rate `y`, sampled every `dt` seconds.
pub fn measured_step(r: &[f64], y: &[f64], dt: f64, opts: &StepOptions) -> Result<StepEstimate> {
    if r.len() != y.len() {
        return Err(Error::Dimension(format!("setpoint of {} samples, rate of {}", r.len(), y.len())));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::InvalidArgument(format!("sample interval {dt} s must be > 0")));
    }
    for (name, v) in [("window_s", opts.window_s), ("length_s", opts.length_s), ("regularisation", opts.regularisation)]
    {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::InvalidArgument(format!("{name} = {v} must be > 0")));
        }
    }
    if opts.min_windows < 2 {
        return Err(Error::InvalidArgument(format!(
            "min_windows = {}: the spread and the coherence need at least 2 windows",
            opts.min_windows
        )));
    }
    if r.iter().chain(y).any(|v| !v.is_finite()) {
        return Err(Error::NonFinite("the setpoint or the rate".into()));
    }
    let m = ((opts.length_s / dt).round() as usize).max(8);
    let nw = ((opts.window_s / dt).round() as usize).max(2 * m);
    let windows = r.len() / nw;
    let mut active = Vec::new();
    let mut activity = 0.0;
    for w in 0..windows {
        let s = &r[w * nw..(w + 1) * nw];
        let mean = s.iter().sum::<f64>() / nw as f64;
        let sd = (s.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / nw as f64).sqrt();
        if sd >= opts.min_activity {
            active.push(w);
            activity += sd * sd;
        }
    }
    if active.len() < opts.min_windows {
        return Ok(StepEstimate::Refused(format!(
            "the setpoint moves (standard deviation ≥ {} deg/s) in {} of the {} windows of {} s, fewer than the {} an \
             estimate needs: fly stick inputs on this axis (quick rolls, pitch or yaw pumps) for 30 s or more",
            crate::fmt_short(opts.min_activity.to_degrees(), 3),
            active.len(),
            windows,
            crate::fmt_short(nw as f64 * dt, 3),
            opts.min_windows
        )));
    }
    let activity = (activity / active.len() as f64).sqrt();
    // Per group of active windows: the normal equations of the outputs in those windows,
    // `R = Σ_k φ_k φ_kᵀ` and `p = Σ_k φ_k y_k` with `φ_k = (r_k … r_{k−m+1})` (the covariance
    // method: each output's whole history is in the sum, so nothing before a window is left
    // out of its regressors). An output needs its `m` past setpoints inside the active run of
    // windows it belongs to.
    let groups = active.len().min(8);
    let mut acc = vec![(DMatrix::<f64>::zeros(m, m), DVector::<f64>::zeros(m)); groups];
    for (i, &w) in active.iter().enumerate() {
        let run_start = {
            let mut s = w;
            while s > 0 && active.binary_search(&(s - 1)).is_ok() {
                s -= 1;
            }
            s * nw
        };
        let (a, b) = ((w * nw).max(run_start + m - 1), (w + 1) * nw);
        if a >= b {
            continue;
        }
        let (rm, pv) = &mut acc[i * groups / active.len()];
        let mut row0 = vec![0.0; m];
        for (j, v) in row0.iter_mut().enumerate() {
            *v = (a..b).map(|k| r[k] * r[k - j]).sum();
        }
        for j in 0..m {
            pv[j] += (a..b).map(|k| y[k] * r[k - j]).sum::<f64>();
        }
        // R[i+1][j+1] = R[i][j] + r[a−1−i] r[a−1−j] − r[b−1−i] r[b−1−j] (the range shifted by one).
        let mut cur = DMatrix::<f64>::zeros(m, m);
        for j in 0..m {
            cur[(0, j)] = row0[j];
        }
        for i in 1..m {
            for j in i..m {
                let v = cur[(i - 1, j - 1)] + r[a - i] * r[a - j] - r[b - i] * r[b - j];
                cur[(i, j)] = v;
            }
        }
        for i in 0..m {
            for j in i..m {
                rm[(i, j)] += cur[(i, j)];
                if i != j {
                    rm[(j, i)] += cur[(i, j)];
                }
            }
        }
    }
    let sum = |skip: Option<usize>| {
        let mut rm = DMatrix::<f64>::zeros(m, m);
        let mut pv = DVector::<f64>::zeros(m);
        for (_, (a, b)) in acc.iter().enumerate().filter(|(g, _)| Some(*g) != skip) {
            rm += a;
            pv += b;
        }
        (rm, pv)
    };
    let solve = |rm: &DMatrix<f64>, pv: &DVector<f64>| -> Result<Vec<f64>> {
        let lambda = opts.regularisation * rm.diagonal().mean();
        let mut a = rm.clone();
        for i in 0..m {
            a[(i, i)] += lambda;
        }
        let chol = a.cholesky().ok_or_else(|| {
            Error::InvalidArgument(
                "the setpoint's autocorrelation is not positive definite (a constant setpoint?)".into(),
            )
        })?;
        let h = chol.solve(pv);
        let mut s = 0.0;
        Ok(h.iter()
            .map(|v| {
                s += v;
                s
            })
            .collect())
    };
    let (rxx, pxy) = sum(None);
    let step = solve(&rxx, &pxy)?;
    let mut spread = vec![0.0; m];
    if groups >= 2 {
        let loo: Vec<Vec<f64>> =
            (0..groups).map(|g| sum(Some(g))).map(|(a, b)| solve(&a, &b)).collect::<Result<_>>()?;
        let k = groups as f64;
        for i in 0..m {
            let mean = loo.iter().map(|s| s[i]).sum::<f64>() / k;
            spread[i] = ((k - 1.0) / k * loo.iter().map(|s| (s[i] - mean).powi(2)).sum::<f64>()).sqrt();
        }
    }
    let spread_rms = (spread.iter().map(|v| v * v).sum::<f64>() / m as f64).sqrt();
    let t: Vec<f64> = (0..m).map(|k| k as f64 * dt).collect();
    let figures = StepFigures::of(&t, &step);
    let excited_hz = excited_band(r, y, &active, nw, dt);
    let bw = figures.bandwidth_hz();
    let (confidence, reason) = match bw {
        None if figures.rise_s == Some(0.0) => (
            Confidence::Poor,
            Some("the estimate rises within one sample: the log is too slow for this loop".to_string()),
        ),
        None => (Confidence::Poor, Some("the estimate does not rise to 90 % of its final value".to_string())),
        Some(bw) if spread_rms <= SPREAD_GOOD && excited_hz >= EXCITED_GOOD * bw => (Confidence::Good, None),
        Some(bw) if spread_rms <= SPREAD_USABLE && excited_hz >= bw => (
            Confidence::Marginal,
            Some(if spread_rms > SPREAD_GOOD {
                format!("the estimate varies by {} rms from one part of the flight to another", crate::fmt_short(spread_rms, 2))
            } else {
                format!(
                    "the setpoint excites up to {} Hz, less than {EXCITED_GOOD} times the loop's {} Hz",
                    crate::fmt_short(excited_hz, 3),
                    crate::fmt_short(bw, 3)
                )
            }),
        ),
        Some(bw) => (
            Confidence::Poor,
            Some(format!(
                "the estimate varies by {} rms (usable ≤ {SPREAD_USABLE}) and the setpoint excites up to {} Hz (the loop's \
                 bandwidth is {} Hz): fly sharper stick inputs",
                crate::fmt_short(spread_rms, 2),
                crate::fmt_short(excited_hz, 3),
                crate::fmt_short(bw, 3)
            )),
        ),
    };
    Ok(StepEstimate::Measured(MeasuredStep {
        t,
        y: step,
        spread,
        spread_rms,
        windows_used: active.len(),
        windows,
        activity,
        excited_hz,
        figures,
        confidence,
        confidence_reason: reason,
    }))
}

/// The top of the band the setpoint excites, over the active windows (Hz): the highest
/// frequency below which the coherence of setpoint and rate stays at least
/// [`EXCITED_COHERENCE`] and the setpoint's power within [`EXCITED_DB`] of its peak (both
/// smoothed over a third of an octave: single bins of a stick's spectrum dip).
fn excited_band(r: &[f64], y: &[f64], active: &[usize], nw: usize, dt: f64) -> f64 {
    let (spec, coh) = super::noise::coherence_windows(r, y, active.iter().map(|&w| w * nw), nw, dt);
    let top = spec.psd.iter().skip(1).copied().fold(0.0, f64::max);
    let floor = top * 10f64.powf(-EXCITED_DB / 10.0);
    let power = super::noise::smoothed(&spec, 1.0 / 3.0);
    let coh = super::noise::smoothed(&super::noise::Spectrum { f_hz: spec.f_hz.clone(), psd: coh }, 1.0 / 3.0);
    let mut edge = spec.f_hz.get(1).copied().unwrap_or(0.0);
    for k in 1..spec.f_hz.len() {
        if power[k] < floor || coh[k] < EXCITED_COHERENCE {
            break;
        }
        edge = spec.f_hz[k];
    }
    edge
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A first-order loop `y' = (r − y)/τ`, discretised exactly, driven by random steps.
    fn flight(tau: f64, noise: f64, dt: f64, n: usize) -> (Vec<f64>, Vec<f64>) {
        let a = (-dt / tau).exp();
        let mut state = 12345u64;
        let mut rnd = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let (mut r, mut y) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let (mut level, mut x) = (0.0, 0.0);
        for k in 0..n {
            if k % 97 == 0 {
                level = rnd() * 2.0;
            }
            r.push(level);
            y.push(x + noise * rnd());
            x = a * x + (1.0 - a) * level;
        }
        (r, y)
    }

    #[test]
    fn a_first_order_loop_is_recovered_with_its_figures() {
        let (dt, tau) = (0.002, 0.03);
        let (r, y) = flight(tau, 0.02, dt, 30_000);
        let StepEstimate::Measured(s) = measured_step(&r, &y, dt, &StepOptions::default()).unwrap() else {
            panic!("refused")
        };
        // The discrete loop's step: 1 − a^k (the rate read before the update).
        let a = (-dt / tau).exp();
        let err = s.y.iter().enumerate().map(|(k, v)| (v - (1.0 - a.powi(k as i32))).abs()).fold(0.0, f64::max);
        assert!(err < 0.01, "max error {err}");
        let rise = s.figures.rise_s.unwrap();
        assert!((rise - tau * 9f64.ln()).abs() < 0.1 * tau * 9f64.ln(), "{rise}");
        assert!(s.figures.overshoot_pct < 2.0 && (s.figures.final_value - 1.0).abs() < 0.02, "{:?}", s.figures);
        assert_eq!(s.confidence, Confidence::Good, "{:?}", s.confidence_reason);
    }

    #[test]
    fn a_quiet_stick_is_refused_with_the_reason() {
        let (r, y) = flight(0.03, 0.02, 0.002, 30_000);
        let quiet: Vec<f64> = r.iter().map(|v| v * 0.01).collect();
        match measured_step(&quiet, &y, 0.002, &StepOptions::default()).unwrap() {
            StepEstimate::Refused(why) => assert!(why.contains("stick inputs"), "{why}"),
            StepEstimate::Measured(_) => panic!("a quiet stick gave an estimate"),
        }
    }

    #[test]
    fn regression_settling_rise_and_empty_records() {
        let t: Vec<f64> = (0..10).map(|k| k as f64 * 0.01).collect();
        // Never outside the band: settled from the start; still outside at the end: not settled
        // (it once read as settled at the last sample); a rise within the first sample is 0.
        assert_eq!(StepFigures::of(&t, &[1.0; 10]).settling_s, Some(0.0));
        let ringing: Vec<f64> = (0..10).map(|k| if k % 2 == 0 { 1.2 } else { 0.8 }).collect();
        assert_eq!(StepFigures::of(&t, &ringing).settling_s, None);
        assert_eq!(StepFigures::of(&t, &[1.0; 10]).rise_s, Some(0.0));
        let e = StepFigures::of(&[], &[]);
        assert!(e.rise_s.is_none() && e.settling_s.is_none());
        // One window cannot give a spread or a coherence.
        let (r, y) = flight(0.03, 0.02, 0.002, 30_000);
        let one = StepOptions { min_windows: 1, ..StepOptions::default() };
        assert!(measured_step(&r, &y, 0.002, &one).is_err());
    }

    #[test]
    fn the_figures_of_a_second_order_step() {
        // ζ = 0.5, ω = 20 rad/s: overshoot e^{−πζ/√(1−ζ²)} = 16.3 %.
        let (z, w) = (0.5f64, 20.0f64);
        let wd = w * (1.0 - z * z).sqrt();
        let t: Vec<f64> = (0..2000).map(|k| k as f64 * 1e-3).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| 1.0 - (-z * w * t).exp() * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin()))
            .collect();
        let f = StepFigures::of(&t, &y);
        assert!((f.overshoot_pct - 16.3).abs() < 0.1, "{f:?}");
        assert!((f.final_value - 1.0).abs() < 1e-3);
        // Settling to 5 %: about 3/(ζω) = 0.3 s for the envelope; the last exit is earlier.
        let s = f.settling_s.unwrap();
        assert!(s > 0.15 && s < 0.35, "{s}");
    }
}
