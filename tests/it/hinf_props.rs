//! Property tests of the H∞ norm: lower bounds from sampled gains, agreement with a dense grid,
//! invariance under similarity transforms and tf→ss→tf round trips, and no wrong finite value
//! next to the imaginary axis.

use crate::common;

use attune::lti::{sigma_max, FreqResponse, StateSpace, TransferFunction};
use attune::norm::{hinf_norm, refine_peak, HinfOptions, Stability};
use common::{random_stable, random_transform};
use proptest::prelude::*;
use rand::SeedableRng;

fn norm(sys: &StateSpace) -> f64 {
    hinf_norm(sys, &HinfOptions::default()).unwrap().value
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn norm_bounds_every_sampled_gain(seed in any::<u64>(), n in 1usize..12, m in 1usize..3, p in 1usize..3, with_d: bool, w in -3.0f64..3.0) {
        let sys = random_stable(n, m, p, 0.01, with_d, seed);
        let r = hinf_norm(&sys, &HinfOptions::default()).unwrap();
        let mut fr = FreqResponse::new(&sys);
        // The certified band: value ≤ ‖G‖∞ ≤ upper ≤ (1 + 2·rel_tol)·value, give or take the
        // error of the unrefined evaluations behind the certificate (the reported value is
        // re-evaluated with refinement).
        prop_assert!(r.upper >= r.value && r.upper <= r.value * (1.0 + 3e-10), "band [{}, {}]", r.value, r.upper);
        for omega in [10f64.powf(w), 0.0, 10f64.powf(w / 2.0 + 1.0)] {
            let s = sigma_max(&fr.eval(omega));
            prop_assert!(s <= r.upper * (1.0 + 1e-12), "σ({omega}) = {s} > certified bound {}", r.upper);
        }
        prop_assert!(sigma_max(&sys.d().map(|x| attune::linalg::C64::new(x, 0.0))) <= r.upper * (1.0 + 1e-12));
    }

    #[test]
    fn agrees_with_a_dense_grid_maximum(seed in any::<u64>(), n in 1usize..10, with_d: bool) {
        let sys = random_stable(n, 1, 1, 0.02, with_d, seed);
        let r = hinf_norm(&sys, &HinfOptions::default()).unwrap();
        let mut fr = FreqResponse::new(&sys);
        let grid = attune::lti::log_grid(1e-3, 1e4, 4000);
        let vals: Vec<f64> = grid.iter().map(|&w| sigma_max(&fr.eval(w))).collect();
        let mut vb = vals.iter().cloned().fold(sigma_max(&fr.eval(0.0)), f64::max);
        for k in 1..grid.len() - 1 {
            if vals[k] >= vals[k - 1] && vals[k] > vals[k + 1] {
                let (_, v, _) = refine_peak(|w| sigma_max(&fr.eval(w)), grid[k], 2e-3);
                vb = vb.max(v);
            }
        }
        vb = vb.max(sigma_max(&sys.d().map(|x| attune::linalg::C64::new(x, 0.0))));
        prop_assert!(vb <= r.upper * (1.0 + 1e-12), "grid {vb} above the certified bound {}", r.upper);
        prop_assert!(r.value <= vb * (1.0 + 1e-8), "norm {} above grid maximum {vb}", r.value);
    }

    #[test]
    fn invariant_under_similarity(seed in any::<u64>(), n in 1usize..14, m in 1usize..4, p in 1usize..4) {
        let sys = random_stable(n, m, p, 0.005, true, seed);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        let t = random_transform(n, 0.8, &mut rng);
        let other = sys.similarity(&t).unwrap();
        let (a, b) = (norm(&sys), norm(&other));
        // Rounding T⁻¹AT perturbs A by about ε κ(T) ‖A‖; a pole at distance δ from the axis
        // turns that into a relative change of the norm of about ε κ(T) ‖A‖ / δ.
        let sv = t.clone().singular_values();
        let kappa = sv.max() / sv.min();
        let delta = sys.poles().unwrap().iter().map(|p| -p.re).fold(f64::INFINITY, f64::min);
        let tol = 1e-9 + 100.0 * f64::EPSILON * kappa * sys.a().norm() / delta;
        prop_assert!((a - b).abs() <= tol * a, "{a} vs {b} (tol {tol:e})");
    }

    #[test]
    fn invariant_under_tf_ss_tf_round_trip(seed in any::<u64>(), n in 1usize..7) {
        let sys = random_stable(n, 1, 1, 0.02, seed % 2 == 0, seed);
        let g = TransferFunction::from_ss(&sys).unwrap();
        let back = g.to_ss();
        let g2 = TransferFunction::from_ss(&back).unwrap();
        let (a, b, c) = (norm(&sys), norm(&back), norm(&g2.to_ss()));
        prop_assert!((a - b).abs() <= 1e-8 * a, "ss {a} vs tf→ss {b}");
        prop_assert!((a - c).abs() <= 1e-8 * a, "ss {a} vs tf→ss→tf→ss {c}");
    }

    #[test]
    fn pole_near_the_axis_never_gives_a_wrong_finite_value(zeta_exp in -15.0f64..-2.0, seed in any::<u64>(), scale_exp in -3.0f64..3.0) {
        // G(s) = w0² / (s² + 2ζ w0 s + w0²), ‖G‖∞ = 1/(2ζ√(1−ζ²)), in random coordinates.
        let zeta = 10f64.powf(zeta_exp);
        let w0 = 10f64.powf(scale_exp);
        let base = TransferFunction::new(vec![w0 * w0], vec![1.0, 2.0 * zeta * w0, w0 * w0]).unwrap().to_ss().balanced();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let sys = base.similarity(&random_transform(2, 0.5, &mut rng)).unwrap();
        let r = hinf_norm(&sys, &HinfOptions::default()).unwrap();
        let want = 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
        if r.value.is_finite() {
            prop_assert!(r.stability == Stability::Stable);
            // Rounding the matrices perturbs the pole's real part (ζ w0) by about ε‖A‖, so the
            // data themselves fix the norm only to a relative ε‖A‖/(ζ w0).
            let tol = 1e-9f64.max(50.0 * f64::EPSILON * sys.a().norm() / (zeta * w0));
            prop_assert!((r.value - want).abs() <= tol * want, "ζ={zeta:e}: {} vs {want} (tol {tol:e})", r.value);
        } else {
            let on_axis = matches!(r.stability, Stability::ImaginaryAxisPole { .. });
            prop_assert!(on_axis, "infinite but {:?}", r.stability);
            prop_assert!(zeta < 1e-11, "ζ={zeta:e} reported on the axis");
        }
    }
}

/// The H∞ norm against a dense grid refined at every local maximum.
fn grid_max(sys: &StateSpace) -> f64 {
    let mut fr = FreqResponse::new(sys);
    let grid = attune::lti::log_grid(1e-3, 1e4, 8000);
    let vals: Vec<f64> = grid.iter().map(|&w| sigma_max(&fr.eval(w))).collect();
    let mut vb = vals.iter().cloned().fold(0.0, f64::max);
    for k in 1..grid.len() - 1 {
        if vals[k] >= vals[k - 1] && vals[k] > vals[k + 1] {
            vb = vb.max(refine_peak(|w| sigma_max(&fr.eval(w)), grid[k], 1e-3).1);
        }
    }
    vb
}

/// Once failed: with a feedthrough, the response dips at the resonance (0.56 rad/s) and peaks
/// beside it (0.62 rad/s); no candidate exceeded σ_max(D), and the Hamiltonian at
/// γ ≈ σ_max(D) was too ill-conditioned to show the crossings. Fixed by refining every
/// resonance and by the extended pencil near σ_max(D).
#[test]
fn regression_feedthrough_dip_at_the_resonance() {
    let sys = random_stable(5, 1, 1, 0.02, true, 16054089257367799865);
    let r = hinf_norm(&sys, &HinfOptions::default()).unwrap();
    let g = grid_max(&sys);
    assert!((r.value - g).abs() <= 1e-9 * g && r.value > 0.31, "{} vs grid {g}", r.value);
}

/// Once failed: the peak (4.68 rad/s) sits 16 % away from the only resonance (5.57 rad/s)
/// and the response at the resonance is a deep dip, so only the coarse grid finds it.
#[test]
fn regression_peak_away_from_every_pole() {
    let sys = random_stable(5, 1, 1, 0.02, true, 591655265265313965);
    let r = hinf_norm(&sys, &HinfOptions::default()).unwrap();
    let g = grid_max(&sys);
    assert!((r.value - g).abs() <= 1e-9 * g && r.value > 0.466, "{} vs grid {g}", r.value);
}
