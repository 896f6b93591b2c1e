//! The review of a flight: did the vehicle fly as the model said it would?
//!
//! From any flight with stick or setpoint activity (no sweep), per axis:
//! * [`step::measured_step`]: the closed-loop step response, setpoint → rate, by regularised
//!   deconvolution, with its confidence;
//! * [`compare`]: against the response the model predicts in the autopilot's loop as it samples
//!   it (`crate::loops::sampled::Sampling::rate_step`), with the vehicle's gains and filters;
//! * [`noise_report`]: the rate's and the D term's spectra, their peaks, where a notch
//!   would help and whether the D term's noise is high.
//!
//! The thresholds of the verdicts are constants here, each with its reason.

pub mod noise;
pub mod step;

use crate::linalg::C64;
use serde::Serialize;
pub use step::{measured_step, Confidence, MeasuredStep, StepEstimate, StepFigures, StepOptions};

/// The model predicts the flight when the two steps differ by at most this, root mean square
/// over the response, in units of the step. The simulated flights of the tests measure their
/// true step to within 0.02 rms; flown with 1.6 times the P and D the log records, the steps
/// differ by about 0.09.
pub const RMS_PREDICTS: f64 = 0.05;

/// Whether the model predicts the flight.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Prediction {
    /// The steps agree within [`RMS_PREDICTS`].
    Predicts,
    /// They do not.
    DoesNotPredict,
    /// The measured step is too uncertain for a verdict: poor confidence, or a difference
    /// within twice its spread.
    Inconclusive,
}

impl Prediction {
    /// `predicts`, `does not predict`, `inconclusive`.
    pub fn text(self) -> &'static str {
        match self {
            Prediction::Predicts => "the model predicts the flight",
            Prediction::DoesNotPredict => "the model does not predict the flight",
            Prediction::Inconclusive => "inconclusive",
        }
    }
}

/// The measured step against the predicted one.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// The predicted step, at the measured step's times.
    pub predicted: Vec<f64>,
    pub figures: StepFigures,
    /// Root mean square and largest difference, measured − predicted.
    pub rms_error: f64,
    pub max_error: f64,
    pub verdict: Prediction,
    /// The verdict's reason, in a sentence.
    pub reason: String,
}

/// Compares `measured` with the prediction `predicted`, sampled every `dt` seconds from the
/// step (linearly interpolated to the measured times; held at its last value beyond).
pub fn compare(measured: &MeasuredStep, predicted: &[f64], dt: f64) -> Comparison {
    let at = |t: f64| {
        let x = t / dt;
        let k = x.floor() as usize;
        match (predicted.get(k), predicted.get(k + 1)) {
            (Some(a), Some(b)) => a + (x - k as f64) * (b - a),
            (Some(a), None) => *a,
            _ => predicted.last().copied().unwrap_or(0.0),
        }
    };
    let p: Vec<f64> = measured.t.iter().map(|&t| at(t)).collect();
    let diff: Vec<f64> = measured.y.iter().zip(&p).map(|(a, b)| a - b).collect();
    let rms = (diff.iter().map(|d| d * d).sum::<f64>() / diff.len().max(1) as f64).sqrt();
    let max = diff.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    let figures = StepFigures::of(&measured.t, &p);
    let (verdict, reason) = if measured.confidence == Confidence::Poor {
        (
            Prediction::Inconclusive,
            format!(
                "the measured step is too uncertain: {}",
                measured.confidence_reason.as_deref().unwrap_or("poor confidence")
            ),
        )
    } else if rms <= RMS_PREDICTS {
        (
            Prediction::Predicts,
            format!("the steps differ by {} rms (threshold {RMS_PREDICTS})", crate::fmt_short(rms, 2)),
        )
    } else if rms <= RMS_PREDICTS + 2.0 * measured.spread_rms {
        (
            Prediction::Inconclusive,
            format!(
                "the steps differ by {} rms, above the threshold {RMS_PREDICTS} but within twice the measured step's \
                 spread ({} rms): fly longer or sharper stick inputs",
                crate::fmt_short(rms, 2),
                crate::fmt_short(measured.spread_rms, 2)
            ),
        )
    } else {
        let what = match (measured.figures.overshoot_pct - figures.overshoot_pct, measured.figures.final_value) {
            (d, _) if d > 10.0 => {
                "the vehicle overshoots more than predicted: its loop gain is higher, or its phase lower"
            }
            (d, _) if d < -10.0 => "the vehicle overshoots less than predicted",
            _ if measured.figures.rise_s.zip(figures.rise_s).is_some_and(|(m, p)| m > 1.3 * p) => {
                "the vehicle responds more slowly than predicted"
            }
            _ if measured.figures.rise_s.zip(figures.rise_s).is_some_and(|(m, p)| m < p / 1.3) => {
                "the vehicle responds faster than predicted"
            }
            _ => "the shapes differ",
        };
        (
            Prediction::DoesNotPredict,
            format!(
                "the steps differ by {} rms (threshold {RMS_PREDICTS}): {what}; check that the logged parameters are the \
                 ones flown and that the model is this vehicle's",
                crate::fmt_short(rms, 2)
            ),
        )
    };
    Comparison { predicted: p, figures, rms_error: rms, max_error: max, verdict, reason }
}

/// Below this Nyquist frequency (Hz) the noise report warns that it sees no vibration: propeller
/// and frame modes of small multirotors are at 80–300 Hz.
pub const LOW_RATE_NYQUIST_HZ: f64 = 100.0;

/// A configured notch, for the suggestions: centre and −3 dB width (Hz).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NotchBand {
    pub center_hz: f64,
    pub width_hz: f64,
}

/// What the noise analysis found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NoiseReport {
    /// Peaks and figures are taken from here up (Hz): above the loop's bandwidth.
    pub from_hz: f64,
    /// The logged rate's spectrum ((rad/s)²/Hz).
    pub gyro: noise::Spectrum,
    pub gyro_peaks: Vec<noise::Peak>,
    /// The rate's noise above `from_hz` (rad/s rms).
    pub gyro_rms: f64,
    /// The D term's spectrum in the normalised output, with the vehicle's D gain and filters.
    pub dterm: Option<noise::Spectrum>,
    /// Its rms above `from_hz`.
    pub dterm_rms: Option<f64>,
    /// Peaks that no configured notch covers.
    pub notch_candidates: Vec<noise::Peak>,
    pub warnings: Vec<String>,
}

/// The noise report of the logged rate `y` (sampled every `dt`), from `from_hz` up. `dterm` is
/// the D path from the logged rate to the normalised output, `K_D D(s)`, when the gains are
/// known; `notches` are the configured notches.
pub fn noise_report(
    y: &[f64],
    dt: f64,
    from_hz: f64,
    dterm: Option<&dyn Fn(C64) -> C64>,
    notches: &[NotchBand],
) -> NoiseReport {
    let gyro = noise::psd(y, dt, 0.5);
    let gyro_peaks = noise::peaks(&gyro, from_hz, 3);
    let gyro_rms = noise::rms_above(&gyro, from_hz);
    let dterm_spec = dterm.map(|h| noise::through(&gyro, h));
    let dterm_rms = dterm_spec.as_ref().map(|s| noise::rms_above(s, from_hz));
    let notch_candidates: Vec<noise::Peak> = gyro_peaks
        .iter()
        .copied()
        .filter(|p| !notches.iter().any(|n| (p.f_hz - n.center_hz).abs() <= 0.5 * n.width_hz.max(1.0)))
        .collect();
    let mut warnings = Vec::new();
    let nyquist = 0.5 / dt;
    if nyquist < LOW_RATE_NYQUIST_HZ {
        warnings.push(format!(
            "the rate is logged at {} Hz: its spectrum stops at {} Hz, below the motors' and the frame's vibrations, so \
             the noise report cannot see them; log the rate loop at its own rate (PX4: SDLOG_PROFILE with the high-rate \
             bit 4; ArduPilot: LOG_BITMASK bit 0, attitude fast)",
            crate::fmt_short(1.0 / dt, 4),
            crate::fmt_short(nyquist, 3)
        ));
    }
    for p in &notch_candidates {
        warnings.push(format!(
            "the rate has a peak at {} Hz, {} dB above the spectrum around it, that no notch covers: a notch there \
             (or a harmonic notch following the motors) would help",
            crate::fmt_short(p.f_hz, 4),
            crate::fmt_short(p.above_floor_db, 3)
        ));
    }
    if let Some(r) = dterm_rms.filter(|&r| r > noise::DTERM_RMS_WARN) {
        warnings.push(format!(
            "the D term puts {} rms of noise on the normalised output above {} Hz (warned above {}): lower the D gain \
             or its filter's cutoff, or remove the noise at its source",
            crate::fmt_short(r, 3),
            crate::fmt_short(from_hz, 3),
            noise::DTERM_RMS_WARN
        ));
    }
    NoiseReport { from_hz, gyro, gyro_peaks, gyro_rms, dterm: dterm_spec, dterm_rms, notch_candidates, warnings }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_difference_within_the_measured_spread_is_no_verdict() {
        let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.005).collect();
        let y: Vec<f64> = t.iter().map(|t| 1.0 - (-t / 0.03).exp()).collect();
        let mut m = MeasuredStep {
            t: t.clone(),
            y: y.clone(),
            spread: vec![0.03; 100],
            spread_rms: 0.03,
            windows_used: 10,
            windows: 10,
            activity: 1.0,
            excited_hz: 30.0,
            figures: StepFigures::of(&t, &y),
            confidence: Confidence::Marginal,
            confidence_reason: None,
        };
        let off: Vec<f64> = y.iter().map(|v| v + 0.08).collect();
        assert_eq!(compare(&m, &off, 0.005).verdict, Prediction::Inconclusive);
        m.spread_rms = 0.01;
        assert_eq!(compare(&m, &off, 0.005).verdict, Prediction::DoesNotPredict);
        assert_eq!(compare(&m, &y, 0.005).verdict, Prediction::Predicts);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        /// Any record, of any length and rate, constant or wild, gives an estimate or a
        /// refusal and a noise report: no panic, no non-finite number.
        #[test]
        fn any_record_is_measured_or_refused(
            n in 0usize..6000,
            dt in 1e-4f64..0.05,
            seed in any::<u64>(),
            scale in prop_oneof![Just(0.0), 1e-6f64..1e3],
            steps in 1usize..400,
        ) {
            let mut state = seed | 1;
            let mut rnd = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            let mut level = 0.0;
            let r: Vec<f64> = (0..n).map(|k| { if k % steps == 0 { level = scale * rnd(); } level }).collect();
            let y: Vec<f64> = r.iter().map(|v| 0.9 * v + 0.01 * scale * rnd()).collect();
            let opts = StepOptions::default();
            match measured_step(&r, &y, dt, &opts) {
                Ok(StepEstimate::Measured(m)) => {
                    prop_assert!(m.y.iter().chain(&m.spread).all(|v| v.is_finite()));
                    let c = compare(&m, &m.y, dt);
                    prop_assert!(c.rms_error == 0.0 || m.confidence == Confidence::Poor);
                }
                Ok(StepEstimate::Refused(why)) => prop_assert!(!why.is_empty()),
                Err(e) => prop_assert!(!e.to_string().is_empty()),
            }
            if n >= 16 {
                let rep = noise_report(&y, dt, 10.0, Some(&|s: C64| s * 0.01), &[]);
                prop_assert!(rep.gyro_rms.is_finite() && rep.dterm_rms.is_some_and(|d| d.is_finite()));
            }
        }
    }
}
