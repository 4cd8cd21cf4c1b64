"""A CARIMA model from recorded batches: ARX by least squares, and a choice of its orders.

Each batch starts at rest (conventions §1): the regressors before t = 0 are zero. A batch holds
inputs ``u(0..T-1)`` and outputs ``y(0..T)`` (as ``Result.u`` and ``Result.y``; outputs of the
same length as the inputs are accepted too). The model is the one of eq. (1):

    y(t) = -a1 y(t-1) - .. - a_na y(t-na) + b1 u(t-d-1) + .. + b_nb u(t-d-nb) + e(t)

with ``d`` samples of extra dead time (``Carima.b`` then starts with d zeros). With
``increments=True`` it is fitted to the differences between consecutive batches,
``A dy = B du`` (eq. 11): the model the controller itself uses, blind to any disturbance that
repeats every batch.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from itertools import product
from typing import Any

import numpy as np

from . import _checks
from ._checks import integer, real_array, samples
from .model import Carima

__all__ = ["ArxResult", "arx", "select_order", "OrderTable"]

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


def arx(u, y, na: int, nb: int, delay: int = 0, increments: bool = False, dt: float | None = None) -> ArxResult:
    """Fit an ARX model to recorded batches by least squares.

    Parameters
    ----------
    u : array_like
        The inputs: one batch (1-D), a 2-D array with a batch a row, or a list of batches of any
        lengths.
    y : array_like
        The outputs, laid out as u; each batch as long as its u, or one sample longer.
    na, nb : int
        The orders of A and B (>= 1; na, and delay + nb, at most the longest batch's samples t >= 1).
    delay : int, optional
        Extra dead time in samples (B = q^-(delay+1) (b1 + b2 q^-1 + ..)); default 0. A float that
        is a whole number (3.0) is taken, 3.5 is refused.
    increments : bool, optional
        Fit the differences of consecutive batches (eq. 11), which removes a disturbance that
        repeats every batch; needs at least two batches of one length.
    dt : float, optional
        The sample time of the data in seconds: the model carries it (a task at another dt is
        then refused by a run).

    Returns
    -------
    ArxResult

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
        then constant from t = 1).

    Examples
    --------
    >>> plant = Carima(a=[-0.8], b=[0.5])
    >>> u = np.sin(np.arange(50) / 3.0)
    >>> fit = arx(u, plant.simulate(u), na=1, nb=1)
    >>> np.round(fit.parameters, 10).tolist()
    [-0.8, 0.5]
    """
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
) -> OrderTable:
    """Fit :func:`arx` over a grid of orders and dead times and keep the best.

    Parameters
    ----------
    u, y : array_like
        The fitting batches, as for :func:`arx`.
    na, nb, delay : iterable of int, optional
        The grid.
    criterion : {'aic', 'validation'}, optional
        The lowest AIC on the fitting data (default), or the highest fit on held-out batches.
    validation : (u_val, y_val), optional
        The held-out batches (needed for 'validation'; reported for 'aic' too).
    increments : bool, optional
        As for :func:`arx`.

    Returns
    -------
    OrderTable

    Raises
    ------
    ValueError
        If no point of the grid can be fitted, the criterion needs data that were not given, or
        the validation outputs do not vary over t >= 1 (their fit is undefined).
    """
    if criterion not in ("aic", "validation"):
        raise ValueError(f"criterion must be 'aic' or 'validation', got {criterion!r}")
    if criterion == "validation" and validation is None:
        raise ValueError("criterion='validation' needs validation=(u_val, y_val), batches not used for the fit")
    val = _data(validation[0], validation[1], bool(increments)) if validation is not None else None
    if val is not None:
        _varying("validation y's differences" if increments else "validation y", val[1])
    rows: list[dict[str, Any]] = []
    fits: list[tuple[ArxResult, float]] = []
    for a, b, d in product(na, nb, delay):
        try:
            res = arx(u, y, a, b, d, increments)
        except ValueError as e:
            rows.append(dict(na=a, nb=b, delay=d, aic=np.nan, fit=np.nan, validation_fit=np.nan, error=str(e)))
            continue
        vf = _fit(res.model, *val) if val is not None else np.nan
        rows.append(dict(na=a, nb=b, delay=d, aic=res.aic, fit=res.fit, validation_fit=vf, error=""))
        fits.append((res, vf))
    if not fits:
        raise ValueError("no point of the grid could be fitted: " + "; ".join(str(r["error"]) for r in rows[:3]))
    if criterion == "aic":
        best, _ = min(fits, key=lambda rv: rv[0].aic)
        rows.sort(key=lambda r: np.inf if np.isnan(r["aic"]) else float(r["aic"]))
    else:
        best, _ = max(fits, key=lambda rv: -np.inf if np.isnan(rv[1]) else rv[1])
        rows.sort(key=lambda r: np.inf if np.isnan(r["validation_fit"]) else -float(r["validation_fit"]))
    return OrderTable(best=best, rows=rows, criterion=criterion)
