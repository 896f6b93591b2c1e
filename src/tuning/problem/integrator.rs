//! Stability with an integral gain too small for the eigenvalues to resolve its pole.
//!
//! With the cascade's `K_I` tiny (1e-320 … 1e-12), the integrator's closed-loop pole sits at
//! about `−K_I/K_P`, far inside the eigenvalue solver's resolution of the origin, and the
//! Hamiltonian test cannot tell its side of the axis. The closed loop's `A` is affine in `K_I`
//! (the gain scales the integrator state's output only): `A(K_I) = A₀ + K_I A₁`, with `A₀`
//! having a simple eigenvalue 0 (the integrator, unobservable at `K_I = 0`). First-order
//! perturbation gives that pole as `K_I μ + O(K_I²)`, `μ = wᵀA₁v / wᵀv` (`v`, `w` the right and
//! left null vectors of `A₀`), computed without cancellation; the other poles are those of the
//! `K_I = 0` loop, moved by `O(K_I ‖A₁‖)`. The loop is certified stable when `μ < 0`, the
//! `K_I = 0` loop is certified stable with margin `σ₀`, and `K_I` is small enough that neither
//! the moved poles nor the second-order term can cross the axis (factors of 1e6 and 1e3 of
//! headroom over the first-order bounds). Its norms are then the `K_I = 0` loop's, their limit
//! as `K_I → 0⁺`.

use super::{Norms, Problem};
use crate::arch::Arch;
use crate::error::Result;
use nalgebra::DMatrix;

impl Problem {
    /// The certified norms of a cascade loop whose `K_I` is too small to resolve, or `None`
    /// when the certificate does not apply (see the module documentation).
    pub(super) fn tiny_integrator_norms(&self, gains: &[f64; 4]) -> Result<Option<Norms>> {
        let ki = gains[1];
        if self.law.arch != Arch::Cascade || !(ki > 0.0) || self.is_measured() {
            return Ok(None);
        }
        let with = |v: f64| {
            let mut g = *gains;
            g[1] = v;
            g
        };
        let (a1, a2) = (self.closed_loop(&with(1.0))?.a().clone(), self.closed_loop(&with(2.0))?.a().clone());
        if a1.shape() != a2.shape() {
            return Ok(None);
        }
        let a0: DMatrix<f64> = &a1 * 2.0 - &a2;
        let d: DMatrix<f64> = &a2 - &a1;
        let null = |m: &DMatrix<f64>| {
            let svd = m.clone().svd(true, true);
            let k = (0..svd.singular_values.len())
                .min_by(|&i, &j| svd.singular_values[i].total_cmp(&svd.singular_values[j]))?;
            let scale = svd.singular_values.max().max(1e-300);
            // A simple eigenvalue 0: one singular value at rounding level, the others clear.
            let second = (0..svd.singular_values.len())
                .filter(|&i| i != k)
                .map(|i| svd.singular_values[i])
                .fold(f64::INFINITY, f64::min);
            if svd.singular_values[k] > 1e-10 * scale || second < 1e-6 * scale {
                return None;
            }
            svd.v_t.as_ref().map(|vt| vt.row(k).transpose())
        };
        let (Some(v), Some(w)) = (null(&a0), null(&a0.transpose())) else {
            return Ok(None);
        };
        let wv = w.dot(&v);
        if wv.abs() < 1e-8 {
            return Ok(None);
        }
        let mu = w.dot(&(&d * &v)) / wv;
        let zero = self.norms(&with(0.0), &[], &[])?;
        if !(mu < 0.0) || !zero.stable {
            return Ok(None);
        }
        let margin = self.loop_poles(&with(0.0))?.iter().map(|p| -p.re).fold(f64::INFINITY, f64::min);
        let dn = d.norm();
        if !(margin > 0.0) || ki * dn * 1e6 > margin || ki * dn * dn * 1e3 > mu.abs() * margin {
            return Ok(None);
        }
        Ok(Some(zero))
    }
}
