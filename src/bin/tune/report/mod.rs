//! The report of `tune` and `tune analyze`: text ([`text`]), JSON ([`json`]) and the TOML gains
//! file.

mod json;
mod text;

pub use text::cause_text;

use crate::fmt::num;
use attune::spec::{Axis, GainsHeader, Requirement};
use attune::tuning::{Analysis, Problem};
use serde_json::Value;

/// Output formats of `tune` and `tune analyze`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ReportFormat {
    /// A readable report.
    Text,
    /// A gains file (read back by `tune analyze --gains` and `tune simulate --gains`).
    Toml,
    /// JSON for scripts.
    Json,
}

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
    /// ArduPilot's sqrt-controller limit (rad/s²), for the linear range of the design's gains.
    pub sqrt_accel: Option<f64>,
}

impl Report<'_> {
    /// The attitude error (rad) below which ArduPilot's sqrt controller is linear with the
    /// design's `K_R` (`limit/K_R²`), in ArduPilot's loop.
    pub fn sqrt_linear_limit(&self) -> Option<f64> {
        let a = self.autopilot.as_ref()?.sqrt_accel?;
        let kr = self.analysis.gains.kr();
        (self.analysis.gains.arch == attune::arch::Arch::Cascade && kr > 0.0).then(|| a / (kr * kr))
    }
}

/// A further section of a report: text lines, a JSON value and `[report]` entries.
pub struct Extra {
    pub text: String,
    pub json_key: &'static str,
    pub json: Value,
    pub toml: Vec<(String, toml::Value)>,
}

impl Report<'_> {
    /// The actuator disk margin against the gain error of a model normalised for another
    /// autopilot (about 3 dB on a quad X): `mismatch` is whose normalisation the model has and
    /// the quad-X factor to this loop's ([`crate::cli::autopilot::Applied::normalization_mismatch`]).
    pub fn normalization_warning(a: &Analysis, mismatch: Option<(&'static str, f64)>) -> Option<String> {
        let (whose, factor) = mismatch?;
        let db = 20.0 * factor.log10();
        let margin = a.metrics.input_disk_gain_margin_db().filter(|_| a.stable);
        let verdict = match margin {
            Some(g) if g > db.abs() => {
                format!("±{} dB: it covers the mismatch, with {} dB to spare", num(g, 3), num(g - db.abs(), 2))
            }
            Some(g) => format!("only ±{} dB: it does NOT cover the mismatch", num(g, 3)),
            None => "no finite margin".to_string(),
        };
        Some(format!(
            "the model's input is {whose}'s normalised torque, the loop another mixer's: on a quad X the loop gain is off \
             by {} dB (multiply the model's gain by {} to convert it); at the actuator this design tolerates {verdict}",
            num(db, 3),
            num(factor, 4)
        ))
    }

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

    pub fn render(&self, f: ReportFormat) -> String {
        match f {
            ReportFormat::Text => self.text(),
            ReportFormat::Json => serde_json::to_string_pretty(&self.json()).expect("serialisable") + "\n",
            ReportFormat::Toml => self.toml(),
        }
    }
}
