"""Type stubs of attune's native module (the Rust library through PyO3)."""

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class AttuneError(Exception):
    """A numerical failure in attune."""

class Infeasible(AttuneError):
    """No feasible, stabilising gains: the message says why."""

class NotIdentifiable(AttuneError):
    """The data cannot support a model: the message says what to fly."""

class Model:
    """A single-axis LTI model (tf, ss or zpk) with an optional delay."""

    @property
    def kind(self) -> str: ...
    @property
    def delay(self) -> float: ...
    @property
    def warnings(self) -> List[str]: ...
    def to_toml(self) -> str: ...
    def tfdata(self) -> Tuple[List[float], List[float]]: ...
    def ssdata(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def frequency_response(self, omega: npt.ArrayLike) -> npt.NDArray[np.complex128]: ...

class Design:
    """A gain set and what the report says of it."""

    gains: Dict[str, float]
    js: float
    jr: float
    js_exact: float
    jr_exact: float
    drb_rad_s: Optional[float]
    omega_t_rad_s: Optional[float]
    gain_margin_db: Optional[float]
    phase_margin_deg: Optional[float]
    outcome: str
    stable: bool
    robust: Optional[Dict[str, float]]
    @property
    def arch(self) -> str: ...
    def report(self) -> str: ...
    def frequency_response(
        self, lo: float = 0.01, hi: float = 1000.0, n: int = 400
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.complex128], npt.NDArray[np.complex128], npt.NDArray[np.complex128]]: ...
    def step_response(
        self, t_end: float = 3.0, dt: float = 0.001, omega_n: float = 10.0, xi: float = 1.0
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

class Identification:
    """A rate model identified from flight data, with its measured response."""

    model: Optional[Model]
    order: Optional[str]
    method: str
    band_rad_s: Optional[Tuple[float, float]]
    verdict: str
    warnings: List[str]
    vaf_percent: Optional[float]
    def frequency_response(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.complex128], npt.NDArray[np.float64]]: ...

def tf(num: Sequence[float], den: Sequence[float], delay: float = 0.0) -> Model: ...
def zpk(zeros: Sequence[complex], poles: Sequence[complex], gain: float, delay: float = 0.0) -> Model: ...
def ss(a: npt.ArrayLike, b: npt.ArrayLike, c: npt.ArrayLike, d: npt.ArrayLike, delay: float = 0.0) -> Model: ...
def load_model(path: str) -> Model: ...
def hinf_norm(model: Model) -> Tuple[float, Optional[float]]: ...
def tune(
    model: Model,
    req: str = "hbw",
    arch: str = "cascade",
    autopilot: Optional[str] = None,
    params: Optional[Dict[str, float]] = None,
    axis: Optional[str] = None,
    starts: int = 8,
    seed: int = 1,
    fix: Optional[Dict[str, float]] = None,
    robust: bool = False,
) -> Design: ...
def analyze(
    model: Model,
    gains: Dict[str, float],
    req: str = "hbw",
    arch: str = "cascade",
    autopilot: Optional[str] = None,
    params: Optional[Dict[str, float]] = None,
    axis: Optional[str] = None,
) -> Design: ...
def identify(
    t: npt.ArrayLike,
    u: npt.ArrayLike,
    y: npt.ArrayLike,
    r: Optional[npt.ArrayLike] = None,
    d: Optional[npt.ArrayLike] = None,
    band: Optional[Tuple[float, float]] = None,
    order: Optional[str] = None,
    delay: Optional[float] = None,
) -> Identification: ...
