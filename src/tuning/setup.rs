//! The one place a loop is built: a plant, the law it is closed with (the paper's, or an
//! autopilot's loop as its source runs it), the requirement's weights and the Padé order.
//!
//! `tune`, `analyze`, `--robust` (every family member), sweeps and the simulation all start
//! from a [`Setup`], so that "the paper's law, or the autopilot's law with the sampling's
//! delay added and the sampled check attached" is decided here once
//! ([`Setup::problem`], [`AutopilotLoop::simulation_delay`]).

use super::problem::{Problem, SampledCheck};
use crate::arch::{Arch, ControlLaw};
use crate::autopilot::LoopModel;
use crate::error::{Error, Result};
use crate::loops::sampled::Sampling;
use crate::loops::AxisPlant;
use crate::weights::Weight;

/// An autopilot's loop around the plant, as its source runs it.
#[derive(Clone, Debug, PartialEq)]
pub struct AutopilotLoop {
    /// The autopilot's cascade: its D filter and loop elements.
    pub law: ControlLaw,
    /// The delay its sampling adds to the plant in the continuous model (s): half a sample of
    /// the hold plus the computation delay.
    pub extra_delay: f64,
    /// How it samples the loop: every design is also checked in that loop.
    pub sampling: Sampling,
    /// The rate loop's rate (Hz).
    pub rate_hz: f64,
    /// The factor the model's gain is multiplied by in this loop: 1, or the conversion of a
    /// model normalised for another autopilot ([`crate::autopilot::Frame::conversion`]).
    pub input_scale: f64,
}

impl AutopilotLoop {
    /// The loop a profile describes.
    pub fn new(lm: &LoopModel) -> Result<AutopilotLoop> {
        Ok(AutopilotLoop {
            law: lm.law()?,
            extra_delay: lm.extra_delay,
            sampling: lm.sampling.clone(),
            rate_hz: lm.rate_hz,
            input_scale: 1.0,
        })
    }

    /// The plant delay a time-domain simulation of this loop uses, for a model whose own
    /// delay is `plant_delay` (s). The simulated controller holds its output for a whole
    /// sample, as the autopilot does, so the half sample that [`Self::extra_delay`] adds for
    /// the hold is given back; a model whose delay already contains the sampling
    /// (`includes = ["sampling"]`) gives back half a sample of its own.
    pub fn simulation_delay(&self, plant_delay: f64, model_includes_sampling: bool) -> f64 {
        let hold = 0.5 / self.rate_hz;
        if model_includes_sampling {
            (plant_delay - hold).max(0.0)
        } else {
            plant_delay + (self.extra_delay - hold).max(0.0)
        }
    }
}

/// The law the gains act in.
// Both variants hold a law (about 400 bytes); the autopilot's adds its sampling's description.
// A setup is built a few times per run, so the size difference is not worth a box.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Loop {
    /// The paper's law (continuous, the plant's delay only).
    Paper(ControlLaw),
    /// An autopilot's loop.
    Autopilot(AutopilotLoop),
}

impl Loop {
    /// The paper's law for `arch`, with an optional derivative filter `N` (rad/s).
    pub fn paper(arch: Arch, deriv_filter: Option<f64>) -> Result<Loop> {
        Ok(Loop::Paper(ControlLaw::new(arch).with_deriv_filter(deriv_filter)?))
    }

    /// The continuous law.
    pub fn law(&self) -> ControlLaw {
        match self {
            Loop::Paper(l) => *l,
            Loop::Autopilot(a) => a.law,
        }
    }

    /// The autopilot's loop, if it is one.
    pub fn autopilot(&self) -> Option<&AutopilotLoop> {
        match self {
            Loop::Paper(_) => None,
            Loop::Autopilot(a) => Some(a),
        }
    }

    /// The delay the loop adds to the plant's own (s).
    pub fn extra_delay(&self) -> f64 {
        self.autopilot().map_or(0.0, |a| a.extra_delay)
    }
}

/// A plant in a loop, with the requirement's weights: everything a [`Problem`] is built from.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The model's plant (its own delay only; the loop's sampling delay is added by
    /// [`Setup::problem`]).
    pub plant: AxisPlant,
    /// The law and where it runs.
    pub loop_: Loop,
    /// Sensitivity weight.
    pub ws: Weight,
    /// Control-sensitivity weight.
    pub wr: Weight,
    /// The disk margin the design must keep, if any.
    pub disk_alpha_min: Option<f64>,
    /// Padé order of the delay in the synthesis.
    pub pade: usize,
}

impl Setup {
    /// A setup without a disk-margin requirement.
    pub fn new(plant: AxisPlant, loop_: Loop, ws: Weight, wr: Weight, pade: usize) -> Setup {
        Setup { plant, loop_, ws, wr, disk_alpha_min: None, pade }
    }

    /// The same loop around another plant (a robust family's member).
    pub fn with_plant(&self, plant: AxisPlant) -> Setup {
        Setup {
            plant,
            loop_: self.loop_.clone(),
            ws: self.ws,
            wr: self.wr,
            disk_alpha_min: self.disk_alpha_min,
            pade: self.pade,
        }
    }

    /// The synthesis problem: the plant with the loop's delay added, the law, the weights, the
    /// disk margin, and, in an autopilot's loop, the check of the loop as it samples it (none
    /// for measured data, which have no state-space model to sample).
    pub fn problem(&self) -> Result<Problem> {
        let law = self.loop_.law();
        if let Loop::Autopilot(_) = &self.loop_ {
            if law.arch != Arch::Cascade {
                return Err(Error::InvalidArgument(
                    "an autopilot runs a cascade; the PI-like law has no equivalent there".into(),
                ));
            }
        }
        // A model normalised for another autopilot, converted for this one.
        let plant = match self.loop_.autopilot().map(|a| a.input_scale) {
            Some(k) if k != 1.0 => self.plant.perturbed(k, None)?,
            _ => self.plant.clone(),
        };
        let check = self
            .loop_
            .autopilot()
            .filter(|_| !plant.is_measured())
            .map(|a| SampledCheck { plant: plant.clone(), sampling: a.sampling.clone() });
        Problem::new(plant.with_extra_delay(self.loop_.extra_delay())?, law, self.ws, self.wr, self.pade)?
            .with_disk_margin(self.disk_alpha_min)?
            .with_sampling(check)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::{Included, Profile, ProfileSpec};
    use crate::axis::Axis;
    use crate::lti::TransferFunction;

    fn plant() -> AxisPlant {
        let g = TransferFunction::new(vec![9216.7, 23041.75], vec![1.0, 20.9, 107.9, 862.7])
            .unwrap()
            .with_delay(0.007)
            .unwrap();
        AxisPlant::new(&g).unwrap()
    }

    fn weights() -> (Weight, Weight) {
        (Weight::new(0.5, 1e-4, 10.0).unwrap(), Weight::new(0.2, 23.26, 1.0).unwrap())
    }

    #[test]
    fn the_paper_loop_is_the_plant_and_the_law_alone() {
        let (ws, wr) = weights();
        let s = Setup::new(plant(), Loop::paper(Arch::Cascade, None).unwrap(), ws, wr, 3);
        let p = s.problem().unwrap();
        assert_eq!(p.plant.delay(), 0.007);
        assert!(p.sampled.is_none());
    }

    #[test]
    fn an_autopilot_loop_adds_its_delay_and_its_sampled_check() {
        let (ws, wr) = weights();
        let prof = Profile::new(ProfileSpec::parse("px4@1.15").unwrap(), Axis::Pitch);
        let lm = prof.loop_model(Included::default()).unwrap();
        let lp = Loop::Autopilot(AutopilotLoop::new(&lm).unwrap());
        let s = Setup::new(plant(), lp, ws, wr, 3);
        let p = s.problem().unwrap();
        assert!((p.plant.delay() - (0.007 + lm.extra_delay)).abs() < 1e-15);
        let check = p.sampled.as_ref().unwrap();
        assert_eq!(check.plant.delay(), 0.007, "the sampled check takes the plant without the added delay");
        // The PI-like law has no autopilot equivalent.
        let mut pi = s.clone();
        if let Loop::Autopilot(a) = &mut pi.loop_ {
            a.law = ControlLaw::new(Arch::Pi);
        }
        assert!(pi.problem().is_err());
    }

    #[test]
    fn the_simulation_gives_the_hold_back() {
        let prof = Profile::new(ProfileSpec::parse("px4@1.15").unwrap(), Axis::Pitch);
        let a = AutopilotLoop::new(&prof.loop_model(Included::default()).unwrap()).unwrap();
        let hold = 0.5 / a.rate_hz;
        assert!((a.simulation_delay(0.007, false) - (0.007 + a.extra_delay - hold)).abs() < 1e-15);
        assert!((a.simulation_delay(0.007, true) - (0.007 - hold)).abs() < 1e-15);
        assert_eq!(a.simulation_delay(0.0, true), 0.0);
    }
}
