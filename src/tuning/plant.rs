//! The single-axis plant as the tuning loops see it.
//!
//! The identified model `G(s)` maps the normalised moment `M` to the body rate `q`; the loops
//! are closed on the angle `θ = q/s` (eq 23) and the rate. The angle channel `θ/M = G(s)/s` is
//! formed as a transfer function first, so that a zero of `G` at `s = 0` (a single-axis test bed,
//! `pitch-synth.toml`) cancels the integrator exactly: a state-space series connection would
//! keep an uncontrollable mode at `s = 0` and every closed-loop norm would come out infinite.
//! The rate and its derivative are then outputs of the same realisation (`q = CAx + CBu`,
//! `q̇ = CA²x + CABu`).

use crate::error::{Error, Result};
use crate::linalg::C64;
use crate::lti::{pade_ss, series, StateSpace, TransferFunction};
use crate::spec::LtiModel;

/// How the plant's delay enters a loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DelayModel {
    /// The order-`q` Padé approximant (rational, used for synthesis and stability).
    Pade(usize),
    /// The exact `e^{−sτ}` (frequency-domain evaluation only).
    Exact,
}

/// One axis: `G(s) e^{−sτ}` from normalised moment to rate, and its angle channel.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisPlant {
    rate: TransferFunction,
    angle: TransferFunction,
    delay: f64,
    cancelled: bool,
}

impl AxisPlant {
    /// From a delay-carrying SISO transfer function `G(s) e^{−sτ}` (rate output).
    pub fn new(g: &TransferFunction) -> Result<AxisPlant> {
        let num = g.num();
        let den = g.den();
        let scale = num.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let last = *num.last().expect("trimmed");
        let cancelled = num.len() > 1 && last.abs() <= 1e-12 * scale;
        let angle = if cancelled {
            TransferFunction::new(num[..num.len() - 1].to_vec(), den.to_vec())?
        } else {
            let mut d = den.to_vec();
            d.push(0.0);
            TransferFunction::new(num.to_vec(), d)?
        };
        let rate = TransferFunction::new(num.to_vec(), den.to_vec())?;
        Ok(AxisPlant { rate, angle, delay: g.delay(), cancelled })
    }

    /// From a model file's dynamics (SISO only; a state-space model is converted first).
    pub fn from_lti(lti: &LtiModel) -> Result<AxisPlant> {
        let g = match lti {
            LtiModel::Ss(s) if !s.is_siso() => {
                return Err(Error::Dimension(format!(
                    "the tuning model must be single-axis (SISO), this one is {}x{}",
                    s.outputs(),
                    s.inputs()
                )))
            }
            other => other.to_tf()?,
        };
        AxisPlant::new(&g)
    }

    /// `G(s)` without its delay.
    pub fn rate(&self) -> &TransferFunction {
        &self.rate
    }
    /// `θ/M = G(s)/s` without the delay (cancelled when `G(0) = 0`).
    pub fn angle(&self) -> &TransferFunction {
        &self.angle
    }
    /// The input delay in seconds.
    pub fn delay(&self) -> f64 {
        self.delay
    }
    /// True when a zero of `G` at `s = 0` cancelled the angle integrator.
    pub fn cancelled_zero(&self) -> bool {
        self.cancelled
    }
    /// True when `G` is strictly proper (needed for a pure derivative, `N = ∞`).
    pub fn rate_is_strictly_proper(&self) -> bool {
        self.rate.is_strictly_proper()
    }

    /// The same plant with its gain scaled by `k` and its delay replaced by `delay`.
    pub fn perturbed(&self, k: f64, delay: f64) -> Result<AxisPlant> {
        let g = TransferFunction::new(self.rate.num().iter().map(|x| x * k).collect(), self.rate.den().to_vec())?
            .with_delay(delay)?;
        AxisPlant::new(&g)
    }

    /// A balanced realisation of `u → θ` with the delay replaced by its Padé approximant of the
    /// given order (in series at the input); the delay-free angle channel when `order` is `None`.
    pub fn angle_ss(&self, pade: Option<usize>) -> Result<StateSpace> {
        let base = self.angle.to_ss().without_delay().balanced();
        match pade {
            Some(q) if self.delay > 0.0 => Ok(series(&pade_ss(self.delay, q)?, &base)?.balanced()),
            _ => Ok(base),
        }
    }

    /// An evaluator of the angle channel `g_θ(s)` with the chosen delay model.
    pub fn angle_response(&self, model: DelayModel) -> Result<AngleResponse> {
        let mut zeros = self.angle.zeros()?;
        let mut poles = self.angle.poles()?;
        let mut gain = lead(self.angle.num()) / self.angle.den()[0];
        let mut delay = 0.0;
        match model {
            DelayModel::Pade(q) if self.delay > 0.0 => {
                let p = crate::lti::pade_tf(self.delay, q)?;
                zeros.extend(p.zeros()?);
                poles.extend(p.poles()?);
                gain *= p.num()[0] / p.den()[0];
            }
            DelayModel::Pade(_) => {}
            DelayModel::Exact => delay = self.delay,
        }
        Ok(AngleResponse { gain, zeros, poles, delay })
    }
}

fn lead(p: &[f64]) -> f64 {
    p.iter().copied().find(|&c| c != 0.0).unwrap_or(0.0)
}

/// Evaluates `g_θ(s) = θ/M` (with the delay model it was built for) in factored form,
/// `k Π(s − zᵢ)/Π(s − pᵢ)`: `O(n)` per point and accurate to a few units of roundoff at any
/// `s`, also next to a lightly damped pole. (The certified norms use the state-space
/// realisation of the same function.)
#[derive(Clone, Debug)]
pub struct AngleResponse {
    gain: f64,
    zeros: Vec<C64>,
    poles: Vec<C64>,
    delay: f64,
}

impl AngleResponse {
    /// `g_θ(s)`.
    pub fn eval(&mut self, s: C64) -> C64 {
        let mut num = C64::new(self.gain, 0.0);
        for z in &self.zeros {
            num *= s - z;
        }
        let mut den = C64::new(1.0, 0.0);
        for p in &self.poles {
            den *= s - p;
        }
        let g = num / den;
        if self.delay > 0.0 {
            g * (-s * self.delay).exp()
        } else {
            g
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
        assert_eq!(p.angle().order(), 4);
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
        assert_eq!(p.angle().order(), 4);
        assert!(p.rate_is_strictly_proper());
    }
}
