//! Discrete-time (z-domain) models converted to the continuous plant their zero-order-hold
//! sampling reproduces exactly (the inverse of MATLAB's `c2d(·, 'zoh')`, `d2c` with `'zoh'`).
//!
//! `G(z) = z^{−d} (D + Σ rᵢ/(z − pᵢ))` with distinct poles `pᵢ ≠ 0` is the ZOH equivalent of
//! `G(s) = e^{−s dT} (D + Σ cᵢ/(s − aᵢ))` with `aᵢ = ln(pᵢ)/T` and `cᵢ = rᵢ aᵢ/(pᵢ − 1)`
//! (`cᵢ = rᵢ/T` for `pᵢ = 1`): the ZOH equivalent of `c/(s − a)` is
//! `c (e^{aT} − 1)/a · 1/(z − e^{aT})`. Poles at `z = 0` are whole samples of delay. The
//! conversion is refused where no real rational continuous model exists, with the reason:
//! a real pole on the negative real axis (it alternates sign each sample), a pole at `z = 0`
//! that is not a pure delay (an FIR part), or repeated poles (not implemented: their Jordan
//! blocks need a matrix logarithm).

use super::poly;
use super::TransferFunction;
use crate::error::{Error, Result};
use crate::linalg::C64;

/// The largest relative error of a continuous pole, under a rounding of the z-domain
/// coefficients in their last bit, that a conversion accepts.
pub const MAX_POLE_ERROR: f64 = 1e-4;

/// The continuous model of a z-domain transfer function `num(z)/den(z)` (descending powers of
/// `z`) sampled with a zero-order hold every `ts` seconds.
pub fn d2c_zoh(num: &[f64], den: &[f64], ts: f64) -> Result<TransferFunction> {
    if !(ts.is_finite() && ts > 0.0) {
        return Err(Error::InvalidArgument(format!("sample time {ts} s must be > 0")));
    }
    let mut num = poly::trim(num);
    let mut den = poly::trim(den);
    if den.iter().all(|&x| x == 0.0) {
        return Err(Error::InvalidArgument("the denominator is zero".into()));
    }
    // Common factors z cancel; the rest of den's factors z are whole samples of delay.
    while num.len() > 1 && den.len() > 1 && num.last() == Some(&0.0) && den.last() == Some(&0.0) {
        num.pop();
        den.pop();
    }
    let mut d = 0usize;
    while den.len() > 1 && den.last() == Some(&0.0) {
        den.pop();
        d += 1;
    }
    if num.iter().all(|&x| x == 0.0) {
        return TransferFunction::new(vec![0.0], vec![1.0]);
    }
    if poly::degree(&num) > poly::degree(&den) {
        return Err(Error::InvalidArgument(format!(
            "the z-domain model is improper (numerator degree {} > denominator degree {} after taking out {d} sample(s) \
             of delay): it has an FIR part, which no rational continuous model with a delay reproduces",
            poly::degree(&num),
            poly::degree(&den)
        )));
    }
    let lead = den[0];
    let (num, den): (Vec<f64>, Vec<f64>) =
        (num.iter().map(|x| x / lead).collect(), den.iter().map(|x| x / lead).collect());
    let n = poly::degree(&den);
    let feedthrough = if poly::degree(&num) == n { num[0] } else { 0.0 };
    let poles = poly::roots(&den)?;
    for (i, p) in poles.iter().enumerate() {
        if p.im.abs() <= 1e-12 * p.norm() && p.re < 0.0 {
            return Err(Error::InvalidArgument(format!(
                "the pole at z = {} lies on the negative real axis: it alternates sign every sample, and no real \
                 continuous model sampled with a hold has it",
                crate::fmt_short(p.re, 6)
            )));
        }
        for q in &poles[..i] {
            if (p - q).norm() <= 1e-6 * p.norm().max(1.0) {
                return Err(Error::InvalidArgument(format!(
                    "repeated poles near z = {}: converting them is not implemented",
                    crate::fmt_short(p.re, 6)
                )));
            }
        }
    }
    // The poles near z = 1 of a short sample time are ill-determined by the coefficients: a
    // rounding of each coefficient in its last bit moves a root by
    // δp ≈ ε Σ|dₖ||p|^{n−k}/|den'(p)|, and the continuous pole a = ln(p)/T by δp/(|p| T).
    // Beyond MAX_POLE_ERROR of |a| the model is not the file's to that precision: refused.
    let scale_den: Vec<f64> = den.iter().map(|c| c.abs()).collect();
    for &p in &poles {
        if (p - 1.0).norm() <= 1e-12 {
            continue;
        }
        let a = p.ln() / ts;
        let spread = poly::eval(&scale_den, C64::new(p.norm(), 0.0)).re;
        let dp = 4.0 * f64::EPSILON * spread / poly::eval_derivative(&den, p).norm();
        let rel = dp / (p.norm() * ts * a.norm());
        if !(rel <= MAX_POLE_ERROR) {
            return Err(Error::InvalidArgument(format!(
                "ts = {ts} s is too short for z-domain coefficients: the pole at z = {} (s = {} rad/s) moves by {:.1e} \
                 of itself when the coefficients are rounded in their last digit, so the file does not determine the \
                 model; give it in s (without ts), or at the sample time it was identified at",
                crate::fmt_short(p.re, 12),
                crate::fmt_short(a.re, 6),
                rel
            )));
        }
    }
    // Residues of (num − D den)/den.
    let strict = poly::add(&num, &poly::scale(&den, -feedthrough));
    let a: Vec<C64> = poles.iter().map(|p| p.ln() / ts).collect();
    let c: Vec<C64> = poles
        .iter()
        .zip(&a)
        .map(|(&p, &ai)| {
            let r = poly::eval(&strict, p) / poly::eval_derivative(&den, p);
            if (p - 1.0).norm() <= 1e-12 {
                r / ts
            } else {
                r * ai / (p - 1.0)
            }
        })
        .collect();
    // G(s) = D + Σ cᵢ/(s − aᵢ) as one fraction.
    let den_c = complex_from_roots(&a);
    let mut num_c: Vec<C64> = den_c.iter().map(|x| x * feedthrough).collect();
    for i in 0..a.len() {
        let others: Vec<C64> = a.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, &x)| x).collect();
        let term = complex_from_roots(&others);
        let off = num_c.len() - term.len();
        for (k, t) in term.iter().enumerate() {
            num_c[off + k] += t * c[i];
        }
    }
    let real = |v: &[C64], what: &str| -> Result<Vec<f64>> {
        let scale = v.iter().map(|x| x.norm()).fold(0.0, f64::max).max(1e-300);
        if v.iter().any(|x| x.im.abs() > 1e-8 * scale) {
            return Err(Error::InvalidArgument(format!(
                "the converted {what} is not real (complex poles without their conjugates)"
            )));
        }
        Ok(v.iter().map(|x| x.re).collect())
    };
    TransferFunction::new(real(&num_c, "numerator")?, real(&den_c, "denominator")?)?.with_delay(d as f64 * ts)
}

/// `Π (s − rᵢ)`, descending powers, complex coefficients.
fn complex_from_roots(roots: &[C64]) -> Vec<C64> {
    let mut p = vec![C64::new(1.0, 0.0)];
    for &r in roots {
        let mut next = vec![C64::new(0.0, 0.0); p.len() + 1];
        for (k, &c) in p.iter().enumerate() {
            next[k] += c;
            next[k + 1] -= c * r;
        }
        p = next;
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// ZOH discretisation by the matrix exponential of `[[A, B], [0, 0]] T` (independent of the
    /// partial fractions above), as `(num, den)` in z.
    fn c2d(g: &TransferFunction, ts: f64) -> (Vec<f64>, Vec<f64>) {
        let ss = g.to_ss();
        let n = ss.order();
        let mut m = DMatrix::zeros(n + 1, n + 1);
        m.view_mut((0, 0), (n, n)).copy_from(&(ss.a() * ts));
        m.view_mut((0, n), (n, 1)).copy_from(&(ss.b() * ts));
        let e = m.exp();
        let phi = e.view((0, 0), (n, n)).into_owned();
        let gam = e.view((0, n), (n, 1)).into_owned();
        // G(z) = C (zI − Φ)⁻¹ Γ + D: den = det(zI − Φ), num from values at n + 1 points.
        let poles = crate::linalg::eigenvalues(&phi).unwrap();
        let den = poly::from_roots(&poles);
        let pts: Vec<C64> = (0..=n).map(|k| C64::from_polar(1.3, 0.7 + k as f64)).collect();
        let vals: Vec<C64> = pts
            .iter()
            .map(|&z| {
                let mut mz = DMatrix::<C64>::from_fn(n, n, |i, j| C64::new(-phi[(i, j)], 0.0));
                for i in 0..n {
                    mz[(i, i)] += z;
                }
                let x = mz.lu().solve(&gam.map(|v| C64::new(v, 0.0))).unwrap();
                let cx: C64 = (0..n).map(|i| x[i] * ss.c()[(0, i)]).sum();
                (cx + ss.d()[(0, 0)]) * poly::eval(&den, z)
            })
            .collect();
        // Solve the Vandermonde system for num's n + 1 coefficients.
        let v = DMatrix::<C64>::from_fn(n + 1, n + 1, |i, j| pts[i].powi((n - j) as i32));
        let coef = v.lu().solve(&nalgebra::DVector::from_vec(vals)).unwrap();
        (coef.iter().map(|c| c.re).collect(), den)
    }

    #[test]
    fn round_trip_through_the_matrix_exponential() {
        let plants = [
            TransferFunction::new(vec![9216.69, 23244.8], vec![1.0, 20.8856, 110.458, 860.449]).unwrap(),
            TransferFunction::new(vec![1.0, 2.0], vec![1.0, 0.3, 400.0]).unwrap(),
            TransferFunction::new(vec![50.0], vec![1.0, 50.0]).unwrap(),
            TransferFunction::new(vec![2.0, 3.0], vec![1.0, 4.0]).unwrap(),
        ];
        for g in &plants {
            for ts in [0.0025, 0.001, 0.01] {
                let (nz, dz) = c2d(g, ts);
                let back = d2c_zoh(&nz, &dz, ts).unwrap();
                for w in [0.5, 5.0, 50.0, 300.0] {
                    let (a, b) = (back.freqresp(w), g.freqresp(w));
                    assert!((a - b).norm() <= 1e-7 * b.norm(), "{g:?} ts {ts} ω {w}: {a} vs {b}");
                }
            }
        }
    }

    /// Issue 22: at ts = 1 µs the poles of a rate-loop model sit within 1e-4 of z = 1, where
    /// double-precision coefficients no longer determine them; the conversion said nothing and
    /// gave J_S 1.181 for 1.080. Now refused with the reason; at 2.5 ms and 0.1 ms it is exact.
    #[test]
    fn regression_too_short_a_sample_time_is_refused() {
        let g = TransferFunction::new(vec![9216.69, 23244.8], vec![1.0, 20.8856, 110.458, 860.449]).unwrap();
        for ts in [0.0025, 1e-4] {
            let (nz, dz) = c2d(&g, ts);
            let back = d2c_zoh(&nz, &dz, ts).unwrap();
            for w in [1.0, 10.0, 100.0] {
                assert!((back.freqresp(w) - g.freqresp(w)).norm() <= 1e-5 * g.freqresp(w).norm(), "ts {ts}");
            }
        }
        let (nz, dz) = c2d(&g, 1e-6);
        let e = d2c_zoh(&nz, &dz, 1e-6).unwrap_err().to_string();
        assert!(e.contains("too short") && e.contains("give it in s"), "{e}");
    }

    #[test]
    fn poles_at_zero_are_delay_and_the_rest_is_refused_with_a_reason() {
        // z⁻² · 0.1/(z − 0.9): two samples of delay.
        let g = d2c_zoh(&[0.1], &[1.0, -0.9, 0.0, 0.0], 0.005).unwrap();
        assert!((g.delay() - 0.01).abs() < 1e-15);
        let pole = g.poles().unwrap()[0];
        assert!((pole.re - 0.9f64.ln() / 0.005).abs() < 1e-9);
        // An integrator: 1/(z − 1) ↔ (1/T)/s.
        let i = d2c_zoh(&[1.0], &[1.0, -1.0], 0.01).unwrap();
        assert!((i.freqresp(2.0) - C64::new(0.0, -50.0)).norm() < 1e-9);
        for (num, den, want) in [
            (vec![1.0], vec![1.0, 0.5], "negative real axis"),
            (vec![1.0], vec![1.0, -1.0, 0.25], "repeated poles"),
            (vec![1.0, 0.5, 0.0], vec![1.0, 0.0, 0.0, 0.0], "FIR"),
        ] {
            let e = d2c_zoh(&num, &den, 0.01).unwrap_err().to_string();
            assert!(e.contains(want), "{num:?}/{den:?}: {e}");
        }
    }
}
