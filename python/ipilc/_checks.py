"""Coercion and type checks shared by every entry point; the rules on values belong to the C++ core.

Wrong types raise TypeError, wrong shapes ValueError (as NumPy does); every rule on a value (a
finite model, 1 <= M <= N, Q and S positive definite, critical times inside 1..T, lambda0 in
(-2, 0), magnitudes that cannot overflow E_p) is asked of the core (`_core.check_*`), and a
Status other than ok is raised by `core()` as a ValueError with the core's own message.
"""

from __future__ import annotations

import numbers

import numpy as np

from . import _core

NUMERIC_KINDS = "iuf"  # integer, unsigned, float: bool, complex, datetime, bytes, text, objects refused


def core(status, detail: str = "") -> None:
    """Raises the core's message for a Status other than ok (ValueError), with an optional detail."""
    if status != _core.Status.ok:
        raise ValueError(_core.message(status) + (f"; {detail}" if detail else ""))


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


def vector(name: str, x) -> np.ndarray:
    """A 1-D float array (its values are the core's to check)."""
    v = real_array(name, x, "a sequence of real numbers")
    if v.ndim != 1:
        raise ValueError(f"{name} must be a 1-D sequence, got shape {v.shape}")
    return np.ascontiguousarray(v)


def weight(name: str, x, size: int) -> np.ndarray:
    """A weighting matrix: a scalar (that multiple of I) or a (size, size) array.

    Made exactly symmetric ((w + w')/2) when it is symmetric to rounding (1e-12 relative), so that
    the core's tighter symmetry check accepts it; whether it is positive definite is the core's rule.
    A size outside the core's bounds gives an empty matrix of that many rows, which the core
    refuses with its message on horizons (and nothing large is allocated).
    """
    w = real_array(name, x, "a scalar or an array of real numbers")
    if size < 1 or size > _core.max_N:
        return np.zeros((max(size, 0), 0))
    if w.ndim == 0:
        w = np.diag(np.full(size, float(w)))
    if w.shape != (size, size):
        raise ValueError(f"{name} must be a scalar or a ({size}, {size}) array, got shape {w.shape}")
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
