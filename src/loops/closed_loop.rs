//! The closed single-axis loop in state space (for H∞ norms, stability and time responses).
//!
//! The generalized plant has exogenous inputs `w = [d, θ_d, ω_d]` (output disturbance on the
//! angle, reference angle, reference rate), the control input `u = M`, the measured errors
//! `y = [θ + d − θ_d, q − ω_d, q̇]` and the outputs `z = [θ + d, u, θ]`. Closing `u = K(s) y`
//! (a linear fractional transformation) gives the closed loop with inputs `w` and outputs `z`:
//! `S` is `d → θ + d`, `R` is `d → u` and `T` is `θ_d → θ` (plus `s·(ω_d → θ)` when the law
//! receives `ω_d`).

use crate::arch::ControlLaw;
use crate::error::{Error, Result};
use crate::lti::StateSpace;
use nalgebra::DMatrix;

/// Index of the closed loop's inputs.
pub mod input {
    /// Output disturbance on the angle.
    pub const D: usize = 0;
    /// Reference angle.
    pub const THETA_D: usize = 1;
    /// Reference rate.
    pub const OMEGA_D: usize = 2;
}

/// Index of the closed loop's outputs.
pub mod output {
    /// Measured angle `θ + d` (the sensitivity output).
    pub const THETA_MEAS: usize = 0;
    /// Control input `u = M`.
    pub const U: usize = 1;
    /// Angle `θ`.
    pub const THETA: usize = 2;
}

/// Closes the loop around `angle` (a strictly proper, delay-free realisation of `u → θ`, e.g.
/// [`AxisPlant::angle_ss`](super::AxisPlant::angle_ss)).
///
/// Fails when the law needs `q̇` but the plant's rate output has a feedthrough (`G` biproper:
/// a pure derivative would make the loop improper), or when the algebraic loop through the
/// feedthroughs is ill-posed.
pub fn closed_loop(angle: &StateSpace, law: &ControlLaw, gains: &[f64; 4]) -> Result<StateSpace> {
    let (a, b, c) = (angle.a(), angle.b(), angle.c());
    let n = angle.order();
    if angle.d()[(0, 0)] != 0.0 {
        return Err(Error::Improper("the angle channel θ/M must be strictly proper".into()));
    }
    let ca = c * a;
    let cb = (c * b)[(0, 0)];
    let ca2 = &ca * a;
    let cab = (&ca * b)[(0, 0)];
    let uses_qdot = law.uses_rate_derivative() && gains[2] != 0.0;
    if uses_qdot && cb.abs() > 1e-12 * c.norm() * b.norm() {
        return Err(Error::Improper(crate::error::IMPROPER_PURE_DERIVATIVE.into()));
    }
    let ff = if law.rate_feedforward { 1.0 } else { 0.0 };
    // Generalized plant: y = C2 x + D21 w + D22 u, z = C1 x + D11 w + D12 u.
    let mut c2 = DMatrix::zeros(3, n);
    c2.row_mut(0).copy_from(&c.row(0));
    c2.row_mut(1).copy_from(&ca.row(0));
    if uses_qdot {
        c2.row_mut(2).copy_from(&ca2.row(0));
    }
    let d22 = DMatrix::from_column_slice(3, 1, &[0.0, cb, if uses_qdot { cab } else { 0.0 }]);
    let d21 = DMatrix::from_row_slice(3, 3, &[1.0, -1.0, 0.0, 0.0, 0.0, -ff, 0.0, 0.0, 0.0]);
    let mut c1 = DMatrix::zeros(3, n);
    c1.row_mut(0).copy_from(&c.row(0));
    c1.row_mut(2).copy_from(&c.row(0));
    let d11 = DMatrix::from_row_slice(3, 3, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let d12 = DMatrix::from_column_slice(3, 1, &[0.0, 1.0, 0.0]);

    let k = law.state_space(gains);
    let (ak, bk, ck, dk) = (k.a(), k.b(), k.c(), k.d());
    let nk = k.order();
    let delta = 1.0 - (dk * &d22)[(0, 0)];
    if delta.abs() < 1e-12 {
        return Err(Error::InvalidArgument("the loop's algebraic part is ill-posed (1 − D_K D_22 = 0)".into()));
    }
    // u = Ux x + Uk xk + Uw w
    let ux = dk * &c2 / delta;
    let uk = ck / delta;
    let uw = dk * &d21 / delta;
    let ye_x = &c2 + &d22 * &ux;
    let ye_k = &d22 * &uk;
    let ye_w = &d21 + &d22 * &uw;
    let nt = n + nk;
    let mut acl = DMatrix::zeros(nt, nt);
    acl.view_mut((0, 0), (n, n)).copy_from(&(a + b * &ux));
    acl.view_mut((0, n), (n, nk)).copy_from(&(b * &uk));
    acl.view_mut((n, 0), (nk, n)).copy_from(&(bk * &ye_x));
    acl.view_mut((n, n), (nk, nk)).copy_from(&(ak + bk * &ye_k));
    let mut bcl = DMatrix::zeros(nt, 3);
    bcl.view_mut((0, 0), (n, 3)).copy_from(&(b * &uw));
    bcl.view_mut((n, 0), (nk, 3)).copy_from(&(bk * &ye_w));
    let mut ccl = DMatrix::zeros(3, nt);
    ccl.view_mut((0, 0), (3, n)).copy_from(&(&c1 + &d12 * &ux));
    ccl.view_mut((0, n), (3, nk)).copy_from(&(&d12 * &uk));
    let dcl = &d11 + &d12 * &uw;
    StateSpace::new(acl, bcl, ccl, dcl)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arch::Arch;
    use crate::linalg::C64;
    use crate::loops::plant::{AxisPlant, DelayModel};
    use crate::loops::point::loop_point;
    use crate::lti::TransferFunction;

    #[test]
    fn state_space_agrees_with_frequency_formulas() {
        let g = TransferFunction::new(vec![9216.69, 23244.8], vec![1.0, 20.8856, 110.458, 860.449])
            .unwrap()
            .with_delay(0.006943)
            .unwrap();
        let plant = AxisPlant::new(&g).unwrap();
        let angle = plant.angle_ss(Some(3)).unwrap();
        let mut resp = plant.angle_response(DelayModel::Pade(3)).unwrap();
        let cases = [
            (ControlLaw::new(Arch::Cascade), [0.142, 0.287, 0.00263, 12.5]),
            (ControlLaw::new(Arch::Cascade).with_deriv_filter(Some(200.0)).unwrap(), [0.142, 0.287, 0.00263, 12.5]),
            (ControlLaw::new(Arch::Cascade), [0.0646, 0.107, 0.0, 3.10]),
            (ControlLaw::new(Arch::Pi), [0.264, 0.0757, 0.3, 0.0390]),
        ];
        for (law, gains) in cases {
            let cl = closed_loop(&angle, &law, &gains).unwrap();
            for w in [0.3, 3.0, 30.0, 300.0] {
                let s = C64::new(0.0, w);
                let p = loop_point(&law, &gains, s, resp.eval(s));
                let m = cl.freqresp(w);
                let sens = m[(output::THETA_MEAS, input::D)];
                let ctrl = m[(output::U, input::D)];
                let comp = m[(output::THETA, input::THETA_D)] + s * m[(output::THETA, input::OMEGA_D)];
                for (a, b, what) in [(sens, p.sens, "S"), (ctrl, p.ctrl, "R"), (comp, p.comp, "T")] {
                    assert!((a - b).norm() < 1e-8 * (1.0 + b.norm()), "{law:?} {what} at {w}: {a} vs {b}");
                }
            }
        }
    }
}
