//! Logged signals onto one uniform time base.
//!
//! Topics arrive at their own rates with jitter; the spectra need one uniform grid. The base
//! rate is the input's median rate; every signal is linearly interpolated onto it. Gaps (a
//! sample interval over three times the median) are reported; short ones (up to
//! [`MAX_BRIDGED_GAP`]) are interpolated across, which keeps the spectral windows whole (cutting
//! windows at short dropouts cost ±3° at the frequencies swept during them); a longer gap ends
//! the usable segment.

use crate::error::{Error, Result};

/// A logged signal: sample times (s, increasing) and values.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Series {
    /// Sample times (s).
    pub t: Vec<f64>,
    /// Values.
    pub v: Vec<f64>,
}

impl Series {
    /// From times and values (same length).
    pub fn new(t: Vec<f64>, v: Vec<f64>) -> Result<Series> {
        if t.len() != v.len() {
            return Err(Error::Dimension(format!("{} times for {} values", t.len(), v.len())));
        }
        Ok(Series { t, v })
    }

    /// The median sample interval (s), of the increasing intervals.
    pub fn median_dt(&self) -> Option<f64> {
        let mut d: Vec<f64> = self.t.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0).collect();
        if d.is_empty() {
            return None;
        }
        // The middle order statistic by selection (linear time; it is the sorted vector's
        // element, so the same bits).
        let k = d.len() / 2;
        Some(*d.select_nth_unstable_by(k, f64::total_cmp).1)
    }

    /// Sorted by time, with duplicate times (after sorting) and non-finite samples dropped;
    /// returns how many were dropped and how many were out of order.
    pub fn cleaned(&self) -> (Series, usize, usize) {
        let mut idx: Vec<usize> =
            (0..self.t.len()).filter(|&i| self.t[i].is_finite() && self.v[i].is_finite()).collect();
        let bad = self.t.len() - idx.len();
        idx.sort_by(|&a, &b| self.t[a].total_cmp(&self.t[b]));
        let mut out = Series::default();
        let mut dropped = bad;
        for i in idx {
            if out.t.last().is_some_and(|&l| self.t[i] <= l) {
                dropped += 1;
                continue;
            }
            out.t.push(self.t[i]);
            out.v.push(self.v[i]);
        }
        let unsorted = self.t.windows(2).filter(|w| w[1] < w[0]).count();
        (out, dropped, unsorted)
    }

    /// Replaces isolated spikes (logging glitches) by the line between their neighbours;
    /// returns each spike's time and value. A spike is one to [`MAX_SPIKE_LEN`] samples that
    /// jump away from the sample before and come back, by more than [`SPIKE_SIGMAS`] robust
    /// standard deviations (1.4826 × the median absolute deviation, which a glitch cannot
    /// inflate) and more than [`SPIKE_RANGE`] times the signal's 99th-percentile excursion
    /// from its median (so that no recurring feature of the signal qualifies). Only at 200 Hz
    /// or faster: three samples are then under 15 ms, shorter than any excursion an airframe's
    /// rates or a pilot's setpoint make; a 50 Hz log's short stick movement is data. A signal
    /// without spread (constant, or mostly zero) has no scale and is left alone. A value of
    /// 1e30 in a rate log once passed as data and was blamed on the excitation.
    pub fn despiked(mut self) -> (Series, Vec<(f64, f64)>) {
        let n = self.v.len();
        let mut spikes = Vec::new();
        if n < 3 || self.median_dt().is_none_or(|dt| dt > 5e-3) {
            return (self, spikes);
        }
        // Order statistics by selection, not sorting (linear time: this runs on every signal).
        let nth = |v: &mut [f64], k: usize| *v.select_nth_unstable_by(k, f64::total_cmp).1;
        let med = nth(&mut self.v.clone(), n / 2);
        let mut dev: Vec<f64> = self.v.iter().map(|x| (x - med).abs()).collect();
        let (scale, q99) = (1.4826 * nth(&mut dev, n / 2), nth(&mut dev, (0.99 * (n - 1) as f64) as usize));
        if !(scale > 0.0 && q99.is_finite()) {
            return (self, spikes);
        }
        let far = (SPIKE_SIGMAS * scale).max(SPIKE_RANGE * q99);
        let mut i = 1;
        while i + 1 < n {
            // A run i..j of samples far from the sample before it, followed by one back near it.
            let before = self.v[i - 1];
            let mut j = i;
            while j < n && j - i < MAX_SPIKE_LEN && (self.v[j] - before).abs() > far {
                j += 1;
            }
            let same_side = (i..j).all(|k| (self.v[k] - before).signum() == (self.v[i] - before).signum());
            if j > i && j < n && (self.v[j] - before).abs() <= far && same_side {
                let (t0, t1, v0, v1) = (self.t[i - 1], self.t[j], before, self.v[j]);
                for k in i..j {
                    spikes.push((self.t[k], self.v[k]));
                    self.v[k] = v0 + (v1 - v0) * (self.t[k] - t0) / (t1 - t0);
                }
                i = j + 1;
            } else {
                i += 1;
            }
        }
        (self, spikes)
    }

    /// Linear interpolation at `t` (inside the span).
    fn at(&self, t: f64, hint: &mut usize) -> f64 {
        let n = self.t.len();
        while *hint + 1 < n && self.t[*hint + 1] < t {
            *hint += 1;
        }
        while *hint > 0 && self.t[*hint] > t {
            *hint -= 1;
        }
        let i = *hint;
        if i + 1 >= n {
            return self.v[n - 1];
        }
        let (t0, t1) = (self.t[i], self.t[i + 1]);
        if t <= t0 {
            return self.v[i];
        }
        let a = (t - t0) / (t1 - t0);
        self.v[i] + a * (self.v[i + 1] - self.v[i])
    }
}

/// A spike departs from both neighbours by more than this many robust standard deviations.
pub const SPIKE_SIGMAS: f64 = 50.0;

/// A spike also departs by more than this many times the signal's 99th-percentile excursion.
pub const SPIKE_RANGE: f64 = 10.0;

/// The longest run of samples that counts as one spike.
pub const MAX_SPIKE_LEN: usize = 3;

/// More spikes than this fraction of a signal's samples is not a glitch but bad data.
pub const MAX_SPIKE_FRACTION: f64 = 1e-3;

/// Gaps up to this long (s) are interpolated across; a longer one ends the segment.
pub const MAX_BRIDGED_GAP: f64 = 0.05;

/// The signals on one uniform grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Signals {
    /// Sample interval (s).
    pub dt: f64,
    /// Time of the first sample (s).
    pub t0: f64,
    /// Input (normalised torque).
    pub u: Vec<f64>,
    /// Output (rate, rad/s).
    pub y: Vec<f64>,
    /// Reference (rate setpoint), when logged.
    pub r: Option<Vec<f64>>,
}

impl Signals {
    /// Samples.
    pub fn len(&self) -> usize {
        self.u.len()
    }
    /// True with no samples.
    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }
    /// Length (s).
    pub fn duration(&self) -> f64 {
        self.len() as f64 * self.dt
    }
    /// Samples `a..b`.
    pub fn slice(&self, a: usize, b: usize) -> Signals {
        Signals {
            dt: self.dt,
            t0: self.t0 + a as f64 * self.dt,
            u: self.u[a..b].to_vec(),
            y: self.y[a..b].to_vec(),
            r: self.r.as_ref().map(|r| r[a..b].to_vec()),
        }
    }
}

/// What resampling did.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ResampleReport {
    /// Per signal (`u`, `y`, `r`): its median rate (Hz).
    pub rates_hz: Vec<(&'static str, f64)>,
    /// Samples dropped as repeated times or non-finite values.
    pub dropped: usize,
    /// Samples that were out of time order (sorted).
    pub reordered: usize,
    /// Isolated spikes replaced by their neighbours' line ([`Series::despiked`]): (signal,
    /// time s, value).
    pub spikes: Vec<(&'static str, f64, f64)>,
    /// Every gap that ended a segment: (start s, length s, signal).
    pub cuts: Vec<(f64, f64, &'static str)>,
    /// Gaps bridged by interpolation: (start s, length s, signal).
    pub bridged: Vec<(f64, f64, &'static str)>,
    /// The segment was cut at a longer gap: (start s, length s, signal).
    pub cut_at: Option<(f64, f64, &'static str)>,
    /// The resulting span (s).
    pub span: (f64, f64),
}

/// Resamples `u`, `y` and `r` onto the input's median rate over `[from, to]` (within every
/// signal's span). A gap longer than [`MAX_BRIDGED_GAP`] ends the segment (the longest piece is
/// kept).
pub fn uniform(u: &Series, y: &Series, r: Option<&Series>, from: f64, to: f64) -> Result<(Signals, ResampleReport)> {
    let mut rep = ResampleReport::default();
    let mut clean = |s: &Series, name: &'static str| -> Result<Series> {
        let (c, d, o) = s.cleaned();
        rep.dropped += d;
        rep.reordered += o;
        let (c, spikes) = c.despiked();
        if spikes.len() as f64 > MAX_SPIKE_FRACTION * c.t.len() as f64 && spikes.len() > 1 {
            return Err(Error::InvalidArgument(format!(
                "{name}: {} samples jump more than {SPIKE_SIGMAS} standard deviations away from their neighbours and \
                 back (the first at {:.4} s: {}): the signal is corrupt, not glitched once; check the log or the column",
                spikes.len(),
                spikes[0].0,
                spikes[0].1
            )));
        }
        rep.spikes.extend(spikes.into_iter().map(|(t, v)| (name, t, v)));
        if c.t.len() < 16 {
            return Err(Error::InvalidArgument(format!(
                "{name}: {} usable samples, too few for a spectrum",
                c.t.len()
            )));
        }
        rep.rates_hz.push((name, 1.0 / c.median_dt().unwrap_or(f64::INFINITY)));
        Ok(c)
    };
    let u = clean(u, "u")?;
    let y = clean(y, "y")?;
    let r = r.map(|r| clean(r, "r")).transpose()?;
    let dt = u.median_dt().ok_or_else(|| Error::InvalidArgument("u: no increasing sample times".into()))?;
    let mut lo = from.max(u.t[0]).max(y.t[0]);
    let mut hi = to.min(*u.t.last().unwrap()).min(*y.t.last().unwrap());
    if let Some(r) = &r {
        lo = lo.max(r.t[0]);
        hi = hi.min(*r.t.last().unwrap());
    }
    if !(hi > lo) {
        return Err(Error::InvalidArgument(format!(
            "the signals do not overlap in the chosen segment ([{lo:.3}, {hi:.3}] s)"
        )));
    }
    // Gaps: bridged when short; otherwise the longest gap-free piece is kept.
    let mut cuts: Vec<(f64, f64, &'static str)> = Vec::new();
    let mut gaps = |s: &Series, name: &'static str| {
        let md = s.median_dt().unwrap_or(dt);
        for w in s.t.windows(2) {
            let g = w[1] - w[0];
            if g > 3.0 * md && w[1] > lo && w[0] < hi {
                if g <= MAX_BRIDGED_GAP {
                    rep.bridged.push((w[0], g, name));
                } else {
                    cuts.push((w[0], g, name));
                }
            }
        }
    };
    gaps(&u, "u");
    gaps(&y, "y");
    if let Some(r) = &r {
        gaps(r, "r");
    }
    if !cuts.is_empty() {
        cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut edges = vec![lo];
        for c in &cuts {
            edges.push(c.0);
            edges.push(c.0 + c.1);
        }
        edges.push(hi);
        let (mut best, mut best_len) = ((lo, hi), -1.0);
        for k in (0..edges.len()).step_by(2) {
            let (a, b) = (edges[k].max(lo), edges[k + 1].min(hi));
            if b - a > best_len {
                best_len = b - a;
                best = (a, b);
            }
        }
        rep.cut_at = cuts.first().copied();
        rep.cuts = cuts.clone();
        (lo, hi) = best;
    }
    let n = ((hi - lo) / dt).floor() as usize;
    if n < 16 {
        return Err(Error::InvalidArgument(format!("the segment has {n} samples at {dt} s, too few for a spectrum")));
    }
    let grid: Vec<f64> = (0..n).map(|k| lo + k as f64 * dt).collect();
    let res = |s: &Series| -> Vec<f64> {
        let mut h = 0;
        grid.iter().map(|&t| s.at(t, &mut h)).collect()
    };
    rep.span = (lo, lo + n as f64 * dt);
    Ok((Signals { dt, t0: lo, u: res(&u), y: res(&y), r: r.as_ref().map(res) }, rep))
}

/// `x` with its Fourier components outside `band` (rad/s) removed (zero phase), after its
/// linear trend is removed and its ends are tapered (a Tukey window, 10 % each side), so that
/// the wrap-around of the finite record does not leak low frequencies into the band.
pub(crate) fn band_limited(x: &[f64], dt: f64, band: (f64, f64)) -> Vec<f64> {
    let n = x.len();
    if n < 4 {
        return x.to_vec();
    }
    // Zero-padded to a length of small prime factors: the taper has brought both ends to 0, so
    // the padding adds no edge, and a record of, say, 99 995 samples (5 · 7 · 2857) would
    // otherwise take Bluestein's algorithm, several times slower.
    let m = smooth_len(n);
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let (fwd, inv) = (planner.plan_fft_forward(m), planner.plan_fft_inverse(m));
    let nf = n as f64;
    let tm = (nf - 1.0) / 2.0;
    let xm = x.iter().sum::<f64>() / nf;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (k, &v) in x.iter().enumerate() {
        sxy += (k as f64 - tm) * (v - xm);
        sxx += (k as f64 - tm).powi(2);
    }
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let edge = (0.1 * nf).max(1.0);
    let mut buf: Vec<f64> = x
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            let kk = k as f64;
            let w = if kk < edge {
                0.5 - 0.5 * (std::f64::consts::PI * kk / edge).cos()
            } else if kk > nf - 1.0 - edge {
                0.5 - 0.5 * (std::f64::consts::PI * (nf - 1.0 - kk) / edge).cos()
            } else {
                1.0
            };
            (v - xm - b * (kk - tm)) * w
        })
        .collect();
    buf.resize(m, 0.0);
    let mut spec = fwd.make_output_vec();
    fwd.process(&mut buf, &mut spec).expect("lengths from the plan");
    let dw = 2.0 * std::f64::consts::PI / (m as f64 * dt);
    for (k, c) in spec.iter_mut().enumerate() {
        let w = k as f64 * dw;
        if w < band.0 || w > band.1 {
            *c = crate::linalg::C64::new(0.0, 0.0);
        }
    }
    let mut out = inv.make_output_vec();
    inv.process(&mut spec, &mut out).expect("lengths from the plan");
    out.truncate(n);
    out.iter().map(|v| v / m as f64).collect()
}

/// The smallest even length `≥ n` whose only prime factors are 2, 3 and 5.
fn smooth_len(n: usize) -> usize {
    let mut best = n.next_power_of_two().max(2);
    let mut p5 = 1usize;
    while p5 < best {
        let mut p35 = p5;
        while p35 < best {
            // The least power of two that lifts p35 to at least n (and makes it even).
            let mut m = p35 * 2;
            while m < n {
                m *= 2;
            }
            best = best.min(m);
            p35 *= 3;
        }
        p5 *= 5;
    }
    best
}

#[cfg(test)]
mod tests {
    #[test]
    fn padded_lengths_are_even_5_smooth_and_least() {
        let smooth = |mut m: usize| {
            for p in [2, 3, 5] {
                while m.is_multiple_of(p) {
                    m /= p;
                }
            }
            m == 1
        };
        for n in [2usize, 3, 7, 97, 1000, 99_995, 120_001] {
            let m = super::smooth_len(n);
            assert!(m >= n && m.is_multiple_of(2) && smooth(m), "{n} -> {m}");
            assert!((n..m).all(|k| !k.is_multiple_of(2) || !smooth(k)), "{n} -> {m} is not the least");
        }
    }

    #[test]
    fn band_limiting_keeps_the_band_and_removes_the_rest() {
        // 99 995 samples (a Bluestein length unpadded): 20 rad/s kept, 2 and 200 rad/s removed.
        let dt = 1e-3;
        let n = 99_995;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let x: Vec<f64> = t.iter().map(|&t| (20.0 * t).sin() + (2.0 * t).sin() + (200.0 * t).sin()).collect();
        let y = super::band_limited(&x, dt, (10.0, 60.0));
        assert_eq!(y.len(), n);
        let err = (n / 5..4 * n / 5).map(|k| (y[k] - (20.0 * t[k]).sin()).abs()).fold(0.0, f64::max);
        assert!(err < 2e-2, "{err}");
    }

    #[test]
    fn despiking_removes_glitches_and_leaves_signals_alone() {
        let t: Vec<f64> = (0..2000).map(|k| k as f64 * 1e-3).collect();
        let chirp: Vec<f64> = t.iter().map(|&x| (40.0 * x * x).sin()).collect();
        let s = Series::new(t.clone(), chirp.clone()).unwrap();
        let (c, spikes) = s.clone().despiked();
        assert!(spikes.is_empty() && c == s, "a clean chirp was changed");
        // One sample, and a run of two, far out and back.
        let mut v = chirp.clone();
        v[500] = 1e30;
        v[900] = -300.0;
        v[901] = -280.0;
        let (c, spikes) = Series::new(t.clone(), v).unwrap().despiked();
        assert_eq!(spikes, vec![(t[500], 1e30), (t[900], -300.0), (t[901], -280.0)]);
        assert!((c.v[500] - 0.5 * (chirp[499] + chirp[501])).abs() < 1e-12);
        assert!(c.v.iter().all(|x| x.abs() <= 1.0 + 1e-12));
        // A step that stays is a step, and a constant or mostly-zero signal has no scale.
        let step: Vec<f64> = (0..2000).map(|k| if k < 1000 { 0.01 * (k as f64).sin() } else { 5.0 }).collect();
        assert!(Series::new(t.clone(), step).unwrap().despiked().1.is_empty());
        let mut zero = vec![0.0; 2000];
        zero[700] = 1.0;
        assert!(Series::new(t.clone(), zero).unwrap().despiked().1.is_empty());
        // An excursion longer than a glitch is data, however large, and so is anything in a log
        // slower than 200 Hz (the reference PX4 log's 50 Hz yaw setpoint has two-sample ones).
        let mut quiet: Vec<f64> = (0..2000).map(|k| 1e-3 * (k as f64 * 0.7).sin()).collect();
        for k in (100..1900).step_by(300) {
            quiet[k..k + 10].fill(0.07);
        }
        assert!(Series::new(t.clone(), quiet).unwrap().despiked().1.is_empty());
        let slow: Vec<f64> = t.iter().map(|x| x * 20.0).collect();
        let mut v = chirp.clone();
        v[500] = 1e30;
        assert!(Series::new(slow, v).unwrap().despiked().1.is_empty());
    }

    use super::*;

    #[test]
    fn resamples_onto_the_input_rate_and_bridges_short_gaps() {
        let t: Vec<f64> = (0..1000).map(|k| k as f64 * 0.001).collect();
        let u = Series::new(t.clone(), t.iter().map(|t| t.sin()).collect()).unwrap();
        // y at 250 Hz, with a 20 ms gap.
        let ty: Vec<f64> = (0..250).map(|k| k as f64 * 0.004).filter(|t| !(0.4..0.42).contains(t)).collect();
        let y = Series::new(ty.clone(), ty.iter().map(|t| 2.0 * t).collect()).unwrap();
        let (s, rep) = uniform(&u, &y, None, 0.0, 1.0).unwrap();
        assert!((s.dt - 0.001).abs() < 1e-12);
        assert_eq!(rep.bridged.len(), 1);
        assert!(rep.cut_at.is_none());
        for (k, &v) in s.y.iter().enumerate() {
            assert!((v - 2.0 * (s.t0 + k as f64 * s.dt)).abs() < 1e-9, "linear data interpolate exactly");
        }
        // A 0.2 s gap cuts the segment to its longest piece.
        let ty: Vec<f64> = (0..250).map(|k| k as f64 * 0.004).filter(|t| !(0.2..0.4).contains(t)).collect();
        let y = Series::new(ty.clone(), ty.clone()).unwrap();
        let (s, rep) = uniform(&u, &y, None, 0.0, 1.0).unwrap();
        assert!(rep.cut_at.is_some() && s.t0 >= 0.39 && s.duration() > 0.5);
    }
}
