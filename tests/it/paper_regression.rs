//! Regression against the paper's Tables 2–4 (Invernizzi et al., JGCD 2020) on the two reference
//! models of `docs/reference-models.md` (copied to `data/`): `pitch.toml`, fitted so that
//! the published gains reproduce the published bandwidths, and `pitch-synth.toml`, fitted so
//! that the published C_H and C_L gains are constraint-active optima of the synthesis problem.
//! Everything runs through the real `tune` binary with `--format json`.

use assert_cmd::Command;
use serde_json::Value;

const PITCH: &str = "data/pitch.toml";
const SYNTH: &str = "data/pitch-synth.toml";

/// A Table 3 or 4 design: (name, arch, requirement, inline gains, fix, printed ω_DRB, ω_T).
type Design = (&'static str, &'static str, &'static str, &'static str, Option<&'static str>, f64, f64);

const DESIGNS: [Design; 4] = [
    ("C_H", "cascade", "hbw", "kp=0.142,ki=0.287,kd=0.00263,kr=12.5", None, 10.0, 35.9),
    ("C_L", "cascade", "lbw", "kp=0.187,ki=0.362,kd=0.00344,kr=3.30", None, 2.98, 3.26),
    ("C_L^D0", "cascade", "lbw", "kp=0.0646,ki=0.107,kd=0,kr=3.10", Some("kd=0"), 2.26, 2.47),
    ("G_L", "pi", "lbw", "kr=0.264,kw=0.0757,ki=0.3,kwi=0.0390", None, 2.83, 39.65),
];

fn run(args: &[&str]) -> (Option<i32>, Value) {
    let out = Command::cargo_bin("tune").unwrap().args(args).args(["--format", "json"]).output().unwrap();
    let v = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{args:?}: {e}\nstdout {}\nstderr {}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status.code(), v)
}

fn analyze(model: &str, d: &Design) -> Value {
    run(&["analyze", "--arch", d.1, "--req", d.2, "--gains", d.3, model]).1
}

fn tune(model: &str, d: &Design) -> (Option<i32>, Value) {
    let mut args = vec!["--arch", d.1, "--req", d.2, model];
    if let Some(f) = d.4 {
        args.extend(["--fix", f]);
    }
    run(&args)
}

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or_else(|| panic!("{k} missing or null in {v}"))
}

#[test]
fn table_2_weights_to_the_printed_digits() {
    let hbw = analyze(PITCH, &DESIGNS[0]);
    let ws = &hbw["ws"];
    assert_eq!(format!("{:.3} {:.3} {:.2}", f(ws, "k"), f(ws, "p"), f(ws, "z")), "0.398 0.122 30.64");
    let lbw = analyze(PITCH, &DESIGNS[1]);
    let ws = &lbw["ws"];
    assert_eq!(format!("{:.3} {:.5} {:.3}", f(ws, "k"), f(ws, "p"), f(ws, "z")), "0.708 0.02445 3.454");
    let wr = &lbw["wr"];
    assert_eq!((f(wr, "k"), f(wr, "p"), f(wr, "z")), (0.2, 23.26, 1e-4));
}

#[test]
fn published_gains_reproduce_table_3_and_4_bandwidths_within_2_percent() {
    for d in &DESIGNS {
        let v = analyze(PITCH, d);
        let (drb, wt) = (f(&v, "drb_rad_s"), f(&v, "omega_t_rad_s"));
        assert!((drb - d.5).abs() <= 0.02 * d.5, "{}: ω_DRB {drb} vs printed {}", d.0, d.5);
        assert!((wt - d.6).abs() <= 0.02 * d.6, "{}: ω_T {wt} vs printed {}", d.0, d.6);
        assert_eq!(v["stable"], true);
    }
}

#[test]
fn published_gains_give_the_reference_norms() {
    // docs/reference-models.md, exact delay, N = ∞.
    let want = [(1.080, 0.623), (0.803, 0.181), (1.000, 0.095), (1.000, 0.131)];
    for (d, (js, jr)) in DESIGNS.iter().zip(want) {
        let v = analyze(PITCH, d);
        assert!((f(&v, "js_exact") - js).abs() < 6e-4, "{}: J_S {}", d.0, f(&v, "js_exact"));
        assert!((f(&v, "jr_exact") - jr).abs() < 6e-4, "{}: J_R {}", d.0, f(&v, "jr_exact"));
    }
}

#[test]
fn tuned_designs_are_feasible_and_no_worse_than_the_published_gains() {
    for model in [PITCH, SYNTH] {
        for d in &DESIGNS {
            let published = analyze(model, d);
            let (code, v) = tune(model, d);
            assert!(code == Some(0) || code == Some(1), "{model} {}: exit {code:?}", d.0);
            assert_eq!(v["stable"], true);
            assert!(f(&v, "jr") <= 1.0 + 1e-6, "{model} {}: J_R {}", d.0, f(&v, "jr"));
            assert!(
                f(&v, "js") <= f(&published, "js") + 1e-9,
                "{model} {}: tuned J_S {} worse than published {}",
                d.0,
                f(&v, "js"),
                f(&published, "js")
            );
            if d.4.is_some() {
                assert_eq!(f(&v["gains"], "kd"), 0.0);
            }
        }
    }
}

#[test]
fn synthesis_on_pitch_synth_lands_on_table_3() {
    // K_P, K_D, K̃_R within 10 %, K_I (the flattest direction) within 15 %.
    for d in &DESIGNS[..2] {
        let (_, v) = tune(SYNTH, d);
        let g = &v["gains"];
        let printed: Vec<(&str, f64)> =
            d.3.split(',').map(|kv| kv.split_once('=').unwrap()).map(|(k, x)| (k, x.parse().unwrap())).collect();
        for (k, want) in printed {
            let tol = if k == "ki" { 0.15 } else { 0.10 };
            let got = f(g, k);
            assert!((got - want).abs() <= tol * want, "{} {k}: tuned {got} vs Table 3 {want}", d.0);
        }
    }
}

#[test]
fn pi_like_law_cannot_meet_the_high_bandwidth_requirement() {
    for model in [PITCH, SYNTH] {
        let (code, v) = run(&["--arch", "pi", "--req", "hbw", model]);
        assert_eq!(code, Some(1), "{model}: exit status should say 'not met'");
        assert!(f(&v, "js") > 1.2, "{model}: J_S {}", f(&v, "js"));
        assert_eq!(v["met"], false);
    }
}

#[test]
fn c_l_has_the_lowest_sensitivity_peak() {
    // Fig 8 discussion: the rate derivative gives C_L a markedly lower |S| peak than C_L^D0 and
    // G_L, which have none.
    for (label, get) in [("published", 0), ("tuned", 1)] {
        let drp: Vec<f64> = DESIGNS[1..]
            .iter()
            .map(|d| if get == 0 { f(&analyze(PITCH, d), "drp_db") } else { f(&tune(PITCH, d).1, "drp_db") })
            .collect();
        assert!(drp[0] < drp[1] && drp[0] < drp[2], "{label}: DRP C_L {} C_L^D0 {} G_L {}", drp[0], drp[1], drp[2]);
    }
}

#[test]
fn same_input_same_bits() {
    let a = tune(PITCH, &DESIGNS[0]).1;
    let b = tune(PITCH, &DESIGNS[0]).1;
    assert_eq!(a["gains"], b["gains"]);
    assert_eq!(a["js"], b["js"]);
    // Another seed explores other starts but finds the same optimum.
    let c = run(&["--arch", "cascade", "--req", "hbw", "--seed", "7", PITCH]).1;
    assert!((f(&c, "js") - f(&a, "js")).abs() <= 1e-4 * f(&a, "js"), "seed 7: {} vs {}", f(&c, "js"), f(&a, "js"));
}
