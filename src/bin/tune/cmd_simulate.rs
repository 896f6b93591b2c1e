//! `tune simulate`: the nonlinear geometric laws on SO(3).

use crate::cli::{Format, SimulateArgs};
use crate::exit::{bad, bad_input, Exit};
use crate::fmt::num;
use crate::io::{read_text, write_atomic};
use crate::models::load_model;
use anyhow::Context as _;
use anyhow::Result;
use attune::arch::Arch;
use attune::sim::scenario::{build, Options, Scenario};
use attune::sim::{simulate, AxisModel, LawGains, SimOptions};
use attune::spec::parse_scenario;
use attune::spec::{Axis, GainsFile};
use std::path::Path;
use std::time::Instant;

fn triple(flag: &str, s: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|_| bad_input(format!("{flag}: `{x}` is not a number"))))
        .collect::<Result<_>>()?;
    if v.len() != 3 {
        return Err(bad_input(format!("{flag}: expected three comma-separated numbers, got {}", v.len())));
    }
    Ok([v[0], v[1], v[2]])
}

/// The validated `tune simulate`: the three axes' models, the law with its gains, the scenario
/// and the options, all read and checked before the run.
pub struct Config {
    models: [AxisModel; 3],
    law: LawGains,
    arch: Arch,
    k_r: [f64; 3],
    scenario: Scenario,
    opts: SimOptions,
    /// The autopilot loop simulated (its roll axis names the release).
    autopilot: Option<crate::autopilot::Applied>,
    output: Option<std::path::PathBuf>,
    plot: Option<std::path::PathBuf>,
    format: Format,
    /// The scenario as named on the command line, and its axes (figure titles).
    scenario_name: String,
    axes: String,
}

/// Validates the arguments of `tune simulate` and reads its inputs (no simulation yet).
pub fn config(a: &SimulateArgs) -> Result<Config> {
    {
        let mut inputs: Vec<&std::path::Path> =
            [&a.model, &a.roll, &a.pitch, &a.yaw].into_iter().flatten().map(|p| p.as_path()).collect();
        inputs.push(a.gains.as_path());
        inputs.extend(a.ap.params.as_deref());
        // A scenario file is an input too (a built-in scenario's name is not a file).
        let scenario = Path::new(&a.scenario);
        if scenario.exists() {
            inputs.push(scenario);
        }
        // The CSV and the figure: neither may replace an input, nor each other.
        let outputs: Vec<&std::path::Path> = [a.output.as_deref(), a.plot.as_deref()].into_iter().flatten().collect();
        crate::io::check_outputs(&outputs, None, &inputs)?;
    }
    // Every number is finite (a NaN amplitude ran to the end and printed "settled").
    for (name, v) in [
        ("--amplitude-deg", a.amplitude_deg),
        ("--half-period", a.half_period),
        ("--w1", a.w1),
        ("--w2", a.w2),
        ("--sweep-length", a.sweep_length),
        ("--angle-deg", a.angle_deg),
        ("--start", a.start),
        ("--duration", a.duration),
        ("--dt", a.dt),
        ("--filter-wn", Some(a.filter_wn)),
        ("--filter-xi", Some(a.filter_xi)),
    ] {
        if let Some(x) = v.filter(|x| !x.is_finite()) {
            return Err(bad_input(format!("{name}: {x} is not a finite number")));
        }
    }
    let cfg = crate::autopilot::config(&a.ap)?;
    // Models per axis, and the autopilot's loop per axis.
    let mut models = Vec::new();
    let mut applied = Vec::new();
    for (axis, path) in [(Axis::Roll, &a.roll), (Axis::Pitch, &a.pitch), (Axis::Yaw, &a.yaw)] {
        let p = path.as_ref().or(a.model.as_ref()).ok_or_else(|| {
            bad_input(format!("no model for the {} axis: give MODEL (all axes) or --{}", axis.name(), axis.name()))
        })?;
        let m = load_model(p)?;
        if let Some(c) = &cfg {
            let scale = crate::emit::torque_scale(m.input).unwrap_or(1.0);
            let ap = c.apply(Some(axis), &m, p, true)?;
            ap.refuse_gain_overrides("read from --gains")?;
            applied.push((ap, scale, m.includes));
        }
        let g = m
            .lti()
            .map_err(|e| bad_input(format!("{}: {e} (the simulation integrates the model in time)", p.display())))?
            .to_tf()
            .with_context(|| bad(p.display()))?;
        let rate =
            attune::lti::TransferFunction::new(g.num().to_vec(), g.den().to_vec()).with_context(|| bad(p.display()))?;
        let mut delay = g.delay();
        if let Some((ap, _, inc)) = applied.last() {
            delay = ap.autopilot_loop()?.simulation_delay(delay, inc.sampling);
        }
        models.push(AxisModel { rate, delay });
    }
    let dt = match (a.dt, applied.first()) {
        (Some(dt), _) => dt,
        (None, Some((ap, _, _))) => 1.0 / ap.lm.rate_hz,
        (None, None) => 1e-3,
    };
    let axes_models: [AxisModel; 3] = [models[0].clone(), models[1].clone(), models[2].clone()];
    // Gains per axis.
    let text = read_text(&a.gains)?;
    let file = GainsFile::parse(&text).with_context(|| bad(a.gains.display()))?;
    if let Some(arch) = a.arch {
        let arch: Arch = arch.into();
        if arch != file.arch {
            return Err(bad_input(format!(
                "{}: gains are for the {} law, --arch says {}",
                a.gains.display(),
                file.arch.name(),
                arch.name()
            )));
        }
    }
    let here = applied.first().map(|(ap, _, _)| ap.tag());
    if file.autopilot.is_some() && file.autopilot != here {
        eprintln!(
            "warning: {}: tuned in the {} loop, simulated in {}",
            a.gains.display(),
            file.autopilot.clone().unwrap_or_default(),
            here.map_or("the paper's law (give --autopilot to simulate that loop)".to_string(), |h| format!(
                "the {h} loop"
            ))
        );
    }
    let per: Vec<attune::arch::Gains> = Axis::ALL
        .iter()
        .map(|ax| file.for_axis(Some(*ax)).with_context(|| bad(a.gains.display())))
        .collect::<Result<_>>()?;
    let kt = [per[0].kr(), per[1].kr(), per[2].kr()];
    let k_r = attune::tuning::axes::k_r(kt).with_context(|| bad(a.gains.display()))?;
    let col = |i: usize| [per[0].values[i], per[1].values[i], per[2].values[i]];
    let law = match file.arch {
        Arch::Cascade => LawGains::Cascade {
            k_r,
            kp: col(0),
            ki: col(1),
            kd: col(2),
            n: file.deriv_filter,
            feedforward: a.feedforward,
        },
        Arch::Pi => {
            if a.feedforward {
                return Err(bad_input("--feedforward applies to the cascade (the PI-like law always uses ω_d)"));
            }
            LawGains::Pi { k_r, kw: col(1), ki: col(2), kwi: col(3) }
        }
    };
    // Scenario.
    let (scenario, file_duration) = if Path::new(&a.scenario).exists() || a.scenario.ends_with(".toml") {
        let p = Path::new(&a.scenario);
        parse_scenario(&read_text(p)?).with_context(|| bad(p.display()))?
    } else {
        let axes = a
            .axes
            .split(',')
            .map(|s| match s.trim() {
                "roll" => Ok(0),
                "pitch" => Ok(1),
                "yaw" => Ok(2),
                other => Err(bad_input(format!("--axes: unknown axis `{other}` (roll, pitch, yaw)"))),
            })
            .collect::<Result<Vec<usize>>>()?;
        let opts = Options {
            kind: a.scenario.clone(),
            amplitude_deg: a.amplitude_deg,
            axes,
            half_period: a.half_period,
            w1: a.w1,
            w2: a.w2,
            length: a.sweep_length,
            axis: a.rotation_axis.as_deref().map(|s| triple("--rotation-axis", s)).transpose()?,
            angle_deg: a.angle_deg,
            start: a.start,
        };
        (build(&opts).with_context(|| bad("--scenario"))?, None)
    };
    let saturation = match a.saturation.as_str() {
        "none" => None,
        s => {
            let v: f64 = s.parse().map_err(|_| bad_input(format!("--saturation: `{s}` is not a number or `none`")))?;
            if !(v > 0.0 && v.is_finite()) {
                return Err(bad_input(format!("--saturation: {v} must be > 0")));
            }
            Some(v)
        }
    };
    let inertia = a.inertia.as_deref().map(|s| triple("--inertia", s)).transpose()?;
    if let Some(j) = inertia {
        if j.iter().any(|&x| !(x > 0.0 && x.is_finite())) {
            return Err(bad_input("--inertia: every entry must be > 0"));
        }
    }
    let duration = a.duration.or(file_duration).unwrap_or_else(|| scenario.default_duration());
    let autopilot = if applied.is_empty() {
        None
    } else {
        if file.arch != Arch::Cascade {
            return Err(bad_input(
                "--autopilot: the autopilots run the cascade law; these gains are for the PI-like law",
            ));
        }
        let rate_hz = applied[0].0.lm.rate_hz;
        if (dt * rate_hz - 1.0).abs() > 1e-9 {
            eprintln!(
                "warning: --dt {dt} s is not the autopilot's rate-loop period ({} s): the hold is simulated at --dt",
                num(1.0 / rate_hz, 6)
            );
        }
        let every = applied[0].0.lm.attitude_hz.map_or(1, |h| ((1.0 / h) / dt).round().max(1.0) as usize);
        let el = |i: usize| applied[i].0.lm.elements;
        Some(attune::sim::SimAutopilot {
            elements: [el(0), el(1), el(2)],
            deriv_filter: [applied[0].0.lm.deriv_filter, applied[1].0.lm.deriv_filter, applied[2].0.lm.deriv_filter],
            rate_limit: [applied[0].0.lm.rate_limit, applied[1].0.lm.rate_limit, applied[2].0.lm.rate_limit],
            integrator_limit: [0, 1, 2].map(|i| applied[i].0.lm.integrator_limit.map(|l| l * applied[i].1)),
            attitude_every: every,
        })
    };
    let opts =
        SimOptions { dt, duration, filter_wn: a.filter_wn, filter_xi: a.filter_xi, saturation, inertia, autopilot };
    Ok(Config {
        models: axes_models,
        law,
        arch: file.arch,
        k_r,
        scenario,
        opts,
        autopilot: applied.into_iter().next().map(|(ap, _, _)| ap),
        output: a.output.clone(),
        plot: a.plot.clone(),
        format: a.format,
        scenario_name: a.scenario.clone(),
        axes: a.axes.clone(),
    })
}

/// Runs the validated simulation and writes the CSV, the figure and the summary.
pub fn run(c: Config) -> Result<Exit> {
    let (dt, duration) = (c.opts.dt, c.opts.duration);
    let t0 = Instant::now();
    let r = simulate(&c.models, c.law, &c.scenario, &c.opts)?;
    let seconds = t0.elapsed().as_secs_f64();
    if let Some(path) = &c.output {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record([
            "t_s",
            "ref_roll_deg",
            "ref_pitch_deg",
            "ref_yaw_deg",
            "filt_roll_deg",
            "filt_pitch_deg",
            "filt_yaw_deg",
            "roll_deg",
            "pitch_deg",
            "yaw_deg",
            "p_rad_s",
            "q_rad_s",
            "r_rad_s",
            "tau_roll",
            "tau_pitch",
            "tau_yaw",
            "saturated",
        ])?;
        for s in &r.samples {
            let d = |x: f64| format!("{:.6}", x.to_degrees());
            let mut row = vec![format!("{:.4}", s.t)];
            row.extend(s.reference.iter().map(|&x| d(x)));
            row.extend(s.filtered.iter().map(|&x| d(x)));
            row.extend(s.attitude.iter().map(|&x| d(x)));
            row.extend(s.rate.iter().map(|x| format!("{x:.6}")));
            row.extend(s.torque.iter().map(|x| format!("{x:.6}")));
            row.push(if s.saturated { "1".into() } else { "0".into() });
            w.write_record(&row)?;
        }
        let bytes = w.into_inner()?;
        write_atomic(path, &bytes)?;
    }
    if let Some(path) = &c.plot {
        let title = format!(
            "{} law, scenario {} ({}), reference filter ω_n = {} rad/s, ξ = {}",
            c.arch.name(),
            c.scenario_name,
            c.axes,
            c.opts.filter_wn,
            c.opts.filter_xi
        );
        let svg = attune::plot::render_svg(&attune::plot::time::simulation(&r, &title))?;
        write_atomic(path, svg.as_bytes())?;
    }
    let names = ["roll", "pitch", "yaw"];
    match c.format {
        Format::Json => {
            let axes: serde_json::Map<String, serde_json::Value> = names
                .iter()
                .zip(r.axes.iter())
                .map(|(n, s)| (n.to_string(), serde_json::to_value(s).expect("serialisable")))
                .collect();
            let v = serde_json::json!({
                "arch": c.arch.name(),
                "k_r": c.k_r,
                "axes": axes,
                "final_error_deg": r.final_error_deg,
                "settling_time_s": r.settling_time_s,
                "diverged_at_s": r.diverged_at_s,
                "max_orthonormality_error": r.max_orthonormality_error,
                "max_det_error": r.max_det_error,
                "saturated_fraction": r.saturated_fraction,
                "rate_limited_fraction": r.rate_limited_fraction,
                "autopilot": c.autopilot.as_ref().map(|ap| format!("{} {}", ap.profile.spec.autopilot.name(), ap.profile.spec.version)),
                "samples": r.samples.len(),
                "seconds": seconds,
            });
            crate::io::emit(None, &(serde_json::to_string_pretty(&v)? + "\n"))?;
        }
        Format::Text => {
            let commanded_rotation = matches!(c.scenario, Scenario::Step { .. } | Scenario::Rotation { .. });
            let mut s = format!(
                "{} law, K_R = ({}, {}, {}), {} samples at {} s, {} s of simulated time in {:.0} ms\n",
                c.arch.name(),
                num(c.k_r[0], 5),
                num(c.k_r[1], 5),
                num(c.k_r[2], 5),
                r.samples.len(),
                dt,
                duration,
                seconds * 1e3
            );
            s += "axis   commanded  rise (s)  overshoot (%)  settling (s)  RMS error (deg)  end ratio\n";
            let o = |x: Option<f64>, d: usize| x.map_or("-".to_string(), |v| num(v, d));
            for (n, ax) in names.iter().zip(r.axes.iter()) {
                s += &format!(
                    "{n:<6} {:<10} {:<9} {:<14} {:<13} {:<16} {}\n",
                    if ax.commanded { "yes" } else { "no" },
                    o(ax.rise_time_s, 3),
                    o(ax.overshoot_pct, 3),
                    o(ax.settling_time_s, 3),
                    num(ax.rms_error_deg, 3),
                    o(ax.end_amplitude_ratio, 3)
                );
            }
            s += &format!(
                "final attitude error {}°{}; torque saturated {:.1}% of the time; max ‖RᵀR − I‖ = {:.1e}\n",
                num(r.final_error_deg, 3),
                match (r.diverged_at_s, r.settling_time_s) {
                    (Some(t), _) => format!(", DIVERGED at {} s (the simulation stopped there)", num(t, 3)),
                    (None, Some(t)) => format!(", settled (2 %) after {} s", num(t, 3)),
                    (None, None) if commanded_rotation => ", not settled within the run".to_string(),
                    (None, None) => String::new(),
                },
                100.0 * r.saturated_fraction,
                r.max_orthonormality_error
            );
            if let Some(ap) = &c.autopilot {
                s += &format!(
                    "{} {} loop: rate setpoint limited {:.1}% of the time\n",
                    ap.profile.spec.autopilot.display(),
                    ap.profile.spec.version,
                    100.0 * r.rate_limited_fraction
                );
            }
            crate::io::emit(None, &s)?;
        }
    }
    if let Some(t) = r.diverged_at_s {
        eprintln!("error: the simulation diverged at {} s: these gains do not stabilise the vehicle", num(t, 3));
        return Ok(Exit::Infeasible);
    }
    Ok(Exit::Ok)
}
