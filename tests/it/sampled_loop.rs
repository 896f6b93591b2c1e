//! The loop as the autopilot samples it (issue 20 item 3): the tuner's sampled figures against an
//! evaluation written independently here, from the sources' difference equations in the z
//! domain and the plant's sampled response as an alias sum (no matrix exponential, no lifting,
//! no state space), for every release and axis; and the designs the table in the issue named.

use crate::common::tune_json;
use attune::autopilot::{Included, LoopModel, Profile, ProfileSpec};
use attune::linalg::C64;
use attune::loops::AxisPlant;
use attune::spec::{Axis, Model};
use attune::weights::Weight;
use std::f64::consts::PI;

fn plant(path: &str) -> AxisPlant {
    let text = std::fs::read_to_string(path).unwrap();
    Model::parse(&text).unwrap().lti().unwrap().to_plant().unwrap()
}

fn weight(v: &serde_json::Value) -> Weight {
    Weight::new(v["k"].as_f64().unwrap(), v["p"].as_f64().unwrap(), v["z"].as_f64().unwrap()).unwrap()
}

/// The continuous response `Y(jω)` of each sampled output to the held torque: `[θ, q_f, α_f]`.
fn outputs(plant: &AxisPlant, lm: &LoopModel, w: f64) -> [C64; 3] {
    let s = C64::new(0.0, w);
    let g = plant.rate_response(w);
    let qf = lm.elements.rate_filter.eval(s) * g;
    let n = lm.deriv_filter;
    [g / s, qf, qf * s * n / (s + n)]
}

/// The sampled plant `(1/h) Σ_m Y(jω_m) H₀(jω_m)`, `H₀ = (1 − e^{−sh})/s`.
fn sampled_plant(plant: &AxisPlant, lm: &LoopModel, h: f64, w: f64) -> [C64; 3] {
    let ws = 2.0 * PI / h;
    let mut sum = [C64::new(0.0, 0.0); 3];
    for m in -800i32..=800 {
        let wm = w + m as f64 * ws;
        let s = C64::new(0.0, wm);
        let h0 = (1.0 - (-s * h).exp()) / s;
        let y = outputs(plant, lm, wm);
        for k in 0..3 {
            sum[k] += y[k] * h0;
        }
    }
    sum.map(|v| v / h)
}

/// `α/(1 − (1 − α) z⁻¹)`, the one-pole update with `α = h/(h + 1/(2πf))` (1 at f = 0).
fn one_pole(h: f64, hz: f64, zi: C64) -> C64 {
    let a = if hz > 0.0 { h / (h + 1.0 / (2.0 * PI * hz)) } else { 1.0 };
    a / (1.0 - zi * (1.0 - a))
}

/// `(S, R)` at `ω` in the z domain, for the attitude loop at every rate step with its setpoint
/// `latency` steps late.
fn loop_at(plant: &AxisPlant, p: &Profile, lm: &LoopModel, g: &[f64; 4], h: f64, latency: i32, w: f64) -> (C64, C64) {
    let [kp, ki, kd, kr] = *g;
    let zi = C64::from_polar(1.0, -w * h);
    let [pt, pq, pa] = sampled_plant(plant, lm, h, w);
    let lag = zi.powi(latency);
    let px4 = p.spec.autopilot.name() == "px4";
    // u = −X_θ (θ + d) − X_q q_f − X_a α_f.
    let (xt, xq, xa) = if px4 {
        // RateControl::update: τ = P e + I − D α; I += I_gain e h after the output.
        let pi = kp + ki * h * zi / (1.0 - zi);
        let out =
            if p.has("MC_YAW_TQ_CUTOFF") { one_pole(h, p.get("MC_YAW_TQ_CUTOFF"), zi) } else { C64::new(1.0, 0.0) };
        // + FF·ω_sp, before the torque filter.
        let ff = p.get(&attune::autopilot::px4::rate_name(p.axis, "FF"));
        (out * (pi + ff) * kr * lag, out * pi, out * kd)
    } else {
        // AC_PID::update_all: FLTT on the target, FLTE on the error, the backward difference
        // through FLTD, the integrator updated before the output.
        let ax = match p.axis {
            Axis::Roll => "RLL",
            Axis::Pitch => "PIT",
            Axis::Yaw => "YAW",
        };
        let f = |n: &str| p.get(&format!("ATC_RAT_{ax}_{n}"));
        let (ft, fe, fd) = (one_pole(h, f("FLTT"), zi), one_pole(h, f("FLTE"), zi), one_pole(h, f("FLTD"), zi));
        let c = kp + ki * h / (1.0 - zi) + kd * fd * (1.0 - zi) / h;
        // + FF·FLTT(target), in the mixer.
        (c * fe * ft * kr * lag + f("FF") * ft * kr * lag, c * fe, C64::new(0.0, 0.0))
    };
    let r = -xt / (1.0 + xt * pt + xq * pq + xa * pa);
    (1.0 + pt * r, r)
}

/// `(J_S, J_R)` on a dense grid to Nyquist, the worst over the latencies.
fn independent(plant: &AxisPlant, p: &Profile, g: &[f64; 4], ws: &Weight, wr: &Weight, lat: &[i32]) -> (f64, f64) {
    let h = 1.0 / if p.spec.autopilot.name() == "px4" { p.get("IMU_GYRO_RATEMAX") } else { p.get("SCHED_LOOP_RATE") };
    let lm = p.loop_model(Included::default()).unwrap();
    let (lo, hi) = (0.05f64, PI / h * 0.999);
    let (mut js, mut jr) = (0.0f64, 0.0f64);
    for &l in lat {
        for i in 0..=600 {
            let w = lo * (hi / lo).powf(i as f64 / 600.0);
            let (s, r) = loop_at(plant, p, &lm, g, h, l, w);
            js = js.max(ws.mag(w) * s.norm());
            jr = jr.max(wr.mag(w) * r.norm());
        }
    }
    (js, jr)
}

fn check(spec: &str, model: &str, req: &str, sets: &[(&str, f64)], latencies: &[i32]) -> (f64, f64) {
    let mut args = vec!["--arch", "cascade", "--req", req, "--autopilot", spec];
    let set_text: Vec<String> = sets.iter().map(|(n, v)| format!("{n}={v}")).collect();
    for s in &set_text {
        args.extend(["--set", s.as_str()]);
    }
    args.push(model);
    let (code, v) = tune_json(&args);
    assert!(matches!(code, Some(0) | Some(1)), "{spec} {model} {req}: exit {code:?}: {v}");
    let g = ["kp", "ki", "kd", "kr"].map(|k| v["gains"][k].as_f64().unwrap());
    let sampled = &v["sampled"];
    assert_eq!(sampled["stable"], true, "{spec} {model}: {v}");
    let (js, jr) = (sampled["js"].as_f64().unwrap(), sampled["jr"].as_f64().unwrap());
    let pl = plant(model);
    let axis = Model::parse(&std::fs::read_to_string(model).unwrap()).unwrap().axis.unwrap();
    let mut p = Profile::new(ProfileSpec::parse(spec).unwrap(), axis);
    for (n, x) in sets {
        p.set(n, *x).unwrap();
    }
    let (ijs, ijr) = independent(&pl, &p, &g, &weight(&v["ws"]), &weight(&v["wr"]), latencies);
    eprintln!(
        "{spec:<14} {model:<15} {req}: continuous J_S {:.4} J_R {:.4}; sampled J_S {js:.4} J_R {jr:.4}; independent {ijs:.4} {ijr:.4}",
        v["js"].as_f64().unwrap(),
        v["jr"].as_f64().unwrap()
    );
    for (a, b, what) in [(js, ijs, "J_S"), (jr, ijr, "J_R")] {
        assert!((a - b).abs() <= 0.02 * a.max(1.0), "{spec} {model} {req}: {what} {a} vs independent {b}");
    }
    // Written without --force, a file is safe in this evaluation too.
    assert!(ijr <= 1.0 + 2e-3, "{spec} {model} {req}: independent J_R {ijr}");
    (js, jr)
}

#[test]
fn ardupilot_figures_agree_with_the_z_domain_ac_pid_for_every_release_and_axis() {
    for spec in ["ardupilot@4.4", "ardupilot@4.5", "ardupilot@4.6"] {
        for model in ["data/roll.toml", "data/pitch.toml", "data/yaw.toml"] {
            check(spec, model, "hbw", &[], &[1]);
        }
    }
    // A vehicle's rate feed-forward is in the loop (issue 20 item 4).
    check("ardupilot@4.5", "data/pitch.toml", "hbw", &[("ATC_RAT_PIT_FF", 0.1)], &[1]);
}

/// PX4 with the attitude loop at the rate loop's rate, where the loop is single-rate and the
/// z-domain evaluation above applies (the latency 0-1 step both checked).
#[test]
fn px4_figures_agree_with_the_z_domain_rate_control_for_every_release_and_axis() {
    for spec in ["px4@1.13", "px4@1.14", "px4@1.15", "px4@1.16", "px4@1.17"] {
        for model in ["data/roll.toml", "data/pitch.toml", "data/yaw.toml"] {
            check(spec, model, "lbw", &[("IMU_INTEG_RATE", 400.0)], &[0, 1]);
        }
    }
    check("px4@1.16", "data/yaw.toml", "lbw", &[("IMU_INTEG_RATE", 400.0), ("MC_YAWRATE_FF", 0.2)], &[0, 1]);
}

/// The rate feed-forward changes the loop: the same gains with and without a vehicle's FF
/// give different figures, in the continuous and in the sampled evaluation alike.
#[test]
fn a_vehicles_rate_feed_forward_is_in_the_loop() {
    let g = "kp=0.15,ki=0.2,kd=0.003,kr=6.5";
    let run = |set: &str| {
        let mut a = vec!["analyze", "--arch", "cascade", "--req", "lbw", "--autopilot", "px4@1.15", "--gains", g];
        if !set.is_empty() {
            a.extend(["--set", set]);
        }
        a.push("data/pitch.toml");
        tune_json(&a).1
    };
    let (off, on) = (run(""), run("MC_PITCHRATE_FF=0.3"));
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    assert!((f(&on, "jr") - f(&off, "jr")).abs() > 0.01 * f(&off, "jr"), "{on}\n{off}");
    let (so, sn) = (f(&off["sampled"], "jr"), f(&on["sampled"], "jr"));
    assert!((sn - so).abs() > 0.01 * so, "sampled {sn} vs {so}");
}

/// A time-domain simulation of PX4's two-rate loop, independent of the library's: the plant's
/// ODE integrated by RK4 between the instants where the held torque changes, the rate loop's
/// `RateControl::update` every step, the attitude loop every second step, a cosine disturbance
/// on the sampled angle. Returns `|W_S S|` at the attitude samples and the power of `W_R R` over
/// the torque's alias components, from the steady state's discrete Fourier transform.
fn px4_simulated(
    model: &str,
    p: &Profile,
    g: &[f64; 4],
    latency: usize,
    w_target: f64,
    ws: &Weight,
    wr: &Weight,
) -> (f64, f64, f64) {
    let doc: toml::Value = toml::from_str(&std::fs::read_to_string(model).unwrap()).unwrap();
    let num: Vec<f64> = doc["tf"]["num"].as_array().unwrap().iter().map(|x| x.as_float().unwrap()).collect();
    let den: Vec<f64> = doc["tf"]["den"].as_array().unwrap().iter().map(|x| x.as_float().unwrap()).collect();
    let tau = doc["tf"]["delay"].as_float().unwrap();
    let n = den.len() - 1;
    let (a0, num) = (den[0], num.iter().map(|x| x / den[0]).collect::<Vec<_>>());
    let den: Vec<f64> = den.iter().map(|x| x / a0).collect();
    let mut b = vec![0.0; n];
    for (i, v) in num.iter().rev().enumerate() {
        b[i] = *v;
    }
    let h = 1.0 / p.get("IMU_GYRO_RATEMAX");
    let m = ((p.get("IMU_GYRO_RATEMAX") / p.get("IMU_INTEG_RATE")).round() as usize).max(1);
    let wc = 2.0 * PI * p.get("IMU_GYRO_CUTOFF");
    let nd = 2.0 * PI * p.get("IMU_DGYRO_CUTOFF");
    let tq = if p.has("MC_YAW_TQ_CUTOFF") { p.get("MC_YAW_TQ_CUTOFF") } else { 0.0 };
    // State: companion form of G (n), θ, the Butterworth (2), the D filter (1).
    let rate = |x: &[f64]| (0..n).map(|i| b[i] * x[i]).sum::<f64>();
    let deriv = |x: &[f64], u: f64| {
        let mut dx = vec![0.0; n + 4];
        dx[..n - 1].copy_from_slice(&x[1..n]);
        dx[n - 1] = u - (0..n).map(|i| den[n - i] * x[i]).sum::<f64>();
        let q = rate(x);
        dx[n] = q;
        dx[n + 1] = x[n + 2];
        dx[n + 2] = wc * wc * (q - x[n + 1]) - 2f64.sqrt() * wc * x[n + 2];
        dx[n + 3] = -nd * x[n + 3] + x[n + 1];
        dx
    };
    let rk4 = |x: &mut Vec<f64>, u: f64, dt: f64| {
        let steps = 12;
        let e = dt / steps as f64;
        for _ in 0..steps {
            let k1 = deriv(x, u);
            let x2: Vec<f64> = (0..x.len()).map(|i| x[i] + 0.5 * e * k1[i]).collect();
            let k2 = deriv(&x2, u);
            let x3: Vec<f64> = (0..x.len()).map(|i| x[i] + 0.5 * e * k2[i]).collect();
            let k3 = deriv(&x3, u);
            let x4: Vec<f64> = (0..x.len()).map(|i| x[i] + e * k3[i]).collect();
            let k4 = deriv(&x4, u);
            for i in 0..x.len() {
                x[i] += e / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
    };
    let t_frame = m as f64 * h;
    // A window of whole periods at (nearly) the target frequency.
    let periods = |wn: usize| w_target * wn as f64 * t_frame / (2.0 * PI);
    let window = (1000usize..4000)
        .min_by(|&a, &b| {
            let f = |x: f64| (x - x.round()).abs() / x;
            f(periods(a)).total_cmp(&f(periods(b)))
        })
        .unwrap();
    let cycles = periods(window).round().max(1.0);
    let w = 2.0 * PI * cycles / (window as f64 * t_frame);
    let settle = 1200usize;
    let [kp, ki, kd, kr] = *g;
    let whole = (tau / h).floor() as usize;
    let frac = tau / h - whole as f64;
    let mut x = vec![0.0; n + 4];
    let mut history = vec![0.0; whole + 2]; // history[i] = u_{k-1-i}
    let (mut published, mut integ, mut tq_state) = (0.0, 0.0, 0.0);
    let (mut zs, mut u_fast) = (Vec::new(), Vec::new());
    for k in 0..(settle + window) * m {
        let phase = k % m;
        let theta = x[n];
        let qf = x[n + 1];
        let accel = nd * qf - nd * nd * x[n + 3];
        let j = k / m;
        let d = if phase == 0 { (w * t_frame * j as f64).cos() } else { 0.0 };
        let old = published;
        if phase == 0 {
            published = -kr * (theta + d);
        }
        let setpoint = if latency == 0 { published } else { old };
        let e = setpoint - qf;
        let torque = kp * e + integ - kd * accel;
        integ += ki * e * h;
        let u = if tq > 0.0 {
            tq_state += h / (h + 1.0 / (2.0 * PI * tq)) * (torque - tq_state);
            tq_state
        } else {
            torque
        };
        if j >= settle {
            if phase == 0 {
                zs.push(theta + d);
            }
            u_fast.push(u);
        }
        // The torque of step k acts from kh + τ: over [kh, (k+1)h) the plant sees u_{k−d−1} for
        // f·h, then u_{k−d}.
        let u_prev = history[whole];
        let u_next = if whole == 0 { u } else { history[whole - 1] };
        rk4(&mut x, u_prev, frac * h);
        rk4(&mut x, u_next, (1.0 - frac) * h);
        history.rotate_right(1);
        history[0] = u;
    }
    let s_hat: C64 = zs.iter().enumerate().map(|(j, v)| C64::from_polar(*v, -w * t_frame * j as f64)).sum::<C64>()
        * (2.0 / window as f64);
    let nyq = PI / h;
    let mut power = 0.0;
    for a in 0..m {
        let wk = w + 2.0 * PI * a as f64 / t_frame;
        let wk = if wk > nyq { wk - 2.0 * nyq } else { wk };
        let uk: C64 = u_fast.iter().enumerate().map(|(i, v)| C64::from_polar(*v, -wk * h * i as f64)).sum::<C64>()
            * (2.0 / u_fast.len() as f64);
        power += (wr.mag(wk.abs()) * uk.norm()).powi(2);
    }
    (w, ws.mag(w) * s_hat.norm(), power.sqrt())
}

/// The designs of the table, in PX4's default two-rate loop (attitude every second rate
/// step): the tuner's sampled peaks against the simulation at the same frequencies.
#[test]
fn px4_two_rate_figures_agree_with_a_time_domain_simulation() {
    for (spec, model, req, integ) in [
        ("px4@1.15", "data/pitch.toml", "hbw", 400.0),
        ("px4@1.15", "data/pitch.toml", "hbw", 200.0),
        ("px4@1.16", "data/yaw.toml", "lbw", 200.0),
    ] {
        let set = format!("IMU_INTEG_RATE={integ}");
        let (code, v) = tune_json(&["--arch", "cascade", "--req", req, "--autopilot", spec, "--set", &set, model]);
        assert!(matches!(code, Some(0) | Some(1)), "{v}");
        let g = ["kp", "ki", "kd", "kr"].map(|k| v["gains"][k].as_f64().unwrap());
        let f = &v["sampled"];
        assert_eq!(f["attitude_every"], (400.0 / integ) as u64);
        let axis = Model::parse(&std::fs::read_to_string(model).unwrap()).unwrap().axis.unwrap();
        let mut p = Profile::new(ProfileSpec::parse(spec).unwrap(), axis);
        p.set("IMU_INTEG_RATE", integ).unwrap();
        let (ws, wr) = (weight(&v["ws"]), weight(&v["wr"]));
        for (key, peak, ch) in [("js", "js_peak_rad_s", 0), ("jr", "jr_peak_rad_s", 1)] {
            let (j, w) = (f[key].as_f64().unwrap(), f[peak].as_f64().unwrap());
            // The worst over the scheduling latencies, as the tuner takes it.
            let (mut w_sim, mut sim) = (w, 0.0f64);
            for lat in [0, 1] {
                let (ws_, js, jr) = px4_simulated(model, &p, &g, lat, w, &ws, &wr);
                w_sim = ws_;
                sim = sim.max(if ch == 0 { js } else { jr });
            }
            eprintln!("{spec} {model} {req}: {key} {j:.5} at {w:.3} rad/s; simulated {sim:.5} at {w_sim:.3} rad/s");
            assert!((sim - j).abs() <= 0.02 * j.max(1.0), "{spec} {model} {key}: {j} vs simulated {sim}");
        }
    }
}

/// The default search within the profile's documented gain ranges, as `tune --autopilot` runs it.
fn within_ranges(p: &Profile) -> attune::tuning::TuneOptions {
    let def = attune::tuning::TuneOptions::default();
    let ranges = p.gain_ranges(1.0);
    let bounds = std::array::from_fn(|i| (ranges[i].0.max(def.bounds[i].0), ranges[i].1.unwrap_or(def.bounds[i].1)));
    attune::tuning::TuneOptions { bounds, ..def }
}

/// A design that meets J_R <= 1 on the continuous model of ArduPilot's loop (the hold as half a
/// sample) but not as AC_PID samples it: the tuner used to export it; now `analyze --emit`
/// refuses it (exit 3, nothing written), and `tune` tunes past it.
#[test]
fn a_design_feasible_only_on_the_continuous_model_is_not_exported() {
    use attune::tuning::{tune::tune_exact_delay, Problem};
    let plant = plant("data/pitch.toml");
    let p = Profile::new(ProfileSpec::parse("ardupilot@4.5").unwrap(), Axis::Pitch);
    let lm = p.loop_model(Included::default()).unwrap();
    let req = attune::spec::Requirement::builtin("hbw").unwrap();
    let problem =
        Problem::new(plant.with_extra_delay(lm.extra_delay).unwrap(), lm.law().unwrap(), req.ws, req.wr, 3).unwrap();
    let (_, res) = tune_exact_delay(&problem, &within_ranges(&p)).unwrap();
    let g = res.analysis.gains.values;
    assert!(res.analysis.jr <= 1.0 + 1e-6, "{}", res.analysis.jr);
    let f = lm.sampling.evaluate(&plant, &g, &req.ws, &req.wr).unwrap();
    eprintln!(
        "tuned on the continuous loop only: J_S {:.4} J_R {:.4}; as sampled J_S {:.4} J_R {:.4}",
        res.analysis.js, res.analysis.jr, f.js, f.jr
    );
    assert!(f.stable && f.jr > 1.01, "as sampled: {f:?}");
    let ind = independent(&plant, &p, &g, &req.ws, &req.wr, &[1]);
    assert!((ind.1 - f.jr).abs() < 0.02 * f.jr, "independent {ind:?} vs {}", f.jr);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("v.param");
    let inline = format!("kp={},ki={},kd={},kr={}", g[0], g[1], g[2], g[3]);
    let out = crate::common::tune()
        .args(["analyze", "--arch", "cascade", "--req", "hbw", "--autopilot", "ardupilot@4.5", "--gains", &inline])
        .args(["data/pitch.toml", "--emit", "ardupilot"])
        .arg(&file)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("as the autopilot samples the loop"), "{err}");
    assert!(!file.exists());
}

/// The yaw gains tuned for PX4 1.15 (no yaw torque filter) fail in 1.16's loop as it samples
/// them, too, not only on its continuous model.
#[test]
fn regression_px4_1_15_yaw_gains_fail_in_1_16_as_sampled() {
    let (_, v) = tune_json(&["--arch", "cascade", "--req", "lbw", "--autopilot", "px4@1.15", "data/yaw.toml"]);
    let g = ["kp", "ki", "kd", "kr"].map(|k| v["gains"][k].as_f64().unwrap());
    let p = Profile::new(ProfileSpec::parse("px4@1.16").unwrap(), Axis::Yaw);
    let lm = p.loop_model(Included::default()).unwrap();
    let f = lm.sampling.evaluate(&plant("data/yaw.toml"), &g, &weight(&v["ws"]), &weight(&v["wr"])).unwrap();
    // Continuous (hold as half a sample) the pair at 15 rad/s is just unstable; as sampled it
    // is just stable: a resonance of J_R ≈ 36 there. Either way the design is refused.
    let resonant = f.stable && f.jr > 10.0 && f.jr_peak_rad_s.is_some_and(|w| (w - 15.2).abs() < 1.0);
    assert!(!f.stable || resonant, "{f:?}");
}

/// The table of the issue, redone (run with `--ignored --nocapture`): for each autopilot,
/// release and axis, the design tuned on the continuous loop only (before) and with the
/// sampled check (after), each with its continuous and its sampled figures.
#[test]
#[ignore]
fn print_the_before_after_table() {
    use attune::tuning::{tune::tune_exact_delay, Problem, SampledCheck};
    let specs =
        ["px4@1.13", "px4@1.14", "px4@1.15", "px4@1.16", "px4@1.17", "ardupilot@4.4", "ardupilot@4.5", "ardupilot@4.6"];
    println!("| profile | axis | req | before: J_S / J_R | as sampled | after: J_S / J_R | as sampled | W_R × |");
    println!("|---|---|---|---|---|---|---|---|");
    for spec in specs {
        for (model, axis) in
            [("data/roll.toml", Axis::Roll), ("data/pitch.toml", Axis::Pitch), ("data/yaw.toml", Axis::Yaw)]
        {
            for req in ["hbw", "lbw"] {
                let plant = plant(model);
                let p = Profile::new(ProfileSpec::parse(spec).unwrap(), axis);
                let lm = p.loop_model(Included::default()).unwrap();
                let r = attune::spec::Requirement::builtin(req).unwrap();
                let opts = within_ranges(&p);
                let base =
                    Problem::new(plant.with_extra_delay(lm.extra_delay).unwrap(), lm.law().unwrap(), r.ws, r.wr, 3)
                        .unwrap();
                let (_, before) = tune_exact_delay(&base, &opts).unwrap();
                let g = before.analysis.gains.values;
                let fb = lm.sampling.evaluate(&plant, &g, &r.ws, &r.wr).unwrap();
                let checked = base
                    .clone()
                    .with_sampling(Some(SampledCheck { plant: plant.clone(), sampling: lm.sampling.clone() }))
                    .unwrap();
                let (_, after) = tune_exact_delay(&checked, &opts).unwrap();
                let fa = after.analysis.sampled.unwrap();
                let s = |f: &attune::loops::sampled::SampledFigures| {
                    if f.stable {
                        format!("{:.4} / {:.4}", f.js, f.jr)
                    } else {
                        "UNSTABLE".into()
                    }
                };
                println!(
                    "| {spec} | {} | {req} | {:.4} / {:.4} | {} | {:.4} / {:.4} | {} | {:.4} |",
                    axis.name(),
                    before.analysis.js,
                    before.analysis.jr,
                    s(&fb),
                    after.analysis.js,
                    after.analysis.jr,
                    s(&fa),
                    after.wr_factor
                );
            }
        }
    }
}
