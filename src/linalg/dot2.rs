//! Compensated dot products (Ogita, Rump & Oishi 2005, "Dot2"): the result is as accurate as if
//! computed in twice the working precision, then rounded.
//!
//! No crate provides a compensated dot product for `f64` slices; it serves the refined
//! frequency-response evaluations of the H∞ certificate.

/// `a·b = p + e` exactly.
#[inline]
pub fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// `a + b = s + e` exactly (Knuth's TwoSum).
#[inline]
pub fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let z = s - a;
    (s, (a - (s - z)) + (b - z))
}

/// Accumulator for a compensated sum of products.
#[derive(Clone, Copy, Debug, Default)]
pub struct Dot2 {
    p: f64,
    s: f64,
}

impl Dot2 {
    /// Adds `a·b`.
    #[inline]
    pub fn add(&mut self, a: f64, b: f64) {
        let (h, r) = two_prod(a, b);
        let (p, q) = two_sum(self.p, h);
        self.p = p;
        self.s += q + r;
    }
    /// The rounded result.
    #[inline]
    pub fn value(self) -> f64 {
        self.p + self.s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beats_naive_summation_on_cancellation() {
        let x = [1e16, 1.0, -1e16, 1.0];
        let y = [1.0, 1.0, 1.0, 1.0];
        let mut d = Dot2::default();
        for (a, b) in x.iter().zip(&y) {
            d.add(*a, *b);
        }
        assert_eq!(d.value(), 2.0);
    }
}
