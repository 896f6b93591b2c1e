//! Time-response figures.

use super::{Curve, Figure, Panel, BOUND};
use crate::response::StepResponse;

/// Responses of the linear loops to a step filtered by `F_θ(s)` (paper Fig 10).
pub fn step(ds: &[(String, &StepResponse)]) -> Figure {
    let mut p = Panel { y_label: "θ / step".into(), ..Default::default() };
    if let Some((_, r)) = ds.first() {
        p.curves.push(Curve {
            label: "filtered reference F_θ".into(),
            points: r.t.iter().copied().zip(r.reference.iter().copied()).collect(),
            dashed: true,
            color: BOUND,
            markers: false,
        });
    }
    for (i, (label, r)) in ds.iter().enumerate() {
        p.curves.push(Curve {
            label: label.clone(),
            points: r.t.iter().copied().zip(r.theta.iter().copied()).collect(),
            dashed: false,
            color: i,
            markers: false,
        });
    }
    p.hlines.push((1.0, String::new()));
    let t_end = ds.first().map_or(1.0, |(_, r)| *r.t.last().unwrap_or(&1.0));
    Figure {
        title: "Response to a filtered step of the angle reference".into(),
        x_label: "t (s)".into(),
        log_x: false,
        x_range: (0.0, t_end),
        panels: vec![p],
    }
}

/// A nonlinear simulation: per axis, the raw reference (dashed), the filtered reference and
/// the attitude (ZYX Euler angles, degrees).
pub fn simulation(r: &crate::sim::SimResult, title: &str) -> Figure {
    let names = ["roll", "pitch", "yaw"];
    let mut panels = Vec::new();
    for i in 0..3 {
        let pick = |f: &dyn Fn(&crate::sim::Sample) -> f64| {
            r.samples.iter().map(|s| (s.t, f(s).to_degrees())).collect::<Vec<_>>()
        };
        let mut p = Panel { y_label: format!("{} (deg)", names[i]), ..Default::default() };
        p.curves.push(Curve {
            label: if i == 0 { "reference".into() } else { String::new() },
            points: pick(&|s| s.reference[i]),
            dashed: true,
            color: BOUND,
            markers: false,
        });
        p.curves.push(Curve {
            label: if i == 0 { "filtered reference (eqs 50–51)".into() } else { String::new() },
            points: pick(&|s| s.filtered[i]),
            dashed: false,
            color: 7,
            markers: false,
        });
        p.curves.push(Curve {
            label: if i == 0 { "attitude".into() } else { String::new() },
            points: pick(&|s| s.attitude[i]),
            dashed: false,
            color: 0,
            markers: false,
        });
        panels.push(p);
    }
    let t_end = r.samples.last().map_or(1.0, |s| s.t);
    Figure { title: title.to_string(), x_label: "t (s)".into(), log_x: false, x_range: (0.0, t_end.max(1e-6)), panels }
}
