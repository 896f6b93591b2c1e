//! `tune`: synthesis of one axis, or of three.
//!
//! The arguments validated into a [`Config`] (files read, outputs checked) before any work.

use crate::cli::setup::{load_plant, load_requirement, parse_bounds, parse_fix, problem_of, setup_of, Loaded};
use crate::cli::TuneArgs;

use crate::exit::bad_input;
use crate::output::Output;
use crate::plots::Plot;
use anyhow::Result;
use attune::arch::Arch;
use attune::spec::{Axis, Requirement};
use attune::tuning::{Problem, TuneOptions};
use std::path::{Path, PathBuf};

/// One axis to tune.
pub struct Job {
    pub opts: TuneOptions,
    pub axis: Option<Axis>,
    pub model_path: PathBuf,
    pub model_str: String,
    pub loaded: Loaded,
    pub req: Requirement,
    pub problem: Problem,
    /// The autopilot profile the loop is modelled with.
    pub applied: Option<crate::cli::autopilot::Applied>,
}

/// What `tune` and `tune --robust` share, validated before any work: the law, the report, the
/// files to export, the figures and the autopilot options.
pub struct Common {
    pub arch: Arch,
    pub out: Output,
    pub targets: Vec<(crate::cli::export::Format, PathBuf)>,
    pub plot: Option<Plot>,
    pub ap: Option<crate::cli::autopilot::Config>,
    pub seed: u64,
}

/// Validates what `tune` and `tune --robust` share.
pub fn common(args: &TuneArgs) -> Result<Common> {
    let arch: Arch = args.problem.arch.ok_or_else(|| bad_input("--arch is required (cascade or pi)"))?.into();
    let emit_targets = crate::cli::export::targets_unchecked(&args.export)?;
    {
        let mut outputs: Vec<&Path> = emit_targets.iter().map(|(_, p)| p.as_path()).collect();
        outputs.extend(args.output.output.as_deref());
        let mut inputs: Vec<&Path> =
            [&args.model, &args.roll, &args.pitch, &args.yaw].into_iter().flatten().map(|p| p.as_path()).collect();
        let reqs: Vec<PathBuf> =
            [args.problem.req.as_ref(), args.req_roll.as_ref(), args.req_pitch.as_ref(), args.req_yaw.as_ref()]
                .into_iter()
                .flatten()
                .map(PathBuf::from)
                .collect();
        inputs.extend(reqs.iter().map(|p| p.as_path()));
        inputs.extend(args.problem.lp.ap.params.as_deref());
        crate::io::check_outputs(
            &outputs,
            args.plot.plot.as_deref().map(|d| (d, &crate::plots::FIGURES[..])),
            &inputs,
        )?;
    }
    let ap = crate::cli::autopilot::config(&args.problem.lp.ap)?;
    let targets = crate::cli::export::targets(&args.export, ap.as_ref())?;
    if args.search.starts == 0 {
        return Err(bad_input("--starts must be at least 1"));
    }
    let plot = crate::cli::outputs::plot(&args.plot)?;
    Ok(Common { arch, out: crate::cli::outputs::output(&args.output), targets, plot, ap, seed: args.search.seed })
}

/// The validated `tune` (without --robust): every axis's problem, built and checked.
pub struct Config {
    pub common: Common,
    pub jobs: Vec<Job>,
    /// --roll/--pitch/--yaw rather than one MODEL.
    pub multi: bool,
}

/// Validates the arguments of `tune` and reads its inputs (no tuning yet).
pub fn config(args: &TuneArgs) -> Result<Config> {
    let common = common(args)?;
    let arch = common.arch;
    // The axes to tune: one MODEL, or --roll/--pitch/--yaw.
    let mut specs: Vec<(Option<Axis>, PathBuf, Option<&String>)> = Vec::new();
    if let Some(m) = &args.model {
        specs.push((args.export.axis.map(Into::into), m.clone(), None));
    }
    for (axis, path, req) in [
        (Axis::Roll, &args.roll, &args.req_roll),
        (Axis::Pitch, &args.pitch, &args.req_pitch),
        (Axis::Yaw, &args.yaw, &args.req_yaw),
    ] {
        if let Some(p) = path {
            specs.push((Some(axis), p.clone(), req.as_ref()));
        } else if req.is_some() {
            return Err(bad_input(format!("--req-{} given without --{}", axis.name(), axis.name())));
        }
    }
    let multi = args.model.is_none();
    let mut jobs = Vec::new();
    for (axis, path, req_axis) in specs {
        let req_arg = req_axis
            .map(String::as_str)
            .or(args.problem.req.as_deref())
            .ok_or_else(|| bad_input("--req is required (hbw, lbw or a file)"))?;
        let req = load_requirement(req_arg)?;
        let loaded = load_plant(&path)?;
        if let (Some(a), Some(m)) = (axis, loaded.model.axis) {
            if multi && a != m {
                return Err(bad_input(format!(
                    "{}: the model says axis = \"{}\" but was given as --{}",
                    path.display(),
                    m.name(),
                    a.name()
                )));
            }
            if a != m {
                eprintln!(
                    "warning: {}: the model says axis = \"{}\" but --axis {} was given; the export and the report use {}",
                    path.display(),
                    m.name(),
                    a.name(),
                    a.name()
                );
            }
        }
        let mut applied = match &common.ap {
            Some(c) => Some(c.apply(axis.or(loaded.model.axis), &loaded.model, &path, multi)?),
            None => None,
        };
        let problem = problem_of(&setup_of(&loaded.plant, arch, &args.problem, &req, applied.as_ref())?, &path)?;
        let fixed = parse_fix(arch, &args.fix, axis)?;
        let mut bounds = parse_bounds(arch, &args.bound, &fixed, axis)?;
        if let Some(ap) = applied.as_mut() {
            ap.refuse_gain_overrides("tuned (hold one with --fix, bound it with --bound)")?;
            let scale = crate::cli::export::torque_scale(loaded.model.input).unwrap_or(1.0);
            ap.bound_gains(&mut bounds, &fixed, scale);
        }
        let opts =
            TuneOptions { starts: args.search.starts, seed: args.search.seed, fixed, bounds, ..TuneOptions::default() };
        jobs.push(Job {
            opts,
            axis,
            model_str: path.display().to_string(),
            model_path: path,
            loaded,
            req,
            problem,
            applied,
        });
    }
    // --emit needs an exportable law and model, and each axis.
    if !common.targets.is_empty() {
        for j in &jobs {
            crate::cli::export::exportable(arch, j.loaded.model.input)
                .map_err(|e| bad_input(format!("--emit: {}: {e}", j.model_path.display())))?;
        }
        if let Some(j) = jobs.iter().find(|j| j.axis.or(j.loaded.model.axis).is_none()) {
            return Err(bad_input(format!(
                "--emit: the axis of {} is unknown: give --axis or set axis in the model file",
                j.model_path.display()
            )));
        }
    }
    Ok(Config { common, jobs, multi })
}
