"""What a multi-batch run returns: one base for IPILC's and the lifted baselines' results."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from .model import PointToPoint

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
    y : ndarray, shape (kept, T+1)
        Outputs ``y(t, k)`` of the kept iterations.
    u : ndarray, shape (kept, T)
        Inputs ``u(t, k)`` of the kept iterations.
    k : ndarray of int, shape (kept,)
        The iteration numbers of the rows of `y` and `u`.
    task : PointToPoint
        The task the run tracked.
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
        """The time axis ``0..T`` of `y` (`u` has its first T entries)."""
        return np.arange(self.task.T + 1)

    def _signals(self) -> dict:
        """The per-sample signals beyond y and u, each (kept, T+1), for plot() and to_pandas()."""
        return {}

    def __repr__(self) -> str:
        last = self.errors[-1] if self.errors.size else float("nan")
        return (f"{type(self).__name__}(iterations={self.iterations}, T={self.task.T}, s={self.task.s}, "
                f"kept={self.k.size}, E_p(1)={self.errors[0]:.3e}, E_p({self.iterations})={last:.3e})")

    def to_pandas(self) -> "pandas.DataFrame":
        """The kept samples as a DataFrame indexed by (k, t), one column per signal.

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
        kept, T1 = self.y.shape
        u = np.full((kept, T1), np.nan)
        u[:, :-1] = self.u
        columns = {"y": self.y, "u": u, **self._signals()}
        index = pd.MultiIndex.from_product([self.k, self.t], names=["k", "t"])
        return pd.DataFrame({name: np.asarray(x).ravel() for name, x in columns.items()}, index=index)

    def plot(self, iterations: Sequence[int] | None = None) -> "matplotlib.figure.Figure":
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
        fig, axes = plt.subplots(1 + len(signals), 1, figsize=(7, 2.2 * (1 + len(signals))), constrained_layout=True)
        k_axis = np.arange(self.iterations) + int(self.k[-1]) - self.iterations + 1  # k[-1]: the last batch
        positive = np.where(self.errors > 0, self.errors, np.nan)
        axes[0].semilogy(k_axis, positive, "o-", ms=3)
        axes[0].set(xlabel="iteration k", ylabel="E_p(k), eq. (25)")
        for ax, (name, x) in zip(axes[1:], signals.items()):
            for k in dict.fromkeys(ks):
                ax.plot(np.arange(x.shape[1]), x[rows[k]], label=f"k = {k}")
            if name == "y":
                ax.plot(self.task.times, self.task.values, "kx", label="targets")
            ax.set(xlabel="t", ylabel=name)
            ax.legend(fontsize="small")
        return fig
