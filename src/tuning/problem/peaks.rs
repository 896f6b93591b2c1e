//! The peaks of the weighted channels and their gain gradients (the SQP's linearisation), and
//! the norms with the exact delay.

use super::{Channel, Evaluation, Peak, Problem};
use crate::error::Result;
use crate::linalg::C64;
use crate::loops::{loop_point_with_gradient, AngleResponse, DelayModel};
use crate::lti::log_grid;
use crate::norm::{refine_peak, refine_peak_tol};

impl Problem {
    /// The local peak of `|W X(jω)|` nearest to `omega`, located to 1e-7 of a 1e-3-wide
    /// bracket in `ln ω`, with its gradient: the subgradient of the H∞ norm when `omega` is the
    /// certified peak. (The certified peak frequency is only as accurate as the value needs;
    /// a gradient component that is small beside the others is sensitive to it.)
    pub fn polished_peak(&self, resp: &mut AngleResponse, ch: Channel, gains: &[f64; 4], omega: f64) -> Peak {
        let w = match self.evaluation {
            Evaluation::Measured { .. } => omega,
            Evaluation::Certified { .. } => {
                refine_peak_tol(|w| self.peak_value(resp, ch, gains, w), omega, 1e-3, 1e-7).0
            }
        };
        self.peak_at(resp, ch, gains, w)
    }

    /// The value and gain gradient of `|W X(jω)|` at one frequency.
    pub fn peak_at(&self, resp: &mut AngleResponse, ch: Channel, gains: &[f64; 4], omega: f64) -> Peak {
        let s = C64::new(0.0, omega);
        let g = resp.eval(s);
        let (p, grad) = loop_point_with_gradient(&self.law, gains, s, g);
        let (w, x, dx) = match ch {
            Channel::Sensitivity => (self.ws.eval(s), p.sens, grad.dsens),
            Channel::Control => (self.wr.eval(s), p.ctrl, grad.dctrl),
            // α (S − ½): the constant shifts the value, not the derivative.
            Channel::Disk => {
                let a = C64::new(self.disk_alpha_min.unwrap_or(0.0), 0.0);
                (a, p.sens - 0.5, grad.dsens)
            }
        };
        let f = w * x;
        let v = f.norm();
        let mut out = [0.0; 4];
        if v > 0.0 {
            for i in 0..4 {
                out[i] = (f.conj() * w * dx[i]).re / v;
            }
        }
        Peak { omega, value: v, grad: out, member: 0, channel: ch }
    }

    /// Local maxima of `|W X(jω)|` on the grid with values at least `floor`, refined off the
    /// grid, plus the certified peak `certified` (rad/s; `None` stands for `ω → ∞`), sorted by
    /// decreasing value and capped at `max` entries.
    pub fn peaks(
        &self,
        resp: &mut AngleResponse,
        ch: Channel,
        gains: &[f64; 4],
        certified: Option<Option<f64>>,
        floor: f64,
        max: usize,
    ) -> Vec<Peak> {
        let n = self.grid.len();
        let measured = self.is_measured();
        let vals: Vec<f64> = (0..n).map(|k| self.grid_value(k, gains, ch)).collect();
        let mut out: Vec<Peak> = Vec::new();
        let step = (self.grid[1] / self.grid[0]).ln();
        for k in 0..n {
            let left = if k == 0 { f64::NEG_INFINITY } else { vals[k - 1] };
            let right = if k + 1 == n { f64::NEG_INFINITY } else { vals[k + 1] };
            if vals[k] >= left && vals[k] > right && vals[k] >= floor {
                let w = if k == 0 || k + 1 == n || measured {
                    self.grid[k]
                } else {
                    let (w, _, _) = refine_peak_tol(
                        |w| {
                            crate::linalg::cabs(self.weighted(ch, gains, C64::new(0.0, w), resp.eval(C64::new(0.0, w))))
                        },
                        self.grid[k],
                        0.5 * step,
                        1e-6,
                    );
                    w
                };
                out.push(self.peak_at(resp, ch, gains, w));
            }
        }
        if let Some(c) = certified.filter(|c| c.is_some() || !measured) {
            let w = c.unwrap_or(self.grid[n - 1] * 1e3);
            let dup = out.iter().any(|p| (p.omega.ln() - w.max(1e-300).ln()).abs() < 1e-3);
            if !dup && w > 0.0 {
                let pk =
                    if c.is_some() { self.polished_peak(resp, ch, gains, w) } else { self.peak_at(resp, ch, gains, w) };
                out.push(pk);
            }
        }
        out.sort_by(|a, b| b.value.partial_cmp(&a.value).unwrap_or(std::cmp::Ordering::Equal));
        out.truncate(max);
        out
    }

    /// `J_S` and `J_R` with the exact delay `e^{−jωτ}`: the maximum over a dense grid (4000
    /// points) refined at every local maximum. Stability is not part of this value (it is
    /// decided on the rational model).
    pub fn exact_norms(&self, gains: &[f64; 4]) -> Result<(f64, f64)> {
        if let Evaluation::Measured { .. } = self.evaluation {
            // The data are the exact response; nothing lies between the points.
            return Ok(self.grid_norms(gains));
        }
        let v = self.exact_peaks(gains, &[Channel::Sensitivity, Channel::Control])?;
        Ok((v[0], v[1]))
    }

    /// `J_S`, `J_R` and the disk channel `J_D = α_min ‖S − ½‖∞` with the exact delay, as
    /// [`Problem::exact_norms`] (`J_D` is 0 without a disk-margin requirement).
    pub fn exact_norms_with_disk(&self, gains: &[f64; 4]) -> Result<(f64, f64, f64)> {
        if self.disk_alpha_min.is_none() {
            let (js, jr) = self.exact_norms(gains)?;
            return Ok((js, jr, 0.0));
        }
        if let Evaluation::Measured { .. } = self.evaluation {
            let (js, jr) = self.grid_norms(gains);
            let mut resp = self.plant.angle_response(DelayModel::Exact)?;
            let jd = self.grid.iter().map(|&w| self.peak_value(&mut resp, Channel::Disk, gains, w)).fold(0.0, f64::max);
            return Ok((js, jr, jd));
        }
        let v = self.exact_peaks(gains, &[Channel::Sensitivity, Channel::Control, Channel::Disk])?;
        Ok((v[0], v[1], v[2]))
    }

    /// The peaks of `channels` with the exact delay on a dense grid, refined at every local
    /// maximum; the plant and the loop are evaluated once per grid frequency for all of them.
    fn exact_peaks(&self, gains: &[f64; 4], channels: &[Channel]) -> Result<Vec<f64>> {
        let mut exact = self.plant.angle_response(DelayModel::Exact)?;
        let lo = self.grid[0] / 10.0;
        let hi = self.grid[self.grid.len() - 1] * 10.0;
        let grid = log_grid(lo, hi, 4000);
        let step = (grid[1] / grid[0]).ln();
        let mut vals: Vec<Vec<f64>> = channels.iter().map(|_| Vec::with_capacity(grid.len())).collect();
        for &w in &grid {
            let s = C64::new(0.0, w);
            let lp = crate::loops::loop_point(&self.law, gains, s, exact.eval(s));
            for (slot, &ch) in channels.iter().enumerate() {
                vals[slot].push(crate::linalg::cabs(self.weighted_at(ch, &lp, s)));
            }
        }
        let mut res = Vec::with_capacity(channels.len());
        for (slot, &ch) in channels.iter().enumerate() {
            let mut f =
                |w: f64| crate::linalg::cabs(self.weighted(ch, gains, C64::new(0.0, w), exact.eval(C64::new(0.0, w))));
            let v = &vals[slot];
            let mut best = v.iter().cloned().fold(0.0, f64::max);
            for k in 1..grid.len() - 1 {
                if v[k] >= v[k - 1] && v[k] > v[k + 1] {
                    let (_, p, _) = refine_peak(&mut f, grid[k], 0.5 * step);
                    best = best.max(p);
                }
            }
            // Limits at both ends of the axis.
            best = best.max(f(hi * 1e3));
            res.push(best);
        }
        Ok(res)
    }
}
