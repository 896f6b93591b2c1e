#!/usr/bin/env python3
"""Re-runs the ```console blocks of README.md and writes their real output back.

Usage: python3 docs/rerun-readme.py [--check]

The commands run in a scratch copy of data/, tests/data/ and configs/, in order, with the
release `tune` first on PATH (build it with `cargo build --release`). `C_H.toml` and `c_h.toml`,
which the simulate examples read, are made first by the commands the README gives for them.
With --check nothing is written; the exit status is 1 when any block's output differs (timings
and the `search` line's milliseconds are ignored).
"""
import os, re, shutil, subprocess, sys, tempfile

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
readme = os.path.join(root, "README.md")
work = tempfile.mkdtemp(prefix="attune-readme-")
for d in ["data", "tests/data", "configs"]:
    shutil.copytree(os.path.join(root, d), os.path.join(work, d))
env = dict(os.environ, PATH=os.path.join(root, "target", "release") + os.pathsep + os.environ["PATH"])

def sh(cmd):
    r = subprocess.run(["bash", "-c", cmd], cwd=work, env=env, capture_output=True, text=True)
    return r.stdout + r.stderr

# The simulated flight of the identification example (tests/it/common/flight.rs, seeded).
subprocess.run(["cargo", "test", "--release", "-q", "--test", "it", "identify::write_flight_logs", "--", "--ignored"],
               cwd=root, env=dict(env, ATTUNE_FLIGHT_LOG=os.path.join(work, "flight.ulg")), capture_output=True)
sh("tune --arch cascade --req hbw data/pitch.toml -o c_h.toml")
sh("tune analyze --arch cascade --req hbw --gains kp=0.142,ki=0.287,kd=0.00263,kr=12.5 data/pitch.toml -o C_H.toml")

text = open(readme).read()
out, pos, changed = [], 0, 0
for m in re.finditer(r"^( *)```console\n(.*?)^\1```", text, re.S | re.M):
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
        sys.stderr.write("block at offset %d differs\n" % m.start(2))
    out.append(block)
    pos = m.end(2)
out.append(text[pos:])
if "--check" in sys.argv:
    sys.exit(1 if changed else 0)
open(readme, "w").write("".join(out))
print("%d block(s) rewritten (scratch directory %s)" % (changed, work))
