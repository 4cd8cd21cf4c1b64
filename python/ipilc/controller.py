"""IPILC on a CARIMA model with an updating or fixed reference: the C++ core, driven from Python."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from . import _core
from ._checks import array_shape, integer, number, weight
from .model import Carima, PointToPoint

REFERENCES = ("updating", "fixed")
INITIAL_REFERENCES = ("smooth", "linear", "zero")
KEEP = ("all", "last")


@dataclass(frozen=True)
class Result:
    """What a run returns; row k-1 holds iteration k (k = 1..iterations)."""

    errors: np.ndarray  # (iterations,): E_p(k) of eq. (25)
    y: np.ndarray  # (kept, T+1): outputs
    u: np.ndarray  # (kept, T): inputs
    reference: np.ndarray  # (kept, T+1): the reference used in iteration k
    faults: np.ndarray  # (iterations,): samples whose fallback was used (non-finite values)


def check_design(model: Carima, N, M, Q, S):
    """Validate the constructor's arguments; returns (model, N, M, Q, S) with Q, S as matrices.

    Shared by IPILC and the oracle: argument checking only, no numerics.
    """
    if not isinstance(model, Carima):
        raise ValueError(f"model must be an ipilc.Carima, got {type(model).__name__}")
    N = integer("N", N, 1)
    M = integer("M", M, 1)
    if M > N:
        raise ValueError(f"M must be <= N, got M = {M}, N = {N}")
    if N <= model.delay:
        raise ValueError(f"N must exceed the model's extra input delay ({model.delay} leading zeros in b), got N = {N}: "
                         "the prediction horizon would see no effect of the input")
    return model, N, M, weight("Q", Q, N), weight("S", S, M)


def check_batches(model: Carima, task: PointToPoint, iterations, plant, disturbance, keep="all"):
    """Validate what every multi-batch run takes; returns (iterations, plant, w or None).

    Shared by IPILC, the oracle and the lifted baselines: argument checking only, no numerics.
    """
    if not isinstance(task, PointToPoint):
        raise ValueError(f"task must be an ipilc.PointToPoint, got {type(task).__name__}")
    iterations = integer("iterations", iterations, 1)
    plant = model if plant is None else plant
    if not isinstance(plant, Carima):
        raise ValueError(f"plant must be an ipilc.Carima or None, got {type(plant).__name__}")
    w = None if disturbance is None else array_shape("disturbance", disturbance, (iterations, task.T + 1))
    if keep not in KEEP:
        raise ValueError(f"keep must be 'all' or 'last', got {keep!r}")
    return iterations, plant, w


def check_run(model: Carima, task: PointToPoint, iterations, reference, lambda0, initial_reference,
              plant, disturbance, keep="all"):
    """Validate the arguments of run(); returns (iterations, lambda0 to apply, initial reference,
    plant, w or None). Shared by IPILC and the oracle: argument checking only, no numerics.
    """
    iterations, plant, w = check_batches(model, task, iterations, plant, disturbance, keep)
    if reference not in REFERENCES:
        raise ValueError(f"reference must be one of {REFERENCES}, got {reference!r}")
    if reference == "updating":
        lam = number("lambda0", lambda0)
        if not (np.isfinite(lam) and -2.0 < lam < 0.0):
            raise ValueError(f"lambda0 must lie in (-2, 0) with the updating reference (eq. 7), got {lambda0}")
    else:
        lam = 0.0
    if isinstance(initial_reference, str):
        if initial_reference not in INITIAL_REFERENCES:
            raise ValueError(f"initial_reference must be one of {INITIAL_REFERENCES} or an array of length T+1, "
                             f"got {initial_reference!r}")
    else:
        initial_reference = array_shape("initial_reference", initial_reference, (task.T + 1,))
    delay = model.delay
    if task.times[0] <= delay:
        warnings.warn(f"critical time t_1 = {task.times[0]} lies within the model's input delay "
                      f"(y(t) for t <= {delay} does not depend on u): its target cannot be learnt", stacklevel=3)
    return iterations, lam, initial_reference, plant, w


class IPILC:
    """Integrated predictive ILC (eqs. 9-23): N, M horizons; Q (N x N) and S (M x M) weights,
    scalars meaning that multiple of the identity."""

    def __init__(self, model: Carima, N: int = 4, M: int = 3, Q=5.0, S=1.0):
        self.model, self.N, self.M, self.Q, self.S = check_design(model, N, M, Q, S)

    def initial_reference(self, task: PointToPoint, initial_reference="smooth") -> np.ndarray:
        """r(.,1): a named shape through (0, 0) and the points, or an array with the targets pinned."""
        if isinstance(initial_reference, str):
            if initial_reference not in INITIAL_REFERENCES:
                raise ValueError(f"initial_reference must be one of {INITIAL_REFERENCES} or an array")
            return _core.initial_reference(initial_reference, task.times, task.values, task.T)
        r = array_shape("initial_reference", initial_reference, (task.T + 1,)).copy()
        r[task.times] = task.values
        return r

    def run(self, task: PointToPoint, iterations: int = 30, reference: str = "updating", lambda0: float = -0.8,
            initial_reference="smooth", plant: Carima | None = None, disturbance=None, keep: str = "all",
            dtype=np.float64) -> Result:
        """Run `iterations` batches against `plant` (default: the model), all in C++.

        keep="last" keeps y, u and reference of the last iteration only (shape (1, ...)), for very
        long batches; errors and faults are always kept for every iteration. dtype=np.float32 runs
        the single-precision instantiation.
        """
        iterations, lam, r_init, plant, w = check_run(self.model, task, iterations, reference, lambda0,
                                                       initial_reference, plant, disturbance, keep)
        if np.dtype(dtype) not in (np.float64, np.float32):
            raise ValueError(f"dtype must be float64 or float32, got {dtype}")
        r0 = self.initial_reference(task, r_init)
        run = _core.run if np.dtype(dtype) == np.float64 else _core.run_float32
        out = run(self.model.a, self.model.b, self.Q, self.S, task.times, r0, lam, iterations, plant.a, plant.b,
                  w, iterations if keep == "all" else 1)
        return Result(errors=out["errors"], y=out["y"], u=out["u"], reference=out["reference"], faults=out["faults"])

    def online(self, task: PointToPoint, reference: str = "updating", lambda0: float = -0.8,
               initial_reference="smooth") -> "Online":
        """A per-sample controller for a real plant: begin_batch(); u = step(y) T times; end_batch(y_T)."""
        _, lam, r_init, _, _ = check_run(self.model, task, 1, reference, lambda0, initial_reference, None, None)
        return Online(self, task, lam, self.initial_reference(task, r_init))


class Online:
    """The stateful per-sample IPILC for a real plant (same numbers as IPILC.run).

    Per batch k: begin_batch(); for t = 0..T-1: u(t) = step(y(t)); E_p = end_batch(y(T)).
    A non-finite y(t) never yields a non-finite u(t): the step uses u(t, k-1) and counts a fault.
    """

    def __init__(self, ctl: IPILC, task: PointToPoint, lambda0: float, r0: np.ndarray):
        self.task = task
        self._c = _core.Online(ctl.model.a, ctl.model.b, ctl.Q, ctl.S, task.times, r0, lambda0)
        self.iteration = 0  # batches ended so far
        self._open = False

    def begin_batch(self) -> None:
        if self._open:
            raise RuntimeError("begin_batch() called twice: end the batch with end_batch(y_T) first")
        self._c.begin_batch()
        self._open = True

    def step(self, y: float) -> float:
        """y(t) measured; returns u(t)."""
        if not self._open or self._c.time >= self.task.T:
            raise RuntimeError(f"step() outside t = 0..T-1 of an open batch (T = {self.task.T})")
        return self._c.step(float(y))

    def end_batch(self, y: float) -> float:
        """y(T) measured; returns E_p of this batch (NaN when a critical output was not finite)."""
        if not self._open or self._c.time != self.task.T:
            raise RuntimeError(f"end_batch() needs all T = {self.task.T} steps of an open batch first")
        self._open = False
        self.iteration += 1
        return self._c.end_batch(float(y))

    @property
    def faults(self) -> int:
        """Samples of the current (or last) batch where the fallback u(t, k-1) was used."""
        return self._c.faults

    @property
    def reference(self) -> np.ndarray:
        """r(.,k+1) after batch k (updated in place during the batch, eq. 7); a copy."""
        return self._c.reference

    @property
    def y(self) -> np.ndarray:
        return self._c.y

    @property
    def u(self) -> np.ndarray:
        return self._c.u
