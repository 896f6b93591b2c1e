//! `tune` and `tune analyze` through the real binary: outputs, round trips, errors, exit codes.

use crate::common;

use common::tune;
use predicates::prelude::*;

#[test]
fn tune_writes_a_gains_file_that_analyze_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c_h.toml");
    tune().args(["--arch", "cascade", "--req", "hbw", "data/pitch.toml", "-o"]).arg(&out).assert().success();
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("arch = \"cascade\"") && text.contains("[gains]") && text.contains("[report]"), "{text}");
    let v: serde_json::Value = serde_json::from_slice(
        &tune()
            .args(["analyze", "--req", "hbw", "--format", "json", "--gains"])
            .arg(&out)
            .arg("data/pitch.toml")
            .output()
            .unwrap()
            .stdout,
    )
    .unwrap();
    assert_eq!(v["arch"], "cascade");
    assert!(v["js"].as_f64().unwrap() < 0.9, "{v}");
    // No temporary file is left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn json_has_the_documented_keys() {
    let out = tune().args(["--arch", "pi", "--req", "lbw", "--format", "json", "data/pitch.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "arch",
        "requirement",
        "ws",
        "wr",
        "gains",
        "js",
        "jr",
        "js_exact",
        "jr_exact",
        "drb_rad_s",
        "omega_t_rad_s",
        "drp_db",
        "gain_margin_db",
        "phase_margin_deg",
        "met",
        "iterations",
        "evaluations",
        "termination",
        "seconds",
    ] {
        // Present, and a value (a met design has every one of these).
        assert!(v.get(k).is_some_and(|x| !x.is_null()), "missing or null {k}: {v}");
    }
    for k in ["kr", "kw", "ki", "kwi"] {
        assert!(v["gains"][k].as_f64().unwrap() > 0.0);
    }
    for k in ["k", "p", "z"] {
        assert!(v["ws"][k].is_number() && v["wr"][k].is_number());
    }
}

#[test]
fn fixing_kd_gives_c_l_d0() {
    let out = tune()
        .args(["--arch", "cascade", "--req", "lbw", "--fix", "kd=0", "--format", "json", "data/pitch.toml"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["gains"]["kd"], 0.0);
    assert!(v["js"].as_f64().unwrap() <= 0.9997 + 1e-9);
}

/// Without integral action the controller's integrator is not realised at all: an
/// unobservable pole at s = 0 would otherwise read as a pole on the imaginary axis (J = ∞).
/// The design agrees with the same tuning done on the sampled response (J_S 0.900), which has
/// no realisation.
#[test]
fn fixing_ki_to_zero_is_a_proper_design() {
    for (arch, req, want) in [("cascade", "hbw", 0.9003), ("pi", "lbw", 1.005)] {
        let out = tune()
            .args(["--arch", arch, "--req", req, "--fix", "ki=0", "--format", "json", "data/pitch.toml"])
            .output()
            .unwrap();
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["gains"]["ki"], 0.0);
        assert_eq!(v["stable"], true, "{v}");
        assert!(v["js"].as_f64().unwrap() < want, "{arch}: {v}");
        assert!(v["poles"].as_array().unwrap().iter().all(|p| p["re"].as_f64().unwrap() < -1e-3), "{}", v["poles"]);
    }
}

#[test]
fn infeasible_requirement_exits_3() {
    // An unstable rate loop must be stabilised with K_P ~ 1; with K̃_R held above 5 that
    // makes |R| far above the 0.001 this requirement allows.
    tune()
        .args([
            "--arch",
            "cascade",
            "--req",
            "tests/data/req_strict.toml",
            "--bound",
            "kr=5:10",
            "tests/data/unstable_rate.toml",
        ])
        .assert()
        .code(3)
        .stderr(predicate::str::contains("no start found stabilising gains"));
}

#[test]
fn bad_requirements_and_flags_exit_2_with_one_line() {
    let cases: [(&[&str], &str); 9] = [
        (&["--arch", "cascade", "--req", "mbw", "data/pitch.toml"], "unknown requirement `mbw`"),
        (
            &["--arch", "cascade", "--req", "tests/data/bad/req_unknown_key.toml", "data/pitch.toml"],
            "sensitivity.slope",
        ),
        (&["--arch", "cascade", "--req", "tests/data/bad/req_hf.toml", "data/pitch.toml"], "sensitivity.hf_db"),
        (&["--arch", "cascade", "--req", "hbw", "--fix", "kw=0", "data/pitch.toml"], "not a gain of the cascade law"),
        (&["--arch", "cascade", "--req", "hbw", "--bound", "kr=20:1", "data/pitch.toml"], "0 < LO < HI"),
        (&["--arch", "cascade", "--req", "hbw", "--pade", "11", "data/pitch.toml"], "--pade"),
        (&["--arch", "cascade", "--req", "hbw", "tests/data/biproper.toml"], "--deriv-filter"),
        (&["--arch", "cascade", "--req", "hbw", "tests/data/bad/nan_num.toml"], "tf.num[0]"),
        (&["analyze", "--arch", "pi", "--req", "hbw", "--gains", "kp=1", "data/pitch.toml"], "--gains"),
    ];
    for (args, want) in cases {
        let out = tune().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().filter(|l| !l.starts_with("warning:")).count(), 1, "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: expected '{want}' in {err}");
    }
}

#[test]
fn an_output_in_a_missing_directory_is_refused_before_the_work() {
    // Checked with the other options, so that no output is written before another one fails.
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("no/such/dir/g.toml");
    let out =
        tune().args(["--arch", "cascade", "--req", "lbw", "data/pitch.toml", "-o"]).arg(&target).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("does not exist") && out.stdout.is_empty());
    assert!(!target.exists());
}

#[test]
fn two_outputs_on_one_file_and_an_output_over_the_params_input_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("x.params");
    std::fs::write(&f, "MC_PITCH_P,6.5\n").unwrap();
    let base = ["--arch", "cascade", "--req", "lbw", "--autopilot", "px4", "data/pitch.toml"];
    let out = tune().args(base).arg("--params").arg(&f).arg("--emit").arg("px4").arg(&f).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "MC_PITCH_P,6.5\n");
    let g = dir.path().join("g.params");
    let out = tune().args(base).arg("-o").arg(&g).arg("--emit").arg("px4").arg(&g).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("two outputs"));
    assert!(!g.exists());
}

#[test]
fn analyze_exit_status_follows_the_requirement() {
    // Table 3's C_H on pitch.toml: J_S = 1.08 > 1, J_R = 0.62 -> 1.
    tune()
        .args([
            "analyze",
            "--arch",
            "cascade",
            "--req",
            "hbw",
            "--gains",
            "kp=0.142,ki=0.287,kd=0.00263,kr=12.5",
            "data/pitch.toml",
        ])
        .assert()
        .code(1)
        .stdout(predicate::str::contains("NOT met"));
    // An unstable gain set -> 3.
    tune()
        .args(["analyze", "--arch", "cascade", "--req", "hbw", "--gains", "kp=5,ki=5,kd=0.5,kr=100", "data/pitch.toml"])
        .assert()
        .code(3)
        .stdout(predicate::str::contains("UNSTABLE"));
}

#[test]
fn help_teaches() {
    tune()
        .arg("--help")
        .assert()
        .success()
        .stdout(predicate::str::contains("tune --arch cascade --req hbw").and(predicate::str::contains("Exit status")));
    tune().args(["analyze", "--help"]).assert().success().stdout(predicate::str::contains("kp=0.142"));
}

#[test]
fn an_unmet_requirement_is_said_on_stderr_when_the_report_goes_to_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = tune()
        .args(["--arch", "cascade", "--req", "hbw", "data/yaw.toml", "-o"])
        .arg(dir.path().join("y.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("requirement NOT met"));
}

#[test]
fn no_arguments_print_a_short_usage_with_an_example() {
    let out = tune().output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.lines().count() <= 10, "not short: {err}");
    for needle in ["example: tune --arch cascade --req hbw data/pitch.toml", "tune analyze", "tune identify", "--help"]
    {
        assert!(err.contains(needle), "{needle}: {err}");
    }
}
