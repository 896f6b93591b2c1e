//! Transmission zeros of square systems: finite generalized eigenvalues of the Rosenbrock
//! pencil `[A B; C D] − s [I 0; 0 0]` (Emami-Naeini & Van Dooren 1982), computed with faer's QZ.

use super::StateSpace;
use crate::error::{Error, Result};
use crate::linalg::C64;

/// Finite transmission zeros of a square (`m = p`) model, SISO included.
pub fn transmission_zeros(sys: &StateSpace) -> Result<Vec<C64>> {
    let (n, m, p) = (sys.order(), sys.inputs(), sys.outputs());
    if m != p {
        return Err(Error::Dimension(format!(
            "transmission zeros are computed for square systems; this one is {p}x{m} (select a square subsystem)"
        )));
    }
    let bal = sys.balanced();
    let k = n + m;
    let mut norm = 0.0f64;
    let pencil_a = faer::Mat::<f64>::from_fn(k, k, |i, j| {
        let v = match (i < n, j < n) {
            (true, true) => bal.a()[(i, j)],
            (true, false) => bal.b()[(i, j - n)],
            (false, true) => bal.c()[(i - n, j)],
            (false, false) => bal.d()[(i - n, j - n)],
        };
        v
    });
    for i in 0..k {
        for j in 0..k {
            norm = norm.max(pencil_a[(i, j)].abs());
        }
    }
    let pencil_e = faer::Mat::<f64>::from_fn(k, k, |i, j| if i == j && i < n { 1.0 } else { 0.0 });
    let ge = pencil_a
        .generalized_eigen(&pencil_e)
        .map_err(|e| Error::InvalidArgument(format!("QZ iteration failed: {e:?}")))?;
    let alpha = ge.S_a();
    let beta = ge.S_b();
    let limit = 1e8 * norm.max(1.0);
    let mut zeros = Vec::new();
    for i in 0..k {
        let a = alpha[i];
        let b = beta[i];
        let a = C64::new(a.re, a.im);
        let b = C64::new(b.re, b.im);
        if b.norm() == 0.0 {
            continue;
        }
        let z = a / b;
        if z.norm() < limit && z.re.is_finite() && z.im.is_finite() {
            zeros.push(z);
        }
    }
    Ok(zeros)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::TransferFunction;

    #[test]
    fn siso_zeros_match_numerator_roots() {
        let g = TransferFunction::new(vec![1.0, 3.0, 2.0], vec![1.0, 6.0, 11.0, 6.0]).unwrap();
        let z = transmission_zeros(&g.to_ss()).unwrap();
        assert_eq!(z.len(), 2, "{z:?}");
        for w in [C64::new(-1.0, 0.0), C64::new(-2.0, 0.0)] {
            assert!(z.iter().any(|x| (x - w).norm() < 1e-9), "{w} missing in {z:?}");
        }
    }
}
