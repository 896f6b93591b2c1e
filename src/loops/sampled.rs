//! The loop as an autopilot samples it: the plant behind an exact zero-order hold with its
//! fractional delay, the controller's own difference equations at the loop rate, and an
//! attitude loop that may run every `M`-th rate step.
//!
//! The tuner works on a continuous loop, with the hold as half a sample of delay. This module
//! is the check of that loop as it runs, used by every profile's verdict and export:
//!
//! * **Plant.** `G(s)/s` (angle) and `G(s)` (rate) from one delay-free realisation, with the
//!   sensor-rate filters (gyro low-pass and notches, PX4's D-term filter on the filtered rate's
//!   derivative) kept continuous: they run at kHz. The torque computed at step `k` acts from
//!   `kh + τ` for one sample, `τ` the plant delay plus the computation delay; with
//!   `τ = (d + f)h` the step is `x⁺ = Φx + Γ₁u_{k−d−1} + Γ₀u_{k−d}`, `Γ₀ = Γ((1−f)h)`,
//!   `Γ₁ = e^{A(1−f)h}Γ(fh)`, `Γ(t) = ∫₀ᵗ e^{As} ds B` (the modified z-transform, from one
//!   matrix exponential of `[[A, B], [0, 0]]t` each).
//! * **Controller.** [`SampledLaw`] writes each autopilot's update as its source runs it, one
//!   statement per line of the source. The matrices are read off that update by applying it to
//!   unit vectors, so that the equations exist once, in the form they are checked against.
//! * **Attitude loop.** Every `M` steps it computes the rate setpoint `−K̃_R θ`; the rate loop
//!   uses it from `L` steps later (`L` in a range when the scheduling decides it). The system is
//!   then `M`-periodic, and is lifted to period `T = Mh`: stable exactly when the lifted
//!   matrix's spectral radius is below 1.
//! * **Norms.** The disturbance `d` adds to the angle where the attitude loop samples it, as in
//!   the continuous loop (`d` reaches the loop only there). `S: d → θ + d` at the attitude
//!   samples is an ordinary transfer function in `e^{jωT}`, weighted by `|W_S(jω)|`. `R: d → u`
//!   has `M` outputs per input: at `ω` the torque is a sum of alias components at
//!   `ω + 2πk/T` (`k < M`), each weighted by `|W_R|` at its own frequency, and the gain is their
//!   power. For `M = 1` both are `|W(jω)| |X(e^{jωh})|`. The supremum over `(0, π/T]` is taken
//!   on a dense logarithmic grid with the largest peaks refined: a check, not a certificate.
//!
//! Written here because no crate evaluates sampled-data loops with fractional delays; the
//! matrix exponential is nalgebra's.

use super::AxisPlant;
use crate::arch::FilterChain;
use crate::error::{Error, Result};
use crate::linalg::C64;
use crate::weights::Weight;
use nalgebra::DMatrix;

/// How an autopilot samples its loop.
#[derive(Clone, Debug, PartialEq)]
pub struct Sampling {
    /// The rate loop's rate (Hz).
    pub rate_hz: f64,
    /// The attitude loop runs every this many rate steps (1: every step).
    pub attitude_every: usize,
    /// Rate steps from the attitude sample to the first rate update that uses its setpoint:
    /// every value in this range is checked, and the worst is reported.
    pub latency: (usize, usize),
    /// Computation delay from the gyro sample to the torque (s).
    pub compute_delay: f64,
    /// The model's delay already holds the hold's half sample and the computation delay (a model
    /// identified from the autopilot's logged command): half a sample is taken out of it.
    pub hold_in_model: bool,
    /// Filters on the measured rate that run at the sensor rate (continuous).
    pub sensor_filter: FilterChain,
    /// The rate feed-forward: PX4 adds `FF · ω_sp` to the torque (before the yaw torque
    /// filter), ArduPilot `FF · FLTT(target)` in the mixer.
    pub rate_ff: f64,
    /// The controller's difference equations.
    pub law: SampledLaw,
}

/// A rate controller as its source runs it, once per rate step of `h` seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SampledLaw {
    /// PX4's `RateControl::update`: `τ = P e + I − D α_f` with the integrator updated after the
    /// output (`I += I_gain e h`), `α_f` the sensor-rate filtered derivative `N s/(s + N)` of
    /// the filtered rate; on yaw from v1.16 an `AlphaFilter` on the torque at the loop rate.
    Px4 {
        /// The D-term filter `N` (rad/s), continuous.
        deriv_filter: f64,
        /// `MC_YAW_TQ_CUTOFF` (Hz), if any.
        torque_cutoff_hz: Option<f64>,
    },
    /// ArduPilot's `AC_PID::update_all`: the target through `FLTT`, the error through `FLTE`,
    /// the backward difference of that error through `FLTD`, the integrator updated before the
    /// output. A cutoff of 0 is no filter (`calc_lowpass_alpha_dt` returns 1).
    ArduPilot {
        /// `FLTT` (Hz).
        fltt_hz: f64,
        /// `FLTE` (Hz).
        flte_hz: f64,
        /// `FLTD` (Hz).
        fltd_hz: f64,
    },
}

impl SampledLaw {
    /// The D path per unit of `K_D`, from the filtered rate the controller reads to its output,
    /// at `s` for a loop step of `h` seconds: PX4's `N s/(s + N)` on the rate, ArduPilot's
    /// backward difference `(1 − e^{−sh})/h` of the error through `FLTE` and `FLTD` (continuous
    /// one-pole equivalents). A review's D-term noise is the rate's spectrum through it.
    pub fn d_path(&self, s: C64, h: f64) -> C64 {
        let lp = |hz: f64| {
            if hz > 0.0 {
                let w = 2.0 * std::f64::consts::PI * hz;
                C64::new(w, 0.0) / (s + w)
            } else {
                C64::new(1.0, 0.0)
            }
        };
        match *self {
            SampledLaw::Px4 { deriv_filter, .. } => s * deriv_filter / (s + deriv_filter),
            SampledLaw::ArduPilot { flte_hz, fltd_hz, .. } => {
                (C64::new(1.0, 0.0) - (-s * h).exp()) / h * lp(flte_hz) * lp(fltd_hz)
            }
        }
    }
}

/// The loop's figures at the sampling instants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampledFigures {
    /// `‖W_S S‖` (∞ when unstable).
    pub js: f64,
    /// `‖W_R R‖` (∞ when unstable).
    pub jr: f64,
    /// Where `J_S` peaks (rad/s).
    pub js_peak_rad_s: Option<f64>,
    /// Where `J_R` peaks (rad/s).
    pub jr_peak_rad_s: Option<f64>,
    /// Every latency in the range gives a stable loop.
    pub stable: bool,
    /// The largest spectral radius of the lifted loop over the latencies (stable below 1).
    pub spectral_radius: f64,
    /// The frequency of that eigenvalue, `|arg z|/T` (rad/s).
    pub radius_rad_s: f64,
    /// The latency (rate steps) of the worst `J_R`, or of the instability (`J_S` may peak at
    /// another).
    pub latency: usize,
    /// The plant delay the hold saw (s): the model's, plus computation, less half a sample when
    /// the model already holds the hold.
    pub delay: f64,
}

/// `h/(h + 1/(2πf))`: the one-pole update of ArduPilot's `calc_lowpass_alpha_dt` and PX4's
/// `AlphaFilter`; 1 (no filter) at `f = 0`.
pub fn alpha(h: f64, hz: f64) -> f64 {
    if hz > 0.0 {
        h / (h + 1.0 / (2.0 * std::f64::consts::PI * hz))
    } else {
        1.0
    }
}

/// The continuous part: `u → [θ, q_f, α_f]` with states `[plant, sensor filter, D filter]`.
struct Continuous {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
}

fn continuous(plant: &AxisPlant, filter: &FilterChain, deriv: Option<f64>) -> Result<Continuous> {
    let p = plant.angle_ss(None)?;
    let (ap, bp, cp) = (p.a().clone(), p.b().clone(), p.c().clone());
    let cq = &cp * &ap;
    let dq = (&cp * &bp)[(0, 0)];
    let f = filter.to_ss();
    let (af, bf, cf, df) = (f.a(), f.b(), f.c(), f.d()[(0, 0)]);
    let (np, nf) = (ap.nrows(), af.nrows());
    let nd = deriv.is_some() as usize;
    let n = np + nf + nd;
    let mut a = DMatrix::zeros(n, n);
    let mut b = DMatrix::zeros(n, 1);
    a.view_mut((0, 0), (np, np)).copy_from(&ap);
    b.view_mut((0, 0), (np, 1)).copy_from(&bp);
    a.view_mut((np, 0), (nf, np)).copy_from(&(bf * &cq));
    a.view_mut((np, np), (nf, nf)).copy_from(af);
    b.view_mut((np, 0), (nf, 1)).copy_from(&(bf * dq));
    // q_f = C_f x_f + D_f (C_q x_p + D_q u).
    let mut cqf = DMatrix::zeros(1, n);
    cqf.view_mut((0, 0), (1, np)).copy_from(&(&cq * df));
    cqf.view_mut((0, np), (1, nf)).copy_from(cf);
    let dqf = df * dq;
    let mut c = DMatrix::zeros(3, n);
    let mut d = DMatrix::zeros(3, 1);
    c.view_mut((0, 0), (1, np)).copy_from(&cp);
    c.row_mut(1).copy_from(&cqf);
    d[(1, 0)] = dqf;
    if let Some(nn) = deriv {
        // x_d' = −N x_d + q_f, α_f = N q_f − N² x_d.
        let k = np + nf;
        for j in 0..n {
            a[(k, j)] += cqf[(0, j)];
        }
        a[(k, k)] -= nn;
        b[(k, 0)] = dqf;
        for j in 0..n {
            c[(2, j)] = nn * cqf[(0, j)];
        }
        c[(2, k)] -= nn * nn;
        d[(2, 0)] = nn * dqf;
    }
    Ok(Continuous { a, b, c, d })
}

/// `(e^{At}, ∫₀ᵗ e^{As} ds B)`.
fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, t: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let mut m = DMatrix::zeros(n + 1, n + 1);
    m.view_mut((0, 0), (n, n)).copy_from(&(a * t));
    m.view_mut((0, n), (n, 1)).copy_from(&(b * t));
    let e = m.exp();
    (e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, 1)).into_owned())
}

/// One rate step of the loop, linear in the state and the disturbance.
struct Stepper {
    h: f64,
    cont: Continuous,
    phi: DMatrix<f64>,
    gamma0: DMatrix<f64>,
    gamma1: DMatrix<f64>,
    /// Whole samples of delay `d`.
    whole: usize,
    law: SampledLaw,
    gains: [f64; 4],
    every: usize,
    latency: usize,
    ff: f64,
}

impl Stepper {
    fn n_ctrl(&self) -> usize {
        match self.law {
            SampledLaw::Px4 { .. } => 3,
            SampledLaw::ArduPilot { .. } => 5,
        }
    }

    fn order(&self) -> usize {
        self.cont.a.nrows() + self.whole + 1 + self.n_ctrl()
    }

    /// Step `k` (phase `k mod M`): returns the next state and `[θ + d, u, q_f]` (`q_f` the
    /// filtered rate the controller read). With `rate_sp` the
    /// attitude loop is open: the rate loop follows that setpoint, published every step (a
    /// pilot's or a mission's rate command).
    fn step(&self, x: &[f64], dist: f64, phase: usize, rate_sp: Option<f64>) -> (Vec<f64>, [f64; 3]) {
        let nc = self.cont.a.nrows();
        let nv = self.whole + 1;
        let (xc, rest) = x.split_at(nc);
        let (v, ctrl) = rest.split_at(nv);
        // v[i] = u_{k−1−i}; the input in force just before t_k is u_{k−d−1} = v[d].
        let u_old = v[self.whole];
        let out =
            |row: usize| (0..nc).map(|j| self.cont.c[(row, j)] * xc[j]).sum::<f64>() + self.cont.d[(row, 0)] * u_old;
        let (theta, rate, accel) = (out(0), out(1), out(2));
        let measured = theta + dist;
        let [kp, ki, kd, kr] = self.gains;
        let h = self.h;
        let attitude_step = phase == 0 || rate_sp.is_some();
        let commanded = rate_sp.unwrap_or(-kr * measured);
        let mut next_ctrl = ctrl.to_vec();
        let u = match self.law {
            SampledLaw::Px4 { torque_cutoff_hz, .. } => {
                // ctrl = [published rate setpoint, integrator, torque filter].
                let published = if attitude_step { commanded } else { ctrl[0] };
                let setpoint = if self.latency == 0 { published } else { ctrl[0] };
                let error = setpoint - rate;
                let torque = kp * error + ctrl[1] - kd * accel + self.ff * setpoint;
                next_ctrl[0] = published;
                next_ctrl[1] = ctrl[1] + ki * error * h;
                match torque_cutoff_hz {
                    Some(f) => {
                        let y = ctrl[2] + alpha(h, f) * (torque - ctrl[2]);
                        next_ctrl[2] = y;
                        y
                    }
                    None => {
                        // Unused: held at 0 (a mode at z = 0, not a spurious one at z = 1).
                        next_ctrl[2] = 0.0;
                        torque
                    }
                }
            }
            SampledLaw::ArduPilot { fltt_hz, flte_hz, fltd_hz } => {
                // ctrl = [published target, _target, _error, _derivative, _integrator].
                let published = if attitude_step { commanded } else { ctrl[0] };
                let target = if self.latency == 0 { published } else { ctrl[0] };
                let filtered_target = ctrl[1] + alpha(h, fltt_hz) * (target - ctrl[1]);
                let error = ctrl[2] + alpha(h, flte_hz) * ((filtered_target - rate) - ctrl[2]);
                let derivative = ctrl[3] + alpha(h, fltd_hz) * ((error - ctrl[2]) / h - ctrl[3]);
                let integrator = ctrl[4] + error * ki * h;
                next_ctrl = vec![published, filtered_target, error, derivative, integrator];
                kp * error + integrator + kd * derivative + self.ff * filtered_target
            }
        };
        let u_now = if self.whole == 0 { u } else { v[self.whole - 1] };
        let mut next = Vec::with_capacity(x.len());
        for i in 0..nc {
            let mut s = self.gamma1[(i, 0)] * u_old + self.gamma0[(i, 0)] * u_now;
            for j in 0..nc {
                s += self.phi[(i, j)] * xc[j];
            }
            next.push(s);
        }
        next.push(u);
        next.extend_from_slice(&v[..self.whole]);
        next.extend_from_slice(&next_ctrl);
        (next, [measured, u, rate])
    }

    /// The lifted system over `M` steps, with the disturbance at the attitude sample (phase 0):
    /// `x⁺ = Ā x + B̄ d`, `[z_S; z_R,0 … z_R,M−1] = C̄ x + D̄ d`.
    fn lifted(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let (n, m) = (self.order(), self.every);
        let run = |x0: Vec<f64>, dist: f64| {
            let mut x = x0;
            let mut z = vec![0.0; 1 + m];
            for k in 0..m {
                let (next, out) = self.step(&x, if k == 0 { dist } else { 0.0 }, k, None);
                if k == 0 {
                    z[0] = out[0];
                }
                z[1 + k] = out[1];
                x = next;
            }
            (x, z)
        };
        let (mut a, mut c) = (DMatrix::zeros(n, n), DMatrix::zeros(1 + m, n));
        for j in 0..n {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            let (x, z) = run(e, 0.0);
            a.set_column(j, &nalgebra::DVector::from_vec(x));
            c.set_column(j, &nalgebra::DVector::from_vec(z));
        }
        let (x, z) = run(vec![0.0; n], 1.0);
        (a, DMatrix::from_column_slice(n, 1, &x), c, DMatrix::from_column_slice(1 + m, 1, &z))
    }
}

impl Sampling {
    /// Checks the rates and filters.
    pub fn validate(&self) -> Result<()> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(Error::InvalidArgument(format!("loop rate {} Hz must be > 0", self.rate_hz)));
        }
        if self.attitude_every == 0 || self.attitude_every > 64 {
            return Err(Error::InvalidArgument(format!(
                "the attitude loop every {} rate steps: must be 1..=64",
                self.attitude_every
            )));
        }
        if self.latency.0 > self.latency.1 || self.latency.1 > 1 {
            return Err(Error::InvalidArgument(format!("latency {:?} rate steps: must be within 0..=1", self.latency)));
        }
        if !(self.compute_delay.is_finite() && self.compute_delay >= 0.0) {
            return Err(Error::InvalidArgument(format!("computation delay {} s must be >= 0", self.compute_delay)));
        }
        if !(self.rate_ff.is_finite() && self.rate_ff >= 0.0) {
            return Err(Error::InvalidArgument(format!("rate feed-forward {} must be finite and >= 0", self.rate_ff)));
        }
        self.sensor_filter.validate("sensor filter")
    }

    /// The rate step `h` (s).
    pub fn period(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// The delay the hold sees for a plant with delay `model_delay`.
    pub fn hold_delay(&self, model_delay: f64) -> f64 {
        if self.hold_in_model {
            (model_delay - 0.5 * self.period()).max(0.0)
        } else {
            model_delay + self.compute_delay
        }
    }

    /// The loop's one-step map for `gains`, at the first latency of the range, and the delay
    /// the hold sees.
    fn stepper(&self, plant: &AxisPlant, gains: &[f64; 4]) -> Result<(Stepper, f64)> {
        self.validate()?;
        if plant.is_measured() {
            return Err(Error::InvalidArgument(
                "measured frequency-response data have no state-space model, so the sampled loop cannot be formed"
                    .into(),
            ));
        }
        let h = self.period();
        let deriv = match self.law {
            SampledLaw::Px4 { deriv_filter, .. } => Some(deriv_filter),
            SampledLaw::ArduPilot { .. } => None,
        };
        let cont = continuous(plant, &self.sensor_filter, deriv)?;
        let tau = self.hold_delay(plant.delay());
        let steps = tau / h;
        let mut whole = steps.floor() as usize;
        let mut frac = steps - whole as f64;
        if frac > 1.0 - 1e-12 {
            whole += 1;
            frac = 0.0;
        } else if frac < 1e-12 {
            frac = 0.0;
        }
        let (phi, _) = zoh(&cont.a, &cont.b, h);
        let (e_late, gamma0) = zoh(&cont.a, &cont.b, (1.0 - frac) * h);
        let (_, g_early) = zoh(&cont.a, &cont.b, frac * h);
        let gamma1 = e_late * g_early;
        let st = Stepper {
            h,
            cont,
            phi,
            gamma0,
            gamma1,
            whole,
            law: self.law,
            gains: *gains,
            every: self.attitude_every,
            latency: self.latency.0,
            ff: self.rate_ff,
        };
        Ok((st, tau))
    }

    /// The rate loop's response to a unit step of the rate setpoint, with the attitude loop
    /// open: the filtered rate the controller reads at each of `steps` rate steps from the step
    /// (`t = k h`), for `gains` `[K_P, K_I, K_D, ·]` in the plant's units. This is what a log's
    /// setpoint → rate response is (the setpoint as published, the rate as the controller read
    /// it), at the first latency of the range.
    pub fn rate_step(&self, plant: &AxisPlant, gains: &[f64; 4], steps: usize) -> Result<Vec<f64>> {
        let (st, _) = self.stepper(plant, gains)?;
        // Stable exactly when the one-step map with the setpoint held has its spectral radius
        // below 1 (a diverging response is finite for a long while), but for the modes at
        // z = 1 that the rate does not see: the angle (open here) and, without I, the
        // integrator held at 0.
        let n = st.order();
        let mut a = DMatrix::zeros(n, n);
        for j in 0..n {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            a.set_column(j, &nalgebra::DVector::from_vec(st.step(&e, 0.0, 0, Some(0.0)).0));
        }
        let eig = crate::linalg::eigenvalues(&a).map_err(|e| Error::InvalidArgument(format!("sampled loop: {e}")))?;
        let radius = eig.iter().filter(|z| (*z - 1.0).norm() > 1e-9).map(|z| z.norm()).fold(0.0, f64::max);
        if !(radius < 1.0) {
            return Err(Error::InvalidArgument(format!(
                "the rate loop is unstable as sampled (spectral radius {}): it has no step response",
                crate::fmt_short(radius, 6)
            )));
        }
        let mut x = vec![0.0; n];
        let mut out = Vec::with_capacity(steps);
        for _ in 0..steps {
            let (next, z) = st.step(&x, 0.0, 0, Some(1.0));
            out.push(z[2]);
            x = next;
        }
        Ok(out)
    }

    /// The loop's stability and weighted norms at the sampling instants, for `gains`
    /// `[K_P, K_I, K_D, K̃_R]` in the plant's units, the worst over the latency range.
    pub fn evaluate(&self, plant: &AxisPlant, gains: &[f64; 4], ws: &Weight, wr: &Weight) -> Result<SampledFigures> {
        let (mut st, tau) = self.stepper(plant, gains)?;
        let mut worst: Option<SampledFigures> = None;
        for latency in self.latency.0..=self.latency.1 {
            st.latency = latency;
            let f = figures(&st, ws, wr, tau)?;
            worst = Some(match worst {
                None => f,
                Some(w) => SampledFigures {
                    js: w.js.max(f.js),
                    jr: w.jr.max(f.jr),
                    js_peak_rad_s: if f.js > w.js { f.js_peak_rad_s } else { w.js_peak_rad_s },
                    jr_peak_rad_s: if f.jr > w.jr { f.jr_peak_rad_s } else { w.jr_peak_rad_s },
                    stable: w.stable && f.stable,
                    spectral_radius: w.spectral_radius.max(f.spectral_radius),
                    radius_rad_s: if f.spectral_radius > w.spectral_radius { f.radius_rad_s } else { w.radius_rad_s },
                    latency: if (!f.stable && w.stable) || (f.stable == w.stable && f.jr > w.jr) {
                        latency
                    } else {
                        w.latency
                    },
                    delay: tau,
                },
            });
        }
        Ok(worst.expect("the latency range is not empty"))
    }
}

/// The lifted loop in Hessenberg coordinates, for its frequency response in `O(n²)` a point.
struct Lifted {
    solver: crate::linalg::hess_solve::HessSolver,
    b: Vec<f64>,
    c: DMatrix<f64>,
    d: Vec<f64>,
    m: usize,
    h: f64,
}

impl Lifted {
    fn new(a: DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, d: &DMatrix<f64>, m: usize, h: f64) -> Lifted {
        let hs = crate::linalg::hessenberg::Hessenberg::new(a, true);
        let q = hs.q.expect("Q was requested");
        let b = (q.transpose() * b).column(0).iter().copied().collect();
        Lifted {
            solver: crate::linalg::hess_solve::HessSolver::new(&hs.h),
            b,
            c: c * q,
            d: d.column(0).iter().copied().collect(),
            m,
            h,
        }
    }

    /// `[|W_S(jω) S|, ‖W_R R‖]` at `ω ≤ π/T`: `S` at the attitude samples; `R` the torque at
    /// every rate step, split into its alias components `Û_k` at `ω_k = ω + 2πk/T` (folded into
    /// `(−π/h, π/h]`) and measured by its power, `(Σ |W_R(jω_k) Û_k|²)^½`.
    fn gains(&mut self, w: f64, ws: &Weight, wr: &Weight) -> [f64; 2] {
        let (m, h) = (self.m, self.h);
        let t = m as f64 * h;
        let z = C64::from_polar(1.0, w * t);
        let mut x = vec![C64::new(0.0, 0.0); self.b.len()];
        if !self.solver.solve_real_rhs(z, &self.b, &mut x) {
            return [f64::INFINITY; 2];
        }
        let y: Vec<C64> =
            (0..self.c.nrows()).map(|r| (0..x.len()).map(|j| x[j] * self.c[(r, j)]).sum::<C64>() + self.d[r]).collect();
        let y = |r: usize, _: usize| y[r];
        let js = ws.mag(w) * y(0, 0).norm();
        if m == 1 {
            return [js, wr.mag(w) * y(1, 0).norm()];
        }
        let nyq = std::f64::consts::PI / h;
        let mut power = 0.0;
        for k in 0..m {
            let wk = w + 2.0 * std::f64::consts::PI * k as f64 / t;
            let wk = if wk > nyq { wk - 2.0 * nyq } else { wk };
            // Û_k = (1/M) Σ_i e^{−jω_k h i} u_i.
            let uk: C64 =
                (0..m).map(|i| y(1 + i, 0) * C64::from_polar(1.0, -wk * h * i as f64)).sum::<C64>() / m as f64;
            power += (wr.mag(wk.abs()) * uk.norm()).powi(2);
        }
        [js, power.sqrt()]
    }
}

fn figures(st: &Stepper, ws: &Weight, wr: &Weight, tau: f64) -> Result<SampledFigures> {
    let (a, b, c, d) = st.lifted();
    let t = st.every as f64 * st.h;
    let eig = crate::linalg::eigenvalues(&a).map_err(|e| Error::InvalidArgument(format!("sampled loop: {e}")))?;
    let top = eig.iter().copied().max_by(|x, y| x.norm().total_cmp(&y.norm())).unwrap_or(C64::new(0.0, 0.0));
    let (radius, radius_w) = (top.norm(), top.arg().abs() / t);
    let stable = radius < 1.0 && radius.is_finite();
    if !stable {
        return Ok(SampledFigures {
            js: f64::INFINITY,
            jr: f64::INFINITY,
            js_peak_rad_s: None,
            jr_peak_rad_s: None,
            stable,
            spectral_radius: radius,
            radius_rad_s: radius_w,
            latency: st.latency,
            delay: tau,
        });
    }
    let mut lifted = Lifted::new(a, &b, &c, &d, st.every, st.h);
    let top_w = std::f64::consts::PI / t;
    let lo = 1e-3f64.min(top_w * 1e-4);
    let n = 800;
    let grid: Vec<f64> = (0..=n).map(|i| lo * (top_w / lo).powf(i as f64 / n as f64)).collect();
    let vals: Vec<[f64; 2]> = grid.iter().map(|&w| lifted.gains(w, ws, wr)).collect();
    // The grid's step in ln ω: the width each local maximum is refined from.
    let width = (top_w / lo).ln() / n as f64;
    let mut best = [(0.0f64, None), (0.0f64, None)];
    for ch in 0..2 {
        // Refine the three largest local maxima (below π/T: beyond it the response repeats).
        let mut peaks: Vec<usize> = (0..=n)
            .filter(|&i| (i == 0 || vals[i][ch] >= vals[i - 1][ch]) && (i == n || vals[i][ch] >= vals[i + 1][ch]))
            .collect();
        peaks.sort_by(|&i, &j| vals[j][ch].total_cmp(&vals[i][ch]));
        for &i in peaks.iter().take(3) {
            let f = |w: f64| if w <= top_w { lifted.gains(w, ws, wr)[ch] } else { 0.0 };
            let (w, v, _) = crate::norm::refine_peak_tol(f, grid[i], width, 1e-6);
            for (v, w) in [(vals[i][ch], grid[i]), (v, w)] {
                if v > best[ch].0 {
                    best[ch] = (v, Some(w));
                }
            }
        }
    }
    Ok(SampledFigures {
        js: best[0].0,
        jr: best[1].0,
        js_peak_rad_s: best[0].1,
        jr_peak_rad_s: best[1].1,
        stable,
        spectral_radius: radius,
        radius_rad_s: radius_w,
        latency: st.latency,
        delay: tau,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arch::ControlLaw;
    use crate::lti::TransferFunction;
    use crate::tuning::Problem;

    fn pitch() -> AxisPlant {
        let g = TransferFunction::new(vec![9216.69, 23244.8], vec![1.0, 20.8856, 110.458, 860.449])
            .unwrap()
            .with_delay(0.006943)
            .unwrap();
        AxisPlant::new(&g).unwrap()
    }

    fn weights() -> (Weight, Weight) {
        (Weight::sensitivity(9.0, 8.0, -40.0).unwrap(), Weight::new(0.2, 23.26, 1e-4).unwrap())
    }

    /// The continuous loop's exact-delay norms with the same elements.
    fn continuous_norms(plant: &AxisPlant, law: ControlLaw, g: &[f64; 4]) -> (f64, f64) {
        let (ws, wr) = weights();
        Problem::new(plant.clone(), law, ws, wr, 5).unwrap().exact_norms(g).unwrap()
    }

    #[test]
    fn as_the_sample_period_vanishes_it_is_the_continuous_loop_with_half_a_sample_of_delay() {
        let plant = pitch();
        let g = [0.1928185, 0.3858446, 0.005082899, 3.312166];
        let n = 2.0 * std::f64::consts::PI * 30.0;
        let law = ControlLaw::new(crate::arch::Arch::Cascade).with_deriv_filter(Some(n)).unwrap();
        let (ws, wr) = weights();
        let mut last = f64::INFINITY;
        for rate in [250.0, 1000.0, 4000.0] {
            let (js0, jr0) = continuous_norms(&plant.with_extra_delay(0.5 / rate).unwrap(), law, &g);
            let s = Sampling {
                rate_hz: rate,
                attitude_every: 1,
                latency: (0, 0),
                compute_delay: 0.0,
                hold_in_model: false,
                sensor_filter: FilterChain::NONE,
                rate_ff: 0.0,
                law: SampledLaw::Px4 { deriv_filter: n, torque_cutoff_hz: None },
            };
            let f = s.evaluate(&plant, &g, &ws, &wr).unwrap();
            assert!(f.stable, "{rate} Hz: {f:?}");
            let err = ((f.js - js0) / js0).abs().max(((f.jr - jr0) / jr0).abs());
            eprintln!("{rate} Hz: J_S {} vs {js0}, J_R {} vs {jr0}: {err:.2e}", f.js, f.jr);
            assert!(err < 0.5 * last, "the error shrinks with h");
            last = err;
        }
        assert!(last < 1e-3, "{last}");
    }

    #[test]
    fn an_unstable_loop_has_infinite_norms_and_names_its_radius() {
        let plant = pitch();
        let (ws, wr) = weights();
        let s = Sampling {
            rate_hz: 400.0,
            attitude_every: 2,
            latency: (0, 1),
            compute_delay: 0.0,
            hold_in_model: false,
            sensor_filter: FilterChain::NONE,
            rate_ff: 0.0,
            law: SampledLaw::ArduPilot { fltt_hz: 20.0, flte_hz: 0.0, fltd_hz: 20.0 },
        };
        let f = s.evaluate(&plant, &[2.0, 0.4, 0.005, 3.3], &ws, &wr).unwrap();
        assert!(!f.stable && f.js.is_infinite() && f.jr.is_infinite() && f.spectral_radius > 1.0);
    }
    #[test]
    fn the_d_path_is_a_derivative_well_below_its_filters() {
        let s = C64::new(0.0, 2.0);
        let px4 = SampledLaw::Px4 { deriv_filter: 200.0, torque_cutoff_hz: None };
        let ap = SampledLaw::ArduPilot { fltt_hz: 20.0, flte_hz: 0.0, fltd_hz: 20.0 };
        for law in [px4, ap] {
            let d = law.d_path(s, 1.0 / 400.0);
            assert!((d - s).norm() < 0.02 * s.norm(), "{law:?}: {d}");
        }
        // The backward difference at Nyquist: |2/h|, not π/h.
        let nyq = C64::new(0.0, std::f64::consts::PI * 400.0);
        let unfiltered = SampledLaw::ArduPilot { fltt_hz: 0.0, flte_hz: 0.0, fltd_hz: 0.0 };
        assert!((unfiltered.d_path(nyq, 1.0 / 400.0).norm() - 800.0).abs() < 1e-6);
    }

    #[test]
    fn the_rate_step_of_a_proportional_loop_settles_where_the_continuous_loop_does() {
        // G = 20/(s + 5), P only: the closed loop kp·20/(s + 5 + 20·kp), final value
        // 20kp/(5 + 20kp), time constant 1/(5 + 20kp); at 4 kHz the hold's half sample is small.
        let g = TransferFunction::new(vec![20.0], vec![1.0, 5.0]).unwrap();
        let plant = AxisPlant::new(&g).unwrap();
        let s = Sampling {
            rate_hz: 4000.0,
            attitude_every: 1,
            latency: (0, 0),
            compute_delay: 0.0,
            hold_in_model: false,
            sensor_filter: FilterChain::NONE,
            rate_ff: 0.0,
            law: SampledLaw::Px4 { deriv_filter: 1000.0, torque_cutoff_hz: None },
        };
        let kp = 0.75;
        let y = s.rate_step(&plant, &[kp, 0.0, 0.0, 0.0], 8000).unwrap();
        let (fin, tc) = (20.0 * kp / (5.0 + 20.0 * kp), 1.0 / (5.0 + 20.0 * kp));
        assert_eq!(y[0], 0.0, "the rate read at the step is the one before it");
        assert!((y[7999] - fin).abs() < 1e-9, "{} vs {fin}", y[7999]);
        // At one time constant, 1 − e⁻¹ of the way, within the hold's half sample.
        let k = (tc * 4000.0).round() as usize;
        let expect = fin * (1.0 - (-(k as f64 / 4000.0 - 0.5 / 4000.0) / tc).exp());
        assert!((y[k] - expect).abs() < 2e-3 * fin, "{} vs {expect}", y[k]);
        // An unstable loop is an error, not a number.
        assert!(s.rate_step(&plant, &[-1.0, 0.0, 0.0, 0.0], 4000).is_err());
    }
}
