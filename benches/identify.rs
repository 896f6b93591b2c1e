//! `tune identify`'s numerics on 120 s of 1 kHz closed-loop data: resampling, the composite
//! spectra and the fit over every candidate order.

#[path = "../tests/it/common/flight.rs"]
#[allow(dead_code)]
mod flight;

use attune::ident::{identify, uniform, IdentifyOptions};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn bench_identify(c: &mut Criterion) {
    let mut f = flight::Flight::reference();
    f.duration = 125.0;
    f.chirp.3 = 95.0;
    let (u, y, r) = f.fly();
    let mut g = c.benchmark_group("identify");
    g.sample_size(10);
    g.bench_function("resample_120s_1khz", |b| b.iter(|| black_box(uniform(&u, &y, Some(&r), 2.0, 122.0).unwrap())));
    let (sig, _) = uniform(&u, &y, Some(&r), 2.0, 122.0).unwrap();
    g.bench_function("identify_120s_1khz", |b| {
        b.iter(|| black_box(identify(&sig, &IdentifyOptions::default()).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench_identify);
criterion_main!(benches);
