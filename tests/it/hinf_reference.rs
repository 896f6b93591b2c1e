//! H∞ norms against SLICOT AB13DD and against 40-digit reference values.
//!
//! Provenance:
//! * `tests/data/hinf/manifest.json`: SLICOT AB13DD (slycot 0.7.1, tol 1e-12, no
//!   equilibration), the SLICOT AB13DD reference cases in `tests/data/hinf/`;
//! * `tests/data/hinf/exact.json`: the supremum of σ_max(G(jω)) for the same (double-precision)
//!   matrices evaluated in 40-digit arithmetic (mpmath 1.3, LU solves), maximised by golden
//!   section around both peaks; the script is `tests/data/hinf/exact.py.txt`.
//!
//! The 40-digit values show that AB13DD itself is off by 1.9e-9 (case021, ζ ≈ 1e-4 with a pole
//! 10⁷ times faster) and 1.4e-9 (case022) relative: its frequency-response evaluations carry the
//! conditioning of `jωI − A`. attune evaluates the reported value with compensated iterative
//! refinement and lands within 1e-10 of the 40-digit value on every case; against AB13DD the
//! bound is therefore 1e-9 everywhere except where AB13DD's own error exceeds it, where the
//! whole difference must be AB13DD's (|ours − AB13DD| ≤ |AB13DD − exact| + 1e-10).

use attune::norm::{hinf_norm, HinfOptions};
use attune::spec::Model;
use std::collections::HashMap;
use std::path::Path;

#[derive(serde::Deserialize)]
struct Case {
    name: String,
    kind: String,
    hinf: f64,
    peak_rad_s: Option<f64>,
}

#[derive(serde::Deserialize)]
struct Exact {
    name: String,
    hinf: String,
}

fn data(file: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hinf").join(file)).unwrap()
}

#[test]
fn matches_ab13dd_and_40_digit_values() {
    let cases: Vec<Case> = serde_json::from_str(&data("manifest.json")).unwrap();
    let exact: HashMap<String, f64> = serde_json::from_str::<Vec<Exact>>(&data("exact.json"))
        .unwrap()
        .into_iter()
        .map(|e| (e.name, e.hinf.parse().unwrap()))
        .collect();
    assert_eq!(cases.len(), 29);
    let mut documented = Vec::new();
    for c in &cases {
        let sys = Model::parse(&data(&format!("{}.toml", c.name))).unwrap().lti().unwrap().to_ss();
        let r = hinf_norm(&sys, &HinfOptions::default()).unwrap();
        let ex = exact[&c.name];
        let vs_exact = (r.value - ex).abs() / ex;
        assert!(vs_exact <= 1e-10, "{} ({}): {} vs 40-digit {ex} (rel {vs_exact:e})", c.name, c.kind, r.value);
        let vs_ab = (r.value - c.hinf).abs() / c.hinf;
        let ab_err = (c.hinf - ex).abs() / ex;
        if ab_err > 1e-9 {
            documented.push(c.name.clone());
            assert!(vs_ab <= ab_err + 1e-10, "{}: {vs_ab:e} from AB13DD, whose own error is {ab_err:e}", c.name);
        } else {
            assert!(vs_ab <= 1e-9, "{} ({}): {} vs AB13DD {} (rel {vs_ab:e})", c.name, c.kind, r.value, c.hinf);
        }
        assert!(r.upper >= r.value && r.iterations >= 1);
        match (c.peak_rad_s, r.peak_rad_s) {
            (None, None) => {}
            (Some(w0), Some(w)) => {
                // A flat maximum is ill-defined in ω; the value is not.
                assert!((w - w0).abs() <= 1e-4 * w0.max(1e-3), "{}: peak {w} vs AB13DD {w0}", c.name);
            }
            (a, b) => panic!("{}: peak {b:?} vs AB13DD {a:?}", c.name),
        }
    }
    assert_eq!(documented, ["case021_lightly_damped", "case022_lightly_damped"]);
}
