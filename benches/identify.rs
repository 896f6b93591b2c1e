//! `tune identify` on 120 s of 1 kHz closed-loop data: the library's resampling and its
//! identification (composite spectra, the fit over every candidate order, the validation), and
//! the whole process on a ULog file of that flight (reading, the same numerics, writing the
//! model), as a user runs it.

#[path = "../tests/it/common/flight.rs"]
#[allow(dead_code)]
mod flight;
#[path = "../tests/it/common/ulog_writer.rs"]
#[allow(dead_code)]
mod ulog_writer;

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
    let dir = tempfile::tempdir().unwrap();
    let (log, model) = (dir.path().join("flight.ulg"), dir.path().join("pitch.toml"));
    std::fs::write(&log, ulog_writer::px4_log(1, &u, &y, &r)).unwrap();
    g.bench_function("process_ulog_120s_1khz", |b| {
        b.iter(|| {
            let out = std::process::Command::new(env!("CARGO_BIN_EXE_tune"))
                .arg("identify")
                .arg(&log)
                .args(["--axis", "pitch", "-o"])
                .arg(&model)
                .output()
                .unwrap();
            assert!(out.status.code() == Some(0) || out.status.code() == Some(4), "{out:?}");
        })
    });
    g.finish();
}

criterion_group!(benches, bench_identify);
criterion_main!(benches);
