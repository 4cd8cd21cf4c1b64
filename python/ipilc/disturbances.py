"""Disturbance models: seeded generators of an (iterations, T+1) array, row k-1 for iteration k,
column t for t = 0..T. The same seed gives the same array (numpy.random.default_rng).

Each array can enter a run in one of two places, and they are different physics:

- ``run(disturbance=w)``: an **equation error** (process or load disturbance), added to the plant
  equation ``A y = B u + w`` (eq. 1), so it reaches the output through 1/A: filtered and, for a
  slow plant, amplified. On the paper's case 2, white w of sigma 0.01 gives an output of standard
  deviation about 0.03 (sigma times the 2-norm of the impulse response of 1/A, 2.98).
- ``run(noise=w)``: **measurement noise**, what a sensor adds: the controller measures
  ``y + w``, the plant runs on unaffected.

eq27() is the paper's eq. (27) taken literally, which is rounding noise (conventions §7), an
equation error in the paper; the others are honest models beside it (conventions §7): white()
(the usual model of sensor noise, or of a fast load), sinusoid() with a random phase per batch (a
periodic load), and integrated() CARIMA noise w = e / (1 - q^-1) (a drifting load, the noise the
CARIMA model is built for: an equation error).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ._checks import integer, number

__all__ = ["eq27", "white", "sinusoid", "integrated", "MODELS"]


def _setup(iterations, T, seed):
    iterations = integer("iterations", iterations, 1)
    T = integer("T", T, 1)
    return iterations, T, np.random.default_rng(seed), np.arange(T + 1)


def _scale(name: str, x) -> float:
    x = number(name, x)
    if not (np.isfinite(x) and x >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {x}")
    return x


def eq27(iterations: int, T: int, *, seed, amplitude: float = 3e12) -> np.ndarray:
    """Eq. (27) literally: w(t, k) = 3e12 sin(ceil(8 rand(k)) pi t), one uniform draw per iteration.

    For integer t, sin(j pi t) is zero but for the rounding of j*pi*t in double precision, so this
    is rounding noise (conventions §7): deterministic given j, growing roughly with t, of peak about
    0.1 to 0.9 over t <= 100 depending on j = 1..8. Reproduced for the paper's Fig. 6 only.

    Parameters
    ----------
    iterations : int
        Number of batches (rows).
    T : int
        The last sample of a batch (T + 1 columns).
    seed : int or numpy.random.Generator
        The seed of ``numpy.random.default_rng``: the same seed gives the same array.
    amplitude : float, optional
        The factor in front (3e12 in the paper).

    Returns
    -------
    ndarray, shape (iterations, T+1)
    """
    iterations, T, rng, t = _setup(iterations, T, seed)
    amplitude = _scale("amplitude", amplitude)
    j = np.ceil(8.0 * rng.random(iterations))  # ceil(8 rand(k)), k = 1..iterations
    return amplitude * np.sin(j[:, None] * np.pi * t[None, :])


def white(iterations: int, T: int, *, seed, sigma: float = 0.1) -> np.ndarray:
    """Gaussian white noise, ``w(t, k) ~ N(0, sigma^2)``, independent over t and k (conventions §7).

    Parameters
    ----------
    iterations : int
        Number of batches (rows).
    T : int
        The last sample of a batch (T + 1 columns).
    seed : int or numpy.random.Generator
        The seed of ``numpy.random.default_rng``: the same seed gives the same array.
    sigma : float, optional
        The standard deviation, >= 0.

    Returns
    -------
    ndarray, shape (iterations, T+1)

    Examples
    --------
    >>> white(2, 10, seed=0).shape
    (2, 11)
    """
    iterations, T, rng, _ = _setup(iterations, T, seed)
    return _scale("sigma", sigma) * rng.standard_normal((iterations, T + 1))


def sinusoid(iterations: int, T: int, *, seed, amplitude: float = 0.1, period: float = 25.0) -> np.ndarray:
    """``w(t, k) = amplitude sin(2 pi t / period + phi_k)``, ``phi_k ~ U[0, 2 pi)`` drawn per batch.

    A periodic disturbance that ILC cannot learn away, because its phase changes from batch to
    batch (conventions §7).

    Parameters
    ----------
    iterations : int
        Number of batches (rows).
    T : int
        The last sample of a batch (T + 1 columns).
    seed : int or numpy.random.Generator
        The seed of ``numpy.random.default_rng``: the same seed gives the same array.
    amplitude : float, optional
        >= 0.
    period : float, optional
        In samples, > 0.

    Returns
    -------
    ndarray, shape (iterations, T+1)
    """
    iterations, T, rng, t = _setup(iterations, T, seed)
    if not (np.isfinite(number("period", period)) and period > 0):
        raise ValueError(f"period must be a positive number of samples, got {period}")
    phase = rng.uniform(0.0, 2.0 * np.pi, iterations)
    return _scale("amplitude", amplitude) * np.sin(2.0 * np.pi * t[None, :] / period + phase[:, None])


def integrated(iterations: int, T: int, *, seed, sigma: float = 0.02) -> np.ndarray:
    """Integrated (CARIMA) noise ``w = e / (1 - q^-1)`` within each batch (conventions §7).

    ``w(t, k) = w(t-1, k) + e(t, k)``, ``e ~ N(0, sigma^2)``, from rest (``w(-1, k) = 0``) in every
    batch.

    Parameters
    ----------
    iterations : int
        Number of batches (rows).
    T : int
        The last sample of a batch (T + 1 columns).
    seed : int or numpy.random.Generator
        The seed of ``numpy.random.default_rng``: the same seed gives the same array.
    sigma : float, optional
        The standard deviation of e, >= 0.

    Returns
    -------
    ndarray, shape (iterations, T+1)
    """
    iterations, T, rng, _ = _setup(iterations, T, seed)
    return np.cumsum(_scale("sigma", sigma) * rng.standard_normal((iterations, T + 1)), axis=1)


MODELS: dict[str, Callable[..., np.ndarray]] = {
    "eq27": eq27,
    "white": white,
    "sinusoid": sinusoid,
    "integrated": integrated,
}
