//! SISO zero–pole–gain models.

use super::{poly, TransferFunction};
use crate::error::{Error, Result};
use crate::linalg::C64;

/// `k · Π(s − z_i) / Π(s − p_i) · e^{−sτ}`. Complex zeros and poles must come in conjugate
/// pairs so that the coefficients are real.
#[derive(Clone, Debug, PartialEq)]
pub struct Zpk {
    /// Zeros.
    pub zeros: Vec<C64>,
    /// Poles.
    pub poles: Vec<C64>,
    /// Gain `k`.
    pub gain: f64,
    /// Delay in seconds.
    pub delay: f64,
}

fn check_conjugate(name: &str, v: &[C64]) -> Result<()> {
    for z in v {
        if !z.re.is_finite() || !z.im.is_finite() {
            return Err(Error::NonFinite(format!("{name} {z}")));
        }
        if z.im != 0.0 {
            let count = |w: C64| v.iter().filter(|&&x| x == w).count();
            if count(*z) != count(z.conj()) {
                return Err(Error::InvalidArgument(format!("{name} {z} has no conjugate partner")));
            }
        }
    }
    Ok(())
}

impl Zpk {
    /// Converts to a transfer function (monic polynomials times the gain).
    pub fn to_tf(&self) -> Result<TransferFunction> {
        check_conjugate("zero", &self.zeros)?;
        check_conjugate("pole", &self.poles)?;
        if !self.gain.is_finite() {
            return Err(Error::NonFinite(format!("gain {}", self.gain)));
        }
        if self.zeros.len() > self.poles.len() {
            return Err(Error::Improper(format!("{} zeros but only {} poles", self.zeros.len(), self.poles.len())));
        }
        let num = poly::scale(&poly::from_roots(&self.zeros), self.gain);
        let den = poly::from_roots(&self.poles);
        TransferFunction::new(num, den)?.with_delay(self.delay)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zpk_to_tf() {
        let z = Zpk {
            zeros: vec![C64::new(-2.0, 0.0)],
            poles: vec![C64::new(-1.0, 1.0), C64::new(-1.0, -1.0)],
            gain: 3.0,
            delay: 0.0,
        };
        let g = z.to_tf().unwrap();
        assert_eq!(g.num(), &[3.0, 6.0]);
        assert_eq!(g.den(), &[1.0, 2.0, 2.0]);
        let bad = Zpk { poles: vec![C64::new(-1.0, 1.0)], ..z };
        assert!(bad.to_tf().is_err());
    }
}
