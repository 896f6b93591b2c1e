//! `tune identify` (issue 14): simulated PX4-like closed-loop flights, identified and checked
//! against the plant that flew.

use crate::common;

use attune::arch::{Arch, ControlLaw, Gains};
use attune::ident::{frequency_response, identify, uniform, IdentifyOptions, Method, SpectraOptions};
use attune::linalg::C64;
use attune::loops::AxisPlant;
use attune::lti::TransferFunction;
use attune::spec::Requirement;
use attune::tuning::{analyze, tune, Problem, TuneOptions};
use common::flight::{assert_within_bounds, db, equivalent_delay, phase_err, Flight};
use common::tune_json;

/// The two plants: the reference pitch model, and one with a lightly damped frame mode (it
/// needs the output grid's 40 points per decade: at 20 the estimate near the mode was off by
/// up to 26° and the fit by 12.5°).
fn flights() -> Vec<(&'static str, Flight)> {
    let mut mode = Flight::reference();
    // K/((s + 4)(s/40 + 1)) with a frame mode at 110 rad/s, ζ = 0.1.
    let w = 110.0f64;
    let den = attune::lti::poly::mul(&[1.0, 44.0, 160.0], &[1.0, 2.0 * 0.1 * w, w * w]);
    mode.plant = TransferFunction::new(vec![27.0 * 40.0 * w * w], den).unwrap();
    mode.gains = [0.06, 0.1, 0.0008, 3.0];
    mode.seed = 2;
    vec![("pitch", Flight::reference()), ("frame mode", mode)]
}

/// Identifies flight `f` from 4 to 96 s; returns the model's worst magnitude and phase error
/// against the logged response over the band, and the identification.
fn check(name: &str, f: &Flight) -> (f64, f64, attune::ident::Identification) {
    let (u, y, r) = f.fly();
    let (sig, _) = uniform(&u, &y, Some(&r), 4.0, 96.0).unwrap();
    let id = identify(&sig, &IdentifyOptions::default()).unwrap();
    assert!(id.unsupported.is_none(), "{name}: {:?}", id.unsupported);
    let m = id.model.as_ref().unwrap();
    let truth = f.logged_response();
    let (lo, hi) = id.band.unwrap();
    let (mut worst_db, mut worst_deg) = (0.0f64, 0.0f64);
    for w in attune::lti::log_grid(lo, hi, 200) {
        let (a, b) = (m.model.freqresp(w), truth.freqresp(w));
        worst_db = worst_db.max((db(a) - db(b)).abs());
        worst_deg = worst_deg.max(phase_err(a, b));
    }
    eprintln!(
        "{name}: band {lo:.2}-{hi:.1} rad/s, order {}/{}, J {:.2}, delay {:.2} ms, VAF {:.1} %: worst {worst_db:.3} dB, {worst_deg:.2}°",
        m.order.poles,
        m.order.zeros,
        m.cost,
        m.model.delay() * 1e3,
        id.vaf_percent.unwrap()
    );
    for c in &id.candidates {
        eprintln!(
            "  {}/{} J {:.3} crit {:.2} delay {:.2} ms",
            c.order.poles,
            c.order.zeros,
            c.cost,
            c.criterion,
            c.model.delay() * 1e3
        );
    }
    eprintln!("  delay range {:?} warnings {:?}", id.delay_range, id.warnings);
    (worst_db, worst_deg, id)
}

#[test]
fn the_identified_pitch_model_matches_the_flown_plant_in_the_band() {
    let (db_err, deg_err, id) = check("pitch", &flights()[0].1);
    assert!(db_err < 1.0 && deg_err < 5.0, "{db_err} dB, {deg_err}°");
    assert_eq!(id.method, Method::ClosedLoop);
    let tau = id.model.unwrap().model.delay();
    let want = equivalent_delay(&flights()[0].1);
    assert!((tau - want).abs() < 1e-3, "delay {tau} s, the logged response's {want} s");
}

#[test]
fn the_identified_frame_mode_model_matches_the_flown_plant_in_the_band() {
    let f = &flights()[1].1;
    let (db_err, deg_err, id) = check("frame mode", f);
    assert!(db_err < 1.0 && deg_err < 5.0, "{db_err} dB, {deg_err}°");
    let tau = id.model.unwrap().model.delay();
    assert!((tau - equivalent_delay(f)).abs() < 1e-3, "delay {tau} s, the logged response's {} s", equivalent_delay(f));
}

#[test]
fn the_direct_estimate_is_biased_by_feedback_and_the_instrument_is_not() {
    // A gusty flight: the disturbance torque four times the other tests'.
    let mut f = Flight::reference();
    f.disturbance.0 = 0.08;
    let (u, y, r) = f.fly();
    let (sig, _) = uniform(&u, &y, Some(&r), 4.0, 76.0).unwrap();
    // Ungated, to compare the estimators alone: the gate keeps each point to the one or two
    // windows the chirp visits it in, and with these gusts its random error at 10-20 rad/s is
    // 20-60 % (`SpectraOptions::gate`), which would swamp the bias this test measures.
    let ungated = SpectraOptions { gate: 0.0, ..SpectraOptions::default() };
    let inst = frequency_response(&sig, &ungated, Method::ClosedLoop).unwrap();
    let direct = frequency_response(&sig, &ungated, Method::Direct).unwrap();
    let truth = f.logged_response();
    // The bias over 10-60 rad/s, where the disturbance is felt: the mean of the complex
    // relative error (random errors average out, a bias does not).
    let bias = |pts: &[attune::ident::FrdPoint]| {
        let sel: Vec<C64> = pts
            .iter()
            .filter(|p| (10.0..60.0).contains(&p.omega))
            .map(|p| (p.g - truth.freqresp(p.omega)) / truth.freqresp(p.omega))
            .collect();
        (sel.iter().sum::<C64>() / sel.len() as f64).norm()
    };
    let (bi, bd) = (bias(&inst), bias(&direct));
    eprintln!("10-60 rad/s: mean relative error {bi:.3} with the reference, {bd:.3} without");
    assert!(bi < 0.05 && bd > 3.0 * bi, "instrument {bi}, direct {bd}");
}

#[test]
fn gains_tuned_on_the_identified_model_hold_on_the_true_plant() {
    let f = Flight::reference();
    let (_, _, id) = check("pitch", &f);
    let req = Requirement::builtin("lbw").unwrap();
    let law = ControlLaw::new(Arch::Cascade).with_deriv_filter(Some(300.0)).unwrap();
    let problem = |g: &TransferFunction| Problem::new(AxisPlant::new(g).unwrap(), law, req.ws, req.wr, 3).unwrap();
    let truth = problem(&f.logged_response());
    let ident = problem(&id.model.unwrap().model);
    let opts = TuneOptions::default();
    let best = tune(&truth, &opts).unwrap().analysis;
    let ours = tune(&ident, &opts).unwrap().analysis.gains;
    let flown = analyze(&truth, &Gains::new(Arch::Cascade, ours.values).unwrap()).unwrap();
    eprintln!(
        "J_S true optimum {:.4}, identified design on the true plant {:.4} (J_R {:.4})",
        best.js, flown.js, flown.jr
    );
    assert!(flown.stable);
    assert!(flown.jr <= 1.05, "J_R {}", flown.jr);
    assert!(flown.js <= best.js * 1.03, "J_S {} vs {}", flown.js, best.js);
}

#[test]
fn no_excitation_or_a_50_hz_log_cannot_support_a_model() {
    // Hover: no chirp, no doublets.
    let mut f = Flight::reference();
    f.chirp.0 = 0.0;
    f.doublets.0 = 0.0;
    f.duration = 60.0;
    let (u, y, r) = f.fly();
    let (sig, _) = uniform(&u, &y, Some(&r), 2.0, 58.0).unwrap();
    let id = identify(&sig, &IdentifyOptions::default()).unwrap();
    for p in id.frd.iter().step_by(4) {
        eprintln!(
            "hover {:7.2} coh {:.3} exc {:.2e} ratio {:.3}",
            p.omega, p.coherence, p.excitation, p.reference_ratio
        );
    }
    assert!(
        matches!(id.unsupported, Some(attune::ident::Unsupported::Excitation { .. })),
        "{:?} band {:?}",
        id.unsupported,
        id.band
    );
    assert!(id.model.is_none());
    // The flight, logged at 50 Hz.
    let f = Flight::reference();
    let (u, y, r) = f.fly();
    let keep = |s: &attune::ident::Series| attune::ident::Series {
        t: s.t.iter().step_by(20).copied().collect(),
        v: s.v.iter().step_by(20).copied().collect(),
    };
    let (sig, _) = uniform(&keep(&u), &keep(&y), Some(&r), 4.0, 96.0).unwrap();
    let id = identify(&sig, &IdentifyOptions::default()).unwrap();
    assert!(matches!(id.unsupported, Some(attune::ident::Unsupported::SampleRate { .. })), "{:?}", id.unsupported);
    assert!(id.unsupported.unwrap().message().contains("SDLOG_PROFILE"));
}

#[test]
fn tune_identify_reads_a_ulog_and_writes_a_model_that_tune_reads() {
    let dir = tempfile::tempdir().unwrap();
    let f = Flight::reference();
    let (u, y, r) = f.fly();
    let log = dir.path().join("flight.ulg");
    std::fs::write(&log, common::ulog_writer::px4_log(1, &u, &y, &r)).unwrap();
    let (model, frd, figs) = (dir.path().join("pitch.toml"), dir.path().join("pitch.csv"), dir.path().join("figs"));
    let out = common::tune()
        .args(["identify"])
        .arg(&log)
        .args(["--axis", "pitch", "--from", "4", "--to", "96", "--format", "json", "-o"])
        .arg(&model)
        .arg("--frd")
        .arg(&frd)
        .arg("--plot")
        .arg(&figs)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "axis",
        "model",
        "band_rad_s",
        "sample_rate_hz",
        "segment_s",
        "method",
        "coherence_min",
        "fit_cost",
        "vaf_percent",
        "frd_points",
        "verdict",
        "warnings",
        "seconds",
    ] {
        assert!(!v[k].is_null(), "{k} is null in {v}");
    }
    assert_eq!(v["method"], "closed-loop");
    assert_eq!(v["verdict"], "identified");
    // The log's stamps are microseconds: the model matches the one identified in memory.
    let (sig, _) = uniform(&u, &y, Some(&r), 4.0, 96.0).unwrap();
    let mem = identify(&sig, &IdentifyOptions::default()).unwrap().model.unwrap().model;
    let delay = v["model"]["delay_s"].as_f64().unwrap();
    assert!((delay - mem.delay()).abs() < 2e-4, "{delay} vs {}", mem.delay());
    // The model file: tune reads it as it is, with its provenance and what it includes.
    let text = std::fs::read_to_string(&model).unwrap();
    assert!(
        text.contains("[identification]")
            && text.contains("includes = [\"sampling\", \"gyro_filter\"]")
            && text.contains("normalization = \"px4\""),
        "{text}"
    );
    let (code, t) = tune_json(&["--arch", "cascade", "--req", "lbw", model.to_str().unwrap()]);
    assert!(matches!(code, Some(0) | Some(1)), "{t}");
    // The FRD file is tune's [frd] CSV.
    let csv = std::fs::read_to_string(&frd).unwrap();
    assert!(csv.lines().nth(1).unwrap().starts_with("omega_rad_s,mag_db,phase_deg,coherence"));
    assert!(figs.join("bode.svg").exists() && figs.join("validation.svg").exists());
}

#[test]
fn a_log_too_short_for_a_spectrum_is_bad_input() {
    let u = attune::ident::Series { t: vec![0.001, 0.002, 0.003], v: vec![0.25, -0.5, 0.125] };
    let y = attune::ident::Series { t: vec![0.001, 0.002, 0.003], v: vec![1.0, 2.0, 3.0] };
    let r = attune::ident::Series { t: vec![0.001, 0.003], v: vec![0.5, 0.75] };
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("t.ulg");
    std::fs::write(&log, common::ulog_writer::px4_log(2, &u, &y, &r)).unwrap();
    let out = common::tune().args(["identify"]).arg(&log).args(["--axis", "yaw", "--format", "json"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("too few"), "{err}");
}

#[test]
fn the_reference_logs_are_read_and_honestly_refused() {
    // pyulog's public sample (tests/data/ulog/LICENSE-pyulog.md): 31 s of SITL, PX4 v1.15,
    // hover without excitation, rate topics logged at 50 Hz.
    for axis in ["roll", "pitch", "yaw"] {
        let p = std::path::Path::new("tests/data/ulog/sample_px4_events.ulg");
        let out = common::tune().args(["identify"]).arg(p).args(["--axis", axis, "--format", "json"]).output().unwrap();
        assert_eq!(out.status.code(), Some(3), "{axis}: {}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert!(v["model"].is_null() && v["verdict"].as_str().unwrap().starts_with("not identifiable"), "{v}");
        assert!(v["verdict"].as_str().unwrap().contains("SDLOG_PROFILE"), "{v}");
    }
}

fn write_csv(
    path: &std::path::Path,
    header: &str,
    u: &attune::ident::Series,
    y: &attune::ident::Series,
    r: &attune::ident::Series,
) {
    // r at u's stamps (held), for a one-table CSV.
    let mut s = format!("{header}\n");
    let mut j = 0;
    for k in 0..u.t.len() {
        while j + 1 < r.t.len() && r.t[j + 1] <= u.t[k] {
            j += 1;
        }
        s += &format!("{},{},{},{}\n", u.t[k], u.v[k], y.v[k], r.v[j]);
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn a_csv_log_with_mapped_columns_identifies_and_bad_mappings_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (u, y, r) = Flight::reference().fly();
    let csv = dir.path().join("log.csv");
    write_csv(&csv, "t,torque,rate,setpoint", &u, &y, &r);
    let cols = "time=t,u=torque,y=rate,r=setpoint";
    let model = dir.path().join("m.toml");
    let out = common::tune()
        .args(["identify"])
        .arg(&csv)
        .args(["--axis", "pitch", "--from", "4", "--to", "96", "--columns", cols, "-o"])
        .arg(&model)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&model).unwrap();
    assert!(text.contains("verdict = \"identified\"") && text.contains("# includes: unknown"), "{text}");
    // The same column for u and y, a key mapped twice, a missing column.
    for (c, want) in [
        ("time=t,u=rate,y=rate", "both the column `rate`"),
        ("time=t,u=torque,u=rate,y=rate", "mapped twice"),
        ("time=t,u=torque,y=gyro", "no column `gyro`"),
    ] {
        let out =
            common::tune().args(["identify"]).arg(&csv).args(["--axis", "pitch", "--columns", c]).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{c}: {err}");
        assert!(err.contains(want), "{c}: {err}");
    }
    // A forced order that cannot fit is no model (exit 3), and nothing is written.
    let bad = dir.path().join("bad.toml");
    let out = common::tune()
        .args(["identify"])
        .arg(&csv)
        .args([
            "--axis",
            "pitch",
            "--from",
            "4",
            "--to",
            "96",
            "--columns",
            cols,
            "--order",
            "1/0",
            "--delay",
            "0.2",
            "-o",
        ])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!bad.exists());
}

#[test]
fn regression_plot_on_a_refused_log_neither_panics_nor_writes() {
    let figs = tempfile::tempdir().unwrap().path().join("figs");
    let out = common::tune()
        .args(["identify", "tests/data/ulog/sample_px4_events.ulg", "--axis", "roll", "--plot"])
        .arg(&figs)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!figs.exists());
}

#[test]
fn regression_a_logging_glitch_is_repaired_and_said_not_blamed_on_the_excitation() {
    // One sample of 1e30 in the rate once made the whole log "too little excitation".
    let f = Flight::reference();
    let (u, y, r) = f.fly();
    let (sig, rep) = uniform(&u, &y, Some(&r), 4.0, 96.0).unwrap();
    assert!(rep.spikes.is_empty(), "spikes found in a clean flight: {:?}", rep.spikes);
    let clean = identify(&sig, &IdentifyOptions::default()).unwrap().model.unwrap();
    let mut y2 = y.clone();
    let k = y2.t.iter().position(|&t| t >= 50.0).unwrap();
    y2.v[k] = 1e30;
    y2.v[k + 700] *= 1e4;
    let (sig2, rep2) = uniform(&u, &y2, Some(&r), 4.0, 96.0).unwrap();
    assert_eq!(rep2.spikes.len(), 2, "{:?}", rep2.spikes);
    assert_eq!(rep2.spikes[0], ("y", y2.t[k], 1e30));
    let id = identify(&sig2, &IdentifyOptions::default()).unwrap();
    let m = id.model.unwrap_or_else(|| panic!("{:?}", id.unsupported));
    let (lo, hi) = id.band.unwrap();
    for w in attune::lti::log_grid(lo, hi, 50) {
        let (a, b) = (m.model.freqresp(w), clean.model.freqresp(w));
        assert!((db(a) - db(b)).abs() < 0.05 && phase_err(a, b) < 0.5, "{w} rad/s: {a} vs {b}");
    }
    // Many spikes are not a glitch: refused, naming the signal.
    let mut y3 = y.clone();
    for i in (1000..y3.v.len()).step_by(500) {
        y3.v[i] = 1e30;
    }
    let e = uniform(&u, &y3, Some(&r), 4.0, 96.0).unwrap_err().to_string();
    assert!(e.contains("y:") && e.contains("corrupt"), "{e}");
}

/// The flights of an independent simulator (`../shared/reference/ident`, not shipped with the
/// crate): each flight's log, its truth, and the band the truth must hold over.
const SHARED: &str = "../shared/reference/ident";

fn shared_truth(name: &str) -> TransferFunction {
    // The truth files of the shared set (`truth/D.toml`, `truth/E.toml`), as written there.
    match name {
        "D" => TransferFunction::new(vec![3200.0, 16000.0], vec![1.0, 45.0, 260.0, 1200.0]).unwrap().with_delay(0.0045),
        _ => TransferFunction::new(vec![3_240_000.0], vec![1.0, 20.0, 3714.0, 50580.0, 108_000.0])
            .unwrap()
            .with_delay(0.015),
    }
    .unwrap()
}

#[test]
fn the_independent_simulator_s_flights_are_identified_within_1_db_5_deg_and_1_ms() {
    let dir = std::path::Path::new(SHARED);
    if !dir.join("logs").is_dir() {
        eprintln!("skipped: {SHARED} is absent (the shared reference flights are not part of the crate)");
        return;
    }
    // (log, truth, estimator, top of the checked band): the frame-mode airframe is checked to
    // 120 rad/s, past its 60 rad/s mode.
    let cases = [
        ("D1_rate_chirp", "D", "closed-loop", 100.0),
        ("D2_torque_chirp", "D", "direct", 100.0),
        ("E1_rate_multisine", "E", "closed-loop", 120.0),
        ("E2_torque_chirp", "E", "direct", 120.0),
    ];
    for (log, truth_name, method, top) in cases {
        let path = dir.join("logs").join(format!("{log}.ulg"));
        let (code, v) = tune_json(&["identify", path.to_str().unwrap(), "--axis", "pitch"]);
        assert_eq!(code, Some(0), "{log}: {v}");
        assert_eq!(v["method"], method, "{log}: {}", v["method_reason"]);
        let m = &v["model"];
        let f = |k: &str| m[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>();
        let model =
            TransferFunction::new(f("num"), f("den")).unwrap().with_delay(m["delay_s"].as_f64().unwrap()).unwrap();
        let truth = shared_truth(truth_name);
        let (mut worst_db, mut worst_deg) = (0.0f64, 0.0f64);
        for w in attune::lti::log_grid(10.0, top, 100) {
            let (a, b) = (model.freqresp(w), truth.freqresp(w));
            worst_db = worst_db.max((db(a) - db(b)).abs());
            worst_deg = worst_deg.max(phase_err(a, b));
        }
        let dtau = (model.delay() - truth.delay()).abs();
        eprintln!(
            "{log}: {} {} ms, worst {worst_db:.2} dB {worst_deg:.1}° over 10-{top} rad/s; {}",
            m["order"],
            model.delay() * 1e3,
            v["verdict"]
        );
        assert!(
            worst_db < 1.0 && worst_deg < 5.0 && dtau < 1e-3,
            "{log}: {worst_db} dB, {worst_deg}°, delay off {dtau} s"
        );
        // The phase slope's delay agrees with the fit's (and with the truth, within its error).
        let dc = &v["delay_check"];
        let (slope, sigma) = (dc["delay_s"].as_f64().unwrap(), dc["sigma_s"].as_f64().unwrap());
        eprintln!("  phase slope {:.2} ± {:.2} ms", slope * 1e3, sigma * 1e3);
        assert_eq!(dc["disagrees"], false, "{log}: {dc}");
        assert!((slope - truth.delay()).abs() < 2.0 * sigma + 0.5e-3, "{log}: {dc}");
        // A single sweep with a trailing hover holds nothing excited out: never "identified".
        if log != "E1_rate_multisine" {
            assert!(v["verdict"].as_str().unwrap().starts_with("unverified"), "{log}: {}", v["verdict"]);
        }
        // Gains tuned on the identified model, flown on the truth.
        for req in ["hbw", "lbw"] {
            let r = Requirement::builtin(req).unwrap();
            let law = ControlLaw::new(Arch::Cascade);
            let problem = |g: &TransferFunction| Problem::new(AxisPlant::new(g).unwrap(), law, r.ws, r.wr, 3).unwrap();
            let (on_truth, on_model) = (problem(&truth), problem(&model));
            let opts = TuneOptions::default();
            let best = tune(&on_truth, &opts).unwrap().analysis;
            let ours = tune(&on_model, &opts).unwrap().analysis.gains;
            let flown = analyze(&on_truth, &Gains::new(Arch::Cascade, ours.values).unwrap()).unwrap();
            eprintln!("  {req}: J_S {:.4} on the truth (its optimum {:.4}), J_R {:.4}", flown.js, best.js, flown.jr);
            assert!(flown.js <= 1.03 * best.js, "{log} {req}: J_S {} vs {}", flown.js, best.js);
            // E2-lbw sits on J_R = 1 at the frame mode: it reached 1.10 on the truth while the
            // grid's cells smeared the mode's peak by 1 dB; with the grid refined around sharp
            // peaks it is 1.045.
            let jr_max = 1.05;
            assert!(flown.jr <= jr_max, "{log} {req}: J_R {}", flown.jr);
        }
    }
}

#[test]
fn a_delay_that_poles_and_zeros_stand_in_for_is_reported() {
    let path = std::path::Path::new(SHARED).join("logs/D1_rate_chirp.ulg");
    if !path.is_file() {
        eprintln!("skipped: {SHARED} is absent (the shared reference flights are not part of the crate)");
        return;
    }
    // The delay fixed 3 ms short of the truth's 4.5: a pole near 360 rad/s takes its place and
    // the fit still looks good (J ≈ 0.5); the phase slope, which no pole bends, says so.
    for (delay, order) in [("0.0015", "4/1"), ("0.007", "3/2")] {
        let (code, v) = tune_json(&["identify", path.to_str().unwrap(), "--axis", "pitch", "--delay", delay]);
        assert_eq!(code, Some(0), "{v}");
        assert_eq!(v["model"]["order"], order, "{v}");
        assert!(v["fit_cost"].as_f64().unwrap() < 1.0, "{v}");
        assert_eq!(v["delay_check"]["disagrees"], true, "{}", v["delay_check"]);
        let warned = v["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("phase slope"));
        assert!(warned, "{}", v["warnings"]);
    }
}

#[test]
fn a_torque_side_sweep_is_found_at_the_command_and_identified_by_the_direct_estimate() {
    // The chirp and the doublets added to the torque command; the rate setpoint is only the
    // attitude loop's feedback, which the setpoint instrument would take for a sweep.
    let mut f = Flight::reference();
    f.torque_sweep = Some(0.1);
    // Sharper doublets (50 ms, twice the chirp's amplitude): the band starts at the loop's
    // crossover, where 150 ms doublets carry too little power to validate.
    f.doublets = (6.0, 0.05);
    let (u, y, r) = f.fly();
    let (sig, _) = uniform(&u, &y, Some(&r), 4.0, 96.0).unwrap();
    let id = identify(&sig, &IdentifyOptions::default()).unwrap();
    assert!(id.unsupported.is_none(), "{:?}", id.unsupported);
    assert_eq!(id.method, Method::Direct, "{}", id.method_reason);
    let e = id.entry.unwrap();
    assert_eq!(e.entry, attune::ident::Entry::Command);
    assert!(e.feedback_share > 0.9, "{e:?}");
    let m = id.model.as_ref().unwrap();
    let truth = f.logged_response();
    let (lo, hi) = id.band.unwrap();
    // Where the loop gain is high the loop cancels a torque injection (u ≈ S·d) and the
    // disturbance it fights dominates u: this loop's band starts near its crossover, 20-40
    // rad/s, and below it the estimate is −1/C, which the band test leaves out.
    assert!(lo <= 40.0 && hi >= 100.0, "band {lo}-{hi}");
    assert_within_bounds(&m.model, &truth, lo, 100.0);
    assert!((m.model.delay() - equivalent_delay(&f)).abs() < 1e-3, "delay {}", m.model.delay());
    // The doublets after the sweep are excited and held out: the verdict is earned.
    assert!(id.holdout_s.is_some(), "{:?}", id.verdict);
    assert_eq!(id.verdict, attune::ident::Verdict::Identified, "VAF {:?}", id.vaf_percent);
    // The same flight with the setpoint sweep: the setpoint is the instrument.
    let (u, y, r) = Flight::reference().fly();
    let (sig, _) = uniform(&u, &y, Some(&r), 4.0, 96.0).unwrap();
    let e = attune::ident::entry::entry(&sig).unwrap();
    assert_eq!(e.entry, attune::ident::Entry::Setpoint, "{e:?}");
    assert!(e.feedback_share < 0.5, "{e:?}");
}

#[test]
fn a_sweep_with_a_trailing_hover_only_is_never_identified() {
    // No doublets: the record's last 20 % is the chirp's top and a hover.
    let mut f = Flight::reference();
    f.doublets.0 = 0.0;
    let (u, y, r) = f.fly();
    let (sig, _) = uniform(&u, &y, Some(&r), 4.0, 96.0).unwrap();
    let id = identify(&sig, &IdentifyOptions::default()).unwrap();
    assert!(id.model.is_some());
    assert!(id.holdout_s.is_none());
    match &id.verdict {
        attune::ident::Verdict::Unverified(why) => assert!(why.contains("trailing hover"), "{why}"),
        v => panic!("{v:?}"),
    }
}

#[test]
fn inputs_that_are_not_what_they_claim_are_refused_and_outputs_are_all_or_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (u, y, r) = Flight::reference().fly();
    let run =
        |args: &[&str], csv: &std::path::Path| common::tune().arg("identify").arg(csv).args(args).output().unwrap();
    // u and y the same signal: bad input, not a model with a resonance above Nyquist.
    let same = dir.path().join("same.csv");
    write_csv(&same, "time_s,u,y,r", &u, &u, &r);
    let out = run(&["--axis", "pitch"], &same);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("same signal"));
    // Data scaled by 1e200: bad input, not "too little excitation".
    let big = |s: &attune::ident::Series| attune::ident::Series {
        t: s.t.clone(),
        v: s.v.iter().map(|v| v * 1e200).collect(),
    };
    let scaled = dir.path().join("scaled.csv");
    write_csv(&scaled, "time_s,u,y,r", &big(&u), &big(&y), &big(&r));
    let out = run(&["--axis", "pitch"], &scaled);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    // NaN in the time column: bad input naming the line.
    let nan = dir.path().join("nan.csv");
    std::fs::write(&nan, "time_s,u,y\n0,0,0\nNaN,0.1,0.2\n0.002,0,0\n").unwrap();
    let out = run(&["--axis", "pitch"], &nan);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 3"), "{}", String::from_utf8_lossy(&out.stderr));
    // --from/--to count from the first sample, as for ULog: the same flight stamped from
    // t = 1000 s identifies with the same segment.
    let shift = |s: &attune::ident::Series| attune::ident::Series {
        t: s.t.iter().map(|t| t + 1000.0).collect(),
        v: s.v.clone(),
    };
    let late = dir.path().join("late.csv");
    write_csv(&late, "time_s,u,y,r", &shift(&u), &shift(&y), &shift(&r));
    // -o - writes the model to standard output (the report goes to standard error).
    let out = run(&["--axis", "pitch", "--from", "4", "--to", "96", "-o", "-"], &late);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let model: toml::Value = toml::from_str(&String::from_utf8_lossy(&out.stdout)).unwrap();
    assert!(model.get("tf").is_some());
    assert!(String::from_utf8_lossy(&out.stderr).contains("verdict"));
    // A failing output leaves none behind.
    let m = dir.path().join("m.toml");
    let out = common::tune()
        .arg("identify")
        .arg(&late)
        .args(["--axis", "pitch", "--from", "4", "--to", "96", "--frd", "/dev/full", "-o"])
        .arg(&m)
        .output()
        .unwrap();
    assert_ne!(out.status.code(), Some(0));
    assert!(!m.exists(), "the model was written though --frd failed");
    assert!(std::fs::read_dir(dir.path()).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .ends_with(".tmp")));
}

#[test]
fn a_logged_injection_is_the_instrument() {
    // The torque-side flight with its injection logged (a CSV `d` column): Φ_dy/Φ_du.
    let mut f = Flight::reference();
    f.torque_sweep = Some(0.1);
    f.doublets = (6.0, 0.05);
    let (u, y, _, d) = f.fly_with_injection();
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("inj.csv");
    let mut s = String::from("time_s,u,y,d\n");
    for k in 0..u.t.len() {
        s += &format!("{},{},{},{}\n", u.t[k], u.v[k], y.v[k], d.v[k]);
    }
    std::fs::write(&csv, s).unwrap();
    let (code, v) = tune_json(&[
        "identify",
        csv.to_str().unwrap(),
        "--axis",
        "pitch",
        "--from",
        "4",
        "--to",
        "96",
        "--columns",
        "d=d",
    ]);
    assert_eq!(code, Some(0), "{v}");
    assert_eq!(v["method"], "injection", "{v}");
    let m = &v["model"];
    let g = |k: &str| m[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>();
    let model = TransferFunction::new(g("num"), g("den")).unwrap().with_delay(m["delay_s"].as_f64().unwrap()).unwrap();
    let truth = f.logged_response();
    let band = v["band_rad_s"].as_array().unwrap();
    let (lo, hi) = (band[0].as_f64().unwrap(), band[1].as_f64().unwrap().min(100.0));
    for w in attune::lti::log_grid(lo, hi, 60) {
        let (a, b) = (model.freqresp(w), truth.freqresp(w));
        assert!(
            (db(a) - db(b)).abs() < 1.0 && phase_err(a, b) < 5.0,
            "ω {w}: {} dB, {}°",
            db(a) - db(b),
            phase_err(a, b)
        );
    }
    // An injection column with --excitation forced is a contradiction.
    let out = common::tune()
        .arg("identify")
        .arg(&csv)
        .args(["--axis", "pitch", "--columns", "d=d", "--excitation", "setpoint"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("leave --excitation at auto"));
}

#[test]
fn a_gentle_sweep_in_turbulence_with_noise_and_a_dropout_is_identified_within_the_bounds() {
    // 0.5 rad/s instead of 3; turbulence and gyro noise as the independent simulator flies
    // them (gusts of 0.03 below 0.7 rad/s, 0.03 rad/s of gyro noise, three times the other
    // tests'); and a 30 ms logging dropout in the middle of the sweep (bridged, and said).
    // (Gusts of 0.03 with a 2 Hz corner swamp a 0.5 rad/s sweep below 20 rad/s: the band then
    // starts there, honestly, gated or not.)
    let mut f = Flight::reference();
    f.chirp.0 = 0.5;
    f.doublets.0 = 0.5;
    f.disturbance = (0.03, 0.11);
    f.gyro_noise = 0.03;
    let (mut u, mut y, mut r) = f.fly();
    for s in [&mut u, &mut y, &mut r] {
        let keep: Vec<bool> = s.t.iter().map(|t| !(40.0..40.03).contains(t)).collect();
        let mut k = keep.iter();
        s.t.retain(|_| *k.next().unwrap());
        let mut k = keep.iter();
        s.v.retain(|_| *k.next().unwrap());
    }
    let (sig, rep) = uniform(&u, &y, Some(&r), 4.0, 96.0).unwrap();
    assert!(!rep.bridged.is_empty(), "the dropout is reported");
    let id = identify(&sig, &IdentifyOptions::default()).unwrap();
    assert!(id.unsupported.is_none(), "{:?}", id.unsupported);
    let m = id.model.as_ref().unwrap();
    let truth = f.logged_response();
    let (lo, hi) = id.band.unwrap();
    eprintln!(
        "gentle: band {lo:.1}-{hi:.1}, {}/{}, delay {:.2} ms, {:?}",
        m.order.poles,
        m.order.zeros,
        m.model.delay() * 1e3,
        id.verdict
    );
    assert!(lo <= 15.0 && hi >= 80.0, "band {lo}-{hi}");
    // Known miss, left visible: at the band's bottom, where this gentle sweep's coherence is
    // lowest, the model is 1.5 dB and 10° off at 10.6 rad/s (0.9 dB, 5° at 13 rad/s); from
    // 15 rad/s up it is within 0.5 dB and 3°. The bottom is held at its measured size so that
    // it cannot get worse unnoticed.
    for w in attune::lti::log_grid(lo, hi.min(100.0), 60) {
        let (a, b) = (m.model.freqresp(w), truth.freqresp(w));
        let (e_db, e_deg) = ((db(a) - db(b)).abs(), phase_err(a, b));
        let (max_db, max_deg) = if w < 15.0 { (1.6, 11.0) } else { (1.0, 5.0) };
        assert!(e_db < max_db && e_deg < max_deg, "ω {w}: {e_db} dB, {e_deg}°");
    }
}

#[test]
fn a_torque_side_multisine_without_a_logged_injection_is_found_at_the_command() {
    // A Schroeder multisine (10 s period, 0.2-22 Hz) added to the torque command, nothing but u,
    // y and r logged: the entry test sees it from the setpoint, which carries only the attitude
    // loop's feedback, and the direct estimate follows.
    let mut f = Flight::reference();
    f.torque_sweep = Some(0.1);
    f.multisine = Some(10.0);
    f.chirp.0 = 1.0;
    f.doublets = (6.0, 0.05);
    let (u, y, r) = f.fly();
    let (sig, _) = uniform(&u, &y, Some(&r), 4.0, 96.0).unwrap();
    let id = identify(&sig, &IdentifyOptions::default()).unwrap();
    assert!(id.unsupported.is_none(), "{:?}", id.unsupported);
    assert_eq!(id.method, Method::Direct, "{}", id.method_reason);
    assert_eq!(id.entry.unwrap().entry, attune::ident::Entry::Command);
    // The phase slope's error is large over this band's top octave (two points at the top, which
    // the highest line only leaks into, move it by milliseconds) and it must say so, not flag.
    let dc = id.delay_check.unwrap();
    assert!(!dc.disagrees(id.model.as_ref().unwrap().model.delay()), "{dc:?}");
    let m = id.model.as_ref().unwrap();
    let truth = f.logged_response();
    let (lo, hi) = id.band.unwrap();
    assert!(lo <= 40.0 && hi >= 100.0, "band {lo}-{hi}");
    assert_within_bounds(&m.model, &truth, lo, 100.0);
    assert!((m.model.delay() - equivalent_delay(&f)).abs() < 1e-3, "delay {}", m.model.delay());
}
