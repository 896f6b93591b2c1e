//! Diagonal similarity scaling ("balancing") of a square matrix.
//!
//! Hand-written because neither nalgebra nor faer exposes balancing, and without it the
//! eigenvalues of the badly scaled closed loops (gains of 1e-3 next to 1e2) lose digits the H∞
//! stability test needs.

use nalgebra::DMatrix;

/// Returns the diagonal `d` (powers of two) such that `D⁻¹ A D` has rows and columns of
/// comparable 1-norms, as LAPACK `dgebal` (job = 'S') does. Eigenvalues are unchanged; the
/// scaling is exact in floating point because the factors are powers of two.
///
/// The balanced matrix is `a[(i, j)] * d[j] / d[i]`.
pub fn balance_scaling(a: &DMatrix<f64>) -> Vec<f64> {
    let n = a.nrows();
    assert_eq!(n, a.ncols(), "balance_scaling needs a square matrix");
    let mut d = vec![1.0f64; n];
    let mut m = a.clone();
    const RADIX: f64 = 2.0;
    let sqrdx = RADIX * RADIX;
    for _sweep in 0..100 {
        let mut done = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += m[(j, i)].abs();
                    r += m[(i, j)].abs();
                }
            }
            // Zero or non-finite sums (overflowed entries): nothing to balance on this row; the
            // scaling loops below would never end on an infinite sum.
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            let mut cc = c;
            // Bounded: the exponent range of f64 is 2100 binary orders wide.
            let mut guard = 0;
            while cc < g && guard < 1100 {
                guard += 1;
                f *= RADIX;
                cc *= sqrdx;
            }
            g = r * RADIX;
            while cc > g && guard < 2200 {
                guard += 1;
                f /= RADIX;
                cc /= sqrdx;
            }
            if (cc + r) / f < 0.95 * s {
                done = false;
                d[i] *= f;
                for j in 0..n {
                    m[(i, j)] /= f;
                }
                for j in 0..n {
                    m[(j, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
    d
}

#[cfg(test)]
mod guard_tests {
    use super::*;

    #[test]
    fn regression_subnormal_and_overflowing_entries_terminate() {
        // den = [1e-310, 1, 1] in companion form: entries 1e310 overflow to ∞ (hung forever).
        let a = DMatrix::from_row_slice(2, 2, &[-f64::INFINITY, -f64::INFINITY, 1.0, 0.0]);
        let _ = balance_scaling(&a);
        let a = DMatrix::from_row_slice(2, 2, &[-1e-310, 1e308, 5e-324, 0.0]);
        let d = balance_scaling(&a);
        assert!(d.iter().all(|x| x.is_finite() && *x > 0.0));
    }
}

/// Applies the scaling returned by [`balance_scaling`]: returns `D⁻¹ A D`.
pub fn apply_scaling(a: &DMatrix<f64>, d: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)] * d[j] / d[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balancing_equalises_badly_scaled_matrix() {
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 1e6, 0.0, 1e-6, 1.0, 1e6, 0.0, 1e-6, 1.0]);
        let d = balance_scaling(&a);
        let b = apply_scaling(&a, &d);
        let max = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(max < 10.0, "balanced max entry {max}");
        for x in &d {
            assert_eq!(x.log2().fract(), 0.0, "scaling must be a power of two");
        }
    }
}
