//! Property tests of the H∞ norm: lower bounds from sampled gains, agreement with a dense grid,
//! invariance under similarity transforms and tf→ss→tf round trips, and no wrong finite value
//! next to the imaginary axis.

mod common;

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
        for omega in [10f64.powf(w), 0.0, 10f64.powf(w / 2.0 + 1.0)] {
            let s = sigma_max(&fr.eval(omega));
            prop_assert!(s <= r.value * (1.0 + 1e-12), "σ({omega}) = {s} > ‖G‖∞ = {}", r.value);
        }
        prop_assert!(sigma_max(&sys.d().map(|x| attune::linalg::C64::new(x, 0.0))) <= r.value * (1.0 + 1e-12));
    }

    #[test]
    fn agrees_with_a_dense_grid_maximum(seed in any::<u64>(), n in 1usize..10, with_d: bool) {
        let sys = random_stable(n, 1, 1, 0.02, with_d, seed);
        let r = hinf_norm(&sys, &HinfOptions::default()).unwrap();
        let mut fr = FreqResponse::new(&sys);
        let grid = attune::lti::log_grid(1e-3, 1e4, 4000);
        let (mut wb, mut vb) = (0.0, sigma_max(&fr.eval(0.0)));
        for &w in &grid {
            let v = sigma_max(&fr.eval(w));
            if v > vb { wb = w; vb = v; }
        }
        if wb > 0.0 {
            let (_, v, _) = refine_peak(|w| sigma_max(&fr.eval(w)), wb, 2e-3);
            vb = vb.max(v);
        }
        vb = vb.max(sigma_max(&sys.d().map(|x| attune::linalg::C64::new(x, 0.0))));
        prop_assert!(vb <= r.value * (1.0 + 1e-12), "grid {vb} above norm {}", r.value);
        prop_assert!(r.value <= vb * (1.0 + 1e-8), "norm {} above grid maximum {vb}", r.value);
    }

    #[test]
    fn invariant_under_similarity(seed in any::<u64>(), n in 1usize..14, m in 1usize..4, p in 1usize..4) {
        let sys = random_stable(n, m, p, 0.005, true, seed);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        let t = random_transform(n, 0.8, &mut rng);
        let other = sys.similarity(&t).unwrap();
        let (a, b) = (norm(&sys), norm(&other));
        prop_assert!((a - b).abs() <= 1e-9 * a, "{a} vs {b}");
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
        let base = TransferFunction::new(vec![w0 * w0], vec![1.0, 2.0 * zeta * w0, w0 * w0]).unwrap().to_ss();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let sys = base.similarity(&random_transform(2, 0.5, &mut rng)).unwrap();
        let r = hinf_norm(&sys, &HinfOptions::default()).unwrap();
        let want = 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
        if r.value.is_finite() {
            prop_assert!(r.stability == Stability::Stable);
            // The data carry a relative perturbation of order ε in the pole's real part
            // (≈ ζ w0), i.e. a relative uncertainty ε/ζ in the norm itself.
            let tol = 1e-9f64.max(50.0 * f64::EPSILON / zeta);
            prop_assert!((r.value - want).abs() <= tol * want, "ζ={zeta:e}: {} vs {want} (tol {tol:e})", r.value);
        } else {
            let on_axis = matches!(r.stability, Stability::ImaginaryAxisPole { .. });
            prop_assert!(on_axis, "infinite but {:?}", r.stability);
            prop_assert!(zeta < 1e-11, "ζ={zeta:e} reported on the axis");
        }
    }
}
