//! The optimisation variables: logarithms of the free gains, within bounds.

use crate::error::{Error, Result};

/// Default gain bounds: positive gains over eighteen decades.
pub const DEFAULT_BOUNDS: (f64, f64) = (1e-9, 1e9);

/// Which gains are free, the values of the fixed ones, and the bounds of the free ones.
///
/// The optimiser works in `x = ln g` for the free gains: positivity is built in and the
/// problem is scale-free (the paper's gains span 0.0026 to 12.5).
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    free: Vec<usize>,
    fixed: [Option<f64>; 4],
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl Param {
    /// Builds the parametrisation; `bounds[i] = (lo, hi)` in gain units, `0 < lo < hi`.
    pub fn new(fixed: [Option<f64>; 4], bounds: [(f64, f64); 4]) -> Result<Param> {
        let mut free = Vec::new();
        let (mut lo, mut hi) = (Vec::new(), Vec::new());
        for i in 0..4 {
            if let Some(v) = fixed[i] {
                if !v.is_finite() || v < 0.0 {
                    return Err(Error::InvalidArgument(format!("fixed gain {v} must be finite and >= 0")));
                }
                continue;
            }
            let (l, h) = bounds[i];
            if !(l > 0.0 && h > l && h.is_finite()) {
                return Err(Error::InvalidArgument(format!("bounds {l}:{h} must satisfy 0 < lo < hi < inf")));
            }
            free.push(i);
            lo.push(l.ln());
            hi.push(h.ln());
        }
        if free.is_empty() {
            return Err(Error::InvalidArgument("every gain is fixed: nothing to tune".into()));
        }
        Ok(Param { free, fixed, lo, hi })
    }
    /// Number of free gains.
    pub fn dim(&self) -> usize {
        self.free.len()
    }
    /// Indices of the free gains.
    pub fn free(&self) -> &[usize] {
        &self.free
    }
    /// Lower bounds of `x`.
    pub fn lo(&self) -> &[f64] {
        &self.lo
    }
    /// Upper bounds of `x`.
    pub fn hi(&self) -> &[f64] {
        &self.hi
    }
    /// The fixed values.
    pub fn fixed(&self) -> &[Option<f64>; 4] {
        &self.fixed
    }
    /// The four gains for `x`.
    pub fn gains(&self, x: &[f64]) -> [f64; 4] {
        let mut g = [0.0; 4];
        for i in 0..4 {
            if let Some(v) = self.fixed[i] {
                g[i] = v;
            }
        }
        for (k, &i) in self.free.iter().enumerate() {
            g[i] = x[k].exp();
        }
        g
    }
    /// `x` for the free gains of `g`, clamped into the bounds.
    pub fn x_of(&self, g: &[f64; 4]) -> Vec<f64> {
        self.free
            .iter()
            .enumerate()
            .map(|(k, &i)| g[i].max(f64::MIN_POSITIVE).ln().clamp(self.lo[k], self.hi[k]))
            .collect()
    }
    /// `∂f/∂x_k = g_i ∂f/∂g_i` for the free gains.
    pub fn chain(&self, g: &[f64; 4], grad: &[f64; 4]) -> Vec<f64> {
        self.free.iter().map(|&i| g[i] * grad[i]).collect()
    }
}
