//! The attitude laws as the paper writes them (not their linearisations), discretised at the
//! simulation step like an autopilot's.
//!
//! * Cascade (§V): `ω_v = −e_R(R_e) [+ R_eᵀ ω_d]` (eqs 18/34), `τ = PI(s)(ω_v − ω) − D(s) ω`
//!   (eq 19), `e_R = ½(K_R R_e − R_eᵀ K_R)^∨` (eq 20), the derivative on the measured rate only
//!   (pure, or filtered at `N`).
//! * PI-like (§VI, eqs 38–39 in the approximated form of Remark 7): `τ = −e_R(R_e) − K_ω e_ω −
//!   K_I e_I`, `ė_I = e_R(R_e) + K_ωI e_ω`, `e_ω = ω − R_eᵀ ω_d`.
//!
//! `R_e = R_dᵀ R` with `(R_d, ω_d)` the filtered reference. The integrators stop integrating
//! while the torque is saturated in the direction the error pushes it (conditional
//! integration, as autopilots do).

use super::so3::e_r;
use crate::arch::{FilterChain, LoopElements};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// An autopilot's loop in the simulation, per axis (see [`crate::autopilot`]): the filters and
/// where D acts, the D filter, the rate-setpoint and integrator limits, and the attitude loop
/// running every `attitude_every`-th step (its hold is simulated as it is, so the Padé delay of
/// a target filter is left out).
#[derive(Clone, Debug, PartialEq)]
pub struct SimAutopilot {
    /// The loop elements of each axis.
    pub elements: [LoopElements; 3],
    /// The D filter `N` of each axis (rad/s).
    pub deriv_filter: [f64; 3],
    /// `|ω_sp| ≤ limit` per axis (rad/s).
    pub rate_limit: [Option<f64>; 3],
    /// `|K_I e_I| ≤ limit` per axis (torque units).
    pub integrator_limit: [Option<f64>; 3],
    /// The attitude loop runs every this many steps (1: every step).
    pub attitude_every: usize,
    /// ArduPilot's sqrt controller per axis: its second-order limit (rad/s²), applied to each
    /// component of the attitude error with `P = K_R` ([`crate::autopilot::sqrt_controller`];
    /// ArduPilot applies it to its rotation-vector error, the simulation to the geometric
    /// law's error, which agree to first order).
    pub sqrt_accel: [Option<f64>; 3],
}

/// A filter chain discretised with a zero-order hold at the controller's step.
#[derive(Clone, Debug)]
struct Discrete {
    phi: DMatrix<f64>,
    gam: DVector<f64>,
    c: DMatrix<f64>,
    d: f64,
    x: DVector<f64>,
}

impl Discrete {
    fn new(f: &FilterChain, h: f64) -> Discrete {
        let ss = f.to_ss();
        let n = ss.order();
        let mut m = DMatrix::zeros(n + 1, n + 1);
        m.view_mut((0, 0), (n, n)).copy_from(&(ss.a() * h));
        m.view_mut((0, n), (n, 1)).copy_from(&(ss.b() * h));
        let e = m.exp();
        Discrete {
            phi: e.view((0, 0), (n, n)).into_owned(),
            gam: e.view((0, n), (n, 1)).column(0).into_owned(),
            c: ss.c().clone(),
            d: ss.d()[(0, 0)],
            x: DVector::zeros(n),
        }
    }

    /// The output for input `u` at this sample, then the state advanced with `u` held.
    fn step(&mut self, u: f64) -> f64 {
        let y = if self.x.is_empty() { 0.0 } else { (&self.c * &self.x)[(0, 0)] } + self.d * u;
        if !self.x.is_empty() {
            self.x = &self.phi * &self.x + &self.gam * u;
        }
        y
    }
}

/// The state of the autopilot's loop elements.
#[derive(Clone, Debug)]
struct ApState {
    cfg: SimAutopilot,
    rate: [Discrete; 3],
    target: [Discrete; 3],
    error: [Discrete; 3],
    output: [Discrete; 3],
    wv_held: Vector3<f64>,
    step: usize,
    /// The last attitude-loop output hit the rate limit on some axis.
    limited: bool,
}

/// The gains of one law, per axis, with the law's diagonal `K_R`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LawGains {
    /// The cascade.
    Cascade {
        /// Diagonal `K_R` of eq 20.
        k_r: [f64; 3],
        /// `K_P` per axis.
        kp: [f64; 3],
        /// `K_I` per axis.
        ki: [f64; 3],
        /// `K_D` per axis.
        kd: [f64; 3],
        /// Derivative filter `N` (rad/s), `None` for the pure derivative.
        n: Option<f64>,
        /// Feed the reference rate forward (eq 34).
        feedforward: bool,
    },
    /// The PI-like law.
    Pi {
        /// Diagonal `K_R`.
        k_r: [f64; 3],
        /// `K_ω` per axis.
        kw: [f64; 3],
        /// `K_I` per axis.
        ki: [f64; 3],
        /// `K_ωI` per axis.
        kwi: [f64; 3],
    },
}

/// The controller's state.
#[derive(Clone, Debug)]
pub struct Controller {
    gains: LawGains,
    e_i: Vector3<f64>,
    x_f: Vector3<f64>,
    h: f64,
    sat: Option<f64>,
    ap: Option<ApState>,
}

/// What the controller sees at one sample.
pub struct Measurement<'a> {
    /// Attitude.
    pub r: &'a Matrix3<f64>,
    /// Body rate.
    pub w: &'a Vector3<f64>,
    /// Body-rate derivative (for the pure derivative).
    pub w_dot: &'a Vector3<f64>,
    /// Filtered reference attitude.
    pub r_d: &'a Matrix3<f64>,
    /// Filtered reference rate.
    pub w_d: &'a Vector3<f64>,
}

impl Controller {
    /// A controller at rest, sampled every `h` seconds, torque saturated at `±sat`.
    pub fn new(gains: LawGains, h: f64, sat: Option<f64>) -> Controller {
        Controller { gains, e_i: Vector3::zeros(), x_f: Vector3::zeros(), h, sat, ap: None }
    }

    /// The cascade in an autopilot's loop.
    pub fn with_autopilot(mut self, cfg: SimAutopilot) -> Controller {
        let h = self.h;
        let d = |f: &FilterChain| Discrete::new(f, h);
        let no_delay = |f: &FilterChain| FilterChain { delay: None, ..*f };
        let e = cfg.elements;
        self.ap = Some(ApState {
            rate: [d(&e[0].rate_filter), d(&e[1].rate_filter), d(&e[2].rate_filter)],
            target: [
                d(&no_delay(&e[0].target_filter)),
                d(&no_delay(&e[1].target_filter)),
                d(&no_delay(&e[2].target_filter)),
            ],
            error: [d(&e[0].error_filter), d(&e[1].error_filter), d(&e[2].error_filter)],
            output: [d(&e[0].output_filter), d(&e[1].output_filter), d(&e[2].output_filter)],
            wv_held: Vector3::zeros(),
            step: 0,
            limited: false,
            cfg,
        });
        self
    }

    /// True when the rate setpoint held now is clipped by the autopilot's rate limit.
    pub fn rate_limited(&self) -> bool {
        self.ap.as_ref().is_some_and(|a| a.limited)
    }

    /// The cascade through the autopilot's elements: the torque before saturation and the
    /// integrand.
    fn autopilot_cascade(&mut self, m: &Measurement, re: &Matrix3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let LawGains::Cascade { k_r, kp, ki, kd, feedforward, .. } = self.gains else {
            unreachable!("autopilot loops are cascades")
        };
        let h = self.h;
        let ap = self.ap.as_mut().expect("called with an autopilot");
        if ap.step.is_multiple_of(ap.cfg.attitude_every.max(1)) {
            let mut wv = -e_r(&k_r, re);
            for i in 0..3 {
                if let Some(a) = ap.cfg.sqrt_accel[i].filter(|_| k_r[i] > 0.0) {
                    wv[i] = crate::autopilot::sqrt_controller(wv[i] / k_r[i], k_r[i], a);
                }
            }
            if feedforward {
                wv += re.transpose() * m.w_d;
            }
            ap.limited = false;
            for i in 0..3 {
                if let Some(l) = ap.cfg.rate_limit[i] {
                    ap.limited |= wv[i].abs() > l;
                    wv[i] = wv[i].clamp(-l, l);
                }
            }
            ap.wv_held = wv;
        }
        ap.step += 1;
        let (mut tau, mut integrand) = (Vector3::zeros(), Vector3::zeros());
        for i in 0..3 {
            let n = ap.cfg.deriv_filter[i];
            let wt = ap.target[i].step(ap.wv_held[i]);
            let qf = ap.rate[i].step(m.w[i]);
            let e = ap.error[i].step(wt - qf);
            // D(s) = N s/(s + N) on the error (ArduPilot) or on the filtered rate (PX4).
            let (dv, sign) = if ap.cfg.elements[i].d_on_error { (e, 1.0) } else { (qf, -1.0) };
            // N s/(s + N) under a held input, exactly: the filter state's mean slope over the
            // step. The instantaneous N·(u − x) had a low-frequency gain of Nh/(1 − e^{−Nh})
            // (×1.10 at N = 200, ×1.58 at N = 1000 at 1 kHz), so results depended on dt.
            let step = (dv - self.x_f[i]) * (1.0 - (-n * h).exp());
            let d = step / h;
            self.x_f[i] += step;
            // The rate feed-forward on the (target-filtered) setpoint, inside the attitude loop.
            let ff = ap.cfg.elements[i].rate_ff * wt;
            tau[i] = ap.output[i].step(kp[i] * e + ki[i] * self.e_i[i] + sign * kd[i] * d + ff);
            integrand[i] = e;
        }
        (tau, integrand)
    }

    /// The torque command for this sample, and whether any axis saturated.
    pub fn torque(&mut self, m: &Measurement) -> (Vector3<f64>, bool) {
        let re = m.r_d.transpose() * m.r;
        let (raw, integrand) = match self.gains {
            LawGains::Cascade { .. } if self.ap.is_some() => self.autopilot_cascade(m, &re),
            LawGains::Cascade { k_r, kp, ki, kd, n, feedforward } => {
                let er = e_r(&k_r, &re);
                let mut wv = -er;
                if feedforward {
                    wv += re.transpose() * m.w_d;
                }
                let err = wv - m.w;
                // N s/(s + N) under a held input, exactly: the state's mean slope over the step
                // (see `autopilot_cascade`), so that the result does not depend on dt.
                let d_term = match n {
                    None => *m.w_dot,
                    Some(n) => (m.w - self.x_f) * ((1.0 - (-n * self.h).exp()) / self.h),
                };
                let mut tau = Vector3::zeros();
                for i in 0..3 {
                    tau[i] = kp[i] * err[i] + ki[i] * self.e_i[i] - kd[i] * d_term[i];
                }
                if let Some(n) = n {
                    // x_f = N/(s+N) ω, integrated exactly over the step.
                    self.x_f += (m.w - self.x_f) * (1.0 - (-n * self.h).exp());
                }
                (tau, err)
            }
            LawGains::Pi { k_r, kw, ki, kwi } => {
                let er = e_r(&k_r, &re);
                let ew = m.w - re.transpose() * m.w_d;
                let mut tau = Vector3::zeros();
                let mut integrand = Vector3::zeros();
                for i in 0..3 {
                    tau[i] = -er[i] - kw[i] * ew[i] - ki[i] * self.e_i[i];
                    integrand[i] = er[i] + kwi[i] * ew[i];
                }
                (tau, integrand)
            }
        };
        let mut tau = raw;
        let mut saturated = false;
        let sign = match self.gains {
            LawGains::Cascade { .. } => 1.0,
            LawGains::Pi { .. } => -1.0,
        };
        for i in 0..3 {
            let mut hold = false;
            if let Some(s) = self.sat {
                if tau[i].abs() > s {
                    saturated = true;
                    // Integrating would push the torque further into the limit.
                    hold = (sign * integrand[i]).signum() == tau[i].signum();
                    tau[i] = tau[i].clamp(-s, s);
                }
            }
            if !hold {
                self.e_i[i] += integrand[i] * self.h;
            }
            // The autopilot's integrator limit bounds K_I e_I.
            if let (Some(ap), LawGains::Cascade { ki, .. }) = (&self.ap, &self.gains) {
                if let Some(l) = ap.cfg.integrator_limit[i].filter(|_| ki[i] > 0.0) {
                    self.e_i[i] = self.e_i[i].clamp(-l / ki[i], l / ki[i]);
                }
            }
        }
        (tau, saturated)
    }
}
