//! The review's figures: the measured and the predicted step, and the noise spectra with the
//! configured filters.

use super::{Curve, Figure, Panel, BOUND};
use crate::review::{Comparison, MeasuredStep, NoiseReport};

/// A filter's gain for the noise figure: its label and (Hz, dB) points.
pub type FilterCurve = (String, Vec<(f64, f64)>);

/// The measured step with its ±2σ band (dashed) and, when there is one, the prediction.
pub fn step(m: &MeasuredStep, predicted: Option<&Comparison>, title: &str) -> Figure {
    let mut p = Panel { y_label: "rate / setpoint step".into(), ..Default::default() };
    let curve = |label: &str, v: Vec<f64>, dashed: bool, color: usize| Curve {
        label: label.into(),
        points: m.t.iter().copied().zip(v).collect(),
        dashed,
        color,
        markers: false,
    };
    p.curves.push(curve("measured (deconvolved from the flight)", m.y.clone(), false, 0));
    let band = |sign: f64| m.y.iter().zip(&m.spread).map(|(y, s)| y + sign * 2.0 * s).collect();
    p.curves.push(curve("measured ± 2σ (jackknife)", band(1.0), true, 0));
    p.curves.push(curve("", band(-1.0), true, 0));
    if let Some(c) = predicted {
        p.curves.push(curve("predicted (the model in the vehicle's loop)", c.predicted.clone(), false, 1));
    }
    p.hlines.push((1.0, String::new()));
    Figure {
        title: title.into(),
        x_label: "t (s)".into(),
        log_x: false,
        x_range: (0.0, m.t.last().copied().unwrap_or(0.5)),
        panels: vec![p],
    }
}

/// The rate's and the D term's spectra (dB), the peaks' lower edge, and the filters' gains (dB)
/// below: `filters` are (label, points (Hz, dB)).
pub fn noise(n: &NoiseReport, filters: &[FilterCurve], title: &str) -> Figure {
    let db = |s: &crate::review::noise::Spectrum| -> Vec<(f64, f64)> {
        s.f_hz.iter().zip(&s.psd).filter(|(f, p)| **f > 0.0 && **p > 0.0).map(|(f, p)| (*f, 10.0 * p.log10())).collect()
    };
    let mut top = Panel { y_label: "PSD (dB of unit²/Hz)".into(), ..Default::default() };
    top.curves.push(Curve {
        label: "rate, as logged".into(),
        points: db(&n.gyro),
        dashed: false,
        color: 0,
        markers: false,
    });
    if let Some(d) = &n.dterm {
        top.curves.push(Curve {
            label: "D term (normalised output)".into(),
            points: db(d),
            dashed: false,
            color: 3,
            markers: false,
        });
    }
    top.vlines.push(super::VLine { x: n.from_hz, label: "peaks from here".into(), color: BOUND });
    for p in &n.gyro_peaks {
        top.points.push(super::Point {
            at: (p.f_hz, 10.0 * p.psd.log10()),
            label: format!("{:.0} Hz", p.f_hz),
            color: 1,
        });
    }
    let mut bottom = Panel { y_label: "filter gain (dB)".into(), ..Default::default() };
    for (i, (label, pts)) in filters.iter().enumerate() {
        bottom.curves.push(Curve {
            label: label.clone(),
            points: pts.clone(),
            dashed: false,
            color: 4 + i,
            markers: false,
        });
    }
    let f_max = n.gyro.f_hz.last().copied().unwrap_or(500.0);
    let mut panels = vec![top];
    if !bottom.curves.is_empty() {
        panels.push(bottom);
    }
    Figure { title: title.into(), x_label: "f (Hz)".into(), log_x: true, x_range: (1.0, f_max), panels }
}
