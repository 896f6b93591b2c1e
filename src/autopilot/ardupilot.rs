//! ArduPilot Copter's attitude and rate loops (one axis).
//!
//! Read from ArduPilot (see `docs/autopilots.md` §2):
//! * `libraries/AC_AttitudeControl/AC_AttitudeControl.cpp`: the angle loop's rate target is
//!   `sqrt_controller(e, ATC_ANG_*_P, …)`, linear (`ATC_ANG_*_P · e`) for small errors (27° on
//!   roll and pitch with the default acceleration limits), limited by `ATC_RATE_*_MAX`
//!   (deg/s, 0 = none);
//! * `libraries/AC_PID/AC_PID.cpp` (`update_all`): the target passes the first-order `FLTT`,
//!   the error `FLTT(target) − gyro` the first-order `FLTE`, and P, I **and D act on that
//!   filtered error**; D differentiates it and passes the first-order `FLTD`; the integrator is
//!   clamped at `IMAX` (output units); `FF` multiplies the filtered target, which carries the
//!   attitude loop's `ATC_ANG_*_P · e`: it is in the loop and modelled there;
//! * `libraries/AP_InertialSensor`: the gyro passes the two-pole low-pass `INS_GYRO_FILTER`;
//! * the rate and attitude loops both run at `SCHED_LOOP_RATE`;
//! * the parameter metadata (`@Range`) of `AC_AttitudeControl_Multi.cpp` for the ranges below.
//!
//! Unlike PX4 the D term also differentiates the attitude loop's target: the loop is not the
//! paper's cascade with other names, so it is modelled as it runs ([`LoopElements::d_on_error`]).
//! The yaw default of `FLTD` is 0 before 4.5 and 20 Hz from 4.5 (PR #26263); `FLTE` on yaw is
//! 2.5 Hz, a filter inside the yaw rate loop. A filter at 0 Hz is off (`calc_lowpass_alpha_dt`
//! returns 1); an unfiltered D is modelled as `N = 2·SCHED_LOOP_RATE` rad/s, as for PX4. For
//! synthesis the loop's hold is half a sample of `SCHED_LOOP_RATE` plus `compute_delay_ms`;
//! every design is then checked as AC_PID samples it ([`crate::loops::sampled`]: the filters
//! and the derivative as difference equations at the loop rate, the rate target one loop late
//! because Copter's fast loop runs the rate controller before the attitude update).

use super::{rad, setting, Included, LoopModel, Profile, Role, Setting};
use crate::arch::{FilterChain, LoopElements};
use crate::axis::Axis;
use crate::error::Result;
use crate::loops::sampled::{SampledLaw, Sampling};

/// Known releases.
pub const VERSIONS: &[&str] = &["4.4", "4.5", "4.6"];
/// Assumed when none is named.
pub const DEFAULT_VERSION: &str = "4.5";

fn ax(axis: Axis) -> &'static str {
    match axis {
        Axis::Roll => "RLL",
        Axis::Pitch => "PIT",
        Axis::Yaw => "YAW",
    }
}

fn rat(axis: Axis, what: &str) -> String {
    format!("ATC_RAT_{}_{what}", ax(axis))
}

fn accel_max_name(axis: Axis) -> &'static str {
    match axis {
        Axis::Roll => "ATC_ACCEL_R_MAX",
        Axis::Pitch => "ATC_ACCEL_P_MAX",
        Axis::Yaw => "ATC_ACCEL_Y_MAX",
    }
}

fn rate_max_name(axis: Axis) -> &'static str {
    match axis {
        Axis::Roll => "ATC_RATE_R_MAX",
        Axis::Pitch => "ATC_RATE_P_MAX",
        Axis::Yaw => "ATC_RATE_Y_MAX",
    }
}

/// `[K̃_R, K_P, K_I, K_D]` as ArduPilot parameters.
pub fn gain_map(axis: Axis) -> [String; 4] {
    [format!("ATC_ANG_{}_P", ax(axis)), rat(axis, "P"), rat(axis, "I"), rat(axis, "D")]
}

/// The settings of `version` for `axis`, with their `@Range`s.
pub fn settings(version: &str, axis: Axis) -> Vec<Setting> {
    let [ang, p, i, d] = gain_map(axis);
    let yaw = axis == Axis::Yaw;
    let old = version == "4.4";
    let (p_def, p_range) = if yaw { (0.18, (0.1, Some(2.5))) } else { (0.135, (0.01, Some(0.5))) };
    let (i_def, i_range) = if yaw { (0.018, (0.01, Some(1.0))) } else { (0.135, (0.01, Some(2.0))) };
    let (d_def, d_max) = if yaw { (0.0, 0.02) } else { (0.0036, 0.05) };
    let fltd = if yaw && old { 0.0 } else { 20.0 };
    let flte = if yaw { 2.5 } else { 0.0 };
    // AC_AttitudeControl_Multi.cpp's @Range (the same in 4.4.4, 4.5.7 and 4.6.3); 0 turns a
    // filter off and is accepted too (4.4 ships yaw FLTD = 0).
    let (fltt_range, flte_range, fltd_range) = if yaw {
        ((1.0, Some(50.0)), (0.0, Some(20.0)), (5.0, Some(50.0)))
    } else {
        ((5.0, Some(100.0)), (0.0, Some(100.0)), (5.0, Some(100.0)))
    };
    vec![
        // ATC_ANG_*_P: 3-12 on every axis and release (6 is ArduSub's yaw maximum).
        setting(&ang, 4.5, "1/s", Role::Gain, (3.0, Some(12.0))),
        setting(&p, p_def, "s/rad", Role::Gain, p_range),
        setting(&i, i_def, "1/rad", Role::Gain, i_range),
        setting(&d, d_def, "s²/rad", Role::Gain, (0.0, Some(d_max))),
        setting(&rat(axis, "FF"), 0.0, "s/rad", Role::Reference, (0.0, Some(0.5))),
        setting(&rat(axis, "FLTT"), 20.0, "Hz", Role::Loop, fltt_range).off_at_zero(),
        setting(&rat(axis, "FLTE"), flte, "Hz", Role::Loop, flte_range).off_at_zero(),
        setting(&rat(axis, "FLTD"), fltd, "Hz", Role::Loop, fltd_range).off_at_zero(),
        setting("INS_GYRO_FILTER", 20.0, "Hz", Role::Loop, (0.0, Some(256.0))),
        setting("SCHED_LOOP_RATE", 400.0, "Hz", Role::Loop, (50.0, Some(2000.0))),
        setting("compute_delay_ms", 0.0, "ms", Role::Loop, (0.0, Some(50.0))),
        setting(rate_max_name(axis), 0.0, "deg/s", Role::Limit, (0.0, Some(1080.0))),
        setting(&rat(axis, "IMAX"), 0.5, "", Role::Limit, (0.0, Some(1.0))),
        // AC_AttitudeControl.cpp @Range, defaults AC_ATTITUDE_CONTROL_ACCEL_{RP,Y}_MAX_DEFAULT_CDSS.
        if yaw {
            setting(accel_max_name(axis), 27000.0, "cdeg/s²", Role::Limit, (0.0, Some(72000.0)))
        } else {
            setting(accel_max_name(axis), 110000.0, "cdeg/s²", Role::Limit, (0.0, Some(180000.0)))
        },
    ]
}

/// The loop of an ArduPilot profile.
pub fn loop_model(p: &Profile, included: Included) -> Result<LoopModel> {
    let axis = p.axis;
    let mut notes = vec![
        "D acts on the filtered rate error (AC_PID), so it also differentiates the angle loop's target".to_string(),
    ];
    let rate_hz = p.get("SCHED_LOOP_RATE");
    let lp1 = |hz: f64| FilterChain { lowpass1: (hz > 0.0).then(|| rad(hz)), ..FilterChain::NONE };
    let mut rate_filter = FilterChain::NONE;
    if included.gyro_filter {
        notes.push("gyro filter (INS_GYRO_FILTER): in the model, not added".into());
    } else {
        let f = p.get("INS_GYRO_FILTER");
        if f > 0.0 {
            rate_filter.lowpass2 = Some(rad(f));
            notes.push(format!("INS_GYRO_FILTER: 2-pole low-pass at {} Hz on the gyro", crate::fmt_short(f, 4)));
        }
    }
    let (ft, fe, fd) = (p.get(&rat(axis, "FLTT")), p.get(&rat(axis, "FLTE")), p.get(&rat(axis, "FLTD")));
    for (name, f) in [("FLTT", ft), ("FLTE", fe), ("FLTD", fd)] {
        if f > 0.0 {
            notes.push(format!("{}: 1st-order low-pass at {} Hz", rat(axis, name), crate::fmt_short(f, 4)));
        }
    }
    let deriv_filter = if fd > 0.0 {
        rad(fd)
    } else {
        notes
            .push(format!("{} = 0: unfiltered derivative, modelled as N = 2·SCHED_LOOP_RATE rad/s", rat(axis, "FLTD")));
        2.0 * rate_hz
    };
    let compute = p.get("compute_delay_ms") * 1e-3;
    let extra_delay = super::sampling_delay("loop", rate_hz, compute, included, &mut notes);
    let rate_ff = p.get(&rat(axis, "FF"));
    if rate_ff != 0.0 {
        notes.push(format!(
            "{} = {}: it multiplies the FLTT-filtered target, which carries {}·e, so it is in the attitude loop \
             (modelled)",
            rat(axis, "FF"),
            crate::fmt_short(rate_ff, 4),
            gain_map(axis)[0]
        ));
    }
    let rmax = p.get(rate_max_name(axis));
    // update_ang_vel_target_from_att_error: sqrt_controller(e, ANG_P, clamp(accel/2)), the
    // accel in rad/s² (cdeg/s² × 0.01), clamped to 40-720 deg/s² (roll, pitch) or 10-120 (yaw).
    let accel = p.get(accel_max_name(axis));
    let (lo, hi) = if axis == Axis::Yaw { (10.0, 120.0) } else { (40.0, 720.0) };
    let sqrt_accel = (accel > 0.0).then(|| (accel * 0.01 / 2.0).clamp(lo, hi).to_radians());
    if let Some(a) = sqrt_accel {
        notes.push(format!(
            "{}: the attitude loop's sqrt controller is linear for errors below {}/{}² rad ({}° at the \
             default P of 4.5); larger errors get a slower, square-root rate target",
            accel_max_name(axis),
            crate::fmt_short(a, 4),
            gain_map(axis)[0],
            crate::fmt_short((a / (4.5 * 4.5)).to_degrees(), 3)
        ));
    }
    // Copter's fast loop runs the rate controller before the attitude update: the target is
    // the one computed a loop earlier.
    notes.push(format!(
        "as sampled: AC_PID at {} Hz, the rate target one loop late (rate controller before attitude update)",
        crate::fmt_short(rate_hz, 4)
    ));
    let sampling = Sampling {
        rate_hz,
        attitude_every: 1,
        latency: (1, 1),
        compute_delay: compute,
        hold_in_model: included.sampling,
        sensor_filter: rate_filter,
        rate_ff,
        law: SampledLaw::ArduPilot { fltt_hz: ft, flte_hz: fe, fltd_hz: fd },
    };
    Ok(LoopModel {
        elements: LoopElements {
            rate_filter,
            target_filter: lp1(ft),
            error_filter: lp1(fe),
            d_on_error: true,
            output_filter: FilterChain::NONE,
            rate_ff,
        },
        deriv_filter,
        extra_delay,
        rate_hz,
        attitude_hz: None,
        rate_limit: (rmax > 0.0).then(|| rmax.to_radians()),
        integrator_limit: Some(p.get(&rat(axis, "IMAX"))),
        sqrt_accel,
        notes,
        sampling,
    })
}
