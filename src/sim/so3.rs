//! SO(3): hat/vee (eq 1), exponential and logarithm, the geometric attitude error of eq 20,
//! ZYX Euler angles for reporting, and re-orthonormalisation.

use nalgebra::{Matrix3, Vector3};

/// `ω̂`: the skew matrix with `ω̂ y = ω × y` (eq 1).
pub fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w[2], w[1], w[2], 0.0, -w[0], -w[1], w[0], 0.0)
}

/// The inverse of [`hat`] on skew matrices (the skew part of any matrix).
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(0.5 * (m[(2, 1)] - m[(1, 2)]), 0.5 * (m[(0, 2)] - m[(2, 0)]), 0.5 * (m[(1, 0)] - m[(0, 1)]))
}

/// `exp(ω̂)` by Rodrigues' formula (series near zero).
pub fn exp(w: &Vector3<f64>) -> Matrix3<f64> {
    let th2 = w.norm_squared();
    let th = th2.sqrt();
    let k = hat(w);
    let (a, b) = if th < 1e-6 {
        (1.0 - th2 / 6.0 + th2 * th2 / 120.0, 0.5 - th2 / 24.0 + th2 * th2 / 720.0)
    } else {
        (th.sin() / th, (1.0 - th.cos()) / th2)
    };
    Matrix3::identity() + k * a + k * k * b
}

/// The rotation vector `θ u` of `R` (`exp(log(R)) = R`, `|θ| ≤ π`).
pub fn log(r: &Matrix3<f64>) -> Vector3<f64> {
    let c = ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
    let th = c.acos();
    let v = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]);
    if th < 1e-6 {
        return v * 0.5 * (1.0 + th * th / 6.0);
    }
    if std::f64::consts::PI - th < 1e-4 {
        // Near π: take the axis from the symmetric part.
        let s = (r + Matrix3::identity()) * 0.5;
        let mut i = 0;
        for k in 1..3 {
            if s[(k, k)] > s[(i, i)] {
                i = k;
            }
        }
        let mut u = s.column(i).into_owned();
        u /= u.norm();
        if u.dot(&v) < 0.0 {
            u = -u;
        }
        return u * th;
    }
    v * (th / (2.0 * th.sin()))
}

/// The geometric attitude error of eq 20: `e_R = ½(K_R R_e − R_eᵀ K_R)^∨` with
/// `K_R = diag(k)`.
pub fn e_r(k: &[f64; 3], re: &Matrix3<f64>) -> Vector3<f64> {
    let kr = Matrix3::from_diagonal(&Vector3::new(k[0], k[1], k[2]));
    vee(&((kr * re - re.transpose() * kr) * 0.5))
}

/// ZYX Euler angles (roll φ, pitch θ, yaw ψ) of `R = R_z(ψ) R_y(θ) R_x(φ)`, in radians.
pub fn euler_zyx(r: &Matrix3<f64>) -> [f64; 3] {
    let pitch = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    let roll = r[(2, 1)].atan2(r[(2, 2)]);
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    [roll, pitch, yaw]
}

/// `R_z(ψ) R_y(θ) R_x(φ)` from ZYX Euler angles (radians).
pub fn from_euler_zyx(e: [f64; 3]) -> Matrix3<f64> {
    exp(&Vector3::new(0.0, 0.0, e[2])) * exp(&Vector3::new(0.0, e[1], 0.0)) * exp(&Vector3::new(e[0], 0.0, 0.0))
}

/// One step of the polar correction `R ← R (3I − RᵀR)/2`, which removes first-order
/// departures from orthonormality.
pub fn reorthonormalise(r: &Matrix3<f64>) -> Matrix3<f64> {
    r * (Matrix3::identity() * 3.0 - r.transpose() * r) * 0.5
}

/// `‖RᵀR − I‖_F`.
pub fn orthonormality_error(r: &Matrix3<f64>) -> f64 {
    (r.transpose() * r - Matrix3::identity()).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_log_round_trip() {
        for w in [
            Vector3::new(0.3, -0.2, 1.1),
            Vector3::new(1e-9, 0.0, 2e-9),
            Vector3::new(0.0, 3.1, 0.0),
            Vector3::new(1.0, 1.0, 0.0).normalize() * 3.13,
        ] {
            let r = exp(&w);
            assert!(orthonormality_error(&r) < 1e-14);
            assert!((r.determinant() - 1.0).abs() < 1e-14);
            let back = log(&r);
            assert!((back - w).norm() < 1e-9 * (1.0 + w.norm()), "{w:?} -> {back:?}");
        }
    }

    #[test]
    fn e_r_linearises_to_k_tilde_theta() {
        // Eqs 25–27: the Jacobian of e_R(exp(θ̂)) at θ = 0 is K̃_R.
        let k = [3.0, 4.0, 1.5];
        let kt = crate::tuning::axes::k_tilde(k);
        let h = 1e-6;
        for i in 0..3 {
            let mut th = Vector3::zeros();
            th[i] = h;
            let e = (e_r(&k, &exp(&th)) - e_r(&k, &exp(&(-th)))) / (2.0 * h);
            for j in 0..3 {
                let want = if i == j { kt[i] } else { 0.0 };
                assert!((e[j] - want).abs() < 1e-8, "∂e_{j}/∂θ_{i} = {} vs {want}", e[j]);
            }
        }
    }

    #[test]
    fn euler_round_trip() {
        let e = [0.3, -0.7, 2.0];
        let back = euler_zyx(&from_euler_zyx(e));
        for i in 0..3 {
            assert!((back[i] - e[i]).abs() < 1e-12);
        }
    }
}
