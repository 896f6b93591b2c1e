//! PX4 ULog flight logs into the signals of one axis, with px4-ulog's streaming reader
//! (`docs/ulog.md` compares the Rust readers and says why this one).
//!
//! Per axis index (roll 0, pitch 1, yaw 2):
//! * input: `vehicle_torque_setpoint.xyz[i]`, or `actuator_controls_0.control[i]` in older logs;
//! * output: `vehicle_angular_velocity.xyz[i]` (the rate controller's filtered gyro), or
//!   `sensor_combined.gyro_rad[i]`;
//! * reference: `vehicle_rates_setpoint.roll|pitch|yaw`.
//!
//! Each sample is stamped at `timestamp_sample` where the topic has it: PX4's torque setpoint
//! carries the stamp of the gyro sample it was computed from, so the delay identified is the one
//! the controller sees (computation, output and half a sample of hold included). Instance 0 of
//! each topic is read. Times are seconds from the first input or output sample ("log time", what
//! `--from`/`--to` refer to).

use attune::ident::Series;
use px4_ulog::stream_parser::{read_file_with_simple_callback, Message, SimpleCallbackResult};
use std::collections::HashMap;
use std::path::Path;

/// One axis's signals from a log, with what was read.
pub struct LogSignals {
    pub u: Series,
    pub y: Series,
    pub r: Option<Series>,
    /// `topic.field` of each signal, and whether it was stamped at `timestamp_sample`.
    pub sources: Vec<(String, String, bool)>,
    /// Dropouts (`O` messages): total milliseconds lost.
    pub dropout_ms: u64,
    /// The log ended cleanly; otherwise why not.
    pub incomplete: Option<String>,
    /// `vehicle_land_detected.landed` over time.
    pub landed: Vec<(f64, bool)>,
    /// The vehicle's parameters logged at the start.
    pub params: HashMap<String, f64>,
}

struct Want {
    topic: &'static str,
    field: String,
    /// Samples (t µs, value) per candidate.
    data: Vec<(u64, f64)>,
    stamped: Option<bool>,
}

/// One wanted field of a subscription: which [`Want`] it fills and its parsers.
struct Fields {
    want: usize,
    ts: px4_ulog::stream_parser::model::FieldParser<u64>,
    stamped: bool,
    value: px4_ulog::stream_parser::model::FieldParser<f32>,
    published: Option<px4_ulog::stream_parser::model::FieldParser<u64>>,
}

/// The parameters of a ULog, each with its values in the order logged (the initial value,
/// then any change in flight).
pub fn read_params(path: &Path) -> Result<Vec<(String, Vec<f64>)>, String> {
    let p = path.to_str().ok_or_else(|| format!("{}: the path is not UTF-8", path.display()))?;
    let mut order: Vec<String> = Vec::new();
    let mut values: HashMap<String, Vec<f64>> = HashMap::new();
    let previous_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let parsed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        read_file_with_simple_callback(p, &mut |m: &Message| {
            if let Message::ParameterMessage(pm) = m {
                let (n, v) = match pm {
                    px4_ulog::stream_parser::model::ParameterMessage::Float(n, v, _) => (n.to_string(), *v as f64),
                    px4_ulog::stream_parser::model::ParameterMessage::Int32(n, v, _) => (n.to_string(), *v as f64),
                };
                if !values.contains_key(&n) {
                    order.push(n.clone());
                }
                values.entry(n).or_default().push(v);
            }
            SimpleCallbackResult::KeepReading
        })
    }));
    std::panic::set_hook(previous_hook);
    match parsed {
        Err(_) => return Err(format!("{}: not a readable ULog file: corrupt or truncated data", path.display())),
        Ok(Err(e)) => return Err(format!("{}: not a readable ULog file: {}", path.display(), short(&format!("{e}")))),
        Ok(Ok(_)) => {}
    }
    Ok(order
        .into_iter()
        .map(|n| {
            let v = values.remove(&n).unwrap_or_default();
            (n, v)
        })
        .collect())
}

/// Reads `path` for axis `axis` (0, 1, 2); an error names what is missing.
pub fn read(path: &Path, axis: usize) -> Result<LogSignals, String> {
    let rate_field = ["roll", "pitch", "yaw"][axis].to_string();
    let mut wants = [
        Want { topic: "vehicle_torque_setpoint", field: format!("xyz[{axis}]"), data: Vec::new(), stamped: None },
        Want { topic: "actuator_controls_0", field: format!("control[{axis}]"), data: Vec::new(), stamped: None },
        Want { topic: "vehicle_angular_velocity", field: format!("xyz[{axis}]"), data: Vec::new(), stamped: None },
        Want { topic: "sensor_combined", field: format!("gyro_rad[{axis}]"), data: Vec::new(), stamped: None },
        Want { topic: "vehicle_rates_setpoint", field: rate_field, data: Vec::new(), stamped: None },
    ];
    let mut landed = Vec::new();
    let mut dropout_ms = 0u64;
    let mut params = HashMap::new();
    let mut field_error: Option<String> = None;
    let mut parsers: Vec<Option<Vec<Fields>>> = Vec::new();
    let p = path.to_str().ok_or_else(|| format!("{}: the path is not UTF-8", path.display()))?;
    // px4-ulog panics on some corrupt files (a slice index past the end) and prints whole
    // buffers in its errors: the parse runs under catch_unwind with the panic message kept from
    // the terminal, and an error is cut to its first line.
    let previous_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let parsed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        read_file_with_simple_callback(p, &mut |m: &Message| {
            match m {
                Message::Data(d) => {
                    let f = d.flattened_format;
                    if d.multi_id.value() != 0 {
                        return SimpleCallbackResult::KeepReading;
                    }
                    let name = f.message_name();
                    if name == "vehicle_land_detected" {
                        if let Ok(fp) = f.get_field_parser::<bool>("landed") {
                            let t = f.get_field_parser::<u64>("timestamp").map(|p| p.parse(d.data)).unwrap_or(0);
                            landed.push((t as f64 * 1e-6, fp.parse(d.data)));
                        }
                        return SimpleCallbackResult::KeepReading;
                    }
                    // The field parsers of a subscription, found by name once (a hash lookup per
                    // field and message was a tenth of reading a log).
                    let id = usize::from(d.msg_id);
                    if parsers.len() <= id {
                        parsers.resize_with(id + 1, || None);
                    }
                    let entries = parsers[id].get_or_insert_with(|| {
                        let mut v = Vec::new();
                        for (k, w) in wants.iter().enumerate().filter(|(_, w)| w.topic == name) {
                            let ts = f.get_field_parser::<u64>("timestamp_sample");
                            let stamped = ts.is_ok();
                            let Ok(ts) = ts.or_else(|_| f.get_field_parser::<u64>("timestamp")) else {
                                continue;
                            };
                            match f.get_field_parser::<f32>(&w.field) {
                                Ok(value) => v.push(Fields {
                                    want: k,
                                    ts,
                                    stamped,
                                    value,
                                    published: f.get_field_parser::<u64>("timestamp").ok(),
                                }),
                                Err(e) => {
                                    field_error.get_or_insert(format!("{name} has no float field {} ({e:?})", w.field));
                                }
                            }
                        }
                        v
                    });
                    for e in entries.iter() {
                        let w = &mut wants[e.want];
                        w.stamped = Some(e.stamped);
                        // A zero timestamp_sample (not filled in) falls back to the publication time.
                        let t = match e.ts.parse(d.data) {
                            0 => e.published.as_ref().map(|p| p.parse(d.data)).unwrap_or(0),
                            t => t,
                        };
                        w.data.push((t, e.value.parse(d.data) as f64));
                    }
                }
                Message::DropoutMessage(o) => dropout_ms += o.duration_ms as u64,
                Message::ParameterMessage(pm) => match pm {
                    px4_ulog::stream_parser::model::ParameterMessage::Float(n, v, _) => {
                        params.insert(n.to_string(), *v as f64);
                    }
                    px4_ulog::stream_parser::model::ParameterMessage::Int32(n, v, _) => {
                        params.insert(n.to_string(), *v as f64);
                    }
                },
                _ => {}
            }
            SimpleCallbackResult::KeepReading
        })
    }));
    std::panic::set_hook(previous_hook);
    let completeness = match parsed {
        Err(_) => return Err(format!("{}: not a readable ULog file: corrupt or truncated data", path.display())),
        Ok(Err(e)) => return Err(format!("{}: not a readable ULog file: {}", path.display(), short(&format!("{e}")))),
        Ok(Ok(c)) => c,
    };
    let incomplete = completeness.is_incomplete().then(|| format!("{completeness:?}"));
    let mut pick = |a: usize, b: usize, what: &str| -> Result<(Series, (String, String, bool)), String> {
        let k = if !wants[a].data.is_empty() { a } else { b };
        if wants[k].data.is_empty() {
            return Err(format!(
                "{}: no {what}: the log has no data for {}.{} nor {}.{}{}",
                path.display(),
                wants[a].topic,
                wants[a].field,
                wants[b].topic,
                wants[b].field,
                field_error.as_ref().map(|e| format!(" ({e})")).unwrap_or_default()
            ));
        }
        let w = &mut wants[k];
        let data = std::mem::take(&mut w.data);
        let s = Series { t: data.iter().map(|x| x.0 as f64 * 1e-6).collect(), v: data.iter().map(|x| x.1).collect() };
        Ok((s, (w.topic.to_string(), w.field.clone(), w.stamped.unwrap_or(false))))
    };
    let (mut u, su) = pick(0, 1, "input")?;
    let (mut y, sy) = pick(2, 3, "output")?;
    let mut sources = vec![su, sy];
    let r = match pick(4, 4, "reference") {
        Ok((r, sr)) => {
            sources.push(sr);
            Some(r)
        }
        Err(_) => None,
    };
    // Log time: seconds from the first input or output sample (PX4 stamps in µs since boot, SITL
    // sometimes since the epoch).
    let t_ref = u.t[0].min(y.t[0]);
    let mut r = r;
    for s in [Some(&mut u), Some(&mut y), r.as_mut()].into_iter().flatten() {
        s.t.iter_mut().for_each(|t| *t -= t_ref);
    }
    let landed = landed.into_iter().map(|(t, l)| (t - t_ref, l)).collect();
    Ok(LogSignals { u, y, r, sources, dropout_ms, incomplete, landed, params })
}

/// The first line of a parser's message, at most 120 characters.
fn short(msg: &str) -> String {
    let line = msg.lines().next().unwrap_or("").trim();
    if line.chars().count() > 120 {
        line.chars().take(117).collect::<String>() + "..."
    } else {
        line.to_string()
    }
}

/// The integration tests' ULog writer, for the reader's own test.
#[cfg(test)]
#[path = "../../../../tests/it/common/ulog_writer.rs"]
mod ulog_writer;

#[cfg(test)]
mod tests {
    use super::ulog_writer;
    use attune::ident::Series;

    /// Seeded mutations (byte flips, cuts, repeated blocks) of a real PX4 log and of the test
    /// writer's: the reader never panics, and its errors are one short line (px4-ulog panicked
    /// on 19 of 1,000 such files and printed 30,000-character messages for 124).
    #[test]
    fn mutated_logs_never_panic_the_reader_and_errors_are_one_short_line() {
        use rand::{Rng, SeedableRng};
        let t: Vec<f64> = (0..400).map(|k| 0.5 + k as f64 * 0.001).collect();
        let u = Series { t: t.clone(), v: t.iter().map(|x| (x * 7.0).sin() * 0.3).collect() };
        let r = Series { t: t.iter().step_by(4).copied().collect(), v: t.iter().step_by(4).map(|x| x * 0.1).collect() };
        let real =
            std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/ulog/sample_px4_events.ulg")).unwrap();
        let bases = [ulog_writer::px4_log(1, &u, &u, &r), real];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(19);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.ulg");
        let (mut errors, mut read) = (0, 0);
        for k in 0..300 {
            let mut b = bases[k % 2].clone();
            match k % 3 {
                0 => {
                    for _ in 0..rng.random_range(1..20) {
                        let i = rng.random_range(0..b.len());
                        b[i] ^= 1 << rng.random_range(0..8);
                    }
                }
                1 => b.truncate(rng.random_range(16..b.len())),
                _ => {
                    let (i, n) = (rng.random_range(16..b.len() - 64), rng.random_range(1..64));
                    let block = b[i..i + n].to_vec();
                    let at = rng.random_range(16..b.len());
                    b.splice(at..at, block.iter().cycle().take(n * rng.random_range(1..4)).copied());
                }
            }
            std::fs::write(&p, &b).unwrap();
            match super::read(&p, 1) {
                Ok(_) => read += 1,
                Err(e) => {
                    errors += 1;
                    assert!(!e.contains('\n') && e.len() < 400, "mutation {k}: {} characters: {e}", e.len());
                }
            }
        }
        eprintln!("300 mutations: {read} read, {errors} refused");
    }

    #[test]
    fn the_test_writer_s_logs_read_back_exactly() {
        let t: Vec<f64> = (0..50).map(|k| 0.5 + k as f64 * 0.001).collect();
        let u = Series { t: t.clone(), v: t.iter().map(|x| (x * 7.0).sin() * 0.3).collect() };
        let y = Series { t: t.clone(), v: t.iter().map(|x| (x * 3.0).cos()).collect() };
        let r = Series { t: t.iter().step_by(4).copied().collect(), v: t.iter().step_by(4).map(|x| x * 0.1).collect() };
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.ulg");
        std::fs::write(&p, ulog_writer::px4_log(1, &u, &y, &r)).unwrap();
        let l = super::read(&p, 1).unwrap();
        assert!(l.incomplete.is_none());
        assert_eq!(l.sources[0], ("vehicle_torque_setpoint".to_string(), "xyz[1]".to_string(), true));
        // Values are float32 in the log; times are whole microseconds, relative to the first sample.
        for (a, b) in [(&l.u, &u), (&l.y, &y)] {
            assert_eq!(a.v.len(), b.v.len());
            for k in 0..a.v.len() {
                assert_eq!(a.v[k], b.v[k] as f32 as f64);
                assert!((a.t[k] - (b.t[k] - b.t[0])).abs() < 1e-6, "{} vs {}", a.t[k], b.t[k] - b.t[0]);
            }
        }
        let lr = l.r.unwrap();
        assert_eq!(lr.v, r.v.iter().map(|v| *v as f32 as f64).collect::<Vec<_>>());
        assert_eq!(l.params.get("SDLOG_PROFILE"), Some(&25.0));
        // Another axis reads its own component (zeros here).
        assert!(super::read(&p, 0).unwrap().u.v.iter().all(|&v| v == 0.0));
        // A missing topic is named.
        let bare = ulog_writer::write(&[], &[], 0);
        std::fs::write(&p, bare).unwrap();
        let e = super::read(&p, 1).err().unwrap();
        assert!(e.contains("vehicle_torque_setpoint.xyz[1]") && e.contains("actuator_controls_0"), "{e}");
    }
}
