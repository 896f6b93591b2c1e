//! `tune sweep`'s arguments.
//!
//! The arguments, and their validation into a [`Config`] (files read, outputs checked) before any work.

use super::{parse_threads, LoopArgs, SearchArgs};
use crate::cli::setup::{load_plant, load_requirement};
use crate::exit::{bad, bad_input};
use crate::io::read_text;
use anyhow::Context as _;
use anyhow::Result;
use attune::arch::Arch;
use attune::spec::Requirement;
use attune::sweep::{cases, parse_fix_set, parse_grid, Case, SweepOptions};
use attune::tuning::TuneOptions;
use clap::{Args, ValueEnum};
use std::path::Path;
use std::path::PathBuf;

/// Sweep output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SweepFormat {
    /// Comma-separated values with a header.
    Csv,
    /// One JSON object per line.
    Jsonl,
}

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The single-axis model (TOML model file).
    #[arg(value_name = "MODEL", required = true)]
    pub model: Option<PathBuf>,
    /// Laws, comma-separated: cascade, pi or cascade,pi.
    #[arg(long, value_name = "ARCH[,ARCH]", default_value = "cascade")]
    pub arch: String,
    /// Requirement files, or directories of them (*.toml, in name order). Takes every
    /// following word, so give MODEL before it.
    #[arg(long, value_name = "FILE|DIR", num_args = 1..)]
    pub reqs: Vec<PathBuf>,
    /// Base requirement for --grid when --reqs is not given (a shipped name or a file).
    #[arg(long, value_name = "NAME|FILE", default_value = "lbw")]
    pub req: String,
    /// A grid axis over a requirement key: `drb=2:12:0.5` (LO:HI:STEP) or `hf_db=3,6,8`.
    /// Keys: drb, hf_db, lf_db, sensitivity.k/p/z, control.k/p/z. Repeatable (cartesian product).
    #[arg(long, value_name = "KEY=SPEC")]
    pub grid: Vec<String>,
    /// A set of fixed gains, e.g. `kd=0`; `none` for none. Each occurrence is one set.
    #[arg(long, value_name = "SET")]
    pub fix: Vec<String>,
    #[command(flatten)]
    pub search: SearchArgs,
    #[command(flatten)]
    pub lp: LoopArgs,
    /// Results file (written as cases finish).
    #[arg(short = 'o', long = "output", value_name = "FILE", required = true)]
    pub output: Option<PathBuf>,
    /// Format of the results; default from the extension (.jsonl), else csv.
    #[arg(long, value_enum)]
    pub format: Option<SweepFormat>,
    /// Skip the cases already in the output file and append the rest.
    #[arg(long)]
    pub resume: bool,
    /// Run only the cases with index ≡ I−1 (mod N), e.g. `--shard 2/3`. `auto` takes I and N
    /// from the scheduler: Slurm's SLURM_ARRAY_TASK_ID (relative to SLURM_ARRAY_TASK_MIN, in
    /// steps of SLURM_ARRAY_TASK_STEP) and SLURM_ARRAY_TASK_COUNT, or a Kubernetes Indexed
    /// Job's JOB_COMPLETION_INDEX (0-based) with the count given as `auto/N`.
    #[arg(long, value_name = "I/N|auto[/N]")]
    pub shard: Option<String>,
    /// Worker threads, 1 to 256 (default: all cores).
    #[arg(long, value_name = "N", value_parser = parse_threads)]
    pub threads: Option<usize>,
    /// Draw the trade-off (drb.svg, js.svg) from the finished results file into DIR.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
}

/// What `tune sweep` does besides sweeping.
#[derive(clap::Subcommand, Debug)]
pub enum SweepAction {
    /// Join the results files of a sharded sweep into the table of the whole sweep.
    ///
    /// Every shard's provenance (FILE.provenance.json) must record the same run (the model's
    /// and the cases' fingerprints, --starts, --seed, --pade, --deriv-filter, --autopilot) and
    /// one shard I/N of the same N, each I once; every case must be in exactly one file, and
    /// no case twice. The rows are written in case order, with the provenance of the whole
    /// sweep beside them (the same a serial run records, so --resume and --plot work on it):
    ///
    ///     tune sweep merge shard-*.csv -o results.csv
    ///
    /// Exit status: 0 merged; 2 a shard missing, repeated or of another run, a case missing or
    /// repeated, an unreadable file, or an existing output.
    Merge(MergeArgs),
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The shards' results files (CSV or JSON Lines, all the same).
    #[arg(value_name = "SHARD", required = true)]
    pub shards: Vec<PathBuf>,
    /// The merged results file (must not exist).
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: PathBuf,
}

/// `--shard I/N` or `auto[/N]` as `(I − 1, N)`, with `env` the scheduler's environment.
pub fn parse_shard(s: &str, env: impl Fn(&str) -> Option<String>) -> Result<(usize, usize)> {
    let num = |name: &str, v: &str| -> Result<usize> {
        v.trim().parse().map_err(|_| bad_input(format!("--shard: {name} `{v}` is not a whole number")))
    };
    let (head, count) = match s.split_once('/') {
        Some((h, n)) => (h.trim(), Some(num("N", n)?)),
        None => (s.trim(), None),
    };
    if head != "auto" {
        let Some(n) = count else { return Err(bad_input(format!("--shard: expected I/N or auto, got `{s}`"))) };
        let i = num("I", head)?;
        if n == 0 || i == 0 || i > n {
            return Err(bad_input(format!("--shard: need 1 <= I <= N, got {i}/{n}")));
        }
        return Ok((i - 1, n));
    }
    if let Some(id) = env("SLURM_ARRAY_TASK_ID") {
        let id = num("SLURM_ARRAY_TASK_ID", &id)?;
        let n = env("SLURM_ARRAY_TASK_COUNT")
            .ok_or_else(|| bad_input("--shard auto: SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not"))?;
        let n = num("SLURM_ARRAY_TASK_COUNT", &n)?;
        let min = env("SLURM_ARRAY_TASK_MIN").map(|v| num("SLURM_ARRAY_TASK_MIN", &v)).transpose()?.unwrap_or(0);
        let step = env("SLURM_ARRAY_TASK_STEP").map(|v| num("SLURM_ARRAY_TASK_STEP", &v)).transpose()?.unwrap_or(1);
        if id < min || step == 0 || (id - min) % step != 0 || (id - min) / step >= n {
            return Err(bad_input(format!(
                "--shard auto: task {id} of an array from {min} in steps of {step} with {n} tasks is not one of its \
                 tasks (an array with gaps, such as --array=1,3,7?): give --shard I/N"
            )));
        }
        if count.is_some_and(|c| c != n) {
            return Err(bad_input(format!(
                "--shard auto/{}: the Slurm array has {n} tasks",
                count.unwrap_or_default()
            )));
        }
        return Ok(((id - min) / step, n));
    }
    if let Some(k) = env("JOB_COMPLETION_INDEX") {
        let k = num("JOB_COMPLETION_INDEX", &k)?;
        let n = count.ok_or_else(|| {
            bad_input(
                "--shard auto: JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) carries no count: give --shard auto/N \
                 with N the Job's completions",
            )
        })?;
        if n == 0 || k >= n {
            return Err(bad_input(format!("--shard auto/{n}: JOB_COMPLETION_INDEX = {k} must be below {n}")));
        }
        return Ok((k, n));
    }
    Err(bad_input(
        "--shard auto: neither SLURM_ARRAY_TASK_ID (a Slurm job array) nor JOB_COMPLETION_INDEX (a Kubernetes Indexed \
         Job) is set; give --shard I/N",
    ))
}

/// The files `--plot DIR` writes.
pub const FIGURES: [&str; 2] = ["drb.svg", "js.svg"];

pub fn requirement_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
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

/// FNV-1a, 64 bit: a stable fingerprint (std's hasher may change between Rust releases).
pub fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3))
}

/// What produced a results file, kept beside it in `FILE.provenance.json`: `--resume` refuses
/// to add rows from a run that differs in any of these.
#[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
pub struct Provenance {
    pub model: String,
    pub model_fnv: String,
    pub cases: usize,
    pub cases_fnv: String,
    pub starts: usize,
    pub seed: u64,
    pub pade: usize,
    pub deriv_filter: Option<f64>,
    pub shard: Option<String>,
    /// `--autopilot` with the hash of `--params` and the `--set` overrides.
    #[serde(default)]
    pub autopilot: Option<String>,
}

pub fn provenance_path(out: &Path) -> std::path::PathBuf {
    let mut name = out.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".provenance.json");
    out.with_file_name(name)
}

/// The validated `tune sweep`: the cases, the plant and loop they are tuned on, and the results
/// file (checked against its provenance when resuming), all before any case runs.
pub struct Config {
    pub cases: Vec<Case>,
    pub shard: (usize, usize),
    pub format: SweepFormat,
    pub output: PathBuf,
    pub prov: Provenance,
    /// The results file exists and its provenance matches: append to it.
    pub resume: bool,
    pub plant: attune::loops::AxisPlant,
    pub opts: SweepOptions,
    pub threads: usize,
    pub plot: Option<PathBuf>,
}

/// Validates the arguments of `tune sweep`, reads its inputs and checks the results file.
pub fn config(a: &SweepArgs) -> Result<Config> {
    let (Some(model), Some(output)) = (&a.model, &a.output) else {
        return Err(bad_input("tune sweep: MODEL and -o FILE are required"));
    };
    let mut inputs = vec![model.as_path()];
    inputs.extend(a.lp.ap.params.as_deref());
    crate::io::check_outputs(&[output.as_path()], a.plot.as_deref().map(|d| (d, &FIGURES[..])), &inputs)?;
    let archs: Vec<Arch> = a
        .arch
        .split(',')
        .map(|s| {
            Arch::parse(s.trim()).ok_or_else(|| bad_input(format!("--arch: unknown law `{}` (cascade, pi)", s.trim())))
        })
        .collect::<Result<_>>()?;
    let loaded = load_plant(model)?;
    let cfg = crate::cli::autopilot::config(&a.lp.ap)?;
    let mut applied = match &cfg {
        Some(c) => {
            if archs.contains(&Arch::Pi) {
                return Err(bad_input("--autopilot: the autopilots run the cascade law; drop pi from --arch"));
            }
            Some(c.apply(loaded.model.axis, &loaded.model, model, false)?)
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
        Some(s) => parse_shard(s, |k| std::env::var(k).ok())?,
    };
    if a.search.starts == 0 {
        return Err(bad_input("--starts must be >= 1"));
    }
    crate::cli::setup::check_pade(a.lp.pade)?;
    // Checked here, not per case (every row once read `error` for a bad N).
    attune::tuning::Loop::paper(Arch::Cascade, a.lp.deriv_filter).with_context(|| bad("--deriv-filter"))?;
    let fmt = a.format.unwrap_or(if output.extension().is_some_and(|e| e == "jsonl") {
        SweepFormat::Jsonl
    } else {
        SweepFormat::Csv
    });
    let model_text = read_text(model)?;
    let keys: String = all.iter().map(|c| c.key.as_str()).collect::<Vec<_>>().join("\n");
    let prov = Provenance {
        model: model.display().to_string(),
        model_fnv: format!("{:016x}", fnv(model_text.as_bytes())),
        cases: all.len(),
        cases_fnv: format!("{:016x}", fnv(keys.as_bytes())),
        starts: a.search.starts,
        seed: a.search.seed,
        pade: a.lp.pade,
        deriv_filter: a.lp.deriv_filter,
        shard: a.shard.as_ref().map(|_| format!("{}/{shard_n}", shard_i + 1)),
        autopilot: a.lp.ap.autopilot.as_ref().map(|name| {
            let params = cfg
                .as_ref()
                .and_then(|c| c.params.as_ref())
                .map(|(p, _)| format!(" params {:016x}", fnv(std::fs::read(p).unwrap_or_default().as_slice())));
            format!("{name}{} set [{}]", params.unwrap_or_default(), a.lp.ap.set.join(","))
        }),
    };
    let prov_path = provenance_path(output);
    // The output file: fresh, or resumed (when it was produced by the same run).
    let resume = output.exists();
    if resume {
        if !a.resume {
            return Err(bad_input(format!("{}: exists; use --resume to continue it, or remove it", output.display())));
        }
        let recorded: Provenance =
            std::fs::read_to_string(&prov_path).ok().and_then(|t| serde_json::from_str(&t).ok()).ok_or_else(|| {
                bad_input(format!(
                    "{}: no readable {} beside it, so what produced its rows is unknown; not resuming",
                    output.display(),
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
                output.display(),
                diff.join(", ")
            )));
        }
    }
    let mut tune = TuneOptions { starts: a.search.starts, seed: a.search.seed, ..TuneOptions::default() };
    let autopilot = match applied.as_mut() {
        Some(ap) => {
            ap.refuse_gain_overrides("tuned")?;
            ap.bound_gains(
                &mut tune.bounds,
                &[None; 4],
                crate::cli::export::torque_scale(loaded.model.input).unwrap_or(1.0),
            );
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
        output: output.clone(),
        prov,
        resume,
        plant,
        opts,
        threads,
        plot: a.plot.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::parse_shard;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
    }

    #[test]
    fn shards_from_slurm_and_kubernetes() {
        assert_eq!(parse_shard("2/3", env(&[])).unwrap(), (1, 3));
        // Slurm: --array=1-4 (task 3 is the third), --array=0-12:4 (task 8 is the third).
        let a = [("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_COUNT", "4")];
        assert_eq!(parse_shard("auto", env(&a)).unwrap(), (2, 4));
        assert_eq!(parse_shard("auto/4", env(&a)).unwrap(), (2, 4));
        assert!(parse_shard("auto/5", env(&a)).is_err(), "a count that is not the array's");
        let b = [
            ("SLURM_ARRAY_TASK_ID", "8"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(parse_shard("auto", env(&b)).unwrap(), (2, 4));
        let gap = [("SLURM_ARRAY_TASK_ID", "7"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_COUNT", "3")];
        assert!(parse_shard("auto", env(&gap)).is_err(), "an array with gaps");
        assert!(parse_shard("auto", env(&[("SLURM_ARRAY_TASK_ID", "1")])).is_err(), "no count");
        // Kubernetes: 0-based, the count given.
        let k = [("JOB_COMPLETION_INDEX", "0")];
        assert_eq!(parse_shard("auto/3", env(&k)).unwrap(), (0, 3));
        assert!(parse_shard("auto", env(&k)).is_err());
        assert!(parse_shard("auto/3", env(&[("JOB_COMPLETION_INDEX", "3")])).is_err());
        for bad in ["0/3", "4/3", "x/3", "3", "auto"] {
            assert!(parse_shard(bad, env(&[])).is_err(), "{bad}");
        }
    }
}
