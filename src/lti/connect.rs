//! Interconnections: series, parallel, feedback, block-diagonal append.
//!
//! Delays at the outer boundary are kept. A delay that an interconnection would move inside
//! (between two blocks, or into a loop) cannot be represented by [`StateSpace`] and gives
//! [`Error::InternalDelay`], except for SISO series connections, where delays commute with the
//! rational part and are summed into the input delay.

use super::StateSpace;
use crate::error::{Error, Result};
use nalgebra::DMatrix;

fn block_diag(a1: &DMatrix<f64>, a2: &DMatrix<f64>) -> DMatrix<f64> {
    let (r1, c1, r2, c2) = (a1.nrows(), a1.ncols(), a2.nrows(), a2.ncols());
    let mut m = DMatrix::zeros(r1 + r2, c1 + c2);
    m.view_mut((0, 0), (r1, c1)).copy_from(a1);
    m.view_mut((r1, c1), (r2, c2)).copy_from(a2);
    m
}

fn stack_rows(top: &DMatrix<f64>, bottom: &DMatrix<f64>) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(top.nrows() + bottom.nrows(), top.ncols());
    m.view_mut((0, 0), top.shape()).copy_from(top);
    m.view_mut((top.nrows(), 0), bottom.shape()).copy_from(bottom);
    m
}

fn stack_cols(left: &DMatrix<f64>, right: &DMatrix<f64>) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(left.nrows(), left.ncols() + right.ncols());
    m.view_mut((0, 0), left.shape()).copy_from(left);
    m.view_mut((0, left.ncols()), right.shape()).copy_from(right);
    m
}

/// `sys2 ∘ sys1`: the output of `sys1` drives `sys2` (MATLAB `series(sys1, sys2)` = `sys2*sys1`).
pub fn series(sys1: &StateSpace, sys2: &StateSpace) -> Result<StateSpace> {
    if sys1.outputs() != sys2.inputs() {
        return Err(Error::Dimension(format!(
            "series: first system has {} outputs, second has {} inputs",
            sys1.outputs(),
            sys2.inputs()
        )));
    }
    let siso = sys1.is_siso() && sys2.is_siso();
    let internal = sys1.output_delay().iter().chain(sys2.input_delay()).any(|&t| t != 0.0);
    if internal && !siso {
        return Err(Error::InternalDelay("series connection of MIMO systems with delays between them".into()));
    }
    let (n1, n2) = (sys1.order(), sys2.order());
    let mut a = block_diag(sys1.a(), sys2.a());
    a.view_mut((n1, 0), (n2, n1)).copy_from(&(sys2.b() * sys1.c()));
    let b = stack_rows(sys1.b(), &(sys2.b() * sys1.d()));
    let c = stack_cols(&(sys2.d() * sys1.c()), sys2.c());
    let d = sys2.d() * sys1.d();
    let out = StateSpace::from_parts(a, b, c, d);
    if siso {
        let total = sys1.siso_delay() + sys2.siso_delay();
        out.with_input_delay(vec![total])
    } else {
        out.with_input_delay(sys1.input_delay().to_vec())?.with_output_delay(sys2.output_delay().to_vec())
    }
}

/// `sys1 + sys2` (same inputs, outputs summed). Delays must agree channel by channel.
pub fn parallel(sys1: &StateSpace, sys2: &StateSpace) -> Result<StateSpace> {
    if sys1.inputs() != sys2.inputs() || sys1.outputs() != sys2.outputs() {
        return Err(Error::Dimension(format!(
            "parallel: {}x{} and {}x{} systems",
            sys1.outputs(),
            sys1.inputs(),
            sys2.outputs(),
            sys2.inputs()
        )));
    }
    if sys1.input_delay() != sys2.input_delay() || sys1.output_delay() != sys2.output_delay() {
        return Err(Error::InternalDelay("parallel connection of systems with different delays".into()));
    }
    let a = block_diag(sys1.a(), sys2.a());
    let b = stack_rows(sys1.b(), sys2.b());
    let c = stack_cols(sys1.c(), sys2.c());
    let d = sys1.d() + sys2.d();
    StateSpace::from_parts(a, b, c, d)
        .with_input_delay(sys1.input_delay().to_vec())?
        .with_output_delay(sys1.output_delay().to_vec())
}

/// Feedback loop `y = sys1 (u + sign · sys2 y)`; `sign = -1.0` is negative feedback
/// (MATLAB `feedback(sys1, sys2)`), `+1.0` positive. Fails when `I − sign·D2·D1` is singular
/// (an ill-posed algebraic loop) or when either system has a delay.
pub fn feedback(sys1: &StateSpace, sys2: &StateSpace, sign: f64) -> Result<StateSpace> {
    let (m1, p1) = (sys1.inputs(), sys1.outputs());
    if sys2.inputs() != p1 || sys2.outputs() != m1 {
        return Err(Error::Dimension(format!(
            "feedback: forward path is {}x{}, feedback path must be {}x{} but is {}x{}",
            p1,
            m1,
            m1,
            p1,
            sys2.outputs(),
            sys2.inputs()
        )));
    }
    if sys1.has_delay() || sys2.has_delay() {
        return Err(Error::InternalDelay("feedback loop around a delay; approximate it with pade first".into()));
    }
    let (n1, n2) = (sys1.order(), sys2.order());
    let (a1, b1, c1, d1) = (sys1.a(), sys1.b(), sys1.c(), sys1.d());
    let (a2, b2, c2, d2) = (sys2.a(), sys2.b(), sys2.c(), sys2.d());
    let lhs = DMatrix::<f64>::identity(m1, m1) - d2 * d1 * sign;
    let e = lhs.try_inverse().ok_or_else(|| Error::InvalidArgument("feedback: algebraic loop is ill-posed".into()))?;
    // e = E (u + s D2 C1 x1 + s C2 x2)
    let e_x1 = &e * d2 * c1 * sign;
    let e_x2 = &e * c2 * sign;
    let e_u = e.clone();
    // y = C1 x1 + D1 e
    let y_x1 = c1 + d1 * &e_x1;
    let y_x2 = d1 * &e_x2;
    let y_u = d1 * &e_u;
    let n = n1 + n2;
    let mut a = DMatrix::zeros(n, n);
    a.view_mut((0, 0), (n1, n1)).copy_from(&(a1 + b1 * &e_x1));
    a.view_mut((0, n1), (n1, n2)).copy_from(&(b1 * &e_x2));
    a.view_mut((n1, 0), (n2, n1)).copy_from(&(b2 * &y_x1));
    a.view_mut((n1, n1), (n2, n2)).copy_from(&(a2 + b2 * &y_x2));
    let b = stack_rows(&(b1 * &e_u), &(b2 * &y_u));
    let c = stack_cols(&y_x1, &y_x2);
    Ok(StateSpace::from_parts(a, b, c, y_u))
}

/// Block-diagonal append: inputs and outputs of `sys2` follow those of `sys1`.
pub fn append(sys1: &StateSpace, sys2: &StateSpace) -> StateSpace {
    let s = StateSpace::from_parts(
        block_diag(sys1.a(), sys2.a()),
        block_diag(sys1.b(), sys2.b()),
        block_diag(sys1.c(), sys2.c()),
        block_diag(sys1.d(), sys2.d()),
    );
    let idl: Vec<f64> = sys1.input_delay().iter().chain(sys2.input_delay()).copied().collect();
    let odl: Vec<f64> = sys1.output_delay().iter().chain(sys2.output_delay()).copied().collect();
    s.with_input_delay(idl).expect("valid").with_output_delay(odl).expect("valid")
}

/// `k · sys` (output scaling).
pub fn scale(sys: &StateSpace, k: f64) -> StateSpace {
    let mut s = StateSpace::from_parts(sys.a().clone(), sys.b().clone(), sys.c() * k, sys.d() * k);
    s = s.with_input_delay(sys.input_delay().to_vec()).expect("valid");
    s.with_output_delay(sys.output_delay().to_vec()).expect("valid")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::C64;
    use crate::lti::TransferFunction;

    fn tf(n: &[f64], d: &[f64]) -> StateSpace {
        TransferFunction::new(n.to_vec(), d.to_vec()).unwrap().to_ss()
    }

    #[test]
    fn series_parallel_feedback_match_algebra() {
        let g1 = tf(&[1.0, 2.0], &[1.0, 3.0, 5.0]);
        let g2 = tf(&[4.0], &[1.0, 1.0]);
        let s = C64::new(0.2, 1.3);
        let e1 = g1.eval_rational(s)[(0, 0)];
        let e2 = g2.eval_rational(s)[(0, 0)];
        let ser = series(&g1, &g2).unwrap().eval_rational(s)[(0, 0)];
        assert!((ser - e1 * e2).norm() < 1e-13);
        let par = parallel(&g1, &g2).unwrap().eval_rational(s)[(0, 0)];
        assert!((par - (e1 + e2)).norm() < 1e-13);
        let fb = feedback(&g1, &g2, -1.0).unwrap().eval_rational(s)[(0, 0)];
        assert!((fb - e1 / (1.0 + e1 * e2)).norm() < 1e-13);
        let pfb = feedback(&g1, &g2, 1.0).unwrap().eval_rational(s)[(0, 0)];
        assert!((pfb - e1 / (1.0 - e1 * e2)).norm() < 1e-13);
    }

    #[test]
    fn feedback_with_feedthrough() {
        let g1 = tf(&[2.0, 1.0], &[1.0, 3.0]);
        let g2 = tf(&[0.5, 0.0], &[1.0, 4.0]);
        let s = C64::new(0.0, 2.0);
        let (e1, e2) = (g1.eval_rational(s)[(0, 0)], g2.eval_rational(s)[(0, 0)]);
        let fb = feedback(&g1, &g2, -1.0).unwrap().eval_rational(s)[(0, 0)];
        assert!((fb - e1 / (1.0 + e1 * e2)).norm() < 1e-13);
    }

    #[test]
    fn delays() {
        let g1 = tf(&[1.0], &[1.0, 1.0]).with_input_delay(vec![0.1]).unwrap();
        let g2 = tf(&[1.0], &[1.0, 2.0]).with_input_delay(vec![0.2]).unwrap();
        let s = series(&g1, &g2).unwrap();
        assert!((s.input_delay()[0] - 0.3).abs() < 1e-15);
        assert!(matches!(feedback(&g1, &g2, -1.0), Err(Error::InternalDelay(_))));
        assert!(matches!(parallel(&g1, &g2), Err(Error::InternalDelay(_))));
    }
}
