//! Double-double (about 32 significant digits) evaluation of `σ_max(G(jω))` for SISO models:
//! an independent reference for the H∞ tests. `(jωI − A) x = b` is solved by Gaussian
//! elimination with partial pivoting entirely in double-double arithmetic on the exact f64
//! entries of the realisation, so the result is accurate to about 1e-32·κ(jωI − A) — far below
//! the 1e-9 the tests ask for, even for cond(A) ~ 1e15 — and shares no code with attune.
#![allow(dead_code)]

use attune::lti::StateSpace;

#[derive(Clone, Copy, Debug, Default)]
pub struct Dd(pub f64, pub f64);

fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

impl Dd {
    pub fn from(x: f64) -> Dd {
        Dd(x, 0.0)
    }
    pub fn add(self, o: Dd) -> Dd {
        let (s, e) = two_sum(self.0, o.0);
        let e = e + self.1 + o.1;
        let (h, l) = two_sum(s, e);
        Dd(h, l)
    }
    pub fn neg(self) -> Dd {
        Dd(-self.0, -self.1)
    }
    pub fn sub(self, o: Dd) -> Dd {
        self.add(o.neg())
    }
    pub fn mul(self, o: Dd) -> Dd {
        let (p, e) = two_prod(self.0, o.0);
        let e = e + (self.0 * o.1 + self.1 * o.0);
        let (h, l) = two_sum(p, e);
        Dd(h, l)
    }
    pub fn div(self, o: Dd) -> Dd {
        let q1 = self.0 / o.0;
        let r = self.sub(o.mul(Dd::from(q1)));
        let q2 = r.0 / o.0;
        let r = r.sub(o.mul(Dd::from(q2)));
        let q3 = r.0 / o.0;
        Dd::from(q1).add(Dd::from(q2)).add(Dd::from(q3))
    }
    pub fn sqrt(self) -> Dd {
        if self.0 <= 0.0 {
            return Dd(0.0, 0.0);
        }
        let x = Dd::from(self.0.sqrt());
        // One Newton step: x + (a − x²)/(2x).
        x.add(self.sub(x.mul(x)).div(x.mul(Dd::from(2.0))))
    }
    pub fn to_f64(self) -> f64 {
        self.0 + self.1
    }
    pub fn abs_hi(self) -> f64 {
        self.0.abs()
    }
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Cdd(pub Dd, pub Dd);

impl Cdd {
    fn add(self, o: Cdd) -> Cdd {
        Cdd(self.0.add(o.0), self.1.add(o.1))
    }
    fn sub(self, o: Cdd) -> Cdd {
        Cdd(self.0.sub(o.0), self.1.sub(o.1))
    }
    fn mul(self, o: Cdd) -> Cdd {
        Cdd(self.0.mul(o.0).sub(self.1.mul(o.1)), self.0.mul(o.1).add(self.1.mul(o.0)))
    }
    fn div(self, o: Cdd) -> Cdd {
        let den = o.0.mul(o.0).add(o.1.mul(o.1));
        let re = self.0.mul(o.0).add(self.1.mul(o.1)).div(den);
        let im = self.1.mul(o.0).sub(self.0.mul(o.1)).div(den);
        Cdd(re, im)
    }
    fn mag_hi(self) -> f64 {
        self.0 .0.hypot(self.1 .0)
    }
    pub fn abs(self) -> Dd {
        self.0.mul(self.0).add(self.1.mul(self.1)).sqrt()
    }
}

/// `|G(jω)|` of a SISO model in double-double (`+∞` at a pole).
pub fn sigma_siso(sys: &StateSpace, omega: f64) -> f64 {
    let n = sys.order();
    let d = Cdd(Dd::from(sys.d()[(0, 0)]), Dd::default());
    if n == 0 {
        return d.abs().to_f64();
    }
    let (a, b, c) = (sys.a(), sys.b(), sys.c());
    // M = jωI − A, augmented with b.
    let mut m: Vec<Vec<Cdd>> = (0..n)
        .map(|i| {
            let mut row: Vec<Cdd> =
                (0..n).map(|j| Cdd(Dd::from(-a[(i, j)]), Dd::from(if i == j { omega } else { 0.0 }))).collect();
            row.push(Cdd(Dd::from(b[(i, 0)]), Dd::default()));
            row
        })
        .collect();
    for k in 0..n {
        let piv = (k..n).max_by(|&i, &j| m[i][k].mag_hi().total_cmp(&m[j][k].mag_hi())).unwrap();
        if m[piv][k].mag_hi() == 0.0 {
            return f64::INFINITY;
        }
        m.swap(k, piv);
        let pk = m[k][k];
        for i in k + 1..n {
            let f = m[i][k].div(pk);
            if f.mag_hi() == 0.0 {
                continue;
            }
            for j in k..=n {
                let t = f.mul(m[k][j]);
                m[i][j] = m[i][j].sub(t);
            }
        }
    }
    let mut x = vec![Cdd::default(); n];
    for i in (0..n).rev() {
        let mut acc = m[i][n];
        for j in i + 1..n {
            acc = acc.sub(m[i][j].mul(x[j]));
        }
        x[i] = acc.div(m[i][i]);
    }
    let mut g = d;
    for j in 0..n {
        g = g.add(Cdd(Dd::from(c[(0, j)]), Dd::default()).mul(x[j]));
    }
    g.abs().to_f64()
}

/// A high-precision estimate of `‖G‖∞` for a stable SISO model: the double-double response on
/// a log grid (`per_decade` points over `[lo, hi]`, plus every pole's frequency and `extra`),
/// the best few refined by golden-section search in `ln ω` to 1e-12 relative. Returns
/// `(value, ω)`.
pub fn hinf_siso(sys: &StateSpace, lo: f64, hi: f64, per_decade: usize, extra: &[f64]) -> (f64, f64) {
    let mut pts: Vec<f64> = attune::lti::log_grid(lo, hi, ((hi / lo).log10() * per_decade as f64) as usize + 2);
    pts.push(0.0);
    for p in sys.poles().unwrap() {
        if p.im >= 0.0 {
            pts.push(p.im.abs());
            pts.push(p.norm());
        }
    }
    pts.extend_from_slice(extra);
    let mut vals: Vec<(f64, f64)> = pts.iter().filter(|w| w.is_finite()).map(|&w| (w, sigma_siso(sys, w))).collect();
    vals.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut best = vals[0];
    for &(w0, _) in vals.iter().take(6) {
        if w0 <= 0.0 {
            continue;
        }
        // Bracket ±15 % in ln ω, then golden section.
        let (mut a, mut b) = (w0.ln() - 0.15, w0.ln() + 0.15);
        let g = 0.618_033_988_749_894_9;
        let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
        let (mut f1, mut f2) = (sigma_siso(sys, x1.exp()), sigma_siso(sys, x2.exp()));
        for _ in 0..200 {
            if b - a < 1e-13 {
                break;
            }
            if f1 > f2 {
                b = x2;
                x2 = x1;
                f2 = f1;
                x1 = b - g * (b - a);
                f1 = sigma_siso(sys, x1.exp());
            } else {
                a = x1;
                x1 = x2;
                f1 = f2;
                x2 = a + g * (b - a);
                f2 = sigma_siso(sys, x2.exp());
            }
        }
        for (w, v) in [(x1.exp(), f1), (x2.exp(), f2)] {
            if v > best.1 {
                best = (w, v);
            }
        }
    }
    (best.1, best.0)
}
