//! Writes the simulated flights of the documentation as PX4 ULog files (the flight model is
//! the test suite's, `tests/it/common/flight.rs`, seeded):
//!
//! ```text
//! cargo run --release --example write_flight_logs -- flight.ulg
//! cargo run --release --example write_flight_logs -- --bench bench.ulg
//! ```
//!
//! * `FILE`: the reference flight (100 s, 1 kHz, a rate-setpoint sweep: the README's example,
//!   which `docs/rerun-readme.py` and `docs/make-figures.sh` make), and beside it
//!   `flight-torque.ulg`, the same vehicle with the sweep added to the torque command, and
//!   `flight.csv`, the reference flight's `time_s,u,y,r` (for the Python guide);
//! * `--bench FILE`: a 125 s flight for timing the whole process
//!   (`time tune identify FILE --axis pitch --from 2 --to 122`);
//! * `--fly PARAMS FILE`: the same vehicle flown with the pitch gains and filters of a PX4
//!   parameter file (`tune --emit px4`), 60 s of a pilot's stick inputs in rate mode, logged
//!   with those parameters: the flight after the tune, for `tune review`.

#[path = "../tests/it/common/flight.rs"]
#[allow(dead_code)]
mod flight;
#[path = "../tests/it/common/ulog_writer.rs"]
#[allow(dead_code)]
mod ulog_writer;

use flight::Flight;
use std::path::Path;
use std::process::ExitCode;

fn write(path: &Path, f: &Flight) -> Result<(), String> {
    let (u, y, r) = f.fly();
    std::fs::write(path, ulog_writer::px4_log(1, &u, &y, &r)).map_err(|e| format!("{}: {e}", path.display()))
}

/// The reference vehicle flown with the pitch loop of `params`, logged with them.
fn fly(params: &Path, path: &Path) -> Result<(), String> {
    let text = std::fs::read_to_string(params).map_err(|e| format!("{}: {e}", params.display()))?;
    let file = attune::autopilot::ParamFile::parse(&text).map_err(|e| format!("{}: {e}", params.display()))?;
    let get = |n: &str| file.get(n).ok_or_else(|| format!("{}: no {n}", params.display()));
    let k = file.get("MC_PITCHRATE_K").unwrap_or(1.0);
    let mut f = Flight::reference();
    f.gains = [get("MC_PITCHRATE_P")? * k, get("MC_PITCHRATE_I")? * k, get("MC_PITCHRATE_D")? * k, get("MC_PITCH_P")?];
    f.gyro_hz = file.get("IMU_GYRO_CUTOFF").unwrap_or(f.gyro_hz);
    f.dterm_hz = file.get("IMU_DGYRO_CUTOFF").unwrap_or(f.dterm_hz);
    f.rate_hz = file.get("IMU_GYRO_RATEMAX").unwrap_or(f.rate_hz);
    f.att_every = (f.rate_hz / file.get("IMU_INTEG_RATE").unwrap_or(250.0)).round().max(1.0) as usize;
    f.sticks = Some(60f64.to_radians());
    f.duration = 60.0;
    f.seed = 11;
    let (u, y, r) = f.fly();
    let logged: Vec<(&str, f32)> = file.values.iter().map(|(n, v)| (n.as_str(), *v as f32)).collect();
    std::fs::write(path, ulog_writer::px4_log_with_params(1, &u, &y, &r, &logged))
        .map_err(|e| format!("{}: {e}", path.display()))
}

fn run(args: &[String]) -> Result<(), String> {
    match args {
        [flag, path] if flag == "--bench" => {
            let mut f = Flight::reference();
            f.duration = 125.0;
            f.chirp.3 = 95.0;
            write(Path::new(path), &f)
        }
        [path] if !path.starts_with('-') => {
            let path = Path::new(path);
            write(path, &Flight::reference())?;
            let (u, y, r) = Flight::reference().fly();
            // r is published every 4th sample: held between its updates, at u's stamps.
            let mut csv = String::from("time_s,u,y,r\n");
            let mut j = 0;
            for k in 0..u.t.len() {
                while j + 1 < r.t.len() && r.t[j + 1] <= u.t[k] {
                    j += 1;
                }
                csv += &format!("{:?},{:?},{:?},{:?}\n", u.t[k], u.v[k], y.v[k], r.v[j]);
            }
            std::fs::write(path.with_file_name("flight.csv"), csv).map_err(|e| format!("flight.csv: {e}"))?;
            let mut f = Flight::reference();
            f.torque_sweep = Some(0.1);
            f.doublets = (6.0, 0.05);
            write(&path.with_file_name("flight-torque.ulg"), &f)
        }
        [flag, params, path] if flag == "--fly" => fly(Path::new(params), Path::new(path)),
        _ => Err("usage: write_flight_logs FILE.ulg | --bench FILE.ulg | --fly PARAMS FILE.ulg".into()),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
