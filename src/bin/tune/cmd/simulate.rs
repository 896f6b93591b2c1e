//! `tune simulate`: the nonlinear geometric laws on SO(3).
//!
//! `run` only: the configuration is `crate::cli::simulate`.

use crate::cli::simulate::*;
use crate::cli::Format;
use crate::exit::Exit;
use crate::fmt::num;
use crate::io::write_atomic;
use anyhow::Result;
use attune::sim::scenario::Scenario;
use attune::sim::simulate;
use std::time::Instant;

/// Runs the validated simulation and writes the CSV, the figure and the summary.
pub fn run(c: Config) -> Result<Exit> {
    let (dt, duration) = (c.opts.dt, c.opts.duration);
    let t0 = Instant::now();
    let r = simulate(&c.models, c.law, &c.scenario, &c.opts)?;
    let seconds = t0.elapsed().as_secs_f64();
    if let Some(path) = &c.output {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record([
            "t_s",
            "ref_roll_deg",
            "ref_pitch_deg",
            "ref_yaw_deg",
            "filt_roll_deg",
            "filt_pitch_deg",
            "filt_yaw_deg",
            "roll_deg",
            "pitch_deg",
            "yaw_deg",
            "p_rad_s",
            "q_rad_s",
            "r_rad_s",
            "tau_roll",
            "tau_pitch",
            "tau_yaw",
            "saturated",
        ])?;
        for s in &r.samples {
            let d = |x: f64| format!("{:.6}", x.to_degrees());
            let mut row = vec![format!("{:.4}", s.t)];
            row.extend(s.reference.iter().map(|&x| d(x)));
            row.extend(s.filtered.iter().map(|&x| d(x)));
            row.extend(s.attitude.iter().map(|&x| d(x)));
            row.extend(s.rate.iter().map(|x| format!("{x:.6}")));
            row.extend(s.torque.iter().map(|x| format!("{x:.6}")));
            row.push(if s.saturated { "1".into() } else { "0".into() });
            w.write_record(&row)?;
        }
        let bytes = w.into_inner()?;
        write_atomic(path, &bytes)?;
    }
    if let Some(path) = &c.plot {
        let title = format!(
            "{} law, scenario {} ({}), reference filter ω_n = {} rad/s, ξ = {}",
            c.arch.name(),
            c.scenario_name,
            c.axes,
            c.opts.filter_wn,
            c.opts.filter_xi
        );
        let svg = attune::plot::render_svg(&attune::plot::time::simulation(&r, &title))?;
        write_atomic(path, svg.as_bytes())?;
    }
    let names = ["roll", "pitch", "yaw"];
    match c.format {
        Format::Json => {
            let axes: serde_json::Map<String, serde_json::Value> = names
                .iter()
                .zip(r.axes.iter())
                .map(|(n, s)| (n.to_string(), serde_json::to_value(s).expect("serialisable")))
                .collect();
            let v = serde_json::json!({
                "arch": c.arch.name(),
                "k_r": c.k_r,
                "axes": axes,
                "final_error_deg": r.final_error_deg,
                "tracking_rms_deg": r.tracking_rms_deg,
                "settling_time_s": r.settling_time_s,
                "diverged_at_s": r.diverged_at_s,
                "max_orthonormality_error": r.max_orthonormality_error,
                "max_det_error": r.max_det_error,
                "saturated_fraction": r.saturated_fraction,
                "rate_limited_fraction": r.rate_limited_fraction,
                "autopilot": c.autopilot.as_ref().map(|ap| format!("{} {}", ap.profile.spec.autopilot.name(), ap.profile.spec.version)),
                "samples": r.samples.len(),
                "seconds": seconds,
            });
            crate::io::emit(None, &(serde_json::to_string_pretty(&v)? + "\n"))?;
        }
        Format::Text => {
            let commanded_rotation = matches!(c.scenario, Scenario::Step { .. } | Scenario::Rotation { .. });
            let mut s = format!(
                "{} law, K_R = ({}, {}, {}), {} samples at {} s, {} s of simulated time in {:.0} ms\n",
                c.arch.name(),
                num(c.k_r[0], 5),
                num(c.k_r[1], 5),
                num(c.k_r[2], 5),
                r.samples.len(),
                dt,
                duration,
                seconds * 1e3
            );
            s += "axis   commanded  rise (s)  overshoot (%)  settling (s)  RMS error (deg)  end ratio\n";
            let o = |x: Option<f64>, d: usize| x.map_or("-".to_string(), |v| num(v, d));
            for (n, ax) in names.iter().zip(r.axes.iter()) {
                s += &format!(
                    "{n:<6} {:<10} {:<9} {:<14} {:<13} {:<16} {}\n",
                    if ax.commanded { "yes" } else { "no" },
                    o(ax.rise_time_s, 3),
                    o(ax.overshoot_pct, 3),
                    o(ax.settling_time_s, 3),
                    num(ax.rms_error_deg, 3),
                    o(ax.end_amplitude_ratio, 3)
                );
            }
            s += &format!(
                "tracking error on SO(3) (geodesic, to the filtered reference): RMS {}°\n",
                num(r.tracking_rms_deg, 3)
            );
            s += &format!(
                "final attitude error {}°{}; torque saturated {:.1}% of the time; max ‖RᵀR − I‖ = {:.1e}\n",
                num(r.final_error_deg, 3),
                match (r.diverged_at_s, r.settling_time_s) {
                    (Some(t), _) => format!(", DIVERGED at {} s (the simulation stopped there)", num(t, 3)),
                    (None, Some(t)) => format!(", settled (2 %) after {} s", num(t, 3)),
                    (None, None) if commanded_rotation => ", not settled within the run".to_string(),
                    (None, None) => String::new(),
                },
                100.0 * r.saturated_fraction,
                r.max_orthonormality_error
            );
            if let Some(ap) = &c.autopilot {
                s += &format!(
                    "{} {} loop: rate setpoint limited {:.1}% of the time\n",
                    ap.profile.spec.autopilot.display(),
                    ap.profile.spec.version,
                    100.0 * r.rate_limited_fraction
                );
            }
            crate::io::emit(None, &s)?;
        }
    }
    if let Some(t) = r.diverged_at_s {
        eprintln!("error: the simulation diverged at {} s: these gains do not stabilise the vehicle", num(t, 3));
        return Ok(Exit::Infeasible);
    }
    Ok(Exit::Ok)
}
