//! PX4's multicopter attitude and rate loops (one axis).
//!
//! Read from PX4-Autopilot (see `docs/autopilots.md` §1 for the line-by-line account):
//! * `src/modules/mc_att_control/AttitudeControl/AttitudeControl.cpp`: `ω_sp = MC_*_P · e`
//!   (for a small yaw error the yaw rate setpoint is exactly `MC_YAW_P · ψ_e`), saturated at
//!   `MC_*RATE_MAX` (`mc_att_control_main.cpp`, degrees per second);
//! * `src/lib/rate_control/rate_control.cpp`: `τ = K P e + I − K D α_f + FF ω_sp` with
//!   `e = ω_sp − ω_f`, the D term on the measured, filtered rate derivative `α_f`, the
//!   integrator clamped at `MC_*R_INT_LIM` (normalised torque), `K = MC_*RATE_K`;
//! * `src/modules/sensors/vehicle_angular_velocity/VehicleAngularVelocity.cpp`: the gyro passes
//!   the static notches `IMU_GYRO_NF0/NF1` and the second-order Butterworth low-pass
//!   `IMU_GYRO_CUTOFF`; the derivative of that filtered rate passes the first-order
//!   `AlphaFilter` at `IMU_DGYRO_CUTOFF` (its help text says second order; the class is first
//!   order); the rate loop runs on every publication, at `IMU_GYRO_RATEMAX`;
//! * parameter metadata (`mc_rate_control_params.c`/`.yaml`, `mc_att_control_params.c`,
//!   `imu_gyro_parameters.c`): the defaults and ranges below.
//!
//! Defaults that changed between releases, read from the tagged parameter files (v1.13.3,
//! v1.14.4, v1.15.4, v1.16.0, v1.16.2, v1.17.0; `docs/autopilots.md` cites file and line):
//! `IMU_DGYRO_CUTOFF` 30 → 20 Hz and `MC_ROLL_P`/`MC_PITCH_P` 6.5 → 4.0 in v1.17.0 (not in
//! any 1.16 release); `MC_YAW_TQ_CUTOFF` (yaw torque low-pass, default 2 Hz) from v1.16.0;
//! `MC_YAWRATE_K`'s minimum 0 → 0.01 in v1.17.0. `IMU_GYRO_RATEMAX` is limited to 100–2000 Hz
//! and `IMU_INTEG_RATE` to 100–1000 Hz in every release.
//!
//! How the loop is modelled:
//! * the gyro filters are on the measured rate, in the P, I and D paths;
//! * for synthesis, the rate loop's zero-order hold is half a sample of delay,
//!   `1/(2·IMU_GYRO_RATEMAX)`, plus the computation delay `compute_delay_ms` (default 0: the
//!   model's delay should hold the latency from gyro sample to motor command); every design is
//!   then checked in the loop as PX4 samples it ([`crate::loops::sampled`]: `RateControl::update`
//!   at the rate loop's rate, the attitude loop every `round(IMU_GYRO_RATEMAX/IMU_INTEG_RATE)`
//!   steps with its setpoint 0–1 steps late), which decides the verdict;
//! * the attitude loop runs at the estimator's rate, taken as `IMU_INTEG_RATE` (an assumption,
//!   not verified in the code); its hold is half a sample of delay on the rate target, as a
//!   first-order Padé approximant;
//! * `IMU_DGYRO_CUTOFF = 0` disables the D filter: the derivative is then the unfiltered
//!   difference, modelled as `N = 2·IMU_GYRO_RATEMAX` rad/s (the first-order filter with the
//!   backward difference's low-frequency phase lag of half a sample);
//! * `MC_*RATE_FF` multiplies the rate setpoint, which carries `MC_*_P · e`: it is in the
//!   attitude loop and is modelled there (a vehicle's value from `--params`; the export leaves
//!   it as it is).

use super::{rad, setting, Included, LoopModel, Profile, Role, Setting};
use crate::arch::{FilterChain, LoopElements, Notch};
use crate::axis::Axis;
use crate::error::Result;
use crate::loops::sampled::{SampledLaw, Sampling};

/// Known releases.
pub const VERSIONS: &[&str] = &["1.13", "1.14", "1.15", "1.16", "1.17"];
/// Assumed when none is named.
pub const DEFAULT_VERSION: &str = "1.15";

fn ax(axis: Axis) -> &'static str {
    match axis {
        Axis::Roll => "ROLL",
        Axis::Pitch => "PITCH",
        Axis::Yaw => "YAW",
    }
}

/// `MC_<AXIS>RATE_<what>`.
pub fn rate_name(axis: Axis, what: &str) -> String {
    format!("MC_{}RATE_{what}", ax(axis))
}

fn int_lim_name(axis: Axis) -> &'static str {
    match axis {
        Axis::Roll => "MC_RR_INT_LIM",
        Axis::Pitch => "MC_PR_INT_LIM",
        Axis::Yaw => "MC_YR_INT_LIM",
    }
}

/// `[K̃_R, K_P, K_I, K_D]` as PX4 parameters.
pub fn gain_map(axis: Axis) -> [String; 4] {
    [format!("MC_{}_P", ax(axis)), rate_name(axis, "P"), rate_name(axis, "I"), rate_name(axis, "D")]
}

/// The settings of `version` for `axis`, with their metadata ranges.
pub fn settings(version: &str, axis: Axis) -> Vec<Setting> {
    // v1.17.0 lowered IMU_DGYRO_CUTOFF to 20 Hz and MC_ROLL_P/MC_PITCH_P to 4.0, and raised
    // MC_YAWRATE_K's minimum to 0.01; v1.16.0 added MC_YAW_TQ_CUTOFF (docs/autopilots.md).
    let new = version == "1.17";
    let tq_cutoff = matches!(version, "1.16" | "1.17");
    let [att, p, i, d] = gain_map(axis);
    let yaw = axis == Axis::Yaw;
    let (att_def, att_max) = if yaw {
        (2.8, 5.0)
    } else if new {
        (4.0, 12.0)
    } else {
        (6.5, 12.0)
    };
    let (p_def, p_range) = match axis {
        Axis::Roll => (0.15, (0.01, Some(0.5))),
        Axis::Pitch => (0.15, (0.01, Some(0.6))),
        Axis::Yaw => (0.2, (0.0, Some(0.6))),
    };
    let (i_def, d_def) = if yaw { (0.1, 0.0) } else { (0.2, 0.003) };
    let d_max = if axis == Axis::Roll { Some(0.01) } else { None };
    let rate_max = if yaw { 200.0 } else { 220.0 };
    let k_min = if yaw && !new { 0.0 } else { 0.01 };
    let mut v = vec![
        setting(&att, att_def, "1/s", Role::Gain, (0.0, Some(att_max))),
        setting(&p, p_def, "1/(rad/s)", Role::Gain, p_range),
        setting(&i, i_def, "1/rad", Role::Gain, (0.0, None)),
        setting(&d, d_def, "1/(rad/s²)", Role::Gain, (0.0, d_max)),
        setting(&rate_name(axis, "K"), 1.0, "", Role::Gain, (k_min, Some(5.0))),
        setting(&rate_name(axis, "FF"), 0.0, "1/(rad/s)", Role::Reference, (0.0, None)),
        setting("IMU_GYRO_CUTOFF", 40.0, "Hz", Role::Loop, (0.0, Some(1000.0))),
        setting("IMU_DGYRO_CUTOFF", if new { 20.0 } else { 30.0 }, "Hz", Role::Loop, (0.0, Some(1000.0))),
        setting("IMU_GYRO_NF0_FRQ", 0.0, "Hz", Role::Loop, (0.0, Some(1000.0))),
        setting("IMU_GYRO_NF0_BW", 20.0, "Hz", Role::Loop, (0.0, Some(100.0))),
        setting("IMU_GYRO_NF1_FRQ", 0.0, "Hz", Role::Loop, (0.0, Some(1000.0))),
        setting("IMU_GYRO_NF1_BW", 20.0, "Hz", Role::Loop, (0.0, Some(100.0))),
        setting("IMU_GYRO_RATEMAX", 400.0, "Hz", Role::Loop, (100.0, Some(2000.0))),
        setting("IMU_INTEG_RATE", 200.0, "Hz", Role::Loop, (100.0, Some(1000.0))),
        setting("compute_delay_ms", 0.0, "ms", Role::Loop, (0.0, Some(50.0))),
        setting(&rate_name(axis, "MAX"), rate_max, "deg/s", Role::Limit, (0.0, Some(1800.0))),
        setting(int_lim_name(axis), 0.3, "", Role::Limit, (0.0, None)),
    ];
    if yaw && tq_cutoff {
        v.push(setting("MC_YAW_TQ_CUTOFF", 2.0, "Hz", Role::Loop, (0.0, Some(10.0))));
    }
    v
}

/// The loop of a PX4 profile.
pub fn loop_model(p: &Profile, included: Included) -> Result<LoopModel> {
    let axis = p.axis;
    let mut notes = Vec::new();
    let rate_hz = p.get("IMU_GYRO_RATEMAX");
    let mut rate_filter = FilterChain::NONE;
    if included.gyro_filter {
        notes.push("gyro filters (IMU_GYRO_CUTOFF, notches): in the model, not added".into());
    } else {
        let f = p.get("IMU_GYRO_CUTOFF");
        if f > 0.0 {
            rate_filter.lowpass2 = Some(rad(f));
            notes.push(format!(
                "IMU_GYRO_CUTOFF: 2nd-order Butterworth at {} Hz on the measured rate",
                crate::fmt_short(f, 4)
            ));
        }
        for (k, n) in ["NF0", "NF1"].iter().enumerate() {
            let (f0, bw) = (p.get(&format!("IMU_GYRO_{n}_FRQ")), p.get(&format!("IMU_GYRO_{n}_BW")));
            if f0 > 0.0 && bw > 0.0 {
                rate_filter.notches[k] = Some(Notch { center: rad(f0), bandwidth: rad(bw) });
                notes.push(format!(
                    "IMU_GYRO_{n}: notch at {} Hz, {} Hz wide",
                    crate::fmt_short(f0, 4),
                    crate::fmt_short(bw, 4)
                ));
            }
        }
    }
    let fd = p.get("IMU_DGYRO_CUTOFF");
    let deriv_filter = if fd > 0.0 {
        notes.push(format!("IMU_DGYRO_CUTOFF: 1st-order low-pass at {} Hz on the D term", crate::fmt_short(fd, 4)));
        rad(fd)
    } else {
        notes.push("IMU_DGYRO_CUTOFF = 0: unfiltered derivative, modelled as N = 2·IMU_GYRO_RATEMAX rad/s".into());
        2.0 * rate_hz
    };
    let att_hz = p.get("IMU_INTEG_RATE");
    let target_filter = FilterChain { delay: Some(0.5 / att_hz), ..FilterChain::NONE };
    notes.push(format!(
        "attitude loop at {} Hz (IMU_INTEG_RATE, assumed): its hold, {} ms, on the rate setpoint",
        crate::fmt_short(att_hz, 4),
        crate::fmt_short(500.0 / att_hz, 4)
    ));
    let compute = p.get("compute_delay_ms") * 1e-3;
    let extra_delay = super::sampling_delay("rate loop", rate_hz, compute, included, &mut notes);
    let rate_ff = p.get(&rate_name(axis, "FF"));
    if rate_ff != 0.0 {
        notes.push(format!(
            "{} = {}: it multiplies the rate setpoint, which carries {}·e, so it is in the attitude loop (modelled)",
            rate_name(axis, "FF"),
            crate::fmt_short(rate_ff, 4),
            gain_map(axis)[0]
        ));
    }
    let k = p.get(&rate_name(axis, "K"));
    if k != 1.0 {
        notes.push(format!(
            "{} = {}: the vehicle's rate gains are K times P, I and D",
            rate_name(axis, "K"),
            crate::fmt_short(k, 4)
        ));
    }
    // PX4 >= 1.16, yaw: an AlphaFilter on the yaw torque output at the loop rate, inside the
    // loop (MulticopterRateControl.cpp: torque_setpoint(2) = _output_lpf_yaw.update(...)).
    let mut output_filter = FilterChain::NONE;
    if axis == Axis::Yaw && p.has("MC_YAW_TQ_CUTOFF") {
        let f = p.get("MC_YAW_TQ_CUTOFF");
        if f > 0.0 {
            output_filter.lowpass1 = Some(rad(f));
            notes.push(format!(
                "MC_YAW_TQ_CUTOFF: 1st-order low-pass at {} Hz on the yaw torque, inside the loop",
                crate::fmt_short(f, 4)
            ));
        } else {
            notes.push("MC_YAW_TQ_CUTOFF = 0: no yaw torque filter".into());
        }
    }
    let rmax = p.get(&rate_name(axis, "MAX"));
    let ilim = p.get(int_lim_name(axis));
    // The attitude loop publishes every round(rate/att) rate steps; the rate loop consumes the
    // setpoint in the same step or the next, as the scheduler runs the two modules.
    let attitude_every = ((rate_hz / att_hz).round() as usize).max(1);
    notes.push(format!(
        "as sampled: rate loop every {} ms, attitude loop every {attitude_every} rate step(s), its setpoint used 0-1 \
         rate step later (both checked)",
        crate::fmt_short(1e3 / rate_hz, 4)
    ));
    let sampling = Sampling {
        rate_hz,
        attitude_every,
        latency: (0, 1),
        compute_delay: compute,
        hold_in_model: included.sampling,
        sensor_filter: rate_filter,
        rate_ff,
        law: SampledLaw::Px4 { deriv_filter, torque_cutoff_hz: output_filter.lowpass1.map(|w| w / rad(1.0)) },
    };
    Ok(LoopModel {
        elements: LoopElements { rate_filter, target_filter, output_filter, rate_ff, ..LoopElements::NONE },
        deriv_filter,
        extra_delay,
        rate_hz,
        attitude_hz: Some(att_hz),
        rate_limit: (rmax > 0.0).then(|| rmax.to_radians()),
        integrator_limit: Some(ilim),
        sqrt_accel: None,
        notes,
        sampling,
    })
}
