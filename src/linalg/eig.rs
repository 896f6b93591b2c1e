//! Eigenvalues of a general real matrix: balance, reduce to Hessenberg form, QR-iterate.
//!
//! Kept instead of nalgebra's `eigenvalues` (no iteration cap: it can loop forever on some
//! inputs) and faer's (3-4 times slower at the sizes here, `benches/kernels.rs`).

use super::balance::{apply_scaling, balance_scaling};
use super::hessenberg::Hessenberg;
use super::hqr::{hqr, DEFAULT_MAX_ITER};
use super::{LinalgError, C64};
use nalgebra::DMatrix;

/// Eigenvalues of `a` (balanced first), with the default iteration cap.
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<C64>, LinalgError> {
    eigenvalues_with(a, true, DEFAULT_MAX_ITER)
}

/// Eigenvalues of `a`, optionally balanced, with `max_iter` QR sweeps per eigenvalue at most.
pub fn eigenvalues_with(a: &DMatrix<f64>, balance: bool, max_iter: usize) -> Result<Vec<C64>, LinalgError> {
    if a.iter().any(|x| !x.is_finite()) {
        return Err(LinalgError::NonFinite);
    }
    let m = if balance {
        let d = balance_scaling(a);
        apply_scaling(a, &d)
    } else {
        a.clone()
    };
    let n = m.nrows();
    let mut h = Hessenberg::new(m, false).h;
    hqr(h.as_mut_slice(), n, max_iter)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn sorted(mut v: Vec<C64>) -> Vec<C64> {
        v.sort_by(|a, b| a.re.partial_cmp(&b.re).unwrap().then(a.im.partial_cmp(&b.im).unwrap()));
        v
    }

    #[test]
    fn matches_faer_on_random_matrices() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for &n in &[1usize, 2, 3, 5, 8, 13, 24, 40] {
            let a = DMatrix::from_fn(n, n, |_, _| rng.random::<f64>() - 0.5);
            let ours = sorted(eigenvalues(&a).unwrap());
            let fm = faer::Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
            let theirs: Vec<C64> = fm.eigenvalues().unwrap().into_iter().map(|c| C64::new(c.re, c.im)).collect();
            let theirs = sorted(theirs);
            // Match each of ours with the nearest of theirs (conjugate ordering may differ).
            for z in &ours {
                let d = theirs.iter().map(|w| (z - w).norm()).fold(f64::INFINITY, f64::min);
                assert!(d < 1e-11 * (1.0 + z.norm()), "n={n}: {z} unmatched ({d:e})");
            }
        }
    }

    #[test]
    fn companion_roots() {
        // (s+1)(s+2)(s^2+2s+5) = s^4 + 5 s^3 + 13 s^2 + 19 s + 10
        let c = [5.0, 13.0, 19.0, 10.0];
        let n = 4;
        let a = DMatrix::from_fn(n, n, |i, j| {
            if i == 0 {
                -c[j]
            } else if i == j + 1 {
                1.0
            } else {
                0.0
            }
        });
        let e = sorted(eigenvalues(&a).unwrap());
        let want = [C64::new(-2.0, 0.0), C64::new(-1.0, -2.0), C64::new(-1.0, 2.0), C64::new(-1.0, 0.0)];
        for w in want {
            assert!(e.iter().any(|z| (z - w).norm() < 1e-12), "{w} missing from {e:?}");
        }
    }

    #[test]
    fn non_finite_is_an_error() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, f64::NAN, 0.0, 1.0]);
        assert_eq!(eigenvalues(&a), Err(LinalgError::NonFinite));
    }
}
