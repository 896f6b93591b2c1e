//! The H∞ norm on the cases an independent review found it to miss (issue 11 §1), each against
//! a double-double evaluation of the same realisation (`tests/it/common/dd.rs`), and a property
//! test over ill-conditioned realisations.

use crate::common;

use attune::linalg::C64;
use attune::lti::{feedback, pade_ss, series, StateSpace, TransferFunction};
use attune::norm::{hinf_norm, HinfOptions, Stability};
use attune::spec::Model;
use common::dd;
use nalgebra::DMatrix;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

fn norm(sys: &StateSpace) -> attune::norm::HinfNorm {
    hinf_norm(sys, &HinfOptions::default()).unwrap()
}

fn zpk_model(text: &str) -> StateSpace {
    Model::parse(text).unwrap().lti().unwrap().to_ss()
}

fn pair(re: f64, im: f64) -> String {
    format!("[{re:e}, {im:e}], [{re:e}, {:e}]", -im)
}

#[test]
fn regression_zpk_fourfold_lightly_damped_pair() {
    // 1/(s² + 2ζω₀s + ω₀²)⁴, ω₀ = 10, ζ = 1e-4: the peak is (2ζω₀²√(1−ζ²))⁻⁴ = 6.25e6.
    // Expanded to a degree-8 polynomial it came out 5.14e6 (18 % low).
    let (z, w0) = (1e-4f64, 10.0f64);
    let (re, im) = (-z * w0, w0 * (1.0 - z * z).sqrt());
    let poles = vec![pair(re, im); 4].join(", ");
    let sys = zpk_model(&format!("[zpk]\nzeros = []\npoles = [{poles}]\ngain = 1.0\n"));
    let r = norm(&sys);
    let want = (2.0 * z * w0 * w0 * (1.0 - z * z).sqrt()).powi(-4);
    assert!(r.stability.is_stable(), "{:?}", r.stability);
    assert!((r.value - want).abs() <= 1e-9 * want, "{} vs {want}", r.value);
}

#[test]
fn regression_zpk_close_modes() {
    // Four modes at 10, 10.002, 10.004, 10.006 rad/s with ζ = 1e-5 (0.17 % low when expanded).
    let poles: Vec<String> = (0..4)
        .map(|k| {
            let w = 10.0 + 0.002 * k as f64;
            pair(-1e-5 * w, w * (1.0f64 - 1e-10).sqrt())
        })
        .collect();
    let sys = zpk_model(&format!("[zpk]\nzeros = [-3.0]\npoles = [{}]\ngain = 2.0\n", poles.join(", ")));
    let r = norm(&sys);
    let (want, _) = dd::hinf_siso(&sys, 1.0, 100.0, 400, &[]);
    assert!((r.value - want).abs() <= 1e-9 * want, "{} vs {want}", r.value);
}

#[test]
fn regression_zpk_multiplicity_five_and_a_slow_cluster_stay_stable() {
    // A pole pair of multiplicity 5, and a cluster with Re = −1e-6: both stable; neither may be
    // reported unstable with a pole that is not in the file.
    let five = vec![pair(-1e-3, 10.0); 5].join(", ");
    let sys = zpk_model(&format!("[zpk]\nzeros = []\npoles = [{five}]\ngain = 1.0\n"));
    let r = norm(&sys);
    assert!(r.stability.is_stable(), "{:?}", r.stability);
    let (want, _) = dd::hinf_siso(&sys, 1.0, 100.0, 200, &[]);
    assert!((r.value - want).abs() <= 1e-9 * want, "{} vs {want}", r.value);

    let cluster: Vec<String> = (0..4).map(|k| pair(-1e-6, 1.0 + 0.01 * k as f64)).collect();
    let sys = zpk_model(&format!("[zpk]\nzeros = []\npoles = [{}, -2.0]\ngain = 1.0\n", cluster.join(", ")));
    let r = norm(&sys);
    assert!(r.stability.is_stable(), "{:?}", r.stability);
    for p in &r.poles {
        let listed = (0..4).any(|k| (p.re + 1e-6).abs() < 1e-9 && (p.im.abs() - (1.0 + 0.01 * k as f64)).abs() < 1e-9)
            || (p.re + 2.0).abs() < 1e-9;
        assert!(listed, "pole {p} is not in the file");
    }
}

/// A random stable SISO model of order `n` with one resonance of damping `zeta` at 10 rad/s.
/// The other modes spread over `10^(−spread/2)`–`10^(spread/2 + 1)` rad/s, so that cond(A)
/// reaches ~10^(spread) without any help from the coordinates.
fn resonant(n: usize, zeta: f64, seed: u64, log10_cond: f64) -> StateSpace {
    resonant_spread(n, zeta, seed, log10_cond, 4.0)
}

fn resonant_spread(n: usize, zeta: f64, seed: u64, log10_cond: f64, spread: f64) -> StateSpace {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut a = DMatrix::zeros(n, n);
    common::set_mode(&mut a, 0, zeta, 10.0);
    let mut k = 2;
    while k < n {
        let w = 10f64.powf(rng.random_range(-spread / 2.0..spread / 2.0 + 1.0));
        if k + 1 < n {
            common::set_mode(&mut a, k, rng.random_range(0.05..0.9), w);
            k += 2;
        } else {
            a[(k, k)] = -w;
            k += 1;
        }
    }
    let b = DMatrix::from_fn(n, 1, |_, _| rng.random_range(-1.0..1.0));
    let c = DMatrix::from_fn(1, n, |_, _| rng.random_range(-1.0..1.0));
    let sys = StateSpace::new(a, b, c, DMatrix::zeros(1, 1)).unwrap();
    sys.similarity(&ill_transform(n, log10_cond, &mut rng)).unwrap()
}

/// `U diag(10^(κ·i/(n−1))) V` with random orthogonal-ish `U`, `V` (Householder products).
fn ill_transform(n: usize, log10_cond: f64, rng: &mut impl Rng) -> DMatrix<f64> {
    let mut house = || {
        let v = DMatrix::from_fn(n, 1, |_, _| rng.random_range(-1.0..1.0));
        let vv = (v.transpose() * &v)[(0, 0)];
        DMatrix::identity(n, n) - &v * v.transpose() * (2.0 / vv)
    };
    let (u, w) = (house(), house());
    let s =
        DMatrix::from_fn(
            n,
            n,
            |i, j| if i == j { 10f64.powf(log10_cond * i as f64 / (n.max(2) - 1) as f64) } else { 0.0 },
        );
    u * s * w
}

#[test]
fn regression_sharp_peak_is_polished_to_full_precision() {
    // ζ = 1e-3 at n = 16: the value was 2.7e-8 low.
    for seed in 0..6 {
        let sys = resonant(16, 1e-3, seed, 0.0);
        let r = norm(&sys);
        let (want, w) = dd::hinf_siso(&sys, 0.01, 1e4, 60, &[r.peak_rad_s.unwrap_or(0.0)]);
        assert!((r.value - want).abs() <= 1e-9 * want, "seed {seed}: {} vs {want} at {w}", r.value);
    }
}

/// W_S·S of the paper's cascade on `pitch.toml`, built naively: every block a companion
/// realisation, S = 1/(1 + L) by feedback, the delay by Padé-8 in series. cond(A) ~ 1e15.
fn naive_weighted_sensitivity(pade: usize) -> StateSpace {
    naive_ws(pade, [0.231709, 0.460669, 0.00496353, 14.3894])
}

/// The same W_S·S by polynomial algebra — one transfer function, no cancellation — realised in
/// companion form: 25–36 states, coefficients spanning 30 decades.
fn tf_algebra_weighted_sensitivity(pade: usize, gains: [f64; 4]) -> StateSpace {
    use attune::lti::poly::{add, mul, scale};
    let p = attune::lti::pade_tf(0.006943, pade).unwrap();
    let (ng, dg) = (mul(&[9216.69, 23244.8], p.num()), mul(&[1.0, 20.8856, 110.458, 860.449], p.den()));
    let [kp, ki, kd, kr] = gains;
    let n = 1e4;
    let npi = vec![kp, ki];
    let (npid, dpid) = (vec![kd + kp / n, kp + ki / n, ki], vec![1.0 / n, 1.0, 0.0]);
    // T_ω = G·PI/(1 + G·PID) = ng·npi·(1 + s/N) / (dg·s(1 + s/N) + ng·npid)
    let nt = mul(&mul(&ng, &npi), &[1.0 / n, 1.0]);
    let dt = add(&mul(&dg, &dpid), &mul(&ng, &npid));
    // L = kr·T_ω/s; S = 1/(1 + L) = s·dt/(s·dt + kr·nt)
    let sdt = mul(&dt, &[1.0, 0.0]);
    let (ns, ds) = (sdt.clone(), add(&sdt, &scale(&nt, kr)));
    // W_S = (s/M + ω)/(s + ω A) with M = 1.7783, ω = 9, A = 1e-3.
    let (nw, dw) = (vec![1.0 / 1.7783, 9.0], vec![1.0, 9e-3]);
    TransferFunction::new(mul(&ns, &nw), mul(&ds, &dw)).unwrap().to_ss()
}

#[test]
fn regression_tf_algebra_weighted_sensitivity() {
    for pade in [3, 5, 8] {
        for gains in [[0.231709, 0.460669, 0.00496353, 14.3894], [0.142, 0.287, 0.00263, 12.5]] {
            let sys = tf_algebra_weighted_sensitivity(pade, gains);
            let r = norm(&sys);
            if !r.stability.is_stable() {
                continue; // the companion form's poles can be off the axis' right side; not this test
            }
            let (want, w) = dd::hinf_siso(&sys, 1e-4, 1e6, 40, &[]);
            assert!(
                r.value >= want * (1.0 - 1e-9),
                "Padé {pade} {gains:?}: {} below the true {want} at {w} (n = {})",
                r.value,
                sys.order()
            );
            assert!(r.value <= want * (1.0 + 1e-9), "Padé {pade}: {} above the true {want}", r.value);
        }
    }
}

#[test]
fn regression_naive_weighted_sensitivity_broad_maximum() {
    for pade in [3, 8] {
        let sys = naive_weighted_sensitivity(pade);
        let r = norm(&sys);
        let (want, w) = dd::hinf_siso(&sys, 1e-4, 1e5, 40, &[]);
        assert!(r.value >= want * (1.0 - 1e-9), "Padé {pade}: {} below the true {want} at {w}", r.value);
        assert!(r.value <= want * (1.0 + 1e-9), "Padé {pade}: {} above the true {want}", r.value);
    }
}

#[test]
fn regression_reported_unstable_pole_is_a_model_pole() {
    // An unstable pole named must be one of the model's (here +0.5 and a stable pair).
    let sys = zpk_model(&format!("[zpk]\nzeros = []\npoles = [0.5, {}]\ngain = 1.0\n", pair(-1e-4, 10.0)));
    let r = norm(&sys);
    match r.stability {
        Stability::Unstable { pole } => assert!((pole - C64::new(0.5, 0.0)).norm() < 1e-12, "{pole}"),
        other => panic!("{other:?}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Random resonant models with time scales spread so that cond(A) reaches 1e12, in
    /// coordinates of condition up to 1e3: never a missed peak (the double-double maximum is not
    /// above the result) and the value attained, to 1e-9.
    ///
    /// Why the coordinates stay ≤ 1e3: a transform of condition κ changes the realisation's own
    /// response by about ε·κ·‖A‖/dist(jω, poles) — at κ = 1e8 and ζ = 0.06, 1e-2 (measured:
    /// plain, refined and double-double evaluations of the same f64 matrices disagree there).
    /// No double-precision method can do better on such a realisation; the test asks for the
    /// accuracy the realisation carries.
    #[test]
    fn ill_conditioned_realisations_against_double_double(
        seed in any::<u64>(), n in 3usize..14, log10_zeta in -4.0f64..-0.5, log10_cond in 0.0f64..3.0,
        spread in 2.0f64..10.0,
    ) {
        let sys = resonant_spread(n, 10f64.powf(log10_zeta), seed, log10_cond, spread);
        let r = norm(&sys);
        prop_assume!(r.stability.is_stable());
        let lo = 10f64.powf(-spread / 2.0 - 1.0);
        let hi = 10f64.powf(spread / 2.0 + 2.0);
        let (want, w) = dd::hinf_siso(&sys, lo, hi, 30, &[r.peak_rad_s.unwrap_or(0.0)]);
        // 1e-9, or what the f64 realisation itself carries at the peak when that is less: its
        // entries are rounded to ε relative, which moves the response by about
        // ε·κ(T)·‖A‖/ω (‖A‖ reaches 1e5 with the widest spreads).
        let tol = 1e-9f64.max(4.0 * f64::EPSILON * 10f64.powf(log10_cond) * sys.a().norm() / w.max(1e-3));
        prop_assert!(r.value >= want * (1.0 - tol), "missed: {} < {want} at {w} (tol {tol:.1e})", r.value);
        prop_assert!(r.value <= want * (1.0 + tol), "above: {} > {want} (tol {tol:.1e})", r.value);
    }
}

/// The same comparison on a fixed, seeded set of 200 models (cond(A) up to 1e12 by time-scale
/// spread, transforms up to κ = 1e3), printing the worst relative error (`cargo test --test
/// hinf_hard worst -- --nocapture`): the figure quoted in the closing note of issue 11.
#[test]
fn worst_error_over_a_seeded_set() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2026);
    let (mut worst, mut worst_case) = (0.0f64, String::new());
    let mut count = 0;
    for case in 0..200 {
        let n = rng.random_range(3..14);
        let zeta = 10f64.powf(rng.random_range(-4.0..-0.5));
        let kappa = rng.random_range(0.0..3.0);
        let spread = rng.random_range(2.0..10.0);
        let sys = resonant_spread(n, zeta, case, kappa, spread);
        let r = norm(&sys);
        if !r.stability.is_stable() {
            continue;
        }
        count += 1;
        let (lo, hi) = (10f64.powf(-spread / 2.0 - 1.0), 10f64.powf(spread / 2.0 + 2.0));
        let (want, w) = dd::hinf_siso(&sys, lo, hi, 30, &[r.peak_rad_s.unwrap_or(0.0)]);
        let err = (r.value - want).abs() / want;
        let tol = 1e-9f64.max(4.0 * f64::EPSILON * 10f64.powf(kappa) * sys.a().norm() / w.max(1e-3));
        assert!(err <= tol, "case {case}: {} vs {want} (err {err:.2e}, tol {tol:.1e})", r.value);
        if err > worst {
            worst = err;
            worst_case = format!("case {case}: n {n}, ζ {zeta:.1e}, κ 1e{kappa:.1}, spread {spread:.1}");
        }
    }
    assert!(count >= 150, "only {count} stable cases");
    eprintln!("double-double check: {count} models, worst relative error {worst:.2e} ({worst_case})");
}

fn naive_ws(pade: usize, [kp, ki, kd, kr]: [f64; 4]) -> StateSpace {
    let tf = |n: &[f64], d: &[f64]| TransferFunction::new(n.to_vec(), d.to_vec()).unwrap().to_ss();
    let g = tf(&[9216.69, 23244.8], &[1.0, 20.8856, 110.458, 860.449]);
    let g = series(&pade_ss(0.006943, pade).unwrap(), &g).unwrap();
    let pi = tf(&[kp, ki], &[1.0, 0.0]);
    let n = 1e4;
    let pid = tf(&[kd + kp / n, kp + ki / n, ki], &[1.0 / n, 1.0, 0.0]);
    let inner = feedback(&g, &pid, -1.0).unwrap();
    let t_w = series(&pi, &inner).unwrap();
    let l = series(&t_w, &tf(&[kr], &[1.0, 0.0])).unwrap();
    let s = feedback(&StateSpace::gain(DMatrix::from_element(1, 1, 1.0)).unwrap(), &l, -1.0).unwrap();
    let ws = tf(&[1.0 / 1.7783, 9.0], &[1.0, 9.0 * 1e-3]);
    series(&s, &ws).unwrap().without_delay()
}

/// Issue 22: a feedback-connected W_S·S (the reference plant behind a Padé delay, random PID and
/// attitude gains) in coordinates of condition up to 1e5. Double-precision evaluations of
/// these realisations are off by percent (iterative refinement does not converge), and the
/// norm was up to 5.5 % low (case 11: 1.5174 against 1.6063), as AB13DD is on such files; 19
/// of the 120 missed 1e-9. The peak is now searched in double-double where refinement fails.
#[test]
fn regression_ill_conditioned_feedback_realisations_against_double_double() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (mut worst, mut extended) = ((0.0f64, String::new()), 0);
    for case in 0..120 {
        let pade = rng.random_range(2..=9);
        let f = |lo: f64, hi: f64, r: &mut rand_chacha::ChaCha8Rng| lo * (hi / lo).powf(r.random_range(0.0..1.0));
        let gains = [f(0.05, 0.5, &mut rng), f(0.05, 2.0, &mut rng), f(1e-4, 0.01, &mut rng), f(3.0, 25.0, &mut rng)];
        let kappa = rng.random_range(0.0..5.0);
        let naive = naive_ws(pade, gains);
        let t = ill_transform(naive.order(), kappa, &mut rng);
        let sys = naive.similarity(&t).unwrap();
        let r = norm(&sys);
        if !r.stability.is_stable() {
            continue;
        }
        extended += r.extended_precision as usize;
        let (want, w) = dd::hinf_siso(&sys, 1e-6, 1e6, 60, &[r.peak_rad_s.unwrap_or(0.0)]);
        let err = (r.value - want).abs() / want;
        assert!(err <= 1e-9, "case {case} (κ 1e{kappa:.2}, Padé {pade}, {gains:?}): {} vs {want} at {w}", r.value);
        if err > worst.0 {
            worst = (err, format!("case {case}"));
        }
    }
    assert!(extended > 0, "no case needed double-double: the test no longer tests it");
    eprintln!("worst {:.2e} ({}); {extended} of 120 searched in double-double", worst.0, worst.1);
}

#[test]
fn regression_a_broad_peak_located_from_inaccurate_evaluations() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/ill_conditioned_broad_peak.toml"))
            .unwrap();
    let sys = Model::parse(&text).unwrap().lti().unwrap().to_ss();
    let r = norm(&sys);
    let (want, w) = dd::hinf_siso(&sys, 1e-4, 1e4, 200, &[r.peak_rad_s.unwrap_or(0.0)]);
    assert!((r.value - want).abs() <= 1e-9 * want, "{} vs {want} at {w} (reported at {:?})", r.value, r.peak_rad_s);
}
