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
use nalgebra::{Matrix3, Vector3};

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
        Controller { gains, e_i: Vector3::zeros(), x_f: Vector3::zeros(), h, sat }
    }

    /// The torque command for this sample, and whether any axis saturated.
    pub fn torque(&mut self, m: &Measurement) -> (Vector3<f64>, bool) {
        let re = m.r_d.transpose() * m.r;
        let (raw, integrand) = match self.gains {
            LawGains::Cascade { k_r, kp, ki, kd, n, feedforward } => {
                let er = e_r(&k_r, &re);
                let mut wv = -er;
                if feedforward {
                    wv += re.transpose() * m.w_d;
                }
                let err = wv - m.w;
                let d_term = match n {
                    None => *m.w_dot,
                    Some(n) => (m.w - self.x_f) * n,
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
        }
        (tau, saturated)
    }
}
