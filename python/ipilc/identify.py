"""A CARIMA model from recorded batches: ARX by least squares, and a choice of its orders.

Each batch starts at rest (conventions §1): the regressors before t = 0 are zero. A batch holds
inputs ``u(0..T-1)`` and outputs ``y(0..T)`` (as ``Result.u`` and ``Result.y``; outputs of the
same length as the inputs are accepted too). The model is the one of eq. (1):

    y(t) = -a1 y(t-1) - .. - a_na y(t-na) + b1 u(t-d-1) + .. + b_nb u(t-d-nb) + e(t)

with ``d`` samples of extra dead time (``Carima.b`` then starts with d zeros). With
``increments=True`` it is fitted to the differences between consecutive batches,
``A dy = B du`` (eq. 11): the model the controller itself uses, blind to any disturbance that
repeats every batch.

MIMO data (u of shape (K, T, nu), y of shape (K, T+1, ny), time-major as ``Result.u`` and
``Result.y`` of a MIMO run) get one MISO ARX per output j, each by the same least squares:

    y_j(t) = -a1 y_j(t-1) - .. - a_na y_j(t-na) + sum_i [b1 u_i(t-d_ji-1) + .. + b_nb u_i(t-d_ji-nb_ji)] + e_j(t)

its own denominator (A diagonal, as ``Carima.from_control`` writes a MIMO system) and an order and
a dead time per channel.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from itertools import product
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from . import _checks
from ._checks import integer, real_array, samples
from .model import Carima

__all__ = ["ArxResult", "MimoArxResult", "arx", "select_order", "OrderTable", "MimoOrderTable"]

_TINY = np.finfo(float).tiny  # the smallest normal float, 2.2e-308
_SMALLEST_UNIT = np.sqrt(_TINY)  # 1.5e-154: a parameter's unit below it, its variance underflows
_REGRESSOR_COPIES = 3  # the regressor, LAPACK's copy of it and the SVD's U, while arx solves


@dataclass(frozen=True)
class ArxResult:
    """What :func:`arx` found.

    Attributes
    ----------
    model : Carima
        The fitted model (``b`` starts with ``delay`` zeros).
    parameters : ndarray, shape (na + nb,)
        ``[a1..a_na, b1..b_nb]`` (the b after the dead time).
    covariance : ndarray, shape (na + nb, na + nb)
        Their covariance, ``sigma^2 (Phi' Phi)^-1`` (for white equation errors; with
        ``increments=True`` consecutive differences share a batch's noise, and it is optimistic:
        the normalised errors spread about 1.1-1.25 instead of 1).
    sigma : float
        The residual standard deviation (``RSS / (rows - parameters)``, square root).
    fit : float
        MATLAB ``compare``'s fit in percent, of the model simulated from the inputs (not one step
        ahead): ``100 (1 - ||y - y_sim|| / ||y - mean(y)||)``, pooled over every sample t >= 1 of
        every batch (``compare`` gives one per experiment); with ``increments=True``, of the
        differences. -inf where the simulated model overflows (an unstable fit).
    na, nb, delay : int
        The orders and the dead time.
    rows : int
        The number of equations (samples t >= 1 of every batch used).
    rss : float
        The residual sum of squares: inf (or 0) where it leaves the float range, for sigma beyond
        about 1e154 (or below 1e-154); sigma, the covariance and aic do not.
    increments : bool
        Whether it was fitted on the differences of consecutive batches.
    """

    model: Carima
    parameters: np.ndarray
    covariance: np.ndarray
    sigma: float
    fit: float
    na: int
    nb: int
    delay: int
    rows: int
    rss: float
    increments: bool

    @property
    def std(self) -> np.ndarray:
        """The standard deviation of each parameter (the square root of the covariance's diagonal)."""
        return np.sqrt(np.diag(self.covariance))

    @property
    def aic(self) -> float:
        """Akaike's criterion, ``rows log(RSS / rows) + 2 (na + nb)``, with ``RSS = sigma^2 (rows - na - nb)``
        in logarithms (so it holds where RSS leaves the float range; an exact fit counts as RSS = 2.2e-308)."""
        return _aic(self.sigma, self.rows, self.na + self.nb)

    def __repr__(self) -> str:
        return (
            f"ArxResult(na={self.na}, nb={self.nb}, delay={self.delay}, fit={self.fit:.2f}%, "
            f"sigma={self.sigma:.3g}, model={self.model!r})"
        )


@dataclass(frozen=True)
class MimoArxResult:
    """What :func:`arx` found in MIMO data: one MISO ARX per output, each with its own fit.

    Output j's equation is ``A_j(q^-1) y_j = sum_i B_ji(q^-1) u_i + e_j``, with
    ``A_j = 1 + a1 q^-1 + .. + a_na[j] q^-na[j]`` and ``B_ji = q^-(delay[j, i]+1) (b1 + .. +
    b_nb[j, i] q^-(nb[j, i]-1))``. Each output is fitted on its own (its equation errors are not
    assumed independent of the others', and nothing is pooled): every per-output attribute is what
    :class:`ArxResult` holds for a SISO fit.

    Attributes
    ----------
    model : Carima
        The fitted model, ny outputs and nu inputs, with a diagonal A (``A_jj = A_j``) and
        ``b[j][i]`` starting with ``delay[j, i]`` zeros (channels padded with zeros to a common m).
    parameters : tuple of ndarray
        Per output, ``[a1..a_na[j], b of input 0 (nb[j, 0]), b of input 1, ..]`` (the b after the
        dead time).
    covariance : tuple of ndarray
        Per output, their covariance ``sigma_j^2 (Phi_j' Phi_j)^-1`` (as for :class:`ArxResult`).
    sigma : ndarray, shape (ny,)
        Each output's residual standard deviation.
    fit : ndarray, shape (ny,)
        Each output's MATLAB ``compare`` fit in percent, of its MISO model simulated from the
        inputs (as for :class:`ArxResult`).
    na : ndarray of int, shape (ny,)
        Each output's order of A.
    nb, delay : ndarray of int, shape (ny, nu)
        Each channel's order of B and extra dead time (input i -> output j at ``[j, i]``).
    rows : int
        The number of equations of each output (samples t >= 1 of every batch used).
    rss : ndarray, shape (ny,)
        Each output's residual sum of squares (inf or 0 where it leaves the float range).
    increments : bool
        Whether it was fitted on the differences of consecutive batches.
    """

    model: Carima
    parameters: tuple[np.ndarray, ...]
    covariance: tuple[np.ndarray, ...]
    sigma: np.ndarray
    fit: np.ndarray
    na: np.ndarray
    nb: np.ndarray
    delay: np.ndarray
    rows: int
    rss: np.ndarray
    increments: bool

    @property
    def ny(self) -> int:
        """The number of outputs."""
        return self.nb.shape[0]

    @property
    def nu(self) -> int:
        """The number of inputs."""
        return self.nb.shape[1]

    @property
    def std(self) -> tuple[np.ndarray, ...]:
        """Per output, the standard deviation of each parameter."""
        return tuple(np.sqrt(np.diag(c)) for c in self.covariance)

    @property
    def aic(self) -> np.ndarray:
        """Each output's Akaike criterion, ``rows log(RSS_j / rows) + 2 p_j`` (as :attr:`ArxResult.aic`),
        shape (ny,)."""
        return np.array([_aic(s, self.rows, t.size) for s, t in zip(self.sigma, self.parameters)])

    def __repr__(self) -> str:
        fit = ", ".join(f"{f:.2f}%" for f in self.fit)
        sigma = ", ".join(f"{s:.3g}" for s in self.sigma)
        return (
            f"MimoArxResult(ny={self.ny}, nu={self.nu}, na={self.na.tolist()}, nb={self.nb.tolist()}, "
            f"delay={self.delay.tolist()}, fit=[{fit}], sigma=[{sigma}], model={self.model!r})"
        )


def _aic(sigma: float, rows: int, p: int) -> float:
    """Akaike's criterion of a fit of p parameters to `rows` equations, from sigma (see ArxResult.aic)."""
    log_rss = 2 * np.log(sigma) + np.log(rows - p) if sigma > 0 else np.log(_TINY)
    return float(rows * (log_rss - np.log(rows)) + 2 * p)


def _batches(name: str, x) -> list[np.ndarray]:
    """One batch (1-D), many of one length (2-D, a batch a row) or a list of unequal lengths."""
    if isinstance(x, np.ndarray) or (isinstance(x, Sequence) and x and np.ndim(x[0]) == 0):
        arr = real_array(name, x)
        rows = [arr] if arr.ndim == 1 else list(arr) if arr.ndim == 2 else None
        if rows is None:
            raise ValueError(
                f"{name} must be one batch (1-D), a 2-D array (a batch a row) or a list of batches, "
                f"got shape {arr.shape}"
            )
    elif isinstance(x, Sequence):
        rows = [real_array(f"{name}[{i}]", b) for i, b in enumerate(x)]
    else:
        raise TypeError(f"{name} must be an array or a list of batches, got {type(x).__name__}")
    for i, b in enumerate(rows):
        if b.ndim != 1:
            raise ValueError(f"{name}[{i}] must be 1-D, got shape {b.shape}")
        _finite(name, i, b)
    if not rows:
        raise ValueError(f"{name} holds no batch")
    return rows


def _finite(name: str, k: int, b: np.ndarray) -> None:
    """ValueError naming the first sample of batch k that is NaN or infinite."""
    bad = np.flatnonzero(~np.isfinite(b))
    if bad.size:
        raise ValueError(f"{name} is not finite in batch {k} at t = {int(bad[0])} ({b[bad[0]]})")


def _data(u, y, increments: bool) -> tuple[list[np.ndarray], list[np.ndarray]]:
    us, ys = _batches("u", u), _batches("y", y)
    if len(us) != len(ys):
        raise ValueError(f"u has {len(us)} batches and y {len(ys)}")
    for i, (ub, yb) in enumerate(zip(us, ys)):
        if yb.size not in (ub.size, ub.size + 1):
            raise ValueError(
                f"batch {i}: y must have as many samples as u, or one more (T+1 outputs for T inputs); "
                f"got {yb.size} and {ub.size}"
            )
    if increments:
        if len(us) > 1 and (len({b.size for b in us}) > 1 or len({b.size for b in ys}) > 1):
            raise ValueError("increments=True needs batches of one length (the differences are taken sample by sample)")
        us, ys = _differences("u", us), _differences("y", ys)
    _normal("u's differences" if increments else "u", us)
    _normal("y's differences" if increments else "y", ys)
    return us, ys


def _differences(name: str, rows: list[np.ndarray]) -> list[np.ndarray]:
    """The differences of consecutive batches (eq. 11), of one length; ValueError for fewer than two
    batches, or where a difference overflows."""
    if len(rows) < 2:
        raise ValueError("increments=True needs at least two batches (it fits their differences)")
    with np.errstate(over="ignore"):
        out = [rows[k] - rows[k - 1] for k in range(1, len(rows))]
    for k, b in enumerate(out):
        bad = np.flatnonzero(~np.isfinite(b))
        if bad.size:
            raise ValueError(
                f"{name}'s differences overflow between batches {k} and {k + 1} at t = {int(bad[0])} ({b[bad[0]]})"
            )
    return out


def _normal(name: str, rows: list[np.ndarray]) -> None:
    """ValueError when a signal's largest magnitude is subnormal: its samples have lost precision."""
    peak = max((float(np.max(np.abs(b))) for b in rows if b.size), default=0.0)
    if 0 < peak < _TINY:
        raise ValueError(
            f"{name} is below the normal float range: its largest magnitude {peak:.3g} is under {_TINY:.3g}, "
            "so its samples have lost precision; rescale it"
        )


@dataclass(frozen=True)
class _Names:
    """How messages name one output's orders and parameters: SISO plainly (na, nb, b1, y), an output
    j of MIMO data by index (na[j], nb[j, i], b1 of input i -> output j, y[:, :, j])."""

    a_order: int
    b_orders: tuple[int, ...]  # nb, per input
    j: int | None = None  # the output; None: SISO

    @property
    def na(self) -> str:
        return "na" if self.j is None else f"na[{self.j}]"

    def nb(self, i: int) -> str:
        return "nb" if self.j is None else f"nb[{self.j}, {i}]"

    def delay(self, i: int) -> str:
        return "delay" if self.j is None else f"delay[{self.j}, {i}]"

    @property
    def y(self) -> str:
        return "y" if self.j is None else f"y[:, :, {self.j}]"

    @property
    def of_output(self) -> str:
        return "" if self.j is None else f" of output {self.j}"

    @property
    def parameters(self) -> str:
        return "na + nb" if self.j is None else f"na[{self.j}] + nb[{self.j}, :].sum()"

    @property
    def rank_hint(self) -> str:
        return "" if self.j is None else ", or inputs that move together"

    def column(self, c: int) -> tuple[str, str, str]:
        """(parameter, its signal, the ratio its scale is) of regressor column c."""
        if c < self.a_order:
            return f"a{c + 1}{self.of_output}", self.y, "y(t)/y(t-i)"
        c -= self.a_order
        i = 0
        while c >= self.b_orders[i]:  # input i's b start after the b of the inputs before it
            c -= self.b_orders[i]
            i += 1
        if self.j is None:
            return f"b{c + 1}", "u", "y/u"
        return f"b{c + 1} of input {i} -> output {self.j}", f"u[:, :, {i}]", "y/u"


def _regressors(ub: np.ndarray, yb: np.ndarray, na: int, nb: int, delay: int) -> np.ndarray:
    """Rows t = 1..len(y)-1: [-y(t-1)..-y(t-na), u(t-d-1)..u(t-d-nb)], zero before t = 0."""
    L = yb.size
    t = np.arange(1, L)
    cols = []
    for i in range(1, na + 1):
        cols.append(np.where(t - i >= 0, -yb[np.clip(t - i, 0, None)], 0.0))
    for j in range(1, nb + 1):
        lag = t - delay - j
        cols.append(np.where((lag >= 0) & (lag < ub.size), ub[np.clip(lag, 0, ub.size - 1)], 0.0))
    return np.column_stack(cols) if cols else np.zeros((L - 1, 0))


def _orders(na, nb, delay) -> tuple[int, int, int]:
    na, nb, delay = integer("na", na), integer("nb", nb), samples("delay", delay)
    if na < 1 or nb < 1 or delay < 0:
        raise ValueError(
            f"na >= 1, nb >= 1 and delay >= 0 (a CARIMA model has n, m >= 1), got na = {na}, nb = {nb}, delay = {delay}"
        )
    return na, nb, delay


def arx(
    u,
    y,
    na: int | ArrayLike,
    nb: int | ArrayLike,
    delay: int | ArrayLike = 0,
    increments: bool = False,
    dt: float | None = None,
) -> ArxResult | MimoArxResult:
    """Fit an ARX model to recorded batches by least squares (MIMO: one MISO ARX per output).

    Parameters
    ----------
    u : array_like
        The inputs. SISO: one batch (1-D), a 2-D array with a batch a row, or a list of batches of
        any lengths. MIMO: a 3-D array (K, T, nu), ``u[k, t, i]`` (as ``Result.u``), or a list of
        K batches (T, nu) of one length. A 3-D array, or a list of 2-D batches, is MIMO data; a
        2-D array is always SISO (a batch a row).
    y : array_like
        The outputs, laid out as u. SISO: each batch as long as its u, or one sample longer. MIMO:
        (K, T+1, ny), exactly one sample longer than u (as ``Result.y``).
    na : int or array_like of int, shape (ny,)
        The order of A (>= 1; at most the longest batch's samples t >= 1). MIMO: one for every
        output, or one per output.
    nb : int or array_like of int, shape (ny, nu)
        The order of B (>= 1; delay + nb at most the longest batch's samples t >= 1). MIMO: one
        for every channel, or ``nb[j, i]`` for input i -> output j.
    delay : int or array_like of int, shape (ny, nu), optional
        Extra dead time in samples (B = q^-(delay+1) (b1 + b2 q^-1 + ..)); default 0. A float that
        is a whole number (3.0) is taken, 3.5 is refused. MIMO: one for every channel, or
        ``delay[j, i]`` for input i -> output j. Besides one number, only exactly the shapes
        (ny,) and (ny, nu) are taken: nothing else is broadcast.
    increments : bool, optional
        Fit the differences of consecutive batches (eq. 11), which removes a disturbance that
        repeats every batch; needs at least two batches of one length.
    dt : float, optional
        The sample time of the data in seconds: the model carries it (a task at another dt is
        then refused by a run).

    Returns
    -------
    ArxResult or MimoArxResult
        MimoArxResult for MIMO data with ny > 1 or nu > 1 (1 x 1 data in the MIMO forms are SISO
        data, and give an ArxResult, as a 1 x 1 Carima is the SISO model).

    Raises
    ------
    ValueError
        If the data hold a NaN or inf (it says where), there are too few samples for the
        parameters, a lag reaches back beyond the longest batch, the regressor would not fit in
        this machine's memory (these three before it is built), the data's scales put a parameter
        or its variance beyond the float range (y/u outside about 1e-154..1e154, or subnormal
        data), the regressors are rank-deficient (data that do not determine the model: a zero
        input, data constant from the first sample, or orders too high for the data), or y does
        not vary over t >= 1 (no response to the input; compare's fit undefined). A step from rest
        does determine the model, unless the plant settles within one sample (its outputs are
        then constant from t = 1). MIMO, naming the output and the channel: each of these per
        output; and u and y of other shapes than (K, T, nu) and (K, T+1, ny) (one of them MIMO
        data and the other not, a different K, a y of T samples), batches of different lengths,
        or an na, nb or delay of another shape than (ny,) or (ny, nu) or below its minimum.
    TypeError
        If an order is not an integer, or a delay not a whole number (named, ``delay[j, i]``).

    Examples
    --------
    >>> plant = Carima(a=[-0.8], b=[0.5])
    >>> u = np.sin(np.arange(50) / 3.0)
    >>> fit = arx(u, plant.simulate(u), na=1, nb=1)
    >>> np.round(fit.parameters, 10).tolist()
    [-0.8, 0.5]

    Two outputs and two inputs, a dead time per channel:

    >>> plant = Carima(a=[[-0.5], [-0.8]], b=[[[1.0], [0.0, 0.5]], [[0.3], [1.0]]])
    >>> U = np.random.default_rng(0).normal(size=(2, 40, 2))
    >>> Y = np.array([plant.simulate(u) for u in U])
    >>> fit = arx(U, Y, na=1, nb=1, delay=[[0, 1], [0, 0]])
    >>> [np.round(p, 10).tolist() for p in fit.parameters]
    [[-0.5, 1.0, 0.5], [-0.8, 0.3, 1.0]]
    >>> fit.model.delays
    array([[0, 1],
           [0, 0]])
    """
    if _mimo_form(u) or _mimo_form(y):
        return _arx_mimo(u, y, na, nb, delay, bool(increments), dt)
    return _arx_siso(u, y, na, nb, delay, bool(increments), dt)


def _arx_siso(u, y, na, nb, delay, increments: bool, dt) -> ArxResult:
    """arx for SISO data."""
    na, nb, delay = _orders(na, nb, delay)
    us, ys = _data(u, y, bool(increments))
    rows = _sizes(ys, na, [nb], [delay])
    Phi = np.vstack([_regressors(ub, yb, na, nb, delay) for ub, yb in zip(us, ys)])
    target = np.concatenate([yb[1:] for yb in ys])
    theta, cov, sigma, rss = _least_squares(
        Phi, target, rows, lambda: _varying("y's differences" if increments else "y", ys), _Names(na, (nb,))
    )
    model = Carima.from_polynomials(np.r_[1.0, theta[:na]], np.r_[np.zeros(delay + 1), theta[na:]], dt=dt)
    fit = _fit(model, us, ys)
    return ArxResult(
        model=model,
        parameters=theta,
        covariance=cov,
        sigma=sigma,
        fit=fit,
        na=na,
        nb=nb,
        delay=delay,
        rows=rows,
        rss=rss,
        increments=bool(increments),
    )


def _sizes(ys: list[np.ndarray], na: int, nb: Sequence[int], delay: Sequence[int], names: _Names | None = None) -> int:
    """The number of equations, once the rules that need no regressor hold (ValueError otherwise,
    before anything is built): more equations than parameters, every lag reaching into the longest
    batch, and the regressor within this machine's memory. nb and delay have one entry per input
    (SISO: one); names says how the messages name the orders (SISO: plainly)."""
    names = names or _Names(na, tuple(nb))
    rows = sum(max(yb.size - 1, 0) for yb in ys)
    longest = max(max(yb.size - 1, 0) for yb in ys)  # the most equations (samples t >= 1) of one batch
    p = na + sum(nb)
    if rows <= p:
        raise ValueError(
            f"too few samples: {rows} equations (samples t >= 1) for {p} parameters{names.of_output} "
            f"({names.parameters}); record more or longer batches, or lower the orders"
        )
    if na > longest:
        raise ValueError(
            f"{names.na} = {na} reaches back beyond the longest batch ({longest} samples t >= 1): y(t - na) is "
            f"zero in every equation; {names.na} in 1..{longest}"
        )
    for i, (b, d) in enumerate(zip(nb, delay)):
        if d + b > longest:
            dn, bn = names.delay(i), names.nb(i)
            room = f"{dn} in 0..{longest - b}" if b <= longest else f"{bn} at most {longest} even with no delay"
            raise ValueError(
                f"{dn} = {d} with {bn} = {b} reaches back beyond the longest batch ({longest} samples "
                f"t >= 1): u(t - delay - nb) is zero in every equation; {dn} + {bn} must be at most {longest}, "
                f"so {room}"
            )
    need = _REGRESSOR_COPIES * np.dtype(float).itemsize * rows * p
    have = _checks.PHYSICAL_MEMORY
    if have is not None and need > have:
        raise ValueError(
            f"{rows} equations x {p} parameters{names.of_output} need {need / 2**30:.3g} GiB for the regressor "
            f"({_REGRESSOR_COPIES} copies while it is solved), more than this machine's {have / 2**30:.3g} GiB; "
            "fit fewer or shorter batches, or lower the orders"
        )
    return rows


def _least_squares(
    Phi: np.ndarray, target: np.ndarray, rows: int, varying: Callable[[], None], names: _Names
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """theta, its covariance, sigma and RSS of ``target = Phi theta`` by least squares: ValueError
    for rank-deficient regressors, then whatever `varying` raises (outputs that do not vary), then
    for the data's scales (:func:`_unscaled`)."""
    # Columns, then the target, to unit norm, each divided first by its largest magnitude (the norm
    # of raw data overflows beyond 1e154 and underflows below 1e-154): theta = theta_s * unit, and
    # the rank test, the solve and sigma are blind to the data's units.
    peak = np.max(np.abs(Phi), axis=0)
    peak[peak == 0] = 1.0  # a zero column stays zero: the rank test refuses it
    Phi /= peak
    norm = np.linalg.norm(Phi, axis=0)
    norm[norm == 0] = 1.0
    Phi /= norm
    U, s, Vt = np.linalg.svd(Phi, full_matrices=False)
    if s[-1] <= 1e-10 * s[0]:
        raise ValueError(
            f"the regressors{names.of_output} are rank-deficient (condition {s[0] / max(s[-1], 1e-300):.3g}): "
            "the data do not determine a model of these orders (a zero input, data constant from the first "
            f"sample, or orders too high for the data{names.rank_hint}); use a richer input or lower orders"
        )
    varying()
    ty = float(np.max(np.abs(target)))
    tn = float(np.linalg.norm(target / ty))
    ts = target / ty / tn
    theta_s = Vt.T @ ((U.T @ ts) / s)
    resid = ts - Phi @ theta_s
    rss_s = float(resid @ resid)
    dof = rows - Phi.shape[1]
    cov_s = rss_s / dof * (Vt.T / s**2) @ Vt  # sigma^2 (Phi' Phi)^-1, from the SVD
    return _unscaled(theta_s, cov_s, rss_s, dof, ty, tn, peak, norm, names)


def _unscaled(
    theta_s: np.ndarray,
    cov_s: np.ndarray,
    rss_s: float,
    dof: int,
    ty: float,
    tn: float,
    peak: np.ndarray,
    norm: np.ndarray,
    names: _Names,
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """theta, its covariance, sigma and RSS in the data's units (theta = theta_s (ty / peak) (tn / norm)).

    ValueError when the data's scales put a parameter, its variance or sigma beyond the float range;
    RSS alone may leave it (inf, or 0, for sigma beyond about 1e154, or below 1e-154).
    """
    with np.errstate(over="ignore"):
        unit = (ty / peak) * (tn / norm)
        theta = theta_s * unit
        cov = cov_s * np.outer(unit, unit)
        sigma = ty * (tn * np.sqrt(rss_s / dof))
        rss = sigma**2 * dof
    ok = np.isfinite(theta) & np.all(np.isfinite(cov), axis=0) & (unit >= _SMALLEST_UNIT)
    if not ok.all():
        j = int(np.flatnonzero(~ok)[0])
        log_unit = np.log10(ty) + np.log10(tn) - np.log10(peak[j]) - np.log10(norm[j])
        order = round(log_unit + (np.log10(abs(theta_s[j])) if theta_s[j] else 0.0))
        name, sig, ratio = names.column(j)
        raise ValueError(
            f"the data's scales put {name} of order 1e{order:+d} (|{names.y}| up to {ty:.3g}, |{sig}| up to "
            f"{peak[j]:.3g}): a parameter and its variance must be floats, so identification needs "
            f"{ratio} within about 1e-154..1e+154; rescale u or y"
        )
    if not np.isfinite(sigma):
        raise ValueError(f"{names.y}'s scale (up to {ty:.3g}) puts sigma beyond the float range; rescale {names.y}")
    return theta, cov, float(sigma), float(rss)


def _varying(name: str, ys: list[np.ndarray]) -> None:
    """ValueError unless the outputs vary over t >= 1: a constant y shows no response to the input,
    and compare's fit (its spread about the mean) is undefined."""
    y = np.concatenate([yb[1:] for yb in ys])
    if not y.size:
        raise ValueError(f"{name} has no sample t >= 1 to compare with")
    if y.min() == y.max():
        raise ValueError(
            f"{name} does not vary over t >= 1 (every sample is {y[0]:g}): it shows no response to the "
            "input, and compare's fit is undefined; record the response to a varying input"
        )


def _fit(model: Carima, us: list[np.ndarray], ys: list[np.ndarray]) -> float:
    """MATLAB compare's fit (percent) of the simulated model over all batches, t >= 1, in units of
    y's largest sample (so that no norm overflows or underflows); -inf where the simulation overflows.
    A batch of us is 1-D for a SISO model, (T, nu) for one output's MISO model."""
    sims = []
    for ub, yb in zip(us, ys):
        T = yb.size - 1
        uu = np.zeros((T, *ub.shape[1:]))
        uu[: min(T, len(ub))] = ub[:T]
        with np.errstate(over="ignore", invalid="ignore"):  # an unstable fit: -inf below
            sims.append(model.simulate(uu)[1:].reshape(-1))  # one output: a MISO model's (T, 1) too
    sim = np.concatenate(sims)
    if not np.all(np.isfinite(sim)):
        return -np.inf
    y = np.concatenate([yb[1:] for yb in ys])
    unit = np.max(np.abs(y))  # > 0: the outputs vary (_varying)
    with np.errstate(over="ignore"):
        yn, sn = y / unit, sim / unit
        return float(100.0 * (1.0 - np.linalg.norm(yn - sn) / np.linalg.norm(yn - yn.mean())))


# MIMO data: u (K, T, nu) and y (K, T+1, ny), one MISO ARX per output.


def _mimo_form(x) -> bool:
    """Whether x is MIMO data: a 3-D array (batch, time, channel) or a list of 2-D batches."""
    if isinstance(x, np.ndarray):
        return x.ndim == 3
    if not isinstance(x, Sequence) or isinstance(x, (str, bytes)) or not x:
        return False
    return _ndim(x) == 3 or all(_ndim(b) == 2 for b in x)


def _ndim(x) -> int:
    """np.ndim, or -1 for a ragged nesting."""
    try:
        return int(np.ndim(x))
    except ValueError:
        return -1


def _mimo_batches(name: str, x, shape: str) -> np.ndarray:
    """MIMO data as one array (K, samples, channels): a 3-D array, or a list of 2-D batches of one shape."""
    if isinstance(x, np.ndarray) or (isinstance(x, Sequence) and _ndim(x) == 3):
        arr = real_array(name, x)
        if arr.ndim != 3:
            raise ValueError(
                f"{name} must be MIMO data as the other signal is: {shape}, or a list of 2-D batches; got "
                f"shape {arr.shape} (a 2-D array is SISO data, a batch a row; add an axis, {name}[..., None], "
                "for one channel)"
            )
    elif isinstance(x, Sequence) and not isinstance(x, (str, bytes)):
        batches = [real_array(f"{name}[{k}]", b) for k, b in enumerate(x)]
        for k, b in enumerate(batches):
            if b.ndim != 2:
                raise ValueError(
                    f"{name}[{k}] must be a 2-D batch (samples, channels) as the other signal is MIMO data "
                    f"({shape}), got shape {b.shape}"
                )
            if b.shape[0] != batches[0].shape[0]:
                raise ValueError(
                    f"{name}'s batches differ in length: {name}[0] has {batches[0].shape[0]} samples and "
                    f"{name}[{k}] {b.shape[0]}; MIMO identification needs batches of one length, {shape}"
                )
            if b.shape[1] != batches[0].shape[1]:
                raise ValueError(
                    f"{name}[{k}] has {b.shape[1]} channel(s) (columns) and {name}[0] {batches[0].shape[1]}: "
                    f"every batch has one column per channel, {shape}"
                )
        arr = np.stack(batches) if batches else np.zeros((0, 0, 0))
    else:
        raise TypeError(f"{name} must be an array or a list of batches, got {type(x).__name__}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} holds no batch")
    return arr


def _mimo_arrays(u, y, prefix: str = "") -> tuple[np.ndarray, np.ndarray]:
    """u (K, T, nu) and y (K, T+1, ny), their shapes checked against each other (nothing broadcast);
    prefix names them in the messages ('validation ')."""
    un, yn = prefix + "u", prefix + "y"
    U = _mimo_batches(un, u, "(K, T, nu)")
    Y = _mimo_batches(yn, y, "(K, T+1, ny)")
    (K, T, nu), (Ky, L, ny) = U.shape, Y.shape
    if Ky != K:
        raise ValueError(f"{un} has {K} batches and {yn} {Ky} ({un} of shape {U.shape}, {yn} {Y.shape})")
    if nu == 0 or ny == 0:
        raise ValueError(
            f"{un} of shape {U.shape} and {yn} of shape {Y.shape}: the data need at least one input (nu) and "
            "one output (ny)"
        )
    if L != T + 1:
        raise ValueError(
            f"{yn} must have T+1 = {T + 1} samples a batch for {un}'s T = {T} (y(0..T) for u(0..T-1), as "
            f"Result.y and Result.u), got {L}: {yn} of shape {Y.shape}, {un} {U.shape}"
        )
    return U, Y


def _mimo_signals(U: np.ndarray, Y: np.ndarray, increments: bool, prefix: str = "") -> tuple[list, list]:
    """(us, ys): us[i][k] input i of batch k, ys[j][k] output j (1-D), each finite, differenced
    between consecutive batches with increments=True, and in the normal float range."""
    us = [list(U[:, :, i]) for i in range(U.shape[2])]
    ys = [list(Y[:, :, j]) for j in range(Y.shape[2])]
    names = [f"{prefix}u[:, :, {i}]" for i in range(len(us))] + [f"{prefix}y[:, :, {j}]" for j in range(len(ys))]
    signals = us + ys
    for name, rows in zip(names, signals):
        for k, b in enumerate(rows):
            _finite(name, k, b)
    if increments:
        signals = [_differences(name, rows) for name, rows in zip(names, signals)]
    for name, rows in zip(names, signals):
        _normal(f"{name}'s differences" if increments else name, rows)
    return signals[: len(us)], signals[len(us) :]


def _per(name: str, x, shape: tuple[int, ...], check: Callable[[str, Any], int], low: int, why: str) -> np.ndarray:
    """An order or delay of MIMO data: one whole number for every output (channel), or exactly one
    per output (channel), `shape`: nothing else is broadcast. Each is checked by `check` (integer,
    or samples for a delay) and must be >= low."""
    each = "output" if len(shape) == 1 else "channel"
    if _ndim(x) == 0:
        values = np.full(shape, check(name, x), dtype=np.int64)
        named = [name] * values.size
    else:
        try:
            given = np.asarray(x, dtype=object)  # the items as given, for integer() and samples()
        except ValueError:  # ragged beyond what an object array holds
            given = np.empty(0, dtype=object)
        if given.shape != shape:
            size = f"{shape[0]} output(s)" + (f" x {shape[1]} input(s)" if len(shape) > 1 else "")
            raise ValueError(
                f"{name} must be one number (every {each}) or one per {each}, shape {shape} for data of "
                f"{size}, got shape {given.shape}"
            )
        idx = list(np.ndindex(shape))
        named = [f"{name}[{', '.join(map(str, i))}]" for i in idx]
        values = np.array([check(n, given[i]) for n, i in zip(named, idx)], dtype=np.int64).reshape(shape)
    if (values < low).any():
        first = int(np.argmax(values.ravel() < low))
        raise ValueError(f"{name} must be >= {low} ({why}), got {named[first]} = {values.ravel()[first]}")
    return values


def _mimo_orders(na, nb, delay, ny: int, nu: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """na (ny,), nb and delay (ny, nu), from one number each or exactly those shapes."""
    return (
        _per("na", na, (ny,), integer, 1, "each output's A has an a1: a CARIMA model has n >= 1"),
        _per("nb", nb, (ny, nu), integer, 1, "each channel's B has a b1: every input is fitted to every output"),
        _per("delay", delay, (ny, nu), samples, 0, "samples of extra dead time"),
    )


@dataclass(frozen=True)
class _Output:
    """One output's MISO fit: its 1 x nu model (the SISO model when nu = 1) and what ArxResult holds."""

    model: Carima
    na: int
    nb: tuple[int, ...]  # per input
    delay: tuple[int, ...]
    a: np.ndarray  # a1..a_na
    b: list[np.ndarray]  # per input, with the dead time's zeros
    parameters: np.ndarray
    covariance: np.ndarray
    sigma: float
    rss: float
    fit: float
    rows: int

    @property
    def aic(self) -> float:
        return _aic(self.sigma, self.rows, self.parameters.size)


def _inputs(us: list) -> list[np.ndarray]:
    """The batches of the inputs as a 1 x nu model simulates them: (T, nu), or (T,) for one input."""
    if len(us) == 1:
        return us[0]
    return [np.column_stack(batch) for batch in zip(*us)]


def _mimo_sizes(ys: list[np.ndarray], j: int, na: int, nb, delay) -> int:
    """_sizes for output j of MIMO data (its messages name the output and its channels)."""
    nb, delay = [int(b) for b in nb], [int(d) for d in delay]
    return _sizes(ys, na, nb, delay, _Names(na, tuple(nb), j))


def _miso(us: list, ys: list[np.ndarray], j: int, na: int, nb, delay, rows: int, increments: bool) -> _Output:
    """Output j's ARX, ``A_j y_j = sum_i B_ji u_i``, by the SISO fit's least squares (its rules on
    the sizes already checked: `rows` equations)."""
    nb, delay = [int(b) for b in nb], [int(d) for d in delay]
    names = _Names(na, tuple(nb), j)
    blocks = []
    for k, yb in enumerate(ys):  # [-y_j(t-1)..-y_j(t-na), then each input's u_i(t-d-1)..u_i(t-d-nb)]
        cols = [_regressors(us[0][k], yb, na, 0, 0)]
        cols += [_regressors(us[i][k], yb, 0, nb[i], delay[i]) for i in range(len(us))]
        blocks.append(np.hstack(cols))
    Phi = np.vstack(blocks)
    target = np.concatenate([yb[1:] for yb in ys])
    name = f"{names.y}'s differences" if increments else names.y
    theta, cov, sigma, rss = _least_squares(Phi, target, rows, lambda: _varying(name, ys), names)
    ends = na + np.cumsum(nb)
    b = [np.r_[np.zeros(d), theta[e - n : e]] for n, d, e in zip(nb, delay, ends)]
    model = Carima([np.r_[1.0, theta[:na]]], [b], a_full=True)
    fit = _fit(model, _inputs(us), ys)
    return _Output(model, na, tuple(nb), tuple(delay), theta[:na], b, theta, cov, sigma, rss, fit, rows)


def _assembled(outputs: list[_Output], increments: bool, dt) -> MimoArxResult:
    """The MIMO result of one MISO fit per output: A diagonal (row j's denominator A_j), b per channel."""
    model = Carima([np.r_[1.0, o.a] for o in outputs], [o.b for o in outputs], a_full=True, dt=dt)
    return MimoArxResult(
        model=model,
        parameters=tuple(o.parameters for o in outputs),
        covariance=tuple(o.covariance for o in outputs),
        sigma=np.array([o.sigma for o in outputs]),
        fit=np.array([o.fit for o in outputs]),
        na=np.array([o.na for o in outputs], dtype=np.int64),
        nb=np.array([o.nb for o in outputs], dtype=np.int64),
        delay=np.array([o.delay for o in outputs], dtype=np.int64),
        rows=outputs[0].rows,
        rss=np.array([o.rss for o in outputs]),
        increments=increments,
    )


def _arx_mimo(u, y, na, nb, delay, increments: bool, dt) -> ArxResult | MimoArxResult:
    """arx for MIMO data: shapes, then the orders against them, then the signals; every output's
    sizes are checked before any regressor is built."""
    U, Y = _mimo_arrays(u, y)
    ny, nu = Y.shape[2], U.shape[2]
    na, nb, delay = _mimo_orders(na, nb, delay, ny, nu)
    if ny == nu == 1:  # a 1 x 1 system is SISO, as Carima's 1 x 1 model is
        return _arx_siso(U[:, :, 0], Y[:, :, 0], int(na[0]), int(nb[0, 0]), int(delay[0, 0]), increments, dt)
    us, ys = _mimo_signals(U, Y, increments)
    rows = [_mimo_sizes(ys[j], j, int(na[j]), nb[j], delay[j]) for j in range(ny)]
    outputs = [_miso(us, ys[j], j, int(na[j]), nb[j], delay[j], rows[j], increments) for j in range(ny)]
    return _assembled(outputs, increments, dt)


@dataclass(frozen=True)
class OrderTable:
    """What :func:`select_order` tried: one row per (na, nb, delay), best first.

    Attributes
    ----------
    best : ArxResult
        The chosen fit.
    rows : list of dict
        na, nb, delay, aic, fit (on the fitting data), validation_fit (on the held-out batches, or
        NaN), and error (why a point could not be fitted, else '').
    criterion : str
        'aic' or 'validation'.
    """

    best: ArxResult
    rows: list[dict[str, Any]]
    criterion: str


def select_order(
    u,
    y,
    na: Iterable[int] = (1, 2, 3, 4),
    nb: Iterable[int] = (1, 2, 3, 4),
    delay: Iterable[int] = (0, 1, 2),
    criterion: str = "aic",
    validation=None,
    increments: bool = False,
) -> OrderTable | MimoOrderTable:
    """Fit :func:`arx` over a grid of orders and dead times and keep the best.

    Parameters
    ----------
    u, y : array_like
        The fitting batches, as for :func:`arx` (SISO or MIMO data).
    na, nb, delay : iterable of int, optional
        The grid. MIMO: each output is searched on its own, over every na and, for each input
        independently, every nb and every delay: ``len(na) len(nb)^nu len(delay)^nu`` fits per
        output (576 for the default grid and two inputs); each output keeps its own best.
    criterion : {'aic', 'validation'}, optional
        The lowest AIC on the fitting data (default), or the highest fit on held-out batches.
    validation : (u_val, y_val), optional
        The held-out batches (needed for 'validation'; reported for 'aic' too).
    increments : bool, optional
        As for :func:`arx`.

    Returns
    -------
    OrderTable or MimoOrderTable
        MimoOrderTable for MIMO data (ny > 1 or nu > 1): every output's table and best.

    Raises
    ------
    ValueError
        If no point of the grid can be fitted (MIMO: for some output, named), the criterion needs
        data that were not given, or the validation outputs do not vary over t >= 1 (their fit is
        undefined); MIMO also validation data of another number of inputs or outputs, and the
        data's shapes as :func:`arx` refuses them.
    """
    if criterion not in ("aic", "validation"):
        raise ValueError(f"criterion must be 'aic' or 'validation', got {criterion!r}")
    if criterion == "validation" and validation is None:
        raise ValueError("criterion='validation' needs validation=(u_val, y_val), batches not used for the fit")
    if _mimo_form(u) or _mimo_form(y):
        return _select_mimo(u, y, list(na), list(nb), list(delay), criterion, validation, bool(increments))
    val = _data(validation[0], validation[1], bool(increments)) if validation is not None else None
    if val is not None:
        _varying("validation y's differences" if increments else "validation y", val[1])
    rows: list[dict[str, Any]] = []
    fits: list[tuple[ArxResult, float, float]] = []
    for a, b, d in product(na, nb, delay):
        try:
            res = _arx_siso(u, y, a, b, d, bool(increments), None)
        except ValueError as e:
            rows.append(dict(na=a, nb=b, delay=d, aic=np.nan, fit=np.nan, validation_fit=np.nan, error=str(e)))
            continue
        vf = _fit(res.model, *val) if val is not None else np.nan
        rows.append(dict(na=a, nb=b, delay=d, aic=res.aic, fit=res.fit, validation_fit=vf, error=""))
        fits.append((res, res.aic, vf))
    if not fits:
        raise ValueError("no point of the grid could be fitted: " + "; ".join(str(r["error"]) for r in rows[:3]))
    return OrderTable(best=_pick(fits, rows, criterion), rows=rows, criterion=criterion)


_Fit = TypeVar("_Fit")


def _pick(fits: list[tuple[_Fit, float, float]], rows: list[dict[str, Any]], criterion: str) -> _Fit:
    """The best of (fit, aic, validation fit) by the criterion; the table's rows sorted best first
    (the points that could not be fitted last)."""
    if criterion == "aic":
        best = min(fits, key=lambda f: f[1])[0]
        rows.sort(key=lambda r: np.inf if np.isnan(r["aic"]) else float(r["aic"]))
    else:
        best = max(fits, key=lambda f: -np.inf if np.isnan(f[2]) else f[2])[0]
        rows.sort(key=lambda r: np.inf if np.isnan(r["validation_fit"]) else -float(r["validation_fit"]))
    return best


@dataclass(frozen=True)
class MimoOrderTable:
    """What :func:`select_order` tried on MIMO data: each output's grid, best first, chosen independently.

    Attributes
    ----------
    best : MimoArxResult
        Every output's chosen fit, together (its model has each output's chosen orders and delays).
    rows : list of list of dict
        ``rows[j]``, output j's table: na, nb and delay (nb and delay tuples, one per input), aic,
        fit (on the fitting data), validation_fit (on the held-out batches, or NaN) and error (why a
        point could not be fitted, else '').
    criterion : str
        'aic' or 'validation'.
    """

    best: MimoArxResult
    rows: list[list[dict[str, Any]]]
    criterion: str


def _select_mimo(
    u, y, na: list, nb: list, delay: list, criterion: str, validation, increments: bool
) -> OrderTable | MimoOrderTable:
    """select_order for MIMO data: for each output, every na, and every nb and delay per input."""
    U, Y = _mimo_arrays(u, y)
    ny, nu = Y.shape[2], U.shape[2]
    val = None
    if validation is not None:
        Uv, Yv = _mimo_arrays(validation[0], validation[1], "validation ")
        if (Uv.shape[2], Yv.shape[2]) != (nu, ny):
            raise ValueError(
                f"the validation data have {Uv.shape[2]} input(s) and {Yv.shape[2]} output(s), the fitting data "
                f"{nu} and {ny}"
            )
        val = (Uv, Yv)
    if ny == nu == 1:  # SISO data, as arx takes them
        siso = None if val is None else (val[0][:, :, 0], val[1][:, :, 0])
        return select_order(U[:, :, 0], Y[:, :, 0], na, nb, delay, criterion, siso, increments)
    us, ys = _mimo_signals(U, Y, increments)
    vus, vys = _mimo_signals(*val, increments, "validation ") if val is not None else ([], [])
    for j, vy in enumerate(vys):
        _varying(f"validation y[:, :, {j}]'s differences" if increments else f"validation y[:, :, {j}]", vy)
    grid = list(product(na, product(nb, repeat=nu), product(delay, repeat=nu)))
    tables, chosen = [], []
    for j in range(ny):
        rows: list[dict[str, Any]] = []
        fits: list[tuple[_Output, float, float]] = []
        for a, bs, ds in grid:
            point = dict(na=a, nb=bs, delay=ds)
            try:
                checked = [_orders(a, b, d) for b, d in zip(bs, ds)]
                nbj, dj = [c[1] for c in checked], [c[2] for c in checked]
                rows_j = _mimo_sizes(ys[j], j, checked[0][0], nbj, dj)
                out = _miso(us, ys[j], j, checked[0][0], nbj, dj, rows_j, increments)
            except ValueError as e:
                rows.append(dict(point, aic=np.nan, fit=np.nan, validation_fit=np.nan, error=str(e)))
                continue
            vf = _fit(out.model, _inputs(vus), vys[j]) if val is not None else np.nan
            rows.append(dict(point, aic=out.aic, fit=out.fit, validation_fit=vf, error=""))
            fits.append((out, out.aic, vf))
        if not fits:
            raise ValueError(
                f"no point of the grid could be fitted for output {j}: " + "; ".join(str(r["error"]) for r in rows[:3])
            )
        chosen.append(_pick(fits, rows, criterion))
        tables.append(rows)
    return MimoOrderTable(best=_assembled(chosen, increments, None), rows=tables, criterion=criterion)
