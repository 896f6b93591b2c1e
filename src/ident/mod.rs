//! System identification of one axis's rate dynamics from closed-loop flight data (the
//! paper's §VII.B): a non-parametric frequency response with coherence, the band it is valid
//! in, and a continuous transfer function with delay fitted on that band, checked in the time
//! domain on excited data the fit did not see.
//!
//! The steps, and the checks that stop them with a reason ([`Unsupported`]):
//! 1. the record on one uniform grid ([`signals`]); a rate too low for the band a rate-loop
//!    model needs, too short a record, or signals that cannot be a torque and a rate (the same
//!    signal twice, absurd scales) stop here;
//! 2. where the sweep entered ([`entry`]): on the rate setpoint, whose log is then the
//!    instrument (`Φ_ry/Φ_ru`), or on the torque command, where the direct `Φ_uy/Φ_uu` is the
//!    consistent estimate; a logged injection signal is the instrument when given;
//! 3. the composite frequency response ([`spectra`]), each point gated in time to the windows
//!    the excitation dominates;
//! 4. the band: the longest run of points with coherence ≥ 0.6 that the sweep excites, below
//!    the Nyquist frequency/3 (or the user's); too narrow a band means too little excitation;
//! 5. the hold-out: the last [`HOLDOUT`] of the record when it is excited and the rest still
//!    covers the band (a second sweep, doublets, a multisine's last periods); otherwise the
//!    whole record is fitted and the verdict is at most "unverified";
//! 6. the fit ([`fit`]), every candidate order, the lowest information criterion chosen; a
//!    model with a pole above the Nyquist frequency, no delay or a negative gain is refused;
//!    the fits about as good as the best must agree on the delay to 1 ms, or it is said; so
//!    must the phase slope at the top of the band ([`delay`]), which no pole or zero bends;
//! 7. the verdict ([`Verdict`]): "identified" needs a variance accounted for (VAF) of at least
//!    [`VAF_IDENTIFIED`] on the held-out, excited segment, in the band.

pub mod delay;
pub mod entry;
pub mod fit;
pub mod signals;
pub mod spectra;

pub use entry::{Entry, EntryEvidence};
pub use fit::{DelaySpec, Fitted, Order};
pub use signals::{uniform, ResampleReport, Series, Signals};
pub use spectra::{frequency_response, FrdPoint, Method, SpectraOptions};

use crate::error::{Error, Result};
use crate::lti::TransferFunction;
use signals::band_limited;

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
/// Below this frequency (rad/s) the setpoint-instrument estimate is biased too: `r` carries
/// the attitude loop's feedback.
pub const LOW_BIAS_BELOW: f64 = 10.0;
/// The held-out VAF (%) that "identified" needs: below it the model explains less of the
/// excited rate than its noise and disturbances do, and it is at most "unverified".
pub const VAF_IDENTIFIED: f64 = 60.0;
/// A held-out segment is excited when the instrument's power in the band there is at least
/// this share of its power over the fitted part.
pub const HOLDOUT_EXCITED: f64 = 0.25;
/// The fits whose cost is within this factor of the best must agree on the delay.
pub const DELAY_PEERS: f64 = 1.5;
/// The delay agreement (s) those fits must reach.
pub const DELAY_AGREEMENT: f64 = 1e-3;

/// Which estimator to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Excitation {
    /// Decide from the data ([`entry`]).
    Auto,
    /// The sweep is on the rate setpoint: the setpoint is the instrument.
    Setpoint,
    /// The sweep is added to the command: the direct estimate.
    Command,
    /// `Signals::r` holds the logged injection signal: it is the instrument.
    Injection,
}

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
    /// The spectra's windows, grid and gate.
    pub spectra: SpectraOptions,
    /// Where the excitation entered.
    pub excitation: Excitation,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        IdentifyOptions {
            band: None,
            order: None,
            delay: DelaySpec::Auto,
            min_coherence: 0.6,
            spectra: SpectraOptions::default(),
            excitation: Excitation::Auto,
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
    /// The best model cannot be a multirotor's torque-to-rate dynamics.
    Implausible { detail: String },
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
                "{} s of usable record; at least {} s are needed: fly a longer sweep, or widen the segment",
                crate::fmt_short(*seconds, 3),
                MIN_RECORD
            ),
            Unsupported::PoorFit { detail } => format!(
                "{detail}; try another order or a fixed delay, narrow the band to where the coherence is high, or fly a \
                 cleaner sweep"
            ),
            Unsupported::Excitation { detail } => format!(
                "too little excitation: {detail}; fly a frequency sweep (chirp), about 0.5 to 20 Hz over 60-90 s, on the rate \
                 setpoint of this axis in rate (acro) mode or added to its torque command (a system-identification mode), \
                 and log it at full rate"
            ),
            Unsupported::Implausible { detail } => format!(
                "{detail}: not a multirotor's torque-to-rate response; check that u is the torque command and y the body rate \
                 of the same axis (not swapped, not the same signal) and their time stamps"
            ),
        }
    }
}

/// What the identification earned.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// A model, validated on held-out excited data with VAF ≥ [`VAF_IDENTIFIED`].
    Identified,
    /// A model, not verified; the reason.
    Unverified(String),
    /// No model ([`Identification::unsupported`] says why).
    NotIdentifiable,
}

impl Verdict {
    /// `identified`, `unverified: …` or `not identifiable`.
    pub fn text(&self) -> String {
        match self {
            Verdict::Identified => "identified".into(),
            Verdict::Unverified(why) => format!("unverified: {why}"),
            Verdict::NotIdentifiable => "not identifiable".into(),
        }
    }
}

/// The outcome of [`identify`].
#[derive(Clone, Debug, PartialEq)]
pub struct Identification {
    /// The estimator.
    pub method: Method,
    /// Where the sweep entered, with the evidence, when a setpoint was logged.
    pub entry: Option<EntryEvidence>,
    /// Why this estimator, in a sentence.
    pub method_reason: String,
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
    /// The delays (s) of the fits about as good as the best ([`DELAY_PEERS`]): min and max.
    pub delay_range: Option<(f64, f64)>,
    /// The delay from the measured phase's slope at the top of the band ([`delay`]), the
    /// chosen model's poles and zeros playing no part.
    pub delay_check: Option<delay::DelayEstimate>,
    /// VAF (%) on the held-out segment (or in-sample, when nothing could be held out).
    pub vaf_percent: Option<f64>,
    /// The held-out segment (s); `None` when nothing excited could be held out.
    pub holdout_s: Option<(f64, f64)>,
    /// Measured and simulated rate on the validation segment: `(t, y, ŷ)`.
    pub validation: Vec<Sample3>,
    /// Why there is no model.
    pub unsupported: Option<Unsupported>,
    /// What the identification earned.
    pub verdict: Verdict,
    /// Valid but worth saying.
    pub warnings: Vec<String>,
}

/// Checks that `sig` can be a torque command and a body rate at all: bad input otherwise.
fn check_signals(sig: &Signals) -> Result<()> {
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
    let (ru, ry) = (rms(&sig.u), rms(&sig.y));
    if !(ru.is_finite() && ry.is_finite()) {
        return Err(Error::InvalidArgument(
            "the signals overflow (values near 1e154 or larger): u must be the normalised torque (within ±1) and y the \
             rate in rad/s"
                .into(),
        ));
    }
    for (name, v, lo, hi, what) in
        [("u", ru, 1e-7, 10.0, "the normalised torque (within ±1)"), ("y", ry, 1e-7, 1e3, "the body rate in rad/s")]
    {
        if !(v >= lo && v <= hi) {
            return Err(Error::InvalidArgument(format!(
                "{name} has an rms of {}: {name} must be {what}; check the column and its units",
                crate::fmt_short(v, 3)
            )));
        }
    }
    // The same signal twice (or one a multiple of the other): no dynamics between them.
    let (mu, my) = (sig.u.iter().sum::<f64>() / sig.len() as f64, sig.y.iter().sum::<f64>() / sig.len() as f64);
    let (mut suy, mut suu, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in sig.u.iter().zip(&sig.y) {
        suy += (a - mu) * (b - my);
        suu += (a - mu) * (a - mu);
        syy += (b - my) * (b - my);
    }
    if suu > 0.0 && syy > 0.0 && suy.abs() / (suu * syy).sqrt() > 0.9999 {
        return Err(Error::InvalidArgument(
            "u and y are the same signal (or one is a multiple of the other): no dynamics lie between them; u must be the \
             torque command and y the body rate"
                .into(),
        ));
    }
    Ok(())
}

/// The estimator for `sig` under `excitation`, with the entry evidence and the reason.
fn choose_method(sig: &Signals, excitation: Excitation) -> Result<(Method, Option<EntryEvidence>, String)> {
    let ev = entry::entry(sig);
    let share = |e: &EntryEvidence| {
        format!(
            "{}% of the rate setpoint's power over {}-{} rad/s is the attitude loop's feedback −K·∫ω (K = {} 1/s)",
            crate::fmt_short(100.0 * e.feedback_share, 3),
            entry::TEST_BAND.0,
            entry::TEST_BAND.1,
            crate::fmt_short(e.attitude_gain, 3)
        )
    };
    Ok(match excitation {
        Excitation::Injection => {
            if sig.r.is_none() {
                return Err(Error::InvalidArgument("the injection estimate needs the logged injection signal".into()));
            }
            (Method::Injection, None, "the logged injection signal is the instrument".into())
        }
        Excitation::Setpoint => {
            if sig.r.is_none() {
                return Err(Error::InvalidArgument("a setpoint sweep needs the rate setpoint logged".into()));
            }
            (Method::ClosedLoop, ev, "the sweep is on the rate setpoint (given): the setpoint is the instrument".into())
        }
        Excitation::Command => {
            (Method::Direct, ev, "the sweep is added to the command (given): the direct estimate is consistent".into())
        }
        Excitation::Auto => match ev {
            None => (
                Method::Direct,
                None,
                "no rate setpoint logged: the direct estimate, which cannot tell a sweep from the loop's feedback".into(),
            ),
            Some(e) if e.entry == Entry::Command => (
                Method::Direct,
                Some(e),
                format!(
                    "the sweep entered at the command: {}; the direct estimate is consistent where the injection dominates u",
                    share(&e)
                ),
            ),
            Some(e) => (
                Method::ClosedLoop,
                Some(e),
                format!("the sweep is on the rate setpoint: only {}; the setpoint is the instrument", share(&e)),
            ),
        },
    })
}

/// The band of `frd` under `opts`, with warnings, or why there is none.
fn choose_band(
    frd: &[FrdPoint],
    opts: &IdentifyOptions,
    method: Method,
    top: f64,
    warnings: &mut Vec<String>,
) -> Result<std::result::Result<(f64, f64), Unsupported>> {
    let floor = if method == Method::ClosedLoop { LOW_BIAS_BELOW } else { 0.0 };
    let band = match opts.band {
        Some(b) => b,
        None => match coherent_band(frd, opts.min_coherence, top, method) {
            Some(b) if b.0 < floor && b.1 / floor >= MIN_BAND_RATIO => {
                warnings.push(format!(
                    "the coherent band starts at {} rad/s; the fit starts at {floor} rad/s, below which the setpoint \
                     estimate is biased (the rate setpoint carries the attitude loop's feedback); a given band overrides",
                    crate::fmt_short(b.0, 3)
                ));
                (floor, b.1)
            }
            Some(b) if b.1 / floor.max(1e-300) < MIN_BAND_RATIO && floor > 0.0 => {
                return Ok(Err(Unsupported::Excitation {
                    detail: format!(
                        "the response is coherent only over {}-{} rad/s, below or just above {floor} rad/s, where the \
                         setpoint estimate is biased by the attitude loop's feedback in the rate setpoint",
                        crate::fmt_short(b.0, 3),
                        crate::fmt_short(b.1, 3)
                    ),
                }));
            }
            Some(b) => b,
            None => {
                return Ok(Err(Unsupported::Excitation { detail: band_failure(frd, opts.min_coherence, top, method) }))
            }
        },
    };
    if !(band.0 > 0.0 && band.1 > band.0) {
        return Err(Error::InvalidArgument(format!("band {}:{} rad/s must have 0 < LO < HI", band.0, band.1)));
    }
    // A band beyond the measured range is the measured range.
    let (w0, w1) = (frd[0].omega, frd[frd.len() - 1].omega);
    if band.0 < w0 || band.1 > w1 {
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
        warnings.push(format!(
            "the band is clipped to the measured range: {}-{} rad/s",
            crate::fmt_short(b.0, 4),
            crate::fmt_short(b.1, 4)
        ));
        return Ok(Ok(b));
    }
    Ok(Ok(band))
}

/// The instrument's power within `band` per sample of `sig` (the excitation test of a
/// hold-out).
fn in_band_power(sig: &Signals, method: Method, band: (f64, f64)) -> f64 {
    let x = match (method, &sig.r) {
        (Method::Direct, _) | (_, None) => &sig.u,
        (_, Some(r)) => r,
    };
    let b = band_limited(x, sig.dt, band);
    b.iter().map(|v| v * v).sum::<f64>() / b.len().max(1) as f64
}

/// Identifies the rate model from `sig`.
pub fn identify(sig: &Signals, opts: &IdentifyOptions) -> Result<Identification> {
    if !(opts.min_coherence > 0.0 && opts.min_coherence < 1.0) {
        return Err(Error::InvalidArgument(format!("minimum coherence {} must be in (0, 1)", opts.min_coherence)));
    }
    let n = sig.len();
    let mut out = Identification {
        method: Method::Direct,
        entry: None,
        method_reason: String::new(),
        frd: Vec::new(),
        band: None,
        coherence_min: None,
        candidates: Vec::new(),
        model: None,
        delay_range: None,
        delay_check: None,
        vaf_percent: None,
        holdout_s: None,
        validation: Vec::new(),
        unsupported: None,
        verdict: Verdict::NotIdentifiable,
        warnings: Vec::new(),
    };
    let (method, ev, reason) = choose_method(sig, opts.excitation)?;
    out.method = method;
    out.entry = ev;
    out.method_reason = reason;
    let top = std::f64::consts::PI / sig.dt / 3.0;
    if top < REQUIRED_TOP {
        out.unsupported = Some(Unsupported::SampleRate { rate_hz: 1.0 / sig.dt, top_rad_s: top });
        return Ok(out);
    }
    if sig.duration() < MIN_RECORD {
        out.unsupported = Some(Unsupported::TooShort { seconds: sig.duration() });
        return Ok(out);
    }
    check_signals(sig)?;
    // Input saturation.
    let sat = sig.u.iter().filter(|u| u.abs() >= 0.99).count() as f64 / n as f64;
    if sat > 0.01 {
        out.warnings.push(format!(
            "the input is at its limit (|u| >= 0.99) {:.1}% of the time: saturation is not in a linear model",
            100.0 * sat
        ));
    }
    // The whole record's response and band.
    let no_response = |e: &Error| Unsupported::Excitation { detail: format!("no frequency response: {}", e.reason()) };
    // The whole record's response and, beside it, the response without the hold-out (used when
    // the hold-out is accepted below): the two are independent, computed in parallel.
    let split = ((1.0 - HOLDOUT) * n as f64).round() as usize;
    let (fit_part, hold) = (sig.slice(0, split), sig.slice(split, n));
    let (all, fit_frd) = rayon::join(
        || frequency_response(sig, &opts.spectra, method),
        || frequency_response(&fit_part, &opts.spectra, method),
    );
    let frd_all = match all {
        Ok(x) => x,
        Err(e) => {
            out.unsupported = Some(no_response(&e));
            return Ok(out);
        }
    };
    let mut band_warnings = Vec::new();
    let band_all = match choose_band(&frd_all, opts, method, top, &mut band_warnings)? {
        Ok(b) => b,
        Err(u) => {
            out.frd = frd_all;
            out.warnings.extend(band_warnings);
            out.unsupported = Some(u);
            return Ok(out);
        }
    };
    // The hold-out: the record's last part, if it is excited and the rest still covers the band.
    // The fit part's response, band and warnings, when the hold-out is accepted.
    type Held = (Vec<FrdPoint>, (f64, f64), Vec<String>);
    let mut held: Option<Held> = None;
    let mut no_holdout = String::new();
    let p_hold = in_band_power(&hold, method, band_all);
    let p_fit = in_band_power(&fit_part, method, band_all);
    if fit_part.duration() < MIN_RECORD {
        no_holdout = format!("the record is too short to hold {}% of it out", (HOLDOUT * 100.0).round());
    } else if !(p_hold >= HOLDOUT_EXCITED * p_fit) {
        no_holdout = format!(
            "the record's last {} s ({}-{} s) are not excited in the band (the instrument's power there is {}% of the \
             rest's): a trailing hover is no validation; fly doublets or a second sweep after the sweep",
            crate::fmt_short(hold.duration(), 3),
            crate::fmt_short(hold.t0, 5),
            crate::fmt_short(hold.t0 + hold.duration(), 5),
            crate::fmt_short(100.0 * p_hold / p_fit.max(1e-300), 2)
        );
    } else {
        let mut w = Vec::new();
        match fit_frd
            .ok()
            .map(|f| choose_band(&f, opts, method, top, &mut w).map(|b| (f, b)))
            .transpose()?
        {
            Some((f, Ok(b))) if b.0 <= band_all.0 * 1.05 && b.1 >= band_all.1 / 1.05 => held = Some((f, b, w)),
            Some((_, Ok(b))) => {
                no_holdout = format!(
                    "without its last {} s the record covers only {}-{} rad/s of the {}-{} rad/s band (each part of a \
                     single sweep covers frequencies no other part does): fly doublets or a second sweep after the sweep",
                    crate::fmt_short(hold.duration(), 3),
                    crate::fmt_short(b.0, 3),
                    crate::fmt_short(b.1, 3),
                    crate::fmt_short(band_all.0, 3),
                    crate::fmt_short(band_all.1, 3)
                )
            }
            _ => {
                no_holdout = format!(
                    "without its last {} s the record has no coherent band: fly doublets or a second sweep after the sweep",
                    crate::fmt_short(hold.duration(), 3)
                )
            }
        }
    }
    let (frd, band, val_sig) = match held {
        Some((f, b, w)) => {
            out.warnings.extend(w);
            out.holdout_s = Some((hold.t0, hold.t0 + hold.duration()));
            (f, b, &hold)
        }
        None => {
            out.warnings.extend(band_warnings);
            (frd_all, band_all, sig)
        }
    };
    out.frd = frd;
    if band.0 < LOW_BIAS_BELOW && method == Method::ClosedLoop && opts.band.is_some() {
        let fix = if band.1 > LOW_BIAS_BELOW {
            format!("; give the band {LOW_BIAS_BELOW}:{} to exclude it", crate::fmt_short(band.1, 4))
        } else {
            String::new()
        };
        out.warnings.push(format!(
            "the band starts at {} rad/s: below about {LOW_BIAS_BELOW} rad/s the setpoint estimate is biased too (the \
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
            out.unsupported = Some(Unsupported::PoorFit { detail: e.reason() });
            return Ok(out);
        }
    };
    fits.sort_by(|a, b| a.criterion.total_cmp(&b.criterion));
    // The delay, cross-checked by the fits about as good as the best: where they disagree by
    // more than 1 ms, extra poles and zeros are trading against the delay, and the simplest of
    // them is taken (the information criterion assumes independent residuals, which a
    // systematic misfit is not, and so buys parameters too cheaply).
    let floor = DELAY_PEERS * fits[0].cost.max(fit::J_FLOOR);
    let peers: Vec<&Fitted> = fits.iter().filter(|c| c.cost <= floor).collect();
    let (lo, hi) = peers
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| (a.min(c.model.delay()), b.max(c.model.delay())));
    let mut chosen = 0;
    if opts.delay == DelaySpec::Auto && hi - lo > DELAY_AGREEMENT {
        let simplest = peers
            .iter()
            .min_by(|a, b| {
                (a.order.poles + a.order.zeros).cmp(&(b.order.poles + b.order.zeros)).then(a.cost.total_cmp(&b.cost))
            })
            .map(|c| (c.order, c.cost));
        if let Some((o, j)) = simplest {
            chosen = fits.iter().position(|c| c.order == o && c.cost == j).unwrap_or(0);
        }
        out.warnings.push(format!(
            "fits of about the same cost (within {DELAY_PEERS}x) give delays of {}-{} ms: extra poles and zeros trade \
             against the delay in this band; the simplest, {}/{}, is taken; a known delay can be given instead",
            crate::fmt_short(lo * 1e3, 3),
            crate::fmt_short(hi * 1e3, 3),
            fits[chosen].order.poles,
            fits[chosen].order.zeros
        ));
    }
    if opts.delay == DelaySpec::Auto {
        out.delay_range = Some((lo, hi));
    }
    let best = fits.remove(chosen);
    fits.insert(0, best.clone());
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
    if let Some(why) = implausible(&best.model, sig.dt, opts.delay) {
        out.unsupported = Some(Unsupported::Implausible { detail: why });
        return Ok(out);
    }
    let tau = best.model.delay();
    if tau > 0.1 {
        out.warnings.push(format!(
            "the identified delay is {} ms, implausibly long (over 100 ms): check that the input and output are the same \
             axis and the time stamps",
            crate::fmt_short(tau * 1e3, 4)
        ));
    }
    // The delay, cross-checked against the phase slope, which the fit's poles and zeros
    // cannot bend.
    out.delay_check = delay::phase_slope(&out.frd, band, &best.model);
    if let Some(e) = out.delay_check.filter(|e| e.disagrees(tau)) {
        out.warnings.push(format!(
            "the phase slope over {}-{} rad/s gives a delay of {} ± {} ms, the fit {} ms: the fit's poles and zeros \
             are trading against the delay (inside the band a pole at p rad/s looks like 1/p s of delay); fit again \
             with --delay at the slope's value and compare the costs",
            crate::fmt_short(e.band.0, 3),
            crate::fmt_short(e.band.1, 3),
            crate::fmt_short(e.delay * 1e3, 3),
            crate::fmt_short(e.sigma * 1e3, 2),
            crate::fmt_short(tau * 1e3, 3)
        ));
    }
    // Validation in the time domain, in the band.
    let (vaf, series) = vaf(&best.model, val_sig, band)?;
    out.vaf_percent = Some(vaf);
    out.validation = series;
    out.verdict = if out.holdout_s.is_none() {
        Verdict::Unverified(format!("nothing excited could be held out for validation ({no_holdout})"))
    } else if vaf < VAF_IDENTIFIED {
        Verdict::Unverified(format!(
            "the model accounts for {}% of the held-out rate's variance in the band, below the {VAF_IDENTIFIED}% that \
             \"identified\" needs",
            crate::fmt_short(vaf, 3)
        ))
    } else if method == Method::Direct && out.entry.is_none() {
        Verdict::Unverified(
            "no rate setpoint logged: the direct estimate Φ_uy/Φ_uu cannot tell a sweep from the loop's feedback"
                .into(),
        )
    } else {
        Verdict::Identified
    };
    out.model = Some(best);
    Ok(out)
}

/// Why `model` cannot be a multirotor's torque-to-rate dynamics sampled at `dt`, if it cannot.
fn implausible(model: &TransferFunction, dt: f64, delay: DelaySpec) -> Option<String> {
    let dc = model.num().last().copied().unwrap_or(0.0) / model.den().last().copied().unwrap_or(1.0);
    if !(dc > 0.0) {
        return Some(
            "the best fit has a negative torque-to-rate gain (the loop's inverse −1/C, or a sign or axis mix-up)"
                .into(),
        );
    }
    let nyq = std::f64::consts::PI / dt;
    if let Ok(poles) = crate::lti::poly::roots(model.den()) {
        if let Some(p) = poles.iter().map(|p| p.norm()).filter(|w| *w > nyq).reduce(f64::max) {
            return Some(format!(
                "the best fit has a pole at {} rad/s, above the Nyquist frequency {} rad/s",
                crate::fmt_short(p, 3),
                crate::fmt_short(nyq, 4)
            ));
        }
    }
    if delay == DelaySpec::Auto && model.delay() <= 0.1 * dt.min(1e-3) {
        return Some("the identified delay is 0 (motors, ESCs and the loop add several ms)".into());
    }
    None
}

/// Which criterion of the band choice failed, for the message.
fn band_failure(pts: &[FrdPoint], min: f64, top: f64, method: Method) -> String {
    let below: Vec<&FrdPoint> = pts.iter().filter(|p| p.omega <= top).collect();
    let peak = below.iter().map(|p| p.excitation).fold(0.0, f64::max);
    let span = |f: &dyn Fn(&FrdPoint) -> bool| -> String {
        let sel: Vec<f64> = below.iter().filter(|p| f(p)).map(|p| p.omega).collect();
        match (sel.first(), sel.last()) {
            (Some(a), Some(b)) => format!("{}-{} rad/s", crate::fmt_short(*a, 3), crate::fmt_short(*b, 4)),
            _ => "nowhere".into(),
        }
    };
    let common = format!(
        "coherence >= {min} ({}), the sweep's power at least {}% of its peak ({})",
        span(&|p| p.coherence >= min),
        EXCITED_SHARE * 100.0,
        span(&|p| p.excitation >= EXCITED_SHARE * peak)
    );
    if method == Method::ClosedLoop {
        format!(
            "no run of frequencies a factor {MIN_BAND_RATIO} wide meets all three tests: {common}, the reference more \
             than the attitude loop's feedback, Φ_rr/Φ_yy >= {MIN_REFERENCE_RATIO} ({})",
            span(&|p| p.reference_ratio >= MIN_REFERENCE_RATIO)
        )
    } else {
        format!("no run of frequencies a factor {MIN_BAND_RATIO} wide meets both tests: {common}")
    }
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
/// with a high coherence (for the setpoint estimate, a point must also pass
/// [`MIN_REFERENCE_RATIO`]).
pub fn coherent_band(pts: &[FrdPoint], min: f64, top: f64, method: Method) -> Option<(f64, f64)> {
    let peak = pts.iter().filter(|p| p.omega <= top).map(|p| p.excitation).fold(0.0, f64::max);
    let mut best: Option<(f64, f64)> = None;
    let mut run: Option<(f64, f64)> = None;
    for p in pts.iter().filter(|p| p.omega <= top) {
        let fed_back = method == Method::ClosedLoop && p.reference_ratio < MIN_REFERENCE_RATIO;
        // The command's power is shaped by the loop's sensitivity (small where the loop gain is
        // high), so its share of the peak says nothing of the injection: the gate alone decides.
        let excited = if method == Method::Direct {
            p.contrast >= spectra::VISIT_CONTRAST
        } else {
            p.excitation >= EXCITED_SHARE * peak
        };
        if p.coherence >= min && excited && !fed_back {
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
