//! H∞ norm timing at n = 4 … 64 (SISO) and 4×4 at n = 64, and the parse-and-norm path of one
//! `[ss]` file at n = 8 and 16 (`hinf_file`; the whole-process comparison with AB13DD over a
//! 400-model corpus is `benches/norm_vs_ab13dd.py`).
//!
//! Reference point (issue 2): SLICOT AB13DD through slycot 0.7.1, in-process loop, on this
//! machine: about 120–220 µs per norm at n = 8 and 350–850 µs at n = 16.

use attune::lti::StateSpace;
use attune::norm::{hinf_norm, HinfOptions};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use std::hint::black_box;

/// A random stable model: modal blocks (damping 0.02–0.7, frequencies 0.1–100 rad/s) in random
/// well-conditioned coordinates, random B, C, D = 0.
fn random_stable(n: usize, m: usize, p: usize, seed: u64) -> StateSpace {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut a = DMatrix::zeros(n, n);
    let mut k = 0;
    while k < n {
        let w = 10f64.powf(rng.random_range(-1.0..2.0));
        if k + 1 < n && rng.random_bool(0.7) {
            let z: f64 = rng.random_range(0.02..0.7);
            let (re, im) = (-z * w, w * (1.0 - z * z).sqrt());
            a[(k, k)] = re;
            a[(k + 1, k + 1)] = re;
            a[(k, k + 1)] = im;
            a[(k + 1, k)] = -im;
            k += 2;
        } else {
            a[(k, k)] = -w;
            k += 1;
        }
    }
    let t = DMatrix::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.0 } + 0.3 * (rng.random::<f64>() - 0.5));
    let ti = t.clone().try_inverse().unwrap();
    let a = &t * a * &ti;
    let b = DMatrix::from_fn(n, m, |_, _| rng.random::<f64>() - 0.5);
    let c = DMatrix::from_fn(p, n, |_, _| rng.random::<f64>() - 0.5);
    StateSpace::new(a, b, c, DMatrix::zeros(p, m)).unwrap()
}

fn bench_hinf(c: &mut Criterion) {
    let mut group = c.benchmark_group("hinf");
    let opts = HinfOptions::default();
    for &(n, m) in &[(4usize, 1usize), (8, 1), (16, 1), (32, 1), (64, 1), (64, 4)] {
        let systems: Vec<StateSpace> = (0..8).map(|s| random_stable(n, m, m, 100 + s)).collect();
        let id = if m == 1 { format!("siso_n{n}") } else { format!("mimo{m}x{m}_n{n}") };
        group.bench_with_input(BenchmarkId::from_parameter(id), &systems, |bch, systems| {
            let mut i = 0;
            bch.iter(|| {
                i = (i + 1) % systems.len();
                black_box(hinf_norm(black_box(&systems[i]), &opts).unwrap().value)
            })
        });
    }
    group.finish();
}

/// The model as an `[ss]` model file, every number with 17 significant digits.
fn ss_file(sys: &StateSpace) -> String {
    let rows = |m: &DMatrix<f64>| {
        let r: Vec<String> = (0..m.nrows())
            .map(|i| {
                format!("[{}]", (0..m.ncols()).map(|j| format!("{:.16e}", m[(i, j)])).collect::<Vec<_>>().join(", "))
            })
            .collect();
        format!("[{}]", r.join(", "))
    };
    format!("[ss]\na = {}\nb = {}\nc = {}\nd = {}\n", rows(sys.a()), rows(sys.b()), rows(sys.c()), rows(sys.d()))
}

/// What `tune norm` does per file once it has the text: parse, check, realise, norm (the
/// whole-process comparison with AB13DD is `benches/norm_vs_ab13dd.py`).
fn bench_file(c: &mut Criterion) {
    let mut group = c.benchmark_group("hinf_file");
    let opts = HinfOptions::default();
    for n in [8usize, 16] {
        let files: Vec<String> = (0..8).map(|s| ss_file(&random_stable(n, 1, 1, 100 + s))).collect();
        group.bench_with_input(BenchmarkId::from_parameter(format!("parse_and_norm_n{n}")), &files, |bch, files| {
            let mut i = 0;
            bch.iter(|| {
                i = (i + 1) % files.len();
                let model = attune::spec::Model::parse(black_box(&files[i])).unwrap();
                let sys = model.lti().unwrap().to_ss();
                black_box(hinf_norm(&sys, &opts).unwrap().value)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_hinf, bench_file);
criterion_main!(benches);
