//! Issue 11 regressions through the binary: files are never destroyed or written for a design
//! that cannot fly, tuned designs hold on the exact delay, hostile coefficients are refused,
//! and inputs that look wrong are warned about.

use crate::common;

use common::{tune, tune_json};

#[test]
fn regression_output_equal_to_the_input_model_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("m.toml");
    std::fs::copy("data/pitch.toml", &m).unwrap();
    let before = std::fs::read_to_string(&m).unwrap();
    let out = tune().args(["--arch", "cascade", "--req", "hbw"]).arg(&m).arg("-o").arg(&m).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("refusing to overwrite"));
    assert_eq!(std::fs::read_to_string(&m).unwrap(), before, "the model was replaced");
}

#[test]
fn regression_exit_3_writes_nothing_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let (g, p) = (dir.path().join("g.toml"), dir.path().join("v.params"));
    std::fs::write(&g, "previous good gains\n").unwrap();
    let args = ["--arch", "cascade", "--req", "hbw", "--fix", "kr=200,kp=2", "--autopilot", "px4", "data/pitch.toml"];
    let out = tune().args(args).arg("-o").arg(&g).args(["--emit", "px4"]).arg(&p).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert_eq!(std::fs::read_to_string(&g).unwrap(), "previous good gains\n");
    assert!(!p.exists(), "a parameter file was written for an unstable design");
    let out = tune().args(args).arg("-o").arg(&g).args(["--emit", "px4"]).arg(&p).arg("--force").output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(std::fs::read_to_string(&g).unwrap().starts_with("# UNSAFE"));
    assert!(std::fs::read_to_string(&p).unwrap().contains("UNSAFE"));
}

#[test]
fn regression_tuned_designs_hold_on_the_exact_delay() {
    // data/pitch.toml's C_L had J_R = 1.000005 with the exact delay at Padé order 3.
    for (model, req, fix) in [("data/pitch.toml", "lbw", "none"), ("data/pitch-synth.toml", "hbw", "none")] {
        let mut args = vec!["--arch", "cascade", "--req", req, model];
        if fix != "none" {
            args.extend(["--fix", fix]);
        }
        let (code, v) = tune_json(&args);
        assert!(matches!(code, Some(0) | Some(1)), "{model} {req}: exit {code:?}");
        let jr_exact = v["jr_exact"].as_f64().unwrap();
        assert!(jr_exact <= 1.0 + 1e-6, "{model} {req}: exact-delay J_R {jr_exact}");
        assert!(v["pade"].as_u64().unwrap() >= 3);
    }
}

#[test]
fn regression_a_sub_nanosecond_delay_is_no_delay() {
    let dir = tempfile::tempdir().unwrap();
    let mut js = Vec::new();
    for delay in ["1e-15", "3e-11", "0.0"] {
        let m = dir.path().join(format!("d{delay}.toml"));
        std::fs::write(
            &m,
            format!("[tf]\nnum = [9216.69, 23244.8]\nden = [1.0, 20.8856, 110.458, 860.449]\ndelay = {delay}\n"),
        )
        .unwrap();
        let (code, v) = tune_json(&[
            "analyze",
            "--arch",
            "cascade",
            "--req",
            "hbw",
            "--gains",
            "kp=0.142,ki=0.287,kd=0.00263,kr=12.5",
            m.to_str().unwrap(),
        ]);
        assert!(matches!(code, Some(0) | Some(1)), "delay {delay}: exit {code:?} {v}");
        js.push(v["js"].as_f64().unwrap());
    }
    assert!(js.iter().all(|j| (j - js[2]).abs() <= 1e-9 * js[2]), "{js:?}");
}

#[test]
fn regression_hostile_coefficients_are_refused_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    for (den, want) in
        [("[1e-310, 1, 1]", "subnormal"), ("[1e300, 1e305, 1e307]", "too large"), ("[1e-14, 1, 1]", "poles span")]
    {
        let m = dir.path().join("h.toml");
        std::fs::write(&m, format!("[tf]\nnum = [1.0]\nden = {den}\ndelay = 0.005\n")).unwrap();
        let out = tune().arg("norm").arg(&m).timeout(std::time::Duration::from_secs(20)).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{den}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("tf.den") && err.contains(want), "{den}: {err}");
    }
}

/// `tune norm` takes any LTI model: only the warnings that are not about rate loops.
#[test]
fn norm_gives_no_rate_loop_warnings() {
    let out = tune().args(["norm", "tests/data/zpk.toml"]).output().unwrap();
    assert!(!String::from_utf8_lossy(&out.stderr).contains("delay"), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn inputs_that_look_wrong_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    for (body, want) in [
        ("num = [9216.69, 23244.8]\nden = [1.0, 20.8856, 110.458, 860.449]\n", "no delay key"),
        ("num = [9216.69, 23244.8]\nden = [1.0, 20.8856, 110.458, 860.449]\ndelay = 7\n", "milliseconds"),
        ("num = [1.0]\nden = [1, -2.9, 2.81, -0.909]\ndelay = 0.005\n", "z-domain"),
        ("num = [9216.69, 23244.8]\nden = [1.0, 20.8856, 110.458, 860.449, 0.0]\ndelay = 0.007\n", "angle"),
    ] {
        let m = dir.path().join("w.toml");
        std::fs::write(&m, format!("[tf]\n{body}")).unwrap();
        let out = tune()
            .args(["analyze", "--arch", "cascade", "--req", "hbw", "--gains", "kp=0.1,ki=0.1,kd=0.001,kr=1"])
            .arg(&m)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("warning:") && err.contains(want), "{body}: {err}");
    }
}

#[test]
fn regression_an_unstable_loop_has_no_margins_or_bandwidths() {
    let args =
        ["analyze", "--arch", "cascade", "--req", "hbw", "--gains", "kp=0.6,ki=0.3,kd=0.001,kr=30", "data/pitch.toml"];
    let (code, v) = tune_json(&args);
    assert_eq!(code, Some(3));
    assert_eq!(v["stable"], false);
    for k in ["gain_margin_db", "phase_margin_deg", "drb_rad_s", "omega_t_rad_s", "disk_alpha", "drp_db"] {
        assert!(v[k].is_null(), "{k} = {} for an unstable loop", v[k]);
    }
    let out = tune().args(args).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("margins    not defined") && !text.contains("GM "), "{text}");
}

/// The disk margin is 1/max|S − 1/2| (checked on a dense grid of the exact-delay loop), and its
/// equivalent gain and phase margins are never larger than the classical ones.
#[test]
fn disk_margin_matches_its_definition() {
    use attune::arch::{Arch, ControlLaw};
    use attune::metrics::LoopEvaluator;
    let m = attune::spec::Model::parse(&std::fs::read_to_string("data/pitch.toml").unwrap()).unwrap();
    let plant = m.lti().unwrap().to_plant().unwrap();
    let law = ControlLaw::new(Arch::Cascade);
    for (gains, arg) in [
        ([0.142, 0.287, 0.00263, 12.5], "kp=0.142,ki=0.287,kd=0.00263,kr=12.5"),
        ([0.187, 0.362, 0.00344, 3.30], "kp=0.187,ki=0.362,kd=0.00344,kr=3.30"),
    ] {
        let (_, v) = tune_json(&["analyze", "--arch", "cascade", "--req", "hbw", "--gains", arg, "data/pitch.toml"]);
        let alpha = v["disk_alpha"].as_f64().unwrap();
        let mut ev = LoopEvaluator::new(&plant, &law, &gains).unwrap();
        let peak = attune::lti::log_grid(0.01, 1e4, 200_000)
            .into_iter()
            .map(|w| (ev.at(w).sens - 0.5).norm())
            .fold(0.0, f64::max);
        assert!((alpha - 1.0 / peak).abs() <= 1e-6 * alpha, "{arg}: α {alpha} vs {}", 1.0 / peak);
        assert!(v["disk_gain_margin_db"].as_f64().unwrap() <= v["gain_margin_db"].as_f64().unwrap() + 1e-9);
        assert!(v["disk_phase_margin_deg"].as_f64().unwrap() <= v["phase_margin_deg"].as_f64().unwrap() + 1e-9);
        let a2 = alpha / 2.0;
        let gm = 20.0 * ((1.0 + a2) / (1.0 - a2)).log10();
        assert!((v["disk_gain_margin_db"].as_f64().unwrap() - gm).abs() < 1e-9);
    }
}

/// Regression: the temp-then-rename write replaced a symlink by a regular file (its target
/// untouched) and replaced special files. A link is written through; a device is written to.
#[cfg(unix)]
/// Regression (issue 21, defect 6): every output of a run is written at its end, all or none.
/// The parameter file was written, then the report's `-o /dev/full` failed (exit 4) and left
/// it behind; the figures likewise.
#[test]
fn regression_a_failed_output_leaves_no_other_output_behind() {
    if !std::path::Path::new("/dev/full").exists() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (params, figs) = (dir.path().join("p.params"), dir.path().join("figs"));
    let out = tune()
        .args(["--arch", "cascade", "--req", "hbw", "--autopilot", "px4@1.15", "data/pitch.toml", "--emit", "px4"])
        .arg(&params)
        .arg("--plot")
        .arg(&figs)
        .args(["-o", "/dev/full"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(err.contains("/dev/full") && err.contains("nothing was written"), "{err}");
    assert!(!params.exists(), "the parameter file was written although the run failed");
    assert!(!err.contains("wrote"), "a file was said to be written: {err}");
    let figures = std::fs::read_dir(&figs).map(|d| d.count()).unwrap_or(0);
    assert_eq!(figures, 0, "figures were written although the run failed");
}

#[test]
fn regression_writes_go_through_symlinks_and_into_special_files() {
    let dir = tempfile::tempdir().unwrap();
    let (target, link) = (dir.path().join("target.toml"), dir.path().join("link.toml"));
    std::fs::write(&target, "old\n").unwrap();
    std::os::unix::fs::symlink("target.toml", &link).unwrap();
    let model = std::fs::canonicalize("data/pitch.toml").unwrap();
    let model = model.to_str().unwrap();
    let args = ["--arch", "cascade", "--req", "hbw", model, "-o"];
    tune().args(args).arg(&link).assert().success();
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link was replaced");
    assert!(std::fs::read_to_string(&target).unwrap().contains("arch = \"cascade\""));
    // A character device: /dev/null takes the report and stays a device.
    tune().args(args).arg("/dev/null").assert().success();
    assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
    // /dev/full: the write fails with the documented exit code 4, naming the file.
    if std::path::Path::new("/dev/full").exists() {
        let out = tune().args(args).arg("/dev/full").output().unwrap();
        assert_eq!(out.status.code(), Some(4));
        assert!(String::from_utf8_lossy(&out.stderr).contains("/dev/full"));
    }
    // -o - is standard output.
    let out = tune().args(args).arg("-").current_dir(dir.path()).arg("--format").arg("toml").output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("arch = \"cascade\""));
    assert!(!dir.path().join("-").exists());
}

#[test]
fn regression_analyze_and_simulate_refuse_to_overwrite_their_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("g.toml");
    tune().args(["--arch", "cascade", "--req", "hbw", "data/pitch.toml", "-o"]).arg(&g).assert().success();
    let before = std::fs::read_to_string(&g).unwrap();
    let out = tune()
        .args(["analyze", "--req", "hbw", "--gains"])
        .arg(&g)
        .arg("data/pitch.toml")
        .arg("-o")
        .arg(&g)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    let out = tune().args(["simulate", "--gains"]).arg(&g).arg("data/pitch.toml").arg("-o").arg(&g).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_to_string(&g).unwrap(), before);
}

#[test]
fn regression_bounded_work_and_conflicting_options_are_refused_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let r1 = dir.path().join("r1.toml");
    std::fs::write(&r1, "[sensitivity]\ndrb = 1e300\nhf_db = 6\nlf_db = -40\n[control]\nk = 0.2\np = 23\nz = 1e-4\n")
        .unwrap();
    let r2 = dir.path().join("r2.toml");
    std::fs::write(&r2, "[sensitivity]\ndrb = 9\nhf_db = 6\nlf_db = -40\n[control]\nk = 1e-300\np = 23\nz = 1e-4\n")
        .unwrap();
    let (r1s, r2s) = (r1.to_str().unwrap().to_string(), r2.to_str().unwrap().to_string());
    let cases: Vec<(Vec<&str>, String)> = vec![
        (vec!["--arch", "cascade", "--req", "hbw", "--starts", "1000000000", "data/pitch.toml"], "--starts".into()),
        (vec!["sweep", "data/pitch.toml", "--threads", "20000", "-o", "x.csv"], "--threads".into()),
        (
            vec!["--arch", "cascade", "--req", "hbw", "--fix", "kd=0", "--fix", "kd=0.01", "data/pitch.toml"],
            "given twice".into(),
        ),
        (vec!["--arch", "cascade", "--req", &r1s, "data/pitch.toml"], format!("{r1s}: key `sensitivity.drb`")),
        (vec!["--arch", "cascade", "--req", &r2s, "data/pitch.toml"], format!("{r2s}: key `control.k`")),
    ];
    for (args, want) in cases {
        let out = tune().args(&args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&want), "{args:?}: wanted `{want}` in {err}");
    }
    assert!(!std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("x.csv").exists());
}

#[test]
fn regression_the_pole_list_is_the_loops_not_the_weights() {
    let g = "kp=0.142,ki=0.287,kd=0.00263,kr=12.5";
    let (_, a) = tune_json(&["analyze", "--arch", "cascade", "--req", "hbw", "--gains", g, "data/pitch.toml"]);
    let (_, b) = tune_json(&["analyze", "--arch", "cascade", "--req", "lbw", "--gains", g, "data/pitch.toml"]);
    assert_eq!(a["poles"], b["poles"], "the poles changed with the requirement");
    let ws_pole = a["ws"]["p"].as_f64().unwrap();
    for p in a["poles"].as_array().unwrap() {
        let re = p["re"].as_f64().or_else(|| p[0].as_f64()).unwrap_or(f64::NAN);
        assert!((re + ws_pole).abs() > 1e-6 * ws_pole, "W_S's pole {ws_pole} listed: {p}");
    }
}

#[test]
fn regression_axis_mismatch_and_radian_phase_are_warned_about() {
    let out = tune().args(["--arch", "cascade", "--req", "hbw", "--axis", "roll", "data/pitch.toml"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("warning:") && err.contains("axis = \"pitch\""), "{err}");
    // The bundled measured response with its phase converted to radians.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("data/pitch-frd.csv").unwrap();
    let mut csv = String::new();
    for line in text.lines() {
        let f: Vec<&str> = line.split(',').collect();
        match f.as_slice() {
            [w, m, p] if w.parse::<f64>().is_ok() => {
                csv.push_str(&format!("{w},{m},{}\n", p.parse::<f64>().unwrap().to_radians()));
            }
            _ => csv.push_str(&format!("{line}\n")),
        }
    }
    std::fs::write(dir.path().join("r.csv"), csv).unwrap();
    let m = dir.path().join("r.toml");
    std::fs::write(&m, "axis = \"pitch\"\n[frd]\nfile = \"r.csv\"\nunstable_poles = 0\n").unwrap();
    let out = tune().args(["--arch", "cascade", "--req", "hbw"]).arg(&m).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("radians"), "{err}");
}

/// Regression (issue 11 §6b): `simulate` reported "settled after 4.90 s" (always duration −
/// 0.1 s) for a tumbling design, for NaN states and for a 180° step; tiny steps allocated
/// hundreds of GB.
#[test]
fn regression_simulate_claims_only_what_happened() {
    let dir = tempfile::tempdir().unwrap();
    let (good, bad) = (dir.path().join("good.toml"), dir.path().join("bad.toml"));
    tune().args(["--arch", "cascade", "--req", "hbw", "data/pitch.toml", "-o"]).arg(&good).assert().success();
    tune()
        .args(["--arch", "cascade", "--req", "hbw", "--fix", "kp=50,kr=200", "data/pitch.toml", "--force", "-o"])
        .arg(&bad)
        .assert()
        .code(3);
    let sim = |g: &std::path::Path, extra: &[&str]| {
        let out = tune().arg("simulate").arg("--gains").arg(g).arg("data/pitch.toml").args(extra).output().unwrap();
        (out.status.code(), String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr))
    };
    let (code, text) = sim(&bad, &["--scenario", "step", "--saturation", "none"]);
    assert_eq!(code, Some(3), "{text}");
    assert!(text.contains("DIVERGED") && !text.contains("settled (2 %)"), "{text}");
    let (code, text) = sim(&good, &["--scenario", "step", "--amplitude-deg", "180"]);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("not settled") && !text.contains("settled (2 %)"), "{text}");
    let (code, text) = sim(&good, &["--scenario", "step", "--amplitude-deg", "20"]);
    assert_eq!(code, Some(0));
    assert!(text.contains("settled (2 %)"), "{text}");
    for extra in [
        &["--amplitude-deg", "nan"][..],
        &["--dt", "1e-9"],
        &["--duration", "3600", "--dt", "1e-4"],
        &["--filter-wn", "1e9"],
    ] {
        let (code, text) = sim(&good, extra);
        assert_eq!(code, Some(2), "{extra:?}: {text}");
    }
}

#[cfg(target_os = "linux")]
#[test]
fn regression_an_error_with_stderr_on_a_full_disk_keeps_its_exit_code() {
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let out = std::process::Command::new(assert_cmd::cargo::cargo_bin("tune"))
        .args(["--arch", "cascade", "--req", "nope", "data/pitch.toml"])
        .stderr(full)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn regression_an_impossible_export_is_refused_before_tuning() {
    let dir = tempfile::tempdir().unwrap();
    let (g, p) = (dir.path().join("g.toml"), dir.path().join("x.params"));
    let out = tune()
        .args(["--arch", "pi", "--req", "hbw", "--autopilot", "px4", "data/pitch.toml", "--emit", "px4"])
        .arg(&p)
        .arg("-o")
        .arg(&g)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no equivalent"), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stdout.is_empty() && !g.exists() && !p.exists(), "work was done before the refusal");
}

/// Issue 11 §4: the disk margin as a requirement (`[margins] disk_alpha_min`) is a constraint of
/// the synthesis, checked with the exact delay, and refused where it is not supported.
#[test]
fn disk_margin_requirement_is_enforced() {
    let dir = tempfile::tempdir().unwrap();
    let req = dir.path().join("disk.toml");
    let base = std::fs::read_to_string("configs/hbw.toml").unwrap();
    std::fs::write(&req, format!("{base}\n[margins]\ndisk_alpha_min = 0.95\n")).unwrap();
    let r = req.to_str().unwrap();
    let (_, plain) = tune_json(&["--arch", "cascade", "--req", "hbw", "data/pitch.toml"]);
    let plain_alpha = plain["disk_alpha"].as_f64().unwrap();
    assert!(plain_alpha < 0.95, "the plain design already has α = {plain_alpha}: the test would prove nothing");
    let (code, v) = tune_json(&["--arch", "cascade", "--req", r, "data/pitch.toml"]);
    assert_eq!(code, Some(0), "{v}");
    let alpha = v["disk_alpha"].as_f64().unwrap();
    assert!(alpha >= 0.95 * (1.0 - 1e-6), "α = {alpha}");
    assert!(v["jr_exact"].as_f64().unwrap() <= 1.0 + 1e-6);
    assert_eq!(v["disk_alpha_min"].as_f64(), Some(0.95));
    // The price: a larger J_S than without the margin requirement.
    assert!(v["js"].as_f64().unwrap() > plain["js"].as_f64().unwrap());
    // Given gains that miss it: exit 3 with the reason.
    let out = tune()
        .args([
            "analyze",
            "--arch",
            "cascade",
            "--req",
            r,
            "--gains",
            "kp=0.142,ki=0.287,kd=0.00263,kr=12.5",
            "data/pitch.toml",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("disk margin α = 0.705"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    // Out of range, and with --robust: refused.
    std::fs::write(&req, format!("{base}\n[margins]\ndisk_alpha_min = 2.5\n")).unwrap();
    let out = tune().args(["--arch", "cascade", "--req", r, "data/pitch.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("margins.disk_alpha_min"));
}

/// Issue 22: `--robust` takes `[margins] disk_alpha_min` (it was refused). Every member, between
/// the samples too, keeps the margin with the exact delay: checked here on an independent 21×21
/// grid of the ranges with the cascade's sensitivity written out from the plant's polynomials
/// (S = (1 + C_ω G)/(1 + C_ω G + K_R PI G/s), α = 1/‖S − ½‖∞).
#[test]
fn robust_designs_keep_a_required_disk_margin_over_the_ranges() {
    use attune::linalg::C64;
    let dir = tempfile::tempdir().unwrap();
    let req = dir.path().join("disk.toml");
    let base = std::fs::read_to_string("configs/hbw.toml").unwrap();
    std::fs::write(&req, format!("{base}\n[margins]\ndisk_alpha_min = 0.9\n")).unwrap();
    let r = req.to_str().unwrap();
    let (_, plain) = tune_json(&["--robust", "--arch", "cascade", "--req", "hbw", "data/pitch-uncertain.toml"]);
    let plain_min = plain["robust"]["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["disk_alpha"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(plain_min < 0.9, "without the requirement a member already has α = {plain_min}: the test proves nothing");
    let (code, v) = tune_json(&["--robust", "--arch", "cascade", "--req", r, "data/pitch-uncertain.toml"]);
    assert!(matches!(code, Some(0) | Some(1)), "{v}");
    let members = v["robust"]["members"].as_array().unwrap();
    assert!(members.iter().all(|m| m["disk_ok"] == true), "{members:?}");
    let reported_min = members.iter().map(|m| m["disk_alpha"].as_f64().unwrap()).fold(f64::INFINITY, f64::min);
    assert_eq!(v["robust"]["check"]["search"]["all_stable"], true);
    assert!(v["robust"]["check"]["worst_jr"].as_f64().unwrap() <= 1.0 + 1e-6);
    let g = |k: &str| v["gains"][k].as_f64().unwrap();
    let (kp, ki, kd, kr) = (g("kp"), g("ki"), g("kd"), g("kr"));
    let (num, den) = ([9216.69, 23244.8], [1.0, 20.8856, 110.458, 860.449]);
    let poly = |c: &[f64], s: C64| c.iter().fold(C64::new(0.0, 0.0), |a, &x| a * s + x);
    let alpha_at = |gain: f64, tau: f64| {
        let val = |w: f64| {
            let s = C64::new(0.0, w);
            let gp = poly(&num, s) / poly(&den, s) * gain * C64::from_polar(1.0, -w * tau);
            let pi = kp + ki / s;
            let inner = 1.0 + pi * gp + kd * s * gp;
            (inner / (inner + pi * gp * kr / s) - 0.5).norm()
        };
        1.0 / crate::common::refined_peak(val, 0.01, 1e4)
    };
    let mut worst = f64::INFINITY;
    for i in 0..21 {
        for j in 0..21 {
            let gain = 0.8 + 0.4 * i as f64 / 20.0;
            let tau = 0.0034715 + (0.0104145 - 0.0034715) * j as f64 / 20.0;
            worst = worst.min(alpha_at(gain, tau));
        }
    }
    eprintln!("independent 21x21 grid: smallest disk margin {worst:.9}; reported smallest member {reported_min:.9}");
    assert!(worst >= 0.9 * (1.0 - 1e-6), "a member between the samples has α = {worst} < 0.9");
    assert!((worst - reported_min).abs() < 1e-6, "the grid's {worst} is far from the members' {reported_min}");
}

#[test]
fn regression_a_tiny_integral_gain_is_not_called_unstable() {
    // ki = 1e-15 put its closed-loop pole at −7e-15, which the eigenvalues cannot tell from
    // the axis: the report said UNSTABLE (a pole certainly in the right half-plane), wrongly,
    // then NOT CERTIFIED STABLE (issue 22: any ki from 1e-320 to 1e-20). The pole's side is now
    // decided by perturbation of the integrator's zero eigenvalue (`K_I μ`, μ ≈ −1/K_P), and the
    // norms are the limit as ki → 0+: those of ki = 0, and within 1e-6 of a ki (1e-6) whose pole
    // the eigenvalues resolve, certified the ordinary way.
    let figures = |ki: &str| {
        let gains = format!("kp=0.142,ki={ki},kd=0.00263,kr=12.5");
        let (code, v) =
            tune_json(&["analyze", "--arch", "cascade", "--req", "hbw", "--gains", &gains, "data/pitch.toml"]);
        (code, v["stable"].clone(), v["js"].as_f64(), v["jr"].as_f64(), v["axis_pole"].clone())
    };
    let (code0, _, js0, jr0, _) = figures("0");
    let (_, _, js6, jr6, _) = figures("1e-6");
    let (js0, jr0, js6, jr6) = (js0.unwrap(), jr0.unwrap(), js6.unwrap(), jr6.unwrap());
    assert!((js6 / js0 - 1.0).abs() < 1e-6 && (jr6 / jr0 - 1.0).abs() < 1e-6, "{js6} {js0} {jr6} {jr0}");
    for ki in ["1e-15", "1e-20", "1e-30", "1e-300", "1e-320"] {
        let (code, stable, js, jr, axis) = figures(ki);
        assert_eq!((code, stable, axis), (code0, serde_json::Value::Bool(true), serde_json::Value::Null), "{ki}");
        assert_eq!((js, jr), (Some(js0), Some(jr0)), "{ki}");
    }
    // Where the perturbation does not decide (kp = 0: the integrator's pole is no longer simple
    // to first order), the report still says NOT CERTIFIED STABLE, not UNSTABLE.
    let args = ["analyze", "--arch", "cascade", "--req", "hbw", "--gains", "kp=0,ki=1e-20,kd=0.00263,kr=12.5"];
    let args: Vec<&str> = args.iter().copied().chain(["data/pitch.toml"]).collect();
    let (code, v) = tune_json(&args);
    assert_eq!(code, Some(3), "not certified, so not flown");
    assert!(v["axis_pole"].is_array(), "{v}");
    let out = tune().args(&args).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("NOT CERTIFIED STABLE") && !text.contains("status     UNSTABLE"), "{text}");
    // A clearly unstable design still reads UNSTABLE, with no axis pole.
    let args = ["analyze", "--arch", "cascade", "--req", "hbw", "--gains", "kp=1,ki=0,kd=0,kr=3", "data/pitch.toml"];
    let (code, v) = tune_json(&args);
    assert_eq!(code, Some(3));
    assert!(v["axis_pole"].is_null());
    let out = tune().args(args).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("status     UNSTABLE"));
    // A usable small ki is stable and certified.
    let args = ["analyze", "--arch", "cascade", "--req", "hbw", "--gains", "kp=0.142,ki=1e-6,kd=0.00263,kr=12.5"];
    let (code, v) = tune_json(&[&args[..], &["data/pitch.toml"]].concat());
    assert_eq!(code, Some(1));
    assert_eq!(v["stable"], true);
}
