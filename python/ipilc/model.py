"""The CARIMA model (eqs. 1-3) and the point-to-point task (eq. 4): constant descriptions."""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from . import _core
from ._checks import core, integer, real_array, vector


class Carima:
    """A(q^-1) y = B(q^-1) u + w with A = 1 + a1 q^-1 + .. + an q^-n, B = b1 q^-1 + .. + bm q^-m.

    `a = [a1..an]` (the leading 1 is implied), `b = [b1..bm]` (may start with zeros for extra dead
    time, but not be all zero).
    """

    def __init__(self, a, b):
        self.a = vector("a", a)
        self.b = vector("b", b)
        if self.a.size == 0 or self.b.size == 0:
            raise ValueError(f"a and b must be non-empty (n, m >= 1), got {self.a.size} and {self.b.size} entries")
        core(_core.check_model(self.a, self.b))
        self.a.setflags(write=False)
        self.b.setflags(write=False)

    @property
    def n(self) -> int:
        return self.a.size

    @property
    def m(self) -> int:
        return self.b.size

    @property
    def delay(self) -> int:
        """Extra input delay: the leading zeros of b, so that g_1..g_delay = 0."""
        return int(np.argmax(self.b != 0))

    def markov(self, count: int) -> np.ndarray:
        """g_1..g_count: the unit-pulse response of B/A (g_1 = b1), by the plant recursion."""
        u = np.zeros(count)
        u[0] = 1.0
        return self.simulate(u)[1:]  # y(1..count)

    def simulate(self, u, w=None) -> np.ndarray:
        """y(0..T) of one batch from rest for the inputs u(0..T-1) and the disturbance w(0..T)."""
        u = np.asarray(u, dtype=float)
        A = np.r_[1.0, self.a]
        Bu = lfilter(np.r_[0.0, self.b], [1.0], np.r_[u, 0.0])  # sum_j b_j u(t-j), t = 0..T
        return lfilter([1.0], A, Bu if w is None else Bu + np.asarray(w, dtype=float))

    def __repr__(self) -> str:
        return f"Carima(a={self.a.tolist()}, b={self.b.tolist()})"


class PointToPoint:
    """Critical times 1 <= t_1 < .. < t_s <= T with targets y_r(t_i), over a batch t = 0..T."""

    def __init__(self, times, values, T):
        self.T = integer("T", T)
        t = vector("times", times)
        raw = np.asarray(times)
        if t.size == 0:
            raise ValueError("times must be a non-empty 1-D sequence (s >= 1)")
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
        return self.times.size

    def error(self, y) -> np.ndarray:
        """E_p of eq. (25) for outputs y (..., T+1): the sum of squared point errors."""
        y = np.asarray(y, dtype=float)
        return np.sum((self.values - y[..., self.times]) ** 2, axis=-1)

    def __repr__(self) -> str:
        return f"PointToPoint(times={self.times.tolist()}, values={self.values.tolist()}, T={self.T})"
