//! ArduPilot DataFlash (`.bin`) logs into the signals of one axis.
//!
//! The format is self-describing: every message starts with `0xA3 0x95` and a type byte;
//! `FMT` messages (type 128, 89 bytes) give each type's name, length, field types and labels,
//! `FMTU` each field's unit and multiplier ids, `MULT` the multipliers. A small reader of our own
//! rather than a crate: the Rust DataFlash readers (`ardupilot-binlog`, `dataflash`) are young,
//! and the ones checked do not apply `FMTU`/`MULT`; what is needed here is 200 lines, it never
//! panics on a damaged file (a seeded mutation test feeds it some), and it is checked against
//! pymavlink's `DFReader` in the tests. See `docs/dataflash.md`.
//!
//! Per axis (roll 0, pitch 1, yaw 2), from `RATE` (ArduCopter's `Write_Rate`, at the loop rate
//! with `LOG_BITMASK` bit 0, "attitude fast"):
//! * input: `ROut`/`POut`/`YOut`, the rate controller's output, normalised as the mixer takes it
//!   (for a mixer sweep it includes the injection);
//! * output: `R`/`P`/`Y`, the filtered gyro the controller uses (deg/s, converted to rad/s);
//! * reference: `RDes`/`PDes`/`YDes`, the rate target (deg/s), which carries an angle or rate
//!   sweep;
//! * the injection: `SIDD.Targ`, the System ID mode's waveform (`SID_AXIS` 1–12), added to the
//!   angle target (deg), the rate target (deg/s) or the controller's output (normalised). It is
//!   exogenous, so it is the instrument (`Φ_dy/Φ_du`) whatever it is added to: the rate target
//!   as instrument is biased below about 15 rad/s, where it carries the attitude loop's
//!   feedback (7° at 10 rad/s on a simulated 400 Hz copter); the waveform is not.
//!
//! Times are seconds from the first `RATE` sample.

use attune::ident::Series;
use std::collections::HashMap;
use std::path::Path;

const HEAD: [u8; 2] = [0xA3, 0x95];
const FMT_TYPE: u8 = 128;
const FMT_LEN: usize = 89;

/// One message type, from its `FMT`.
#[derive(Clone, Debug)]
struct Format {
    name: String,
    length: usize,
    types: Vec<u8>,
    labels: Vec<String>,
}

/// A decoded field.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Num(f64),
    Text(String),
}

fn field_size(c: u8) -> Option<usize> {
    Some(match c {
        b'b' | b'B' | b'M' => 1,
        b'h' | b'H' | b'c' | b'C' => 2,
        b'i' | b'I' | b'f' | b'e' | b'E' | b'L' | b'n' => 4,
        b'd' | b'q' | b'Q' => 8,
        b'N' => 16,
        b'Z' | b'a' => 64,
        _ => return None,
    })
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b.split(|&c| c == 0).next().unwrap_or(&[])).trim().to_string()
}

fn decode(f: &Format, payload: &[u8]) -> Vec<Value> {
    let mut out = Vec::with_capacity(f.types.len());
    let mut p = 0;
    for &c in &f.types {
        let n = field_size(c).unwrap_or(0);
        let b = &payload[p..p + n];
        let arr = |k: usize| -> [u8; 8] {
            let mut a = [0u8; 8];
            a[..k].copy_from_slice(&b[..k]);
            a
        };
        let v = match c {
            b'b' => Value::Num(b[0] as i8 as f64),
            b'B' | b'M' => Value::Num(b[0] as f64),
            b'h' => Value::Num(i16::from_le_bytes([b[0], b[1]]) as f64),
            b'H' => Value::Num(u16::from_le_bytes([b[0], b[1]]) as f64),
            b'c' => Value::Num(i16::from_le_bytes([b[0], b[1]]) as f64 * 0.01),
            b'C' => Value::Num(u16::from_le_bytes([b[0], b[1]]) as f64 * 0.01),
            b'i' => Value::Num(i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64),
            b'I' => Value::Num(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64),
            b'e' => Value::Num(i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64 * 0.01),
            b'E' => Value::Num(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64 * 0.01),
            b'L' => Value::Num(i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64 * 1e-7),
            b'f' => Value::Num(f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64),
            b'd' => Value::Num(f64::from_le_bytes(arr(8))),
            b'q' => Value::Num(i64::from_le_bytes(arr(8)) as f64),
            b'Q' => Value::Num(u64::from_le_bytes(arr(8)) as f64),
            b'n' | b'N' | b'Z' => Value::Text(text(b)),
            _ => Value::Text(String::new()), // 'a': an int16 array, not needed here
        };
        out.push(v);
        p += n;
    }
    out
}

/// Every message of a log: formats, then the messages by name with their fields by label.
pub struct DfLog {
    /// Per message name: its labels and its rows.
    pub messages: HashMap<String, (Vec<String>, Vec<Vec<Value>>)>,
    /// Bytes that were not part of a message (damage, or a resync).
    pub skipped: usize,
    /// The log ends inside a message.
    pub truncated: bool,
    /// FMTU multipliers per message name, per field (1 where none applies).
    multipliers: HashMap<String, Vec<f64>>,
}

/// Parses a whole DataFlash log; an error names what is wrong.
pub fn parse(data: &[u8]) -> Result<DfLog, String> {
    if data.len() < 3 || data[..2] != HEAD || data[2] != FMT_TYPE {
        return Err("not a DataFlash log (it does not start with an FMT message, 0xA3 0x95 0x80)".into());
    }
    let mut formats: HashMap<u8, Format> = HashMap::new();
    let mut log = DfLog { messages: HashMap::new(), skipped: 0, truncated: false, multipliers: HashMap::new() };
    let mut units: Vec<(u8, String)> = Vec::new(); // FMTU: type, multiplier ids
    let mut mults: HashMap<char, f64> = HashMap::new();
    let mut pos = 0;
    while pos + 3 <= data.len() {
        if data[pos..pos + 2] != HEAD {
            pos += 1;
            log.skipped += 1;
            continue;
        }
        let t = data[pos + 2];
        if t == FMT_TYPE {
            if pos + FMT_LEN > data.len() {
                log.truncated = true;
                break;
            }
            let m = &data[pos..pos + FMT_LEN];
            let (ty, len) = (m[3], m[4] as usize);
            let types: Vec<u8> = m[9..25].iter().copied().take_while(|&c| c != 0).collect();
            let labels: Vec<String> = text(&m[25..89]).split(',').map(str::to_string).collect();
            let sizes: Option<usize> = types.iter().map(|&c| field_size(c)).sum();
            // A format whose fields do not fill its length, or with an unknown field type, is
            // damage: the messages of that type are skipped as unknown.
            if ty != FMT_TYPE && sizes == Some(len.saturating_sub(3)) && labels.len() == types.len() && len > 3 {
                formats.insert(ty, Format { name: text(&m[5..9]), length: len, types, labels });
            }
            pos += FMT_LEN;
            continue;
        }
        let Some(f) = formats.get(&t) else {
            pos += 1;
            log.skipped += 1;
            continue;
        };
        if pos + f.length > data.len() {
            log.truncated = true;
            break;
        }
        let vals = decode(f, &data[pos + 3..pos + f.length]);
        match f.name.as_str() {
            "FMTU" => {
                let get = |k: &str| f.labels.iter().position(|l| l == k).map(|i| &vals[i]);
                if let (Some(Value::Num(ty)), Some(Value::Text(m))) = (get("FmtType"), get("MultIds")) {
                    units.push((*ty as u8, m.clone()));
                }
            }
            "MULT" => {
                let get = |k: &str| f.labels.iter().position(|l| l == k).map(|i| &vals[i]);
                if let (Some(Value::Num(id)), Some(Value::Num(m))) = (get("Id"), get("Mult")) {
                    mults.insert(*id as u8 as char, *m);
                }
            }
            _ => {}
        }
        let entry = log.messages.entry(f.name.clone()).or_insert_with(|| (f.labels.clone(), Vec::new()));
        entry.1.push(vals);
        pos += f.length;
    }
    if pos < data.len() && !log.truncated {
        log.truncated = true;
    }
    // ArduPilot's standard multipliers, where the log has no MULT messages.
    for (id, m) in [('-', 1.0), ('?', 1.0), ('0', 1.0), ('1', 1.0), ('2', 1e2), ('B', 1e-2), ('C', 1e-3), ('F', 1e-6)] {
        mults.entry(id).or_insert(m);
    }
    for (ty, ids) in units {
        if let Some(f) = formats.get(&ty) {
            let m: Vec<f64> = f
                .labels
                .iter()
                .enumerate()
                // '-' and '?' are "no multiplier" (ArduPilot's table gives '-' as 0, meaning none).
                .map(|(i, _)| match ids.chars().nth(i) {
                    Some('-') | Some('?') | None => 1.0,
                    Some(c) => mults.get(&c).copied().filter(|m| *m != 0.0).unwrap_or(1.0),
                })
                .collect();
            log.multipliers.insert(f.name.clone(), m);
        }
    }
    Ok(log)
}

impl DfLog {
    /// The values of `msg.field`, scaled by its multiplier, with the rows' `TimeUS` in seconds.
    pub fn series(&self, msg: &str, field: &str) -> Option<Vec<(f64, f64)>> {
        let (labels, rows) = self.messages.get(msg)?;
        let i = labels.iter().position(|l| l == field)?;
        let t = labels.iter().position(|l| l == "TimeUS")?;
        let mult =
            |k: usize, default: f64| self.multipliers.get(msg).and_then(|m| m.get(k)).copied().unwrap_or(default);
        let (mt, mv) = (mult(t, 1e-6), mult(i, 1.0));
        Some(
            rows.iter()
                .filter_map(|r| match (&r[t], &r[i]) {
                    (Value::Num(t), Value::Num(v)) => Some((t * mt, v * mv)),
                    _ => None,
                })
                .collect(),
        )
    }
    /// The parameters (`PARM`), each with its values in the order logged.
    pub fn params_logged(&self) -> Vec<(String, Vec<f64>)> {
        let mut out: Vec<(String, Vec<f64>)> = Vec::new();
        if let Some((labels, rows)) = self.messages.get("PARM") {
            let (Some(n), Some(v)) =
                (labels.iter().position(|l| l == "Name"), labels.iter().position(|l| l == "Value"))
            else {
                return out;
            };
            for r in rows {
                if let (Value::Text(k), Value::Num(x)) = (&r[n], &r[v]) {
                    match out.iter_mut().find(|(m, _)| m == k) {
                        Some((_, vals)) => vals.push(*x),
                        None => out.push((k.clone(), vec![*x])),
                    }
                }
            }
        }
        out
    }
    /// The parameters (`PARM`), the last value of each.
    pub fn params(&self) -> HashMap<String, f64> {
        self.params_logged().into_iter().filter_map(|(k, v)| v.last().map(|x| (k, *x))).collect()
    }
}

/// One axis's signals from a DataFlash log, with what was read.
pub struct DfSignals {
    pub u: Series,
    pub y: Series,
    pub r: Series,
    /// `SIDD.Targ`, the sweep.
    pub injection: Option<Series>,
    pub sources: Vec<(String, String)>,
    pub warnings: Vec<String>,
    pub truncated: bool,
    /// The log's time (s) that is 0 in the series.
    pub t0: f64,
}

/// Reads `path` for axis `axis` (0, 1, 2) for identification: the rate loop's signals and the
/// System ID sweep that excited them; an error names what is missing.
pub fn read(path: &Path, axis: usize) -> Result<DfSignals, String> {
    let (log, mut sig) = read_flight(path, axis)?;
    let params = log.params();
    let name = ["roll", "pitch", "yaw"][axis];
    let sidd = log.series("SIDD", "Targ").filter(|s| !s.is_empty());
    let sids_axis = log.series("SIDS", "Ax").and_then(|s| s.last().map(|x| x.1 as i64));
    let sid_axis = sids_axis.or(params.get("SID_AXIS").map(|&v| v as i64)).unwrap_or(0);
    let Some(sidd) = sidd else {
        return Err(format!(
            "no SIDD messages: the log holds no System ID sweep; fly the System ID mode with SID_AXIS set for the \
             {name} axis (8 for a rate sweep, 11 for a mixer sweep on pitch)"
        ));
    };
    // SID_AXIS: 1-3 angle, 4-6 recovery, 7-9 rate, 10-12 mixer (roll, pitch, yaw), 13 throttle.
    let swept = match sid_axis {
        1..=12 => Some(((sid_axis - 1) % 3) as usize),
        _ => None,
    };
    if swept.is_some_and(|s| s != axis) {
        let names = ["roll", "pitch", "yaw"];
        return Err(format!(
            "the System ID sweep excited the {} axis (SID_AXIS = {sid_axis}), not {name}",
            names[swept.unwrap_or(0)]
        ));
    }
    if swept.is_none() {
        return Err(format!("SID_AXIS = {sid_axis}: the sweep did not excite roll, pitch or yaw"));
    }
    let kind = match sid_axis {
        1..=3 => "an angle sweep, in the rate target",
        4..=6 => "a recovery sweep, in the rate target",
        7..=9 => "a rate sweep, in the rate target",
        _ => "a mixer-input sweep",
    };
    sig.sources.push(("d".to_string(), format!("SIDD.Targ (SID_AXIS = {sid_axis}: {kind}; the instrument)")));
    sig.injection =
        Some(Series { t: sidd.iter().map(|x| x.0 - sig.t0).collect(), v: sidd.iter().map(|x| x.1).collect() });
    Ok(sig)
}

/// Reads `path` for axis `axis` (0, 1, 2): the rate loop's signals of any flight (no sweep
/// needed), with the warnings about how it was logged, and the parsed log.
pub fn read_flight(path: &Path, axis: usize) -> Result<(DfLog, DfSignals), String> {
    let data = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    let log = parse(&data)?;
    let p = ["R", "P", "Y"][axis];
    let need = |field: String| {
        log.series("RATE", &field).filter(|s| !s.is_empty()).ok_or_else(|| {
            format!(
                "no RATE.{field} samples{}: log the rate controller (LOG_BITMASK bit 0, attitude fast)",
                if log.truncated { " (the log is cut short before any)" } else { "" }
            )
        })
    };
    let (out, rate, des) = (need(format!("{p}Out"))?, need(p.to_string())?, need(format!("{p}Des"))?);
    let params = log.params();
    let t0 = out[0].0.min(rate[0].0);
    let series = |v: &[(f64, f64)], scale: f64| Series {
        t: v.iter().map(|x| x.0 - t0).collect(),
        v: v.iter().map(|x| x.1 * scale).collect(),
    };
    let deg = std::f64::consts::PI / 180.0;
    let sources = vec![
        ("u".to_string(), format!("RATE.{p}Out (normalised)")),
        ("y".to_string(), format!("RATE.{p} (deg/s, as rad/s)")),
        ("r".to_string(), format!("RATE.{p}Des (deg/s, as rad/s)")),
    ];
    let mut warnings = Vec::new();
    if let Some(&mask) = params.get("LOG_BITMASK") {
        if (mask as i64) & 1 == 0 {
            warnings.push(format!(
                "LOG_BITMASK = {}: the attitude-fast bit (0) is off, so RATE is not logged at the loop rate",
                mask as i64
            ));
        }
    }
    let dt_med = {
        let mut d: Vec<f64> = rate.windows(2).map(|w| w[1].0 - w[0].0).filter(|d| *d > 0.0).collect();
        d.sort_by(f64::total_cmp);
        d.get(d.len() / 2).copied().unwrap_or(f64::INFINITY)
    };
    let loop_hz = params.get("SCHED_LOOP_RATE").copied().unwrap_or(400.0);
    if 1.0 / dt_med < 0.8 * loop_hz {
        warnings.push(format!(
            "RATE is logged at {:.0} Hz, below the {loop_hz:.0} Hz loop: the identified delay and the band's top suffer",
            1.0 / dt_med
        ));
    }
    if log.skipped > 0 {
        warnings.push(format!("{} bytes were not part of any message (damage?) and were skipped", log.skipped));
    }
    let sig = DfSignals {
        u: series(&out, 1.0),
        y: series(&rate, deg),
        r: series(&des, deg),
        injection: None,
        sources,
        warnings,
        truncated: log.truncated,
        t0,
    };
    Ok((log, sig))
}
