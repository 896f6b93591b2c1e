//! Figures of `tune identify`: the measured response with the fitted model and the coherence
//! (the paper's Fig 6), and the held-out time response (its Fig 7).

use super::{Curve, Figure, Panel, VLine};
use crate::ident::Identification;
use crate::lti::frd::unwrapped_phase;

fn band_lines(id: &Identification) -> Vec<VLine> {
    id.band
        .map(|(lo, hi)| {
            vec![VLine { x: lo, label: "band".into(), color: 2 }, VLine { x: hi, label: "band".into(), color: 2 }]
        })
        .unwrap_or_default()
}

/// Magnitude, phase and coherence of the measured response, the model over them, the band
/// between two markers.
pub fn bode(id: &Identification, title: &str) -> Figure {
    let mut w: Vec<f64> = id.frd.iter().map(|p| p.omega).collect();
    if w.is_empty() {
        // Nothing was measured: an empty figure over the usual range.
        w = vec![0.5, 150.0];
    }
    let ph = unwrapped_phase(id.frd.iter().map(|p| &p.g));
    let ph0 = ph.first().copied().unwrap_or(0.0);
    let marks = |label: &str, v: Vec<(f64, f64)>| Curve {
        label: label.into(),
        points: v,
        dashed: false,
        color: 0,
        markers: true,
    };
    let mut mag = Panel { y_label: "|G| (dB)".into(), ..Panel::default() };
    mag.curves.push(marks("measured", id.frd.iter().map(|p| (p.omega, 20.0 * p.g.norm().log10())).collect()));
    let mut phase = Panel { y_label: "phase (deg)".into(), ..Panel::default() };
    phase.curves.push(marks("measured", w.iter().zip(&ph).map(|(&w, p)| (w, p.to_degrees())).collect()));
    if let Some(m) = &id.model {
        let dense = crate::lti::log_grid(w[0], w[w.len() - 1], 400);
        let resp: Vec<crate::linalg::C64> = dense.iter().map(|&x| m.model.freqresp(x)).collect();
        let mp = unwrapped_phase(resp.iter());
        // Put the model's phase on the measured branch at the first point.
        let shift = ((ph0 - mp[0]) / (2.0 * std::f64::consts::PI)).round() * 2.0 * std::f64::consts::PI;
        let label = format!("model {}/{}", m.order.poles, m.order.zeros);
        mag.curves.push(Curve {
            label: label.clone(),
            points: dense.iter().zip(&resp).map(|(&x, g)| (x, 20.0 * g.norm().log10())).collect(),
            dashed: false,
            color: 1,
            markers: false,
        });
        phase.curves.push(Curve {
            label,
            points: dense.iter().zip(&mp).map(|(&x, p)| (x, (p + shift).to_degrees())).collect(),
            dashed: false,
            color: 1,
            markers: false,
        });
    }
    let mut coh = Panel { y_label: "coherence".into(), y_range: Some((0.0, 1.05)), ..Panel::default() };
    coh.curves.push(marks("coherence", id.frd.iter().map(|p| (p.omega, p.coherence)).collect()));
    coh.hlines.push((0.6, "0.6".into()));
    for p in [&mut mag, &mut phase, &mut coh] {
        p.vlines = band_lines(id);
    }
    Figure {
        title: title.to_string(),
        x_label: "ω (rad/s)".into(),
        log_x: true,
        x_range: (w[0], w[w.len() - 1]),
        panels: vec![mag, phase, coh],
    }
}

/// The measured rate and the model's, driven by the measured input, on the held-out segment.
pub fn validation(id: &Identification, title: &str) -> Figure {
    let s = &id.validation;
    let (t0, t1) = (s.first().map_or(0.0, |x| x.0), s.last().map_or(1.0, |x| x.0));
    let mut p = Panel { y_label: "rate (rad/s, trend removed)".into(), ..Panel::default() };
    p.curves.push(Curve {
        label: "measured".into(),
        points: s.iter().map(|x| (x.0, x.1)).collect(),
        dashed: false,
        color: 0,
        markers: false,
    });
    p.curves.push(Curve {
        label: format!("model (VAF {:.1} %)", id.vaf_percent.unwrap_or(0.0)),
        points: s.iter().map(|x| (x.0, x.2)).collect(),
        dashed: false,
        color: 1,
        markers: false,
    });
    Figure {
        title: title.to_string(),
        x_label: "t (s)".into(),
        log_x: false,
        x_range: (t0, t1.max(t0 + 1e-3)),
        panels: vec![p],
    }
}
