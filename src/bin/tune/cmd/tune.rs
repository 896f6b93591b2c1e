//! `tune`: synthesis of one axis, or of three.
//!
//! `run` only: the configuration is `crate::cli::tune`.

use crate::cli::tune::*;
use crate::emit::{self, ExportAxis};
use crate::exit::{worst, Exit};
use crate::plots::PlotDesign;
use crate::report::{Report, Search};
use anyhow::Context as _;
use anyhow::Result;
use attune::spec::Axis;
use attune::tuning::{Problem, TuneResult};
use rayon::prelude::*;
use std::time::Instant;

/// Its outcome.
struct Done {
    res: TuneResult,
    /// The problem at the Padé order actually used, when the exact-delay check raised it.
    problem: Option<Problem>,
    seconds: f64,
}

fn exit_of(res: &TuneResult) -> Exit {
    crate::exit::exit_of_outcome(res.outcome())
}

fn report<'a>(job: &'a Job, done: &'a Done, seed: u64) -> Report<'a> {
    let res = &done.res;
    let a = &res.analysis;
    let problem = done.problem.as_ref().unwrap_or(&job.problem);
    let mut warnings = Report::delay_warnings(problem, a);
    warnings.extend(Report::normalization_warning(a, job.applied.as_ref().and_then(|ap| ap.normalization_mismatch)));
    if problem.pade != job.problem.pade {
        warnings.push(format!(
            "the Padé order was raised from {} to {} so that the constraints hold with the exact delay",
            job.problem.pade, problem.pade
        ));
    }
    if res.wr_factor != 1.0 {
        warnings.push(format!(
            "tuned with W_R scaled by {} so that J_R <= 1 holds in the loop as the autopilot samples it (the \
             continuous loop's J_R is then below 1)",
            crate::fmt::num(res.wr_factor, 5)
        ));
    }
    if !res.feasible {
        warnings.push(format!(
            "no start found stabilising gains with J_R <= 1 (best: J_R = {}); widen --bound or relax the requirement",
            crate::fmt::num(a.jr, 6)
        ));
    }
    Report {
        model: &job.model_str,
        model_name: job.loaded.model.name.as_deref(),
        axis: job.axis.or(job.loaded.model.axis),
        requirement: &job.req,
        problem,
        analysis: a,
        search: Search {
            iterations: res.iterations,
            evaluations: res.evaluations,
            termination: res.termination.name().to_string(),
            starts: res.starts.len(),
            seed: Some(seed),
            best_start: res.best_start,
            feasible_starts: res.feasible_starts,
        },
        seconds: done.seconds,
        warnings,
        notes: job.loaded.frd.iter().map(|f| f.note()).collect(),
        measured: job.loaded.frd.as_ref().map(|f| f.json()),
        extra: None,
        autopilot: job.applied.as_ref().map(|a| a.section()),
    }
}

/// Tunes the validated axes, writes the report, the exports and the figures.
pub fn run(cfg: Config) -> Result<Exit> {
    let Config { common, jobs, multi } = cfg;
    let arch = common.arch;
    // Axes are independent: tune them in parallel (each result is the same as alone).
    let results: Vec<Result<Done>> = jobs
        .par_iter()
        .map(|j| {
            let t0 = Instant::now();
            let (problem, res) = attune::tuning::tune::tune_exact_delay(&j.problem, &j.opts)
                .with_context(|| j.model_path.display().to_string())?;
            Ok(Done { res, problem, seconds: t0.elapsed().as_secs_f64() })
        })
        .collect();
    let done: Vec<Done> = results.into_iter().collect::<Result<_>>()?;
    let fmt = common.out.format;
    let mut status = Exit::Ok;
    for d in &done {
        status = worst(status, exit_of(&d.res));
    }
    let reports: Vec<Report> = jobs.iter().zip(&done).map(|(j, d)| report(j, d, common.seed)).collect();
    // The law's K_R from the three K̃_R (inverse of eq 25).
    let mut k_r = None;
    if multi && jobs.len() == 3 {
        let kt = [done[0].res.analysis.gains.kr(), done[1].res.analysis.gains.kr(), done[2].res.analysis.gains.kr()];
        match attune::tuning::axes::k_r(kt) {
            Ok(k) => k_r = Some(k),
            Err(e) => {
                for r in &reports {
                    eprint!("{}", r.text());
                }
                // Bounds that steer a retune to the nearest feasible triple.
                let near = attune::tuning::axes::nearest_feasible(kt, 0.05);
                let hints: Vec<String> = Axis::ALL
                    .iter()
                    .zip(kt.iter().zip(near))
                    .filter(|(_, (a, b))| (*a - b).abs() > 1e-9 * a.abs())
                    .map(|(ax, (a, b))| {
                        if b < *a {
                            format!("--bound {}.kr=1e-6:{}", ax.name(), crate::fmt::num(b, 4))
                        } else {
                            format!("--bound {}.kr={}:1e6", ax.name(), crate::fmt::num(b, 4))
                        }
                    })
                    .collect();
                let msg = format!("{e}; retune with {}", hints.join(" "));
                return Err(crate::exit::CliError { exit: Exit::Infeasible, message: msg }.into());
            }
        }
    }
    let text = if multi { multi_output(&jobs, &done, &reports, k_r, fmt) } else { reports[0].render(fmt) };
    // The export first: a refused parameter file refuses the report file too (nothing is
    // written on exit 3 unless --force).
    let mut export_refused = false;
    if !common.targets.is_empty() {
        let mut axes = Vec::new();
        for (j, d) in jobs.iter().zip(&done) {
            let ap = j.applied.as_ref().expect("--emit is validated to need --autopilot");
            axes.push(ExportAxis {
                axis: ap.profile.axis,
                gains: d.res.analysis.gains,
                problem: d.problem.as_ref().unwrap_or(&j.problem),
                input: j.loaded.model.input,
                applied: ap,
                family: None,
            });
        }
        let header = vec![format!(
            "attune {}: {} law tuned in the {} loop, requirement(s) {}; model(s) {}",
            env!("CARGO_PKG_VERSION"),
            arch.name(),
            axes[0].applied.profile.spec.autopilot.display(),
            jobs.iter().map(|j| j.req.name.clone()).collect::<Vec<_>>().join(", "),
            jobs.iter().map(|j| j.model_path.display().to_string()).collect::<Vec<_>>().join(", ")
        )];
        let design_unsafe = (status == Exit::Infeasible).then_some("no feasible stabilising design was found");
        let written = emit::write(&common.targets, &axes, &header, design_unsafe, common.out.force)?;
        written.finish(&mut status);
        export_refused = written.refused;
    }
    // No file for a design that found no feasible stabilising gains, or whose export was
    // refused, unless --force: then the file says so.
    let unsafe_run = status == Exit::Infeasible;
    let why = if export_refused {
        Some("the parameter file was refused: the design as it will fly is unsafe")
    } else {
        unsafe_run.then_some("no feasible stabilising design was found")
    };
    common.out.write(&text, why)?;
    // The report went to a file: an unmet requirement is still said where the user looks.
    if let (false, Some(p)) = (unsafe_run, common.out.file()) {
        for (j, d) in jobs.iter().zip(&done).filter(|(_, d)| !d.res.analysis.met) {
            eprintln!(
                "warning: {}: requirement NOT met (J_S = {}, J_R = {}); the report is in {}",
                j.model_path.display(),
                crate::fmt::num(d.res.analysis.js, 6),
                crate::fmt::num(d.res.analysis.jr, 6),
                p.display()
            );
        }
    }
    for r in &reports {
        for w in &r.warnings {
            eprintln!("warning: {}{w}", r.axis.map(|a| format!("{}: ", a.name())).unwrap_or_default());
        }
    }
    if let Some(plot) = &common.plot {
        let designs: Vec<PlotDesign> = jobs
            .iter()
            .zip(&done)
            .map(|(j, d)| PlotDesign {
                label: match j.axis {
                    Some(a) if multi => format!("{} {} {}", a.name(), arch.name(), j.req.name),
                    _ => format!("{} {}", arch.name(), j.req.name),
                },
                plant: &j.problem.plant,
                law: j.problem.law,
                gains: d.res.analysis.gains,
                pade: j.problem.pade,
            })
            .collect();
        plot.write(&designs, &jobs[0].req, "")?;
    }
    Ok(status)
}

fn multi_output(
    jobs: &[Job],
    done: &[Done],
    reports: &[Report],
    k_r: Option<[f64; 3]>,
    fmt: crate::cli::ReportFormat,
) -> String {
    use crate::cli::ReportFormat;
    match fmt {
        ReportFormat::Text => {
            let mut s = String::new();
            for r in reports {
                s += &format!("== {}\n{}\n", r.axis.map_or("axis", |a| a.name()), r.text());
            }
            if let Some(k) = k_r {
                s += &format!(
                    "K_R of the law (inverse of eq 25): roll {}, pitch {}, yaw {}\n",
                    crate::fmt::num(k[0], 6),
                    crate::fmt::num(k[1], 6),
                    crate::fmt::num(k[2], 6)
                );
            }
            s
        }
        ReportFormat::Json => {
            let mut axes = serde_json::Map::new();
            for r in reports {
                axes.insert(r.axis.map_or("axis", |a| a.name()).to_string(), r.json());
            }
            let v = serde_json::json!({
                "arch": jobs[0].problem.law.arch.name(),
                "axes": axes,
                "k_r": k_r,
                "seconds": done.iter().map(|d| d.seconds).fold(0.0, f64::max),
            });
            serde_json::to_string_pretty(&v).expect("serialisable") + "\n"
        }
        ReportFormat::Toml => {
            let axes: Vec<(Axis, attune::arch::Gains)> =
                jobs.iter().zip(done).filter_map(|(j, d)| j.axis.map(|a| (a, d.res.analysis.gains))).collect();
            let header = attune::spec::GainsHeader {
                model: None,
                requirement: Some(jobs.iter().map(|j| j.req.name.clone()).collect::<Vec<_>>().join(",")),
                axis: None,
                autopilot: jobs[0].applied.as_ref().map(|a| a.tag()),
                report: reports
                    .iter()
                    .flat_map(|r| {
                        let a = r.axis.map_or("axis", |x| x.name());
                        [
                            (format!("{a}_js"), toml::Value::Float(r.analysis.js)),
                            (format!("{a}_jr"), toml::Value::Float(r.analysis.jr)),
                        ]
                    })
                    .collect(),
            };
            attune::spec::gains::write_axes(
                jobs[0].problem.law.arch,
                jobs[0].problem.law.deriv_filter,
                &axes,
                k_r,
                &header,
            )
        }
    }
}
