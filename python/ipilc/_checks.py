"""Input checks shared by every entry point: each failure is a ValueError naming the parameter."""

from __future__ import annotations

import numbers

import numpy as np


def finite_vector(name: str, x, length: int | None = None) -> np.ndarray:
    """A non-empty 1-D float array with finite entries (of `length` entries, if given)."""
    try:
        v = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of numbers") from None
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
    """A weighting matrix: a positive scalar (that multiple of I) or a (size, size) SPD array."""
    w = np.asarray(x, dtype=float)
    if w.ndim == 0:
        w = float(w) * np.eye(size)
    if w.shape != (size, size):
        raise ValueError(f"{name} must be a scalar or a ({size}, {size}) array, got shape {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError(f"{name} must be finite")
    if not np.allclose(w, w.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(w).max())):
        raise ValueError(f"{name} must be symmetric")
    if np.linalg.eigvalsh(w).min() <= 0:
        raise ValueError(f"{name} must be positive definite (smallest eigenvalue {np.linalg.eigvalsh(w).min():.3g})")
    return np.ascontiguousarray(w)


def array_shape(name: str, x, shape: tuple) -> np.ndarray:
    """A finite float array of exactly this shape."""
    try:
        v = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers") from None
    if v.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite")
    return np.ascontiguousarray(v)
