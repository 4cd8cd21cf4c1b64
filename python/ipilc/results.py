"""What a multi-batch run returns: one base for IPILC's and the lifted baselines' results, and
IPILC's own (for :meth:`IPILC.run` and the oracle's)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .model import PointToPoint
from .state import State

if TYPE_CHECKING:  # matplotlib and pandas are imported only when asked for
    import matplotlib.figure
    import pandas


@dataclass(frozen=True, repr=False)
class BatchResult:
    """E_p of every batch, and the signals of the batches that were kept.

    Row ``i`` of `y` and `u` is iteration ``k[i]`` (iterations count from 1); the time axis is
    ``t = 0..T``, with the input defined for ``t = 0..T-1`` only (docs/conventions.md §1).

    Attributes
    ----------
    errors : ndarray, shape (iterations,)
        ``E_p(k)`` of eq. (25), k = 1..iterations: the sum of squared errors at the critical times.
    y : ndarray, shape (kept, T+1), or (kept, T+1, ny) with ny outputs
        Outputs ``y(t, k)`` of the kept iterations.
    u : ndarray, shape (kept, T), or (kept, T, nu) with nu inputs
        Inputs ``u(t, k)`` of the kept iterations.
    k : ndarray of int, shape (kept,)
        The iteration numbers of the rows of `y` and `u`.
    task : PointToPoint
        The task the run tracked, with the sample time the model and the task agree on (``task.dt``,
        None when neither knows it): `dt` and `time`, and plot() and to_pandas() in seconds then.
    """

    errors: np.ndarray
    y: np.ndarray
    u: np.ndarray
    k: np.ndarray
    task: PointToPoint

    @property
    def iterations(self) -> int:
        """The number of batches run."""
        return int(self.errors.size)

    @property
    def t(self) -> np.ndarray:
        """The time axis ``0..T`` of `y` in samples (`u` has its first T entries)."""
        return np.arange(self.task.T + 1)

    @property
    def dt(self) -> float | None:
        """The sample time in seconds, or None when neither the model nor the task knows it."""
        return self.task.dt

    @property
    def time(self) -> np.ndarray | None:
        """The time axis in seconds, ``t dt``; None when dt is unknown."""
        return None if self.dt is None else self.t * self.dt

    def _signals(self) -> dict:
        """The per-sample signals beyond y and u, each (kept, T+1), for plot() and to_pandas()."""
        return {}

    def __repr__(self) -> str:
        last = self.errors[-1] if self.errors.size else float("nan")
        return (
            f"{type(self).__name__}(iterations={self.iterations}, T={self.task.T}, s={self.task.s}, "
            f"kept={self.k.size}, E_p(1)={self.errors[0]:.3e}, E_p({self.iterations})={last:.3e})"
        )

    def to_pandas(self) -> pandas.DataFrame:
        """The kept samples as a DataFrame indexed by (k, t), one column per signal; by (k, time),
        the time in seconds, when dt is known (``attrs["dt"]`` holds it).

        Columns ``y``, ``u`` (NaN at t = T, where no input exists) and, where the result has them,
        the others (``reference``). Needs pandas: ``pip install ipilc[pandas]``.

        Returns
        -------
        pandas.DataFrame
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("to_pandas() needs pandas: pip install ipilc[pandas]") from None
        kept, T1 = self.y.shape[:2]
        u = np.full((kept, T1, *self.u.shape[2:]), np.nan)
        u[:, :-1] = self.u
        columns = {"y": self.y, "u": u, **self._signals()}
        axis, name = (self.t, "t") if self.time is None else (self.time, "time")
        index = pd.MultiIndex.from_product([self.k, axis], names=["k", name])
        if self.y.ndim == 3:  # ny outputs, nu inputs: a channel level under each signal
            data = {(name, j): np.asarray(x)[..., j].ravel() for name, x in columns.items() for j in range(x.shape[2])}
            frame = pd.DataFrame(data, index=index)
            frame.columns = pd.MultiIndex.from_tuples(frame.columns, names=["signal", "channel"])
        else:
            frame = pd.DataFrame({name: np.asarray(x).ravel() for name, x in columns.items()}, index=index)
        frame.attrs["dt"] = self.dt
        return frame

    def plot(self, iterations: Sequence[int] | None = None) -> matplotlib.figure.Figure:
        """E_p against k, and y (with the targets), u and the other signals of chosen iterations.

        Parameters
        ----------
        iterations : sequence of int, optional
            Which kept iterations to draw (numbers k); default: the first and the last kept.

        Returns
        -------
        matplotlib.figure.Figure
        """
        import matplotlib.pyplot as plt

        ks = [int(self.k[0]), int(self.k[-1])] if iterations is None else [int(k) for k in iterations]
        rows = {int(k): i for i, k in enumerate(self.k)}
        missing = [k for k in ks if k not in rows]
        if missing:
            raise ValueError(f"iterations {missing} were not kept (kept: {self.k.tolist()}); run with keep='all'")
        signals = {"y": self.y, "u": self.u, **self._signals()}
        if self.y.ndim == 3:  # one panel per channel: y_1.., u_1.., reference_1..
            signals = {f"{name}_{j + 1}": x[..., j] for name, x in signals.items() for j in range(x.shape[2])}
        fig, axes = plt.subplots(1 + len(signals), 1, figsize=(7, 2.2 * (1 + len(signals))), constrained_layout=True)
        k_axis = np.arange(self.iterations) + int(self.k[-1]) - self.iterations + 1  # k[-1]: the last batch
        positive = np.where(self.errors > 0, self.errors, np.nan)
        axes[0].semilogy(k_axis, positive, "o-", ms=3)
        axes[0].set(xlabel="iteration k", ylabel="E_p(k), eq. (25)")
        scale, xlabel = (1.0, "t (samples)") if self.dt is None else (self.dt, "time (s)")
        for ax, (name, x) in zip(axes[1:], signals.items()):
            for k in dict.fromkeys(ks):
                ax.plot(np.arange(x.shape[1]) * scale, x[rows[k]], label=f"k = {k}")
            if name == "y":
                ax.plot(self.task.times * scale, self.task.values, "kx", label="targets")
            elif name.startswith("y_"):  # output j's own points
                times, values = self.task.per_output[int(name[2:]) - 1]
                ax.plot(times * scale, values, "kx", label="targets")
            ax.set(xlabel=xlabel, ylabel=name)
            ax.legend(fontsize="small")
        return fig


class OutputViolations(NamedTuple):
    """The output limits broken in each batch (:class:`Constraints` ``y_min``, ``y_max``).

    Attributes
    ----------
    predicted : ndarray of int, shape (iterations,)
        Samples whose predicted outputs could not be kept within the limits with the input bounds:
        their QP was solved soft, breaking the limits as little as its penalty weighs.
    measured : ndarray of int, shape (iterations,)
        Outputs y_o(t,k), t = 1..T, measured past their limits (beyond 1024 ulps of rounding).
    """

    predicted: np.ndarray
    measured: np.ndarray


@dataclass(frozen=True, repr=False)
class Result(BatchResult):
    """What :meth:`IPILC.run` returns (a :class:`BatchResult`), with the reference and the faults.

    Attributes
    ----------
    reference : ndarray, shape (kept, T+1)
        The reference ``r(t, k)`` used in each kept iteration (eqs. 7-8).
    faults : ndarray of int, shape (iterations,)
        Samples of each batch whose fallback ``u(t, k-1)`` was used (a non-finite value).
    y_measured : ndarray, shape (kept, T+1)
        What the controller measured: ``y + noise`` with measurement noise (`y` is then the plant's
        own output), else `y` itself. ``errors`` are computed, as on a plant, from it; the E_p of
        the true output is ``task.error(y)``.
    state : State or None
        The learned state after the last batch: ``run(..., state=result.state)`` continues the run.
        None after an adaptive run (the estimator's state is not kept in a State).
    models : list of Carima or None
        With ``adapt=``: the model the controller used in each batch (index k-1), the first the
        design's; None without adaptation.
    adaptation : dict or None
        With ``adapt=``: ``unexcited`` (batches not learnt from for want of excitation), ``faulty``
        (not learnt from: a lost measurement in it or in the batch before) and ``rejected``
        (estimates whose gains could not be formed); None without adaptation.
    diverged_at : int or None
        The first batch k the divergence guard flagged (E_p above ``divergence`` times ``sum
        y_r^2``, or the first E_p if larger; or an input overflow) or the supervisor found rising
        (:class:`Supervisor`), or None. With ``on_divergence='stop'`` the run ended there.
    stalled_at : int or None
        The first batch k the supervisor found stalled (:class:`Supervisor`), or None.
    relaxed : ndarray of int, shape (iterations,)
        Samples of each batch whose bounds admitted no solution and were relaxed (``v_max`` first,
        then ``du_max``; :class:`Constraints`); zeros without constraints.
    u_commanded : ndarray, shape (kept, T) or None
        With an ``actuator=`` that does not report back (``feedback=False``): what the controller
        commanded and remembers; ``u`` is what the plant got. None otherwise (they are the same).
    output_violations : OutputViolations or None
        With output limits: per batch, the samples whose predicted outputs could not keep them and
        the outputs measured past them; None without output limits.
    """

    reference: np.ndarray
    faults: np.ndarray
    y_measured: np.ndarray
    state: State | None
    models: list | None = None
    adaptation: dict | None = None
    diverged_at: int | None = None
    stalled_at: int | None = None
    relaxed: np.ndarray | None = None
    u_commanded: np.ndarray | None = None
    output_violations: OutputViolations | None = None

    def _signals(self) -> dict:
        return {"reference": self.reference}
