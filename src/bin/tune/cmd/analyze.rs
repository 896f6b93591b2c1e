//! `tune analyze`: the report for given gains.
//!
//! `run` only: the configuration is `crate::cli::analyze`.

use crate::cli::analyze::*;
use crate::exit::{worst, Exit};
use crate::plots::PlotDesign;
use crate::report::{Report, ReportSet, Search};
use anyhow::Context as _;
use anyhow::Result;
use attune::tuning::analyze;
use std::time::Instant;

/// Analyses the validated gain sets, writes the report, the export and the figures.
pub fn run(cfg: Config) -> Result<Exit> {
    if let Plants::Family(lf) = &cfg.plants {
        return crate::cmd::robust::analyze_gains(&cfg, lf);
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
        let mut warnings = Report::delay_warnings(&e.problem, a);
        warnings
            .extend(Report::normalization_warning(a, cfg.applied.as_ref().and_then(|ap| ap.normalization_mismatch)));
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
