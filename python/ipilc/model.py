"""The CARIMA model (eqs. 1-3) and the point-to-point task (eq. 4): constant descriptions.

Both are multivariable too (ny outputs, nu inputs; the conventions of issue 23: a[i-1] = A_i is
ny x ny, b[j-1] = B_j is ny x nu, signals time-major); SISO (ny = nu = 1) keeps its 1-D
coefficients, times and values.
"""

from __future__ import annotations

import warnings
from functools import reduce
from typing import Any

import numpy as np

from . import _core
from ._checks import (
    at,
    core,
    core_range,
    first_failing,
    integer,
    number,
    real_array,
    sample_time,
    samples,
    vector,
)


class Carima:
    """The CARIMA model ``A(q^-1) y = B(q^-1) u + w`` of eqs. (1)-(3), SISO or multivariable.

    ``A = 1 + a1 q^-1 + ... + an q^-n`` and ``B = b1 q^-1 + ... + bm q^-m``: B starts at ``q^-1``,
    so the input reaches the output one sample later (docs/conventions.md §1). With ny outputs and
    nu inputs, ``A = I + A_1 q^-1 + ..`` has ny x ny coefficients and ``B = B_1 q^-1 + ..`` ny x nu
    ones.

    Parameters
    ----------
    a : array_like, shape (n,), (n, ny, ny) or a list of ny 1-D arrays
        SISO: ``a1..an``; the leading 1 of A is implied and is not passed (with ``a_full=True``:
        ``[1, a1, .., an]``). MIMO: the full A as ``a[i-1] = A_i``, shape (n, ny, ny); or a
        diagonal A as one denominator per output, ``a[j] = [a1, ..]`` of ``A_jj`` (a list of 1-D
        arrays or an (ny, n) array), orders may differ (padded with zeros to the largest). A 1-D a
        with MIMO b is the one output's A (ny = 1 only).
    b : array_like, shape (m,), (m, ny, nu) or ny lists of nu 1-D arrays
        SISO: ``b1..bm``; leading zeros are extra input dead time, but b must not be all zero.
        MIMO: a NumPy array (or a list of 2-D arrays) is read as blocks, ``b[j-1] = B_j`` of shape
        (m, ny, nu); nested Python lists are read per channel, ``b[j][i] = [b1, ..]`` of
        ``B_ji`` (input i -> output j), lengths may differ (padded with zeros to the largest). No
        input's column of B may be all zero.
    a_full : bool, optional
        Whether a is the whole of A, leading 1 (MIMO: ``A_0 = I``, or each row's leading 1)
        included. Without it, ``a[0] == 1`` is refused (MIMO: ``a[0]`` the identity, or a row
        starting with 1): it is far more often a full denominator passed as a than a first
        coefficient of exactly 1 (which ``a_full=True`` writes as ``[1, 1, ..]``).
    dt : float, optional
        The sample time in seconds, if known (set by :meth:`from_control`); used by
        :meth:`to_control` and :meth:`PointToPoint.from_seconds`.

    Attributes
    ----------
    a, b : ndarray
        SISO: the 1-D ``a1..an``, ``b1..bm``. MIMO: the blocks, as :attr:`a_blocks` and
        :attr:`b_blocks`. Read-only.
    dt : float or None
        The sample time in seconds.

    Raises
    ------
    TypeError
        If a or b holds anything but real numbers.
    ValueError
        If a or b is not 1-D (a shape); if ``a[0] == 1`` without ``a_full=True``, or ``a[0] != 1``
        with it; or, with the core's message, a or b is empty, has a non-finite entry (named), or b
        is all zero. MIMO: shapes that disagree (named with both shapes), a per-channel list of
        the wrong length, a non-finite entry (named ``a[i, j, l]``, ``a[j][l]``, ``b[l, j, i]``
        or ``b[j][i][l]`` as it was given), or an input whose column of B is all zero.

    Notes
    -----
    A 1 x 1 model given in the MIMO forms is the SISO model (1-D a and b). Signals are time-major:
    :meth:`simulate` takes u of shape (T, nu) and returns y of shape (T+1, ny).

    Examples
    --------
    >>> model = Carima(a=[-1.5, 0.7], b=[1.0, 0.5])
    >>> model.markov(3)
    array([1. , 2. , 2.3])

    Two outputs, two inputs, one denominator per output and the coefficients per channel:

    >>> mimo = Carima(a=[[-0.5], [-0.8, 0.1]], b=[[[1.0], [0.0, 0.5]], [[0.2], [1.0]]])
    >>> mimo
    Carima(ny=2, nu=2, n=2, m=2)
    >>> mimo.a_blocks.shape, mimo.b_blocks.shape
    ((2, 2, 2), (2, 2, 2))
    >>> mimo.delays
    array([[0, 1],
           [0, 0]])
    >>> mimo.simulate(np.array([[1.0, 0.0], [0.0, 0.0]]))
    array([[0.  , 0.  ],
           [1.  , 0.2 ],
           [0.5 , 0.16]])
    """

    def __init__(self, a, b, *, a_full: bool = False, dt: float | None = None):
        form = _mimo_b(b)
        if form is not None:
            blocks, b_name, b_hint = form
            m, ny, nu = blocks.shape
            if ny == 0 or nu == 0:
                raise ValueError(f"b has shape {blocks.shape}: a model needs at least one output and one input")
            a_blocks, a_name = _mimo_a(a, ny, a_full, b_hint)
            if (ny, nu) != (1, 1):
                self._mimo(a_blocks, blocks, a_name, b_name)
                self.dt = sample_time("dt", dt)
                return
            a, b = a_blocks[:, 0, 0], blocks[:, 0, 0]  # 1 x 1: the SISO model
            a, a_full = (np.r_[1.0, a], True) if a_full and a.size else (a, False)
        self._siso(a, b, a_full)
        self.dt = sample_time("dt", dt)

    def _siso(self, a, b, a_full: bool) -> None:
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
        self._ny = self._nu = 1

    def _mimo(self, a: np.ndarray, b: np.ndarray, a_name, b_name) -> None:
        """The core's rules on the coefficients of a MIMO model (asked of it on the flattened
        coefficients and on each input's column), named where the caller gave them."""
        status = _core.Carima(a.ravel(), b.ravel()).check()
        if status == _core.Status.a_not_finite:
            core(status, f"got {a_name()}")
        if status == _core.Status.b_not_finite:
            core(status, f"got {b_name()}")
        if status in (_core.Status.ok, _core.Status.b_all_zero):
            for i in range(b.shape[2]):
                column = _core.Carima(np.zeros(1), np.ascontiguousarray(b[:, :, i]).ravel()).check()
                if column == _core.Status.b_all_zero:
                    core(column, f"input {i} never reaches any output: b[:, :, {i}] (column {i} of B) is all zero")
        core(status, f"got n = {a.shape[0]} (a of shape {a.shape}), m = {b.shape[0]} (b of shape {b.shape})")
        self.a, self.b = a, b
        self.a.setflags(write=False)
        self.b.setflags(write=False)
        self._ny, self._nu = b.shape[1], b.shape[2]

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
    def from_control(cls, sys, delay=0, dt: float | None = None, method: str = "zoh") -> Carima:
        """The model of a python-control or SciPy system, SISO or MIMO, discretised if continuous.

        Parameters
        ----------
        sys : control.TransferFunction, control.StateSpace, scipy.signal.lti or scipy.signal.dlti
            A system with ny outputs and nu inputs. A discrete one keeps its own sample time; a
            continuous one is sampled with `dt` and `method` (``control.sample_system``, or
            ``to_discrete`` for SciPy's; a MIMO transfer function channel by channel, a state
            space as a whole).
        delay : int or array_like of int, shape (ny, nu), optional
            Whole samples of input dead time added in front of B (leading zeros of b); a float that
            is a whole number (3.0) is taken, 3.5 is refused. MIMO: ``delay[j, i]`` for the channel
            input i -> output j; one number is the same delay for every channel (the only
            broadcast: any other shape than (ny, nu) is refused).
        dt : float, optional
            The sample time for a continuous system (required then); for a discrete one it must
            be its own.
        method : str, optional
            The discretisation, 'zoh' (default), 'foh', 'tustin', ... as python-control takes it.

        Returns
        -------
        Carima
            With ``dt`` set to the sample time (None if the discrete system had none). SISO for a
            1 x 1 system (1-D a and b, as ever).

        Raises
        ------
        ImportError
            For a python-control system when python-control is missing (``pip install ipilc[control]``).
        TypeError
            For a system of another type, or a delay array for a SISO system.
        ValueError
            For a continuous system without dt, a channel with direct feedthrough (not strictly
            proper, named), or a delay of another shape than (ny, nu) (naming both) or not a whole
            number of samples >= 0 (named).

        Notes
        -----
        MIMO: each channel ``G_ji`` is sampled on its own and each output row is then written over
        one common denominator, the product of the row's distinct channel denominators (equal ones,
        compared exactly after normalisation, counted once: every channel of a state space has
        ``det(zI - A)``), so that A is diagonal: ``A_jj`` is that product and
        ``B_ji = num_ji * (the other factors) * q^-delay[j, i]``. Row j's order is the sum of the
        orders of its distinct channel denominators (a common factor of two different
        denominators is not cancelled); n is the largest row's, the others padded with zeros. A
        state space's numerators are ``det(zI - A)`` times its Markov parameters ``C A^(k-1) B``
        (cut at degree n), so a channel its structure makes zero or delayed keeps exact zeros.

        Examples
        --------
        >>> import control
        >>> Carima.from_control(control.tf([1.0, 0.5], [1.0, -1.5, 0.7], dt=1))
        Carima(a=[-1.5, 0.7], b=[1.0, 0.5], dt=1)

        Two first-order channels of one output share its row's denominator, their product:

        >>> G = control.tf([[[1.0], [2.0]]], [[[1.0, -0.5], [1.0, -0.8]]], dt=1)
        >>> model = Carima.from_control(G, delay=[[0, 2]])
        >>> model
        Carima(ny=1, nu=2, n=2, m=4, dt=1)
        >>> model.a_blocks[:, 0, 0], model.b_blocks[:, 0, :]
        (array([-1.3,  0.4]), array([[ 1. ,  0. ],
               [-0.8,  0. ],
               [ 0. ,  2. ],
               [ 0. , -1. ]]))
        """
        from scipy import signal  # here, not at import: scipy.signal takes longer to import than ipilc

        scalar = np.ndim(delay) == 0
        if scalar:
            delay = samples("delay", delay, 0)
        ny, nu = _system_size(sys)
        if (ny, nu) != (1, 1):
            return cls._from_channels(sys, ny, nu, delay, dt, method)
        if not scalar:
            raise TypeError(
                f"delay must be a whole number of samples for a SISO system, got shape {np.shape(delay)} "
                "(a (ny, nu) array of delays is for a MIMO system)"
            )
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

    @classmethod
    def _from_channels(cls, sys, ny: int, nu: int, delay, dt, method: str) -> Carima:
        """from_control for a MIMO system: each row over the product of its distinct denominators."""
        from scipy import signal

        delays = _channel_delays(delay, ny, nu)
        with warnings.catch_warnings():  # SciPy warns of the numerators' leading zeros, trimmed below
            warnings.simplefilter("ignore", signal.BadCoefficients)
            channels, sys_dt = _channel_functions(sys, ny, nu, dt, method)
        rows, b = [], []
        for j in range(ny):
            dens: list[np.ndarray] = []  # the row's distinct denominators, monic, in q^-1
            parts: list[tuple[np.ndarray, int] | None] = []  # (numerator from q^0, its den's index); None: zero
            for i in range(nu):
                num, den = channels[j][i]
                num = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), "f")
                den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
                if num.size == 0:
                    parts.append(None)
                    continue
                if num.size >= den.size:
                    raise ValueError(
                        f"the channel input {i} -> output {j} is not strictly proper (numerator degree "
                        f"{num.size - 1}, denominator degree {den.size - 1}): it has direct feedthrough, and "
                        "this CARIMA model has B = B_1 q^-1 + .., so an input reaches an output one sample later"
                    )
                monic = den / den[0]
                k = next((k for k, d in enumerate(dens) if np.array_equal(d, monic)), None)
                if k is None:
                    dens.append(monic)
                    k = len(dens) - 1
                order = den.size - 1
                parts.append((np.r_[np.zeros(order - num.size + 1), num / den[0]], k))
            rows.append(reduce(np.convolve, dens, np.ones(1)))
            row = []
            for i, part in enumerate(parts):
                if part is None:
                    row.append(np.zeros(0))
                    continue
                num, k = part
                others = reduce(np.convolve, [d for h, d in enumerate(dens) if h != k], np.ones(1))
                row.append(np.r_[np.zeros(delays[j, i]), np.convolve(num, others)][1:])  # b_1, b_2, ..
            b.append(row)
        return cls(rows, b, a_full=True, dt=sys_dt)

    def to_control(self, dt: float | None = None):
        """The model as a python-control ``TransferFunction`` in z (``pip install ipilc[control]``).

        Parameters
        ----------
        dt : float, optional
            The sample time; default the model's own (from :meth:`from_control`), else 1.0.

        Returns
        -------
        control.TransferFunction
            ``B(z^-1) / A(z^-1)`` written in powers of z; MIMO the ny x nu matrix ``A^-1 B``:
            channel ``B_ji / A_jj`` for a diagonal A (not reduced: a row's common denominator
            stays), ``(adj(A) B)_ji / det(A)`` for a full one.
        """
        control = _control()
        dt = dt if dt is not None else (self.dt or 1.0)
        if self.is_siso:
            L = max(self.n, self.m)
            den = np.r_[1.0, self.a, np.zeros(L - self.n)]
            num = np.r_[0.0, self.b, np.zeros(L - self.m)]
            return control.tf(np.trim_zeros(num, "f"), den, dt)
        ny, nu = self.ny, self.nu
        A = [[np.r_[float(j == k), self.a[:, j, k]] for k in range(ny)] for j in range(ny)]  # q^-1, from q^0
        B = [[np.r_[0.0, self.b[:, j, i]] for i in range(nu)] for j in range(ny)]
        if self._diagonal():
            pairs = [[(B[j][i], A[j][j]) for i in range(nu)] for j in range(ny)]
        else:
            det, adj = _determinant_and_adjugate(A)
            pairs = [
                [(reduce(_polyadd, [np.convolve(adj[j][k], B[k][i]) for k in range(ny)]), det) for i in range(nu)]
                for j in range(ny)
            ]
        nums: list[list[np.ndarray]] = []
        dens: list[list[np.ndarray]] = []
        for row in pairs:
            nums.append([])
            dens.append([])
            for num, den in row:
                num, den = _z_powers(num, den)
                nums[-1].append(num)
                dens[-1].append(den)
        return control.tf(nums, dens, dt)

    @property
    def n(self) -> int:
        """The order of A (MIMO: the number of blocks ``A_1..A_n``)."""
        return self.a.shape[0]

    @property
    def m(self) -> int:
        """The order of B (MIMO: the number of blocks ``B_1..B_m``)."""
        return self.b.shape[0]

    @property
    def ny(self) -> int:
        """The number of outputs (1 for SISO)."""
        return self._ny

    @property
    def nu(self) -> int:
        """The number of inputs (1 for SISO)."""
        return self._nu

    @property
    def is_siso(self) -> bool:
        """Whether the model has one output and one input (a and b are then 1-D)."""
        return self._ny == 1 and self._nu == 1

    @property
    def a_blocks(self) -> np.ndarray:
        """A's coefficients as blocks, shape (n, ny, ny): ``a_blocks[i-1] = A_i`` (SISO too: (n, 1, 1))."""
        return self.a.reshape(self.n, self.ny, self.ny)

    @property
    def b_blocks(self) -> np.ndarray:
        """B's coefficients as blocks, shape (m, ny, nu): ``b_blocks[j-1] = B_j`` (SISO too: (m, 1, 1))."""
        return self.b.reshape(self.m, self.ny, self.nu)

    @property
    def delay(self) -> int:
        """Extra input delay: the leading zeros of b, so that ``g_1..g_delay = 0``. SISO only: a MIMO
        model has :attr:`delays` and :attr:`input_delays` (TypeError here)."""
        if not self.is_siso:
            raise TypeError(
                f"delay is one number for a SISO model; this one has {self.ny} outputs x {self.nu} inputs: "
                "see delays (one per channel) and input_delays (one per input)"
            )
        return int(np.argmax(self.b != 0))

    @property
    def delays(self) -> np.ndarray:
        """Each channel's leading zero coefficients in B, shape (ny, nu): ``delays[j, i]`` for
        input i -> output j (a zero channel counts all m). SISO: ``[[delay]]``."""
        nonzero = self.b_blocks != 0
        return np.where(nonzero.any(axis=0), np.argmax(nonzero, axis=0), self.m)

    @property
    def input_delays(self) -> np.ndarray:
        """Each input's dead time, shape (nu,): the leading zero blocks of its column of B over all
        outputs (``B_1..B_d`` have column i zero). SISO: ``[delay]``."""
        return self.delays.min(axis=0)

    def markov(self, count: int) -> np.ndarray:
        """The Markov parameters ``g_1..g_count`` of B/A (``g_1 = b1``), the columns of G of eq. (18).

        Parameters
        ----------
        count : int
            How many.

        Returns
        -------
        ndarray, shape (count,) or (count, ny, nu)
            The response ``y(1..count)`` to a unit pulse ``u(0) = 1``, by the plant recursion; MIMO
            the blocks ``g_j = B_j - sum_{i=1}^{min(n, j-1)} A_i g_{j-i}`` (column i: the response to
            a pulse on input i).
        """
        if not self.is_siso:
            count = integer("count", count, 0)
            g = np.zeros((count, self.ny, self.nu))
            for j in range(count):  # g[j] = g_{j+1}
                g[j] = self.b[j] if j < self.m else 0.0
                for i in range(1, min(self.n, j) + 1):
                    g[j] -= self.a[i - 1] @ g[j - i]
            return g
        u = np.zeros(count)
        u[0] = 1.0
        return self.simulate(u)[1:]  # y(1..count)

    def simulate(self, u, w=None) -> np.ndarray:
        """One batch of the plant from rest: ``y(0..T)`` for the inputs ``u(0..T-1)``.

        Parameters
        ----------
        u : array_like, shape (T,) or (T, nu)
            The inputs ``u(0..T-1)`` (MIMO: time-major, ``u[t, i]``).
        w : array_like, shape (T+1,) or (T+1, ny), optional
            The disturbance ``w(0..T)`` of eq. (1); default zero.

        Returns
        -------
        ndarray, shape (T+1,) or (T+1, ny)
            The outputs ``y(0..T)``.

        Raises
        ------
        ValueError
            MIMO: u not (T, nu) or w not (T+1, ny) (naming the shapes).

        Examples
        --------
        >>> Carima([-0.5], [1.0]).simulate([1.0, 0.0, 0.0])
        array([0.  , 1.  , 0.5 , 0.25])
        """
        from scipy.signal import lfilter

        if not self.is_siso:
            return self._simulate(u, w)
        u = np.asarray(u, dtype=float)
        A = np.r_[1.0, self.a]
        Bu = lfilter(np.r_[0.0, self.b], [1.0], np.r_[u, 0.0])  # sum_j b_j u(t-j), t = 0..T
        return lfilter([1.0], A, Bu if w is None else Bu + np.asarray(w, dtype=float))

    def _simulate(self, u, w) -> np.ndarray:
        """simulate() for a MIMO model: B u by channel, then A's recursion (by row for a diagonal A)."""
        from scipy.signal import lfilter

        u = real_array("u", u)
        if u.ndim != 2 or u.shape[1] != self.nu:
            raise ValueError(f"u must have shape (T, nu) = (T, {self.nu}) (time-major), got {u.shape}")
        T = u.shape[0]
        x = np.zeros((T + 1, self.ny)) if w is None else real_array("w", w)
        if x.shape != (T + 1, self.ny):
            raise ValueError(f"w must have shape (T+1, ny) = {(T + 1, self.ny)}, got {x.shape}")
        x = x.copy()
        padded = np.r_[u, np.zeros((1, self.nu))]
        for j in range(self.ny):
            for i in range(self.nu):
                if np.any(self.b[:, j, i]):
                    x[:, j] += lfilter(np.r_[0.0, self.b[:, j, i]], [1.0], padded[:, i])
        if self._diagonal():
            return np.column_stack([lfilter([1.0], np.r_[1.0, self.a[:, j, j]], x[:, j]) for j in range(self.ny)])
        y = x
        for t in range(1, T + 1):
            k = min(self.n, t)
            y[t] -= np.einsum("ijl,il->j", self.a[:k], y[t - k : t][::-1])  # sum_i A_i y(t-i), i = 1..k
        return y

    def _diagonal(self) -> bool:
        """Whether A is diagonal (every A_i): always for SISO and from from_control."""
        off = ~np.eye(self.ny, dtype=bool)
        return not np.any(self.a_blocks[:, off])

    def _stacked_a(self) -> np.ndarray:
        """A in the core's storage: (n*ny, ny) float, rows ``i*ny..i*ny+ny-1 = A_{i+1}``."""
        return np.ascontiguousarray(self.a_blocks.reshape(self.n * self.ny, self.ny), dtype=float)

    def _stacked_b(self) -> np.ndarray:
        """B in the core's storage: (m*ny, nu) float, rows ``j*ny..j*ny+ny-1 = B_{j+1}``."""
        return np.ascontiguousarray(self.b_blocks.reshape(self.m * self.ny, self.nu), dtype=float)

    def _as_core(self):
        """The core's Carima (ipilc::Carima in double): _core.Carima, or _core.CarimaMimo with ny
        outputs and nu inputs (stacked blocks)."""
        if not self.is_siso:
            return _core.CarimaMimo(self._stacked_a(), self._stacked_b())
        return _core.Carima(self.a, self.b)

    def __repr__(self) -> str:
        if not self.is_siso:
            dt = "" if self.dt is None else f", dt={self.dt:g}"
            return f"Carima(ny={self.ny}, nu={self.nu}, n={self.n}, m={self.m}{dt})"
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


def _system_size(sys) -> tuple[int, int]:
    """(ny, nu) of a python-control or SciPy system; TypeError for anything else."""
    from scipy import signal

    if isinstance(sys, (signal.lti, signal.dlti)):  # SciPy: no python-control needed
        if isinstance(sys, signal.StateSpace):
            return int(np.atleast_2d(sys.C).shape[0]), int(np.atleast_2d(sys.B).shape[1])
        if isinstance(sys, signal.TransferFunction) and np.ndim(sys.num) > 1:
            return int(np.shape(sys.num)[0]), 1  # SciPy's transfer functions have one input
        return 1, 1
    control = _control()
    if not isinstance(sys, (control.TransferFunction, control.StateSpace)):
        raise TypeError(
            f"sys must be a python-control TransferFunction or StateSpace, or a SciPy lti/dlti, "
            f"got {type(sys).__name__}"
        )
    return int(sys.noutputs), int(sys.ninputs)


def _channel_delays(delay, ny: int, nu: int) -> np.ndarray:
    """The (ny, nu) whole delays of from_control: one number for all channels, else exactly (ny, nu)."""
    if np.ndim(delay) == 0:
        return np.full((ny, nu), delay, dtype=np.int64)  # already a whole number >= 0 (samples())
    if any(isinstance(x, (bool, np.bool_)) for x in np.asarray(delay, dtype=object).ravel()):
        raise TypeError(f"delay must be whole numbers of samples, got {delay!r:.60}")
    d = real_array("delay", delay, "whole numbers of samples")
    if d.shape != (ny, nu):
        raise ValueError(
            f"delay must be one number (every channel) or one per channel, shape (ny, nu) = {(ny, nu)} for "
            f"this system of {ny} outputs x {nu} inputs, got shape {d.shape}"
        )
    bad = ~(np.isfinite(d) & (d == np.round(d)))
    if bad.any():
        raise ValueError(f"{at('delay', d, int(np.argmax(bad)))} is not a whole number of samples")
    if (d < 0).any():
        raise ValueError(f"delay must be >= 0, got {at('delay', d, int(np.argmax(d < 0)))}")
    return d.astype(np.int64)


def _state_space_channels(A, B, C, D) -> list:
    """[j][i] = (num, den) in descending powers of z of a discrete state space's channels: den is
    det(zI - A) for every channel, and the numerators are den times the Markov parameters
    ``g_k = C A^(k-1) B`` cut at degree n (Cayley-Hamilton), so that a channel the structure makes
    zero (or slower) has exact zeros, not the rounding of a difference of polynomials."""
    A, B, C = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (A, B, C))
    n, ny, nu = A.shape[0], C.shape[0], B.shape[1]
    D = np.zeros((ny, nu)) + np.asarray(D, dtype=float)
    den = np.atleast_1d(np.real(np.poly(A))) if n else np.ones(1)
    g, x = [], B
    for _ in range(n):
        g.append(C @ x)
        x = A @ x
    num = np.zeros((n + 1, ny, nu))
    num[0] = D  # feedthrough: the coefficient of z^n (refused as not strictly proper)
    for k in range(1, n + 1):  # num_k = sum_{i=0}^{k-1} den_i g_{k-i}
        num[k] = sum((den[i] * g[k - i - 1] for i in range(k)), np.zeros((ny, nu)))
    return [[(num[:, j, i], den) for i in range(nu)] for j in range(ny)]


def _channel_functions(sys, ny: int, nu: int, dt, method):
    """([j][i] = (num, den) in descending powers of z, dt) of a MIMO system, sampled if continuous:
    a transfer function channel by channel, a state space as a whole."""
    from scipy import signal

    if isinstance(sys, (signal.lti, signal.dlti)):
        if isinstance(sys, signal.lti):
            if dt is None:
                raise ValueError("sys is continuous: give dt, the sample time to discretise it with")
            sys = sys.to_discrete(_sample_time(dt), method=method)
        elif dt is not None and not np.isclose(dt, sys.dt):
            raise ValueError(f"sys is discrete with dt = {sys.dt}; dt = {dt} does not match")
        sys_dt = float(sys.dt) if sys.dt is not True else None
        if isinstance(sys, signal.StateSpace):
            return _state_space_channels(sys.A, sys.B, sys.C, sys.D), sys_dt
        tf = sys.to_tf()
        num = np.atleast_2d(np.asarray(tf.num, dtype=float))
        return [[(num[j], np.asarray(tf.den, dtype=float))] for j in range(ny)], sys_dt
    control = _control()
    continuous = sys.isctime()
    if continuous:
        if dt is None:
            raise ValueError("sys is continuous: give dt, the sample time to discretise it with")
        dt = _sample_time(dt)
    elif dt is not None and sys.dt is not True and not np.isclose(dt, sys.dt):
        raise ValueError(f"sys is discrete with dt = {sys.dt}; dt = {dt} does not match")
    sys_dt = dt if continuous else (None if sys.dt is True else float(sys.dt))
    if isinstance(sys, control.StateSpace):
        if continuous:
            sys = control.sample_system(sys, dt, method=method)
        return _state_space_channels(sys.A, sys.B, sys.C, sys.D), sys_dt
    nums, dens = control.tfdata(sys)
    channels: list = []
    for j in range(ny):
        channels.append([])
        for i in range(nu):
            num, den = np.asarray(nums[j][i], dtype=float), np.asarray(dens[j][i], dtype=float)
            if continuous and np.any(num):
                sampled = control.tfdata(control.sample_system(control.tf(num, den), dt, method=method))
                num, den = sampled[0][0][0], sampled[1][0][0]
            channels[-1].append((num, den))
    return channels, sys_dt


def _polyadd(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """p + q, coefficients from the lowest power."""
    out = np.zeros(max(p.size, q.size))
    out[: p.size] += p
    out[: q.size] += q
    return out


def _determinant_and_adjugate(P: list) -> tuple[np.ndarray, list]:
    """det(P) and adj(P) of a square matrix of polynomials (coefficients from the lowest power), by
    Laplace expansion along the rows with the minors remembered (2^ny of them)."""
    memo: dict = {}

    def det(rows: tuple, cols: tuple) -> np.ndarray:
        if not rows:
            return np.ones(1)
        if (rows, cols) not in memo:
            out = np.zeros(1)
            for pos, c in enumerate(cols):
                term = np.convolve(P[rows[0]][c], det(rows[1:], cols[:pos] + cols[pos + 1 :]))
                out = _polyadd(out, term if pos % 2 == 0 else -term)
            memo[rows, cols] = out
        return memo[rows, cols]

    every = tuple(range(len(P)))

    def without(k: int) -> tuple:
        return every[:k] + every[k + 1 :]

    adj = [[(-1) ** (j + k) * det(without(k), without(j)) for k in every] for j in every]
    return det(every, every), adj


def _z_powers(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """num(q^-1) / den(q^-1) (coefficients from q^0, den[0] != 0) in descending powers of z."""
    num, den = np.trim_zeros(num, "b"), np.trim_zeros(den, "b")
    if not np.any(num):
        return np.zeros(1), np.ones(1)
    L = max(num.size, den.size)
    num, den = np.r_[num, np.zeros(L - num.size)], np.r_[den, np.zeros(L - den.size)]
    return np.trim_zeros(num, "f"), den


def _rows(x) -> list | None:
    """x as per-output 1-D float arrays when it is a list or tuple of 1-D sequences, else None."""
    if not isinstance(x, (list, tuple)) or not x or not all(_ndim(item) == 1 for item in x):
        return None
    return [vector(f"a[{j}]", item) for j, item in enumerate(x)]


def _ndim(x) -> int:
    try:
        return int(np.ndim(x))
    except ValueError:  # ragged: nested at least
        return 2


def _nested(x) -> list | None:
    """x as ny lists of nu 1-D float arrays when it is b per channel: a list or tuple of lists or
    tuples of which some item is a sequence; else None."""
    if not isinstance(x, (list, tuple)) or not x or not all(isinstance(row, (list, tuple)) for row in x):
        return None
    if not any(_ndim(c) >= 1 for row in x for c in row):
        return None
    return [[vector(f"b[{j}][{i}]", c) for i, c in enumerate(row)] for j, row in enumerate(x)]


def _first_bad(name: str, arrays) -> str:
    """``name[..][k] = value`` of the first non-finite entry of (index prefix, 1-D array) pairs."""
    for prefix, x in arrays:
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            return at(name + "".join(f"[{p}]" for p in prefix), x, int(bad[0]))
    return name


def _mimo_b(b):
    """(blocks (m, ny, nu), namer of the first non-finite entry, how b was read) for b in a MIMO
    form; None for anything else (the SISO form, or what the SISO checks will refuse)."""
    channels = _nested(b)
    if channels is not None:
        ny, nu = len(channels), len(channels[0])
        for j, row in enumerate(channels):
            if len(row) != nu:
                raise ValueError(
                    f"b[{j}] has {len(row)} channel(s) but b[0] has {nu}: per channel, b is ny lists of nu "
                    "coefficient arrays (b[j][i] for input i -> output j)"
                )
        blocks = np.zeros((max(c.size for row in channels for c in row), ny, nu))
        for j, row in enumerate(channels):
            for i, c in enumerate(row):
                blocks[: c.size, j, i] = c
        pairs = [((j, i), c) for j, row in enumerate(channels) for i, c in enumerate(row)]
        return (
            blocks,
            lambda: _first_bad("b", pairs),
            "b as nested lists is read per channel, b[j][i] for input i -> output j; (m, ny, nu) blocks "
            "go as a NumPy array",
        )
    try:
        ndim = np.asarray(b).ndim
    except (ValueError, TypeError):
        return None
    if ndim != 3:
        return None
    blocks = np.ascontiguousarray(real_array("b", b, "an array of real numbers"))
    return (
        blocks,
        lambda: at("b", blocks, int(np.flatnonzero(~np.isfinite(blocks))[0])),
        "b as an array is (m, ny, nu), b[l-1] = B_l",
    )


def _mimo_a(a, ny: int, a_full: bool, b_hint: str):
    """(blocks (n, ny, ny), namer of the first non-finite entry) of a MIMO model's a: full, or one
    denominator per output (diagonal), A_0 stripped with a_full=True and refused without."""
    rows: list[np.ndarray] | None = _rows(a)
    full, one = None, False
    if rows is None:
        arr = real_array("a", a, "an array of real numbers")
        if arr.ndim == 1:
            rows, one = [np.ascontiguousarray(arr)], True
        elif arr.ndim == 2:
            rows = [np.ascontiguousarray(r) for r in arr]
        elif arr.ndim == 3:
            full = np.ascontiguousarray(arr)
        else:
            raise ValueError(
                f"a must be the full A, shape (n, ny, ny), or one coefficient array per output, got shape {arr.shape}"
            )
    if full is not None:
        if full.shape[1:] != (ny, ny):
            raise ValueError(
                f"a has shape {full.shape} but b has {ny} output(s) ({b_hint}): a full A is (n, {ny}, {ny}) "
                "with a[i-1] = A_i"
            )
        starts = full.shape[0] > 0 and np.array_equal(full[0], np.eye(ny))
        if a_full:
            if full.shape[0] < 2 or not starts:
                raise ValueError(
                    f"with a_full=True, a must be [I, A_1, ..] with at least one A_i, got a of shape {full.shape}"
                    + ("" if not full.shape[0] else f" and a[0] = {full[0].tolist()!r:.80}")
                )
        elif starts:
            raise ValueError(
                f"a[0] is the identity in a of shape {full.shape}: a holds A_1..A_n, the A_0 = I of A is "
                "implied. For a full A [I, A_1, ..] pass a_full=True; for A_1 = I too: a_full=True with "
                "[I, I, ..]"
            )
        return (
            np.ascontiguousarray(full[1:] if a_full else full),
            lambda: at("a", full, int(np.flatnonzero(~np.isfinite(full))[0])),
        )
    assert rows is not None
    if len(rows) != ny:
        if one:
            raise ValueError(
                f"a is 1-D, one output's A, but b has {ny} outputs ({b_hint}): give one coefficient array per "
                f"output (a list of {ny}) or the full A, shape (n, {ny}, {ny})"
            )
        raise ValueError(f"a has {len(rows)} per-output coefficient array(s) but b has {ny} output(s) ({b_hint})")
    for j, r in enumerate(rows):
        name = "a" if one else f"a[{j}]"
        if a_full and (r.size == 0 or r[0] != 1.0):
            raise ValueError(
                f"with a_full=True, each output's a must be [1, a1, ..] (A_jj with its leading 1), got "
                f"{name} = {r.tolist()!r:.80}"
            )
        if not a_full and r.size and r[0] == 1.0:
            raise ValueError(
                f"{name}[0] == 1 in {name} = {r.tolist()!r:.80}: a holds a1..an of each output, the leading 1 of "
                "A_jj is implied. For full denominators [1, a1, ..] pass a_full=True (or use "
                "Carima.from_control); for a1 = 1 too: a_full=True with [1, 1, ..]"
            )
    stripped = [r[1:] if a_full else r for r in rows]
    blocks = np.zeros((max(r.size for r in stripped), ny, ny))
    for j, r in enumerate(stripped):
        blocks[: r.size, j, j] = r
    return blocks, lambda: _first_bad("a", [((), rows[0])] if one else [((j,), r) for j, r in enumerate(rows)])


class PointToPoint:
    """The point-to-point task of eq. (4): critical times with their targets, over a batch ``t = 0..T``.

    SISO, or per output of a MIMO model: each output j has its own critical times and targets, and
    may have none (free); E_p sums over the outputs and their points.

    Parameters
    ----------
    times : array_like of int, shape (s,), or a list of ny of them
        Critical times ``1 <= t_1 < ... < t_s <= T``; MIMO: ``times[j]`` those of output j (a list
        or tuple of ny sequences, an empty one for a free output).
    values : array_like, shape (s,), or a list of ny of them
        Targets ``y_r(t_i)``: finite, and small enough that E_p cannot overflow (docs/conventions.md);
        MIMO: ``values[j]`` one per time of ``times[j]`` (the bound is that of s, all outputs'
        points together).
    T : int
        The last sample of a batch (``T + 1`` outputs, ``T`` inputs), ``1 <= T <= 2147483646``.
    dt : float, optional
        The sample time in seconds, if known (set by :meth:`from_seconds`): a run checks it against
        the model's, and its results, plots and tables are then in seconds too.

    Attributes
    ----------
    times, values : ndarray, or tuples of ny of them (MIMO)
        SISO: the int64 times and the float targets (read-only). MIMO: one read-only array of each
        per output, as :attr:`per_output` lists them.
    T : int
        The last sample of a batch.
    dt : float or None
        The sample time in seconds.

    Raises
    ------
    TypeError
        If times, values or T are not numbers (bools, text and dates are refused).
    ValueError
        If the times are not strictly increasing integers inside 1..T, a target is not finite or
        too large, or T is out of range: the core's message (with what it needs, for a huge T);
        MIMO the output and the first bad index are named (``times[j][i]``, ``values[j][i]``),
        values not given per output as times are, or no output with a critical time.

    Notes
    -----
    A task with one output given per output (``[[5, 10]]``) is the SISO task.

    Examples
    --------
    >>> task = PointToPoint(times=[32, 40, 65, 92], values=[6, 8, -5, 9], T=100)
    >>> task.s
    4

    Two outputs, the second with a point of its own and the third free:

    >>> mimo = PointToPoint([[20, 50], [35], []], [[1.0, 2.0], [-1.0], []], T=60)
    >>> mimo.ny, mimo.s
    (3, 3)
    >>> mimo.flat()
    (array([20, 35, 50], dtype=int32), array([0, 1, 0], dtype=int32), array([ 1., -1.,  2.]))
    >>> float(mimo.error(np.zeros((61, 3))))
    6.0
    """

    times: Any  # SISO an ndarray, MIMO a tuple of them
    values: Any

    def __init__(self, times, values, T, *, dt: float | None = None):
        self.dt = sample_time("dt", dt)
        self.T = integer("T", T)
        per = _per_output(times)
        if per is not None:
            targets = _per_output_values(values, len(per))
            if len(per) > 1:
                self._mimo(per, targets)
                return
            times, values = per[0], targets[0]  # one output: the SISO task
        self._ny = 1
        t, raw, self.times = _whole_times("times", times)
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
        core(status, f"got times {np.asarray(times).tolist()!r:.80}, T = {self.T}" + self._huge())
        self.times.setflags(write=False)
        self.values.setflags(write=False)

    def _huge(self) -> str:
        """What a T past the core's range would need, for its message."""
        return (
            f" (a batch of T samples needs {24 * (self.T + 1):.3g} bytes for y, u and r)"
            if self.T > _core.max_T
            else ""
        )

    def _mimo(self, per: list, targets: list) -> None:
        """The core's rules on each output's times (the first bad one named) and on every target
        against the bound of all outputs' points together."""
        T_core = self.T if abs(self.T) <= _core.max_T + 1 else _core.max_T + 1
        times, values, raws = [], [], []
        for j, (tj, vj) in enumerate(zip(per, targets)):
            t, raw, ints = _whole_times(f"times[{j}]", tj)
            v = vector(f"values[{j}]", vj)
            if v.size != t.size:
                raise ValueError(
                    f"values[{j}] must have one entry per time of output {j}: {t.size} times, {v.size} values"
                )
            times.append(ints)
            values.append(v)
            raws.append(raw)
        s = sum(t.size for t in times)
        for j, (ints, raw) in enumerate(zip(times, raws)):
            if not ints.size:
                continue
            zeros = np.zeros(ints.size)
            status = _core.Task(ints, zeros, T_core).check()
            if status == _core.Status.times and self.T <= _core.max_T:
                i = first_failing(
                    lambda p, t=ints, z=zeros: _core.Task(t[:p], z[:p], T_core).check() != _core.Status.ok, ints.size
                )
                core(
                    status,
                    f"got {at(f'times[{j}]', raw, i)} in output {j}'s times {raw.tolist()!r:.80}, T = {self.T}",
                )
            core(status, f"got output {j}'s times {raw.tolist()!r:.80}, T = {self.T}" + self._huge())
        if s == 0:
            empty = np.zeros(0)
            core(
                _core.Task(empty.astype(np.int64), empty, T_core).check(),
                f"no output has a critical time (times = {[r.tolist() for r in raws]!r:.80}), T = {self.T}",
            )
        for j, v in enumerate(values):
            core_range(_core.Status.targets, f"values[{j}]", v, s)
        for x in times + values:
            x.setflags(write=False)
        self.times, self.values, self._ny = tuple(times), tuple(values), len(times)

    @classmethod
    def from_seconds(cls, times, values, duration: float, dt: float) -> PointToPoint:
        """The task with its critical times and batch length in seconds, on the sample grid of dt.

        Parameters
        ----------
        times : array_like, or a list of ny of them
            Critical times in seconds (``t_i = times[i] / dt`` samples); MIMO ``times[j]`` those of
            output j.
        values : array_like, or a list of ny of them
            Targets ``y_r(t_i)`` (MIMO: per output, as times).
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
            If a time or the duration is not on the sample grid (to 1e-9 of a sample; MIMO the
            output is named, ``times[j]``).

        Examples
        --------
        >>> PointToPoint.from_seconds([0.5, 1.2], [1.0, 2.0], duration=2.0, dt=0.1)
        PointToPoint(times=[5, 12], values=[1.0, 2.0], T=20, dt=0.1)
        >>> PointToPoint.from_seconds([[0.5], [0.3, 1.2]], [[1.0], [0.0, 2.0]], duration=2.0, dt=0.1)
        PointToPoint(times=[[5], [3, 12]], values=[[1.0], [0.0, 2.0]], T=20, dt=0.1)
        """
        dt = _sample_time(dt)
        per = _per_output(times)
        names = ["times"] if per is None else [f"times[{j}]" for j in range(len(per))]
        given = [times] if per is None else per
        samples = [vector(name, g) / dt for name, g in zip(names, given)]
        length = number("duration", duration) / dt
        for name, x, g in (
            *zip(names, samples, (np.asarray(g) for g in given)),
            ("duration", np.array([length]), np.array([duration])),
        ):
            off = np.abs(x - np.round(x)) > 1e-9 * np.maximum(1.0, np.abs(x))
            if np.any(off):
                i = int(np.argmax(off))
                raise ValueError(
                    f"{name}: {float(g.ravel()[i]):g} s is not on the sample grid of dt = {dt:g} s "
                    f"({float(x[i]):.6g} samples)"
                )
        grid = [np.round(x).astype(np.int64) for x in samples]
        return cls(grid[0] if per is None else grid, values, int(round(length)), dt=dt)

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
        if self._ny > 1:
            return PointToPoint(list(self.times), list(self.values), self.T, dt=dt)
        return PointToPoint(self.times, self.values, self.T, dt=dt)

    @property
    def ny(self) -> int:
        """The number of outputs the task has points for (1 for SISO)."""
        return self._ny

    @property
    def per_output(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """``[(times_j, values_j), ..]``, one pair per output (SISO: one), int64 and float arrays."""
        if self._ny == 1:
            return [(self.times, self.values)]
        return list(zip(self.times, self.values))

    @property
    def seconds(self) -> Any:
        """The critical times in seconds, ``t_i dt`` (MIMO a tuple, one array per output); None when dt
        is unknown."""
        if self.dt is None:
            return None
        return self.times * self.dt if self._ny == 1 else tuple(t * self.dt for t in self.times)

    @property
    def s(self) -> int:
        """The number of critical times (MIMO: of all outputs together)."""
        return sum(t.size for t, _ in self.per_output)

    def flat(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The points as the core takes them: (times, outputs, values) sorted by (time, output).

        Returns
        -------
        times : ndarray of int32, shape (s,)
        outputs : ndarray of int32, shape (s,)
            The output each point is on (SISO: all 0).
        values : ndarray of float, shape (s,)
        """
        pairs = self.per_output
        t = np.concatenate([p[0] for p in pairs])
        j = np.concatenate([np.full(p[0].size, k) for k, p in enumerate(pairs)])
        v = np.concatenate([p[1] for p in pairs])
        order = np.lexsort((j, t))
        return t[order].astype(np.int32), j[order].astype(np.int32), v[order].astype(float)

    def error(self, y) -> np.ndarray:
        """``E_p`` of eq. (25): the sum of squared errors at the critical times.

        Parameters
        ----------
        y : array_like, shape (..., T+1), MIMO (..., T+1, ny)
            Outputs of one or more batches (MIMO time-major: ``y[..., t, j]``).

        Returns
        -------
        ndarray, shape (...)
            ``sum_i (y_r(t_i) - y(t_i))^2`` for each batch (MIMO: summed over the outputs too).

        Raises
        ------
        ValueError
            MIMO: y not of shape (..., T+1, ny) (naming its shape).
        """
        y = np.asarray(y, dtype=float)
        if self._ny == 1:
            return np.sum((self.values - y[..., self.times]) ** 2, axis=-1)
        if y.ndim < 2 or y.shape[-2:] != (self.T + 1, self.ny):
            raise ValueError(f"y must have shape (..., T+1, ny) = (..., {self.T + 1}, {self.ny}), got {y.shape}")
        return sum(
            (np.sum((v - y[..., t, j]) ** 2, axis=-1) for j, (t, v) in enumerate(self.per_output)),
            np.zeros(y.shape[:-2]),
        )

    def _as_core(self) -> _core.Task:
        """The core's Task (ipilc::Task with its storage)."""
        if self._ny > 1:
            times, outputs, values = self.flat()
            return _core.Task(times.astype(np.int64), values, self.T, outputs=outputs.astype(np.int64), ny=self._ny)
        return _core.Task(self.times, self.values, self.T)

    def __repr__(self) -> str:
        dt = "" if self.dt is None else f", dt={self.dt:g}"
        if self._ny > 1:
            times = [t.tolist() for t in self.times]
            values = [v.tolist() for v in self.values]
            return f"PointToPoint(times={times}, values={values}, T={self.T}{dt})"
        return f"PointToPoint(times={self.times.tolist()}, values={self.values.tolist()}, T={self.T}{dt})"


def _per_output(times) -> list | None:
    """The items of times when it is given per output (a list or tuple of 1-D sequences), else None."""
    if isinstance(times, (list, tuple)) and times and all(_ndim(t) == 1 for t in times):
        return list(times)
    return None


def _per_output_values(values, ny: int) -> list:
    """values per output, as times are: ny sequences (each checked by vector later)."""
    if (
        isinstance(values, (str, bytes))
        or _ndim(values) == 0
        or len(values) != ny
        or not all(_ndim(v) == 1 for v in values)
    ):
        raise ValueError(f"values must be given per output as times are: a list of {ny} sequences, got {values!r:.60}")
    return list(values)


def _whole_times(name: str, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times as floats, as given, as int64): integers only, as int64 without wrapping (1e300 or
    2**63 would wrap): anything that is not a whole number inside the core's int range is marked 0,
    which the core refuses."""
    t = vector(name, times)
    raw = np.asarray(times)
    whole = np.isfinite(t) & (t == np.round(t)) & (np.abs(t) <= _core.max_T + 1)
    if raw.dtype.kind in "iu":  # exact, whatever float64 rounds them to
        whole &= (raw >= -(_core.max_T + 1)) & (raw <= _core.max_T + 1)
    return t, raw, np.where(whole, t, 0).astype(np.int64)
