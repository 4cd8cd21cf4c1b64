"""The CARIMA model (eqs. 1-3) and the point-to-point task (eq. 4): constant descriptions."""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from . import _core
from ._checks import core, integer, real_array, vector


class Carima:
    """The CARIMA model ``A(q^-1) y = B(q^-1) u + w`` of eqs. (1)-(3).

    ``A = 1 + a1 q^-1 + ... + an q^-n`` and ``B = b1 q^-1 + ... + bm q^-m``: B starts at ``q^-1``,
    so the input reaches the output one sample later (docs/conventions.md §1).

    Parameters
    ----------
    a : array_like, shape (n,)
        ``a1..an``; the leading 1 of A is implied and is not passed.
    b : array_like, shape (m,)
        ``b1..bm``; leading zeros are extra input dead time, but b must not be all zero.

    Raises
    ------
    TypeError
        If a or b holds anything but real numbers.
    ValueError
        If a or b is not 1-D (a shape), or, with the core's message, is empty, has a non-finite
        entry, or b is all zero.

    Examples
    --------
    >>> model = Carima(a=[-1.5, 0.7], b=[1.0, 0.5])
    >>> model.markov(3)
    array([1. , 2. , 2.3])
    """

    def __init__(self, a, b):
        self.a = vector("a", a)
        self.b = vector("b", b)
        core(_core.check_model(self.a, self.b))
        self.a.setflags(write=False)
        self.b.setflags(write=False)

    @property
    def n(self) -> int:
        """The order of A."""
        return self.a.size

    @property
    def m(self) -> int:
        """The order of B."""
        return self.b.size

    @property
    def delay(self) -> int:
        """Extra input delay: the leading zeros of b, so that ``g_1..g_delay = 0``."""
        return int(np.argmax(self.b != 0))

    def markov(self, count: int) -> np.ndarray:
        """The Markov parameters ``g_1..g_count`` of B/A (``g_1 = b1``), the columns of G of eq. (18).

        Parameters
        ----------
        count : int
            How many.

        Returns
        -------
        ndarray, shape (count,)
            The response ``y(1..count)`` to a unit pulse ``u(0) = 1``, by the plant recursion.
        """
        u = np.zeros(count)
        u[0] = 1.0
        return self.simulate(u)[1:]  # y(1..count)

    def simulate(self, u, w=None) -> np.ndarray:
        """One batch of the plant from rest: ``y(0..T)`` for the inputs ``u(0..T-1)``.

        Parameters
        ----------
        u : array_like, shape (T,)
            The inputs ``u(0..T-1)``.
        w : array_like, shape (T+1,), optional
            The disturbance ``w(0..T)`` of eq. (1); default zero.

        Returns
        -------
        ndarray, shape (T+1,)
            The outputs ``y(0..T)``.

        Examples
        --------
        >>> Carima([-0.5], [1.0]).simulate([1.0, 0.0, 0.0])
        array([0.  , 1.  , 0.5 , 0.25])
        """
        u = np.asarray(u, dtype=float)
        A = np.r_[1.0, self.a]
        Bu = lfilter(np.r_[0.0, self.b], [1.0], np.r_[u, 0.0])  # sum_j b_j u(t-j), t = 0..T
        return lfilter([1.0], A, Bu if w is None else Bu + np.asarray(w, dtype=float))

    def __repr__(self) -> str:
        return f"Carima(a={self.a.tolist()}, b={self.b.tolist()})"


class PointToPoint:
    """The point-to-point task of eq. (4): critical times with their targets, over a batch ``t = 0..T``.

    Parameters
    ----------
    times : array_like of int, shape (s,)
        Critical times ``1 <= t_1 < ... < t_s <= T``.
    values : array_like, shape (s,)
        Targets ``y_r(t_i)``: finite, and small enough that E_p cannot overflow (docs/conventions.md).
    T : int
        The last sample of a batch (``T + 1`` outputs, ``T`` inputs), ``1 <= T <= 2147483646``.

    Raises
    ------
    TypeError
        If times, values or T are not numbers (bools, text and dates are refused).
    ValueError
        If the times are not strictly increasing integers inside 1..T, a target is not finite or
        too large, or T is out of range: the core's message (with what it needs, for a huge T).

    Examples
    --------
    >>> task = PointToPoint(times=[32, 40, 65, 92], values=[6, 8, -5, 9], T=100)
    >>> task.s
    4
    """

    def __init__(self, times, values, T):
        self.T = integer("T", T)
        t = vector("times", times)
        raw = np.asarray(times)
        # Integers only, as int64 without wrapping (1e300 or 2**63 would wrap): anything that is
        # not a whole number inside the core's int range is marked 0, which the core refuses.
        whole = np.isfinite(t) & (t == np.round(t)) & (np.abs(t) <= _core.max_T + 1)
        if raw.dtype.kind in "iu":  # exact, whatever float64 rounds them to
            whole &= (raw >= -(_core.max_T + 1)) & (raw <= _core.max_T + 1)
        self.times = np.where(whole, t, 0).astype(np.int64)
        self.values = vector("values", values)
        if self.values.size != t.size:
            raise ValueError(f"values must have one entry per time: {t.size} times, {self.values.size} values")
        T_core = self.T if abs(self.T) <= _core.max_T + 1 else _core.max_T + 1
        core(_core.check_task(self.times, self.values, T_core),
             f"got times {np.asarray(times).tolist()!r:.80}, T = {self.T}"
             + (f" (a batch of T samples needs {24 * (self.T + 1):.3g} bytes for y, u and r)" if self.T > _core.max_T
                else ""))
        self.times.setflags(write=False)
        self.values.setflags(write=False)

    @property
    def s(self) -> int:
        """The number of critical times."""
        return self.times.size

    def error(self, y) -> np.ndarray:
        """``E_p`` of eq. (25): the sum of squared errors at the critical times.

        Parameters
        ----------
        y : array_like, shape (..., T+1)
            Outputs of one or more batches.

        Returns
        -------
        ndarray, shape (...)
            ``sum_i (y_r(t_i) - y(t_i))^2`` for each batch.
        """
        y = np.asarray(y, dtype=float)
        return np.sum((self.values - y[..., self.times]) ** 2, axis=-1)

    def __repr__(self) -> str:
        return f"PointToPoint(times={self.times.tolist()}, values={self.values.tolist()}, T={self.T})"
