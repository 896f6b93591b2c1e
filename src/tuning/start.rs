//! The start points of the synthesis: the requested bandwidth and the heuristic designs the
//! multi-start spreads around (and the optimiser's stability phase searches over).

use super::problem::Problem;
use crate::arch::Arch;

/// Frequency where `|W_S⁻¹(jω)| = −3 dB`, the bandwidth a requirement asks for.
pub fn requested_bandwidth(problem: &Problem) -> f64 {
    let target = crate::weights::db_to_mag(-3.0);
    let f = |w: f64| 1.0 / problem.ws.mag(w) - target;
    let (mut a, mut b) = (problem.ws.p.min(problem.ws.z) * 1e-3, problem.ws.p.max(problem.ws.z) * 1e3);
    if f(a) * f(b) > 0.0 {
        return problem.ws.z;
    }
    for _ in 0..200 {
        let m = (a * b).sqrt();
        if f(m) * f(a) > 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    (a * b).sqrt()
}

/// A heuristic first design: outer bandwidth near the requested ω_DRB, rate loop four times
/// faster, integral actions an octave below their loops.
pub fn nominal_gains(problem: &Problem) -> [f64; 4] {
    heuristic_gains(problem, requested_bandwidth(problem), 4.0)
}

/// The heuristic design of [`nominal_gains`] for an outer bandwidth `wb` (rad/s) and a rate
/// loop `ratio` times faster; the stability phase on measured data searches over both.
pub fn heuristic_gains(problem: &Problem, wb: f64, ratio: f64) -> [f64; 4] {
    let kr = 1.5 * wb;
    let wi = ratio * kr;
    let g = problem.plant.rate_response(wi).norm().max(1e-300);
    let kq = 0.7 / g;
    match problem.law.arch {
        Arch::Cascade => [kq, kq * kr / 2.0, 0.2 * kq / wi, kr],
        Arch::Pi => {
            let ki = wb / 2.0;
            [kq * kr, kq, ki, kq * wi / (5.0 * ki)]
        }
    }
}
