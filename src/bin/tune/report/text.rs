//! The text report.

use super::Report;
use crate::fmt::num;
use attune::loops::nyquist::Verdict;
use attune::loops::sampled::{SampledFigures, Sampling};
use attune::metrics::PoleInfo;
use attune::tuning::{Analysis, Cause, Problem};

impl Report<'_> {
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
        if let (Some(f), Some(c)) = (a.sampled, self.problem.sampled.as_ref()) {
            s += &format!("sampled    {}\n", sampled_text(&f, &c.sampling));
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
        let status = cause_text(&a.verdict().cause, a, self.problem);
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
        if let Some(lim) = self.sqrt_linear_limit() {
            s += &format!(
                "autopilot  with K_R = {} the sqrt controller is linear for attitude errors below {}°: this report's \
                 analysis holds below that, larger steps are slower\n",
                num(a.gains.kr(), 5),
                num(lim.to_degrees(), 3)
            );
        }
        for n in &self.notes {
            s += &format!("note       {n}\n");
        }
        for w in &self.warnings {
            s += &format!("warning    {w}\n");
        }
        s
    }
}

/// `J_S 1.0712, J_R 0.9571 at 400 Hz (attitude every 2 steps, latency 0-1 step; worst 1)`.
pub fn sampled_text(f: &SampledFigures, s: &Sampling) -> String {
    let how = format!(
        "{} Hz, exact hold and {} ms delay, attitude loop every {} step(s), setpoint {} step(s) late",
        num(s.rate_hz, 4),
        num(f.delay * 1e3, 4),
        s.attitude_every,
        if s.latency.0 == s.latency.1 { s.latency.0.to_string() } else { format!("{}-{}", s.latency.0, s.latency.1) }
    );
    if !f.stable {
        return format!(
            "UNSTABLE ({how}): spectral radius {} at {} rad/s, latency {}",
            num(f.spectral_radius, 6),
            num(f.radius_rad_s, 4),
            f.latency
        );
    }
    let at = |w: Option<f64>| w.map_or(String::new(), |w| format!(" at {} rad/s", num(w, 4)));
    format!(
        "J_S {}{}, J_R {}{} ({how}; J_R worst at {} step(s))",
        num(f.js, 6),
        at(f.js_peak_rad_s),
        num(f.jr, 6),
        at(f.jr_peak_rad_s),
        f.latency
    )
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

/// The status line's text for a verdict's cause (also the reason an export is refused).
pub fn cause_text(cause: &Cause, a: &Analysis, problem: &Problem) -> String {
    match *cause {
        Cause::Unstable => match problem.measured_verdict(&a.gains.values) {
            Some(Verdict::Unverified(why)) => format!("NOT VERIFIED by the data (treated as unstable): {why}"),
            Some(_) => format!(
                "UNSTABLE (Nyquist criterion on the data, {} unstable plant poles declared)",
                problem.plant.frd().map_or(0, |f| f.1)
            ),
            None => match a.axis_pole {
                Some(p) => format!(
                    "NOT CERTIFIED STABLE (treated as unstable): a closed-loop pole at {} lies on the imaginary axis \
                     to within the numerical resolution of the eigenvalues",
                    pole_text(p)
                ),
                None => "UNSTABLE".to_string(),
            },
        },
        Cause::UnstableSampled { spectral_radius, at_rad_s } => format!(
            "UNSTABLE as the autopilot samples the loop: spectral radius {} at {} rad/s",
            num(spectral_radius, 6),
            num(at_rad_s, 4)
        ),
        Cause::Jr { jr } => format!("J_R = {} > 1: control-moderation constraint violated", num(jr, 6)),
        Cause::JrExact { exact, pade } => format!(
            "J_R = {} > 1 with the exact delay ({} on the Padé model): control-moderation constraint violated",
            num(exact, 6),
            num(pade, 6)
        ),
        Cause::JrSampled { sampled, continuous } => format!(
            "J_R = {} > 1 as the autopilot samples the loop ({} continuous): control-moderation constraint violated",
            num(sampled, 6),
            num(continuous, 6)
        ),
        Cause::DiskMargin { alpha } => format!(
            "disk margin α = {} below the required {}: margin requirement violated",
            alpha.map_or("none".into(), |d| num(d, 3)),
            num(problem.disk_alpha_min.unwrap_or(0.0), 3)
        ),
        Cause::Met => match problem.disk_alpha_min {
            Some(d) => format!("requirement met (J_S <= 1, J_R <= 1, disk margin α >= {})", num(d, 4)),
            None => "requirement met (J_S <= 1, J_R <= 1)".to_string(),
        },
        Cause::JsAbove { js } => format!("requirement NOT met: J_S = {} > 1 (J_R <= 1)", num(js, 6)),
    }
}
