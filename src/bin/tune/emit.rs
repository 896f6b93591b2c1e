//! `--emit px4|px4-shell|ardupilot FILE`: the gains as the autopilot's parameters, checked as
//! they will fly.

use crate::cli::autopilot::Applied;
use crate::cli::export::{torque_scale, Format};
use crate::exit::{bad, failed};
use crate::fmt::num;
use anyhow::Context as _;
use anyhow::Result;
use attune::arch::Gains;
use attune::autopilot::params::{ardupilot_file, format_value, px4_shell, qgc_file};
use attune::autopilot::range_text;
use attune::export::Unsafe;
use attune::spec::{Axis, InputKind};
use attune::tuning::{Analysis, Problem};
use std::path::PathBuf;

/// One axis to export.
pub struct ExportAxis<'a> {
    pub axis: Axis,
    pub gains: Gains,
    /// The problem in the autopilot's loop.
    pub problem: &'a Problem,
    pub input: InputKind,
    pub applied: &'a Applied,
    /// With `--robust`: the family, every member of which the file must be safe for.
    pub family: Option<&'a attune::tuning::family::Family<'a>>,
}

/// What [`write`] did.
pub struct Written {
    /// Lines for stderr.
    pub notes: Vec<String>,
    /// A file was refused because the design, as it will fly, is unstable or has J_R > 1.
    pub refused: bool,
    /// An unsafe design's file was written because of `--force`: the run still exits 3.
    pub forced: bool,
}

impl Written {
    /// Prints the notes (errors as errors) and makes a refusal the run's status (exit 3).
    pub fn finish(&self, status: &mut crate::exit::Exit) {
        for n in &self.notes {
            if n.starts_with("error:") {
                eprintln!("{n}");
            } else {
                eprintln!("note: {n}");
            }
        }
        if self.refused || self.forced {
            *status = crate::exit::worst(*status, crate::exit::Exit::Infeasible);
        }
    }
}

/// Exports every axis; `design_unsafe` is the reason the tuned design itself is unsafe
/// (written only with `force`).
pub fn write(
    targets: &[(Format, PathBuf)],
    axes: &[ExportAxis],
    header: &[String],
    design_unsafe: Option<&str>,
    force: bool,
) -> Result<Written> {
    let mut notes = Vec::new();
    if targets.is_empty() {
        return Ok(Written { notes, refused: false, forced: false });
    }
    let mut params: Vec<(String, f64)> = Vec::new();
    let mut lines: Vec<String> = Vec::new();
    let mut unsafe_why: Vec<String> = design_unsafe.map(|s| s.to_string()).into_iter().collect();
    let mut clamps = Vec::new();
    for a in axes {
        let scale = torque_scale(a.input).map_err(anyhow::Error::msg).with_context(|| bad("--emit"))?;
        let c = attune::export::check(&a.applied.profile, &a.gains, scale, a.problem, a.family)
            .with_context(|| failed("--emit"))?;
        for p in c.params.iter().filter(|p| p.clamped_from.is_some()) {
            clamps.push(format!(
                "{} {} clamped to {} (documented range {})",
                p.name,
                format_value(p.clamped_from.unwrap_or(p.value)),
                format_value(p.value),
                range_text(p.range)
            ));
        }
        let flown = &c.flown;
        if let Some(tuned) = &c.tuned {
            notes.push(format!(
                "{}: as it will fly (clamped): J_S {} -> {}, J_R {} -> {}{}",
                a.axis.name(),
                num(tuned.js, 5),
                num(flown.js, 5),
                num(tuned.jr, 5),
                num(flown.jr, 5),
                if flown.stable { "" } else { " (UNSTABLE)" }
            ));
        }
        for u in &c.unsafe_reasons {
            let why = match u {
                Unsafe::Flown(v) => crate::report::cause_text(&v.cause, flown, a.problem),
                Unsafe::MemberUnstable { members } => {
                    format!("as it will fly, a member of the family is unstable ({members} members checked)")
                }
                Unsafe::MemberJr { member, jr, members } => {
                    format!("as it will fly, member {member} has J_R = {} > 1 ({members} members checked)", num(*jr, 9))
                }
            };
            unsafe_why.push(format!("{}: {why}", a.axis.name()));
        }
        if let (Some(check), Some(_)) = (&c.family, &c.tuned) {
            notes.push(format!(
                "{}: as it will fly (clamped), over the family's {} members: worst J_S {}, worst J_R {}",
                a.axis.name(),
                check.members,
                num(check.worst_js, 5),
                num(check.worst_jr, 5)
            ));
        }
        lines.push(figures(a.axis, flown));
        let vehicle = a.applied.vehicle.as_ref();
        for p in c.params {
            let same =
                vehicle.and_then(|v| v.get(&p.name)).is_some_and(|&old| format_value(old) == format_value(p.value));
            if !same && !params.iter().any(|(n, _)| *n == p.name) {
                params.push((p.name, p.value));
            }
        }
    }
    notes.extend(clamps.iter().map(|c| format!("clamped: {c}")));
    let refused = !unsafe_why.is_empty() && !force;
    if refused {
        for (_, path) in targets {
            notes.push(format!(
                "error: not writing {}: {} (exit 3); --force writes it, marked UNSAFE",
                path.display(),
                unsafe_why.join("; ")
            ));
        }
        return Ok(Written { notes, refused, forced: false });
    }
    let mut comment = Vec::new();
    if !unsafe_why.is_empty() {
        comment.push(format!("UNSAFE: {}; written because of --force", unsafe_why.join("; ")));
    }
    comment.extend(header.iter().cloned());
    for a in axes {
        for line in a.applied.profile.describe() {
            if !comment.contains(&line) {
                comment.push(line);
            }
        }
    }
    comment.extend(lines);
    comment.extend(clamps.iter().map(|c| format!("clamped: {c}")));
    let reboot: Vec<&str> =
        params.iter().map(|(n, _)| n.as_str()).filter(|n| attune::autopilot::needs_reboot(n)).collect();
    if !reboot.is_empty() {
        let line = format!("REBOOT the vehicle after loading: {} take effect only at boot", reboot.join(", "));
        notes.push(line.clone());
        comment.push(line);
    }
    if axes.iter().any(|a| a.applied.vehicle.is_some()) {
        comment.push(format!("only the parameters that differ from the vehicle's file ({} of them)", params.len()));
    }
    for (fmt, path) in targets {
        let text = match fmt {
            Format::Px4 => qgc_file(&params, &comment, axes.first().map_or((1, 1), |a| a.applied.vehicle_ids)),
            Format::Px4Shell => px4_shell(&params, &comment),
            Format::ArduPilot => ardupilot_file(&params, &comment),
        };
        // `-` is standard output, as for every other output of the tool.
        crate::io::emit(Some(path), &text)?;
        if path.as_path() != std::path::Path::new("-") {
            crate::io::note_written(format!("note: wrote {} ({} parameters)", path.display(), params.len()));
        }
    }
    let forced = !unsafe_why.is_empty();
    if forced {
        notes.push("error: the files above are UNSAFE to fly and were written only because of --force (exit 3)".into());
    }
    Ok(Written { notes, refused, forced })
}

/// One header line with the design's figures as it will fly.
fn figures(axis: Axis, a: &Analysis) -> String {
    let m = &a.metrics;
    let opt = |v: Option<f64>, d: usize| v.map_or("none".into(), |x| num(x, d));
    let sampled = a.sampled.map_or(String::new(), |f| {
        if f.stable {
            format!(", as sampled J_S {} J_R {}", num(f.js, 5), num(f.jr, 5))
        } else {
            ", UNSTABLE as sampled".to_string()
        }
    });
    format!(
        "{}: J_S {}, J_R {} (exact delay {}{sampled}), w_DRB {} rad/s, w_T {} rad/s, GM {} dB, PM {} deg, disk margin {}",
        axis.name(),
        num(a.js, 5),
        num(a.jr, 5),
        num(a.jr_exact, 5),
        opt(m.drb_rad_s, 4),
        opt(m.omega_t_rad_s, 4),
        opt(m.gain_margin_db, 3),
        opt(m.phase_margin_deg, 3),
        opt(m.disk_alpha, 3)
    )
}
