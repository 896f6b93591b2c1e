//! The P/PID-like cascade (paper §V), gains `[kp, ki, kd, kr]`.

use super::ControllerRow;
use crate::linalg::C64;
use crate::lti::StateSpace;
use nalgebra::DMatrix;

/// `K(s) = [−K̃_R PI(s), −PI(s) − D(s), 0]` with `D(s) = K_D N s/(s + N)`, or
/// `[−K̃_R PI(s), −PI(s), −K_D]` for `N = ∞` (eqs 19, 35–36).
pub fn row(s: C64, g: &[f64; 4], n: Option<f64>) -> ControllerRow {
    let [kp, ki, kd, kr] = *g;
    let zero = C64::new(0.0, 0.0);
    let one = C64::new(1.0, 0.0);
    let inv_s = one / s;
    let pi = kp + ki * inv_s;
    match n {
        None => ControllerRow {
            k: [-kr * pi, -pi, C64::new(-kd, 0.0)],
            dk: [[C64::new(-kr, 0.0), -one, zero], [-kr * inv_s, -inv_s, zero], [zero, zero, -one], [-pi, zero, zero]],
        },
        Some(n) => {
            let dfilt = n * s / (s + n);
            ControllerRow {
                k: [-kr * pi, -pi - kd * dfilt, zero],
                dk: [
                    [C64::new(-kr, 0.0), -one, zero],
                    [-kr * inv_s, -inv_s, zero],
                    [zero, -dfilt, zero],
                    [-pi, zero, zero],
                ],
            }
        }
    }
}

/// Realisation with the integrator state `e_I` (eq 30: `ė_I = K̃_R θ_e + ω − ω_d`) and, for a
/// finite `N`, the derivative filter state. With `K_I = 0` (`--fix ki=0`) the integrator is
/// left out: it would be an unobservable pole at `s = 0`, which the H∞ norm of the closed loop
/// would count as a pole on the imaginary axis.
pub fn state_space(g: &[f64; 4], n: Option<f64>) -> StateSpace {
    let [kp, ki, kd, kr] = *g;
    if ki == 0.0 {
        return match n {
            None => StateSpace::from_parts(
                DMatrix::zeros(0, 0),
                DMatrix::zeros(0, 3),
                DMatrix::zeros(1, 0),
                DMatrix::from_row_slice(1, 3, &[-kp * kr, -kp, -kd]),
            ),
            Some(n) => StateSpace::from_parts(
                DMatrix::from_element(1, 1, -n),
                DMatrix::from_row_slice(1, 3, &[0.0, 1.0, 0.0]),
                DMatrix::from_element(1, 1, kd * n * n),
                DMatrix::from_row_slice(1, 3, &[-kp * kr, -kp - kd * n, 0.0]),
            ),
        };
    }
    match n {
        None => StateSpace::from_parts(
            DMatrix::from_element(1, 1, 0.0),
            DMatrix::from_row_slice(1, 3, &[kr, 1.0, 0.0]),
            DMatrix::from_element(1, 1, -ki),
            DMatrix::from_row_slice(1, 3, &[-kp * kr, -kp, -kd]),
        ),
        Some(n) => StateSpace::from_parts(
            DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, -n]),
            DMatrix::from_row_slice(2, 3, &[kr, 1.0, 0.0, 0.0, 1.0, 0.0]),
            DMatrix::from_row_slice(1, 2, &[-ki, kd * n * n]),
            DMatrix::from_row_slice(1, 3, &[-kp * kr, -kp - kd * n, 0.0]),
        ),
    }
}
