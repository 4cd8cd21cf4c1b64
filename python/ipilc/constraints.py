"""Actuator limits: the bounds of the constrained IPILC step, and a simulated actuator (conventions §10)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _core
from ._checks import core, first_failing, number, real_array

BOUNDS = ("u_min", "u_max", "du_max", "v_max")
OUTPUT_BOUNDS = ("y_min", "y_max")


def _bound(name: str, x) -> np.ndarray | None:
    """None, or the bound as a float array: 1 value, a 1-D array (one per sample, or for several
    inputs one per input) or a 2-D (nu, T) array (one per input and sample)."""
    if x is None:
        return None
    v = real_array(name, x, "a real number or a sequence of them")
    if v.ndim > 2 or v.size == 0:
        raise ValueError(
            f"{name} must be a scalar, a 1-D array (one value per sample; with several inputs, one per input) "
            f"or a 2-D array (nu, T), got shape {v.shape}"
        )
    return np.ascontiguousarray(v.reshape(-1) if v.ndim < 2 else v)


def _layout(a: np.ndarray, nu: int) -> str:
    """How a given bound (as _bound makes it) spreads over nu inputs and the samples, the one rule
    of the Python side (the core's is Bound::sample_stride, input_stride): 'all' (one value),
    'input' (a 1-D array with several inputs: one per input), 'sample' (a 1-D array, SISO: one per
    sample) or 'both' (a (nu, T) array)."""
    if a.size == 1:
        return "all"
    if a.ndim == 2:
        return "both"
    return "input" if nu > 1 else "sample"


def _shape(a: np.ndarray, nu: int, T: int | None = None) -> tuple:
    """The shape a bound of its layout must have for nu inputs over T samples (None: any T)."""
    kind = _layout(a, nu)
    if kind in ("all", "input"):
        return a.shape if kind == "all" else (nu,)
    samples = a.shape[-1] if T is None else T
    return (samples,) if kind == "sample" else (nu, samples)


def _full(a: np.ndarray | None, T: int, nu: int, none: float) -> np.ndarray:
    """The bound at every input and sample, shape (nu, T) (absent: `none`)."""
    if a is None:
        return np.full((nu, T), none)
    kind = _layout(a, nu)
    if kind == "all":
        return np.full((nu, T), float(a.reshape(-1)[0]))
    if kind == "input":
        return np.repeat(a.astype(float)[:, None], T, axis=1)
    return a.astype(float).reshape(nu, T)


def _flat(a: np.ndarray | None) -> np.ndarray | None:
    """A bound as the core reads it: a (nu, T) array time-major (entry t nu + i), others as they are."""
    return a if a is None or a.ndim < 2 else np.ascontiguousarray(a.T).reshape(-1)


@dataclass(frozen=True, eq=False)  # arrays: compared (and hashed) by identity, as NumPy arrays are
class Constraints:
    """Actuator limits for the constrained step: at every sample t of batch k,

    - amplitude: ``u_min(t) <= u(t,k) <= u_max(t)`` (hard: never relaxed);
    - rate: ``|u(t,k) - u(t-1,k)| <= du_max(t)``, with ``u(-1,k) = 0`` (each batch starts at rest);
    - increment: ``|u(t,k) - u(t,k-1)| <= v_max(t)``.

    Each bound is optional: None (absent), a scalar (every sample) or an array of T values (one per
    sample t = 0..T-1, checked against the task when the controller is set up); an infinite value
    is no bound at that sample. Every sample's predictive law (eqs. 21-22) becomes a QP over its
    ``M_t`` moves with these bounds on ``t..t+M_t-1``; when they admit no solution, ``v_max`` is
    relaxed first, then ``du_max`` (counted in ``Result.relaxed``). docs/conventions.md §10.

    With several inputs (a multivariable model), every input i has these bounds on its own
    ``u_i``: a scalar bounds every input alike, a 1-D array holds one value per input (nu values),
    a 2-D array one per input and sample (shape (nu, T)). The sample's QP is over all ``M_t nu``
    moves, and an input whose own bounds admit no solution is relaxed alone.

    Output limits ``y_min(t) <= y(t,k) <= y_max(t)`` (t = 1..T) bound the predicted outputs of
    every sample's horizon, ``y_min <= G V + F + H <= y_max`` (eqs. 17-20), as soft constraints:
    they hold wherever the input bounds allow (the sample's QP is solved with them hard), and where
    they cannot, the QP with a slack per output row and an exact penalty breaks them as little as it
    weighs (``Result.output_violations``; docs/constraints.md#output-limits). The input bounds stay
    hard. A scalar bounds every output alike, a 1-D array holds one value per sample (SISO) or per
    output (several outputs), a 2-D array one per output and sample (shape (ny, T), column t-1 for
    sample t).

    Parameters
    ----------
    u_min, u_max : float or array_like, optional
        The input's range, ``u_min <= u_max`` at every sample.
    du_max : float or array_like, optional
        The largest change of the input from one sample to the next, ``>= 0``.
    v_max : float or array_like, optional
        The largest change of the input from one batch to the next, ``>= 0``.
    y_min, y_max : float or array_like, optional
        The outputs' range, ``y_min <= y_max`` at every sample t = 1..T (soft, above).

    Raises
    ------
    TypeError
        If a bound is not real numbers.
    ValueError
        With the core's message naming the bound, if ``u_min > u_max`` somewhere, a rate or
        increment bound is negative or NaN, or an array is not 1-D.

    Examples
    --------
    >>> from ipilc import Carima, PointToPoint, IPILC, Constraints
    >>> ctl = IPILC(Carima([-0.5], [1.0]), N=2, M=1, constraints=Constraints(u_min=0.0, u_max=1.0))
    >>> res = ctl.run(PointToPoint([3], [1.5], T=5), iterations=3)
    >>> float(res.u.max()) <= 1.0
    True
    """

    u_min: np.ndarray | float | None = None
    u_max: np.ndarray | float | None = None
    du_max: np.ndarray | float | None = None
    v_max: np.ndarray | float | None = None
    y_min: np.ndarray | float | None = None
    y_max: np.ndarray | float | None = None
    _arrays: tuple = field(init=False, repr=False, compare=False)
    _outputs: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        arrays = tuple(_bound(name, getattr(self, name)) for name in BOUNDS)
        outputs = tuple(_bound(name, getattr(self, name)) for name in OUTPUT_BOUNDS)
        object.__setattr__(self, "_arrays", arrays)
        object.__setattr__(self, "_outputs", outputs)
        for group, check in ((arrays, self._check), (outputs, self._check_outputs)):
            shapes = {a.shape for a in group if a is not None and a.size > 1}
            if len(shapes) <= 1:  # the values' rules are the core's; a length other than T is found by for_task
                shape = shapes.pop() if shapes else (1,)
                check(*((shape[1], shape[0]) if len(shape) == 2 else (shape[0], 1)))

    def __repr__(self) -> str:
        named = zip(BOUNDS + OUTPUT_BOUNDS, self._arrays + self._outputs)
        given = [f"{n}={_show(a)}" for n, a in named if a is not None]
        return f"Constraints({', '.join(given)})"

    def any(self) -> bool:
        """Whether any bound or limit is given."""
        return any(a is not None for a in self._arrays + self._outputs)

    def outputs(self) -> bool:
        """Whether an output limit (y_min, y_max) is given."""
        return any(a is not None for a in self._outputs)

    def for_task(self, T: int, nu: int = 1, ny: int = 1) -> tuple:
        """The four bounds for a batch of T samples of nu inputs, as the core reads them (None, 1,
        nu or T nu values, time-major), checked by the core.

        Parameters
        ----------
        T : int
            The batch length.
        nu : int, optional
            The inputs (1: SISO).
        ny : int, optional
            The outputs (the output limits' layout).

        Returns
        -------
        tuple of (ndarray or None)
            u_min, u_max, du_max, v_max.

        Raises
        ------
        ValueError
            If an array bound does not have the shape the inputs and T ask for (naming it), or the
            core's rules fail.
        """
        self._fit_inputs(nu, T)
        self._fit_outputs(ny, T)
        self._check_outputs(T, ny)
        return tuple(_flat(a) for a in self._arrays)

    def _fit_inputs(self, nu: int, T: int) -> None:
        """The input bounds' shapes fit nu inputs over T samples and the core's rules hold, or
        ValueError naming the bound."""
        for name, a in zip(BOUNDS, self._arrays):
            if a is None or a.shape == _shape(a, nu, T):
                continue
            raise ValueError(
                f"{name} must be a scalar, one value per input (shape ({nu},)) or one per input and sample "
                f"(shape ({nu}, {T})) for a model of {nu} inputs, got shape {a.shape}"
                if nu > 1
                else f"{name} must be a scalar or have T = {T} values (one per sample t = 0..T-1), got shape {a.shape}"
            )
        self._check(T, nu)

    def for_inputs(self, nu: int, ny: int = 1) -> None:
        """Whether the bounds' shapes fit a model of nu inputs, before a task gives T.

        Parameters
        ----------
        nu : int
            The model's inputs.
        ny : int, optional
            The model's outputs.

        Raises
        ------
        ValueError
            Naming the bound whose shape fits no batch of nu inputs.
        """
        for name, a in zip(BOUNDS, self._arrays):
            if a is None or a.shape == _shape(a, nu):
                continue
            raise ValueError(
                f"{name} must be a scalar, one value per input (shape ({nu},)) or one per input and sample "
                f"(shape ({nu}, T)) for a model of {nu} inputs, got shape {a.shape}"
                if nu > 1
                else f"{name} must be a scalar or have one value per sample (T values), got shape {a.shape}"
            )
        self._fit_outputs(ny)

    def _fit_outputs(self, ny: int, T: int | None = None) -> None:
        """The output limits' shapes fit ny outputs (and T samples, given T), or ValueError naming one."""
        for name, a in zip(OUTPUT_BOUNDS, self._outputs):
            if a is not None and a.shape != _shape(a, ny, T):
                samples = "T" if T is None else str(T)
                raise ValueError(
                    f"{name} must be a scalar, one value per output (shape ({ny},)) or one per output and sample "
                    f"(shape ({ny}, {samples})) for a model of {ny} outputs, got shape {a.shape}"
                    if ny > 1
                    else f"{name} must be a scalar or have {samples} values (one per sample t = 1..T), "
                    f"got shape {a.shape}"
                )

    def _as_core(self) -> _core.Constraints:
        """The core's bounds and limits, as for_task checked them."""
        named = zip(BOUNDS + OUTPUT_BOUNDS, self._arrays + self._outputs)
        return _core.Constraints(**{name: _flat(a) for name, a in named})

    def _check(self, T: int, nu: int = 1) -> None:
        """The core's rules on the bounds over T samples of nu inputs; a broken one names the first
        sample and its values."""
        self._rules(BOUNDS, self._arrays, T, nu, first=0)

    def _check_outputs(self, T: int, ny: int = 1) -> None:
        """The core's rules on the output limits over T samples of ny outputs; a broken one names the
        first sample (t = 1..T) and its values."""
        self._rules(OUTPUT_BOUNDS, self._outputs, T, ny, first=1)

    @staticmethod
    def _rules(names: tuple, group: tuple, T: int, channels: int, first: int) -> None:
        """The core's rules on one group of bounds (the inputs' or the outputs') over T samples of
        that many channels; a broken one names the first sample (counted from `first`) and its values."""
        outputs = names == OUTPUT_BOUNDS

        def status_of(samples: int | None) -> _core.Status:
            cut = group if samples is None else tuple(_first(a, samples, channels) for a in group)
            given = _core.Constraints(**dict(zip(names, (_flat(a) for a in cut))))
            p = T if samples is None else samples
            return given.check(p, 1, channels) if outputs else given.check(p, channels)

        status = status_of(None)
        if status == _core.Status.ok:
            return
        detail = ""
        if status != _core.Status.bound_length:
            t = first_failing(lambda p: status_of(p) != _core.Status.ok, T) if T > 1 else 0
            values = ", ".join(f"{n} = {_at(a, t, channels)}" for n, a in zip(names, group) if a is not None)
            detail = f"first at sample t = {t + first}: {values}"
        core(status, detail)

    def arrays(self, T: int, nu: int = 1) -> dict:
        """Every bound over t = 0..T-1 (absent ones as -inf or inf), for Python-side references.

        Parameters
        ----------
        T : int
            The batch length.
        nu : int, optional
            The inputs (1: SISO).

        Returns
        -------
        dict
            ``u_min``, ``u_max``, ``du_max``, ``v_max``: arrays of T values (SISO), or (nu, T)
            arrays (input i, sample t: the constructor's layout) for several inputs.
        """
        self._fit_inputs(nu, T)
        out = {}
        for name, a in zip(BOUNDS, self._arrays):
            full = _full(a, T, nu, -np.inf if name == "u_min" else np.inf)
            out[name] = full[0] if nu == 1 else full
        return out

    def output_arrays(self, T: int, ny: int = 1) -> dict:
        """The output limits over t = 1..T (absent ones as -inf or inf), for Python-side references.

        Parameters
        ----------
        T : int
            The batch length.
        ny : int, optional
            The outputs (1: SISO).

        Returns
        -------
        dict
            ``y_min``, ``y_max``: arrays of T values (entry t-1 for sample t; SISO), or (ny, T)
            arrays for several outputs.
        """
        self._fit_outputs(ny, T)
        self._check_outputs(T, ny)
        out = {}
        for name, a in zip(OUTPUT_BOUNDS, self._outputs):
            full = _full(a, T, ny, -np.inf if name == "y_min" else np.inf)
            out[name] = full[0] if ny == 1 else full
        return out


def _first(a: np.ndarray | None, samples: int, nu: int) -> np.ndarray | None:
    """A bound over the first samples: one value, or one per input, as it is; one per sample cut to them."""
    return a if a is None or _layout(a, nu) in ("all", "input") else a[..., :samples]


def _at(a: np.ndarray, t: int, nu: int) -> str:
    """The bound's value(s) at sample t, as a message shows them: one value (SISO), or one per input."""
    samples = t + 1 if _layout(a, nu) in ("all", "input") else a.shape[-1]
    at = _full(a, samples, nu, np.nan)[:, min(t, samples - 1)]
    return repr(float(at[0])) if nu == 1 else repr([float(x) for x in at])


def _show(a: np.ndarray) -> str:
    if a.size == 1:
        return f"{a.reshape(-1)[0]:g}"
    return f"<{a.size} values>" if a.ndim == 1 else f"<{a.shape[0]} x {a.shape[1]} values>"


@dataclass(frozen=True)
class Actuator:
    """A simulated actuator between the controller and the plant of :meth:`IPILC.run`.

    The plant gets the command rate-limited against the input it got at the previous sample (0 at
    t = 0), then saturated: ``u_a(t) = clip(clip(u(t), u_a(t-1) - du_max, u_a(t-1) + du_max), u_min,
    u_max)``. The controller does not know these limits (give it :class:`Constraints` for that).

    Parameters
    ----------
    u_min, u_max : float, optional
        Saturation (default none).
    du_max : float, optional
        Rate limit per sample, ``>= 0`` (default none).
    feedback : bool, optional
        Report the applied input to the controller (``Online.applied`` on a real plant): it then
        learns from what the plant got, not from its command (anti-windup). Default True.

    Examples
    --------
    >>> Actuator(u_min=-1.6, u_max=1.6)
    Actuator(u_min=-1.6, u_max=1.6, du_max=inf, feedback=True)
    """

    u_min: float = -np.inf
    u_max: float = np.inf
    du_max: float = np.inf
    feedback: bool = True

    def __post_init__(self) -> None:
        for name in ("u_min", "u_max", "du_max"):
            object.__setattr__(self, name, number(name, getattr(self, name)))
        if not isinstance(self.feedback, (bool, np.bool_)):
            raise TypeError(f"feedback must be a bool, got {self.feedback!r:.60}")
        core(self._as_core().check())

    def _as_core(self) -> _core.Actuator:
        return _core.Actuator(self.u_min, self.u_max, self.du_max, bool(self.feedback))
