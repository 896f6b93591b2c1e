//! An autopilot's fixed elements around the cascade law: the filters on the measured rate, on
//! the rate target and on the rate error, and where the D term acts.
//!
//! With `F_q` the filters on the measured rate (gyro low-pass and notches), `F_t` on the rate
//! target `K̃_R θ_e` (ArduPilot's `FLTT`), `F_e` on the rate error (ArduPilot's `FLTE`),
//! `PI = K_P + K_I/s` and `D(s) = N s/(s + N)`, the law is, on the inputs `[θ − θ_d, q, q̇]`,
//!
//! * D on the measured rate (PX4):
//!   `u = −F_e PI (K̃_R F_t θ_e + F_q q) − K_D D F_q q`,
//!   so `K = [−K̃_R F_t F_e PI, −F_q F_e PI − K_D D F_q, 0]`;
//! * D on the error (ArduPilot's `AC_PID`):
//!   `u = −F_e (PI + K_D D)(K̃_R F_t θ_e + F_q q)`,
//!   so `K = [−K̃_R F_t F_e (PI + K_D D), −F_q F_e (PI + K_D D), 0]`.
//!
//! Without elements both reduce to the paper's cascade with a first-order derivative filter.
//! The filters are their continuous equivalents: PX4 and ArduPilot run the gyro filters at the
//! sensor rate (kHz), where the bilinear transform with pre-warping they use matches the
//! continuous filter closely (see `docs/autopilots.md`).

use crate::error::{Error, Result};
use crate::linalg::C64;
use crate::lti::{append, parallel, scale, series, StateSpace};
use nalgebra::DMatrix;

/// A second-order notch `(s² + ω₀²)/(s² + B s + ω₀²)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Notch {
    /// Centre frequency `ω₀` (rad/s).
    pub center: f64,
    /// −3 dB bandwidth `B` (rad/s).
    pub bandwidth: f64,
}

/// A chain of filters in series (each absent one is the identity).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct FilterChain {
    /// First-order low-pass `ω/(s + ω)`, cutoff in rad/s.
    pub lowpass1: Option<f64>,
    /// Second-order Butterworth low-pass `ω²/(s² + √2 ω s + ω²)`, cutoff in rad/s.
    pub lowpass2: Option<f64>,
    /// Up to two notches.
    pub notches: [Option<Notch>; 2],
    /// A delay `τ` (s) as its first-order Padé approximant `(1 − sτ/2)/(1 + sτ/2)`: the hold of
    /// a loop that runs slower than the one it feeds (PX4's attitude loop). Its phase error is
    /// `ωτ − 2 atan(ωτ/2) ≈ (ωτ)³/12`: 7e-4 rad at ωτ = 0.2.
    pub delay: Option<f64>,
}

impl FilterChain {
    /// No filtering.
    pub const NONE: FilterChain = FilterChain { lowpass1: None, lowpass2: None, notches: [None, None], delay: None };

    /// True when the chain is the identity.
    pub fn is_identity(&self) -> bool {
        *self == FilterChain::NONE
    }

    /// Checks every frequency is finite and positive.
    pub fn validate(&self, what: &str) -> Result<()> {
        let bad = |v: f64| !(v.is_finite() && v > 0.0);
        for (name, v) in [("low-pass", self.lowpass1), ("second-order low-pass", self.lowpass2)] {
            if let Some(w) = v.filter(|&w| bad(w)) {
                return Err(Error::InvalidArgument(format!("{what}: {name} cutoff {w} rad/s must be > 0")));
            }
        }
        if let Some(t) = self.delay.filter(|&t| bad(t)) {
            return Err(Error::InvalidArgument(format!("{what}: delay {t} s must be > 0")));
        }
        for n in self.notches.iter().flatten() {
            if bad(n.center) || bad(n.bandwidth) {
                return Err(Error::InvalidArgument(format!(
                    "{what}: notch at {} rad/s with bandwidth {} rad/s: both must be > 0",
                    n.center, n.bandwidth
                )));
            }
        }
        Ok(())
    }

    /// The response at a complex point.
    pub fn eval(&self, s: C64) -> C64 {
        let mut h = C64::new(1.0, 0.0);
        if let Some(w) = self.lowpass1 {
            h *= w / (s + w);
        }
        if let Some(w) = self.lowpass2 {
            h *= w * w / (s * s + s * (std::f64::consts::SQRT_2 * w) + w * w);
        }
        for n in self.notches.iter().flatten() {
            let w2 = n.center * n.center;
            h *= (s * s + w2) / (s * s + s * n.bandwidth + w2);
        }
        if let Some(t) = self.delay {
            h *= (1.0 - s * (0.5 * t)) / (s * (0.5 * t) + 1.0);
        }
        h
    }

    /// A SISO realisation (sections in series; a static gain of 1 for the identity).
    pub fn to_ss(&self) -> StateSpace {
        let mut sys = StateSpace::from_parts(DMatrix::zeros(0, 0), DMatrix::zeros(0, 1), DMatrix::zeros(1, 0), unit());
        let mut then = |next: StateSpace| {
            sys = series(&sys, &next).expect("SISO sections connect");
        };
        if let Some(w) = self.lowpass1 {
            then(StateSpace::from_parts(
                DMatrix::from_element(1, 1, -w),
                DMatrix::from_element(1, 1, w),
                unit(),
                DMatrix::zeros(1, 1),
            ));
        }
        if let Some(w) = self.lowpass2 {
            // Controllable form of w²/(s² + √2 w s + w²).
            then(StateSpace::from_parts(
                DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w * w, -std::f64::consts::SQRT_2 * w]),
                DMatrix::from_column_slice(2, 1, &[0.0, w * w]),
                DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
                DMatrix::zeros(1, 1),
            ));
        }
        for n in self.notches.iter().flatten() {
            // 1 − B s/(s² + B s + ω₀²).
            let w2 = n.center * n.center;
            then(StateSpace::from_parts(
                DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w2, -n.bandwidth]),
                DMatrix::from_column_slice(2, 1, &[0.0, 1.0]),
                DMatrix::from_row_slice(1, 2, &[0.0, -n.bandwidth]),
                unit(),
            ));
        }
        if let Some(t) = self.delay {
            // (1 − sτ/2)/(1 + sτ/2) = −1 + (4/τ)/(s + 2/τ).
            then(StateSpace::from_parts(
                DMatrix::from_element(1, 1, -2.0 / t),
                unit(),
                DMatrix::from_element(1, 1, 4.0 / t),
                DMatrix::from_element(1, 1, -1.0),
            ));
        }
        sys
    }
}

fn unit() -> DMatrix<f64> {
    DMatrix::from_element(1, 1, 1.0)
}

/// The fixed elements of an autopilot's loop around the cascade law.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LoopElements {
    /// Filters on the measured rate `q` (gyro low-pass, notches): in the P, I and D paths.
    pub rate_filter: FilterChain,
    /// Filters on the rate target `K̃_R θ_e` (ArduPilot's `ATC_RAT_*_FLTT`).
    pub target_filter: FilterChain,
    /// Filters on the rate error (ArduPilot's `ATC_RAT_*_FLTE`).
    pub error_filter: FilterChain,
    /// The D term acts on the (filtered) rate error, as in ArduPilot's `AC_PID`, instead of
    /// on the measured rate (PX4, the paper).
    pub d_on_error: bool,
    /// Filters on the controller's torque output, inside the loop (PX4 ≥ 1.16's yaw
    /// `MC_YAW_TQ_CUTOFF`).
    pub output_filter: FilterChain,
    /// The rate feed-forward `FF` (PX4's `MC_*RATE_FF`, ArduPilot's `ATC_RAT_*_FF`): it
    /// multiplies the (target-filtered) rate setpoint, which carries `K̃_R θ_e`, so it is in the
    /// attitude loop: `u += −FF K̃_R F_t θ_e`, before the output filter.
    pub rate_ff: f64,
}

impl LoopElements {
    /// None: the paper's loop.
    pub const NONE: LoopElements = LoopElements {
        rate_filter: FilterChain::NONE,
        target_filter: FilterChain::NONE,
        error_filter: FilterChain::NONE,
        d_on_error: false,
        output_filter: FilterChain::NONE,
        rate_ff: 0.0,
    };

    /// True when there is nothing beyond the paper's loop.
    pub fn is_none(&self) -> bool {
        *self == LoopElements::NONE
    }

    /// Checks every filter.
    pub fn validate(&self) -> Result<()> {
        self.rate_filter.validate("rate filter")?;
        self.target_filter.validate("target filter")?;
        self.error_filter.validate("error filter")?;
        self.output_filter.validate("output filter")?;
        if !(self.rate_ff.is_finite() && self.rate_ff >= 0.0) {
            return Err(Error::InvalidArgument(format!("rate feed-forward {} must be finite and >= 0", self.rate_ff)));
        }
        Ok(())
    }
}

/// The frequency-dependent factors of the law at `s`: the attitude and rate paths through
/// their filters (`F_t F_e`, `F_q F_e`), `PI`, `D` and `F_q`.
#[inline]
fn factors(s: C64, inv_s: C64, g: &[f64; 4], n: f64, e: &LoopElements) -> (C64, C64, C64, C64, C64) {
    let [kp, ki, _, _] = *g;
    let (fq, ft, fe) = (e.rate_filter.eval(s), e.target_filter.eval(s), e.error_filter.eval(s));
    (ft * fe, fq * fe, inv_s * ki + kp, s * n / (s + n), fq)
}

/// `K(s)` of the cascade with elements, and its gain derivatives (`n` the D filter in rad/s).
pub fn row(s: C64, g: &[f64; 4], n: f64, e: &LoopElements) -> super::ControllerRow {
    let zero = C64::new(0.0, 0.0);
    let inv_s = C64::new(1.0, 0.0) / s;
    let k = row_value(s, inv_s, g, n, e);
    let (th1, q, pi, d, fq) = factors(s, inv_s, g, n, e);
    let fo = e.output_filter.eval(s);
    // The feed-forward's path: F_t F_o, without the error filter.
    let ff = e.target_filter.eval(s) * fo * e.rate_ff;
    let (th1, q, fq) = (th1 * fo, q * fo, fq * fo);
    let th = th1 * g[3];
    let dk = if e.d_on_error {
        [
            [-th, -q, zero],
            [-th * inv_s, -q * inv_s, zero],
            [-th * d, -q * d, zero],
            [-th1 * (pi + d * g[2]) - ff, zero, zero],
        ]
    } else {
        [[-th, -q, zero], [-th * inv_s, -q * inv_s, zero], [zero, -d * fq, zero], [-th1 * pi - ff, zero, zero]]
    };
    super::ControllerRow { k, dk }
}

/// `K(s)` alone (the hot path of grid evaluations).
#[inline]
pub fn row_value(s: C64, inv_s: C64, g: &[f64; 4], n: f64, e: &LoopElements) -> [C64; 3] {
    let kd = g[2];
    let (tf, q, pi, d, fq) = factors(s, inv_s, g, n, e);
    let fo = if e.output_filter.is_identity() { C64::new(1.0, 0.0) } else { e.output_filter.eval(s) };
    let ff = if e.rate_ff == 0.0 { C64::new(0.0, 0.0) } else { e.target_filter.eval(s) * fo * (e.rate_ff * g[3]) };
    let (tf, q, fq) = (tf * fo, q * fo, fq * fo);
    let th = tf * g[3];
    if e.d_on_error {
        let c = pi + d * kd;
        [-th * c - ff, -q * c, C64::new(0.0, 0.0)]
    } else {
        [-th * pi - ff, -q * pi - d * fq * kd, C64::new(0.0, 0.0)]
    }
}

/// A minimal realisation of `K(s)` on the inputs `[θ − θ_d, q − ω_d, q̇]` (the last unused):
/// one integrator (none when `K_I = 0`), one D-filter state, and the filters' own states.
pub fn state_space(g: &[f64; 4], n: f64, e: &LoopElements) -> StateSpace {
    let [kp, ki, kd, kr] = *g;
    let gain = |rows: usize, cols: usize, v: &[f64]| {
        StateSpace::from_parts(
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, cols),
            DMatrix::zeros(rows, 0),
            DMatrix::from_row_slice(rows, cols, v),
        )
    };
    let pi = if ki == 0.0 {
        gain(1, 1, &[kp])
    } else {
        StateSpace::from_parts(
            DMatrix::zeros(1, 1),
            unit(),
            DMatrix::from_element(1, 1, ki),
            DMatrix::from_element(1, 1, kp),
        )
    };
    // K_D N s/(s + N) = K_D N − K_D N²/(s + N).
    let dterm = StateSpace::from_parts(
        DMatrix::from_element(1, 1, -n),
        unit(),
        DMatrix::from_element(1, 1, -kd * n * n),
        DMatrix::from_element(1, 1, kd * n),
    );
    let link = "the law's blocks connect";
    // [θ_e, q, q̇] → [F_t θ_e, F_q q].
    let pre =
        series(&gain(2, 3, &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]), &append(&e.target_filter.to_ss(), &e.rate_filter.to_ss()))
            .expect(link);
    // The error path: K̃_R F_t θ_e + F_q q → F_e.
    let err = series(&gain(1, 2, &[kr, 1.0]), &e.error_filter.to_ss()).expect(link);
    let core = if e.d_on_error {
        series(&err, &parallel(&pi, &dterm).expect(link)).expect(link)
    } else {
        let p = series(&err, &pi).expect(link);
        let d = series(&gain(1, 2, &[0.0, 1.0]), &dterm).expect(link);
        parallel(&p, &d).expect(link)
    };
    // The feed-forward on the filtered target, beside the error filter and the PID.
    let core = if e.rate_ff == 0.0 { core } else { parallel(&core, &gain(1, 2, &[e.rate_ff * kr, 0.0])).expect(link) };
    let core = if e.output_filter.is_identity() { core } else { series(&core, &e.output_filter.to_ss()).expect(link) };
    scale(&series(&pre, &core).expect(link), -1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn px4_like() -> LoopElements {
        LoopElements {
            rate_filter: FilterChain {
                lowpass2: Some(2.0 * std::f64::consts::PI * 40.0),
                notches: [Some(Notch { center: 600.0, bandwidth: 120.0 }), None],
                ..FilterChain::NONE
            },
            ..LoopElements::NONE
        }
    }

    fn ardupilot_like() -> LoopElements {
        let lp = |hz: f64| FilterChain { lowpass1: Some(2.0 * std::f64::consts::PI * hz), ..FilterChain::NONE };
        LoopElements {
            rate_filter: FilterChain { lowpass2: Some(2.0 * std::f64::consts::PI * 20.0), ..FilterChain::NONE },
            target_filter: FilterChain { delay: Some(0.0025), ..lp(20.0) },
            error_filter: lp(2.5),
            d_on_error: true,
            // Not ArduPilot's: PX4's yaw torque filter, so that the tests cover every element.
            output_filter: lp(2.0),
            rate_ff: 0.05,
        }
    }

    #[test]
    fn each_filter_has_its_formula() {
        let w = 2.0 * std::f64::consts::PI * 30.0;
        let s = C64::new(0.0, w);
        // First order: −3 dB and −45° at the cutoff.
        let h = FilterChain { lowpass1: Some(w), ..FilterChain::NONE }.eval(s);
        assert!((h.norm() - 0.5f64.sqrt()).abs() < 1e-14 && (h.arg().to_degrees() + 45.0).abs() < 1e-12);
        // Butterworth: −3 dB and −90° at the cutoff.
        let h = FilterChain { lowpass2: Some(w), ..FilterChain::NONE }.eval(s);
        assert!((h.norm() - 0.5f64.sqrt()).abs() < 1e-14 && (h.arg().to_degrees() + 90.0).abs() < 1e-12);
        // Notch: zero at the centre, −3 dB at the band edges ω₀ ± B/2 (to first order).
        let f = FilterChain { notches: [Some(Notch { center: w, bandwidth: 10.0 }), None], ..FilterChain::NONE };
        assert!(f.eval(s).norm() < 1e-12);
        let edge = 0.5 * (-10.0 + (100.0f64 + 4.0 * w * w).sqrt());
        assert!((f.eval(C64::new(0.0, edge)).norm() - 0.5f64.sqrt()).abs() < 1e-12);
        assert!((f.eval(C64::new(0.0, 1.0)).norm() - 1.0).abs() < 1e-5);
        // The hold's Padé delay: all-pass, with the phase of e^{−jωτ} to (ωτ)³/12.
        let tau = 0.005;
        for w in [1.0, 10.0, 40.0] {
            let h = FilterChain { delay: Some(tau), ..FilterChain::NONE }.eval(C64::new(0.0, w));
            assert!((h.norm() - 1.0).abs() < 1e-14);
            let err = (h.arg() + w * tau).abs();
            assert!(err <= (w * tau).powi(3) / 12.0 * 1.01 + 1e-15, "ω {w}: {err}");
        }
    }

    #[test]
    fn realisations_match_the_formulas_and_derivatives_the_differences() {
        let g = [0.142, 0.287, 0.00263, 12.5];
        for e in [px4_like(), ardupilot_like(), LoopElements::NONE] {
            for ki in [0.287, 0.0] {
                let g = [g[0], ki, g[2], g[3]];
                let ss = state_space(&g, 150.0, &e);
                for s in [C64::new(0.0, 3.0), C64::new(-0.5, 40.0), C64::new(0.0, 700.0)] {
                    let r = row(s, &g, 150.0, &e);
                    let v = row_value(s, C64::new(1.0, 0.0) / s, &g, 150.0, &e);
                    let m = ss.eval_rational(s);
                    for j in 0..3 {
                        let tol = 1e-11 * (1.0 + r.k[j].norm());
                        assert!((m[(0, j)] - r.k[j]).norm() < tol, "{e:?} entry {j}: {} vs {}", m[(0, j)], r.k[j]);
                        assert!((v[j] - r.k[j]).norm() < tol);
                    }
                    for i in 0..4 {
                        let h = 1e-6 * g[i].max(1e-3);
                        let (mut gp, mut gm) = (g, g);
                        gp[i] += h;
                        gm[i] -= h;
                        let (kp, km) = (row(s, &gp, 150.0, &e).k, row(s, &gm, 150.0, &e).k);
                        for j in 0..3 {
                            let fd = (kp[j] - km[j]) / (2.0 * h);
                            assert!((fd - r.dk[i][j]).norm() < 1e-6 * (1.0 + fd.norm()), "d/d{i} entry {j}");
                        }
                    }
                }
                // Minimal: filters, D filter and (with K_I) one integrator.
                let filters = |f: &FilterChain| {
                    f.lowpass1.is_some() as usize
                        + 2 * f.lowpass2.is_some() as usize
                        + 2 * f.notches.iter().flatten().count()
                        + f.delay.is_some() as usize
                };
                let want = filters(&e.rate_filter)
                    + filters(&e.target_filter)
                    + filters(&e.error_filter)
                    + filters(&e.output_filter)
                    + 1
                    + (ki != 0.0) as usize;
                assert_eq!(ss.order(), want);
            }
        }
    }

    #[test]
    fn without_elements_it_is_the_papers_cascade() {
        let g = [0.142, 0.287, 0.00263, 12.5];
        for s in [C64::new(0.0, 3.0), C64::new(0.0, 90.0)] {
            let a = row(s, &g, 150.0, &LoopElements::NONE);
            let b = super::super::cascade::row(s, &g, Some(150.0));
            for j in 0..3 {
                assert!((a.k[j] - b.k[j]).norm() < 1e-13 * (1.0 + b.k[j].norm()));
            }
        }
    }
}
