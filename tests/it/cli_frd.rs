//! Tuning from measured frequency responses (`[frd]` models) through the real binary.
//!
//! Provenance: `data/pitch-frd.csv` is `G(jω)` of `data/pitch.toml` (exact delay) at 400
//! log-spaced points from 0.5 to 600 rad/s, and `data/pitch-frd-noisy.csv` the same points with
//! seeded noise (0.3 dB / 2° on 90 % of the points, 4 dB / 25° with coherence below 0.6 on the
//! rest), both written by `cargo run --release --example make_frd`.

use crate::common;

use common::{tune, tune_json as json};
use serde_json::Value;

fn gains(v: &Value) -> Vec<(String, f64)> {
    v["gains"].as_object().unwrap().iter().map(|(k, x)| (k.clone(), x.as_f64().unwrap())).collect()
}

/// Writes the gains of a JSON report as `kp=..,ki=..` for `--gains`.
fn gain_arg(v: &Value) -> String {
    gains(v).iter().map(|(k, x)| format!("{k}={x:e}")).collect::<Vec<_>>().join(",")
}

/// The cascade H_BW optimum is sharp: the dense FRD reproduces the model's gains to 1 %.
#[test]
fn dense_frd_tunes_to_the_model_gains() {
    let (_, model) = json(&["--arch", "cascade", "--req", "hbw", "data/pitch.toml"]);
    let (code, frd) = json(&["--arch", "cascade", "--req", "hbw", "data/pitch-frd.toml"]);
    assert_eq!(code, Some(0));
    for ((k, a), (_, b)) in gains(&model).iter().zip(gains(&frd)) {
        assert!(((b - a) / a).abs() < 0.01, "{k}: model {a}, FRD {b}");
    }
    assert!((frd["js"].as_f64().unwrap() / model["js"].as_f64().unwrap() - 1.0).abs() < 1e-4);
    assert_eq!(frd["measured"]["kept"], 400);
    assert!(frd["poles"].as_array().unwrap().is_empty());
    assert!(frd["notes"][0].as_str().unwrap().contains("measured grid only"), "{frd}");
}

/// Where the optimum is flat (a plateau in one gain) the gains need not agree, but every
/// design from the dense FRD is, on the model itself, as good as the model's own design: J_S
/// within 1 % and J_R within 1e-4 of the bound. (The grid maximum of J_S can sit below the
/// true peak by up to 0.6 % on the resonant PI-like loop: the grid spacing is 1.8 %.)
#[test]
fn dense_frd_designs_are_optimal_on_the_model() {
    for (arch, req) in [("cascade", "lbw"), ("pi", "hbw"), ("pi", "lbw")] {
        let (_, model) = json(&["--arch", arch, "--req", req, "data/pitch.toml"]);
        let (_, frd) = json(&["--arch", arch, "--req", req, "data/pitch-frd.toml"]);
        let g = gain_arg(&frd);
        let (_, check) = json(&["analyze", "--arch", arch, "--req", req, "--gains", &g, "data/pitch.toml"]);
        let (js0, js) = (model["js"].as_f64().unwrap(), check["js"].as_f64().unwrap());
        assert!(js <= js0 * 1.01, "{arch} {req}: model optimum {js0}, FRD design on the model {js}");
        assert!(check["jr"].as_f64().unwrap() <= 1.0 + 1e-4, "{arch} {req}: {check}");
        assert_eq!(check["stable"], true);
    }
}

/// Stated tolerance for the noisy data: every gain within 5 % of the model's design, and the
/// design, evaluated on the true model, within 3 % of the optimal J_S with J_R ≤ 1.05.
#[test]
fn noisy_frd_tunes_within_the_stated_tolerance() {
    let (_, model) = json(&["--arch", "cascade", "--req", "hbw", "data/pitch.toml"]);
    let (code, frd) = json(&["--arch", "cascade", "--req", "hbw", "data/pitch-frd-noisy.toml"]);
    assert_eq!(code, Some(0));
    for ((k, a), (_, b)) in gains(&model).iter().zip(gains(&frd)) {
        assert!(((b - a) / a).abs() < 0.05, "{k}: model {a}, noisy FRD {b}");
    }
    let (_, check) =
        json(&["analyze", "--arch", "cascade", "--req", "hbw", "--gains", &gain_arg(&frd), "data/pitch.toml"]);
    let js0 = model["js"].as_f64().unwrap();
    assert!(check["js"].as_f64().unwrap() <= 1.03 * js0, "{check}");
    assert!(check["jr"].as_f64().unwrap() <= 1.05, "{check}");
}

/// Points below `min_coherence` are dropped, and only those.
#[test]
fn low_coherence_points_are_dropped() {
    let csv = std::fs::read_to_string("data/pitch-frd-noisy.csv").unwrap();
    let low = csv
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("omega"))
        .filter(|l| l.rsplit(',').next().unwrap().parse::<f64>().unwrap() < 0.6)
        .count();
    assert!(low > 20, "the noisy file should have a poorly excited band");
    let (_, v) = json(&["--arch", "cascade", "--req", "hbw", "data/pitch-frd-noisy.toml"]);
    assert_eq!(v["measured"]["dropped"].as_u64().unwrap() as usize, low);
    assert_eq!(v["measured"]["kept"].as_u64().unwrap() as usize, 400 - low);
}

/// Data from a stable plant declared to have one unstable pole: no gains pass the Nyquist
/// test, so nothing feasible is found (exit 3), rather than a silently wrong design.
#[test]
fn the_declared_unstable_pole_count_is_used() {
    let dir = tempfile::tempdir().unwrap();
    let csv = std::fs::canonicalize("data/pitch-frd.csv").unwrap();
    let m = dir.path().join("m.toml");
    std::fs::write(&m, format!("[frd]\nfile = {:?}\nunstable_poles = 1\n", csv.display().to_string())).unwrap();
    let out = tune().args(["--arch", "cascade", "--req", "hbw"]).arg(&m).output().unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
}

fn stderr_of(dir: &std::path::Path, toml: &str, csv: Option<&str>, args: &[&str]) -> (Option<i32>, String) {
    if let Some(c) = csv {
        std::fs::write(dir.join("d.csv"), c).unwrap();
    }
    let m = dir.join("m.toml");
    std::fs::write(&m, toml).unwrap();
    let out = tune().args(args).arg(&m).output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).to_string())
}

#[test]
fn bad_frd_input_is_a_one_line_error_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let tune_args = ["--arch", "cascade", "--req", "hbw"];
    let cases: [(&str, Option<&str>, &str); 6] = [
        ("[frd]\nfile = \"d.csv\"\n", Some("omega_rad_s,mag_db,phase_deg\n1,0,0\n2,abc,0\n"), "line 3"),
        ("[frd]\nfile = \"d.csv\"\n", Some("omega,mag_db,phase_deg\n1,0,0\n2,0,0\n"), "omega_rad_s or freq_hz"),
        ("[frd]\nfile = \"d.csv\"\n", Some("omega_rad_s,mag_db,phase_deg\n2,0,0\n1,0,0\n"), "increase"),
        ("[frd]\nfile = \"missing.csv\"\n", None, "missing.csv"),
        ("[frd]\nfile = \"d.csv\"\nmin_coherence = 1.5\n", None, "frd.min_coherence"),
        ("[frd]\nfile = \"d.csv\"\n[tf]\nnum = [1.0]\nden = [1.0, 1.0]\n", None, "exactly one"),
    ];
    for (toml, csv, want) in cases {
        let (code, err) = stderr_of(d, toml, csv, &tune_args);
        assert_eq!(code, Some(2), "{toml}: {err}");
        assert!(err.contains(want), "{toml}: wanted `{want}` in {err}");
        assert_eq!(err.trim_end().lines().filter(|l| !l.starts_with("warning:")).count(), 1, "{err}");
    }
}

/// `norm` and `simulate` need a parametric model and say so.
#[test]
fn norm_and_simulate_refuse_measured_data() {
    let out = tune().args(["norm", "data/pitch-frd.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("parametric model"));
    let out = tune()
        .args(["simulate", "--arch", "cascade", "--gains", "kp=0.23,ki=0.46,kd=0.005,kr=14.4", "data/pitch-frd.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("parametric model"));
}

/// Writes `G(jω)` of a model file's plant (exact delay) at 400 log-spaced points from 0.5 to
/// 600 rad/s, as `make_frd` does, and a `[frd]` model file for it.
fn sampled_frd(dir: &std::path::Path, model_toml: &str, unstable_poles: usize) -> std::path::PathBuf {
    let model = attune::spec::Model::parse(model_toml).unwrap();
    let plant = model.lti().unwrap().to_plant().unwrap();
    let mut csv = String::from("omega_rad_s,mag_db,phase_deg\n");
    for w in attune::lti::log_grid(0.5, 600.0, 400) {
        let g = plant.rate_response(w);
        csv += &format!("{w:.12e},{:.12e},{:.12e}\n", 20.0 * g.norm().log10(), g.arg().to_degrees());
    }
    std::fs::write(dir.join("g.csv"), csv).unwrap();
    let m = dir.join(format!("g{unstable_poles}.toml"));
    std::fs::write(&m, format!("[frd]\nfile = \"g.csv\"\nunstable_poles = {unstable_poles}\n")).unwrap();
    m
}

/// The reference pitch model with its real pole moved to s = +3 (open-loop unstable, as an
/// airframe with an unstable mode): tuned from its sampled response with `unstable_poles = 1`,
/// the cascade H_BW design matches the one tuned on the model (J_S within 1e-3, gains within
/// 2 %) and is stable on the model; declaring 0 unstable poles finds nothing (exit 3).
#[test]
fn unstable_plants_tune_from_data_with_their_pole_count() {
    let dir = tempfile::tempdir().unwrap();
    let tf = "[tf]\nnum = [9216.69, 23244.8]\nden = [1.0, 0.506955970284682, 38.99099265368363, -148.535581693613]\n\
              delay = 0.006943\n";
    let model = dir.path().join("unstable.toml");
    std::fs::write(&model, tf).unwrap();
    let m = model.to_str().unwrap();
    let (code, reference) = json(&["--arch", "cascade", "--req", "hbw", m]);
    assert_eq!(code, Some(0), "{reference}");
    let frd = sampled_frd(dir.path(), tf, 1);
    let (code, v) = json(&["--arch", "cascade", "--req", "hbw", frd.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{v}");
    assert!((f(&v["js"]) / f(&reference["js"]) - 1.0).abs() < 1e-3, "{} vs {}", v["js"], reference["js"]);
    for ((k, a), (_, b)) in gains(&reference).iter().zip(gains(&v)) {
        assert!(((b - a) / a).abs() < 0.02, "{k}: model {a}, FRD {b}");
    }
    let (_, check) = json(&["analyze", "--arch", "cascade", "--req", "hbw", "--gains", &gain_arg(&v), m]);
    assert_eq!(check["stable"], true, "{check}");
    assert_eq!(v["measured"]["nyquist"], "stable");
    // A design with a closed-loop pole pair at 3.5e-4 ± 12.15j (found by an earlier version,
    // which followed the phase of 1 + L_u across the near-zero between two points and called
    // it stable): the test now says the grid cannot resolve it.
    let near_axis = "kp=0.0116180,ki=0.00197093,kd=1.99473e-4,kr=0.885859";
    let out =
        tune().args(["analyze", "--arch", "cascade", "--req", "hbw", "--gains", near_axis]).arg(&frd).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("too close to -1"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let wrong = sampled_frd(dir.path(), tf, 0);
    let out = tune().args(["--arch", "cascade", "--req", "hbw"]).arg(&wrong).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
}

/// Data that stop below the crossover cannot decide stability: a design stable on the model
/// is reported as not verified (with the reason), and a design tuned on such data carries a
/// warning that the data range limits it.
#[test]
fn data_that_do_not_bracket_the_crossover_are_reported_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let csv = std::fs::read_to_string("data/pitch-frd.csv").unwrap();
    let kept: Vec<&str> = csv
        .lines()
        .filter(|l| {
            l.starts_with('#') || l.starts_with("omega") || l.split(',').next().unwrap().parse::<f64>().unwrap() < 20.0
        })
        .collect();
    std::fs::write(dir.path().join("t.csv"), kept.join("\n") + "\n").unwrap();
    let m = dir.path().join("t.toml");
    std::fs::write(&m, "[frd]\nfile = \"t.csv\"\n").unwrap();
    let (_, model) = json(&["--arch", "cascade", "--req", "hbw", "data/pitch.toml"]);
    let out = tune()
        .args(["analyze", "--arch", "cascade", "--req", "hbw", "--gains", &gain_arg(&model)])
        .arg(&m)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("NOT VERIFIED by the data") && text.contains("beyond the crossover"), "{text}");
    let (_, v) = json(&["--arch", "cascade", "--req", "hbw", m.to_str().unwrap()]);
    let warnings = v["warnings"].as_array().unwrap();
    assert!(warnings.iter().any(|w| w.as_str().unwrap().contains("data range may be limiting")), "{v}");
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// Regression (issue 11 §3): 5 or 8 exact samples of `pitch.toml` over 0.5–600 rad/s gave
/// "requirement met" for gains that are unstable on the model (poles 1.15 ± 8.78j). Sparse data
/// must give "not verified".
#[test]
fn regression_sparse_frd_does_not_certify_an_unstable_loop() {
    use attune::lti::TransferFunction;
    let g = TransferFunction::new(vec![9216.69, 23244.8], vec![1.0, 20.8856, 110.458, 860.449])
        .unwrap()
        .with_delay(0.006943)
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    for n in [5, 8] {
        let mut csv = String::from("omega_rad_s,mag_db,phase_deg\n");
        let mut unwrap = 0.0f64;
        let mut prev = 0.0f64;
        for w in attune::lti::log_grid(0.5, 600.0, n) {
            let z = g.freqresp(w);
            let mut ph = z.arg().to_degrees();
            while ph + unwrap - prev > 180.0 {
                unwrap -= 360.0;
            }
            while ph + unwrap - prev < -180.0 {
                unwrap += 360.0;
            }
            ph += unwrap;
            prev = ph;
            csv.push_str(&format!("{w},{},{ph}\n", 20.0 * z.norm().log10()));
        }
        std::fs::write(dir.path().join("s.csv"), csv).unwrap();
        let m = dir.path().join("s.toml");
        std::fs::write(&m, "axis = \"pitch\"\n[frd]\nfile = \"s.csv\"\nunstable_poles = 0\n").unwrap();
        // Gains whose loop is unstable on the model itself.
        let gains = "kp=0.6,ki=0.3,kd=0.001,kr=30";
        let (code, model) =
            json(&["analyze", "--arch", "cascade", "--req", "hbw", "--gains", gains, "data/pitch.toml"]);
        assert_eq!((code, &model["stable"]), (Some(3), &Value::Bool(false)), "{model}");
        let out =
            tune().args(["analyze", "--arch", "cascade", "--req", "hbw", "--gains", gains]).arg(&m).output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(3), "{n} points: {text}");
        assert!(
            text.to_lowercase().contains("not verified") && text.contains("points per decade"),
            "{n} points: {text}"
        );
        assert!(!text.contains("requirement met"), "{text}");
    }
}
