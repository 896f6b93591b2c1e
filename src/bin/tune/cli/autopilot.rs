//! `--autopilot`, `--params`, `--set`: validated once into a config, then applied per axis.

use crate::cli::AutopilotArgs;
use crate::exit::{bad, bad_input};
use crate::io::read_text;
use anyhow::Context as _;
use anyhow::Result;
use attune::autopilot::{LoopModel, ParamFile, Profile, ProfileSpec, Role};
use attune::spec::Axis;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// The validated autopilot options.
pub struct Config {
    pub spec: ProfileSpec,
    pub params: Option<(PathBuf, ParamFile)>,
    pub sets: Vec<(String, f64)>,
    /// `--sysid`.
    pub sysid: Option<u32>,
}

/// A `--params` file: a parameter file, or a flight log (ULog, DataFlash) whose recorded
/// parameters are the vehicle's at the time of the flight.
pub fn read_param_source(p: &std::path::Path) -> Result<ParamFile> {
    let bytes = std::fs::read(p).with_context(|| bad(format!("{}: cannot read", p.display())))?;
    let logged = if bytes.starts_with(b"ULog") {
        Some(crate::logs::ulog::read_params(p).map_err(bad_input)?)
    } else if bytes.starts_with(&[0xA3, 0x95, 0x80]) {
        let log = crate::logs::dataflash::parse(&bytes).map_err(|e| bad_input(format!("{}: {e}", p.display())))?;
        Some(log.params_logged())
    } else {
        None
    };
    match logged {
        Some(l) if l.is_empty() => Err(bad_input(format!("{}: the log records no parameters", p.display()))),
        Some(l) => {
            let f = ParamFile::from_log(l);
            eprintln!("note: {}: {} parameters read from the flight log", p.display(), f.values.len());
            Ok(f)
        }
        None => {
            let text = read_text(p)?;
            ParamFile::parse(&text).with_context(|| bad(p.display()))
        }
    }
}

/// Validates `--autopilot`, reads `--params`, parses `--set` (before any work).
pub fn config(lp: &AutopilotArgs) -> Result<Option<Config>> {
    let Some(name) = &lp.autopilot else { return Ok(None) };
    let spec = ProfileSpec::parse(name).with_context(|| bad("--autopilot"))?;
    let params = match &lp.params {
        Some(p) => {
            let f = read_param_source(p)?;
            for w in &f.warnings {
                eprintln!("warning: {}: {w}", p.display());
            }
            Some((p.clone(), f))
        }
        None => None,
    };
    let sets = parse_sets(&lp.set)?;
    Ok(Some(Config { spec, params, sets, sysid: lp.sysid }))
}

/// Parses `--set NAME=VALUE` items (repeatable or comma-separated; one name given twice with
/// two values is an error).
pub fn parse_sets(set: &[String]) -> Result<Vec<(String, f64)>> {
    let mut sets = Vec::new();
    for item in set.iter().flat_map(|s| s.split(',')).map(str::trim).filter(|s| !s.is_empty()) {
        let (n, v) = item
            .split_once('=')
            .ok_or_else(|| bad_input(format!("--set `{item}`: expected NAME=VALUE, e.g. --set IMU_DGYRO_CUTOFF=20")))?;
        let v: f64 = v.trim().parse().map_err(|_| bad_input(format!("--set {n}: `{v}` is not a number")))?;
        let n = n.trim().to_string();
        if let Some((_, old)) = sets.iter().find(|(m, _): &&(String, f64)| *m == n) {
            if *old != v {
                return Err(bad_input(format!("--set {n}: given twice, as {old} and {v}; give it once")));
            }
            continue;
        }
        sets.push((n, v));
    }
    Ok(sets)
}

/// The profile of `spec` for `axis` with the vehicle's parameters and the `--set` overrides;
/// the parameters the file lacks (release defaults used) come second. `what` names the model
/// (or log) in the errors; with `multi_axis`, a `--set` of another axis is that axis's.
pub fn vehicle_profile(
    spec: ProfileSpec,
    params: Option<&(PathBuf, ParamFile)>,
    sets: &[(String, f64)],
    axis: Axis,
    what: &Path,
    multi_axis: bool,
) -> Result<(Profile, Vec<String>)> {
    let model_path = what;
    let mut profile = Profile::new(spec, axis);
    let mut missing = match params {
        Some((path, f)) => {
            let missing = profile.apply(f);
            let wanted = profile.settings().iter().filter(|s| attune::autopilot::is_autopilot_name(&s.name)).count();
            if missing.len() == wanted {
                return Err(bad_input(format!(
                    "{}: none of the {} {} profile's parameters is in it: is it another autopilot's file?",
                    path.display(),
                    spec.autopilot.display(),
                    axis.name()
                )));
            }
            missing
        }
        None => Vec::new(),
    };
    for (n, v) in sets {
        // A setting of another axis (MC_ROLLRATE_MAX while this is pitch) is that axis's.
        let owner = Axis::ALL.into_iter().find(|&a| Profile::new(spec, a).settings().iter().any(|s| &s.name == n));
        let here = profile.settings().iter().any(|s| &s.name == n);
        if !here {
            if let Some(a) = owner {
                if multi_axis {
                    continue;
                }
                return Err(bad_input(format!(
                    "--set {n}: a setting of the {} axis; {} is the {} axis",
                    a.name(),
                    model_path.display(),
                    axis.name()
                )));
            }
        }
        profile.set(n, *v).map_err(|e| bad_input(format!("--set: {}", e.reason())))?;
        missing.retain(|m| m != n);
    }
    Ok((profile, missing))
}

/// A profile applied to one axis of one model.
pub struct Applied {
    pub profile: Profile,
    pub lm: LoopModel,
    /// Parameters the profile needs that the --params file lacks (defaults used).
    pub missing: Vec<String>,
    pub params_file: Option<PathBuf>,
    /// The vehicle's values (an export writes only the parameters that differ).
    pub vehicle: Option<std::collections::BTreeMap<String, f64>>,
    /// The model's input is another autopilot's normalised torque: whose, and the quad-X factor
    /// to this loop's (PX4 drives each motor by ±0.707 of a roll or pitch command, ArduPilot
    /// by ±0.5).
    pub normalization_mismatch: Option<(&'static str, f64)>,
    /// With `frame = "quad-x"`: the model's gain is converted by this factor for the loop.
    pub conversion: Option<f64>,
    /// The vehicle's MAVLink system and component ids for a QGC file (`--sysid`, else the
    /// --params file's, else 1 and 1).
    pub vehicle_ids: (u32, u32),
}

impl Config {
    /// The profile for `axis` of the model at `model_path`, with the model's `includes`.
    /// `multi_axis`: other axes are configured in the same run, so a `--set` of another axis's
    /// parameter is theirs (otherwise it is an error).
    pub fn apply(
        &self,
        axis: Option<Axis>,
        model: &attune::spec::Model,
        model_path: &Path,
        multi_axis: bool,
    ) -> Result<Applied> {
        let included = model.includes;
        let axis = axis.ok_or_else(|| {
            bad_input(format!(
                "--autopilot: the axis of {} is unknown (its parameters differ per axis): give --axis or set axis in the model file",
                model_path.display()
            ))
        })?; // Whose normalised torque the model's input is: another autopilot's mixer scales it
             // differently, so the loop gain is off (about 3 dB on a quad X's roll and pitch). With
             // the frame given the model is converted; without it, or on yaw, it is said.
        let mismatch = model.normalization.filter(|&n| n != self.spec.autopilot);
        let conversion = mismatch.and_then(|n| model.frame.and_then(|f| f.conversion(n, self.spec.autopilot, axis)));
        match (mismatch, conversion) {
            (Some(n), Some(k)) => eprintln!(
                "note: {}: the input is {}'s normalised torque; for {}'s loop the model's gain is multiplied by {} \
                 (frame = \"{}\": ±0.707 per motor in PX4's mixer, ±0.5 in ArduPilot's)",
                model_path.display(),
                n.display(),
                self.spec.autopilot.display(),
                crate::fmt::num(k, 4),
                model.frame.map_or("", |f| f.name())
            ),
            (Some(n), None) => eprintln!(
                "warning: {}: the input is {}'s normalised torque (normalization = \"{}\"), but the loop is {}'s, whose \
                 mixer scales it differently (quad X roll/pitch: ±0.707 per motor in PX4, ±0.5 in ArduPilot, about 3 dB): \
                 {}, or identify it from a log of the {} loop",
                model_path.display(),
                n.display(),
                n.name(),
                self.spec.autopilot.display(),
                if axis == Axis::Yaw || model.frame.is_some() {
                    "scale the model's gain for this airframe"
                } else {
                    "for a quad X give frame = \"quad-x\" in the model file and it is converted"
                },
                self.spec.autopilot.display()
            ),
            _ => {}
        }

        let (profile, missing) =
            vehicle_profile(self.spec, self.params.as_ref(), &self.sets, axis, model_path, multi_axis)?;
        let lm = profile.loop_model(included).map_err(|e| bad_input(format!("--autopilot: {}", e.reason())))?;
        let normalization_mismatch = mismatch.filter(|_| conversion.is_none()).map(|n| {
            let factor = match n {
                // A PX4 command of 1 drives each motor by 0.707, an ArduPilot one by 0.5.
                attune::autopilot::Autopilot::Px4 => 0.5 / std::f64::consts::FRAC_1_SQRT_2,
                attune::autopilot::Autopilot::ArduPilot => std::f64::consts::FRAC_1_SQRT_2 / 0.5,
            };
            (n.display(), factor)
        });
        Ok(Applied {
            normalization_mismatch,
            conversion,
            profile,
            lm,
            missing,
            params_file: self.params.as_ref().map(|p| p.0.clone()),
            vehicle: self.params.as_ref().map(|p| p.1.values.clone()),
            vehicle_ids: {
                let file = self.params.as_ref().and_then(|p| p.1.ids);
                match (self.sysid, file) {
                    (Some(id), f) => (id, f.map_or(1, |f| f.1)),
                    (None, Some(f)) => f,
                    (None, None) => (1, 1),
                }
            },
        })
    }
}

impl Applied {
    /// The profile's loop, as the library's setup takes it.
    pub fn autopilot_loop(&self) -> Result<attune::tuning::AutopilotLoop> {
        let mut l = attune::tuning::AutopilotLoop::new(&self.lm).with_context(|| bad("--autopilot"))?;
        l.input_scale = self.conversion.unwrap_or(1.0);
        Ok(l)
    }

    /// Narrows the default search bounds of the gains the user did not bound or fix to the
    /// autopilot's documented ranges, so that an export does not have to clamp.
    pub fn bound_gains(&mut self, bounds: &mut [(f64, f64); 4], fixed: &[Option<f64>; 4], nm_per_unit: f64) {
        let def = attune::tuning::param::DEFAULT_BOUNDS;
        let names = ["kp", "ki", "kd", "kr"];
        let mut narrowed = Vec::new();
        for (i, (lo, hi)) in self.profile.gain_ranges(nm_per_unit).into_iter().enumerate() {
            if bounds[i] != def || fixed[i].is_some() {
                continue;
            }
            let b = (lo.max(def.0), hi.unwrap_or(def.1).min(def.1));
            if b != def {
                bounds[i] = b;
                narrowed.push(format!(
                    "{} in [{}, {}]",
                    names[i],
                    attune::fmt_short(b.0, 4),
                    if b.1 >= def.1 { "inf".to_string() } else { attune::fmt_short(b.1, 4) }
                ));
            }
        }
        if !narrowed.is_empty() {
            self.lm.notes.push(format!("gains searched within the documented ranges: {}", narrowed.join(", ")));
        }
    }

    /// The report's `autopilot` lines and JSON object.
    pub fn section(&self) -> crate::report::AutopilotSection {
        crate::report::AutopilotSection {
            tag: self.tag(),
            lines: self.notes(),
            json: self.json(),
            sqrt_accel: self.lm.sqrt_accel,
        }
    }

    /// `px4@1.15`: the loop, as gains files record it.
    pub fn tag(&self) -> String {
        format!("{}@{}", self.profile.spec.autopilot.name(), self.profile.spec.version)
    }

    /// Refuses `--set` on a gain where the gains are tuned or given (`what` says which).
    pub fn refuse_gain_overrides(&self, what: &str) -> Result<()> {
        match self.gain_overrides().first() {
            Some(n) => Err(bad_input(format!(
                "--set {n}: the gains are {what}; --set changes the vehicle's loop settings (or, with tune analyze \
                 --params and no --gains, the vehicle's gains)"
            ))),
            None => Ok(()),
        }
    }

    /// Settings of the tuned gains that `--set` changed (meaningless when the gains are tuned or
    /// given with --gains).
    pub fn gain_overrides(&self) -> Vec<String> {
        self.profile
            .settings()
            .iter()
            .filter(|s| s.role == Role::Gain && s.source == attune::autopilot::Source::Override)
            .map(|s| s.name.clone())
            .collect()
    }

    /// Report lines: the release, how each element is modelled, the defaults used for missing
    /// parameters.
    pub fn notes(&self) -> Vec<String> {
        let p = &self.profile;
        let mut out = vec![format!(
            "{} {} loop ({}), {} axis",
            p.spec.autopilot.display(),
            p.spec.version,
            if p.spec.version_given { "named" } else { "assumed; name it with --autopilot NAME@VERSION" },
            p.axis.name()
        )];
        out.extend(self.lm.notes.iter().cloned());
        if let Some(k) = self.conversion {
            out.push(format!(
                "the model's gain multiplied by {} to convert its normalisation to this loop's (frame = \"quad-x\")",
                crate::fmt::num(k, 4)
            ));
        }
        if !self.missing.is_empty() {
            out.push(format!(
                "not in {}, release default used: {}",
                self.params_file.as_ref().map_or("the parameter file".into(), |f| f.display().to_string()),
                self.missing.join(", ")
            ));
        }
        out
    }

    /// The JSON `autopilot` object of a report.
    pub fn json(&self) -> Value {
        let p = &self.profile;
        let settings: Vec<Value> = p
            .settings()
            .iter()
            .map(|s| {
                json!({
                    "name": s.name, "value": s.value, "unit": s.unit, "source": s.source.name(),
                    "role": match s.role {
                        Role::Gain => "gain",
                        Role::Loop => "loop",
                        Role::Limit => "limit",
                        Role::Reference => "reference",
                    },
                })
            })
            .collect();
        json!({
            "name": p.spec.autopilot.name(),
            "version": p.spec.version,
            "version_assumed": !p.spec.version_given,
            "axis": p.axis.name(),
            "deriv_filter_rad_s": self.lm.deriv_filter,
            "added_delay_s": self.lm.extra_delay,
            "rate_hz": self.lm.rate_hz,
            "settings": settings,
            "missing": self.missing,
            "notes": self.lm.notes,
        })
    }
}
