//! Every option and every output is checked before any work: a bad value or an unusable output
//! exits 2 with nothing on standard output and no file written or replaced. Each case below was
//! once found only after the work (a report printed, files written, then the error), by an
//! adversarial review of the binary.

use crate::common;

use common::tune;
use std::path::{Path, PathBuf};

/// A scratch directory with a copy of the shipped models.
struct Scratch {
    dir: tempfile::TempDir,
}

impl Scratch {
    fn new() -> Scratch {
        let dir = tempfile::tempdir().unwrap();
        for m in ["pitch.toml", "pitch-uncertain.toml"] {
            std::fs::copy(Path::new("data").join(m), dir.path().join(m)).unwrap();
        }
        Scratch { dir }
    }

    fn p(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// Every file under the directory, with its contents.
    fn snapshot(&self) -> Vec<(PathBuf, Vec<u8>)> {
        let mut out = Vec::new();
        let mut stack = vec![self.dir.path().to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_symlink() {
                    // A link is its target (it may dangle).
                    out.push((p.clone(), std::fs::read_link(&p).unwrap().to_string_lossy().as_bytes().to_vec()));
                } else if p.is_dir() {
                    out.push((p.clone(), Vec::new()));
                    stack.push(p);
                } else {
                    out.push((p.clone(), std::fs::read(&p).unwrap()));
                }
            }
        }
        out.sort();
        out
    }

    /// Runs `tune ARGS` in the directory: it must exit 2 with an empty standard output, name
    /// `needle` on standard error, and leave every file as it was.
    fn refused(&self, args: &[&str], needle: &str) {
        let before = self.snapshot();
        let out = tune().current_dir(self.dir.path()).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?}: printed before the error:\n{}", String::from_utf8_lossy(&out.stdout));
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(self.snapshot(), before, "{args:?}: files changed before the error");
    }
}

const TUNE: [&str; 5] = ["--arch", "cascade", "--req", "hbw", "pitch.toml"];

fn with<'a>(base: &[&'a str], more: &[&'a str]) -> Vec<&'a str> {
    base.iter().chain(more).copied().collect()
}

#[test]
fn regression_step_figure_options_are_checked_before_tuning() {
    let s = Scratch::new();
    std::fs::write(s.p("g.toml"), "OLD\n").unwrap();
    s.refused(&with(&TUNE, &["--plot", "figs", "--filter-wn=-1", "-o", "g.toml"]), "--filter-wn");
    s.refused(&with(&TUNE, &["--plot", "figs", "--filter-xi", "0"]), "--filter-xi");
    s.refused(&with(&TUNE, &["--plot", "figs", "--step-time", "5000"]), "--step-time");
    // Without --plot too: a bad value is refused, not ignored.
    s.refused(&with(&TUNE, &["--filter-wn", "nan"]), "--filter-wn");
    let robust = ["--robust", "--arch", "cascade", "--req", "lbw", "pitch-uncertain.toml"];
    s.refused(&with(&robust, &["--plot", "figs", "--step-time", "0", "-o", "rob.toml"]), "--step-time");
    let analyze = ["analyze", "--arch", "cascade", "--req", "hbw", "--gains", "kp=0.142,ki=0.287,kd=0.00263,kr=12.5"];
    s.refused(&with(&analyze, &["pitch.toml", "-o", "rep.json", "--plot", "figs", "--filter-wn=-3"]), "--filter-wn");
}

#[test]
fn regression_an_unusable_plot_directory_is_refused_before_tuning() {
    let s = Scratch::new();
    std::fs::write(s.p("afile"), "x").unwrap();
    s.refused(&with(&TUNE, &["-o", "g.toml", "--plot", "afile"]), "exists and is not a directory");
    s.refused(&with(&TUNE, &["--plot", "pitch.toml/figs"]), "is not a directory");
    std::fs::create_dir_all(s.p("figs/step.svg")).unwrap();
    s.refused(&with(&TUNE, &["-o", "g.toml", "--plot", "figs"]), "step.svg is a directory");
    s.refused(
        &["sweep", "pitch.toml", "--grid", "drb=2:6:1", "-o", "out.csv", "--plot", "afile"],
        "exists and is not a directory",
    );
}

#[test]
fn regression_an_output_that_is_a_directory_is_refused_before_work() {
    let s = Scratch::new();
    std::fs::create_dir(s.p("outdir")).unwrap();
    s.refused(&with(&TUNE, &["-o", "outdir"]), "is a directory");
    let emit = ["--arch", "cascade", "--req", "lbw", "--autopilot", "px4@1.15", "pitch.toml", "-o", "g.toml"];
    s.refused(&with(&emit, &["--emit", "px4", "outdir"]), "is a directory");
    // identify checks its outputs before it reads the log.
    s.refused(&["identify", "pitch.toml", "--axis", "pitch", "-o", "outdir", "--plot", "figs"], "is a directory");
}

#[test]
fn regression_outputs_inside_the_plot_directory_may_not_be_figures() {
    let s = Scratch::new();
    std::fs::create_dir(s.p("figs")).unwrap();
    s.refused(&with(&TUNE, &["-o", "figs/step.svg", "--plot", "figs"]), "two outputs");
    s.refused(&["identify", "pitch.toml", "--axis", "pitch", "-o", "figs/bode.svg", "--plot", "figs"], "two outputs");
    s.refused(&["identify", "pitch.toml", "--axis", "pitch", "--plot", ".", "--frd", "validation.svg"], "two outputs");
}

#[test]
fn regression_simulate_never_writes_its_figure_over_an_input_or_its_csv() {
    let s = Scratch::new();
    let g = tune().current_dir(s.dir.path()).args(TUNE).args(["-o", "c.toml"]).output().unwrap();
    assert_eq!(g.status.code(), Some(0));
    let sim = ["simulate", "--gains", "c.toml", "pitch.toml"];
    s.refused(&with(&sim, &["--plot", "pitch.toml"]), "refusing to overwrite");
    s.refused(&with(&sim, &["--plot", "c.toml"]), "refusing to overwrite");
    s.refused(&with(&sim, &["-o", "run.csv", "--plot", "run.csv"]), "two outputs");
    s.refused(&with(&sim, &["-o", "run.csv", "--plot", "nodir/run.svg"]), "does not exist");
}

#[test]
fn regression_analyze_checks_the_export_before_the_report() {
    let s = Scratch::new();
    let px4 = ["--arch", "cascade", "--autopilot", "px4@1.15", "pitch.toml"];
    for (name, req) in [("a.toml", "lbw"), ("b.toml", "hbw")] {
        let out = tune().current_dir(s.dir.path()).args(px4).args(["--req", req, "-o", name]).output().unwrap();
        assert!(matches!(out.status.code(), Some(0) | Some(1)), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let analyze = ["analyze", "--req", "lbw", "--autopilot", "px4@1.15", "--gains", "a.toml"];
    s.refused(&with(&analyze, &["--compare", "b.toml", "--emit", "px4", "o.params", "pitch.toml"]), "one gain set");
    // One gain set given with --compare alone is one gain set: exported (a refactor once
    // refused it).
    let one = ["analyze", "--req", "lbw", "--autopilot", "px4@1.15", "--compare", "a.toml", "pitch.toml"];
    let out = tune().current_dir(s.dir.path()).args(one).args(["--emit", "px4", "o.params"]).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(s.p("o.params").exists());
    // A torque model without its scale cannot be exported: said before the report.
    std::fs::copy("tests/data/pitch_torque_nofactor.toml", s.p("torque.toml")).unwrap();
    s.refused(&with(&analyze, &["--emit", "px4", "o.params", "torque.toml"]), "--emit");
}

#[test]
fn regression_sweep_refuses_before_creating_its_results_file() {
    let s = Scratch::new();
    let sweep = ["sweep", "pitch.toml", "--grid", "drb=2:4:1", "-o", "out.csv"];
    // A --set on a gain once left a header-only out.csv and its provenance, which then blocked
    // the corrected command.
    s.refused(&with(&sweep, &["--autopilot", "px4@1.15", "--set", "MC_PITCHRATE_P=0.2"]), "--set");
    // A bad N once gave a file of `error` rows and exit 0.
    s.refused(&with(&sweep, &["--deriv-filter=-1"]), "--deriv-filter");
    s.refused(&with(&sweep, &["--deriv-filter", "0"]), "--deriv-filter");
}

/// Issue 21 defect 3: a file that an input refers to is an input too: the `[frd]` data of a
/// measured model (through `-o`, `--emit`, or a `--plot` figure linked to it), an
/// `[uncertainty] models` member, `simulate`'s scenario file.
#[test]
fn regression_files_that_inputs_refer_to_are_never_overwritten() {
    let s = Scratch::new();
    for f in ["pitch-frd.toml", "pitch-frd.csv"] {
        std::fs::copy(Path::new("data").join(f), s.p(f)).unwrap();
    }
    let frd = ["--arch", "cascade", "--req", "lbw", "pitch-frd.toml"];
    s.refused(&with(&frd, &["-o", "pitch-frd.csv"]), "named by [frd] file in pitch-frd.toml");
    let ap = ["--arch", "cascade", "--req", "lbw", "--autopilot", "px4@1.15", "pitch-frd.toml"];
    s.refused(&with(&ap, &["--emit", "px4", "pitch-frd.csv"]), "named by [frd] file");
    std::fs::create_dir(s.p("figs")).unwrap();
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink("../pitch-frd.csv", s.p("figs/sensitivity.svg")).unwrap();
        s.refused(&with(&frd, &["--plot", "figs"]), "named by [frd] file");
        std::fs::remove_file(s.p("figs/sensitivity.svg")).unwrap();
    }
    std::fs::write(
        s.p("fam.toml"),
        "[tf]\nnum = [9216.69, 23244.8]\nden = [1.0, 20.8856, 110.458, 860.449]\ndelay = 0.006943\n\
         [uncertainty]\ngain = [0.8, 1.2]\nmodels = [\"pitch.toml\"]\n",
    )
    .unwrap();
    let robust = ["--robust", "--arch", "cascade", "--req", "lbw", "fam.toml"];
    s.refused(&with(&robust, &["-o", "pitch.toml"]), "named by [uncertainty] models in fam.toml");
    let ok = tune().current_dir(s.dir.path()).args(TUNE).args(["-o", "c.toml"]).output().unwrap();
    assert_eq!(ok.status.code(), Some(0));
    let analyze = ["analyze", "--robust", "--arch", "cascade", "--req", "lbw", "--gains", "c.toml", "fam.toml"];
    s.refused(&with(&analyze, &["-o", "pitch.toml"]), "named by [uncertainty] models");
    std::fs::write(s.p("sc.toml"), "kind = \"step\"\n").unwrap();
    s.refused(&["simulate", "--gains", "c.toml", "pitch.toml", "--scenario", "sc.toml", "-o", "sc.toml"], "sc.toml");
}

/// Issue 21 defect 4: two outputs on one file through a symlink, and an output that is a
/// symlink to an input, are found by their resolved paths.
#[cfg(unix)]
#[test]
fn regression_outputs_are_compared_by_resolved_path() {
    let s = Scratch::new();
    std::os::unix::fs::symlink("real.toml", s.p("alias.params")).unwrap();
    let emit = ["--arch", "cascade", "--req", "lbw", "--autopilot", "px4@1.15", "pitch.toml"];
    s.refused(&with(&emit, &["-o", "real.toml", "--emit", "px4", "alias.params"]), "named for two outputs");
    std::os::unix::fs::symlink("pitch.toml", s.p("model.params")).unwrap();
    s.refused(&with(&emit, &["--emit", "px4", "model.params"]), "is an input of this run");
}

/// Issue 21 defect 8: a gains file tuned in the paper's loop (it names no autopilot) is not
/// exported through a profile: exit 2 before any work.
#[test]
fn regression_paper_loop_gains_are_not_exported_through_a_profile() {
    let s = Scratch::new();
    let ok = tune().current_dir(s.dir.path()).args(TUNE).args(["-o", "paper.toml"]).output().unwrap();
    assert_eq!(ok.status.code(), Some(0));
    s.refused(
        &[
            "analyze",
            "--autopilot",
            "px4",
            "--req",
            "hbw",
            "--gains",
            "paper.toml",
            "pitch.toml",
            "--emit",
            "px4",
            "v.params",
        ],
        "tuned in the paper's loop",
    );
}
