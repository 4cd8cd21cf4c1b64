"""Lifted-model point-to-point ILC baselines (conventions §5), to compare IPILC against.

One batch from rest is lifted to `y(1..T) = G u(0..T-1)`, G the lower-triangular Toeplitz matrix
of the Markov parameters g_1, g_2, ... of B/A. The task needs only the rows t_1..t_s of G:
`G_p = Phi G`, and the point error of iteration k is `e_k = y_r - Phi y_k`. Iteration 0 is
`u_0 = 0`, `e_0 = y_r`; iteration k >= 1 applies `u_k = u_{k-1} + L e_{k-1}` to the plant.

- GradientP2P (Freeman et al. 2011): `L = beta G_p'`, default `beta = 1 / ||G_p||_2^2`.
- NormOptimalP2P (Freeman & Tan 2013, without constraints): `L = R^-1 G_p' (Q^-1 + G_p R^-1 G_p')^-1`,
  an s x s solve.

By default only the s rows of G are formed (`lifted="rows"`); `lifted="full"` forms all of G with
lifted_matrix() first, for the cost comparison. For an unstable plant the entries of G grow like
``|pole|^t`` (case 1: g_t ~ 2^(t/2), infinite in double precision from g_2049 on): any infinite or NaN
entry, gain or output raises LiftedOverflowError instead of being returned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve, toeplitz

from ._checks import integer, number, positive_definite, weight
from .controller import check_batches, kept_iterations
from .model import Carima, PointToPoint
from .results import BatchResult

__all__ = ["GradientP2P", "NormOptimalP2P", "LiftedResult", "LiftedMatrixError", "LiftedOverflowError",
           "LiftedTooLargeError", "lifted_matrix", "point_rows"]
MAX_LIFTED_BYTES = 512 * 2**20  # default cap on the full T x T lifted matrix (float64): T <= 8192
LIFTED = ("rows", "full")


class LiftedMatrixError(ValueError):
    """A lifted-model computation that cannot be done: base of the two errors below."""


class LiftedOverflowError(LiftedMatrixError, OverflowError):
    """An entry of the lifted matrix, of a gain formed from it, or of a plant output is inf or NaN."""


class LiftedTooLargeError(LiftedMatrixError, MemoryError):
    """The full T x T lifted matrix would exceed the memory cap; it is not formed."""


@dataclass(frozen=True, repr=False)
class LiftedResult(BatchResult):
    """What a baseline's run returns (a :class:`ipilc.BatchResult`), with the point errors.

    Attributes
    ----------
    point_errors : ndarray, shape (iterations, s)
        ``e_k = y_r - y_k(t_i)`` at each critical time.
    """

    point_errors: np.ndarray


def _require_finite(x: np.ndarray, what: str, hint: str) -> np.ndarray:
    if not np.all(np.isfinite(x)):
        bad = np.argwhere(~np.isfinite(x))[0]
        raise LiftedOverflowError(f"{what} is not finite (first at index {tuple(int(i) for i in bad)}): {hint}")
    return x


def _markov(model: Carima, count: int) -> np.ndarray:
    g = model.markov(count)  # lfilter: overflow gives inf/NaN silently
    if not np.all(np.isfinite(g)):
        t = int(np.argmax(~np.isfinite(g))) + 1
        raise LiftedOverflowError(f"Markov parameter g_{t} of the lifted matrix is not finite (|g_{t - 1}| = "
                                  f"{abs(g[t - 2]) if t > 1 else 0.0:.3g}): the plant is unstable and g_t "
                                  f"exceeds the double range before t = {count}; a lifted model cannot "
                                  "represent this batch")
    return g


def lifted_matrix(model: Carima, T: int, max_bytes: int = MAX_LIFTED_BYTES) -> np.ndarray:
    """The full lifted matrix G: ``y(1..T) = G u(0..T-1)``, ``G[i, j] = g_{i-j+1}`` for i >= j.

    Parameters
    ----------
    model : Carima
        The model whose Markov parameters fill G.
    T : int
        The batch length.
    max_bytes : int, optional
        Refuse (LiftedTooLargeError, without allocating) when the ``8 T^2`` bytes exceed this.

    Returns
    -------
    ndarray, shape (T, T)

    Raises
    ------
    LiftedTooLargeError
        Above max_bytes.
    LiftedOverflowError
        When an entry overflows (an unstable model over a long batch).
    """
    if not isinstance(model, Carima):
        raise TypeError(f"model must be an ipilc.Carima, got {type(model).__name__}")
    T = integer("T", T, 1)
    max_bytes = integer("max_bytes", max_bytes, 0)
    need = 8 * T * T
    if need > max_bytes:
        raise LiftedTooLargeError(f"the full lifted matrix for T = {T} needs {need / 2**20:.4g} MiB "
                                  f"(8 T^2 bytes), above the cap of {max_bytes / 2**20:.4g} MiB; "
                                  "use the point rows (lifted='rows') or raise max_bytes")
    g = _markov(model, T)
    return toeplitz(g, np.zeros(T))


def point_rows(model: Carima, task: PointToPoint, lifted: str = "rows",
               max_bytes: int = MAX_LIFTED_BYTES) -> np.ndarray:
    """``G_p = Phi G``: the rows ``t_1..t_s`` of the lifted matrix, ``y(t_i) = G_p[i] . u(0..T-1)``.

    Parameters
    ----------
    model : Carima
        The model.
    task : PointToPoint
        The critical times.
    lifted : {'rows', 'full'}, optional
        'rows' forms them from ``g_1..g_{t_s}`` only; 'full' forms all of G first (the cost
        comparison).
    max_bytes : int, optional
        The cap of :func:`lifted_matrix` for 'full'.

    Returns
    -------
    ndarray, shape (s, T)
    """
    if lifted not in LIFTED:
        raise ValueError(f"lifted must be one of {LIFTED}, got {lifted!r}")
    if lifted == "full":
        return lifted_matrix(model, task.T, max_bytes)[task.times - 1].copy()
    g = _markov(model, int(task.times[-1]))
    lag = task.times[:, None] - 1 - np.arange(task.T)[None, :]  # G_p[i, j] = g_{t_i - j} for j < t_i
    return np.where(lag >= 0, g[np.clip(lag, 0, None)], 0.0)


def _gram(Gp: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore", invalid="ignore"):
        P = Gp @ Gp.T
    return _require_finite(P, "G_p G_p' (s x s)", "the lifted rows are too large to square in double "
                           "precision (unstable plant, late critical points); the lifted gain cannot be formed")


class _LiftedP2P:
    """Shared run loop: u_k = u_{k-1} + L e_{k-1} against the plant (conventions §5)."""

    def __init__(self, model: Carima, lifted: str, max_bytes: int):
        if not isinstance(model, Carima):
            raise TypeError(f"model must be an ipilc.Carima, got {type(model).__name__}")
        if lifted not in LIFTED:
            raise ValueError(f"lifted must be one of {LIFTED}, got {lifted!r}")
        self.model = model
        self.lifted = lifted
        self.max_bytes = integer("max_bytes", max_bytes, 0)

    def gain(self, task: PointToPoint) -> np.ndarray:
        """The learning gain L of ``u_k = u_{k-1} + L e_{k-1}`` for this task.

        Parameters
        ----------
        task : PointToPoint
            The critical times.

        Returns
        -------
        ndarray, shape (T, s)
        """
        raise NotImplementedError

    def _params(self) -> str:
        return ""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.model!r}{self._params()}, lifted={self.lifted!r})"

    def run(self, task: PointToPoint, iterations: int, plant: Carima | None = None, disturbance=None,
            keep: str = "all") -> LiftedResult:
        """Run batches k = 1..iterations of the lifted law against a simulated plant.

        Parameters
        ----------
        task : PointToPoint
            The critical times and targets.
        iterations : int
            Number of batches, >= 1.
        plant : Carima, optional
            The simulated plant; default: the model.
        disturbance : array_like, shape (iterations, T+1), optional
            ``w(t,k)`` added to the plant equation (eq. 1).
        keep : {'all', 'last'}, optional
            Keep y and u of every batch, or of the last only.

        Returns
        -------
        LiftedResult

        Raises
        ------
        LiftedOverflowError
            When a gain, an input or an output overflows.
        """
        iterations, plant, w = check_batches(self.model, task, iterations, plant, disturbance, keep)
        L = self.gain(task)
        kept = iterations if keep == "all" else 1
        Y, U = np.zeros((kept, task.T + 1)), np.zeros((kept, task.T))
        E = np.zeros((iterations, task.s))
        u, e = np.zeros(task.T), task.values.copy()  # iteration 0: u_0 = 0, e_0 = y_r
        for k in range(iterations):
            with np.errstate(over="ignore", invalid="ignore"):
                u = u + L @ e
                y = plant.simulate(u, None if w is None else w[k])
            _require_finite(u, f"input u of iteration {k + 1}", "the lifted update overflowed")
            _require_finite(y, f"plant output y(0..{task.T}) of iteration {k + 1}",
                            "an unstable plant run without feedback overflows the double range within the batch")
            e = task.values - y[task.times]
            E[k] = e
            if keep == "all" or k == iterations - 1:
                Y[min(k, kept - 1)], U[min(k, kept - 1)] = y, u
        return LiftedResult(errors=np.sum(E**2, axis=1), y=Y, u=U, k=kept_iterations(iterations, keep), task=task,
                            point_errors=E)


class GradientP2P(_LiftedP2P):
    """Gradient point-to-point ILC (Freeman et al. 2011): ``L = beta G_p'`` (docs/conventions.md §5).

    Parameters
    ----------
    model : Carima
        The model the lifted matrix is formed from.
    beta : float, optional
        The step size; default ``1 / ||G_p||_2^2``.
    lifted : {'rows', 'full'}, optional
        See :func:`point_rows`.
    max_bytes : int, optional
        See :func:`lifted_matrix`.

    Examples
    --------
    >>> case = paper_case("stable")
    >>> res = GradientP2P(case.model).run(case.task, 3)
    >>> bool(res.errors[2] < res.errors[0])
    True
    """

    def __init__(self, model: Carima, beta: float | None = None, *, lifted: str = "rows",
                 max_bytes: int = MAX_LIFTED_BYTES):
        super().__init__(model, lifted, max_bytes)
        if beta is not None and not (np.isfinite(number("beta", beta)) and beta > 0):
            raise ValueError(f"beta must be a positive finite number or None, got {beta}")
        self.beta = None if beta is None else float(beta)

    def _params(self) -> str:
        return f", beta={self.beta}"

    def step_size(self, Gp: np.ndarray) -> float:
        """beta: the given one, or ``1 / ||G_p||_2^2`` (the largest eigenvalue of ``G_p G_p'``).

        Parameters
        ----------
        Gp : ndarray, shape (s, T)
            The point rows of the lifted matrix.

        Returns
        -------
        float
        """
        if self.beta is not None:
            return self.beta
        return 1.0 / float(np.linalg.eigvalsh(_gram(Gp))[-1])

    def gain(self, task: PointToPoint) -> np.ndarray:
        Gp = point_rows(self.model, task, self.lifted, self.max_bytes)
        return self.step_size(Gp) * Gp.T


class NormOptimalP2P(_LiftedP2P):
    """Norm-optimal point-to-point ILC (Freeman and Tan 2013, without constraints).

    ``u_k = argmin ||e_k||_Q^2 + ||u_k - u_{k-1}||_R^2``, so
    ``L = R^-1 G_p' (Q^-1 + G_p R^-1 G_p')^-1`` (docs/conventions.md §5).

    Parameters
    ----------
    model : Carima
        The model the lifted matrix is formed from.
    q : float or array_like, shape (s, s), optional
        Q: a positive scalar (that multiple of I) or a symmetric positive definite matrix.
    r : float, optional
        R = r I, r > 0.
    lifted : {'rows', 'full'}, optional
        See :func:`point_rows`.
    max_bytes : int, optional
        See :func:`lifted_matrix`.
    """

    def __init__(self, model: Carima, q=1.0, r: float = 1.0, *, lifted: str = "rows",
                 max_bytes: int = MAX_LIFTED_BYTES):
        super().__init__(model, lifted, max_bytes)
        if not (np.isfinite(number("r", r)) and r > 0):
            raise ValueError(f"r must be a positive finite scalar (R = r I), got {r}")
        q_arr = np.asarray(q, dtype=float)
        if q_arr.ndim == 0 and not (np.isfinite(q_arr) and q_arr > 0):
            raise ValueError(f"q must be a positive finite scalar or an SPD s x s matrix, got {q}")
        self.q = q
        self.r = float(r)

    def _params(self) -> str:
        q = f"{float(self.q):g}" if np.ndim(self.q) == 0 else f"<{np.shape(self.q)[0]}x{np.shape(self.q)[1]} array>"
        return f", q={q}, r={self.r:g}"

    def gain(self, task: PointToPoint) -> np.ndarray:
        Gp = point_rows(self.model, task, self.lifted, self.max_bytes)
        Q = positive_definite("q", weight("q", self.q, task.s))
        M = np.linalg.inv(Q) + _gram(Gp) / self.r  # Q^-1 + G_p R^-1 G_p' (s x s, SPD)
        return cho_solve(cho_factor(M), Gp).T / self.r  # R^-1 G_p' M^-1 (M symmetric)
