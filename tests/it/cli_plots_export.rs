//! Figures (`--plot`), autopilot export (`--emit`) and three-axis tuning through the binary.

use crate::common;

use common::tune;
use predicates::prelude::*;
use std::path::Path;

/// Parses an SVG file and returns (number of polylines, all text content).
fn svg(path: &Path) -> (usize, String) {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{}: not valid XML: {e}", path.display()));
    assert_eq!(doc.root_element().tag_name().name(), "svg", "{}", path.display());
    let lines = doc.descendants().filter(|n| n.has_tag_name("polyline") || n.has_tag_name("path")).count();
    let texts: Vec<String> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect();
    (lines, texts.join("\n"))
}

#[test]
fn compare_plots_are_valid_svg_with_curves_and_labels() {
    let dir = tempfile::tempdir().unwrap();
    let designs = [
        ("C_L", "cascade", "kp=0.187,ki=0.362,kd=0.00344,kr=3.30"),
        ("C_L_D0", "cascade", "kp=0.0646,ki=0.107,kd=0,kr=3.10"),
        ("G_L", "pi", "kr=0.264,kw=0.0757,ki=0.3,kwi=0.0390"),
    ];
    let mut files = Vec::new();
    for (name, arch, g) in designs {
        let f = dir.path().join(format!("{name}.toml"));
        tune()
            .args(["analyze", "--arch", arch, "--req", "lbw", "--gains", g, "data/pitch.toml", "-o"])
            .arg(&f)
            .assert()
            .code(0);
        files.push(f);
    }
    let figs = dir.path().join("figs");
    tune()
        .args(["analyze", "--req", "lbw", "--compare"])
        .args(&files)
        .arg("data/pitch.toml")
        .arg("--plot")
        .arg(&figs)
        .assert()
        .success()
        .stderr(predicate::str::contains("wrote 5 figures"));
    let expect: [(&str, &[&str]); 5] = [
        ("sensitivity.svg", &["|S| (dB)", "ω (rad/s)", "bound |W_S⁻¹|", "C_L: ω_DRB 2.94", "C_L_D0:", "G_L:", "peak"]),
        ("complementary.svg", &["|T| (dB)", "phase of T (deg)", "C_L: ω_T 3.28", "G_L: ω_T 39.9", "−3 dB"]),
        ("control.svg", &["|R| (dB)", "bound |W_R⁻¹|", "C_L_D0"]),
        ("loop.svg", &["|L| (dB)", "phase of L (deg)", "GM", "PM", "−180°"]),
        ("step.svg", &["t (s)", "filtered reference F_θ", "G_L"]),
    ];
    for (name, labels) in expect {
        let (lines, text) = svg(&figs.join(name));
        assert!(lines >= 3, "{name}: {lines} curves");
        for l in labels {
            assert!(text.contains(l), "{name}: label '{l}' missing in\n{text}");
        }
    }
}

#[test]
fn px4_parameter_file_and_shell_lines() {
    let dir = tempfile::tempdir().unwrap();
    let (params, shell) = (dir.path().join("p.params"), dir.path().join("p.sh"));
    let out = tune()
        .args(["--arch", "cascade", "--req", "lbw", "--autopilot", "px4@1.15", "--format", "json", "data/pitch.toml"])
        .args(["--emit", "px4"])
        .arg(&params)
        .arg("--emit")
        .arg("px4-shell")
        .arg(&shell)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["autopilot"]["version"], "1.15");
    let g = &v["gains"];
    let text = std::fs::read_to_string(&params).unwrap();
    assert!(text.starts_with('#'));
    // The header names the release, every loop setting with its source, and the figures.
    for want in ["PX4 parameters as of release 1.15", "IMU_DGYRO_CUTOFF = 30 Hz (default)", "pitch: J_S", "GM"] {
        assert!(text.contains(want), "{want} missing in\n{text}");
    }
    let rows: Vec<Vec<&str>> = text.lines().filter(|l| !l.starts_with('#')).map(|l| l.split('\t').collect()).collect();
    // The four gains, MC_PITCHRATE_K, and the loop settings the design was tuned with.
    assert_eq!(rows.len(), 5 + 8, "{text}");
    let mut seen = std::collections::HashMap::new();
    for r in &rows {
        assert_eq!(r.len(), 5, "{r:?}");
        let int = ["IMU_GYRO_RATEMAX", "IMU_INTEG_RATE"].contains(&r[2]);
        assert_eq!((r[0], r[1], r[4]), ("1", "1", if int { "6" } else { "9" }), "{r:?}");
        seen.insert(r[2], r[3].parse::<f64>().unwrap());
    }
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs();
    assert!(close(seen["MC_PITCH_P"], g["kr"].as_f64().unwrap()));
    assert!(close(seen["MC_PITCHRATE_P"], g["kp"].as_f64().unwrap()));
    assert!(close(seen["MC_PITCHRATE_I"], g["ki"].as_f64().unwrap()));
    assert!(close(seen["MC_PITCHRATE_D"], g["kd"].as_f64().unwrap()));
    assert_eq!(seen["MC_PITCHRATE_K"], 1.0);
    assert_eq!((seen["IMU_DGYRO_CUTOFF"], seen["IMU_GYRO_CUTOFF"], seen["IMU_GYRO_RATEMAX"]), (30.0, 40.0, 400.0));
    assert!(!seen.contains_key("compute_delay_ms") && !seen.contains_key("MC_PITCHRATE_FF"));
    let sh = std::fs::read_to_string(&shell).unwrap();
    assert_eq!(sh.lines().filter(|l| l.starts_with("param set MC_PITCH")).count(), 5, "{sh}");
}

#[test]
fn export_refuses_what_px4_cannot_take() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("x.params");
    let px4 = ["--autopilot", "px4"];
    tune()
        .args(px4)
        .args(["--arch", "pi", "--req", "lbw", "data/pitch.toml", "--emit", "px4"])
        .arg(&f)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no equivalent"));
    tune()
        .args(["--arch", "cascade", "--req", "lbw", "tests/data/pitch_torque_nofactor.toml", "--emit", "px4"])
        .arg(&f)
        .args(px4)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("torque_nm_per_unit"));
    tune()
        .args(["--arch", "cascade", "--req", "lbw", "tests/data/second_order.toml", "--emit", "px4"])
        .arg(&f)
        .args(px4)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--axis"));
    // Without the autopilot's loop, or for another autopilot, nothing is exported.
    tune()
        .args(["--arch", "cascade", "--req", "lbw", "data/pitch.toml", "--emit", "px4"])
        .arg(&f)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("give --autopilot px4"));
    tune()
        .args(["--arch", "cascade", "--req", "lbw", "data/pitch.toml", "--autopilot", "px4", "--emit", "ardupilot"])
        .arg(&f)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("tuned for PX4"));
    assert!(!f.exists());
}

#[test]
fn torque_input_gains_are_normalised() {
    // tests/data/pitch_torque.toml is the reference model with a torque input, 0.12 N·m per
    // unit of normalised command. The export divides K_P, K_I, K_D by 0.12 (K̃_R is unit-free);
    // on the normalised model those gains give the same S, and R (hence J_R) scaled by 1/0.12,
    // since W_R weighs R in the model's input units.
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("t.params");
    let out = tune()
        .args([
            "--arch",
            "cascade",
            "--req",
            "lbw",
            "--format",
            "json",
            "tests/data/pitch_torque.toml",
            "--autopilot",
            "px4",
            "--emit",
            "px4",
        ])
        .arg(&f)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let g = |k: &str| v["gains"][k].as_f64().unwrap();
    let text = std::fs::read_to_string(&f).unwrap();
    let param = |name: &str| -> f64 {
        let row = text.lines().find(|l| l.split('\t').nth(2) == Some(name)).unwrap();
        row.split('\t').nth(3).unwrap().parse().unwrap()
    };
    for (name, k) in [("MC_PITCHRATE_P", "kp"), ("MC_PITCHRATE_I", "ki"), ("MC_PITCHRATE_D", "kd")] {
        assert!((param(name) - g(k) / 0.12).abs() <= 1e-6 * param(name).abs(), "{name}");
    }
    assert!((param("MC_PITCH_P") - g("kr")).abs() <= 1e-6 * g("kr"));
    let inline = format!(
        "kp={},ki={},kd={},kr={}",
        param("MC_PITCHRATE_P"),
        param("MC_PITCHRATE_I"),
        param("MC_PITCHRATE_D"),
        param("MC_PITCH_P")
    );
    let n: serde_json::Value = serde_json::from_slice(
        &tune()
            .args([
                "analyze",
                "--arch",
                "cascade",
                "--req",
                "lbw",
                "--format",
                "json",
                "--gains",
                &inline,
                "--autopilot",
                "px4",
                "data/pitch.toml",
            ])
            .output()
            .unwrap()
            .stdout,
    )
    .unwrap();
    let (js, jr) = (n["js"].as_f64().unwrap(), n["jr"].as_f64().unwrap());
    assert!((js - v["js"].as_f64().unwrap()).abs() <= 1e-5 * js, "J_S {js} vs {}", v["js"]);
    assert!((jr - v["jr"].as_f64().unwrap() / 0.12).abs() <= 1e-5 * jr, "J_R {jr} vs {}/0.12", v["jr"]);
}

#[test]
fn three_axes_one_file_with_the_law_k_r() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("quad.toml");
    tune()
        .args([
            "--arch",
            "cascade",
            "--req",
            "hbw",
            "--req-yaw",
            "lbw",
            "--roll",
            "data/roll.toml",
            "--pitch",
            "data/pitch.toml",
        ])
        .args(["--yaw", "data/yaw.toml", "-o"])
        .arg(&f)
        .assert()
        .success();
    let file = attune::spec::GainsFile::parse(&std::fs::read_to_string(&f).unwrap()).unwrap();
    let kt: Vec<f64> = attune::spec::Axis::ALL.iter().map(|a| file.for_axis(Some(*a)).unwrap().kr()).collect();
    let k = file.k_r.unwrap();
    // Inverse of eq 25.
    assert!((k[0] - (kt[1] + kt[2] - kt[0])).abs() < 1e-12);
    assert!((k[2] - (kt[0] + kt[1] - kt[2])).abs() < 1e-12);
    assert!(k.iter().all(|&v| v > 0.0));
    // The file is read back per axis by analyze (the model's axis key picks the table).
    tune().args(["analyze", "--req", "lbw", "--gains"]).arg(&f).arg("data/yaw.toml").assert().code(0);
}

#[test]
fn a_triple_without_positive_k_r_is_rejected_with_the_nearest_alternative() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bad.toml");
    tune()
        .args([
            "--arch",
            "cascade",
            "--req",
            "lbw",
            "--req-yaw",
            "hbw",
            "--roll",
            "data/roll.toml",
            "--pitch",
            "data/pitch.toml",
        ])
        .args(["--yaw", "data/yaw.toml", "-o"])
        .arg(&f)
        .assert()
        .code(3)
        .stderr(predicate::str::contains("not positive definite").and(predicate::str::contains("--bound yaw.kr=")));
    assert!(!f.exists());
}

#[test]
fn regression_emit_dash_is_standard_output_not_a_file_named_dash() {
    let dir = tempfile::tempdir().unwrap();
    let out = common::tune()
        .current_dir(dir.path())
        .args(["--arch", "cascade", "--req", "lbw", "--autopilot", "px4", "--emit", "px4", "-"])
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/data/pitch.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("MC_PITCHRATE_P"), "{text}");
    assert!(!dir.path().join("-").exists(), "a file named - was written");
}

#[test]
fn regression_an_absurd_torque_scale_is_one_line_naming_the_key() {
    // `torque_nm_per_unit = 1e-300` printed a 388-character bounds message without the key.
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("tq.toml");
    std::fs::write(
        &m,
        "axis = \"pitch\"\ninput = \"torque\"\ntorque_nm_per_unit = 1e-300\n[tf]\nnum = [9216.69, 23244.8]\n\
         den = [1.0, 20.8856, 110.458, 860.449]\ndelay = 0.006943\n",
    )
    .unwrap();
    let out = tune().args(["--arch", "cascade", "--req", "lbw"]).arg(&m).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let line = err.lines().next().unwrap();
    assert!(line.contains("torque_nm_per_unit") && line.len() < 250, "{line}");
}
