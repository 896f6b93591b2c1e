//! Frequency responses from time records: Welch-averaged auto- and cross-spectra over several
//! window lengths, combined into one composite response (CIFER's composite windows).
//!
//! Each window length `T_w` (Hann window, 50 % overlap, linear trend removed per window) gives
//! spectra at its bins; on each point of an output grid (log-spaced) the bins within half a grid
//! step are averaged, then the window lengths that resolve the point (bins at most `ω/16` apart;
//! the longest window also below that, down to two cycles) are combined with inverse-variance weights from the random error
//! `ε ≈ √(1 − γ²)/(|γ| √(2 n_d))` (Bendat & Piersol; `n_d` the number of averages).
//!
//! The estimator is chosen by the caller ([`Method`]): with an exogenous instrument `i` (the rate
//! setpoint for a setpoint sweep, or a logged injection signal) `G = Φ_iy/Φ_iu`, unbiased where
//! `i` excites the loop, because `i` is uncorrelated with the disturbances that feedback mixes
//! into `u`; for a sweep added to the command, the direct `G = Φ_uy/Φ_uu`, consistent where the
//! injection dominates `u` and biased towards `−1/C` where the disturbances do. The coherence
//! reported with the instrumental estimate is the smaller of `γ²_iu` and `γ²_iy`.
//!
//! Each point is gated in time to the windows that the excitation dominates
//! ([`SpectraOptions::gate`]), so a chirp's estimate at ω comes from when the chirp was near ω.
//! Around a swept, sharp peak (a lightly damped mode, narrower than a few cells) the grid is
//! [`PEAK_REFINE`] times as dense, so that a fit sees the mode's shape rather than two cell
//! averages that lower it.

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
    /// The gate's contrast: the instrument's power in the window in which it peaks at ω over its
    /// median over the windows (the largest over the window lengths). A sweep that visits ω
    /// stands out of the feedback-driven windows by far more than [`VISIT_CONTRAST`]; a
    /// broadband excitation that is always on (a multisine), or none at all, does not.
    pub contrast: f64,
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
    /// The gate: at each point, a window is used only when the instrument's power there is at
    /// least this share of the largest over the windows, and the window lengths in which a
    /// sweep's visit does not stand out ([`VISIT_CONTRAST`]) are left out where another length
    /// shows it (0 uses every window of every length). The gate keeps
    /// the estimate to when the sweep drives it, at the price of averages: a chirp's visit to a
    /// point fills one or two windows, so where strong disturbances share those windows the
    /// gated estimate is noisier than an ungated one (whose other windows, with little
    /// instrument power, add little but averages).
    pub gate: f64,
}

impl Default for SpectraOptions {
    fn default() -> Self {
        // 40 points per decade: 20 smeared a lightly damped frame mode (ζ 0.1) by up to 26°.
        // A gate of 0.1 (10 dB below the window in which the sweep is at the point) keeps the
        // windows of a multisine (all alike) and drops a chirp's windows elsewhere.
        SpectraOptions {
            windows_s: vec![25.0, 12.0, 6.0, 3.0, 1.5, 0.75],
            omega_range: (0.5, 150.0),
            per_decade: 40,
            gate: 0.1,
        }
    }
}

/// The estimator used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// `Φ_ry/Φ_ru` with the logged rate setpoint as the instrument: a sweep on the setpoint.
    ClosedLoop,
    /// `Φ_uy/Φ_uu`: consistent where an injection into the command dominates `u`, biased
    /// towards `−1/C` where the loop's own disturbances do.
    Direct,
    /// `Φ_dy/Φ_du` with the logged injection signal `d` as the instrument.
    Injection,
}

impl Method {
    /// `closed-loop` or `direct`.
    pub fn name(self) -> &'static str {
        match self {
            Method::ClosedLoop => "closed-loop",
            Method::Direct => "direct",
            Method::Injection => "injection",
        }
    }
}

/// Per-window products of one window length at its bins up to `bins`: the instrument's power
/// per window (for the gate) and the sums that the estimates need.
struct Welch {
    df: f64,
    bins: usize,
    /// Per window, per bin: `[|X_u|², |X_y|², |X_i|²]` and `[X_u* X_y, X_i* X_u, X_i* X_y]`
    /// (`i` the instrument when it is not `u`).
    pow: Vec<[f64; 3]>,
    cross: Vec<[C64; 3]>,
    n_win: usize,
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

fn welch(sig: &Signals, n: usize, top: f64, planner: &mut RealFftPlanner<f64>) -> Welch {
    let fft = planner.plan_fft_forward(n);
    let hann: Vec<f64> = (0..n).map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / n as f64).cos()).collect();
    let df = 2.0 * std::f64::consts::PI / (n as f64 * sig.dt);
    let bins = ((top / df).ceil() as usize + 2).min(n / 2 + 1);
    let step = n / 2;
    let n_win = if sig.len() >= n { (sig.len() - n) / step + 1 } else { 0 };
    let mut acc = Welch {
        df,
        bins,
        pow: vec![[0.0; 3]; n_win * bins],
        cross: vec![[C64::new(0.0, 0.0); 3]; n_win * bins],
        n_win,
    };
    let mut buf = vec![0.0; n];
    let mut out = fft.make_output_vec();
    let mut spec = |x: &[f64], buf: &mut Vec<f64>| -> Vec<C64> {
        detrended_window(x, &hann, buf);
        fft.process(buf, &mut out).expect("lengths from the plan");
        out[..bins].to_vec()
    };
    for wi in 0..n_win {
        let start = wi * step;
        let xu = spec(&sig.u[start..start + n], &mut buf);
        let xy = spec(&sig.y[start..start + n], &mut buf);
        let xr = sig.r.as_ref().map(|r| spec(&r[start..start + n], &mut buf));
        for k in 0..bins {
            let j = wi * bins + k;
            let (u, y) = (xu[k], xy[k]);
            acc.pow[j][0] = u.norm_sqr();
            acc.pow[j][1] = y.norm_sqr();
            acc.cross[j][0] = u.conj() * y;
            if let Some(xr) = &xr {
                let r = xr[k];
                acc.pow[j][2] = r.norm_sqr();
                acc.cross[j][1] = r.conj() * u;
                acc.cross[j][2] = r.conj() * y;
            }
        }
    }
    acc
}

/// The composite frequency response of `sig` by `method` (`ClosedLoop` and `Injection` use
/// `sig.r` as the instrument, `Direct` uses `u`).
///
/// Only the windows that the excitation dominates enter each point: per window length and
/// output point, a window is used when the instrument's power in that point's bins is at least
/// [`SpectraOptions::gate`] times the largest over the windows. A chirp visits one frequency at a
/// time; the windows in which it is elsewhere carry only what the loop's feedback puts there,
/// which biases the estimate toward `−1/C` with a high coherence.
pub fn frequency_response(sig: &Signals, opts: &SpectraOptions, method: Method) -> Result<Vec<FrdPoint>> {
    let instrumental = method != Method::Direct;
    if instrumental && sig.r.is_none() {
        return Err(Error::InvalidArgument(format!("the {} estimate needs an instrument signal", method.name())));
    }
    if !(opts.gate >= 0.0 && opts.gate < 1.0) {
        return Err(Error::InvalidArgument(format!("the gate {} must be in [0, 1)", opts.gate)));
    }
    let nyq = std::f64::consts::PI / sig.dt;
    let (lo, hi) = (opts.omega_range.0, opts.omega_range.1.min(nyq / 3.0));
    if !(lo > 0.0 && hi > lo) {
        return Err(Error::InvalidArgument(format!(
            "no frequencies to estimate: the range is {lo}..{hi} rad/s (Nyquist/3 at {:.1} rad/s)",
            nyq / 3.0
        )));
    }
    let ratio = 10f64.powf(1.0 / opts.per_decade as f64);
    let mut planner = RealFftPlanner::<f64>::new();
    let mut windows: Vec<Welch> = Vec::new();
    for &tw in &opts.windows_s {
        let n = ((tw / sig.dt).round() as usize).max(16);
        // At least three averages with 50 % overlap.
        if 2 * n <= sig.len() {
            windows.push(welch(sig, n, hi * ratio, &mut planner));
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
    let ii = if instrumental { 2 } else { 0 };
    // One output point at ω from the bins in [wa, wb] (see the module's doc).
    let point = |w: f64, wa: f64, wb: f64, cell_power: &mut Vec<f64>, sorted: &mut Vec<f64>| -> Option<FrdPoint> {
        // Per window length that resolves ω: (estimate, coherence, random error, weight,
        // excitation, reference ratio, the gate's contrast).
        let mut cands: Vec<(C64, f64, f64, f64, f64, f64)> = Vec::new();
        for (iw, wl) in windows.iter().enumerate() {
            // A window resolves ω when its bins are 1/16 of ω apart or closer (the longest window
            // covers the lowest frequencies with two cycles): coarser bins smear a lightly
            // damped mode.
            if w < if iw == 0 { 2.0 } else { 16.0 } * wl.df {
                continue;
            }
            let ka = ((wa / wl.df).ceil() as usize).max(1);
            let kb = ((wb / wl.df).floor() as usize).min(wl.bins - 1);
            let (ka, kb) = if ka > kb {
                let k = (w / wl.df).round() as usize;
                (k, k)
            } else {
                (ka, kb)
            };
            if kb >= wl.bins || ka == 0 {
                continue;
            }
            // The gate: the instrument's power in this point's bins, per window.
            cell_power.clear();
            cell_power.extend((0..wl.n_win).map(|wi| (ka..=kb).map(|k| wl.pow[wi * wl.bins + k][ii]).sum::<f64>()));
            let peak = cell_power.iter().cloned().fold(0.0, f64::max);
            if !(peak > 0.0) {
                continue;
            }
            sorted.clear();
            sorted.extend_from_slice(cell_power);
            let mid = sorted.len() / 2;
            let median = *sorted.select_nth_unstable_by(mid, f64::total_cmp).1;
            // Too few windows make the median no measure of the feedback's level.
            let contrast = if wl.n_win < MIN_CONTRAST_WINDOWS {
                f64::NAN
            } else if median > 0.0 {
                peak / median
            } else {
                f64::INFINITY
            };
            let (mut p, mut c) = ([0.0; 3], [C64::new(0.0, 0.0); 3]);
            let mut used = 0usize;
            for (wi, &cp) in cell_power.iter().enumerate() {
                if cp < opts.gate * peak {
                    continue;
                }
                used += 1;
                for k in ka..=kb {
                    let j = wi * wl.bins + k;
                    for q in 0..3 {
                        p[q] += wl.pow[j][q];
                        c[q] += wl.cross[j][q];
                    }
                }
            }
            let nd = (used * (kb - ka + 1)) as f64;
            if nd < MIN_AVERAGES {
                continue;
            }
            // Power spectral density scale of this window: Σ|X|²·dt/(n_avg·n·Σw²/n).
            let nw = (2.0 * std::f64::consts::PI / (wl.df * sig.dt)).round();
            let psd = |x: f64| x * sig.dt / (nd * 0.375 * nw);
            let [suu, syy, sii] = p;
            let [suy, siu, siy] = c;
            let (g, coh, exc, ratio) = if instrumental {
                if siu.norm() == 0.0 {
                    continue;
                }
                let c_iu = siu.norm_sqr() / (sii * suu);
                let c_iy = siy.norm_sqr() / (sii * syy);
                (siy / siu, c_iu.min(c_iy), w * psd(sii), sii / syy.max(1e-300))
            } else {
                if suu == 0.0 {
                    continue;
                }
                (suy / suu, suy.norm_sqr() / (suu * syy), w * psd(suu), f64::INFINITY)
            };
            if !(g.re.is_finite() && g.im.is_finite() && coh.is_finite()) {
                continue;
            }
            let coh = coh.clamp(1e-12, 1.0);
            let eps = ((1.0 - coh).max(0.0).sqrt() / (coh.sqrt() * (2.0 * nd).sqrt())).max(1e-6);
            cands.push((g, coh, eps, exc, ratio, contrast));
        }
        // A sweep that visits ω stands out of the windows in which it is elsewhere; a window
        // length in which it does not (its windows too long for the sweep's dwell there) is
        // diluted by the feedback, and is left out when another length resolves the visit.
        let contrast = cands.iter().map(|c| c.5).filter(|c| !c.is_nan()).fold(0.0, f64::max);
        let sweep = opts.gate > 0.0 && contrast >= VISIT_CONTRAST;
        let (mut num, mut den) = (C64::new(0.0, 0.0), 0.0);
        let mut best: Option<(f64, f64, f64, f64)> = None; // (random error, coherence, excitation, ratio)
        for &(g, coh, eps, exc, ratio, cst) in &cands {
            if sweep && !(cst >= VISIT_CONTRAST) {
                continue;
            }
            let wgt = 1.0 / (eps * eps);
            num += g * wgt;
            den += wgt;
            if best.is_none_or(|b| eps < b.0) {
                best = Some((eps, coh, exc, ratio));
            }
        }
        let (eps, coh, exc, ratio) = best?;
        Some(FrdPoint {
            omega: w,
            g: num / den,
            coherence: coh,
            random_error: eps,
            excitation: exc,
            reference_ratio: ratio,
            contrast,
        })
    };
    let mut out = Vec::new();
    let mut cell_power: Vec<f64> = Vec::new();
    let mut sorted: Vec<f64> = Vec::new();
    for i in 0..m {
        let w = lo * ratio.powi(i as i32);
        let (wa, wb) = (w / ratio.sqrt(), w * ratio.sqrt());
        if let Some(p) = point(w, wa, wb, &mut cell_power, &mut sorted) {
            out.push(p);
        }
    }
    // A lightly damped mode is narrower than a few cells, and a cell's average lowers its peak
    // (by 1 dB for ζ = 0.05 at 40 points per decade). Around each sharp local maximum of |G|
    // that a sweep visited the grid is refined: the points within two cells are replaced by
    // points PEAK_REFINE times as dense, each from its own narrower cell. Only for a sweep,
    // which puts power in every bin it passes: a multisine's lines are sparser than the
    // narrower cells, and a cell between lines is noise with a coherence near 1.
    let db = |p: &FrdPoint| 20.0 * p.g.norm().log10();
    // Monotone flanks that rise SHARP_PEAK_DB over two cells, and by four random errors (a
    // bump of noise does neither).
    let peaks: Vec<f64> = (2..out.len().saturating_sub(2))
        .filter(|&i| {
            let d: Vec<f64> = out[i - 2..=i + 2].iter().map(db).collect();
            let noise =
                4.0 * 20.0 * (1.0 + out[i - 2..=i + 2].iter().map(|p| p.random_error).fold(0.0, f64::max)).log10();
            opts.gate > 0.0
                && out[i].contrast >= VISIT_CONTRAST
                && d[0] < d[1]
                && d[1] < d[2]
                && d[2] >= d[3]
                && d[3] > d[4]
                && (d[2] - d[0]).min(d[2] - d[4]) >= SHARP_PEAK_DB.max(noise)
        })
        .map(|i| out[i].omega)
        .collect();
    for wp in peaks {
        let (a, b) = (wp / ratio.powf(2.5), wp * ratio.powf(2.5));
        out.retain(|p| p.omega < a || p.omega > b);
        let q = PEAK_REFINE as i32;
        let sub = ratio.powf(1.0 / PEAK_REFINE as f64);
        for j in -2 * q..=2 * q {
            let w = wp * sub.powi(j);
            if let Some(p) = point(w, w / sub.sqrt(), w * sub.sqrt(), &mut cell_power, &mut sorted) {
                out.push(p);
            }
        }
        out.sort_by(|x, y| x.omega.total_cmp(&y.omega));
    }
    if out.len() < 5 {
        return Err(Error::InvalidArgument("fewer than five frequencies could be estimated".into()));
    }
    Ok(out)
}

/// How many times denser the grid is around a sharp peak (see [`frequency_response`]).
pub const PEAK_REFINE: usize = 4;

/// A local maximum of |G| that stands this far (dB) above the points two cells away on both
/// sides is a lightly damped mode, and the grid is refined around it (ζ ≈ 0.1 or less at 40
/// points per decade).
pub const SHARP_PEAK_DB: f64 = 3.0;

/// The contrast ([`FrdPoint::contrast`]) that marks a point a sweep visited (15 dB): noise alone
/// reaches about 8 (a window's power at one bin is exponentially distributed, and the largest
/// of a hundred such windows is about 5 times their mean).
pub const VISIT_CONTRAST: f64 = 30.0;

/// The fewest windows whose median power measures the feedback's level for the contrast.
pub const MIN_CONTRAST_WINDOWS: usize = 10;

/// The fewest averages (windows × bins) behind a point: with one the coherence is 1 whatever
/// the data (`E[γ̂²] ≈ γ² + (1 − γ²)/n_d`). A chirp's visit to a point fills one or two short
/// windows, so two it is: there the contrast, not the coherence, says how far the sweep
/// stands above the feedback.
pub const MIN_AVERAGES: f64 = 2.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_swept_lightly_damped_mode_s_peak_is_not_smeared_by_the_grid() {
        // A log chirp (2-120 rad/s over 100 s) through a mode at 60 rad/s, ζ = 0.05: the grid
        // is refined around the peak, so that a fit sees the mode's shape (7 points in its
        // half-power band instead of 2), and the refined points are unbiased on average (0.03
        // dB here; one point is within ±0.75 dB, noisier than a wide cell's).
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let g = crate::lti::TransferFunction::new(vec![3600.0], vec![1.0, 6.0, 3600.0]).unwrap();
        let dt = 1e-3;
        let mut plant = crate::sim::plant::AxisDynamics::new(&g, 0.0, dt).unwrap();
        let n = 100_000;
        let (w0, w1, t1) = (2.0f64, 120.0f64, n as f64 * dt);
        let k = (w1 / w0).ln() / t1;
        let (mut u, mut y) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for i in 0..n {
            let t = i as f64 * dt;
            let v = 0.1 * (w0 * ((k * t).exp() - 1.0) / k).sin() + 0.002 * rng.random_range(-1.0..1.0);
            y.push(plant.rate());
            plant.step(v);
            u.push(v);
        }
        let sig = Signals { dt, t0: 0.0, u, y, r: None };
        let pts = frequency_response(&sig, &SpectraOptions::default(), Method::Direct).unwrap();
        let near: Vec<&FrdPoint> = pts.iter().filter(|p| (55.0..65.0).contains(&p.omega)).collect();
        assert!(near.len() >= 10, "{} points in 55-65 rad/s: not refined", near.len());
        // Each point against the truth at its own frequency, over the mode's half-power band.
        let errs: Vec<f64> = near
            .iter()
            .filter(|p| (57.0..63.0).contains(&p.omega))
            .map(|p| 20.0 * (p.g.norm() / g.freqresp(p.omega).norm()).log10())
            .collect();
        let mean = errs.iter().sum::<f64>() / errs.len() as f64;
        let worst = errs.iter().fold(0.0f64, |a, e| a.max(e.abs()));
        assert!(
            errs.len() >= 5 && mean.abs() < 0.1 && worst < 1.0,
            "{} points, mean {mean} dB, worst {worst} dB",
            errs.len()
        );
        // Away from the peak, the grid is the plain one.
        let plain = (0..200).map(|i| 0.5 * 10f64.powf(i as f64 / 40.0)).filter(|w| (10.0..20.0).contains(w)).count();
        assert_eq!(pts.iter().filter(|p| (10.0..20.0).contains(&p.omega)).count(), plain);
    }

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
        let pts = frequency_response(&sig, &SpectraOptions::default(), Method::Direct).unwrap();
        for p in pts.iter().filter(|p| p.omega > 1.0 && p.omega < 100.0) {
            // The ZOH-exact response of the discretised filter, delay half a sample.
            let z = C64::from_polar(1.0, p.omega * dt);
            let want = (1.0 - a) / (z - a);
            assert!((p.g - want).norm() < 0.05 * want.norm(), "ω {}: {} vs {}", p.omega, p.g, want);
            assert!(p.coherence > 0.9);
        }
    }
}
