//! One tune per (architecture, requirement) on the reference pitch model, default multi-start
//! (8 starts, both cores), and one analysis of published gains.

use attune::arch::{Arch, ControlLaw, Gains};
use attune::autopilot::{Included, Profile, ProfileSpec};
use attune::spec::Axis;
use attune::spec::{Model, Requirement};
use attune::tuning::{analyze, tune, Problem, TuneOptions};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn problem(arch: Arch, req: &str) -> Problem {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/data/pitch.toml")).unwrap();
    let plant = Model::parse(&text).unwrap().lti().unwrap().to_plant().unwrap();
    let r = Requirement::builtin(req).unwrap();
    Problem::new(plant, ControlLaw::new(arch), r.ws, r.wr, attune::tuning::DEFAULT_PADE).unwrap()
}

fn bench_tune(c: &mut Criterion) {
    let mut g = c.benchmark_group("tune");
    g.sample_size(20);
    for (arch, req) in [(Arch::Cascade, "hbw"), (Arch::Cascade, "lbw"), (Arch::Pi, "hbw"), (Arch::Pi, "lbw")] {
        let p = problem(arch, req);
        g.bench_function(format!("{}_{req}", arch.name()), |b| {
            b.iter(|| black_box(tune(&p, &TuneOptions::default()).unwrap().analysis.js))
        });
    }
    let p = problem(Arch::Cascade, "lbw");
    let mut o = TuneOptions::default();
    o.fixed[2] = Some(0.0);
    g.bench_function("cascade_lbw_kd0", |b| b.iter(|| black_box(tune(&p, &o).unwrap().analysis.js)));
    let gains = Gains::new(Arch::Cascade, [0.142, 0.287, 0.00263, 12.5]).unwrap();
    let p = problem(Arch::Cascade, "hbw");
    g.bench_function("analyze_c_h", |b| b.iter(|| black_box(analyze(&p, &gains).unwrap().js)));
    // The loop as each autopilot samples it (PX4: two rates, two latencies; ArduPilot: one).
    for spec in ["px4@1.15", "ardupilot@4.5"] {
        let prof = Profile::new(ProfileSpec::parse(spec).unwrap(), Axis::Pitch);
        let lm = prof.loop_model(Included::default()).unwrap();
        let g4 = [0.05, 0.7, 0.0034, 8.0];
        g.bench_function(format!("sampled_{}", spec.replace(['@', '.'], "_")), |b| {
            b.iter(|| black_box(lm.sampling.evaluate(&p.plant, &g4, &p.ws, &p.wr).unwrap().jr))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_tune);
criterion_main!(benches);
