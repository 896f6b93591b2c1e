//! Frequency-response data (FRD): a SISO response measured at a set of frequencies, as an
//! identification experiment produces it before any parametric model is fitted.
//!
//! Between the points the response is interpolated linearly in `ln ω` on `ln |G|` and on the
//! unwrapped phase (the Bode-plot straight line); outside the measured range it is held at the
//! end values. Every result computed from FRD holds on the measured grid only.

use crate::error::{Error, Result};
use crate::linalg::C64;

/// A measured SISO frequency response.
#[derive(Clone, Debug, PartialEq)]
pub struct Frd {
    omega: Vec<f64>,
    resp: Vec<C64>,
    log_mag: Vec<f64>,
    /// Phase unwrapped along the grid (rad).
    phase: Vec<f64>,
}

impl Frd {
    /// Builds FRD from strictly increasing, positive, finite frequencies (rad/s) and finite,
    /// non-zero responses.
    pub fn new(omega: Vec<f64>, resp: Vec<C64>) -> Result<Frd> {
        if omega.len() != resp.len() {
            return Err(Error::Dimension(format!("{} frequencies, {} responses", omega.len(), resp.len())));
        }
        if omega.len() < 2 {
            return Err(Error::InvalidArgument(format!("FRD needs at least 2 points, got {}", omega.len())));
        }
        for (k, (&w, g)) in omega.iter().zip(&resp).enumerate() {
            if !(w.is_finite() && w > 0.0) {
                return Err(Error::InvalidArgument(format!("point {k}: frequency {w} must be positive and finite")));
            }
            if !(g.re.is_finite() && g.im.is_finite()) || g.norm() == 0.0 {
                return Err(Error::NonFinite(format!("point {k}: response {g} must be finite and non-zero")));
            }
            if k > 0 && w <= omega[k - 1] {
                return Err(Error::InvalidArgument(format!(
                    "point {k}: frequencies must increase strictly ({w} after {})",
                    omega[k - 1]
                )));
            }
        }
        let log_mag: Vec<f64> = resp.iter().map(|g| g.norm().ln()).collect();
        let phase = unwrapped_phase(&resp);
        Ok(Frd { omega, resp, log_mag, phase })
    }

    /// The measured frequencies (rad/s).
    pub fn omega(&self) -> &[f64] {
        &self.omega
    }

    /// The measured responses.
    pub fn response(&self) -> &[C64] {
        &self.resp
    }

    /// The data scaled by a real gain `k > 0`.
    pub fn scaled(&self, k: f64) -> Result<Frd> {
        if !(k.is_finite() && k > 0.0) {
            return Err(Error::InvalidArgument(format!("FRD gain scale {k} must be positive")));
        }
        Frd::new(self.omega.clone(), self.resp.iter().map(|g| g * k).collect())
    }

    /// The data times `e^{−jωτ}`: a further pure delay `tau` (s, ≥ 0).
    pub fn delayed(&self, tau: f64) -> Result<Frd> {
        if !(tau.is_finite() && tau >= 0.0) {
            return Err(Error::InvalidArgument(format!("FRD delay {tau} s must be finite and >= 0")));
        }
        let resp = self.omega.iter().zip(&self.resp).map(|(&w, &g)| g * C64::from_polar(1.0, -w * tau)).collect();
        Frd::new(self.omega.clone(), resp)
    }

    /// The response at `omega` (rad/s): the data at a measured point, interpolated between
    /// points, held at the end values outside the range.
    pub fn eval(&self, omega: f64) -> C64 {
        let n = self.omega.len();
        if omega.is_nan() {
            return C64::new(f64::NAN, f64::NAN);
        }
        if omega <= self.omega[0] {
            return self.resp[0];
        }
        if omega >= self.omega[n - 1] {
            return self.resp[n - 1];
        }
        let k = match self.omega.binary_search_by(|w| w.total_cmp(&omega)) {
            Ok(k) => return self.resp[k],
            Err(k) => k, // omega[k-1] < omega < omega[k]
        };
        let (a, b) = (self.omega[k - 1].ln(), self.omega[k].ln());
        let t = (omega.ln() - a) / (b - a);
        let lm = self.log_mag[k - 1] + t * (self.log_mag[k] - self.log_mag[k - 1]);
        let ph = self.phase[k - 1] + t * (self.phase[k] - self.phase[k - 1]);
        C64::from_polar(lm.exp(), ph)
    }
}

/// The representative of the angle `p` (mod 2π) nearest to `reference`.
pub fn unwrap_near(p: f64, reference: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    p + two_pi * ((reference - p) / two_pi).round()
}

/// The phases (rad) of `vals`, unwrapped along the sequence: each within π of the previous.
pub fn unwrapped_phase<'a>(vals: impl IntoIterator<Item = &'a C64>) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for z in vals {
        let p = z.arg();
        out.push(out.last().map_or(p, |&prev| unwrap_near(p, prev)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_at_points_and_straight_lines_between() {
        // G = 1/(jω): |G| falls 20 dB/decade, the phase is -90°; log-log interpolation is exact.
        let w = vec![0.1, 1.0, 10.0];
        let g: Vec<C64> = w.iter().map(|&w| C64::new(1.0, 0.0) / C64::new(0.0, w)).collect();
        let f = Frd::new(w, g.clone()).unwrap();
        assert_eq!(f.eval(1.0), g[1]);
        let mid = f.eval(3.0);
        let want = C64::new(1.0, 0.0) / C64::new(0.0, 3.0);
        assert!((mid - want).norm() < 1e-12 * want.norm(), "{mid} vs {want}");
        assert_eq!(f.eval(100.0), g[2]);
        assert_eq!(f.eval(0.01), g[0]);
    }

    #[test]
    fn phase_is_unwrapped_through_minus_180() {
        // A delay: the phase passes -180° between points; interpolation follows the delay.
        let tau = 0.01;
        let w: Vec<f64> = (1..=50).map(|k| 10.0 * k as f64).collect();
        let g: Vec<C64> = w.iter().map(|&w| C64::from_polar(1.0, -w * tau)).collect();
        let f = Frd::new(w, g).unwrap();
        let x = f.eval(315.0);
        let want = C64::from_polar(1.0, -315.0 * tau);
        assert!((x - want).norm() < 1e-3, "{x} vs {want}");
    }

    #[test]
    fn rejects_bad_data() {
        let one = C64::new(1.0, 0.0);
        assert!(Frd::new(vec![1.0], vec![one]).is_err());
        assert!(Frd::new(vec![1.0, 1.0], vec![one, one]).is_err());
        assert!(Frd::new(vec![-1.0, 1.0], vec![one, one]).is_err());
        assert!(Frd::new(vec![1.0, 2.0], vec![one, C64::new(f64::NAN, 0.0)]).is_err());
        assert!(Frd::new(vec![1.0, 2.0], vec![one]).is_err());
    }
}
