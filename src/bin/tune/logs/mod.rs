//! A flight log of any kind (PX4 ULog, ArduPilot DataFlash, or CSV with `--columns`) into one
//! axis's input, output and reference, with what was read and what looks wrong.

pub mod csv;
pub mod dataflash;
pub mod ulog;

use crate::exit::bad_input;
use anyhow::Result;
use attune::ident::Series;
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
    let mut warnings = l.warnings;
    let mut truncated = None;
    if l.truncated {
        let w = "the log does not end cleanly (its last message is cut short): its valid part is used".to_string();
        truncated = Some(w.clone());
        warnings.push(w);
    }
    Ok((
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
    ))
}
