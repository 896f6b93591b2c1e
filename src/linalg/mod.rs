//! Dense kernels that the LTI layer needs on its hot paths.
//!
//! nalgebra supplies general matrices, LU and SVD; this module adds the few kernels where the
//! crates available either loop without an iteration cap (nalgebra's `eigenvalues`), carry a
//! large constant for the small matrices control problems produce, or lose accuracy the H∞
//! norm needs.
//! `benches/kernels.rs` measures each against the crate it replaces: faer's `eigenvalues` takes
//! 17, 79 and 360 µs at n = 8, 16 and 32, against 5.4, 26 and 82 µs for the balanced
//! EISPACK-style QR below (one session, this 2-core machine):
//!
//! * [`balance`]: diagonal similarity scaling (LAPACK `dgebal`, scaling part),
//! * [`hessenberg`]: Householder reduction `A = Q H Qᵀ`, optionally accumulating `Q`. nalgebra's
//!   `Hessenberg` is about twice as fast (3.2 against 7.1 µs at n = 16, 20 against 40 µs at
//!   n = 32, `benches/kernels.rs`), but with it the seeded 200-model double-double check of the
//!   H∞ norm (`tests/it/hinf_hard.rs`) worsens from 6.9e-10 to 2.0e-8 relative on its hardest case
//!   (ζ = 1e-4 in coordinates of condition 1e3); the reduction is a small share of a norm, so
//!   accuracy wins,
//! * [`hqr`]: eigenvalues of an upper Hessenberg matrix by the Francis double-shift QR
//!   iteration, with an explicit iteration cap,
//! * [`hess_solve`]: solves `(s I − H) X = B` for complex `s` in `O(n²)` per right-hand side,
//!   the workhorse of frequency responses,
//! * [`dd`]: `(sI − A)⁻¹B` in double-double, where a realisation is too ill-conditioned for
//!   double precision.
//!
//! All matrices are nalgebra's column-major `DMatrix<f64>`.

pub mod balance;
pub mod dd;
pub mod dot2;
pub mod eig;
pub mod hamiltonian;
pub mod hess_solve;
pub mod hessenberg;
pub mod hqr;
pub mod qp;

pub use balance::balance_scaling;
pub use eig::{eigenvalues, eigenvalues_with};
pub use hessenberg::Hessenberg;

/// Complex double, used for eigenvalues and frequency responses.
pub type C64 = num_complex::Complex64;

/// `|z|` without `hypot`'s overflow guard (several times faster; finite for `|z| < 1e154`,
/// far beyond any frequency response here). For hot loops.
#[inline]
pub fn cabs(z: C64) -> f64 {
    (z.re * z.re + z.im * z.im).sqrt()
}

/// A numerical kernel failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinalgError {
    /// The QR iteration did not deflate an eigenvalue within the iteration cap.
    #[error("eigenvalue iteration did not converge within {max_iter} sweeps (matrix of order {n})")]
    NoConvergence {
        /// Order of the matrix.
        n: usize,
        /// The cap that was hit.
        max_iter: usize,
    },
    /// The input contains NaN or an infinity.
    #[error("matrix has non-finite entries")]
    NonFinite,
    /// faer's QZ iteration for a generalized eigenvalue problem failed.
    #[error("generalized eigenvalue (QZ) iteration did not converge (pencil of order {n})")]
    QzNoConvergence {
        /// Order of the pencil.
        n: usize,
    },
}
