//! Frequency responses from time records: Welch-averaged auto- and cross-spectra over several
//! window lengths, combined into one composite response (CIFER's composite windows).
//!
//! Each window length `T_w` (Hann window, 50 % overlap, linear trend removed per window) gives
//! spectra at its bins; on each point of an output grid (log-spaced) the bins within half a grid
//! step are averaged, then the window lengths that resolve the point (bins at most `ω/16` apart;
//! the longest window also below that, down to two cycles) are combined with inverse-variance weights from the random error
//! `ε ≈ √(1 − γ²)/(|γ| √(2 n_d))` (Bendat & Piersol; `n_d` the number of averages).
//!
//! With the reference `r` logged, the estimate is `G = Φ_ry/Φ_ru`: `r` is uncorrelated with the
//! disturbances that feedback mixes into `u`, so the estimate is unbiased where `r` excites the
//! loop. Without `r` it is the direct `G = Φ_uy/Φ_uu`, biased towards `−1/C` wherever the
//! disturbances dominate. The coherence reported with the instrumental estimate is the smaller
//! of `γ²_ru` and `γ²_ry`.

use super::signals::Signals;
use crate::error::{Error, Result};
use crate::linalg::C64;
use realfft::RealFftPlanner;

/// One point of a measured frequency response.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrdPoint {
    /// Frequency (rad/s).
    pub omega: f64,
    /// `G(jω)`.
    pub g: C64,
    /// Coherence (0 … 1).
    pub coherence: f64,
    /// Random error of `|G|` (relative), from the coherence and the number of averages.
    pub random_error: f64,
    /// The excitation there: `ω Φ_ii(ω)` of the instrument (`r`, or `u` for the direct
    /// estimate), the power per unit of log frequency (flat for a logarithmic sweep).
    pub excitation: f64,
    /// `Φ_rr/Φ_yy`: the reference's power against the output's (∞ for the direct estimate).
    /// A swept reference is at least comparable to the rate it drives (`1/|T|²` ≥ 1 below the
    /// crossover); a reference that is only the attitude loop's feedback, `r = −K̃_R y/s`, is
    /// `(K̃_R/ω)²`, far below 1 in the band.
    pub reference_ratio: f64,
}

/// Options of [`frequency_response`].
#[derive(Clone, Debug, PartialEq)]
pub struct SpectraOptions {
    /// Window lengths (s), longest first; those longer than half the record are skipped.
    pub windows_s: Vec<f64>,
    /// Output grid: lowest and highest frequency (rad/s) and points per decade.
    pub omega_range: (f64, f64),
    /// Points per decade of the output grid.
    pub per_decade: usize,
}

impl Default for SpectraOptions {
    fn default() -> Self {
        // 40 points per decade: 20 smeared a lightly damped frame mode (ζ 0.1) by up to 26°.
        SpectraOptions { windows_s: vec![25.0, 12.0, 6.0, 3.0, 1.5, 0.75], omega_range: (0.5, 150.0), per_decade: 40 }
    }
}

/// The estimator used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// `Φ_ry/Φ_ru` with the logged reference.
    ClosedLoop,
    /// `Φ_uy/Φ_uu` without it (biased under feedback).
    Direct,
}

impl Method {
    /// `closed-loop` or `direct`.
    pub fn name(self) -> &'static str {
        match self {
            Method::ClosedLoop => "closed-loop",
            Method::Direct => "direct",
        }
    }
}

/// Averaged spectra of one window length at its bins: `[S_xx, S_yy, S_xy]` for the pairs used.
struct Welch {
    df: f64,
    n_avg: usize,
    s_uu: Vec<f64>,
    s_yy: Vec<f64>,
    s_rr: Vec<f64>,
    s_uy: Vec<C64>,
    s_ru: Vec<C64>,
    s_ry: Vec<C64>,
}

fn detrended_window(x: &[f64], w: &[f64], out: &mut [f64]) {
    let n = x.len() as f64;
    let tm = (n - 1.0) / 2.0;
    let xm = x.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (k, &v) in x.iter().enumerate() {
        let d = k as f64 - tm;
        sxy += d * (v - xm);
        sxx += d * d;
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    for k in 0..x.len() {
        out[k] = (x[k] - xm - slope * (k as f64 - tm)) * w[k];
    }
}

fn welch(sig: &Signals, n: usize, planner: &mut RealFftPlanner<f64>) -> Welch {
    let fft = planner.plan_fft_forward(n);
    let hann: Vec<f64> = (0..n).map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / n as f64).cos()).collect();
    let bins = n / 2 + 1;
    let step = n / 2;
    let mut acc = Welch {
        df: 2.0 * std::f64::consts::PI / (n as f64 * sig.dt),
        n_avg: 0,
        s_uu: vec![0.0; bins],
        s_yy: vec![0.0; bins],
        s_rr: vec![0.0; bins],
        s_uy: vec![C64::new(0.0, 0.0); bins],
        s_ru: vec![C64::new(0.0, 0.0); bins],
        s_ry: vec![C64::new(0.0, 0.0); bins],
    };
    let mut buf = vec![0.0; n];
    let spec = |x: &[f64], buf: &mut Vec<f64>| -> Vec<C64> {
        detrended_window(x, &hann, buf);
        let mut out = fft.make_output_vec();
        fft.process(buf, &mut out).expect("lengths from the plan");
        out
    };
    let mut start = 0;
    while start + n <= sig.len() {
        let xu = spec(&sig.u[start..start + n], &mut buf);
        let xy = spec(&sig.y[start..start + n], &mut buf);
        let xr = sig.r.as_ref().map(|r| spec(&r[start..start + n], &mut buf));
        for k in 0..bins {
            acc.s_uu[k] += xu[k].norm_sqr();
            acc.s_yy[k] += xy[k].norm_sqr();
            acc.s_uy[k] += xu[k].conj() * xy[k];
            if let Some(xr) = &xr {
                acc.s_rr[k] += xr[k].norm_sqr();
                acc.s_ru[k] += xr[k].conj() * xu[k];
                acc.s_ry[k] += xr[k].conj() * xy[k];
            }
        }
        acc.n_avg += 1;
        start += step;
    }
    acc
}

/// The composite frequency response of `sig` (with `r` when it has one).
pub fn frequency_response(sig: &Signals, opts: &SpectraOptions) -> Result<(Vec<FrdPoint>, Method)> {
    let method = if sig.r.is_some() { Method::ClosedLoop } else { Method::Direct };
    let nyq = std::f64::consts::PI / sig.dt;
    let (lo, hi) = (opts.omega_range.0, opts.omega_range.1.min(nyq / 3.0));
    if !(lo > 0.0 && hi > lo) {
        return Err(Error::InvalidArgument(format!(
            "no frequencies to estimate: the range is {lo}..{hi} rad/s (Nyquist/3 at {:.1} rad/s)",
            nyq / 3.0
        )));
    }
    let mut planner = RealFftPlanner::<f64>::new();
    let mut windows: Vec<Welch> = Vec::new();
    for &tw in &opts.windows_s {
        let n = ((tw / sig.dt).round() as usize).max(16);
        // At least three averages with 50 % overlap.
        if 2 * n <= sig.len() {
            windows.push(welch(sig, n, &mut planner));
        }
    }
    if windows.is_empty() {
        return Err(Error::InvalidArgument(format!(
            "the segment ({:.2} s) is shorter than two of the shortest window ({} s)",
            sig.duration(),
            opts.windows_s.iter().cloned().fold(f64::INFINITY, f64::min)
        )));
    }
    let m = ((hi / lo).log10() * opts.per_decade as f64).floor() as usize + 1;
    let ratio = 10f64.powf(1.0 / opts.per_decade as f64);
    let mut out = Vec::new();
    for i in 0..m {
        let w = lo * ratio.powi(i as i32);
        let (wa, wb) = (w / ratio.sqrt(), w * ratio.sqrt());
        let (mut num, mut den) = (C64::new(0.0, 0.0), 0.0);
        let mut best: Option<(f64, f64, f64, f64)> = None; // (random error, coherence, excitation, ratio)
        for (iw, wl) in windows.iter().enumerate() {
            // A window resolves ω when its bins are 1/16 of ω apart or closer (the longest window
            // covers the lowest frequencies with two cycles): coarser bins smear a lightly
            // damped mode.
            if w < if iw == 0 { 2.0 } else { 16.0 } * wl.df {
                continue;
            }
            let ka = ((wa / wl.df).ceil() as usize).max(1);
            let kb = ((wb / wl.df).floor() as usize).min(wl.s_uu.len() - 1);
            let (ka, kb) = if ka > kb {
                let k = (w / wl.df).round() as usize;
                (k, k)
            } else {
                (ka, kb)
            };
            if kb >= wl.s_uu.len() || ka == 0 {
                continue;
            }
            let sum = |v: &[f64]| v[ka..=kb].iter().sum::<f64>();
            let sumc = |v: &[C64]| v[ka..=kb].iter().sum::<C64>();
            let nd = (wl.n_avg * (kb - ka + 1)) as f64;
            // Power spectral density scale of this window: Σ|X|²·dt/(n_avg·n·bins·Σw²/n).
            let nw = (2.0 * std::f64::consts::PI / (wl.df * sig.dt)).round();
            let psd = |x: f64| x * sig.dt / ((wl.n_avg * (kb - ka + 1)) as f64 * 0.375 * nw);
            let (g, coh, exc, ratio) = match method {
                Method::ClosedLoop => {
                    let (srr, suu, syy) = (sum(&wl.s_rr), sum(&wl.s_uu), sum(&wl.s_yy));
                    let (sru, sry) = (sumc(&wl.s_ru), sumc(&wl.s_ry));
                    if sru.norm() == 0.0 {
                        continue;
                    }
                    let c_ru = sru.norm_sqr() / (srr * suu);
                    let c_ry = sry.norm_sqr() / (srr * syy);
                    (sry / sru, c_ru.min(c_ry), w * psd(srr), srr / syy.max(1e-300))
                }
                Method::Direct => {
                    let (suu, syy, suy) = (sum(&wl.s_uu), sum(&wl.s_yy), sumc(&wl.s_uy));
                    if suu == 0.0 {
                        continue;
                    }
                    (suy / suu, suy.norm_sqr() / (suu * syy), w * psd(suu), f64::INFINITY)
                }
            };
            if !(g.re.is_finite() && g.im.is_finite() && coh.is_finite()) {
                continue;
            }
            let coh = coh.clamp(1e-12, 1.0);
            let eps = ((1.0 - coh).max(0.0).sqrt() / (coh.sqrt() * (2.0 * nd).sqrt())).max(1e-6);
            let wgt = 1.0 / (eps * eps);
            num += g * wgt;
            den += wgt;
            if best.is_none_or(|b| eps < b.0) {
                best = Some((eps, coh, exc, ratio));
            }
        }
        if let Some((eps, coh, exc, ratio)) = best {
            out.push(FrdPoint {
                omega: w,
                g: num / den,
                coherence: coh,
                random_error: eps,
                excitation: exc,
                reference_ratio: ratio,
            });
        }
    }
    if out.len() < 5 {
        return Err(Error::InvalidArgument("fewer than five frequencies could be estimated".into()));
    }
    Ok((out, method))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_known_filter_is_recovered_from_noise_input() {
        // y = first-order low-pass at 20 rad/s of white u, exactly discretised at 1 kHz.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let dt = 1e-3;
        let a = (-20.0f64 * dt).exp();
        let n = 60_000;
        let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut y = vec![0.0; n];
        for k in 1..n {
            y[k] = a * y[k - 1] + (1.0 - a) * u[k - 1];
        }
        let sig = Signals { dt, t0: 0.0, u, y, r: None };
        let (pts, m) = frequency_response(&sig, &SpectraOptions::default()).unwrap();
        assert_eq!(m, Method::Direct);
        for p in pts.iter().filter(|p| p.omega > 1.0 && p.omega < 100.0) {
            // The ZOH-exact response of the discretised filter, delay half a sample.
            let z = C64::from_polar(1.0, p.omega * dt);
            let want = (1.0 - a) / (z - a);
            assert!((p.g - want).norm() < 0.05 * want.norm(), "ω {}: {} vs {}", p.omega, p.g, want);
            assert!(p.coherence > 0.9);
        }
    }
}
