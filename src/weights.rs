//! First-order frequency weights `W(s) = k (s + z)/(s + p)` (paper eqs 52–53).

use crate::error::{Error, Result};
use crate::linalg::C64;
use crate::lti::StateSpace;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// `W(s) = k (s + z) / (s + p)`, with `k > 0`, `p > 0`, `z > 0` (stable, minimum phase).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Weight {
    /// Gain `k` (the high-frequency gain `|W(j∞)|`).
    pub k: f64,
    /// Pole `p` (rad/s).
    pub p: f64,
    /// Zero `z` (rad/s).
    pub z: f64,
}

/// `10^(db/20)`.
pub fn db_to_mag(db: f64) -> f64 {
    10f64.powf(db / 20.0)
}

/// `20 log10(mag)`.
pub fn mag_to_db(mag: f64) -> f64 {
    20.0 * mag.log10()
}

impl Weight {
    /// Builds a weight, checking `k, p, z > 0` and finite.
    pub fn new(k: f64, p: f64, z: f64) -> Result<Self> {
        for (name, v) in [("k", k), ("p", p), ("z", z)] {
            if !v.is_finite() || v <= 0.0 {
                return Err(Error::InvalidArgument(format!("weight {name} = {v} must be finite and > 0")));
            }
        }
        Ok(Weight { k, p, z })
    }

    /// The sensitivity weight of eq 52 from the bounds on `|W_S⁻¹|` (paper §VII.C):
    /// `|W_S⁻¹(0)| = K_LF`, `|W_S⁻¹(j∞)| = K_HF` and `|W_S⁻¹(j ω_DRB)| = −3 dB`.
    ///
    /// With `k = 1/K_HF`, `z/p = 1/(k K_LF)` and `|W(jω_b)|² = k²(ω_b² + z²)/(ω_b² + p²) = c`,
    /// `c = 10^{0.3}`: `p = ω_b √((c − k²)/(k² r² − c))`, `r = z/p`. Requires
    /// `K_LF < −3 dB < K_HF` and `K_HF > 0 dB` (|S| → 1 at high frequency, so `J_S ≥ 1/K_HF`).
    ///
    /// −3 dB is taken literally (`10^{−3/20}`): that reproduces Table 2 to its printed digits
    /// (0.398, 0.122, 30.64 and 0.708, 0.02445, 3.454); `1/√2` would give `z_S = 30.68`.
    pub fn sensitivity(drb: f64, hf_db: f64, lf_db: f64) -> Result<Self> {
        if !drb.is_finite() || drb <= 0.0 {
            return Err(Error::InvalidArgument(format!("drb = {drb} rad/s must be > 0")));
        }
        if !hf_db.is_finite() || hf_db <= 0.0 {
            return Err(Error::InvalidArgument(format!(
                "hf_db = {hf_db} dB must be > 0 (|S| tends to 1 at high frequency, so a bound at or below 0 dB cannot be met)"
            )));
        }
        if !lf_db.is_finite() || lf_db >= -3.0 {
            return Err(Error::InvalidArgument(format!(
                "lf_db = {lf_db} dB must be below -3 dB (the bound passes through -3 dB at drb)"
            )));
        }
        let k = 1.0 / db_to_mag(hf_db);
        let r = 1.0 / (k * db_to_mag(lf_db));
        let c = 1.0 / db_to_mag(-3.0).powi(2);
        let p = drb * ((c - k * k) / (k * k * r * r - c)).sqrt();
        Weight::new(k, p, r * p)
    }

    /// `W(s)` at a complex point.
    pub fn eval(&self, s: C64) -> C64 {
        self.k * (s + self.z) / (s + self.p)
    }

    /// `|W(jω)|`.
    pub fn mag(&self, omega: f64) -> f64 {
        self.eval(C64::new(0.0, omega)).norm()
    }

    /// State-space realisation `(−p, 1, k(z − p), k)`.
    pub fn to_ss(&self) -> StateSpace {
        StateSpace::new(
            DMatrix::from_element(1, 1, -self.p),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, self.k * (self.z - self.p)),
            DMatrix::from_element(1, 1, self.k),
        )
        .expect("finite weight")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_2_to_printed_digits() {
        let h = Weight::sensitivity(9.0, 8.0, -40.0).unwrap();
        assert_eq!(format!("{:.3} {:.3} {:.2}", h.k, h.p, h.z), "0.398 0.122 30.64");
        let l = Weight::sensitivity(2.0, 3.0, -40.0).unwrap();
        assert_eq!(format!("{:.3} {:.5} {:.3}", l.k, l.p, l.z), "0.708 0.02445 3.454");
        // The defining conditions.
        for w in [h, l] {
            assert!((mag_to_db(1.0 / w.mag(0.0)) + 40.0).abs() < 1e-9);
        }
        assert!((mag_to_db(1.0 / h.mag(9.0)) + 3.0).abs() < 1e-9);
        assert!((mag_to_db(1.0 / h.mag(1e9)) - 8.0).abs() < 1e-6);
    }

    #[test]
    fn rejects_impossible_bounds() {
        assert!(Weight::sensitivity(9.0, 0.0, -40.0).is_err());
        assert!(Weight::sensitivity(9.0, 8.0, -2.0).is_err());
        assert!(Weight::sensitivity(-1.0, 8.0, -40.0).is_err());
        assert!(Weight::new(-0.2, 23.26, 1e-4).is_err());
    }
}
