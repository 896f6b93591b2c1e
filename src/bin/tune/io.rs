//! File input and atomic output.

use crate::exit::{bad_input, failure};
use anyhow::Result;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Reads a text file; the error names the file and says why.
pub fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| bad_input(format!("{}: cannot read: {}", path.display(), lower(&e))))
}

fn lower(e: &std::io::Error) -> String {
    let s = e.to_string();
    // "No such file or directory (os error 2)" -> "no such file or directory"
    let s = s.split(" (os error").next().unwrap_or(&s).to_string();
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_lowercase().collect::<String>() + c.as_str(),
        None => s,
    }
}

/// Writes `contents` to `path` atomically: a temporary file in the same directory, flushed and
/// synced, then renamed over the target. A failure leaves no partial file behind.
///
/// A symlink is followed: the target is replaced atomically in the target's directory and the
/// link stays a link. A path that exists and is not a regular file — a character device such
/// as `/dev/null` or `/dev/full`, a FIFO — is written to directly (a rename would replace the
/// device node); a directory is refused.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    write_all_atomic(&[(path, contents)])
}

/// Writes every `(path, contents)` of a run or none of them: devices (`/dev/null`, `/dev/full`)
/// are written first, then each file to a temporary file beside it, flushed and synced; only
/// when all of that succeeded are the temporary files renamed over their targets. A failure
/// anywhere removes the temporary files, and no target is touched.
///
/// While a run's outputs are staged ([`stage`]), nothing is written here: the files join the
/// run's batch, which [`commit`] writes in one such call when the run has succeeded.
pub fn write_all_atomic(outputs: &[(&Path, &[u8])]) -> Result<()> {
    {
        let mut batch = BATCH.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(b) = batch.as_mut() {
            for (path, contents) in outputs {
                b.files.retain(|(p, _)| p != path);
                b.files.push((path.to_path_buf(), contents.to_vec()));
            }
            return Ok(());
        }
    }
    write_now(outputs)
}

/// A run's files and the notes that say they were written, held until the run ends.
struct Batch {
    files: Vec<(PathBuf, Vec<u8>)>,
    notes: Vec<String>,
}

static BATCH: std::sync::Mutex<Option<Batch>> = std::sync::Mutex::new(None);

/// From now on the run's files are staged, not written: all of them are written together by
/// [`commit`] when the run succeeds, and none when it fails (an error, or a panic, leaves every
/// target as it was). Standard output is not staged.
pub fn stage() {
    *BATCH.lock().unwrap_or_else(|e| e.into_inner()) = Some(Batch { files: Vec::new(), notes: Vec::new() });
}

/// Says on standard error that something was written: at once, or after [`commit`] when the
/// run's files are staged (so that "wrote" is never said of a file that then failed).
pub fn note_written(note: String) {
    let mut batch = BATCH.lock().unwrap_or_else(|e| e.into_inner());
    match batch.as_mut() {
        Some(b) => b.notes.push(note),
        None => eprintln!("{note}"),
    }
}

/// Writes the staged files, all or none ([`write_all_atomic`]), then prints their notes.
pub fn commit() -> Result<()> {
    let Some(b) = BATCH.lock().unwrap_or_else(|e| e.into_inner()).take() else { return Ok(()) };
    let refs: Vec<(&Path, &[u8])> = b.files.iter().map(|(p, c)| (p.as_path(), c.as_slice())).collect();
    write_now(&refs)?;
    for n in b.notes {
        eprintln!("{n}");
    }
    Ok(())
}

fn write_now(outputs: &[(&Path, &[u8])]) -> Result<()> {
    let mut staged: Vec<(PathBuf, PathBuf, &Path)> = Vec::new();
    let cleanup = |staged: &[(PathBuf, PathBuf, &Path)]| {
        for (tmp, _, _) in staged {
            let _ = std::fs::remove_file(tmp);
        }
    };
    // Devices first: their writes are the ones that can fail late (a full device).
    let mut order: Vec<&(&Path, &[u8])> = outputs.iter().collect();
    order.sort_by_key(|(p, _)| std::fs::metadata(p).map(|m| m.is_file() || m.is_dir()).unwrap_or(true));
    for &(path, contents) in order {
        let resolved = resolve_links(path)?;
        match std::fs::metadata(&resolved) {
            Ok(meta) if meta.is_dir() => {
                cleanup(&staged);
                return Err(bad_input(format!("{}: is a directory; give a file name", path.display())));
            }
            Ok(meta) if !meta.is_file() => {
                let res = std::fs::OpenOptions::new().write(true).open(&resolved).and_then(|mut f| {
                    f.write_all(contents)?;
                    f.flush()
                });
                if let Err(e) = res {
                    cleanup(&staged);
                    return Err(failure(format!(
                        "{}: cannot write: {}; nothing was written",
                        path.display(),
                        lower(&e)
                    )));
                }
                continue;
            }
            _ => {}
        }
        let dir = match resolved.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = resolved.file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| "out".into());
        let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
        let res = (|| -> std::io::Result<()> {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(contents)?;
            f.sync_all()
        })();
        if let Err(e) = res {
            let _ = std::fs::remove_file(&tmp);
            cleanup(&staged);
            return Err(failure(format!("{}: cannot write: {}; nothing was written", path.display(), lower(&e))));
        }
        staged.push((tmp, resolved, path));
    }
    for (k, (tmp, target, path)) in staged.iter().enumerate() {
        if let Err(e) = std::fs::rename(tmp, target) {
            cleanup(&staged[k..]);
            return Err(failure(format!("{}: cannot write: {}", path.display(), lower(&e))));
        }
    }
    Ok(())
}

/// `path` with its symlinks followed (a dangling link names the file to create).
fn resolve_links(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&p)
                    .map_err(|e| failure(format!("{}: cannot read the link: {}", path.display(), lower(&e))))?;
                p = match p.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(bad_input(format!("{}: too many levels of symbolic links", path.display())))
}

/// Writes to `path`, or to standard output when `path` is `None` or `-`.
pub fn emit(path: Option<&Path>, contents: &str) -> Result<()> {
    match path {
        Some(p) if p != Path::new("-") => write_all_atomic(&[(p, contents.as_bytes())]),
        _ => {
            let mut out = std::io::stdout().lock();
            out.write_all(contents.as_bytes()).map_err(|e| failure(format!("stdout: {}", lower(&e))))?;
            Ok(())
        }
    }
}

/// Checks every output of a run before any work: `files` (-o, --emit, --frd, ...) and the
/// figures `names` that `--plot DIR` writes into `plot.0`. Refused (bad input): an output that
/// names an input or a file an input refers to (the same file through any path or symlink:
/// `-o model.toml` would replace the model with a report; a measured model's `[frd]` data, an
/// `[uncertainty] models` member), two outputs on one file (a report replaced by a figure), an output
/// whose directory does not exist or that is itself a directory, and a `--plot DIR` that cannot
/// be created. Without this, each was found only when writing, after the work and after the
/// outputs written before it.
pub fn check_outputs(files: &[&Path], plot: Option<(&Path, &[&str])>, inputs: &[&Path]) -> Result<()> {
    let mut outputs: Vec<PathBuf> = Vec::new();
    for f in files.iter().filter(|f| **f != Path::new("-")) {
        let parent = f.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if !parent.is_dir() {
            return Err(bad_input(format!("{}: the directory {} does not exist", f.display(), parent.display())));
        }
        if f.is_dir() {
            return Err(bad_input(format!("{}: is a directory; give a file name", f.display())));
        }
        outputs.push(f.to_path_buf());
    }
    if let Some((dir, names)) = plot {
        // The nearest existing ancestor must be a directory, or the figures cannot be written.
        if let Some(a) = dir.ancestors().filter(|a| !a.as_os_str().is_empty()).find(|a| a.exists()) {
            if !a.is_dir() {
                let what = if a == dir {
                    "exists and is not a directory".to_string()
                } else {
                    format!("{} is not a directory", a.display())
                };
                return Err(bad_input(format!("--plot {}: {what}", dir.display())));
            }
        }
        for n in names {
            let f = dir.join(n);
            if f.is_dir() {
                return Err(bad_input(format!("--plot {}: {} is a directory", dir.display(), f.display())));
            }
            outputs.push(f);
        }
    }
    for (i, a) in outputs.iter().enumerate() {
        let Some(aa) = resolved(a) else { continue };
        if let Some(b) = outputs[..i].iter().find(|b| resolved(b).as_ref() == Some(&aa)) {
            let what = if a == b { a.display().to_string() } else { format!("{} and {}", b.display(), a.display()) };
            return Err(bad_input(format!("{what}: named for two outputs of this run; give each output its own file")));
        }
    }
    // The inputs and every file they refer to ([frd] data, [uncertainty] models).
    let mut all: Vec<(PathBuf, String)> = Vec::new();
    for inp in inputs.iter().filter(|p| **p != Path::new("-")) {
        all.push((inp.to_path_buf(), inp.display().to_string()));
        for (f, key) in referred(inp, 0) {
            all.push((f.clone(), format!("{}, named by {key} in {}", f.display(), inp.display())));
        }
    }
    for out in &outputs {
        let Some(o) = resolved(out) else { continue };
        for (inp, what) in &all {
            if resolved(inp).is_some_and(|i| i == o) {
                return Err(bad_input(format!(
                    "{}: is an input of this run ({what}); refusing to overwrite it: choose another output file",
                    out.display()
                )));
            }
        }
    }
    Ok(())
}

/// Where writing `p` lands: symlinks followed (also a dangling one, whose target writing would
/// create) and the directory canonical, so that two spellings of one file compare equal.
pub fn resolved(p: &Path) -> Option<PathBuf> {
    let mut p = p.to_path_buf();
    for _ in 0..32 {
        if let Ok(c) = std::fs::canonicalize(&p) {
            return Some(c);
        }
        match std::fs::read_link(&p) {
            Ok(t) => {
                let base = p.parent().map(Path::to_path_buf).unwrap_or_default();
                p = if t.is_absolute() { t } else { base.join(t) };
            }
            Err(_) => {
                let parent = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
                return std::fs::canonicalize(parent).ok().map(|d| d.join(p.file_name().unwrap_or_default()));
            }
        }
    }
    None
}

/// The files a model file refers to, with the key that names them: its `[frd]` data and its
/// `[uncertainty] models` (and theirs). Anything that is not a readable model file refers to
/// nothing here; reading it later reports the problem.
fn referred(path: &Path, depth: usize) -> Vec<(PathBuf, &'static str)> {
    if depth > 4 || path.extension().and_then(|e| e.to_str()) != Some("toml") {
        return Vec::new();
    }
    let Ok(text) = std::fs::read_to_string(path) else { return Vec::new() };
    let Ok(model) = attune::spec::Model::parse(&text) else { return Vec::new() };
    let mut out = Vec::new();
    if let attune::spec::Dynamics::Frd(f) = &model.dynamics {
        out.push((relative_to(path, &f.file), "[frd] file"));
    }
    for m in model.uncertainty.iter().flat_map(|u| &u.models) {
        let member = relative_to(path, m);
        out.extend(referred(&member, depth + 1));
        out.push((member, "[uncertainty] models"));
    }
    out
}

/// `file` relative to the directory of `base` (absolute paths stay as they are).
pub fn relative_to(base: &Path, file: &str) -> PathBuf {
    let f = Path::new(file);
    if f.is_absolute() {
        return f.to_path_buf();
    }
    base.parent().map(|d| d.join(f)).unwrap_or_else(|| f.to_path_buf())
}
