//! The single-axis plant as the tuning loops see it.
//!
//! The identified model `G(s)` maps the normalised moment `M` to the body rate `q`; the loops
//! are closed on the angle `θ = q/s` (eq 23) and the rate. The angle channel `θ/M = G(s)/s` is
//! formed as a transfer function first, so that a zero of `G` at `s = 0` (a single-axis test bed,
//! `pitch-synth.toml`) cancels the integrator exactly: a state-space series connection would
//! keep an uncontrollable mode at `s = 0` and every closed-loop norm would come out infinite.
//! The rate and its derivative are then outputs of the same realisation (`q = CAx + CBu`,
//! `q̇ = CA²x + CABu`).
//!
//! A plant can also be *measured*: frequency-response data of `G(jω)` ([`Frd`]) with the number
//! of its unstable poles stated by the user. The loops are then evaluated on the data's grid
//! only; there is no state-space model, and stability is decided by the Nyquist criterion.

use crate::error::{Error, Result};
use crate::linalg::C64;
use crate::lti::{pade_ss, series, Frd, StateSpace, TransferFunction, Zpk};

/// Delays below this (seconds) are taken as zero.
pub const MIN_DELAY: f64 = 1e-9;

/// How the delay `e^{−sτ}` is represented.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DelayModel {
    /// Padé approximant of the given order (rational; used for synthesis and stability).
    Pade(usize),
    /// The exact delay (frequency responses only).
    Exact,
}

/// The plant of one axis: a model `G(s)` or measured data `G(jω_k)`.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisPlant {
    kind: Kind,
}

#[derive(Clone, Debug, PartialEq)]
enum Kind {
    Model { rate: TransferFunction, angle: TransferFunction, delay: f64, cancelled: bool },
    Measured { frd: Frd, unstable_poles: usize },
}

impl AxisPlant {
    /// From the rate model `G(s)` (delay included).
    pub fn new(g: &TransferFunction) -> Result<AxisPlant> {
        let num = g.num();
        let den = g.den();
        let scale = num.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let last = *num.last().expect("trimmed");
        // A zero at the origin — exact, or rounding away from it (a state-space model under a
        // similarity transform puts it at 1e-12–1e-9 rad/s): closer than 1e-6 of the slowest
        // pole's frequency, it is the test bed's zero and cancels the integrator.
        let near_origin = || -> Result<bool> {
            let slowest = g.poles()?.iter().map(|p| p.norm()).filter(|w| *w > 0.0).fold(f64::INFINITY, f64::min);
            let smallest = g.zeros()?.iter().map(|z| z.norm()).fold(f64::INFINITY, f64::min);
            Ok(slowest.is_finite() && smallest <= 1e-6 * slowest)
        };
        let cancelled = num.len() > 1 && (last.abs() <= 1e-12 * scale || near_origin()?);
        let angle = if cancelled {
            TransferFunction::new(num[..num.len() - 1].to_vec(), den.to_vec())?
        } else {
            let mut d = den.to_vec();
            d.push(0.0);
            TransferFunction::new(num.to_vec(), d)?
        };
        let rate = TransferFunction::new(num.to_vec(), den.to_vec())?;
        // A delay below a nanosecond is zero for any rate loop, and its Padé poles (~1e15 rad/s
        // and beyond) would wreck every realisation: treat it as no delay.
        let delay = if g.delay() < MIN_DELAY { 0.0 } else { g.delay() };
        Ok(AxisPlant { kind: Kind::Model { rate, angle, delay, cancelled } })
    }

    /// From measured data of `G(jω)` and the number of unstable poles of `G` (which data
    /// cannot reveal). `G` is assumed to have no pole or zero at `s = 0`.
    pub fn measured(frd: Frd, unstable_poles: usize) -> AxisPlant {
        AxisPlant { kind: Kind::Measured { frd, unstable_poles } }
    }

    /// The rate model `G(s)` without its delay (see [`AxisPlant::delay`]; `None` for measured
    /// data).
    pub fn rate(&self) -> Option<&TransferFunction> {
        match &self.kind {
            Kind::Model { rate, .. } => Some(rate),
            Kind::Measured { .. } => None,
        }
    }

    /// The angle channel `G(s)/s` (`None` for measured data).
    pub fn angle(&self) -> Option<&TransferFunction> {
        match &self.kind {
            Kind::Model { angle, .. } => Some(angle),
            Kind::Measured { .. } => None,
        }
    }

    /// The measured data and the stated number of unstable poles (`None` for a model).
    pub fn frd(&self) -> Option<(&Frd, usize)> {
        match &self.kind {
            Kind::Measured { frd, unstable_poles } => Some((frd, *unstable_poles)),
            Kind::Model { .. } => None,
        }
    }

    /// True for measured data.
    pub fn is_measured(&self) -> bool {
        matches!(self.kind, Kind::Measured { .. })
    }

    /// `G(jω)` (exact delay; interpolated between measured points).
    pub fn rate_response(&self, omega: f64) -> C64 {
        match &self.kind {
            // `rate` is held without its delay.
            Kind::Model { rate, delay, .. } => rate.freqresp(omega) * C64::from_polar(1.0, -omega * delay),
            Kind::Measured { frd, .. } => frd.eval(omega),
        }
    }

    /// The delay τ in seconds (0 for measured data, whose delay is part of the data).
    pub fn delay(&self) -> f64 {
        match &self.kind {
            Kind::Model { delay, .. } => *delay,
            Kind::Measured { .. } => 0.0,
        }
    }

    /// True when a zero of `G` at the origin cancelled the integrator.
    pub fn cancelled_zero(&self) -> bool {
        matches!(self.kind, Kind::Model { cancelled: true, .. })
    }

    /// True when `G` is strictly proper (measured data: taken as such, the loops are evaluated
    /// point by point).
    pub fn rate_is_strictly_proper(&self) -> bool {
        match &self.kind {
            Kind::Model { rate, .. } => rate.is_strictly_proper(),
            Kind::Measured { .. } => true,
        }
    }

    /// The plant with its gain scaled by `k` and, for a model, its delay replaced by `delay`
    /// (a member of an uncertain family). Measured data take no delay.
    pub fn perturbed(&self, k: f64, delay: Option<f64>) -> Result<AxisPlant> {
        match &self.kind {
            Kind::Model { rate, delay: d0, .. } => {
                let g = TransferFunction::new(rate.num().iter().map(|x| x * k).collect(), rate.den().to_vec())?
                    .with_delay(delay.unwrap_or(*d0))?;
                AxisPlant::new(&g)
            }
            Kind::Measured { frd, unstable_poles } => {
                if delay.is_some() {
                    return Err(Error::InvalidArgument(
                        "a delay range needs a model: the delay of measured data is part of the data".into(),
                    ));
                }
                Ok(AxisPlant::measured(frd.scaled(k)?, *unstable_poles))
            }
        }
    }

    /// The plant with a further input delay `extra` (s): an autopilot's sampling (half a
    /// sample of the hold plus the computation delay) in the loop.
    pub fn with_extra_delay(&self, extra: f64) -> Result<AxisPlant> {
        if !(extra.is_finite() && extra >= 0.0) {
            return Err(Error::InvalidArgument(format!("an added delay of {extra} s must be finite and >= 0")));
        }
        if extra == 0.0 {
            return Ok(self.clone());
        }
        match &self.kind {
            Kind::Model { delay, .. } => self.perturbed(1.0, Some(delay + extra)),
            Kind::Measured { frd, unstable_poles } => Ok(AxisPlant::measured(frd.delayed(extra)?, *unstable_poles)),
        }
    }

    /// A balanced realisation of `G(s)/s` with `e^{−sτ}` replaced by its Padé approximant of
    /// order `pade` (or without the delay when `None`).
    pub fn angle_ss(&self, pade: Option<usize>) -> Result<StateSpace> {
        let Kind::Model { angle, delay, .. } = &self.kind else {
            return Err(Error::InvalidArgument(
                "measured frequency-response data have no state-space model (time responses and pole \
                 locations need a parametric model)"
                    .into(),
            ));
        };
        let base = sections(angle).unwrap_or_else(|| angle.to_ss()).without_delay().balanced();
        match pade {
            Some(q) if *delay > 0.0 => Ok(series(&pade_ss(*delay, q)?, &base)?.balanced()),
            _ => Ok(base),
        }
    }

    /// An evaluator of the angle channel `g_θ(s)` with the chosen delay model (for measured
    /// data: `G(jω)/(jω)` from the data; the delay model does not apply).
    pub fn angle_response(&self, model: DelayModel) -> Result<AngleResponse> {
        let (angle, delay0) = match &self.kind {
            Kind::Model { angle, delay, .. } => (angle, *delay),
            Kind::Measured { frd, .. } => return Ok(AngleResponse { kind: RespKind::Measured(frd.clone()) }),
        };
        let mut zeros = angle.zeros()?;
        let mut poles = angle.poles()?;
        let mut gain = lead(angle.num()) / angle.den()[0];
        let mut delay = 0.0;
        match model {
            DelayModel::Pade(q) if delay0 > 0.0 => {
                let p = crate::lti::pade_tf(delay0, q)?;
                zeros.extend(p.zeros()?);
                poles.extend(p.poles()?);
                gain *= p.num()[0] / p.den()[0];
            }
            DelayModel::Pade(_) => {}
            DelayModel::Exact => delay = delay0,
        }
        Ok(AngleResponse { kind: RespKind::Zpk { gain, zeros, poles, delay } })
    }
}

/// `g` realised as a series of first- and second-order sections from its poles and zeros
/// ([`Zpk::to_ss`]): a companion form of a plant with fast actuator lags carries coefficients
/// up to 10¹⁸ and a closed loop built on it loses its peaks. `None` when the roots cannot be
/// paired into conjugates.
fn sections(g: &TransferFunction) -> Option<StateSpace> {
    let pair = |mut v: Vec<C64>| -> Vec<C64> {
        // Make conjugate partners exact (the companion eigenvalues are, up to rounding).
        for i in 0..v.len() {
            if v[i].im > 0.0 {
                if let Some(j) = (0..v.len())
                    .filter(|&j| v[j].im < 0.0)
                    .min_by(|&a, &b| (v[a] - v[i].conj()).norm().total_cmp(&(v[b] - v[i].conj()).norm()))
                {
                    v[j] = v[i].conj();
                }
            }
        }
        v
    };
    let zpk = Zpk {
        zeros: pair(g.zeros().ok()?),
        poles: pair(g.poles().ok()?),
        gain: lead(g.num()) / g.den()[0],
        delay: 0.0,
    };
    zpk.to_ss().ok()
}

fn lead(p: &[f64]) -> f64 {
    p.iter().copied().find(|&c| c != 0.0).unwrap_or(0.0)
}

/// Evaluates `g_θ(s) = θ/M` (with the delay model it was built for) in factored form,
/// `k Π(s − zᵢ)/Π(s − pᵢ)`: `O(n)` per point and accurate to a few units of roundoff at any
/// `s`, also next to a lightly damped pole. (The certified norms use the state-space
/// realisation of the same function.) For measured data, `G(jω)/(jω)` from the data (only
/// `s = jω` is meaningful).
#[derive(Clone, Debug)]
pub struct AngleResponse {
    kind: RespKind,
}

#[derive(Clone, Debug)]
enum RespKind {
    Zpk { gain: f64, zeros: Vec<C64>, poles: Vec<C64>, delay: f64 },
    Measured(Frd),
}

impl AngleResponse {
    /// `g_θ(s)`.
    pub fn eval(&mut self, s: C64) -> C64 {
        match &self.kind {
            RespKind::Zpk { gain, zeros, poles, delay } => {
                let mut num = C64::new(*gain, 0.0);
                for z in zeros {
                    num *= s - z;
                }
                let mut den = C64::new(1.0, 0.0);
                for p in poles {
                    den *= s - p;
                }
                let g = num / den;
                if *delay > 0.0 {
                    g * (-s * *delay).exp()
                } else {
                    g
                }
            }
            RespKind::Measured(frd) => frd.eval(s.im) / s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_at_origin_cancels_the_integrator() {
        let g = TransferFunction::new(vec![20797.9, 107031.0, 0.0], vec![1.0, 77.8557, 363.618, 3406.13, 2306.01])
            .unwrap()
            .with_delay(0.023989)
            .unwrap();
        let p = AxisPlant::new(&g).unwrap();
        assert!(p.cancelled_zero());
        assert_eq!(p.angle().unwrap().order(), 4);
        let s = p.angle_ss(Some(3)).unwrap();
        assert_eq!(s.order(), 7);
        assert!(s.is_stable().unwrap());
        let mut exact = p.angle_response(DelayModel::Exact).unwrap();
        let mut pade = p.angle_response(DelayModel::Pade(3)).unwrap();
        let w = C64::new(0.0, 5.0);
        let want = g.freqresp(5.0) / w;
        assert!((exact.eval(w) - want).norm() < 1e-12 * want.norm());
        assert!((pade.eval(w) - want).norm() < 1e-6 * want.norm());
    }

    #[test]
    fn integrator_added_otherwise() {
        let g = TransferFunction::new(vec![9216.69, 23244.8], vec![1.0, 20.8856, 110.458, 860.449]).unwrap();
        let p = AxisPlant::new(&g).unwrap();
        assert!(!p.cancelled_zero());
        assert_eq!(p.angle().unwrap().order(), 4);
        assert!(p.rate_is_strictly_proper());
    }
}
