//! A closed-loop flight-data generator: one axis of a PX4-like discrete cascade flying a
//! logarithmic chirp on the rate setpoint (or added to the torque command), with a coloured disturbance torque, gyro noise and
//! timestamp jitter. Built on the library's own simulation (`attune::sim::plant::AxisDynamics`,
//! exact zero-order-hold steps with the delay). Seeded: the same config gives the same bits.

use attune::ident::Series;
use attune::lti::TransferFunction;
use attune::sim::plant::AxisDynamics;
use rand::{Rng, SeedableRng};

/// What to fly.
#[derive(Clone, Debug)]
pub struct Flight {
    /// The true rate dynamics `G(s)` (normalised torque → rad/s), delay-free.
    pub plant: TransferFunction,
    /// Motor/ESC delay (s).
    pub plant_delay: f64,
    /// Computation delay from the gyro sample to the torque output (s).
    pub compute_delay: f64,
    /// Rate-loop rate (Hz); the attitude loop runs every `att_every` samples.
    pub rate_hz: f64,
    pub att_every: usize,
    /// Gyro low-pass (2nd-order Butterworth, Hz) and D-term low-pass (1st order, Hz).
    pub gyro_hz: f64,
    pub dterm_hz: f64,
    /// `[kp, ki, kd, kr]`.
    pub gains: [f64; 4],
    /// Chirp: amplitude (rad/s), start and end frequency (Hz), length (s); starts at `t_chirp`.
    pub chirp: (f64, f64, f64, f64),
    pub t_chirp: f64,
    /// Rate-setpoint doublets after the chirp (amplitude rad/s, half period s), for the
    /// held-out validation segment.
    pub doublets: (f64, f64),
    /// Length of the whole record (s).
    pub duration: f64,
    /// Disturbance torque: standard deviation and corner (Hz) of the low-passed white noise.
    pub disturbance: (f64, f64),
    /// Gyro noise (rad/s, standard deviation).
    pub gyro_noise: f64,
    /// Timestamp jitter (s, ±uniform).
    pub jitter: f64,
    /// `Some(a)`: the chirp and the doublets are added to the torque command with amplitude `a`
    /// (normalised torque), as on-board system-identification modes inject them, and the rate
    /// setpoint carries only the attitude loop's feedback.
    pub torque_sweep: Option<f64>,
    /// `Some(period)`: in place of the chirp, a Schroeder-phased multisine of the same rms
    /// amplitude, every line `k/period` Hz between the chirp's start and end frequencies, for
    /// the chirp's length.
    pub multisine: Option<f64>,
    /// `Some(a)`: no chirp and no attitude loop, but a pilot's stick in rate (acro) mode: the
    /// rate setpoint jumps to a random level within ±`a` rad/s every 0.15–0.8 s, through the
    /// hand's 15 Hz first-order lag, updated at the attitude loop's rate.
    pub sticks: Option<f64>,
    /// The rate controller.
    pub law: Law,
    /// `Some((a, f))`: a vibration of `a` rad/s at `f` Hz in the gyro (a frame or propeller
    /// mode), before the gyro filter.
    pub vibration: Option<(f64, f64)>,
    pub seed: u64,
}

/// The rate controller a [`Flight`] runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    /// PX4's: D on the measured, filtered rate, through the D-term alpha filter (`dterm_hz`);
    /// the integrator updated after the output.
    Px4,
    /// ArduPilot's `AC_PID`: the target of the loop before (the rate controller runs before the
    /// attitude update) through `FLTT`, the error through `FLTE`, D on the filtered error's
    /// backward difference through `FLTD` (`dterm_hz`), the integrator updated before the
    /// output.
    ArduPilot { fltt_hz: f64, flte_hz: f64 },
}

impl Flight {
    /// The reference pitch model, flown with PX4's lbw design at 1 kHz.
    pub fn reference() -> Flight {
        Flight {
            plant: TransferFunction::new(vec![9216.69, 23244.8], vec![1.0, 20.8856, 110.458, 860.449]).unwrap(),
            plant_delay: 0.005,
            compute_delay: 0.0005,
            rate_hz: 1000.0,
            att_every: 4,
            gyro_hz: 80.0,
            dterm_hz: 30.0,
            gains: [0.1928185, 0.3858446, 0.005082899, 3.312166],
            chirp: (3.0, 0.2, 22.0, 70.0),
            t_chirp: 5.0,
            doublets: (3.0, 0.15),
            duration: 100.0,
            disturbance: (0.02, 2.0),
            gyro_noise: 0.01,
            jitter: 20e-6,
            torque_sweep: None,
            multisine: None,
            sticks: None,
            law: Law::Px4,
            vibration: None,
            seed: 1,
        }
    }

    /// The response from the logged input to the logged output: the plant, its delays, half a
    /// sample of hold and the gyro filter (continuous equivalents), as a model with a delay.
    pub fn logged_response(&self) -> TransferFunction {
        let wc = 2.0 * std::f64::consts::PI * self.gyro_hz;
        let filt = [wc * wc];
        let fden = [1.0, std::f64::consts::SQRT_2 * wc, wc * wc];
        let num = attune::lti::poly::mul(self.plant.num(), &filt);
        let den = attune::lti::poly::mul(self.plant.den(), &fden);
        let t = 1.0 / self.rate_hz;
        TransferFunction::new(num, den).unwrap().with_delay(self.plant_delay + self.compute_delay + 0.5 * t).unwrap()
    }

    /// Flies it: `(u, y, r)` as logged (u and y stamped at the gyro sample, r at its
    /// publication).
    pub fn fly(&self) -> (Series, Series, Series) {
        let (u, y, r, _) = self.fly_with_injection();
        (u, y, r)
    }

    /// Flies it: `(u, y, r, d)` with `d` the injection as an identification mode logs it, at u's
    /// stamps: the torque injection with [`Flight::torque_sweep`], otherwise the sweep added to
    /// the rate setpoint (rad/s).
    pub fn fly_with_injection(&self) -> (Series, Series, Series, Series) {
        self.run(false)
    }

    /// The rate loop's true response to a unit step of the rate setpoint (attitude loop open,
    /// no noise, no disturbance): the filtered rate the controller reads, `steps` samples from
    /// the step.
    pub fn true_rate_step(&self, steps: usize) -> Vec<f64> {
        let f = Flight { duration: steps as f64 / self.rate_hz, ..self.clone() };
        f.run(true).1.v
    }

    fn run(&self, unit_step: bool) -> (Series, Series, Series, Series) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed);
        let h = 1.0 / self.rate_hz;
        let mut plant = AxisDynamics::new(&self.plant, self.plant_delay + self.compute_delay, h).unwrap();
        // Discrete filters: Butterworth by the bilinear transform with pre-warping (PX4's
        // LowPassFilter2p), first-order alpha filter for D (PX4's AlphaFilter).
        let om = (std::f64::consts::PI * self.gyro_hz * h).tan();
        let c = 1.0 + 2.0f64.sqrt() * om + om * om;
        let (b0, a1, a2) = (om * om / c, 2.0 * (om * om - 1.0) / c, (1.0 - 2.0f64.sqrt() * om + om * om) / c);
        let (mut w1, mut w2) = (0.0, 0.0);
        let alpha = h / (h + 1.0 / (2.0 * std::f64::consts::PI * self.dterm_hz));
        let ad = (-2.0 * std::f64::consts::PI * self.disturbance.1 * h).exp();
        let [kp, ki, kd, kr] = self.gains;
        let (mut theta, mut integ, mut dfilt, mut prev_wf, mut dist, mut r_att) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut sweep_now = 0.0;
        let (mut stick, mut stick_level, mut stick_next) = (0.0, 0.0, 0.0);
        let stick_alpha = 1.0 - (-2.0 * std::f64::consts::PI * 15.0 * h * self.att_every as f64).exp();
        // ArduPilot's filter states: target, error, derivative.
        let (mut ap_target, mut ap_error, mut ap_deriv, mut ap_published) = (0.0, 0.0, 0.0, 0.0);
        let ap_alpha = |hz: f64| if hz > 0.0 { h / (h + 1.0 / (2.0 * std::f64::consts::PI * hz)) } else { 1.0 };
        let (noise, jitter) = if unit_step { (0.0, 0.0) } else { (self.gyro_noise, self.jitter) };
        let n = (self.duration * self.rate_hz) as usize;
        let (mut u_log, mut y_log, mut r_log) = (Series::default(), Series::default(), Series::default());
        let mut d_log = Series::default();
        let (amp, f0, f1, len) = self.chirp;
        for k in 0..n {
            let t = k as f64 * h;
            let w_true = plant.rate();
            // Gyro sample, filtered (Direct Form II).
            let g = w_true
                + noise * gauss(&mut rng)
                + self.vibration.map_or(0.0, |(a, f)| a * (2.0 * std::f64::consts::PI * f * t).sin());
            let w0 = g - a1 * w1 - a2 * w2;
            let wf = b0 * (w0 + 2.0 * w1 + w2);
            (w2, w1) = (w1, w0);
            // Attitude loop, every att_every samples: rate setpoint = K·(0 − θ) + chirp.
            if k % self.att_every == 0 {
                r_att = -kr * theta;
                let tc = t - self.t_chirp;
                let sweep = if let (true, Some(period)) = ((0.0..len).contains(&tc), self.multisine) {
                    multisine(amp, f0, f1, period, tc)
                } else if (0.0..len).contains(&tc) {
                    let b = (f1 / f0).ln() / len;
                    amp * (2.0 * std::f64::consts::PI * f0 * ((b * tc).exp() - 1.0) / b).sin()
                } else if tc > len + 2.0 {
                    // Doublets every 2 s: +A for T, −A for T.
                    let (a, half) = self.doublets;
                    let ph = (tc - len - 2.0) % 2.0;
                    if ph < half {
                        a
                    } else if ph < 2.0 * half {
                        -a
                    } else {
                        0.0
                    }
                } else {
                    0.0
                };
                sweep_now = sweep;
                if self.torque_sweep.is_none() {
                    r_att += sweep;
                }
                if let Some(a) = self.sticks {
                    if t >= stick_next {
                        stick_level = a * rng.random_range(-1.0..1.0);
                        stick_next = t + rng.random_range(0.15..0.8);
                    }
                    stick += stick_alpha * (stick_level - stick);
                    (r_att, sweep_now) = (stick, 0.0);
                }
                if unit_step {
                    (r_att, sweep_now) = (1.0, 0.0);
                }
                r_log.t.push(t + 30e-6 + jitter * rng.random_range(-1.0..1.0));
                r_log.v.push(r_att);
            }
            let injected = self.torque_sweep.map_or(0.0, |a| a * sweep_now / self.chirp.0.max(1e-300));
            let u = match self.law {
                Law::Px4 => {
                    // Rate PID, D on the measured, filtered rate.
                    let e = r_att - wf;
                    dfilt += alpha * ((wf - prev_wf) / h - dfilt);
                    prev_wf = wf;
                    let u = kp * e + integ - kd * dfilt + injected;
                    integ += ki * e * h;
                    u
                }
                Law::ArduPilot { fltt_hz, flte_hz } => {
                    // The rate controller runs before the attitude update: it uses the target
                    // of the loop before.
                    let used = ap_published;
                    ap_published = r_att;
                    ap_target += ap_alpha(fltt_hz) * (used - ap_target);
                    let e = ap_error + ap_alpha(flte_hz) * ((ap_target - wf) - ap_error);
                    ap_deriv += ap_alpha(self.dterm_hz) * ((e - ap_error) / h - ap_deriv);
                    ap_error = e;
                    integ += e * ki * h;
                    kp * e + integ + kd * ap_deriv + injected
                }
            };
            let stamp = t + jitter * rng.random_range(-1.0..1.0);
            u_log.t.push(stamp);
            u_log.v.push(u);
            d_log.t.push(stamp);
            d_log.v.push(if self.torque_sweep.is_some() { injected } else { sweep_now });
            y_log.t.push(stamp);
            y_log.v.push(wf);
            // Coloured disturbance torque at the plant input.
            dist =
                if unit_step { 0.0 } else { ad * dist + (1.0 - ad * ad).sqrt() * self.disturbance.0 * gauss(&mut rng) };
            plant.step(u + dist);
            theta += w_true * h;
        }
        (u_log, y_log, r_log, d_log)
    }
}

/// A Schroeder-phased multisine at `t`: lines `k/period` Hz over `f0`-`f1` Hz, rms `amp`
/// (phases `−πk(k−1)/N`, which keep the crest factor low).
fn multisine(amp: f64, f0: f64, f1: f64, period: f64, t: f64) -> f64 {
    let (k0, k1) = ((f0 * period).ceil().max(1.0) as usize, (f1 * period).floor() as usize);
    let n = (k1 + 1).saturating_sub(k0).max(1);
    let a = amp * (2.0 / n as f64).sqrt();
    (k0..=k1)
        .enumerate()
        .map(|(i, k)| {
            let ph = -std::f64::consts::PI * (i * (i + 1)) as f64 / n as f64;
            a * (2.0 * std::f64::consts::PI * k as f64 * t / period + ph).cos()
        })
        .sum()
}

fn gauss(rng: &mut impl Rng) -> f64 {
    // Box–Muller.
    let (a, b): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random_range(0.0..1.0));
    (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
}

/// `|x|` in dB.
pub fn db(x: attune::linalg::C64) -> f64 {
    20.0 * x.norm().log10()
}

/// The phase difference of `a` from `b` (degrees, absolute).
pub fn phase_err(a: attune::linalg::C64, b: attune::linalg::C64) -> f64 {
    ((a / b).arg()).to_degrees().abs()
}

/// The delay of the logged response: the plant's and the computation's, half a sample of hold,
/// and the gyro filter's low-frequency group delay √2/ω_c (2.8 ms at 80 Hz), which a model
/// without the filter's poles carries as delay.
pub fn equivalent_delay(f: &Flight) -> f64 {
    f.plant_delay
        + f.compute_delay
        + 0.5 / f.rate_hz
        + std::f64::consts::SQRT_2 / (2.0 * std::f64::consts::PI * f.gyro_hz)
}

/// Panics unless `model` is within 1 dB and 5° of `truth` over `lo`-`hi` rad/s (100 points).
pub fn assert_within_bounds(model: &TransferFunction, truth: &TransferFunction, lo: f64, hi: f64) {
    for w in attune::lti::log_grid(lo, hi, 100) {
        let (a, b) = (model.freqresp(w), truth.freqresp(w));
        assert!(
            (db(a) - db(b)).abs() < 1.0 && phase_err(a, b) < 5.0,
            "ω {w}: {} dB, {}°",
            db(a) - db(b),
            phase_err(a, b)
        );
    }
}
