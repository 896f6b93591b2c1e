//! Robust multi-model tuning (`tune --robust`, `tune analyze --robust`) through the real binary,
//! on `data/pitch-uncertain.toml`: the reference pitch model (`data/pitch.toml`, fitted to the
//! paper's Tables 3–4) with its gain within ±20 % and its delay within ±50 %.

use crate::common;

use common::{tune, tune_json as json};
use serde_json::Value;

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The nominal C_L design violates J_R ≤ 1 on the family (worst at +20 % gain and +50 %
/// delay); the robust design meets the requirement on every member and on the 121-member
/// re-check, at a small cost in nominal J_S.
#[test]
fn robust_design_holds_where_the_nominal_fails() {
    let dir = tempfile::tempdir().unwrap();
    let nominal = dir.path().join("c_l.toml");
    let robust = dir.path().join("c_l_rob.toml");
    tune().args(["--arch", "cascade", "--req", "lbw", "data/pitch.toml", "-o"]).arg(&nominal).assert().success();

    let (code, v) = json(&[
        "analyze",
        "--robust",
        "--req",
        "lbw",
        "--gains",
        nominal.to_str().unwrap(),
        "data/pitch-uncertain.toml",
    ]);
    assert_eq!(code, Some(3), "the nominal design is infeasible on the family");
    let r = &v["robust"];
    assert!(f(&r["worst_jr"]) > 10.0 && f(&r["worst_js"]) > 1.0, "{r}");
    assert_eq!(r["met"], false);

    let (code, v) = json(&["--robust", "--arch", "cascade", "--req", "lbw", "data/pitch-uncertain.toml"]);
    assert_eq!(code, Some(0));
    let r = &v["robust"];
    assert_eq!(r["met"], true);
    let members = r["members"].as_array().unwrap();
    assert_eq!(members.len(), 9, "3 gains × 3 delays, the nominal at the centre");
    assert_eq!(members[0]["label"], "nominal");
    for m in members {
        assert_eq!(m["stable"], true, "{m}");
        assert!(f(&m["jr"]) <= 1.0 + 1e-6, "{m}");
        // Synthesis is on the Padé delay; the exact delay agrees to well inside 1e-3 here.
        assert!((f(&m["jr_exact"]) / f(&m["jr"]) - 1.0).abs() < 1e-3, "{m}");
        assert!((f(&m["js_exact"]) / f(&m["js"]) - 1.0).abs() < 1e-3, "{m}");
        assert!(f(&m["js"]) <= f(&r["worst_js"]) && f(&r["worst_js"]) < 0.8, "{m}");
    }
    // The worst J_S and J_R members are marked, and the worst case is what was reported.
    let active_js: Vec<_> = members.iter().filter(|m| m["active_js"] == true).collect();
    assert_eq!(active_js.len(), 1);
    assert_eq!(f(&active_js[0]["js"]), f(&r["worst_js"]));
    assert!(members.iter().any(|m| m["active_jr"] == true && m["label"] == "gain 1.2, delay 10.41 ms"));
    let check = &r["check"];
    assert_eq!(check["members"], 121);
    assert_eq!(check["all_stable"], true);
    assert!(f(&check["worst_jr"]) <= 1.0 + 1e-3 && f(&check["worst_js"]) <= f(&r["worst_js"]) * (1.0 + 1e-3));
    // The nominal member pays a little for robustness.
    assert!(f(&v["js"]) > 0.7548 && f(&v["js"]) < 0.8, "{}", v["js"]);

    // The written gains file reads back into the robust analysis with the same worst case.
    tune()
        .args(["--robust", "--arch", "cascade", "--req", "lbw", "data/pitch-uncertain.toml", "-o"])
        .arg(&robust)
        .assert()
        .success();
    let (code, back) = json(&[
        "analyze",
        "--robust",
        "--req",
        "lbw",
        "--gains",
        robust.to_str().unwrap(),
        "data/pitch-uncertain.toml",
    ]);
    assert_eq!(code, Some(0));
    assert!((f(&back["robust"]["worst_js"]) / f(&r["worst_js"]) - 1.0).abs() < 1e-12);
    let text = std::fs::read_to_string(&robust).unwrap();
    assert!(text.contains("robust_worst_js") && text.contains("robust_members = 9"), "{text}");
}

#[test]
fn robust_tuning_is_deterministic() {
    let args = ["--robust", "--arch", "pi", "--req", "lbw", "data/pitch-uncertain.toml"];
    let (_, a) = json(&args);
    let (_, b) = json(&args);
    assert_eq!(a["gains"], b["gains"]);
    assert_eq!(a["robust"]["members"], b["robust"]["members"]);
}

/// Further models in `models = [...]` join the family, each at every gain sample.
#[test]
fn listed_models_join_the_family() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("nominal.toml"),
        "[tf]\nnum = [9216.69, 23244.8]\nden = [1.0, 20.8856, 110.458, 860.449]\ndelay = 0.006943\n\
         [uncertainty]\ngain = [0.9, 1.1]\nmodels = [\"heavy.toml\"]\nsamples = 2\ncheck_samples = 3\n",
    )
    .unwrap();
    // A heavier airframe: 25 % less gain, the same poles.
    std::fs::write(
        d.join("heavy.toml"),
        "[tf]\nnum = [6912.52, 17433.6]\nden = [1.0, 20.8856, 110.458, 860.449]\ndelay = 0.006943\n",
    )
    .unwrap();
    let (code, v) = json(&["--robust", "--arch", "cascade", "--req", "lbw", d.join("nominal.toml").to_str().unwrap()]);
    assert!(code == Some(0) || code == Some(1), "{v}");
    let labels: Vec<&str> =
        v["robust"]["members"].as_array().unwrap().iter().map(|m| m["label"].as_str().unwrap()).collect();
    assert_eq!(labels, ["nominal", "gain 0.9", "gain 1.1", "heavy.toml, gain 0.9", "heavy.toml, gain 1.1"]);
    for m in v["robust"]["members"].as_array().unwrap() {
        assert!(f(&m["jr"]) <= 1.0 + 1e-6, "{m}");
    }
}

#[test]
fn bad_uncertainty_is_a_one_line_error_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let tf = "[tf]\nnum = [1.0]\nden = [1.0, 1.0]\ndelay = 0.005\n";
    let cases = [
        ("", "needs an [uncertainty] table"),
        ("[uncertainty]\ngain = [1.2, 0.8]\n", "uncertainty.gain"),
        ("[uncertainty]\ngain = [-0.2, 0.8]\n", "uncertainty.gain"),
        ("[uncertainty]\ndelay = [-0.001, 0.01]\n", "uncertainty.delay"),
        ("[uncertainty]\ngain = [0.8, 1e300]\n", "uncertainty.gain"),
        ("[uncertainty]\ndelay = [0.001, 100.0]\n", "uncertainty.delay"),
        ("[uncertainty]\ngain = [0.8, 1.2]\nsamples = 30\n", "uncertainty.samples"),
        ("[uncertainty]\ngian = [0.8, 1.2]\n", "unknown field `gian`"),
        ("[uncertainty]\nmodels = [\"missing.toml\"]\n", "missing.toml"),
    ];
    for (extra, want) in cases {
        let m = dir.path().join("m.toml");
        std::fs::write(&m, format!("{tf}{extra}")).unwrap();
        let out = tune().args(["--robust", "--arch", "cascade", "--req", "lbw"]).arg(&m).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{extra}: {err}");
        assert!(err.contains(want), "{extra}: wanted `{want}` in {err}");
        assert_eq!(err.trim_end().lines().filter(|l| !l.starts_with("warning:")).count(), 1, "{err}");
    }
}

/// A family wider than any one design can hold: the dense re-check finds unstable members, adds
/// the worst to the synthesis family (up to three rounds) and the run exits 3.
#[test]
fn an_unstable_dense_member_makes_the_run_infeasible() {
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("wide.toml");
    std::fs::write(
        &m,
        "[tf]\nnum = [9216.69, 23244.8]\nden = [1.0, 20.8856, 110.458, 860.449]\ndelay = 0.006943\n\
         [uncertainty]\ngain = [0.2, 5.0]\ndelay = [0.001, 0.05]\nsamples = 2\ncheck_samples = 15\n",
    )
    .unwrap();
    let (code, v) = json(&["--robust", "--arch", "cascade", "--req", "hbw", m.to_str().unwrap()]);
    assert_eq!(code, Some(3), "{}", v["robust"]);
    let r = &v["robust"];
    assert_eq!(r["check"]["all_stable"], false);
    assert_eq!(r["met"], false);
    assert!(r["rounds"].as_u64().unwrap() > 1 && !r["added"].as_array().unwrap().is_empty(), "{r}");
    // Nothing is written for it (issue 11 §5), unless forced, and then marked.
    let (g, p) = (dir.path().join("g.toml"), dir.path().join("v.params"));
    let run = |force: bool| {
        let mut cmd = tune();
        cmd.args(["--robust", "--arch", "cascade", "--req", "hbw", "--axis", "pitch"]).arg(&m);
        cmd.arg("-o").arg(&g).args(["--autopilot", "px4", "--emit", "px4"]).arg(&p);
        if force {
            cmd.arg("--force");
        }
        cmd.output().unwrap().status.code()
    };
    assert_eq!(run(false), Some(3));
    assert!(!g.exists() && !p.exists());
    assert_eq!(run(true), Some(3));
    assert!(std::fs::read_to_string(&g).unwrap().starts_with("# UNSAFE"));
    assert!(std::fs::read_to_string(&p).unwrap().contains("UNSAFE"));
}

#[test]
fn regression_a_robust_export_is_checked_on_every_member_as_it_will_fly() {
    // The hbw design for the ±20 % gain, ±50 % delay family in PX4's loop. The export once
    // checked the nominal only and wrote a file whose corner member (gain 1.2, delay 10.4 ms)
    // had J_R 1.0000011 as written; it then refused it, naming the member. `--robust` now tunes
    // for the sampled loop over the ranges (W_R scaled by 1.017), so the file is written, and it
    // is safe on every member as it will fly: the robust analysis of the written gains in the
    // same loop, grid and range search, says so.
    let dir = tempfile::tempdir().unwrap();
    let (file, g) = (dir.path().join("r.params"), dir.path().join("g.toml"));
    let out = common::tune()
        .args(["--robust", "--arch", "cascade", "--req", "hbw", "--autopilot", "px4", "data/pitch-uncertain.toml"])
        .args(["--emit", "px4"])
        .arg(&file)
        .arg("-o")
        .arg(&g)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "J_S is not met, the design is safe: {err}");
    assert!(err.contains("W_R scaled by"), "{err}");
    assert!(file.exists() && g.exists());
    let (code, v) = json(&[
        "analyze",
        "--robust",
        "--req",
        "hbw",
        "--autopilot",
        "px4",
        "--gains",
        g.to_str().unwrap(),
        "data/pitch-uncertain.toml",
    ]);
    assert_eq!(code, Some(1), "{v}");
    let check = &v["robust"]["check"];
    assert_eq!(check["all_stable"], true, "{check}");
    assert!(f(&check["worst_jr"]) <= 1.0 + 1e-6, "{check}");
    assert_eq!(check["search"]["sampled"], true, "{check}");
}

#[test]
fn regression_no_report_file_is_written_when_the_export_is_refused() {
    // Issue 21, defect 5: `-o` was written though `--emit` was refused (exit 3).
    let dir = tempfile::tempdir().unwrap();
    let (g, f) = (dir.path().join("g.toml"), dir.path().join("r.params"));
    // Gains held where members are unstable as they will fly: the export is refused on the
    // family's check, and the report file with it.
    let out = common::tune()
        .args(["--robust", "--arch", "cascade", "--req", "hbw", "--autopilot", "px4", "data/pitch-uncertain.toml"])
        .args(["--fix", "kp=0.6", "--fix", "kr=12"])
        .arg("-o")
        .arg(&g)
        .args(["--emit", "px4"])
        .arg(&f)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("as it will fly, a member of the family is unstable"), "{err}");
    assert!(!g.exists() && !f.exists());
    // Unstable gains given to analyze are no gains file either.
    let bad = dir.path().join("bad.toml");
    let out = common::tune()
        .args(["analyze", "--arch", "cascade", "--req", "lbw", "--gains", "kp=1.2,ki=0.5,kd=0.004,kr=12"])
        .args(["data/pitch.toml", "-o"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(!bad.exists());
}

/// Issue 22: a robust design is certified over its continuous ranges, not only at its samples.
/// Its gains are evaluated here independently of the tuner: the paper's cascade loop written
/// out (`Δ = 1 + PI·G(1 + K̃_R/s) + K_D s G`, `R = −K̃_R PI/Δ`, `S = 1 + G R/s`) with the plant's
/// polynomials and the exact delay `e^{−jωτ}`, on a 21 × 21 grid of the gain and delay ranges
/// (corners included) and 1,500 frequencies refined at every local maximum. Before the range
/// search the design met J_R ≤ 1 on its 121 re-check members with the Padé delay, and this
/// grid found J_R 1.00005 at the corner (gain 1.2, delay 10.4 ms); the search's worst case is
/// now within the reported figure and J_R ≤ 1 + 1e-6.
#[test]
fn regression_a_robust_design_holds_between_its_samples_on_an_independent_dense_grid() {
    use attune::linalg::C64;
    let (code, v) = json(&["--robust", "--arch", "cascade", "--req", "hbw", "data/pitch-uncertain.toml"]);
    assert!(matches!(code, Some(0) | Some(1)), "{v}");
    let r = &v["robust"];
    let search = &r["check"]["search"];
    assert_eq!(search["all_stable"], true, "{search}");
    let [kp, ki, kd, kr] = ["kp", "ki", "kd", "kr"].map(|k| f(&v["gains"][k]));
    let wr = &v["wr"];
    let (wk, wp, wz) = (f(&wr["k"]), f(&wr["p"]), f(&wr["z"]));
    // data/pitch.toml's plant: rate/moment = num/den.
    let (num, den) = ([9216.69, 23244.8], [1.0, 20.8856, 110.458, 860.449]);
    let poly = |c: &[f64], s: C64| c.iter().fold(C64::new(0.0, 0.0), |a, &x| a * s + x);
    let jr_at = |gain: f64, tau: f64| {
        let val = |w: f64| {
            let s = C64::new(0.0, w);
            let g = poly(&num, s) / poly(&den, s) * gain * C64::from_polar(1.0, -w * tau);
            let pi = kp + ki / s;
            let delta = 1.0 + pi * g * (1.0 + kr / s) + kd * s * g;
            let rr = -kr * pi / delta;
            (wk * (s + wz) / (s + wp) * rr).norm()
        };
        crate::common::refined_peak(val, 0.01, 1e4)
    };
    let (mut worst, mut at) = (0.0f64, (0.0, 0.0));
    for i in 0..21 {
        for j in 0..21 {
            let gain = 0.8 + 0.4 * i as f64 / 20.0;
            let tau = 0.0034715 + (0.0104145 - 0.0034715) * j as f64 / 20.0;
            let jr = jr_at(gain, tau);
            if jr > worst {
                (worst, at) = (jr, (gain, tau));
            }
        }
    }
    eprintln!("independent dense grid: worst J_R {worst:.9} at gain {}, delay {} ms", at.0, at.1 * 1e3);
    let reported = f(&r["check"]["worst_jr"]);
    assert!(worst <= 1.0 + 1e-6, "J_R {worst} at {at:?} on the dense grid");
    assert!(worst <= reported * (1.0 + 1e-6), "the dense grid's {worst} exceeds the reported worst case {reported}");
    assert!((reported - worst).abs() < 1e-4, "the reported worst case {reported} is far from the grid's {worst}");
}
