//! Autopilot profiles: the fixed elements of PX4's and ArduPilot's attitude and rate loops
//! (filters, loop rates, where the D term acts, limits), the mapping between attune's cascade
//! gains and the autopilots' parameters, and their documented ranges.
//!
//! A [`Profile`] starts from one release's defaults, takes the vehicle's own values from a
//! parameter file ([`Profile::apply`]) and the user's overrides ([`Profile::set`]), and records
//! where every value came from. [`Profile::loop_model`] turns it into the law's
//! [`LoopElements`], the D filter and the delay that sampling adds; [`Profile::export`] turns
//! gains into parameters, clamped to the documented ranges. The sources behind every element
//! and default are cited in [`px4`], [`ardupilot`] and `docs/autopilots.md`.

pub mod ardupilot;
pub mod params;
pub mod px4;
mod release;

use crate::arch::{Arch, Gains, LoopElements};
use crate::axis::Axis;
use crate::error::{Error, Result};
pub use params::{ParamFile, ParamFormat};
pub use release::{Autopilot, Frame, ProfileSpec};

/// Where a profile's value came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// The release's default.
    Default,
    /// The vehicle's parameter file.
    Params,
    /// The user's `--set`.
    Override,
}

impl Source {
    /// `default`, `params` or `set`.
    pub fn name(self) -> &'static str {
        match self {
            Source::Default => "default",
            Source::Params => "params",
            Source::Override => "set",
        }
    }
}

/// What a setting is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// One of the four tuned gains, or a parameter that scales them (PX4's `MC_*RATE_K`).
    Gain,
    /// A fixed element of the loop (a filter, a rate, a delay).
    Loop,
    /// A limit of the nonlinear loop (rate and integrator limits).
    Limit,
    /// A reference-path gain outside the feedback loop (feed-forward): reported, not modelled.
    Reference,
}

/// One value of a profile.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// The autopilot's parameter name (lower case for attune's own settings, such as
    /// `compute_delay_ms`).
    pub name: String,
    /// Its value, in the autopilot's unit.
    pub value: f64,
    /// The unit.
    pub unit: &'static str,
    /// Where the value came from.
    pub source: Source,
    /// What it is for.
    pub role: Role,
    /// The documented range `[lo, hi]` (`None`: unbounded above).
    pub range: (f64, Option<f64>),
    /// 0 is accepted outside the range and means "off" (ArduPilot's `AC_PID` filters: a
    /// cutoff of 0 disables the filter, and Copter 4.4 ships yaw `FLTD = 0` below its own
    /// documented minimum of 5 Hz).
    pub zero_is_off: bool,
}

impl Setting {
    /// `value` is within the documented range (or 0 where 0 means off).
    pub fn accepts(&self, value: f64) -> bool {
        (self.zero_is_off && value == 0.0) || (value >= self.range.0 && self.range.1.is_none_or(|hi| value <= hi))
    }

    /// The documented range as text, with "or 0 (off)" where 0 is accepted.
    pub fn range_text(&self) -> String {
        let r = range_text(self.range);
        if self.zero_is_off {
            format!("{r} or 0 (off)")
        } else {
            r
        }
    }

    /// 0 is accepted and means off ([`Setting::zero_is_off`]).
    pub(crate) fn off_at_zero(mut self) -> Setting {
        self.zero_is_off = true;
        self
    }
}

/// Which of the profile's elements the model's response already contains (a model identified
/// from the autopilot's own logged, filtered gyro and its stamped torque setpoint contains the
/// gyro filters and the sampling delay).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Included {
    /// The gyro filters (the model's output is the filtered rate).
    pub gyro_filter: bool,
    /// The hold and computation delay (the model's delay contains them).
    pub sampling: bool,
}

/// The loop a profile describes, ready for [`LoopModel::law`].
#[derive(Clone, Debug, PartialEq)]
pub struct LoopModel {
    /// The filters and where D acts.
    pub elements: LoopElements,
    /// The D-term filter `N` (rad/s).
    pub deriv_filter: f64,
    /// The delay sampling adds to the plant (s): half a sample of the rate loop's hold plus the
    /// computation delay.
    pub extra_delay: f64,
    /// The rate loop's rate (Hz).
    pub rate_hz: f64,
    /// The attitude loop's rate when it runs slower than the rate loop (Hz; PX4).
    pub attitude_hz: Option<f64>,
    /// The limit on the rate setpoint (rad/s), if any.
    pub rate_limit: Option<f64>,
    /// The limit on the integrator's contribution to the output (normalised units), if any.
    pub integrator_limit: Option<f64>,
    /// ArduPilot's sqrt controller on the attitude error: its second-order limit (rad/s²),
    /// `ATC_ACCEL_*_MAX / 2` clamped as `update_ang_vel_target_from_att_error` clamps it. The
    /// rate target is `P·e` only for `|e| ≤ limit/P²` ([`sqrt_controller`]). `None`: linear
    /// (PX4, or an acceleration limit of 0).
    pub sqrt_accel: Option<f64>,
    /// How each element was modelled, for the report.
    pub notes: Vec<String>,
    /// How the autopilot samples the loop: the check of every design in this loop.
    pub sampling: crate::loops::sampled::Sampling,
}

impl LoopModel {
    /// The cascade in this loop: its D filter and elements.
    pub fn law(&self) -> Result<crate::arch::ControlLaw> {
        crate::arch::ControlLaw::new(Arch::Cascade)
            .with_deriv_filter(Some(self.deriv_filter))?
            .with_elements(self.elements)
    }
}

/// ArduPilot's `sqrt_controller(error, p, second_ord_lim)` (`libraries/AP_Math/control.cpp`,
/// the same in Copter 4.4.4, 4.5.7 and 4.6.3): `p·error` for `|error| ≤ second_ord_lim/p²`,
/// beyond it `±√(2·second_ord_lim·(|error| − second_ord_lim/(2p²)))`, which continues it with the
/// same value and slope at the edge. (The source's final clamp to `|error|/dt` binds only for
/// `p > 1/dt`.)
pub fn sqrt_controller(error: f64, p: f64, second_ord_lim: f64) -> f64 {
    if !(second_ord_lim > 0.0) {
        return error * p;
    }
    if p == 0.0 {
        return error.signum() * (2.0 * second_ord_lim * error.abs()).sqrt();
    }
    let linear = second_ord_lim / (p * p);
    if error.abs() <= linear {
        error * p
    } else {
        error.signum() * (2.0 * second_ord_lim * (error.abs() - linear / 2.0)).sqrt()
    }
}

/// One exported parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportParam {
    /// Name.
    pub name: String,
    /// The value written.
    pub value: f64,
    /// The value before clamping to the documented range, when it was clamped.
    pub clamped_from: Option<f64>,
    /// The documented range.
    pub range: (f64, Option<f64>),
}

/// Gains as parameters, and the gains that will fly.
#[derive(Clone, Debug, PartialEq)]
pub struct Export {
    /// The parameters, in the autopilot's units.
    pub params: Vec<ExportParam>,
    /// The gains the parameters give, in the model's units (clamped and rounded as written).
    pub flown: Gains,
}

impl Export {
    /// True when some value was clamped.
    pub fn clamped(&self) -> bool {
        self.params.iter().any(|p| p.clamped_from.is_some())
    }
}

/// A profile: an autopilot release's settings for one axis, with the vehicle's values and
/// the user's overrides applied.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// Which autopilot and release.
    pub spec: ProfileSpec,
    /// The axis.
    pub axis: Axis,
    settings: Vec<Setting>,
}

impl Profile {
    /// The release's defaults for `axis`.
    pub fn new(spec: ProfileSpec, axis: Axis) -> Profile {
        let settings = match spec.autopilot {
            Autopilot::Px4 => px4::settings(spec.version, axis),
            Autopilot::ArduPilot => ardupilot::settings(spec.version, axis),
        };
        Profile { spec, axis, settings }
    }

    /// Every setting.
    pub fn settings(&self) -> &[Setting] {
        &self.settings
    }

    /// True when the release has the setting.
    pub fn has(&self, name: &str) -> bool {
        self.settings.iter().any(|s| s.name == name)
    }

    /// A setting's value (every name the profile's own code asks for exists).
    pub fn get(&self, name: &str) -> f64 {
        self.settings.iter().find(|s| s.name == name).map(|s| s.value).unwrap_or_else(|| panic!("profile has {name}"))
    }

    /// Takes the vehicle's values from a parameter file. Returns the names the profile needs
    /// but the file lacks (they keep their defaults).
    pub fn apply(&mut self, params: &ParamFile) -> Vec<String> {
        let mut missing = Vec::new();
        for s in &mut self.settings {
            if s.name.chars().next().is_some_and(|c| c.is_ascii_lowercase()) {
                continue; // attune's own settings are not autopilot parameters
            }
            match params.get(&s.name) {
                Some(v) => {
                    s.value = v;
                    s.source = Source::Params;
                }
                None => missing.push(s.name.clone()),
            }
        }
        missing
    }

    /// Overrides one setting (`--set NAME=VALUE`).
    pub fn set(&mut self, name: &str, value: f64) -> Result<()> {
        let known: Vec<String> = self.settings.iter().map(|s| s.name.clone()).collect();
        let s = self.settings.iter_mut().find(|s| s.name == name).ok_or_else(|| {
            Error::InvalidArgument(format!(
                "`{name}` is not a setting of the {} {} profile for {}; known: {}",
                self.spec.autopilot.display(),
                self.spec.version,
                self.axis.name(),
                known.join(", ")
            ))
        })?;
        if !(value.is_finite() && value >= 0.0) {
            return Err(Error::InvalidArgument(format!("{name} = {value} must be finite and >= 0")));
        }
        if !s.accepts(value) {
            return Err(Error::InvalidArgument(format!(
                "{name} = {value} is outside its documented range {}",
                s.range_text()
            )));
        }
        if params::INTEGER_PARAMS.contains(&name) && value.fract() != 0.0 {
            // Tuned at the value that will be written: an integer parameter is written rounded.
            return Err(Error::InvalidArgument(format!(
                "{name} = {value}: an integer parameter; give a whole number (it would be written as {})",
                value.round()
            )));
        }
        s.value = value;
        s.source = Source::Override;
        Ok(())
    }

    /// The loop the profile describes; `included` names what the model already contains.
    pub fn loop_model(&self, included: Included) -> Result<LoopModel> {
        for s in &self.settings {
            if !s.accepts(s.value) && s.role != Role::Gain {
                return Err(Error::InvalidArgument(format!(
                    "{} = {} {} is outside its documented range {}",
                    s.name,
                    crate::fmt_short(s.value, 6),
                    s.unit,
                    s.range_text()
                )));
            }
        }
        match self.spec.autopilot {
            Autopilot::Px4 => px4::loop_model(self, included),
            Autopilot::ArduPilot => ardupilot::loop_model(self, included),
        }
    }

    /// The parameters of `gains` (model units; `nm_per_unit` converts a torque-input model's
    /// gains to the autopilot's normalised output), clamped to the documented ranges.
    pub fn export(&self, gains: &Gains, nm_per_unit: f64) -> Result<Export> {
        if gains.arch != Arch::Cascade {
            return Err(Error::InvalidArgument(format!(
                "the PI-like law has no {} equivalent (its rate loop has no integral of the attitude error and no \
                 K_wI); only the cascade can be exported",
                self.spec.autopilot.display()
            )));
        }
        if !(nm_per_unit.is_finite() && nm_per_unit > 0.0) {
            return Err(Error::InvalidArgument(format!("torque per unit command {nm_per_unit} must be > 0")));
        }
        let map = self.gain_map();
        let [kp, ki, kd, kr] = gains.values;
        let model = [kr, kp / nm_per_unit, ki / nm_per_unit, kd / nm_per_unit];
        let mut params = Vec::new();
        let mut flown = [0.0; 4];
        for (k, name) in map.iter().enumerate() {
            let range = self.range_of(name);
            let v = params::as_written(model[k]);
            let c = v.max(range.0).min(range.1.unwrap_or(f64::INFINITY));
            let c = params::as_written(c);
            params.push(ExportParam { name: name.clone(), value: c, clamped_from: (c != v).then_some(v), range });
            flown[k] = c;
        }
        for (name, v) in self.fixed_params() {
            params.push(ExportParam { name, value: v, clamped_from: None, range: (v, Some(v)) });
        }
        // The loop the design was tuned in: its filters and rates go to the vehicle too (an
        // export with the vehicle's --params drops those it already has).
        for st in self.settings.iter().filter(|st| st.role == Role::Loop && is_autopilot_name(&st.name)) {
            params.push(ExportParam { name: st.name.clone(), value: st.value, clamped_from: None, range: st.range });
        }
        let [kr, kp, ki, kd] = flown;
        let flown = Gains::new(Arch::Cascade, [kp * nm_per_unit, ki * nm_per_unit, kd * nm_per_unit, kr])?;
        Ok(Export { params, flown })
    }

    /// The vehicle's gains (from its parameter file, as applied, and `--set`), in model units;
    /// the names the file lacks and no `--set` gave (release defaults used) come second.
    pub fn vehicle_gains(&self, params: &ParamFile, nm_per_unit: f64) -> Result<(Gains, Vec<String>)> {
        let mut missing = Vec::new();
        let mut val = |name: &str| {
            let s = self.settings.iter().find(|s| s.name == name).expect("gain settings exist");
            if params.get(name).is_none() && s.source == Source::Default {
                missing.push(name.to_string());
            }
            s.value
        };
        let map = self.gain_map();
        let v: Vec<f64> = map.iter().map(|n| val(n)).collect();
        let scale = match self.spec.autopilot {
            Autopilot::Px4 => val(&px4::rate_name(self.axis, "K")),
            Autopilot::ArduPilot => 1.0,
        };
        let (kr, kp, ki, kd) = (v[0], v[1] * scale, v[2] * scale, v[3] * scale);
        let g = Gains::new(Arch::Cascade, [kp * nm_per_unit, ki * nm_per_unit, kd * nm_per_unit, kr])?;
        Ok((g, missing))
    }

    /// The documented ranges of `[K_P, K_I, K_D, K̃_R]` (the order of the cascade's gains) in
    /// the model's units.
    pub fn gain_ranges(&self, nm_per_unit: f64) -> [(f64, Option<f64>); 4] {
        let [kr, kp, ki, kd] = self.gain_map().map(|n| self.range_of(&n));
        let torque = |r: (f64, Option<f64>)| (r.0 * nm_per_unit, r.1.map(|h| h * nm_per_unit));
        [torque(kp), torque(ki), torque(kd), kr]
    }

    /// The parameter names of `[K̃_R, K_P, K_I, K_D]`.
    pub fn gain_map(&self) -> [String; 4] {
        match self.spec.autopilot {
            Autopilot::Px4 => px4::gain_map(self.axis),
            Autopilot::ArduPilot => ardupilot::gain_map(self.axis),
        }
    }

    /// Parameters an export writes with a fixed value (PX4's `MC_*RATE_K = 1`).
    fn fixed_params(&self) -> Vec<(String, f64)> {
        match self.spec.autopilot {
            Autopilot::Px4 => vec![(px4::rate_name(self.axis, "K"), 1.0)],
            Autopilot::ArduPilot => Vec::new(),
        }
    }

    fn range_of(&self, name: &str) -> (f64, Option<f64>) {
        self.settings.iter().find(|s| s.name == name).map_or((0.0, None), |s| s.range)
    }

    /// Header lines for an exported file and the report: release, assumptions, sources.
    pub fn describe(&self) -> Vec<String> {
        let mut out = vec![format!(
            "{} parameters as of release {}{}; the loop was modelled with:",
            self.spec.autopilot.display(),
            self.spec.version,
            if self.spec.version_given { "" } else { " (assumed: name the release, e.g. px4@1.15)" }
        )];
        for s in self.settings.iter().filter(|s| s.role != Role::Gain && s.role != Role::Reference) {
            let unit = if s.unit.is_empty() { String::new() } else { format!(" {}", s.unit) };
            out.push(format!("  {} = {}{unit} ({})", s.name, crate::fmt_short(s.value, 6), s.source.name()));
        }
        out
    }
}

/// An autopilot parameter (upper case) rather than one of attune's own settings.
pub fn is_autopilot_name(name: &str) -> bool {
    name.chars().next().is_some_and(|c| c.is_ascii_uppercase())
}

/// `[lo, hi]` or `[lo, ∞)`.
pub fn range_text(r: (f64, Option<f64>)) -> String {
    match r.1 {
        Some(hi) => format!("[{}, {}]", crate::fmt_short(r.0, 6), crate::fmt_short(hi, 6)),
        None => format!("[{}, inf)", crate::fmt_short(r.0, 6)),
    }
}

/// The delay sampling adds (half a sample of the loop's hold plus the computation delay), or 0
/// when the model already holds it; the note says which.
pub(crate) fn sampling_delay(
    loop_name: &str,
    rate_hz: f64,
    compute_s: f64,
    included: Included,
    notes: &mut Vec<String>,
) -> f64 {
    if included.sampling {
        notes.push(format!("{loop_name} hold and computation delay: in the model's delay, not added"));
        return 0.0;
    }
    let t = 0.5 / rate_hz + compute_s;
    notes.push(format!(
        "{loop_name} at {} Hz: hold (half a sample) + computation = {} ms added to the delay",
        crate::fmt_short(rate_hz, 4),
        crate::fmt_short(t * 1e3, 4)
    ));
    t
}

/// Parameters that take effect only after a reboot: PX4's `IMU_GYRO_RATEMAX` and
/// `IMU_INTEG_RATE` (`@reboot_required true` in `imu_gyro_parameters.c`, `imu_parameters.c`),
/// ArduPilot's `SCHED_LOOP_RATE` (`@RebootRequired`) and `INS_GYRO_FILTER` ("takes effect on the
/// next reboot", `AP_InertialSensor.cpp`).
pub fn needs_reboot(name: &str) -> bool {
    matches!(name, "IMU_GYRO_RATEMAX" | "IMU_INTEG_RATE" | "SCHED_LOOP_RATE" | "INS_GYRO_FILTER")
}

/// `2π f`.
pub(crate) fn rad(hz: f64) -> f64 {
    2.0 * std::f64::consts::PI * hz
}

/// A setting with the release's default.
pub(crate) fn setting(name: &str, value: f64, unit: &'static str, role: Role, range: (f64, Option<f64>)) -> Setting {
    Setting { name: name.to_string(), value, unit, source: Source::Default, role, range, zero_is_off: false }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_names_and_releases() {
        let p = ProfileSpec::parse("px4").unwrap();
        assert_eq!((p.autopilot, p.version, p.version_given), (Autopilot::Px4, "1.15", false));
        let p = ProfileSpec::parse("PX4@v1.16").unwrap();
        assert_eq!((p.version, p.version_given), ("1.16", true));
        assert_eq!(ProfileSpec::parse("ardupilot@4.4").unwrap().autopilot, Autopilot::ArduPilot);
        for bad in ["betaflight", "px4@2.0", "ardupilot@3.6"] {
            assert!(ProfileSpec::parse(bad).is_err(), "{bad}");
        }
        // Defaults that changed between releases (the tagged sources: 1.16.x still has 30 Hz;
        // an earlier reading that put the change in 1.16 was an inference from PR dates).
        let dgyro = |v: &str| Profile::new(ProfileSpec::parse(v).unwrap(), Axis::Pitch).get("IMU_DGYRO_CUTOFF");
        assert_eq!((dgyro("px4@1.15"), dgyro("px4@1.16"), dgyro("px4@1.17")), (30.0, 30.0, 20.0));
        let yaw_fltd = |v: &str| Profile::new(ProfileSpec::parse(v).unwrap(), Axis::Yaw).get("ATC_RAT_YAW_FLTD");
        assert_eq!((yaw_fltd("ardupilot@4.4"), yaw_fltd("ardupilot@4.5")), (0.0, 20.0));
    }

    #[test]
    fn overrides_params_and_sources() {
        let mut p = Profile::new(ProfileSpec::parse("px4").unwrap(), Axis::Roll);
        assert!(p.set("MC_PITCHRATE_P", 0.1).is_err(), "another axis's parameter");
        assert!(p.set("IMU_GYRO_CUTOFF", -1.0).is_err());
        p.set("IMU_GYRO_CUTOFF", 60.0).unwrap();
        let f = ParamFile::parse("IMU_DGYRO_CUTOFF,25\nMC_ROLLRATE_K,2\nMC_ROLLRATE_P,0.1\n").unwrap();
        let missing = p.apply(&f);
        assert!(
            missing.contains(&"IMU_GYRO_RATEMAX".to_string()) && !missing.contains(&"compute_delay_ms".to_string())
        );
        let src = |n: &str| p.settings().iter().find(|s| s.name == n).unwrap().source;
        assert_eq!((src("IMU_DGYRO_CUTOFF"), src("IMU_GYRO_RATEMAX")), (Source::Params, Source::Default));
        // The vehicle's rate gains are K times P, I, D.
        let (g, _) = p.vehicle_gains(&f, 1.0).unwrap();
        assert!((g.values[0] - 0.2).abs() < 1e-15);
        // A setting outside its documented range is refused, by --set and from a file.
        assert!(p.set("IMU_GYRO_RATEMAX", 20.0).unwrap_err().to_string().contains("[100, 2000]"));
        p.apply(&ParamFile::parse("IMU_GYRO_RATEMAX,20\n").unwrap());
        assert!(p.loop_model(Included::default()).unwrap_err().to_string().contains("IMU_GYRO_RATEMAX"));
    }

    #[test]
    fn the_sqrt_controller_is_ardupilot_s() {
        // At the defaults (P = 4.5, ATC_ACCEL_P_MAX 110000 cdeg/s² halved: 9.5993 rad/s²) it is
        // linear up to 0.474 rad (27.16°), where the rate target is 2.133 rad/s.
        let (p, a) = (4.5, 550f64.to_radians());
        let edge = a / (p * p);
        assert!((edge.to_degrees() - 27.16).abs() < 0.005, "{}", edge.to_degrees());
        assert_eq!(sqrt_controller(0.5 * edge, p, a), 0.5 * edge * p);
        assert!((sqrt_controller(edge, p, a) - 2.133).abs() < 1e-3);
        // Continuous in value and slope at the edge, odd, and below the line beyond it.
        let (lo, hi) = (sqrt_controller(edge * (1.0 - 1e-9), p, a), sqrt_controller(edge * (1.0 + 1e-9), p, a));
        assert!((hi - lo).abs() < 1e-8);
        let slope = (sqrt_controller(edge * 1.001, p, a) - sqrt_controller(edge, p, a)) / (edge * 0.001);
        assert!((slope - p).abs() < 0.01 * p, "{slope}");
        assert_eq!(sqrt_controller(-2.0, p, a), -sqrt_controller(2.0, p, a));
        assert!(sqrt_controller(2.0, p, a) < 2.0 * p);
        assert!((sqrt_controller(2.0, p, a) - (2.0 * a * (2.0 - edge / 2.0)).sqrt()).abs() < 1e-12);
        // No limit: linear.
        assert_eq!(sqrt_controller(2.0, p, 0.0), 2.0 * p);
    }

    #[test]
    fn export_clamps_to_the_documented_range_and_converts_torque_units() {
        let p = Profile::new(ProfileSpec::parse("px4").unwrap(), Axis::Roll);
        let g = Gains::new(Arch::Cascade, [0.06, 0.024, 0.0024, 14.0]).unwrap();
        // A torque model with 0.12 N·m per unit: K_P = 0.06 N·m/(rad/s) is 0.5 per unit.
        let e = p.export(&g, 0.12).unwrap();
        let get = |n: &str| e.params.iter().find(|x| x.name == n).unwrap().clone();
        assert_eq!(get("MC_ROLL_P").value, 12.0);
        assert_eq!(get("MC_ROLL_P").clamped_from, Some(14.0));
        assert!((get("MC_ROLLRATE_P").value - 0.5).abs() < 1e-12 && get("MC_ROLLRATE_P").clamped_from.is_none());
        assert!((get("MC_ROLLRATE_D").value - 0.01).abs() < 1e-15, "roll D is capped at 0.01");
        assert_eq!(get("MC_ROLLRATE_K").value, 1.0);
        assert!(e.clamped());
        // The gains that fly, back in model units.
        assert_eq!(e.flown.values[3], 12.0);
        assert!((e.flown.values[2] - 0.0012).abs() < 1e-15);
        let pi = Gains::new(Arch::Pi, [1.0, 1.0, 1.0, 1.0]).unwrap();
        assert!(p.export(&pi, 1.0).is_err());
    }
}
