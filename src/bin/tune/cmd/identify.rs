//! `tune identify`: a flight log in, a model file out.
//!
//! `run` only: the configuration is `crate::cli::identify`.

use crate::cli::identify::*;
use crate::cli::{Format, IdentifyArgs};
use crate::exit::{bad, bad_input, Exit};
use crate::fmt::num;
use crate::logs::csv::read_csv;
use crate::logs::LogKind;
use crate::logs::{read_dataflash, read_ulog, Source};
use anyhow::Context as _;
use anyhow::Result;
use attune::ident::{identify, uniform, Identification};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Reads the log, identifies the axis, writes the model, the FRD and the figures.
pub fn run(c: Config) -> Result<Exit> {
    let Config { a, axis, opts, kind } = c;
    let t0 = Instant::now();
    let (u, y, r, mut src) = match kind {
        LogKind::Ulog => read_ulog(&a.log, axis.index())?,
        LogKind::DataFlash => read_dataflash(&a.log, axis.index())?,
        LogKind::Csv => read_csv(&a.log, a.columns.as_deref())?,
    };
    let truncated = src.truncated.clone();
    // A logged injection is the instrument: it is the sweep itself.
    let mut opts = opts;
    let instrument = match src.injection.take() {
        Some(d) => {
            opts.excitation = attune::ident::Excitation::Injection;
            Some(d)
        }
        None => r,
    };
    let (sig, rep) =
        uniform(&u, &y, instrument.as_ref(), a.from.unwrap_or(f64::NEG_INFINITY), a.to.unwrap_or(f64::INFINITY))
            .map_err(|e| {
                let why = match &e {
                    attune::Error::InvalidArgument(m) => m.clone(),
                    other => other.to_string(),
                };
                bad_input(format!(
                    "{}: {why}{}",
                    a.log.display(),
                    truncated.map(|t| format!(" ({t})")).unwrap_or_default()
                ))
            })?;
    let mut warnings = std::mem::take(&mut src.warnings);
    let mut notes = vec![format!(
        "resampled onto the input's {} Hz (rates: {})",
        num(1.0 / sig.dt, 4),
        rep.rates_hz.iter().map(|(n, h)| format!("{n} {} Hz", num(*h, 4))).collect::<Vec<_>>().join(", ")
    )];
    if rep.dropped > 0 {
        notes.push(format!("{} samples dropped (repeated times or values not finite)", rep.dropped));
    }
    crate::logs::resample_warnings(&rep, &src, &mut warnings);
    if kind == LogKind::Csv && sig.dt >= 0.2 {
        warnings.push(format!(
            "the time column steps by {} (a {} Hz log): is it in milliseconds? it must be seconds",
            num(sig.dt, 4),
            num(1.0 / sig.dt, 3)
        ));
    }
    let id = identify(&sig, &opts).with_context(|| bad(a.log.display()))?;
    warnings.extend(id.warnings.iter().cloned());
    let seconds = t0.elapsed().as_secs_f64();
    let verdict = match &id.unsupported {
        Some(u) => format!("not identifiable: {}", u.message()),
        None => id.verdict.text(),
    };
    let status = if id.model.is_some() { Exit::Ok } else { Exit::Infeasible };
    // Every output of the run together, or none (a failing --frd leaves no model behind).
    let to_stdout = a.output.as_deref() == Some(Path::new("-"));
    let mut model_text = None;
    if let Some(m) = &id.model {
        let mut outputs = Vec::new();
        if let Some(dir) = &a.plot {
            outputs.extend(plot_files(dir, &id, &a.log, axis)?);
        }
        if let Some(p) = &a.output {
            let text = model_file(a, &id, m, &sig, &src, &verdict, &warnings);
            if to_stdout {
                model_text = Some(text);
            } else {
                outputs.push((p.clone(), text.into_bytes()));
            }
        }
        if let Some(p) = &a.frd {
            outputs.push((p.clone(), frd_csv(&id).into_bytes()));
        }
        let refs: Vec<(&Path, &[u8])> = outputs.iter().map(|(p, c)| (p.as_path(), c.as_slice())).collect();
        crate::io::write_all_atomic(&refs)?;
        if let Some(dir) = &a.plot {
            crate::io::note_written(format!(
                "wrote {} to {}",
                if id.validation.is_empty() { "bode.svg" } else { "bode.svg, validation.svg" },
                dir.display()
            ));
        }
    }
    let out = match a.format {
        Format::Json => {
            let m = id.model.as_ref();
            let v = json!({
                "axis": axis.name(),
                "model": m.map(|m| json!({"num": m.model.num(), "den": m.model.den(), "delay_s": m.model.delay(),
                    "order": format!("{}/{}", m.order.poles, m.order.zeros)})),
                "band_rad_s": id.band.map(|b| [b.0, b.1]),
                "sample_rate_hz": 1.0 / sig.dt,
                "segment_s": [rep.span.0, rep.span.1],
                "holdout_s": id.holdout_s.map(|h| [h.0, h.1]),
                "method": id.method.name(),
                "method_reason": id.method_reason,
                "excitation_entry": id.entry.map(|e| e.entry.name()),
                "setpoint_feedback_share": id.entry.map(|e| e.feedback_share),
                "delay_range_s": id.delay_range.map(|d| [d.0, d.1]),
                "delay_check": id.delay_check.map(|e| json!({"method": "phase slope", "delay_s": e.delay,
                    "sigma_s": e.sigma, "band_rad_s": [e.band.0, e.band.1], "points": e.points,
                    "disagrees": m.is_some_and(|m| e.disagrees(m.model.delay())), "inconclusive": e.inconclusive()})),
                "coherence_min": id.coherence_min,
                "fit_cost": m.map(|m| m.cost),
                "vaf_percent": id.vaf_percent,
                "frd_points": id.frd.len(),
                "candidates": id.candidates.iter().map(|c| json!({"order": format!("{}/{}", c.order.poles, c.order.zeros),
                    "cost": c.cost, "criterion": c.criterion})).collect::<Vec<_>>(),
                "signals": src.signals.iter().map(|(k, v)| json!({"role": k, "source": v})).collect::<Vec<_>>(),
                "includes": src.includes,
                "verdict": verdict,
                "warnings": warnings,
                "notes": notes,
                "seconds": seconds,
            });
            serde_json::to_string_pretty(&v)? + "\n"
        }
        Format::Text => text(a, &id, &sig, &rep, &src, &verdict, &warnings, &notes, seconds),
    };
    match model_text {
        // `-o -`: the model on standard output, the report on standard error.
        Some(text) => {
            crate::io::emit(None, &text)?;
            eprint!("{out}");
        }
        None if to_stdout && id.model.is_none() => eprint!("{out}"),
        None => crate::io::emit(None, &out)?,
    }
    if let Some(u) = &id.unsupported {
        eprintln!("error: {}: {}", a.log.display(), u.message());
        for p in [a.output.as_deref(), a.frd.as_deref(), a.plot.as_deref()].into_iter().flatten() {
            eprintln!("error: not writing {}: the data do not support a model (exit 3)", p.display());
        }
    }
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    Ok(status)
}

#[allow(clippy::too_many_arguments)]
fn text(
    a: &IdentifyArgs,
    id: &Identification,
    sig: &attune::ident::Signals,
    rep: &attune::ident::ResampleReport,
    src: &Source,
    verdict: &str,
    warnings: &[String],
    notes: &[String],
    seconds: f64,
) -> String {
    let mut s = format!("identification of the {} axis from {}\n", a.axis_name(), a.log.display());
    for (k, v) in &src.signals {
        s += &format!("signal     {k} = {v}\n");
    }
    s += &format!("segment    {}-{} s at {} Hz", num(rep.span.0, 5), num(rep.span.1, 5), num(1.0 / sig.dt, 4));
    s += &match id.holdout_s {
        Some(h) => {
            format!("; the last {} s ({}-{} s) held out for validation\n", num(h.1 - h.0, 3), num(h.0, 5), num(h.1, 5))
        }
        None => "; nothing held out (see the verdict)\n".into(),
    };
    s += &format!("method     {} ({} frequency points): {}\n", id.method.name(), id.frd.len(), id.method_reason);
    if let Some(b) = id.band {
        s += &format!(
            "band       {}-{} rad/s, coherence >= {}\n",
            num(b.0, 4),
            num(b.1, 4),
            id.coherence_min.map_or("-".into(), |c| num(c, 3))
        );
    }
    if let Some(m) = &id.model {
        let f = |v: &[f64]| v.iter().map(|x| num(*x, 6)).collect::<Vec<_>>().join(", ");
        s += &format!(
            "model      {}/{}: num [{}], den [{}], delay {} ms\n",
            m.order.poles,
            m.order.zeros,
            f(m.model.num()),
            f(m.model.den()),
            num(m.model.delay() * 1e3, 4)
        );
        s += &format!(
            "fit        J = {} (CIFER cost; below 100 is good); VAF {}% {}\n",
            num(m.cost, 4),
            id.vaf_percent.map_or("-".into(), |v| num(v, 3)),
            if id.holdout_s.is_some() { "on the held-out segment" } else { "in-sample (not a validation)" }
        );
        if let Some(e) = &id.delay_check {
            let verdict = if e.disagrees(m.model.delay()) {
                "disagrees (see the warning)"
            } else if e.inconclusive() {
                "agrees within its error, which is too large here to resolve 1 ms"
            } else {
                "agrees"
            };
            s += &format!(
                "delay      {} ± {} ms from the phase slope over {}-{} rad/s (no poles or zeros): {verdict}\n",
                num(e.delay * 1e3, 3),
                num(e.sigma * 1e3, 2),
                num(e.band.0, 3),
                num(e.band.1, 4)
            );
        }
        let others: Vec<String> = id
            .candidates
            .iter()
            .skip(1)
            .take(4)
            .map(|c| format!("{}/{} J {}", c.order.poles, c.order.zeros, num(c.cost, 3)))
            .collect();
        if !others.is_empty() {
            s += &format!("orders     chosen by the information criterion over J; next: {}\n", others.join(", "));
        }
    }
    s += &format!("verdict    {verdict}\n");
    for n in notes {
        s += &format!("note       {n}\n");
    }
    for w in warnings {
        s += &format!("warning    {w}\n");
    }
    s += &format!("time       {:.0} ms\n", seconds * 1e3);
    s
}

fn model_file(
    a: &IdentifyArgs,
    id: &Identification,
    m: &attune::ident::Fitted,
    sig: &attune::ident::Signals,
    src: &Source,
    verdict: &str,
    warnings: &[String],
) -> String {
    let list = |v: &[f64]| format!("[{}]", v.iter().map(|x| format!("{x:e}")).collect::<Vec<_>>().join(", "));
    let mut s = format!(
        "# written by tune identify {} from {}\n# normalised torque command -> {} rate (rad/s)\n",
        env!("CARGO_PKG_VERSION"),
        a.log.display(),
        a.axis_name()
    );
    s += &format!("name = {}\n", toml::Value::String(format!("{} (identified)", a.axis_name())));
    s += &format!("axis = \"{}\"\n", a.axis_name());
    // A ULog is PX4's: its torque setpoint is PX4's normalised torque.
    if let Some(n) = src.normalization {
        s += &format!(
            "# the input is {n}'s normalised torque: another autopilot's mixer scales it differently\nnormalization = \"{n}\"\n"
        );
    }
    if src.includes.is_empty() {
        s += "# includes: unknown for this log; if its output is the autopilot's filtered gyro and its input is stamped at the\n\
              # gyro sample, add includes = [\"gyro_filter\", \"sampling\"] so that tune --autopilot does not add them twice\n";
    } else {
        s += &format!(
            "# the logged output and stamps already contain these autopilot elements (tune --autopilot adds the others)\nincludes = [{}]\n",
            src.includes.iter().map(|i| format!("\"{i}\"")).collect::<Vec<_>>().join(", ")
        );
    }
    s += &format!(
        "\n[tf]\nnum = {}\nden = {}\ndelay = {:e}\n",
        list(m.model.num()),
        list(m.model.den()),
        m.model.delay()
    );
    let b = id.band.unwrap_or((0.0, 0.0));
    s += &format!(
        "\n[identification]\nsource = {}\nsignals = [{}]\nsegment_s = [{}, {}]\nband_rad_s = [{}, {}]\nmethod = \"{}\"\norder = \"{}/{}\"\nfit_cost = {}\ncoherence_min = {}\nsample_rate_hz = {}\nvaf_percent = {}\n",
        toml::Value::String(a.log.display().to_string()),
        src.signals.iter().map(|(k, v)| toml::Value::String(format!("{k}: {v}")).to_string()).collect::<Vec<_>>().join(", "),
        sig.t0,
        sig.t0 + sig.duration(),
        b.0,
        b.1,
        id.method.name(),
        m.order.poles,
        m.order.zeros,
        m.cost,
        id.coherence_min.unwrap_or(0.0),
        1.0 / sig.dt,
        id.vaf_percent.unwrap_or(0.0)
    );
    s += &format!("verdict = {}\n", toml::Value::String(verdict.to_string()));
    s += &format!(
        "warnings = [{}]\n",
        warnings.iter().map(|w| toml::Value::String(w.clone()).to_string()).collect::<Vec<_>>().join(", ")
    );
    s
}

fn frd_csv(id: &Identification) -> String {
    let mut s = String::from("# measured by tune identify\nomega_rad_s,mag_db,phase_deg,coherence\n");
    let ph = attune::lti::frd::unwrapped_phase(id.frd.iter().map(|p| &p.g));
    for (p, ph) in id.frd.iter().zip(ph) {
        s += &format!("{},{},{},{}\n", p.omega, 20.0 * p.g.norm().log10(), ph.to_degrees(), p.coherence);
    }
    s
}

fn plot_files(
    dir: &Path,
    id: &Identification,
    log: &Path,
    axis: attune::spec::Axis,
) -> Result<Vec<(PathBuf, Vec<u8>)>> {
    let title = format!("{} axis from {}", axis.name(), log.display());
    let mut figures = vec![(FIGURES[0], attune::plot::ident::bode(id, &title))];
    if !id.validation.is_empty() {
        let what = if id.holdout_s.is_some() { "held-out segment" } else { "the fitted record (nothing held out)" };
        figures.push((FIGURES[1], attune::plot::ident::validation(id, &format!("{title}: {what}"))));
    }
    crate::plots::render_figures(dir, &figures)
}
