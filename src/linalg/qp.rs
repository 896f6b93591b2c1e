//! Dense strictly convex quadratic programs by the dual active-set method of Goldfarb & Idnani
//! (Math. Programming 27, 1983), as in Turlach's `quadprog`:
//!
//! `min ½ xᵀ G x + cᵀ x  subject to  aᵢᵀ x ≥ bᵢ`,  `G` symmetric positive definite.
//!
//! The method starts from the unconstrained minimum and adds the most violated constraint at a
//! time, dropping constraints whose multipliers would turn negative; it ends in a finite number
//! of steps with the optimum, or proves the constraints infeasible. The SQP iterations of the
//! tuner solve one such problem (a handful of variables, a few tens of constraints) per step.
//!
//! Hand-written because no maintained Rust crate offers a dense active-set QP that returns
//! exact zero multipliers for inactive constraints: the SQP iteration reads the active peak
//! set off them (interior-point solvers such as Clarabel return small positive ones).

use nalgebra::{DMatrix, DVector};

/// Why a QP has no solution.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum QpError {
    /// `G` is not positive definite.
    #[error("QP matrix is not positive definite")]
    NotPositiveDefinite,
    /// The constraints have no common point.
    #[error("QP constraints are infeasible")]
    Infeasible,
    /// The iteration cap was hit (cycling through degeneracy).
    #[error("QP did not terminate")]
    NoConvergence,
}

/// The optimum and its multipliers.
#[derive(Clone, Debug, PartialEq)]
pub struct QpSolution {
    /// The minimiser.
    pub x: DVector<f64>,
    /// One Lagrange multiplier per constraint (zero for inactive ones).
    pub multipliers: Vec<f64>,
    /// The objective at `x`.
    pub value: f64,
}

/// Solves the QP; the constraints are the columns of `a` (n × q) with right-hand sides `b`.
pub fn solve_qp(g: &DMatrix<f64>, c: &DVector<f64>, a: &DMatrix<f64>, b: &DVector<f64>) -> Result<QpSolution, QpError> {
    let n = g.nrows();
    let q = a.ncols();
    assert!(g.ncols() == n && c.len() == n && a.nrows() == n && b.len() == q, "solve_qp: inconsistent shapes");
    let chol = g.clone().cholesky().ok_or(QpError::NotPositiveDefinite)?;
    let lt = chol.l().transpose();
    // J = L⁻ᵀ, so that G⁻¹ = J Jᵀ.
    let mut jm = lt.try_inverse().ok_or(QpError::NotPositiveDefinite)?;
    let mut x = -(&jm * (jm.transpose() * c));
    let mut r = DMatrix::<f64>::zeros(n, n);
    let mut active: Vec<usize> = Vec::new();
    let mut u: Vec<f64> = Vec::new();
    let anorm: Vec<f64> = (0..q).map(|i| a.column(i).norm().max(f64::MIN_POSITIVE)).collect();
    let scale = 1.0 + b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let tol = 1e-12 * scale;
    let mut dvec = DVector::<f64>::zeros(n);
    for _outer in 0..(10 * (q + n) + 50) {
        // Step 1: most violated constraint (scaled by its norm).
        let mut p = None;
        let mut worst = -tol;
        for i in 0..q {
            if active.contains(&i) {
                continue;
            }
            let s = (a.column(i).dot(&x) - b[i]) / anorm[i];
            if s < worst {
                worst = s;
                p = Some(i);
            }
        }
        let Some(p) = p else {
            let mut mult = vec![0.0; q];
            for (k, &i) in active.iter().enumerate() {
                mult[i] = u[k];
            }
            let value = 0.5 * x.dot(&(g * &x)) + c.dot(&x);
            return Ok(QpSolution { x, multipliers: mult, value });
        };
        let ap = a.column(p).clone_owned();
        let mut up = 0.0; // multiplier of p
                          // Step 2: move until p is satisfied (full step) or an active multiplier hits zero.
        let mut added = false;
        for _inner in 0..(10 * (q + n) + 50) {
            let nact = active.len();
            dvec.copy_from(&(jm.transpose() * &ap));
            // z = J₂ d₂
            let mut z = DVector::<f64>::zeros(n);
            for j in nact..n {
                z.axpy(dvec[j], &jm.column(j), 1.0);
            }
            // rr = R⁻¹ d₁ (back substitution)
            let mut rr = vec![0.0; nact];
            for i in (0..nact).rev() {
                let mut s = dvec[i];
                for j in i + 1..nact {
                    s -= r[(i, j)] * rr[j];
                }
                rr[i] = s / r[(i, i)];
            }
            let mut t1 = f64::INFINITY;
            let mut kdrop = None;
            for j in 0..nact {
                if rr[j] > 1e-14 {
                    let t = u[j] / rr[j];
                    if t < t1 {
                        t1 = t;
                        kdrop = Some(j);
                    }
                }
            }
            let sp = ap.dot(&x) - b[p];
            let zap = z.dot(&ap);
            let t2 = if z.norm() <= 1e-14 * (1.0 + x.norm()) || zap <= 0.0 { f64::INFINITY } else { -sp / zap };
            let t = t1.min(t2);
            if t.is_infinite() {
                return Err(QpError::Infeasible);
            }
            if t2.is_infinite() {
                // Dual step only.
                for j in 0..nact {
                    u[j] -= t * rr[j];
                }
                up += t;
                drop_constraint(&mut jm, &mut r, &mut active, &mut u, kdrop.expect("t1 finite"));
                continue;
            }
            x.axpy(t, &z, 1.0);
            for j in 0..nact {
                u[j] -= t * rr[j];
            }
            up += t;
            if t == t2 {
                add_constraint(&mut jm, &mut r, &mut dvec, nact);
                active.push(p);
                u.push(up);
                added = true;
                break;
            }
            drop_constraint(&mut jm, &mut r, &mut active, &mut u, kdrop.expect("partial step"));
        }
        if !added {
            return Err(QpError::NoConvergence);
        }
    }
    Err(QpError::NoConvergence)
}

fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    let h = a.hypot(b);
    if h == 0.0 {
        (1.0, 0.0, 0.0)
    } else {
        (a / h, b / h, h)
    }
}

/// Rotates `d[nact..]` onto `d[nact]` (columns of J alike) and appends column `nact` to R.
fn add_constraint(jm: &mut DMatrix<f64>, r: &mut DMatrix<f64>, d: &mut DVector<f64>, nact: usize) {
    let n = jm.nrows();
    for j in (nact + 1..n).rev() {
        if d[j] == 0.0 {
            continue;
        }
        let (c, s, h) = givens(d[j - 1], d[j]);
        d[j - 1] = h;
        d[j] = 0.0;
        for i in 0..n {
            let (x, y) = (jm[(i, j - 1)], jm[(i, j)]);
            jm[(i, j - 1)] = c * x + s * y;
            jm[(i, j)] = -s * x + c * y;
        }
    }
    for i in 0..=nact {
        r[(i, nact)] = d[i];
    }
}

/// Removes active constraint number `k` and restores the triangular factor.
fn drop_constraint(jm: &mut DMatrix<f64>, r: &mut DMatrix<f64>, active: &mut Vec<usize>, u: &mut Vec<f64>, k: usize) {
    let n = jm.nrows();
    let nact = active.len();
    for col in k..nact - 1 {
        for i in 0..n {
            r[(i, col)] = r[(i, col + 1)];
        }
    }
    for i in 0..n {
        r[(i, nact - 1)] = 0.0;
    }
    for j in k..nact - 1 {
        let (c, s, h) = givens(r[(j, j)], r[(j + 1, j)]);
        r[(j, j)] = h;
        r[(j + 1, j)] = 0.0;
        for col in j + 1..nact - 1 {
            let (x, y) = (r[(j, col)], r[(j + 1, col)]);
            r[(j, col)] = c * x + s * y;
            r[(j + 1, col)] = -s * x + c * y;
        }
        for i in 0..n {
            let (x, y) = (jm[(i, j)], jm[(i, j + 1)]);
            jm[(i, j)] = c * x + s * y;
            jm[(i, j + 1)] = -s * x + c * y;
        }
    }
    active.remove(k);
    u.remove(k);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn check_kkt(g: &DMatrix<f64>, c: &DVector<f64>, a: &DMatrix<f64>, b: &DVector<f64>, s: &QpSolution) {
        let grad = g * &s.x + c;
        let mut lag = grad.clone();
        for i in 0..a.ncols() {
            let slack = a.column(i).dot(&s.x) - b[i];
            assert!(slack >= -1e-9, "constraint {i} violated by {slack}");
            assert!(s.multipliers[i] >= -1e-12);
            assert!((s.multipliers[i] * slack).abs() < 1e-8, "complementarity {i}");
            lag.axpy(-s.multipliers[i], &a.column(i), 1.0);
        }
        assert!(lag.norm() < 1e-8 * (1.0 + grad.norm()), "stationarity {}", lag.norm());
    }

    #[test]
    fn random_feasible_qps_satisfy_kkt() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for trial in 0..300 {
            let n = 1 + trial % 6;
            let q = rng.random_range(0..20);
            let m = DMatrix::from_fn(n, n, |_, _| rng.random::<f64>() - 0.5);
            let g = &m * m.transpose() + DMatrix::identity(n, n) * 1e-2;
            let c = DVector::from_fn(n, |_, _| rng.random::<f64>() - 0.5);
            let a = DMatrix::from_fn(n, q, |_, _| rng.random::<f64>() - 0.5);
            // Feasible by construction: b = Aᵀ x0 − slack.
            let x0 = DVector::from_fn(n, |_, _| rng.random::<f64>() - 0.5);
            let b = DVector::from_fn(q, |i, _| a.column(i).dot(&x0) - rng.random::<f64>());
            let s = solve_qp(&g, &c, &a, &b).unwrap();
            check_kkt(&g, &c, &a, &b, &s);
        }
    }

    #[test]
    fn minimax_epigraph() {
        // min t + ½ε t² + ½ x² s.t. t ≥ 1 + x, t ≥ 1 − x → x = 0, t = 1.
        let g = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1e-8]);
        let c = DVector::from_column_slice(&[0.0, 1.0]);
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 1.0, 1.0, 1.0]);
        let b = DVector::from_column_slice(&[1.0, 1.0]);
        let s = solve_qp(&g, &c, &a, &b).unwrap();
        assert!(s.x[0].abs() < 1e-9 && (s.x[1] - 1.0).abs() < 1e-9, "{:?}", s.x);
        assert!((s.multipliers[0] - 0.5).abs() < 1e-6 && (s.multipliers[1] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn infeasible_is_reported() {
        let g = DMatrix::identity(1, 1);
        let c = DVector::zeros(1);
        let a = DMatrix::from_row_slice(1, 2, &[1.0, -1.0]);
        let b = DVector::from_column_slice(&[1.0, 0.0]); // x ≥ 1 and x ≤ 0
        assert_eq!(solve_qp(&g, &c, &a, &b).unwrap_err(), QpError::Infeasible);
    }
}
