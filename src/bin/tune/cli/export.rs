//! `--emit px4|px4-shell|ardupilot FILE`: the requested files and whether the design can be
//! exported at all, validated before any work ([`crate::emit`] writes them).

use crate::cli::autopilot::Config;
use crate::cli::ExportArgs;
use crate::exit::bad_input;
use anyhow::Result;
use attune::arch::Arch;
use attune::autopilot::Autopilot;
use attune::spec::InputKind;
use std::path::PathBuf;

/// One requested file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// QGroundControl `.params`.
    Px4,
    /// `param set` lines.
    Px4Shell,
    /// ArduPilot `.param`.
    ArduPilot,
}

impl Format {
    fn autopilot(self) -> Autopilot {
        match self {
            Format::Px4 | Format::Px4Shell => Autopilot::Px4,
            Format::ArduPilot => Autopilot::ArduPilot,
        }
    }
    fn name(self) -> &'static str {
        match self {
            Format::Px4 => "px4",
            Format::Px4Shell => "px4-shell",
            Format::ArduPilot => "ardupilot",
        }
    }
}

/// The requested outputs, formats checked (before the files are compared with the inputs).
pub fn targets_unchecked(args: &ExportArgs) -> Result<Vec<(Format, PathBuf)>> {
    let mut out = Vec::new();
    for pair in args.emit.chunks(2) {
        let (fmt, file) = (&pair[0], &pair[1]);
        let f = match fmt.as_str() {
            "px4" => Format::Px4,
            "px4-shell" => Format::Px4Shell,
            "ardupilot" => Format::ArduPilot,
            other => {
                return Err(bad_input(format!("--emit: unknown format `{other}` (use px4, px4-shell or ardupilot)")));
            }
        };
        out.push((f, PathBuf::from(file)));
    }
    Ok(out)
}

/// The requested outputs, validated against the profile the gains are tuned in.
pub fn targets(args: &ExportArgs, cfg: Option<&Config>) -> Result<Vec<(Format, PathBuf)>> {
    let mut out = Vec::new();
    for (f, file) in targets_unchecked(args)? {
        match cfg {
            None => {
                return Err(bad_input(format!(
                    "--emit {}: give --autopilot {}: the gains must be tuned and checked in the loop that flies (its \
                     D-term and gyro filters and its sampling change J_R), not in the paper's",
                    f.name(),
                    f.autopilot().name()
                )));
            }
            Some(c) if c.spec.autopilot != f.autopilot() => {
                return Err(bad_input(format!(
                    "--emit {}: the gains are tuned for {} (--autopilot {}); export to the autopilot they were tuned for",
                    f.name(),
                    c.spec.autopilot.display(),
                    c.spec.autopilot.name()
                )));
            }
            _ => {}
        }
        out.push((f, file));
    }
    Ok(out)
}

/// N·m per normalised unit of the model's input (1 for a normalised model).
pub fn torque_scale(input: InputKind) -> Result<f64, String> {
    match input {
        InputKind::Normalized => Ok(1.0),
        InputKind::Torque { nm_per_unit: Some(t) } => Ok(t),
        InputKind::Torque { nm_per_unit: None } => Err(
            "the model's input is a physical torque (input = \"torque\"); the autopilot's rate controller outputs a \
             normalised torque, so give torque_nm_per_unit (N·m produced by a normalised command of 1) in the model file"
                .into(),
        ),
    }
}

/// Whether a design of law `arch` on a model with input `input` can be exported at all (checked
/// before any work).
pub fn exportable(arch: Arch, input: InputKind) -> Result<(), String> {
    torque_scale(input)?;
    if arch != Arch::Cascade {
        return Err("the geometric PI-like law has no autopilot equivalent (PX4's and ArduPilot's cascades have no \
                    integral of the attitude error and no K_wI); only the cascade can be exported"
            .into());
    }
    Ok(())
}
