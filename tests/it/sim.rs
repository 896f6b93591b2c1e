//! Nonlinear simulation on SO(3) (issue 6): agreement with the linear loop at small amplitude,
//! the geometric filter against eq 49, large rotations, group invariants, and the qualitative
//! claims of the paper's §VIII on the reference model.

use attune::arch::{Arch, ControlLaw};
use attune::loops::AxisPlant;
use attune::lti::sim::{reference_filter, step};
use attune::lti::TransferFunction;
use attune::response::filtered_step;
use attune::sim::{simulate, AxisModel, LawGains, Scenario, SimOptions, SimResult};
use attune::spec::Model;

fn pitch() -> (AxisPlant, [AxisModel; 3]) {
    let m = Model::parse(&std::fs::read_to_string("data/pitch.toml").unwrap()).unwrap();
    let g = m.lti().unwrap().to_tf().unwrap();
    let ax = AxisModel { rate: TransferFunction::new(g.num().to_vec(), g.den().to_vec()).unwrap(), delay: g.delay() };
    (m.lti().unwrap().to_plant().unwrap(), [ax.clone(), ax.clone(), ax])
}

/// Table 3/4 designs as (law for the linear loop, gains, law for the simulation) with the
/// same K̃_R on every axis (so K_R = K̃_R, eq 25).
fn design(name: &str) -> (ControlLaw, [f64; 4], LawGains) {
    let cascade = |g: [f64; 4]| {
        let k_r = attune::tuning::axes::k_r([g[3]; 3]).unwrap();
        (
            ControlLaw::new(Arch::Cascade),
            g,
            LawGains::Cascade { k_r, kp: [g[0]; 3], ki: [g[1]; 3], kd: [g[2]; 3], n: None, feedforward: false },
        )
    };
    match name {
        "C_H" => cascade([0.142, 0.287, 0.00263, 12.5]),
        "C_L" => cascade([0.187, 0.362, 0.00344, 3.30]),
        "C_L^D0" => cascade([0.0646, 0.107, 0.0, 3.10]),
        "G_L" => {
            let g = [0.264, 0.0757, 0.3, 0.0390];
            let k_r = attune::tuning::axes::k_r([g[0]; 3]).unwrap();
            (ControlLaw::new(Arch::Pi), g, LawGains::Pi { k_r, kw: [g[1]; 3], ki: [g[2]; 3], kwi: [g[3]; 3] })
        }
        _ => unreachable!(),
    }
}

fn run(name: &str, sc: Scenario, duration: f64) -> SimResult {
    let (_, axes) = pitch();
    simulate(&axes, design(name).2, &sc, &SimOptions { duration, ..Default::default() }).unwrap()
}

#[test]
fn small_steps_match_the_linear_loop_within_1_percent_rms() {
    // T_θ with the reference filter (the linear loop of the tuning issue, Padé delay) against
    // the nonlinear law on SO(3) with the exact delay and a 1 kHz controller, at 1°.
    let (plant, _) = pitch();
    for name in ["C_H", "C_L", "C_L^D0", "G_L"] {
        let (law, g, _) = design(name);
        let amp = 1f64.to_radians();
        let r = run(name, Scenario::Step { axes: vec![1], amplitude: amp, t0: 0.0 }, 3.0);
        let lin = filtered_step(&plant, &law, &g, 3, 20.0, 1.0, 3.0, 1e-3).unwrap();
        let n = lin.theta.len().min(r.samples.len());
        let rms =
            (r.samples[..n].iter().zip(&lin.theta[..n]).map(|(s, y)| (s.attitude[1] / amp - y).powi(2)).sum::<f64>()
                / n as f64)
                .sqrt();
        assert!(rms < 0.01, "{name}: RMS difference {:.3} %", 100.0 * rms);
    }
}

#[test]
fn the_geometric_filter_is_eq_49_at_small_amplitude() {
    let amp = 0.5f64.to_radians();
    let r = run("C_L", Scenario::Step { axes: vec![1], amplitude: amp, t0: 0.0 }, 1.0);
    let (_, y) = step(&reference_filter(20.0, 1.0).unwrap(), 1.0, 1e-3).unwrap();
    let worst = r.samples.iter().zip(&y).map(|(s, v)| (s.filtered[1] / amp - v[0]).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-4, "largest difference {worst:e}");
}

#[test]
fn large_rotations_converge_with_c_h() {
    let third = 1.0 / 3f64.sqrt();
    for (axis, angle) in [([0.0, 1.0, 0.0], 150.0f64), ([third, third, third], 179.0), ([1.0, 0.0, 0.0], 150.0)] {
        let r = run("C_H", Scenario::Rotation { axis, angle: angle.to_radians(), t0: 0.1 }, 5.0);
        assert!(r.final_error_deg < 0.05, "{angle}° about {axis:?}: final error {}°", r.final_error_deg);
        assert!(r.settling_time_s.unwrap() < 2.0, "{angle}° about {axis:?}: settling {:?}", r.settling_time_s);
        assert!(r.max_orthonormality_error < 1e-12 && r.max_det_error < 1e-12);
    }
}

#[test]
fn attitude_stays_in_so3() {
    let r = run(
        "G_L",
        Scenario::Sweep { axes: vec![0, 1], amplitude: 30f64.to_radians(), w1: 1.4, w2: 14.0, length: 10.0, t0: 0.1 },
        10.5,
    );
    assert!(r.max_orthonormality_error < 1e-12, "{}", r.max_orthonormality_error);
    assert!(r.max_det_error < 1e-12, "{}", r.max_det_error);
}

#[test]
fn c_h_is_faster_than_c_l_with_a_small_overshoot() {
    let step = |n| run(n, Scenario::Step { axes: vec![1], amplitude: 10f64.to_radians(), t0: 0.1 }, 3.0).axes[1];
    let (h, l) = (step("C_H"), step("C_L"));
    assert!(
        h.rise_time_s.unwrap() < 0.5 * l.rise_time_s.unwrap(),
        "rise C_H {:?} C_L {:?}",
        h.rise_time_s,
        l.rise_time_s
    );
    let os = h.overshoot_pct.unwrap();
    assert!(os > 0.0 && os < 5.0, "C_H overshoot {os} %");
    // The large doublet of Fig 11: C_H reaches 90 % within the half-period, C_L does not.
    let d = |n| {
        run(n, Scenario::Doublet { axes: vec![1], amplitude: 30f64.to_radians(), half_period: 0.5, t0: 0.1 }, 3.0).axes
            [1]
    };
    assert!(d("C_H").rise_time_s.is_some() && d("C_L").rise_time_s.is_none());
}

#[test]
fn g_l_is_more_oscillatory_than_c_l_d0() {
    // Fig 12: doublets at 10°; oscillation counted as sign changes of the tracking error.
    let osc = |n: &str| {
        let r =
            run(n, Scenario::Doublet { axes: vec![1], amplitude: 10f64.to_radians(), half_period: 0.5, t0: 0.1 }, 3.0);
        let changes = r
            .samples
            .windows(2)
            .filter(|w| {
                (w[0].attitude[1] - w[0].filtered[1]).signum() != (w[1].attitude[1] - w[1].filtered[1]).signum()
            })
            .count();
        (changes, r.axes[1].overshoot_pct.unwrap())
    };
    let (g, c) = (osc("G_L"), osc("C_L^D0"));
    assert!(g.0 > 2 * c.0, "sign changes G_L {} C_L^D0 {}", g.0, c.0);
    assert!(g.1 > c.1, "overshoot G_L {} C_L^D0 {}", g.1, c.1);
}

#[test]
fn g_l_sweep_response_grows_above_the_reference_at_the_high_end() {
    // Fig 14: 1.4–14 rad/s at 10°; the end of the sweep excites G_L's resonance.
    let sweep = |n| {
        run(
            n,
            Scenario::Sweep { axes: vec![1], amplitude: 10f64.to_radians(), w1: 1.4, w2: 14.0, length: 20.0, t0: 0.1 },
            20.6,
        )
        .axes[1]
            .end_amplitude_ratio
            .unwrap()
    };
    let (g, c) = (sweep("G_L"), sweep("C_L^D0"));
    assert!(g > 1.0, "G_L end amplitude ratio {g}");
    assert!(c < g, "C_L^D0 {c} vs G_L {g}");
}

#[test]
fn regression_a_filtered_d_term_does_not_depend_on_the_time_step() {
    // C_H with a 1000 rad/s D filter: the sampled N s/(s + N) had a low-frequency gain of
    // Nh/(1 − e^{−Nh}) (×1.58 at 1 kHz), so the 1° step rose in 0.170 s at dt = 1 ms and
    // 0.215 s at 10 µs. Now the rise time is the same at both, and close to pure D's.
    let (_, axes) = pitch();
    let (_, g, law) = design("C_H");
    let LawGains::Cascade { k_r, kp, ki, kd, .. } = law else { unreachable!() };
    let sc = Scenario::Step { axes: vec![1], amplitude: 1f64.to_radians(), t0: 0.0 };
    let rise = |n: Option<f64>, dt: f64| {
        let law = LawGains::Cascade { k_r, kp, ki, kd, n, feedforward: false };
        let r = simulate(&axes, law, &sc, &SimOptions { duration: 1.5, dt, ..Default::default() }).unwrap();
        r.axes[1].rise_time_s.unwrap()
    };
    let (coarse, fine, pure) = (rise(Some(1000.0), 1e-3), rise(Some(1000.0), 1e-5), rise(None, 1e-5));
    eprintln!("rise: {coarse:.4} s at 1 ms, {fine:.4} s at 10 µs, pure D {pure:.4} s (gains {g:?})");
    assert!((coarse - fine).abs() < 0.01 * fine, "{coarse} vs {fine}");
    assert!((fine - pure).abs() < 0.03 * pure, "{fine} vs {pure}");
}

/// Regression (issue 20, item 7): a reference edge enters the reference filter at the step it
/// falls on, on every edge. The last Runge–Kutta stage of the step before an edge sampled the
/// reference at the step's end, and where rounding put `t + h` at or past the edge, a sixth of
/// the jump entered a step early; elsewhere it did not.
#[test]
fn regression_a_reference_edge_enters_the_filter_at_its_own_step() {
    let h = 1e-3;
    // The filtered reference after an edge, from the edge's own step on.
    let trace = |t0: f64| {
        let r = run("C_H", Scenario::Step { axes: vec![1], amplitude: 5f64.to_radians(), t0 }, t0 + 0.4);
        let k = (t0 / h - 1e-6).ceil() as usize;
        assert!(r.samples[..=k].iter().all(|s| s.filtered[1] == 0.0), "t0 = {t0}: the edge entered before step {k}");
        r.samples[k..k + 300].iter().map(|s| s.filtered[1]).collect::<Vec<f64>>()
    };
    let first = trace(0.1);
    for t0 in [0.3, 0.7, 1.1, 0.2 + 0.1, 0.6, 0.9] {
        let worst = trace(t0).iter().zip(&first).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-12, "t0 = {t0}: the filtered reference differs from t0 = 0.1's by {worst:e} rad");
    }
}

/// Regression (issue 20, item 7): a sweep ends at zero, at its last zero crossing, instead of
/// jumping back to 0 from wherever its sine was (the default sweep ended on a 4.9° step).
#[test]
fn regression_a_sweep_ends_at_zero_without_a_jump() {
    let amp = 5f64.to_radians();
    let r = run("C_H", Scenario::Sweep { axes: vec![1], amplitude: amp, w1: 1.0, w2: 30.0, length: 8.0, t0: 0.1 }, 9.0);
    let jump = r.samples.windows(2).map(|p| (p[1].reference[1] - p[0].reference[1]).abs()).fold(0.0, f64::max);
    // At 30 rad/s and 1 ms a sample moves the sine by at most 3 % of its amplitude.
    assert!(jump < 0.035 * amp, "the reference jumps by {}°", jump.to_degrees());
    assert_eq!(r.samples.last().unwrap().reference[1], 0.0);
}

/// Issue 20, item 7: through 90° of pitch the Euler-angle figures flip; the geodesic tracking
/// error does not. Below 90° the two agree (one axis moves); through it, roll and yaw read the
/// flip (tens of degrees of RMS for a pitch-only rotation), the SO(3) error does not.
#[test]
fn the_geodesic_tracking_error_is_reported_beside_the_euler_figures() {
    let rot =
        |deg: f64| run("C_H", Scenario::Rotation { axis: [0.0, 1.0, 0.0], angle: deg.to_radians(), t0: 0.1 }, 4.0);
    let small = rot(30.0);
    eprintln!("30°: pitch RMS {}°, tracking RMS {}°", small.axes[1].rms_error_deg, small.tracking_rms_deg);
    assert!((small.tracking_rms_deg - small.axes[1].rms_error_deg).abs() < 0.02 * small.axes[1].rms_error_deg);
    let big = rot(120.0);
    let flip = big.axes[0].rms_error_deg.max(big.axes[2].rms_error_deg);
    eprintln!("120°: roll/yaw RMS {flip}°, tracking RMS {}°", big.tracking_rms_deg);
    assert!(flip > 20.0, "no Euler flip to compare with: roll/yaw RMS {flip}°");
    // The geodesic error of a pitch-only rotation is the 30° case's, scaled by the angle.
    assert!(big.tracking_rms_deg < 4.5 * small.tracking_rms_deg, "tracking RMS {}°", big.tracking_rms_deg);
}
