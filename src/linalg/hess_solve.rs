//! Complex shifted solves with an upper Hessenberg matrix.
//!
//! No crate solves `(sI − H)x = b` in `O(n²)` by exploiting the Hessenberg form; a general
//! complex LU per frequency would cost `O(n³)` and dominate every frequency grid.

use super::C64;
use nalgebra::DMatrix;

/// Reusable workspace for solving `(s I − H) X = B` with `H` upper Hessenberg (order `n`).
///
/// Gaussian elimination with partial pivoting restricted to the subdiagonal costs `O(n²)` per
/// shift plus `O(n²)` per right-hand side: this is how a frequency response on a grid avoids an
/// `O(n³)` factorisation per frequency (Laub 1981). Rows are stored packed and row-major
/// (row `i` holds columns `i−1 … n−1`), so the two-row updates of the elimination run over
/// contiguous memory.
#[derive(Clone, Debug)]
pub struct HessSolver {
    n: usize,
    /// Start offset of each packed row.
    start: Vec<usize>,
    /// First column stored in each row.
    first: Vec<usize>,
    /// −H, packed.
    neg_h: Vec<C64>,
    /// Factored `sI − H`, packed; row `i` after factorisation holds `U[i, i..]` at the
    /// positions of columns `i..n`.
    lu: Vec<C64>,
    /// Multipliers of the elimination.
    mult: Vec<C64>,
    piv: Vec<bool>,
    /// Scratch row used when swapping.
    row: Vec<C64>,
}

impl HessSolver {
    /// Stores the Hessenberg part of `h`.
    pub fn new(h: &DMatrix<f64>) -> Self {
        let n = h.nrows();
        let mut start = Vec::with_capacity(n + 1);
        let mut first = Vec::with_capacity(n);
        let mut neg_h = Vec::new();
        for i in 0..n {
            start.push(neg_h.len());
            let f = i.saturating_sub(1);
            first.push(f);
            for j in f..n {
                neg_h.push(C64::new(-h[(i, j)], 0.0));
            }
        }
        start.push(neg_h.len());
        let lu = neg_h.clone();
        HessSolver {
            n,
            start,
            first,
            neg_h,
            lu,
            mult: vec![C64::new(0.0, 0.0); n],
            piv: vec![false; n],
            row: vec![C64::new(0.0, 0.0); n + 1],
        }
    }

    /// Order of the matrix.
    pub fn order(&self) -> usize {
        self.n
    }

    /// Factors `s I − H`. Returns `false` when it is singular (`s` is an eigenvalue).
    pub fn factor(&mut self, s: C64) -> bool {
        let n = self.n;
        if n == 0 {
            return true;
        }
        self.lu.copy_from_slice(&self.neg_h);
        for i in 0..n {
            let k = self.start[i] + (i - self.first[i]);
            self.lu[k] += s;
        }
        // Working row k is kept in `row` (columns k..n), as it changes when rows swap.
        let zero = C64::new(0.0, 0.0);
        let (r0, r1) = (self.start[0], self.start[1]);
        self.row[..n].copy_from_slice(&self.lu[r0..r1]);
        for k in 0..n {
            // Current pivot row: self.row[0..n-k] holds columns k..n.
            let len = n - k;
            if k + 1 == n {
                if self.row[0] == zero {
                    return false;
                }
                let dst = self.start[k] + (k - self.first[k]);
                self.lu[dst..dst + 1].copy_from_slice(&self.row[..1]);
                self.piv[k] = false;
                break;
            }
            // Next row holds columns k..n (first stored column is k).
            let nb = self.start[k + 1];
            let a = self.row[0];
            let b = self.lu[nb];
            let swap = b.norm_sqr() > a.norm_sqr();
            self.piv[k] = swap;
            let dst = self.start[k] + (k - self.first[k]);
            if swap {
                // Pivot row becomes row k+1; the old row k is eliminated into the new row k+1.
                let (lo, hi) = self.lu.split_at_mut(nb);
                let next = &mut hi[..len];
                let piv_row = &mut lo[dst..dst + len];
                piv_row.copy_from_slice(next);
                let l = a / b;
                self.mult[k] = l;
                // new row k+1 (columns k+1..n) = old row k − l · new row k
                for ((x, y), z) in next[1..].iter_mut().zip(&self.row[1..len]).zip(&piv_row[1..]) {
                    *x = *y - l * *z;
                }
            } else {
                if a == zero {
                    return false;
                }
                let l = b / a;
                self.mult[k] = l;
                self.lu[dst..dst + len].copy_from_slice(&self.row[..len]);
                let next = &mut self.lu[nb..nb + len];
                for (x, z) in next[1..].iter_mut().zip(&self.row[1..len]) {
                    *x -= l * *z;
                }
            }
            // Load row k+1 (columns k+1..n) as the next pivot row.
            let src = nb + 1;
            let (head, tail) = self.row.split_at_mut(len - 1);
            let _ = tail;
            head.copy_from_slice(&self.lu[src..src + len - 1]);
        }
        true
    }

    /// Solves `(sI − H) x = b` for one real right-hand side in a single elimination pass (no
    /// stored multipliers). Returns `false` when `sI − H` is singular.
    pub fn solve_real_rhs(&mut self, s: C64, b: &[f64], x: &mut [C64]) -> bool {
        let n = self.n;
        let zero = C64::new(0.0, 0.0);
        if n == 0 {
            return true;
        }
        // Pivot row (columns k..n) lives in self.row[..n-k]; its right-hand side in `rhs`.
        let r0 = self.start[0];
        self.row[..n].copy_from_slice(&self.neg_h[r0..r0 + n]);
        self.row[0] += s;
        let mut rhs = C64::new(b[0], 0.0);
        for k in 0..n - 1 {
            let len = n - k;
            let nb = self.start[k + 1];
            // Row k+1, columns k..n, with the shift on its diagonal (column k+1).
            let next = &self.neg_h[nb..nb + len];
            let sub = next[0];
            let rhs_next = C64::new(b[k + 1], 0.0);
            let dst = self.start[k] + (k - self.first[k]);
            let a = self.row[0];
            if sub.norm_sqr() > a.norm_sqr() {
                // Row k+1 is the pivot: U[k] = row k+1; the new working row is row k − l·row k+1.
                let l = a / sub;
                let u = &mut self.lu[dst..dst + len];
                u.copy_from_slice(next);
                u[1] += s;
                for j in 1..len {
                    self.row[j - 1] = self.row[j] - l * u[j];
                }
                x[k] = rhs_next;
                rhs -= l * rhs_next;
            } else {
                if a == zero {
                    return false;
                }
                let l = sub / a;
                let u = &mut self.lu[dst..dst + len];
                u.copy_from_slice(&self.row[..len]);
                self.row[0] = next[1] + s - l * u[1];
                for j in 2..len {
                    self.row[j - 1] = next[j] - l * u[j];
                }
                x[k] = rhs;
                rhs = rhs_next - l * rhs;
            }
        }
        let last = self.start[n - 1] + (n - 1 - self.first[n - 1]);
        if self.row[0] == zero {
            return false;
        }
        self.lu[last] = self.row[0];
        x[n - 1] = rhs;
        for k in (0..n).rev() {
            let off = self.start[k] + (k - self.first[k]);
            let row = &self.lu[off..off + (n - k)];
            let mut acc = x[k];
            for (u, xj) in row[1..].iter().zip(&x[k + 1..]) {
                acc -= u * xj;
            }
            x[k] = acc / row[0];
        }
        true
    }

    /// Solves in place for one right-hand side after [`factor`](Self::factor).
    pub fn solve(&self, x: &mut [C64]) {
        let n = self.n;
        for k in 0..n.saturating_sub(1) {
            if self.piv[k] {
                x.swap(k, k + 1);
            }
            let l = self.mult[k];
            let xk = x[k];
            x[k + 1] -= l * xk;
        }
        for k in (0..n).rev() {
            let off = self.start[k] + (k - self.first[k]);
            let row = &self.lu[off..off + (n - k)];
            let mut acc = x[k];
            for (u, xj) in row[1..].iter().zip(&x[k + 1..]) {
                acc -= u * xj;
            }
            x[k] = acc / row[0];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::Hessenberg;

    #[test]
    fn solves_shifted_system() {
        for n in [1usize, 2, 3, 6, 11] {
            let a = DMatrix::from_fn(n, n, |i, j| ((3 * i + 5 * j) % 7) as f64 - 3.0 + 0.01 * (i * j) as f64);
            let h = Hessenberg::new(a, false).h;
            let mut sol = HessSolver::new(&h);
            for s in [C64::new(0.3, 2.5), C64::new(0.0, -0.7), C64::new(10.0, 0.0)] {
                assert!(sol.factor(s));
                let b: Vec<C64> = (0..n).map(|i| C64::new(i as f64, 1.0)).collect();
                let mut x = b.clone();
                sol.solve(&mut x);
                for i in 0..n {
                    let mut r = s * x[i];
                    for j in 0..n {
                        r -= h[(i, j)] * x[j];
                    }
                    assert!((r - b[i]).norm() < 1e-11 * (1.0 + b[i].norm()), "n={n} row {i}: {}", (r - b[i]).norm());
                }
                let br: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
                let mut y = vec![C64::new(0.0, 0.0); n];
                assert!(sol.solve_real_rhs(s, &br, &mut y));
                for i in 0..n {
                    let mut r = s * y[i];
                    for j in 0..n {
                        r -= h[(i, j)] * y[j];
                    }
                    assert!((r - br[i]).norm() < 1e-11 * (1.0 + br[i]), "fused n={n} row {i}");
                }
            }
        }
    }

    #[test]
    fn singular_shift_is_reported() {
        let h = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 0.0, 3.0]);
        let mut sol = HessSolver::new(&h);
        assert!(!sol.factor(C64::new(3.0, 0.0)));
        assert!(sol.factor(C64::new(2.0, 0.0)));
    }
}
