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
    batch_open: ClassVar[Status]
    no_batch: ClassVar[Status]
    batch_over: ClassVar[Status]
    batch_incomplete: ClassVar[Status]
    rising: ClassVar[Status]
    stalled: ClassVar[Status]
    supervision: ClassVar[Status]
    channels: ClassVar[Status]
    unreachable: ClassVar[Status]
    points: ClassVar[Status]
    output_bounds: ClassVar[Status]
    output_room: ClassVar[Status]
    __members__: ClassVar[dict[str, Status]]
    def __init__(self, value: int) -> None: ...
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
    window: int
    tolerance: float
    growth: float

class _RunOutput(TypedDict, total=False):
    errors: npt.NDArray[np.floating[Any]]
    faults: npt.NDArray[np.int64]
    relaxed: npt.NDArray[np.int64]  # samples per batch whose bounds were relaxed
    predicted: npt.NDArray[np.int64]  # samples per batch whose output limits could not hold (solved soft)
    measured: npt.NDArray[np.int64]  # outputs per batch measured past their limits
    u_plant: npt.NDArray[np.floating[Any]]  # only with an actuator: the input it applied
    diverged_at: int  # the first batch the divergence guard flagged (or rising), 0 for none
    verdicts: npt.NDArray[np.int32]  # batch_status() after each batch run, as ints of Status
    level: float  # the guard's level after the run (Controller::level)
    y: npt.NDArray[np.floating[Any]]
    u: npt.NDArray[np.floating[Any]]
    reference: npt.NDArray[np.floating[Any]]
    y_plant: npt.NDArray[np.floating[Any]]  # only with noise
    memory_y: npt.NDArray[np.floating[Any]]  # only with keep = 0
    memory_u: npt.NDArray[np.floating[Any]]
    next_reference: npt.NDArray[np.floating[Any]]
    models: npt.NDArray[np.floating[Any]]  # only with adapt: (iterations, n + m)
    models_a: npt.NDArray[np.floating[Any]]  # run_mimo with adapt: (iterations, n ny, ny)
    models_b: npt.NDArray[np.floating[Any]]  # and (iterations, m ny, nu)
    unexcited: int
    rejected: int
    faulty: int

class _Gains(TypedDict):
    markov: npt.NDArray[np.float64]
    k: npt.NDArray[np.float64]
    cy: npt.NDArray[np.float64]
    cv: npt.NDArray[np.float64]
    full_rank: bool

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

class ReferenceMode:
    updating: ClassVar[ReferenceMode]
    fixed: ClassVar[ReferenceMode]
    __members__: ClassVar[dict[str, ReferenceMode]]

class Start:
    rest: ClassVar[Start]
    memory: ClassVar[Start]
    __members__: ClassVar[dict[str, Start]]

class Settings:
    reference: ReferenceMode
    lambda0: float
    start: Start
    divergence: float
    window: int
    tolerance: float
    growth: float
    def __init__(
        self,
        *,
        reference: ReferenceMode = ...,
        lambda0: float = ...,
        start: Start = ...,
        divergence: float = ...,
        window: int = ...,
        tolerance: float = ...,
        growth: float = ...,
    ) -> None: ...
    def check(self, ny: int = ...) -> Status: ...

class Carima:
    def __init__(self, a: npt.ArrayLike, b: npt.ArrayLike) -> None: ...
    @property
    def a(self) -> npt.NDArray[np.float64]: ...
    @property
    def b(self) -> npt.NDArray[np.float64]: ...
    def check(self) -> Status: ...

class Tuning:
    def __init__(self, Q: npt.ArrayLike, S: npt.ArrayLike, gamma: float = ...) -> None: ...
    @property
    def Q(self) -> npt.NDArray[np.float64]: ...
    @property
    def S(self) -> npt.NDArray[np.float64]: ...
    @property
    def gamma(self) -> float: ...

class Task:
    def __init__(
        self, times: npt.ArrayLike, values: npt.ArrayLike, T: int, *, outputs: npt.ArrayLike | None = ..., ny: int = ...
    ) -> None: ...
    @property
    def T(self) -> int: ...
    @property
    def ny(self) -> int: ...
    def check(self) -> Status: ...

class Constraints:
    def __init__(
        self,
        *,
        u_min: npt.ArrayLike | None = ...,
        u_max: npt.ArrayLike | None = ...,
        du_max: npt.ArrayLike | None = ...,
        v_max: npt.ArrayLike | None = ...,
        y_min: npt.ArrayLike | None = ...,
        y_max: npt.ArrayLike | None = ...,
    ) -> None: ...
    def check(self, T: int, nu: int = ..., ny: int = ...) -> Status: ...

class Actuator:
    def __init__(self, u_min: float, u_max: float, du_max: float, feedback: bool) -> None: ...
    @property
    def u_min(self) -> float: ...
    @property
    def u_max(self) -> float: ...
    @property
    def du_max(self) -> float: ...
    @property
    def feedback(self) -> bool: ...
    def check(self) -> Status: ...

class RlsSettings:
    def __init__(
        self, forgetting: float = ..., initial_covariance: float = ..., min_information: float = ...
    ) -> None: ...
    @property
    def forgetting(self) -> float: ...
    @property
    def initial_covariance(self) -> float: ...
    @property
    def min_information(self) -> float: ...
    def check(self) -> Status: ...

def message(status: Status) -> str: ...
def check_design(model: Carima, tuning: Tuning) -> Status: ...
def check_memory(y: npt.ArrayLike, u: npt.ArrayLike, s: int) -> Status: ...
def check_range(what: Status, x: npt.ArrayLike, s: int) -> Status: ...
def setup_cost(
    n: int, m: int, N: int, M: int, T: int, full: bool, ny: int = ..., nu: int = ...
) -> tuple[float, float]: ...

long_work: float

def step_cost(n: int, m: int, N: int, M: int, bounded: bool, ny: int = ..., nu: int = ...) -> float: ...
def signal_limit(s: int) -> float: ...
def gains(model: Carima, tuning: Tuning, limit: int) -> _Gains: ...

class CarimaMimo:
    def __init__(self, a: npt.ArrayLike, b: npt.ArrayLike) -> None: ...
    @property
    def a(self) -> npt.NDArray[np.float64]: ...
    @property
    def b(self) -> npt.NDArray[np.float64]: ...
    @property
    def outputs(self) -> int: ...
    @property
    def inputs(self) -> int: ...
    def input_delay(self, i: int) -> int: ...
    def check(self) -> Status: ...

def check_design_mimo(model: CarimaMimo, tuning: Tuning) -> Status: ...
def gains_mimo(model: CarimaMimo, tuning: Tuning, limit: int = ...) -> _Gains: ...
def run_mimo(
    model: CarimaMimo,
    tuning: Tuning,
    task: Task,
    settings: Settings,
    *,
    initial_reference: npt.ArrayLike,
    iterations: int,
    keep: int,
    plant: CarimaMimo,
    disturbance: npt.ArrayLike | None = ...,
    noise: npt.ArrayLike | None = ...,
    u0: npt.ArrayLike | None = ...,
    y0: npt.ArrayLike | None = ...,
    lambda0s: npt.ArrayLike | None = ...,
    constraints: Constraints | None = ...,
    adapt: RlsSettings | None = ...,
    stop: bool = ...,
    float32: bool = ...,
) -> _RunOutput: ...  # the keys without an actuator
def wood_berry(gains: npt.ArrayLike | None = ..., delays: npt.ArrayLike | None = ...) -> dict[str, Any]: ...
def initial_reference_mimo(mode: str, task: Task, start: npt.ArrayLike | None = ...) -> npt.NDArray[np.float64]: ...
def initial_reference(
    mode: str, times: npt.ArrayLike, values: npt.ArrayLike, T: int, start: float = ...
) -> npt.NDArray[np.float64]: ...
def run(
    model: Carima,
    tuning: Tuning,
    task: Task,
    settings: Settings,
    *,
    initial_reference: npt.ArrayLike,
    iterations: int,
    keep: int,
    plant: Carima,
    disturbance: npt.ArrayLike | None = ...,
    noise: npt.ArrayLike | None = ...,
    u0: npt.ArrayLike | None = ...,
    y0: npt.ArrayLike | None = ...,
    constraints: Constraints | None = ...,
    actuator: Actuator | None = ...,
    adapt: RlsSettings | None = ...,
    stop: bool = ...,
    float32: bool = ...,
) -> _RunOutput: ...
def sample_qp(
    W: npt.ArrayLike,
    vstar: npt.ArrayLike,
    up: npt.ArrayLike,
    u_last: float | npt.ArrayLike,
    constraints: Constraints,
    nu: int = ...,
    outputs: tuple[npt.ArrayLike, npt.ArrayLike, npt.ArrayLike, npt.ArrayLike] | None = ...,
) -> tuple[npt.NDArray[np.float64], int, int, bool, Any, bool]: ...  # u0: a float (nu = 1), nu values or None

class _BatchMap(TypedDict):
    map: npt.NDArray[np.float64]
    inputs: npt.NDArray[np.float64]
    faults: npt.NDArray[np.int64]

class _Spectrum(TypedDict):
    eigenvalues: npt.NDArray[np.complex128]
    norm: float

def spectrum(W: npt.ArrayLike) -> _Spectrum: ...
def batch_map(
    model: Carima, tuning: Tuning, task: Task, settings: Settings, plant: Carima, E: npt.ArrayLike
) -> _BatchMap: ...
def batch_map_mimo(
    model: CarimaMimo,
    tuning: Tuning,
    task: Task,
    settings: Settings,
    plant: CarimaMimo,
    E: npt.ArrayLike,
    lambda0s: npt.ArrayLike | None = ...,
) -> _BatchMap: ...

class _Online:
    """Stub only: what Online and OnlineMimo share (one C++ class template, bindings/expose_online.hpp)."""

    def begin_batch(self) -> None: ...
    def abort_batch(self) -> None: ...
    def between(self, what: str) -> None: ...
    @property
    def open(self) -> bool: ...
    @property
    def faults(self) -> int: ...
    @property
    def relaxed(self) -> int: ...
    @property
    def predicted(self) -> int: ...
    @property
    def measured(self) -> int: ...
    @property
    def unexcited(self) -> int: ...
    @property
    def rejected(self) -> int: ...
    @property
    def faulty(self) -> int: ...
    @property
    def verdict(self) -> Status: ...
    @property
    def level(self) -> float: ...
    @property
    def time(self) -> int: ...
    @property
    def T(self) -> int: ...
    @property
    def y(self) -> npt.NDArray[np.float64]: ...
    @property
    def u(self) -> npt.NDArray[np.float64]: ...
    @property
    def reference(self) -> npt.NDArray[np.float64]: ...

class OnlineMimo(_Online):
    def __init__(
        self,
        model: CarimaMimo,
        tuning: Tuning,
        task: Task,
        settings: Settings,
        *,
        initial_reference: npt.ArrayLike,
        u0: npt.ArrayLike | None = ...,
        y0: npt.ArrayLike | None = ...,
        lambda0s: npt.ArrayLike | None = ...,
        constraints: Constraints | None = ...,
        adapt: RlsSettings | None = ...,
    ) -> None: ...
    def step(self, y: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def end_batch(self, y: npt.ArrayLike) -> float: ...
    def applied(self, u: npt.ArrayLike) -> None: ...
    @property
    def model(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

class Online(_Online):
    def __init__(
        self,
        model: Carima,
        tuning: Tuning,
        task: Task,
        settings: Settings,
        *,
        initial_reference: npt.ArrayLike,
        u0: npt.ArrayLike | None = ...,
        y0: npt.ArrayLike | None = ...,
        lambda0s: npt.ArrayLike | None = ...,
        constraints: Constraints | None = ...,
        adapt: RlsSettings | None = ...,
    ) -> None: ...
    def step(self, y: float) -> float: ...
    def end_batch(self, y: float) -> float: ...
    def applied(self, u: float) -> None: ...
    @property
    def model(self) -> npt.NDArray[np.float64]: ...
