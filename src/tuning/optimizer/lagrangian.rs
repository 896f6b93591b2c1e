//! The Lagrangian of the tangent program: its gradient from the tracked peaks, and its
//! Hessian by forward differences of that gradient.

use crate::loops::AngleResponse;
use crate::tuning::param::Param;
use crate::tuning::problem::{Channel, Problem};
use nalgebra::DMatrix;

/// A peak of the Lagrangian: member, channel, frequency, multiplier.
pub(super) type Active = (usize, Channel, f64, f64);

/// `∇_x Σ λ_i f_i(x)`, each `f_i` the local maximum of its channel tracked from `ω_i` (a narrow
/// Brent search around it), or the value at `ω_i` itself for a peak at the end of the axis.
pub(super) fn lagrangian_gradient(
    members: &[Problem],
    param: &Param,
    resp: &mut [AngleResponse],
    x: &[f64],
    active: &[Active],
) -> Vec<f64> {
    let m = param.dim();
    let gains = param.gains(x);
    let mut g = vec![0.0; m];
    for &(i, ch, omega, lam) in active {
        let (problem, resp) = (&members[i], &mut resp[i]);
        let w = problem.relocate_peak(resp, ch, &gains, omega, 1e-5);
        let pk = problem.peak_at(resp, ch, &gains, w);
        let gx = param.chain(&gains, &pk.grad);
        for k in 0..m {
            g[k] += lam * gx[k];
        }
    }
    g
}

/// The Hessian of the Lagrangian by forward differences of its analytic gradient (symmetrised;
/// an O(h) error is immaterial for a Newton-type model), made
/// positive definite by lifting its eigenvalues (Newton-type SQP for minimax problems).
pub(super) fn lagrangian_hessian(
    members: &[Problem],
    param: &Param,
    resp: &mut [AngleResponse],
    x: &[f64],
    active: &[Active],
) -> DMatrix<f64> {
    let m = param.dim();
    let h = 1e-4;
    let mut hm = DMatrix::<f64>::zeros(m, m);
    let g0 = lagrangian_gradient(members, param, resp, x, active);
    for l in 0..m {
        let mut a = x.to_vec();
        a[l] += h;
        let ga = lagrangian_gradient(members, param, resp, &a, active);
        for k in 0..m {
            hm[(k, l)] = (ga[k] - g0[k]) / h;
        }
    }
    let sym = (&hm + hm.transpose()) * 0.5;
    let eig = sym.symmetric_eigen();
    let top = eig.eigenvalues.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
    let floor = (1e-3 * top).max(1e-4);
    let lifted = eig.eigenvalues.map(|v| v.max(floor));
    &eig.eigenvectors * DMatrix::from_diagonal(&lifted) * eig.eigenvectors.transpose()
}
