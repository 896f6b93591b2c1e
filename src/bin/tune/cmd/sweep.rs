//! `tune sweep`: many tunes, one row each, safe against interruption.
//!
//! `run` only: the configuration is `crate::cli::sweep`.

use crate::cli::sweep::*;
use crate::cli::SweepFormat;
use crate::exit::{bad_input, failed, failure, Exit};
use crate::io::{read_text, write_atomic};
use anyhow::Context as _;
use anyhow::Result;
use attune::sweep::{run_case, Case, Row};
use rayon::prelude::*;
use std::collections::HashSet;
use std::io::{IsTerminal, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Reads the rows of an existing results file, drops an incomplete last line (a killed run),
/// and returns the keys done and the byte length of the complete part.
fn existing(path: &Path, fmt: SweepFormat) -> Result<(HashSet<String>, Vec<Row>, u64)> {
    let text = read_text(path)?;
    let complete = match text.rfind('\n') {
        Some(i) => &text[..=i],
        None => "",
    };
    let mut rows = Vec::new();
    match fmt {
        SweepFormat::Csv => {
            let mut rdr = csv::Reader::from_reader(complete.as_bytes());
            for (i, r) in rdr.deserialize::<Row>().enumerate() {
                let row = r.map_err(|e| {
                    bad_input(format!("{}: row {}: not a results row ({e}); not resuming", path.display(), i + 2))
                })?;
                rows.push(row);
            }
        }
        SweepFormat::Jsonl => {
            for (i, line) in complete.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
                let row: Row = serde_json::from_str(line).map_err(|e| {
                    bad_input(format!("{}: line {}: not a results row ({e}); not resuming", path.display(), i + 1))
                })?;
                rows.push(row);
            }
        }
    }
    Ok((rows.iter().map(|r| r.key.clone()).collect(), rows, complete.len() as u64))
}

/// One writer per results file: a second run on it (two `--resume` at once wrote 193 duplicate
/// rows) is refused. The OS drops the lock when the process ends, however it ends.
fn lock(f: &std::fs::File, path: &Path) -> Result<()> {
    match f.try_lock() {
        Ok(()) => Ok(()),
        Err(std::fs::TryLockError::WouldBlock) => {
            Err(bad_input(format!("{}: another sweep is writing this file; wait for it to finish", path.display())))
        }
        Err(std::fs::TryLockError::Error(e)) => Err(failure(format!("{}: cannot lock: {e}", path.display()))),
    }
}

fn csv_line(row: &Row, header: bool) -> Result<Vec<u8>> {
    let mut w = csv::WriterBuilder::new().has_headers(header).from_writer(Vec::new());
    w.serialize(row)?;
    w.into_inner().map_err(|e| failure(e.to_string()))
}

/// Runs the validated sweep: appends one row per case as it finishes.
pub fn run(c: Config) -> Result<Exit> {
    let Config { cases: all, shard: (shard_i, shard_n), format: fmt, output, prov, resume, plant, opts, threads, plot } =
        c;
    let prov_path = provenance_path(&output);
    let (done, mut file, write_header) = if resume {
        let mut f = std::fs::OpenOptions::new().append(true).open(&output).with_context(|| failed(output.display()))?;
        lock(&f, &output)?;
        let (done, _, len) = existing(&output, fmt)?;
        // Cut an incomplete last line left by a killed run.
        f.set_len(len).with_context(|| failed(output.display()))?;
        f.flush().ok();
        (done, f, len == 0)
    } else {
        let f = std::fs::File::create_new(&output)
            .with_context(|| failed(format!("{}: cannot create", output.display())))?;
        lock(&f, &output)?;
        let text = serde_json::to_string_pretty(&prov)? + "\n";
        write_atomic(&prov_path, text.as_bytes())?;
        (HashSet::new(), f, true)
    };
    let todo: Vec<&Case> = all.iter().filter(|c| c.index % shard_n == shard_i && !done.contains(&c.key)).collect();
    let total = all.iter().filter(|c| c.index % shard_n == shard_i).count();
    if write_header && fmt == SweepFormat::Csv {
        // The header alone: serialise a dummy row with headers and keep the first line.
        let text = String::from_utf8(csv_line(&Row::default(), true)?).expect("utf-8");
        let header = text.lines().next().unwrap_or("").to_string() + "\n";
        file.write_all(header.as_bytes()).with_context(|| failed(output.display()))?;
        file.sync_data().ok();
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let s = stop.clone();
        // First signal: finish the cases in flight, start no new one. A second signal exits at
        // once (a case that does not finish must not hold the process): rows are written whole,
        // and --resume cuts a partial last line.
        let _ = ctrlc::set_handler(move || {
            if s.swap(true, Ordering::SeqCst) {
                std::process::exit(Exit::Interrupted as i32);
            }
        });
    }
    let writer = Mutex::new(file);
    let finished = AtomicUsize::new(0);
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(todo.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} cases  {per_sec}  eta {eta}")
                .expect("template")
                .progress_chars("=> "),
        );
        Some(b)
    } else {
        None
    };
    let t0 = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let write_err: Mutex<Option<String>> = Mutex::new(None);
    pool.install(|| {
        todo.par_iter().for_each(|case| {
            if stop.load(Ordering::SeqCst) {
                return;
            }
            let row = run_case(&plant, case, &opts);
            let bytes = match fmt {
                SweepFormat::Csv => csv_line(&row, false),
                SweepFormat::Jsonl => {
                    serde_json::to_string(&row).map(|s| (s + "\n").into_bytes()).map_err(|e| failure(e.to_string()))
                }
            };
            match bytes {
                Ok(b) => {
                    let mut f = writer.lock().expect("writer");
                    // One write per row: a killed run leaves at most one incomplete last line.
                    if let Err(e) = f.write_all(&b).and_then(|_| f.flush()) {
                        *write_err.lock().expect("lock") = Some(e.to_string());
                        stop.store(true, Ordering::SeqCst);
                    }
                }
                Err(e) => *write_err.lock().expect("lock") = Some(e.to_string()),
            }
            finished.fetch_add(1, Ordering::SeqCst);
            if let Some(b) = &bar {
                b.inc(1);
            }
        })
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    writer.lock().expect("writer").sync_all().ok();
    if let Some(e) = write_err.lock().expect("lock").take() {
        return Err(failure(format!("{}: {e}", output.display())));
    }
    let n = finished.load(Ordering::SeqCst);
    let secs = t0.elapsed().as_secs_f64();
    let (_, rows, _) = existing(&output, fmt)?;
    let count = |s: &str| rows.iter().filter(|r| r.status == s).count();
    eprintln!(
        "{n} cases in {:.1} s ({:.1} cases/s); {} of {} in {}: {} met, {} not met, {} infeasible, {} errors",
        secs,
        n as f64 / secs.max(1e-9),
        rows.len(),
        total,
        output.display(),
        count("met"),
        count("not-met"),
        count("infeasible"),
        count("error")
    );
    if stop.load(Ordering::SeqCst) && n < todo.len() {
        eprintln!("interrupted: {} of {} cases left; rerun with --resume to continue", todo.len() - n, todo.len());
        return Ok(Exit::Interrupted);
    }
    if let Some(dir) = &plot {
        let figures = [
            (FIGURES[0], attune::plot::sweep::achieved_drb(&rows)),
            (FIGURES[1], attune::plot::sweep::js_frontier(&rows)),
        ];
        crate::plots::write_figures(dir, &figures)?;
        eprintln!("wrote drb.svg and js.svg to {}", dir.display());
    }
    Ok(Exit::Ok)
}

/// `tune sweep merge`: the shards' rows, checked to be one run's and every case once, in case
/// order, with the whole sweep's provenance.
pub fn merge(m: &MergeArgs) -> Result<Exit> {
    let inputs: Vec<&Path> = m.shards.iter().map(|p| p.as_path()).collect();
    crate::io::check_outputs(&[m.output.as_path()], None, &inputs)?;
    if m.output.exists() {
        return Err(bad_input(format!("{}: exists; merge into a new file", m.output.display())));
    }
    let is_jsonl = |p: &Path| p.extension().is_some_and(|e| e == "jsonl");
    let fmt = if is_jsonl(&m.shards[0]) { SweepFormat::Jsonl } else { SweepFormat::Csv };
    if m.shards.iter().any(|p| is_jsonl(p) != (fmt == SweepFormat::Jsonl))
        || is_jsonl(&m.output) != (fmt == SweepFormat::Jsonl)
    {
        return Err(bad_input(
            "tune sweep merge: the shards and the output must all be CSV or all JSON Lines (.jsonl)",
        ));
    }
    let mut first: Option<(std::path::PathBuf, Provenance)> = None;
    let mut seen: Vec<Option<std::path::PathBuf>> = Vec::new();
    let mut rows: Vec<Row> = Vec::new();
    let mut n_shards = 0;
    for path in &m.shards {
        let prov_path = provenance_path(path);
        let prov: Provenance = std::fs::read_to_string(&prov_path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .ok_or_else(|| bad_input(format!("{}: no readable {} beside it", path.display(), prov_path.display())))?;
        let (i, n) = match prov.shard.as_deref().map(|s| parse_shard(s, |_| None)) {
            Some(Ok(v)) => v,
            _ => {
                return Err(bad_input(format!(
                    "{}: not a shard (its provenance records no --shard I/N)",
                    path.display()
                )))
            }
        };
        match &first {
            None => {
                n_shards = n;
                seen = vec![None; n];
                first = Some((path.clone(), Provenance { shard: None, ..prov }));
            }
            Some((p0, f)) => {
                let same = Provenance { shard: None, ..prov };
                if &same != f {
                    return Err(bad_input(format!(
                        "{}: another run than {} (the model, the cases or the options differ: compare their \
                         .provenance.json)",
                        path.display(),
                        p0.display()
                    )));
                }
                if n != n_shards {
                    return Err(bad_input(format!(
                        "{}: shard {}/{n}, but {} is one of {n_shards}",
                        path.display(),
                        i + 1,
                        p0.display()
                    )));
                }
            }
        }
        if let Some(other) = &seen[i] {
            return Err(bad_input(format!("{} and {}: both are shard {}/{n}", other.display(), path.display(), i + 1)));
        }
        seen[i] = Some(path.clone());
        let (_, shard_rows, _) = existing(path, fmt)?;
        if let Some(r) = shard_rows.iter().find(|r| r.case >= prov.cases) {
            return Err(bad_input(format!(
                "{}: case {} is beyond the run's {} cases",
                path.display(),
                r.case,
                prov.cases
            )));
        }
        if let Some(r) = shard_rows.iter().find(|r| r.case % n != i) {
            return Err(bad_input(format!("{}: case {} is not one of shard {}/{n}'s", path.display(), r.case, i + 1)));
        }
        rows.extend(shard_rows);
    }
    let (_, prov) = first.expect("at least one shard");
    let missing_shards: Vec<String> =
        seen.iter().enumerate().filter(|(_, s)| s.is_none()).map(|(i, _)| format!("{}/{n_shards}", i + 1)).collect();
    if !missing_shards.is_empty() {
        return Err(bad_input(format!("tune sweep merge: shard {} not given", missing_shards.join(", "))));
    }
    rows.sort_by_key(|r| r.case);
    if let Some(w) = rows.windows(2).find(|w| w[0].case == w[1].case || w[0].key == w[1].key) {
        return Err(bad_input(format!("tune sweep merge: case {} appears twice", w[1].case)));
    }
    let have: HashSet<usize> = rows.iter().map(|r| r.case).collect();
    let missing: Vec<usize> = (0..prov.cases).filter(|c| !have.contains(c)).collect();
    if !missing.is_empty() {
        let list: Vec<String> = missing.iter().take(8).map(|c| c.to_string()).collect();
        return Err(bad_input(format!(
            "tune sweep merge: {} of the {} cases are in no shard (case {}{}): finish the shard with --resume",
            missing.len(),
            prov.cases,
            list.join(", "),
            if missing.len() > 8 { ", ..." } else { "" }
        )));
    }
    // The rows' keys, in case order, are the run's cases (its fingerprint).
    let keys: String = rows.iter().map(|r| r.key.as_str()).collect::<Vec<_>>().join("\n");
    if format!("{:016x}", fnv(keys.as_bytes())) != prov.cases_fnv {
        return Err(bad_input(
            "tune sweep merge: the rows' case keys are not the cases the provenance records (edited rows?)",
        ));
    }
    let mut out = Vec::new();
    for (k, row) in rows.iter().enumerate() {
        match fmt {
            SweepFormat::Csv => out.extend(csv_line(row, k == 0)?),
            SweepFormat::Jsonl => {
                out.extend(serde_json::to_string(row).map_err(|e| failure(e.to_string()))?.into_bytes());
                out.push(b'\n');
            }
        }
    }
    let prov_text = serde_json::to_string_pretty(&prov)? + "\n";
    write_atomic(&provenance_path(&m.output), prov_text.as_bytes())?;
    write_atomic(&m.output, &out)?;
    eprintln!("merged {} shards: {} cases into {}", n_shards, rows.len(), m.output.display());
    Ok(Exit::Ok)
}
