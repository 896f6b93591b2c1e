//! The JSON report (`--format json`).

use super::Report;
use attune::loops::nyquist::Verdict;
use attune::metrics::PoleInfo;
use serde::Serialize;
use serde_json::{json, Value};

#[derive(Serialize)]
struct W {
    k: f64,
    p: f64,
    z: f64,
}

/// A finite value, or `null`.
fn opt(x: Option<f64>) -> Option<f64> {
    x.filter(|v| v.is_finite())
}

/// A finite value, or `null` (an unstable loop's infinite norm).
fn fin(x: f64) -> Option<f64> {
    Some(x).filter(|v| v.is_finite())
}

/// The JSON report (`--format json`); `null` marks a value that does not exist (a margin of an
/// unstable loop, a bandwidth never reached).
#[derive(Serialize)]
struct JsonReport<'a> {
    arch: &'static str,
    requirement: &'a str,
    model: &'a str,
    axis: Option<&'static str>,
    ws: W,
    wr: W,
    gains: std::collections::BTreeMap<&'static str, f64>,
    js: Option<f64>,
    jr: Option<f64>,
    js_exact: Option<f64>,
    jr_exact: Option<f64>,
    js_peak_rad_s: Option<f64>,
    jr_peak_rad_s: Option<f64>,
    drb_rad_s: Option<f64>,
    omega_t_rad_s: Option<f64>,
    drp_db: Option<f64>,
    drp_rad_s: Option<f64>,
    gain_margin_db: Option<f64>,
    gain_margin_rad_s: Option<f64>,
    phase_margin_deg: Option<f64>,
    phase_margin_rad_s: Option<f64>,
    disk_alpha: Option<f64>,
    disk_rad_s: Option<f64>,
    disk_gain_margin_db: Option<f64>,
    disk_phase_margin_deg: Option<f64>,
    input_disk_alpha: Option<f64>,
    input_disk_rad_s: Option<f64>,
    input_disk_gain_margin_db: Option<f64>,
    disk_alpha_min: Option<f64>,
    stable: bool,
    /// The pole that left stability undecided (on the imaginary axis to within the
    /// resolution), `[re, im]`.
    axis_pole: Option<[f64; 2]>,
    met: bool,
    poles: &'a [PoleInfo],
    pade: usize,
    deriv_filter_rad_s: Option<f64>,
    iterations: usize,
    evaluations: usize,
    termination: &'a str,
    starts: usize,
    seed: Option<u64>,
    best_start: Option<usize>,
    feasible_starts: usize,
    seconds: f64,
    warnings: &'a [String],
    notes: &'a [String],
    measured: Option<&'a Value>,
    #[serde(skip_serializing_if = "Option::is_none")]
    autopilot: Option<&'a Value>,
}

impl Report<'_> {
    pub fn json(&self) -> Value {
        let a = self.analysis;
        let m = &a.metrics;
        let req = self.requirement;
        let stable = |x: f64| if a.stable { fin(x) } else { None };
        let doc = JsonReport {
            arch: a.gains.arch.name(),
            requirement: &req.name,
            model: self.model,
            axis: self.axis.map(|x| x.name()),
            ws: W { k: req.ws.k, p: req.ws.p, z: req.ws.z },
            wr: W { k: req.wr.k, p: req.wr.p, z: req.wr.z },
            gains: a.gains.named().into_iter().collect(),
            js: fin(a.js),
            jr: fin(a.jr),
            js_exact: fin(a.js_exact),
            jr_exact: fin(a.jr_exact),
            js_peak_rad_s: opt(a.js_peak_rad_s),
            jr_peak_rad_s: opt(a.jr_peak_rad_s),
            drb_rad_s: opt(m.drb_rad_s),
            omega_t_rad_s: opt(m.omega_t_rad_s),
            drp_db: stable(m.drp_db),
            drp_rad_s: stable(m.drp_rad_s),
            gain_margin_db: opt(m.gain_margin_db),
            gain_margin_rad_s: opt(m.gain_margin_rad_s),
            phase_margin_deg: opt(m.phase_margin_deg),
            phase_margin_rad_s: opt(m.phase_margin_rad_s),
            disk_alpha: opt(m.disk_alpha),
            disk_rad_s: opt(m.disk_rad_s),
            disk_gain_margin_db: opt(m.disk_gain_margin_db()),
            disk_phase_margin_deg: opt(m.disk_phase_margin_deg()),
            input_disk_alpha: opt(m.input_disk_alpha),
            input_disk_rad_s: opt(m.input_disk_rad_s),
            input_disk_gain_margin_db: opt(m.input_disk_gain_margin_db()),
            disk_alpha_min: self.problem.disk_alpha_min,
            stable: a.stable,
            axis_pole: a.axis_pole.map(|p| [p.re, p.im]),
            met: a.met,
            poles: &a.poles,
            pade: self.problem.pade,
            deriv_filter_rad_s: self.problem.law.deriv_filter,
            iterations: self.search.iterations,
            evaluations: self.search.evaluations,
            termination: &self.search.termination,
            starts: self.search.starts,
            seed: self.search.seed,
            best_start: self.search.best_start,
            feasible_starts: self.search.feasible_starts,
            seconds: self.seconds,
            warnings: &self.warnings,
            notes: &self.notes,
            measured: self.measured.as_ref(),
            autopilot: self.autopilot.as_ref().map(|a| &a.json),
        };
        // Through a `Value`, whose map keeps the keys sorted (the documented output).
        let mut v = serde_json::to_value(&doc).expect("a report serialises");
        if let Some(lim) = self.sqrt_linear_limit() {
            v["sqrt_linear_limit_deg"] = serde_json::json!(lim.to_degrees());
        }
        if let Some(e) = &self.extra {
            v[e.json_key] = e.json.clone();
        }
        if let (Some(f), Some(c)) = (a.sampled, self.problem.sampled.as_ref()) {
            v["sampled"] = json!({
                "js": fin(f.js),
                "jr": fin(f.jr),
                "js_peak_rad_s": f.js_peak_rad_s,
                "jr_peak_rad_s": f.jr_peak_rad_s,
                "stable": f.stable,
                "spectral_radius": f.spectral_radius,
                "radius_rad_s": f.radius_rad_s,
                "jr_worst_latency_steps": f.latency,
                "hold_delay_s": f.delay,
                "rate_hz": c.sampling.rate_hz,
                "attitude_every": c.sampling.attitude_every,
                "latency_steps": [c.sampling.latency.0, c.sampling.latency.1],
            });
        }
        if let (Some(verdict), true) = (self.problem.measured_verdict(&a.gains.values), v["measured"].is_object()) {
            v["measured"]["nyquist"] = json!(match verdict {
                Verdict::Stable => "stable".to_string(),
                Verdict::Unstable => "unstable".to_string(),
                Verdict::Unverified(why) => format!("not verified: {why}"),
            });
        }
        v
    }
}
