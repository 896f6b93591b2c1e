//! Padé approximation of a delay `e^{−sτ}`.

use super::{StateSpace, TransferFunction};
use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// Highest supported order.
pub const MAX_ORDER: usize = 10;

/// Coefficients of the order-`q` Padé approximant of `e^{−x}` in ascending powers of `x`:
/// `e^{−x} ≈ Σ (−1)^k c_k x^k / Σ c_k x^k`, `c_k = (2q−k)! q! / ((2q)! k! (q−k)!)`.
fn coefficients(q: usize) -> Vec<f64> {
    let mut c = vec![1.0; q + 1];
    for k in 1..=q {
        // c_k / c_{k-1} = (q − k + 1) / (k (2q − k + 1))
        c[k] = c[k - 1] * (q - k + 1) as f64 / (k as f64 * (2 * q - k + 1) as f64);
    }
    c
}

fn check(tau: f64, order: usize) -> Result<()> {
    if !(1..=MAX_ORDER).contains(&order) {
        return Err(Error::InvalidArgument(format!("Padé order {order} is outside 1..={MAX_ORDER}")));
    }
    if !tau.is_finite() || tau < 0.0 {
        return Err(Error::InvalidArgument(format!("delay {tau} must be finite and >= 0")));
    }
    Ok(())
}

/// The order-`order` Padé approximant of `e^{−sτ}` as a transfer function (MATLAB `pade`).
pub fn pade_tf(tau: f64, order: usize) -> Result<TransferFunction> {
    check(tau, order)?;
    let c = coefficients(order);
    // Descending powers of s: coefficient of s^k is c_k τ^k.
    let den: Vec<f64> = (0..=order).rev().map(|k| c[k] * tau.powi(k as i32)).collect();
    let num: Vec<f64> =
        (0..=order).rev().map(|k| if k % 2 == 0 { 1.0 } else { -1.0 } * c[k] * tau.powi(k as i32)).collect();
    if tau == 0.0 {
        return TransferFunction::new(vec![1.0], vec![1.0]);
    }
    TransferFunction::new(num, den)
}

/// A well-scaled state-space realisation of the Padé approximant: the canonical form is built
/// in normalised time `x = sτ` (coefficients of order one) and rescaled by `1/τ`, then balanced,
/// so that orders up to 10 stay accurate even for millisecond delays.
pub fn pade_ss(tau: f64, order: usize) -> Result<StateSpace> {
    check(tau, order)?;
    if tau == 0.0 {
        return StateSpace::gain(DMatrix::from_element(1, 1, 1.0));
    }
    let unit = pade_tf(1.0, order)?.to_ss().balanced();
    let a = unit.a() / tau;
    let b = unit.b() / tau;
    StateSpace::new(a, b, unit.c().clone(), unit.d().clone()).map(|s| s.balanced())
}

impl StateSpace {
    /// Replaces every input and output delay by its order-`order` Padé approximant (in series
    /// at that input or output). Returns a delay-free model.
    pub fn pade(&self, order: usize) -> Result<StateSpace> {
        let mut sys = self.without_delay();
        if !self.has_delay() {
            return Ok(sys);
        }
        let diag = |delays: &[f64]| -> Result<StateSpace> {
            let mut acc: Option<StateSpace> = None;
            for &t in delays {
                let blk = pade_ss(t, order)?;
                acc = Some(match acc {
                    None => blk,
                    Some(a) => super::connect::append(&a, &blk),
                });
            }
            Ok(acc.expect("at least one channel"))
        };
        if self.input_delay().iter().any(|&t| t != 0.0) {
            sys = super::connect::series(&diag(self.input_delay())?, &sys)?;
        }
        if self.output_delay().iter().any(|&t| t != 0.0) {
            sys = super::connect::series(&sys, &diag(self.output_delay())?)?;
        }
        Ok(sys)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::C64;

    #[test]
    fn first_order_matches_formula() {
        let g = pade_tf(0.1, 1).unwrap();
        // (1 − sτ/2)/(1 + sτ/2)
        assert!((g.num()[0] + 0.05).abs() < 1e-15 && (g.num()[1] - 1.0).abs() < 1e-15);
        assert!((g.den()[0] - 0.05).abs() < 1e-15 && (g.den()[1] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn all_pass_and_accurate() {
        let tau = 0.007;
        for q in 1..=MAX_ORDER {
            let s = pade_ss(tau, q).unwrap();
            for &w in &[1.0, 30.0, 100.0] {
                let g = s.freqresp(w)[(0, 0)];
                assert!((g.norm() - 1.0).abs() < 1e-10, "order {q} not all-pass at {w}: {}", g.norm());
                let exact = C64::from_polar(1.0, -w * tau);
                // Phase error of the order-q approximant grows like (ωτ)^{2q+1}.
                let x: f64 = w * tau;
                let bound = 2.0 * x.powi(2 * q as i32 + 1) / (2.0f64).powi(2 * q as i32) + 1e-11;
                assert!((g - exact).norm() <= bound, "order {q} at {w}: {} > {bound}", (g - exact).norm());
            }
        }
        assert!(pade_ss(tau, 0).is_err());
        assert!(pade_ss(tau, 11).is_err());
    }
}
