//! Frequency-response figures: sensitivity (Fig 8), complementary sensitivity (Fig 9),
//! control sensitivity, and the loop gain with its margins.

use super::{Curve, Figure, Panel, Point, VLine, BOUND};
use crate::fmt_num;
use crate::metrics::Metrics;
use crate::response::FrequencyCurves;
use crate::weights::{mag_to_db, Weight};

/// One design on a figure.
pub struct Design<'a> {
    /// Legend entry.
    pub label: String,
    /// Its loops on a grid.
    pub curves: &'a FrequencyCurves,
    /// Its figures of merit.
    pub metrics: &'a Metrics,
}

fn db_curve(label: &str, w: &[f64], vals: impl Iterator<Item = f64>, color: usize) -> Curve {
    Curve {
        label: label.to_string(),
        points: w.iter().copied().zip(vals.map(mag_to_db)).collect(),
        dashed: false,
        color,
        markers: false,
    }
}

fn range(ds: &[Design]) -> (f64, f64) {
    let w = &ds[0].curves.omega;
    (w[0], w[w.len() - 1])
}

fn clamp_floor(p: &mut Panel, floor: f64) {
    let top = p
        .curves
        .iter()
        .flat_map(|c| c.points.iter().map(|q| q.1))
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let lo = p
        .curves
        .iter()
        .flat_map(|c| c.points.iter().map(|q| q.1))
        .filter(|v| v.is_finite())
        .fold(f64::INFINITY, f64::min);
    let lo = lo.max(floor);
    let span = (top - lo).max(1.0);
    p.y_range = Some((lo - 0.05 * span, top + 0.1 * span));
}

/// |S(jω)| with the bound |W_S⁻¹(jω)|, marking ω_DRB and the peak (paper Fig 8).
pub fn sensitivity(ds: &[Design], ws: Option<&Weight>) -> Figure {
    let mut p = Panel { y_label: "|S| (dB)".into(), ..Default::default() };
    for (i, d) in ds.iter().enumerate() {
        let m = d.metrics;
        let drb = m.drb_rad_s.map_or("none".to_string(), |w| format!("{} rad/s", fmt_num(w, 3)));
        let label =
            format!("{}: ω_DRB {drb}, peak {} dB at {} rad/s", d.label, fmt_num(m.drp_db, 3), fmt_num(m.drp_rad_s, 3));
        p.curves.push(db_curve(&label, &d.curves.omega, d.curves.sens.iter().map(|z| z.norm()), i));
        if let Some(w) = m.drb_rad_s {
            p.vlines.push(VLine { x: w, label: String::new(), color: i });
        }
        p.points.push(Point { at: (m.drp_rad_s, m.drp_db), label: String::new(), color: i });
    }
    if let Some(ws) = ws {
        let w = &ds[0].curves.omega;
        p.curves.push(Curve {
            label: "bound |W_S⁻¹|".into(),
            points: w.iter().map(|&x| (x, mag_to_db(1.0 / ws.mag(x)))).collect(),
            dashed: true,
            color: BOUND,
            markers: false,
        });
    }
    p.hlines.push((-3.0, "−3 dB".into()));
    clamp_floor(&mut p, -60.0);
    Figure {
        title: "Sensitivity S (output disturbance on the angle → angle)".into(),
        x_label: "ω (rad/s)".into(),
        log_x: true,
        x_range: range(ds),
        panels: vec![p],
    }
}

/// Unwrapped phase in degrees.
fn unwrapped_phase(vals: &[crate::linalg::C64]) -> Vec<f64> {
    crate::lti::frd::unwrapped_phase(vals).into_iter().map(f64::to_degrees).collect()
}

/// |T(jω)| and its phase, marking ω_T (paper Fig 9).
pub fn complementary(ds: &[Design]) -> Figure {
    let mut mag = Panel { y_label: "|T| (dB)".into(), ..Default::default() };
    let mut ph = Panel { y_label: "phase of T (deg)".into(), ..Default::default() };
    for (i, d) in ds.iter().enumerate() {
        let wt = d.metrics.omega_t_rad_s.map_or("none".to_string(), |w| format!("{} rad/s", fmt_num(w, 3)));
        mag.curves.push(db_curve(
            &format!("{}: ω_T {wt}", d.label),
            &d.curves.omega,
            d.curves.comp.iter().map(|z| z.norm()),
            i,
        ));
        if let Some(w) = d.metrics.omega_t_rad_s {
            mag.vlines.push(VLine { x: w, label: String::new(), color: i });
        }
        let phase = unwrapped_phase(&d.curves.comp);
        ph.curves.push(Curve {
            label: String::new(),
            points: d.curves.omega.iter().copied().zip(phase).collect(),
            dashed: false,
            color: i,
            markers: false,
        });
    }
    mag.hlines.push((-3.0, "−3 dB".into()));
    clamp_floor(&mut mag, -60.0);
    clamp_floor(&mut ph, -720.0);
    Figure {
        title: "Complementary sensitivity T (filtered reference → angle)".into(),
        x_label: "ω (rad/s)".into(),
        log_x: true,
        x_range: range(ds),
        panels: vec![mag, ph],
    }
}

/// |R(jω)| with the bound |W_R⁻¹(jω)|.
pub fn control(ds: &[Design], wr: Option<&Weight>) -> Figure {
    let mut p = Panel { y_label: "|R| (dB)".into(), ..Default::default() };
    for (i, d) in ds.iter().enumerate() {
        p.curves.push(db_curve(&d.label, &d.curves.omega, d.curves.ctrl.iter().map(|z| z.norm()), i));
    }
    if let Some(wr) = wr {
        let w = &ds[0].curves.omega;
        p.curves.push(Curve {
            label: "bound |W_R⁻¹|".into(),
            points: w.iter().map(|&x| (x, mag_to_db(1.0 / wr.mag(x)))).collect(),
            dashed: true,
            color: BOUND,
            markers: false,
        });
    }
    clamp_floor(&mut p, -80.0);
    // The bound rises steeply at low frequency; keep the designs in view.
    let top = ds
        .iter()
        .flat_map(|d| d.curves.ctrl.iter().map(|z| mag_to_db(z.norm())))
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    if let Some((lo, _)) = p.y_range {
        p.y_range = Some((lo, top + 20.0));
    }
    Figure {
        title: "Control sensitivity R (output disturbance on the angle → moment)".into(),
        x_label: "ω (rad/s)".into(),
        log_x: true,
        x_range: range(ds),
        panels: vec![p],
    }
}

/// The loop gain broken at the angle output, with gain and phase margins marked.
pub fn loop_gain(ds: &[Design]) -> Figure {
    let mut mag = Panel { y_label: "|L| (dB)".into(), ..Default::default() };
    let mut ph = Panel { y_label: "phase of L (deg)".into(), ..Default::default() };
    for (i, d) in ds.iter().enumerate() {
        let m = d.metrics;
        let gm = match (m.gain_margin_db, m.gain_margin_rad_s) {
            (Some(g), Some(w)) => format!("GM {} dB at {} rad/s", fmt_num(g, 3), fmt_num(w, 3)),
            _ => "GM ∞".to_string(),
        };
        let pm = match (m.phase_margin_deg, m.phase_margin_rad_s) {
            (Some(p), Some(w)) => format!("PM {}° at {} rad/s", fmt_num(p, 3), fmt_num(w, 3)),
            _ => "PM ∞".to_string(),
        };
        mag.curves.push(db_curve(
            &format!("{}: {gm}, {pm}", d.label),
            &d.curves.omega,
            d.curves.open.iter().map(|z| z.norm()),
            i,
        ));
        let phase = unwrapped_phase(&d.curves.open);
        ph.curves.push(Curve {
            label: String::new(),
            points: d.curves.omega.iter().copied().zip(phase.iter().copied()).collect(),
            dashed: false,
            color: i,
            markers: false,
        });
        if let (Some(g), Some(w)) = (m.gain_margin_db, m.gain_margin_rad_s) {
            mag.points.push(Point { at: (w, -g), label: String::new(), color: i });
            mag.vlines.push(VLine { x: w, label: String::new(), color: i });
        }
        if let Some(w) = m.phase_margin_rad_s {
            // The phase at the gain crossover is PM − 180° (mod 360°); draw it on the unwrapped curve.
            let k = d.curves.omega.partition_point(|&x| x < w).min(d.curves.omega.len() - 1);
            ph.points.push(Point { at: (w, phase[k]), label: String::new(), color: i });
        }
    }
    mag.hlines.push((0.0, "0 dB".into()));
    ph.hlines.push((-180.0, "−180°".into()));
    clamp_floor(&mut mag, -80.0);
    clamp_floor(&mut ph, -900.0);
    Figure {
        title: "Loop gain L (broken at the angle output), with margins".into(),
        x_label: "ω (rad/s)".into(),
        log_x: true,
        x_range: range(ds),
        panels: vec![mag, ph],
    }
}
