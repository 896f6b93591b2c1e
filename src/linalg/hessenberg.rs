//! Householder reduction to upper Hessenberg form.
//!
//! Kept instead of nalgebra's `Hessenberg` (twice as fast) because it keeps the H∞ norm's
//! seeded double-double check at 6.9e-10 where nalgebra's gives 2.0e-8 (see `linalg/mod.rs`).

use nalgebra::DMatrix;

/// `A = Q H Qᵀ` with `H` upper Hessenberg and `Q` orthogonal (Golub & Van Loan, Alg. 7.4.2).
#[derive(Clone, Debug)]
pub struct Hessenberg {
    /// The upper Hessenberg factor (entries below the first subdiagonal are exactly zero).
    pub h: DMatrix<f64>,
    /// The orthogonal factor, when it was requested.
    pub q: Option<DMatrix<f64>>,
}

impl Hessenberg {
    /// Reduces `a` (consumed); accumulates `Q` only when `with_q` is true.
    ///
    /// # Panics
    /// If `a` is not square (a programming error, not a data error).
    #[track_caller]
    pub fn new(mut a: DMatrix<f64>, with_q: bool) -> Self {
        let n = a.nrows();
        assert_eq!(n, a.ncols(), "Hessenberg::new needs a square matrix");
        let mut q = with_q.then(|| DMatrix::<f64>::identity(n, n));
        let mut v = vec![0.0; n];
        for k in 0..n.saturating_sub(2) {
            // Householder vector for a[k+1.., k].
            let mut alpha2 = 0.0;
            let mut scale = 0.0f64;
            for i in k + 1..n {
                scale = scale.max(a[(i, k)].abs());
            }
            if scale == 0.0 {
                continue;
            }
            for i in k + 1..n {
                let x = a[(i, k)] / scale;
                v[i] = x;
                alpha2 += x * x;
            }
            let alpha = alpha2.sqrt();
            let x0 = v[k + 1];
            let beta_sign = if x0 >= 0.0 { -alpha } else { alpha };
            v[k + 1] = x0 - beta_sign;
            let vnorm2 = alpha2 - x0 * x0 + v[k + 1] * v[k + 1];
            if vnorm2 == 0.0 {
                continue;
            }
            let tau = 2.0 / vnorm2;
            // A <- (I - tau v vᵀ) A   (rows k+1..n, columns k..n)
            {
                let s = a.as_mut_slice();
                for j in k..n {
                    let col = &mut s[j * n..(j + 1) * n];
                    let mut dot = 0.0;
                    for i in k + 1..n {
                        dot += v[i] * col[i];
                    }
                    dot *= tau;
                    for i in k + 1..n {
                        col[i] -= dot * v[i];
                    }
                }
            }
            // A <- A (I - tau v vᵀ)   (all rows, columns k+1..n)
            apply_right(&mut a, &v, tau, k + 1, n);
            a[(k + 1, k)] = beta_sign * scale;
            for i in k + 2..n {
                a[(i, k)] = 0.0;
            }
            if let Some(q) = q.as_mut() {
                apply_right(q, &v, tau, k + 1, n);
            }
        }
        Hessenberg { h: a, q }
    }
}

/// `M <- M (I - tau v vᵀ)` where `v` is supported on `lo..n`.
fn apply_right(m: &mut DMatrix<f64>, v: &[f64], tau: f64, lo: usize, n: usize) {
    let rows = m.nrows();
    let s = m.as_mut_slice();
    let mut w = vec![0.0; rows];
    for j in lo..n {
        let vj = v[j];
        let col = &s[j * rows..(j + 1) * rows];
        for (wi, ci) in w.iter_mut().zip(col) {
            *wi += ci * vj;
        }
    }
    for j in lo..n {
        let f = tau * v[j];
        let col = &mut s[j * rows..(j + 1) * rows];
        for (ci, wi) in col.iter_mut().zip(&w) {
            *ci -= wi * f;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reconstructs_and_is_hessenberg() {
        let n = 7;
        let a = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0 + 0.1 * i as f64);
        let hs = Hessenberg::new(a.clone(), true);
        let q = hs.q.unwrap();
        let rec = &q * &hs.h * q.transpose();
        assert!((rec - &a).norm() < 1e-12 * a.norm());
        assert!((q.transpose() * &q - DMatrix::identity(n, n)).norm() < 1e-13);
        for j in 0..n {
            for i in j + 2..n {
                assert_eq!(hs.h[(i, j)], 0.0);
            }
        }
    }
}
