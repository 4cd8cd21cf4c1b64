"""The CARIMA model (eqs. 1-3) and the point-to-point task (eq. 4): constant descriptions."""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from ._checks import finite_vector, integer, real_array


class Carima:
    """A(q^-1) y = B(q^-1) u + w with A = 1 + a1 q^-1 + .. + an q^-n, B = b1 q^-1 + .. + bm q^-m.

    `a = [a1..an]` (the leading 1 is implied), `b = [b1..bm]` (may start with zeros for extra dead
    time, but not be all zero).
    """

    def __init__(self, a, b):
        self.a = finite_vector("a", a)
        self.b = finite_vector("b", b)
        if not np.any(self.b != 0):
            raise ValueError("b must not be all zero: the input would never reach the output")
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
        self.T = integer("T", T, 1)
        t = real_array("times", times, "a sequence of integers")
        if t.ndim != 1 or t.size == 0:
            raise ValueError(f"times must be a non-empty 1-D sequence, got shape {t.shape}")
        if not np.all(np.isfinite(t)) or np.any(t != np.round(t)):
            raise ValueError(f"times must be integers, got {t.tolist()}")
        t = t.astype(np.int64)
        if np.any(np.diff(t) <= 0):
            raise ValueError(f"times must be strictly increasing, got {t.tolist()}")
        if t[0] < 1 or t[-1] > self.T:
            raise ValueError(f"times must lie in 1..T = 1..{self.T}, got {t.tolist()}")
        self.times = t
        self.values = finite_vector("values", values, length=t.size)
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
