//! A flight log as CSV: the columns named by `--columns`, or found by their headers.

use super::Source;
use crate::exit::{bad, bad_input};
use crate::io::read_text;
use anyhow::Context as _;
use anyhow::Result;
use attune::ident::Series;
use std::path::Path;

pub fn read_csv(path: &Path, columns: Option<&str>) -> Result<(Series, Series, Option<Series>, Source)> {
    let mut names =
        [("time", "time_s".to_string()), ("u", "u".into()), ("y", "y".into()), ("r", "r".into()), ("d", "d".into())];
    let (mut r_given, mut d_given) = (false, false);
    let mut seen: Vec<&str> = Vec::new();
    for item in columns.into_iter().flat_map(|c| c.split(',')).map(str::trim).filter(|s| !s.is_empty()) {
        let (k, v) = item.split_once('=').ok_or_else(|| bad_input(format!("--columns `{item}`: expected KEY=NAME")))?;
        let slot = names
            .iter_mut()
            .find(|n| n.0 == k.trim())
            .ok_or_else(|| bad_input(format!("--columns: `{k}` is not one of time, u, y, r, d")))?;
        if seen.contains(&slot.0) {
            return Err(bad_input(format!("--columns: {} is mapped twice", slot.0)));
        }
        seen.push(slot.0);
        slot.1 = v.trim().to_string();
        r_given |= k.trim() == "r";
        d_given |= k.trim() == "d";
    }
    for i in 0..names.len() {
        for j in 0..i {
            // r and d are optional: their default names clash only when they are in use.
            let used = |k: usize| k < 3 || (k == 3 && r_given) || (k == 4 && d_given);
            if names[i].1 == names[j].1 && used(i) && used(j) {
                return Err(bad_input(format!(
                    "--columns: {} and {} are both the column `{}`: the signals must be different columns",
                    names[j].0, names[i].0, names[i].1
                )));
            }
        }
    }
    let text = read_text(path)?;
    let mut rdr = csv::ReaderBuilder::new().comment(Some(b'#')).trim(csv::Trim::All).from_reader(text.as_bytes());
    let header: Vec<String> = rdr.headers().with_context(|| bad(path.display()))?.iter().map(String::from).collect();
    let col = |name: &str| header.iter().position(|h| h == name);
    let idx: Vec<Option<usize>> = names.iter().map(|n| col(&n.1)).collect();
    for (k, (key, name)) in names.iter().enumerate().take(3) {
        if idx[k].is_none() {
            return Err(bad_input(format!(
                "{}: no column `{name}` for {key} (the header has {}); map it with --columns {key}=NAME",
                path.display(),
                header.join(", ")
            )));
        }
    }
    if r_given && idx[3].is_none() {
        return Err(bad_input(format!("{}: no column `{}` for r", path.display(), names[3].1)));
    }
    if d_given && idx[4].is_none() {
        return Err(bad_input(format!("{}: no column `{}` for d", path.display(), names[4].1)));
    }
    let mut cols: [Vec<f64>; 5] = Default::default();
    for (line, rec) in rdr.records().enumerate() {
        let rec = rec.with_context(|| bad(path.display()))?;
        for k in 0..5 {
            if let Some(i) = idx[k] {
                let f = rec.get(i).unwrap_or("");
                let v: f64 = f.parse().map_err(|_| {
                    bad_input(format!("{}: line {}: {} `{f}` is not a number", path.display(), line + 2, names[k].1))
                })?;
                cols[k].push(v);
            }
        }
    }
    if let Some(k) = cols[0].iter().position(|t| !t.is_finite()) {
        return Err(bad_input(format!(
            "{}: line {}: {} `{}` is not a finite time",
            path.display(),
            k + 2,
            names[0].1,
            cols[0][k]
        )));
    }
    // Log time, as for ULog: seconds from the first sample, which --from/--to count from.
    let t0 = cols[0].first().copied().unwrap_or(0.0);
    let t: Vec<f64> = cols[0].iter().map(|t| t - t0).collect();
    let s = |v: &Vec<f64>| Series { t: t.clone(), v: v.clone() };
    let r = idx[3].map(|_| s(&cols[3]));
    // d only when mapped: a column that happens to be named `d` is not taken for an injection.
    let injection = if d_given { idx[4].map(|_| s(&cols[4])) } else { None };
    let mut signals = vec![("u".to_string(), names[1].1.clone()), ("y".into(), names[2].1.clone())];
    if r.is_some() {
        signals.push(("r".into(), names[3].1.clone()));
    }
    if injection.is_some() {
        signals.push(("d".into(), format!("{} (the logged injection: the instrument)", names[4].1)));
    }
    Ok((
        s(&cols[1]),
        s(&cols[2]),
        r,
        Source {
            signals,
            includes: Vec::new(),
            warnings: Vec::new(),
            landed: Vec::new(),
            injection,
            normalization: None,
            truncated: None,
        },
    ))
}
