//! Sweep throughput: 40 single-axis cascade cases (ω_DRB 2–11.75 rad/s × K_HF 3, 6 dB) on the
//! reference pitch model, as `tune sweep` runs them (8 starts per case, one case per task), on
//! one and on two threads. 1 000 cases take 25× the reported time.

use attune::arch::Arch;
use attune::spec::{Model, Requirement};
use attune::sweep::{cases, parse_fix_set, parse_grid, run_case, SweepOptions};
use attune::tuning::{TuneOptions, DEFAULT_PADE};
use criterion::{criterion_group, criterion_main, Criterion};
use rayon::prelude::*;
use std::hint::black_box;

fn bench_sweep(c: &mut Criterion) {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/data/pitch.toml")).unwrap();
    let plant = Model::parse(&text).unwrap().lti().unwrap().to_plant().unwrap();
    let grid = [parse_grid("drb=2:11.75:0.5").unwrap(), parse_grid("hf_db=3,6").unwrap()];
    let all =
        cases(&[Arch::Cascade], &[parse_fix_set("none").unwrap()], &[Requirement::builtin("lbw").unwrap()], &grid)
            .unwrap();
    assert_eq!(all.len(), 40);
    let opts = SweepOptions { tune: TuneOptions::default(), pade: DEFAULT_PADE, deriv_filter: None, autopilot: None };
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        g.bench_function(format!("40_cases_{threads}_threads"), |b| {
            b.iter(|| {
                pool.install(|| {
                    let met = all.par_iter().filter(|case| run_case(&plant, case, &opts).met).count();
                    black_box(met)
                })
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_sweep);
criterion_main!(benches);
