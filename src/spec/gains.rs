//! Gains files: what `tune` writes and `tune analyze` / `tune simulate` read back.
//!
//! One axis:
//!
//! ```toml
//! arch = "cascade"            # or "pi"
//! deriv_filter = 200.0        # optional, rad/s (cascade); absent = pure derivative
//! [gains]
//! kp = 0.1416
//! ki = 0.2545
//! kd = 0.00242
//! kr = 12.68                  # K̃_R of this axis (eq 25)
//! [report]                    # optional, informative (J_S, bandwidths, …); not read back
//! ```
//!
//! Three axes: `[roll]`, `[pitch]`, `[yaw]` tables in place of `[gains]`, each with the
//! axis's gains, and `[k_r]` with the diagonal `K_R` of the nonlinear law (`roll`, `pitch`,
//! `yaw`; the inverse of eq 25 applied to the three `K̃_R`).

use super::{finite, parse_toml, Axis};
use crate::arch::{Arch, Gains};
use crate::error::SpecError;
use serde::Deserialize;
use std::collections::BTreeMap;

/// A parsed gains file.
#[derive(Clone, Debug, PartialEq)]
pub struct GainsFile {
    /// The law.
    pub arch: Arch,
    /// Derivative filter `N` (rad/s) the gains were tuned with, if any.
    pub deriv_filter: Option<f64>,
    /// Gains of a single, unnamed axis (`[gains]`).
    pub single: Option<Gains>,
    /// Per-axis gains (`[roll]`, `[pitch]`, `[yaw]`).
    pub axes: BTreeMap<AxisKey, Gains>,
    /// The diagonal `K_R` of the law, when given.
    pub k_r: Option<[f64; 3]>,
    /// The autopilot loop the gains were tuned in (`px4@1.15`), when they were.
    pub autopilot: Option<String>,
}

/// Ordering key for axes (roll, pitch, yaw).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct AxisKey(pub usize);

impl AxisKey {
    /// The axis.
    pub fn axis(self) -> Axis {
        Axis::ALL[self.0]
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Doc {
    arch: Option<String>,
    deriv_filter: Option<f64>,
    model: Option<String>,
    requirement: Option<String>,
    axis: Option<Axis>,
    attune: Option<String>,
    gains: Option<BTreeMap<String, f64>>,
    roll: Option<BTreeMap<String, f64>>,
    pitch: Option<BTreeMap<String, f64>>,
    yaw: Option<BTreeMap<String, f64>>,
    k_r: Option<KrDoc>,
    report: Option<toml::Table>,
    autopilot: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct KrDoc {
    roll: f64,
    pitch: f64,
    yaw: f64,
}

/// Reads the four gains of `arch` from a `name → value` map (every name required, no other).
pub fn gains_from_map(arch: Arch, table: &str, map: &BTreeMap<String, f64>) -> Result<Gains, SpecError> {
    let mut v = [0.0; 4];
    for key in map.keys() {
        if arch.gain_index(key).is_none() {
            return Err(SpecError::new(
                format!("{table}.{key}"),
                format!("unknown gain for the {} law (expected {})", arch.name(), arch.gain_names().join(", ")),
            ));
        }
    }
    for (i, name) in arch.gain_names().iter().enumerate() {
        let key = format!("{table}.{name}");
        let x = *map.get(*name).ok_or_else(|| SpecError::new(&key, "missing"))?;
        finite(&key, x)?;
        if x < 0.0 {
            return Err(SpecError::new(&key, format!("{x} is negative; gains are >= 0")));
        }
        v[i] = x;
    }
    Ok(Gains { arch, values: v })
}

/// Parses `kp=0.142,ki=0.287,kd=0.00263,kr=12.5` (the `--gains` shorthand).
pub fn parse_inline(arch: Arch, text: &str) -> Result<Gains, SpecError> {
    let mut map = BTreeMap::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (k, v) = part
            .split_once('=')
            .ok_or_else(|| SpecError::new(part, "expected name=value (e.g. kp=0.14,ki=0.29,kd=0.0026,kr=12.5)"))?;
        let x: f64 =
            v.trim().parse().map_err(|_| SpecError::new(k.trim(), format!("`{}` is not a number", v.trim())))?;
        if map.insert(k.trim().to_string(), x).is_some() {
            return Err(SpecError::new(k.trim(), "given twice"));
        }
    }
    gains_from_map(arch, "gains", &map).map_err(|e| SpecError::new(e.key.trim_start_matches("gains."), e.reason))
}

impl GainsFile {
    /// Parses a gains document.
    pub fn parse(text: &str) -> Result<GainsFile, SpecError> {
        let doc: Doc = parse_toml(text)?;
        let _ = (&doc.model, &doc.requirement, &doc.axis, &doc.attune, &doc.report);
        let arch_s = doc.arch.ok_or_else(|| SpecError::new("arch", "missing (\"cascade\" or \"pi\")"))?;
        let arch = Arch::parse(&arch_s)
            .ok_or_else(|| SpecError::new("arch", format!("unknown law `{arch_s}`: use \"cascade\" or \"pi\"")))?;
        if let Some(n) = doc.deriv_filter {
            if arch != Arch::Cascade {
                return Err(SpecError::new("deriv_filter", "only the cascade has a derivative filter"));
            }
            if !n.is_finite() || n <= 0.0 {
                return Err(SpecError::new("deriv_filter", format!("{n} rad/s must be > 0")));
            }
        }
        let single = doc.gains.as_ref().map(|m| gains_from_map(arch, "gains", m)).transpose()?;
        let mut axes = BTreeMap::new();
        for (i, (name, m)) in [("roll", &doc.roll), ("pitch", &doc.pitch), ("yaw", &doc.yaw)].into_iter().enumerate() {
            if let Some(m) = m {
                axes.insert(AxisKey(i), gains_from_map(arch, name, m)?);
            }
        }
        if single.is_some() && !axes.is_empty() {
            return Err(SpecError::new("gains", "give either [gains] (one axis) or [roll]/[pitch]/[yaw], not both"));
        }
        if single.is_none() && axes.is_empty() {
            return Err(SpecError::new("gains", "missing: give [gains] or [roll], [pitch], [yaw]"));
        }
        let k_r = match doc.k_r {
            Some(k) => {
                for (n, v) in [("k_r.roll", k.roll), ("k_r.pitch", k.pitch), ("k_r.yaw", k.yaw)] {
                    finite(n, v)?;
                }
                Some([k.roll, k.pitch, k.yaw])
            }
            None => None,
        };
        Ok(GainsFile { arch, deriv_filter: doc.deriv_filter, single, axes, k_r, autopilot: doc.autopilot })
    }

    /// The gains for `axis`: the per-axis table if present, else the single `[gains]`.
    pub fn for_axis(&self, axis: Option<Axis>) -> Result<Gains, SpecError> {
        if let Some(g) = self.single {
            return Ok(g);
        }
        match axis {
            Some(a) => self
                .axes
                .get(&AxisKey(a.index()))
                .copied()
                .ok_or_else(|| SpecError::new(a.name(), format!("no [{}] table in this gains file", a.name()))),
            None if self.axes.len() == 1 => Ok(*self.axes.values().next().expect("one")),
            None => Err(SpecError::new("", "this gains file has several axes: name the axis (the model's `axis` key)")),
        }
    }
}

/// Metadata and an informative report written with the gains.
#[derive(Clone, Debug, Default)]
pub struct GainsHeader {
    /// Model file the gains were tuned on.
    pub model: Option<String>,
    /// Requirement name.
    pub requirement: Option<String>,
    /// Axis.
    pub axis: Option<Axis>,
    /// The autopilot loop (`px4@1.15`) the gains were tuned in.
    pub autopilot: Option<String>,
    /// `[report]` entries (name, value).
    pub report: Vec<(String, toml::Value)>,
}

fn fnum(x: f64) -> String {
    // Shortest representation that reads back to the same bits.
    let s = format!("{x:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

fn write_table(out: &mut String, name: &str, g: &Gains) {
    out.push_str(&format!("\n[{name}]\n"));
    for (n, v) in g.named() {
        out.push_str(&format!("{n} = {}\n", fnum(v)));
    }
}

/// Writes a single-axis gains file.
pub fn write_single(arch: Arch, deriv_filter: Option<f64>, gains: &Gains, header: &GainsHeader) -> String {
    let mut s = preamble(arch, deriv_filter, header);
    write_table(&mut s, "gains", gains);
    write_report(&mut s, header);
    s
}

/// Writes a three-axis gains file with the law's diagonal `K_R`.
pub fn write_axes(
    arch: Arch,
    deriv_filter: Option<f64>,
    axes: &[(Axis, Gains)],
    k_r: Option<[f64; 3]>,
    header: &GainsHeader,
) -> String {
    let mut s = preamble(arch, deriv_filter, header);
    for (a, g) in axes {
        write_table(&mut s, a.name(), g);
    }
    if let Some(k) = k_r {
        s.push_str(&format!(
            "\n[k_r]   # diagonal K_R of the nonlinear law (inverse of eq 25)\nroll = {}\npitch = {}\nyaw = {}\n",
            fnum(k[0]),
            fnum(k[1]),
            fnum(k[2])
        ));
    }
    write_report(&mut s, header);
    s
}

fn preamble(arch: Arch, deriv_filter: Option<f64>, h: &GainsHeader) -> String {
    let mut s = format!("# attune {} gains file\n", env!("CARGO_PKG_VERSION"));
    s.push_str(&format!("arch = \"{}\"\n", arch.name()));
    if let Some(n) = deriv_filter {
        s.push_str(&format!("deriv_filter = {}\n", fnum(n)));
    }
    if let Some(m) = &h.model {
        s.push_str(&format!("model = {}\n", toml::Value::String(m.clone())));
    }
    if let Some(r) = &h.requirement {
        s.push_str(&format!("requirement = {}\n", toml::Value::String(r.clone())));
    }
    if let Some(a) = h.axis {
        s.push_str(&format!("axis = \"{}\"\n", a.name()));
    }
    if let Some(a) = &h.autopilot {
        s.push_str(&format!("autopilot = {}   # the loop the gains were tuned in\n", toml::Value::String(a.clone())));
    }
    s
}

fn write_report(s: &mut String, h: &GainsHeader) {
    if h.report.is_empty() {
        return;
    }
    s.push_str("\n[report]   # informative, not read back\n");
    for (k, v) in &h.report {
        s.push_str(&format!("{k} = {v}\n"));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_single_and_axes() {
        let g = Gains { arch: Arch::Cascade, values: [0.1416, 0.2545, 0.00242, 12.68] };
        let h = GainsHeader {
            autopilot: Some("px4@1.15".into()),
            model: Some("data/pitch.toml".into()),
            requirement: Some("hbw".into()),
            axis: Some(Axis::Pitch),
            report: vec![("js".into(), toml::Value::Float(1.07))],
        };
        let text = write_single(Arch::Cascade, None, &g, &h);
        let f = GainsFile::parse(&text).unwrap();
        assert_eq!(f.for_axis(None).unwrap(), g);
        let text =
            write_axes(Arch::Cascade, Some(200.0), &[(Axis::Roll, g), (Axis::Yaw, g)], Some([1.0, 2.0, 3.0]), &h);
        let f = GainsFile::parse(&text).unwrap();
        assert_eq!(f.deriv_filter, Some(200.0));
        assert_eq!(f.for_axis(Some(Axis::Yaw)).unwrap(), g);
        assert!(f.for_axis(Some(Axis::Pitch)).is_err());
        assert!(f.for_axis(None).is_err());
        assert_eq!(f.k_r, Some([1.0, 2.0, 3.0]));
    }

    #[test]
    fn errors() {
        let e = GainsFile::parse("arch = \"cascade\"\n[gains]\nkp = 1.0\nki = 1.0\nkd = 0.0\n").unwrap_err();
        assert_eq!(e.key, "gains.kr");
        let e = GainsFile::parse("arch = \"pi\"\n[gains]\nkp = 1.0\nki = 1.0\nkw = 0.0\nkr = 1.0\n").unwrap_err();
        assert_eq!(e.key, "gains.kp");
        let e = GainsFile::parse("arch = \"pid\"\n[gains]\n").unwrap_err();
        assert_eq!(e.key, "arch");
        assert_eq!(
            parse_inline(Arch::Pi, "kr=0.264,kw=0.0757,ki=0.3,kwi=0.039").unwrap().values,
            [0.264, 0.0757, 0.3, 0.039]
        );
        assert_eq!(parse_inline(Arch::Cascade, "kp=1,ki=2,kd=3").unwrap_err().key, "kr");
        assert_eq!(parse_inline(Arch::Cascade, "kp=1,ki=x,kd=3,kr=1").unwrap_err().key, "ki");
    }
}
