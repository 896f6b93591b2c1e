//! Continuous-time state-space models `ẋ = A x + B u(t − τ_in)`, `y(t + τ_out) = C x + D u`.

use crate::error::{Error, Result};
use crate::linalg::{self, C64};
use nalgebra::DMatrix;

/// A MIMO continuous-time state-space model with input and output delays.
///
/// Delays are part of the model (one per input, one per output, seconds, ≥ 0) and survive the
/// conversions and interconnections that keep them at the boundary; use
/// [`pade`](StateSpace::pade) to replace them by rational approximants.
#[derive(Clone, Debug, PartialEq)]
pub struct StateSpace {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
    input_delay: Vec<f64>,
    output_delay: Vec<f64>,
}

fn check_finite(name: &str, m: &DMatrix<f64>) -> Result<()> {
    if let Some(pos) = m.iter().position(|x| !x.is_finite()) {
        let (i, j) = (pos % m.nrows().max(1), pos / m.nrows().max(1));
        return Err(Error::NonFinite(format!("{name}[{i}][{j}] = {}", m[(i, j)])));
    }
    Ok(())
}

impl StateSpace {
    /// Builds a delay-free model, checking that the shapes agree and that every entry is finite.
    pub fn new(a: DMatrix<f64>, b: DMatrix<f64>, c: DMatrix<f64>, d: DMatrix<f64>) -> Result<Self> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(Error::Dimension(format!("A is {}x{}, it must be square", n, a.ncols())));
        }
        if b.nrows() != n {
            return Err(Error::Dimension(format!("B has {} rows, A has {}", b.nrows(), n)));
        }
        if c.ncols() != n {
            return Err(Error::Dimension(format!("C has {} columns, A has {}", c.ncols(), n)));
        }
        if d.nrows() != c.nrows() || d.ncols() != b.ncols() {
            return Err(Error::Dimension(format!(
                "D is {}x{}, expected {}x{} (outputs x inputs)",
                d.nrows(),
                d.ncols(),
                c.nrows(),
                b.ncols()
            )));
        }
        for (name, m) in [("A", &a), ("B", &b), ("C", &c), ("D", &d)] {
            check_finite(name, m)?;
        }
        let (p, m) = (d.nrows(), d.ncols());
        Ok(StateSpace { a, b, c, d, input_delay: vec![0.0; m], output_delay: vec![0.0; p] })
    }

    /// Internal constructor for matrices known to be consistent and finite.
    pub(crate) fn from_parts(a: DMatrix<f64>, b: DMatrix<f64>, c: DMatrix<f64>, d: DMatrix<f64>) -> Self {
        debug_assert!(a.is_square() && b.nrows() == a.nrows() && c.ncols() == a.nrows());
        debug_assert!(d.nrows() == c.nrows() && d.ncols() == b.ncols());
        let (p, m) = (d.nrows(), d.ncols());
        StateSpace { a, b, c, d, input_delay: vec![0.0; m], output_delay: vec![0.0; p] }
    }

    /// A static gain `y = D u` (order 0).
    pub fn gain(d: DMatrix<f64>) -> Result<Self> {
        let (p, m) = (d.nrows(), d.ncols());
        StateSpace::new(DMatrix::zeros(0, 0), DMatrix::zeros(0, m), DMatrix::zeros(p, 0), d)
    }

    /// SISO convenience constructor from row-major slices.
    pub fn siso(a: &[f64], b: &[f64], c: &[f64], d: f64) -> Result<Self> {
        let n = b.len();
        if a.len() != n * n || c.len() != n {
            return Err(Error::Dimension(format!("siso: A has {} entries, B {}, C {}", a.len(), n, c.len())));
        }
        StateSpace::new(
            DMatrix::from_row_slice(n, n, a),
            DMatrix::from_column_slice(n, 1, b),
            DMatrix::from_row_slice(1, n, c),
            DMatrix::from_element(1, 1, d),
        )
    }

    /// Sets the input delays (one per input, seconds, finite and ≥ 0).
    pub fn with_input_delay(mut self, delay: Vec<f64>) -> Result<Self> {
        check_delays("input", &delay, self.inputs())?;
        self.input_delay = delay;
        Ok(self)
    }

    /// Sets the output delays (one per output, seconds, finite and ≥ 0).
    pub fn with_output_delay(mut self, delay: Vec<f64>) -> Result<Self> {
        check_delays("output", &delay, self.outputs())?;
        self.output_delay = delay;
        Ok(self)
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }
    /// Number of inputs.
    pub fn inputs(&self) -> usize {
        self.b.ncols()
    }
    /// Number of outputs.
    pub fn outputs(&self) -> usize {
        self.c.nrows()
    }
    /// True for one input and one output.
    pub fn is_siso(&self) -> bool {
        self.inputs() == 1 && self.outputs() == 1
    }
    /// The state matrix.
    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }
    /// The input matrix.
    pub fn b(&self) -> &DMatrix<f64> {
        &self.b
    }
    /// The output matrix.
    pub fn c(&self) -> &DMatrix<f64> {
        &self.c
    }
    /// The feedthrough matrix.
    pub fn d(&self) -> &DMatrix<f64> {
        &self.d
    }
    /// Input delays in seconds.
    pub fn input_delay(&self) -> &[f64] {
        &self.input_delay
    }
    /// Output delays in seconds.
    pub fn output_delay(&self) -> &[f64] {
        &self.output_delay
    }
    /// True when any input or output delay is nonzero.
    pub fn has_delay(&self) -> bool {
        self.input_delay.iter().chain(&self.output_delay).any(|&t| t != 0.0)
    }
    /// Total delay of a SISO model (input plus output delay).
    pub fn siso_delay(&self) -> f64 {
        self.input_delay.iter().sum::<f64>() + self.output_delay.iter().sum::<f64>()
    }

    /// The same model with all delays removed (not approximated).
    pub fn without_delay(&self) -> Self {
        let mut s = self.clone();
        s.input_delay.iter_mut().for_each(|t| *t = 0.0);
        s.output_delay.iter_mut().for_each(|t| *t = 0.0);
        s
    }

    /// Poles: the eigenvalues of `A`.
    pub fn poles(&self) -> Result<Vec<C64>> {
        Ok(linalg::eigenvalues(&self.a)?)
    }

    /// Largest real part of the poles (−∞ for a static gain).
    pub fn spectral_abscissa(&self) -> Result<f64> {
        Ok(self.poles()?.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max))
    }

    /// True when every pole has a negative real part.
    pub fn is_stable(&self) -> Result<bool> {
        Ok(self.spectral_abscissa()? < 0.0)
    }

    /// The model in coordinates `x = T z`: `(T⁻¹AT, T⁻¹B, CT, D)`. Same transfer matrix.
    pub fn similarity(&self, t: &DMatrix<f64>) -> Result<Self> {
        let n = self.order();
        if t.nrows() != n || t.ncols() != n {
            return Err(Error::Dimension(format!("similarity transform must be {n}x{n}")));
        }
        let lu = t.clone().lu();
        let ti = lu.try_inverse().ok_or_else(|| Error::InvalidArgument("similarity transform is singular".into()))?;
        let mut s = StateSpace::new(&ti * &self.a * t, &ti * &self.b, &self.c * t, self.d.clone())?;
        s.input_delay = self.input_delay.clone();
        s.output_delay = self.output_delay.clone();
        Ok(s)
    }

    /// Diagonal similarity scaling (powers of two) that balances `A` (LAPACK `dgebal`); the
    /// transfer matrix is unchanged exactly. Use on badly scaled models before anything else.
    pub fn balanced(&self) -> Self {
        let dsc = linalg::balance_scaling(&self.a);
        let n = self.order();
        let a = DMatrix::from_fn(n, n, |i, j| self.a[(i, j)] * dsc[j] / dsc[i]);
        let b = DMatrix::from_fn(n, self.inputs(), |i, j| self.b[(i, j)] / dsc[i]);
        let c = DMatrix::from_fn(self.outputs(), n, |i, j| self.c[(i, j)] * dsc[j]);
        StateSpace {
            a,
            b,
            c,
            d: self.d.clone(),
            input_delay: self.input_delay.clone(),
            output_delay: self.output_delay.clone(),
        }
    }

    /// Keeps the listed outputs and inputs (in that order).
    pub fn select(&self, outputs: &[usize], inputs: &[usize]) -> Result<Self> {
        if let Some(&o) = outputs.iter().find(|&&o| o >= self.outputs()) {
            return Err(Error::Dimension(format!("output {o} out of range")));
        }
        if let Some(&i) = inputs.iter().find(|&&i| i >= self.inputs()) {
            return Err(Error::Dimension(format!("input {i} out of range")));
        }
        let n = self.order();
        let b = DMatrix::from_fn(n, inputs.len(), |r, j| self.b[(r, inputs[j])]);
        let c = DMatrix::from_fn(outputs.len(), n, |i, r| self.c[(outputs[i], r)]);
        let d = DMatrix::from_fn(outputs.len(), inputs.len(), |i, j| self.d[(outputs[i], inputs[j])]);
        Ok(StateSpace {
            a: self.a.clone(),
            b,
            c,
            d,
            input_delay: inputs.iter().map(|&j| self.input_delay[j]).collect(),
            output_delay: outputs.iter().map(|&i| self.output_delay[i]).collect(),
        })
    }

    /// Transfer matrix at a complex point `s`, delays excluded: `C (sI − A)⁻¹ B + D`.
    /// For many points use [`FreqResponse`](crate::lti::FreqResponse).
    pub fn eval_rational(&self, s: C64) -> DMatrix<C64> {
        crate::lti::FreqResponse::new(self).eval_rational(s)
    }

    /// Frequency response at `omega` rad/s, delays included.
    pub fn freqresp(&self, omega: f64) -> DMatrix<C64> {
        crate::lti::FreqResponse::new(self).eval(omega)
    }
}

fn check_delays(which: &str, delay: &[f64], count: usize) -> Result<()> {
    if delay.len() != count {
        return Err(Error::Dimension(format!("{} {which} delays given for {count} {which}s", delay.len())));
    }
    for &t in delay {
        if !t.is_finite() {
            return Err(Error::NonFinite(format!("{which} delay {t}")));
        }
        if t < 0.0 {
            return Err(Error::InvalidArgument(format!("{which} delay {t} s is negative")));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_shapes_and_values() {
        let a = DMatrix::from_element(2, 2, 0.0);
        let b = DMatrix::from_element(2, 1, 1.0);
        let c = DMatrix::from_element(1, 2, 1.0);
        let d = DMatrix::from_element(1, 1, 0.0);
        assert!(StateSpace::new(a.clone(), b.clone(), c.clone(), d.clone()).is_ok());
        assert!(matches!(
            StateSpace::new(a.clone(), DMatrix::from_element(3, 1, 1.0), c.clone(), d.clone()),
            Err(Error::Dimension(_))
        ));
        let mut bad = a.clone();
        bad[(1, 0)] = f64::NAN;
        assert!(matches!(StateSpace::new(bad, b.clone(), c.clone(), d.clone()), Err(Error::NonFinite(_))));
        let s = StateSpace::new(a, b, c, d).unwrap();
        assert!(matches!(s.clone().with_input_delay(vec![-1.0]), Err(Error::InvalidArgument(_))));
        assert!(s.with_input_delay(vec![0.1]).unwrap().has_delay());
    }
}
