"""Actuator limits: the bounds of the constrained IPILC step, and a simulated actuator (conventions §10)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _core
from ._checks import core, first_failing, number, real_array

BOUNDS = ("u_min", "u_max", "du_max", "v_max")


def _bound(name: str, x) -> np.ndarray | None:
    """None, or the bound as a 1-D float array: 1 value (every sample) or one per sample."""
    if x is None:
        return None
    v = real_array(name, x, "a real number or a sequence of them")
    if v.ndim > 1 or v.size == 0:
        raise ValueError(f"{name} must be a scalar or a 1-D array of one value per sample, got shape {v.shape}")
    return np.ascontiguousarray(v.reshape(-1))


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

    Parameters
    ----------
    u_min, u_max : float or array_like, optional
        The input's range, ``u_min <= u_max`` at every sample.
    du_max : float or array_like, optional
        The largest change of the input from one sample to the next, ``>= 0``.
    v_max : float or array_like, optional
        The largest change of the input from one batch to the next, ``>= 0``.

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
    _arrays: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        arrays = tuple(_bound(name, getattr(self, name)) for name in BOUNDS)
        object.__setattr__(self, "_arrays", arrays)
        sizes = {a.size for a in arrays if a is not None and a.size > 1}
        if len(sizes) <= 1:  # the values' rules are the core's; a length other than T is found by for_task
            self._check(sizes.pop() if sizes else 1)

    def __repr__(self) -> str:
        given = [f"{n}={_show(a)}" for n, a in zip(BOUNDS, self._arrays) if a is not None]
        return f"Constraints({', '.join(given)})"

    def any(self) -> bool:
        """Whether any bound is given."""
        return any(a is not None for a in self._arrays)

    def for_task(self, T: int) -> tuple:
        """The four bounds for a batch of T samples (None, 1 or T values), checked by the core.

        Parameters
        ----------
        T : int
            The batch length.

        Returns
        -------
        tuple of (ndarray or None)
            u_min, u_max, du_max, v_max.

        Raises
        ------
        ValueError
            If an array bound does not have T values (naming it), or the core's rules fail.
        """
        for name, a in zip(BOUNDS, self._arrays):
            if a is not None and a.size not in (1, T):
                raise ValueError(
                    f"{name} must be a scalar or have T = {T} values (one per sample t = 0..T-1), got {a.size}"
                )
        self._check(T)
        return self._arrays

    def _as_core(self, samples: int | None = None) -> _core.Constraints:
        """The core's bounds; with `samples`, those of the first samples only (scalars kept)."""
        arrays = self._arrays if samples is None else tuple(_first(a, samples) for a in self._arrays)
        return _core.Constraints(**dict(zip(BOUNDS, arrays)))

    def _check(self, T: int) -> None:
        """The core's rules on the bounds over T samples; a broken one names the first sample and its values."""
        status = self._as_core().check(T)
        if status == _core.Status.ok:
            return
        detail = ""
        if status != _core.Status.bound_length:
            t = first_failing(lambda p: self._as_core(p).check(p) != _core.Status.ok, T) if T > 1 else 0
            values = ", ".join(
                f"{n} = {float(a[min(t, a.size - 1)])!r}" for n, a in zip(BOUNDS, self._arrays) if a is not None
            )
            detail = f"first at sample t = {t}: {values}"
        core(status, detail)

    def arrays(self, T: int) -> dict:
        """Every bound over t = 0..T-1 (absent ones as -inf or inf), for Python-side references.

        Parameters
        ----------
        T : int
            The batch length.

        Returns
        -------
        dict
            ``u_min``, ``u_max``, ``du_max``, ``v_max``: arrays of T values.
        """
        fill = {"u_min": -np.inf, "u_max": np.inf, "du_max": np.inf, "v_max": np.inf}
        out = {}
        for name, a in zip(BOUNDS, self.for_task(T)):
            out[name] = np.full(T, fill[name]) if a is None else np.broadcast_to(a, (T,)).astype(float)
        return out


def _first(a: np.ndarray | None, samples: int) -> np.ndarray | None:
    """A bound over the first samples: a scalar as it is, an array cut to them."""
    return a if a is None or a.size == 1 else a[:samples]


def _show(a: np.ndarray) -> str:
    return f"{a[0]:g}" if a.size == 1 else f"<{a.size} values>"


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
