//! SVG figures (plotters), rendered to strings: the library draws, the binary writes files.
//!
//! A [`Figure`] is one or more stacked panels sharing an x axis (log or linear), each with
//! labelled curves, dashed bounds, vertical markers and labelled points. The builders in
//! [`frequency`], [`time`] and [`sweep`] turn computed responses into figures.

pub mod frequency;
pub mod ident;
pub mod review;
pub mod sweep;
pub mod time;

use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Legend entry.
    pub label: String,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Drawn dashed (bounds, references).
    pub dashed: bool,
    /// Palette index.
    pub color: usize,
    /// Draw markers at the points instead of a line.
    pub markers: bool,
}

/// A vertical line with a label.
#[derive(Clone, Debug, PartialEq)]
pub struct VLine {
    /// Position on the x axis.
    pub x: f64,
    /// Text next to it.
    pub label: String,
    /// Palette index.
    pub color: usize,
}

/// A labelled point.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// Position.
    pub at: (f64, f64),
    /// Text next to it.
    pub label: String,
    /// Palette index.
    pub color: usize,
}

/// One panel.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Panel {
    /// y-axis description.
    pub y_label: String,
    /// Curves.
    pub curves: Vec<Curve>,
    /// Vertical markers.
    pub vlines: Vec<VLine>,
    /// Labelled points.
    pub points: Vec<Point>,
    /// Horizontal reference lines (value, label).
    pub hlines: Vec<(f64, String)>,
    /// Fixed y range; automatic when `None`.
    pub y_range: Option<(f64, f64)>,
}

/// A figure: stacked panels with a common x axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Title.
    pub title: String,
    /// x-axis description.
    pub x_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// x range.
    pub x_range: (f64, f64),
    /// Panels, top to bottom.
    pub panels: Vec<Panel>,
}

/// The Tableau-10 palette.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The colour for a palette index.
pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Black, for bounds.
pub const BOUND: usize = usize::MAX;

fn rgb(i: usize) -> RGBColor {
    if i == BOUND {
        RGBColor(0, 0, 0)
    } else {
        color(i)
    }
}

fn auto_range(p: &Panel, x: (f64, f64)) -> (f64, f64) {
    if let Some(r) = p.y_range {
        return r;
    }
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for c in &p.curves {
        for &(px, py) in &c.points {
            if px >= x.0 && px <= x.1 && py.is_finite() {
                lo = lo.min(py);
                hi = hi.max(py);
            }
        }
    }
    for h in &p.hlines {
        lo = lo.min(h.0);
        hi = hi.max(h.0);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    if hi - lo <= 1e-9 + 1e-6 * lo.abs().max(hi.abs()) {
        // A flat signal: centre it in a unit band rather than magnify rounding.
        let c = 0.5 * (lo + hi);
        return (c - 1.0, c + 1.0);
    }
    let span = hi - lo;
    (lo - 0.06 * span, hi + 0.08 * span)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

fn map_err<E: std::fmt::Display>(e: E) -> Error {
    Error::InvalidArgument(format!("plot: {e}"))
}

fn draw_panel(area: &Area, fig: &Figure, p: &Panel, caption: Option<&str>, last: bool) -> Result<()> {
    let (x0, x1) = fig.x_range;
    let (y0, y1) = auto_range(p, fig.x_range);
    let mut b = ChartBuilder::on(area);
    b.margin(12).x_label_area_size(if last { 42 } else { 24 }).y_label_area_size(64);
    if let Some(c) = caption {
        b.caption(c, ("sans-serif", 22));
    }
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            let mut mesh = chart.configure_mesh();
            mesh.y_desc(p.y_label.as_str()).label_style(("sans-serif", 14)).axis_desc_style(("sans-serif", 16));
            if last {
                mesh.x_desc(fig.x_label.as_str());
            }
            mesh.draw().map_err(map_err)?;
            for (v, label) in &p.hlines {
                chart
                    .draw_series(LineSeries::new([(x0, *v), (x1, *v)], BLACK.mix(0.35).stroke_width(1)))
                    .map_err(map_err)?;
                // Label at the right end, above the line.
                let frac = (0.012 * label.chars().count() as f64 + 0.01).min(0.6);
                let xr = if fig.log_x { x1 / (x1 / x0).powf(frac) } else { x1 - frac * (x1 - x0) };
                chart
                    .draw_series(std::iter::once(Text::new(
                        label.clone(),
                        (xr, *v + 0.01 * (y1 - y0)),
                        ("sans-serif", 13),
                    )))
                    .map_err(map_err)?;
            }
            let mut labelled = false;
            for c in &p.curves {
                let col = rgb(c.color);
                let style = col.stroke_width(2);
                // Split the curve where it leaves the plotted range, so that nothing is drawn
                // flattened against a border.
                let inside = |&(x, y): &(f64, f64)| x >= x0 && x <= x1 && y.is_finite() && y >= y0 && y <= y1;
                let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
                for q in &c.points {
                    if inside(q) {
                        runs.last_mut().expect("non-empty").push(*q);
                    } else if !runs.last().expect("non-empty").is_empty() {
                        runs.push(Vec::new());
                    }
                }
                runs.retain(|r| !r.is_empty());
                if runs.is_empty() {
                    runs.push(Vec::new());
                }
                let nruns = runs.len();
                for (k, run) in runs.into_iter().enumerate() {
                    let anno = if c.markers {
                        chart.draw_series(run.iter().map(|&q| Circle::new(q, 4, col.filled()))).map_err(map_err)?
                    } else if c.dashed {
                        chart.draw_series(DashedLineSeries::new(run, 8, 5, style)).map_err(map_err)?
                    } else {
                        chart.draw_series(LineSeries::new(run, style)).map_err(map_err)?
                    };
                    // One legend entry per curve, on its last run.
                    if k + 1 == nruns && !c.label.is_empty() {
                        labelled = true;
                        let dashed = c.dashed;
                        anno.label(c.label.clone()).legend(move |(x, y)| {
                            if dashed {
                                PathElement::new(vec![(x, y), (x + 8, y)], col.stroke_width(2))
                            } else {
                                PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                            }
                        });
                    }
                }
            }
            for (k, v) in p.vlines.iter().enumerate() {
                let col = rgb(v.color);
                chart
                    .draw_series(DashedLineSeries::new([(v.x, y0), (v.x, y1)], 4, 4, col.stroke_width(1)))
                    .map_err(map_err)?;
                if !v.label.is_empty() {
                    // Staggered so that neighbouring markers stay legible.
                    let y = y1 - (0.04 + 0.05 * (k % 4) as f64) * (y1 - y0);
                    chart
                        .draw_series(std::iter::once(Text::new(
                            format!(" {}", v.label),
                            (v.x, y),
                            ("sans-serif", 13).into_font().color(&col),
                        )))
                        .map_err(map_err)?;
                }
            }
            for q in &p.points {
                let col = rgb(q.color);
                if !(q.at.0 >= x0 && q.at.0 <= x1 && q.at.1 >= y0 && q.at.1 <= y1) {
                    continue;
                }
                chart.draw_series(std::iter::once(Circle::new(q.at, 5, col.filled()))).map_err(map_err)?;
                if !q.label.is_empty() {
                    chart
                        .draw_series(std::iter::once(Text::new(
                            format!(" {}", q.label),
                            q.at,
                            ("sans-serif", 13).into_font().color(&col),
                        )))
                        .map_err(map_err)?;
                }
            }
            if labelled {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperLeft)
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK.mix(0.5))
                    .label_font(("sans-serif", 14))
                    .draw()
                    .map_err(map_err)?;
            }
        }};
    }
    if fig.log_x {
        body!(b.build_cartesian_2d((x0..x1).log_scale(), y0..y1).map_err(map_err)?);
    } else {
        body!(b.build_cartesian_2d(x0..x1, y0..y1).map_err(map_err)?);
    }
    Ok(())
}

/// Renders a figure to an SVG document.
pub fn render_svg(fig: &Figure) -> Result<String> {
    if fig.panels.is_empty() {
        return Err(Error::InvalidArgument("plot: a figure needs at least one panel".into()));
    }
    let ordered = fig.x_range.1 > fig.x_range.0;
    if !ordered || (fig.log_x && fig.x_range.0 <= 0.0) {
        return Err(Error::InvalidArgument(format!("plot: bad x range {:?}", fig.x_range)));
    }
    let h = 120 + 380 * fig.panels.len() as u32;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (960, h)).into_drawing_area();
        root.fill(&WHITE).map_err(map_err)?;
        let (top, rest) = root.split_vertically(50);
        top.draw(&Text::new(fig.title.clone(), (20, 14), ("sans-serif", 24))).map_err(map_err)?;
        let areas = rest.split_evenly((fig.panels.len(), 1));
        let last = fig.panels.len() - 1;
        for (i, (a, p)) in areas.iter().zip(&fig.panels).enumerate() {
            draw_panel(a, fig, p, None, i == last)?;
        }
        root.present().map_err(map_err)?;
    }
    Ok(out)
}
