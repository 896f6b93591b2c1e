use attune::lti::StateSpace;
use attune::norm::{hinf_norm, HinfOptions};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
include!("/tmp/bx/rs.rs");
fn main() {
    let n: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let systems: Vec<_> = (0..8).map(|s| random_stable(n, 1, 1, 100 + s)).collect();
    for _ in 0..20 {
        for s in &systems {
            std::hint::black_box(hinf_norm(s, &HinfOptions::default()).unwrap());
        }
    }
}
