//! Noise: the gyro's and the D term's spectra, their main peaks, and what a notch or a lower D
//! would do.
//!
//! * **Spectra:** Welch averages (Hann, 50 % overlap, mean removed), one-sided power spectral
//!   densities in units²/Hz, on the FFT crate the identification uses.
//! * **Peaks:** local maxima above `from_hz` that stand at least [`PEAK_DB`] above the median of
//!   the spectrum over the octave around them (the floor), largest first.
//! * **The D term:** the rate's spectrum through the controller's D path, `|K_D D(jω)|²`, in the
//!   autopilot's normalised output; its root mean square above `from_hz` is the output's
//!   jitter that the D term adds (the motors' heat), against [`DTERM_RMS_WARN`].

use crate::linalg::C64;
use realfft::RealFftPlanner;
use serde::Serialize;

/// A one-sided power spectral density.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Spectrum {
    /// Frequencies (Hz).
    pub f_hz: Vec<f64>,
    /// Density (units²/Hz).
    pub psd: Vec<f64>,
}

/// A peak of a spectrum.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Peak {
    /// Where (Hz).
    pub f_hz: f64,
    /// How far above the floor around it (dB).
    pub above_floor_db: f64,
    /// Its density (units²/Hz).
    pub psd: f64,
}

/// A peak is reported when it stands this far above its floor (dB).
pub const PEAK_DB: f64 = 10.0;
/// The D term's noise (rms of the normalised output above `from_hz`) above which the review
/// warns: 5 % of the output's range is audible and warms the motors.
pub const DTERM_RMS_WARN: f64 = 0.05;

/// Welch's average over windows of `n` samples starting at `starts`.
pub fn welch_psd_windows(x: &[f64], starts: impl Iterator<Item = usize>, n: usize, dt: f64) -> Spectrum {
    let (spec, _) = welch(x, None, starts, n, dt);
    spec
}

/// The coherence `|Φ_xy|²/(Φ_xx Φ_yy)` of `x` and `y` over windows of `n` samples starting at
/// `starts`, with `x`'s spectrum.
pub fn coherence_windows(
    x: &[f64],
    y: &[f64],
    starts: impl Iterator<Item = usize>,
    n: usize,
    dt: f64,
) -> (Spectrum, Vec<f64>) {
    let (spec, coh) = welch(x, Some(y), starts, n, dt);
    (spec, coh.unwrap_or_default())
}

fn welch(
    x: &[f64],
    y: Option<&[f64]>,
    starts: impl Iterator<Item = usize>,
    n: usize,
    dt: f64,
) -> (Spectrum, Option<Vec<f64>>) {
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(n);
    let hann: Vec<f64> = (0..n).map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / n as f64).cos()).collect();
    let u = hann.iter().map(|w| w * w).sum::<f64>();
    let bins = n / 2 + 1;
    let (mut sxx, mut syy, mut sxy) = (vec![0.0; bins], vec![0.0; bins], vec![C64::new(0.0, 0.0); bins]);
    let mut buf = vec![0.0; n];
    let mut out = fft.make_output_vec();
    let mut out_y = fft.make_output_vec();
    let mut count = 0usize;
    let mut spectrum = |seg: &[f64], out: &mut Vec<C64>| {
        let mean = seg.iter().sum::<f64>() / n as f64;
        for k in 0..n {
            buf[k] = (seg[k] - mean) * hann[k];
        }
        fft.process(&mut buf, out).expect("lengths from the plan");
    };
    for s in starts {
        let Some(seg) = x.get(s..s + n) else { continue };
        spectrum(seg, &mut out);
        for (a, z) in sxx.iter_mut().zip(&out) {
            *a += z.norm_sqr();
        }
        if let Some(seg_y) = y.and_then(|y| y.get(s..s + n)) {
            spectrum(seg_y, &mut out_y);
            for k in 0..bins {
                syy[k] += out_y[k].norm_sqr();
                sxy[k] += out[k].conj() * out_y[k];
            }
        }
        count += 1;
    }
    let scale = if count > 0 { dt / (u * count as f64) } else { 0.0 };
    let psd = sxx
        .iter()
        .enumerate()
        .map(|(k, a)| a * scale * if k == 0 || (n.is_multiple_of(2) && k == n / 2) { 1.0 } else { 2.0 })
        .collect();
    let coh = y.map(|_| {
        (0..bins)
            .map(|k| {
                let d = sxx[k] * syy[k];
                if d > 0.0 {
                    sxy[k].norm_sqr() / d
                } else {
                    0.0
                }
            })
            .collect()
    });
    (Spectrum { f_hz: (0..bins).map(|k| k as f64 / (n as f64 * dt)).collect(), psd }, coh)
}

/// The PSD of `x` by Welch's method, windows of `window_s` seconds with 50 % overlap.
pub fn psd(x: &[f64], dt: f64, window_s: f64) -> Spectrum {
    let n = ((window_s / dt).round() as usize).clamp(16, x.len().max(16));
    let n = n - n % 2;
    let step = n / 2;
    let count = if x.len() >= n { (x.len() - n) / step + 1 } else { 0 };
    welch_psd_windows(x, (0..count).map(|w| w * step), n, dt)
}

/// The spectrum averaged over ±`octaves`/2 around each bin (in power).
pub fn smoothed(s: &Spectrum, octaves: f64) -> Vec<f64> {
    let k = 2f64.powf(octaves / 2.0);
    let n = s.f_hz.len();
    let (mut lo, mut hi, mut sum) = (0usize, 0usize, 0.0);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let f = s.f_hz[i];
        while hi < n && (s.f_hz[hi] <= f * k || hi <= i) {
            sum += s.psd[hi];
            hi += 1;
        }
        while lo < i && s.f_hz[lo] < f / k {
            sum -= s.psd[lo];
            lo += 1;
        }
        out.push(sum / (hi - lo) as f64);
    }
    out
}

/// The peaks of `s` above `from_hz` that stand [`PEAK_DB`] above the median over the octave
/// around them, largest first, at most `max`.
pub fn peaks(s: &Spectrum, from_hz: f64, max: usize) -> Vec<Peak> {
    let n = s.psd.len();
    let mut found = Vec::new();
    for i in 1..n.saturating_sub(1) {
        let (f, p) = (s.f_hz[i], s.psd[i]);
        if f < from_hz || p < s.psd[i - 1] || p < s.psd[i + 1] || p <= 0.0 {
            continue;
        }
        let mut around: Vec<f64> = (0..n)
            .filter(|&j| j.abs_diff(i) > 2 && s.f_hz[j] >= f / 2f64.sqrt() && s.f_hz[j] <= f * 2f64.sqrt())
            .map(|j| s.psd[j])
            .collect();
        if around.len() < 4 {
            continue;
        }
        around.sort_by(f64::total_cmp);
        let floor = around[around.len() / 2];
        let db = 10.0 * (p / floor.max(f64::MIN_POSITIVE)).log10();
        if db >= PEAK_DB {
            found.push(Peak { f_hz: f, above_floor_db: db, psd: p });
        }
    }
    found.sort_by(|a, b| b.above_floor_db.total_cmp(&a.above_floor_db));
    found.truncate(max);
    found
}

/// `s` through a transfer function `h(jω)`: `|h|² s`.
pub fn through(s: &Spectrum, h: impl Fn(C64) -> C64) -> Spectrum {
    let psd = s
        .f_hz
        .iter()
        .zip(&s.psd)
        .map(|(f, p)| p * h(C64::new(0.0, 2.0 * std::f64::consts::PI * f)).norm_sqr())
        .collect();
    Spectrum { f_hz: s.f_hz.clone(), psd }
}

/// The root mean square of the part of `s` at and above `from_hz`.
pub fn rms_above(s: &Spectrum, from_hz: f64) -> f64 {
    let df = s.f_hz.get(1).copied().unwrap_or(0.0);
    (s.f_hz.iter().zip(&s.psd).filter(|(f, _)| **f >= from_hz).map(|(_, p)| p * df).sum::<f64>()).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn white_noise_has_its_variance_and_a_sine_is_a_peak_where_it_is() {
        let dt = 1e-3;
        let mut state = 7u64;
        let mut rnd = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 12f64.sqrt()
        };
        let x: Vec<f64> = (0..60_000)
            .map(|k| 0.1 * rnd() + 0.2 * (2.0 * std::f64::consts::PI * 123.0 * k as f64 * dt).sin())
            .collect();
        let s = psd(&x, dt, 1.0);
        // Variance 0.01 over 500 Hz: density 2e-5 /Hz.
        let mut v: Vec<f64> = s.psd[10..400].to_vec();
        v.sort_by(f64::total_cmp);
        assert!((v[v.len() / 2] / 2e-5 - 1.0).abs() < 0.1, "{}", v[v.len() / 2]);
        // Parseval: the total is the variance, 0.01 + 0.02.
        let total = rms_above(&s, 0.0).powi(2);
        assert!((total / 0.03 - 1.0).abs() < 0.03, "{total}");
        let p = peaks(&s, 20.0, 3);
        assert_eq!(p.len(), 1, "{p:?}");
        assert!((p[0].f_hz - 123.0).abs() <= 1.0 && p[0].above_floor_db > 20.0, "{p:?}");
    }
}
