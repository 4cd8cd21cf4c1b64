"""Input checks shared by every entry point: each failure is a ValueError naming the parameter."""

from __future__ import annotations

import numbers

import numpy as np


def real_array(name: str, x, what: str = "an array of numbers") -> np.ndarray:
    """x as a float array; ValueError naming `name` for anything else (text, ragged, complex)."""
    try:
        if np.iscomplexobj(x):
            raise TypeError
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {what}, got {x!r:.60}") from None


def number(name: str, x) -> float:
    """A real scalar (bools refused)."""
    if x is None or isinstance(x, (bool, str)) or np.ndim(x) != 0:
        raise ValueError(f"{name} must be a real number, got {x!r:.60}")
    return float(real_array(name, x, "a real number"))


def finite_vector(name: str, x, length: int | None = None) -> np.ndarray:
    """A non-empty 1-D float array with finite entries (of `length` entries, if given)."""
    v = real_array(name, x, "a sequence of numbers")
    if v.ndim != 1 or v.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence, got shape {v.shape}")
    if length is not None and v.size != length:
        raise ValueError(f"{name} must have {length} entries, got {v.size}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite, got {v}")
    return v


def integer(name: str, x, minimum: int) -> int:
    """An integer >= minimum (bools refused)."""
    if isinstance(x, bool) or not isinstance(x, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {x!r}")
    if x < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {x}")
    return int(x)


def weight(name: str, x, size: int) -> np.ndarray:
    """A weighting matrix: a positive scalar (that multiple of I) or a (size, size) SPD array.

    Returned exactly symmetric ((w + w')/2), so that the C++ core's tighter symmetry check agrees.
    """
    w = real_array(name, x, "a scalar or an array of numbers")
    if w.ndim == 0:
        w = float(w) * np.eye(size)
    if w.shape != (size, size):
        raise ValueError(f"{name} must be a scalar or a ({size}, {size}) array, got shape {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError(f"{name} must be finite")
    if not np.allclose(w, w.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(w).max())):
        raise ValueError(f"{name} must be symmetric")
    w = (w + w.T) / 2
    smallest = np.linalg.eigvalsh(w).min()
    if smallest <= 0:
        raise ValueError(f"{name} must be positive definite (smallest eigenvalue {smallest:.3g})")
    return np.ascontiguousarray(w)


def array_shape(name: str, x, shape: tuple) -> np.ndarray:
    """A finite float array of exactly this shape."""
    v = real_array(name, x)
    if v.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite")
    return np.ascontiguousarray(v)
