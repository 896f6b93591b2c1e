//! Certified norms and peaks of an iterate, over every member, and the stability phase that
//! brings a start whose loop is unstable into the stable region.

use crate::loops::AngleResponse;
use crate::tuning::param::Param;
use crate::tuning::problem::{Channel, Peak, Problem};
use nalgebra::{DMatrix, DVector};

/// Certified norms of one member at a point.
#[derive(Clone, Copy, Debug)]
pub(super) struct MemberNorms {
    pub(super) js: f64,
    /// The constraint: `max(J_R, J_D)` (`J_D` the disk-margin channel, 0 without one).
    pub(super) jr: f64,
    pub(super) js_peak: Option<f64>,
    pub(super) jr_peak: Option<f64>,
    /// The disk channel's value and peak (0 and `None` without a disk-margin requirement).
    pub(super) jd: f64,
    pub(super) jd_peak: Option<f64>,
}

pub(super) struct Point {
    pub(super) x: Vec<f64>,
    pub(super) gains: [f64; 4],
    /// Worst case over the members.
    pub(super) js: f64,
    pub(super) jr: f64,
    /// Per member (empty when some member is unstable).
    pub(super) members: Vec<MemberNorms>,
    pub(super) s_peaks: Vec<Peak>,
    pub(super) r_peaks: Vec<Peak>,
}

impl Point {
    pub(super) fn worst(&self, ch: Channel) -> Option<(usize, MemberNorms)> {
        let v = |m: &MemberNorms| if ch == Channel::Sensitivity { m.js } else { m.jr };
        self.members.iter().copied().enumerate().fold(None, |acc: Option<(usize, MemberNorms)>, (i, m)| match acc {
            Some((_, b)) if v(&b) >= v(&m) => acc,
            _ => Some((i, m)),
        })
    }
}

/// Peaks kept per channel over all members.
pub(super) const MAX_PEAKS: usize = 16;

pub(super) struct Runner<'a> {
    pub(super) members: &'a [Problem],
    pub(super) param: &'a Param,
    pub(super) resp: Vec<AngleResponse>,
    pub(super) evaluations: usize,
}

impl Runner<'_> {
    /// Certified norms at `x` (no peaks yet): `hints` are the previous point's peak frequencies.
    pub(super) fn evaluate_norms(&mut self, x: &[f64], hints: Option<&Point>) -> Point {
        let gains = self.param.gains(x);
        self.evaluations += 1;
        let mut pt = Point {
            x: x.to_vec(),
            gains,
            js: f64::INFINITY,
            jr: f64::INFINITY,
            members: Vec::with_capacity(self.members.len()),
            s_peaks: Vec::new(),
            r_peaks: Vec::new(),
        };
        for (i, problem) in self.members.iter().enumerate() {
            let (hs, hr): (Vec<f64>, Vec<f64>) = match hints {
                Some(p) => (
                    p.s_peaks.iter().filter(|q| q.member == i).map(|q| q.omega).collect(),
                    p.r_peaks.iter().filter(|q| q.member == i).map(|q| q.omega).collect(),
                ),
                None => (Vec::new(), Vec::new()),
            };
            match problem.norms(&gains, &hs, &hr).ok().filter(|n| n.stable) {
                Some(n) => pt.members.push(MemberNorms {
                    js: n.js.value,
                    jr: Problem::constraint(&n),
                    js_peak: n.js.peak_rad_s,
                    jr_peak: n.jr.peak_rad_s,
                    jd: n.jd.value,
                    jd_peak: n.jd.peak_rad_s,
                }),
                None => {
                    // One unstable member makes the point unstable.
                    pt.members.clear();
                    return pt;
                }
            }
        }
        pt.js = pt.members.iter().map(|m| m.js).fold(0.0, f64::max);
        pt.jr = pt.members.iter().map(|m| m.jr).fold(0.0, f64::max);
        pt
    }

    /// Adds the peaks (local maxima with gradients, of every member) to an evaluated, stable
    /// point.
    pub(super) fn add_peaks(&mut self, pt: &mut Point) {
        if !pt.js.is_finite() {
            return;
        }
        let (js, jr) = (pt.js, pt.jr);
        let (mut sp, mut rp) = (Vec::new(), Vec::new());
        for (i, problem) in self.members.iter().enumerate() {
            let mn = pt.members[i];
            let resp = &mut self.resp[i];
            let tag = |mut v: Vec<Peak>| {
                v.iter_mut().for_each(|p| p.member = i);
                v
            };
            sp.extend(tag(problem.peaks(resp, Channel::Sensitivity, &pt.gains, Some(mn.js_peak), 0.5 * js, 8)));
            // The constraint peaks: J_R's, and the disk channel's when a margin is required.
            let disk = problem.disk_alpha_min.is_some() && mn.jd.is_finite();
            for (ch, peak) in [(Channel::Control, mn.jr_peak), (Channel::Disk, mn.jd_peak)] {
                if ch == Channel::Control || disk {
                    rp.extend(tag(problem.peaks(resp, ch, &pt.gains, Some(peak), 0.5_f64.min(0.5 * jr), 8)));
                }
            }
        }
        for list in [&mut sp, &mut rp] {
            list.sort_by(|a, b| b.value.total_cmp(&a.value).then(a.member.cmp(&b.member)));
            list.truncate(MAX_PEAKS);
        }
        pt.s_peaks = sp;
        pt.r_peaks = rp;
    }

    pub(super) fn evaluate(&mut self, x: &[f64], hints: Option<&Point>) -> Point {
        let mut pt = self.evaluate_norms(x, hints);
        self.add_peaks(&mut pt);
        pt
    }

    /// The largest spectral abscissa over the members (`∞` where it cannot be computed, as
    /// for a measured frequency response).
    pub(super) fn spectral_abscissa(&mut self, x: &[f64]) -> f64 {
        let g = self.param.gains(x);
        self.members
            .iter()
            .map(|p| p.closed_loop(&g).and_then(|cl| cl.spectral_abscissa()).unwrap_or(f64::INFINITY))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Whether every member's loop is stable at `x` (one norm evaluation).
    pub(super) fn is_stable(&mut self, x: &[f64]) -> bool {
        self.evaluate_norms(x, None).js.is_finite()
    }

    /// The stability phase for measured plants, which have no spectral abscissa: finds a
    /// stabilising anchor among heuristic designs ([`crate::tuning::start::heuristic_gains`]) —
    /// the requested bandwidth scaled by `√2^k`, slower first and then faster, `k` up to 12 (an
    /// unstable plant needs enough bandwidth, a long delay needs little), each with the rate
    /// loop 4, 2.5, 1.6 and 6 times faster than the outer loop, and with the integral gain
    /// divided by 4 and/or the derivative-like gain multiplied by 8 (an unstable plant needs
    /// phase lead) — then bisects on the segment (in
    /// log gains) from `x0` to the anchor for the stable point closest to `x0`, and steps a
    /// quarter of the remaining way towards the anchor for margin. Stability is the Nyquist
    /// test on the data.
    pub(super) fn retreat(&mut self, x0: &[f64], iterations: &mut usize) -> Option<Vec<f64>> {
        let m = x0.len();
        let problem = &self.members[0];
        let wb = crate::tuning::start::requested_bandwidth(problem);
        let mut anchor = None;
        // 0, −1, +1, −2, +2, …: slower first.
        let scales = (0..=24).map(|i: i32| if i % 2 == 1 { -(i / 2 + 1) } else { i / 2 });
        // The two integral-and-derivative-like gains: (K_I, K_D) of the cascade, (K_I, K_ωI) of
        // the PI-like law.
        let (i_int, i_der) = match problem.law.arch {
            crate::arch::Arch::Cascade => (1, 2),
            crate::arch::Arch::Pi => (2, 3),
        };
        'search: for k in scales.filter(|k| k.abs() <= 12) {
            for ratio in [4.0, 2.5, 1.6, 6.0] {
                for (fi, fd) in [(1.0, 1.0), (0.25, 1.0), (1.0, 8.0), (0.25, 8.0)] {
                    let mut g = crate::tuning::start::heuristic_gains(problem, wb * 2f64.powf(0.5 * k as f64), ratio);
                    g[i_int] *= fi;
                    g[i_der] *= fd;
                    // x_of keeps the free gains (fixed ones stay fixed) and clamps them into the bounds.
                    let a = self.param.x_of(&g);
                    *iterations += 1;
                    if self.is_stable(&a) {
                        anchor = Some(a);
                        break 'search;
                    }
                }
            }
        }
        let anchor = anchor?;
        let at = |t: f64| -> Vec<f64> { (0..m).map(|k| x0[k] + t * (anchor[k] - x0[k])).collect() };
        let (mut lo, mut hi) = (0.0, 1.0); // x(lo) unstable, x(hi) stable
        for _ in 0..12 {
            let mid = 0.5 * (lo + hi);
            *iterations += 1;
            if self.is_stable(&at(mid)) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let t = hi + 0.25 * (1.0 - hi);
        let x = at(t);
        if self.is_stable(&x) {
            Some(x)
        } else {
            Some(at(hi))
        }
    }

    /// Minimises the closed-loop spectral abscissa (BFGS, central differences) until the loop is
    /// stable; returns the stabilised `x` or `None`. Measured plants [`retreat`](Self::retreat)
    /// instead.
    pub(super) fn stabilise(&mut self, x0: &[f64], iterations: &mut usize) -> Option<Vec<f64>> {
        if self.members.iter().any(|p| p.is_measured()) {
            return self.retreat(x0, iterations);
        }
        let m = x0.len();
        let mut x = x0.to_vec();
        let mut fx = self.spectral_abscissa(&x);
        let target = |f: f64| f < 0.0;
        let grad = |me: &mut Self, x: &[f64]| -> Vec<f64> {
            (0..m)
                .map(|k| {
                    let h = 1e-6;
                    let (mut a, mut b) = (x.to_vec(), x.to_vec());
                    a[k] += h;
                    b[k] -= h;
                    (me.spectral_abscissa(&a) - me.spectral_abscissa(&b)) / (2.0 * h)
                })
                .collect()
        };
        let mut h = DMatrix::<f64>::identity(m, m); // inverse Hessian
        let mut g = grad(self, &x);
        for _ in 0..200 {
            if target(fx) {
                // Any negative spectral abscissa ends the phase, without a margin: the certified
                // norms evaluated next apply their own stability margin (4nε‖A‖) and send a
                // point that is only marginally stable back here.
                return Some(x);
            }
            *iterations += 1;
            let gv = DVector::from_vec(g.clone());
            let mut d = -(&h * &gv);
            if d.dot(&gv) >= 0.0 {
                h = DMatrix::identity(m, m);
                d = -gv.clone();
            }
            let dn = d.amax();
            if dn > 1.0 {
                d /= dn;
            }
            let mut alpha = 1.0;
            let mut accepted = None;
            for _ in 0..30 {
                let xt: Vec<f64> =
                    (0..m).map(|k| (x[k] + alpha * d[k]).clamp(self.param.lo()[k], self.param.hi()[k])).collect();
                let ft = self.spectral_abscissa(&xt);
                if ft < fx - 1e-4 * alpha * (-d.dot(&gv)).max(0.0) {
                    accepted = Some((xt, ft));
                    break;
                }
                alpha *= 0.5;
            }
            let (xn, fnew) = accepted?;
            let gn = grad(self, &xn);
            let s = DVector::from_iterator(m, (0..m).map(|k| xn[k] - x[k]));
            let y = DVector::from_iterator(m, (0..m).map(|k| gn[k] - g[k]));
            let sy = s.dot(&y);
            if sy > 1e-12 {
                let rho = 1.0 / sy;
                let i = DMatrix::<f64>::identity(m, m);
                let a = &i - &s * y.transpose() * rho;
                h = &a * &h * a.transpose() + &s * s.transpose() * rho;
            }
            x = xn;
            fx = fnew;
            g = gn;
        }
        target(fx).then_some(x)
    }
}
