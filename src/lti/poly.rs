//! Real polynomials with coefficients in descending powers of `s` (MATLAB/python-control order).

use crate::linalg::{eigenvalues, LinalgError, C64};
use nalgebra::DMatrix;

/// Removes leading (highest-power) coefficients that are exactly zero; keeps at least one.
pub fn trim(p: &[f64]) -> Vec<f64> {
    let first = p.iter().position(|&c| c != 0.0).unwrap_or(p.len().saturating_sub(1));
    if p.is_empty() {
        vec![0.0]
    } else {
        p[first..].to_vec()
    }
}

/// Degree of a trimmed polynomial (the zero polynomial has degree 0 here).
pub fn degree(p: &[f64]) -> usize {
    trim(p).len() - 1
}

/// Evaluates `p(s)` by Horner's rule.
pub fn eval(p: &[f64], s: C64) -> C64 {
    let mut acc = C64::new(0.0, 0.0);
    for &c in p {
        acc = acc * s + c;
    }
    acc
}

/// Evaluates `p'(s)`.
pub fn eval_derivative(p: &[f64], s: C64) -> C64 {
    let n = p.len();
    let mut acc = C64::new(0.0, 0.0);
    for (i, &c) in p.iter().enumerate().take(n.saturating_sub(1)) {
        let power = (n - 1 - i) as f64;
        acc = acc * s + c * power;
    }
    acc
}

/// Product of two polynomials.
pub fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        return vec![0.0];
    }
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, &x) in a.iter().enumerate() {
        for (j, &y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// Sum of two polynomials (aligned at the constant term).
pub fn add(a: &[f64], b: &[f64]) -> Vec<f64> {
    let n = a.len().max(b.len());
    let mut out = vec![0.0; n];
    for (i, &x) in a.iter().rev().enumerate() {
        out[n - 1 - i] += x;
    }
    for (i, &y) in b.iter().rev().enumerate() {
        out[n - 1 - i] += y;
    }
    out
}

/// `c · p`.
pub fn scale(p: &[f64], c: f64) -> Vec<f64> {
    p.iter().map(|x| x * c).collect()
}

/// Monic polynomial with the given roots; complex roots must come in conjugate pairs (the
/// imaginary part of the result is discarded).
pub fn from_roots(roots: &[C64]) -> Vec<f64> {
    let mut c = vec![C64::new(1.0, 0.0)];
    for &r in roots {
        let mut next = vec![C64::new(0.0, 0.0); c.len() + 1];
        for (i, &x) in c.iter().enumerate() {
            next[i] += x;
            next[i + 1] -= x * r;
        }
        c = next;
    }
    c.into_iter().map(|z| z.re).collect()
}

/// Roots of `p` as eigenvalues of the balanced companion matrix.
pub fn roots(p: &[f64]) -> Result<Vec<C64>, LinalgError> {
    let p = trim(p);
    // Strip trailing zeros (roots at the origin) exactly.
    let nz = p.iter().rev().take_while(|&&c| c == 0.0).count().min(p.len() - 1);
    let q = &p[..p.len() - nz];
    let n = q.len() - 1;
    let mut out = vec![C64::new(0.0, 0.0); nz];
    if n == 0 {
        return Ok(out);
    }
    let lead = q[0];
    let a = DMatrix::from_fn(n, n, |i, j| {
        if i == 0 {
            -q[j + 1] / lead
        } else if i == j + 1 {
            1.0
        } else {
            0.0
        }
    });
    out.extend(eigenvalues(&a)?);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_round_trip() {
        let r = [C64::new(-1.0, 2.0), C64::new(-1.0, -2.0), C64::new(-3.0, 0.0), C64::new(0.0, 0.0)];
        let p = from_roots(&r);
        assert_eq!(p.len(), 5);
        let back = roots(&p).unwrap();
        for z in r {
            assert!(back.iter().any(|w| (w - z).norm() < 1e-12));
        }
    }

    #[test]
    fn arithmetic() {
        assert_eq!(mul(&[1.0, 1.0], &[1.0, -1.0]), vec![1.0, 0.0, -1.0]);
        assert_eq!(add(&[1.0, 0.0, 0.0], &[2.0, 3.0]), vec![1.0, 2.0, 3.0]);
        assert_eq!(trim(&[0.0, 0.0, 1.0, 2.0]), vec![1.0, 2.0]);
        let s = C64::new(0.0, 2.0);
        assert!((eval(&[1.0, 0.0, 1.0], s) - C64::new(-3.0, 0.0)).norm() < 1e-15);
        assert!((eval_derivative(&[1.0, 0.0, 1.0], s) - C64::new(0.0, 4.0)).norm() < 1e-15);
    }
}
