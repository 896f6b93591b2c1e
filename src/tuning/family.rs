//! A robust family: base plants and the ranges of gain and delay sampled around each, its
//! members (their specs and labels), and the problem of each member in the family's loop.

use super::problem::Problem;
use super::Setup;
use crate::error::{Error, Result};
use crate::loops::AxisPlant;

/// The parametric uncertainty of a family: ranges sampled at evenly spaced points, corners
/// included (a model file's `[uncertainty]` table converts into this).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ranges {
    /// Relative gain range `[lo, hi]`.
    pub gain: Option<(f64, f64)>,
    /// Delay range `[lo, hi]` in seconds (replaces each base plant's delay).
    pub delay: Option<(f64, f64)>,
    /// Points per range for synthesis.
    pub samples: usize,
    /// Points per range for the dense re-check.
    pub check_samples: usize,
}

/// One member of a family: a base plant, scaled and with its delay replaced.
#[derive(Clone, Debug, PartialEq)]
pub struct MemberSpec {
    /// Index of the base plant (0: the nominal model).
    pub base: usize,
    /// Relative gain.
    pub gain: f64,
    /// Delay (s); `None` keeps the base plant's.
    pub delay: Option<f64>,
    /// A readable name: `nominal`, `gain 0.8, delay 3.47 ms`, `heavy.toml gain 1.2`.
    pub label: String,
}

fn short(x: f64) -> String {
    crate::fmt_short(x, 4)
}

/// `n` evenly spaced points of `[lo, hi]`, both ends included (one point if `lo == hi`).
pub fn range_samples(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if lo == hi || n < 2 {
        return vec![lo];
    }
    (0..n).map(|k| if k + 1 == n { hi } else { lo + (hi - lo) * k as f64 / (n - 1) as f64 }).collect()
}

/// The members with `n` samples per range: the nominal first, then every base plant at every
/// (gain, delay) sample point. A sample point that is the nominal plant (gain 1 and the
/// nominal delay `delay0`, to 1e-12) is not repeated.
pub fn member_specs(base_names: &[String], delay0: f64, unc: &Ranges, n: usize) -> Vec<MemberSpec> {
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300);
    let gains = unc.gain.map_or(vec![1.0], |(lo, hi)| range_samples(lo, hi, n));
    let delays: Vec<Option<f64>> =
        unc.delay.map_or(vec![None], |(lo, hi)| range_samples(lo, hi, n).into_iter().map(Some).collect());
    let mut out = vec![MemberSpec { base: 0, gain: 1.0, delay: None, label: "nominal".into() }];
    for (b, name) in base_names.iter().enumerate() {
        for &g in &gains {
            for &d in &delays {
                if b == 0 && same(g, 1.0) && d.is_none_or(|t| same(t, delay0)) {
                    continue;
                }
                out.push(MemberSpec { base: b, gain: g, delay: d, label: member_label(b, name, g, d, unc) });
            }
        }
    }
    out
}

/// A member's name: `gain 0.8, delay 3.47 ms`, `heavy.toml, gain 1.2` (base plant `b` named
/// `name`; only the ranges that `unc` has).
pub fn member_label(b: usize, name: &str, gain: f64, delay: Option<f64>, unc: &Ranges) -> String {
    let mut parts = Vec::new();
    if b > 0 {
        parts.push(name.to_string());
    }
    if unc.gain.is_some() {
        parts.push(format!("gain {}", short(gain)));
    }
    if let Some(t) = delay {
        parts.push(format!("delay {} ms", short(t * 1e3)));
    }
    parts.join(", ")
}

/// A family ready to tune: the base plants, and the loop and weights shared by the members.
#[derive(Clone, Debug)]
pub struct Family<'a> {
    /// Base plants (0: the nominal model) and their names.
    pub bases: &'a [(String, AxisPlant)],
    /// The ranges sampled around every base plant.
    pub ranges: Ranges,
    /// The loop, weights and Padé order of every member (its plant is the nominal model's;
    /// each member's problem is built from it with the member's plant).
    pub setup: Setup,
}

impl Family<'_> {
    fn names(&self) -> Vec<String> {
        self.bases.iter().map(|b| b.0.clone()).collect()
    }

    /// The problem of one member: its plant in the family's loop ([`Setup::problem`]).
    pub fn problem(&self, m: &MemberSpec) -> Result<Problem> {
        let (_, base) =
            self.bases.get(m.base).ok_or_else(|| Error::InvalidArgument(format!("no base plant {}", m.base)))?;
        let plant = if m.gain == 1.0 && m.delay.is_none() { base.clone() } else { base.perturbed(m.gain, m.delay)? };
        self.setup.with_plant(plant).problem()
    }

    /// The synthesis members (`samples` per range).
    pub fn synthesis_members(&self) -> Vec<MemberSpec> {
        member_specs(&self.names(), self.bases[0].1.delay(), &self.ranges, self.ranges.samples)
    }

    /// The re-check members (`check_samples` per range).
    pub fn check_members(&self) -> Vec<MemberSpec> {
        member_specs(&self.names(), self.bases[0].1.delay(), &self.ranges, self.ranges.check_samples)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_include_the_corners() {
        assert_eq!(range_samples(0.8, 1.2, 3), vec![0.8, 1.0, 1.2]);
        assert_eq!(range_samples(2.0, 2.0, 5), vec![2.0]);
        let v = range_samples(0.0, 1.0, 11);
        assert_eq!((v.len(), v[0], v[10]), (11, 0.0, 1.0));
    }

    #[test]
    fn members_are_the_nominal_then_the_grid() {
        let unc = Ranges { gain: Some((0.8, 1.2)), delay: Some((0.004, 0.012)), samples: 3, check_samples: 11 };
        let m = member_specs(&["pitch.toml".into()], 0.006943, &unc, 3);
        assert_eq!(m.len(), 10);
        assert_eq!(m[0].label, "nominal");
        assert_eq!(m[1].label, "gain 0.8, delay 4 ms");
        let unc = Ranges { gain: Some((0.8, 1.2)), delay: None, samples: 3, check_samples: 5 };
        let m = member_specs(&["a".into(), "b".into()], 0.0, &unc, 3);
        // nominal; a at 0.8, 1.2 (1.0 is the nominal); b at 0.8, 1.0, 1.2.
        assert_eq!(m.len(), 6);
        assert_eq!(m[5].label, "b, gain 1.2");
        // A symmetric delay range has the nominal at its centre: 9 members, not 10.
        let unc = Ranges {
            gain: Some((0.8, 1.2)),
            delay: Some((0.5 * 0.006943, 1.5 * 0.006943)),
            samples: 3,
            check_samples: 11,
        };
        assert_eq!(member_specs(&["p".into()], 0.006943, &unc, 3).len(), 9);
    }
}
