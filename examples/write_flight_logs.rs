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
//!   `flight-torque.ulg`, the same vehicle with the sweep added to the torque command;
//! * `--bench FILE`: a 125 s flight for timing the whole process
//!   (`time tune identify FILE --axis pitch --from 2 --to 122`).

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
            let mut f = Flight::reference();
            f.torque_sweep = Some(0.1);
            f.doublets = (6.0, 0.05);
            write(&path.with_file_name("flight-torque.ulg"), &f)
        }
        _ => Err("usage: write_flight_logs FILE.ulg | --bench FILE.ulg".into()),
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
