//! `tune sweep`: many tunes, one row each, safe against interruption.

use crate::cli::{SweepArgs, SweepFormat};
use crate::exit::{bad, bad_input, failed, failure, Exit};
use crate::io::{read_text, write_atomic};
use crate::setup::{load_plant, load_requirement};
use anyhow::Context as _;
use anyhow::Result;
use attune::arch::Arch;
use attune::spec::Requirement;
use attune::sweep::{cases, parse_fix_set, parse_grid, run_case, Case, Row, SweepOptions};
use attune::tuning::TuneOptions;
use rayon::prelude::*;
use std::collections::HashSet;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// The files `--plot DIR` writes.
const FIGURES: [&str; 2] = ["drb.svg", "js.svg"];

fn requirement_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| bad(format!("{}: cannot read directory", p.display())))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "toml"))
                .collect();
            v.sort();
            if v.is_empty() {
                return Err(bad_input(format!("{}: no *.toml requirement files", p.display())));
            }
            out.extend(v);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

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

/// FNV-1a, 64 bit: a stable fingerprint (std's hasher may change between Rust releases).
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3))
}

/// What produced a results file, kept beside it in `FILE.provenance.json`: `--resume` refuses
/// to add rows from a run that differs in any of these.
#[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
struct Provenance {
    model: String,
    model_fnv: String,
    cases: usize,
    cases_fnv: String,
    starts: usize,
    seed: u64,
    pade: usize,
    deriv_filter: Option<f64>,
    shard: Option<String>,
    /// `--autopilot` with the hash of `--params` and the `--set` overrides.
    #[serde(default)]
    autopilot: Option<String>,
}

fn provenance_path(out: &Path) -> std::path::PathBuf {
    let mut name = out.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".provenance.json");
    out.with_file_name(name)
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

/// The validated `tune sweep`: the cases, the plant and loop they are tuned on, and the results
/// file (checked against its provenance when resuming), all before any case runs.
pub struct Config {
    cases: Vec<Case>,
    shard: (usize, usize),
    format: SweepFormat,
    output: PathBuf,
    prov: Provenance,
    /// The results file exists and its provenance matches: append to it.
    resume: bool,
    plant: attune::loops::AxisPlant,
    opts: SweepOptions,
    threads: usize,
    plot: Option<PathBuf>,
}

/// Validates the arguments of `tune sweep`, reads its inputs and checks the results file.
pub fn config(a: &SweepArgs) -> Result<Config> {
    let mut inputs = vec![a.model.as_path()];
    inputs.extend(a.lp.ap.params.as_deref());
    crate::io::check_outputs(&[a.output.as_path()], a.plot.as_deref().map(|d| (d, &FIGURES[..])), &inputs)?;
    let archs: Vec<Arch> = a
        .arch
        .split(',')
        .map(|s| {
            Arch::parse(s.trim()).ok_or_else(|| bad_input(format!("--arch: unknown law `{}` (cascade, pi)", s.trim())))
        })
        .collect::<Result<_>>()?;
    let loaded = load_plant(&a.model)?;
    let cfg = crate::autopilot::config(&a.lp.ap)?;
    let mut applied = match &cfg {
        Some(c) => {
            if archs.contains(&Arch::Pi) {
                return Err(bad_input("--autopilot: the autopilots run the cascade law; drop pi from --arch"));
            }
            Some(c.apply(loaded.model.axis, &loaded.model, &a.model, false)?)
        }
        None => None,
    };
    let bases: Vec<Requirement> = if a.reqs.is_empty() {
        vec![load_requirement(&a.req)?]
    } else {
        requirement_files(&a.reqs)?.iter().map(|p| load_requirement(&p.display().to_string())).collect::<Result<_>>()?
    };
    let grid = a.grid.iter().map(|g| parse_grid(g).with_context(|| bad("--grid"))).collect::<Result<Vec<_>>>()?;
    let fixes = if a.fix.is_empty() { vec!["none".to_string()] } else { a.fix.clone() };
    let fixes = fixes.iter().map(|f| parse_fix_set(f).with_context(|| bad("--fix"))).collect::<Result<Vec<_>>>()?;
    let all = cases(&archs, &fixes, &bases, &grid).with_context(|| bad("sweep"))?;
    let (shard_i, shard_n) = match &a.shard {
        None => (0, 1),
        Some(s) => {
            let (i, n) = s.split_once('/').ok_or_else(|| bad_input(format!("--shard: expected I/N, got `{s}`")))?;
            let (i, n): (usize, usize) = (
                i.trim().parse().map_err(|_| bad_input(format!("--shard: `{i}` is not a number")))?,
                n.trim().parse().map_err(|_| bad_input(format!("--shard: `{n}` is not a number")))?,
            );
            if n == 0 || i == 0 || i > n {
                return Err(bad_input(format!("--shard: need 1 <= I <= N, got {i}/{n}")));
            }
            (i - 1, n)
        }
    };
    let max = attune::lti::pade::MAX_ORDER;
    if a.search.starts == 0 || !(1..=max).contains(&a.lp.pade) {
        return Err(bad_input(format!("--starts must be >= 1 and --pade in 1..={max}")));
    }
    // Checked here, not per case (every row once read `error` for a bad N).
    attune::tuning::Loop::paper(Arch::Cascade, a.lp.deriv_filter).with_context(|| bad("--deriv-filter"))?;
    let fmt = a.format.unwrap_or(if a.output.extension().is_some_and(|e| e == "jsonl") {
        SweepFormat::Jsonl
    } else {
        SweepFormat::Csv
    });
    let model_text = read_text(&a.model)?;
    let keys: String = all.iter().map(|c| c.key.as_str()).collect::<Vec<_>>().join("\n");
    let prov = Provenance {
        model: a.model.display().to_string(),
        model_fnv: format!("{:016x}", fnv(model_text.as_bytes())),
        cases: all.len(),
        cases_fnv: format!("{:016x}", fnv(keys.as_bytes())),
        starts: a.search.starts,
        seed: a.search.seed,
        pade: a.lp.pade,
        deriv_filter: a.lp.deriv_filter,
        shard: a.shard.clone(),
        autopilot: a.lp.ap.autopilot.as_ref().map(|name| {
            let params = cfg
                .as_ref()
                .and_then(|c| c.params.as_ref())
                .map(|(p, _)| format!(" params {:016x}", fnv(std::fs::read(p).unwrap_or_default().as_slice())));
            format!("{name}{} set [{}]", params.unwrap_or_default(), a.lp.ap.set.join(","))
        }),
    };
    let prov_path = provenance_path(&a.output);
    // The output file: fresh, or resumed (when it was produced by the same run).
    let resume = a.output.exists();
    if resume {
        if !a.resume {
            return Err(bad_input(format!(
                "{}: exists; use --resume to continue it, or remove it",
                a.output.display()
            )));
        }
        let recorded: Provenance =
            std::fs::read_to_string(&prov_path).ok().and_then(|t| serde_json::from_str(&t).ok()).ok_or_else(|| {
                bad_input(format!(
                    "{}: no readable {} beside it, so what produced its rows is unknown; not resuming",
                    a.output.display(),
                    prov_path.display()
                ))
            })?;
        if recorded != prov {
            let mut diff = Vec::new();
            if recorded.model_fnv != prov.model_fnv {
                diff.push(format!("the model ({} then, {} now, or its contents changed)", recorded.model, prov.model));
            }
            if (recorded.cases, &recorded.cases_fnv) != (prov.cases, &prov.cases_fnv) {
                diff.push(format!(
                    "the cases ({} then, {} now: --arch, --fix, --reqs or --grid)",
                    recorded.cases, prov.cases
                ));
            }
            for (name, then, now) in [
                ("--starts", recorded.starts.to_string(), prov.starts.to_string()),
                ("--seed", recorded.seed.to_string(), prov.seed.to_string()),
                ("--pade", recorded.pade.to_string(), prov.pade.to_string()),
                ("--deriv-filter", format!("{:?}", recorded.deriv_filter), format!("{:?}", prov.deriv_filter)),
                ("--shard", format!("{:?}", recorded.shard), format!("{:?}", prov.shard)),
                (
                    "--autopilot",
                    recorded.autopilot.clone().unwrap_or_else(|| "none".into()),
                    prov.autopilot.clone().unwrap_or_else(|| "none".into()),
                ),
            ] {
                if then != now {
                    diff.push(format!("{name} ({then} then, {now} now)"));
                }
            }
            return Err(bad_input(format!(
                "{}: was produced by a different run: {}; not resuming",
                a.output.display(),
                diff.join(", ")
            )));
        }
    }
    let mut tune = TuneOptions { starts: a.search.starts, seed: a.search.seed, ..TuneOptions::default() };
    let autopilot = match applied.as_mut() {
        Some(ap) => {
            ap.refuse_gain_overrides("tuned")?;
            ap.bound_gains(&mut tune.bounds, &[None; 4], crate::emit::torque_scale(loaded.model.input).unwrap_or(1.0));
            for n in ap.notes() {
                eprintln!("autopilot: {n}");
            }
            Some(ap.autopilot_loop()?)
        }
        None => None,
    };
    let plant = loaded.plant.clone();
    let opts = SweepOptions { tune, pade: a.lp.pade, deriv_filter: a.lp.deriv_filter, autopilot };
    let threads = a.threads.unwrap_or(0);
    Ok(Config {
        cases: all,
        shard: (shard_i, shard_n),
        format: fmt,
        output: a.output.clone(),
        prov,
        resume,
        plant,
        opts,
        threads,
        plot: a.plot.clone(),
    })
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
