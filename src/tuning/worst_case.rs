//! The worst case of a robust design over its continuous ranges, not only at the samples.
//!
//! A family's gain and delay ranges are a box; the design is synthesised on a few of its
//! points and re-checked on a denser grid ([`super::robust::dense_check`]). A peak of `J_S` or
//! `J_R` between grid points (or past a corner's neighbours) escapes both. This module
//! maximises each member figure over the box by a compass search (Kolda, Lewis & Torczon,
//! "Optimization by direct search", SIAM Review 2003): from every corner of every base plant's
//! box and from the grid's worst points, steps of half a grid spacing along each range, kept
//! inside the box, halved when no step gains, down to [`MIN_STEP`] of the range. It is a local
//! search, so the claim it supports is "the worst of these local maxima", and the report says
//! which starts it used. Each figure is the worse of the rational (Padé) model's certified norm,
//! the exact delay's, and the sampled loop's where the autopilot samples it.
//!
//! Written here: argmin has no bound-constrained derivative-free maximiser over a box of this
//! size that keeps to it, and the figures are not smooth in the parameters (a peak's frequency
//! jumps), which rules out gradient methods.

use super::family::{Family, MemberSpec};
use crate::arch::Gains;
use crate::error::Result;
use rayon::prelude::*;

/// The smallest compass step, as a fraction of a range.
pub const MIN_STEP: f64 = 1e-2;

/// Evaluations per start at most.
pub const MAX_EVALS_PER_START: usize = 40;

/// The worst case found over the continuous ranges.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RangeSearch {
    /// Starts (corners and the grid's worst points, per figure).
    pub starts: usize,
    /// Member evaluations.
    pub evaluations: usize,
    /// Worst `J_S` found (`∞` if a member is unstable).
    pub worst_js: f64,
    /// Where.
    #[serde(skip)]
    pub worst_js_spec: MemberSpec,
    /// Its name.
    pub worst_js_member: String,
    /// Worst `J_R` found.
    pub worst_jr: f64,
    /// Where.
    #[serde(skip)]
    pub worst_jr_spec: MemberSpec,
    /// Its name.
    pub worst_jr_member: String,
    /// Every loop the search evaluated is stable.
    pub all_stable: bool,
    /// The figures include the loop as the autopilot samples it.
    pub sampled: bool,
}

/// One member's figures by their source.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemberParts {
    /// The Padé model's certified `(J_S, J_R)`, `None` when that loop is unstable (the other
    /// parts are then not evaluated).
    pub pade: Option<(f64, f64)>,
    /// `(J_S, J_R)` with the exact delay.
    pub exact: (f64, f64),
    /// The loop as the autopilot samples it, where it does.
    pub sampled: Option<crate::loops::sampled::SampledFigures>,
    /// With a disk-margin requirement: the disk channel `J_D = α_min ‖S − ½‖∞` on the Padé
    /// model (certified) and with the exact delay.
    pub disk: Option<(f64, f64)>,
}

impl MemberParts {
    /// `(J_S, constraint)`: the worst of the parts (`∞` if a loop is unstable). The constraint
    /// is `J_R`, or, with a disk-margin requirement, `max(J_R, J_D)`, as the optimiser takes it:
    /// either above 1 makes the member infeasible.
    pub fn worst(&self) -> (f64, f64) {
        let Some((js, jr)) = self.pade else { return (f64::INFINITY, f64::INFINITY) };
        let (mut js, mut jr) = (js.max(self.exact.0), jr.max(self.exact.1));
        if let Some((pade, exact)) = self.disk {
            jr = jr.max(pade).max(exact);
        }
        if let Some(f) = &self.sampled {
            if !f.stable {
                return (f64::INFINITY, f64::INFINITY);
            }
            js = js.max(f.js);
            jr = jr.max(f.jr);
        }
        (js, jr)
    }
}

/// The parts of one member's figures (see [`MemberParts`]).
pub fn member_parts(family: &Family, m: &MemberSpec, gains: &Gains) -> Result<MemberParts> {
    let p = family.problem(m)?;
    let n = p.norms(&gains.values, &[], &[])?;
    if !n.stable {
        return Ok(MemberParts { pade: None, exact: (f64::INFINITY, f64::INFINITY), sampled: None, disk: None });
    }
    let (ejs, ejr, ejd) = p.exact_norms_with_disk(&gains.values)?;
    let exact = (ejs, ejr);
    let disk = p.disk_alpha_min.map(|_| (n.jd.value, ejd));
    let sampled = match &p.sampled {
        Some(c) => Some(c.sampling.evaluate(&c.plant, &gains.values, &p.ws, &p.wr)?),
        None => None,
    };
    Ok(MemberParts { pade: Some((n.js.value, n.jr.value)), exact, sampled, disk })
}

/// `(J_S, J_R)` of one member: the worst of the Padé model's certified norms, the exact delay's
/// and, where the autopilot samples the loop, the sampled loop's (`∞` if unstable); with a
/// disk-margin requirement the second figure is the constraint `max(J_R, J_D)`
/// ([`MemberParts::worst`]).
pub fn member_figures(family: &Family, m: &MemberSpec, gains: &Gains) -> Result<(f64, f64)> {
    Ok(member_parts(family, m, gains)?.worst())
}

/// The member at box coordinates `x` (each in `[0, 1]`, gain first when both ranges exist).
fn spec_at(family: &Family, base: usize, x: &[f64]) -> MemberSpec {
    let r = &family.ranges;
    let mut k = 0;
    let mut coord = |range: Option<(f64, f64)>| {
        range.map(|(lo, hi)| {
            let v = lo + (hi - lo) * x[k];
            k += 1;
            v
        })
    };
    let gain = coord(r.gain).unwrap_or(1.0);
    let delay = coord(r.delay);
    let name = family.bases.get(base).map(|b| b.0.as_str()).unwrap_or("");
    MemberSpec { base, gain, delay, label: super::family::member_label(base, name, gain, delay, r) }
}

/// Box coordinates of `m` (the inverse of [`spec_at`]).
fn coords_of(family: &Family, m: &MemberSpec) -> Vec<f64> {
    let r = &family.ranges;
    let mut x = Vec::new();
    let unit = |v: f64, (lo, hi): (f64, f64)| if hi > lo { ((v - lo) / (hi - lo)).clamp(0.0, 1.0) } else { 0.0 };
    if let Some(g) = r.gain {
        x.push(unit(m.gain, g));
    }
    if let Some(d) = r.delay {
        x.push(unit(m.delay.unwrap_or(d.0), d));
    }
    x
}

/// One compass search maximising figure `which` (0: `J_S`, 1: `J_R`) from `x0`; returns the
/// best point's spec, its figures and the evaluations spent.
fn climb(
    family: &Family,
    gains: &Gains,
    base: usize,
    x0: Vec<f64>,
    which: usize,
    step0: f64,
) -> Result<(MemberSpec, (f64, f64), usize)> {
    let fig = |v: (f64, f64)| if which == 0 { v.0 } else { v.1 };
    let mut x = x0;
    let mut spec = spec_at(family, base, &x);
    let mut best = member_figures(family, &spec, gains)?;
    let mut evals = 1;
    let mut h = step0;
    while h >= MIN_STEP && evals < MAX_EVALS_PER_START && fig(best).is_finite() {
        let mut moved = false;
        'dirs: for d in 0..x.len() {
            for s in [1.0, -1.0] {
                let mut y = x.clone();
                y[d] = (y[d] + s * h).clamp(0.0, 1.0);
                if y[d] == x[d] {
                    continue;
                }
                let sy = spec_at(family, base, &y);
                let v = member_figures(family, &sy, gains)?;
                evals += 1;
                if !fig(v).is_finite() || fig(v) > fig(best) {
                    (x, spec, best) = (y, sy, v);
                    moved = true;
                    break 'dirs;
                }
                if evals >= MAX_EVALS_PER_START {
                    break 'dirs;
                }
            }
        }
        if !moved {
            h *= 0.5;
        }
    }
    Ok((spec, best, evals))
}

/// The worst case of `gains` over the family's continuous ranges: compass searches for `J_S` and
/// for `J_R` from every corner of every base plant's box and from `seeds` (the grid's worst
/// members). `None` when the family has no range (its members are all there is).
pub fn search(family: &Family, gains: &Gains, seeds: &[MemberSpec], grid_points: usize) -> Result<Option<RangeSearch>> {
    let r = &family.ranges;
    let dims = usize::from(r.gain.is_some()) + usize::from(r.delay.is_some());
    if dims == 0 {
        return Ok(None);
    }
    let mut starts: Vec<(usize, Vec<f64>, usize)> = Vec::new();
    for base in 0..family.bases.len() {
        for c in 0..1usize << dims {
            let x: Vec<f64> = (0..dims).map(|d| ((c >> d) & 1) as f64).collect();
            for which in 0..2 {
                starts.push((base, x.clone(), which));
            }
        }
    }
    for (which, s) in seeds.iter().enumerate().take(2) {
        starts.push((s.base, coords_of(family, s), which));
    }
    starts.dedup();
    let step0 = 0.5 / (grid_points.max(2) - 1) as f64;
    let found: Vec<(MemberSpec, (f64, f64), usize)> = starts
        .par_iter()
        .map(|(base, x, which)| climb(family, gains, *base, x.clone(), *which, step0))
        .collect::<Result<_>>()?;
    let pick = |which: usize| {
        let f = |v: &(f64, f64)| if which == 0 { v.0 } else { v.1 };
        (0..found.len()).fold(0, |b, i| if f(&found[i].1) > f(&found[b].1) { i } else { b })
    };
    let (i, j) = (pick(0), pick(1));
    Ok(Some(RangeSearch {
        starts: starts.len(),
        evaluations: found.iter().map(|f| f.2).sum(),
        worst_js: found[i].1 .0,
        worst_js_spec: found[i].0.clone(),
        worst_js_member: found[i].0.label.clone(),
        worst_jr: found[j].1 .1,
        worst_jr_spec: found[j].0.clone(),
        worst_jr_member: found[j].0.label.clone(),
        all_stable: found.iter().all(|f| f.1 .0.is_finite() && f.1 .1.is_finite()),
        sampled: family.setup.loop_.autopilot().is_some(),
    }))
}
