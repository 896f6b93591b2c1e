//! `--emit px4 FILE` / `--emit px4-shell FILE`: gains for the autopilot.

use crate::cli::ExportArgs;
use crate::exit::{bad_input, failure};
use crate::fmt::num;
use crate::io::write_atomic;
use anyhow::Result;
use attune::arch::{ControlLaw, Gains};
use attune::export::px4::{self, dgyro_cutoff_hz, PX4_DEFAULT_DGYRO_CUTOFF_HZ};
use attune::spec::{Axis, InputKind};
use attune::tuning::{analyze, Problem};
use std::path::PathBuf;

/// One axis to export.
pub struct ExportAxis<'a> {
    pub axis: Axis,
    pub gains: Gains,
    pub problem: &'a Problem,
    pub input: InputKind,
}

/// The requested outputs, validated.
pub fn targets(args: &ExportArgs) -> Result<Vec<(String, PathBuf)>> {
    let mut out = Vec::new();
    for pair in args.emit.chunks(2) {
        let (fmt, file) = (&pair[0], &pair[1]);
        match fmt.as_str() {
            "px4" | "px4-shell" => out.push((fmt.clone(), PathBuf::from(file))),
            other => return Err(bad_input(format!("--emit: unknown format `{other}` (use px4 or px4-shell)"))),
        }
    }
    Ok(out)
}

/// Writes the files; returns notes for stderr.
pub fn write(targets: &[(String, PathBuf)], axes: &[ExportAxis], comment: &str) -> Result<Vec<String>> {
    if targets.is_empty() {
        return Ok(Vec::new());
    }
    let mut params = Vec::new();
    for a in axes {
        let p = px4::params(&[(a.axis, a.gains)], a.input).map_err(|e| bad_input(format!("--emit: {e}")))?;
        params.extend(p);
    }
    let mut notes = Vec::new();
    let n = axes.first().and_then(|a| a.problem.law.deriv_filter);
    match n {
        Some(n) => {
            let hz = dgyro_cutoff_hz(n);
            params.push(px4::Param { name: "IMU_DGYRO_CUTOFF".into(), value: hz });
            notes.push(format!(
                "IMU_DGYRO_CUTOFF = {} Hz has the -3 dB frequency of the tuned filter N = {} rad/s, but PX4's D filter is second-order \
                 (and sits after IMU_GYRO_CUTOFF) where the tuned one is first-order: check the margins on the vehicle",
                num(hz, 4),
                num(n, 4)
            ));
        }
        None => {
            // The gains were tuned with a pure derivative; PX4 always filters it.
            let wf = 2.0 * std::f64::consts::PI * PX4_DEFAULT_DGYRO_CUTOFF_HZ;
            for a in axes {
                let law: ControlLaw = a.problem.law.with_deriv_filter(Some(wf)).map_err(|e| failure(e.to_string()))?;
                let filtered = Problem::new(a.problem.plant.clone(), law, a.problem.ws, a.problem.wr, a.problem.pade)
                    .and_then(|p| analyze(&p, &a.gains))
                    .map_err(|e| failure(format!("--emit: {e}")))?;
                let plain = analyze(a.problem, &a.gains).map_err(|e| failure(format!("--emit: {e}")))?;
                notes.push(format!(
                    "{}: tuned with a pure derivative (N = inf); PX4 filters it (IMU_DGYRO_CUTOFF, default {} Hz). With a first-order \
                     filter at that cutoff ({} rad/s) J_S {} -> {}, J_R {} -> {}{}; tune with --deriv-filter {} to include it",
                    a.axis.name(),
                    PX4_DEFAULT_DGYRO_CUTOFF_HZ,
                    num(wf, 4),
                    num(plain.js, 4),
                    num(filtered.js, 4),
                    num(plain.jr, 4),
                    num(filtered.jr, 4),
                    if filtered.stable { "" } else { " (UNSTABLE)" },
                    num(wf, 5)
                ));
            }
        }
    }
    for (fmt, path) in targets {
        let text = if fmt == "px4" { px4::qgc_file(&params, 1, 1, comment) } else { px4::shell(&params, comment) };
        write_atomic(path, text.as_bytes())?;
        notes.push(format!("wrote {} ({} parameters)", path.display(), params.len()));
    }
    Ok(notes)
}
