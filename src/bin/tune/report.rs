//! The report of `tune` and `tune analyze`: text, JSON and the TOML gains file.

use crate::cli::ReportFormat;
use crate::fmt::num;
use attune::metrics::PoleInfo;
use attune::spec::{Axis, GainsHeader, Requirement};
use attune::tuning::nyquist::Verdict;
use attune::tuning::tune::FEAS_TOL;
use attune::tuning::{Analysis, Problem};
use serde::Serialize;
use serde_json::{json, Value};

/// Below this actuator-side disk gain margin (dB, about ±30 % of motor effectiveness) a
/// report warns.
pub const ACTUATOR_MARGIN_DB: f64 = 3.0;

/// How the gains came about.
pub struct Search {
    pub iterations: usize,
    pub evaluations: usize,
    pub termination: String,
    pub starts: usize,
    pub seed: Option<u64>,
    pub best_start: Option<usize>,
    pub feasible_starts: usize,
}

impl Search {
    /// The search line of an analysis of given gains (no tuning).
    pub fn analysis(evaluations: usize) -> Search {
        Search {
            iterations: 0,
            evaluations,
            termination: "none (analysis of given gains)".into(),
            starts: 0,
            seed: None,
            best_start: None,
            feasible_starts: 0,
        }
    }
}

/// The reports of one gain set, or of several (`tune analyze --compare`): several are headed
/// `== LABEL` in text and form a JSON array with a `label` key each.
pub struct ReportSet {
    multi: bool,
    format: ReportFormat,
    texts: Vec<String>,
    jsons: Vec<Value>,
}

impl ReportSet {
    pub fn new(multi: bool, format: ReportFormat) -> ReportSet {
        ReportSet { multi, format, texts: Vec::new(), jsons: Vec::new() }
    }

    pub fn push(&mut self, label: &str, report: &Report) {
        if self.multi {
            self.texts.push(format!("== {label}\n{}", report.text()));
            let mut j = report.json();
            j["label"] = Value::String(label.to_string());
            self.jsons.push(j);
        } else {
            self.texts.push(report.render(self.format));
        }
    }

    pub fn render(&self) -> anyhow::Result<String> {
        Ok(if self.multi && self.format == ReportFormat::Json {
            serde_json::to_string_pretty(&self.jsons)? + "\n"
        } else {
            self.texts.join("\n")
        })
    }
}

/// Everything a report shows.
pub struct Report<'a> {
    pub model: &'a str,
    pub model_name: Option<&'a str>,
    pub axis: Option<Axis>,
    pub requirement: &'a Requirement,
    pub problem: &'a Problem,
    pub analysis: &'a Analysis,
    pub search: Search,
    pub seconds: f64,
    pub warnings: Vec<String>,
    /// Caveats shown with the results (e.g. measured data hold on their grid only).
    pub notes: Vec<String>,
    /// What a measured-data model read (JSON key `measured`; `null` for a parametric model).
    pub measured: Option<Value>,
    /// A further section (robust tuning).
    pub extra: Option<Extra>,
    /// The autopilot profile the loop is modelled with (`--autopilot`).
    pub autopilot: Option<AutopilotSection>,
}

/// The `autopilot` lines of a report and its JSON object.
pub struct AutopilotSection {
    /// `px4@1.15`.
    pub tag: String,
    pub lines: Vec<String>,
    pub json: Value,
}

/// A further section of a report: text lines, a JSON value and `[report]` entries.
pub struct Extra {
    pub text: String,
    pub json_key: &'static str,
    pub json: Value,
    pub toml: Vec<(String, toml::Value)>,
}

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
    /// Differences between the Padé model and the exact delay above 1e-3 relative.
    pub fn delay_warnings(problem: &Problem, a: &Analysis) -> Vec<String> {
        let mut w = Vec::new();
        if let Some((name, v)) = a.weak_integrator() {
            w.push(format!(
                "{name} = {}: an integral gain this small puts its closed-loop pole at the origin to within the numerical \
                 resolution, so stability cannot be certified; it would act over decades or longer: give {name} = 0 \
                 for no integral action, or a larger {name}",
                attune::fmt_short(v, 4)
            ));
        }
        if let (true, Some(g)) = (a.stable, a.metrics.input_disk_gain_margin_db()) {
            if g < ACTUATOR_MARGIN_DB {
                w.push(format!(
                    "at the actuator the loop tolerates only ±{} dB of motor-effectiveness change (disk margin, loop broken \
                     at the plant input), though the angle-output margins look larger: tune with --robust and a gain range \
                     in [uncertainty], or relax the requirement",
                    num(g, 3)
                ));
            }
        }
        for (name, x, y) in [("J_S", a.js, a.js_exact), ("J_R", a.jr, a.jr_exact)] {
            if x.is_finite() && y.is_finite() && (x - y).abs() > 1e-3 * y.abs() {
                w.push(format!(
                    "{name} is {} with the order-{} Padé delay but {} with the exact delay ({:+.2}%); consider a higher --pade",
                    num(x, 6),
                    problem.pade,
                    num(y, 6),
                    100.0 * (x - y) / y
                ));
            }
        }
        // A measured-data design whose loop gain at an end of the data comes within a factor
        // of two of what the Nyquist test needs is shaped by the data range, not only by the
        // requirement.
        if let (true, Some((l1, ln))) = (a.stable, problem.measured_loop_ends(&a.gains.values)) {
            let om = problem.grid();
            if ln > 0.25 {
                w.push(format!(
                    "the loop gain |L_u| is {:.3} at the last measured point ({} rad/s), near the 0.5 the Nyquist test allows: \
                     the data range may be limiting this design; measure to higher frequency",
                    ln,
                    num(om[om.len() - 1], 4)
                ));
            }
            if l1 < 4.0 {
                w.push(format!(
                    "the loop gain |L_u| is {:.3} at the first measured point ({} rad/s), near the 2 the Nyquist test needs: \
                     the data range may be limiting this design; measure to lower frequency",
                    l1,
                    num(om[0], 4)
                ));
            }
        }
        w
    }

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
        if let Some(e) = &self.extra {
            v[e.json_key] = e.json.clone();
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

    pub fn toml(&self) -> String {
        let a = self.analysis;
        let m = &a.metrics;
        let mut report: Vec<(String, toml::Value)> = Vec::new();
        let mut put = |k: &str, v: Option<f64>| {
            if let Some(x) = v.filter(|x| x.is_finite()) {
                report.push((k.to_string(), toml::Value::Float(x)));
            }
        };
        put("js", Some(a.js));
        put("jr", Some(a.jr));
        put("js_exact", Some(a.js_exact));
        put("jr_exact", Some(a.jr_exact));
        put("drb_rad_s", m.drb_rad_s);
        put("omega_t_rad_s", m.omega_t_rad_s);
        put("drp_db", Some(m.drp_db).filter(|_| a.stable));
        put("gain_margin_db", m.gain_margin_db);
        put("phase_margin_deg", m.phase_margin_deg);
        put("disk_alpha", m.disk_alpha);
        report.push(("met".into(), toml::Value::Boolean(a.met)));
        report.push(("pade".into(), toml::Value::Integer(self.problem.pade as i64)));
        report.push(("termination".into(), toml::Value::String(self.search.termination.clone())));
        if let Some(e) = &self.extra {
            report.extend(e.toml.iter().cloned());
        }
        let header = GainsHeader {
            model: Some(self.model.to_string()),
            requirement: Some(self.requirement.name.clone()),
            axis: self.axis,
            autopilot: self.autopilot.as_ref().map(|a| a.tag.clone()),
            report,
        };
        attune::spec::gains::write_single(a.gains.arch, self.problem.law.deriv_filter, &a.gains, &header)
    }

    pub fn text(&self) -> String {
        let a = self.analysis;
        let m = &a.metrics;
        let mut s = String::new();
        let law = match a.gains.arch {
            attune::arch::Arch::Cascade => "P/PID-like cascade",
            attune::arch::Arch::Pi => "geometric PI-like",
        };
        s += &format!(
            "{law} law, requirement {}, model {}{}\n",
            self.requirement.name,
            self.model,
            self.model_name.map(|n| format!(" ({n})")).unwrap_or_default()
        );
        s += "gains     ";
        for (n, v) in a.gains.named() {
            s += &format!(" {n} = {:<10}", num(v, 6));
        }
        s += "\n";
        let peak = |w: Option<f64>| match w {
            Some(w) => format!("at {} rad/s", num(w, 4)),
            None => "as ω → ∞".to_string(),
        };
        let measured = self.problem.is_measured();
        for (name, v, e, w) in [("J_S", a.js, a.js_exact, a.js_peak_rad_s), ("J_R", a.jr, a.jr_exact, a.jr_peak_rad_s)]
        {
            let how = if measured { "on the data grid".to_string() } else { format!("exact delay {}", num(e, 6)) };
            s += &format!("{name}        {:<10} ({how}), peak {}\n", num(v, 6), peak(w));
        }
        let bw = |x: Option<f64>| x.map_or("none".to_string(), |v| format!("{} rad/s", num(v, 4)));
        let asked = match self.requirement.sensitivity {
            attune::spec::SensitivitySpec::Bounds { drb, .. } => format!(" (requested {} rad/s)", num(drb, 4)),
            attune::spec::SensitivitySpec::Direct => String::new(),
        };
        if !a.stable {
            s += "ω_DRB      not defined (the closed loop is not stable)\n";
            s += "ω_T        not defined\n";
            s += "DRP        not defined\n";
            s += "margins    not defined\n";
        } else {
            s += &format!("ω_DRB      {}{asked}\n", bw(m.drb_rad_s));
            s += &format!("ω_T        {}\n", bw(m.omega_t_rad_s));
            s += &format!("DRP        {} dB at {} rad/s\n", num(m.drp_db, 3), num(m.drp_rad_s, 4));
            let gm = match (m.gain_margin_db, m.gain_margin_rad_s) {
                (Some(g), Some(w)) => format!("GM {} dB at {} rad/s", num(g, 3), num(w, 4)),
                _ => "GM infinite".to_string(),
            };
            let pm = match (m.phase_margin_deg, m.phase_margin_rad_s) {
                (Some(p), Some(w)) => format!("PM {}° at {} rad/s", num(p, 3), num(w, 4)),
                _ => "PM infinite (no gain crossover)".to_string(),
            };
            s += &format!("margins    {gm}, {pm}\n");
            if let (Some(al), Some(w), Some(g), Some(p)) =
                (m.disk_alpha, m.disk_rad_s, m.disk_gain_margin_db(), m.disk_phase_margin_deg())
            {
                s += &format!(
                    "disk       α = {} at {} rad/s: ±{} dB or ±{}° together\n",
                    num(al, 3),
                    num(w, 4),
                    num(g, 3),
                    num(p, 3)
                );
            }
            if let (Some(al), Some(w), Some(g)) =
                (m.input_disk_alpha, m.input_disk_rad_s, m.input_disk_gain_margin_db())
            {
                s += &format!(
                    "actuator   disk α = {} at {} rad/s: the motors' effectiveness may change by ±{} dB (loop broken at the plant input)\n",
                    num(al, 3),
                    num(w, 4),
                    num(g, 3)
                );
            }
        }
        if a.poles.is_empty() && self.problem.is_measured() {
            s += "poles      none (measured data: stability by the Nyquist criterion on the data)\n";
        } else {
            s += &format!("poles      {}\n", poles_text(&a.poles));
        }
        let status = if !a.stable {
            match self.problem.measured_verdict(&a.gains.values) {
                Some(Verdict::Unverified(why)) => format!("NOT VERIFIED by the data (treated as unstable): {why}"),
                Some(_) => format!(
                    "UNSTABLE (Nyquist criterion on the data, {} unstable plant poles declared)",
                    self.problem.plant.frd().map_or(0, |f| f.1)
                ),
                None => match a.axis_pole {
                    Some(p) => format!(
                        "NOT CERTIFIED STABLE (treated as unstable): a closed-loop pole at {} lies on the imaginary axis \
                         to within the numerical resolution of the eigenvalues",
                        pole_text(p)
                    ),
                    None => "UNSTABLE".to_string(),
                },
            }
        } else if a.jr > 1.0 + FEAS_TOL {
            format!("J_R = {} > 1: control-moderation constraint violated", num(a.jr, 6))
        } else if a.jr_exact.is_finite() && a.jr_exact > 1.0 + FEAS_TOL {
            format!(
                "J_R = {} > 1 with the exact delay ({} on the Padé model): control-moderation constraint violated",
                num(a.jr_exact, 6),
                num(a.jr, 6)
            )
        } else if !a.disk_ok {
            format!(
                "disk margin α = {} below the required {}: margin requirement violated",
                a.metrics.disk_alpha.map_or("none".into(), |d| num(d, 3)),
                num(self.problem.disk_alpha_min.unwrap_or(0.0), 3)
            )
        } else if a.js <= 1.0 {
            match self.problem.disk_alpha_min {
                Some(d) => format!("requirement met (J_S <= 1, J_R <= 1, disk margin α >= {})", num(d, 4)),
                None => "requirement met (J_S <= 1, J_R <= 1)".to_string(),
            }
        } else {
            format!("requirement NOT met: J_S = {} > 1 (J_R <= 1)", num(a.js, 6))
        };
        s += &format!("status     {status}\n");
        let sr = &self.search;
        if sr.starts > 0 {
            s += &format!(
                "search     {} starts (seed {}), {} feasible; best start #{}: {} iterations, {}; {} norm evaluations in all; {:.0} ms\n",
                sr.starts,
                sr.seed.unwrap_or(0),
                sr.feasible_starts,
                sr.best_start.unwrap_or(0),
                sr.iterations,
                sr.termination,
                sr.evaluations,
                self.seconds * 1e3
            );
        }
        if let Some(e) = &self.extra {
            s += &e.text;
        }
        for l in self.autopilot.iter().flat_map(|a| &a.lines) {
            s += &format!("autopilot  {l}\n");
        }
        for n in &self.notes {
            s += &format!("note       {n}\n");
        }
        for w in &self.warnings {
            s += &format!("warning    {w}\n");
        }
        s
    }

    pub fn render(&self, f: ReportFormat) -> String {
        match f {
            ReportFormat::Text => self.text(),
            ReportFormat::Json => serde_json::to_string_pretty(&self.json()).expect("serialisable") + "\n",
            ReportFormat::Toml => self.toml(),
        }
    }
}

fn pole_text(p: attune::linalg::C64) -> String {
    if p.im == 0.0 {
        num(p.re, 4)
    } else {
        format!("{}{}{}j", num(p.re, 4), if p.im < 0.0 { "-" } else { "+" }, num(p.im.abs(), 4))
    }
}

fn poles_text(poles: &[PoleInfo]) -> String {
    let mut parts = Vec::new();
    for p in poles {
        if p.im < 0.0 {
            continue;
        }
        if p.im == 0.0 {
            parts.push(num(p.re, 4));
        } else {
            parts.push(format!("{}±{}j (ζ {})", num(p.re, 4), num(p.im, 4), num(p.damping, 3)));
        }
    }
    parts.join(", ")
}
