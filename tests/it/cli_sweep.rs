//! `tune sweep` through the real binary: determinism across threads and shards, resume after
//! a kill, failing cases as rows, formats, plots and errors.

use crate::common;

use common::tune;
use predicates::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

/// The rows of a results CSV keyed by case key, without the `seconds` column (wall time is the
/// one thing that legitimately differs between runs).
fn table(path: &Path) -> BTreeMap<String, Vec<String>> {
    let mut rdr = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    let key = header.iter().position(|h| h == "key").unwrap();
    let secs = header.iter().position(|h| h == "seconds").unwrap();
    let mut out = BTreeMap::new();
    for rec in rdr.records() {
        let rec = rec.unwrap();
        let fields: Vec<String> =
            rec.iter().enumerate().filter(|(i, _)| *i != secs).map(|(_, f)| f.to_string()).collect();
        assert!(out.insert(rec[key].to_string(), fields).is_none(), "duplicate key {}", &rec[key]);
    }
    out
}

const GRID: [&str; 6] = ["--arch", "cascade,pi", "--grid", "drb=2:6:2", "--grid", "hf_db=3,6"];

#[test]
fn threads_and_shards_do_not_change_any_number() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        tune().arg("sweep").args(GRID).arg("data/pitch.toml").args(extra).arg("-o").arg(&out).assert().success();
        out
    };
    let one = table(&run("t1.csv", &["--threads", "1"]));
    let two = table(&run("t2.csv", &["--threads", "2"]));
    assert_eq!(one.len(), 12);
    assert_eq!(one, two, "thread count changed the results");
    let mut shards = BTreeMap::new();
    for i in 1..=3 {
        let t = table(&run(&format!("s{i}.csv"), &["--shard", &format!("{i}/3")]));
        assert_eq!(t.len(), 4, "shard {i}/3");
        for (k, v) in t {
            assert!(shards.insert(k, v).is_none(), "a case ran in two shards");
        }
    }
    assert_eq!(shards, one, "the shards together differ from the unsharded sweep");
}

#[test]
fn shards_from_the_schedulers_environment_merge_into_the_serial_table() {
    // Four shards started at once as a job array would start them: two as Slurm array tasks
    // (ids 1 and 2 of an array from 1), two as Kubernetes Indexed Job pods (indices 2 and 3).
    let dir = tempfile::tempdir().unwrap();
    let shard = |k: usize| dir.path().join(format!("shard-{k}.csv"));
    let mut jobs = Vec::new();
    for k in 0..4 {
        let mut cmd = std::process::Command::new(assert_cmd::cargo::cargo_bin("tune"));
        cmd.arg("sweep").args(GRID).arg("data/pitch.toml").args(["--threads", "1", "-o"]).arg(shard(k));
        if k < 2 {
            cmd.args(["--shard", "auto"])
                .env("SLURM_ARRAY_TASK_ID", (k + 1).to_string())
                .env("SLURM_ARRAY_TASK_MIN", "1")
                .env("SLURM_ARRAY_TASK_COUNT", "4");
        } else {
            cmd.args(["--shard", "auto/4"]).env("JOB_COMPLETION_INDEX", k.to_string());
        }
        jobs.push(cmd.stderr(std::process::Stdio::null()).spawn().unwrap());
    }
    for mut j in jobs {
        assert!(j.wait().unwrap().success());
    }
    let serial = dir.path().join("serial.csv");
    tune().arg("sweep").args(GRID).arg("data/pitch.toml").arg("-o").arg(&serial).assert().success();
    let merged = dir.path().join("merged.csv");
    let merge = |files: &[std::path::PathBuf], out: &Path| {
        tune().args(["sweep", "merge"]).args(files).arg("-o").arg(out).output().unwrap()
    };
    let all: Vec<_> = (0..4).map(shard).collect();
    let out = merge(&all, &merged);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(table(&merged), table(&serial), "the merged shards differ from the serial sweep");
    let cases: Vec<usize> =
        csv::Reader::from_path(&merged).unwrap().records().map(|r| r.unwrap()[0].parse().unwrap()).collect();
    assert_eq!(cases, (0..12).collect::<Vec<_>>(), "rows in case order");
    let prov = |p: &Path| {
        std::fs::read_to_string(
            p.with_file_name(format!("{}.provenance.json", p.file_name().unwrap().to_str().unwrap())),
        )
        .unwrap()
    };
    assert_eq!(prov(&merged), prov(&serial), "the merged sweep's provenance is the serial run's");
    // A shard left out, one given twice, a shard of another run, an existing output.
    let other = dir.path().join("other.csv");
    tune()
        .arg("sweep")
        .args(GRID)
        .args(["data/pitch.toml", "--seed", "2", "--shard", "4/4", "-o"])
        .arg(&other)
        .assert()
        .success();
    for (files, says) in [
        (all[..3].to_vec(), "shard 4/4 not given"),
        (vec![all[0].clone(), all[1].clone(), all[1].clone(), all[3].clone()], "both are shard 2/4"),
        (vec![all[0].clone(), all[1].clone(), all[2].clone(), other.clone()], "another run"),
        (vec![serial.clone()], "not a shard"),
    ] {
        let out = merge(&files, &dir.path().join("bad.csv"));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(says), "{says}: {err}");
        assert!(!dir.path().join("bad.csv").exists());
    }
    let out = merge(&all, &merged);
    assert!(out.status.code() == Some(2) && String::from_utf8_lossy(&out.stderr).contains("exists"));
    // A row of another case than its shard's, beyond the run, or with an edited key.
    let forged = dir.path().join("forged.csv");
    let text = std::fs::read_to_string(&all[3]).unwrap();
    let prov_of = |p: &Path| p.with_file_name(format!("{}.provenance.json", p.file_name().unwrap().to_str().unwrap()));
    std::fs::copy(prov_of(&all[3]), prov_of(&forged)).unwrap();
    for (from, to, says) in [("\n3,", "\n99,", "beyond the run"), ("cascade|", "cascadx|", "not the cases")] {
        std::fs::write(&forged, text.replacen(from, to, 1)).unwrap();
        let out = merge(&[all[0].clone(), all[1].clone(), all[2].clone(), forged.clone()], &dir.path().join("bad.csv"));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.code() == Some(2) && err.contains(says), "{says}: {err}");
    }
    // Outside a scheduler, auto says what it needs.
    let out = tune()
        .arg("sweep")
        .args(GRID)
        .args(["data/pitch.toml", "--shard", "auto", "-o"])
        .arg(dir.path().join("x.csv"))
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("give --shard I/N"));
}

fn rows_in(path: &Path) -> usize {
    std::fs::read_to_string(path).map(|t| t.matches('\n').count().saturating_sub(1)).unwrap_or(0)
}

#[test]
fn a_killed_sweep_resumes_to_the_uninterrupted_table() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["sweep", "--grid", "drb=1:8:0.25", "--threads", "1", "data/pitch.toml", "-o"];
    let full = dir.path().join("full.csv");
    tune().args(args).arg(&full).assert().success();
    let total = rows_in(&full);
    assert_eq!(total, 29);

    let part = dir.path().join("part.csv");
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("tune"))
        .args(args)
        .arg(&part)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while rows_in(&part) < 3 && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL: no chance to clean up
    child.wait().unwrap();
    let done = rows_in(&part);
    assert!((3..total).contains(&done), "killed after {done} of {total} rows");
    // Every complete row of the killed run is valid.
    let killed = table(&part);
    for (k, v) in &killed {
        assert_eq!(Some(v), table(&full).get(k), "row {k} of the killed run differs");
    }

    tune().args(args).arg(&part).assert().failure().code(2).stderr(predicate::str::contains("--resume"));
    tune()
        .args(args)
        .arg(&part)
        .arg("--resume")
        .assert()
        .success()
        .stderr(predicate::str::contains(format!("{} cases in", total - killed.len())));
    assert_eq!(table(&part), table(&full));
    // Resuming a finished sweep runs nothing.
    tune().args(args).arg(&part).arg("--resume").assert().success().stderr(predicate::str::contains("0 cases in"));
}

#[cfg(unix)]
#[test]
fn sigint_finishes_the_cases_in_flight_and_exits_5() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("int.csv");
    let child = std::process::Command::new(assert_cmd::cargo::cargo_bin("tune"))
        .args(["sweep", "--grid", "drb=1:8:0.25", "--threads", "1", "data/pitch.toml", "-o"])
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while rows_in(&out) < 2 && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(2));
    }
    let status = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let output = child.wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(5), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(String::from_utf8_lossy(&output.stderr).contains("rerun with --resume"));
    // What was written is a valid table with no partial line.
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.ends_with('\n'));
    assert!(!table(&out).is_empty());
}

#[test]
fn a_failing_case_is_a_row_with_its_reason() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.csv");
    tune()
        .args(["sweep", "--fix", "none", "--fix", "kp=50", "--grid", "drb=3", "data/pitch.toml", "-o"])
        .arg(&out)
        .assert()
        .success()
        .stderr(predicate::str::contains("1 met, 0 not met, 1 infeasible, 0 errors"));
    let mut rdr = csv::Reader::from_path(&out).unwrap();
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    let h = rdr.headers().unwrap().clone();
    let col = |r: &csv::StringRecord, name: &str| r[h.iter().position(|x| x == name).unwrap()].to_string();
    let bad = rows.iter().find(|r| col(r, "fix") == "kp=50").unwrap();
    assert_eq!(col(bad, "status"), "infeasible");
    assert!(col(bad, "message").contains("stabilising"), "{}", col(bad, "message"));
    // The gains the run ended at are reported, the fixed one as fixed.
    assert_eq!(col(bad, "kp"), "50.0");
    let good = rows.iter().find(|r| col(r, "fix") == "none").unwrap();
    assert_eq!(col(good, "status"), "met");
    assert!(col(good, "kp").parse::<f64>().unwrap() > 0.0);
}

#[test]
fn jsonl_rows_requirement_files_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.jsonl");
    let plots = dir.path().join("plots");
    tune()
        .args(["sweep", "--arch", "pi", "data/pitch.toml", "--reqs", "configs", "-o"])
        .arg(&out)
        .arg("--plot")
        .arg(&plots)
        .assert()
        .success();
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let mut names: Vec<&str> = rows.iter().map(|r| r["requirement"].as_str().unwrap()).collect();
    names.sort();
    assert_eq!(names, ["hbw", "lbw"]);
    for r in &rows {
        assert_eq!(r["arch"], "pi");
        for k in ["kr", "kw", "ki", "kwi", "js", "jr", "drb_rad_s", "omega_t_rad_s", "drp_db", "met", "iterations"] {
            assert!(!r[k].is_null(), "{k} missing in {r}");
        }
    }
    // The paper: the PI-like law cannot meet H_BW but meets L_BW (Table 3).
    let by = |n: &str| rows.iter().find(|r| r["requirement"] == n).unwrap();
    assert_eq!(by("hbw")["met"], false);
    assert_eq!(by("lbw")["met"], true);
    for f in ["drb.svg", "js.svg"] {
        let svg = std::fs::read_to_string(plots.join(f)).unwrap();
        roxmltree::Document::parse(&svg).unwrap();
    }
}

#[test]
fn bad_sweep_arguments_are_input_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.csv");
    for (args, msg) in [
        (vec!["--grid", "bogus=1,2"], "bogus"),
        (vec!["--grid", "drb=5:1:1"], "drb"),
        (vec!["--shard", "4/3"], "--shard"),
        (vec!["--arch", "lqr"], "lqr"),
        (vec!["--grid", "hf_db=-3"], "hf_db"),
    ] {
        tune()
            .arg("sweep")
            .args(&args)
            .arg("data/pitch.toml")
            .arg("-o")
            .arg(&out)
            .assert()
            .failure()
            .code(2)
            .stderr(predicate::str::contains(msg));
        assert!(!out.exists(), "{args:?} left an output file");
    }
}

/// Regression (issue 11 §6b): `--resume` merged rows of a different model, law, grid,
/// `--starts`, `--seed` or `--pade`; two concurrent `--resume` runs wrote duplicate rows.
#[test]
fn resume_refuses_rows_of_another_run_and_a_second_writer() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.csv");
    let args = ["sweep", "--grid", "drb=2:3:1", "--threads", "1", "data/pitch.toml", "-o"];
    tune().args(args).arg(&out).assert().success();
    assert!(dir.path().join("r.csv.provenance.json").exists());
    for (extra, want) in [
        (&["--seed", "7"][..], "--seed"),
        (&["--starts", "3"], "--starts"),
        (&["--pade", "5"], "--pade"),
        (&["--arch", "pi"], "the cases"),
    ] {
        tune()
            .args(args)
            .arg(&out)
            .arg("--resume")
            .args(extra)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(want).and(predicate::str::contains("different run")));
    }
    tune()
        .args(["sweep", "--grid", "drb=2:3:1", "--threads", "1", "data/yaw.toml", "-o"])
        .arg(&out)
        .arg("--resume")
        .assert()
        .code(2)
        .stderr(predicate::str::contains("the model"));
    // Without its provenance record a file is not resumed.
    std::fs::remove_file(dir.path().join("r.csv.provenance.json")).unwrap();
    tune().args(args).arg(&out).arg("--resume").assert().code(2).stderr(predicate::str::contains("provenance"));

    // A second writer while the first runs.
    let busy = dir.path().join("busy.csv");
    let long = ["sweep", "--grid", "drb=1:12:0.1", "--threads", "1", "data/pitch.toml", "-o"];
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("tune"))
        .args(long)
        .arg(&busy)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while rows_in(&busy) < 1 && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(2));
    }
    let second = tune().args(long).arg(&busy).arg("--resume").output().unwrap();
    let still_running = child.try_wait().unwrap().is_none();
    child.kill().ok();
    child.wait().unwrap();
    assert!(still_running, "the first sweep (111 cases) finished before the second started");
    assert_eq!(second.status.code(), Some(2), "{}", String::from_utf8_lossy(&second.stderr));
    assert!(String::from_utf8_lossy(&second.stderr).contains("another sweep"));
}

/// A case that takes long (or hangs) must not hold the process: the first SIGINT waits for the
/// cases in flight, a second one exits at once with status 5.
#[test]
fn a_second_sigint_exits_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("slow.csv");
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("tune"))
        .args(["sweep", "--grid", "drb=4:5:1", "--starts", "10000", "--threads", "1", "data/pitch.toml", "-o"])
        .arg(&out)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !out.exists() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(300));
    let pid = child.id().to_string();
    let int = || std::process::Command::new("kill").args(["-INT", &pid]).status().unwrap();
    assert!(int().success());
    std::thread::sleep(Duration::from_millis(200));
    assert!(child.try_wait().unwrap().is_none(), "10000 starts finished within half a second");
    let t1 = Instant::now();
    assert!(int().success());
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(t1.elapsed() < Duration::from_secs(5), "the second SIGINT did not end the run");
        std::thread::sleep(Duration::from_millis(5));
    };
    assert_eq!(status.code(), Some(5));
}
