//! System identification of one axis's rate dynamics from closed-loop flight data (the
//! paper's §VII.B): a non-parametric frequency response with coherence, the band it is valid
//! in, and a continuous transfer function with delay fitted on that band, checked in the time
//! domain on a segment the fit did not see.
//!
//! The steps, and the checks that stop them with a reason ([`Unsupported`]):
//! 1. the record on one uniform grid ([`signals`]); a rate too low for the band a rate-loop
//!    model needs, or too short a record, stops here;
//! 2. the composite frequency response ([`spectra`]), with the reference `r` when it was
//!    logged (closed-loop, unbiased) or without it (direct, biased by feedback);
//! 3. the band: the longest run of points with coherence ≥ 0.6 below the Nyquist frequency/3
//!    (or the user's); too narrow a band means too little excitation;
//! 4. the fit ([`fit`]), every candidate order, the lowest information criterion chosen;
//! 5. the variance accounted for (VAF) by the model driven by the measured input, on the last
//!    [`HOLDOUT`] of the record, which the spectra did not use, within the band.

pub mod fit;
pub mod signals;
pub mod spectra;

pub use fit::{DelaySpec, Fitted, Order};
pub use signals::{uniform, ResampleReport, Series, Signals};
pub use spectra::{frequency_response, FrdPoint, Method, SpectraOptions};

use crate::error::{Error, Result};
use crate::lti::TransferFunction;

/// The share of the record held out of the fit for the time-domain check.
pub const HOLDOUT: f64 = 0.2;
/// The response must be usable up to this frequency (rad/s): about twice a multirotor rate
/// loop's crossover (the paper's valid band is 10–100 rad/s).
pub const REQUIRED_TOP: f64 = 100.0;
/// The shortest record (s) the spectra are computed from (after the hold-out).
pub const MIN_RECORD: f64 = 10.0;
/// The coherent band must span at least this ratio (high/low).
pub const MIN_BAND_RATIO: f64 = 4.0;
/// A fit with a larger CIFER cost is no model (Tischler & Remple: J ≤ 100 is acceptable).
pub const MAX_COST: f64 = 100.0;
/// Below this frequency (rad/s) the closed-loop estimate is biased too: `r` carries the
/// attitude loop's feedback.
pub const LOW_BIAS_BELOW: f64 = 10.0;

/// Options of [`identify`].
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifyOptions {
    /// The band (rad/s); `None` chooses it from the coherence.
    pub band: Option<(f64, f64)>,
    /// The order; `None` searches [`Order::candidates`].
    pub order: Option<Order>,
    /// The delay.
    pub delay: DelaySpec,
    /// The coherence that marks the valid band.
    pub min_coherence: f64,
    /// The spectra's windows and grid.
    pub spectra: SpectraOptions,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        IdentifyOptions {
            band: None,
            order: None,
            delay: DelaySpec::Auto,
            min_coherence: 0.6,
            spectra: SpectraOptions::default(),
        }
    }
}

/// Why the data cannot support a model.
#[derive(Clone, Debug, PartialEq)]
pub enum Unsupported {
    /// The sample rate leaves too little of the band.
    SampleRate { rate_hz: f64, top_rad_s: f64 },
    /// Too short a record.
    TooShort { seconds: f64 },
    /// Too little excitation or coherence in the band.
    Excitation { detail: String },
    /// No model of the allowed orders fits the measured response.
    PoorFit { detail: String },
}

impl Unsupported {
    /// The message: what is wrong, and what to fly or log instead.
    pub fn message(&self) -> String {
        match self {
            Unsupported::SampleRate { rate_hz, top_rad_s } => format!(
                "logged at {} Hz, the response is usable only up to π·fs/3 = {} rad/s, below the {} rad/s a rate-loop model \
                 needs; log the rate loop at 100 Hz or more (PX4: SDLOG_PROFILE with the system-identification bit 3 or the \
                 high-rate bit 4)",
                crate::fmt_short(*rate_hz, 4),
                crate::fmt_short(*top_rad_s, 4),
                REQUIRED_TOP
            ),
            Unsupported::TooShort { seconds } => format!(
                "{} s of usable record (after the {}% held out for validation); at least {} s are needed: fly a longer \
                 sweep, or widen --from/--to",
                crate::fmt_short(*seconds, 3),
                (HOLDOUT * 100.0).round(),
                MIN_RECORD
            ),
            Unsupported::PoorFit { detail } => format!(
                "{detail}; try another --order or --delay auto, narrow the band to where the coherence is high, or fly a \
                 cleaner sweep"
            ),
            Unsupported::Excitation { detail } => format!(
                "too little excitation: {detail}; fly a frequency sweep (chirp) on the rate setpoint of this axis in rate \
                 (acro) mode, about 0.5 to 20 Hz over 60-90 s, and log it at full rate"
            ),
        }
    }
}

/// The outcome of [`identify`].
#[derive(Clone, Debug, PartialEq)]
pub struct Identification {
    /// The estimator.
    pub method: Method,
    /// The measured response over the whole grid.
    pub frd: Vec<FrdPoint>,
    /// The band (rad/s), when one was found.
    pub band: Option<(f64, f64)>,
    /// The smallest coherence inside the band.
    pub coherence_min: Option<f64>,
    /// Every order tried, best first.
    pub candidates: Vec<Fitted>,
    /// The chosen model, when the data support one.
    pub model: Option<Fitted>,
    /// VAF (%) on the held-out segment.
    pub vaf_percent: Option<f64>,
    /// The held-out segment (s).
    pub holdout_s: (f64, f64),
    /// Measured and simulated rate on the held-out segment: `(t, y, ŷ)`.
    pub validation: Vec<Sample3>,
    /// Why there is no model.
    pub unsupported: Option<Unsupported>,
    /// Valid but worth saying.
    pub warnings: Vec<String>,
}

/// Identifies the rate model from `sig`.
pub fn identify(sig: &Signals, opts: &IdentifyOptions) -> Result<Identification> {
    if !(opts.min_coherence > 0.0 && opts.min_coherence < 1.0) {
        return Err(Error::InvalidArgument(format!("minimum coherence {} must be in (0, 1)", opts.min_coherence)));
    }
    let n = sig.len();
    let split = ((1.0 - HOLDOUT) * n as f64).round() as usize;
    let (fit_part, hold) = (sig.slice(0, split), sig.slice(split, n));
    let holdout_s = (hold.t0, hold.t0 + hold.duration());
    let mut out = Identification {
        method: if sig.r.is_some() { Method::ClosedLoop } else { Method::Direct },
        frd: Vec::new(),
        band: None,
        coherence_min: None,
        candidates: Vec::new(),
        model: None,
        vaf_percent: None,
        holdout_s,
        validation: Vec::new(),
        unsupported: None,
        warnings: Vec::new(),
    };
    let top = std::f64::consts::PI / sig.dt / 3.0;
    if top < REQUIRED_TOP {
        out.unsupported = Some(Unsupported::SampleRate { rate_hz: 1.0 / sig.dt, top_rad_s: top });
        return Ok(out);
    }
    if fit_part.duration() < MIN_RECORD {
        out.unsupported = Some(Unsupported::TooShort { seconds: fit_part.duration() });
        return Ok(out);
    }
    // Input saturation.
    let sat = sig.u.iter().filter(|u| u.abs() >= 0.99).count() as f64 / n as f64;
    if sat > 0.01 {
        out.warnings.push(format!(
            "the input is at its limit (|u| >= 0.99) {:.1}% of the time: saturation is not in a linear model",
            100.0 * sat
        ));
    }
    let (frd, method) = match frequency_response(&fit_part, &opts.spectra) {
        Ok(x) => x,
        Err(e) => {
            out.unsupported = Some(Unsupported::Excitation { detail: format!("no frequency response: {}", plain(&e)) });
            return Ok(out);
        }
    };
    out.method = method;
    out.frd = frd;
    if method == Method::Direct {
        out.warnings.push(
            "no reference (rate setpoint) logged: the direct estimate Φ_uy/Φ_uu is biased by feedback wherever the loop's \
             own disturbances dominate, and cannot tell excitation from feedback; the model is not verified"
                .into(),
        );
    }
    let floor = if method == Method::ClosedLoop { LOW_BIAS_BELOW } else { 0.0 };
    let band = match opts.band {
        Some(b) => b,
        None => match coherent_band(&out.frd, opts.min_coherence, top) {
            Some(b) if b.0 < floor && b.1 / floor >= MIN_BAND_RATIO => {
                out.warnings.push(format!(
                    "the coherent band starts at {} rad/s; the fit starts at {floor} rad/s, below which the closed-loop \
                     estimate is biased (the rate setpoint carries the attitude loop's feedback); --band overrides",
                    crate::fmt_short(b.0, 3)
                ));
                (floor, b.1)
            }
            Some(b) if b.1 / floor.max(1e-300) < MIN_BAND_RATIO && floor > 0.0 => {
                out.unsupported = Some(Unsupported::Excitation {
                    detail: format!(
                        "the response is coherent only over {}-{} rad/s, below or just above {floor} rad/s, where the \
                         closed-loop estimate is biased by the attitude loop's feedback in the rate setpoint",
                        crate::fmt_short(b.0, 3),
                        crate::fmt_short(b.1, 3)
                    ),
                });
                return Ok(out);
            }
            Some(b) => b,
            None => {
                out.unsupported =
                    Some(Unsupported::Excitation { detail: band_failure(&out.frd, opts.min_coherence, top) });
                return Ok(out);
            }
        },
    };
    if !(band.0 > 0.0 && band.1 > band.0) {
        return Err(Error::InvalidArgument(format!("band {}:{} rad/s must have 0 < LO < HI", band.0, band.1)));
    }
    // A band beyond the measured range is the measured range.
    let (w0, w1) = (out.frd[0].omega, out.frd[out.frd.len() - 1].omega);
    let band = if band.0 < w0 || band.1 > w1 {
        let b = (band.0.max(w0), band.1.min(w1));
        if !(b.1 > b.0) {
            return Err(Error::InvalidArgument(format!(
                "band {}:{} rad/s lies outside the measured {}-{} rad/s",
                band.0,
                band.1,
                crate::fmt_short(w0, 3),
                crate::fmt_short(w1, 4)
            )));
        }
        out.warnings.push(format!(
            "the band is clipped to the measured range: {}-{} rad/s",
            crate::fmt_short(b.0, 4),
            crate::fmt_short(b.1, 4)
        ));
        b
    } else {
        band
    };
    if band.0 < LOW_BIAS_BELOW && method == Method::ClosedLoop && opts.band.is_some() {
        let fix = if band.1 > LOW_BIAS_BELOW {
            format!("; give --band {LOW_BIAS_BELOW}:{} to exclude it", crate::fmt_short(band.1, 4))
        } else {
            String::new()
        };
        out.warnings.push(format!(
            "the band starts at {} rad/s: below about {LOW_BIAS_BELOW} rad/s the closed-loop estimate is biased too (the \
             rate setpoint carries the attitude loop's feedback){fix}",
            crate::fmt_short(band.0, 3)
        ));
    }
    out.band = Some(band);
    out.coherence_min = out
        .frd
        .iter()
        .filter(|p| p.omega >= band.0 && p.omega <= band.1)
        .map(|p| p.coherence)
        .fold(None, |a: Option<f64>, c| Some(a.map_or(c, |a| a.min(c))));
    let orders = match opts.order {
        Some(o) => vec![o],
        None => Order::candidates(),
    };
    let mut fits = match fit::fit(&out.frd, band, &orders, opts.delay) {
        Ok(f) => f,
        Err(e) => {
            out.unsupported = Some(Unsupported::PoorFit { detail: plain(&e) });
            return Ok(out);
        }
    };
    fits.sort_by(|a, b| a.criterion.total_cmp(&b.criterion));
    let best = fits[0].clone();
    out.candidates = fits;
    if best.cost > MAX_COST {
        out.unsupported = Some(Unsupported::PoorFit {
            detail: format!(
                "the best fit ({}/{}) has the cost J = {}, above the {MAX_COST} a model needs (CIFER's acceptance)",
                best.order.poles,
                best.order.zeros,
                crate::fmt_short(best.cost, 4)
            ),
        });
        return Ok(out);
    }
    let dc = best.model.num().last().copied().unwrap_or(0.0) / best.model.den().last().copied().unwrap_or(1.0);
    if dc < 0.0 {
        if method == Method::Direct {
            out.unsupported = Some(Unsupported::PoorFit {
                detail:
                    "the direct estimate has a negative torque-to-rate gain: it is the controller's inverse −1/C (the \
                         feedback), not the plant; log the rate setpoint"
                        .into(),
            });
            return Ok(out);
        }
        out.warnings.push(
            "the model's torque-to-rate gain is negative: check the axis, the signs of the logged torque and rate, and the \
             excitation"
                .into(),
        );
    }
    let tau = best.model.delay();
    if tau <= 1e-5 {
        out.warnings.push(
            "the identified delay is 0: implausible for a multirotor (motors, ESCs and the loop add several ms); check \
             the time stamps of the input and the output"
                .into(),
        );
    } else if tau > 0.1 {
        out.warnings.push(format!(
            "the identified delay is {} ms, implausibly long (over 100 ms): check that the input and output are the same \
             axis and the time stamps",
            crate::fmt_short(tau * 1e3, 4)
        ));
    }
    // Validation on the held-out segment, in the band.
    let (vaf, series) = vaf(&best.model, &hold, band)?;
    out.vaf_percent = Some(vaf);
    out.validation = series;
    if vaf < 50.0 {
        out.warnings.push(format!(
            "the model accounts for only {}% of the held-out rate's variance: it may hold in the band only",
            crate::fmt_short(vaf, 3)
        ));
    }
    out.model = Some(best);
    Ok(out)
}

fn plain(e: &Error) -> String {
    match e {
        Error::InvalidArgument(m) => m.clone(),
        other => other.to_string(),
    }
}

/// Which criterion of the band choice failed, for the message.
fn band_failure(pts: &[FrdPoint], min: f64, top: f64) -> String {
    let below: Vec<&FrdPoint> = pts.iter().filter(|p| p.omega <= top).collect();
    let peak = below.iter().map(|p| p.excitation).fold(0.0, f64::max);
    let span = |f: &dyn Fn(&FrdPoint) -> bool| -> String {
        let sel: Vec<f64> = below.iter().filter(|p| f(p)).map(|p| p.omega).collect();
        match (sel.first(), sel.last()) {
            (Some(a), Some(b)) => format!("{}-{} rad/s", crate::fmt_short(*a, 3), crate::fmt_short(*b, 4)),
            _ => "nowhere".into(),
        }
    };
    format!(
        "no run of frequencies a factor {MIN_BAND_RATIO} wide meets all three tests: coherence >= {min} ({}), the \
         sweep's power at least {}% of its peak ({}), the reference more than the attitude loop's feedback, \
         Φ_rr/Φ_yy >= {MIN_REFERENCE_RATIO} ({})",
        span(&|p| p.coherence >= min),
        EXCITED_SHARE * 100.0,
        span(&|p| p.excitation >= EXCITED_SHARE * peak),
        span(&|p| p.reference_ratio >= MIN_REFERENCE_RATIO)
    )
}

/// A point is excited only when the reference's power is at least this share of the output's
/// ([`FrdPoint::reference_ratio`]): below it `r` is the attitude loop's feedback, not a sweep.
pub const MIN_REFERENCE_RATIO: f64 = 0.1;

/// A point is excited when its excitation (`ω Φ_ii`) is at least this share of the largest
/// below the top of the band.
pub const EXCITED_SHARE: f64 = 0.02;

/// The longest run of points that are excited and have coherence ≥ `min`, below `top`, if it
/// spans at least [`MIN_BAND_RATIO`]. Coherence alone is not enough: where the sweep never went,
/// the reference carries only the attitude loop's feedback and `Φ_ry/Φ_ru` tends to `−1/C`
/// with a high coherence.
pub fn coherent_band(pts: &[FrdPoint], min: f64, top: f64) -> Option<(f64, f64)> {
    let peak = pts.iter().filter(|p| p.omega <= top).map(|p| p.excitation).fold(0.0, f64::max);
    let mut best: Option<(f64, f64)> = None;
    let mut run: Option<(f64, f64)> = None;
    for p in pts.iter().filter(|p| p.omega <= top) {
        if p.coherence >= min && p.excitation >= EXCITED_SHARE * peak && p.reference_ratio >= MIN_REFERENCE_RATIO {
            run = Some(run.map_or((p.omega, p.omega), |r| (r.0, p.omega)));
            if let Some(r) = run {
                if best.is_none_or(|b| r.1 / r.0 > b.1 / b.0) {
                    best = Some(r);
                }
            }
        } else {
            run = None;
        }
    }
    best.filter(|b| b.1 / b.0 >= MIN_BAND_RATIO)
}

/// `(t, y, ŷ)`: time, measured and simulated output.
pub type Sample3 = (f64, f64, f64);

/// VAF (%) of `model` driven by the record's input against its output, both restricted to
/// `band` (the model holds there only; outside it the loop's disturbance response, which a
/// model driven by `u` cannot reproduce, dominates), after the first second (the model's
/// transient from rest); and the band-limited series `(t, y, ŷ)`.
pub fn vaf(model: &TransferFunction, rec: &Signals, band: (f64, f64)) -> Result<(f64, Vec<Sample3>)> {
    let g = TransferFunction::new(model.num().to_vec(), model.den().to_vec())?;
    let mut plant = crate::sim::plant::AxisDynamics::new(&g, model.delay(), rec.dt)?;
    let mut sim = Vec::with_capacity(rec.len());
    for &u in &rec.u {
        sim.push(plant.rate());
        plant.step(u);
    }
    let skip = ((1.0 / rec.dt) as usize).min(rec.len() / 4);
    let y = band_limited(&rec.y[skip..], rec.dt, band);
    let s = band_limited(&sim[skip..], rec.dt, band);
    let var = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
    let err: Vec<f64> = y.iter().zip(&s).map(|(a, b)| a - b).collect();
    let vaf = if var(&y) > 0.0 { (1.0 - var(&err) / var(&y)).max(0.0) * 100.0 } else { 0.0 };
    let t0 = rec.t0 + skip as f64 * rec.dt;
    let series = y.iter().zip(&s).enumerate().map(|(k, (&a, &b))| (t0 + k as f64 * rec.dt, a, b)).collect();
    Ok((vaf, series))
}

/// `x` with its Fourier components outside `band` (rad/s) removed (zero phase), after its
/// linear trend is removed and its ends are tapered (a Tukey window, 10 % each side), so that
/// the wrap-around of the finite record does not leak low frequencies into the band.
fn band_limited(x: &[f64], dt: f64, band: (f64, f64)) -> Vec<f64> {
    let n = x.len();
    if n < 4 {
        return x.to_vec();
    }
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let (fwd, inv) = (planner.plan_fft_forward(n), planner.plan_fft_inverse(n));
    let nf = n as f64;
    let tm = (nf - 1.0) / 2.0;
    let xm = x.iter().sum::<f64>() / nf;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (k, &v) in x.iter().enumerate() {
        sxy += (k as f64 - tm) * (v - xm);
        sxx += (k as f64 - tm).powi(2);
    }
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let edge = (0.1 * nf).max(1.0);
    let mut buf: Vec<f64> = x
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            let kk = k as f64;
            let w = if kk < edge {
                0.5 - 0.5 * (std::f64::consts::PI * kk / edge).cos()
            } else if kk > nf - 1.0 - edge {
                0.5 - 0.5 * (std::f64::consts::PI * (nf - 1.0 - kk) / edge).cos()
            } else {
                1.0
            };
            (v - xm - b * (kk - tm)) * w
        })
        .collect();
    let mut spec = fwd.make_output_vec();
    fwd.process(&mut buf, &mut spec).expect("lengths from the plan");
    let dw = 2.0 * std::f64::consts::PI / (n as f64 * dt);
    for (k, c) in spec.iter_mut().enumerate() {
        let w = k as f64 * dw;
        if w < band.0 || w > band.1 {
            *c = crate::linalg::C64::new(0.0, 0.0);
        }
    }
    let mut out = inv.make_output_vec();
    inv.process(&mut spec, &mut out).expect("lengths from the plan");
    out.iter().map(|v| v / n as f64).collect()
}
