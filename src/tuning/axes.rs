//! From three single-axis designs to the gain matrix of the nonlinear law (eq 25).
//!
//! The geometric error `e_R = ½(K_R R_e − R_eᵀ K_R)^∨` (eq 20) with `K_R = diag(K_R1, K_R2,
//! K_R3)` linearises to `K̃_R θ_e` with `K̃_R = diag((K_R2 + K_R3)/2, (K_R1 + K_R3)/2,
//! (K_R1 + K_R2)/2)` (eqs 25–27). Tuning gives `K̃_R` per axis; the law needs `K_R`:
//! `K_R1 = K̃_R2 + K̃_R3 − K̃_R1` and cyclically. `K_R` must be positive definite, i.e. each
//! `K̃_Ri` below the sum of the other two.

use crate::error::{Error, Result};
use crate::linalg::qp::solve_qp;
use nalgebra::{DMatrix, DVector};

/// `K̃_R` from the diagonal `K_R` (eq 25).
pub fn k_tilde(k_r: [f64; 3]) -> [f64; 3] {
    [(k_r[1] + k_r[2]) / 2.0, (k_r[0] + k_r[2]) / 2.0, (k_r[0] + k_r[1]) / 2.0]
}

/// The diagonal `K_R` from `K̃_R` (inverse of eq 25), whatever its sign.
pub fn k_r_unchecked(kt: [f64; 3]) -> [f64; 3] {
    [kt[1] + kt[2] - kt[0], kt[0] + kt[2] - kt[1], kt[0] + kt[1] - kt[2]]
}

/// The diagonal `K_R`, or an error naming the offending axis and the nearest `K̃_R` triple
/// (Euclidean distance) whose `K_R` has every entry at least 5 % of the largest `K̃_R`.
pub fn k_r(kt: [f64; 3]) -> Result<[f64; 3]> {
    let k = k_r_unchecked(kt);
    if k.iter().all(|&v| v > 0.0) {
        return Ok(k);
    }
    let near = nearest_feasible(kt, 0.05);
    let kn = k_r_unchecked(near);
    let names = ["roll", "pitch", "yaw"];
    let bad: Vec<String> =
        (0..3).filter(|&i| k[i] <= 0.0).map(|i| format!("K_R{} ({}) = {:.4}", i + 1, names[i], k[i])).collect();
    Err(Error::Infeasible(format!(
        "the K̃_R triple (roll {:.4}, pitch {:.4}, yaw {:.4}) gives a K_R that is not positive definite: {}. \
         Each K̃_R must stay below the sum of the other two. Nearest feasible triple: roll {:.4}, pitch {:.4}, yaw {:.4} \
         (K_R = {:.4}, {:.4}, {:.4})",
        kt[0],
        kt[1],
        kt[2],
        bad.join(", "),
        near[0],
        near[1],
        near[2],
        kn[0],
        kn[1],
        kn[2]
    )))
}

/// The triple nearest to `kt` with `K_R ≥ margin · max(kt)` component-wise.
pub fn nearest_feasible(kt: [f64; 3], margin: f64) -> [f64; 3] {
    let m = DMatrix::from_row_slice(3, 3, &[-1.0, 1.0, 1.0, 1.0, -1.0, 1.0, 1.0, 1.0, -1.0]);
    let floor = margin * kt.iter().cloned().fold(0.0, f64::max);
    // min ½‖x − kt‖² s.t. M x ≥ floor.
    let g = DMatrix::identity(3, 3);
    let c = -DVector::from_row_slice(&kt);
    let a = m.transpose();
    let b = DVector::from_element(3, floor);
    match solve_qp(&g, &c, &a, &b) {
        Ok(s) => [s.x[0], s.x[1], s.x[2]],
        Err(_) => kt,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_of_eq_25() {
        let kr = [3.0, 4.0, 1.5];
        let kt = k_tilde(kr);
        let back = k_r(kt).unwrap();
        for i in 0..3 {
            assert!((back[i] - kr[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn rejects_and_suggests() {
        let kt = [12.5, 12.5, 30.0]; // yaw too large: K_R3 = 25 - 30 < 0
        let e = k_r(kt).unwrap_err().to_string();
        assert!(e.contains("K_R3 (yaw)") && e.contains("Nearest feasible"), "{e}");
        let near = nearest_feasible(kt, 0.05);
        let k = k_r_unchecked(near);
        assert!(k.iter().all(|&v| v >= 0.05 * 30.0 - 1e-9), "{k:?}");
        assert!(near[2] < 30.0 && near[0] > 12.5);
    }
}
