//! Time responses of continuous-time state-space models by exact (zero-order-hold)
//! discretisation: `x_{k+1} = Φ x_k + Γ u_k`, `[Φ Γ; 0 I] = exp([A B; 0 0] h)`.

use super::StateSpace;
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// A model discretised with sample time `h`.
#[derive(Clone, Debug)]
pub struct Discrete {
    phi: DMatrix<f64>,
    gamma: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
    /// Sample time (s).
    pub h: f64,
}

impl Discrete {
    /// Zero-order-hold discretisation (delays must have been approximated or removed).
    pub fn new(sys: &StateSpace, h: f64) -> Result<Discrete> {
        if !(h > 0.0 && h.is_finite()) {
            return Err(Error::InvalidArgument(format!("sample time {h} must be > 0")));
        }
        if sys.has_delay() {
            return Err(Error::InternalDelay("discretise the delay-free model (use pade first)".into()));
        }
        let (n, m) = (sys.order(), sys.inputs());
        let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
        aug.view_mut((0, 0), (n, n)).copy_from(&(sys.a() * h));
        aug.view_mut((0, n), (n, m)).copy_from(&(sys.b() * h));
        let e = aug.exp();
        Ok(Discrete {
            phi: e.view((0, 0), (n, n)).into_owned(),
            gamma: e.view((0, n), (n, m)).into_owned(),
            c: sys.c().clone(),
            d: sys.d().clone(),
            h,
        })
    }

    /// Simulates from rest with the inputs `u[k]` (one vector per sample); returns the outputs.
    pub fn simulate(&self, u: &[DVector<f64>]) -> Vec<DVector<f64>> {
        let mut x = DVector::<f64>::zeros(self.phi.nrows());
        let mut out = Vec::with_capacity(u.len());
        for uk in u {
            out.push(&self.c * &x + &self.d * uk);
            x = &self.phi * &x + &self.gamma * uk;
        }
        out
    }
}

/// Unit-step response of the single-input model `sys` at `t = 0, h, …, t_end`: returns the
/// times and, per time, the outputs.
pub fn step(sys: &StateSpace, t_end: f64, h: f64) -> Result<(Vec<f64>, Vec<DVector<f64>>)> {
    let d = Discrete::new(sys, h)?;
    let steps = (t_end / h).round() as usize + 1;
    let u = vec![DVector::from_element(sys.inputs(), 1.0); steps];
    let t = (0..steps).map(|k| k as f64 * h).collect();
    Ok((t, d.simulate(&u)))
}

/// The second-order reference filter of eq 49: `F_θ(s) = ω_n²/(s² + 2ξω_n s + ω_n²)`, with
/// outputs `[θ_d^f, ω_d^f = s F_θ θ_d]`.
pub fn reference_filter(omega_n: f64, xi: f64) -> Result<StateSpace> {
    if !(omega_n > 0.0 && omega_n.is_finite() && xi > 0.0 && xi.is_finite()) {
        return Err(Error::InvalidArgument(format!("reference filter needs ω_n > 0 and ξ > 0 (got {omega_n}, {xi})")));
    }
    // States [θ_f, ω_f]: θ̇_f = ω_f, ω̇_f = −ω_n²(θ_f − θ_d) − 2ξω_n ω_f.
    StateSpace::new(
        DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -omega_n * omega_n, -2.0 * xi * omega_n]),
        DMatrix::from_row_slice(2, 1, &[0.0, omega_n * omega_n]),
        DMatrix::identity(2, 2),
        DMatrix::zeros(2, 1),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_step_is_exact() {
        let sys = StateSpace::siso(&[-2.0], &[2.0], &[1.0], 0.0).unwrap();
        let (t, y) = step(&sys, 2.0, 0.01).unwrap();
        for (tk, yk) in t.iter().zip(&y) {
            assert!((yk[0] - (1.0 - (-2.0 * tk).exp())).abs() < 1e-12);
        }
    }

    #[test]
    fn filter_step_settles_to_one() {
        let f = reference_filter(10.0, 0.9).unwrap();
        let (_, y) = step(&f, 3.0, 0.001).unwrap();
        let last = y.last().unwrap();
        assert!((last[0] - 1.0).abs() < 1e-6 && last[1].abs() < 1e-5);
    }
}
