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
use attune::autopilot::{Autopilot, Included, LoopModel, Profile};
use attune::linalg::C64;
use attune::loops::sampled::SampledLaw;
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
    if let (Some((_, missing)), Some((p, _))) = (&profile, &c.params) {
        let gains_missing: Vec<&String> = missing.iter().filter(|m| gain_names(&profile, axis).contains(m)).collect();
        if !gains_missing.is_empty() {
            warnings.push(format!(
                "{} does not record {}: the release defaults are used",
                p.display(),
                gains_missing.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
            ));
        }
    }
    let predicted = match (&a.model, measured) {
        (Some(path), Some(m)) => Some(predict(&c, path, m)?),
        _ => None,
    };
    let noise = noise_of(&sig.y, sig.dt, measured, profile.as_ref().map(|p| &p.0), c.params.is_some())?;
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
        let mut outputs: Vec<(std::path::PathBuf, Vec<u8>)> = Vec::new();
        if let Some(m) = measured {
            let fig = attune::plot::review::step(m, predicted.as_ref().map(|p| &p.comparison), &title);
            outputs.push((dir.join("review.svg"), attune::plot::render_svg(&fig)?.into_bytes()));
        }
        let filters = profile.as_ref().map(|p| filter_curves(&p.0, &noise)).transpose()?.unwrap_or_default();
        let fig = attune::plot::review::noise(&noise, &filters, &title);
        outputs.push((dir.join("noise.svg"), attune::plot::render_svg(&fig)?.into_bytes()));
        std::fs::create_dir_all(dir)
            .with_context(|| crate::exit::failed(format!("{}: cannot create", dir.display())))?;
        let refs: Vec<(&std::path::Path, &[u8])> = outputs.iter().map(|(p, c)| (p.as_path(), c.as_slice())).collect();
        crate::io::write_all_atomic(&refs)?;
        crate::io::note_written(format!(
            "wrote {} to {}",
            if measured.is_some() { "review.svg, noise.svg" } else { "noise.svg" },
            dir.display()
        ));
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

fn gain_names(profile: &Option<(Profile, Vec<String>)>, _axis: attune::spec::Axis) -> Vec<String> {
    profile.as_ref().map(|p| p.0.gain_map().to_vec()).unwrap_or_default()
}

/// The model's step in the vehicle's loop, with the vehicle's gains, against the measured one.
fn predict(c: &Config, path: &std::path::Path, m: &MeasuredStep) -> Result<Predicted> {
    let loaded = crate::cli::setup::load_plant(path)?;
    if loaded.plant.is_measured() {
        return Err(bad_input(format!(
            "--model {}: measured frequency-response data have no step response; give a [tf], [ss] or [zpk] model",
            path.display()
        )));
    }
    let spec = c.spec.ok_or_else(|| bad_input("--model needs the vehicle's loop: give --autopilot"))?;
    let Some((_, file)) = &c.params else {
        return Err(bad_input("--model: the vehicle's gains are needed: give --params"));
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
    Ok(Predicted { model: path.display().to_string(), gains: g, comparison: compare(m, &step, h), notes })
}

/// The noise report: peaks from 3 times the measured bandwidth (at least 10 Hz), the D term
/// with the vehicle's D gain and filters when the parameters are known.
fn noise_of(
    y: &[f64],
    dt: f64,
    m: Option<&MeasuredStep>,
    profile: Option<&Profile>,
    have_params: bool,
) -> Result<NoiseReport> {
    let from_hz = m.and_then(|m| m.figures.bandwidth_hz()).map_or(10.0, |b| (3.0 * b).max(10.0));
    let (dterm, notches) = match profile {
        Some(p) => {
            // The logged rate is after the gyro filters: the D path from it is the D term's own.
            let logged =
                p.loop_model(Included { gyro_filter: true, sampling: true }).map_err(|e| bad_input(e.reason()))?;
            let all = p.loop_model(Included::default()).map_err(|e| bad_input(e.reason()))?;
            let kd = p
                .vehicle_gains(&attune::autopilot::ParamFile::from_log(Vec::new()), 1.0)
                .map(|g| g.0.values[2])
                .unwrap_or(0.0);
            let notches: Vec<NotchBand> = all
                .sampling
                .sensor_filter
                .notches
                .iter()
                .flatten()
                .map(|n| NotchBand {
                    center_hz: n.center / std::f64::consts::TAU,
                    width_hz: n.bandwidth / std::f64::consts::TAU,
                })
                .collect();
            (have_params.then(|| d_path(&logged, kd)), notches)
        }
        None => (None, Vec::new()),
    };
    Ok(noise_report(y, dt, from_hz, dterm.as_ref().map(|f| f as &dyn Fn(C64) -> C64), &notches))
}

/// `K_D D(s)` from the filtered rate to the normalised output, as the loop's law computes it.
fn d_path(lm: &LoopModel, kd: f64) -> impl Fn(C64) -> C64 {
    let law = lm.sampling.law;
    let h = lm.sampling.period();
    move |s: C64| {
        let lp = |hz: f64| {
            if hz > 0.0 {
                let w = std::f64::consts::TAU * hz;
                C64::new(w, 0.0) / (s + w)
            } else {
                C64::new(1.0, 0.0)
            }
        };
        match law {
            SampledLaw::Px4 { deriv_filter, .. } => s * kd * deriv_filter / (s + deriv_filter),
            // AC_PID differentiates by a backward difference at the loop rate, (1 − e^{−sh})/h.
            SampledLaw::ArduPilot { flte_hz, fltd_hz, .. } => {
                (C64::new(1.0, 0.0) - (-s * h).exp()) / h * kd * lp(flte_hz) * lp(fltd_hz)
            }
        }
    }
}

/// The configured filters' gains (dB) over the spectrum's band: the gyro filters, and the D
/// term's filter.
fn filter_curves(p: &Profile, n: &NoiseReport) -> Result<Vec<attune::plot::review::FilterCurve>> {
    let all = p.loop_model(Included::default()).map_err(|e| bad_input(e.reason()))?;
    let f: Vec<f64> = n.gyro.f_hz.iter().copied().filter(|f| *f > 0.0).collect();
    let db = |h: &dyn Fn(C64) -> C64| -> Vec<(f64, f64)> {
        f.iter().map(|&f| (f, 20.0 * h(C64::new(0.0, std::f64::consts::TAU * f)).norm().max(1e-12).log10())).collect()
    };
    let mut out = Vec::new();
    let sensor = all.sampling.sensor_filter;
    if !sensor.is_identity() {
        out.push(("gyro filters".to_string(), db(&|s| sensor.eval(s))));
    }
    let d = d_path(&all, 1.0);
    out.push(("D filter (|D(s)/s|)".to_string(), db(&|s| d(s) / s)));
    Ok(out)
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
