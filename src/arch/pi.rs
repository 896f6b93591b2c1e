//! The geometric PI-like law (paper §VI), gains `[kr, kw, ki, kwi]`.

use super::ControllerRow;
use crate::linalg::C64;
use crate::lti::StateSpace;
use nalgebra::DMatrix;

/// `K(s) = [−C_θ(s), −C_ω(s), 0]`, `C_θ = K̃_R(1 + K_I/s)`, `C_ω = K_ω + K_I K_ωI/s` (eqs 46, 48).
pub fn row(s: C64, g: &[f64; 4]) -> ControllerRow {
    let [kr, kw, ki, kwi] = *g;
    let zero = C64::new(0.0, 0.0);
    let one = C64::new(1.0, 0.0);
    let inv_s = one / s;
    ControllerRow {
        k: [-kr * (one + ki * inv_s), -(kw + ki * kwi * inv_s), zero],
        dk: [
            [-(one + ki * inv_s), zero, zero],
            [zero, -one, zero],
            [-kr * inv_s, -kwi * inv_s, zero],
            [zero, -ki * inv_s, zero],
        ],
    }
}

/// Realisation with the integrator `e_I` of eq 45: `ė_I = K̃_R θ_e + K_ωI e_ω`,
/// `u = −K̃_R θ_e − K_ω e_ω − K_I e_I` (eq 44). With `K_I = 0` the integrator is left out (it
/// would be an unobservable pole at `s = 0`).
pub fn state_space(g: &[f64; 4]) -> StateSpace {
    let [kr, kw, ki, kwi] = *g;
    if ki == 0.0 {
        return StateSpace::from_parts(
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, 3),
            DMatrix::zeros(1, 0),
            DMatrix::from_row_slice(1, 3, &[-kr, -kw, 0.0]),
        );
    }
    StateSpace::from_parts(
        DMatrix::from_element(1, 1, 0.0),
        DMatrix::from_row_slice(1, 3, &[kr, kwi, 0.0]),
        DMatrix::from_element(1, 1, -ki),
        DMatrix::from_row_slice(1, 3, &[-kr, -kw, 0.0]),
    )
}
