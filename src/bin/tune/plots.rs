//! `--plot DIR`: the figures of issue 4, written as SVG files.

use crate::exit::{bad_input, failed};
use anyhow::Context as _;
use anyhow::Result;
use attune::arch::{ControlLaw, Gains};
use attune::loops::AxisPlant;
use attune::metrics::{metrics, Metrics};
use attune::plot::{frequency, render_svg, time, Figure};
use attune::response::{filtered_step, frequency_curves, FrequencyCurves, StepResponse};
use attune::spec::Requirement;
use std::path::{Path, PathBuf};

/// Options of the step figure (the reference filter of eq 49).
#[derive(Clone, Copy, Debug)]
pub struct StepOptions {
    pub omega_n: f64,
    pub xi: f64,
    pub t_end: f64,
}

/// The validated `--plot` options: the directory and the step figure's filter.
#[derive(Clone, Debug)]
pub struct Plot {
    pub dir: PathBuf,
    pub step: StepOptions,
}

/// The files `--plot DIR` writes (step.svg only for a model, not for measured data).
pub const FIGURES: [&str; 5] = ["sensitivity.svg", "complementary.svg", "control.svg", "loop.svg", "step.svg"];

impl Plot {
    /// Writes the figures of `designs` and says so on standard error (`what` qualifies them).
    pub fn write(&self, designs: &[PlotDesign], req: &Requirement, what: &str) -> Result<()> {
        let files = write_plots(&self.dir, designs, req, self.step)?;
        crate::io::note_written(format!("wrote {} figures to {}{what}", files.len(), self.dir.display()));
        Ok(())
    }
}

/// One design to draw.
pub struct PlotDesign<'a> {
    pub label: String,
    pub plant: &'a AxisPlant,
    pub law: ControlLaw,
    pub gains: Gains,
    pub pade: usize,
}

struct Computed {
    label: String,
    curves: FrequencyCurves,
    metrics: Metrics,
    /// `None` for measured data (no time response without a model).
    step: Option<StepResponse>,
}

/// Writes sensitivity, complementary, control, step and loop figures into `dir`; returns the
/// files written.
fn write_plots(dir: &Path, designs: &[PlotDesign], req: &Requirement, step: StepOptions) -> Result<Vec<PathBuf>> {
    if designs.is_empty() {
        return Err(bad_input("--plot: nothing to draw"));
    }
    // Measured data are drawn over their measured range only.
    let (mut lo, mut hi) = (1e-2, 2e3);
    for d in designs {
        if let Some((frd, _)) = d.plant.frd() {
            let w = frd.omega();
            (lo, hi) = (w[0], w[w.len() - 1]);
        }
    }
    let mut computed = Vec::new();
    for d in designs {
        let curves =
            frequency_curves(d.plant, &d.law, &d.gains.values, lo, hi, 1500).with_context(|| failed("--plot"))?;
        let (mlo, mhi) = if d.plant.is_measured() { (lo, hi) } else { (lo / 10.0, hi * 10.0) };
        let m = metrics(d.plant, &d.law, &d.gains.values, mlo, mhi).with_context(|| failed("--plot"))?;
        let dt = (step.t_end / 4000.0).min(1e-3);
        let s = if d.plant.is_measured() {
            None
        } else {
            Some(
                filtered_step(d.plant, &d.law, &d.gains.values, d.pade, step.omega_n, step.xi, step.t_end, dt)
                    .with_context(|| failed("--plot"))?,
            )
        };
        computed.push(Computed { label: d.label.clone(), curves, metrics: m, step: s });
    }
    let fd: Vec<frequency::Design> = computed
        .iter()
        .map(|c| frequency::Design { label: c.label.clone(), curves: &c.curves, metrics: &c.metrics })
        .collect();
    let mut figures = vec![
        (FIGURES[0], frequency::sensitivity(&fd, Some(&req.ws))),
        (FIGURES[1], frequency::complementary(&fd)),
        (FIGURES[2], frequency::control(&fd, Some(&req.wr))),
        (FIGURES[3], frequency::loop_gain(&fd)),
    ];
    let steps: Vec<(String, &StepResponse)> =
        computed.iter().filter_map(|c| c.step.as_ref().map(|s| (c.label.clone(), s))).collect();
    if steps.len() < computed.len() {
        eprintln!("note: step.svg leaves out measured-data designs (a frequency response has no time response)");
    }
    if !steps.is_empty() {
        figures.push((FIGURES[4], time::step(&steps)));
    }
    for (name, fig) in figures.iter_mut() {
        if *name == FIGURES[4] {
            fig.title = format!("Response to a step filtered by F_θ (ω_n = {} rad/s, ξ = {})", step.omega_n, step.xi);
        }
    }
    write_figures(dir, &figures)
}

/// Each figure rendered to SVG, with its path in `dir` (for a run that writes its outputs
/// together, [`crate::io::write_all_atomic`]); `dir` is created.
pub fn render_figures(dir: &Path, figures: &[(&str, Figure)]) -> Result<Vec<(PathBuf, Vec<u8>)>> {
    std::fs::create_dir_all(dir).with_context(|| failed(format!("{}: cannot create directory", dir.display())))?;
    figures
        .iter()
        .map(|(name, fig)| Ok((dir.join(name), render_svg(fig).with_context(|| failed(name))?.into_bytes())))
        .collect()
}

/// The one figure tail of every subcommand: creates `dir`, renders each figure to SVG and
/// writes them all atomically together as `dir/name`; returns the files written.
pub fn write_figures(dir: &Path, figures: &[(&str, Figure)]) -> Result<Vec<PathBuf>> {
    let files = render_figures(dir, figures)?;
    let refs: Vec<(&Path, &[u8])> = files.iter().map(|(p, c)| (p.as_path(), c.as_slice())).collect();
    crate::io::write_all_atomic(&refs)?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}
