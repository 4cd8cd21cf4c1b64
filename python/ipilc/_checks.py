"""The checks of every entry point (IPILC, Online, the oracle, the lifted baselines, the analysis):
coercion and types here, the rules on values in the C++ core.

Wrong types raise TypeError, wrong shapes ValueError (as NumPy does); every rule on a value (a
finite model, 1 <= M <= N, Q and S positive definite, critical times inside 1..T, lambda0 in
(-2, 0), magnitudes that cannot overflow E_p) is asked of the core (`_core.check_*`), and a
Status other than ok is raised by `core()` as a ValueError with the core's own message.

The low-level helpers come first (model.py, constraints.py and adaptive.py use them); the checks
of a design and of a run's arguments follow. Those import the package's types inside the function:
the types' modules import this one.
"""

from __future__ import annotations

import math
import numbers
import os
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import _core

if TYPE_CHECKING:
    from .constraints import Actuator, Constraints
    from .model import Carima, PointToPoint
    from .state import State

NUMERIC_KINDS = "iuf"  # integer, unsigned, float: bool, complex, datetime, bytes, text, objects refused


def core(status, detail: str = "") -> None:
    """Raises the core's message for a Status other than ok (ValueError), with an optional detail."""
    if status != _core.Status.ok:
        raise ValueError(_core.message(status) + (f"; {detail}" if detail else ""))


def first_failing(fails, n: int) -> int:
    """The first item of n that breaks a rule of the core, given that all n together break it and
    ``fails(p)`` asks the core about the first p: bisection, about log2(n) calls. The rule stays the
    core's; this only finds where, for the message."""
    lo, hi = 0, n  # fails(lo) is False (nothing breaks no rule), fails(hi) is True
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if fails(mid):
            hi = mid
        else:
            lo = mid
    return hi - 1


def at(name: str, x: np.ndarray, flat: int) -> str:
    """``name[i, j] = value`` for the item at flat index `flat` of x."""
    index = np.unravel_index(flat, x.shape)
    return f"{name}[{', '.join(map(str, index))}] = {x.flat[flat].item()!r:.30}"


def core_range(status, name: str, x: np.ndarray, s: int) -> None:
    """The core's range rule `status` on every value of x (check_range); its message names the first
    bad value and where it is."""
    flat = np.ascontiguousarray(x).reshape(-1)
    if _core.check_range(status, flat, s) != _core.Status.ok:
        i = first_failing(lambda p: _core.check_range(status, flat[:p], s) != _core.Status.ok, flat.size)
        core(status, f"first at {at(name, np.asarray(x), i)} (at most {_core.signal_limit(s):.3g} for s = {s})")


def real_array(name: str, x, what: str = "an array of real numbers") -> np.ndarray:
    """x as a float array; TypeError naming `name` for anything but real numbers."""
    try:
        arr = np.asarray(x)
    except ValueError:  # ragged
        raise ValueError(f"{name} must be {what} of a rectangular shape, got {x!r:.60}") from None
    if arr.dtype.kind not in NUMERIC_KINDS:
        raise TypeError(f"{name} must be {what}, got {arr.dtype} ({x!r:.60})")
    return arr.astype(float)


def number(name: str, x) -> float:
    """A real scalar (bools, text, None, complex and sequences refused)."""
    if isinstance(x, bool) or np.ndim(x) != 0:
        raise TypeError(f"{name} must be a real number, got {x!r:.60}")
    return float(real_array(name, x, "a real number"))


def integer(name: str, x, minimum: int | None = None) -> int:
    """An integer (bools refused); `minimum` only for Python's own rules (iterations)."""
    if isinstance(x, bool) or not isinstance(x, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {x!r:.60}")
    if minimum is not None and x < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {x}")
    return int(x)


def samples(name: str, x, minimum: int | None = None) -> int:
    """A whole number of samples: an integer, or a float that is one (3.0; 3.5 is refused)."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real):
        raise TypeError(f"{name} must be a whole number of samples, got {x!r:.60}")
    if not isinstance(x, numbers.Integral):
        if not (math.isfinite(float(x)) and float(x) == round(float(x))):
            raise ValueError(f"{name} = {x!r:.30} is not a whole number of samples")
        x = round(float(x))
    return integer(name, int(x), minimum)


def sample_time(name: str, dt) -> float | None:
    """None, or a sample time in seconds: finite and > 0."""
    if dt is None:
        return None
    dt = number(name, dt)
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"{name} must be a positive number of seconds, got {dt}")
    return dt


def same_dt(a: float | None, b: float | None) -> bool:
    """Two sample times agree: either unknown, or equal to 1e-9 (a time computed in seconds)."""
    return a is None or b is None or abs(a - b) <= 1e-9 * max(a, b)


def vector(name: str, x) -> np.ndarray:
    """A 1-D float array (its values are the core's to check)."""
    v = real_array(name, x, "a sequence of real numbers")
    if v.ndim != 1:
        raise ValueError(f"{name} must be a 1-D sequence, got shape {v.shape}")
    return np.ascontiguousarray(v)


def weight(name: str, x, size: int, channels: int = 1, what: str = "") -> np.ndarray:
    """A weighting matrix: a scalar (that multiple of I) or a (size, size) array. With several
    channels (ny outputs for Q, nu inputs for S: docs/mimo.md), the matrix is (size channels)
    square, time-major, and a 1-D array of `channels` values is one weight per output (input),
    the same at every sample of the horizon.

    Made exactly symmetric ((w + w')/2) when it is symmetric to rounding (1e-12 relative), so that
    the core's tighter symmetry check accepts it; whether it is positive definite is the core's rule.
    A size outside the core's bounds gives an empty matrix of that many rows, which the core
    refuses with its message on horizons (and nothing large is allocated).
    """
    w = real_array(name, x, "a scalar or an array of real numbers")
    if size < 1 or size > _core.max_N:
        return np.zeros((max(size, 0), 0))
    if what and w.ndim == 1:  # one weight per output (input) of a multivariable model
        if w.shape != (channels,):
            raise ValueError(
                f"{name} per {what} must have {channels} values (one per {what}), got shape {w.shape}; or give a "
                f"scalar or the ({size * channels}, {size * channels}) matrix"
            )
        w = np.kron(np.eye(size), np.diag(w))
    full = size * channels
    if w.ndim == 0:
        w = np.diag(np.full(full, float(w)))
    if w.shape != (full, full):
        per = f", {channels} values (one per {what})" if channels > 1 else ""
        raise ValueError(f"{name} must be a scalar{per} or a ({full}, {full}) array, got shape {w.shape}")
    if np.all(np.isfinite(w)) and np.allclose(w, w.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(w).max())):
        w = (w + w.T) / 2
    return np.ascontiguousarray(w)


def weight_repr(w: np.ndarray) -> str:
    """A weight as it was most likely given: a scalar for a multiple of I, else its shape."""
    if w.size and np.array_equal(w, w[0, 0] * np.eye(w.shape[0])):
        return f"{w[0, 0]:g}"
    return f"<{w.shape[0]}x{w.shape[1]} array>"


def positive_definite(name: str, w: np.ndarray) -> np.ndarray:
    """For the Python-only lifted baselines, whose rules are not the core's: w finite and SPD."""
    if not np.all(np.isfinite(w)) or not np.allclose(w, w.T):
        raise ValueError(f"{name} must be finite and symmetric")
    smallest = np.linalg.eigvalsh(w).min()
    if smallest <= 0:
        raise ValueError(f"{name} must be positive definite (smallest eigenvalue {smallest:.3g})")
    return w


def array_shape(name: str, x, shape: tuple) -> np.ndarray:
    """A float array of exactly this shape (its values are the core's to check)."""
    v = real_array(name, x)
    if v.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {v.shape}")
    return np.ascontiguousarray(v)


# The checks of a design and of a run (IPILC, Online, the oracle, the lifted baselines).

INITIAL_REFERENCES = ("smooth", "linear", "zero")
KEEP = ("all", "last")
ON_DIVERGENCE = ("warn", "stop", "ignore")
DEFAULTS = _core.defaults  # N, M, Q, S, lambda0: defined once, in the C++ core (ipilc::Defaults)


def kept_iterations(iterations: int, keep: str) -> np.ndarray:
    """The iteration numbers k of the rows a run keeps."""
    return np.arange(1, iterations + 1) if keep == "all" else np.array([iterations])


def settings(reference: str, lambda0: float, divergence: float = DEFAULTS["divergence"]) -> _core.Settings:
    """The core's Settings of a run: the reference by name ('updating' or 'fixed', checked by check_run)."""
    return _core.Settings(reference=_core.ReferenceMode.__members__[reference], lambda0=lambda0, divergence=divergence)


def check_design(model: Carima, N, M, Q, S, gamma=DEFAULTS["gamma"]):
    """Coerce the constructor's arguments and ask the core's rules (Gains::check); returns
    (model, N, M, Q, S, gamma) with Q, S as matrices. Shared by IPILC and the oracle."""
    from .model import Carima

    if not isinstance(model, Carima):
        raise TypeError(f"model must be an ipilc.Carima, got {type(model).__name__}")
    N = integer("N", N)
    M = integer("M", M)
    gamma = number("gamma", gamma)
    if model.is_siso:
        Q, S = weight("Q", Q, N), weight("S", S, M)
        status = _core.check_design(model._as_core(), _core.Tuning(Q, S, gamma))
    else:
        Q, S = weight("Q", Q, N, model.ny, "output"), weight("S", S, M, model.nu, "input")
        status = _core.check_design_mimo(model._as_core(), _core.Tuning(Q, S, gamma))
    named = {_core.Status.q_not_spd: ("Q", Q), _core.Status.s_not_spd: ("S", S)}
    if status in named:
        core(status, weight_detail(*named[status]))
    core(status, f"got N = {N}, M = {M}, gamma = {gamma:g}")
    return model, N, M, Q, S, gamma


def weight_detail(name: str, w: np.ndarray) -> str:
    """What is wrong with a weight the core refused, for its message: where it is not finite or not
    symmetric, else its smallest eigenvalue."""
    bad = np.flatnonzero(~np.isfinite(w))
    if bad.size:
        return f"got {at(name, w, int(bad[0]))}"
    asym = np.abs(w - w.T)
    if asym.max() > 0:
        i = int(np.argmax(asym))
        j = int(np.ravel_multi_index(np.unravel_index(i, w.shape)[::-1], w.shape))
        return f"got {at(name, w, i)} but {at(name, w, j)}"
    return f"got {name} = {weight_repr(w)}, whose smallest eigenvalue is {np.linalg.eigvalsh(w).min():.3g}"


def same_outputs(model: Carima, task: PointToPoint) -> None:
    """ValueError when the task has points for another number of outputs than the model has."""
    if task.ny != model.ny:
        raise ValueError(
            f"the task has points for {task.ny} output(s) and the model has {model.ny}: "
            + (
                f"give them per output, PointToPoint([times_1, .., times_{model.ny}], [values_1, ..], T) "
                "(an output may have none)"
                if model.ny > 1
                else "a SISO model takes PointToPoint(times, values, T)"
            )
        )


def timed(model: Carima, task: PointToPoint) -> PointToPoint:
    """The task with the sample time the model and the task agree on (the one known, if one is):
    ValueError when both know theirs and they differ, or when the task has points for another number
    of outputs than the model has."""
    same_outputs(model, task)
    if not same_dt(model.dt, task.dt):
        raise ValueError(
            f"the task's dt = {task.dt:g} s is not the model's dt = {model.dt:g} s: build the task on the "
            "model's sample grid (PointToPoint.from_seconds(..., dt=model.dt))"
        )
    return task if task.dt is not None or model.dt is None else task.with_dt(model.dt)


def check_signal(name: str, x, shape: tuple, status, s: int) -> np.ndarray | None:
    """None, or x as a float array of this shape whose values pass the core's range rule `status`."""
    if x is None:
        return None
    x = array_shape(name, x, shape)
    core_range(status, name, x, s)
    return x


def check_batches(model: Carima, task: PointToPoint, iterations, plant, disturbance, keep="all"):
    """Coerce and check what every multi-batch run takes; returns (iterations, plant, w or None).

    Shared by IPILC, the oracle and the lifted baselines.
    """
    from .model import Carima, PointToPoint

    if not isinstance(task, PointToPoint):
        raise TypeError(f"task must be an ipilc.PointToPoint, got {type(task).__name__}")
    iterations = integer("iterations", iterations, 1)
    plant = model if plant is None else plant
    if not isinstance(plant, Carima):
        raise TypeError(f"plant must be an ipilc.Carima or None, got {type(plant).__name__}")
    timed(model, task)
    if (plant.ny, plant.nu) != (model.ny, model.nu):
        raise ValueError(
            f"the plant has {plant.ny} output(s) x {plant.nu} input(s) and the model {model.ny} x {model.nu}"
        )
    if not same_dt(model.dt, plant.dt):
        raise ValueError(
            f"the plant's dt = {plant.dt:g} s is not the model's dt = {model.dt:g} s: sample both at one rate"
        )
    shape = (iterations, task.T + 1) if model.is_siso else (iterations, task.T + 1, model.ny)
    w = check_signal("disturbance", disturbance, shape, _core.Status.disturbance, task.s)
    if keep not in KEEP:
        raise ValueError(f"keep must be 'all' or 'last', got {keep!r}")
    return iterations, plant, w


def check_fixed_lambda0(reference: str, lambda0) -> None:
    """The fixed reference has lambda = 0 (eq. 7): a lambda0 other than the default would be ignored."""
    if reference == "fixed" and not (isinstance(lambda0, numbers.Real) and lambda0 == DEFAULTS["lambda0"]):
        raise ValueError(
            f"lambda0 = {lambda0!r:.40} has no effect with the fixed reference (its lambda is 0, eq. 7): "
            "leave lambda0 out, or use reference='updating'"
        )


def check_initial_reference(initial_reference, task: PointToPoint, model: Carima):
    """The one rule on an initial reference r(.,1): a name of INITIAL_REFERENCES (returned as it is),
    or one batch of finite values within the signal bound, samples_shape(model, task) (returned as a
    float array)."""
    if isinstance(initial_reference, str):
        if initial_reference not in INITIAL_REFERENCES:
            raise ValueError(
                f"initial_reference must be one of {INITIAL_REFERENCES} or an array of length T+1, "
                f"got {initial_reference!r}"
            )
        return initial_reference
    r = array_shape("initial_reference", initial_reference, samples_shape(model, task))
    core_range(_core.Status.reference, "initial_reference", r, task.s)
    return r


def samples_shape(model: Carima, task: PointToPoint) -> tuple:
    """The shape of one batch of outputs or references: (T+1,) for a SISO model, (T+1, ny) for a
    multivariable one (one output too: a 1 x nu model's are (T+1, 1))."""
    return (task.T + 1,) if model.is_siso else (task.T + 1, model.ny)


def check_rates(lambda0, ny: int, per_output: bool) -> float | np.ndarray:
    """lambda0 of the updating reference: one number, or one per output (per_output: a multivariable
    model, ny outputs), each in (-2, 0)."""
    if per_output and np.ndim(lambda0) == 1:
        rates = array_shape("lambda0", lambda0, (ny,))
        for j, x in enumerate(rates):
            core(settings("updating", float(x)).check(), f"got lambda0[{j}] = {x!r}")
        return rates
    lam = number("lambda0", lambda0)
    core(settings("updating", lam).check(), f"got {lambda0!r:.40}")
    return lam


def check_run(
    model: Carima, task: PointToPoint, iterations, reference, lambda0, initial_reference, plant, disturbance, keep="all"
):
    """Coerce and check the arguments of run(); returns (iterations, lambda0 to apply, initial
    reference, plant, w or None). Shared by IPILC and the oracle.
    """
    if initial_reference is None:
        initial_reference = "smooth"
    iterations, plant, w = check_batches(model, task, iterations, plant, disturbance, keep)
    if not isinstance(reference, str):
        raise TypeError(f"reference must be 'updating' or 'fixed', got {reference!r:.40}")
    if reference not in _core.ReferenceMode.__members__:
        raise ValueError(f"reference must be 'updating' or 'fixed', got {reference!r:.40}")
    # FR: lambda = 0 in eq. (7)
    lam = check_rates(lambda0, model.ny, not model.is_siso) if reference == "updating" else 0.0
    check_fixed_lambda0(reference, lambda0)
    initial_reference = check_initial_reference(initial_reference, task, model)
    if not model.is_siso:
        return iterations, lam, initial_reference, plant, w
    delay = model.delay
    if task.times[0] <= delay:
        warnings.warn(
            f"critical time t_1 = {task.times[0]} lies within the model's input delay "
            f"(y(t) for t <= {delay} does not depend on u): its target cannot be learnt",
            stacklevel=3,
        )
    return iterations, lam, initial_reference, plant, w


@dataclass(frozen=True)
class Start:
    """Where a run or an Online starts: iteration 0's memory (None: rest), r(., 1) and the count."""

    u0: np.ndarray | None
    y0: np.ndarray | None
    reference: np.ndarray
    iteration: int

    @classmethod
    def of(cls, state: State) -> Start:
        """Where a learned state goes on from."""
        return cls(state.u, state.y, state.reference, state.iteration)


def check_start(
    ctl, task: PointToPoint, reference: str, lam: float, initial_reference, initial_batch, state: State | None
) -> Start:
    """The start of a run or an Online: from rest, from a recorded batch (u0, y0), or from a State
    that belongs to this design, task and reference. Shared by IPILC and the oracle."""
    from .state import State

    T = task.T
    if state is not None:
        if not isinstance(state, State):
            raise TypeError(f"state must be an ipilc.State, got {type(state).__name__}")
        if initial_batch is not None or initial_reference is not None:
            raise ValueError(
                "state= holds the batch memory and the reference: give neither initial_batch nor "
                "initial_reference with it"
            )
        state.check(ctl, task, reference, lam)
        return Start.of(state)
    r_init = "smooth" if initial_reference is None else initial_reference
    if initial_batch is None:
        return Start(None, None, ctl.initial_reference(task, r_init), 0)
    if isinstance(initial_batch, np.ndarray) or not hasattr(initial_batch, "__len__") or len(initial_batch) != 2:
        raise TypeError("initial_batch must be a pair (u0, y0): u0 of length T, y0 of length T+1")
    if not ctl.model.is_siso:  # u0 (T, nu), y0 (T+1, ny); each value under the memory's range rule
        ny, nu = ctl.model.ny, ctl.model.nu
        u0 = check_signal("initial_batch u0", initial_batch[0], (T, nu), _core.Status.memory, task.s)
        y0 = check_signal("initial_batch y0", initial_batch[1], (T + 1, ny), _core.Status.memory, task.s)
        assert u0 is not None and y0 is not None  # (check_signal returns None only for None)
        return Start(u0, y0, ctl.initial_reference(task, r_init, start=y0[0]), 0)
    u0 = array_shape("initial_batch u0", initial_batch[0], (T,))
    y0 = array_shape("initial_batch y0", initial_batch[1], (T + 1,))
    status = _core.check_memory(y0, u0, task.s)
    if status != _core.Status.ok:
        core_range(status, "initial_batch y0", y0, task.s)  # the memory's rule is each value's range
        core_range(status, "initial_batch u0", u0, task.s)
        core(status, "in initial_batch")
    return Start(u0, y0, ctl.initial_reference(task, r_init, start=float(y0[0])), 0)


def check_constraints(constraints) -> Constraints | None:
    """None, or a Constraints (none given counts as None)."""
    from .constraints import Constraints

    if constraints is None:
        return None
    if not isinstance(constraints, Constraints):
        raise TypeError(f"constraints must be an ipilc.Constraints, got {type(constraints).__name__}")
    return constraints if constraints.any() else None


def check_actuator(actuator) -> Actuator | None:
    """None, or an Actuator."""
    from .constraints import Actuator

    if actuator is not None and not isinstance(actuator, Actuator):
        raise TypeError(f"actuator must be an ipilc.Actuator, got {type(actuator).__name__}")
    return actuator


def check_divergence(divergence, on_divergence) -> float:
    """The guard's factor (the core's rule: > 1, inf for none) and what to do when it trips."""
    divergence = number("divergence", divergence)
    core(_core.Settings(divergence=divergence).check(), f"got {divergence!r}")
    if on_divergence not in ON_DIVERGENCE:
        raise ValueError(f"on_divergence must be one of {ON_DIVERGENCE}, got {on_divergence!r:.40}")
    return divergence


def check_adapt(adapt) -> None:
    """None or an ipilc.RLS (its values were checked by the core when it was made)."""
    from .adaptive import RLS

    if adapt is not None and not isinstance(adapt, RLS):
        raise TypeError(f"adapt must be an ipilc.RLS or None, got {type(adapt).__name__}")


def _physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


PHYSICAL_MEMORY = _physical_memory()  # bytes, or None where the system does not say


def check_memory(task: PointToPoint, iterations: int, kept: int, itemsize: int, ctl=None, adapt: bool = False) -> None:
    """ValueError before a run whose arrays (y, u, r of the kept iterations, the batch memory, E_p and
    faults) and, given the design ctl, gains would not fit in this machine's memory, with what they
    would need; a UserWarning saying how long it takes when its work (the core's estimate from the
    sizes: setup, again after every batch when adapting, and every step at its worst) passes the
    core's long_work (about 10 s)."""
    ny, nu = (1, 1) if ctl is None else (ctl.model.ny, ctl.model.nu)
    arrays = itemsize * ((kept + 1) * (2 * ny + nu) * (task.T + 1) + 2 * iterations)
    gains, setup, step = 0.0, 0.0, 0.0
    if ctl is not None:
        n, m, bounded = ctl.model.n, ctl.model.m, ctl.constraints is not None
        values, setup = _core.setup_cost(n, m, ctl.N, ctl.M, task.T, bounded, ny, nu)
        gains = itemsize * values
        step = _core.step_cost(n, m, ctl.N, ctl.M, bounded, ny, nu)
    have = PHYSICAL_MEMORY
    if have is not None and arrays + gains > have:
        raise ValueError(
            f"T = {task.T} and {kept} kept iteration(s) need {arrays / 2**30:.3g} GiB for y, u and r"
            + (f" and the gains {gains / 2**30:.3g} GiB" if gains else "")
            + f", more than this machine's {have / 2**30:.3g} GiB; keep='last' keeps one iteration"
            + (", and lower N, M or T shrink the gains" if gains else "")
        )
    work = setup * (1 + iterations if adapt else 1) + iterations * task.T * step
    if work > _core.long_work:
        warnings.warn(
            f"this run needs about {work:.2g} multiply-adds (setup {setup:.2g}"
            + (" after every batch" if adapt else "")
            + f", at most {step:.3g} a sample, {iterations} x {task.T} samples): about "
            f"{work / _core.long_work * 10:.0f} s or more",
            UserWarning,
            stacklevel=3,
        )
