"""Convergence before a run: the exact batch-to-batch map of IPILC, its certificate, plant sets and
tuning sweeps (docs/tuning.md).

Without noise, disturbance, faults or adaptation every batch starts from rest and its in-batch
closed loop is linear, so the error ``e_k = r(., k) - y(., k-1)`` over t = 1..T obeys an exact
linear map ``e_{k+1} = W e_k``: ``W = I - P L`` with the fixed reference, ``W = Lambda (I - P L)``
with the updating one (``Lambda = diag(1 at the critical times, 1 + lambda0 elsewhere)``, eqs. 7-8),
where L is the controller's in-batch loop from the model and P the plant. E_p(k) of eq. (25) is
``sum_i e_{k+1}(t_i)^2``. W is computed by the C++ core itself (``_core.batch_map``: one batch from
rest per column), never from the lifted plant, which overflows on unstable plants.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import itertools
import math
import threading
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from . import _checks, _core
from ._checks import DEFAULTS, check_run, integer, number, samples, settings
from .controller import IPILC
from .identify import ArxResult, MimoArxResult
from .model import Carima, PointToPoint

__all__ = ["Convergence", "convergence", "plant_set", "tune", "Tuned", "map_on", "DENSE_LIMIT"]

DENSE_LIMIT = 1000  # T ny above which W is not formed: ARPACK on the map (n columns cost n batches and n^2 values)
KEEP_W_BYTES = 256 * 2**20  # a plant set keeps every W (for predicted, iterations_to) only up to this
ARPACK_EIGENVALUES = 2  # how many of the largest eigenvalues the matrix-free path finds
POWER_BATCHES = 300  # batches of the power estimate, when ARPACK cannot separate a cluster at the top
ARPACK_NCV, ARPACK_RESTARTS = 40, 30  # ARPACK's basis and restarts on the map
TRANSIENT_BATCHES = 30  # the first batches whose predicted E_p and inputs tune() reports and ranks
EPS = float(np.finfo(float).eps)
RHO_RESOLUTION = 0.01  # rho is determined when its error estimate is below this fraction of |1 - rho|
CLUSTER = EPS**0.5  # computed eigenvalues within CLUSTER ||B||_1 of the top one count as one multiple eigenvalue
INVERSE_STEPS = 3  # at most, of inverse iteration for the top eigenvalue's invariant subspaces


def _plants(plant, model: Carima) -> list[Carima]:
    """None (the model), one Carima, or a non-empty sequence of them, each with the model's outputs and inputs."""
    if plant is None:
        return [model]
    if isinstance(plant, Carima):
        return [_channels(plant, model)]
    if isinstance(plant, (str, bytes)) or not isinstance(plant, Sequence):
        raise TypeError(f"plant must be a Carima, a sequence of them, or None, got {type(plant).__name__}")
    plants = list(plant)
    if not plants:
        raise ValueError("plant is an empty plant set: give at least one Carima (ipilc.analysis.plant_set)")
    for i, p in enumerate(plants):
        if not isinstance(p, Carima):
            raise TypeError(f"plant[{i}] must be an ipilc.Carima, got {type(p).__name__}")
        _channels(p, model, f"plant[{i}]")
    return plants


def _channels(plant: Carima, model: Carima, name: str = "the plant") -> Carima:
    """The plant, or ValueError if its outputs and inputs are not the model's."""
    if (plant.ny, plant.nu) != (model.ny, model.nu):
        raise ValueError(f"{name} has {plant.ny} output(s) x {plant.nu} input(s) and the model {model.ny} x {model.nu}")
    return plant


def _critical(task: PointToPoint, ny: int) -> np.ndarray:
    """The entries of e over t = 1..T at each output's critical times, e stacked time-major as the core's
    batch (e(t)_j at (t-1) ny + j; SISO: ``times - 1``), in increasing order."""
    return np.sort(np.concatenate([(t - 1) * ny + j for j, (t, _) in enumerate(task.per_output)]))


def _unreached(plant: Carima, T: int) -> np.ndarray:
    """For each output j, r_j: the samples t = 1..r_j of y_j that no input reaches on this plant (at most T).

    From rest, y_j(t) depends on the inputs only through the Markov blocks g_1..g_t (conventions §9), so
    r_j + 1 is the first h whose g_h has a nonzero row j. It is found structurally, by the recursion
    ``g_h = B_h - sum_i A_i g_{h-i}`` on which entries can be nonzero: a structural zero is an exact zero
    of the plant's output too (its terms are all exact zeros), so those rows of W are exactly diagonal.
    With A diagonal, ``r_j = min_i d_ji``, the channels' dead times; SISO, the dead time d."""
    if plant.is_siso:
        return np.array([min(plant.delay, T)])
    A, B = plant.a_blocks != 0, plant.b_blocks != 0
    first = np.full(plant.ny, T)
    reached = np.zeros(plant.ny, dtype=bool)
    g: list[np.ndarray] = []
    for h in range(1, T + 1):
        gh = B[h - 1].copy() if h <= B.shape[0] else np.zeros(B.shape[1:], dtype=bool)
        for i in range(1, min(A.shape[0], h - 1) + 1):
            gh |= (A[i - 1].astype(int) @ g[h - i - 1].astype(int)) > 0
        g.append(gh)
        new = gh.any(axis=1) & ~reached
        first[new] = h - 1
        reached |= new
        if reached.all():
            break
    return first


@dataclass(frozen=True, repr=False)
class _Map:
    """The map e_k -> e_{k+1} of one design, task and plant, run by the core (picklable)."""

    ctl: IPILC
    task: PointToPoint
    reference: str
    lambda0: float | np.ndarray  # one per output, or one for all
    plant: Carima

    def __call__(self, E: np.ndarray) -> np.ndarray:
        """Rows of E as e_k; rows of the result e_{k+1}. OverflowError if a batch lost samples."""
        return self.batch(E)[0]

    def batch(self, E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows of E as e_k; rows of e_{k+1} and of the batch's input increments U e_k (ny outputs and
        nu inputs: T ny and T nu values a row, time-major)."""
        c = self.ctl
        if c.model.is_siso:
            out = _core.batch_map(
                c.model._as_core(),
                c._tuning(),
                self.task._as_core(),
                settings(self.reference, float(self.lambda0)),
                self.plant._as_core(),
                np.ascontiguousarray(E, dtype=float),
            )
        else:
            scalar = np.ndim(self.lambda0) == 0
            out = _core.batch_map_mimo(
                c.model._as_core(),
                c._tuning(),
                self.task._as_core(),
                settings(self.reference, float(self.lambda0) if scalar else DEFAULTS["lambda0"]),
                self.plant._as_core(),
                np.ascontiguousarray(E, dtype=float),
                lambda0s=None if scalar else np.asarray(self.lambda0, dtype=float),
            )
        if out["faults"].any():
            raise OverflowError(
                "a batch of the map overflowed (the output left the core's signal range): the in-batch "
                "loop on this plant is violently unstable"
            )
        return out["map"], out["inputs"]


@dataclass(frozen=True, repr=False)
class Convergence:
    """The convergence certificate of one design, task and reference, on a plant or a plant set.

    Attributes
    ----------
    rho : float
        The spectral radius of W: the asymptotic rate, ``|e_k|`` shrinks by about rho per batch and
        E_p by about ``rho**2``. Without the relaxed samples inside the plant's dead time (no input
        reaches them; see :func:`convergence`). On a plant set, the largest over the set (inf:
        a batch overflowed).
    norm : float or None
        ``||W||_2``; below 1, ``|e_k|_2`` decays monotonically from any start. On a plant set, the
        largest over the set. None on the matrix-free path (it needs the adjoint of the map).
    eigenvalues : ndarray of complex
        All eigenvalues of W (dense), or the largest few in magnitude (matrix-free).
    method : {'dense', 'arpack', 'power'}
        W formed column by column (T <= DENSE_LIMIT), or ARPACK on the map, or, where ARPACK
        cannot separate a cluster of eigenvalues at the top (the fixed reference's non-critical
        samples), the power estimate: the mean growth of 300 batches of the map (no eigenvalues).
    plant : Carima
        The plant this certificate is for: on a set, the worst (largest rho).
    worst : int or None
        On a plant set, the index of that plant; else None.
    rhos : ndarray or None
        On a plant set, rho of every plant; else None.
    cases : tuple of Convergence
        On a plant set, the certificate of every plant; else empty.
    rho_condition : float or None
        The condition number of the top eigenvalue of W (balanced as LAPACK balances it; of the whole
        cluster, where it is multiple): how much rounding of W can move it. None where it is not computed:
        the matrix-free path (it needs the adjoint of the map) and an overflowed map. On a plant set, the
        largest over the set.
    rho_error : float or None
        The estimate of rho's error in double precision that the condition gives: about
        ``n eps ||W|| rho_condition`` for W of size n, balanced (first order; for a defective eigenvalue
        of multiplicity m, the m-th root of that, by Henrici's theorem). None where the condition is.
        On a plant set, the largest.
    """

    rho: float
    norm: float | None
    eigenvalues: np.ndarray
    method: str
    plant: Carima
    _map: _Map
    _e1: np.ndarray
    _W: np.ndarray | None = None
    worst: int | None = None
    rhos: np.ndarray | None = None
    cases: tuple = field(default=())
    _U: np.ndarray | None = None  # the input map, (T nu) x (T ny), where W is kept
    rho_condition: float | None = None
    rho_error: float | None = None

    @property
    def rho_determined(self) -> bool | None:
        """Whether double precision determines rho: ``rho_error <= RHO_RESOLUTION |1 - rho|`` (0.01:
        the decrement 1 - rho per batch, which sets how many batches a run takes, known to 1 %, and so
        the verdict rho < 1). None where the error is unknown (matrix-free path, overflow). On a plant
        set, over every plant: False if one is not, else None if one is unknown."""
        if self.cases:
            verdicts = [c.rho_determined for c in self.cases]
            return False if False in verdicts else None if None in verdicts else True
        if self.rho_error is None:
            return None
        return bool(self.rho_error <= RHO_RESOLUTION * abs(1.0 - self.rho))

    @property
    def rho_bound(self) -> float:
        """What the certificate vouches for as the asymptotic rate: rho where it is determined (or its
        accuracy unknown), else ``||W||_2``, which bounds rho from above in any precision. On a plant
        set, the largest over the set."""
        if self.cases:
            return max(c.rho_bound for c in self.cases)
        if self.rho_determined is False and self.norm is not None:
            return float(self.norm)
        return float(self.rho)

    @property
    def converges(self) -> bool:
        """``rho_bound < 1``: the error of every batch tends to zero (on every plant of a set). rho < 1
        where rho is determined or its accuracy unknown; where it is not determined, ``||W||_2 < 1``
        (the norm certifies what rho cannot)."""
        return bool(self.rho_bound < 1)

    @property
    def monotone(self) -> bool | None:
        """``||W||_2 < 1`` (on every plant of a set): ``|e_k|_2`` falls every batch; None if unknown."""
        return None if self.norm is None else bool(self.norm < 1)

    @property
    def rate(self) -> float:
        """The predicted asymptotic ratio E_p(k+1) / E_p(k), ``rho**2`` (as well determined as rho is:
        ``rho_determined``)."""
        return float(self.rho) ** 2

    @property
    def W(self) -> np.ndarray | None:
        """The map itself, T x T (ny outputs: T ny square, time-major, e(t)_j at (t-1) ny + j; dense path,
        one plant), else None."""
        return self._W

    def __repr__(self) -> str:
        norm = "None" if self.norm is None else f"{self.norm:.4g}"
        on = f", worst plant {self.worst} of {len(self.cases)}" if self.cases else ""
        rho, by = f"{self.rho:.6g}", ""
        if self.rho_determined is False:
            rho += f" not determined (error ~{self.rho_error:.2g}, condition {self.rho_condition:.2g})"
            by = " by the norm"
        elif self.rho_determined is None and np.isfinite(self.rho):
            rho += " (accuracy unknown)"
        return (
            f"Convergence(rho={rho}, norm={norm}, converges={self.converges}{by}, "
            f"monotone={self.monotone}, method={self.method!r}{on})"
        )

    def predicted(self, iterations: int = 30) -> np.ndarray:
        """E_p(1..iterations) of eq. (25) from the map, from the run's first reference.

        On a plant set, the worst plant's. With no noise, disturbance or faults, a run of the same
        design on that plant gives the same numbers to rounding.

        Parameters
        ----------
        iterations : int, optional
            How many batches (default 30).

        Returns
        -------
        ndarray, shape (iterations,)
        """
        iterations = integer("iterations", iterations, 1)
        return np.fromiter(itertools.islice(self._errors(), iterations), float, iterations)

    def peak_input(self, iterations: int = TRANSIENT_BATCHES) -> float:
        """The largest ``|u(t, k)|`` of batches 1..iterations from the map and the input map: the
        input of batch k is ``u_k = U (e_1 + .. + e_k)`` from rest (U e_k: the increments of a batch,
        :func:`ipilc._core.batch_map`). On a plant set, the largest over the set; inf once a
        prediction overflows. As exact as :meth:`predicted` for the unconstrained loop; a run under
        actuator limits stays inside them instead.

        Parameters
        ----------
        iterations : int, optional
            How many batches (default TRANSIENT_BATCHES, 30).

        Returns
        -------
        float
        """
        iterations = integer("iterations", iterations, 1)
        if self.cases:
            return max(c.peak_input(iterations) for c in self.cases)
        if self._U is not None:  # e_1..e_K by W, then every u_k = U s_k in one product
            E = np.empty((iterations, self._e1.size))
            e = self._e1
            with np.errstate(over="ignore", invalid="ignore"):
                for k in range(iterations):
                    E[k] = e
                    e = self._W @ e
                u = np.cumsum(E, axis=0) @ self._U.T
                peak = float(np.max(np.abs(u)))
            return peak if np.isfinite(peak) else float("inf")
        e, u, peak = self._e1, np.zeros(self._map.task.T * self._map.ctl.model.nu), 0.0
        with np.errstate(over="ignore", invalid="ignore"):
            for _ in range(iterations):
                try:
                    e_next, v = (x[0] for x in self._map.batch(e[None, :]))
                except OverflowError:
                    return float("inf")
                u = u + v
                peak = max(peak, float(np.max(np.abs(u))))
                e = e_next
                if not np.isfinite(peak) or not np.all(np.isfinite(e)):
                    return float("inf")
        return peak

    def transient(self, iterations: int = TRANSIENT_BATCHES) -> float:
        """The largest predicted E_p over batches 1..iterations (on a plant set, over the set): how
        far the learning strays before it converges, which rho does not say and ``norm < 1`` bounds.

        Parameters
        ----------
        iterations : int, optional
            The batches looked at (default TRANSIENT_BATCHES, 30).

        Returns
        -------
        float
            inf where a batch of the map overflows.
        """
        iterations = integer("iterations", iterations, 1)
        if self.cases:
            return max(c.transient(iterations) for c in self.cases)
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                ep = self.predicted(iterations)
        except OverflowError:  # a batch of the map overflowed
            return float("inf")
        return float(np.max(ep)) if np.all(np.isfinite(ep)) else float("inf")

    def iterations_to(self, tol: float = 1e-6, limit: int = 10_000) -> int | None:
        """The first batch k whose predicted E_p is at most `tol`, or None within `limit` batches.

        On a plant set, the largest over the set (None if any plant does not get there).

        Parameters
        ----------
        tol : float, optional
            The E_p to reach (absolute, in the targets' units squared; default 1e-6).
        limit : int, optional
            How many batches to predict at most (default 10000).

        Returns
        -------
        int or None
        """
        tol = number("tol", tol)
        limit = integer("limit", limit, 1)
        if self.cases:
            ks = [c.iterations_to(tol, limit) for c in self.cases]
            return None if any(k is None for k in ks) else max(ks)  # type: ignore[type-var]
        if not np.isfinite(self.rho):
            return None
        for k, ep in enumerate(itertools.islice(self._errors(), limit), 1):
            if ep <= tol:
                return k
            if not np.isfinite(ep):
                return None
        return None

    def _errors(self) -> Iterator[float]:
        """E_p(1), E_p(2), .. from the map (W, or batches of it), from the run's first reference."""
        e, idx = self._e1, _critical(self._map.task, self._map.ctl.model.ny)  # e over t = 1..T
        while True:
            with np.errstate(over="ignore", invalid="ignore"):
                e = self._W @ e if self._W is not None else self._map(e[None, :])[0]
                ep = float(np.sum(e[idx] ** 2))
            yield ep

    def plot(self, iterations: int = 30, simulate: bool = True):
        """The spectrum of W with the unit circle, and E_p predicted by the map against a simulation.

        Parameters
        ----------
        iterations : int, optional
            How many batches to predict and simulate (default 30).
        simulate : bool, optional
            Also run the design on the plant (``IPILC.run``) and draw its E_p (default True).

        Returns
        -------
        matplotlib.figure.Figure
        """
        import matplotlib.pyplot as plt

        fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
        circle = np.exp(1j * np.linspace(0, 2 * np.pi, 200))
        ax0.plot(circle.real, circle.imag, "k:", lw=1, label="|z| = 1")
        ax0.plot(self.eigenvalues.real, self.eigenvalues.imag, "x", label="eigenvalues of W")
        ax0.set(
            xlabel="Re",
            ylabel="Im",
            aspect="equal",
            title=f"rho = {self.rho:.4g}"
            + (" (not determined)" if self.rho_determined is False else "")
            + ("" if self.norm is None else f", ||W|| = {self.norm:.4g}"),
        )
        ax0.legend(loc="upper right", fontsize=8)
        k = np.arange(1, iterations + 1)
        ax1.semilogy(k, _positive(self.predicted(iterations)), "-", label="predicted (map)")
        if simulate:
            m = self._map
            ny = m.ctl.model.ny
            first = np.r_[np.zeros(ny), self._e1]  # r(., 1) = [0, e_1], time-major
            lam: Any = m.lambda0 if m.reference == "updating" else DEFAULTS["lambda0"]  # (one per output: an array)
            run = m.ctl.run(
                m.task,
                iterations,
                reference=m.reference,
                lambda0=lam,
                initial_reference=first if m.ctl.model.is_siso else first.reshape(m.task.T + 1, ny),
                plant=m.plant,
                on_divergence="ignore",
            )
            ax1.semilogy(k, _positive(run.errors), "o", ms=3, label="simulated (IPILC.run)")
        ax1.set(xlabel="iteration k", ylabel="E_p(k), eq. (25)")
        ax1.legend(fontsize=8)
        return fig


_blas_lock = threading.Lock()
_blas_depth = 0
_blas_limits = None
_blas_controller = None  # threadpoolctl's view of the BLAS libraries, found once (a scan takes ~2 ms)


@contextlib.contextmanager
def _blas(threads: int | None):
    """BLAS held to `threads` threads while the block runs (threadpoolctl); None: as configured.
    The dense problems here (W of T x T, a few hundred) never gain from more, and on a busy machine
    they lose to oversubscription (docs/tuning.md). Nested and concurrent blocks (a plant set, a
    tuning on threads) share one limit: the first sets it, the last one out restores it."""
    global _blas_depth, _blas_limits
    if threads is None:
        yield
        return
    threads = integer("blas_threads", threads)
    if threads < 1:
        raise ValueError(f"blas_threads must be >= 1 or None, got {threads}")
    global _blas_controller
    with _blas_lock:
        if _blas_depth == 0:
            if _blas_controller is None:
                import scipy.linalg.cython_lapack  # noqa: F401  (the LAPACK of _core.spectrum: loaded before the scan)
                from threadpoolctl import ThreadpoolController

                _blas_controller = ThreadpoolController()
            _blas_limits = _blas_controller.limit(limits=threads, user_api="blas")
        _blas_depth += 1
    try:
        yield
    finally:
        with _blas_lock:
            _blas_depth -= 1
            if _blas_depth == 0 and _blas_limits is not None:
                _blas_limits.restore_original_limits()
                _blas_limits = None


def _positive(x: np.ndarray) -> np.ndarray:
    return np.where(x > 0, x, np.nan)


def _announce(ctl: IPILC, T: int, plants: int, method: str) -> None:
    """Before the certificates: ValueError if their arrays would not fit in this machine's memory,
    a UserWarning saying how long they take past the core's long_work, from the sizes (the batches of
    the map at the step's cost, ipilc::step_cost, or ``nu (N ny + n ny + (m-1) nu)`` with ny outputs and
    nu inputs (docs/mimo.md); LAPACK's eigenvalues and norm, about 20 n^3 for a dense W of size n = T ny;
    ARPACK's orthogonalisation, ncv^2 n a restart, and the power estimate after it)."""
    model = ctl.model
    if model.is_siso:
        step = _core.step_cost(model.a.size, model.b.size, ctl.N, ctl.M, False)
    else:
        step = model.nu * (ctl.N * model.ny + model.n * model.ny + (model.m - 1) * model.nu)
    n = T * model.ny
    size = f"T = {T}" if model.ny == 1 else f"T = {T} with {model.ny} outputs"
    if method == "dense":
        work, need = n * T * step + 20.0 * n**3, 8.0 * 4 * n * n  # W, U and LAPACK's copies
    else:
        batches = ARPACK_NCV * ARPACK_RESTARTS + POWER_BATCHES
        work, need = batches * T * step + ARPACK_NCV**2 * n * ARPACK_RESTARTS, 8.0 * (ARPACK_NCV + 4) * n
    work *= plants
    have = _checks.PHYSICAL_MEMORY
    if have is not None and need > have:
        raise ValueError(
            f"the certificate at {size} ({method}) needs about {need / 2**30:.3g} GiB, more than this machine's "
            f"{have / 2**30:.3g} GiB"
        )
    if work > _core.long_work:
        warnings.warn(
            f"the certificate at {size} ({method}, {plants} plant(s)) needs about {work:.2g} multiply-adds: "
            f"about {work / _core.long_work * 10:.0f} s or more",
            UserWarning,
            stacklevel=3,
        )


def _power(apply: Callable[[np.ndarray], np.ndarray], n: int) -> float:
    """The asymptotic rate of the map by power iteration: the geometric mean of |W e| / |e| over the
    last half of POWER_BATCHES batches from a fixed random start (an estimate of rho)."""
    e = np.random.default_rng(0).standard_normal(n)
    logs = np.empty(POWER_BATCHES)
    for k in range(POWER_BATCHES):
        e = apply(e)
        norm = float(np.linalg.norm(e))
        if not (np.isfinite(norm) and norm > 0):
            return float("inf") if not np.isfinite(norm) else 0.0
        logs[k] = np.log(norm)
        e /= norm
    return float(np.exp(logs[POWER_BATCHES // 2 :].mean()))


def _spectrum(W: np.ndarray) -> tuple[np.ndarray, float]:
    """The eigenvalues of a square W and ||W||_2: SciPy's LAPACK (dgeev, balanced and permuted, and
    dgesdd) called from C++ without the GIL (_core.spectrum), so that certificates on a thread pool
    run at once: SciPy's Python wrappers hold the GIL, and NumPy's linalg, which releases it, runs
    no faster on two threads than on one here (docs/tuning.md)."""
    spec = _core.spectrum(np.ascontiguousarray(W, dtype=float))
    return spec["eigenvalues"], float(spec["norm"])


def _subspace(lu, piv, solve, M: np.ndarray, X: np.ndarray, trans: int, tol: float) -> np.ndarray | None:
    """An orthonormal basis of the invariant subspace of M (B, or B^H with trans 2) nearest the shift of
    the factored B - shift I, by inverse iteration from X; None unless its residual reaches `tol`."""
    for _ in range(INVERSE_STEPS):
        X, info = solve(lu, piv, X, trans=trans)
        if info != 0 or not np.isfinite(X).all():
            return None
        X = X / np.linalg.norm(X) if X.shape[1] == 1 else np.linalg.qr(X)[0]
        MX = M @ X
        if np.linalg.norm(MX - X @ (X.conj().T @ MX)) <= tol:
            return X
    return None


def _by_inverse_iteration(B: np.ndarray, cluster: np.ndarray, tol: float) -> tuple[float, float] | None:
    """The condition of the top eigenvalue of B, with the computed eigenvalues `cluster` around it (m in
    all), and ``||N||_2`` of their block's Schur form, from their right and left invariant subspaces X, Y
    by inverse iteration (one LU), shifted off the cluster by its spread so that all of it grows alike;
    None where that does not converge (a defective eigenvalue)."""
    from scipy.linalg import get_lapack_funcs, schur

    n, m = B.shape[0], cluster.size
    center = complex(np.mean(cluster))
    center += float(np.max(np.abs(cluster - center)))
    shift = center if center.imag else center.real
    start = np.random.default_rng(0).standard_normal((n, m)).astype(type(shift))
    size = float(np.abs(B).sum(axis=0).max()) or 1.0
    for offset in (0.0, 1.0, 1024.0):  # off an exact eigenvalue (a triangular W), where B - shift I is singular
        A = B - (shift + offset * EPS * size) * np.eye(n)
        getrf, getrs = get_lapack_funcs(("getrf", "getrs"), (A,))
        lu, piv, info = getrf(A)
        if info == 0:
            break
    else:
        return None
    X = _subspace(lu, piv, getrs, B, start, 0, tol)
    Y = None if X is None else _subspace(lu, piv, getrs, B.conj().T, start, 2, tol)
    if X is None or Y is None:
        return None
    if m == 1:  # ||x|| ||y|| / |y^H x|
        smallest = abs(complex(np.vdot(Y, X)))
        return (1.0 / smallest if smallest > 0 else float("inf")), 0.0
    smallest = float(np.linalg.svd(Y.conj().T @ X, compute_uv=False)[-1])
    condition = 1.0 / smallest if smallest > 0 else float("inf")
    return condition, float(np.linalg.norm(np.triu(schur(X.conj().T @ B @ X, output="complex")[0], 1), 2))


def _by_schur(B: np.ndarray, radius: float) -> tuple[float, float, int]:
    """The condition of B's top eigenvalue with those within `radius` of it (m in all), ``||N||_2`` of
    their block's Schur form and m, from the Schur form reordered with them first (LAPACK's trsen: the
    reciprocal condition ``s = 1 / sqrt(1 + ||R||_F^2)`` of their mean, ``T11 R - R T22 = T12``; Golub &
    Van Loan §7.6.3). The top is taken from this Schur form's own eigenvalues."""
    from scipy.linalg import schur
    from scipy.linalg.lapack import ztrsen

    T, Z = schur(B.astype(complex), output="complex")
    diag = np.diag(T)
    select = np.abs(diag - diag[np.argmax(np.abs(diag))]) <= radius
    n = B.shape[0]
    T, _, _, m, s, _, info = ztrsen(select.astype(np.int32), T, Z, job="E", wantq=0, lwork=max(1, n * n // 2))
    m = int(m)
    nu = float(np.linalg.norm(np.triu(T[:m, :m], 1), 2))
    if info != 0 or not s > 0:  # the selected eigenvalues are not separated from the rest, to rounding
        return float("inf"), nu, m
    return 1.0 / float(s), nu, m


def _accuracy(W: np.ndarray, eig: np.ndarray) -> tuple[float, float]:
    """The condition number of W's top eigenvalue and the error estimate of rho it gives.

    B is W balanced as dgeev balances it (dgebal): permuted to ``[[T1, X, Y], [0, B22, Z], [0, 0, T3]]``
    with T1, T3 upper triangular, and B22 scaled. W's zeros are exact (an input that cannot reach an output
    in a batch leaves it exactly 0), so the eigenvalues dgebal isolates on the diagonal of T1 and T3 are
    W's diagonal entries, condition 1, and those of B22 do not depend on the rest. Rounding perturbs B by
    about ``delta = n eps ||B||_1`` (n = the size of W): dgeev's backward error is p(n) eps ||B|| (LAPACK
    Users' Guide §4.8.1 takes p(n) = 1), and W's n columns are n batches of the core, each rounded on its
    own; tests/python/test_analysis.py checks that rho from two independent constructions of W and from
    two LAPACK builds agree within the estimate. In B22, the top eigenvalue, with the computed
    eigenvalues within CLUSTER ||B||_1 of it (m in all: a multiple one), has right and left invariant
    subspaces X, Y; its condition is the norm of their spectral projector, ``1 / sigma_min(Y^H X)`` for
    orthonormal X, Y, which for a simple eigenvalue is ``||x|| ||y|| / |y^H x|`` (Golub & Van Loan, Matrix
    Computations, 4th ed., §7.2.2). X and Y come from inverse iteration (one LU), or where that does not
    converge, from the ordered Schur form (:func:`_by_schur`). Its error estimate is ``theta = condition
    delta`` for m = 1 (first order, as in the Users' Guide) and, for a multiple eigenvalue,
    Henrici's bound (:func:`_henrici`) for its m x m block perturbed by theta: a defective eigenvalue moves
    like the m-th root of the perturbation, a semisimple one like theta. rho's error is how far the larger
    of the two tops (isolated, B22) can move. Where the condition is huge (beyond ~1e12), the eigenvectors
    are not determined in double either, and the condition is only an order of magnitude."""
    from scipy.linalg.lapack import dgebal

    n = W.shape[0]
    B, lo, hi = dgebal(W, scale=1, permute=1)[:3]
    size = float(np.abs(B).sum(axis=0).max())  # ||B||_1, LAPACK's ABNRM
    delta = n * EPS * size
    if size == 0:
        return 1.0, 0.0
    isolated = np.r_[np.diag(B)[:lo], np.diag(B)[hi + 1 :]]
    rest = list(eig)
    for d in isolated:  # dgeev reads these off the diagonal: the same numbers
        rest.pop(int(np.argmin(np.abs(np.asarray(rest) - d))))
    parts = []  # (top modulus, condition, error) of the isolated eigenvalues and of B22
    if isolated.size:
        parts.append((float(np.max(np.abs(isolated))), 1.0, delta))
    if rest:
        middle = np.asarray(rest)
        condition, error = _block_accuracy(B[lo : hi + 1, lo : hi + 1], middle, size, delta)
        parts.append((float(np.max(np.abs(middle))), condition, error))
    rho = max(p[0] for p in parts)
    error = max(max(p[0] + p[2] for p in parts) - rho, rho - max(p[0] - p[2] for p in parts))
    return max(parts)[1], float(error)


def _block_accuracy(B: np.ndarray, eig: np.ndarray, size: float, delta: float) -> tuple[float, float]:
    """The condition of the top eigenvalue of B (eigenvalues `eig`) and its error under a perturbation
    of size `delta` (:func:`_accuracy`)."""
    top = eig[np.argmax(np.abs(eig))]
    cluster = eig[np.abs(eig - top) <= CLUSTER * size]
    m = cluster.size
    found = _by_inverse_iteration(B, cluster, CLUSTER * size)
    if found is None:
        condition, nu, m = _by_schur(B, CLUSTER * size)
    else:
        condition, nu = found
    return condition, _henrici(condition * delta, nu, m)


def _henrici(theta: float, nu: float, m: int) -> float:
    """How far an eigenvalue of ``D + N + E`` can lie from those of the m x m Schur form ``D + N``
    (``nu = ||N||_2``, ``theta = ||E||_2``): the largest delta with ``sum_{k<m} theta nu^k / delta^(k+1)
    >= 1``, the inequality in the proof of Henrici's theorem (Golub & Van Loan, Theorem 7.2.3), whose
    statement ``max(theta', theta'^(1/m))``, ``theta' = theta sum_{k<m} nu^k``, bounds it from above.
    theta for N = 0 (a semisimple eigenvalue), the m-th root of the perturbation for a defective one."""
    if m == 1 or nu == 0 or not math.isfinite(theta) or theta == 0:
        return theta

    def log_sum(logs: list[float]) -> float:
        top = max(logs)
        return top + math.log(sum(math.exp(x - top) for x in logs))

    terms = [math.log(theta) + k * math.log(nu) for k in range(m)]  # log(theta nu^k), k < m
    total = log_sum(terms)  # log theta'
    lo, hi = math.log(theta), max(total, total / m)
    for _ in range(40):  # bisection in log delta (the sum falls as delta grows), to 1e-12 of the range
        mid = 0.5 * (lo + hi)
        if log_sum([t - (k + 1) * mid for k, t in enumerate(terms)]) >= 0:
            lo = mid
        else:
            hi = mid
    return math.exp(hi)


def _certificate(m: _Map, e1: np.ndarray, method: str) -> Convergence:
    """rho, norm and the spectrum of one map, without the relaxed samples no input reaches.

    y(t) for t <= d, the plant's dead time, never depends on u: those rows of W are e(t) ->
    (1 + lambda(t)) e(t) alone, so W is, up to a permutation, block triangular, and leaving them
    out leaves the other eigenvalues as they are. Off the critical times they are an eigenvalue 1
    with the fixed reference that no tuning moves and that E_p does not see; a critical time there
    stays in (its eigenvalue 1 is real: that target can never be learnt). Predictions use all of W.
    With ny outputs, the same per output: y_j(t) for t <= r_j (:func:`_unreached`; ``min_i d_ji`` for
    A diagonal), entries (t-1) ny + j of e.
    """
    T, ny = m.task.T, m.ctl.model.ny
    n = T * ny
    critical = np.zeros(n, dtype=bool)
    critical[_critical(m.task, ny)] = True
    entry = np.arange(n)
    keep = np.flatnonzero((entry // ny + 1 > _unreached(m.plant, T)[entry % ny]) | critical)
    try:
        if method == "dense":
            W, U = (x.T for x in m.batch(np.eye(n)))  # row j of the output is W e_j: column j of W (U alike)
            if not np.isfinite(W).all():
                raise OverflowError
            reached = W[np.ix_(keep, keep)]
            eig, norm = _spectrum(reached)
            condition, error = _accuracy(reached, eig)
            rho = float(np.max(np.abs(eig)))
            return Convergence(
                rho, norm, eig, method, m.plant, m, e1, W, _U=U, rho_condition=condition, rho_error=error
            )
        from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigs

        R = len(keep)

        def reach(x: np.ndarray) -> np.ndarray:  # W[keep, keep] x: the map with zeros on the samples left out
            e = np.zeros(n)
            e[keep] = np.real(x)
            return m(e[None, :])[0, keep]

        op = LinearOperator((R, R), matvec=reach, dtype=float)
        k = min(ARPACK_EIGENVALUES, R - 2)
        try:
            eig = eigs(
                op,
                k=k,
                which="LM",
                ncv=min(R, ARPACK_NCV),
                maxiter=ARPACK_RESTARTS,
                tol=1e-10,
                return_eigenvectors=False,
                v0=np.ones(R),
            )
        except ArpackNoConvergence:
            return Convergence(_power(reach, R), None, np.array([], complex), "power", m.plant, m, e1)
        eig = eig[np.argsort(-np.abs(eig))]
        return Convergence(float(np.abs(eig[0])), None, eig, method, m.plant, m, e1)
    except OverflowError:
        return Convergence(
            float("inf"), None if method == "arpack" else float("inf"), np.array([], complex), method, m.plant, m, e1
        )


def convergence(
    ctl: IPILC,
    task: PointToPoint,
    reference: str = "updating",
    lambda0: float = DEFAULTS["lambda0"],
    plant=None,
    initial_reference=None,
    method: str = "auto",
    blas_threads: int | None = 1,
) -> Convergence:
    """The convergence certificate of a design: rho(W), ||W||_2 and the predicted E_p, before a run.

    Parameters
    ----------
    ctl : IPILC
        The design (its model is what the controller predicts with).
    task : PointToPoint
        The critical times (and targets, for the predicted E_p).
    reference : {'updating', 'fixed'}, optional
        As in :meth:`IPILC.run` (default 'updating').
    lambda0 : float or array_like, optional
        As in :meth:`IPILC.run`, in (-2, 0) for the updating reference (default -0.8); with ny
        outputs, one value or one per output.
    plant : Carima or sequence of Carima, optional
        The plant (default: the model), or a plant set (:func:`plant_set`): then the worst case
        is reported, with which plant gave it. Each with the model's outputs and inputs.
    initial_reference : {'smooth', 'linear', 'zero'} or array_like, optional
        ``r(., 1)`` of the run the predicted E_p is for (default 'smooth'); rho does not depend on it.
    method : {'auto', 'dense', 'arpack'}, optional
        Form W (T columns, T batches) and use all its eigenvalues, or find the largest with ARPACK
        on the map (one batch a product; the power estimate where ARPACK does not converge); 'auto'
        is dense up to a W of size T ny = DENSE_LIMIT (1000).
    blas_threads : int or None, optional
        BLAS threads while it runs (default 1: these problems never gain from more, and lose to
        oversubscription on a busy machine); None leaves BLAS as configured.

    Returns
    -------
    Convergence
        ``rho``, ``norm``, ``converges``, ``monotone``, ``rate``, ``iterations_to(tol)``,
        ``predicted(k)``, ``plot()``; how well double precision determines rho: ``rho_condition``,
        ``rho_error``, ``rho_determined``, ``rho_bound``.

    Raises
    ------
    TypeError
        If an argument has the wrong type.
    ValueError
        With the core's message for a bad lambda0, task or design; for an empty plant set.

    Notes
    -----
    The certificate is exact for the linear loop: no noise or disturbance, no faults, no actuator
    limits, the model fixed (no ``adapt=``), every batch from rest. ``rho < 1`` is convergence of
    the error at the critical times and of the relaxed reference; the full state (u, y, r) also has
    T - s eigenvalues at exactly 1, a family of fixed points, which rho(W) leaves out. So are the
    relaxed samples t <= d of the plant's dead time d: no input reaches them, their rows of W are
    ``(1 + lambda(t)) e(t)`` alone, and with the fixed reference they would put an eigenvalue 1
    in W that no tuning can move. A critical time inside the dead time stays in: its eigenvalue 1
    is real (that target can never be learnt), and the certificate says it does not converge.
    An eigenvalue of a non-normal W can be so sensitive to rounding that double precision does not
    determine it: on case 1 with the fixed reference, rho differs in the second decimal between two
    constructions of W and two LAPACK builds, while the norm agrees to rounding (docs/tuning.md).
    The certificate estimates rho's error from the condition of the top eigenvalue (``rho_error``);
    where it is not small against ``1 - rho`` (``rho_determined`` False), it says so and certifies by
    the norm instead (``converges`` is then ``||W||_2 < 1``, ``rho_bound`` the norm). The matrix-free
    path has no condition (no left eigenvectors without the map's adjoint): ``rho_determined`` is None
    there. The transient, not rho, decides what a run does when the norm is orders of magnitude
    above 1 (docs/tuning.md).

    With ny outputs and nu inputs, W is the map of the stacked error of all outputs, T ny square and
    time-major as the core's batch: entry ``(t-1) ny + j`` is output j at sample t = 1..T. It is built
    the same way, one batch of the multivariable controller per unit vector; E_p sums each output's
    critical times; the samples left out are, per output, those no input reaches (``t <= min_i d_ji``
    for a diagonal A; docs/tuning.md).

    Examples
    --------
    >>> from ipilc import paper_case
    >>> case = paper_case("stable")
    >>> cert = convergence(IPILC(case.model, **case.tuning), case.task)
    >>> cert.converges, round(cert.rho, 4)
    (True, 0.4402)
    """
    if not isinstance(ctl, IPILC):
        raise TypeError(f"ctl must be an ipilc.IPILC, got {type(ctl).__name__}")
    _, lam, r_init, _, _ = check_run(ctl.model, task, 1, reference, lambda0, initial_reference, None, None)
    plants = _plants(plant, ctl.model)
    if method not in ("auto", "dense", "arpack"):
        raise ValueError(f"method must be 'auto', 'dense' or 'arpack', got {method!r:.40}")
    T = task.T
    n = T * ctl.model.ny  # the size of W
    if method == "auto":
        method = "dense" if n <= DENSE_LIMIT else "arpack"
    if method == "arpack" and n - max(int(_unreached(p, T).sum()) for p in plants) < 4 + task.s:
        method = "dense"
    _announce(ctl, T, len(plants), method)
    # e_1 = r(., 1) - y(., 0), y(., 0) = 0 from rest; ny outputs: time-major
    e1 = np.ravel(ctl.initial_reference(task, r_init)[1:])
    # A plant set keeps W and U (2 n^2 values each) for its predictions only up to KEEP_W_BYTES, and
    # drops each as soon as it is made when they would not fit (predictions then run batches of the map).
    keep = len(plants) == 1 or 16 * n * n * len(plants) <= KEEP_W_BYTES
    with _blas(blas_threads):
        certs = []
        for p in plants:
            c = _certificate(_Map(ctl, task, reference, lam, p), e1, method)
            if not keep:  # c then holds no W: the one made is freed before the next plant's
                c = dataclasses.replace(c, _W=None, _U=None)
            certs.append(c)
    if len(certs) == 1 and (plant is None or isinstance(plant, Carima)):
        return certs[0]
    rhos = np.array([c.rho for c in certs])
    worst = int(np.argmax(rhos))
    w = certs[worst]
    norms = [c.norm for c in certs]
    norm = None if any(n is None for n in norms) else max(n for n in norms if n is not None)  # the largest
    conditions = [c.rho_condition for c in certs if c.rho_condition is not None]
    errors = [c.rho_error for c in certs if c.rho_error is not None]
    return Convergence(
        w.rho,
        norm,
        w.eigenvalues,
        w.method,
        w.plant,
        w._map,
        e1,
        w._W,
        worst,
        rhos,
        tuple(certs),
        w._U,
        rho_condition=max(conditions) if conditions else None,
        rho_error=max(errors) if errors else None,
    )


def _integers(name: str, pair) -> tuple[int, int]:
    lo, hi = (samples(name, x) for x in pair)
    if lo > hi:
        raise ValueError(f"{name} = ({lo}, {hi}): the lower bound exceeds the upper")
    return lo, hi


def _bounds(name: str, pair) -> tuple[float, float]:
    if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
        raise TypeError(f"{name} must be a pair (low, high), got {pair!r:.40}")
    lo, hi = (number(name, x) for x in pair)
    if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
        raise ValueError(f"{name} = ({lo}, {hi}) must be finite with low <= high")
    return lo, hi


def _shifted(model: Carima, gain: float, delay: int, a_factor=None, b_factor=None) -> Carima:
    a = model.a * (1.0 if a_factor is None else a_factor)
    b = model.b * gain * (1.0 if b_factor is None else b_factor)
    if delay > 0:
        b = np.r_[np.zeros(delay), b]
    elif delay < 0:
        b = b[-delay:]
    return Carima(np.r_[1.0, a], b, a_full=True, dt=model.dt)


def _per_channel(name: str, x, ny: int, nu: int, whole: bool) -> np.ndarray:
    """A (low, high) pair for every channel, or one per channel, shape (ny, nu, 2): as (ny, nu, 2)."""
    check = _integers if whole else _bounds
    if np.shape(x) == (2,):
        return np.broadcast_to(np.array(check(name, x)), (ny, nu, 2))
    if np.shape(x) != (ny, nu, 2):
        raise ValueError(
            f"{name} must be a pair (low, high) for every channel or one per channel, shape ({ny}, {nu}, 2); "
            f"got shape {np.shape(x)}"
        )
    return np.array([[check(f"{name}[{j}, {i}]", x[j][i]) for i in range(nu)] for j in range(ny)])


def _shifted_channels(model: Carima, gains: np.ndarray, delays: np.ndarray, a_factor=None, b_factor=None) -> Carima:
    """The MIMO model with channel (j, i) of B (``b[:, j, i]``) scaled by gains[j, i] and delayed by
    delays[j, i] samples (negative: its leading zeros removed); A and B scaled entry by entry by the factors."""
    A = model.a_blocks * (1.0 if a_factor is None else a_factor)
    B = model.b_blocks * (1.0 if b_factor is None else b_factor)
    ny, nu = model.ny, model.nu
    out = np.zeros((model.m + max(0, int(delays.max())), ny, nu))
    for j in range(ny):
        for i in range(nu):
            d = int(delays[j, i])
            channel = B[:, j, i] * gains[j, i]
            channel = np.r_[np.zeros(d), channel] if d > 0 else channel[-d:]
            out[: channel.size, j, i] = channel
    used = np.flatnonzero(out.any(axis=(1, 2)))
    out = out[: used[-1] + 1]  # no trailing zero blocks (every delay negative)
    return Carima(np.concatenate([np.eye(ny)[None], A]), out, a_full=True, dt=model.dt)


def _channel_set(model: Carima, gain, delay, c: float | None, samples: int | None, rng) -> list[Carima]:
    """plant_set for ny outputs and nu inputs (its docstring)."""
    ny, nu = model.ny, model.nu
    g = _per_channel("gain", (1.0, 1.0) if gain is None else gain, ny, nu, False)
    d = _per_channel("delay", (0, 0) if delay is None else delay, ny, nu, True)
    if np.any(g[..., 0] <= 0):
        raise ValueError("gain: the factors must be positive (a sign change is not a neighbour)")
    dead = model.delays
    for j, i in zip(*np.nonzero(d[..., 0] < -dead)):
        raise ValueError(
            f"delay[{j}, {i}] low = {d[j, i, 0]} removes more than channel ({j}, {i})'s {dead[j, i]} sample(s) of "
            "dead time"
        )
    ones, zeros = np.ones((ny, nu)), np.zeros((ny, nu), dtype=int)
    if samples is None:
        if c is not None:
            raise ValueError("coefficients= draws each coefficient: give samples=")
        plants = [_shifted_channels(model, ones, zeros)]
        for j in range(ny):
            for i in range(nu):  # one channel at a time, the others nominal
                for di in range(d[j, i, 0], d[j, i, 1] + 1):
                    if di != 0:
                        plants.append(_shifted_channels(model, ones, np.where(_unit(ny, nu, j, i), di, zeros)))
                for gi in sorted({g[j, i, 0], g[j, i, 1]} - {1.0}):
                    plants.append(_shifted_channels(model, np.where(_unit(ny, nu, j, i), gi, ones), zeros))
        return plants
    samples = integer("samples", samples, 1)
    out = []
    for _ in range(samples):
        gi = rng.uniform(g[..., 0], g[..., 1])
        di = rng.integers(d[..., 0], d[..., 1] + 1)
        fa = None if c is None else rng.uniform(1 - c, 1 + c, model.a_blocks.shape)
        fb = None if c is None else rng.uniform(1 - c, 1 + c, model.b_blocks.shape)
        out.append(_shifted_channels(model, gi, di, fa, fb))
    return out


def _unit(ny: int, nu: int, j: int, i: int) -> np.ndarray:
    mask = np.zeros((ny, nu), dtype=bool)
    mask[j, i] = True
    return mask


def plant_set(
    model, gain=None, delay=None, coefficients=None, samples: int | None = None, seed=None, sigma: float = 1.0
) -> list[Carima]:
    """Plants around a nominal model, for a robust certificate (``convergence(..., plant=set)``).

    Parameters
    ----------
    model : Carima or identify.ArxResult
        The nominal model, or a fitted one (SISO): then the plants are drawn from the normal
        distribution of its parameters (``covariance``, scaled by `sigma`), and `samples` is required.
    gain : (low, high), optional
        Relative bounds on the gain: b scaled by a factor in [low, high] (e.g. (0.8, 1.2)). With ny
        outputs and nu inputs, per channel: channel (j, i) of B (``b[:, j, i]``) scaled, its gain
        where A is diagonal; one pair for every channel, or an array (ny, nu, 2) of them.
    delay : (low, high) of int, optional
        Extra dead time in samples, added to b's (negative: removes leading zeros of b). MIMO: per
        channel as gain, each channel's own leading zeros.
    coefficients : float, optional
        Relative bound on each coefficient: every a_i, b_i scaled by its own factor in
        [1 - c, 1 + c]; needs `samples`.
    samples : int, optional
        Draw this many plants at random (uniform in the bounds; MIMO: every channel at once, each
        on its own). Default: the grid of the bounds' corners, the nominal gain included (gain in
        {low, 1, high} if 1 lies between), every delay. MIMO: the nominal model, then one channel at
        a time with the others nominal, channel (j, i) in order: each delay of its range but 0, then
        its gain at low and high but 1 (a grid of every channel's corners would be their product:
        6561 plants for a 2 x 2 with three gains and three delays a channel); on the Wood-Berry
        column, ``plant_set(column, gain=(0.8, 1.2), delay=(-1, 1))`` is docs/mimo.md's panel.
    seed : int or numpy.random.Generator, optional
        For the draws.
    sigma : float, optional
        With a fitted model: how many standard deviations the draws spread (default 1); finite, > 0,
        and small enough that every drawn coefficient is a float.

    Returns
    -------
    list of Carima

    Raises
    ------
    ValueError
        For bounds out of order, a delay that removes more than b's leading zeros, coefficients
        (or a fitted model) without samples, or a sigma that is not finite and > 0 or spreads a
        drawn coefficient beyond the float range (the message gives the largest sigma that fits).
    """
    rng = np.random.default_rng(seed)
    if isinstance(model, ArxResult):
        if samples is None:
            raise ValueError("plants from a fitted model are drawn: give samples=")
        if gain is not None or delay is not None or coefficients is not None:
            raise ValueError(
                "with a fitted model, the plants come from its covariance: give no gain, delay or coefficients"
            )
        samples = integer("samples", samples, 1)
        sigma = number("sigma", sigma)
        mean, std = model.parameters, model.std
        unit = np.where(std > 0, std, 1.0)  # drawn in units of each std: NumPy's check of the covariance is absolute
        corr = model.covariance / np.outer(unit, unit)
        spread = unit * rng.multivariate_normal(np.zeros_like(mean), corr, size=samples)  # N(0, covariance)
        with np.errstate(over="ignore", invalid="ignore"):
            thetas = mean + sigma * spread  # N(mean, sigma^2 covariance), without squaring sigma
        if not (sigma > 0 and np.all(np.isfinite(thetas))):
            with np.errstate(divide="ignore", over="ignore"):  # inf: no finite sigma overflows that coefficient
                limit = np.min((np.finfo(float).max - np.abs(mean)) / np.max(np.abs(spread), axis=0))
            bound = (
                f" and at most {limit:.3g} for these draws (beyond, a drawn coefficient overflows; the "
                f"largest standard deviation is {np.max(std):.3g})"
            )
            raise ValueError(f"sigma = {sigma:g} must be finite, > 0" + (bound if np.isfinite(limit) else ""))
        na, dead = model.na, model.delay
        return [
            Carima(np.r_[1.0, th[:na]], np.r_[np.zeros(dead), th[na:]], a_full=True, dt=model.model.dt) for th in thetas
        ]
    if isinstance(model, MimoArxResult):
        raise ValueError(
            "plants drawn from a multivariable fit's covariance are SISO only so far: give its model (fit.model) "
            "with gain= and delay= per channel"
        )
    if not isinstance(model, Carima):
        raise TypeError(f"model must be an ipilc.Carima or an identify.ArxResult, got {type(model).__name__}")
    c = None if coefficients is None else number("coefficients", coefficients)
    if c is not None and not (0 <= c < 1):
        raise ValueError(f"coefficients = {c} must lie in [0, 1)")
    if not model.is_siso:
        return _channel_set(model, gain, delay, c, samples, rng)
    g = (1.0, 1.0) if gain is None else _bounds("gain", gain)
    if g[0] <= 0:
        raise ValueError(f"gain = {g}: the factors must be positive (a sign change is not a neighbour)")
    d = (0, 0) if delay is None else _integers("delay", delay)
    if d[0] < -model.delay:
        raise ValueError(f"delay low = {d[0]} removes more than the model's {model.delay} sample(s) of dead time")
    if samples is None:
        if c is not None:
            raise ValueError("coefficients= draws each coefficient: give samples=")
        gains = sorted({g[0], g[1]} | ({1.0} if g[0] <= 1 <= g[1] else set()))
        return [_shifted(model, gi, di) for di in range(d[0], d[1] + 1) for gi in gains]
    samples = integer("samples", samples, 1)
    out = []
    for _ in range(samples):
        gi = rng.uniform(*g)
        di = int(rng.integers(d[0], d[1] + 1))
        fa = None if c is None else rng.uniform(1 - c, 1 + c, model.n)
        fb = None if c is None else rng.uniform(1 - c, 1 + c, model.m)
        out.append(_shifted(model, gi, di, fa, fb))
    return out


def _grid(x) -> list:
    return list(x) if isinstance(x, (Sequence, np.ndarray)) and not isinstance(x, str) else [x]


def _evaluate(model: Carima, task: PointToPoint, plants, reference: str, tol: float, batches: int, point: dict) -> dict:
    """One tuning of the grid: its certificate's numbers, or the reason it is invalid (picklable)."""
    row: dict[str, Any] = dict(point, rho=np.nan, rho_error=np.nan, rho_bound=np.nan, norm=np.nan, iterations=np.nan)
    row.update(transient=np.nan, peak_input=np.nan, worst=-1, error="")
    try:
        ctl = IPILC(model, N=point["N"], M=point["M"], Q=point["Q"], S=point["S"], gamma=point["gamma"])
        cert = convergence(ctl, task, reference, point["lambda0"], plant=plants)
    except (ValueError, TypeError, OverflowError) as exc:
        row["error"] = str(exc)
        return row
    k = cert.iterations_to(tol) if cert.rho < 1 else None  # from W's products, which rounding leaves as they are
    norms = [c.norm for c in cert.cases] if cert.cases else [cert.norm]
    known = [n for n in norms if n is not None]
    row.update(
        rho=cert.rho,
        rho_error=np.nan if cert.rho_error is None else cert.rho_error,
        rho_bound=cert.rho_bound,
        norm=max(known) if len(known) == len(norms) else np.nan,
        iterations=np.nan if k is None else k,
        transient=cert.transient(batches),
        peak_input=cert.peak_input(batches),
        worst=-1 if cert.worst is None else cert.worst,
    )
    return row


def _apply(fn: Callable, chunk: list) -> list:
    return [fn(x) for x in chunk]


def map_on(executor, fn: Callable, items: list, tasks: int | None = None) -> list:
    """``[fn(x) for x in items]``, serially or on an executor: the one place where :func:`tune` and
    ``reproduce.robustness`` go parallel.

    Parameters
    ----------
    executor : concurrent.futures.Executor or dask.distributed.Client or None
        None runs serially. Otherwise BLAS is held to one thread per task in this process while it
        runs; a Client is used through its ``get_executor()``.
    fn : callable
        Applied to each item; it must pickle for a process-based executor.
    items : list
        The arguments.
    tasks : int, optional
        Send the items in about this many chunks (default: one task an item).

    Returns
    -------
    list
        The results, in the order of `items`.
    """
    if executor is None:
        return [fn(x) for x in items]
    if hasattr(executor, "get_executor"):  # a dask.distributed Client (its workers run BLAS on one thread)
        executor = executor.get_executor()
    size = 1 if tasks is None else max(1, -(-len(items) // tasks))
    chunks = [items[i : i + size] for i in range(0, len(items), size)]
    with _blas(1):  # one BLAS thread per task: threads of this process share the cores
        return [y for part in executor.map(functools.partial(_apply, fn), chunks) for y in part]


TUNE_TASKS = 64  # an executor gets the grid in about this many chunks


@dataclass(frozen=True, repr=False)
class Tuned:
    """What :func:`tune` found.

    Attributes
    ----------
    ctl : IPILC or None
        The best design of the grid (None if no point was valid).
    lambda0 : float or None
        Its lambda0.
    certificate : Convergence or None
        Its certificate (on the plant set, if one was given).
    table : pandas.DataFrame or numpy.recarray
        One row per grid point: N, M, Q, S, lambda0, gamma, rho, rho_error (NaN: unknown), rho_bound
        (what it is ranked by: rho, or ``||W||_2`` where rho is not determined), norm (worst over the
        plant set), iterations (to `tol`, NaN if not reached), transient (the largest predicted E_p over the
        first `batches`), peak_input (the largest predicted ``|u|`` over them), worst (plant index,
        -1 for none), error (why a point is invalid, or '').
    objective : str
        'rho', 'iterations', 'norm' or 'transient'.
    require : str or None
        What the recommendation had to meet ('monotone', 'converges' or None).
    met : bool
        Whether some point of the grid met `require` (if not, the recommendation is the point
        nearest to it, and tune warned).
    simulated : list of dict or None
        With ``constraints=``: the recommended design run under them on each plant of the set for
        `batches` batches: ``E_p`` (the last batch's), ``peak_input``, ``relaxed`` (samples),
        ``diverged_at``; else None.
    """

    ctl: IPILC | None
    lambda0: float | None
    certificate: Convergence | None
    table: Any
    objective: str
    require: str | None = None
    met: bool = True
    simulated: list | None = None

    def __repr__(self) -> str:
        return f"Tuned({self.ctl!r}, lambda0={self.lambda0}, {self.certificate!r}, {len(self.table)} points)"


def _table(rows: list[dict]):
    columns = ["N", "M", "Q", "S", "lambda0", "gamma", "rho", "rho_error", "rho_bound", "norm", "iterations"]
    columns += ["transient", "peak_input"]
    columns += ["worst", "error"]
    try:
        import pandas as pd
    except ImportError:
        return np.rec.fromrecords([tuple(r[c] for c in columns) for r in rows], names=columns)  # type: ignore[call-overload]
    return pd.DataFrame(rows, columns=columns)


def tune(
    model: Carima,
    task: PointToPoint,
    plants=None,
    N=DEFAULTS["N"],
    M=DEFAULTS["M"],
    Q=DEFAULTS["Q"],
    S=DEFAULTS["S"],
    lambda0=DEFAULTS["lambda0"],
    gamma=DEFAULTS["gamma"],
    reference: str = "updating",
    objective: str = "rho",
    tol: float = 1e-6,
    executor=None,
    blas_threads: int | None = 1,
    require: str | None = "monotone",
    max_input: float | None = None,
    constraints=None,
    batches: int = TRANSIENT_BATCHES,
) -> Tuned:
    """The best tuning over a grid, by its convergence certificate, serially, on threads or a cluster.

    Parameters
    ----------
    model : Carima
        The model the controller predicts with.
    task : PointToPoint
        The critical times and targets.
    plants : Carima or sequence of Carima, optional
        The plant or plant set each tuning is certified on (default: the model); the worst case
        counts.
    N, M : int or sequence of int, optional
        Horizons to try (default 4 and 3).
    Q, S : float or sequence of float, optional
        Weights to try, as multiples of the identity (default 5 and 1).
    lambda0 : float or sequence of float, optional
        Rates of the updating reference to try (default -0.8; ignored with the fixed one).
    gamma : float or sequence of float, optional
        Learning gains to try (default 1).
    reference : {'updating', 'fixed'}, optional
        As in :meth:`IPILC.run`.
    objective : {'rho', 'iterations', 'norm', 'transient'}, optional
        Among the points that meet `require`: minimise rho (worst case; ``||W||_2`` for a point whose
        rho double precision does not determine: ``Convergence.rho_bound``), the predicted batches to
        reach E_p <= `tol` (ties: rho_bound), ``||W||_2``, or the largest predicted E_p over the first
        `batches` (default 'rho').
    tol : float, optional
        The E_p of the 'iterations' column and objective (default 1e-6).
    executor : concurrent.futures.Executor or dask.distributed.Client, optional
        Where the points run: None (serially), any Executor (a ThreadPoolExecutor uses every core:
        the map and LAPACK release the GIL, and BLAS is held to one thread per task while it runs),
        or a Dask Client (``pip install ipilc[distributed]``). The grid goes in about 64 chunks.
    blas_threads : int or None, optional
        BLAS threads while a serial tuning runs, as in :func:`convergence` (default 1); an
        executor's tasks run with one each, whatever this is.
    require : {'monotone', 'converges'} or None, optional
        What the recommended design must meet on every plant of the set (default 'monotone':
        ``||W||_2 < 1``, so that ``|e_k|_2`` falls every batch from any start; 'converges': rho < 1,
        ``||W||_2 < 1`` where rho is not determined, which allows a transient of any size first).
        When no point meets it, the point nearest to it (the smallest norm, or the smallest
        rho_bound) is recommended, with a UserWarning.
    max_input : float, optional
        The input magnitude the plant can take (an actuator's range): a UserWarning when the
        recommendation's predicted peak input (over the plant set, the first `batches`) exceeds it.
    constraints : ipilc.Constraints, optional
        Run the recommendation under these actuator limits on every plant of the set (``simulated``).
    batches : int, optional
        The first batches that transient, peak_input and the simulation cover (default 30).

    Returns
    -------
    Tuned
        ``ctl``, ``lambda0``, ``certificate`` and the whole ``table``.

    Raises
    ------
    ValueError
        For an unknown objective, requirement or reference, or an empty grid. Invalid grid points
        are reported in the table (``error``), not raised.

    Warns
    -----
    UserWarning
        When the recommendation is not monotone (``||W||_2 >= 1`` on some plant, or unknown), or its
        predicted peak input exceeds `max_input`.
    """
    if not isinstance(model, Carima):
        raise TypeError(f"model must be an ipilc.Carima, got {type(model).__name__}")
    if not isinstance(task, PointToPoint):
        raise TypeError(f"task must be an ipilc.PointToPoint, got {type(task).__name__}")
    if objective not in ("rho", "iterations", "norm", "transient"):
        raise ValueError(f"objective must be 'rho', 'iterations', 'norm' or 'transient', got {objective!r:.40}")
    if require not in ("monotone", "converges", None):
        raise ValueError(f"require must be 'monotone', 'converges' or None, got {require!r:.40}")
    batches = integer("batches", batches, 1)
    if max_input is not None:
        max_input = number("max_input", max_input)
    if reference not in ("updating", "fixed"):
        raise ValueError(f"reference must be 'updating' or 'fixed', got {reference!r:.40}")
    tol = number("tol", tol)
    plants = None if plants is None else _plants(plants, model)
    lambdas = _grid(lambda0) if reference == "updating" else [DEFAULTS["lambda0"]]
    names = ("N", "M", "Q", "S", "lambda0", "gamma")
    axes = [_grid(N), _grid(M), _grid(Q), _grid(S), lambdas, _grid(gamma)]
    points = [dict(zip(names, p)) for p in itertools.product(*axes)]
    if not points:
        raise ValueError("the grid is empty: every parameter needs at least one value")
    evaluate = functools.partial(_evaluate, model, task, plants, reference, tol, batches)
    with _blas(blas_threads if executor is None else None):  # an executor's tasks: one thread each (map_on)
        rows = map_on(executor, evaluate, points, TUNE_TASKS)
    valid = [i for i, r in enumerate(rows) if not r["error"]]
    table = _table(rows)
    if not valid:
        return Tuned(None, None, None, table, objective, require, False)

    def finite(x: float) -> float:
        return x if np.isfinite(x) else np.inf

    def key(i: int) -> tuple:  # rho_bound, not rho: a rho that double does not determine ranks by its norm
        r = rows[i]
        if objective == "iterations":
            return (finite(r["iterations"]), r["rho_bound"], i)
        if objective == "norm":
            return (finite(r["norm"]), r["rho_bound"], i)
        if objective == "transient":
            return (finite(r["transient"]), r["rho_bound"], i)
        return (r["rho_bound"], i)

    measure = {"monotone": "norm", "converges": "rho_bound"}.get(require or "")
    unknown = measure == "norm" and not any(np.isfinite(rows[i]["norm"]) for i in valid)
    if unknown:
        warnings.warn(
            f"require='monotone' cannot be checked: ||W||_2 is unknown on the matrix-free path (T = {task.T} > "
            f"DENSE_LIMIT = {DENSE_LIMIT}); recommending among the points that converge (rho < 1) instead",
            UserWarning,
            stacklevel=2,
        )
        measure = "rho_bound"
    candidates = [i for i in valid if not measure or finite(rows[i][measure]) < 1]
    met = bool(candidates)
    if not met:  # nothing meets the requirement: the point nearest to it (the objective breaks ties)
        nearest = min(valid, key=lambda i: (finite(rows[i][measure]), key(i)))
        candidates = [nearest]
        smallest = "||W||_2" if measure == "norm" else "rho (||W||_2 where rho is not determined)"
        warnings.warn(
            f"no point of the grid is {'monotone' if measure == 'norm' else 'convergent'} over the plant set: "
            f"recommending the one with the smallest {smallest} ({rows[nearest][measure]:.4g}); widen the grid "
            "(a smaller S, a longer N) or narrow the plant set",
            UserWarning,
            stacklevel=2,
        )
    best = rows[min(candidates, key=key)]
    ctl = IPILC(model, N=best["N"], M=best["M"], Q=best["Q"], S=best["S"], gamma=best["gamma"], constraints=constraints)
    lam = best["lambda0"] if reference == "updating" else None
    lam_run = DEFAULTS["lambda0"] if lam is None else lam
    unconstrained = IPILC(model, N=best["N"], M=best["M"], Q=best["Q"], S=best["S"], gamma=best["gamma"])
    cert = convergence(unconstrained, task, reference, lam_run, plant=plants)
    if not finite(best["norm"]) < 1 and not unknown and not (require == "monotone" and not met):  # (warned)
        warnings.warn(
            f"the recommended design is not monotone (||W||_2 = {best['norm']:.4g} >= 1 over the plant set, or "
            f"unknown): its E_p may grow before it falls (predicted peak {best['transient']:.4g} in the first "
            f"{batches} batches); require='monotone' asks for one that cannot",
            UserWarning,
            stacklevel=2,
        )
    if max_input is not None and not best["peak_input"] <= max_input:
        warnings.warn(
            f"the recommended design's predicted peak input {best['peak_input']:.4g} exceeds max_input = "
            f"{max_input:.4g} (over the plant set, the first {batches} batches)",
            UserWarning,
            stacklevel=2,
        )
    simulated = None
    if constraints is not None:
        simulated = []
        for p in plants or [model]:
            res = ctl.run(task, batches, reference=reference, lambda0=lam_run, plant=p, on_divergence="ignore")
            simulated.append(
                dict(
                    E_p=float(res.errors[-1]),
                    peak_input=float(np.max(np.abs(res.u))),
                    relaxed=0 if res.relaxed is None else int(np.sum(res.relaxed)),
                    diverged_at=res.diverged_at,
                )
            )
    return Tuned(ctl, lam, cert, table, objective, require, met, simulated)
