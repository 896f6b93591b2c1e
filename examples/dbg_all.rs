use attune::norm::{hinf_norm, HinfOptions};
use attune::spec::Model;
fn main() {
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string("tests/data/hinf/manifest.json").unwrap()).unwrap();
    for c in m.as_array().unwrap() {
        let name = c["name"].as_str().unwrap();
        let text = std::fs::read_to_string(format!("tests/data/hinf/{name}.toml")).unwrap();
        let sys = Model::parse(&text).unwrap().lti.to_ss();
        let r = hinf_norm(&sys, &HinfOptions::default()).unwrap();
        println!(
            "{name} {:.17e} {} {:.17e} {}",
            r.value,
            r.peak_rad_s.map_or("inf".into(), |w| format!("{w:.17e}")),
            c["hinf"].as_f64().unwrap(),
            c["peak_rad_s"].as_f64().map_or("inf".into(), |w| format!("{w:.17e}"))
        );
    }
}
