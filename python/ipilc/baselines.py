"""Lifted-model point-to-point ILC baselines (conventions §5), to compare IPILC against.

One batch from rest is lifted to `y(1..T) = G u(0..T-1)`, G the lower-triangular Toeplitz matrix
of the Markov parameters g_1, g_2, ... of B/A. The task needs only the rows t_1..t_s of G:
`G_p = Phi G`, and the point error of iteration k is `e_k = y_r - Phi y_k`. Iteration 0 is
`u_0 = 0`, `e_0 = y_r`; iteration k >= 1 applies `u_k = u_{k-1} + L e_{k-1}` to the plant.

- GradientP2P (Freeman et al. 2011): `L = beta G_p'`, default `beta = 1 / ||G_p||_2^2`.
- NormOptimalP2P (Freeman & Tan 2013, without constraints): `L = R^-1 G_p' (Q^-1 + G_p R^-1 G_p')^-1`,
  an s x s solve.
- ConstrainedNormOptimalP2P (Freeman & Tan 2013 with actuator bounds; IterativeLearningControl2.jl's
  ConstrainedILC): the same cost, minimised over the whole batch as one QP per iteration subject to
  the bounds of an :class:`ipilc.Constraints` (amplitude, rate with `u(-1) = 0`, batch-to-batch
  increment), solved by OSQP through qpsolvers (``pip install ipilc[qp]``). The QP is sparse: with
  `d = u - u_{k-1}` and `z = G_p d` its Hessian is `blockdiag(r I_T, Q)`, its constraints the s dense
  rows `G_p d - z = 0` and the banded bound rows; a QP solver that finds no solution raises
  LiftedSolverError.

By default only the s rows of G are formed (`lifted="rows"`); `lifted="full"` forms all of G with
lifted_matrix() first, for the cost comparison. For an unstable plant the entries of G grow like
``|pole|^t`` (case 1: g_t ~ 2^(t/2), infinite in double precision from g_2049 on): any infinite or NaN
entry, gain or output raises LiftedOverflowError instead of being returned.

Multivariable models (ny outputs, nu inputs; docs/mimo.md): the signals are stacked time-major,
``y(1..T)`` as ``T ny`` values (index ``(t-1) ny + j``) and ``u(0..T-1)`` as ``T nu`` (index
``t nu + i``), and G is the block lower-triangular Toeplitz matrix of the Markov blocks
``g_1, g_2, ..`` (each ny x nu), block (i, j) = ``g_{i-j+1}``. The critical points are the (t, output)
pairs in the order of ``task.flat()``, one row of G and one entry of e each; the laws above are then
the same on these stacked vectors, and E_p sums over outputs and points. A run's y is
(iterations, T+1, ny) and u (iterations, T, nu). SISO is the case ny = nu = 1 with its own shapes
((T, T), y (iterations, T+1), u (iterations, T)). ConstrainedNormOptimalP2P bounds each input on its own.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.linalg import cho_factor, cho_solve, toeplitz

from ._checks import check_batches, integer, kept_iterations, number, positive_definite, same_outputs, timed, weight
from .constraints import Constraints
from .model import Carima, PointToPoint
from .results import BatchResult

__all__ = [
    "GradientP2P",
    "NormOptimalP2P",
    "ConstrainedNormOptimalP2P",
    "LiftedResult",
    "ConstrainedLiftedResult",
    "LiftedMatrixError",
    "LiftedOverflowError",
    "LiftedTooLargeError",
    "LiftedSolverError",
    "lifted_matrix",
    "point_rows",
]
MAX_LIFTED_BYTES = 512 * 2**20  # default cap on the full (T ny) x (T nu) lifted matrix (float64): SISO T <= 8192
LIFTED = ("rows", "full")


class LiftedMatrixError(ValueError):
    """A lifted-model computation that cannot be done: base of the three errors below."""


class LiftedOverflowError(LiftedMatrixError, OverflowError):
    """An entry of the lifted matrix, of a gain formed from it, or of a plant output is inf or NaN."""


class LiftedTooLargeError(LiftedMatrixError, MemoryError):
    """The full lifted matrix (T x T, MIMO (T ny) x (T nu)) would exceed the memory cap; it is not formed."""


class LiftedSolverError(LiftedMatrixError):
    """The QP solver of ConstrainedNormOptimalP2P found no solution for an iteration, or failed (its
    message names the iteration and the solver's status): bounds that admit no input, or a QP too badly
    scaled for the solver (an unstable plant) that stops at its iteration limit or fails to factorise."""


@dataclass(frozen=True, repr=False)
class LiftedResult(BatchResult):
    """What a baseline's run returns (a :class:`ipilc.BatchResult`), with the point errors.

    Attributes
    ----------
    point_errors : ndarray, shape (iterations, s)
        ``e_k = y_r - y_k(t_i)`` at each critical time (MIMO: at each (time, output) point, in the
        order of ``task.flat()``).
    """

    point_errors: np.ndarray


@dataclass(frozen=True, repr=False)
class ConstrainedLiftedResult(LiftedResult):
    """What :meth:`ConstrainedNormOptimalP2P.run` returns: a :class:`LiftedResult` with the QP solves.

    Attributes
    ----------
    solve_time : ndarray, shape (iterations,)
        Wall-clock seconds of each iteration's QP (building the solver's problem and solving it).
    status : tuple of str
        The solver's status of each iteration's QP (``'solved'`` for OSQP; any other raised).
    """

    solve_time: np.ndarray
    status: tuple


def _require_finite(x: np.ndarray, what: str, hint: str) -> np.ndarray:
    if not np.all(np.isfinite(x)):
        bad = np.argwhere(~np.isfinite(x))[0]
        raise LiftedOverflowError(f"{what} is not finite (first at index {tuple(int(i) for i in bad)}): {hint}")
    return x


def _markov(model: Carima, count: int) -> np.ndarray:
    """The Markov blocks g_1..g_count, shape (count, ny, nu) (SISO: (count, 1, 1), from lfilter)."""
    with np.errstate(over="ignore", invalid="ignore"):  # SISO's lfilter is silent; the MIMO recursion is not
        g = model.markov(count).reshape(count, model.ny, model.nu)
    bad = ~np.isfinite(g).reshape(count, -1).all(axis=1)
    if np.any(bad):
        t = int(np.argmax(bad)) + 1
        raise LiftedOverflowError(
            f"Markov parameter g_{t} of the lifted matrix is not finite (|g_{t - 1}| = "
            f"{np.abs(g[t - 2]).max() if t > 1 else 0.0:.3g}): the plant is unstable and g_t "
            f"exceeds the double range before t = {count}; a lifted model cannot "
            "represent this batch"
        )
    return g


def lifted_matrix(model: Carima, T: int, max_bytes: int = MAX_LIFTED_BYTES) -> np.ndarray:
    """The full lifted matrix G: ``y(1..T) = G u(0..T-1)``, ``G[i, j] = g_{i-j+1}`` for i >= j.

    MIMO: the signals stacked time-major, G's block (i, j) (ny x nu, 0-based) is ``g_{i-j+1}`` for
    i >= j: ``G[i ny + l, j nu + c] = g_{i-j+1}[l, c]``, the response of output l at ``t = i + 1`` to a
    unit pulse on input c at ``t = j``.

    Parameters
    ----------
    model : Carima
        The model whose Markov parameters fill G.
    T : int
        The batch length.
    max_bytes : int, optional
        Refuse (LiftedTooLargeError, without allocating) when the ``8 T^2`` bytes (MIMO
        ``8 T^2 ny nu``) exceed this.

    Returns
    -------
    ndarray, shape (T, T), MIMO (T ny, T nu)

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
    ny, nu = model.ny, model.nu
    need = 8 * T * T * ny * nu
    if need > max_bytes:
        size = "8 T^2 bytes" if model.is_siso else f"8 T^2 ny nu bytes, ny = {ny}, nu = {nu}"
        raise LiftedTooLargeError(
            f"the full lifted matrix for T = {T} needs {need / 2**20:.4g} MiB "
            f"({size}), above the cap of {max_bytes / 2**20:.4g} MiB; "
            "use the point rows (lifted='rows') or raise max_bytes"
        )
    g = _markov(model, T)
    if model.is_siso:  # the same values as the block loop below; toeplitz writes them without T Python steps
        return toeplitz(g[:, 0, 0], np.zeros(T))
    G = np.zeros((T, ny, T, nu))
    for lag in range(T):  # block diagonal i - j = lag holds g_{lag+1}
        i = np.arange(lag, T)
        G[i, :, i - lag, :] = g[lag]
    return G.reshape(T * ny, T * nu)


def point_rows(
    model: Carima, task: PointToPoint, lifted: str = "rows", max_bytes: int = MAX_LIFTED_BYTES
) -> np.ndarray:
    """``G_p = Phi G``: the rows ``t_1..t_s`` of the lifted matrix, ``y(t_i) = G_p[i] . u(0..T-1)``.

    MIMO: one row per critical point (t_i, output j_i), in the order of ``task.flat()``, row
    ``(t_i - 1) ny + j_i`` of G: ``y_{j_i}(t_i) = G_p[i] . u`` with u stacked time-major (T nu).

    Parameters
    ----------
    model : Carima
        The model.
    task : PointToPoint
        The critical times (MIMO: per output, as many outputs as the model has).
    lifted : {'rows', 'full'}, optional
        'rows' forms them from the Markov blocks ``g_1..g_{t_s}`` only (t_s the last critical time);
        'full' forms all of G first (the cost comparison).
    max_bytes : int, optional
        The cap of :func:`lifted_matrix` for 'full'.

    Returns
    -------
    ndarray, shape (s, T), MIMO (s, T nu)

    Raises
    ------
    ValueError
        If lifted is not 'rows' or 'full', or the task has points for another number of outputs than
        the model has.
    """
    if lifted not in LIFTED:
        raise ValueError(f"lifted must be one of {LIFTED}, got {lifted!r}")
    same_outputs(model, task)
    times, outputs, _ = task.flat()
    if lifted == "full":
        return lifted_matrix(model, task.T, max_bytes)[(times - 1) * model.ny + outputs].copy()
    g = _markov(model, int(times[-1]))
    lag = times[:, None] - 1 - np.arange(task.T)[None, :]  # G_p[i, (j, c)] = g_{t_i - j}[j_i, c] for j < t_i
    rows = np.where((lag >= 0)[..., None], g[np.clip(lag, 0, None), outputs[:, None], :], 0.0)
    return rows.reshape(times.size, task.T * model.nu)


def _gram(Gp: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore", invalid="ignore"):
        P = Gp @ Gp.T
    return _require_finite(
        P,
        "G_p G_p' (s x s)",
        "the lifted rows are too large to square in double "
        "precision (unstable plant, late critical points); the lifted gain cannot be formed",
    )


class _LiftedP2P:
    """Shared run loop: u_k = u_{k-1} + L e_{k-1} against the plant (conventions §5), on the stacked
    vectors: u time-major (T nu), e in the order of ``task.flat()`` (s); SISO nu = 1."""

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
        ndarray, shape (T, s), MIMO (T nu, s)
            Rows: u stacked time-major (index ``t nu + i``); columns: the points in the order of
            ``task.flat()``.
        """
        raise NotImplementedError

    def _params(self) -> str:
        return ""

    def _stepper(self, task: PointToPoint):
        """``step(k, u_{k-1}, e_{k-1}) -> u_k`` for iterations k = 1.. (k passed 0-based)."""
        L = self.gain(task)
        return lambda k, u, e: u + L @ e

    def _result(self, step, **fields) -> LiftedResult:
        return LiftedResult(**fields)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.model!r}{self._params()}, lifted={self.lifted!r})"

    def run(
        self, task: PointToPoint, iterations: int, plant: Carima | None = None, disturbance=None, keep: str = "all"
    ) -> LiftedResult:
        """Run batches k = 1..iterations of the lifted law against a simulated plant.

        Parameters
        ----------
        task : PointToPoint
            The critical times and targets.
        iterations : int
            Number of batches, >= 1.
        plant : Carima, optional
            The simulated plant; default: the model.
        disturbance : array_like, shape (iterations, T+1), MIMO (iterations, T+1, ny), optional
            ``w(t,k)`` added to the plant equation (eq. 1).
        keep : {'all', 'last'}, optional
            Keep y and u of every batch, or of the last only.

        Returns
        -------
        LiftedResult
            y (kept, T+1) and u (kept, T); MIMO y (kept, T+1, ny) and u (kept, T, nu). E_p sums over
            the outputs and their points.

        Raises
        ------
        ValueError
            If the task has points for another number of outputs than the model has, or the
            disturbance has another shape.
        LiftedOverflowError
            When a gain, an input or an output overflows.
        """
        iterations, plant, w = check_batches(self.model, task, iterations, plant, disturbance, keep)
        step = self._stepper(task)
        model, T = self.model, task.T
        y_shape, u_shape = ((T + 1,), (T,)) if model.is_siso else ((T + 1, model.ny), (T, model.nu))
        kept = iterations if keep == "all" else 1
        Y, U = np.zeros((kept, *y_shape)), np.zeros((kept, *u_shape))
        E = np.zeros((iterations, task.s))
        times, outputs, values = task.flat()
        u, e = np.zeros(T * model.nu), values.copy()  # iteration 0: u_0 = 0, e_0 = y_r
        for k in range(iterations):
            with np.errstate(over="ignore", invalid="ignore"):
                u = step(k, u, e)
                y = plant.simulate(u.reshape(u_shape), None if w is None else w[k])
            _require_finite(u.reshape(u_shape), f"input u of iteration {k + 1}", "the lifted update overflowed")
            _require_finite(
                y,
                f"plant output y(0..{T}) of iteration {k + 1}",
                "an unstable plant run without feedback overflows the double range within the batch",
            )
            e = values - y.reshape(T + 1, -1)[times, outputs]
            E[k] = e
            if keep == "all" or k == iterations - 1:
                Y[min(k, kept - 1)], U[min(k, kept - 1)] = y, u.reshape(u_shape)
        return self._result(
            step,
            errors=np.sum(E**2, axis=1),
            y=Y,
            u=U,
            k=kept_iterations(iterations, keep),
            task=timed(self.model, task),
            point_errors=E,
        )


class GradientP2P(_LiftedP2P):
    """Gradient point-to-point ILC (Freeman et al. 2011): ``L = beta G_p'`` (docs/conventions.md §5).

    MIMO: the same law on the stacked vectors (module docstring), G_p the (s, T nu) point rows of
    the block lifted matrix and beta one step for all inputs.

    Parameters
    ----------
    model : Carima
        The model the lifted matrix is formed from.
    beta : float, optional
        The step size; default ``1 / ||G_p||_2^2`` (with model = plant the point error then never
        grows: ``e_k = (I - beta G_p G_p')^k y_r``).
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

    def __init__(
        self, model: Carima, beta: float | None = None, *, lifted: str = "rows", max_bytes: int = MAX_LIFTED_BYTES
    ):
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
        Gp : ndarray, shape (s, T), MIMO (s, T nu)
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


def _weights(q, r) -> tuple:
    """Check the norm-optimal weights: q a positive scalar or an (s x s) array (checked SPD with the task)."""
    if not (np.isfinite(number("r", r)) and r > 0):
        raise ValueError(f"r must be a positive finite scalar (R = r I), got {r}")
    q_arr = np.asarray(q, dtype=float)
    if q_arr.ndim == 0 and not (np.isfinite(q_arr) and q_arr > 0):
        raise ValueError(f"q must be a positive finite scalar or an SPD s x s matrix, got {q}")
    return q, float(r)


def _show_weights(q, r: float) -> str:
    if np.ndim(q) == 1:  # MIMO: one weight per output
        q = "[" + ", ".join(f"{float(x):g}" for x in np.asarray(q)) + "]"
    else:
        q = f"{float(q):g}" if np.ndim(q) == 0 else f"<{np.shape(q)[0]}x{np.shape(q)[1]} array>"
    return f", q={q}, r={r:g}"


class NormOptimalP2P(_LiftedP2P):
    """Norm-optimal point-to-point ILC (Freeman and Tan 2013, without constraints).

    ``u_k = argmin ||e_k||_Q^2 + ||u_k - u_{k-1}||_R^2``, so
    ``L = R^-1 G_p' (Q^-1 + G_p R^-1 G_p')^-1`` (docs/conventions.md §5).

    MIMO: the same law on the stacked vectors (module docstring): e the s point errors in the order
    of ``task.flat()``, u the T nu inputs time-major. Q weighs the points, as for SISO, and may also
    be one weight per output (the points of output j weighed by ``q[j]``), the per-output Q of
    IPILC; R = r I weighs every input alike (scale the inputs to weigh them apart).

    Parameters
    ----------
    model : Carima
        The model the lifted matrix is formed from.
    q : float or array_like, shape (s, s) or (ny,), optional
        Q: a positive scalar (that multiple of I) or a symmetric positive definite (s, s) matrix over
        the points (in the order of ``task.flat()``); MIMO also ny positive values, one per output
        (Q diagonal).
    r : float, optional
        R = r I, r > 0.
    lifted : {'rows', 'full'}, optional
        See :func:`point_rows`.
    max_bytes : int, optional
        See :func:`lifted_matrix`.
    """

    def __init__(
        self, model: Carima, q=1.0, r: float = 1.0, *, lifted: str = "rows", max_bytes: int = MAX_LIFTED_BYTES
    ):
        super().__init__(model, lifted, max_bytes)
        self.q, self.r = _weights(q, r)
        if not model.is_siso and np.ndim(q) == 1:
            q = np.asarray(q, dtype=float)
            if q.size != model.ny or not np.all(np.isfinite(q) & (q > 0)):
                raise ValueError(
                    f"q given per output must be ny = {model.ny} positive finite values, got {q.tolist()!r:.80} "
                    "(a positive scalar, or an SPD s x s matrix over the points, are the other forms)"
                )
            self.q = q

    def _params(self) -> str:
        return _show_weights(self.q, self.r)

    def gain(self, task: PointToPoint) -> np.ndarray:
        Gp = point_rows(self.model, task, self.lifted, self.max_bytes)
        if np.ndim(self.q) == 1:  # one weight per output (MIMO only, checked above)
            Q = np.diag(self.q[task.flat()[1]])
        else:
            Q = positive_definite("q", weight("q", self.q, task.s))
        M = np.linalg.inv(Q) + _gram(Gp) / self.r  # Q^-1 + G_p R^-1 G_p' (s x s, SPD)
        return cho_solve(cho_factor(M), Gp).T / self.r  # R^-1 G_p' M^-1 (M symmetric)


# Solver settings, per qpsolvers solver name (any other solver runs with its defaults). OSQP stops when
# the primal and dual residuals are below eps_abs + eps_rel * (scale of the problem's terms), then
# polishes: it guesses the active set and solves that equality-constrained KKT system directly, so a
# polished solution satisfies its active bounds to round-off and the others to eps_abs = 1e-9 (in
# practice; the guarantee is OSQP's tolerance). On the stable paper case OSQP takes 200-450 ADMM
# iterations per QP for T = 100..10^4 with binding bounds, on the unstable one (T = 100) up to ~11000:
# max_iter = 50000 leaves room for these tight tolerances, and bounds the time spent before
# "maximum iterations reached" (which raises LiftedSolverError) on a QP too badly scaled to solve.
# Clarabel (interior point) gets u to about the square root of its gap tolerance (on the stable
# case: 1e-6 at 1e-12; at 1e-15 it stops "AlmostSolved", which raises).
QP_SETTINGS = {
    "osqp": dict(eps_abs=1e-9, eps_rel=1e-9, polishing=True, max_iter=50_000),
    "clarabel": dict(tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12, tol_ktratio=1e-12, max_iter=500),
}


def _qpsolvers():
    try:
        import qpsolvers
    except ImportError:
        raise ImportError("ConstrainedNormOptimalP2P needs qpsolvers with OSQP: pip install ipilc[qp]") from None
    return qpsolvers


def _solver_settings(qpsolvers, solver: str) -> dict:
    settings = dict(QP_SETTINGS.get(solver, {}))
    if solver == "osqp":
        import osqp

        if int(str(getattr(osqp, "__version__", "1")).split(".")[0]) < 1:  # OSQP 0.6 named it polish
            settings["polish"] = settings.pop("polishing")
    return settings


def _status(solution) -> str:
    extras = solution.extras or {}
    status = getattr(extras.get("info"), "status", None)  # OSQP
    if status is None:
        status = extras.get("status")  # Clarabel and others
    if status is None:
        return "found" if solution.found else "not found"
    return str(status)


_INFEASIBLE = (
    "the bounds admit no input (from u_{k-1}, u_0 = 0: each u(t) must be within v_max(t) of it, "
    "in [u_min(t), u_max(t)] and within du_max(t) of u(t-1), u(-1) = 0)"
)
_ILL = (
    "the lifted rows may be too badly scaled for the solver (an unstable plant: |g_t| grows like "
    "|pole|^t over the batch)"
)


class _BatchQP:
    """One iteration's QP of ConstrainedNormOptimalP2P, its structure built once per run.

    Variables ``x = [d; z]``, ``d = u - u_{k-1}`` (T nu, time-major), ``z = G_p d`` (s): minimise
    ``1/2 (r d'd + z'Qz) - e'Qz`` (half the cost, less a constant) subject to ``G_p d - z = 0`` and
    the finite bounds as one-sided rows ``G x <= h``: amplitude and increment merged per sample
    (``max(u_min - u_{k-1}, -v_max) <= d <= min(u_max - u_{k-1}, v_max)``), then the rate
    ``|D (u_{k-1} + d)| <= du_max`` with D the first difference of each input and ``u(-1) = 0``.
    bounds: T nu values each, time-major.
    """

    def __init__(self, Gp: np.ndarray, Q: np.ndarray, r: float, bounds: dict, solver: str, qpsolvers, nu: int = 1):
        s, T = Gp.shape  # T: the inputs' T nu values
        self.T, self.nu, self.Q, self.solver, self.qpsolvers = T, nu, Q, solver, qpsolvers
        self.settings = _solver_settings(qpsolvers, solver)
        self.P = sp.block_diag((r * sp.identity(T, format="csc"), sp.csc_matrix(Q)), format="csc")
        self.A = sp.hstack((sp.csc_matrix(Gp), -sp.identity(s, format="csc")), format="csc")
        self.b = np.zeros(s)
        self.bounds = bounds
        self.hi = np.isfinite(bounds["u_max"]) | np.isfinite(bounds["v_max"])  # rows e_t' d <= hi_t
        self.lo = np.isfinite(bounds["u_min"]) | np.isfinite(bounds["v_max"])  # rows -e_t' d <= -lo_t
        self.rate = np.isfinite(bounds["du_max"])  # rows +-(d_t - d_{t-1}) <= ...
        eye = sp.identity(T, format="csr")
        D = (eye - sp.eye(T, k=-nu, format="csr")).tocsr()  # u_i(t) - u_i(t-1)
        rows = [eye[self.hi], -eye[self.lo], D[self.rate], -D[self.rate]]
        C = sp.vstack(rows, format="csr")
        self.G = sp.hstack((C, sp.csr_matrix((C.shape[0], s))), format="csc") if C.shape[0] else None
        self.times: list = []
        self.status: list = []

    def h(self, u: np.ndarray) -> np.ndarray | None:
        if self.G is None:
            return None
        b = self.bounds
        du = u - np.r_[np.zeros(self.nu), u[: -self.nu]]  # u_i(t) - u_i(t-1), u(-1) = 0
        hi = np.minimum(b["u_max"] - u, b["v_max"])
        lo = np.maximum(b["u_min"] - u, -b["v_max"])
        rate = b["du_max"][self.rate]
        return np.concatenate((hi[self.hi], -lo[self.lo], rate - du[self.rate], rate + du[self.rate]))

    def __call__(self, k: int, u: np.ndarray, e: np.ndarray) -> np.ndarray:
        q = np.concatenate((np.zeros(self.T), -self.Q @ e))
        problem = self.qpsolvers.Problem(self.P, q, self.G, self.h(u), self.A, self.b)
        start = time.perf_counter()
        with warnings.catch_warnings():  # the solver's "no solution" warnings: its status is raised below
            warnings.simplefilter("ignore")
            try:
                solution = self.qpsolvers.solve_problem(problem, solver=self.solver, **self.settings)
            except Exception as err:  # e.g. OSQP's failed KKT factorisation (entries ~1e100, unstable plant)
                raise LiftedSolverError(
                    f"{self.solver} failed on the QP of iteration {k + 1} ({type(err).__name__}: {err}); {_ILL}"
                ) from err
        self.times.append(time.perf_counter() - start)
        status = _status(solution)
        self.status.append(status)
        x = solution.x
        if not solution.found or x is None or not np.all(np.isfinite(x)):
            hint = (
                _INFEASIBLE
                if "infeasib" in status.lower()
                else f"{_ILL}, or the solver stopped at its iteration limit (QP_SETTINGS)"
            )
            raise LiftedSolverError(
                f"{self.solver} found no solution for the QP of iteration {k + 1} (status {status!r}): {hint}"
            )
        return u + x[: self.T]


class ConstrainedNormOptimalP2P(_LiftedP2P):
    """Norm-optimal point-to-point ILC with actuator bounds: one QP over the whole batch per iteration.

    Freeman and Tan (2013) with constraints, as IterativeLearningControl2.jl's ConstrainedILC:

    ``u_k = argmin (e_{k-1} - G_p (u - u_{k-1}))' Q (e_{k-1} - G_p (u - u_{k-1})) + r ||u - u_{k-1}||^2``

    subject to, for t = 0..T-1, ``u_min(t) <= u(t) <= u_max(t)``, ``|u(t) - u(t-1)| <= du_max(t)``
    with ``u(-1) = 0``, and ``|u(t) - u_{k-1}(t)| <= v_max(t)``; ``e_{k-1} = y_r - Phi y_{k-1}`` is
    the measured point error of the previous batch and ``u_0 = 0``. With several inputs, u is
    stacked time-major (T nu) and each input has the bounds on its own u_i
    (:class:`ipilc.Constraints`). Without bounds (or where none binds) this is
    :class:`NormOptimalP2P`'s update. The QP is solved by OSQP through qpsolvers, in a sparse form
    (module docstring) with tolerances ``eps_abs = eps_rel = 1e-9`` and polishing
    (``QP_SETTINGS``): bounds hold to about 1e-9. Unlike IPILC's constrained step (one small QP per
    sample), the QP has T + s variables and its constraint matrix s dense rows of length T; memory
    grows like s T, time like T (about 1 s per iteration at T = 10^4 on the stable paper case). On an
    unstable plant the lifted rows grow like ``|pole|^t``: OSQP then fails to converge
    (LiftedSolverError) long before they overflow (LiftedOverflowError).

    Parameters
    ----------
    model : Carima
        The model the lifted matrix is formed from.
    constraints : Constraints
        The actuator bounds (:class:`ipilc.Constraints`); arrays must have T values for the task.
    q : float or array_like, shape (s, s), optional
        Q: a positive scalar (that multiple of I) or a symmetric positive definite matrix.
    r : float, optional
        R = r I, r > 0.
    lifted : {'rows', 'full'}, optional
        See :func:`point_rows`.
    max_bytes : int, optional
        See :func:`lifted_matrix`.
    solver : str, optional
        The qpsolvers solver: 'osqp' (default) or 'clarabel' with the settings of ``QP_SETTINGS``,
        any other of ``qpsolvers.available_solvers`` with its defaults.

    Raises
    ------
    TypeError
        If constraints is not an :class:`ipilc.Constraints`, or model not a Carima.
    ValueError
        If q, r or lifted is invalid, or solver is not a string, or a bound's shape fits no input
        layout of the model (:meth:`ipilc.Constraints.for_inputs`).

    Examples
    --------
    >>> case = paper_case("stable")
    >>> ilc = ConstrainedNormOptimalP2P(case.model, Constraints(u_min=-0.8, u_max=0.8, du_max=0.3))
    >>> res = ilc.run(case.task, 5)
    >>> bool(np.abs(res.u).max() <= 0.8 + 1e-7), res.status[-1]
    (True, 'solved')
    """

    def __init__(
        self,
        model: Carima,
        constraints: Constraints,
        q=1.0,
        r: float = 1.0,
        *,
        lifted: str = "rows",
        max_bytes: int = MAX_LIFTED_BYTES,
        solver: str = "osqp",
    ):
        super().__init__(model, lifted, max_bytes)
        if not isinstance(constraints, Constraints):
            raise TypeError(f"constraints must be an ipilc.Constraints, got {type(constraints).__name__}")
        constraints.for_inputs(model.nu)
        if constraints.outputs():
            raise ValueError(
                "ConstrainedNormOptimalP2P bounds the inputs only; output limits (y_min, y_max) are IPILC's "
                "(docs/constraints.md#output-limits)"
            )
        if not isinstance(solver, str):
            raise ValueError(f"solver must be the name of a qpsolvers solver, got {solver!r:.40}")
        self.constraints = constraints
        self.q, self.r = _weights(q, r)
        self.solver = solver

    def _params(self) -> str:
        return f", {self.constraints!r}{_show_weights(self.q, self.r)}, solver={self.solver!r}"

    def gain(self, task: PointToPoint) -> np.ndarray:
        """Not defined: the constrained update is a QP, not a linear gain (NormOptimalP2P's is its unconstrained one).

        Parameters
        ----------
        task : PointToPoint
            The critical times.

        Returns
        -------
        ndarray
            Never.

        Raises
        ------
        NotImplementedError
            Always.
        """
        raise NotImplementedError(
            "ConstrainedNormOptimalP2P has no linear gain: its update is a QP; "
            "NormOptimalP2P(model, q, r).gain(task) is its unconstrained one"
        )

    def _stepper(self, task: PointToPoint) -> _BatchQP:
        qpsolvers = _qpsolvers()
        if self.solver not in qpsolvers.available_solvers:
            raise ValueError(
                f"solver {self.solver!r} is not one of qpsolvers' available solvers {qpsolvers.available_solvers}"
            )
        nu = self.model.nu  # ValueError naming a bound of the wrong length; time-major with nu inputs
        bounds = {k: np.ravel(np.transpose(v)) for k, v in self.constraints.arrays(task.T, nu).items()}
        Gp = point_rows(self.model, task, self.lifted, self.max_bytes)
        Q = positive_definite("q", weight("q", self.q, task.s))
        _gram(Gp)  # the same overflow check as NormOptimalP2P: rows too large to square
        return _BatchQP(Gp, Q, self.r, bounds, self.solver, qpsolvers, nu)

    def _result(self, step, **fields) -> ConstrainedLiftedResult:
        return ConstrainedLiftedResult(**fields, solve_time=np.array(step.times), status=tuple(step.status))

    def run(
        self, task: PointToPoint, iterations: int, plant: Carima | None = None, disturbance=None, keep: str = "all"
    ) -> ConstrainedLiftedResult:
        """Run batches k = 1..iterations, each input the solution of the batch QP, against a simulated plant.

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
        ConstrainedLiftedResult
            A LiftedResult with each QP's solve time and solver status.

        Raises
        ------
        ImportError
            Without qpsolvers (``pip install ipilc[qp]``).
        ValueError
            If a bound array does not have T values (naming it), or the solver is not available.
        LiftedOverflowError
            When the lifted rows, an input or an output overflow (an unstable plant over a long batch).
        LiftedTooLargeError
            With ``lifted='full'`` above max_bytes.
        LiftedSolverError
            When the solver finds no solution for an iteration's QP (named, with the solver's status).
        """
        return super().run(task, iterations, plant, disturbance, keep)  # type: ignore[return-value]
