//! `tune norm`: the H∞ norm of LTI models.
//!
//! `run` only: the configuration is `crate::cli::norm`.

use crate::cli::models::load_any_model;
use crate::cli::norm::*;
use crate::cli::Format;
use crate::exit::Exit;
use crate::fmt::num;
use anyhow::Result;
use attune::norm::Stability;
use serde::Serialize;

#[derive(Serialize)]
struct Row {
    file: String,
    hinf: Option<f64>,
    peak_rad_s: Option<f64>,
    stable: bool,
    iterations: usize,
    evaluations: usize,
    /// The offending pole `[re, im]` when the model is not stable.
    unstable_pole: Option<[f64; 2]>,
    /// The realisation was too ill-conditioned for double precision: the peak was searched in
    /// double-double.
    extended_precision: bool,
}

/// Computes the norm of each file and prints the table.
pub fn run(c: Config) -> Result<Exit> {
    let mut rows = Vec::new();
    let mut status = Exit::Ok;
    for path in c.files {
        let model = match load_any_model(path) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("error: {e:#}");
                status = Exit::BadInput;
                continue;
            }
        };
        let lti = match model.lti() {
            Ok(l) => l,
            Err(e) => {
                eprintln!("error: {}: {e}", path.display());
                status = Exit::BadInput;
                continue;
            }
        };
        match lti.hinf_norm(&c.opts) {
            Ok(attune::spec::ModelNorm { norm: r, realisation_differs }) => {
                if let (Some((v, what, why)), Some(w)) = (realisation_differs, r.peak_rad_s) {
                    eprintln!(
                        "note: {}: the realisation gives {}, the file's {what} {} at {} rad/s; the file's value is \
                         reported{why}",
                        path.display(),
                        crate::fmt::num(v, 10),
                        crate::fmt::num(r.value, 10),
                        crate::fmt::num(w, 10)
                    );
                }
                if r.extended_precision {
                    eprintln!(
                        "note: {}: this realisation is too ill-conditioned for double precision (iterative refinement \
                         of G(jω) does not converge): the peak was searched with every evaluation in double-double; \
                         a better-conditioned realisation (balanced, or modal) is faster",
                        path.display()
                    );
                }
                let pole = match r.stability {
                    Stability::Stable => None,
                    Stability::Unstable { pole } | Stability::ImaginaryAxisPole { pole } => Some([pole.re, pole.im]),
                };
                rows.push(Row {
                    file: path.display().to_string(),
                    hinf: r.value.is_finite().then_some(r.value),
                    peak_rad_s: r.peak_rad_s,
                    stable: r.stability.is_stable(),
                    iterations: r.iterations,
                    evaluations: r.evaluations,
                    unstable_pole: pole,
                    extended_precision: r.extended_precision,
                });
            }
            Err(e) => {
                eprintln!("error: {}: {e}", path.display());
                if status == Exit::Ok {
                    status = Exit::Failure;
                }
            }
        }
    }
    let out = match c.format {
        Format::Json => serde_json::to_string_pretty(&rows)? + "\n",
        Format::Text if rows.is_empty() => String::new(),
        Format::Text => text(&rows),
    };
    crate::io::emit(None, &out)?;
    Ok(status)
}

fn text(rows: &[Row]) -> String {
    let w = rows.iter().map(|r| r.file.len()).max().unwrap_or(4).max(4);
    let mut s = format!("{:<w$}  {:>20}  {:>14}  {:>5}  {}\n", "file", "hinf", "peak_rad_s", "iter", "stable");
    for r in rows {
        let hinf = r.hinf.map_or("inf".to_string(), |v| num(v, 13));
        let peak = match (r.hinf, r.peak_rad_s) {
            (None, _) => "-".to_string(),
            (Some(_), None) => "inf".to_string(),
            (Some(_), Some(w)) => num(w, 9),
        };
        let stable = match r.unstable_pole {
            None => "yes".to_string(),
            Some([re, im]) => {
                format!("no (pole {}{}{}j)", num(re, 6), if im < 0.0 { "-" } else { "+" }, num(im.abs(), 6))
            }
        };
        s += &format!("{:<w$}  {hinf:>20}  {peak:>14}  {:>5}  {stable}\n", r.file, r.iterations);
    }
    s
}
