# Type stub of the extension module ipilc._core (bindings/): the thin layer over the C++ core.
# tests/python/test_typing.py checks that it names exactly what the module defines.
import enum
from typing import Any, TypedDict

import numpy as np
import numpy.typing as npt

class Status(enum.IntEnum):
    ok = 0
    bad_size = 1
    a_not_finite = 2
    b_not_finite = 3
    b_all_zero = 4
    horizon = 5
    q_not_spd = 6
    s_not_spd = 7
    delay = 8
    gains_overflow = 9
    gains_singular = 10
    task_length = 11
    times = 12
    targets = 13
    batch_size = 14
    reference = 15
    memory = 16
    disturbance = 17
    lambda0 = 18
    not_ready = 19

class _Defaults(TypedDict):
    N: int
    M: int
    Q: float
    S: float
    lambda0: float

class _RunOutput(TypedDict):
    errors: npt.NDArray[np.floating[Any]]
    faults: npt.NDArray[np.int64]
    y: npt.NDArray[np.floating[Any]]
    u: npt.NDArray[np.floating[Any]]
    reference: npt.NDArray[np.floating[Any]]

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

def message(status: Status) -> str: ...
def check_model(a: npt.ArrayLike, b: npt.ArrayLike) -> Status: ...
def check_design(a: npt.ArrayLike, b: npt.ArrayLike, Q: npt.ArrayLike, S: npt.ArrayLike) -> Status: ...
def check_task(times: npt.ArrayLike, values: npt.ArrayLike, T: int) -> Status: ...
def check_range(what: Status, x: npt.ArrayLike, s: int) -> Status: ...
def check_reference(reference: str, lambda0: float) -> Status: ...
def gains(a: npt.ArrayLike, b: npt.ArrayLike, Q: npt.ArrayLike, S: npt.ArrayLike, limit: int) -> _Gains: ...
def initial_reference(mode: str, times: npt.ArrayLike, values: npt.ArrayLike, T: int) -> npt.NDArray[np.float64]: ...
def run(a: npt.ArrayLike, b: npt.ArrayLike, Q: npt.ArrayLike, S: npt.ArrayLike, times: npt.ArrayLike,
        values: npt.ArrayLike, initial_reference: npt.ArrayLike, reference: str, lambda0: float, iterations: int,
        plant_a: npt.ArrayLike, plant_b: npt.ArrayLike, disturbance: npt.ArrayLike | None, keep: int) -> _RunOutput: ...
def run_float32(a: npt.ArrayLike, b: npt.ArrayLike, Q: npt.ArrayLike, S: npt.ArrayLike, times: npt.ArrayLike,
                values: npt.ArrayLike, initial_reference: npt.ArrayLike, reference: str, lambda0: float,
                iterations: int, plant_a: npt.ArrayLike, plant_b: npt.ArrayLike,
                disturbance: npt.ArrayLike | None, keep: int) -> _RunOutput: ...

class Online:
    def __init__(self, a: npt.ArrayLike, b: npt.ArrayLike, Q: npt.ArrayLike, S: npt.ArrayLike, times: npt.ArrayLike,
                 values: npt.ArrayLike, initial_reference: npt.ArrayLike, reference: str, lambda0: float) -> None: ...
    def begin_batch(self) -> None: ...
    def step(self, y: float) -> float: ...
    def end_batch(self, y: float) -> float: ...
    @property
    def faults(self) -> int: ...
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
