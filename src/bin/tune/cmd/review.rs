//! `tune review`: a flight log (and the model the gains were tuned on) in, the measured step,
//! the prediction and the noise out.
//!
//! `run` only: the configuration is `crate::cli::review`.

use crate::cli::review::Config;
use crate::cli::Format;
use crate::exit::{bad, bad_input, Exit};
use crate::fmt::num;
use crate::logs::LogKind;
use crate::logs::{read_ulog, Source};
use anyhow::Context as _;
use anyhow::Result;
use attune::autopilot::{Autopilot, Included, LoopModel};
use attune::linalg::C64;
use attune::review::{
    compare, measured_step, noise_report, Comparison, MeasuredStep, NoiseReport, NotchBand, StepEstimate, StepOptions,
};
use serde_json::{json, Value};

/// The prediction: what was compared, and how it came out.
struct Predicted {
    model: String,
    gains: [f64; 4],
    comparison: Comparison,
    notes: Vec<String>,
}

/// Reads the log, measures the step, predicts it, analyses the noise, reports.
pub fn run(c: Config) -> Result<Exit> {
    let a = c.a;
    let axis = c.axis;
    let (u, y, r, src) = match c.kind {
        LogKind::Ulog => read_ulog(&a.log, axis.index())?,
        LogKind::DataFlash => crate::logs::read_dataflash_flight(&a.log, axis.index())?,
        LogKind::Csv => crate::logs::csv::read_csv(&a.log, None)?,
    };
    let Some(r) = r else {
        return Err(bad_input(format!(
            "{}: no rate setpoint: the review compares the rate with the setpoint it followed (a CSV needs an r column)",
            a.log.display()
        )));
    };
    let (sig, rep) =
        attune::ident::uniform(&u, &y, Some(&r), a.from.unwrap_or(f64::NEG_INFINITY), a.to.unwrap_or(f64::INFINITY))
            .map_err(|e| bad_input(format!("{}: {}", a.log.display(), e.reason())))?;
    let mut warnings = src.warnings.clone();
    crate::logs::resample_warnings(&rep, &src, &mut warnings);
    let rs = sig.r.as_deref().unwrap_or_default();
    let opts = StepOptions { length_s: a.length, ..StepOptions::default() };
    let estimate = measured_step(rs, &sig.y, sig.dt, &opts).with_context(|| bad(a.log.display()))?;
    let measured = match &estimate {
        StepEstimate::Measured(m) => Some(m),
        StepEstimate::Refused(_) => None,
    };
    // The vehicle's loop: the profile with its parameters.
    let profile = match c.spec {
        Some(spec) => {
            Some(crate::cli::autopilot::vehicle_profile(spec, c.params.as_ref(), &c.sets, axis, &a.log, false)?)
        }
        None => None,
    };
    if let (Some((prof, missing)), Some((p, _))) = (&profile, &c.params) {
        let names = prof.gain_map();
        let gains_missing: Vec<&String> = missing.iter().filter(|m| names.contains(m)).collect();
        if !gains_missing.is_empty() {
            warnings.push(format!(
                "{} does not record {}: the release defaults are used",
                p.display(),
                gains_missing.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
            ));
        }
    }
    let predicted = match measured {
        Some(m) => predict(&c, m)?,
        None => None,
    };
    // The loop's filters and D path (they do not depend on what a model contains).
    let lm = match &profile {
        Some((p, _)) => Some(p.loop_model(Included::default()).map_err(|e| bad_input(e.reason()))?),
        None => None,
    };
    let kd = profile.as_ref().map(|(p, _)| {
        p.vehicle_gains(&attune::autopilot::ParamFile::from_log(Vec::new()), 1.0).map_or(0.0, |g| g.0.values[2])
    });
    let noise = noise_of(&sig.y, sig.dt, measured, lm.as_ref(), kd.filter(|_| c.params.is_some()));
    warnings.extend(noise.warnings.iter().cloned());
    let status = match (&estimate, &predicted) {
        (StepEstimate::Refused(_), _) => Exit::Infeasible,
        (_, Some(p)) => match p.comparison.verdict {
            attune::review::Prediction::Predicts => Exit::Ok,
            attune::review::Prediction::DoesNotPredict => Exit::NotMet,
            attune::review::Prediction::Inconclusive => Exit::Infeasible,
        },
        (StepEstimate::Measured(m), None) if m.confidence == attune::review::Confidence::Poor => Exit::Infeasible,
        _ => Exit::Ok,
    };
    if let Some(dir) = &a.plot {
        let title = format!("{} ({})", a.log.display(), axis.name());
        let mut figures = Vec::new();
        if let Some(m) = measured {
            figures
                .push(("review.svg", attune::plot::review::step(m, predicted.as_ref().map(|p| &p.comparison), &title)));
        }
        let filters = lm.as_ref().map(|lm| filter_curves(lm, &noise.gyro.f_hz)).unwrap_or_default();
        figures.push(("noise.svg", attune::plot::review::noise(&noise, &filters, &title)));
        crate::plots::write_figures(dir, &figures)?;
        let names: Vec<&str> = figures.iter().map(|f| f.0).collect();
        crate::io::note_written(format!("wrote {} to {}", names.join(", "), dir.display()));
    }
    let reviewed = Reviewed { c: &c, sig: &sig, src: &src, est: &estimate, pred: &predicted, n: &noise };
    let text = match a.format {
        Format::Json => serde_json::to_string_pretty(&json_report(&reviewed, &warnings))? + "\n",
        Format::Text => text_report(&reviewed),
    };
    crate::io::emit(None, &text)?;
    if a.format == Format::Text {
        for w in &warnings {
            eprintln!("warning: {w}");
        }
    }
    Ok(status)
}

/// The model's step in the vehicle's loop, with the vehicle's gains, against the measured one.
fn predict(c: &Config, m: &MeasuredStep) -> Result<Option<Predicted>> {
    let (Some((path, loaded)), Some(spec), Some((_, file))) = (&c.model, c.spec, &c.params) else {
        return Ok(None);
    };
    let cfg = crate::cli::autopilot::Config { spec, params: c.params.clone(), sets: c.sets.clone(), sysid: None };
    let applied = cfg.apply(Some(c.axis), &loaded.model, path, false)?;
    let scale = crate::cli::export::torque_scale(loaded.model.input)
        .map_err(anyhow::Error::msg)
        .with_context(|| bad(format!("--model {}", path.display())))?;
    let (gains, _) = applied.profile.vehicle_gains(file, scale).with_context(|| bad("--params"))?;
    // The gains are in the model's units (a torque model's N·m per unit): so is the
    // feed-forward, which the profile gives per normalised unit. A model normalised for the
    // other autopilot is converted as the tuning converts it, on the plant.
    let g = gains.values;
    let mut s = applied.lm.sampling.clone();
    s.rate_ff *= scale;
    let plant = match applied.conversion {
        Some(k) if k != 1.0 => loaded.plant.perturbed(k, None).map_err(|e| bad_input(e.reason()))?,
        _ => loaded.plant.clone(),
    };
    let h = s.period();
    let steps = (m.t.last().copied().unwrap_or(0.5) / h).ceil() as usize + 2;
    let step =
        s.rate_step(&plant, &g, steps).map_err(|e| bad_input(format!("--model {}: {}", path.display(), e.reason())))?;
    let mut notes = applied.lm.notes.clone();
    if let Some((n, f)) = applied.normalization_mismatch {
        notes.push(format!(
            "the model's input is {n}'s normalised torque; this loop's differs by a factor of about {}",
            num(f, 3)
        ));
    }
    Ok(Some(Predicted { model: path.display().to_string(), gains: g, comparison: compare(m, &step, h), notes }))
}

/// The noise report: peaks from 3 times the measured bandwidth (at least 10 Hz), the D term
/// with the vehicle's D gain `kd` (normalised output per rad/s²) when the parameters are known.
fn noise_of(y: &[f64], dt: f64, m: Option<&MeasuredStep>, lm: Option<&LoopModel>, kd: Option<f64>) -> NoiseReport {
    let from_hz = m.and_then(|m| m.figures.bandwidth_hz()).map_or(10.0, |b| (3.0 * b).max(10.0));
    let notches: Vec<NotchBand> = lm
        .iter()
        .flat_map(|lm| lm.sampling.sensor_filter.notches.iter().flatten())
        .map(|n| NotchBand {
            center_hz: n.center / std::f64::consts::TAU,
            width_hz: n.bandwidth / std::f64::consts::TAU,
        })
        .collect();
    // The logged rate is after the gyro filters: the D path from it is the D term's own.
    let dterm = lm.zip(kd).map(|(lm, kd)| {
        let (law, h) = (lm.sampling.law, lm.sampling.period());
        move |s: C64| law.d_path(s, h) * kd
    });
    noise_report(y, dt, from_hz, dterm.as_ref().map(|f| f as &dyn Fn(C64) -> C64), &notches)
}

/// The configured filters' gains (dB) over the spectrum's band: the gyro filters, and the D
/// term's filter.
fn filter_curves(lm: &LoopModel, f_hz: &[f64]) -> Vec<attune::plot::review::FilterCurve> {
    let f: Vec<f64> = f_hz.iter().copied().filter(|f| *f > 0.0).collect();
    let db = |h: &dyn Fn(C64) -> C64| -> Vec<(f64, f64)> {
        f.iter().map(|&f| (f, 20.0 * h(C64::new(0.0, std::f64::consts::TAU * f)).norm().max(1e-12).log10())).collect()
    };
    let mut out = Vec::new();
    let sensor = lm.sampling.sensor_filter;
    if !sensor.is_identity() {
        out.push(("gyro filters".to_string(), db(&|s| sensor.eval(s))));
    }
    let (law, h) = (lm.sampling.law, lm.sampling.period());
    out.push(("D filter (|D(s)/s|)".to_string(), db(&|s| law.d_path(s, h) / s)));
    out
}

fn autopilot_name(c: &Config) -> String {
    c.spec.map_or("-".into(), |s| match s.autopilot {
        Autopilot::Px4 => format!("PX4 {}", s.version),
        Autopilot::ArduPilot => format!("ArduPilot {}", s.version),
    })
}

fn opt_ms(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{} ms", num(v * 1e3, 3)))
}

/// What a review found, for its reports.
struct Reviewed<'a> {
    c: &'a Config<'a>,
    sig: &'a attune::ident::Signals,
    src: &'a Source,
    est: &'a StepEstimate,
    pred: &'a Option<Predicted>,
    n: &'a NoiseReport,
}

fn text_report(r: &Reviewed) -> String {
    let Reviewed { c, sig, src, est, pred, n } = *r;
    let a = c.a;
    let mut o = String::new();
    o += &format!(
        "review: {}, {} axis, {} s at {} Hz ({} loop)\n",
        a.log.display(),
        c.axis.name(),
        num(sig.duration(), 4),
        num(1.0 / sig.dt, 4),
        autopilot_name(c)
    );
    let sig_of = |role: &str| src.signals.iter().find(|(r, _)| r == role).map_or("-".to_string(), |s| s.1.clone());
    o += &format!("  setpoint       {}\n  rate           {}\n", sig_of("r"), sig_of("y"));
    if let Some((p, _)) = &c.params {
        o += &format!("  parameters     {}\n", p.display());
    }
    o += "\nmeasured step (setpoint -> rate, regularised deconvolution):\n";
    match est {
        StepEstimate::Refused(why) => o += &format!("  refused        {why}\n"),
        StepEstimate::Measured(m) => {
            o += &format!(
                "  windows        {} of {} with the setpoint moving ({} deg/s rms in them)\n",
                m.windows_used,
                m.windows,
                num(m.activity.to_degrees(), 3)
            );
            o += &format!("  excited to     {} Hz (setpoint-rate coherence >= 0.5)\n", num(m.excited_hz, 3));
            o += &format!("  spread         {} rms (jackknife)\n", num(m.spread_rms, 2));
            o += &format!(
                "  confidence     {}{}\n",
                serde_json::to_value(m.confidence).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default(),
                m.confidence_reason.as_ref().map(|r| format!(": {r}")).unwrap_or_default()
            );
            let p = pred.as_ref().map(|p| &p.comparison.figures);
            o += &format!("                 {:<12}{}\n", "measured", if p.is_some() { "predicted" } else { "" });
            let row = |name: &str, f: &dyn Fn(&attune::review::StepFigures) -> String| {
                format!("  {name:<15}{:<12}{}\n", f(&m.figures), p.map(f).unwrap_or_default())
            };
            o += &row("rise (10-90%)", &|f| opt_ms(f.rise_s));
            o += &row("delay (10%)", &|f| opt_ms(f.delay_s));
            o += &row("overshoot", &|f| format!("{} %", num(f.overshoot_pct, 3)));
            o += &row("settling (5%)", &|f| opt_ms(f.settling_s));
            o += &row("final value", &|f| num(f.final_value, 4));
        }
    }
    if let Some(p) = pred {
        o += &format!("\nprediction: {} in the {} loop, the vehicle's gains\n", p.model, autopilot_name(c));
        let g = p.gains;
        o += &format!(
            "  gains          kp {}  ki {}  kd {}  kr {}\n",
            num(g[0], 4),
            num(g[1], 4),
            num(g[2], 4),
            num(g[3], 4)
        );
        o += &format!(
            "  difference     {} rms, {} max (predicts at <= {} rms)\n",
            num(p.comparison.rms_error, 2),
            num(p.comparison.max_error, 2),
            attune::review::RMS_PREDICTS
        );
        o += &format!("  verdict        {}: {}\n", p.comparison.verdict.text(), p.comparison.reason);
    }
    o += &format!("\nnoise (the logged rate, from {} Hz up):\n", num(n.from_hz, 3));
    o += &format!("  rate           {} rad/s rms\n", num(n.gyro_rms, 3));
    let peaks: Vec<String> =
        n.gyro_peaks.iter().map(|p| format!("{} Hz (+{} dB)", num(p.f_hz, 4), num(p.above_floor_db, 3))).collect();
    o += &format!(
        "  peaks          {}\n",
        if peaks.is_empty() { "none 10 dB above their surroundings".into() } else { peaks.join(", ") }
    );
    match n.dterm_rms {
        Some(d) => {
            o += &format!(
                "  D term         {} rms of the normalised output (warned above {})\n",
                num(d, 3),
                attune::review::noise::DTERM_RMS_WARN
            )
        }
        None => o += "  D term         - (the vehicle's D gain is not known: give --params)\n",
    }
    o
}

fn json_report(r: &Reviewed, warnings: &[String]) -> Value {
    let Reviewed { c, sig, src, est, pred, n } = *r;
    let (measured, refused) = match est {
        StepEstimate::Measured(m) => (serde_json::to_value(m).unwrap_or(Value::Null), Value::Null),
        StepEstimate::Refused(why) => (Value::Null, json!(why)),
    };
    json!({
        "log": c.a.log.display().to_string(),
        "axis": c.axis.name(),
        "autopilot": c.spec.map(|s| json!({"name": s.autopilot.name(), "version": s.version})),
        "parameters": c.params.as_ref().map(|p| p.0.display().to_string()),
        "duration_s": sig.duration(),
        "sample_rate_hz": 1.0 / sig.dt,
        "signals": src.signals.iter().map(|(r, d)| json!({"role": r, "source": d})).collect::<Vec<_>>(),
        "measured": measured,
        "refused": refused,
        "prediction": pred.as_ref().map(|p| json!({
            "model": p.model,
            "gains": {"kp": p.gains[0], "ki": p.gains[1], "kd": p.gains[2], "kr": p.gains[3]},
            "step": p.comparison.predicted,
            "figures": p.comparison.figures,
            "rms_error": p.comparison.rms_error,
            "max_error": p.comparison.max_error,
            "threshold_rms": attune::review::RMS_PREDICTS,
            "verdict": p.comparison.verdict,
            "reason": p.comparison.reason,
            "loop": p.notes,
        })),
        "noise": {
            "from_hz": n.from_hz,
            "rate_rms": n.gyro_rms,
            "peaks": n.gyro_peaks,
            "notch_candidates": n.notch_candidates,
            "dterm_rms": n.dterm_rms,
            "dterm_rms_warn": attune::review::noise::DTERM_RMS_WARN,
            "spectrum": {"f_hz": n.gyro.f_hz, "rate_psd": n.gyro.psd, "dterm_psd": n.dterm.as_ref().map(|d| &d.psd)},
        },
        "warnings": warnings,
    })
}
