//! Double-double arithmetic (about 32 significant digits) for the one computation that double
//! precision cannot do on an ill-conditioned realisation: solving `(sI − A) x = b` on the
//! exact `f64` entries of `A` and `b`.
//!
//! A realisation in poorly scaled coordinates (a weighted sensitivity built by feedback
//! connections, then a similarity transform of condition 1e5) can make `sI − A` so
//! ill-conditioned that every double-precision evaluation of `G(jω)` is off by percent, and
//! iterative refinement does not converge. Gaussian elimination with partial pivoting in
//! double-double is then accurate to about `1e-32·κ(sI − A)`. The H∞ norm falls back to it
//! when refinement does not converge (`norm::hinf`); it costs about `n³` double-double
//! operations per frequency, some 50 µs at n = 14.
//!
//! Written here because the crates that offer double-double (`twofloat`, `qd`) have neither
//! complex numbers nor a linear solve; the kernel is the 150 lines below. The test suite's
//! reference (`tests/it/common/dd.rs`) is a separate implementation.

use super::dot2::two_sum;
use super::C64;
use nalgebra::DMatrix;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// `a·b = p + e` exactly, by Dekker's splitting: inline arithmetic, where `f64::mul_add`
/// is a call into the runtime's `fma` on a build without the FMA target feature (it was most of
/// the time of a double-double solve). The splitting overflows beyond about 1e300; there the
/// fused multiply-add is used.
#[inline]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    const SPLIT: f64 = 134_217_729.0; // 2^27 + 1
    let p = a * b;
    if a.abs() > 1e290 || b.abs() > 1e290 {
        return (p, a.mul_add(b, -p));
    }
    let split = |x: f64| {
        let t = SPLIT * x;
        let hi = t - (t - x);
        (hi, x - hi)
    };
    let ((ah, al), (bh, bl)) = (split(a), split(b));
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

/// `hi + lo` with `|lo| ≤ ulp(hi)/2`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dd {
    hi: f64,
    lo: f64,
}

impl Dd {
    /// An exact double.
    pub fn new(x: f64) -> Dd {
        Dd { hi: x, lo: 0.0 }
    }
    fn renorm(s: f64, e: f64) -> Dd {
        let (hi, lo) = two_sum(s, e);
        Dd { hi, lo }
    }
    /// Rounded to a double.
    pub fn to_f64(self) -> f64 {
        self.hi + self.lo
    }
}

impl Add for Dd {
    type Output = Dd;
    fn add(self, o: Dd) -> Dd {
        let (s, e) = two_sum(self.hi, o.hi);
        let (t, f) = two_sum(self.lo, o.lo);
        let (s, e) = two_sum(s, e + t);
        Dd::renorm(s, e + f)
    }
}

impl Neg for Dd {
    type Output = Dd;
    fn neg(self) -> Dd {
        Dd { hi: -self.hi, lo: -self.lo }
    }
}

impl Sub for Dd {
    type Output = Dd;
    fn sub(self, o: Dd) -> Dd {
        self + -o
    }
}

impl Mul for Dd {
    type Output = Dd;
    fn mul(self, o: Dd) -> Dd {
        let (p, e) = two_prod(self.hi, o.hi);
        Dd::renorm(p, e + (self.hi * o.lo + self.lo * o.hi))
    }
}

impl Div for Dd {
    type Output = Dd;
    /// Two Newton corrections of the double quotient.
    fn div(self, o: Dd) -> Dd {
        let q1 = self.hi / o.hi;
        let r = self - o * Dd::new(q1);
        let q2 = r.hi / o.hi;
        let r = r - o * Dd::new(q2);
        let q3 = r.hi / o.hi;
        Dd::renorm(q1, q2) + Dd::new(q3)
    }
}

/// A complex double-double.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Cdd {
    re: Dd,
    im: Dd,
}

impl Cdd {
    /// An exact complex double.
    pub fn new(z: C64) -> Cdd {
        Cdd { re: Dd::new(z.re), im: Dd::new(z.im) }
    }
    /// The leading parts' modulus: enough to choose a pivot.
    fn mag(self) -> f64 {
        self.re.hi.hypot(self.im.hi)
    }
    /// Rounded to a complex double.
    pub fn to_c64(self) -> C64 {
        C64::new(self.re.to_f64(), self.im.to_f64())
    }
}

impl Add for Cdd {
    type Output = Cdd;
    fn add(self, o: Cdd) -> Cdd {
        Cdd { re: self.re + o.re, im: self.im + o.im }
    }
}

impl Sub for Cdd {
    type Output = Cdd;
    fn sub(self, o: Cdd) -> Cdd {
        Cdd { re: self.re - o.re, im: self.im - o.im }
    }
}

impl Mul for Cdd {
    type Output = Cdd;
    fn mul(self, o: Cdd) -> Cdd {
        Cdd { re: self.re * o.re - self.im * o.im, im: self.re * o.im + self.im * o.re }
    }
}

impl Div for Cdd {
    type Output = Cdd;
    fn div(self, o: Cdd) -> Cdd {
        let den = o.re * o.re + o.im * o.im;
        Cdd { re: (self.re * o.re + self.im * o.im) / den, im: (self.im * o.re - self.re * o.im) / den }
    }
}

/// `C (sI − A)⁻¹ B + D`, every operation in double-double on the exact entries, rounded to
/// complex doubles at the end; `None` where `sI − A` is singular to double-double precision.
pub fn transfer(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    d: &DMatrix<f64>,
    s: C64,
) -> Option<DMatrix<C64>> {
    let (n, m, p) = (a.nrows(), b.ncols(), c.nrows());
    // [sI − A | B], row-major, eliminated once for every column of B.
    let w = n + m;
    let mut aug = vec![Cdd::default(); n * w];
    for i in 0..n {
        for j in 0..n {
            let diag = if i == j { s } else { C64::new(0.0, 0.0) };
            aug[i * w + j] = Cdd { re: Dd::new(diag.re) - Dd::new(a[(i, j)]), im: Dd::new(diag.im) };
        }
        for j in 0..m {
            aug[i * w + n + j] = Cdd::new(C64::new(b[(i, j)], 0.0));
        }
    }
    let scale = aug.iter().map(|z| z.mag()).fold(0.0, f64::max);
    for k in 0..n {
        let piv = (k..n).max_by(|&x, &y| aug[x * w + k].mag().total_cmp(&aug[y * w + k].mag()))?;
        if !(aug[piv * w + k].mag() > 1e-30 * scale) {
            return None;
        }
        if piv != k {
            for j in 0..w {
                aug.swap(k * w + j, piv * w + j);
            }
        }
        let pk = aug[k * w + k];
        for i in k + 1..n {
            let f = aug[i * w + k] / pk;
            if f.mag() == 0.0 {
                continue;
            }
            for j in k + 1..w {
                let t = f * aug[k * w + j];
                aug[i * w + j] = aug[i * w + j] - t;
            }
        }
    }
    let mut g = DMatrix::from_element(p, m, C64::new(0.0, 0.0));
    let mut x = vec![Cdd::default(); n];
    for col in 0..m {
        for i in (0..n).rev() {
            let mut acc = aug[i * w + n + col];
            for j in i + 1..n {
                acc = acc - aug[i * w + j] * x[j];
            }
            x[i] = acc / aug[i * w + i];
        }
        for r in 0..p {
            let mut acc = Cdd::new(C64::new(d[(r, col)], 0.0));
            for j in 0..n {
                acc = acc + Cdd::new(C64::new(c[(r, j)], 0.0)) * x[j];
            }
            g[(r, col)] = acc.to_c64();
        }
    }
    Some(g)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dekker_s_product_is_exact() {
        for &(a, b) in &[(0.1, 0.3), (1.0 + 2f64.powi(-30), 1.0 - 2f64.powi(-31)), (-3.7e100, 2.2e-90), (1e295, 3.0)] {
            let (p, e) = two_prod(a, b);
            assert_eq!((p, e), (a * b, a.mul_add(b, -(a * b))), "{a} × {b}");
        }
    }

    #[test]
    fn arithmetic_carries_the_low_part() {
        // (1 + 2⁻⁶⁰) − 1 is 2⁻⁶⁰ in double-double, 0 in double.
        let tiny = 2f64.powi(-60);
        let x = Dd::new(1.0) + Dd::new(tiny) - Dd::new(1.0);
        assert_eq!(x.to_f64(), tiny);
        // 1/3·3 = 1 to 32 digits.
        let third = Dd::new(1.0) / Dd::new(3.0);
        let one = third * Dd::new(3.0) - Dd::new(1.0);
        assert!(one.to_f64().abs() < 1e-31, "{one:?}");
    }

    #[test]
    fn solves_a_system_double_precision_cannot() {
        // The symmetric Pascal matrix P (entries C(i+j, i), integers, determinant 1) of order 14
        // has condition about 1e15: with sI − A = P at s = 0 and b = P·x for x = (1, −1, 1, …),
        // every entry exact, the solve must return x. An LU in double misses by far more.
        let n = 14;
        let binom = |k: usize, r: usize| (0..r).fold(1.0f64, |acc, i| acc * (k - i) as f64 / (i + 1) as f64).round();
        let p = DMatrix::from_fn(n, n, |i, j| binom(i + j, i));
        let x: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let b = DMatrix::from_fn(n, 1, |i, _| (0..n).map(|j| p[(i, j)] * x[j]).sum::<f64>());
        let a = -&p;
        let d = DMatrix::zeros(1, 1);
        let mut worst: f64 = 0.0;
        for (k, &xk) in x.iter().enumerate() {
            let c = DMatrix::from_fn(1, n, |_, j| if j == k { 1.0 } else { 0.0 });
            let g = transfer(&a, &b, &c, &d, C64::new(0.0, 0.0)).unwrap()[(0, 0)];
            worst = worst.max((g - xk).norm());
        }
        assert!(worst < 1e-12, "{worst}");
        let lu = p.clone().lu().solve(&b).unwrap();
        let double = (0..n).map(|i| (lu[(i, 0)] - x[i]).abs()).fold(0.0, f64::max);
        assert!(double > 1e3 * worst.max(1e-16), "double precision got {double}: the test needs a harder matrix");
        // A singular sI − A.
        let z = DMatrix::zeros(1, 1);
        assert!(transfer(
            &z,
            &DMatrix::from_element(1, 1, 1.0),
            &DMatrix::from_element(1, 1, 1.0),
            &d,
            C64::new(0.0, 0.0)
        )
        .is_none());
    }
}
