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
    // The hbw design for the ±20 % gain, ±50 % delay family: the nominal loop as written has
    // J_R 0.54, but at the corner (gain 1.2, delay 10.4 ms) the gains as written (rounded to
    // the parameter file's precision) give J_R 1.0000011 > 1. The export checked the nominal
    // only and wrote the file with exit 0; it is now refused, naming the member.
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("r.params");
    let out = common::tune()
        .args(["--robust", "--arch", "cascade", "--req", "hbw", "--autopilot", "px4", "data/pitch-uncertain.toml"])
        .args(["--emit", "px4"])
        .arg(&f)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("member gain 1.2, delay 10.41 ms has J_R"), "{err}");
    assert!(!f.exists());
}

#[test]
fn regression_no_report_file_is_written_when_the_export_is_refused() {
    // Issue 21, defect 5: `-o` was written though `--emit` was refused (exit 3).
    let dir = tempfile::tempdir().unwrap();
    let (g, f) = (dir.path().join("g.toml"), dir.path().join("r.params"));
    let out = common::tune()
        .args(["--robust", "--arch", "cascade", "--req", "hbw", "--autopilot", "px4", "data/pitch-uncertain.toml"])
        .arg("-o")
        .arg(&g)
        .args(["--emit", "px4"])
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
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
