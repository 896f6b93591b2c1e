"""attune: structured H-infinity tuning of multirotor attitude controllers, from Python.

The models, the norm, the tuning, the analysis and the identification are the Rust library's
(the same code as the `tune` command line), run without the GIL. Frequency and step responses
are returned as numpy arrays; python-control and matplotlib are optional.

>>> import attune
>>> g = attune.tf([9216.69, 23244.8], [1.0, 20.8856, 110.458, 860.449], delay=0.006943)
>>> d = attune.tune(g, req="hbw", arch="cascade")
>>> d.outcome
'met'
"""

from ._attune import (  # noqa: F401
    AttuneError,
    Design,
    Identification,
    Infeasible,
    Model,
    NotIdentifiable,
    __version__,
    analyze,
    hinf_norm,
    identify,
    load_model,
    ss,
    tf,
    tune,
    zpk,
)

__all__ = [
    "AttuneError", "Design", "Identification", "Infeasible", "Model", "NotIdentifiable",
    "analyze", "hinf_norm", "identify", "load_model", "ss", "tf", "tune", "zpk",
    "from_control", "to_control", "plot_design",
]


def to_control(model, pade=None):
    """The model as a python-control system (requires python-control).

    python-control's systems hold no delay: with ``pade=N`` the delay is an order-N Padé
    approximant in series; without it, a model with a delay is refused.

    >>> import attune
    >>> attune.to_control(attune.tf([2.0], [1.0, 3.0])).dcgain()  # doctest: +SKIP
    0.6666666666666666
    """
    import control

    if model.delay > 0 and pade is None:
        raise ValueError("the model has a delay of %g s; python-control holds none: give pade=N" % model.delay)
    if model.kind == "ss":
        a, b, c, d = model.ssdata()
        sys = control.ss(a, b, c, d)
    else:
        num, den = model.tfdata()
        sys = control.tf(num, den)
    if model.delay > 0:
        num, den = control.pade(model.delay, pade)
        sys = sys * control.tf(num, den)
    return sys


def from_control(sys, delay=0.0):
    """An attune model from a python-control ``TransferFunction`` (SISO) or ``StateSpace``.

    >>> import attune
    >>> import control  # doctest: +SKIP
    >>> attune.from_control(control.tf([2.0], [1.0, 3.0])).tfdata()  # doctest: +SKIP
    ([2.0], [1.0, 3.0])
    """
    import numpy as np
    import control

    if isinstance(sys, control.StateSpace):
        return ss(np.atleast_2d(sys.A), np.atleast_2d(sys.B), np.atleast_2d(sys.C), np.atleast_2d(sys.D), delay=delay)
    if isinstance(sys, control.TransferFunction):
        if sys.ninputs != 1 or sys.noutputs != 1:
            raise ValueError("a transfer function must be single-input, single-output; give a StateSpace for MIMO")
        num = np.atleast_1d(np.squeeze(sys.num[0][0])).astype(float).tolist()
        den = np.atleast_1d(np.squeeze(sys.den[0][0])).astype(float).tolist()
        return tf(num, den, delay=delay)
    raise TypeError("from_control takes a control.TransferFunction or control.StateSpace, not %s" % type(sys).__name__)


def plot_design(design, ax=None):
    """Draws |S|, |T| and |R| of a design (requires matplotlib); returns the axes.

    >>> import attune
    >>> d = attune.tune(attune.tf([9216.69, 23244.8], [1.0, 20.8856, 110.458, 860.449], delay=0.006943))
    >>> ax = attune.plot_design(d)  # doctest: +SKIP
    """
    import numpy as np
    import matplotlib.pyplot as plt

    w, s, t, r = design.frequency_response()
    if ax is None:
        ax = plt.gca()
    for curve, label in [(s, "|S|"), (t, "|T|"), (r, "|R|")]:
        ax.semilogx(w, 20 * np.log10(np.abs(curve)), label=label)
    ax.set_xlabel("ω (rad/s)")
    ax.set_ylabel("dB")
    ax.legend()
    return ax
