//! A state-space plant gives the same loop as its transfer function (issue 11 §1b).
//!
//! Regression: `pitch.toml` in series with four fast actuator lags (2–11 krad/s), entered as
//! `[ss]`, came out UNSTABLE with the published C_H gains while the `[tf]` form is stable: the
//! state-space → transfer-function conversion decided the relative degree from Markov
//! parameters against a threshold and dropped the numerator's `s` term. Property: random
//! similarity transforms of every bundled plant, entered as `[ss]`, give the same J_S, J_R and
//! closed-loop poles as the `[tf]` form.

use attune::arch::{Arch, ControlLaw};
use attune::lti::{StateSpace, TransferFunction};
use attune::spec::{LtiModel, Model, Requirement};
use attune::tuning::Problem;
use nalgebra::DMatrix;
use proptest::prelude::*;

fn tf_of(path: &str) -> TransferFunction {
    let m = Model::parse(&std::fs::read_to_string(path).unwrap()).unwrap();
    m.lti().unwrap().to_tf().unwrap()
}

/// `pitch.toml` times four first-order lags a/(s + a).
fn pitch_with_lags() -> TransferFunction {
    let g = tf_of("data/pitch.toml");
    let (mut num, mut den) = (g.num().to_vec(), g.den().to_vec());
    for a in [2000.0, 4000.0, 7000.0, 11000.0] {
        num = attune::lti::poly::scale(&num, a);
        den = attune::lti::poly::mul(&den, &[1.0, a]);
    }
    TransferFunction::new(num, den).unwrap().with_delay(g.delay()).unwrap()
}

/// The same plant as a chain of first-order blocks (lags, then the pitch model's companion
/// form), the way a user writes it by hand.
fn pitch_with_lags_chain() -> StateSpace {
    let g = tf_of("data/pitch.toml");
    let mut sys = g.to_ss();
    for a in [2000.0, 4000.0, 7000.0, 11000.0] {
        let lag = StateSpace::siso(&[-a], &[a], &[1.0], 0.0).unwrap();
        sys = attune::lti::series(&lag, &sys).unwrap();
    }
    sys
}

fn problem(lti: &LtiModel, arch: Arch) -> Problem {
    let plant = lti.to_plant().unwrap();
    let r = Requirement::builtin("hbw").unwrap();
    Problem::new(plant, ControlLaw::new(arch), r.ws, r.wr, 3).unwrap()
}

fn summary(p: &Problem, g: &[f64; 4]) -> (f64, f64, Vec<attune::linalg::C64>) {
    let n = p.norms(g, &[], &[]).unwrap();
    let mut poles = p.closed_loop(g).unwrap().poles().unwrap();
    poles.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    (n.js.value, n.jr.value, poles)
}

fn assert_same(a: &(f64, f64, Vec<attune::linalg::C64>), b: &(f64, f64, Vec<attune::linalg::C64>), what: &str) {
    assert_close(a, b, what, 1e-6);
}

fn assert_close(
    a: &(f64, f64, Vec<attune::linalg::C64>),
    b: &(f64, f64, Vec<attune::linalg::C64>),
    what: &str,
    tol: f64,
) {
    assert!((a.0 - b.0).abs() <= tol * a.0, "{what}: J_S {} vs {}", a.0, b.0);
    assert!((a.1 - b.1).abs() <= tol * a.1, "{what}: J_R {} vs {}", a.1, b.1);
    assert_eq!(a.2.len(), b.2.len(), "{what}: pole count");
    // Match each pole to the nearest of the other list (the order of equal real parts may differ).
    for p in &a.2 {
        let d = b.2.iter().map(|q| (p - q).norm()).fold(f64::INFINITY, f64::min);
        assert!(d <= 10.0 * tol * p.norm().max(1.0), "{what}: pole {p} not in {:?}", b.2);
    }
}

const CH: [f64; 4] = [0.142, 0.287, 0.00263, 12.5];

#[test]
fn regression_ss_plant_with_fast_lags_is_the_tf_plant() {
    let tf = problem(&LtiModel::Tf(pitch_with_lags()), Arch::Cascade);
    let ss = problem(&LtiModel::Ss(pitch_with_lags_chain()), Arch::Cascade);
    let (a, b) = (summary(&tf, &CH), summary(&ss, &CH));
    assert!(a.0.is_finite() && a.0 > 1.0 && a.0 < 1.2, "J_S {}", a.0);
    assert_same(&a, &b, "pitch + lags");
}

/// A random well-conditioned-enough transform: T = U diag(σ) Vᵀ with σ spread over `log10_cond`
/// decades and Householder U, V.
fn transform(n: usize, seed: &[f64], log10_cond: f64) -> DMatrix<f64> {
    let house = |off: usize| {
        let v = DMatrix::from_fn(n, 1, |i, _| seed[(off + i) % seed.len()] + 0.1 * (i as f64 + 1.0));
        let vv = (v.transpose() * &v)[(0, 0)];
        DMatrix::identity(n, n) - &v * v.transpose() * (2.0 / vv)
    };
    let s =
        DMatrix::from_fn(
            n,
            n,
            |i, j| {
                if i == j {
                    10f64.powf(log10_cond * i as f64 / (n.max(2) - 1) as f64)
                } else {
                    0.0
                }
            },
        );
    house(0) * s * house(3)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn similar_ss_plants_give_the_tf_loop(
        which in 0usize..5,
        pi: bool,
        seed in proptest::collection::vec(-1.0f64..1.0, 8),
        log10_cond in 0.0f64..3.0,
    ) {
        let (g, gains) = match which {
            0 => (tf_of("data/pitch.toml"), None),
            1 => (tf_of("data/pitch-synth.toml"), None),
            2 => (tf_of("data/roll.toml"), None),
            3 => (tf_of("data/yaw.toml"), None),
            _ => (pitch_with_lags(), None::<[f64; 4]>),
        };
        let (arch, gains) = if pi {
            (Arch::Pi, gains.unwrap_or([0.264, 0.0757, 0.3, 0.0390]))
        } else {
            (Arch::Cascade, gains.unwrap_or(CH))
        };
        // The lag plant starts from its chain realisation: its companion form (coefficients up
        // to 5e17) under a dense transform is beyond double precision, eigenvalues included.
        // Its poles span 1–11 000 rad/s, so a transform of condition κ perturbs the pitch
        // modes by about ε κ ‖A‖ ≈ 1e-12 κ relative: at κ = 1e4 the realisation itself no
        // longer holds J_S to 1e-6 (measured: 1.7e-5 at κ = 4500). Its transforms stay ≤ 1e2.
        let (ss, log10_cond) = if which == 4 { (pitch_with_lags_chain(), log10_cond / 2.0) } else { (g.to_ss(), log10_cond) };
        let t = transform(ss.order(), &seed, log10_cond);
        let norm_a = ss.a().norm();
        let ss = ss.similarity(&t).unwrap();
        let a = summary(&problem(&LtiModel::Tf(g.clone()), arch), &gains);
        let b = summary(&problem(&LtiModel::Ss(ss), arch), &gains);
        prop_assume!(a.0.is_finite());
        // What a realisation carries: about ε·κ(T)·‖A‖ times the conditioning of the companion
        // form's eigenvectors (~5e3 here; measured 1.4e-6 on J_R of pitch-synth at κ = 900).
        let tol = 1e-6f64.max(1e-12 * 10f64.powf(log10_cond) * norm_a);
        assert_close(&a, &b, &format!("plant {which}"), tol);
    }
}
