//! The two geometric attitude laws of the paper, linearised for tuning (one axis).
//!
//! Both are written as a controller `u = K(s) (y − y_ref)` acting on the measurements
//! `y = [θ, q, q̇]` (angle, rate, rate derivative) with `y_ref = [θ_d, ω_d, 0]`:
//!
//! * [`Arch::Cascade`], the P/PID-like cascade (§V, eqs 18–19 and 35–37):
//!   `u = PI(s)(K̃_R(θ_d − θ) + ω_d − q) − D(s) q`, `PI = K_P + K_I/s`, `D = K_D s/(1 + s/N)`,
//!   so `K = [−K̃_R PI, −PI − D, 0]`, or `K = [−K̃_R PI, −PI, −K_D]` for the pure derivative
//!   (`N = ∞`, which acts on the measured `q̇`);
//! * [`Arch::Pi`], the geometric PI-like law (§VI, eqs 38–48 in the approximated form of
//!   Remark 7): `u = −K̃_R θ_e − K_ω e_ω − K_I e_I`, `ė_I = K̃_R θ_e + K_ωI e_ω`, so
//!   `K = [−K̃_R(1 + K_I/s), −(K_ω + K_I K_ωI/s), 0]`, i.e. `C_θ = K̃_R(1 + K_I/s)` and
//!   `C_ω = K_ω + K_I K_ωI/s` as derived in eq 46. Eqs 47–48 print `K_I K_ω` in `C_ω`; with that
//!   reading `K_ωI` would have no role and the loop would coincide with the cascade with
//!   `K_D = 0`, and the published G_L gains no longer reproduce Table 4 (see
//!   `docs/reference-models.md`), so eq 46 is taken as the definition.

pub mod cascade;
pub mod elements;
pub mod pi;

pub use elements::{FilterChain, LoopElements, Notch};

use crate::error::{Error, Result};
use crate::linalg::C64;
use crate::lti::StateSpace;
use serde::{Deserialize, Serialize};

/// Which control law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Arch {
    /// The P/PID-like cascade (gains `kp, ki, kd, kr`).
    Cascade,
    /// The geometric PI-like law (gains `kr, kw, ki, kwi`).
    Pi,
}

impl Arch {
    /// Gain names, in the order of [`Gains::values`].
    pub fn gain_names(self) -> [&'static str; 4] {
        match self {
            Arch::Cascade => ["kp", "ki", "kd", "kr"],
            Arch::Pi => ["kr", "kw", "ki", "kwi"],
        }
    }
    /// `cascade` or `pi`.
    pub fn name(self) -> &'static str {
        match self {
            Arch::Cascade => "cascade",
            Arch::Pi => "pi",
        }
    }
    /// Parses `cascade` or `pi`.
    pub fn parse(s: &str) -> Option<Arch> {
        match s {
            "cascade" => Some(Arch::Cascade),
            "pi" | "pi-like" => Some(Arch::Pi),
            _ => None,
        }
    }
    /// Index of a gain by name.
    pub fn gain_index(self, name: &str) -> Option<usize> {
        self.gain_names().iter().position(|&n| n == name)
    }
}

/// The four gains of one axis, in the order of [`Arch::gain_names`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// The law they belong to.
    pub arch: Arch,
    /// Values (`[kp, ki, kd, kr]` or `[kr, kw, ki, kwi]`).
    pub values: [f64; 4],
}

impl Gains {
    /// Builds a gain set, checking every value is finite and ≥ 0.
    pub fn new(arch: Arch, values: [f64; 4]) -> Result<Gains> {
        for (n, v) in arch.gain_names().iter().zip(values) {
            if !v.is_finite() || v < 0.0 {
                return Err(Error::InvalidArgument(format!("gain {n} = {v} must be finite and >= 0")));
            }
        }
        Ok(Gains { arch, values })
    }
    /// A gain by name.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.arch.gain_index(name).map(|i| self.values[i])
    }
    /// `K̃_R` of this axis.
    pub fn kr(&self) -> f64 {
        self.get("kr").expect("both laws have kr")
    }
    /// `(name, value)` pairs.
    pub fn named(&self) -> Vec<(&'static str, f64)> {
        self.arch.gain_names().into_iter().zip(self.values).collect()
    }
}

/// A control law with its fixed structural options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlLaw {
    /// Which law.
    pub arch: Arch,
    /// Derivative filter `N` in rad/s (cascade only); `None` is the pure derivative `N = ∞`.
    pub deriv_filter: Option<f64>,
    /// Whether the law receives the reference rate `ω_d` (the PI-like law always does; the
    /// cascade only with the feed-forward of eq 34).
    pub rate_feedforward: bool,
    /// An autopilot's fixed elements around the cascade ([`elements`]); `None` is the paper's
    /// loop.
    pub elements: Option<LoopElements>,
}

/// `K(s)` as the row `[K_θ, K_q, K_q̇]` and its derivatives with respect to each gain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerRow {
    /// `[K_θ, K_q, K_q̇]`.
    pub k: [C64; 3],
    /// `∂K/∂g_i` for the four gains.
    pub dk: [[C64; 3]; 4],
}

impl ControlLaw {
    /// The law with its defaults: the cascade with `N = ∞` and no rate feed-forward, the
    /// PI-like law with the `ω_d` it requires.
    pub fn new(arch: Arch) -> ControlLaw {
        ControlLaw { arch, deriv_filter: None, rate_feedforward: arch == Arch::Pi, elements: None }
    }

    /// Puts an autopilot's fixed elements into the loop. The cascade only, with a finite
    /// derivative filter (every autopilot filters its D term) and without the rate
    /// feed-forward (the profiles model the loop, not the reference path).
    pub fn with_elements(mut self, e: LoopElements) -> Result<ControlLaw> {
        if self.arch != Arch::Cascade {
            return Err(Error::InvalidArgument(
                "autopilot loop elements apply to the cascade law only (PX4 and ArduPilot run a cascade)".into(),
            ));
        }
        if self.deriv_filter.is_none() {
            return Err(Error::InvalidArgument(
                "autopilot loop elements need a finite derivative filter N (the autopilot's D-term filter)".into(),
            ));
        }
        if self.rate_feedforward {
            return Err(Error::InvalidArgument(
                "autopilot loop elements are modelled without the rate feed-forward".into(),
            ));
        }
        e.validate()?;
        self.elements = if e.is_none() { None } else { Some(e) };
        Ok(self)
    }

    /// Sets the derivative filter (cascade only; `N > 0` rad/s).
    pub fn with_deriv_filter(mut self, n: Option<f64>) -> Result<ControlLaw> {
        if n.is_none() && self.elements.is_some() {
            return Err(Error::InvalidArgument("autopilot loop elements need a finite derivative filter N".into()));
        }
        if let Some(v) = n {
            if self.arch != Arch::Cascade {
                return Err(Error::InvalidArgument("a derivative filter applies to the cascade only".into()));
            }
            if !v.is_finite() || v <= 0.0 {
                return Err(Error::InvalidArgument(format!("derivative filter N = {v} rad/s must be > 0")));
            }
        }
        self.deriv_filter = n;
        Ok(self)
    }

    /// True when the law needs the measured rate derivative `q̇` (cascade with `N = ∞`).
    pub fn uses_rate_derivative(&self) -> bool {
        self.arch == Arch::Cascade && self.deriv_filter.is_none()
    }

    /// `K(s)` and its gain derivatives at a complex point.
    pub fn row(&self, s: C64, g: &[f64; 4]) -> ControllerRow {
        if let (Some(e), Some(n)) = (&self.elements, self.deriv_filter) {
            return elements::row(s, g, n, e);
        }
        match self.arch {
            Arch::Cascade => cascade::row(s, g, self.deriv_filter),
            Arch::Pi => pi::row(s, g),
        }
    }

    /// `K(s)` alone (no derivatives), with `1/s` supplied: the hot path of grid evaluations.
    #[inline]
    pub fn row_value(&self, inv_s: C64, s: C64, g: &[f64; 4]) -> [C64; 3] {
        let zero = C64::new(0.0, 0.0);
        if let (Some(e), Some(n)) = (&self.elements, self.deriv_filter) {
            return elements::row_value(s, inv_s, g, n, e);
        }
        match self.arch {
            Arch::Cascade => {
                let [kp, ki, kd, kr] = *g;
                let pi = inv_s * ki + kp;
                match self.deriv_filter {
                    None => [-pi * kr, -pi, C64::new(-kd, 0.0)],
                    Some(n) => [-pi * kr, -pi - s * (kd * n) / (s + n), zero],
                }
            }
            Arch::Pi => {
                let [kr, kw, ki, kwi] = *g;
                [-(inv_s * ki + 1.0) * kr, -(inv_s * (ki * kwi) + kw), zero]
            }
        }
    }

    /// A state-space realisation of `K(s)`: inputs `[θ − θ_d, q − ω_d, q̇]`, output `u`.
    pub fn state_space(&self, g: &[f64; 4]) -> StateSpace {
        if let (Some(e), Some(n)) = (&self.elements, self.deriv_filter) {
            return elements::state_space(g, n, e);
        }
        match self.arch {
            Arch::Cascade => cascade::state_space(g, self.deriv_filter),
            Arch::Pi => pi::state_space(g),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_space_matches_row_and_derivatives_match_differences() {
        let laws = [
            ControlLaw::new(Arch::Cascade),
            ControlLaw::new(Arch::Cascade).with_deriv_filter(Some(150.0)).unwrap(),
            ControlLaw::new(Arch::Pi),
        ];
        let g = [0.142, 0.287, 0.00263, 12.5];
        for law in laws {
            let ss = law.state_space(&g);
            for s in [C64::new(0.0, 3.0), C64::new(-0.5, 40.0)] {
                let row = law.row(s, &g);
                let m = ss.eval_rational(s);
                for j in 0..3 {
                    assert!((m[(0, j)] - row.k[j]).norm() < 1e-12 * (1.0 + row.k[j].norm()), "{law:?} entry {j}");
                }
                for i in 0..4 {
                    let h = 1e-6 * g[i];
                    let (mut gp, mut gm) = (g, g);
                    gp[i] += h;
                    gm[i] -= h;
                    let (kp, km) = (law.row(s, &gp).k, law.row(s, &gm).k);
                    for j in 0..3 {
                        let fd = (kp[j] - km[j]) / (2.0 * h);
                        assert!((fd - row.dk[i][j]).norm() < 1e-6 * (1.0 + fd.norm()), "{law:?} d/d{i} entry {j}");
                    }
                }
            }
        }
    }
}
