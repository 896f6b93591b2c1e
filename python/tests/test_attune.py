"""attune from Python: the bindings against the command line, python-control and slycot, and
the paper's tables (issue 24)."""

import doctest
import json
import os
import subprocess

import numpy as np
import pytest

import attune
from conftest import ROOT, need

PITCH = os.path.join(ROOT, "data", "pitch.toml")
SHARED = os.path.join(os.path.dirname(ROOT), "shared", "reference", "ident")


def test_every_function_has_a_passing_example():
    for name in ["tf", "zpk", "ss", "load_model", "hinf_norm", "tune", "analyze", "identify", "from_control",
                 "to_control", "plot_design"]:
        f = getattr(attune, name)
        assert ">>>" in (f.__doc__ or ""), "%s has no example" % name
        finder = doctest.DocTestFinder()
        runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
        for t in finder.find(f, name, globs={}):
            runner.run(t)
        assert runner.failures == 0, "%s: its example fails" % name


def test_models_are_validated_as_model_files_are():
    g = attune.tf([2.0], [1.0, 3.0], delay=0.01)
    assert (g.kind, g.delay, g.tfdata()) == ("tf", 0.01, ([2.0], [1.0, 3.0]))
    assert attune.load_model(PITCH).tfdata() == ([9216.69, 23244.8], [1.0, 20.8856, 110.458, 860.449])
    for bad in [lambda: attune.tf([1.0, 2.0, 3.0], [1.0, 1.0]), lambda: attune.tf([1.0], [1.0, 1.0], delay=-1),
                lambda: attune.tf([1.0], [float("nan"), 1.0]), lambda: attune.zpk([], [1 + 2j], 1.0)]:
        with pytest.raises(ValueError):
            bad()
    with pytest.raises(ValueError, match="arch"):
        attune.tune(g, arch="pid")
    with pytest.raises(OSError):
        attune.load_model("/no/such/model.toml")
    w = np.array([0.0, 3.0])
    assert np.allclose(g.frequency_response(w)[0], 2.0 / 3.0)


def test_an_unstable_model_has_an_infinite_norm_not_an_error():
    assert attune.hinf_norm(attune.tf([1.0], [1.0, -1.0]))[0] == float("inf")


def _random_stable(rng, n, m, p):
    # Modes with |Re| in [0.05, 5] and frequencies in [0.1, 100], in a well-conditioned basis.
    a = np.zeros((n, n))
    k = 0
    while k < n:
        w = 10 ** rng.uniform(-1, 2)
        if k + 1 < n and rng.random() < 0.7:
            z = rng.uniform(0.02, 0.7)
            a[k:k + 2, k:k + 2] = [[-z * w, w * np.sqrt(1 - z * z)], [-w * np.sqrt(1 - z * z), -z * w]]
            k += 2
        else:
            a[k, k] = -w
            k += 1
    t = np.eye(n) + 0.3 * rng.standard_normal((n, n))
    a = t @ a @ np.linalg.inv(t)
    return a, rng.standard_normal((n, m)), rng.standard_normal((p, n)), 0.1 * rng.standard_normal((p, m))


def _sigma(a, b, c, d, w):
    g = c @ np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, b) + d
    return np.linalg.svd(g, compute_uv=False)[0]


def test_the_norm_agrees_with_slycot_where_slycot_is_right():
    control = need("control")
    need("slycot")
    rng = np.random.default_rng(7)
    worst, adjudicated = 0.0, 0
    for trial in range(60):
        n, (m, p) = int(rng.integers(2, 12)), [(1, 1), (2, 2), (1, 3)][trial % 3]
        a, b, c, d = _random_stable(rng, n, m, p)
        value, peak = attune.hinf_norm(attune.ss(a, b, c, d))
        ref, fpeak = control.linfnorm(control.ss(a, b, c, d))
        err = abs(value - ref) / ref
        if err > 1e-9:
            # Which is right: attune's value is attained at its peak (a lower bound of the
            # norm); slycot's, if larger than that, would be a peak attune missed.
            adjudicated += 1
            attained = _sigma(a, b, c, d, peak) if peak is not None else np.linalg.svd(d, compute_uv=False)[0]
            assert abs(attained - value) <= 1e-9 * value, (trial, value, attained)
            assert ref <= value * (1 + 1e-9), "trial %d: slycot %r above attune %r" % (trial, ref, value)
        else:
            worst = max(worst, err)
    print("worst agreement with slycot %.2e; %d cases where slycot was low" % (worst, adjudicated))


def test_python_control_round_trips():
    control = need("control")
    g = attune.tf([9216.69, 23244.8], [1.0, 20.8856, 110.458, 860.449])
    back = attune.from_control(attune.to_control(g))
    assert np.allclose(back.tfdata()[0], g.tfdata()[0], rtol=1e-12)
    assert np.allclose(back.tfdata()[1], g.tfdata()[1], rtol=1e-12)
    a, b, c, d = _random_stable(np.random.default_rng(3), 4, 2, 2)
    m = attune.ss(a, b, c, d)
    a2, b2, c2, d2 = attune.from_control(attune.to_control(m)).ssdata()
    assert np.array_equal(a, a2) and np.array_equal(b, b2) and np.array_equal(c, c2) and np.array_equal(d, d2)
    with pytest.raises(ValueError, match="pade"):
        attune.to_control(attune.tf([1.0], [1.0, 1.0], delay=0.01))
    delayed = attune.to_control(attune.tf([1.0], [1.0, 1.0], delay=0.01), pade=3)
    assert control.dcgain(delayed) == pytest.approx(1.0)


# Table 3 and 4 of the paper: (name, arch, req, gains, printed ω_DRB, ω_T, J_S, J_R with the exact delay)
DESIGNS = [
    ("C_H", "cascade", "hbw", dict(kp=0.142, ki=0.287, kd=0.00263, kr=12.5), 10.0, 35.9, 1.080, 0.623),
    ("C_L", "cascade", "lbw", dict(kp=0.187, ki=0.362, kd=0.00344, kr=3.30), 2.98, 3.26, 0.803, 0.181),
    ("C_L^D0", "cascade", "lbw", dict(kp=0.0646, ki=0.107, kd=0.0, kr=3.10), 2.26, 2.47, 1.000, 0.095),
    ("G_L", "pi", "lbw", dict(kr=0.264, kw=0.0757, ki=0.3, kwi=0.0390), 2.83, 39.65, 1.000, 0.131),
]


@pytest.mark.parametrize("name,arch,req,gains,drb,wt,js,jr", DESIGNS)
def test_the_papers_tables_3_and_4(name, arch, req, gains, drb, wt, js, jr):
    g = attune.load_model(PITCH)
    a = attune.analyze(g, gains, req=req, arch=arch)
    assert abs(a.drb_rad_s - drb) <= 0.02 * drb and abs(a.omega_t_rad_s - wt) <= 0.02 * wt, name
    assert abs(a.js_exact - js) < 6e-4 and abs(a.jr_exact - jr) < 6e-4, name
    fix = {"kd": 0.0} if name == "C_L^D0" else None
    d = attune.tune(g, req=req, arch=arch, fix=fix)
    assert d.stable and d.jr <= 1 + 1e-6 and d.js <= a.js + 1e-9, name


def _tune_binary():
    targets = [os.environ.get("CARGO_TARGET_DIR"), os.path.join(ROOT, "target")]
    for target in filter(None, targets):
        for profile in ["debug", "release"]:
            p = os.path.join(target, profile, "tune")
            if os.path.exists(p):
                return p
    if os.environ.get("CI"):
        pytest.fail("no tune binary under target/: .ci/run builds it before pytest")
    pytest.skip("build the tune binary first (cargo build)")


def test_tuning_from_python_is_tuning_from_the_command_line():
    out = subprocess.run([_tune_binary(), "--arch", "cascade", "--req", "hbw", PITCH, "--format", "json"],
                         capture_output=True, text=True)
    cli = json.loads(out.stdout)
    d = attune.tune(attune.load_model(PITCH), req="hbw")
    assert d.gains == {k: cli["gains"][k] for k in ["kp", "ki", "kd", "kr"]}
    assert d.js == cli["js"] and d.jr == cli["jr"]


def test_identify_on_a_shared_flights_arrays_is_tune_identify_on_the_file():
    csv = os.path.join(SHARED, "logs", "D1_rate_chirp.csv")
    if not os.path.exists(csv):
        pytest.skip("the shared reference flights are absent")
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    t, u, y, r = data.T
    py = attune.identify(t, u, y, r=r)
    out = subprocess.run([_tune_binary(), "identify", csv, "--axis", "pitch", "--format", "json"],
                         capture_output=True, text=True)
    cli = json.loads(out.stdout)
    num, den = py.model.tfdata()
    assert (num, den, py.model.delay) == (cli["model"]["num"], cli["model"]["den"], cli["model"]["delay_s"])
    assert py.order == cli["model"]["order"] and py.method == cli["method"]
    w, g, coh = py.frequency_response()
    assert w.shape == g.shape == coh.shape and np.all((coh >= 0) & (coh <= 1))


def test_a_design_gives_its_responses_as_arrays():
    d = attune.tune(attune.load_model(PITCH), req="lbw")
    w, s, t, r = d.frequency_response(0.1, 100.0, 50)
    assert w.shape == (50,) and s.dtype == np.complex128
    assert np.allclose(s + t, 1.0, atol=1e-9), "S + T = 1 for the cascade's angle loop"
    tt, ref, theta = d.step_response(t_end=2.0, dt=0.01)
    assert tt.shape == theta.shape and abs(theta[-1] - 1.0) < 0.05
    with pytest.raises(attune.Infeasible):
        attune.tune(attune.tf([1.0], [1.0, 0.0, -400.0], delay=0.2), req="hbw", starts=2)


def test_tunes_in_threads_are_the_serial_tunes():
    # attune.tune releases the GIL (the Dask recipe of docs/guide/cluster.md relies on it): the
    # results in threads are the serial ones, bit for bit.
    from concurrent.futures import ThreadPoolExecutor

    g = attune.load_model(PITCH)
    reqs = ["hbw", "lbw", "hbw", "lbw"]
    serial = [attune.tune(g, req=q, starts=4).gains for q in reqs]
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = list(pool.map(lambda q: attune.tune(g, req=q, starts=4).gains, reqs))
    assert threaded == serial


def test_a_robust_design_is_the_command_lines():
    path = os.path.join(ROOT, "data", "pitch-uncertain.toml")
    out = subprocess.run([_tune_binary(), "--robust", "--arch", "cascade", "--req", "lbw", path, "--format", "json"],
                         capture_output=True, text=True)
    cli = json.loads(out.stdout)
    d = attune.tune(attune.load_model(path), req="lbw", robust=True)
    assert d.gains == {k: cli["gains"][k] for k in ["kp", "ki", "kd", "kr"]}
    assert d.robust["worst_jr"] <= 1 + 1e-6 and d.robust["members"] >= 9
    with pytest.raises(ValueError, match="uncertainty"):
        attune.tune(attune.load_model(PITCH), robust=True)
