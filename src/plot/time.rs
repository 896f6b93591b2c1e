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
