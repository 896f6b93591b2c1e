//! Robust tuning of the reference pitch model over its 9-member family (±20 % gain × ±50 %
//! delay at 3 points each, `data/pitch-uncertain.toml`), default multi-start (8 starts, both
//! cores), including the 121-member dense re-check.

use attune::arch::{Arch, ControlLaw};
use attune::spec::{Model, Requirement};
use attune::tuning::family::Family;
use attune::tuning::robust::tune_robust;
use attune::tuning::{Loop, Setup, TuneOptions, DEFAULT_PADE};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn bench_robust(c: &mut Criterion) {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/data/pitch-uncertain.toml")).unwrap();
    let model = Model::parse(&text).unwrap();
    let plant = model.lti().unwrap().to_plant().unwrap();
    let unc = model.uncertainty.clone().unwrap();
    let bases = vec![("pitch-uncertain.toml".to_string(), plant)];
    let mut g = c.benchmark_group("robust");
    g.sample_size(10);
    for (arch, req) in [(Arch::Cascade, "lbw"), (Arch::Cascade, "hbw"), (Arch::Pi, "lbw")] {
        let r = Requirement::builtin(req).unwrap();
        let family = Family {
            bases: &bases,
            ranges: unc.ranges(),
            setup: Setup::new(bases[0].1.clone(), Loop::Paper(ControlLaw::new(arch)), r.ws, r.wr, DEFAULT_PADE),
        };
        g.bench_function(format!("{}_{req}_9_members", arch.name()), |b| {
            b.iter(|| black_box(tune_robust(&family, &TuneOptions::default()).unwrap().worst_js))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_robust);
criterion_main!(benches);
