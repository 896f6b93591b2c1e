//! `tune review` (issue 23): simulated flights with stick inputs and known gains, PX4 (ULog)
//! and ArduPilot (DataFlash). The measured step against the generator's true step; the
//! model's prediction with the gains the log records; a flight flown with other gains than the
//! log says; a quiet stick; a vibration peak.

use crate::common;
use common::flight::{Flight, Law};
use common::tune_json;

/// The reference pitch flight with a pilot on the sticks in rate mode (±60 deg/s), 60 s.
fn stick_flight() -> Flight {
    let mut f = Flight::reference();
    f.sticks = Some(60f64.to_radians());
    f.duration = 60.0;
    f.seed = 11;
    f
}

/// PX4's parameters of the flight's loop, with rate gains `g` `[P, I, D]`.
fn px4_params(f: &Flight, g: [f64; 3]) -> Vec<(&'static str, f32)> {
    vec![
        ("MC_PITCHRATE_P", g[0] as f32),
        ("MC_PITCHRATE_I", g[1] as f32),
        ("MC_PITCHRATE_D", g[2] as f32),
        ("MC_PITCHRATE_K", 1.0),
        ("MC_PITCHRATE_FF", 0.0),
        ("MC_PITCH_P", f.gains[3] as f32),
        ("IMU_GYRO_CUTOFF", f.gyro_hz as f32),
        ("IMU_DGYRO_CUTOFF", f.dterm_hz as f32),
        ("IMU_INTEG_RATE", (f.rate_hz / f.att_every as f64) as f32),
        ("IMU_GYRO_NF0_FRQ", 0.0),
        ("IMU_GYRO_NF1_FRQ", 0.0),
    ]
}

/// The flight's true plant as a model file: the rate dynamics with the motor and computation
/// delay (the loop adds its own hold and gyro filter).
fn truth_model(dir: &std::path::Path, f: &Flight) -> std::path::PathBuf {
    let p = dir.join("truth.toml");
    let v = |c: &[f64]| c.iter().map(|x| format!("{x:e}")).collect::<Vec<_>>().join(", ");
    std::fs::write(
        &p,
        format!(
            "axis = \"pitch\"\n[tf]\nnum = [{}]\nden = [{}]\ndelay = {}\n",
            v(f.plant.num()),
            v(f.plant.den()),
            f.plant_delay + f.compute_delay
        ),
    )
    .unwrap();
    p
}

fn write_ulog(dir: &std::path::Path, name: &str, f: &Flight, logged: [f64; 3]) -> std::path::PathBuf {
    let (u, y, r) = f.fly();
    let p = dir.join(name);
    std::fs::write(&p, common::ulog_writer::px4_log_with_params(1, &u, &y, &r, &px4_params(f, logged))).unwrap();
    p
}

fn step_of(v: &serde_json::Value, key: &str) -> Vec<f64> {
    v[key].as_array().unwrap_or_else(|| panic!("no {key}: {v}")).iter().map(|x| x.as_f64().unwrap()).collect()
}

/// Root mean square difference of the measured step and the flight's true step.
fn error_to_truth(v: &serde_json::Value, f: &Flight) -> f64 {
    let m = step_of(&v["measured"], "y");
    let dt = v["measured"]["t"][1].as_f64().unwrap();
    let truth = f.true_rate_step((m.len() as f64 * dt * f.rate_hz) as usize + 2);
    let at = |t: f64| truth[((t * f.rate_hz).round() as usize).min(truth.len() - 1)];
    let e: Vec<f64> = m.iter().enumerate().map(|(k, y)| y - at(k as f64 * dt)).collect();
    (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt()
}

#[test]
fn a_px4_stick_flight_is_measured_and_predicted_and_other_gains_are_caught() {
    let dir = tempfile::tempdir().unwrap();
    let f = stick_flight();
    let model = truth_model(dir.path(), &f);
    let [kp, ki, kd, _] = f.gains;
    let log = write_ulog(dir.path(), "flight.ulg", &f, [kp, ki, kd]);
    let (code, v) =
        tune_json(&["review", log.to_str().unwrap(), "--axis", "pitch", "--model", model.to_str().unwrap()]);
    let err = error_to_truth(&v, &f);
    eprintln!(
        "PX4: measured vs true step {err:.4} rms; spread {}; excited {} Hz; confidence {}; vs prediction {} rms; {}",
        v["measured"]["spread_rms"],
        v["measured"]["excited_hz"],
        v["measured"]["confidence"],
        v["prediction"]["rms_error"],
        v["prediction"]["verdict"]
    );
    eprintln!("figures {} / {}", v["measured"]["figures"], v["prediction"]["figures"]);
    assert_eq!(code, Some(0), "{v}");
    assert!(err < 0.03, "{err}");
    assert_eq!(v["measured"]["confidence"], "good", "{}", v["measured"]["confidence_reason"]);
    assert_eq!(v["prediction"]["gains"]["kp"].as_f64().unwrap() as f32, kp as f32, "the gains the log records");
    // Flown with 1.6 times the P and D the log records (the log says one thing, the vehicle
    // flies another).
    let mut hot = f.clone();
    hot.gains[0] *= 1.6;
    hot.gains[2] *= 1.6;
    let log = write_ulog(dir.path(), "hot.ulg", &hot, [kp, ki, kd]);
    let (code, v) =
        tune_json(&["review", log.to_str().unwrap(), "--axis", "pitch", "--model", model.to_str().unwrap()]);
    let err = error_to_truth(&v, &hot);
    eprintln!(
        "PX4 hot: measured vs true {err:.4}; vs prediction {} rms; {} {}",
        v["prediction"]["rms_error"], v["prediction"]["verdict"], v["prediction"]["reason"]
    );
    assert_eq!(code, Some(1), "{v}");
}

/// ArduPilot's parameters of the flight's loop (`AC_PID` with the flight's filters), with rate
/// gains `g`.
fn ardupilot_params(f: &Flight, g: [f64; 3], fltt: f64, flte: f64) -> Vec<(&'static str, f32)> {
    vec![
        ("ATC_RAT_PIT_P", g[0] as f32),
        ("ATC_RAT_PIT_I", g[1] as f32),
        ("ATC_RAT_PIT_D", g[2] as f32),
        ("ATC_RAT_PIT_FF", 0.0),
        ("ATC_RAT_PIT_FLTT", fltt as f32),
        ("ATC_RAT_PIT_FLTE", flte as f32),
        ("ATC_RAT_PIT_FLTD", f.dterm_hz as f32),
        ("ATC_ANG_PIT_P", f.gains[3] as f32),
    ]
}

#[test]
fn an_ardupilot_stick_flight_is_measured_and_predicted_and_other_gains_are_caught() {
    let dir = tempfile::tempdir().unwrap();
    let (fltt, flte) = (20.0, 0.0);
    let mut f = stick_flight();
    f.rate_hz = 400.0;
    f.att_every = 1;
    f.gyro_hz = 80.0;
    f.dterm_hz = 20.0;
    f.law = Law::ArduPilot { fltt_hz: fltt, flte_hz: flte };
    let model = truth_model(dir.path(), &f);
    let [kp, ki, kd, _] = f.gains;
    let write = |name: &str, flown: &Flight| {
        let p = dir.path().join(name);
        let bytes = common::dataflash_writer::flight_log(flown, &ardupilot_params(&f, [kp, ki, kd], fltt, flte));
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let log = write("flight.bin", &f);
    let (code, v) =
        tune_json(&["review", log.to_str().unwrap(), "--axis", "pitch", "--model", model.to_str().unwrap()]);
    let err = error_to_truth(&v, &f);
    eprintln!(
        "ArduPilot: measured vs true step {err:.4} rms; spread {}; excited {} Hz; {}; vs prediction {} rms; {}",
        v["measured"]["spread_rms"],
        v["measured"]["excited_hz"],
        v["measured"]["confidence"],
        v["prediction"]["rms_error"],
        v["prediction"]["verdict"]
    );
    assert_eq!(code, Some(0), "{v}");
    assert!(err < 0.03, "{err}");
    assert_eq!(v["autopilot"]["name"], "ardupilot");
    // Flown with 0.6 times the P and D the log records (this loop overshoots by 60 % as it
    // is: more gain is near its stability limit).
    let mut soft = f.clone();
    soft.gains[0] *= 0.6;
    soft.gains[2] *= 0.6;
    let log = write("soft.bin", &soft);
    let (code, v) =
        tune_json(&["review", log.to_str().unwrap(), "--axis", "pitch", "--model", model.to_str().unwrap()]);
    let err = error_to_truth(&v, &soft);
    eprintln!(
        "ArduPilot soft: measured vs true {err:.4}; vs prediction {} rms; {}",
        v["prediction"]["rms_error"], v["prediction"]["verdict"]
    );
    assert_eq!(code, Some(1), "{v}");
    assert!(err < 0.03, "{err}");
}

#[test]
fn a_quiet_stick_is_refused_and_a_vibration_is_found_without_a_model() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = stick_flight();
    f.sticks = Some(2f64.to_radians());
    let [kp, ki, kd, _] = f.gains;
    let log = write_ulog(dir.path(), "quiet.ulg", &f, [kp, ki, kd]);
    let out = common::tune().args(["review", log.to_str().unwrap(), "--axis", "pitch"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(3), "{text}");
    assert!(text.contains("refused") && text.contains("fly stick inputs"), "{text}");
    // A 150 Hz propeller vibration: a peak, and no notch configured to take it.
    let mut f = stick_flight();
    f.vibration = Some((0.3, 150.0));
    let log = write_ulog(dir.path(), "shaky.ulg", &f, [kp, ki, kd]);
    let plots = dir.path().join("figs");
    let out = common::tune()
        .args(["review", log.to_str().unwrap(), "--axis", "pitch", "--plot", plots.to_str().unwrap()])
        .output()
        .unwrap();
    let (text, err) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    eprintln!("{text}{err}");
    assert_eq!(out.status.code(), Some(0), "{text}{err}");
    assert!(text.contains("150.0 Hz (+"), "{text}");
    assert!(err.contains("peak at 150 Hz") && err.contains("notch"), "{err}");
    for fig in ["review.svg", "noise.svg"] {
        let svg = std::fs::read_to_string(plots.join(fig)).unwrap();
        roxmltree::Document::parse(&svg).unwrap();
    }
    // No prediction without a model.
    let (_, v) = tune_json(&["review", log.to_str().unwrap(), "--axis", "pitch"]);
    assert!(v["prediction"].is_null() && v["measured"]["y"].is_array());
}

#[test]
fn bad_options_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("f.csv");
    std::fs::write(&csv, "time_s,u,y,r\n0,0,0,0\n0.001,0,0,0\n").unwrap();
    let fake_bin = dir.path().join("f.bin");
    std::fs::write(&fake_bin, "not a log").unwrap();
    let model = dir.path().join("m.toml");
    std::fs::write(&model, "[tf]\nnum = [1]\nden = [1, 1]\n").unwrap();
    for (args, says) in [
        (vec![csv.to_str().unwrap(), "--axis", "pitch", "--length", "5"], "--length"),
        (vec![csv.to_str().unwrap(), "--axis", "pitch", "--model", model.to_str().unwrap()], "--autopilot"),
        (vec![fake_bin.to_str().unwrap(), "--axis", "pitch"], "not a DataFlash log"),
        (
            vec![csv.to_str().unwrap(), "--axis", "pitch", "--model", "missing.toml", "--autopilot", "px4"],
            "no such file",
        ),
    ] {
        let out = common::tune().arg("review").args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says) && out.stdout.is_empty(), "{args:?}: {err}");
    }
}

#[test]
fn regression_a_torque_model_predicts_what_its_normalised_twin_does_with_a_feed_forward() {
    // The prediction once scaled the gains to a torque model's units but not the feed-forward:
    // with MC_PITCHRATE_FF set, a model in N·m (torque_nm_per_unit = 2) predicted another step
    // than the same plant in normalised units.
    let dir = tempfile::tempdir().unwrap();
    let f = stick_flight();
    let [kp, ki, kd, _] = f.gains;
    let log = write_ulog(dir.path(), "flight.ulg", &f, [kp, ki, kd]);
    let normalised = truth_model(dir.path(), &f);
    let text = std::fs::read_to_string(&normalised).unwrap();
    let num: Vec<f64> = f.plant.num().iter().map(|c| c / 2.0).collect();
    let torque = dir.path().join("torque.toml");
    let v = |c: &[f64]| c.iter().map(|x| format!("{x:e}")).collect::<Vec<_>>().join(", ");
    let body = text.replacen(&format!("num = [{}]", v(f.plant.num())), &format!("num = [{}]", v(&num)), 1);
    std::fs::write(&torque, format!("input = \"torque\"\ntorque_nm_per_unit = 2.0\n{body}")).unwrap();
    let step = |model: &std::path::Path| {
        let (_, v) = tune_json(&[
            "review",
            log.to_str().unwrap(),
            "--axis",
            "pitch",
            "--model",
            model.to_str().unwrap(),
            "--set",
            "MC_PITCHRATE_FF=0.1",
        ]);
        step_of(&v["prediction"], "step")
    };
    let (a, b) = (step(&normalised), step(&torque));
    assert_eq!(a.len(), b.len());
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-9, "the two models predict different steps: {worst}");
}
