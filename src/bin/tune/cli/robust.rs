//! `tune --robust` and `tune analyze --robust`: the family of a model file's `[uncertainty]`.
//!
//! The arguments validated into a [`Config`] (files read, outputs checked) before any work.

use crate::cli::autopilot::Applied;
use crate::cli::setup::{
    load_plant, load_requirement, parse_bounds, parse_fix, plant_of, problem_of, setup_of, Loaded,
};
use crate::cli::TuneArgs;
use crate::exit::bad_input;
use crate::io::relative_to;
use anyhow::Result;
use attune::loops::AxisPlant;
use attune::spec::{Requirement, Uncertainty};
use attune::tuning::{Problem, Setup, TuneOptions};
use std::path::{Path, PathBuf};

/// A model file's family, loaded.
pub struct LoadedFamily {
    pub nominal: Loaded,
    pub uncertainty: Uncertainty,
    pub bases: Vec<(String, AxisPlant)>,
}

/// Loads MODEL and the further models of its `[uncertainty]`.
pub fn load_family(path: &Path) -> Result<LoadedFamily> {
    let nominal = load_plant(path)?;
    let uncertainty = nominal.model.uncertainty.clone().ok_or_else(|| {
        bad_input(format!(
            "{}: --robust needs an [uncertainty] table in the model file (gain = [lo, hi], delay = [lo, hi] and/or models = [...])",
            path.display()
        ))
    })?;
    let name =
        |p: &Path| p.file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| p.display().to_string());
    let mut bases = vec![(name(path), nominal.plant.clone())];
    for m in &uncertainty.models {
        let p = relative_to(path, m);
        let model = crate::cli::models::load_model(&p)?;
        if model.uncertainty.is_some() {
            return Err(bad_input(format!(
                "{}: a member model cannot carry its own [uncertainty] (listed in {})",
                p.display(),
                path.display()
            )));
        }
        if uncertainty.delay.is_some() && model.lti().is_err() {
            return Err(bad_input(format!(
                "{}: key `uncertainty.delay`: member {} is measured data, which carry their delay",
                path.display(),
                p.display()
            )));
        }
        let l = plant_of(model, &p)?;
        bases.push((name(&p), l.plant));
    }
    Ok(LoadedFamily { nominal, uncertainty, bases })
}

/// The validated `tune --robust`: the family, its requirement and the search.
pub struct Config {
    pub common: crate::cli::tune::Common,
    pub path: PathBuf,
    pub lf: LoadedFamily,
    pub req: Requirement,
    pub axis: Option<attune::spec::Axis>,
    pub applied: Option<Applied>,
    pub setup: Setup,
    pub problem: Problem,
    pub opts: TuneOptions,
}

/// Validates `tune --robust` and reads the family (no tuning yet).
pub fn config(args: &TuneArgs) -> Result<Config> {
    let common = crate::cli::tune::common(args)?;
    let arch = common.arch;
    let path = args.model.clone().ok_or_else(|| {
        bad_input(
            "--robust tunes one axis: give MODEL (with an [uncertainty] table); tune each axis of a vehicle in turn",
        )
    })?;
    let lf = load_family(&path)?;
    let req_arg = args.problem.req.as_deref().ok_or_else(|| bad_input("--req is required (hbw, lbw or a file)"))?;
    let req = load_requirement(req_arg)?;
    let axis = args.export.axis.map(Into::into).or(lf.nominal.model.axis);
    let mut applied = match &common.ap {
        Some(c) => Some(c.apply(axis, &lf.nominal.model, &path, false)?),
        None => None,
    };
    let setup = setup_of(&lf.nominal.plant, arch, &args.problem, &req, applied.as_ref())?;
    let problem = problem_of(&setup, &path)?;
    let fixed = parse_fix(arch, &args.fix, axis)?;
    let mut bounds = parse_bounds(arch, &args.bound, &fixed, axis)?;
    if let Some(ap) = applied.as_mut() {
        ap.refuse_gain_overrides("tuned (hold one with --fix, bound it with --bound)")?;
        ap.bound_gains(&mut bounds, &fixed, crate::cli::export::torque_scale(lf.nominal.model.input).unwrap_or(1.0));
    }
    let opts =
        TuneOptions { starts: args.search.starts, seed: args.search.seed, fixed, bounds, ..TuneOptions::default() };
    // Everything an export needs is checked before the work.
    if !common.targets.is_empty() {
        if axis.is_none() {
            return Err(bad_input(format!(
                "--emit: the axis of {} is unknown: give --axis or set axis in the model file",
                path.display()
            )));
        }
        crate::cli::export::exportable(arch, lf.nominal.model.input)
            .map_err(|e| bad_input(format!("--emit: {}: {e}", path.display())))?;
    }
    Ok(Config { common, path, lf, req, axis, applied, setup, problem, opts })
}
