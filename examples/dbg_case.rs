use attune::norm::{hinf_norm, HinfOptions};
use attune::spec::Model;
fn main() {
    let name = std::env::args().nth(1).unwrap();
    let text = std::fs::read_to_string(format!("tests/data/hinf/{name}.toml")).unwrap();
    let sys = Model::parse(&text).unwrap().lti.to_ss();
    let r = hinf_norm(&sys, &HinfOptions::default()).unwrap();
    println!("{:.17e} {:?} iters {} evals {}", r.value, r.peak_rad_s, r.iterations, r.evaluations);
    let p = sys.poles().unwrap();
    for z in p {
        if z.im >= 0.0 {
            println!("pole {:.6e} {:.12e}", z.re, z.im);
        }
    }
}
