//! Parameter files as ground stations write them: QGroundControl's `.params` (PX4, also read by
//! ArduPilot ground stations) and ArduPilot's `.param`/`.parm` (`NAME,VALUE`, `NAME VALUE` or
//! `NAME=VALUE` per line, Mission Planner, MAVProxy and `AP_Param::parse_param_line`).
//!
//! A QGC line is `vehicle-id <TAB> component-id <TAB> NAME <TAB> VALUE <TAB> TYPE`; `#` starts a
//! comment line in both formats. Names are at most 16 characters (`AP_MAX_NAME_SIZE`, PX4's
//! `param_info_s` names). The reader keeps the file's values as `f64`; the writers give seven
//! significant digits, which PX4's and ArduPilot's `float32` storage keeps.

use crate::error::{Error, Result};
use std::collections::BTreeMap;

/// The longest parameter name either autopilot accepts.
pub const MAX_NAME_LEN: usize = 16;

/// Which layout a parameter file has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamFormat {
    /// QGroundControl `.params` (tab-separated, with vehicle and component ids and a type).
    Qgc,
    /// `NAME,VALUE` / `NAME VALUE` / `NAME=VALUE` lines.
    NameValue,
    /// The parameters a flight log recorded (a ULog's, a DataFlash log's `PARM`).
    Log,
}

/// A parsed parameter file.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamFile {
    /// The values by name.
    pub values: BTreeMap<String, f64>,
    /// The layout it was written in.
    pub format: ParamFormat,
    /// Things that are valid but worth saying (a name given twice).
    pub warnings: Vec<String>,
    /// A QGC file's vehicle (system) and component ids, from its first parameter line.
    pub ids: Option<(u32, u32)>,
}

impl ParamFile {
    /// The parameters a flight log recorded, each as `(name, values in the order logged)`: the
    /// last value is used, and a parameter that changed during the log is warned about.
    pub fn from_log(logged: Vec<(String, Vec<f64>)>) -> ParamFile {
        let mut values = BTreeMap::new();
        let mut warnings = Vec::new();
        for (name, v) in logged {
            let Some(&last) = v.last() else { continue };
            // Changed between the start of the log and its end (a value logged again unchanged,
            // as PX4 does for some, is no change).
            if v[0] != last {
                warnings.push(format!("{name} changed during the log ({} -> {last}): the last value is used", v[0]));
            }
            values.insert(name, last);
        }
        ParamFile { values, format: ParamFormat::Log, warnings, ids: None }
    }

    /// Parses a file's text; errors name the line.
    pub fn parse(text: &str) -> Result<ParamFile> {
        let mut values = BTreeMap::new();
        let mut warnings = Vec::new();
        let mut format = None;
        let mut ids_seen: Option<(u32, u32)> = None;
        // A UTF-8 byte-order mark (some Windows editors write one) is not part of the first name.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        for (i, raw) in text.lines().enumerate() {
            let line = raw.trim();
            let at = |why: String| Error::InvalidArgument(format!("line {}: {why}", i + 1));
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            // QGC: vehicle id, component id, name, value, type (tabs; spaces tolerated).
            let fields: Vec<&str> = line.split(['\t', ' ']).filter(|t| !t.is_empty()).collect();
            let ids = fields.len() >= 2 && fields[0].parse::<u32>().is_ok() && fields[1].parse::<u32>().is_ok();
            let qgc = ids && fields.len() >= 4;
            if ids && fields.len() != 5 {
                return Err(at(format!(
                    "{} fields: a QGC line is vehicle-id, component-id, name, value, type",
                    fields.len()
                )));
            }
            let (name, value) = if qgc {
                if ids_seen.is_none() {
                    ids_seen = Some((fields[0].parse().unwrap_or(1), fields[1].parse().unwrap_or(1)));
                }
                (fields[2], fields[3])
            } else {
                let mut it = line.split([',', ' ', '=', '\t']).filter(|t| !t.is_empty());
                match (it.next(), it.next()) {
                    (Some(n), Some(v)) => (n, v),
                    _ => return Err(at(format!("`{line}` is not NAME,VALUE, NAME VALUE or a QGC tab-separated line"))),
                }
            };
            let this = if qgc { ParamFormat::Qgc } else { ParamFormat::NameValue };
            match format {
                None => format = Some(this),
                Some(f) if f != this => return Err(at("mixes QGC tab-separated lines with NAME,VALUE lines".into())),
                _ => {}
            }
            if !name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
                || name.len() > MAX_NAME_LEN
                || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            {
                return Err(at(format!(
                    "`{name}` is not a parameter name (a letter, then letters, digits and _, at most {MAX_NAME_LEN} characters)"
                )));
            }
            let v: f64 = value.parse().map_err(|_| at(format!("{name}: `{value}` is not a number")))?;
            if !v.is_finite() {
                return Err(at(format!("{name}: `{value}` is not finite")));
            }
            if values.insert(name.to_string(), v).is_some() {
                warnings.push(format!("line {}: {name} is given again; the last value counts", i + 1));
            }
        }
        let format = format.ok_or_else(|| Error::InvalidArgument("no parameters in the file".into()))?;
        Ok(ParamFile { values, format, warnings, ids: ids_seen })
    }

    /// A value by name.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.values.get(name).copied()
    }
}

/// A value as written: seven significant digits (what `float32` keeps), always with a decimal
/// point or exponent.
pub fn format_value(v: f64) -> String {
    let s = format!("{v:.6e}");
    let x: f64 = s.parse().expect("a formatted float parses");
    let mut t = format!("{x}");
    if !t.contains('.') && !t.contains('e') {
        t.push_str(".0");
    }
    t
}

/// The value a parameter will hold once written by [`format_value`].
pub fn as_written(v: f64) -> f64 {
    format_value(v).parse().expect("a formatted float parses")
}

/// Parameters both autopilots store as integers (the rest are `float32`).
pub const INTEGER_PARAMS: &[&str] = &["IMU_GYRO_RATEMAX", "IMU_INTEG_RATE", "SCHED_LOOP_RATE", "INS_GYRO_FILTER"];

/// `value` as written for parameter `name`: an integer parameter without a fraction.
pub fn value_text(name: &str, v: f64) -> String {
    if INTEGER_PARAMS.contains(&name) {
        format!("{}", v.round() as i64)
    } else {
        format_value(v)
    }
}

/// A QGroundControl `.params` file: a comment header, then one tab-separated line per
/// parameter, with the vehicle's system and component ids (QGroundControl refuses a file whose
/// system id is not the vehicle's) and its MAVLink type (9 `float32`, 6 `int32`).
pub fn qgc_file(params: &[(String, f64)], comment: &[String], ids: (u32, u32)) -> String {
    // The comment first, so that an UNSAFE line is the file's first line; QGroundControl reads
    // every `#` line as a comment wherever it is.
    let mut s = String::new();
    for line in comment {
        s.push_str(&format!("# {line}\n"));
    }
    s.push_str(&format!(
        "#\n# Onboard parameters for Vehicle {}\n#\n# Vehicle-Id Component-Id Name Value Type\n",
        ids.0
    ));
    for (name, v) in params {
        let ty = if INTEGER_PARAMS.contains(&name.as_str()) { 6 } else { 9 };
        s.push_str(&format!("{}\t{}\t{name}\t{}\t{ty}\n", ids.0, ids.1, value_text(name, *v)));
    }
    s
}

/// `param set NAME VALUE` lines for the PX4 shell (`nsh`, MAVLink console).
pub fn px4_shell(params: &[(String, f64)], comment: &[String]) -> String {
    let mut s = String::new();
    for line in comment {
        s.push_str(&format!("# {line}\n"));
    }
    for (name, v) in params {
        s.push_str(&format!("param set {name} {}\n", value_text(name, *v)));
    }
    s
}

/// An ArduPilot `.param` file (`NAME,VALUE`, Mission Planner's layout).
pub fn ardupilot_file(params: &[(String, f64)], comment: &[String]) -> String {
    let mut s = String::new();
    for line in comment {
        s.push_str(&format!("# {line}\n"));
    }
    for (name, v) in params {
        s.push_str(&format!("{name},{}\n", value_text(name, *v)));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regression_a_byte_order_mark_is_not_part_of_the_first_name() {
        let f = ParamFile::parse("\u{feff}MC_PITCH_P,6.5\nIMU_GYRO_RATEMAX,400\n").unwrap();
        assert_eq!(f.get("MC_PITCH_P"), Some(6.5));
    }

    #[test]
    fn regression_a_patch_release_names_its_minor_one() {
        let e = crate::autopilot::ProfileSpec::parse("px4@1.15.2").unwrap_err().to_string();
        assert!(e.contains("write px4@1.15"), "{e}");
    }

    #[test]
    fn qgc_and_name_value_files_round_trip() {
        let params = vec![
            ("MC_PITCH_P".to_string(), 6.5),
            ("MC_PITCHRATE_D".into(), 0.00263),
            ("IMU_GYRO_RATEMAX".into(), 400.0),
        ];
        let comment = vec!["attune test".to_string()];
        let q = ParamFile::parse(&qgc_file(&params, &comment, (1, 1))).unwrap();
        assert_eq!(q.format, ParamFormat::Qgc);
        let a = ParamFile::parse(&ardupilot_file(&params, &comment)).unwrap();
        assert_eq!(a.format, ParamFormat::NameValue);
        for f in [&q, &a] {
            for (n, v) in &params {
                assert_eq!(f.get(n), Some(*v), "{n}");
            }
        }
        // ArduPilot's parser also takes spaces, tabs and `=`.
        let b = ParamFile::parse("# x\nATC_RAT_PIT_P 0.142\nATC_ANG_PIT_P=12.5\nATC_RAT_PIT_I\t0.287\n").unwrap();
        assert_eq!(
            (b.get("ATC_RAT_PIT_P"), b.get("ATC_ANG_PIT_P"), b.get("ATC_RAT_PIT_I")),
            (Some(0.142), Some(12.5), Some(0.287))
        );
    }

    #[test]
    fn seven_significant_digits_are_written() {
        assert_eq!(format_value(0.00263), "0.00263");
        assert_eq!(format_value(12.0), "12.0");
        assert_eq!(format_value(0.1234567891), "0.1234568");
        assert_eq!(as_written(14.3949), 14.3949);
    }

    #[test]
    fn bad_lines_name_the_line() {
        for (text, want) in [
            ("MC_PITCH_P\n", "line 1"),
            ("A,1\nB,x\n", "line 2: B: `x` is not a number"),
            ("THIS_NAME_IS_FAR_TOO_LONG,1\n", "at most 16"),
            ("A,1\n1\t1\tB\t2\t9\n", "mixes"),
            ("# only a comment\n", "no parameters"),
            ("A,inf\n", "not finite"),
            ("1 1 MC_PITCH_P 5\n", "4 fields"),
            ("1,2\n", "not a parameter name"),
        ] {
            let e = ParamFile::parse(text).unwrap_err().to_string();
            assert!(e.contains(want), "{text:?}: {e}");
        }
        let w = ParamFile::parse("A,1\nA,2\n").unwrap();
        assert_eq!(w.get("A"), Some(2.0));
        assert_eq!(w.warnings.len(), 1);
    }
}
