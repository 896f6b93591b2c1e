//! `tune`: synthesis of one axis.

use crate::cli::TuneArgs;
use crate::exit::{bad_input, Exit};
use crate::report::{Report, Search};
use crate::setup::{build_problem, load_plant, load_requirement, parse_bounds, parse_fix, report_format};
use anyhow::Result;
use attune::arch::Arch;
use attune::tuning::{tune, TuneOptions};
use std::time::Instant;

pub fn run(args: &TuneArgs) -> Result<Exit> {
    let model_path = args.model.as_ref().ok_or_else(|| bad_input("missing MODEL (see tune --help)"))?;
    let arch: Arch = args.problem.arch.ok_or_else(|| bad_input("--arch is required (cascade or pi)"))?.into();
    let req_arg = args.problem.req.as_deref().ok_or_else(|| bad_input("--req is required (hbw, lbw or a file)"))?;
    let req = load_requirement(req_arg)?;
    let loaded = load_plant(model_path)?;
    let problem = build_problem(&loaded.plant, arch, &args.problem, &req, model_path)?;
    if args.starts == 0 {
        return Err(bad_input("--starts must be at least 1"));
    }
    let fixed = parse_fix(arch, &args.fix)?;
    let bounds = parse_bounds(arch, &args.bound, &fixed)?;
    let opts = TuneOptions { starts: args.starts, seed: args.seed, fixed, bounds, ..TuneOptions::default() };
    let t0 = Instant::now();
    let res = tune(&problem, &opts).map_err(|e| bad_input(format!("{e}")))?;
    let seconds = t0.elapsed().as_secs_f64();
    let best = res
        .starts
        .iter()
        .filter(|s| s.feasible)
        .min_by(|a, b| a.result.js.total_cmp(&b.result.js).then(a.index.cmp(&b.index)));
    let a = &res.analysis;
    let mut warnings = Report::delay_warnings(&problem, a);
    if !res.feasible {
        warnings.push(format!(
            "no start found stabilising gains with J_R <= 1 (best: J_R = {}); widen --bound or relax the requirement",
            crate::fmt::num(a.jr, 6)
        ));
    }
    let report = Report {
        model: &model_path.display().to_string(),
        model_name: loaded.model.name.as_deref(),
        axis: loaded.model.axis,
        requirement: &req,
        problem: &problem,
        analysis: a,
        search: Search {
            iterations: res.iterations,
            evaluations: res.evaluations,
            termination: res.termination.name().to_string(),
            starts: res.starts.len(),
            seed: Some(args.seed),
            best_start: best.map(|s| s.index),
            feasible_starts: res.starts.iter().filter(|s| s.feasible).count(),
        },
        seconds,
        warnings,
    };
    let fmt = report_format(&args.output);
    crate::io::emit(args.output.output.as_deref(), &report.render(fmt))?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    Ok(if !res.feasible {
        Exit::Infeasible
    } else if a.met {
        Exit::Ok
    } else {
        Exit::NotMet
    })
}
