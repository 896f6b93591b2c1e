//! One axis of the angular-rate dynamics: the identified `G(s)` from the torque command to the
//! body rate, with its delay simulated exactly as a transport delay.
//!
//! The command is held over each step `[kh, (k+1)h)`. With `τ = d h + δ` (`0 ≤ δ < h`), the
//! delayed input over a step is `u_{k−d−1}` on `[kh, kh + δ)` and `u_{k−d}` on `[kh + δ, (k+1)h)`,
//! so the exact discretisation is `x_{k+1} = Φ x_k + Γ_a u_{k−d−1} + Γ_b u_{k−d}` with
//! `Φ = e^{Ah}`, `Γ_b = ∫₀^{h−δ} e^{As} B ds`, `Γ_a = e^{A(h−δ)} ∫₀^δ e^{As} B ds` (the modified
//! z-transform). No Padé approximant is involved.

use crate::error::{Error, Result};
use crate::lti::TransferFunction;
use nalgebra::DMatrix;
use std::collections::VecDeque;

/// `∫₀^t e^{As} B ds` and `e^{At}` from one augmented exponential.
fn integrals(a: &DMatrix<f64>, b: &DMatrix<f64>, t: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let mut aug = DMatrix::<f64>::zeros(n + 1, n + 1);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * t));
    aug.view_mut((0, n), (n, 1)).copy_from(&(b * t));
    let e = aug.exp();
    (e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, 1)).into_owned())
}

/// A single-axis plant under a held, delayed command.
#[derive(Clone, Debug)]
pub struct AxisDynamics {
    n: usize,
    phi: Vec<f64>,
    gamma_a: Vec<f64>,
    gamma_b: Vec<f64>,
    c: Vec<f64>,
    ca: Vec<f64>,
    cb: f64,
    d_feed: f64,
    x: Vec<f64>,
    scratch: Vec<f64>,
    /// Past commands, newest last; holds `d + 1` entries.
    past: VecDeque<f64>,
    frac: bool,
}

impl AxisDynamics {
    /// From the delay-free rate model `G(s)` and its delay, at step `h`.
    pub fn new(g: &TransferFunction, delay: f64, h: f64) -> Result<AxisDynamics> {
        if !(h > 0.0 && delay >= 0.0 && delay.is_finite()) {
            return Err(Error::InvalidArgument(format!("simulation step {h} s and delay {delay} s")));
        }
        let ss = g.to_ss().without_delay().balanced();
        let n = ss.order();
        let (a, b, c) = (ss.a().clone(), ss.b().clone(), ss.c().clone());
        let d_int = (delay / h + 1e-9).floor() as usize;
        let delta = (delay - d_int as f64 * h).max(0.0);
        let frac = delta > 1e-12 * h;
        let (phi, gb) = integrals(&a, &b, h - if frac { delta } else { 0.0 });
        let (phi_full, _) = integrals(&a, &b, h);
        let (gamma_b, gamma_a) = if frac {
            let (_, gd) = integrals(&a, &b, delta);
            (gb, &phi * gd)
        } else {
            (gb, DMatrix::zeros(n, 1))
        };
        let ca = &c * &a;
        let cb = (&c * &b)[(0, 0)];
        let mut past = VecDeque::with_capacity(d_int + 2);
        for _ in 0..d_int + 1 {
            past.push_back(0.0);
        }
        Ok(AxisDynamics {
            n,
            phi: phi_full.transpose().as_slice().to_vec(),
            gamma_a: gamma_a.as_slice().to_vec(),
            gamma_b: gamma_b.as_slice().to_vec(),
            c: c.as_slice().to_vec(),
            ca: ca.as_slice().to_vec(),
            cb,
            d_feed: ss.d()[(0, 0)],
            x: vec![0.0; n],
            scratch: vec![0.0; n],
            past,
            frac,
        })
    }

    /// The input the plant sees now (the command from `τ` ago).
    pub fn delayed_input(&self) -> f64 {
        // At t = kh the delayed input is u_{k−d−1} when δ > 0, else u_{k−d}.
        if self.frac {
            *self.past.front().expect("buffer")
        } else {
            *self.past.get(1).unwrap_or_else(|| self.past.front().expect("buffer"))
        }
    }

    /// The rate output `ω = C x + D u(t − τ)`.
    pub fn rate(&self) -> f64 {
        let mut y = self.d_feed * self.delayed_input();
        for i in 0..self.n {
            y += self.c[i] * self.x[i];
        }
        y
    }

    /// The rate derivative `ω̇ = C A x + C B u(t − τ)` (for a strictly proper `G`).
    pub fn rate_derivative(&self) -> f64 {
        let mut y = self.cb * self.delayed_input();
        for i in 0..self.n {
            y += self.ca[i] * self.x[i];
        }
        y
    }

    /// Applies the command `u` over the next step and advances the state.
    pub fn step(&mut self, u: f64) {
        self.past.push_back(u);
        // past = [u_{k−d−1}, u_{k−d}, …, u_k] after the push (d + 2 entries).
        let ua = self.past[0];
        let ub = self.past[1];
        let n = self.n;
        for i in 0..n {
            let row = &self.phi[i * n..(i + 1) * n];
            let mut acc = 0.0;
            for (r, xj) in row.iter().zip(&self.x) {
                acc += r * xj;
            }
            self.scratch[i] = acc + self.gamma_a[i] * ua + self.gamma_b[i] * ub;
        }
        std::mem::swap(&mut self.x, &mut self.scratch);
        self.past.pop_front();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_with_a_fractional_delay_is_exact() {
        // G = 1/(s + 1), τ = 2.5 h: the step response is 1 − e^{−(t − τ)} for t ≥ τ.
        let h = 0.01;
        let g = TransferFunction::new(vec![1.0], vec![1.0, 1.0]).unwrap();
        let tau = 0.025;
        let mut p = AxisDynamics::new(&g, tau, h).unwrap();
        for k in 0..300 {
            let t = k as f64 * h;
            let want = if t >= tau { 1.0 - (-(t - tau)).exp() } else { 0.0 };
            assert!((p.rate() - want).abs() < 1e-12, "t = {t}: {} vs {want}", p.rate());
            p.step(1.0);
        }
    }
}
