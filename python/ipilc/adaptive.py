"""Adaptive IPILC: the model learns between batches, by recursive least squares on the increments
of eq. (11), in the C++ core (ipilc::Adaptive, cpp/include/ipilc/adaptive.hpp)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _core
from ._checks import core, number
from .model import Carima

__all__ = ["RLS"]


@dataclass(frozen=True)
class RLS:
    """Recursive least squares on the iteration increments, for ``run(..., adapt=RLS())`` and
    ``online(..., adapt=RLS())``.

    During batch k every measured sample t gives one equation of eq. (11),
    ``dy(t) = -a1 dy(t-1) - .. - an dy(t-n) + b1 v(t-1) + .. + bm v(t-m)`` (the increments from
    batch k-1, zero before t = 0), which updates the estimate ``theta = [a; b]`` and its covariance
    ``P``; a disturbance that repeats every batch cancels in it. At the end of the batch:

    - if the batch carried no information (``sum phi' P phi < min_information``: no excitation,
      as once the run has converged), its updates are undone and the model is kept; so they are
      when a measurement was lost in it or in the batch before (its increments then span two
      batches);
    - else ``P /= forgetting`` (only while the trace of P stays within that of P(0): no windup),
      and the estimate becomes the model of the next batch, its gains computed as at setup,
      unless they cannot be formed (the previous model is kept, counted).

    Under measurement noise the estimate is biased (the noise is in the regressors ``dy`` too: an
    errors-in-variables problem); noise-free it converges to the plant up to the pull of the
    prior, proportional to ``1 / initial_covariance``.

    Parameters
    ----------
    forgetting : float, optional
        In (0, 1]: 1 (default) keeps all batches; lower weighs the older ones down, per batch.
    initial_covariance : float, optional
        ``P`` at the start, that multiple of the identity (default 1e4): how little the initial
        model is trusted.
    min_information : float, optional
        The excitation below which a batch is not learnt from (default 1e-9).

    Raises
    ------
    ValueError
        With the core's message, if a value is outside its range.
    """

    forgetting: float = _core.defaults["forgetting"]  # the defaults are the core's (ipilc::Defaults)
    initial_covariance: float = _core.defaults["initial_covariance"]
    min_information: float = _core.defaults["min_information"]

    def _as_core(self) -> _core.RlsSettings:
        return _core.RlsSettings(self.forgetting, self.initial_covariance, self.min_information)

    def __post_init__(self):
        values = [number(name, getattr(self, name)) for name in ("forgetting", "initial_covariance", "min_information")]
        core(_core.RlsSettings(*values).check(), f"got {self!r}")
        for name, v in zip(("forgetting", "initial_covariance", "min_information"), values):
            object.__setattr__(self, name, v)


def estimated_model(design: Carima, theta) -> Carima:
    """The Carima of an estimate of the design's orders: theta = [a1..an, b1..bm] (SISO), or the
    stacked blocks (a (n ny, ny), b (m ny, nu)) as the core keeps a multivariable model."""
    if not design.is_siso:
        a, b = (np.asarray(x, dtype=float) for x in theta)
        ny, nu = design.ny, design.nu
        return Carima(a.reshape(-1, ny, ny), b.reshape(-1, ny, nu), dt=design.dt)
    n = design.n
    return Carima.from_polynomials(np.r_[1.0, theta[:n]], np.r_[0.0, theta[n:]], dt=design.dt)
