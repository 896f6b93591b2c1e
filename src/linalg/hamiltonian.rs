//! Eigenvalues of a real Hamiltonian matrix by Van Loan's square-reduced method.
//!
//! For `H = [A G; Q −Aᵀ]` (`G`, `Q` symmetric), `H²` is skew-Hamiltonian. A symplectic
//! orthogonal similarity (Householder reflectors `diag(P, P)` and Givens rotations in the planes
//! `(k, n + k)`, the Paige–Van Loan reduction) brings `H²` to `[N X; 0 Nᵀ]` with `N` upper
//! Hessenberg; the eigenvalues of `H` are then `±√μ` for the eigenvalues `μ` of `N`
//! (C. Van Loan, *A symplectic method for approximating all the eigenvalues of a Hamiltonian
//! matrix*, Linear Algebra Appl. 61, 1984). The cost is an `n × n` QR iteration instead of a
//! `2n × 2n` one, about a quarter of the work of a general eigensolver; the price is an absolute
//! error of order `ε‖H‖²` in `μ` (so `ε‖H‖²/|λ|` in `λ`), which is harmless where eigenvalues are
//! only candidates that the caller verifies, as in the H∞ norm computation.

use super::hqr::hqr;
use super::{LinalgError, C64};
use nalgebra::DMatrix;

/// Eigenvalues `μ` of `H²` for `H = [a g; q −aᵀ]` (one of each pair; `n` values), with
/// `max_iter` QR sweeps per eigenvalue at most.
pub fn hamiltonian_squared_eigenvalues(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    max_iter: usize,
) -> Result<Vec<C64>, LinalgError> {
    let n = a.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    // H² = [A² + GQ, AG − (AG)ᵀ; QA − (QA)ᵀ, (A²+GQ)ᵀ]
    let nn = a * a + g * q;
    let ag = a * g;
    let qa = q * a;
    let m2 = 2 * n;
    let mut w = vec![0.0f64; m2 * m2]; // column-major 2n × 2n
    let idx = |i: usize, j: usize| i + j * m2;
    for j in 0..n {
        for i in 0..n {
            w[idx(i, j)] = nn[(i, j)];
            w[idx(n + i, n + j)] = nn[(j, i)];
            w[idx(i, n + j)] = ag[(i, j)] - ag[(j, i)];
            w[idx(n + i, j)] = qa[(i, j)] - qa[(j, i)];
        }
    }
    if w.iter().any(|x| !x.is_finite()) {
        return Err(LinalgError::NonFinite);
    }
    let mut v = vec![0.0f64; n];
    let mut tmp = vec![0.0f64; m2];
    for j in 0..n.saturating_sub(1) {
        // 1. Reflector on rows j+1..n of the (2,1) block column j.
        householder_step(&mut w, m2, n, j, true, &mut v, &mut tmp);
        // 2. Givens rotation in the plane (j+1, n+j+1) to zero Q[j+1, j] against N[j+1, j].
        let (x, y) = (w[idx(j + 1, j)], w[idx(n + j + 1, j)]);
        let r = x.hypot(y);
        if y != 0.0 && r != 0.0 {
            let (c, s) = (x / r, y / r);
            let (p, qq) = (j + 1, n + j + 1);
            // Rows: [row_p; row_q] <- [c s; −s c] [row_p; row_q]
            for col in 0..m2 {
                let (wp, wq) = (w[idx(p, col)], w[idx(qq, col)]);
                w[idx(p, col)] = c * wp + s * wq;
                w[idx(qq, col)] = -s * wp + c * wq;
            }
            // Columns: [col_p col_q] <- [col_p col_q] [c −s; s c]
            for row in 0..m2 {
                let (wp, wq) = (w[idx(row, p)], w[idx(row, qq)]);
                w[idx(row, p)] = c * wp + s * wq;
                w[idx(row, qq)] = -s * wp + c * wq;
            }
            w[idx(qq, j)] = 0.0;
        }
        // 3. Reflector on rows j+1..n of the (1,1) block column j.
        householder_step(&mut w, m2, n, j, false, &mut v, &mut tmp);
    }
    let mut h = vec![0.0f64; n * n];
    for j in 0..n {
        for i in 0..n.min(j + 2) {
            h[i + j * n] = w[idx(i, j)];
        }
    }
    hqr(&mut h, n, max_iter)
}

/// Applies `diag(P, P)` (similarity) where `P` annihilates rows `j+2..n` of column `j` of the
/// lower-left block (`lower = true`) or of the upper-left block.
fn householder_step(w: &mut [f64], m2: usize, n: usize, j: usize, lower: bool, v: &mut [f64], tmp: &mut [f64]) {
    let idx = |i: usize, c: usize| i + c * m2;
    let off = if lower { n } else { 0 };
    let len = n - j - 1;
    if len < 2 {
        return;
    }
    let mut scale = 0.0f64;
    for k in 0..len {
        scale = scale.max(w[idx(off + j + 1 + k, j)].abs());
    }
    if scale == 0.0 {
        return;
    }
    let mut norm2 = 0.0;
    for k in 0..len {
        let x = w[idx(off + j + 1 + k, j)] / scale;
        v[k] = x;
        norm2 += x * x;
    }
    let alpha = norm2.sqrt();
    let beta = if v[0] >= 0.0 { -alpha } else { alpha };
    let x0 = v[0];
    v[0] = x0 - beta;
    let vn2 = norm2 - x0 * x0 + v[0] * v[0];
    if vn2 == 0.0 {
        return;
    }
    let tau = 2.0 / vn2;
    // Left: rows (j+1..n) and (n+j+1..2n). Columns 0..j of both left blocks are already zero
    // in those rows (N is Hessenberg there, Q reduced), so they are skipped.
    let v = &v[..len];
    for base in [0, n] {
        let r0 = base + j + 1;
        for col in j..m2 {
            let seg = &mut w[idx(r0, col)..idx(r0, col) + len];
            let dot: f64 = seg.iter().zip(v).map(|(x, y)| x * y).sum::<f64>() * tau;
            for (x, y) in seg.iter_mut().zip(v) {
                *x -= dot * y;
            }
        }
    }
    // Right: columns (j+1..n) and (n+j+1..2n). Rows n..n+j of the lower blocks are zero in
    // those columns (rows of the reduced, skew Q and of Nᵀ), so only rows 0..n and n+j..2n
    // are touched.
    let rows: [(usize, usize); 2] = [(0, n), (n + j, m2)];
    for base in [0, n] {
        let c0 = base + j + 1;
        for &(lo, hi) in &rows {
            let t = &mut tmp[..hi - lo];
            t.iter_mut().for_each(|x| *x = 0.0);
            for (k, &vk) in v.iter().enumerate() {
                let col = &w[idx(lo, c0 + k)..idx(hi, c0 + k)];
                for (ti, x) in t.iter_mut().zip(col) {
                    *ti += x * vk;
                }
            }
            for (k, &vk) in v.iter().enumerate() {
                let f = tau * vk;
                let col = &mut w[idx(lo, c0 + k)..idx(hi, c0 + k)];
                for (x, ti) in col.iter_mut().zip(t.iter()) {
                    *x -= ti * f;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::eigenvalues;
    use rand::{Rng, SeedableRng};

    #[test]
    fn squares_of_hamiltonian_eigenvalues() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for &n in &[1usize, 2, 3, 6, 11] {
            let a = DMatrix::from_fn(n, n, |_, _| rng.random::<f64>() - 0.5);
            let g0 = DMatrix::from_fn(n, n, |_, _| rng.random::<f64>() - 0.5);
            let q0 = DMatrix::from_fn(n, n, |_, _| rng.random::<f64>() - 0.5);
            let g = &g0 + g0.transpose();
            let q = &q0 + q0.transpose();
            let mut h = DMatrix::zeros(2 * n, 2 * n);
            h.view_mut((0, 0), (n, n)).copy_from(&a);
            h.view_mut((0, n), (n, n)).copy_from(&g);
            h.view_mut((n, 0), (n, n)).copy_from(&q);
            h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
            let full = eigenvalues(&h).unwrap();
            let mu = hamiltonian_squared_eigenvalues(&a, &g, &q, 60).unwrap();
            assert_eq!(mu.len(), n);
            for m in &mu {
                let d = full.iter().map(|l| (l * l - m).norm()).fold(f64::INFINITY, f64::min);
                assert!(d < 1e-10 * (1.0 + m.norm()), "n={n}: μ={m} not a square ({d:e})");
            }
            for l in &full {
                let d = mu.iter().map(|m| (l * l - m).norm()).fold(f64::INFINITY, f64::min);
                assert!(d < 1e-10 * (1.0 + l.norm_sqr()), "n={n}: λ²={} missing", l * l);
            }
        }
    }
}
