//! `tune norm` through the real binary.

use crate::common;

use common::tune;
use predicates::prelude::*;

#[test]
fn text_output_and_exit_zero() {
    tune()
        .args(["norm", "tests/data/second_order.toml"])
        .assert()
        .success()
        .stdout(predicate::str::contains("5.02518907").and(predicate::str::contains("yes")));
}

#[test]
fn json_keys_and_values() {
    let out = tune()
        .args(["norm", "--format", "json", "tests/data/second_order.toml", "tests/data/unstable.toml"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for key in ["file", "hinf", "peak_rad_s", "stable", "iterations"] {
        assert!(rows[0].get(key).is_some(), "missing key {key}");
    }
    // ‖1/(s²+2ζs+1)‖∞ = 1/(2ζ√(1−ζ²)) at ω = √(1−2ζ²), ζ = 0.1 (delay ignored: all-pass).
    let h = rows[0]["hinf"].as_f64().unwrap();
    assert!((h - 5.025189076296061).abs() < 1e-9, "{h}");
    assert!((rows[0]["peak_rad_s"].as_f64().unwrap() - 0.98f64.sqrt()).abs() < 1e-6);
    assert_eq!(rows[1]["hinf"], serde_json::Value::Null);
    assert_eq!(rows[1]["stable"], false);
    assert_eq!(rows[1]["peak_rad_s"], serde_json::Value::Null);
}

#[test]
fn a_bad_file_does_not_stop_the_others() {
    let out = tune()
        .args(["norm", "--format", "json", "tests/data/bad/empty_den.toml", "tests/data/zpk.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 1);
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("tests/data/bad/empty_den.toml") && err.contains("tf.den"), "{err}");
}

#[test]
fn every_kind_of_bad_input_is_one_line_naming_file_and_key() {
    let cases = [
        ("missing_den", "tf.den", "missing"),
        ("empty_den", "tf.den", "empty"),
        ("zero_den", "tf.den", "zero"),
        ("nan_num", "tf.num[0]", "finite"),
        ("inf_den", "tf.den[1]", "finite"),
        ("negative_delay", "tf.delay", "negative"),
        ("ragged", "ss.a[1]", "ragged"),
        ("mismatched", "ss.b", "rows"),
        ("improper", "tf.num", "exceeds"),
        ("unknown_key", "tf.delya", "unknown field"),
        ("malformed", "", "line"),
        ("no_model", "", "exactly one"),
    ];
    for (file, key, reason) in cases {
        let path = format!("tests/data/bad/{file}.toml");
        let out = tune().args(["norm", &path]).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{file}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().filter(|l| !l.starts_with("warning:")).count(), 1, "{file}: {err}");
        assert!(err.contains(&path), "{file}: {err}");
        assert!(err.contains(key), "{file}: expected key {key} in {err}");
        assert!(err.contains(reason), "{file}: expected '{reason}' in {err}");
    }
}

#[test]
fn unreadable_file() {
    tune()
        .args(["norm", "no/such/file.toml"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no/such/file.toml: cannot read"));
}

/// Issue 22: a `[zpk]` model is stable exactly when the poles it gives are, and its norm is its
/// product form's, not an ill-conditioned realisation's. References: mpmath 1.3.0 at 40 digits,
/// the product form maximised by golden section (the commands are in the closing note of
/// issue 22). Before: the cluster read UNSTABLE, naming a pole 1.07e-6 + j1.0 that is not in
/// the file; the 100-pole model's realisation gave 1.53e15.
#[test]
fn regression_zpk_stability_and_norm_are_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let cluster = dir.path().join("cluster.toml");
    std::fs::write(
        &cluster,
        "[zpk]\nzeros = []\ngain = 1.0\npoles = [[-1e-6, 1.0], [-1e-6, -1.0], [-1e-6, 1.000001], [-1e-6, -1.000001], \
         [-1e-6, 1.000002], [-1e-6, -1.000002]]\n",
    )
    .unwrap();
    let mut poles = Vec::new();
    for k in 0..50 {
        let w = 0.09 * (8.4f64 / 0.09).powf(k as f64 / 49.0);
        let z = 0.01;
        let (re, im) = (-z * w, w * (1.0 - z * z).sqrt());
        poles.push(format!("[{re:?}, {im:?}]"));
        poles.push(format!("[{re:?}, {:?}]", -im));
    }
    let many = dir.path().join("p100.toml");
    std::fs::write(&many, format!("[zpk]\nzeros = []\ngain = 1.0\npoles = [{}]\n", poles.join(", "))).unwrap();
    for (file, want, at) in
        [(&cluster, 6.24998125004375e16, 1.0000009999985), (&many, 1057444585442.77, 0.1188228458692808)]
    {
        let out = tune().args(["norm", "--format", "json"]).arg(file).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let row = &v.as_array().map_or(&v, |a| &a[0]);
        assert_eq!(row["stable"], true, "{row}");
        let (h, w) = (row["hinf"].as_f64().unwrap(), row["peak_rad_s"].as_f64().unwrap());
        assert!((h - want).abs() <= 1e-9 * want, "{}: {h} vs {want}", file.display());
        assert!((w - at).abs() <= 1e-6 * at, "{}: at {w} vs {at}", file.display());
    }
}

/// Issue 22: a `[tf]` model's norm is its polynomials', evaluated by compensated Horner, not an
/// ill-conditioned realisation's. Two 12-pole clusters (six lightly damped pairs near 1 rad/s,
/// ζ = 0.01 and 0.002, the coefficients as numpy's `poly` expands them). References: mpmath 1.3.0
/// at 50 digits, the stored coefficients evaluated by Horner in `jω` and maximised by golden
/// section (120 steps) from a 40 001-point grid. Before: the realisation gave 6.151361430e8 and
/// 1.782269353e12 (0.1 % low, at 1.00759 instead of 1.00714 rad/s).
#[test]
fn regression_tf_cluster_norm_is_the_polynomials() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "num = [1.3434175972679863]\nden = [1.0, 0.11999999999999998, 6.3121, 0.63077, 16.59108993, \
             1.3257735576, 23.244122397763, 1.3927916846781003, 18.306794228489444, 0.7313434887468014, \
             7.685079371271652, 0.15355535585465857, 1.3434175972679863]",
            615136143.770991,
            1.02444241690425,
        ),
        (
            "num = [1.0936630480168403]\nden = [1.0, 0.024000000000000007, 6.0907589999999985, 0.12181166, \
             15.456663779882994, 0.24729492662635194, 20.91910031746974, 0.2510153554247166, 15.924908344605843, \
             0.12739257308789315, 6.465375855040949, 0.025860484290288904, 1.0936630480168403]",
            1784098823384.61,
            1.00713782584945,
        ),
    ];
    for (k, (tf, want, at)) in cases.iter().enumerate() {
        let file = dir.path().join(format!("tf{k}.toml"));
        std::fs::write(&file, format!("[tf]\n{tf}\n")).unwrap();
        let out = tune().args(["norm", "--format", "json"]).arg(&file).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let row = &v.as_array().map_or(&v, |a| &a[0]);
        let (h, w) = (row["hinf"].as_f64().unwrap(), row["peak_rad_s"].as_f64().unwrap());
        assert!((h - want).abs() <= 1e-9 * want, "case {k}: {h} vs {want}");
        assert!((w - at).abs() <= 1e-7 * at, "case {k}: at {w} vs {at}");
    }
}
