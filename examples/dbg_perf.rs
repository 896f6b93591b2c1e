use attune::lti::StateSpace;
use attune::norm::{hinf_norm, HinfOptions};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
include!("/tmp/bx/rs.rs");
fn main() {
    for &n in &[4usize, 8, 16] {
        for s in 0..8 {
            let sys = random_stable(n, 1, 1, 100 + s);
            let r = hinf_norm(&sys, &HinfOptions::default()).unwrap();
            let t = std::time::Instant::now();
            for _ in 0..200 {
                std::hint::black_box(hinf_norm(&sys, &HinfOptions::default()).unwrap());
            }
            let dt = t.elapsed().as_secs_f64() / 200.0 * 1e6;
            let t = std::time::Instant::now();
            for _ in 0..200 {
                std::hint::black_box(attune::lti::FreqResponse::new(&sys));
            }
            let dfr = t.elapsed().as_secs_f64() / 200.0 * 1e6;
            println!(
                "n={n} seed={s} iters={} evals={} {dt:.1}us (freqresp setup {dfr:.1}us)",
                r.iterations, r.evaluations
            );
        }
    }
}
