//! `tune analyze`: the report for given gains.
//!
//! The arguments validated into a [`Config`] (files read, outputs checked) before any work.

use crate::cli::autopilot::Applied;
use crate::cli::robust::{load_family, LoadedFamily};
use crate::cli::setup::{load_plant, load_requirement, problem_of, setup_of, Loaded};
use crate::cli::AnalyzeArgs;
use crate::exit::{bad, bad_input};
use crate::io::read_text;
use crate::output::Output;
use crate::plots::Plot;
use anyhow::Context as _;
use anyhow::Result;
use attune::arch::Arch;
use attune::spec::gains::parse_inline;
use attune::spec::{GainsFile, Requirement};
use attune::tuning::Problem;
use std::path::{Path, PathBuf};

/// Reads `--gains`: a file written by `tune`, or inline values. Returns the gains, the
/// derivative filter the file was tuned with and the autopilot loop it names.
pub fn load_gains(
    arg: &str,
    arch: Option<Arch>,
    axis: Option<attune::spec::Axis>,
) -> Result<(attune::arch::Gains, Option<f64>, Option<String>)> {
    let path = Path::new(arg);
    if path.exists() || arg.ends_with(".toml") {
        let text = read_text(path)?;
        let file = GainsFile::parse(&text).with_context(|| bad(path.display()))?;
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
        let g = file.for_axis(axis).with_context(|| bad(path.display()))?;
        return Ok((g, file.deriv_filter, file.autopilot));
    }
    let arch = arch.ok_or_else(|| bad_input("--arch is required with inline --gains"))?;
    let g = parse_inline(arch, arg).with_context(|| bad("--gains"))?;
    Ok((g, None, None))
}

/// One gain set to analyse.
pub struct Entry {
    pub label: String,
    pub gains: attune::arch::Gains,
    /// The model's loop with the entry's derivative filter.
    pub setup: attune::tuning::Setup,
    /// Its problem.
    pub problem: Problem,
}

/// The plant(s) analysed: the model's, or with `--robust` its whole family.
pub enum Plants {
    One(Loaded),
    Family(LoadedFamily),
}

impl Plants {
    pub fn nominal(&self) -> &Loaded {
        match self {
            Plants::One(l) => l,
            Plants::Family(f) => &f.nominal,
        }
    }
}

/// The validated `tune analyze`: the gain sets with their problems, and where results go.
pub struct Config {
    pub model_path: PathBuf,
    pub plants: Plants,
    pub applied: Option<Applied>,
    pub entries: Vec<Entry>,
    pub req: Requirement,
    pub out: Output,
    pub targets: Vec<(crate::cli::export::Format, PathBuf)>,
    pub plot: Option<Plot>,
}

/// Validates the arguments of `tune analyze` and reads its inputs (no analysis yet).
pub fn config(args: &AnalyzeArgs) -> Result<Config> {
    let mut compare = args.compare.clone();
    let model_path = match &args.model {
        Some(m) => m.clone(),
        // `--compare a.toml b.toml model.toml`: the positional was taken by --compare.
        None => compare.pop().ok_or_else(|| bad_input("missing MODEL (see tune analyze --help)"))?,
    };
    {
        let gains = args.gains.as_deref().map(Path::new);
        let req = args.problem.req.as_deref().map(Path::new);
        let mut inputs: Vec<&Path> = vec![model_path.as_path()];
        inputs.extend(gains.into_iter().chain(req).chain(compare.iter().map(|p| p.as_path())));
        inputs.extend(args.problem.lp.ap.params.as_deref());
        let emits = crate::cli::export::targets_unchecked(&args.export)?;
        let mut outputs: Vec<&Path> = args.output.output.as_deref().into_iter().collect();
        outputs.extend(emits.iter().map(|(_, p)| p.as_path()));
        crate::io::check_outputs(
            &outputs,
            args.plot.plot.as_deref().map(|d| (d, &crate::plots::FIGURES[..])),
            &inputs,
        )?;
    }
    let cfg = crate::cli::autopilot::config(&args.problem.lp.ap)?;
    let targets = crate::cli::export::targets(&args.export, cfg.as_ref())?;
    let plot = crate::cli::outputs::plot(&args.plot)?;
    let out = crate::cli::outputs::output(&args.output);
    if args.robust && (!targets.is_empty() || plot.is_some()) {
        return Err(bad_input("--robust reports the family; --emit and --plot work without it"));
    }
    let req_arg = args.problem.req.as_deref().ok_or_else(|| bad_input("--req is required (hbw, lbw or a file)"))?;
    let req = load_requirement(req_arg)?;
    let plants =
        if args.robust { Plants::Family(load_family(&model_path)?) } else { Plants::One(load_plant(&model_path)?) };
    let loaded = plants.nominal();
    let axis = args.export.axis.map(Into::into).or(loaded.model.axis);
    let applied = match &cfg {
        Some(c) => Some(c.apply(axis, &loaded.model, &model_path, false)?),
        None => None,
    };
    let arch_arg: Option<Arch> = args.problem.arch.map(Into::into);
    // The gain sets, each with the derivative filter it was tuned with.
    let mut sets: Vec<(String, attune::arch::Gains, Option<f64>)> = Vec::new();
    if args.gains.is_none() && compare.is_empty() {
        // The vehicle's current gains, from --params.
        let (Some(ap), Some(c)) = (&applied, &cfg) else {
            return Err(bad_input("--gains is required (or --params with --autopilot for the vehicle's own gains)"));
        };
        let (_, file) = c.params.as_ref().ok_or_else(|| bad_input("--gains is required (or --params FILE)"))?;
        let scale = crate::cli::export::torque_scale(loaded.model.input)
            .map_err(anyhow::Error::msg)
            .with_context(|| bad("--params"))?;
        let (gains, missing) = ap.profile.vehicle_gains(file, scale).with_context(|| bad("--params"))?;
        if !missing.is_empty() {
            eprintln!("warning: --params: the file lacks {}; the release defaults are used", missing.join(", "));
        }
        sets.push(("vehicle".into(), gains, None));
    }
    if let (Some(ap), true) = (&applied, args.gains.is_some() || !compare.is_empty()) {
        ap.refuse_gain_overrides("given with --gains")?;
    }
    // A gains file names the loop it was tuned in; analysing it in another is allowed (that is
    // how designs are compared), exporting it from another is not.
    let check_loop = |label: &str, tuned: &Option<String>, is_file: bool| -> Result<()> {
        let here = applied.as_ref().map(|a| a.tag());
        // A gains file that names no loop was tuned in the paper's (a pure derivative, no
        // filters, no sampling): not the loop a parameter file sets.
        if let (true, None, Some(h), false) = (is_file, tuned, &here, targets.is_empty()) {
            return Err(bad_input(format!(
                "--emit: {label} was tuned in the paper's loop (the file names no autopilot), not {h}; tune it with \
                 --autopilot {h} to export it, or give the gains inline (--gains kp=…,ki=…,kd=…,kr=…) if they are \
                 the vehicle's"
            )));
        }
        if tuned.is_some() && *tuned != here {
            let t = tuned.clone().unwrap_or_default();
            if !targets.is_empty() {
                return Err(bad_input(format!(
                    "--emit: {label} was tuned in the {t} loop, not {}; export it from the loop it was tuned in",
                    here.unwrap_or_else(|| "the paper's".into())
                )));
            }
            eprintln!(
                "warning: {label}: tuned in the {t} loop, analysed in {}",
                here.map_or("the paper's loop".to_string(), |h| format!("the {h} loop"))
            );
        }
        Ok(())
    };
    if let Some(g) = &args.gains {
        let (gains, f, tuned) = load_gains(g, arch_arg, loaded.model.axis)?;
        let is_file = Path::new(g).exists();
        let label = if is_file { stem(Path::new(g)) } else { "gains".to_string() };
        check_loop(&label, &tuned, is_file)?;
        sets.push((label, gains, f));
    }
    for path in &compare {
        let (gains, f, tuned) = load_gains(&path.display().to_string(), None, loaded.model.axis)?;
        check_loop(&stem(path), &tuned, true)?;
        sets.push((stem(path), gains, f));
    }
    if sets.len() > 1 && out.format == crate::cli::ReportFormat::Toml {
        return Err(bad_input("--format toml writes one gains file; use text or json with --compare"));
    }
    if !targets.is_empty() && sets.len() > 1 {
        return Err(bad_input("--emit exports one gain set; drop --compare"));
    }
    // --emit needs an exportable law and model (a torque model needs its scale).
    if !targets.is_empty() {
        for (_, g, _) in &sets {
            crate::cli::export::exportable(g.arch, loaded.model.input)
                .map_err(|e| bad_input(format!("--emit: {}: {e}", model_path.display())))?;
        }
    }
    let mut entries = Vec::new();
    for (label, gains, filter) in sets {
        let mut pargs = args.problem.clone();
        match &applied {
            // The profile's D filter is the vehicle's; a gains file tuned with another says so.
            Some(ap) => {
                if let Some(n) = filter.filter(|n| (n - ap.lm.deriv_filter).abs() > 1e-9 * n) {
                    eprintln!(
                        "warning: {label}: tuned with N = {} rad/s; the {} loop's D filter is N = {} rad/s, which is analysed",
                        crate::fmt::num(n, 5),
                        ap.profile.spec.autopilot.display(),
                        crate::fmt::num(ap.lm.deriv_filter, 5)
                    );
                }
            }
            None if pargs.lp.deriv_filter.is_none() => pargs.lp.deriv_filter = filter,
            None => {}
        }
        let setup = setup_of(&loaded.plant, gains.arch, &pargs, &req, applied.as_ref())?;
        let problem = problem_of(&setup, &model_path)?;
        entries.push(Entry { label, gains, setup, problem });
    }
    Ok(Config { model_path, plants, applied, entries, req, out, targets, plot })
}

pub fn stem(p: &Path) -> String {
    p.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| p.display().to_string())
}
