//! Properties of the synthesis problem: subgradients of the H∞ norms against finite
//! differences, the certified norm against sampled gains, determinism across thread counts.

use attune::arch::{Arch, ControlLaw, Gains};
use attune::spec::{Model, Requirement};
use attune::tuning::{tune, Channel, Problem, TuneOptions};
use proptest::prelude::*;

fn problem(model: &str, arch: Arch, req: &str) -> Problem {
    let m = Model::parse(&std::fs::read_to_string(model).unwrap()).unwrap();
    let plant = m.lti().unwrap().to_plant().unwrap();
    let r = Requirement::builtin(req).unwrap();
    Problem::new(plant, ControlLaw::new(arch), r.ws, r.wr, 3).unwrap()
}

/// `(J_S, J_R)` certified, and the subgradients from the singular vectors at the peaks.
fn values_and_gradients(p: &Problem, g: &[f64; 4]) -> ([f64; 2], [[f64; 4]; 2]) {
    let n = p.norms(g, &[], &[]).unwrap();
    let mut resp = p.response();
    let top = p.grid()[p.grid().len() - 1] * 1e3;
    let gs = match n.js.peak_rad_s {
        Some(w) => p.polished_peak(&mut resp, Channel::Sensitivity, g, w),
        None => p.peak_at(&mut resp, Channel::Sensitivity, g, top),
    };
    let gr = match n.jr.peak_rad_s {
        Some(w) => p.polished_peak(&mut resp, Channel::Control, g, w),
        None => p.peak_at(&mut resp, Channel::Control, g, top),
    };
    ([n.js.value, n.jr.value], [gs.grad, gr.grad])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn subgradients_match_central_differences(
        arch_pi: bool,
        synth: bool,
        scale in proptest::array::uniform4(-0.3f64..0.3),
    ) {
        let (arch, base) = if arch_pi {
            (Arch::Pi, [0.264, 0.0757, 0.3, 0.0390])
        } else {
            (Arch::Cascade, [0.142, 0.287, 0.00263, 12.5])
        };
        let p = problem(if synth { "data/pitch-synth.toml" } else { "data/pitch.toml" }, arch, "hbw");
        let g: [f64; 4] = std::array::from_fn(|i| base[i] * scale[i].exp());
        let (v, grad) = values_and_gradients(&p, &g);
        prop_assume!(v[0].is_finite() && v[1].is_finite());
        // Compare in log-gain units (the optimiser's variables), relative to the gradient's norm.
        let norms: Vec<f64> = (0..2).map(|c| (0..4).map(|i| (g[i] * grad[c][i]).powi(2)).sum::<f64>().sqrt()).collect();
        for i in 0..4 {
            let h = 1e-6 * g[i];
            let (mut a, mut b) = (g, g);
            a[i] += h;
            b[i] -= h;
            let na = p.norms(&a, &[], &[]).unwrap();
            let nb = p.norms(&b, &[], &[]).unwrap();
            for (c, (fa, fb)) in [(na.js.value, nb.js.value), (na.jr.value, nb.jr.value)].into_iter().enumerate() {
                let fd = (fa - fb) / (2.0 * h);
                // Where two peaks tie the norm is not differentiable; skip those directions
                // (the one-sided slopes differ).
                let fwd = (fa - v[c]) / h;
                let bwd = (v[c] - fb) / h;
                if (fwd - bwd).abs() > 1e-3 * (fwd.abs() + bwd.abs()) + 1e-6 {
                    continue;
                }
                let err = g[i] * (fd - grad[c][i]).abs();
                prop_assert!(err <= 1e-5 * norms[c], "channel {c} gain {i}: fd {fd} vs analytic {} (|∇| {})", grad[c][i], norms[c]);
            }
        }
    }

    #[test]
    fn certified_norm_bounds_every_sampled_gain(scale in proptest::array::uniform4(-0.5f64..0.5), w in -2.0f64..3.5) {
        let p = problem("data/pitch.toml", Arch::Cascade, "lbw");
        let base = [0.187, 0.362, 0.00344, 3.30];
        let g: [f64; 4] = std::array::from_fn(|i| base[i] * scale[i].exp());
        let n = p.norms(&g, &[], &[]).unwrap();
        prop_assume!(n.stable);
        let mut resp = p.response();
        let omega = 10f64.powf(w);
        let s = p.peak_at(&mut resp, Channel::Sensitivity, &g, omega).value;
        let r = p.peak_at(&mut resp, Channel::Control, &g, omega).value;
        prop_assert!(s <= n.js.value * (1.0 + 1e-9), "|W_S S({omega})| = {s} > {}", n.js.value);
        prop_assert!(r <= n.jr.value * (1.0 + 1e-9), "|W_R R({omega})| = {r} > {}", n.jr.value);
    }
}

#[test]
fn thread_count_does_not_change_any_number() {
    let p = problem("data/pitch.toml", Arch::Cascade, "hbw");
    let par = tune(&p, &TuneOptions { parallel: true, ..Default::default() }).unwrap();
    let seq = tune(&p, &TuneOptions { parallel: false, ..Default::default() }).unwrap();
    assert_eq!(par.analysis.gains, seq.analysis.gains);
    assert_eq!(par.analysis.js.to_bits(), seq.analysis.js.to_bits());
    assert_eq!(par.evaluations, seq.evaluations);
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let single = one.install(|| tune(&p, &TuneOptions::default()).unwrap());
    assert_eq!(single.analysis.gains, par.analysis.gains);
}

#[test]
fn fixed_and_bounded_gains_are_respected() {
    let p = problem("data/pitch.toml", Arch::Cascade, "hbw");
    let mut o = TuneOptions::default();
    o.fixed[2] = Some(0.0);
    o.bounds[3] = (1.0, 8.0);
    let r = tune(&p, &o).unwrap();
    let g: Gains = r.analysis.gains;
    assert_eq!(g.values[2], 0.0);
    assert!(g.values[3] >= 1.0 && g.values[3] <= 8.0 * (1.0 + 1e-12), "kr {}", g.values[3]);
    assert!(r.feasible);
}

#[test]
fn an_unstable_start_goes_through_the_stability_phase() {
    // A start far from the nominal design (gains × 30) destabilises the loop; the stability
    // phase must recover a stabilising point from which the SQP reaches a feasible design.
    let p = problem("data/pitch.toml", Arch::Cascade, "lbw");
    let param = attune::tuning::Param::new([None; 4], [attune::tuning::param::DEFAULT_BOUNDS; 4]).unwrap();
    let g0 = [0.187 * 30.0, 0.362 * 30.0, 0.00344 * 30.0, 3.30 * 30.0];
    assert!(!p.norms(&g0, &[], &[]).unwrap().stable);
    let x0 = param.x_of(&g0);
    let r = attune::tuning::optimizer::run_local(std::slice::from_ref(&p), &param, &x0, &Default::default());
    for t in &r.trace {
        eprintln!("{t:?}");
    }
    assert!(r.js.is_finite() && r.jr <= 1.0 + 1e-6, "{:?} {:?}", r.termination, r.gains);
}

/// The disk channel's gradient (`α (S − ½)`) against central differences at fixed ω.
#[test]
fn disk_channel_gradient_matches_central_differences() {
    let p = problem("data/pitch.toml", Arch::Cascade, "hbw").with_disk_margin(Some(0.8)).unwrap();
    let mut resp = p.response();
    let g = [0.2, 0.4, 0.004, 13.0];
    for w in [3.0, 20.0, 31.0, 90.0] {
        let pk = p.peak_at(&mut resp, Channel::Disk, &g, w);
        assert!((pk.value - p.peak_value(&mut resp, Channel::Disk, &g, w)).abs() < 1e-12);
        for i in 0..4 {
            let h = 1e-6 * g[i];
            let (mut a, mut b) = (g, g);
            a[i] += h;
            b[i] -= h;
            let fd = (p.peak_value(&mut resp, Channel::Disk, &a, w) - p.peak_value(&mut resp, Channel::Disk, &b, w))
                / (2.0 * h);
            assert!((fd - pk.grad[i]).abs() <= 1e-6 * (1.0 + fd.abs()), "ω {w} gain {i}: {fd} vs {}", pk.grad[i]);
        }
    }
}

/// The one classification every report and exit status comes from.
#[test]
fn outcome_classifies_designs() {
    use attune::arch::Gains;
    use attune::tuning::{analyze, Outcome};
    let p = problem("data/pitch.toml", Arch::Cascade, "hbw");
    let of = |g: [f64; 4]| analyze(&p, &Gains::new(Arch::Cascade, g).unwrap()).unwrap().outcome();
    assert_eq!(of([0.142, 0.287, 0.00263, 12.5]), Outcome::NotMet); // Table 3's C_H: J_S 1.08
    assert_eq!(of([0.6, 0.3, 0.001, 30.0]), Outcome::Unstable);
    let res = tune(&p, &TuneOptions::default()).unwrap();
    assert_eq!(res.analysis.outcome(), Outcome::Met);
    assert!(res.feasible_starts >= 1 && res.best_start.is_some());
    // A constraint violated by a stable loop: a larger K_D.
    assert_eq!(of([0.142, 0.287, 0.02, 12.5]), Outcome::Infeasible); // stable, J_R = 1.89
}
