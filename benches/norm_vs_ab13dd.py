#!/usr/bin/env python3
"""tune norm against SLICOT's AB13DD (through slycot) on a seeded corpus of random stable models,
both timed over the whole corpus in one process, both checked against a high-precision truth.

Usage:
    pip install numpy slycot mpmath        # slycot 0.6 or later ships wheels for CPython 3.8+
    cargo build --release
    python3 benches/norm_vs_ab13dd.py [--models 400] [--seed 1] [--tune target/release/tune]
                                      [--keep DIR] [--no-truth]

The corpus: half n = 8, half n = 16, single input and output. Each model's poles are random:
lightly damped pairs (ζ 1e-3 to 0.2), well-damped pairs and real poles, at 0.1 to 1000 rad/s;
B, C random; D zero or random; one model in three is realised through a similarity transform of
condition number 1e2 to 1e6 (a product of two Householder reflections and a graded diagonal),
so that the matrices in the file are ill-conditioned while the transfer function is the same.
Each model is written as an `[ss]` model file (every number with 17 significant digits, which
round-trips).

Timing: `tune norm --format json` over all the files in one process (the whole path: reading,
parsing, checks, norm, output), best of three runs; AB13DD over the same matrices in one Python
process (`equil='N'`, `tol=1e-10`), best of three. The ratio is AB13DD's time over tune's.

Truth: for each model, |G(jω)| is evaluated with mpmath at 30 digits (an LU solve of
(jωI − A) x = B on the file's own matrices), at the peak frequencies both tools report and at
ω = 0 and the three largest local maxima of a 2000-point double-precision grid; the two largest
of those are refined by golden section in mpmath over ±2 %. The largest value is the truth. Both tools' relative errors against it are printed, with the worst.
"""
import argparse, json, math, os, subprocess, sys, tempfile, time

import numpy as np


def house(n, rng):
    v = rng.uniform(-1, 1, (n, 1))
    return np.eye(n) - 2.0 * (v @ v.T) / float((v.T @ v)[0, 0])


def model(n, rng, ill):
    blocks = []
    k = 0
    while k < n:
        w = 10 ** rng.uniform(-1, 3)
        if k + 1 < n and rng.uniform() < 0.8:
            z = 10 ** rng.uniform(-3, math.log10(0.2)) if rng.uniform() < 0.4 else rng.uniform(0.2, 0.9)
            blocks.append(np.array([[-z * w, w * math.sqrt(1 - z * z)], [-w * math.sqrt(1 - z * z), -z * w]]))
            k += 2
        else:
            blocks.append(np.array([[-w]]))
            k += 1
    a = np.zeros((n, n))
    i = 0
    for b in blocks:
        m = b.shape[0]
        a[i:i + m, i:i + m] = b
        i += m
    b = rng.uniform(-1, 1, (n, 1))
    c = rng.uniform(-1, 1, (1, n))
    d = np.zeros((1, 1)) if rng.uniform() < 0.5 else rng.uniform(-1, 1, (1, 1))
    if ill:
        kappa = rng.uniform(2, 6)
        s = np.diag(10 ** (kappa * np.arange(n) / (n - 1)))
        t = house(n, rng) @ s @ house(n, rng)
        ti = np.linalg.inv(t)
        a, b, c = ti @ a @ t, ti @ b, c @ t
    return a, b, c, d


def toml_matrix(m):
    return "[" + ", ".join("[" + ", ".join(repr(float(x)) for x in row) + "]" for row in m) + "]"


def write(path, a, b, c, d):
    with open(path, "w") as f:
        f.write("[ss]\n")
        for k, m in (("a", a), ("b", b), ("c", c), ("d", d)):
            f.write(f"{k} = {toml_matrix(m)}\n")


def truth(a, b, c, d, candidates):
    """The largest |G(jω)| near the candidates (and at 0 and ∞), evaluated at 30 digits."""
    import mpmath as mp

    mp.mp.dps = 30
    n = a.shape[0]
    A, B, C = mp.matrix(a.tolist()), mp.matrix(b.tolist()), mp.matrix(c.tolist())
    D = mp.mpf(float(d[0, 0]))

    def g(w):
        M = -A
        for i in range(n):
            M[i, i] += mp.mpc(0, w)
        return abs((C * mp.lu_solve(M, B))[0, 0] + D)

    best = (abs(D), float("inf"))
    pts = sorted({float(w) for w in candidates if math.isfinite(w) and w >= 0.0})
    scored = sorted(((g(mp.mpf(w)), w) for w in pts), key=lambda t: -t[0])
    for v, w0 in scored[:2]:
        if v > best[0]:
            best = (v, w0)
        if w0 == 0.0:
            continue
        # Golden section on ±2 % around the candidate (the grid's points are 0.9 % apart, and a
        # tool's reported peak can be off by as much), to a relative width of 1e-11.
        lo, hi = mp.mpf(w0) * (1 - 2e-2), mp.mpf(w0) * (1 + 2e-2)
        phi = (mp.sqrt(5) - 1) / 2
        x1, x2 = hi - phi * (hi - lo), lo + phi * (hi - lo)
        f1, f2 = g(x1), g(x2)
        for _ in range(52):
            if f1 > f2:
                hi, x2, f2 = x2, x1, f1
                x1 = hi - phi * (hi - lo)
                f1 = g(x1)
            else:
                lo, x1, f1 = x1, x2, f2
                x2 = lo + phi * (hi - lo)
                f2 = g(x2)
        for v, x in ((f1, x1), (f2, x2)):
            if v > best[0]:
                best = (v, float(x))
    return float(best[0]), best[1]


def grid_peaks(a, b, c, d, count=3):
    w = np.logspace(-3, 5, 2000)
    n = a.shape[0]
    mags = np.array([abs((c @ np.linalg.solve(1j * x * np.eye(n) - a, b))[0, 0] + d[0, 0]) for x in w])
    idx = [i for i in range(1, len(w) - 1) if mags[i] >= mags[i - 1] and mags[i] >= mags[i + 1]]
    idx.sort(key=lambda i: -mags[i])
    return [float(w[i]) for i in idx[:count]]


def scalar(x):
    # slycot 0.7 returns floats; earlier versions returned [value, scale] pairs (value/scale).
    x = np.atleast_1d(np.asarray(x, dtype=float))
    return float(x[0] / x[1]) if x.size == 2 and x[1] != 0 else float(x[0])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--models", type=int, default=400)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tune", default=os.path.join(os.path.dirname(__file__), "..", "target", "release", "tune"))
    ap.add_argument("--keep", help="write the corpus here and keep it")
    ap.add_argument("--no-truth", action="store_true", help="time only")
    args = ap.parse_args()
    import slycot

    rng = np.random.default_rng(args.seed)
    workdir = args.keep or tempfile.mkdtemp(prefix="norm-corpus-")
    os.makedirs(workdir, exist_ok=True)
    models, files = [], []
    for i in range(args.models):
        n = 8 if i < args.models // 2 else 16
        m = model(n, rng, ill=(i % 3 == 2))
        models.append(m)
        p = os.path.join(workdir, f"m{i:04}.toml")
        write(p, *m)
        files.append(p)
    # The files as tune reads them are the same doubles: AB13DD gets them back from the text.
    def run_tune():
        t0 = time.perf_counter()
        out = subprocess.run([args.tune, "norm", "--format", "json", *files], capture_output=True, text=True)
        return time.perf_counter() - t0, out

    def run_ab13dd():
        t0 = time.perf_counter()
        res = []
        for a, b, c, d in models:
            n = a.shape[0]
            res.append(slycot.ab13dd("C", "I", "N", "D", n, 1, 1, a, np.eye(n), b, c, d, 1e-10))
        return time.perf_counter() - t0, res

    tune_t = min(run_tune()[0] for _ in range(3))
    _, out = run_tune()
    if out.returncode not in (0,):
        print(out.stderr, file=sys.stderr)
    rows = json.loads(out.stdout)
    ab_t = min(run_ab13dd()[0] for _ in range(3))
    _, ab = run_ab13dd()
    print(f"{args.models} models (n = 8 and 16, seed {args.seed}) in {workdir}")
    print(f"tune norm (one process, whole path): {tune_t:.3f} s ({tune_t / args.models * 1e6:.0f} µs per model)")
    print(f"AB13DD via slycot {slycot.__version__} (one process): {ab_t:.3f} s ({ab_t / args.models * 1e6:.0f} µs per model)")
    print(f"ratio: {ab_t / tune_t:.1f}x")
    if args.no_truth:
        return
    worst = {"tune": (0.0, -1), "ab13dd": (0.0, -1)}
    for i, ((a, b, c, d), r, (gp, fp)) in enumerate(zip(models, rows, ab)):
        gp, fp = scalar(gp), scalar(fp)
        cands = [0.0, r.get("peak_rad_s") or 0.0, fp] + grid_peaks(a, b, c, d)
        t, _ = truth(a, b, c, d, cands)
        for name, v in (("tune", r.get("hinf")), ("ab13dd", gp)):
            e = abs((v if v is not None else float("inf")) - t) / t
            if e > worst[name][0]:
                worst[name] = (e, i)
    for name, (e, i) in worst.items():
        print(f"worst relative error against 30-digit truth, {name}: {e:.2e} (model {i})")


if __name__ == "__main__":
    main()
