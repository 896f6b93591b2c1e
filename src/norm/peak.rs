//! Local maximisation of a gain curve `f(ω)` in `u = ln ω` (bracketing, then Brent's method).
//!
//! Hand-written because argmin's `BrentOpt` needs a `CostFunction` type and an `Executor` per
//! call and a bracket the caller does not have, on a hot path run thousands of times per tune;
//! this one brackets first and works on a closure.

/// Refines a local maximum of `f` near `omega0 > 0`.
///
/// `width` is the relative width of the peak to expect (for a resonance, its damping ratio);
/// the bracket starts at `ω₀·e^{±width}` and grows until it encloses a maximum. Brent's
/// parabolic/golden-section search then shrinks it to a tolerance proportional to that width,
/// so that the value is accurate to machine precision even for very sharp peaks. Returns
/// `(ω, f(ω), evaluations)`; when the climb runs to `ω → 0` or `ω → ∞` it returns the best point
/// seen.
pub fn refine_peak(f: impl FnMut(f64) -> f64, omega0: f64, width: f64) -> (f64, f64, usize) {
    refine_peak_tol(f, omega0, width, 1e-8)
}

/// [`refine_peak`] with the final bracket `rel_tol` times the initial one.
pub fn refine_peak_tol(mut f: impl FnMut(f64) -> f64, omega0: f64, width: f64, rel_tol: f64) -> (f64, f64, usize) {
    let mut evals = 0usize;
    let mut g = |u: f64| {
        evals += 1;
        let v = f(u.exp());
        if v.is_nan() {
            f64::NEG_INFINITY
        } else {
            v
        }
    };
    let h0 = width.clamp(1e-12, 1.0);
    let u0 = omega0.ln();
    let f0 = g(u0);
    let (mut a, mut b, mut c) = (u0 - h0, u0, u0 + h0);
    let (mut fa, mut fb, mut fc) = (g(a), f0, g(c));
    // Climb until fb >= fa and fb >= fc.
    let mut h = h0;
    let mut steps = 0;
    while !(fb >= fa && fb >= fc) {
        steps += 1;
        if steps > 80 || b.abs() > 700.0 {
            let (bu, bf) = [(a, fa), (b, fb), (c, fc)].into_iter().fold((b, fb), |m, x| if x.1 > m.1 { x } else { m });
            return (bu.exp(), bf, evals);
        }
        h *= 2.0;
        if fc > fa {
            a = b;
            fa = fb;
            b = c;
            fb = fc;
            c = b + h;
            fc = g(c);
        } else {
            c = b;
            fc = fb;
            b = a;
            fb = fa;
            a = b - h;
            fa = g(a);
        }
    }
    let tol = rel_tol * (c - a);
    let (u, v) = brent_max(&mut g, a, b, c, fb, tol);
    (u.exp(), v, evals)
}

/// Brent's method (Numerical Recipes `brent`, for a maximum) on the bracket `a < b < c`.
fn brent_max(g: &mut impl FnMut(f64) -> f64, a: f64, b: f64, c: f64, fb: f64, tol_abs: f64) -> (f64, f64) {
    const CGOLD: f64 = 0.381_966_011_250_105_1;
    let (mut lo, mut hi) = (a.min(c), a.max(c));
    let (mut x, mut w, mut v) = (b, b, b);
    // Work with -f so that the textbook minimisation applies.
    let (mut fx, mut fw, mut fv) = (-fb, -fb, -fb);
    let mut d: f64 = 0.0;
    let mut e: f64 = 0.0;
    for _ in 0..200 {
        let xm = 0.5 * (lo + hi);
        let tol1 = 1e-12 * x.abs() + tol_abs;
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (hi - lo) {
            break;
        }
        if e.abs() > tol1 {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let etemp = e;
            e = d;
            if p.abs() >= (0.5 * q * etemp).abs() || p <= q * (lo - x) || p >= q * (hi - x) {
                e = if x >= xm { lo - x } else { hi - x };
                d = CGOLD * e;
            } else {
                d = p / q;
                let u = x + d;
                if u - lo < tol2 || hi - u < tol2 {
                    d = tol1.copysign(xm - x);
                }
            }
        } else {
            e = if x >= xm { lo - x } else { hi - x };
            d = CGOLD * e;
        }
        let u = if d.abs() >= tol1 { x + d } else { x + tol1.copysign(d) };
        let fu = -g(u);
        if fu <= fx {
            if u >= x {
                lo = x;
            } else {
                hi = x;
            }
            v = w;
            w = x;
            x = u;
            fv = fw;
            fw = fx;
            fx = fu;
        } else {
            if u < x {
                lo = u;
            } else {
                hi = u;
            }
            if fu <= fw || w == x {
                v = w;
                w = u;
                fv = fw;
                fw = fu;
            } else if fu <= fv || v == x || v == w {
                v = u;
                fv = fu;
            }
        }
    }
    (x, -fx)
}

/// The peak of `|k Π(jω − zᵢ)/Π(jω − pᵢ)|` (a stable SISO zero–pole–gain model), evaluated in
/// product form, which is accurate to a few roundoffs at every `ω`, also inside a cluster of
/// lightly damped poles where any realisation's frequency response is not. A dense check, not
/// a certificate: a logarithmic grid, and around every pole its own frequency ± multiples of
/// its damping; the best few are refined. Returns `(value, ω)`.
pub fn zpk_peak(gain: f64, zeros: &[crate::linalg::C64], poles: &[crate::linalg::C64], hints: &[f64]) -> (f64, f64) {
    let mag = |w: f64| {
        let s = crate::linalg::C64::new(0.0, w);
        let mut v = gain.abs();
        for z in zeros {
            v *= (s - z).norm();
        }
        for p in poles {
            v /= (s - p).norm();
        }
        if v.is_nan() {
            0.0
        } else {
            v
        }
    };
    peak_near_poles(mag, zeros, poles, hints)
}

/// The peak of `|num(jω)/den(jω)|` for polynomial coefficients (descending powers), each
/// polynomial evaluated by compensated Horner ([`horner_jw`]): as accurate as twice the working
/// precision allows, so the value is the file's model's, also where the coefficients place a
/// cluster of poles only roughly and a realisation of them is off. `poles` (approximate, e.g.
/// the roots of `den`) only place the candidates. A dense check, not a certificate. Returns
/// `(value, ω)`.
pub fn tf_peak(num: &[f64], den: &[f64], poles: &[crate::linalg::C64], hints: &[f64]) -> (f64, f64) {
    let mag = |w: f64| {
        let v = horner_jw(num, w).norm() / horner_jw(den, w).norm();
        if v.is_nan() {
            0.0
        } else {
            v
        }
    };
    peak_near_poles(mag, &[], poles, hints)
}

/// `p(jω)` for real coefficients `c` in descending powers, by compensated Horner (Graillat,
/// Langlois & Louvet 2005) on the even and odd parts: `p(jω) = E(−ω²) + jω O(−ω²)`. The result
/// is as accurate as if computed in twice the working precision, then rounded.
pub fn horner_jw(c: &[f64], w: f64) -> crate::linalg::C64 {
    use crate::linalg::dot2::{two_prod, two_sum};
    let x = -w * w;
    // x itself carries a rounding error: keep it as x + dx.
    let dx = (-w).mul_add(w, -x);
    // Compensated Horner of the coefficients of degree ≡ parity (mod 2), highest first.
    let horner = |parity: usize| {
        let n = c.len();
        let mut s = 0.0f64;
        let mut err = 0.0f64;
        for (k, &a) in c.iter().enumerate() {
            let degree = n - 1 - k;
            if degree % 2 != parity {
                continue;
            }
            let (p, pe) = two_prod(s, x);
            let (t, te) = two_sum(p, a);
            err = err * x + s * dx + pe + te;
            s = t;
        }
        s + err
    };
    crate::linalg::C64::new(horner(0), w * horner(1))
}

/// The peak of `mag` over the frequency axis: candidates on a logarithmic grid over the poles'
/// and zeros' span (three decades beyond), around every pole its own frequency ± multiples of
/// its damping, and `hints`; the best few are refined. Returns `(value, ω)`.
fn peak_near_poles(
    mag: impl Fn(f64) -> f64,
    zeros: &[crate::linalg::C64],
    poles: &[crate::linalg::C64],
    hints: &[f64],
) -> (f64, f64) {
    let mut cand: Vec<f64> = vec![0.0];
    let scale = poles.iter().chain(zeros).map(|p| p.norm()).filter(|w| *w > 0.0);
    let (lo, hi) = scale.fold((f64::INFINITY, 0.0f64), |(a, b), w| (a.min(w), b.max(w)));
    let (lo, hi) = if lo.is_finite() { (lo * 1e-3, hi * 1e3) } else { (1e-3, 1e3) };
    cand.extend((0..=2000).map(|i| lo * (hi / lo).powf(i as f64 / 2000.0)));
    for p in poles.iter().filter(|p| p.im > 0.0) {
        let d = p.re.abs().max(p.norm() * 1e-15);
        cand.extend((-40..=40).map(|k| p.im + k as f64 * 0.25 * d).filter(|w| *w > 0.0));
    }
    cand.extend(hints.iter().copied().filter(|w| w.is_finite() && *w >= 0.0));
    let mut vals: Vec<(f64, f64)> = cand.iter().map(|&w| (mag(w), w)).collect();
    vals.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut best = vals[0];
    for &(v, w) in vals.iter().take(8).filter(|(_, w)| *w > 0.0) {
        // The relative width to expect: the nearest pole's damping relative to its frequency.
        let width = poles
            .iter()
            .map(|p| (p.re.abs() / p.norm().max(1e-300), (p.im.abs() - w).abs()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0.1, |x| x.0.clamp(1e-15, 0.1));
        let (wr, vr, _) = refine_peak_tol(&mag, w, width, 1e-10);
        for c in [(v, w), (vr, wr)] {
            if c.0 > best.0 {
                best = c;
            }
        }
    }
    (best.0, best.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compensated_horner_is_exact_where_plain_horner_cancels() {
        use crate::linalg::C64;
        // (s² + 1)³ at ω = 1 + 1e-6: the polynomial is about −(2e-6)³ = −8e-18 while its terms
        // are of order 20; plain Horner in f64 returns cancellation noise, the compensated one
        // the value to a few digits.
        let c = [1.0, 0.0, 3.0, 0.0, 3.0, 0.0, 1.0];
        let w = 1.0 + 1e-6;
        // (1 − ω²)³ = −((ω − 1)(ω + 1))³: ω − 1 is exact (Sterbenz), so this is right to 1e-15.
        let exact = -((w - 1.0) * (w + 1.0f64)).powi(3);
        let v = horner_jw(&c, w);
        assert!(v.im == 0.0);
        assert!((v.re - exact).abs() < 1e-3 * exact.abs(), "{} vs {exact}", v.re);
        let plain = c.iter().fold(C64::new(0.0, 0.0), |a, &x| a * C64::new(0.0, w) + x);
        assert!((plain.re - exact).abs() > 1e-2 * exact.abs(), "plain Horner was accurate: {}", plain.re);
    }

    #[test]
    fn sharp_resonance_peak_value_to_machine_precision() {
        for &zeta in &[0.3, 1e-2, 1e-4, 1e-6] {
            let f = |w: f64| 1.0 / ((1.0 - w * w).powi(2) + (2.0 * zeta * w).powi(2)).sqrt();
            let want = 1.0 / (2.0 * zeta * (1.0f64 - zeta * zeta).sqrt());
            let (w, v, _) = refine_peak(f, 1.0 + 3.0 * zeta, zeta);
            assert!((v - want).abs() <= 1e-13 * want, "zeta {zeta}: {v} vs {want}");
            assert!((w - (1.0 - 2.0 * zeta * zeta).sqrt()).abs() < 1e-6 * zeta.max(1e-3));
        }
    }
}
