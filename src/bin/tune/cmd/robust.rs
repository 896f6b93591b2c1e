//! `tune --robust` and `tune analyze --robust`: the family of a model file's `[uncertainty]`.
//!
//! `run` only: the configuration is `crate::cli::robust`.

use crate::cli::robust::*;
use crate::exit::{exit_of_outcome, worst, Exit};
use crate::fmt::num;
use crate::report::{Extra, Report, ReportSet, Search};
use anyhow::Context as _;
use anyhow::Result;
use attune::arch::Gains;
use attune::loops::AxisPlant;
use attune::spec::Requirement;
use attune::tuning::family::Family;
use attune::tuning::robust::{
    dense_check, member_reports, robust_outcome, tune_robust, worst_of, DenseCheck, MemberReport,
};
use attune::tuning::Outcome;
use attune::tuning::{analyze, Setup};
use serde_json::json;
use std::time::Instant;

fn family<'a>(lf: &'a LoadedFamily, setup: &Setup) -> Family<'a> {
    Family { bases: &lf.bases, ranges: lf.uncertainty.ranges(), setup: setup.clone() }
}

fn describe(lf: &LoadedFamily, n_members: usize) -> String {
    let u = &lf.uncertainty;
    let mut parts = Vec::new();
    if let Some((a, b)) = u.gain {
        parts.push(format!("gain {}–{}", attune::fmt_short(a, 4), attune::fmt_short(b, 4)));
    }
    if let Some((a, b)) = u.delay {
        parts.push(format!("delay {}–{} ms", attune::fmt_short(a * 1e3, 4), attune::fmt_short(b * 1e3, 4)));
    }
    let grid =
        if parts.is_empty() { String::new() } else { format!(", {} at {} points each", parts.join(" × "), u.samples) };
    let models = if u.models.is_empty() { String::new() } else { format!(", models {}", u.models.join(", ")) };
    format!("{n_members} members (nominal{models}{grid})")
}

fn table(members: &[MemberReport]) -> String {
    let w = members.iter().map(|m| m.label.chars().count()).max().unwrap_or(6).max(6);
    let mut s = format!("  {:w$}  {:>9}  {:>9}  {:>9}  {:>9}\n", "member", "J_S", "J_R", "ω_DRB", "ω_T");
    let bw = |x: Option<f64>| x.map_or("none".to_string(), |v| num(v, 4));
    for m in members {
        let mark = match (m.active_js, m.active_jr) {
            (true, true) => "  ← worst J_S, J_R",
            (true, false) => "  ← worst J_S",
            (false, true) => "  ← worst J_R",
            _ => "",
        };
        s += &format!(
            "  {:w$}  {:>9}  {:>9}  {:>9}  {:>9}{mark}\n",
            m.label,
            if m.stable { num(m.js, 5) } else { "unstable".into() },
            if m.stable { num(m.jr, 5) } else { "-".into() },
            bw(m.drb_rad_s),
            bw(m.omega_t_rad_s)
        );
    }
    s
}

/// The robust section of a report.
fn extra(
    lf: &LoadedFamily,
    members: &[MemberReport],
    check: &DenseCheck,
    rounds: usize,
    added: &[String],
    disk_alpha_min: Option<f64>,
) -> Extra {
    let (js, jr) = worst_of(members);
    // With a disk-margin requirement the checks' constraint is max(J_R, J_D), J_D = α_min/α.
    let c = if disk_alpha_min.is_some() { "max(J_R, J_D)" } else { "J_R" };
    let outcome = robust_outcome(members, check);
    let met = outcome == Outcome::Met;
    let who = |f: fn(&MemberReport) -> bool| members.iter().find(|m| f(m)).map_or("", |m| m.label.as_str()).to_string();
    let (ws, wr) = (who(|m| m.active_js), who(|m| m.active_jr));
    let mut text = format!(
        "robust     {}: worst J_S {} ({ws}), worst J_R {} ({wr})\n",
        describe(lf, members.len()),
        num(js, 6),
        num(jr, 6)
    );
    text += &table(members);
    text += &format!(
        "re-check   {} members ({} points per range) and the range search: worst J_S {} ({}), worst {c} {} ({}), {}\n",
        check.members,
        lf.uncertainty.check_samples,
        num(check.worst_js, 6),
        check.worst_js_member,
        num(check.worst_jr, 6),
        check.worst_jr_member,
        if check.all_stable { "all stable" } else { "SOME UNSTABLE" }
    );
    if let Some(r) = &check.search {
        let holds = r.all_stable && r.worst_jr <= 1.0 + attune::tuning::FEAS_TOL;
        text += &format!(
            "ranges     {}: worst J_S {} ({}), worst {c} {} ({}); by compass searches over the continuous ranges \
             from {} starts (every corner and the grid's worst points), {} evaluations; each figure the worst of the \
             Padé model's, the exact delay's{}\n",
            if holds {
                format!("{c} <= 1 certified over the ranges")
            } else {
                format!("{c} <= 1 NOT certified over the ranges")
            },
            num(r.worst_js, 6),
            r.worst_js_member,
            num(r.worst_jr, 6),
            r.worst_jr_member,
            r.starts,
            r.evaluations,
            if r.sampled { " and the sampled loop's" } else { "" }
        );
    }
    // The synthesis uses the Padé delay; say where the exact delay tells otherwise.
    let rel = |a: f64, b: f64| if a.is_finite() && b.is_finite() { (a - b).abs() / b.abs().max(1e-300) } else { 0.0 };
    for m in members {
        for (name, v, e) in [("J_S", m.js, m.js_exact), ("J_R", m.jr, m.jr_exact)] {
            if rel(v, e) > 1e-3 {
                text += &format!(
                    "warning    member {}: {name} is {} with the Padé delay but {} with the exact delay; consider a higher --pade\n",
                    m.label,
                    num(v, 6),
                    num(e, 6)
                );
            }
        }
    }
    if !added.is_empty() {
        text +=
            &format!("           the re-check added {} to the synthesis family ({rounds} rounds)\n", added.join("; "));
    }
    let low_disk = members
        .iter()
        .filter(|m| m.stable)
        .min_by(|a, b| a.disk_alpha.unwrap_or(0.0).total_cmp(&b.disk_alpha.unwrap_or(0.0)));
    if let (Some(a_min), Some(m)) = (disk_alpha_min, low_disk) {
        text += &format!(
            "disk       smallest member disk margin α = {} ({}), required {}\n",
            m.disk_alpha.map_or("none".into(), |d| num(d, 4)),
            m.label,
            num(a_min, 4)
        );
    }
    let status = match outcome {
        Outcome::Met => {
            "robust requirement met on every member (worst J_S <= 1, worst J_R <= 1, all stable)".to_string()
        }
        Outcome::Unstable => "robust requirement NOT met: some member is unstable".to_string(),
        Outcome::Infeasible => match members.iter().find(|m| !m.disk_ok) {
            Some(m) => format!(
                "robust requirement NOT met: member {} has disk margin α = {} below the required {}",
                m.label,
                m.disk_alpha.map_or("none".into(), |d| num(d, 4)),
                num(disk_alpha_min.unwrap_or(0.0), 4)
            ),
            None => format!("robust requirement NOT met: worst {c} = {} > 1", num(jr.max(check.worst_jr), 6)),
        },
        Outcome::NotMet => format!("robust requirement NOT met: worst J_S = {} > 1", num(js.max(check.worst_js), 6)),
    };
    text += &format!("robust     {status}\n");
    // serde_json writes an unstable member's infinite norms as null.
    let json = json!({
        "members": members,
        "worst_js": js,
        "worst_jr": jr,
        "check": check,
        "rounds": rounds,
        "added": added,
        "met": met,
    });
    let mut toml = Vec::new();
    for (k, v) in [
        ("robust_worst_js", js),
        ("robust_worst_jr", jr),
        ("robust_check_worst_js", check.worst_js),
        ("robust_check_worst_jr", check.worst_jr),
    ] {
        if v.is_finite() {
            toml.push((k.to_string(), toml::Value::Float(v)));
        }
    }
    toml.push(("robust_members".into(), toml::Value::Integer(members.len() as i64)));
    toml.push(("robust_met".into(), toml::Value::Boolean(met)));
    Extra { text, json_key: "robust", json, toml }
}

/// `tune --robust`: one gain set for the family.
pub fn run(cfg: Config) -> Result<Exit> {
    let Config { common, path, lf, req, axis, applied, setup, problem, opts } = cfg;
    let path = path.as_path();
    let fam = family(&lf, &setup);
    let t0 = Instant::now();
    let res = tune_robust(&fam, &opts).with_context(|| path.display().to_string())?;
    let seconds = t0.elapsed().as_secs_f64();
    let a = analyze(&problem, &res.gains).with_context(|| path.display().to_string())?;
    let model_str = path.display().to_string();
    let mut warnings = Report::delay_warnings(&problem, &a);
    warnings.extend(Report::normalization_warning(&a, applied.as_ref().and_then(|ap| ap.normalization_mismatch)));
    if res.pade != problem.pade {
        warnings.push(format!(
            "the family's Padé order was raised from {} to {} so that J_R <= 1 holds with the exact delay over the ranges",
            problem.pade, res.pade
        ));
    }
    if res.wr_factor != 1.0 {
        warnings.push(format!(
            "tuned with W_R scaled by {} so that J_R <= 1 holds over the family in the loop as the autopilot samples \
             it (the continuous loops' J_R is then below 1)",
            num(res.wr_factor, 5)
        ));
    }
    if !res.feasible {
        warnings.push(format!(
            "no start found gains that keep every member stable with J_R <= 1 (best worst case: J_R = {})",
            num(res.worst_jr, 6)
        ));
    }
    let report = Report {
        model: &model_str,
        model_name: lf.nominal.model.name.as_deref(),
        axis,
        requirement: &req,
        problem: &problem,
        analysis: &a,
        search: Search {
            iterations: res.iterations,
            evaluations: res.evaluations,
            termination: res.termination.name().to_string(),
            starts: opts.starts,
            seed: Some(common.seed),
            best_start: Some(res.best_start),
            feasible_starts: res.feasible_starts,
        },
        seconds,
        warnings,
        notes: lf.nominal.frd.iter().map(|f| f.note()).collect(),
        measured: lf.nominal.frd.as_ref().map(|f| f.json()),
        extra: Some(extra(&lf, &res.members, &res.check, res.rounds, &res.added, req.disk_alpha_min)),
        autopilot: applied.as_ref().map(|a| a.section()),
    };
    // Infeasible when any member, of the synthesis family or of the re-check, violates J_R or
    // stability (as `tune analyze --robust` decides).
    let outcome = res.outcome();
    let feasible = res.feasible && matches!(outcome, Outcome::Met | Outcome::NotMet);
    let mut status = if feasible { exit_of_outcome(outcome) } else { Exit::Infeasible };
    // The export first: a refused parameter file refuses the report file too.
    let mut export_refused = false;
    if let (false, Some(ap)) = (common.targets.is_empty(), &applied) {
        let axes = [crate::emit::ExportAxis {
            axis: ap.profile.axis,
            gains: res.gains,
            problem: &problem,
            input: lf.nominal.model.input,
            applied: ap,
            family: Some(&fam),
        }];
        let header = vec![format!(
            "attune {}: {} law tuned in the {} loop, robust over {} members, requirement {}; model {}",
            env!("CARGO_PKG_VERSION"),
            common.arch.name(),
            ap.profile.spec.autopilot.display(),
            res.members.len(),
            req.name,
            path.display()
        )];
        let why = (!feasible).then_some("some member of the family is unstable or has J_R > 1");
        let written = crate::emit::write(&common.targets, &axes, &header, why, common.out.force)?;
        written.finish(&mut status);
        export_refused = written.refused;
    }
    let why = if export_refused {
        Some("the parameter file was refused: a member, as it will fly, is unstable or has J_R > 1")
    } else {
        (!feasible).then_some("some member is unstable or has J_R > 1")
    };
    common.out.write(&report.render(common.out.format), why)?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(plot) = &common.plot {
        plot_members(plot, &lf, &setup, &res.gains, &res.members, &req)?;
    }
    Ok(status)
}

/// Figures of the nominal member and of the members that set the worst cases.
fn plot_members(
    plot: &crate::plots::Plot,
    lf: &LoadedFamily,
    setup: &Setup,
    gains: &Gains,
    members: &[MemberReport],
    req: &Requirement,
) -> Result<()> {
    let fam = family(lf, setup);
    // Members the re-check added come from the dense sample.
    let mut specs = fam.synthesis_members();
    specs.extend(fam.check_members());
    let mut picked: Vec<usize> = vec![0];
    for (i, m) in members.iter().enumerate() {
        if (m.active_js || m.active_jr) && !picked.contains(&i) {
            picked.push(i);
        }
    }
    let plants: Vec<(String, AxisPlant)> = picked
        .iter()
        .filter_map(|&i| specs.iter().find(|s| s.label == members[i].label).map(|s| (i, s)))
        .map(|(i, s)| Ok((members[i].label.clone(), fam.problem(s)?.plant)))
        .collect::<Result<_, attune::Error>>()?;
    let designs: Vec<crate::plots::PlotDesign> = plants
        .iter()
        .map(|(label, plant)| crate::plots::PlotDesign {
            label: label.clone(),
            plant,
            law: setup.loop_.law(),
            gains: *gains,
            pade: setup.pade,
        })
        .collect();
    plot.write(&designs, req, " (nominal and worst-case members)")
}

/// `tune analyze --robust`: the family's figures for each gain set.
pub fn analyze_gains(cfg: &crate::cli::analyze::Config, lf: &LoadedFamily) -> Result<Exit> {
    let model_str = cfg.model_path.display().to_string();
    let mut status = Exit::Ok;
    let mut set = ReportSet::new(cfg.entries.len() > 1, cfg.out.format);
    let applied = cfg.applied.as_ref();
    for e in &cfg.entries {
        let t0 = Instant::now();
        let a = analyze(&e.problem, &e.gains).with_context(|| model_str.clone())?;
        let fam = family(lf, &e.setup);
        let members = member_reports(&fam, &fam.synthesis_members(), &e.gains).with_context(|| model_str.clone())?;
        let (check, _, _) = dense_check(&fam, &e.gains).with_context(|| model_str.clone())?;
        let seconds = t0.elapsed().as_secs_f64();
        status = worst(status, exit_of_outcome(robust_outcome(&members, &check)));
        let report = Report {
            model: &model_str,
            model_name: lf.nominal.model.name.as_deref(),
            axis: lf.nominal.model.axis,
            requirement: &cfg.req,
            problem: &e.problem,
            analysis: &a,
            search: Search::analysis(members.len() + check.members),
            seconds,
            warnings: {
                let mut w = Report::delay_warnings(&e.problem, &a);
                w.extend(Report::normalization_warning(&a, applied.and_then(|ap| ap.normalization_mismatch)));
                w
            },
            notes: lf.nominal.frd.iter().map(|f| f.note()).collect(),
            measured: lf.nominal.frd.as_ref().map(|f| f.json()),
            extra: Some(extra(lf, &members, &check, 0, &[], e.problem.disk_alpha_min)),
            autopilot: applied.map(|a| a.section()),
        };
        set.push(&e.label, &report);
    }
    cfg.out.write(&set.render()?, None)?;
    Ok(status)
}
