//! Batch sweeps: many requirement sets × architectures × fixed-gain sets, one tune each.
//!
//! Cases are enumerated in a fixed order (architecture, fix set, base requirement, then the
//! cartesian product of the grid axes, the last varying fastest); each has an index and a
//! key that names it completely, so that a sweep can be split into shards (`index mod N`),
//! resumed (skip keys already written) and reassembled (rows are compared by key). Every case
//! is tuned with the same options and seed, so its row does not depend on the order or thread
//! on which it ran.

use crate::arch::Arch;
use crate::error::SpecError;
use crate::loops::AxisPlant;
use crate::spec::{Requirement, SensitivitySpec};
use crate::tuning::{requested_bandwidth, TuneOptions};
use serde::{Deserialize, Serialize};

/// One grid axis: a requirement key and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct GridAxis {
    /// Full key (`sensitivity.drb`, `control.k`, …).
    pub key: &'static str,
    /// Values, in order.
    pub values: Vec<f64>,
}

/// Parses `drb=2:12:0.5` (inclusive range) or `hf_db=3,6,8` (a list).
pub fn parse_grid(spec: &str) -> Result<GridAxis, SpecError> {
    let (k, v) = spec.split_once('=').ok_or_else(|| SpecError::new(spec, "expected KEY=LO:HI:STEP or KEY=V1,V2,…"))?;
    let key = Requirement::canonical_key(k.trim()).ok_or_else(|| {
        SpecError::new(
            k.trim(),
            format!(
                "unknown requirement key (use {})",
                Requirement::KEYS.iter().map(|x| x.1).collect::<Vec<_>>().join(", ")
            ),
        )
    })?;
    let num = |s: &str| -> Result<f64, SpecError> {
        let x: f64 = s.trim().parse().map_err(|_| SpecError::new(key, format!("`{}` is not a number", s.trim())))?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(SpecError::new(key, format!("{x} is not finite")))
        }
    };
    let values = if v.contains(':') {
        let parts: Vec<&str> = v.split(':').collect();
        if parts.len() != 3 {
            return Err(SpecError::new(key, format!("range `{v}` must be LO:HI:STEP")));
        }
        let (lo, hi, step) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
        if !(step > 0.0) || hi < lo {
            return Err(SpecError::new(key, format!("range {lo}:{hi}:{step} needs LO <= HI and STEP > 0")));
        }
        let count = ((hi - lo) / step + 1e-9).floor() as usize + 1;
        if count > 100_000 {
            return Err(SpecError::new(key, format!("range gives {count} values")));
        }
        // Computed from the index, not by accumulation, so the values are exact.
        (0..count).map(|i| lo + step * i as f64).collect()
    } else {
        v.split(',').map(num).collect::<Result<Vec<_>, _>>()?
    };
    if values.is_empty() {
        return Err(SpecError::new(key, "no values"));
    }
    Ok(GridAxis { key, values })
}

/// A set of fixed gains (`kd=0`), by name; `none` for none.
#[derive(Clone, Debug, PartialEq)]
pub struct FixSet {
    /// As given (`none`, `kd=0`, `kd=0,kr=3`).
    pub label: String,
    /// `(gain, value)` pairs.
    pub values: Vec<(String, f64)>,
}

/// Parses a fix set.
pub fn parse_fix_set(spec: &str) -> Result<FixSet, SpecError> {
    let spec = spec.trim();
    if spec.is_empty() || spec == "none" {
        return Ok(FixSet { label: "none".into(), values: Vec::new() });
    }
    let mut values = Vec::new();
    for part in spec.split(',').map(str::trim) {
        let (k, v) = part.split_once('=').ok_or_else(|| SpecError::new(part, "expected GAIN=VALUE"))?;
        let x: f64 =
            v.trim().parse().map_err(|_| SpecError::new(k.trim(), format!("`{}` is not a number", v.trim())))?;
        if !(x >= 0.0 && x.is_finite()) {
            return Err(SpecError::new(k.trim(), format!("{x} must be finite and >= 0")));
        }
        values.push((k.trim().to_string(), x));
    }
    Ok(FixSet { label: spec.to_string(), values })
}

/// One case of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Position in the enumeration.
    pub index: usize,
    /// A complete name: `arch|fix|requirement|key=value;…`.
    pub key: String,
    /// The law.
    pub arch: Arch,
    /// The fix set's label.
    pub fix: String,
    /// Fixed gains.
    pub fixed: [Option<f64>; 4],
    /// The requirement (grid values applied).
    pub requirement: Requirement,
    /// The grid values of this case.
    pub params: Vec<(&'static str, f64)>,
}

/// Enumerates the cases.
pub fn cases(
    archs: &[Arch],
    fixes: &[FixSet],
    bases: &[Requirement],
    grid: &[GridAxis],
) -> Result<Vec<Case>, SpecError> {
    let mut points: Vec<Vec<(&'static str, f64)>> = vec![Vec::new()];
    for axis in grid {
        let mut next = Vec::with_capacity(points.len() * axis.values.len());
        for p in &points {
            for &v in &axis.values {
                let mut q = p.clone();
                q.push((axis.key, v));
                next.push(q);
            }
        }
        points = next;
    }
    let mut out = Vec::new();
    for &arch in archs {
        for fix in fixes {
            let mut fixed = [None; 4];
            for (name, v) in &fix.values {
                let i = arch.gain_index(name).ok_or_else(|| {
                    SpecError::new(
                        name,
                        format!("not a gain of the {} law ({})", arch.name(), arch.gain_names().join(", ")),
                    )
                })?;
                fixed[i] = Some(*v);
            }
            for base in bases {
                for p in &points {
                    let mut req = base.clone();
                    for &(k, v) in p {
                        req = req.with_value(k, v)?;
                    }
                    let params: String = p.iter().map(|(k, v)| format!("{k}={v:?}")).collect::<Vec<_>>().join(";");
                    let key = format!("{}|{}|{}|{}", arch.name(), fix.label, base.name, params);
                    out.push(Case {
                        index: out.len(),
                        key,
                        arch,
                        fix: fix.label.clone(),
                        fixed,
                        requirement: req,
                        params: p.clone(),
                    });
                }
            }
        }
    }
    Ok(out)
}

/// One row of the results table (CSV or JSON Lines). Empty (`null`) where not applicable.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Case index.
    pub case: usize,
    /// Case key.
    pub key: String,
    /// `cascade` or `pi`.
    pub arch: String,
    /// Fix set.
    pub fix: String,
    /// Requirement name.
    pub requirement: String,
    /// Requested ω_DRB (bounds form).
    pub drb: Option<f64>,
    /// Requested `|W_S⁻¹(j∞)|` (dB).
    pub hf_db: Option<f64>,
    /// Requested `|W_S⁻¹(0)|` (dB).
    pub lf_db: Option<f64>,
    /// Frequency where `|W_S⁻¹| = −3 dB` (rad/s).
    pub requested_drb_rad_s: f64,
    /// `W_S` gain.
    pub ws_k: f64,
    /// `W_S` pole.
    pub ws_p: f64,
    /// `W_S` zero.
    pub ws_z: f64,
    /// `W_R` gain.
    pub wr_k: f64,
    /// `W_R` pole.
    pub wr_p: f64,
    /// `W_R` zero.
    pub wr_z: f64,
    /// Cascade `K_P`.
    pub kp: Option<f64>,
    /// `K_I` (both laws).
    pub ki: Option<f64>,
    /// Cascade `K_D`.
    pub kd: Option<f64>,
    /// `K̃_R` (both laws).
    pub kr: Option<f64>,
    /// PI-like `K_ω`.
    pub kw: Option<f64>,
    /// PI-like `K_ωI`.
    pub kwi: Option<f64>,
    /// Certified `J_S`.
    pub js: Option<f64>,
    /// Certified `J_R`.
    pub jr: Option<f64>,
    /// `J_S`, exact delay.
    pub js_exact: Option<f64>,
    /// `J_R`, exact delay.
    pub jr_exact: Option<f64>,
    /// Achieved ω_DRB (rad/s).
    pub drb_rad_s: Option<f64>,
    /// Achieved ω_T (rad/s).
    pub omega_t_rad_s: Option<f64>,
    /// DRP (dB).
    pub drp_db: Option<f64>,
    /// Gain margin (dB).
    pub gain_margin_db: Option<f64>,
    /// Phase margin (deg).
    pub phase_margin_deg: Option<f64>,
    /// Requirement met.
    pub met: bool,
    /// Feasible design found.
    pub feasible: bool,
    /// Iterations of the winning start.
    pub iterations: usize,
    /// Certified evaluations.
    pub evaluations: usize,
    /// Termination of the winning start.
    pub termination: String,
    /// Wall time of the case (s); the only column that varies between runs.
    pub seconds: f64,
    /// `met`, `not-met`, `infeasible` or `error`.
    pub status: String,
    /// What went wrong, for `error` rows.
    pub message: String,
}

/// Options shared by every case.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepOptions {
    /// Tuning options (fixed gains are set per case; starts run sequentially).
    pub tune: TuneOptions,
    /// Padé order.
    pub pade: usize,
    /// Derivative filter of the paper's cascade.
    pub deriv_filter: Option<f64>,
    /// An autopilot's loop, which every (cascade) case is tuned and checked in instead of the
    /// paper's.
    pub autopilot: Option<crate::tuning::AutopilotLoop>,
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// Tunes one case on the model's `plant` (its own delay only: an autopilot's is added by
/// [`crate::tuning::Setup`]). Failures become rows with `status = "error"`.
pub fn run_case(plant: &AxisPlant, case: &Case, opts: &SweepOptions) -> Row {
    let t0 = std::time::Instant::now();
    let r = &case.requirement;
    let (drb, hf_db, lf_db) = match r.sensitivity {
        SensitivitySpec::Bounds { drb, hf_db, lf_db } => (Some(drb), Some(hf_db), Some(lf_db)),
        SensitivitySpec::Direct => (None, None, None),
    };
    let mut row = Row {
        case: case.index,
        key: case.key.clone(),
        arch: case.arch.name().into(),
        fix: case.fix.clone(),
        requirement: r.name.clone(),
        drb,
        hf_db,
        lf_db,
        requested_drb_rad_s: f64::NAN,
        ws_k: r.ws.k,
        ws_p: r.ws.p,
        ws_z: r.ws.z,
        wr_k: r.wr.k,
        wr_p: r.wr.p,
        wr_z: r.wr.z,
        status: "error".into(),
        ..Row::default()
    };
    let loop_ = match &opts.autopilot {
        Some(a) => Ok(crate::tuning::Loop::Autopilot(a.clone())),
        None => {
            crate::tuning::Loop::paper(case.arch, if case.arch == Arch::Cascade { opts.deriv_filter } else { None })
        }
    };
    let problem = match loop_.and_then(|l| {
        let mut setup = crate::tuning::Setup::new(plant.clone(), l, r.ws, r.wr, opts.pade);
        setup.disk_alpha_min = r.disk_alpha_min;
        setup.problem()
    }) {
        Ok(p) => p,
        Err(e) => {
            row.message = e.to_string();
            return row;
        }
    };
    row.requested_drb_rad_s = requested_bandwidth(&problem);
    let mut topts = opts.tune.clone();
    topts.fixed = case.fixed;
    topts.parallel = false;
    match crate::tuning::tune::tune_exact_delay(&problem, &topts) {
        Ok((_, res)) => {
            let a = &res.analysis;
            for (n, v) in a.gains.named() {
                let slot = match n {
                    "kp" => &mut row.kp,
                    "ki" => &mut row.ki,
                    "kd" => &mut row.kd,
                    "kr" => &mut row.kr,
                    "kw" => &mut row.kw,
                    _ => &mut row.kwi,
                };
                *slot = Some(v);
            }
            let m = &a.metrics;
            row.js = finite(a.js);
            row.jr = finite(a.jr);
            row.js_exact = finite(a.js_exact);
            row.jr_exact = finite(a.jr_exact);
            row.drb_rad_s = m.drb_rad_s;
            row.omega_t_rad_s = m.omega_t_rad_s;
            row.drp_db = finite(m.drp_db);
            row.gain_margin_db = m.gain_margin_db;
            row.phase_margin_deg = m.phase_margin_deg;
            row.met = a.met;
            row.feasible = res.feasible;
            row.iterations = res.iterations;
            row.evaluations = res.evaluations;
            row.termination = res.termination.name().into();
            // An unstable best design is "infeasible" too: no start found stabilising gains
            // with J_R <= 1.
            row.status = match res.outcome() {
                crate::tuning::Outcome::Met => "met",
                crate::tuning::Outcome::NotMet => "not-met",
                crate::tuning::Outcome::Infeasible | crate::tuning::Outcome::Unstable => "infeasible",
            }
            .into();
            if !res.feasible {
                row.message = if a.js.is_finite() {
                    format!("J_R = {:.4} > 1: no start met the control-sensitivity bound", a.jr)
                } else {
                    "no start found stabilising gains".into()
                };
            }
        }
        Err(e) => row.message = e.to_string(),
    }
    row.seconds = t0.elapsed().as_secs_f64();
    row
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_and_cases() {
        let g = parse_grid("drb=2:3:0.5").unwrap();
        assert_eq!(g.key, "sensitivity.drb");
        assert_eq!(g.values, vec![2.0, 2.5, 3.0]);
        assert_eq!(parse_grid("hf_db=3,6,8").unwrap().values, vec![3.0, 6.0, 8.0]);
        assert!(parse_grid("speed=1:2:0.1").is_err());
        assert!(parse_grid("drb=3:2:0.5").is_err());
        let fixes = [parse_fix_set("none").unwrap(), parse_fix_set("kd=0").unwrap()];
        let base = Requirement::builtin("lbw").unwrap();
        let c = cases(&[Arch::Cascade], &fixes, &[base], &[g, parse_grid("hf_db=3,6").unwrap()]).unwrap();
        assert_eq!(c.len(), 2 * 3 * 2);
        assert_eq!(c[1].key, "cascade|none|lbw|sensitivity.drb=2.0;sensitivity.hf_db=6.0");
        assert_eq!(c[7].fixed[2], Some(0.0));
        assert!(c.iter().enumerate().all(|(i, x)| x.index == i));
        assert!(cases(&[Arch::Pi], &fixes, &[Requirement::builtin("lbw").unwrap()], &[]).is_err());
    }
}
