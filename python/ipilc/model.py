"""The CARIMA model (eqs. 1-3) and the point-to-point task (eq. 4): constant descriptions."""

from __future__ import annotations

import warnings

import numpy as np

from . import _core
from ._checks import at, core, core_range, first_failing, integer, number, sample_time, samples, vector


class Carima:
    """The CARIMA model ``A(q^-1) y = B(q^-1) u + w`` of eqs. (1)-(3).

    ``A = 1 + a1 q^-1 + ... + an q^-n`` and ``B = b1 q^-1 + ... + bm q^-m``: B starts at ``q^-1``,
    so the input reaches the output one sample later (docs/conventions.md §1).

    Parameters
    ----------
    a : array_like, shape (n,)
        ``a1..an``; the leading 1 of A is implied and is not passed (with ``a_full=True``:
        ``[1, a1, .., an]``).
    b : array_like, shape (m,)
        ``b1..bm``; leading zeros are extra input dead time, but b must not be all zero.
    a_full : bool, optional
        Whether a is the whole of A, leading 1 included. Without it, ``a[0] == 1`` is refused: it
        is far more often a full denominator passed as a than a first coefficient of exactly 1
        (which ``a_full=True`` writes as ``[1, 1, ..]``).
    dt : float, optional
        The sample time in seconds, if known (set by :meth:`from_control`); used by
        :meth:`to_control` and :meth:`PointToPoint.from_seconds`.

    Raises
    ------
    TypeError
        If a or b holds anything but real numbers.
    ValueError
        If a or b is not 1-D (a shape); if ``a[0] == 1`` without ``a_full=True``, or ``a[0] != 1``
        with it; or, with the core's message, a or b is empty, has a non-finite entry (named), or b
        is all zero.

    Examples
    --------
    >>> model = Carima(a=[-1.5, 0.7], b=[1.0, 0.5])
    >>> model.markov(3)
    array([1. , 2. , 2.3])
    """

    def __init__(self, a, b, *, a_full: bool = False, dt: float | None = None):
        a = vector("a", a)
        if a_full:
            if a.size < 2 or a[0] != 1.0:
                raise ValueError(
                    f"with a_full=True, a must be [1, a1, ..] with at least one a_i, got {a.tolist()!r:.80}; "
                    "Carima.from_polynomials normalises another leading coefficient"
                )
            a = a[1:]
        elif a.size and a[0] == 1.0:
            raise ValueError(
                f"a[0] == 1 in a = {a.tolist()!r:.80}: a holds a1..an, the leading 1 of A is implied. For a "
                "full denominator [1, a1, ..] pass a_full=True (or use Carima.from_polynomials or "
                "Carima.from_control); for a1 = 1 too: a_full=True with [1, 1, ..]"
            )
        self.a = a
        self.b = vector("b", b)
        status = _core.Carima(self.a, self.b).check()
        for name, x, bad in (("a", self.a, _core.Status.a_not_finite), ("b", self.b, _core.Status.b_not_finite)):
            if status == bad:
                core(status, f"got {at(name, x, int(np.flatnonzero(~np.isfinite(x))[0]))}")
        core(status)
        self.a.setflags(write=False)
        self.b.setflags(write=False)
        self.dt = sample_time("dt", dt)

    @classmethod
    def from_polynomials(cls, A, B, *, dt: float | None = None) -> Carima:
        """The model from full coefficient lists in ``q^-1``: ``A = [A0, A1, ..]``, ``B = [B0, B1, ..]``.

        Parameters
        ----------
        A : array_like
            ``A0 + A1 q^-1 + ...`` with ``A0 != 0``; the model is normalised by A0.
        B : array_like
            ``B0 + B1 q^-1 + ...`` with ``B0 == 0``: the input reaches the output one sample later
            (a non-zero B0 is direct feedthrough, which this CARIMA form has not).
        dt : float, optional
            The sample time, kept for :meth:`to_control` and :meth:`PointToPoint.from_seconds`.

        Returns
        -------
        Carima

        Examples
        --------
        >>> Carima.from_polynomials([2.0, -3.0, 1.4], [0.0, 2.0, 1.0])
        Carima(a=[-1.5, 0.7], b=[1.0, 0.5])
        """
        A, B = vector("A", A), vector("B", B)
        if A.size < 2 or A[0] == 0 or not np.isfinite(A[0]):
            raise ValueError(f"A must be [A0, A1, ..] with A0 != 0 and at least one more coefficient, got {A}")
        if B.size < 2 or B[0] != 0:
            raise ValueError(
                f"B must be [0, B1, ..]: B0 = {B[0] if B.size else None} would be direct feedthrough "
                "(this CARIMA model has B = b1 q^-1 + ..)"
            )
        return cls(A / A[0], B[1:] / A[0], a_full=True, dt=dt)

    @classmethod
    def from_control(cls, sys, delay: int = 0, dt: float | None = None, method: str = "zoh") -> Carima:
        """The model of a SISO python-control or SciPy system, discretised if continuous.

        Parameters
        ----------
        sys : control.TransferFunction, control.StateSpace, scipy.signal.lti or scipy.signal.dlti
            A single-input single-output system. A discrete one keeps its own sample time; a
            continuous one is sampled with `dt` and `method` (``control.sample_system``, or
            ``to_discrete`` for SciPy's).
        delay : int, optional
            Whole samples of input dead time added in front of B (leading zeros of b); a float that
            is a whole number (3.0) is taken, 3.5 is refused.
        dt : float, optional
            The sample time for a continuous system (required then); for a discrete one it must
            be its own.
        method : str, optional
            The discretisation, 'zoh' (default), 'foh', 'tustin', ... as python-control takes it.

        Returns
        -------
        Carima
            With ``dt`` set to the sample time (None if the discrete system had none).

        Raises
        ------
        ImportError
            For a python-control system when python-control is missing (``pip install ipilc[control]``).
        ValueError
            For a MIMO system (naming its sizes), a continuous one without dt, or direct feedthrough
            (not strictly proper).

        Examples
        --------
        >>> import control
        >>> Carima.from_control(control.tf([1.0, 0.5], [1.0, -1.5, 0.7], dt=1))
        Carima(a=[-1.5, 0.7], b=[1.0, 0.5], dt=1)
        """
        from scipy import signal  # here, not at import: scipy.signal takes longer to import than ipilc

        delay = samples("delay", delay, 0)
        with warnings.catch_warnings():  # SciPy warns of the numerator's leading zeros, trimmed below
            warnings.simplefilter("ignore", signal.BadCoefficients)
            num, den, sys_dt = _transfer_function(sys, dt, method)
        num = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), "f")
        den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
        if den.size < 2:
            raise ValueError(f"the system has no pole (denominator {den.tolist()}): it is not a dynamic model")
        if num.size >= den.size:
            raise ValueError(
                f"the system is not strictly proper (numerator degree {num.size - 1}, denominator "
                f"degree {den.size - 1}): it has direct feedthrough, and this CARIMA model has "
                "B = b1 q^-1 + .., so the input reaches the output one sample later"
            )
        n = den.size - 1  # num(z)/den(z) = q^-(n-d) num(q^-1 form) / den(q^-1 form), d = deg num
        b = np.r_[np.zeros(n - num.size), num]  # b_1 .. b_n
        return cls(den / den[0], np.r_[np.zeros(delay), b / den[0]], a_full=True, dt=sys_dt)

    def to_control(self, dt: float | None = None):
        """The model as a python-control ``TransferFunction`` in z (``pip install ipilc[control]``).

        Parameters
        ----------
        dt : float, optional
            The sample time; default the model's own (from :meth:`from_control`), else 1.0.

        Returns
        -------
        control.TransferFunction
            ``B(z^-1) / A(z^-1)`` written in powers of z.
        """
        control = _control()
        L = max(self.n, self.m)
        den = np.r_[1.0, self.a, np.zeros(L - self.n)]
        num = np.r_[0.0, self.b, np.zeros(L - self.m)]
        return control.tf(np.trim_zeros(num, "f"), den, dt if dt is not None else (self.dt or 1.0))

    @property
    def n(self) -> int:
        """The order of A."""
        return self.a.size

    @property
    def m(self) -> int:
        """The order of B."""
        return self.b.size

    @property
    def delay(self) -> int:
        """Extra input delay: the leading zeros of b, so that ``g_1..g_delay = 0``."""
        return int(np.argmax(self.b != 0))

    def markov(self, count: int) -> np.ndarray:
        """The Markov parameters ``g_1..g_count`` of B/A (``g_1 = b1``), the columns of G of eq. (18).

        Parameters
        ----------
        count : int
            How many.

        Returns
        -------
        ndarray, shape (count,)
            The response ``y(1..count)`` to a unit pulse ``u(0) = 1``, by the plant recursion.
        """
        u = np.zeros(count)
        u[0] = 1.0
        return self.simulate(u)[1:]  # y(1..count)

    def simulate(self, u, w=None) -> np.ndarray:
        """One batch of the plant from rest: ``y(0..T)`` for the inputs ``u(0..T-1)``.

        Parameters
        ----------
        u : array_like, shape (T,)
            The inputs ``u(0..T-1)``.
        w : array_like, shape (T+1,), optional
            The disturbance ``w(0..T)`` of eq. (1); default zero.

        Returns
        -------
        ndarray, shape (T+1,)
            The outputs ``y(0..T)``.

        Examples
        --------
        >>> Carima([-0.5], [1.0]).simulate([1.0, 0.0, 0.0])
        array([0.  , 1.  , 0.5 , 0.25])
        """
        from scipy.signal import lfilter

        u = np.asarray(u, dtype=float)
        A = np.r_[1.0, self.a]
        Bu = lfilter(np.r_[0.0, self.b], [1.0], np.r_[u, 0.0])  # sum_j b_j u(t-j), t = 0..T
        return lfilter([1.0], A, Bu if w is None else Bu + np.asarray(w, dtype=float))

    def _as_core(self) -> _core.Carima:
        """The core's Carima (ipilc::Carima in double)."""
        return _core.Carima(self.a, self.b)

    def __repr__(self) -> str:
        a = f"a={self.a.tolist()}" if self.a[0] != 1.0 else f"a={[1.0] + self.a.tolist()}, a_full=True"
        return f"Carima({a}, b={self.b.tolist()}" + (")" if self.dt is None else f", dt={self.dt:g})")


def _sample_time(dt) -> float:
    """A sample time that must be given: finite and > 0 (TypeError for None)."""
    if dt is None:
        raise TypeError("dt must be a positive number of seconds, got None")
    out = sample_time("dt", dt)
    assert out is not None
    return out


def _control():
    try:
        import control
    except ImportError:
        raise ImportError("this needs python-control: pip install ipilc[control]") from None
    return control


def _transfer_function(sys, dt, method):
    """(num, den, dt) in descending powers of z of a SISO discrete system, sampling it if continuous."""
    from scipy import signal

    if isinstance(sys, (signal.lti, signal.dlti)):  # SciPy: no python-control needed
        if isinstance(sys, signal.lti):
            if dt is None:
                raise ValueError("sys is continuous: give dt, the sample time to discretise it with")
            sys = sys.to_discrete(_sample_time(dt), method=method)
        elif dt is not None and not np.isclose(dt, sys.dt):
            raise ValueError(f"sys is discrete with dt = {sys.dt}; dt = {dt} does not match")
        tf = sys.to_tf()
        num = np.asarray(tf.num, dtype=float)
        if num.ndim > 1 and num.shape[0] != 1:
            raise ValueError(f"sys must be SISO, got {num.shape[0]} outputs")
        return num.ravel(), np.asarray(tf.den, dtype=float), float(sys.dt) if sys.dt is not True else None
    control = _control()
    if not isinstance(sys, (control.TransferFunction, control.StateSpace)):
        raise TypeError(
            f"sys must be a python-control TransferFunction or StateSpace, or a SciPy lti/dlti, "
            f"got {type(sys).__name__}"
        )
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError(f"sys must be SISO, got {sys.noutputs} outputs x {sys.ninputs} inputs")
    if sys.isctime():
        if dt is None:
            raise ValueError("sys is continuous: give dt, the sample time to discretise it with")
        sys = control.sample_system(sys, _sample_time(dt), method=method)
    elif dt is not None and sys.dt is not True and not np.isclose(dt, sys.dt):
        raise ValueError(f"sys is discrete with dt = {sys.dt}; dt = {dt} does not match")
    num, den = control.tfdata(sys)
    return num[0][0], den[0][0], None if sys.dt is True else float(sys.dt)


class PointToPoint:
    """The point-to-point task of eq. (4): critical times with their targets, over a batch ``t = 0..T``.

    Parameters
    ----------
    times : array_like of int, shape (s,)
        Critical times ``1 <= t_1 < ... < t_s <= T``.
    values : array_like, shape (s,)
        Targets ``y_r(t_i)``: finite, and small enough that E_p cannot overflow (docs/conventions.md).
    T : int
        The last sample of a batch (``T + 1`` outputs, ``T`` inputs), ``1 <= T <= 2147483646``.
    dt : float, optional
        The sample time in seconds, if known (set by :meth:`from_seconds`): a run checks it against
        the model's, and its results, plots and tables are then in seconds too.

    Raises
    ------
    TypeError
        If times, values or T are not numbers (bools, text and dates are refused).
    ValueError
        If the times are not strictly increasing integers inside 1..T, a target is not finite or
        too large, or T is out of range: the core's message (with what it needs, for a huge T).

    Examples
    --------
    >>> task = PointToPoint(times=[32, 40, 65, 92], values=[6, 8, -5, 9], T=100)
    >>> task.s
    4
    """

    def __init__(self, times, values, T, *, dt: float | None = None):
        self.dt = sample_time("dt", dt)
        self.T = integer("T", T)
        t = vector("times", times)
        raw = np.asarray(times)
        # Integers only, as int64 without wrapping (1e300 or 2**63 would wrap): anything that is
        # not a whole number inside the core's int range is marked 0, which the core refuses.
        whole = np.isfinite(t) & (t == np.round(t)) & (np.abs(t) <= _core.max_T + 1)
        if raw.dtype.kind in "iu":  # exact, whatever float64 rounds them to
            whole &= (raw >= -(_core.max_T + 1)) & (raw <= _core.max_T + 1)
        self.times = np.where(whole, t, 0).astype(np.int64)
        self.values = vector("values", values)
        if self.values.size != t.size:
            raise ValueError(f"values must have one entry per time: {t.size} times, {self.values.size} values")
        T_core = self.T if abs(self.T) <= _core.max_T + 1 else _core.max_T + 1
        status = _core.Task(self.times, self.values, T_core).check()
        if status == _core.Status.times and self.T <= _core.max_T and t.size:
            i = first_failing(
                lambda p: _core.Task(self.times[:p], self.values[:p], T_core).check() != _core.Status.ok, t.size
            )
            core(status, f"got {at('times', raw, i)} in times {np.asarray(times).tolist()!r:.80}, T = {self.T}")
        if status == _core.Status.targets:
            core_range(status, "values", self.values, t.size)
        core(
            status,
            f"got times {np.asarray(times).tolist()!r:.80}, T = {self.T}"
            + (
                f" (a batch of T samples needs {24 * (self.T + 1):.3g} bytes for y, u and r)"
                if self.T > _core.max_T
                else ""
            ),
        )
        self.times.setflags(write=False)
        self.values.setflags(write=False)

    @classmethod
    def from_seconds(cls, times, values, duration: float, dt: float) -> PointToPoint:
        """The task with its critical times and batch length in seconds, on the sample grid of dt.

        Parameters
        ----------
        times : array_like
            Critical times in seconds (``t_i = times[i] / dt`` samples).
        values : array_like
            Targets ``y_r(t_i)``.
        duration : float
            The batch length in seconds (``T = duration / dt``).
        dt : float
            The sample time in seconds (a model's ``dt``).

        Returns
        -------
        PointToPoint

        Raises
        ------
        ValueError
            If a time or the duration is not on the sample grid (to 1e-9 of a sample).

        Examples
        --------
        >>> PointToPoint.from_seconds([0.5, 1.2], [1.0, 2.0], duration=2.0, dt=0.1)
        PointToPoint(times=[5, 12], values=[1.0, 2.0], T=20, dt=0.1)
        """
        dt = _sample_time(dt)
        samples = vector("times", times) / dt
        length = number("duration", duration) / dt
        for name, x, given in (
            ("times", samples, np.asarray(times)),
            ("duration", np.array([length]), np.array([duration])),
        ):
            off = np.abs(x - np.round(x)) > 1e-9 * np.maximum(1.0, np.abs(x))
            if np.any(off):
                i = int(np.argmax(off))
                raise ValueError(
                    f"{name}: {float(given.ravel()[i]):g} s is not on the sample grid of dt = {dt:g} s "
                    f"({float(x[i]):.6g} samples)"
                )
        return cls(np.round(samples).astype(np.int64), values, int(round(length)), dt=dt)

    def with_dt(self, dt: float | None) -> PointToPoint:
        """The same task with another sample time.

        Parameters
        ----------
        dt : float or None
            The sample time in seconds, or None (unknown).

        Returns
        -------
        PointToPoint
        """
        return PointToPoint(self.times, self.values, self.T, dt=dt)

    @property
    def seconds(self) -> np.ndarray | None:
        """The critical times in seconds, ``t_i dt``; None when dt is unknown."""
        return None if self.dt is None else self.times * self.dt

    @property
    def s(self) -> int:
        """The number of critical times."""
        return self.times.size

    def error(self, y) -> np.ndarray:
        """``E_p`` of eq. (25): the sum of squared errors at the critical times.

        Parameters
        ----------
        y : array_like, shape (..., T+1)
            Outputs of one or more batches.

        Returns
        -------
        ndarray, shape (...)
            ``sum_i (y_r(t_i) - y(t_i))^2`` for each batch.
        """
        y = np.asarray(y, dtype=float)
        return np.sum((self.values - y[..., self.times]) ** 2, axis=-1)

    def _as_core(self) -> _core.Task:
        """The core's Task (ipilc::Task with its storage)."""
        return _core.Task(self.times, self.values, self.T)

    def __repr__(self) -> str:
        dt = "" if self.dt is None else f", dt={self.dt:g}"
        return f"PointToPoint(times={self.times.tolist()}, values={self.values.tolist()}, T={self.T}{dt})"
