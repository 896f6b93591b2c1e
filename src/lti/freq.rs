//! Frequency responses: reduce `A` to Hessenberg form once, then `O(n²)` work per frequency.

use super::StateSpace;
use crate::linalg::hess_solve::HessSolver;
use crate::linalg::{Hessenberg, C64};
use nalgebra::DMatrix;

/// The last iterative-refinement correction, relative to the solution, below which a refined
/// evaluation counts as converged.
pub const REFINED_TO: f64 = 1e-11;

/// A workspace for evaluating `G(s) = C (sI − A)⁻¹ B + D` at many points.
///
/// Construction balances `A`, reduces it to Hessenberg form `A = Q H Qᵀ` and stores
/// `B̃ = QᵀB`, `C̃ = CQ`; each evaluation is then a Hessenberg solve (Laub 1981), as in
/// ControlSystems.jl and SLICOT `TB05AD`.
#[derive(Clone, Debug)]
pub struct FreqResponse {
    solver: HessSolver,
    /// Hessenberg form of the balanced `A`.
    pub(crate) h: DMatrix<f64>,
    /// `QᵀB` (balanced coordinates).
    pub(crate) b: DMatrix<f64>,
    /// `CQ` (balanced coordinates).
    pub(crate) c: DMatrix<f64>,
    d: DMatrix<f64>,
    /// Balanced model and the Hessenberg basis, kept for refined evaluations.
    a_bal: DMatrix<f64>,
    b_bal: DMatrix<f64>,
    c_bal: DMatrix<f64>,
    q: DMatrix<f64>,
    input_delay: Vec<f64>,
    output_delay: Vec<f64>,
    work: Vec<C64>,
}

impl FreqResponse {
    /// Prepares the workspace for `sys`.
    pub fn new(sys: &StateSpace) -> Self {
        let bal = sys.balanced();
        let hs = Hessenberg::new(bal.a().clone(), true);
        let q = hs.q.expect("requested Q");
        let b = q.transpose() * bal.b();
        let c = bal.c() * &q;

        FreqResponse {
            solver: HessSolver::new(&hs.h),
            h: hs.h,
            b,
            c,
            d: sys.d().clone(),
            a_bal: bal.a().clone(),
            b_bal: bal.b().clone(),
            c_bal: bal.c().clone(),
            q,
            input_delay: sys.input_delay().to_vec(),
            output_delay: sys.output_delay().to_vec(),
            work: vec![C64::new(0.0, 0.0); sys.order()],
        }
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.h.nrows()
    }

    /// `C (sI − A)⁻¹ B + D` at a complex point, delays excluded. At a pole the entries are
    /// infinite.
    pub fn eval_rational(&mut self, s: C64) -> DMatrix<C64> {
        let (p, m, n) = (self.d.nrows(), self.d.ncols(), self.order());
        let mut g = DMatrix::from_fn(p, m, |i, j| C64::new(self.d[(i, j)], 0.0));
        if n == 0 {
            return g;
        }
        if !self.solver.factor(s) {
            g.iter_mut().for_each(|z| *z = C64::new(f64::INFINITY, 0.0));
            return g;
        }
        for j in 0..m {
            for i in 0..n {
                self.work[i] = C64::new(self.b[(i, j)], 0.0);
            }
            self.solver.solve(&mut self.work);
            for i in 0..p {
                let mut acc = C64::new(0.0, 0.0);
                for k in 0..n {
                    acc += self.work[k] * self.c[(i, k)];
                }
                g[(i, j)] += acc;
            }
        }
        g
    }

    /// Like [`eval_rational`](Self::eval_rational), but accurate to about machine precision even
    /// where `sI − A` is ill-conditioned (next to a lightly damped pole) or `C x` cancels: two
    /// steps of iterative refinement against the balanced `A` with residuals computed in
    /// compensated (twice working precision) arithmetic, and a compensated `C x`. About three
    /// times the cost of a plain evaluation; used for reported values, not inside searches.
    pub fn eval_rational_refined(&mut self, s: C64) -> DMatrix<C64> {
        self.eval_rational_checked(s).0
    }

    /// [`eval_rational_refined`](Self::eval_rational_refined), and whether the refinement
    /// converged: the last correction is below [`REFINED_TO`] of the solution. Where it is not,
    /// `sI − A` is too ill-conditioned for double precision (κ·ε is not small) and the value can
    /// be off by percent; [`eval_rational_dd`](Self::eval_rational_dd) is then the evaluation.
    pub fn eval_rational_checked(&mut self, s: C64) -> (DMatrix<C64>, bool) {
        use crate::linalg::dot2::Dot2;
        let mut converged = true;
        let (p, m, n) = (self.d.nrows(), self.d.ncols(), self.order());
        let mut g = DMatrix::from_fn(p, m, |i, j| C64::new(self.d[(i, j)], 0.0));
        if n == 0 {
            return (g, true);
        }
        if !self.solver.factor(s) {
            g.iter_mut().for_each(|z| *z = C64::new(f64::INFINITY, 0.0));
            return (g, false);
        }
        let (sr, si) = (s.re, s.im);
        let mut x = vec![C64::new(0.0, 0.0); n];
        let mut y = vec![C64::new(0.0, 0.0); n];
        for j in 0..m {
            // Residual r = b − (sI − A) x, starting from x = 0 (r = b).
            let mut r: Vec<C64> = (0..n).map(|i| C64::new(self.b_bal[(i, j)], 0.0)).collect();
            x.iter_mut().for_each(|z| *z = C64::new(0.0, 0.0));
            for step in 0..3 {
                // y = Qᵀ r, solve, x += Q y.
                for i in 0..n {
                    let mut acc = C64::new(0.0, 0.0);
                    for k in 0..n {
                        acc += r[k] * self.q[(k, i)];
                    }
                    y[i] = acc;
                }
                self.solver.solve(&mut y);
                for i in 0..n {
                    let mut acc = C64::new(0.0, 0.0);
                    for k in 0..n {
                        acc += y[k] * self.q[(i, k)];
                    }
                    x[i] += acc;
                }
                if step == 2 {
                    // ‖Q y‖ = ‖y‖: the last correction against the solution.
                    let dx = y.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
                    let xn = x.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
                    converged &= dx.is_finite() && dx <= REFINED_TO * xn;
                    break;
                }
                for i in 0..n {
                    let mut re = Dot2::default();
                    let mut im = Dot2::default();
                    re.add(self.b_bal[(i, j)], 1.0);
                    re.add(-sr, x[i].re);
                    re.add(si, x[i].im);
                    im.add(-sr, x[i].im);
                    im.add(-si, x[i].re);
                    for k in 0..n {
                        let aik = self.a_bal[(i, k)];
                        re.add(aik, x[k].re);
                        im.add(aik, x[k].im);
                    }
                    r[i] = C64::new(re.value(), im.value());
                }
            }
            for i in 0..p {
                let mut re = Dot2::default();
                let mut im = Dot2::default();
                re.add(self.d[(i, j)], 1.0);
                for k in 0..n {
                    re.add(self.c_bal[(i, k)], x[k].re);
                    im.add(self.c_bal[(i, k)], x[k].im);
                }
                g[(i, j)] = C64::new(re.value(), im.value());
            }
        }
        (g, converged)
    }

    /// `C (sI − A)⁻¹ B + D` solved in double-double on the balanced model's exact entries
    /// ([`crate::linalg::dd`]): right to about 1e-32·κ(sI − A), at `n³` double-double
    /// operations. Infinite at a pole.
    pub fn eval_rational_dd(&self, s: C64) -> DMatrix<C64> {
        crate::linalg::dd::transfer(&self.a_bal, &self.b_bal, &self.c_bal, &self.d, s)
            .unwrap_or_else(|| DMatrix::from_element(self.d.nrows(), self.d.ncols(), C64::new(f64::INFINITY, 0.0)))
    }

    /// SISO shortcut for [`eval_rational`](Self::eval_rational) (entry (0, 0)).
    pub fn eval_rational_siso(&mut self, s: C64) -> C64 {
        let n = self.order();
        let mut g = C64::new(self.d[(0, 0)], 0.0);
        if n == 0 {
            return g;
        }
        if !self.solver.solve_real_rhs(s, self.b.as_slice(), &mut self.work) {
            return C64::new(f64::INFINITY, 0.0);
        }
        for (x, c) in self.work.iter().zip(self.c.iter()) {
            g += x * c;
        }
        g
    }

    /// Frequency response at `omega` rad/s including the delays `e^{−jωτ}`.
    pub fn eval(&mut self, omega: f64) -> DMatrix<C64> {
        let mut g = self.eval_rational(C64::new(0.0, omega));
        for j in 0..g.ncols() {
            for i in 0..g.nrows() {
                let tau = self.input_delay[j] + self.output_delay[i];
                if tau != 0.0 {
                    g[(i, j)] *= C64::from_polar(1.0, -omega * tau);
                }
            }
        }
        g
    }

    /// Frequency response on a grid (rad/s), delays included.
    pub fn eval_grid(&mut self, omegas: &[f64]) -> Vec<DMatrix<C64>> {
        omegas.iter().map(|&w| self.eval(w)).collect()
    }
}

/// `n` logarithmically spaced points from `lo` to `hi` (inclusive), like `numpy.logspace` in
/// value space.
pub fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    assert!(lo > 0.0 && hi > lo && n >= 2, "log_grid needs 0 < lo < hi and n >= 2");
    let (a, b) = (lo.ln(), hi.ln());
    (0..n).map(|k| (a + (b - a) * k as f64 / (n - 1) as f64).exp()).collect()
}

/// Largest singular value of a complex matrix (absolute value for 1×1).
pub fn sigma_max(g: &DMatrix<C64>) -> f64 {
    if g.nrows() == 1 && g.ncols() == 1 {
        return g[(0, 0)].norm();
    }
    if g.is_empty() {
        return 0.0;
    }
    g.clone().singular_values().iter().fold(0.0f64, |m, &x| m.max(x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_order_response() {
        // 1/(s^2 + 2 zeta s + 1)
        let z = 0.1;
        let sys = StateSpace::siso(&[0.0, 1.0, -1.0, -2.0 * z], &[0.0, 1.0], &[1.0, 0.0], 0.0).unwrap();
        let mut fr = FreqResponse::new(&sys);
        for &w in &[0.0, 0.3, 1.0, 7.0] {
            let s = C64::new(0.0, w);
            let want = 1.0 / (s * s + 2.0 * z * s + 1.0);
            assert!((fr.eval(w)[(0, 0)] - want).norm() < 1e-13);
        }
    }

    #[test]
    fn delay_is_a_phase() {
        let sys = StateSpace::siso(&[-1.0], &[1.0], &[1.0], 0.0).unwrap().with_input_delay(vec![0.1]).unwrap();
        let g = sys.freqresp(2.0)[(0, 0)];
        let want = C64::from_polar(1.0, -0.2) / C64::new(1.0, 2.0);
        assert!((g - want).norm() < 1e-14);
    }
}
