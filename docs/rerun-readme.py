#!/usr/bin/env python3
"""Re-runs the ```console blocks of README.md and of the manual under docs/ and writes their real
output back.

Usage: python3 docs/rerun-readme.py [--check]

The files are processed in the fixed order of FILES below, and every block of every file runs in
ONE scratch copy of data/, tests/data/ and configs/, in order, with the release `tune` first on
PATH (build it with `cargo build --release`), so that a block can read what an earlier block
wrote. `flight.ulg` and `flight-torque.ulg` (the simulated flights, written by the example
`write_flight_logs`), and `C_H.toml` and `c_h.toml`, which the simulate examples read,
are made first, by the commands the manual gives for them. Every Markdown file with a console
block must be in FILES (the script refuses to run otherwise), and every file in FILES must have
one. With --check nothing is written; the exit status is 1 when any block's output differs
(timings and the `search` line's milliseconds are ignored).
"""
import glob, os, re, shutil, subprocess, sys, tempfile

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The order of the sections in the README before the manual was split out of it (issue 21), so
# that a block never needs a file that a later one makes. The README comes first: its report
# needs nothing, and its flight-log blocks need only `flight.ulg` (made below) and write
# `pitch-id.toml`, `pitch-id.csv`, `id/`, `pitch-gains.toml` and `pitch.params`, which no other
# block reads. Known dependencies: the worked example writes `c_l.toml`, which the robust guide
# writes again before it reads it; the simulate guide reads `c_h.toml` and `C_H.toml`.
FILES = [
    "README.md",
    "docs/reference/review.md",
    "docs/guide/python.md",
    "docs/reference/tune.md",
    "docs/reference/analyze.md",
    "docs/guide/model-to-px4-parameters.md",
    "docs/guide/three-axes.md",
    "docs/reference/autopilot-profiles.md",
    "docs/guide/flight-log.md",
    "docs/guide/simulate.md",
    "docs/guide/sweep.md",
    "docs/guide/cluster.md",
    "docs/guide/robust.md",
    "docs/guide/measured-frequency-response.md",
    "docs/reference/norm.md",
    "docs/reference/model-files.md",
]
BLOCK = re.compile(r"^( *)```console\n(.*?)^\1```", re.S | re.M)

markdown = ["README.md"] + sorted(os.path.relpath(p, root) for p in
                                  glob.glob(os.path.join(root, "docs", "**", "*.md"), recursive=True))
with_blocks = [f for f in markdown if BLOCK.search(open(os.path.join(root, f)).read())]
unlisted = [f for f in with_blocks if f not in FILES]
empty = [f for f in FILES if f not in with_blocks]
if unlisted or empty:
    for f in unlisted:
        sys.stderr.write("%s has console blocks but is not in FILES: add it where its blocks' inputs exist\n" % f)
    for f in empty:
        sys.stderr.write("%s is in FILES but is missing or has no console block\n" % f)
    sys.exit(2)

work = tempfile.mkdtemp(prefix="attune-readme-")
for d in ["data", "tests/data", "configs", "python/examples"]:
    shutil.copytree(os.path.join(root, d), os.path.join(work, d))
# The release `tune` and the examples (`write_flight_logs --fly`, the README's simulated flight
# after the tune) first on PATH.
env = dict(os.environ, PATH=os.pathsep.join([os.path.join(root, "target", "release"),
                                             os.path.join(root, "target", "release", "examples"),
                                             os.environ["PATH"]]))

def sh(cmd):
    r = subprocess.run(["bash", "-c", cmd], cwd=work, env=env, capture_output=True, text=True)
    return r.stdout + r.stderr

# The simulated flight of the identification example (tests/it/common/flight.rs, seeded), and
# beside it the torque-side flight.
subprocess.run(["cargo", "run", "--release", "-q", "--example", "write_flight_logs", "--", os.path.join(work, "flight.ulg")],
               cwd=root, env=env, capture_output=True)
sh("tune --arch cascade --req hbw data/pitch.toml -o c_h.toml")
sh("tune analyze --arch cascade --req hbw --gains kp=0.142,ki=0.287,kd=0.00263,kr=12.5 data/pitch.toml -o C_H.toml")

changed = 0
for name in FILES:
    path = os.path.join(root, name)
    text = open(path).read()
    out, pos = [], 0
    for m in BLOCK.finditer(text):
        indent = m.group(1)
        out.append(text[pos:m.start(2)])
        lines = [l[len(indent):] if l.startswith(indent) else l for l in m.group(2).split("\n")[:-1]]
        new, i = [], 0
        while i < len(lines):
            if not lines[i].startswith("$ "):
                i += 1
                continue
            cmd = [lines[i]]
            while cmd[-1].endswith("\\") and i + 1 < len(lines):
                i += 1
                cmd.append(lines[i])
            i += 1
            new.extend(cmd)
            result = sh("\n".join(cmd)[2:])
            new.extend(result.rstrip("\n").split("\n") if result.strip() else [])
        block = "".join(indent + l + "\n" if l else "\n" for l in new)
        norm = lambda s: re.sub(r"\d+ ms\b|in \d+(\.\d+)? s\b|\(\d+(\.\d+)? cases/s\)|\d+ norm evaluations", "#", s)
        if norm(block) != norm(m.group(2)):
            changed += 1
            sys.stderr.write("%s: block at line %d differs\n" % (name, text.count("\n", 0, m.start(2))))
        out.append(block)
        pos = m.end(2)
    out.append(text[pos:])
    if "--check" not in sys.argv:
        open(path, "w").write("".join(out))
if "--check" in sys.argv:
    sys.exit(1 if changed else 0)
print("%d block(s) rewritten in %d file(s) (scratch directory %s)" % (changed, len(FILES), work))
