//! A 10 s, three-axis simulation at 1 kHz (issue 6 target: well under 100 ms).

use attune::lti::TransferFunction;
use attune::sim::{simulate, AxisModel, LawGains, Scenario, SimOptions};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn bench_sim(c: &mut Criterion) {
    let rate = TransferFunction::new(vec![9216.69, 23244.8], vec![1.0, 20.8856, 110.458, 860.449]).unwrap();
    let ax = AxisModel { rate, delay: 0.006943 };
    let axes = [ax.clone(), ax.clone(), ax];
    let law = LawGains::Cascade {
        k_r: [12.5; 3],
        kp: [0.142; 3],
        ki: [0.287; 3],
        kd: [0.00263; 3],
        n: None,
        feedforward: false,
    };
    let third = 1.0 / 3f64.sqrt();
    let sc = Scenario::Rotation { axis: [third, third, third], angle: 120f64.to_radians(), t0: 0.1 };
    let opts = SimOptions { duration: 10.0, inertia: Some([0.005, 0.005, 0.009]), ..Default::default() };
    let mut g = c.benchmark_group("sim");
    g.sample_size(20);
    g.bench_function("three_axis_10s_1khz", |b| {
        b.iter(|| black_box(simulate(&axes, law, &sc, &opts).unwrap().final_error_deg))
    });
    g.finish();
}

criterion_group!(benches, bench_sim);
criterion_main!(benches);
