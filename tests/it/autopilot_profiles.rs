//! Autopilot profiles (issue 13): the loop that flies is the loop that is tuned, checked and
//! exported.

use crate::common;

use attune::autopilot::{Included, Profile, ProfileSpec};
use attune::linalg::C64;
use attune::loops::AxisPlant;
use attune::lti::TransferFunction;
use attune::spec::Axis;
use common::{tune, tune_json};
use predicates::prelude::*;

const PITCH: &str = "data/pitch.toml";

fn pitch_plant() -> AxisPlant {
    let g = TransferFunction::new(vec![9216.69, 23244.8], vec![1.0, 20.8856, 110.458, 860.449])
        .unwrap()
        .with_delay(0.006943)
        .unwrap();
    AxisPlant::new(&g).unwrap()
}

fn profile(spec: &str, sets: &[(&str, f64)]) -> Profile {
    let mut p = Profile::new(ProfileSpec::parse(spec).unwrap(), Axis::Pitch);
    for (n, v) in sets {
        p.set(n, *v).unwrap();
    }
    p
}

/// The controller row of a profile's law at `jω` for gains `g`.
fn row(p: &Profile, g: &[f64; 4], w: f64) -> [C64; 3] {
    p.loop_model(Included::default()).unwrap().law().unwrap().row(C64::new(0.0, w), g).k
}

#[test]
fn each_px4_element_changes_the_loop_as_its_formula_says() {
    let g = [0.15, 0.2, 0.003, 6.5];
    let off = [("IMU_GYRO_CUTOFF", 0.0), ("IMU_INTEG_RATE", 1000.0)];
    // The D filter alone: the paper's cascade with N = 2π·IMU_DGYRO_CUTOFF.
    let base = profile("px4@1.15", &off);
    let n = 2.0 * std::f64::consts::PI * 30.0;
    for w in [3.0, 40.0, 200.0] {
        let paper = attune::arch::cascade::row(C64::new(0.0, w), &g, Some(n)).k;
        let k = row(&base, &g, w);
        // The attitude loop at 1 kHz still holds for 0.5 ms on K_θ: its Padé all-pass.
        let hold = (1.0 - C64::new(0.0, w * 0.25e-3)) / (1.0 + C64::new(0.0, w * 0.25e-3));
        assert!((k[0] - paper[0] * hold).norm() < 1e-12 * paper[0].norm(), "ω {w}");
        assert!((k[1] - paper[1]).norm() < 1e-12 * paper[1].norm(), "ω {w}");
    }
    // The gyro low-pass multiplies the whole rate feedback by the Butterworth response.
    let with_lpf = profile("px4@1.15", &[("IMU_GYRO_CUTOFF", 40.0), ("IMU_INTEG_RATE", 1000.0)]);
    let wc = 2.0 * std::f64::consts::PI * 40.0;
    for w in [3.0, 40.0, 251.0, 600.0] {
        let s = C64::new(0.0, w);
        let b = wc * wc / (s * s + s * (std::f64::consts::SQRT_2 * wc) + wc * wc);
        let (k0, k1) = (row(&base, &g, w), row(&with_lpf, &g, w));
        assert!((k1[1] - k0[1] * b).norm() < 1e-12 * k0[1].norm(), "ω {w}");
        assert!((k1[0] - k0[0]).norm() < 1e-14 * k0[0].norm(), "the attitude path has no gyro filter");
        if w == wc {
            assert!(((k1[1] / k0[1]).norm() - 0.5f64.sqrt()).abs() < 1e-12, "−3 dB at the cutoff");
        }
    }
    // A static notch: zero response at its centre.
    let notch = profile("px4@1.15", &[("IMU_GYRO_NF0_FRQ", 80.0), ("IMU_GYRO_NF0_BW", 20.0)]);
    assert!(row(&notch, &g, 2.0 * std::f64::consts::PI * 80.0)[1].norm() < 1e-10);
    // Sampling: half a rate-loop sample of delay (plus the computation delay).
    let lm = profile("px4@1.15", &[("IMU_GYRO_RATEMAX", 250.0), ("compute_delay_ms", 0.3)])
        .loop_model(Included::default())
        .unwrap();
    assert!((lm.extra_delay - (0.5 / 250.0 + 0.3e-3)).abs() < 1e-15);
    let inc = Included { sampling: true, gyro_filter: true };
    let lm = profile("px4@1.15", &[]).loop_model(inc).unwrap();
    assert_eq!(lm.extra_delay, 0.0);
    assert!(lm.elements.rate_filter.is_identity(), "a model of the filtered gyro has the filter in it");
}

#[test]
fn ardupilot_puts_d_on_the_error_and_filters_the_target() {
    let g = [0.135, 0.135, 0.0036, 4.5];
    let p = profile("ardupilot@4.5", &[("INS_GYRO_FILTER", 0.0)]);
    let (ft, fd) = (2.0 * std::f64::consts::PI * 20.0, 2.0 * std::f64::consts::PI * 20.0);
    for w in [2.0, 30.0, 150.0] {
        let s = C64::new(0.0, w);
        let c = g[0] + g[1] / s + g[2] * s * fd / (s + fd);
        let k = row(&p, &g, w);
        // K = −C(s)·[K̃_R F_T, 1]: D acts on the error, so it reaches the attitude path too.
        assert!((k[0] + c * g[3] * ft / (s + ft)).norm() < 1e-12 * k[0].norm(), "ω {w}");
        assert!((k[1] + c).norm() < 1e-12 * k[1].norm(), "ω {w}");
    }
    // Yaw's default FLTE of 2.5 Hz sits inside the yaw rate loop.
    let yaw =
        Profile::new(ProfileSpec::parse("ardupilot").unwrap(), Axis::Yaw).loop_model(Included::default()).unwrap();
    assert_eq!(yaw.elements.error_filter.lowpass1, Some(2.0 * std::f64::consts::PI * 2.5));
    // 4.4 had no yaw D filter: modelled as the unfiltered difference, N = 2·SCHED_LOOP_RATE.
    let old =
        Profile::new(ProfileSpec::parse("ardupilot@4.4").unwrap(), Axis::Yaw).loop_model(Included::default()).unwrap();
    assert_eq!(old.deriv_filter, 800.0);
}

/// The sampled-data loop at the sampling instants, exactly (a ZOH, the plant with its exact
/// delay, aliasing summed over 4001 bands), against the continuous loop with the hold as half a
/// sample of delay: the error of the approximation the profiles use.
#[test]
fn the_hold_as_half_a_sample_of_delay_is_measured() {
    let plant = pitch_plant();
    let g = [0.1928185, 0.3858446, 0.005082899, 3.312166]; // the PX4 lbw design
    for (rate, bound) in [(400.0, 0.01), (250.0, 0.02)] {
        let t = 1.0 / rate;
        let p = profile("px4@1.15", &[("IMU_GYRO_RATEMAX", rate)]);
        let law = p.loop_model(Included::default()).unwrap().law().unwrap();
        let ws = 2.0 * std::f64::consts::PI / t;
        let mut worst = 0.0f64;
        let mut peak = (0.0f64, 0.0f64);
        for i in 1..400 {
            let w = (i as f64 / 400.0) * ws / 4.0;
            let k = law.row(C64::new(0.0, w), &g).k;
            // Aliased sums of g_θ H0 and s g_θ H0 (g_θ = G/s).
            let (mut pt, mut pq) = (C64::new(0.0, 0.0), C64::new(0.0, 0.0));
            for m in -2000i32..=2000 {
                let wk = w + m as f64 * ws;
                let s = C64::new(0.0, wk);
                let h0 = (1.0 - (-s * t).exp()) / s;
                let gr = plant.rate_response(wk);
                pt += gr / s * h0;
                pq += gr * h0;
            }
            let (pt, pq) = (pt / t, pq / t);
            let s_exact = 1.0 / (1.0 + (k[0] * pt + k[1] * pq) * -1.0);
            let s = C64::new(0.0, w);
            let gr = plant.rate_response(w) * (-s * (0.5 * t)).exp();
            let s_approx = 1.0 / (1.0 - (k[0] * gr / s + k[1] * gr));
            worst = worst.max((s_exact - s_approx).norm() / s_exact.norm());
            peak = (peak.0.max(s_exact.norm()), peak.1.max(s_approx.norm()));
        }
        eprintln!(
            "{rate} Hz: max |S_sampled − S_approx|/|S_sampled| below ω_s/4 = {worst:.2e}; peak |S| {:.5} vs {:.5}",
            peak.0, peak.1
        );
        assert!(worst < bound, "{rate} Hz: {worst}");
        assert!((peak.0 - peak.1).abs() < bound * peak.0);
    }
}

#[test]
fn the_px4_design_meets_j_r_in_px4_s_loop_where_the_pure_derivative_design_does_not() {
    let dir = tempfile::tempdir().unwrap();
    let paper = dir.path().join("paper.toml");
    assert!(tune()
        .args(["--arch", "cascade", "--req", "lbw", PITCH, "-o"])
        .arg(&paper)
        .output()
        .unwrap()
        .status
        .success());
    let p = paper.to_str().unwrap();
    let (code, v) = tune_json(&["analyze", "--req", "lbw", "--gains", p, "--autopilot", "px4@1.15", PITCH]);
    let jr_paper = v["jr"].as_f64().unwrap_or(f64::INFINITY);
    assert_eq!(code, Some(3), "the pure-derivative design in PX4's loop: J_R {jr_paper}");
    assert!(jr_paper > 1.05, "{jr_paper}");
    let (code, v) = tune_json(&["--arch", "cascade", "--req", "lbw", "--autopilot", "px4@1.15", PITCH]);
    assert!(matches!(code, Some(0) | Some(1)));
    assert!(v["jr"].as_f64().unwrap() <= 1.0 + 1e-6 && v["jr_exact"].as_f64().unwrap() <= 1.0 + 1e-6);
    assert_eq!(v["stable"], true);
    assert_eq!(v["autopilot"]["added_delay_s"], 0.00125);
}

#[test]
fn ardupilot_and_px4_designs_differ_and_neither_flies_on_the_other() {
    let (_, px4) = tune_json(&["--arch", "cascade", "--req", "lbw", "--autopilot", "px4", PITCH]);
    let (_, ap) = tune_json(&["--arch", "cascade", "--req", "lbw", "--autopilot", "ardupilot", PITCH]);
    let g = |v: &serde_json::Value, k: &str| v["gains"][k].as_f64().unwrap();
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    // D on the error adds K_D K̃_R to the rate feedback's proportional part, and ArduPilot's
    // 20 Hz gyro filter lags more than PX4's 40 Hz: the designs are not one another's.
    assert!(["kp", "kd", "kr"].iter().any(|k| rel(g(&px4, k), g(&ap, k)) > 0.1), "{} vs {}", px4["gains"], ap["gains"]);
    let inline = format!("kp={},ki={},kd={},kr={}", g(&px4, "kp"), g(&px4, "ki"), g(&px4, "kd"), g(&px4, "kr"));
    let (_, cross) = tune_json(&[
        "analyze",
        "--arch",
        "cascade",
        "--req",
        "lbw",
        "--gains",
        &inline,
        "--autopilot",
        "ardupilot",
        PITCH,
    ]);
    assert!(
        rel(cross["jr"].as_f64().unwrap_or(f64::INFINITY), px4["jr"].as_f64().unwrap()) > 0.01,
        "the PX4 gains in ArduPilot's loop: {cross}"
    );
}

#[test]
fn params_files_round_trip_through_export_and_analyze() {
    let dir = tempfile::tempdir().unwrap();
    for (ap, fmt, file) in [("px4", "px4", "v.params"), ("ardupilot", "ardupilot", "v.param")] {
        let f = dir.path().join(file);
        let out = tune()
            .args(["--arch", "cascade", "--req", "lbw", "--autopilot", ap, "--format", "json", PITCH, "--emit", fmt])
            .arg(&f)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        let tuned: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        // The vehicle's gains read back from the file give the same figures.
        let (code, v) =
            tune_json(&["analyze", "--req", "lbw", "--autopilot", ap, "--params", f.to_str().unwrap(), PITCH]);
        assert_eq!(code, Some(0), "{v}");
        for k in ["kp", "ki", "kd", "kr"] {
            let (a, b) = (v["gains"][k].as_f64().unwrap(), tuned["gains"][k].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-6 * b, "{ap} {k}: {a} vs {b}");
        }
        assert!((v["js"].as_f64().unwrap() - tuned["js"].as_f64().unwrap()).abs() < 1e-5);
        // With the vehicle's file, only the changed parameters are written: none.
        let again = dir.path().join(format!("again-{file}"));
        let out = tune()
            .args(["analyze", "--req", "lbw", "--autopilot", ap, "--params"])
            .arg(&f)
            .args([PITCH, "--emit", fmt])
            .arg(&again)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0));
        let text = std::fs::read_to_string(&again).unwrap();
        assert!(text.lines().all(|l| l.starts_with('#')), "{text}");
    }
}

#[test]
fn the_vehicle_s_filters_come_from_its_file_and_missing_ones_are_said() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("vehicle.params");
    std::fs::write(
        &f,
        "# vehicle\n1\t1\tIMU_DGYRO_CUTOFF\t15.0\t9\n1\t1\tMC_PITCH_P\t6.5\t9\n1\t1\tMC_PITCHRATE_P\t0.15\t9\n\
         1\t1\tMC_PITCHRATE_I\t0.2\t9\n1\t1\tMC_PITCHRATE_D\t0.003\t9\n",
    )
    .unwrap();
    let out = tune()
        .args(["analyze", "--req", "lbw", "--autopilot", "px4@1.14", "--params"])
        .arg(&f)
        .args(["--format", "json", PITCH])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("MC_PITCHRATE_K"), "the missing K is said: {err}");
    assert!((v["autopilot"]["deriv_filter_rad_s"].as_f64().unwrap() - 2.0 * std::f64::consts::PI * 15.0).abs() < 1e-9);
    let missing: Vec<&str> =
        v["autopilot"]["missing"].as_array().unwrap().iter().map(|x| x.as_str().unwrap()).collect();
    assert!(missing.contains(&"IMU_GYRO_CUTOFF") && !missing.contains(&"IMU_DGYRO_CUTOFF"), "{missing:?}");
    assert_eq!(v["gains"]["kr"], 6.5);
}

#[test]
fn out_of_range_values_are_clamped_and_the_clamped_design_is_reported_as_it_flies() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("c.params");
    let out = tune()
        .args(["--arch", "cascade", "--req", "hbw", "--autopilot", "px4", "--bound", "kr=1:20", PITCH, "--emit", "px4"])
        .arg(&f)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("clamped to 12.0") && err.contains("as it will fly"), "{err}");
    let text = std::fs::read_to_string(&f).unwrap();
    assert!(text.contains("1\t1\tMC_PITCH_P\t12.0\t9"), "{text}");
    assert!(text.contains("# clamped: MC_PITCH_P"), "{text}");
    // `tune analyze --emit` checks the design as it will fly too: unstable gains (clamped or
    // not) are not written, and the status is 3.
    let g = dir.path().join("u.params");
    let out = tune()
        .args(["analyze", "--arch", "cascade", "--req", "lbw", "--autopilot", "px4"])
        .args(["--gains", "kp=1.2,ki=0.5,kd=0.004,kr=12", PITCH, "--emit", "px4"])
        .arg(&g)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("MC_PITCHRATE_P 1.2 clamped to 0.6"), "{err}");
    // The reason is the report's status text (the one verdict): "UNSTABLE".
    assert!(err.contains("not writing") && err.contains("pitch: UNSTABLE"), "{err}");
    assert_eq!(out.status.code(), Some(3));
    assert!(!g.exists());
    // With --force it is written, and says UNSAFE first.
    let out = tune()
        .args(["analyze", "--arch", "cascade", "--req", "lbw", "--autopilot", "px4", "--force"])
        .args(["--gains", "kp=1.2,ki=0.5,kd=0.004,kr=12", PITCH, "--emit", "px4"])
        .arg(&g)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    let text = std::fs::read_to_string(&g).unwrap();
    // Regression (issue 21): the UNSAFE line is the file's first, as docs/reference/parameter-export.md says.
    assert!(text.lines().next().unwrap().starts_with("# UNSAFE"), "{text}");
}

#[test]
fn discrete_models_are_converted_exactly_or_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    // The ZOH discretisation at 400 Hz of 50/(s + 50), with two samples of delay.
    let p = (-50.0f64 * 0.0025).exp();
    let m = dir.path().join("z.toml");
    std::fs::write(
        &m,
        format!("axis = \"pitch\"\n[tf]\nts = 0.0025\nnum = [{}]\nden = [1.0, {}, 0.0, 0.0]\n", 1.0 - p, -p),
    )
    .unwrap();
    let (code, v) = tune_json(&["norm", m.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{v}");
    let bad = dir.path().join("neg.toml");
    std::fs::write(&bad, "[tf]\nts = 0.0025\nnum = [1.0]\nden = [1.0, 0.5]\n").unwrap();
    tune()
        .args(["norm"])
        .arg(&bad)
        .assert()
        .code(2)
        .stderr(predicates::str::contains("tf.ts").and(predicates::str::contains("negative real axis")));
}

#[test]
fn simulate_in_px4_s_loop_shows_the_rate_limit() {
    let dir = tempfile::tempdir().unwrap();
    let gains = dir.path().join("h.toml");
    tune().args(["--arch", "cascade", "--req", "hbw", "--autopilot", "px4", PITCH, "-o"]).arg(&gains).output().unwrap();
    let run = |max: &str| -> serde_json::Value {
        let out = tune()
            .args(["simulate", "--gains"])
            .arg(&gains)
            .args([PITCH, "--autopilot", "px4", "--scenario", "doublet", "--amplitude-deg", "30", "--filter-wn", "40"])
            .args(["--set", &format!("MC_PITCHRATE_MAX={max}"), "--format", "json"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let (wide, tight) = (run("1800"), run("100"));
    assert_eq!(wide["rate_limited_fraction"], 0.0);
    assert!(tight["rate_limited_fraction"].as_f64().unwrap() > 0.05, "{tight}");
    let rise = |v: &serde_json::Value| v["axes"]["pitch"]["rise_time_s"].as_f64().unwrap();
    assert!(rise(&tight) > rise(&wide), "a 100 deg/s limit slows a 30 deg doublet");
}

#[test]
fn regression_px4_1_16_yaw_torque_filter_is_in_the_loop_and_a_design_without_it_is_unstable() {
    // Tuned where MC_YAW_TQ_CUTOFF does not exist (1.15), flown on 1.16 with its 2 Hz default:
    // the pair near 15 rad/s crosses into the right half plane (the file attune used to call
    // safe).
    let dir = tempfile::tempdir().unwrap();
    let g15 = dir.path().join("g15.toml");
    let out = tune()
        .args(["--arch", "cascade", "--req", "lbw", "--autopilot", "px4@1.15", "data/yaw.toml", "-o"])
        .arg(&g15)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let (code, v) = tune_json(&[
        "analyze",
        "--req",
        "lbw",
        "--autopilot",
        "px4@1.16",
        "--gains",
        g15.to_str().unwrap(),
        "data/yaw.toml",
    ]);
    assert_eq!(code, Some(3), "{v}");
    assert_eq!(v["stable"], false, "{v}");
    // Tuned in 1.16's loop, the file is stable as it flies and writes the filter it assumed.
    let file = dir.path().join("yaw.params");
    let out = tune()
        .args(["--arch", "cascade", "--req", "lbw", "--autopilot", "px4@1.16", "data/yaw.toml", "--emit", "px4"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.contains("MC_YAW_TQ_CUTOFF\t2.0"), "{text}");
    // The element is the formula: a first-order low-pass on the yaw torque only.
    let p = Profile::new(ProfileSpec::parse("px4@1.16").unwrap(), Axis::Yaw);
    let lm = p.loop_model(Included::default()).unwrap();
    assert_eq!(lm.elements.output_filter.lowpass1, Some(2.0 * std::f64::consts::PI * 2.0));
    let pitch = Profile::new(ProfileSpec::parse("px4@1.16").unwrap(), Axis::Pitch);
    assert!(pitch.loop_model(Included::default()).unwrap().elements.output_filter.is_identity());
    let old = Profile::new(ProfileSpec::parse("px4@1.15").unwrap(), Axis::Yaw);
    assert!(!old.has("MC_YAW_TQ_CUTOFF"));
}

#[test]
fn px4_defaults_and_ranges_are_those_of_each_release() {
    // From the tagged parameter files (docs/autopilots.md): 1.16 still has the 30 Hz D filter
    // and MC_PITCH_P 6.5; 1.17 lowered them.
    for (v, dgyro, att) in [("1.13", 30.0, 6.5), ("1.15", 30.0, 6.5), ("1.16", 30.0, 6.5), ("1.17", 20.0, 4.0)] {
        let p = profile(&format!("px4@{v}"), &[]);
        assert_eq!(p.get("IMU_DGYRO_CUTOFF"), dgyro, "{v}");
        assert_eq!(p.get("MC_PITCH_P"), att, "{v}");
    }
    let mut p = profile("px4@1.16", &[]);
    for (name, value, want) in [
        ("IMU_GYRO_RATEMAX", 5000.0, "documented range"),
        ("IMU_GYRO_RATEMAX", 50.0, "documented range"),
        ("IMU_INTEG_RATE", 50.0, "documented range"),
        ("IMU_GYRO_RATEMAX", 400.7, "whole number"),
    ] {
        let e = p.set(name, value).unwrap_err().to_string();
        assert!(e.contains(want), "{name}={value}: {e}");
    }
    assert!(p.set("IMU_GYRO_RATEMAX", 800.0).is_ok());
    let yaw = |v: &str| Profile::new(ProfileSpec::parse(v).unwrap(), Axis::Yaw);
    assert!(yaw("px4@1.16").clone().set("MC_YAWRATE_K", 0.0).is_ok());
    assert!(yaw("px4@1.17").clone().set("MC_YAWRATE_K", 0.0).is_err());
}

/// Issue 20 item 6: the exported file says which parameters need a reboot, and a QGC file
/// carries the vehicle's system id (from `--params`, or `--sysid`), which QGroundControl checks.
#[test]
fn exported_files_say_reboot_and_carry_the_vehicles_system_id() {
    let dir = tempfile::tempdir().unwrap();
    let vehicle = dir.path().join("v.params");
    std::fs::write(&vehicle, "7\t1\tIMU_GYRO_CUTOFF\t40\t9\n").unwrap();
    let run = |extra: &[&str], name: &str| {
        let file = dir.path().join(name);
        let out = tune()
            .args(["--arch", "cascade", "--req", "lbw", "--autopilot", "px4@1.15", PITCH])
            .args(extra)
            .args(["--emit", "px4"])
            .arg(&file)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        std::fs::read_to_string(&file).unwrap()
    };
    let text = run(&[], "a.params");
    assert!(text.contains("# REBOOT the vehicle after loading: IMU_GYRO_RATEMAX, IMU_INTEG_RATE"), "{text}");
    assert!(text.lines().filter(|l| !l.starts_with('#')).all(|l| l.starts_with("1\t1\t")), "{text}");
    let text = run(&["--params", vehicle.to_str().unwrap()], "b.params");
    assert!(text.lines().filter(|l| !l.starts_with('#')).all(|l| l.starts_with("7\t1\t")), "{text}");
    let text = run(&["--params", vehicle.to_str().unwrap(), "--sysid", "42"], "c.params");
    assert!(text.lines().filter(|l| !l.starts_with('#')).all(|l| l.starts_with("42\t1\t")), "{text}");
    tune().args(["--arch", "cascade", "--req", "lbw", "--autopilot", "px4", "--sysid", "0", PITCH]).assert().code(2);
}

/// Issue 20 item 5 (in part): a model records whose normalised torque its input is, and a loop
/// of the other autopilot warns that the loop gain is off; an unknown name is refused naming
/// the key.
#[test]
fn a_model_of_one_autopilots_normalisation_warns_in_the_others_loop() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(PITCH).unwrap();
    let at = text.find("[tf]").unwrap();
    let model = dir.path().join("m.toml");
    std::fs::write(&model, format!("{}normalization = \"px4\"\n\n{}", &text[..at], &text[at..])).unwrap();
    let run =
        |ap: &str| tune().args(["--arch", "cascade", "--req", "lbw", "--autopilot", ap]).arg(&model).output().unwrap();
    let other = run("ardupilot");
    assert!(String::from_utf8_lossy(&other.stderr).contains("the input is PX4's normalised torque"));
    let same = run("px4");
    assert!(!String::from_utf8_lossy(&same.stderr).contains("normalised torque (normalization"));
    // The report sets the actuator disk margin against the mismatch (issue 20, item 5), with the
    // quad-X factor: 0.5/0.707 from PX4's normalisation to ArduPilot's, 0.707/0.5 back.
    let m = model.to_str().unwrap();
    for (norm, ap, factor) in [("px4", "ardupilot", "0.7071"), ("ardupilot", "px4", "1.414")] {
        std::fs::write(&model, format!("{}normalization = \"{norm}\"\n\n{}", &text[..at], &text[at..])).unwrap();
        let (_, v) = tune_json(&["--arch", "cascade", "--req", "lbw", "--autopilot", ap, m]);
        let w: Vec<&str> = v["warnings"].as_array().unwrap().iter().filter_map(|x| x.as_str()).collect();
        let line = w.iter().find(|l| l.contains("the loop another mixer's")).unwrap_or_else(|| panic!("{w:?}"));
        let g = v["input_disk_gain_margin_db"].as_f64().unwrap();
        assert!(line.contains(&format!("by {factor} to convert")), "{line}");
        let said: f64 = line
            .split("tolerates ")
            .nth(1)
            .and_then(|t| t.split('±').nth(1))
            .and_then(|t| t.split(' ').next())
            .and_then(|t| t.parse().ok())
            .unwrap_or_else(|| panic!("no margin in: {line}"));
        assert!((said - g).abs() < 0.006 * g, "the warning says ±{said} dB, the report's actuator margin is {g} dB");
        let covers = g > 20.0 * (0.5f64 / std::f64::consts::FRAC_1_SQRT_2).log10().abs();
        assert_eq!(line.contains("it covers the mismatch"), covers, "{line} (margin {g} dB)");
        let (_, same) = tune_json(&["--arch", "cascade", "--req", "lbw", "--autopilot", norm, m]);
        assert!(!same["warnings"].to_string().contains("another mixer"), "{}", same["warnings"]);
    }
    std::fs::write(&model, format!("{}normalization = \"betaflight\"\n\n{}", &text[..at], &text[at..])).unwrap();
    tune().arg("norm").arg(&model).assert().code(2).stderr(predicate::str::contains("key `normalization`"));
}

/// Issue 20: ArduPilot's documented ranges, read per tag (Copter-4.4.4, 4.5.7, 4.6.3;
/// docs/autopilots.md §2.4): the rate filters' minimum is 5 Hz (yaw FLTT 1 Hz) with 0 meaning
/// off, `ATC_ANG_YAW_P` is 3-12 in every release (the 3-6 the profile had for 4.4 is ArduSub's),
/// `INS_GYRO_FILTER` is 0-256.
#[test]
fn ardupilot_ranges_are_those_of_each_release() {
    for v in ["4.4", "4.5", "4.6"] {
        let spec = || ProfileSpec::parse(&format!("ardupilot@{v}")).unwrap();
        for axis in [Axis::Roll, Axis::Pitch, Axis::Yaw] {
            let mut p = Profile::new(spec(), axis);
            let a = match axis {
                Axis::Roll => "RLL",
                Axis::Pitch => "PIT",
                Axis::Yaw => "YAW",
            };
            // The release's own defaults load (4.4's yaw FLTD = 0 among them).
            p.loop_model(Included::default()).unwrap();
            let fltd = format!("ATC_RAT_{a}_FLTD");
            let e = p.set(&fltd, 3.0).unwrap_err().to_string();
            assert!(e.contains("or 0 (off)") && e.contains("[5,"), "{v} {fltd}: {e}");
            p.set(&fltd, 0.0).unwrap();
            p.set(&fltd, 5.0).unwrap();
            let fltt = format!("ATC_RAT_{a}_FLTT");
            let lo = if axis == Axis::Yaw { 1.0 } else { 5.0 };
            assert!(p.set(&fltt, lo * 0.9).is_err() && p.set(&fltt, lo).is_ok(), "{v} {fltt}");
            assert!(p.set("INS_GYRO_FILTER", 256.0).is_ok() && p.set("INS_GYRO_FILTER", 257.0).is_err());
            // The angle P's range, clamped on export: 12 on every axis and release.
            let ang = format!("ATC_ANG_{a}_P");
            let range = p.settings().iter().find(|s| s.name == ang).unwrap().range;
            assert_eq!(range, (3.0, Some(12.0)), "{v} {ang}");
        }
    }
}

/// Issue 20, item 6: ArduPilot's sqrt controller. The report gives its linear range with the
/// design's K_R (ATC_ACCEL_P_MAX / 2 over K_R², 9.599 rad/s² at the default), and `simulate
/// --autopilot ardupilot` runs it: a step inside the range is the linear loop's to the last
/// bit, a step far beyond it is slower than the linear loop (ATC_ACCEL_P_MAX = 0 turns it off).
#[test]
fn ardupilot_s_sqrt_controller_is_reported_and_simulated() {
    let dir = tempfile::tempdir().unwrap();
    let gains = dir.path().join("a.toml");
    let out = tune()
        .args(["--arch", "cascade", "--req", "hbw", "--autopilot", "ardupilot", PITCH, "-o"])
        .arg(&gains)
        .output()
        .unwrap();
    assert!(out.status.code().is_some_and(|c| c <= 1), "{}", String::from_utf8_lossy(&out.stderr));
    let (_, v) = tune_json(&["--arch", "cascade", "--req", "hbw", "--autopilot", "ardupilot", PITCH]);
    let kr = v["gains"]["kr"].as_f64().unwrap();
    let lim = v["sqrt_linear_limit_deg"].as_f64().unwrap();
    // 110000 cdeg/s² / 2 = 550 deg/s² = 9.5993 rad/s², inside the 40-720 deg/s² clamp.
    let expected = (550f64.to_radians() / (kr * kr)).to_degrees();
    assert!((lim - expected).abs() < 1e-9 * expected, "linear limit {lim} deg, expected {expected}");
    let (_, px4) = tune_json(&["--arch", "cascade", "--req", "hbw", "--autopilot", "px4", PITCH]);
    assert!(px4.get("sqrt_linear_limit_deg").is_none(), "PX4 has no sqrt controller");
    let run = |deg: &str, accel: &str| -> serde_json::Value {
        let out = tune()
            .args(["simulate", "--gains"])
            .arg(&gains)
            .args([PITCH, "--autopilot", "ardupilot", "--scenario", "step", "--amplitude-deg", deg])
            .args(["--set", &format!("ATC_ACCEL_P_MAX={accel}"), "--format", "json"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let rise = |v: &serde_json::Value| v["axes"]["pitch"]["rise_time_s"].as_f64().unwrap();
    let small = format!("{}", 0.5 * lim);
    assert_eq!(rise(&run(&small, "110000")), rise(&run(&small, "0")), "inside the linear range");
    let (sq, lin) = (run("60", "110000"), run("60", "0"));
    assert!(
        rise(&sq) > 1.02 * rise(&lin),
        "a 60 deg step: rise {} with the sqrt controller, {} without",
        rise(&sq),
        rise(&lin)
    );
}

/// Issue 20, item 5: with `frame = "quad-x"` a model normalised for one autopilot is converted
/// for the other's loop (× 0.5/0.707 from PX4's to ArduPilot's): the design is that of the
/// model with its gain scaled by hand. Yaw is not converted (the mixers' yaw scalings are not
/// compared) and still warns; an unknown frame is refused naming the key.
#[test]
fn a_quad_x_model_is_converted_between_the_autopilots_normalisations() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(PITCH).unwrap();
    let at = text.find("[tf]").unwrap();
    let px4 = dir.path().join("px4.toml");
    std::fs::write(&px4, format!("{}normalization = \"px4\"\nframe = \"quad-x\"\n\n{}", &text[..at], &text[at..]))
        .unwrap();
    // The same plant by hand, in ArduPilot's normalisation.
    let k = 0.5 / std::f64::consts::FRAC_1_SQRT_2;
    let start = text.find("num = [").unwrap() + 7;
    let end = start + text[start..].find(']').unwrap();
    let num: Vec<String> =
        text[start..end].split(',').map(|x| format!("{:?}", x.trim().parse::<f64>().unwrap() * k)).collect();
    let scaled = format!("{}{}{}", &text[..start], num.join(", "), &text[end..]);
    let ap = dir.path().join("ap.toml");
    let at2 = scaled.find("[tf]").unwrap();
    std::fs::write(&ap, format!("{}normalization = \"ardupilot\"\n\n{}", &scaled[..at2], &scaled[at2..])).unwrap();
    let out =
        tune().args(["--arch", "cascade", "--req", "lbw", "--autopilot", "ardupilot"]).arg(&px4).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("multiplied by 0.7071"), "{err}");
    assert!(!err.contains("normalised torque (normalization"), "converted, yet warned: {err}");
    let (_, conv) =
        tune_json(&["--arch", "cascade", "--req", "lbw", "--autopilot", "ardupilot", px4.to_str().unwrap()]);
    let (_, hand) = tune_json(&["--arch", "cascade", "--req", "lbw", "--autopilot", "ardupilot", ap.to_str().unwrap()]);
    for g in ["kp", "ki", "kd", "kr"] {
        let (a, b) = (conv["gains"][g].as_f64().unwrap(), hand["gains"][g].as_f64().unwrap());
        assert!((a - b).abs() <= 1e-9 * b.abs(), "{g}: converted {a}, by hand {b}");
    }
    assert!(!conv["warnings"].to_string().contains("another mixer"), "{}", conv["warnings"]);
    // Yaw: not converted, still warned.
    let yaw = dir.path().join("yaw.toml");
    std::fs::write(
        &yaw,
        format!("{}normalization = \"px4\"\nframe = \"quad-x\"\n\n{}", &text[..at], &text[at..])
            .replace("axis = \"pitch\"", "axis = \"yaw\""),
    )
    .unwrap();
    let out = tune()
        .args(["--arch", "cascade", "--req", "lbw", "--autopilot", "ardupilot", "--axis", "yaw"])
        .arg(&yaw)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("the input is PX4's normalised torque (normalization"));
    std::fs::write(&px4, format!("{}frame = \"hexa\"\n\n{}", &text[..at], &text[at..])).unwrap();
    tune().arg("norm").arg(&px4).assert().code(2).stderr(predicate::str::contains("key `frame`"));
}
