//! `tune simulate` through the binary.

use crate::common;

use common::tune;
use predicates::prelude::*;

#[test]
fn doublet_csv_plot_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let gains = dir.path().join("c_h.toml");
    tune().args(["--arch", "cascade", "--req", "hbw", "data/pitch.toml", "-o"]).arg(&gains).assert().success();
    let (csv, svg) = (dir.path().join("run.csv"), dir.path().join("run.svg"));
    let out = tune()
        .args(["simulate", "--gains"])
        .arg(&gains)
        .args(["data/pitch.toml", "--scenario", "doublet", "--amplitude-deg", "30", "--format", "json", "-o"])
        .arg(&csv)
        .arg("--plot")
        .arg(&svg)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["axes"]["pitch"]["commanded"], true);
    assert!(v["max_orthonormality_error"].as_f64().unwrap() < 1e-12);
    let mut rdr = csv::Reader::from_path(&csv).unwrap();
    let header: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    for h in ["t_s", "ref_pitch_deg", "filt_pitch_deg", "pitch_deg", "q_rad_s", "tau_pitch", "saturated"] {
        assert!(header.iter().any(|x| x == h), "missing column {h}");
    }
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), v["samples"].as_u64().unwrap() as usize);
    let peak = rows.iter().map(|r| r[8].parse::<f64>().unwrap()).fold(0.0f64, f64::max);
    assert!(peak > 25.0 && peak < 33.0, "pitch peak {peak}");
    let text = std::fs::read_to_string(&svg).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    assert!(text.contains("pitch (deg)") && text.contains("filtered reference"));
}

#[test]
fn scenario_file_and_combined_axes() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("flight.toml");
    std::fs::write(&sc, "[scenario]\nkind = \"doublet\"\namplitude_deg = 45.0\naxes = [\"roll\", \"pitch\"]\nhalf_period = 0.5\nduration = 2.5\n").unwrap();
    let gains = dir.path().join("g.toml");
    std::fs::write(&gains, "arch = \"cascade\"\n[gains]\nkp = 0.142\nki = 0.287\nkd = 0.00263\nkr = 12.5\n").unwrap();
    tune()
        .args(["simulate", "--gains"])
        .arg(&gains)
        .arg("data/pitch.toml")
        .arg("--scenario")
        .arg(&sc)
        .assert()
        .success()
        .stdout(
            predicate::str::contains("roll   yes")
                .and(predicate::str::contains("pitch  yes"))
                .and(predicate::str::contains("2501 samples")),
        );
}

#[test]
fn bad_simulation_inputs_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let gains = dir.path().join("g.toml");
    // K̃_R triple that gives a non-positive K_R.
    std::fs::write(&gains, "arch = \"cascade\"\n[roll]\nkp = 0.1\nki = 0.1\nkd = 0.0\nkr = 1.0\n[pitch]\nkp = 0.1\nki = 0.1\nkd = 0.0\nkr = 1.0\n[yaw]\nkp = 0.1\nki = 0.1\nkd = 0.0\nkr = 5.0\n").unwrap();
    tune()
        .args(["simulate", "--gains"])
        .arg(&gains)
        .arg("data/pitch.toml")
        .assert()
        .code(2)
        .stderr(predicate::str::contains("not positive definite"));
    let ok = dir.path().join("ok.toml");
    std::fs::write(&ok, "arch = \"cascade\"\n[gains]\nkp = 0.142\nki = 0.287\nkd = 0.00263\nkr = 12.5\n").unwrap();
    for (args, want) in [
        (vec!["--scenario", "loop"], "unknown scenario"),
        (vec!["--axes", "pich"], "unknown axis"),
        (vec!["--scenario", "rotation", "--angle-deg", "270"], "±180"),
        (vec!["--saturation=-1"], "--saturation"),
        (vec!["--inertia", "1,2"], "--inertia"),
    ] {
        let out = tune().args(["simulate", "--gains"]).arg(&ok).arg("data/pitch.toml").args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert!(err.contains(want) && err.trim_end().lines().count() == 1, "{args:?}: {err}");
    }
}
