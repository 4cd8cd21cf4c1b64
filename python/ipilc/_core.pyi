# Type stub of the extension module ipilc._core (bindings/): the thin layer over the C++ core.
# tests/python/test_typing.py checks that it names exactly what the module defines.
from typing import Any, ClassVar, TypedDict

import numpy as np
import numpy.typing as npt

class Status:
    """A pybind11 enum (not an int subclass): int(status) is its value."""

    ok: ClassVar[Status]
    bad_size: ClassVar[Status]
    model_order: ClassVar[Status]
    a_not_finite: ClassVar[Status]
    b_not_finite: ClassVar[Status]
    b_all_zero: ClassVar[Status]
    horizon: ClassVar[Status]
    q_not_spd: ClassVar[Status]
    s_not_spd: ClassVar[Status]
    delay: ClassVar[Status]
    gains_overflow: ClassVar[Status]
    gains_singular: ClassVar[Status]
    task_length: ClassVar[Status]
    times: ClassVar[Status]
    targets: ClassVar[Status]
    batch_size: ClassVar[Status]
    reference: ClassVar[Status]
    memory: ClassVar[Status]
    disturbance: ClassVar[Status]
    lambda0: ClassVar[Status]
    learning_gain: ClassVar[Status]
    noise: ClassVar[Status]
    no_undo: ClassVar[Status]
    adaptation: ClassVar[Status]
    divergence: ClassVar[Status]
    bound_length: ClassVar[Status]
    amplitude_bounds: ClassVar[Status]
    rate_bound: ClassVar[Status]
    increment_bound: ClassVar[Status]
    actuator: ClassVar[Status]
    applied: ClassVar[Status]
    unbounded: ClassVar[Status]
    diverging: ClassVar[Status]
    not_ready: ClassVar[Status]
    __members__: ClassVar[dict[str, Status]]
    @property
    def name(self) -> str: ...
    def __int__(self) -> int: ...

class _Defaults(TypedDict):
    N: int
    M: int
    Q: float
    S: float
    lambda0: float
    gamma: float
    forgetting: float
    initial_covariance: float
    min_information: float
    divergence: float

class _RunOutput(TypedDict, total=False):
    errors: npt.NDArray[np.floating[Any]]
    faults: npt.NDArray[np.int64]
    relaxed: npt.NDArray[np.int64]  # samples per batch whose bounds were relaxed
    u_plant: npt.NDArray[np.floating[Any]]  # only with an actuator: the input it applied
    diverged_at: int  # the first batch the divergence guard flagged, 0 for none
    level: float  # the guard's level after the run (Controller::level)
    y: npt.NDArray[np.floating[Any]]
    u: npt.NDArray[np.floating[Any]]
    reference: npt.NDArray[np.floating[Any]]
    y_plant: npt.NDArray[np.floating[Any]]  # only with noise
    memory_y: npt.NDArray[np.floating[Any]]  # only with keep = 0
    memory_u: npt.NDArray[np.floating[Any]]
    next_reference: npt.NDArray[np.floating[Any]]
    models: npt.NDArray[np.floating[Any]]  # only with adapt: (iterations, n + m)
    unexcited: int
    rejected: int
    faulty: int

class _Gains(TypedDict):
    markov: npt.NDArray[np.float64]
    k: npt.NDArray[np.float64]
    cy: npt.NDArray[np.float64]
    cv: npt.NDArray[np.float64]

class _PaperCase(TypedDict):
    name: str
    a: tuple[float, float]
    b: tuple[float, float]
    times: tuple[int, int, int, int]
    values: tuple[float, float, float, float]
    T: int
    N: int
    M: int
    Q: float
    S: float
    lambda0: float

defaults: _Defaults
max_N: int
max_M: int
max_T: int
paper_cases: list[_PaperCase]

# (u_min, u_max, du_max, v_max): each None, or 1 or T values
_Bounds = tuple[npt.ArrayLike | None, ...]

def message(status: Status) -> str: ...
def check_model(a: npt.ArrayLike, b: npt.ArrayLike) -> Status: ...
def check_design(a: npt.ArrayLike, b: npt.ArrayLike, Q: npt.ArrayLike, S: npt.ArrayLike, gamma: float = ...) -> Status: ...
def check_memory(y: npt.ArrayLike, u: npt.ArrayLike, s: int) -> Status: ...
def check_adaptation(forgetting: float, initial_covariance: float, min_information: float) -> Status: ...
def check_task(times: npt.ArrayLike, values: npt.ArrayLike, T: int) -> Status: ...
def check_range(what: Status, x: npt.ArrayLike, s: int) -> Status: ...
def check_reference(reference: str, lambda0: float) -> Status: ...
def signal_limit(s: int) -> float: ...
def gains(a: npt.ArrayLike, b: npt.ArrayLike, Q: npt.ArrayLike, S: npt.ArrayLike, limit: int) -> _Gains: ...
def initial_reference(mode: str, times: npt.ArrayLike, values: npt.ArrayLike, T: int,
                      start: float = ...) -> npt.NDArray[np.float64]: ...
def run(a: npt.ArrayLike, b: npt.ArrayLike, Q: npt.ArrayLike, S: npt.ArrayLike, gamma: float, times: npt.ArrayLike,
        values: npt.ArrayLike, initial_reference: npt.ArrayLike, reference: str, lambda0: float, iterations: int,
        plant_a: npt.ArrayLike, plant_b: npt.ArrayLike, disturbance: npt.ArrayLike | None,
        noise: npt.ArrayLike | None, u0: npt.ArrayLike | None, y0: npt.ArrayLike | None, keep: int,
        adapt: tuple[float, float, float] | None, divergence: float, stop: bool, bounds: _Bounds,
        actuator: tuple[float, float, float, bool] | None) -> _RunOutput: ...
def run_float32(a: npt.ArrayLike, b: npt.ArrayLike, Q: npt.ArrayLike, S: npt.ArrayLike, gamma: float,
                times: npt.ArrayLike, values: npt.ArrayLike, initial_reference: npt.ArrayLike, reference: str,
                lambda0: float, iterations: int, plant_a: npt.ArrayLike, plant_b: npt.ArrayLike,
                disturbance: npt.ArrayLike | None, noise: npt.ArrayLike | None, u0: npt.ArrayLike | None,
                y0: npt.ArrayLike | None, keep: int, adapt: tuple[float, float, float] | None, divergence: float,
                stop: bool, bounds: _Bounds, actuator: tuple[float, float, float, bool] | None) -> _RunOutput: ...
def check_divergence(factor: float) -> Status: ...
def check_constraints(bounds: _Bounds, T: int) -> Status: ...
def check_actuator(u_min: float, u_max: float, du_max: float) -> Status: ...
def sample_qp(W: npt.ArrayLike, vstar: npt.ArrayLike, up: npt.ArrayLike, u_last: float,
              bounds: _Bounds) -> tuple[npt.NDArray[np.float64], int, int, bool, float]: ...

class _BatchMap(TypedDict):
    map: npt.NDArray[np.float64]
    faults: npt.NDArray[np.int64]

class _Spectrum(TypedDict):
    eigenvalues: npt.NDArray[np.complex128]
    norm: float

def spectrum(W: npt.ArrayLike) -> _Spectrum: ...
def batch_map(a: npt.ArrayLike, b: npt.ArrayLike, Q: npt.ArrayLike, S: npt.ArrayLike, gamma: float,
              times: npt.ArrayLike, reference: str, lambda0: float, plant_a: npt.ArrayLike, plant_b: npt.ArrayLike,
              E: npt.ArrayLike) -> _BatchMap: ...

class Online:
    def __init__(self, a: npt.ArrayLike, b: npt.ArrayLike, Q: npt.ArrayLike, S: npt.ArrayLike, gamma: float,
                 times: npt.ArrayLike, values: npt.ArrayLike, initial_reference: npt.ArrayLike, reference: str,
                 lambda0: float, u0: npt.ArrayLike | None, y0: npt.ArrayLike | None,
                 adapt: tuple[float, float, float] | None, divergence: float, bounds: _Bounds) -> None: ...
    def begin_batch(self) -> None: ...
    def step(self, y: float) -> float: ...
    def end_batch(self, y: float) -> float: ...
    def abort_batch(self) -> None: ...
    def applied(self, u: float) -> None: ...
    @property
    def relaxed(self) -> int: ...
    @property
    def faults(self) -> int: ...
    @property
    def diverging(self) -> bool: ...
    @property
    def level(self) -> float: ...
    @property
    def time(self) -> int: ...
    @property
    def T(self) -> int: ...
    @property
    def model(self) -> npt.NDArray[np.float64]: ...
    @property
    def unexcited(self) -> int: ...
    @property
    def rejected(self) -> int: ...
    @property
    def faulty(self) -> int: ...
    @property
    def y(self) -> npt.NDArray[np.float64]: ...
    @property
    def u(self) -> npt.NDArray[np.float64]: ...
    @property
    def reference(self) -> npt.NDArray[np.float64]: ...
