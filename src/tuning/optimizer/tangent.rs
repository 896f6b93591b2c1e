//! The tangent quadratic program of one SQP iteration (solved by the Goldfarb–Idnani QP).

use super::*;
use crate::linalg::qp::solve_qp;
use crate::tuning::param::Param;
use crate::tuning::problem::Peak;
use nalgebra::{DMatrix, DVector};

/// The tangent program at one iterate (see the module documentation).
pub(super) struct Tangent<'a> {
    pub(super) param: &'a Param,
    pub(super) pt: &'a Point,
    pub(super) x: &'a [f64],
    pub(super) b: &'a DMatrix<f64>,
    pub(super) mu: f64,
    pub(super) radius: f64,
}

impl Tangent<'_> {
    /// Solves it with the given constant terms of the S and R peaks (their values at the
    /// iterate, or shifted values for a second-order correction).
    pub(super) fn solve(
        &self,
        s_vals: &[f64],
        r_vals: &[f64],
    ) -> Result<crate::linalg::qp::QpSolution, crate::linalg::qp::QpError> {
        let (param, pt, x, m) = (self.param, self.pt, self.x, self.param.dim());
        let (ns, nr) = (pt.s_peaks.len(), pt.r_peaks.len());
        let nv = m + 2; // d, t, r
        let nc = ns + nr + 1 + 2 * m;
        let eps_reg = 1e-7;
        let mut g = DMatrix::<f64>::zeros(nv, nv);
        g.view_mut((0, 0), (m, m)).copy_from(self.b);
        g[(m, m)] = eps_reg;
        g[(m + 1, m + 1)] = eps_reg;
        let mut c = DVector::<f64>::zeros(nv);
        c[m] = 1.0;
        c[m + 1] = self.mu;
        let mut a = DMatrix::<f64>::zeros(nv, nc);
        let mut bb = DVector::<f64>::zeros(nc);
        let mut col = 0;
        for (p, &v) in pt.s_peaks.iter().zip(s_vals) {
            let gx = param.chain(&pt.gains, &p.grad);
            for k in 0..m {
                a[(k, col)] = -gx[k];
            }
            a[(m, col)] = 1.0;
            bb[col] = v;
            col += 1;
        }
        for (p, &v) in pt.r_peaks.iter().zip(r_vals) {
            let gx = param.chain(&pt.gains, &p.grad);
            for k in 0..m {
                a[(k, col)] = -gx[k];
            }
            a[(m + 1, col)] = 1.0;
            bb[col] = v - 1.0;
            col += 1;
        }
        a[(m + 1, col)] = 1.0; // r ≥ 0
        col += 1;
        for k in 0..m {
            let lo = (param.lo()[k] - x[k]).max(-self.radius);
            let hi = (param.hi()[k] - x[k]).min(self.radius);
            a[(k, col)] = 1.0;
            bb[col] = lo;
            a[(k, col + 1)] = -1.0;
            bb[col + 1] = -hi;
            col += 2;
        }
        solve_qp(&g, &c, &a, &bb)
    }
}

/// The peak of `member` in `list` nearest to `omega` (within 0.1 in `ln ω`).
pub(super) fn nearest(list: &[Peak], member: usize, omega: f64) -> Option<&Peak> {
    list.iter()
        .filter(|p| p.member == member && (p.omega.ln() - omega.ln()).abs() < 0.1)
        .min_by(|a, b| (a.omega.ln() - omega.ln()).abs().total_cmp(&(b.omega.ln() - omega.ln()).abs()))
}
