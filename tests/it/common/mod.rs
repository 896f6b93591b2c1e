//! Shared helpers for the integration tests.
#![allow(dead_code)]

pub mod dataflash_writer;
pub mod dd;
pub mod flight;
pub mod ulog_writer;

use attune::lti::StateSpace;
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};

/// Writes the real 2×2 modal block of the pole pair with damping `zeta` and natural frequency
/// `w` at rows and columns `k`, `k + 1` of `a`.
pub fn set_mode(a: &mut DMatrix<f64>, k: usize, zeta: f64, w: f64) {
    let (re, im) = (-zeta * w, w * (1.0 - zeta * zeta).sqrt());
    a[(k, k)] = re;
    a[(k + 1, k + 1)] = re;
    a[(k, k + 1)] = im;
    a[(k + 1, k)] = -im;
}

/// A random stable model: modal blocks (damping `zmin`–0.9, frequencies 0.1–100 rad/s) in random
/// well-conditioned coordinates, random B, C and, when `with_d`, D.
pub fn random_stable(n: usize, m: usize, p: usize, zmin: f64, with_d: bool, seed: u64) -> StateSpace {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut a = DMatrix::zeros(n, n);
    let mut k = 0;
    while k < n {
        let w = 10f64.powf(rng.random_range(-1.0..2.0));
        if k + 1 < n && rng.random_bool(0.7) {
            let z: f64 = 10f64.powf(rng.random_range(zmin.log10()..0.9f64.log10()));
            set_mode(&mut a, k, z, w);
            k += 2;
        } else {
            a[(k, k)] = -w;
            k += 1;
        }
    }
    let t = random_transform(n, 0.3, &mut rng);
    let ti = t.clone().try_inverse().unwrap();
    let a = &t * a * &ti;
    let b = DMatrix::from_fn(n, m, |_, _| rng.random::<f64>() - 0.5);
    let c = DMatrix::from_fn(p, n, |_, _| rng.random::<f64>() - 0.5);
    let d = if with_d { DMatrix::from_fn(p, m, |_, _| rng.random::<f64>() - 0.5) } else { DMatrix::zeros(p, m) };
    StateSpace::new(a, b, c, d).unwrap()
}

/// `I + spread·(U − ½)`: a random, well-conditioned change of coordinates.
pub fn random_transform(n: usize, spread: f64, rng: &mut impl Rng) -> DMatrix<f64> {
    DMatrix::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.0 } + spread * (rng.random::<f64>() - 0.5))
}

/// The `tune` binary.
pub fn tune() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("tune").unwrap()
}

/// Runs `tune ARGS --format json`: the exit status and the parsed report (panics, showing
/// stderr, when stdout is not JSON).
pub fn tune_json(args: &[&str]) -> (Option<i32>, serde_json::Value) {
    let out = tune().args(args).args(["--format", "json"]).output().unwrap();
    let v =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)));
    (out.status.code(), v)
}

/// The peak of `val` over `lo..hi` rad/s: a 1500-point log grid, each local maximum refined by
/// golden-section search between its neighbours (60 steps). An evaluation independent of the
/// library's, for tests that check a reported figure.
pub fn refined_peak(val: impl Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    let n = 1500;
    let grid: Vec<f64> = (0..n).map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64)).collect();
    let vals: Vec<f64> = grid.iter().map(|&w| val(w)).collect();
    let mut best = vals.iter().cloned().fold(0.0, f64::max);
    for k in 1..n - 1 {
        if vals[k] >= vals[k - 1] && vals[k] >= vals[k + 1] {
            let (mut a, mut b) = (grid[k - 1], grid[k + 1]);
            let phi = 0.5 * (5f64.sqrt() - 1.0);
            for _ in 0..60 {
                let (c, d) = (b - phi * (b - a), a + phi * (b - a));
                if val(c) > val(d) {
                    b = d;
                } else {
                    a = c;
                }
            }
            best = best.max(val(0.5 * (a + b)));
        }
    }
    best
}
