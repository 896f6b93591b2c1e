//! `tune simulate`'s arguments.
//!
//! The arguments, and their validation into a [`Config`] (files read, outputs checked) before any work.

use super::{ArchArg, AutopilotArgs, Format};
use crate::cli::models::load_model;
use crate::exit::{bad, bad_input};
use crate::fmt::num;
use crate::io::read_text;
use anyhow::Context as _;
use anyhow::Result;
use attune::arch::Arch;
use attune::sim::scenario::{build, Options, Scenario};
use attune::sim::{AxisModel, LawGains, SimOptions};
use attune::spec::parse_scenario;
use attune::spec::{Axis, GainsFile};
use clap::Args;
use std::path::Path;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// The rate model used for every axis not given by --roll/--pitch/--yaw.
    #[arg(value_name = "MODEL")]
    pub model: Option<PathBuf>,
    /// Roll rate model.
    #[arg(long, value_name = "MODEL")]
    pub roll: Option<PathBuf>,
    /// Pitch rate model.
    #[arg(long, value_name = "MODEL")]
    pub pitch: Option<PathBuf>,
    /// Yaw rate model.
    #[arg(long, value_name = "MODEL")]
    pub yaw: Option<PathBuf>,
    /// A gains file written by `tune` (one axis: used for all three; or [roll], [pitch], [yaw]).
    #[arg(long, value_name = "FILE")]
    pub gains: PathBuf,
    /// The law (default: the gains file's).
    #[arg(long, value_enum)]
    pub arch: Option<ArchArg>,
    /// step, doublet, sweep, rotation, or a scenario TOML file.
    #[arg(long, default_value = "doublet", value_name = "KIND|FILE")]
    pub scenario: String,
    /// Amplitude of steps, doublets and sweeps (degrees).
    #[arg(long, value_name = "DEG")]
    pub amplitude_deg: Option<f64>,
    /// Axes commanded together, e.g. `roll,pitch` (the paper's 45° flight test).
    #[arg(long, value_name = "AXES", default_value = "pitch")]
    pub axes: String,
    /// Doublet half-period T (s).
    #[arg(long, value_name = "S")]
    pub half_period: Option<f64>,
    /// Sweep start frequency (rad/s).
    #[arg(long, value_name = "RAD_S")]
    pub w1: Option<f64>,
    /// Sweep end frequency (rad/s).
    #[arg(long, value_name = "RAD_S")]
    pub w2: Option<f64>,
    /// Sweep length (s).
    #[arg(long, value_name = "S")]
    pub sweep_length: Option<f64>,
    /// Rotation axis `x,y,z` (body frame; normalised).
    #[arg(long, value_name = "X,Y,Z")]
    pub rotation_axis: Option<String>,
    /// Rotation angle (degrees, up to 180).
    #[arg(long, value_name = "DEG")]
    pub angle_deg: Option<f64>,
    /// Time of the command (s).
    #[arg(long, value_name = "S")]
    pub start: Option<f64>,
    /// Simulation length (s); default from the scenario.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Step of the simulation and rate of the controller (s); default 1 ms, or the autopilot's
    /// rate-loop period with --autopilot.
    #[arg(long, value_name = "S")]
    pub dt: Option<f64>,
    /// Reference filter natural frequency ω_n (rad/s), eqs 50-51.
    #[arg(long, default_value_t = 20.0, value_name = "RAD_S")]
    pub filter_wn: f64,
    /// Reference filter damping ξ.
    #[arg(long, default_value_t = 1.0, value_name = "XI")]
    pub filter_xi: f64,
    /// Saturation of the normalised torque, or `none`.
    #[arg(long, default_value = "1.0", value_name = "SAT|none")]
    pub saturation: String,
    /// Diagonal inertia `Jx,Jy,Jz` (model torque units per rad/s²) to add the gyroscopic
    /// coupling −ω×Jω; off by default.
    #[arg(long, value_name = "JX,JY,JZ")]
    pub inertia: Option<String>,
    /// Feed the filtered reference rate forward in the cascade (eq 34); the paper's tables
    /// use the law without it (eq 18).
    #[arg(long)]
    pub feedforward: bool,
    #[command(flatten)]
    pub ap: AutopilotArgs,
    /// Write the time series as CSV.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Write an SVG of reference, filtered reference and attitude per axis.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Summary format on standard output.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

pub fn triple(flag: &str, s: &str) -> Result<[f64; 3]> {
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
    pub models: [AxisModel; 3],
    pub law: LawGains,
    pub arch: Arch,
    pub k_r: [f64; 3],
    pub scenario: Scenario,
    pub opts: SimOptions,
    /// The autopilot loop simulated (its roll axis names the release).
    pub autopilot: Option<crate::cli::autopilot::Applied>,
    pub output: Option<std::path::PathBuf>,
    pub plot: Option<std::path::PathBuf>,
    pub format: Format,
    /// The scenario as named on the command line, and its axes (figure titles).
    pub scenario_name: String,
    pub axes: String,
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
    let cfg = crate::cli::autopilot::config(&a.ap)?;
    // Models per axis, and the autopilot's loop per axis.
    let mut models = Vec::new();
    let mut applied = Vec::new();
    for (axis, path) in [(Axis::Roll, &a.roll), (Axis::Pitch, &a.pitch), (Axis::Yaw, &a.yaw)] {
        let p = path.as_ref().or(a.model.as_ref()).ok_or_else(|| {
            bad_input(format!("no model for the {} axis: give MODEL (all axes) or --{}", axis.name(), axis.name()))
        })?;
        let m = load_model(p)?;
        if let Some(c) = &cfg {
            let scale = crate::cli::export::torque_scale(m.input).unwrap_or(1.0);
            let ap = c.apply(Some(axis), &m, p, true)?;
            ap.refuse_gain_overrides("read from --gains")?;
            applied.push((ap, scale, m.includes));
        }
        let g = m
            .lti()
            .map_err(|e| bad_input(format!("{}: {e} (the simulation integrates the model in time)", p.display())))?
            .to_tf()
            .with_context(|| bad(p.display()))?;
        // A model normalised for the other autopilot, converted (frame = "quad-x").
        let k = applied.last().and_then(|(ap, _, _)| ap.conversion).unwrap_or(1.0);
        let rate = attune::lti::TransferFunction::new(g.num().iter().map(|x| x * k).collect(), g.den().to_vec())
            .with_context(|| bad(p.display()))?;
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
            sqrt_accel: [applied[0].0.lm.sqrt_accel, applied[1].0.lm.sqrt_accel, applied[2].0.lm.sqrt_accel],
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
