//! Sweep figures: the bandwidth trade-off across requirement sets.

use super::{Curve, Figure, Panel, BOUND};
use crate::sweep::Row;
use std::collections::BTreeMap;

/// Series label of a row: architecture, fix set, and the grid values other than `drb`.
fn group(r: &Row) -> String {
    let others: Vec<String> = r
        .key
        .rsplit('|')
        .next()
        .unwrap_or("")
        .split(';')
        .filter(|kv| !kv.is_empty() && !kv.starts_with("sensitivity.drb="))
        .map(|kv| kv.replace("sensitivity.", "").replace("control.", "wr_"))
        .collect();
    let mut s = r.arch.clone();
    if r.fix != "none" {
        s += &format!(" {}", r.fix);
    }
    if !others.is_empty() {
        s += &format!(" {}", others.join(" "));
    }
    if !r.key.contains("sensitivity.drb=") {
        s += &format!(" {}", r.requirement);
    }
    s
}

fn series(rows: &[Row], y: impl Fn(&Row) -> Option<f64>) -> Vec<(String, Vec<(f64, f64)>)> {
    let mut g: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for r in rows {
        if let Some(v) = y(r) {
            if r.requested_drb_rad_s.is_finite() {
                g.entry(group(r)).or_default().push((r.requested_drb_rad_s, v));
            }
        }
    }
    g.into_iter()
        .map(|(k, mut v)| {
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            (k, v)
        })
        .collect()
}

fn x_range(rows: &[Row]) -> (f64, f64) {
    let xs: Vec<f64> = rows.iter().map(|r| r.requested_drb_rad_s).filter(|x| x.is_finite()).collect();
    let lo = xs.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || !(hi > lo) {
        let c = if lo.is_finite() { lo } else { 1.0 };
        return (c * 0.8, c * 1.25);
    }
    let pad = 0.04 * (hi - lo);
    ((lo - pad).max(0.0), hi + pad)
}

/// Achieved ω_DRB against the requested one, per series, with the line ω_DRB = requested.
pub fn achieved_drb(rows: &[Row]) -> Figure {
    let mut p = Panel { y_label: "achieved ω_DRB (rad/s)".into(), ..Default::default() };
    for (i, (label, pts)) in series(rows, |r| if r.feasible { r.drb_rad_s } else { None }).into_iter().enumerate() {
        p.curves.push(Curve { label: label.clone(), points: pts.clone(), dashed: false, color: i, markers: false });
        p.curves.push(Curve { label: String::new(), points: pts, dashed: false, color: i, markers: true });
    }
    let (x0, x1) = x_range(rows);
    p.curves.push(Curve {
        label: "achieved = requested".into(),
        points: vec![(x0, x0), (x1, x1)],
        dashed: true,
        color: BOUND,
        markers: false,
    });
    Figure {
        title: "Disturbance-rejection bandwidth: achieved vs requested".into(),
        x_label: "requested ω_DRB (rad/s)".into(),
        log_x: false,
        x_range: (x0, x1),
        panels: vec![p],
    }
}

/// `J_S` against the requested ω_DRB, with `J_S = 1` (where the requirement stops being met).
pub fn js_frontier(rows: &[Row]) -> Figure {
    let mut p = Panel { y_label: "J_S = ‖W_S S‖∞".into(), ..Default::default() };
    for (i, (label, pts)) in series(rows, |r| if r.feasible { r.js } else { None }).into_iter().enumerate() {
        p.curves.push(Curve { label: label.clone(), points: pts.clone(), dashed: false, color: i, markers: false });
        p.curves.push(Curve { label: String::new(), points: pts, dashed: false, color: i, markers: true });
    }
    p.hlines.push((1.0, "J_S = 1: met below".into()));
    let (x0, x1) = x_range(rows);
    Figure {
        title: "Performance cost vs requested bandwidth (feasible designs, J_R ≤ 1)".into(),
        x_label: "requested ω_DRB (rad/s)".into(),
        log_x: false,
        x_range: (x0, x1),
        panels: vec![p],
    }
}
