//! Turning arguments and files into library objects.

use crate::cli::models::load_model;
use crate::cli::ProblemArgs;
use crate::exit::{bad, bad_input};
use crate::io::{read_text, relative_to};
use anyhow::Context as _;
use anyhow::Result;
use attune::arch::Arch;
use attune::loops::AxisPlant;
use attune::spec::requirement::BUILTIN;
use attune::spec::{parse_frd_csv, Dynamics, Model, Requirement};
use attune::tuning::{Loop, Problem, Setup};
use std::path::{Path, PathBuf};

/// Resolves `--req`: a shipped name, or a requirement file.
pub fn load_requirement(arg: &str) -> Result<Requirement> {
    if let Some(r) = Requirement::builtin(arg) {
        return Ok(r);
    }
    let path = Path::new(arg);
    if !path.exists() && !arg.ends_with(".toml") && !arg.contains('/') {
        return Err(bad_input(format!(
            "--req: unknown requirement `{arg}`: use one of {} or a requirement file",
            BUILTIN.join(", ")
        )));
    }
    let text = read_text(path)?;
    let stem = path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| arg.to_string());
    Requirement::parse(&text, &stem).with_context(|| bad(path.display()))
}

/// A loaded model and its single-axis plant.
pub struct Loaded {
    pub model: Model,
    pub plant: AxisPlant,
    /// For measured data: what was read.
    pub frd: Option<FrdInfo>,
}

/// What a measured-data model read.
pub struct FrdInfo {
    pub file: PathBuf,
    pub points: usize,
    pub dropped: usize,
    pub min_coherence: f64,
    /// Whether the CSV has a coherence column.
    pub has_coherence: bool,
    pub range: (f64, f64),
    /// Points after averaging over-dense data (see `attune::spec::frd::MAX_PER_DECADE`).
    pub binned_to: Option<usize>,
}

impl FrdInfo {
    /// The JSON `measured` object of a report.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "file": self.file.display().to_string(),
            "points": self.points,
            "kept": self.points - self.dropped,
            "dropped": self.dropped,
            "min_coherence": self.min_coherence,
            "omega_min_rad_s": self.range.0,
            "omega_max_rad_s": self.range.1,
            "binned_to": self.binned_to,
        })
    }

    /// The caveat every result on measured data carries.
    pub fn note(&self) -> String {
        let gate = if self.has_coherence {
            format!("coherence >= {}", self.min_coherence)
        } else {
            "no coherence column: none dropped".to_string()
        };
        let binned = match self.binned_to {
            Some(n) => format!(
                ", averaged into {n} points along log frequency (over {} per decade)",
                attune::spec::frd::MAX_PER_DECADE
            ),
            None => String::new(),
        };
        format!(
            "measured data {}: {} of {} points kept ({gate}){binned}, {} to {} rad/s; \
             J_S, J_R and stability hold on the measured grid only",
            self.file.display(),
            self.points - self.dropped,
            self.points,
            attune::fmt_num(self.range.0, 4),
            attune::fmt_num(self.range.1, 4)
        )
    }
}

pub fn load_plant(path: &Path) -> Result<Loaded> {
    let model = load_model(path)?;
    plant_of(model, path)
}

/// The plant of a parsed model file (reading its FRD file, relative to the model file).
pub fn plant_of(model: Model, path: &Path) -> Result<Loaded> {
    match &model.dynamics {
        Dynamics::Lti(lti) => {
            let plant = lti.to_plant().with_context(|| bad(path.display()))?;
            Ok(Loaded { model, plant, frd: None })
        }
        Dynamics::Frd(r) => {
            let file = relative_to(path, &r.file);
            let text = read_text(&file)?;
            let d = parse_frd_csv(&text, r.min_coherence).with_context(|| bad(file.display()))?;
            let om = d.frd.omega();
            let info = FrdInfo {
                file: file.clone(),
                points: d.points,
                dropped: d.dropped,
                min_coherence: r.min_coherence,
                has_coherence: d.has_coherence,
                range: (om[0], om[om.len() - 1]),
                binned_to: d.binned_to,
            };
            for w in &d.warnings {
                eprintln!("warning: {}: {w}", file.display());
            }
            let plant = AxisPlant::measured(d.frd, r.unstable_poles);
            Ok(Loaded { model, plant, frd: Some(info) })
        }
    }
}

/// The loop of a run: the paper's law, or the autopilot's loop when `ap` is given.
pub fn loop_of(arch: Arch, args: &ProblemArgs, ap: Option<&crate::cli::autopilot::Applied>) -> Result<Loop> {
    match ap {
        None => Loop::paper(arch, args.lp.deriv_filter).with_context(|| bad("--deriv-filter")),
        Some(ap) => {
            if arch != Arch::Cascade {
                return Err(bad_input(format!(
                    "--autopilot {}: {} runs a cascade; the PI-like law has no equivalent there (use --arch cascade)",
                    ap.profile.spec.autopilot.name(),
                    ap.profile.spec.autopilot.display()
                )));
            }
            Ok(Loop::Autopilot(ap.autopilot_loop()?))
        }
    }
}

/// `--pade`: an order the library's Padé approximant has (checked before any work).
pub fn check_pade(order: usize) -> Result<()> {
    let max = attune::lti::pade::MAX_ORDER;
    if !(1..=max).contains(&order) {
        return Err(bad_input(format!("--pade: order {order} is outside 1..={max}")));
    }
    Ok(())
}

/// The setup of a run (`--pade` checked).
pub fn setup_of(
    plant: &AxisPlant,
    arch: Arch,
    args: &ProblemArgs,
    req: &Requirement,
    ap: Option<&crate::cli::autopilot::Applied>,
) -> Result<Setup> {
    check_pade(args.lp.pade)?;
    let mut setup = Setup::new(plant.clone(), loop_of(arch, args, ap)?, req.ws, req.wr, args.lp.pade);
    setup.disk_alpha_min = req.disk_alpha_min;
    Ok(setup)
}

/// The problem of a setup ([`Setup::problem`]); an error names the model file, and a loop that
/// is improper without a derivative filter says which option gives one.
pub fn problem_of(setup: &Setup, model_path: &Path) -> Result<Problem> {
    setup.problem().map_err(|e| {
        let what = match e {
            attune::Error::Improper(_) => format!("{} (--deriv-filter N)", model_path.display()),
            _ => model_path.display().to_string(),
        };
        anyhow::Error::new(e).context(bad(what))
    })
}

/// Splits `yaw.kr` into (`Some(yaw)`, `kr`); checks the axis name.
fn axis_qualified<'a>(flag: &str, name: &'a str) -> Result<(Option<attune::spec::Axis>, &'a str)> {
    match name.split_once('.') {
        None => Ok((None, name)),
        Some((a, g)) => {
            let axis = attune::spec::Axis::ALL
                .into_iter()
                .find(|x| x.name() == a)
                .ok_or_else(|| bad_input(format!("{flag}: `{a}` is not an axis (roll, pitch or yaw)")))?;
            Ok((Some(axis), g))
        }
    }
}

/// Parses `--fix` values into fixed gains for `axis` (items `kd=0` apply to every axis,
/// `yaw.kd=0` to one).
pub fn parse_fix(arch: Arch, items: &[String], axis: Option<attune::spec::Axis>) -> Result<[Option<f64>; 4]> {
    let mut fixed = [None; 4];
    for item in items.iter().flat_map(|s| s.split(',')).map(str::trim).filter(|s| !s.is_empty()) {
        let (name, val) = item
            .split_once('=')
            .ok_or_else(|| bad_input(format!("--fix `{item}`: expected GAIN=VALUE, e.g. --fix kd=0")))?;
        let (only, name) = axis_qualified("--fix", name.trim())?;
        if only.is_some() && only != axis {
            continue;
        }
        let i = gain_index(arch, "--fix", name.trim())?;
        let v: f64 = val.trim().parse().map_err(|_| bad_input(format!("--fix {name}: `{val}` is not a number")))?;
        if !v.is_finite() || v < 0.0 {
            return Err(bad_input(format!("--fix {name}: {v} must be finite and >= 0")));
        }
        if let Some(prev) = fixed[i].filter(|p| *p != v) {
            return Err(bad_input(format!("--fix {name}: given twice, as {prev} and {v}; keep one")));
        }
        fixed[i] = Some(v);
    }
    Ok(fixed)
}

/// Parses `--bound` values for `axis` (`kr=1:20` for every axis, `yaw.kr=1:7` for one).
pub fn parse_bounds(
    arch: Arch,
    items: &[String],
    fixed: &[Option<f64>; 4],
    axis: Option<attune::spec::Axis>,
) -> Result<[(f64, f64); 4]> {
    let mut bounds = [attune::tuning::param::DEFAULT_BOUNDS; 4];
    for item in items.iter().flat_map(|s| s.split(',')).map(str::trim).filter(|s| !s.is_empty()) {
        let (name, range) = item
            .split_once('=')
            .ok_or_else(|| bad_input(format!("--bound `{item}`: expected GAIN=LO:HI, e.g. --bound kr=1:20")))?;
        let (only, name) = axis_qualified("--bound", name.trim())?;
        if only.is_some() && only != axis {
            continue;
        }
        let i = gain_index(arch, "--bound", name.trim())?;
        let (lo, hi) =
            range.split_once(':').ok_or_else(|| bad_input(format!("--bound {name}: expected LO:HI, got `{range}`")))?;
        let lo: f64 = lo.trim().parse().map_err(|_| bad_input(format!("--bound {name}: `{lo}` is not a number")))?;
        let hi: f64 = hi.trim().parse().map_err(|_| bad_input(format!("--bound {name}: `{hi}` is not a number")))?;
        if !(lo > 0.0 && hi > lo && hi.is_finite()) {
            return Err(bad_input(format!("--bound {name}: need 0 < LO < HI (gains are positive), got {lo}:{hi}")));
        }
        if fixed[i].is_some() {
            return Err(bad_input(format!("--bound {name}: the gain is also fixed with --fix")));
        }
        bounds[i] = (lo, hi);
    }
    Ok(bounds)
}

fn gain_index(arch: Arch, flag: &str, name: &str) -> Result<usize> {
    arch.gain_index(name).ok_or_else(|| {
        bad_input(format!(
            "{flag}: `{name}` is not a gain of the {} law (its gains are {})",
            arch.name(),
            arch.gain_names().join(", ")
        ))
    })
}
