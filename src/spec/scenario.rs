//! Scenario files (`tune simulate --scenario FILE`): a `[scenario]` table into a
//! [`Scenario`], with the keys checked and named.

use super::parse_toml;
use crate::sim::scenario::{build, Options, Scenario};
use crate::SpecError;
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Doc {
    scenario: ScenarioDoc,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioDoc {
    kind: String,
    amplitude_deg: Option<f64>,
    axes: Option<Vec<String>>,
    half_period: Option<f64>,
    w1: Option<f64>,
    w2: Option<f64>,
    length: Option<f64>,
    axis: Option<[f64; 3]>,
    angle_deg: Option<f64>,
    start: Option<f64>,
    duration: Option<f64>,
}

/// A scenario and, optionally, the simulation length it asks for.
pub fn parse_scenario(text: &str) -> std::result::Result<(Scenario, Option<f64>), crate::SpecError> {
    let d: Doc = parse_toml(text)?;
    let s = d.scenario;
    let axes = match &s.axes {
        None => vec![1],
        Some(v) => v
            .iter()
            .map(|a| match a.as_str() {
                "roll" => Ok(0),
                "pitch" => Ok(1),
                "yaw" => Ok(2),
                other => Err(SpecError::new("scenario.axes", format!("unknown axis `{other}`"))),
            })
            .collect::<std::result::Result<_, _>>()?,
    };
    let opts = Options {
        kind: s.kind.clone(),
        amplitude_deg: s.amplitude_deg,
        axes,
        half_period: s.half_period,
        w1: s.w1,
        w2: s.w2,
        length: s.length,
        axis: s.axis,
        angle_deg: s.angle_deg,
        start: s.start,
    };
    let sc = build(&opts).map_err(|e| SpecError::new("scenario", e.to_string()))?;
    if let Some(t) = s.duration {
        if !(t > 0.0 && t.is_finite()) {
            return Err(SpecError::new("scenario.duration", format!("{t} s must be > 0")));
        }
    }
    Ok((sc, s.duration))
}
