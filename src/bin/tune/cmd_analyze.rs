//! `tune analyze`: the report for given gains.

use crate::autopilot::Applied;
use crate::cli::AnalyzeArgs;
use crate::exit::{bad, bad_input, worst, Exit};
use crate::io::read_text;
use crate::output::Output;
use crate::plots::{Plot, PlotDesign};
use crate::report::{Report, ReportSet, Search};
use crate::robust::{load_family, LoadedFamily};
use crate::setup::{load_plant, load_requirement, problem_of, setup_of, Loaded};
use anyhow::Context as _;
use anyhow::Result;
use attune::arch::Arch;
use attune::spec::gains::parse_inline;
use attune::spec::{GainsFile, Requirement};
use attune::tuning::{analyze, Problem};
use std::path::{Path, PathBuf};
use std::time::Instant;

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
    pub targets: Vec<(crate::emit::Format, PathBuf)>,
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
        let emits = crate::emit::targets_unchecked(&args.export)?;
        let mut outputs: Vec<&Path> = args.output.output.as_deref().into_iter().collect();
        outputs.extend(emits.iter().map(|(_, p)| p.as_path()));
        crate::io::check_outputs(
            &outputs,
            args.plot.plot.as_deref().map(|d| (d, &crate::plots::FIGURES[..])),
            &inputs,
        )?;
    }
    let cfg = crate::autopilot::config(&args.problem.lp.ap)?;
    let targets = crate::emit::targets(&args.export, cfg.as_ref())?;
    let plot = crate::plots::config(&args.plot)?;
    let out = Output::new(&args.output);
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
        let scale = crate::emit::torque_scale(loaded.model.input)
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
            crate::emit::exportable(g.arch, loaded.model.input)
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

/// Analyses the validated gain sets, writes the report, the export and the figures.
pub fn run(cfg: Config) -> Result<Exit> {
    if let Plants::Family(lf) = &cfg.plants {
        return crate::robust::analyze_gains(&cfg, lf);
    }
    let loaded = cfg.plants.nominal();
    let model_path = &cfg.model_path;
    let mut analyses = Vec::new();
    let mut status = Exit::Ok;
    for e in &cfg.entries {
        let t0 = Instant::now();
        let a = analyze(&e.problem, &e.gains).with_context(|| model_path.display().to_string())?;
        // The worst status of all designs.
        status = worst(status, crate::exit::exit_of_outcome(a.outcome()));
        analyses.push((a, t0.elapsed().as_secs_f64()));
    }
    let model = model_path.display().to_string();
    let mut set = ReportSet::new(cfg.entries.len() > 1, cfg.out.format);
    let mut warnings_all = Vec::new();
    for (e, (a, seconds)) in cfg.entries.iter().zip(&analyses) {
        let warnings = Report::delay_warnings(&e.problem, a);
        let report = Report {
            model: &model,
            model_name: loaded.model.name.as_deref(),
            axis: loaded.model.axis,
            requirement: &cfg.req,
            problem: &e.problem,
            analysis: a,
            search: Search::analysis(1),
            seconds: *seconds,
            warnings: warnings.clone(),
            notes: loaded.frd.iter().map(|f| f.note()).collect(),
            measured: loaded.frd.as_ref().map(|f| f.json()),
            extra: None,
            autopilot: cfg.applied.as_ref().map(|a| a.section()),
        };
        warnings_all.extend(warnings.into_iter().map(|w| format!("{}: {w}", e.label)));
        set.push(&e.label, &report);
    }
    // Gains that do not stabilise the loop, or violate J_R, are no gains file (exit 3) unless
    // --force, which marks it UNSAFE.
    let unsafe_gains = analyses
        .iter()
        .any(|(a, _)| !matches!(a.outcome(), attune::tuning::Outcome::Met | attune::tuning::Outcome::NotMet));
    cfg.out.write(&set.render()?, unsafe_gains.then_some("the gains are unstable or violate J_R <= 1"))?;
    for w in &warnings_all {
        eprintln!("warning: {w}");
    }
    if let (false, Some(ap)) = (cfg.targets.is_empty(), &cfg.applied) {
        let e = &cfg.entries[0];
        let axes = [crate::emit::ExportAxis {
            axis: ap.profile.axis,
            gains: e.gains,
            problem: &e.problem,
            input: loaded.model.input,
            applied: ap,
            family: None,
        }];
        let header = vec![format!(
            "attune {}: {} gains analysed in the {} loop on {}",
            env!("CARGO_PKG_VERSION"),
            e.label,
            ap.profile.spec.autopilot.display(),
            model_path.display()
        )];
        crate::emit::write(&cfg.targets, &axes, &header, None, cfg.out.force)?.finish(&mut status);
    }
    if let Some(plot) = &cfg.plot {
        let designs: Vec<PlotDesign> = cfg
            .entries
            .iter()
            .map(|e| PlotDesign {
                label: e.label.clone(),
                plant: &e.problem.plant,
                law: e.problem.law,
                gains: e.gains,
                pade: e.problem.pade,
            })
            .collect();
        plot.write(&designs, &cfg.req, "")?;
    }
    Ok(status)
}

fn stem(p: &Path) -> String {
    p.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| p.display().to_string())
}
