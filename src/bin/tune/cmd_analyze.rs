//! `tune analyze`: the report for given gains.

use crate::cli::AnalyzeArgs;
use crate::exit::{bad_input, Exit};
use crate::io::read_text;
use crate::report::{Report, Search};
use crate::setup::{build_problem, load_plant, load_requirement, report_format};
use anyhow::Result;
use attune::arch::Arch;
use attune::spec::gains::parse_inline;
use attune::spec::GainsFile;
use attune::tuning::analyze;
use std::path::Path;
use std::time::Instant;

/// Reads `--gains`: a file written by `tune`, or inline values. Returns the gains and the
/// derivative filter the file was tuned with.
pub fn load_gains(
    arg: &str,
    arch: Option<Arch>,
    axis: Option<attune::spec::Axis>,
) -> Result<(attune::arch::Gains, Option<f64>)> {
    let path = Path::new(arg);
    if path.exists() || arg.ends_with(".toml") {
        let text = read_text(path)?;
        let file = GainsFile::parse(&text).map_err(|e| bad_input(format!("{}: {e}", path.display())))?;
        if let Some(a) = arch {
            if a != file.arch {
                return Err(bad_input(format!(
                    "{}: gains are for the {} law but --arch {} was given",
                    path.display(),
                    file.arch.name(),
                    a.name()
                )));
            }
        }
        let g = file.for_axis(axis).map_err(|e| bad_input(format!("{}: {e}", path.display())))?;
        return Ok((g, file.deriv_filter));
    }
    let arch = arch.ok_or_else(|| bad_input("--arch is required with inline --gains"))?;
    let g = parse_inline(arch, arg).map_err(|e| bad_input(format!("--gains: {e}")))?;
    Ok((g, None))
}

pub fn run(args: &AnalyzeArgs) -> Result<Exit> {
    let loaded = load_plant(&args.model)?;
    let (gains, file_filter) = load_gains(&args.gains, args.problem.arch.map(Into::into), loaded.model.axis)?;
    let req_arg = args.problem.req.as_deref().ok_or_else(|| bad_input("--req is required (hbw, lbw or a file)"))?;
    let req = load_requirement(req_arg)?;
    let mut pargs = args.problem.clone();
    if pargs.deriv_filter.is_none() {
        pargs.deriv_filter = file_filter;
    }
    let problem = build_problem(&loaded.plant, gains.arch, &pargs, &req, &args.model)?;
    let t0 = Instant::now();
    let a = analyze(&problem, &gains).map_err(|e| bad_input(format!("{e}")))?;
    let seconds = t0.elapsed().as_secs_f64();
    let warnings = Report::delay_warnings(&problem, &a);
    let report = Report {
        model: &args.model.display().to_string(),
        model_name: loaded.model.name.as_deref(),
        axis: loaded.model.axis,
        requirement: &req,
        problem: &problem,
        analysis: &a,
        search: Search {
            iterations: 0,
            evaluations: 1,
            termination: "none (analysis of given gains)".into(),
            starts: 0,
            seed: None,
            best_start: None,
            feasible_starts: 0,
        },
        seconds,
        warnings,
    };
    crate::io::emit(args.output.output.as_deref(), &report.render(report_format(&args.output)))?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    Ok(if !a.stable || a.jr > 1.0 + 1e-6 {
        Exit::Infeasible
    } else if a.js <= 1.0 {
        Exit::Ok
    } else {
        Exit::NotMet
    })
}
