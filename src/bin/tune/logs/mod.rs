//! A flight log of any kind (PX4 ULog, ArduPilot DataFlash, or CSV with `--columns`) into one
//! axis's input, output and reference, with what was read and what looks wrong.

pub mod csv;
pub mod dataflash;
pub mod ulog;

use crate::exit::{bad, bad_input};
use crate::fmt::num;
use anyhow::Context as _;
use anyhow::Result;
use attune::ident::{ResampleReport, Series};
use std::path::Path;

/// What was read, for the report and the model file.
pub struct Source {
    /// (signal, description) pairs.
    pub signals: Vec<(String, String)>,
    pub includes: Vec<&'static str>,
    pub warnings: Vec<String>,
    pub landed: Vec<(f64, bool)>,
    /// The logged injection signal (a CSV's `d` column): the sweep itself, the best instrument.
    pub injection: Option<Series>,
    /// Whose normalised torque the input is, when the log says (a ULog: PX4's).
    pub normalization: Option<&'static str>,
    /// The log ends before its last message is complete: the warning that says so.
    pub truncated: Option<String>,
}

pub fn read_ulog(path: &Path, axis: usize) -> Result<(Series, Series, Option<Series>, Source)> {
    let l = ulog::read(path, axis).map_err(bad_input)?;
    let mut warnings = Vec::new();
    let mut truncated = None;
    if l.dropout_ms > 0 {
        warnings.push(format!("the log has dropouts: {} ms of data lost", l.dropout_ms));
    }
    if let Some(why) = &l.incomplete {
        let w = format!("the log does not end cleanly ({why}): its valid part is used");
        truncated = Some(w.clone());
        warnings.push(w);
    }
    let mut includes = Vec::new();
    let mut signals = Vec::new();
    for (k, (topic, field, stamped)) in l.sources.iter().enumerate() {
        let role = ["u", "y", "r"][k];
        signals
            .push((role.to_string(), format!("{topic}.{field}{}", if *stamped { " at timestamp_sample" } else { "" })));
        if role == "u" && !stamped {
            warnings.push(format!(
                "{topic} has no timestamp_sample: stamped at publication, the identified delay is off by the computation time"
            ));
        }
        if role == "u" && *stamped {
            includes.push("sampling");
        }
        if role == "y" && topic == "vehicle_angular_velocity" {
            includes.push("gyro_filter");
        }
    }
    if let Some(sdlog) = l.params.get("SDLOG_PROFILE") {
        let p = *sdlog as i64;
        if p & (8 | 16) == 0 {
            warnings.push(format!(
                "SDLOG_PROFILE = {p}: neither the system-identification (8) nor the high-rate (16) profile is on, so the rate \
                 topics are logged at 50 Hz"
            ));
        }
    }
    Ok((
        l.u,
        l.y,
        l.r,
        Source {
            signals,
            includes,
            warnings,
            landed: l.landed,
            injection: None,
            normalization: Some("px4"),
            truncated,
        },
    ))
}

pub fn read_dataflash(path: &Path, axis: usize) -> Result<(Series, Series, Option<Series>, Source)> {
    let l = dataflash::read(path, axis).map_err(|e| bad_input(format!("{}: {e}", path.display())))?;
    Ok(dataflash_source(l))
}

/// A DataFlash log's rate loop without a System ID sweep (an ordinary flight, for a review).
pub fn read_dataflash_flight(path: &Path, axis: usize) -> Result<(Series, Series, Option<Series>, Source)> {
    let (_, l) = dataflash::read_flight(path, axis).map_err(|e| bad_input(format!("{}: {e}", path.display())))?;
    Ok(dataflash_source(l))
}

fn dataflash_source(l: dataflash::DfSignals) -> (Series, Series, Option<Series>, Source) {
    let mut warnings = l.warnings;
    let mut truncated = None;
    if l.truncated {
        let w = "the log does not end cleanly (its last message is cut short): its valid part is used".to_string();
        truncated = Some(w.clone());
        warnings.push(w);
    }
    (
        l.u,
        l.y,
        Some(l.r),
        Source {
            signals: l.sources,
            // RATE's output is the filtered gyro the controller uses, and both are logged at the
            // same tick of the loop: the hold and the filter are in the response.
            includes: vec!["sampling", "gyro_filter"],
            warnings,
            landed: Vec::new(),
            injection: l.injection,
            normalization: Some("ardupilot"),
            truncated,
        },
    )
}

/// The warnings of a resampling: spikes, reordering, bridged gaps, cuts, and a landed vehicle
/// inside the segment.
pub fn resample_warnings(rep: &ResampleReport, src: &Source, warnings: &mut Vec<String>) {
    if let Some((name, t, v)) = rep.spikes.first() {
        warnings.push(format!(
            "{} isolated spike(s) replaced by the line between their neighbours (the first in {name} at {} s: {}): \
             logging glitches?",
            rep.spikes.len(),
            num(*t, 6),
            attune::fmt_short(*v, 4)
        ));
    }
    if rep.reordered > 0 {
        warnings.push(format!("{} samples were out of time order and were sorted", rep.reordered));
    }
    if !rep.bridged.is_empty() {
        warnings.push(format!(
            "{} gap(s) of up to {} ms interpolated across (the first at {} s in {})",
            rep.bridged.len(),
            num(rep.bridged.iter().map(|g| g.1).fold(0.0, f64::max) * 1e3, 3),
            num(rep.bridged[0].0, 5),
            rep.bridged[0].2
        ));
    }
    if !rep.cuts.is_empty() {
        let list: Vec<String> =
            rep.cuts.iter().map(|(t, g, s)| format!("{} s in {s} at {} s", num(*g, 3), num(*t, 5))).collect();
        warnings.push(format!(
            "gaps over 50 ms ({}): the longest piece without one, {}-{} s, is used",
            list.join(", "),
            num(rep.span.0, 5),
            num(rep.span.1, 5)
        ));
    }
    if src.landed.iter().any(|&(t, l)| l && t >= rep.span.0 && t <= rep.span.1) {
        warnings.push(format!(
            "the vehicle is landed during part of {}-{} s: exclude the ground and the take-off with --from/--to",
            num(rep.span.0, 5),
            num(rep.span.1, 5)
        ));
    }
}

/// What kind of log the file is, from its first bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogKind {
    /// PX4 ULog (`ULog` magic).
    Ulog,
    /// ArduPilot DataFlash (`0xA3 0x95 0x80`: an FMT message).
    DataFlash,
    /// Anything else is read as CSV.
    Csv,
}

/// What kind of log `path` is, from its first bytes (a `.ulg` or `.bin` that is not one is
/// refused).
pub fn log_kind(path: &Path) -> Result<LogKind> {
    let mut head = [0u8; 4];
    {
        use std::io::Read;
        let mut f = std::fs::File::open(path).with_context(|| bad(format!("{}: cannot read", path.display())))?;
        let n = f.read(&mut head).with_context(|| bad(format!("{}: cannot read", path.display())))?;
        head[n..].fill(0);
    }
    let kind = if &head == b"ULog" {
        LogKind::Ulog
    } else if head[..3] == [0xA3, 0x95, 0x80] {
        LogKind::DataFlash
    } else {
        LogKind::Csv
    };
    if kind != LogKind::Ulog && path.extension().is_some_and(|e| e == "ulg") {
        return Err(bad_input(format!("{}: not a ULog file (no ULog magic at the start)", path.display())));
    }
    if kind != LogKind::DataFlash && path.extension().is_some_and(|e| e.eq_ignore_ascii_case("bin")) {
        return Err(bad_input(format!(
            "{}: not a DataFlash log (it does not start with an FMT message, 0xA3 0x95 0x80)",
            path.display()
        )));
    }
    Ok(kind)
}
