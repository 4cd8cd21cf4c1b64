"""IPILC on a CARIMA model with an updating or fixed reference: the C++ core, driven from Python."""

from __future__ import annotations

import threading
import warnings
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from . import _core
from ._checks import (
    DEFAULTS,
    Start,
    array_shape,
    check_actuator,
    check_adapt,
    check_constraints,
    check_design,
    check_divergence,
    check_initial_reference,
    check_memory,
    check_run,
    check_signal,
    check_start,
    core,
    integer,
    kept_iterations,
    number,
    real_array,
    settings,
    timed,
    weight_repr,
)
from .adaptive import RLS
from .adaptive import estimated_model as _model
from .constraints import Actuator, Constraints
from .model import Carima, PointToPoint
from .results import OutputViolations, Result
from .state import State


class DivergenceWarning(RuntimeWarning):
    """A run diverges: a batch's E_p rose above the divergence factor times the run's level (``sum
    y_r^2``, or the first E_p if larger), or an input overflowed (the core's guard,
    ``Controller::batch_status``), or E_p rose batch after batch past the supervisor's growth over
    its best (:class:`Supervisor`). Issued once per run or Online."""


class StallWarning(RuntimeWarning):
    """The learning has stalled: the inputs stood still over the supervisor's window while E_p stayed
    above its tolerance (:class:`Supervisor`, ``Controller::batch_status``). Issued once per run or
    Online."""


@dataclass(frozen=True)
class Supervisor:
    """What the core's supervisor watches beside the divergence guard (``Controller::batch_status``),
    while E_p is above ``tolerance * sum y_r^2`` (below it the run has converged):

    - **growth**: E_p rose in each of the last `window` batches to more than `growth` times the best
      E_p so far (a :class:`DivergenceWarning`, ``Result.diverged_at``): a constrained loop, whose
      inputs cannot overflow, grows so without ever reaching the guard's level;
    - **stall**: the inputs stood still in each of the last `window` batches (``sum |u(t,k) -
      u(t,k-1)| <= 64 eps sum |u(t,k)|``) and E_p did not halve (a
      :class:`StallWarning`, ``Result.stalled_at``): bounds that keep the targets out of reach, or
      a model the plant has left.

    The defaults fire on none of the paper's runs, disturbance or noise studies
    (tests/python/test_supervisor.py); docs/operations.md.

    Parameters
    ----------
    window : int, optional
        Batches in a row (default 10); 0 turns the supervisor off.
    tolerance : float, optional
        E_p below ``tolerance * sum y_r^2`` is converged (default 1e-6); finite, >= 0.
    growth : float, optional
        The rise over the best E_p that counts as growth (default 10); > 1.
    """

    window: int = DEFAULTS["window"]
    tolerance: float = DEFAULTS["tolerance"]
    growth: float = DEFAULTS["growth"]

    def __post_init__(self) -> None:
        object.__setattr__(self, "window", integer("window", self.window))
        object.__setattr__(self, "tolerance", number("tolerance", self.tolerance))
        object.__setattr__(self, "growth", number("growth", self.growth))
        core(
            self._settings(_core.Settings()).check(),
            f"got window = {self.window}, tolerance = {self.tolerance:g}, growth = {self.growth:g}",
        )

    def _settings(self, s: _core.Settings) -> _core.Settings:
        """The core's settings s with this supervisor's."""
        s.window, s.tolerance, s.growth = self.window, self.tolerance, self.growth
        return s


def check_supervisor(supervisor) -> Supervisor:
    """The default Supervisor for None, else an ipilc.Supervisor (its values checked when it was made)."""
    if supervisor is None:
        return Supervisor()
    if not isinstance(supervisor, Supervisor):
        raise TypeError(f"supervisor must be an ipilc.Supervisor or None, got {type(supervisor).__name__}")
    return supervisor


@dataclass(frozen=True)
class Gains:
    """The gains the C++ core computes once from the model and the tuning (eqs. 18-22, folded).

    For the horizon length ``h = N_t`` (column ``h - 1``), the step of eq. (23) is
    ``v(t,k) = k[:h, h-1] . (r(t+1..t+h, k) - y(t+1..t+h, k-1)) - cy[:, h-1] . dy_past - cv[:, h-1] . v_past``
    with ``dy_past = [dy(t), .., dy(t-n+1)]`` and ``v_past = [v(t-1), .., v(t-m+1)]``.

    Attributes
    ----------
    markov : ndarray, shape (H,)
        Markov parameters ``g_1..g_H`` of B/A (eq. 18), H = min(N, T).
    k : ndarray, shape (H, H)
        Column ``h - 1``: the first row of ``K_t`` of eq. (22) for ``N_t = h`` (zero below row h).
    cy : ndarray, shape (n, H)
        Column ``h - 1``: the free response of eq. (19) from ``dy_past``, folded with that row.
    cv : ndarray, shape (m-1, H)
        Column ``h - 1``: the same from ``v_past``.
    full_rank : bool
        Whether G over the M moves has full column rank by the model's structure: every move of
        every input reaches an output within N samples, ``N >= M + d`` for the largest input delay
        d (docs/mimo.md). With ny outputs and nu inputs, markov is (H ny, nu) (the blocks stacked),
        and input i of horizon length h is column ``(h - 1) nu + i`` of k, cy, cv (rows: the stacked
        samples).
    """

    markov: np.ndarray
    k: np.ndarray
    cy: np.ndarray
    cv: np.ndarray
    full_rank: bool


def warn_verdict(verdict, k: int, ep: float, level: float, divergence: float, sup: Supervisor, stacklevel: int):
    """The one DivergenceWarning (diverging or rising) or StallWarning of a run or an Online: batch k,
    its E_p, and what the core compared it with."""
    if verdict == _core.Status.stalled:
        text = (
            f"batch {k}: the learning has stalled at E_p = {ep:.3g}: the inputs stood still for {sup.window} "
            f"batches while E_p stayed above {sup.tolerance:g} times sum y_r^2; bounds may keep the targets out of "
            "reach, or the model may be too far from the plant"
        )
        warnings.warn(text, StallWarning, stacklevel=stacklevel)
        return
    if verdict == _core.Status.rising:
        text = (
            f"batch {k} diverges: E_p = {ep:.3g} rose in each of the last {sup.window} batches, to more than "
            f"{sup.growth:g} times the best E_p so far"
        )
    else:
        text = (
            f"batch {k} diverges: E_p = {ep:.3g}, above {divergence:g} times the guard's level {level:.3g} (the "
            "larger of sum y_r^2 and the first E_p), or an input overflowed"
        )
    warnings.warn(
        text + "; check the model against the plant (ipilc.analysis.convergence) or lower the gains",
        DivergenceWarning,
        stacklevel=stacklevel,
    )


def _first(verdicts: np.ndarray, *which) -> int | None:
    """The first batch (1-based) whose verdict is one of `which`, or None."""
    hit = np.flatnonzero(np.isin(verdicts, [int(w) for w in which]))
    return int(hit[0]) + 1 if hit.size else None


class IPILC:
    """Integrated predictive iterative learning control (eqs. 9-23) on a CARIMA model.

    At each sample of batch k, a predictive law on the increments ``v(t,k) = u(t,k) - u(t,k-1)``
    (eq. 10) uses this batch's measured outputs and the whole previous batch (eqs. 17-23). The
    C++ core runs it; this object holds the design.

    Parameters
    ----------
    model : Carima
        The model the controller predicts with (the plant of a run may differ).
    N : int, optional
        Prediction horizon, ``1 <= N <= 1000`` (default 4). Near the end of a batch it shrinks to
        ``N_t = min(N, T - t)``; horizons beyond T cost nothing.
    M : int, optional
        Control horizon, ``1 <= M <= min(N, 100)`` (default 3).
    Q : float or array_like, shape (N, N), optional
        Weight of the predicted errors in the cost of eq. (21); a scalar is that multiple of the
        identity (default 5). Symmetric positive definite.
    S : float or array_like, shape (M, M), optional
        Weight of the moves ``v`` (eq. 21, M x M: docs/conventions.md §2); a scalar is that multiple
        of the identity (default 1). Symmetric positive definite.
    gamma : float, optional
        Learning gain in (0, 1]: the increment of eq. (23) is applied scaled,
        ``u(t,k) = u(t,k-1) + gamma v(t,k)`` (default 1, the paper). Below 1 it learns more slowly
        and passes less measurement noise into the next batch (docs/operations.md).
    constraints : Constraints, optional
        Actuator limits (amplitude, rate, increment): every step then solves its sample's QP, and
        the input never leaves them (docs/conventions.md §10). Default: none.

    Raises
    ------
    TypeError
        If model is not a Carima, or N, M, Q, S are not numbers.
    ValueError
        With the core's message, if the horizons, weights or the model's delay break its rules.
        Gains that overflow or are numerically singular (``G'QG + S``) are found where they are
        computed: by :meth:`run`, :meth:`online` and :meth:`gains`.

    See Also
    --------
    IPILC.run : many batches against a simulated plant.
    IPILC.online : the per-sample controller for a real plant.

    Examples
    --------
    >>> model = Carima(a=[-1.5, 0.7], b=[1.0, 0.5])
    >>> ctl = IPILC(model, N=4, M=3, Q=5.0, S=1.0)
    >>> ctl
    IPILC(Carima(a=[-1.5, 0.7], b=[1.0, 0.5]), N=4, M=3, Q=5, S=1)
    """

    def __init__(
        self,
        model: Carima,
        N: int = DEFAULTS["N"],
        M: int = DEFAULTS["M"],
        Q=DEFAULTS["Q"],
        S=DEFAULTS["S"],
        gamma: float = DEFAULTS["gamma"],
        constraints: Constraints | None = None,
    ):
        self.model, self.N, self.M, self.Q, self.S, self.gamma = check_design(model, N, M, Q, S, gamma)
        self.constraints = check_constraints(constraints)
        if self.constraints is not None:  # the shapes a model of nu inputs asks for, before any task
            self.constraints.for_inputs(self.model.nu, self.model.ny)

    def __repr__(self) -> str:
        g = "" if self.gamma == DEFAULTS["gamma"] else f", gamma={self.gamma:g}"
        c = "" if self.constraints is None else f", constraints={self.constraints!r}"
        return f"IPILC({self.model!r}, N={self.N}, M={self.M}, Q={weight_repr(self.Q)}, S={weight_repr(self.S)}{g}{c})"

    def _bounds(self, task: PointToPoint) -> _core.Constraints | None:
        """The core's Constraints for this task (checked against its T and the model's inputs), or None."""
        if self.constraints is None:
            return None
        self.constraints.for_task(task.T, self.model.nu, self.model.ny)
        return self.constraints._as_core()

    def _tuning(self) -> _core.Tuning:
        """The core's Tuning (ipilc::Tuning: Q, S, gamma)."""
        return _core.Tuning(self.Q, self.S, self.gamma)

    def gains(self, T: int | None = None) -> Gains:
        """The gains the core computes for a batch of T samples (horizon lengths up to min(N, T)).

        Parameters
        ----------
        T : int, optional
            The batch length; default: all horizon lengths up to N.

        Returns
        -------
        Gains
        """
        limit = self.N if T is None else integer("T", T)
        if not self.model.is_siso:  # columns (h-1) nu + i (docs/mimo.md)
            g = _core.gains_mimo(self.model._as_core(), _core.Tuning(self.Q, self.S), limit)
            return Gains(markov=g["markov"], k=g["k"], cy=g["cy"], cv=g["cv"], full_rank=g["full_rank"])
        return Gains(**_core.gains(self.model._as_core(), _core.Tuning(self.Q, self.S), limit))

    def initial_reference(self, task: PointToPoint, initial_reference="smooth", start=0.0) -> np.ndarray:
        """The reference of the first batch, ``r(.,1)``, with the targets pinned (eq. 6).

        Parameters
        ----------
        task : PointToPoint
            The critical times and targets.
        initial_reference : {'smooth', 'linear', 'zero'} or array_like, shape (T+1,), optional
            A shape from ``(0, start)`` through the critical points, held after ``t_s`` ('smooth':
            half-cosine blends; 'linear'; 'zero': `start` except at the points), or any trajectory,
            whose values at the critical times are replaced by the targets.
        start : float, optional
            ``y(0, 0)``, the first output of iteration 0: 0 from rest (default), the recorded one
            with an initial batch, so that a constant offset (absolute units) offsets r alike.
            With ny outputs, one value per output (or 0). The reference is then (T+1, ny), each
            output through its own points (docs/mimo.md).

        Returns
        -------
        ndarray, shape (T+1,)
        """
        if not self.model.is_siso:  # (T+1, ny): each output through its own points (docs/mimo.md)
            timed(self.model, task)
            ny = self.model.ny
            r = check_initial_reference(initial_reference, task, self.model)
            if isinstance(r, str):
                y0 = None if start is None or np.ndim(start) == 0 and start == 0 else array_shape("start", start, (ny,))
                return _core.initial_reference_mimo(r, task._as_core(), y0).reshape(task.T + 1, ny)
            r = r.copy()
            for j, (t, v) in enumerate(task.per_output):
                r[t, j] = v
            return r
        r = check_initial_reference(initial_reference, task, self.model)
        if isinstance(r, str):
            return _core.initial_reference(r, task.times, task.values, task.T, number("start", start))
        r = r.copy()
        r[task.times] = task.values
        return r

    def run(
        self,
        task: PointToPoint,
        iterations: int = 30,
        reference: str = "updating",
        lambda0: float = DEFAULTS["lambda0"],
        initial_reference=None,
        plant: Carima | None = None,
        disturbance=None,
        noise=None,
        initial_batch=None,
        state: State | None = None,
        keep: str = "all",
        dtype=np.float64,
        adapt: RLS | None = None,
        divergence: float = DEFAULTS["divergence"],
        on_divergence: str = "warn",
        actuator: Actuator | None = None,
        supervisor: Supervisor | None = None,
    ) -> Result:
        """Run batches of IPILC against a simulated CARIMA plant.

        Every batch starts from rest. Iteration 0 is ``u = y = 0`` (docs/conventions.md §1), or the
        batch the plant ran (`initial_batch`), or where a previous run stopped (`state`). The whole
        run is done by the C++ core, with the GIL released.

        Parameters
        ----------
        task : PointToPoint
            The critical times and targets to track.
        iterations : int, optional
            Number of batches, >= 1 (default 30).
        reference : {'updating', 'fixed'}, optional
            'updating' (UR): after each batch the reference moves toward the output off the
            critical times, ``r(t,k+1) = r(t,k) + lambda0 (r(t,k) - y(t,k))`` (eqs. 7-8);
            'fixed' (FR): ``r(.,k) = r(.,1)``.
        lambda0 : float, optional
            The rate of eq. (8) for the updating reference, ``-2 < lambda0 < 0`` (default -0.8);
            ignored with the fixed one.
        initial_reference : {'smooth', 'linear', 'zero'} or array_like, shape (T+1,), optional
            ``r(.,1)``, see :meth:`initial_reference` (default 'smooth', starting from ``y0[0]``
            with an initial batch).
        plant : Carima, optional
            The simulated plant; default: the model (no mismatch).
        disturbance : array_like, shape (iterations, T+1), optional
            ``w(t,k)`` of eq. (1), row k-1 for batch k: an equation error, which reaches the output
            through 1/A (a load or process disturbance). Default zero.
        noise : array_like, shape (iterations, T+1), optional
            Measurement noise, added to the output the controller measures only (what a sensor
            does); the plant runs on. ``Result.y`` is then the plant's output and
            ``Result.y_measured`` what the controller saw. Default zero.
        initial_batch : (u0, y0), optional
            Iteration 0 as the plant ran it: u0 of length T, y0 of length T+1, in the plant's own
            units (the increments of eq. 11 cancel an offset that repeats every batch).
        state : State, optional
            Continue from a learned state (``Result.state``, ``Online.state()``, ``State.load``):
            iterations are numbered on from it. It must belong to this design, task and reference.
        keep : {'all', 'last'}, optional
            Keep y, u and the reference of every batch (default), or of the last only (very long
            batches); errors and faults are kept for every batch.
        dtype : {numpy.float64, numpy.float32}, optional
            The precision of the core instantiation; float32 values are checked after the cast.
        adapt : RLS, optional
            Estimate the model between batches (adaptive IPILC): the model the next batch uses is
            fitted to the increments of the batches so far. Default: the model is fixed.
        divergence : float, optional
            The divergence guard's factor, > 1 (default 1e3): a batch diverges when an input
            overflowed, or its E_p exceeds this factor times ``sum y_r^2`` (the E_p of no output at
            all), or times the run's first E_p if that is larger. inf: only an overflow counts.
        on_divergence : {'warn', 'stop', 'ignore'}, optional
            At the first diverging (or rising) batch: issue a :class:`DivergenceWarning` (default),
            stop the run there (the result ends with that batch; also warns), or neither. It is
            recorded in ``Result.diverged_at`` in every case. A stall is a :class:`StallWarning`
            unless 'ignore', never a stop (``Result.stalled_at``).
        actuator : Actuator, optional
            A saturating, rate-limited actuator before the plant, unknown to the controller;
            ``Result.u`` is what it applied. With its ``feedback`` the controller learns from the
            applied input (anti-windup); without, from its own command (``Result.u_commanded``).
        supervisor : Supervisor, optional
            What the core watches beside the guard: growth against the best E_p and a stall
            (default ``Supervisor()``; ``Supervisor(window=0)`` turns it off).

        Returns
        -------
        Result
            ``errors`` (E_p of every batch from the measured output, eq. 25), ``y``, ``u``,
            ``reference``, ``y_measured`` of the kept batches, ``faults``, ``state``,
            ``diverged_at``, ``stalled_at``; ``k`` numbers the kept rows; with `adapt`, ``models`` and
            ``adaptation``. ``plot()`` and ``to_pandas()``.

        Raises
        ------
        TypeError
            If an argument has the wrong type.
        ValueError
            If a value breaks a rule of the core (its message), a shape is wrong, a state belongs
            to another design or task, or the kept arrays would not fit in this machine's memory.

        Examples
        --------
        >>> model = Carima(a=[-1.5, 0.7], b=[1.0, 0.5])
        >>> task = PointToPoint(times=[32, 40, 65, 92], values=[6, 8, -5, 9], T=100)
        >>> res = IPILC(model).run(task, iterations=30)
        >>> bool(res.errors[-1] < 1e-12 * res.errors[0])
        True
        >>> res.y.shape, res.u.shape
        ((30, 101), (30, 100))
        >>> more = IPILC(model).run(task, iterations=5, state=res.state)
        >>> more.k.tolist()
        [31, 32, 33, 34, 35]
        """
        iterations, lam, _, plant, w = check_run(
            self.model, task, iterations, reference, lambda0, initial_reference, plant, disturbance, keep
        )
        siso = self.model.is_siso
        if not siso and actuator is not None:  # (docs/mimo.md: what is SISO only so far)
            raise ValueError("actuator= is not available for a multivariable model yet (SISO only)")
        samples = (iterations, task.T + 1) if siso else (iterations, task.T + 1, self.model.ny)
        noise = check_signal("noise", noise, samples, _core.Status.noise, task.s)
        start = check_start(self, task, reference, lam, initial_reference, initial_batch, state)
        if np.dtype(dtype) not in (np.float64, np.float32):
            raise ValueError(f"dtype must be float64 or float32, got {dtype}")
        kept = iterations if keep == "all" else 1
        itemsize = np.dtype(dtype).itemsize
        check_memory(task, iterations, kept * (2 if noise is not None else 1), itemsize, self, adapt is not None)
        check_adapt(adapt)
        divergence = check_divergence(divergence, on_divergence)
        sup = check_supervisor(supervisor)
        actuator = check_actuator(actuator)
        stop = on_divergence == "stop"
        # float32: the core casts its double inputs and checks every value again (what is finite in
        # double may not be in float); with stop, it returns the batches up to the diverging one.
        common = dict(
            initial_reference=np.ravel(start.reference),
            iterations=iterations,
            keep=kept,
            plant=plant._as_core(),
            stop=stop,
            float32=np.dtype(dtype) == np.float32,
        )
        if siso:
            out = _core.run(
                self.model._as_core(),
                self._tuning(),
                task._as_core(),
                sup._settings(settings(reference, lam, divergence)),
                disturbance=w,
                noise=noise,
                u0=start.u0,
                y0=start.y0,
                constraints=self._bounds(task),
                actuator=None if actuator is None else actuator._as_core(),
                adapt=None if adapt is None else adapt._as_core(),
                **common,
            )
        else:  # the arrays flat and time-major to the core, (K, T+1, ny) and (K, T, nu) back
            scalar = np.ndim(lam) == 0
            out = _core.run_mimo(
                self.model._as_core(),
                self._tuning(),
                task._as_core(),
                sup._settings(settings(reference, float(lam) if scalar else DEFAULTS["lambda0"], divergence)),
                disturbance=None if w is None else w.reshape(iterations, -1),
                noise=None if noise is None else noise.reshape(iterations, -1),
                u0=None if start.u0 is None else np.ravel(start.u0),
                y0=None if start.y0 is None else np.ravel(start.y0),
                lambda0s=None if scalar else np.asarray(lam, dtype=float),
                constraints=self._bounds(task),
                adapt=None if adapt is None else adapt._as_core(),
                **common,
            )
        diverged = int(out["diverged_at"]) or None
        stalled = _first(out["verdicts"], _core.Status.stalled)
        if diverged is not None and stop:  # the batches after it were not run
            iterations = diverged
        for k in (diverged, stalled):
            if k is not None and on_divergence != "ignore":
                verdict = _core.Status(int(out["verdicts"][k - 1]))
                ep = out["errors"][k - 1]
                warn_verdict(verdict, start.iteration + k, ep, out["level"], divergence, sup, stacklevel=3)
        end = (
            None
            if adapt is not None
            else State.of(  # the batch memory: the last kept rows
                self,
                task,
                reference,
                lam,
                out["y"][-1],
                out["u"][-1],
                out["next_reference"],
                start.iteration + iterations,
            )
        )
        if adapt is None:
            models = None
        elif siso:
            models = [_model(self.model, row) for row in out["models"]]
        else:
            models = [_model(self.model, ab) for ab in zip(out["models_a"], out["models_b"])]
        adaptation = (
            None
            if adapt is None
            else dict(unexcited=int(out["unexcited"]), rejected=int(out["rejected"]), faulty=int(out["faulty"]))
        )
        commanded = None if actuator is None or actuator.feedback else out["u"]
        return Result(
            errors=out["errors"],
            y=out.get("y_plant", out["y"]),
            u=out.get("u_plant", out["u"]),
            k=start.iteration + kept_iterations(iterations, keep),
            task=timed(self.model, task),
            reference=out["reference"],
            faults=out["faults"],
            y_measured=out["y"],
            state=end,
            models=models,
            adaptation=adaptation,
            diverged_at=None if diverged is None else start.iteration + diverged,
            stalled_at=None if stalled is None else start.iteration + stalled,
            relaxed=out.get("relaxed", np.zeros(len(out["errors"]), dtype=np.int64)),
            u_commanded=commanded,
            output_violations=OutputViolations(out["predicted"], out["measured"])
            if self.constraints is not None and self.constraints.outputs()
            else None,
        )

    def online(
        self,
        task: PointToPoint,
        reference: str = "updating",
        lambda0: float = DEFAULTS["lambda0"],
        initial_reference=None,
        initial_batch=None,
        state: State | None = None,
        adapt: RLS | None = None,
        divergence: float = DEFAULTS["divergence"],
        on_divergence: str = "warn",
        supervisor: Supervisor | None = None,
    ) -> Online:
        """A per-sample controller for a real plant, with the same numbers as :meth:`run`.

        Parameters
        ----------
        task : PointToPoint
            The critical times and targets.
        reference : {'updating', 'fixed'}, optional
            As in :meth:`run`.
        lambda0 : float, optional
            As in :meth:`run`.
        initial_reference : {'smooth', 'linear', 'zero'} or array_like, shape (T+1,), optional
            As in :meth:`run`.
        initial_batch : (u0, y0), optional
            As in :meth:`run`: the batch the plant ran with a nominal input, in its own units.
        state : State, optional
            As in :meth:`run`: restart where a controller was (``Online.state()``, ``State.load``).
        adapt : RLS, optional
            As in :meth:`run`: the model is estimated between batches (``Online.model``).
        divergence : float, optional
            As in :meth:`run`: the divergence guard's factor (default 1e3).
        on_divergence : {'warn', 'stop', 'ignore'}, optional
            At the first diverging (or rising) batch, ``end_batch`` warns (default); 'stop' also
            makes the next ``begin_batch`` raise RuntimeError; 'ignore' only records it
            (``Online.diverged_at``). A stall warns unless 'ignore' (``Online.stalled_at``).
        supervisor : Supervisor, optional
            As in :meth:`run`.

        Returns
        -------
        Online
            Per batch: ``begin_batch()``, ``u = step(y)`` for t = 0..T-1, ``E_p = end_batch(y_T)``.

        Examples
        --------
        >>> model = Carima(a=[-0.5], b=[1.0])
        >>> online = IPILC(model, N=2, M=1).online(PointToPoint([3], [1.0], T=5))
        >>> online.begin_batch()
        >>> u = [online.step(0.0) for t in range(5)]
        >>> online.end_batch(0.0)
        1.0
        """
        _, lam, _, _, _ = check_run(self.model, task, 1, reference, lambda0, initial_reference, None, None)
        check_adapt(adapt)
        check_divergence(divergence, on_divergence)
        check_memory(task, 0, 0, np.dtype(np.float64).itemsize, self)  # the batch memory and the gains
        return Online(
            self,
            task,
            reference,
            lam,
            check_start(self, task, reference, lam, initial_reference, initial_batch, state),
            adapt,
            divergence,
            on_divergence,
            check_supervisor(supervisor),
        )


class Online:
    """The stateful per-sample IPILC for a real plant; made by :meth:`IPILC.online`.

    Per batch k: ``begin_batch()``; for t = 0..T-1: ``u(t) = step(y(t))``; ``E_p = end_batch(y(T))``.
    A non-finite ``y(t)`` never yields a non-finite ``u(t)``: the step uses ``u(t, k-1)``, counts a
    fault and keeps ``y(t, k-1)`` for the next batch. An interrupted batch is undone by
    ``abort_batch()``. Between batches, ``state()`` (or ``save(path)``, or ``pickle``) keeps what
    was learned, and ``IPILC.online(task, state=...)`` restarts from it, bit for bit.

    One batch at a time, from one thread at a time: a call while another thread is inside one
    raises RuntimeError (the core is not re-entrant; serve each loop with its own Online). The
    properties (`y`, `u`, `reference`, `faults`, `model`) are copies read without that guard: from
    another thread during a batch they may show it half run.

    Parameters
    ----------
    ctl : IPILC
        The design.
    task : PointToPoint
        The critical times and targets.
    reference : {'updating', 'fixed'}
        As in :meth:`IPILC.run`.
    lambda0 : float
        As in :meth:`IPILC.run` (0 with the fixed reference).
    start : Start
        Iteration 0's memory (or rest), ``r(.,1)`` and the batches already run, from
        :meth:`IPILC.online`.
    adapt : RLS, optional
        Estimate the model between batches (see :class:`RLS`).
    divergence : float, optional
        The divergence guard's factor (see :meth:`IPILC.run`).
    on_divergence : {'warn', 'stop', 'ignore'}, optional
        What the first diverging batch does (see :meth:`IPILC.online`).
    supervisor : Supervisor, optional
        What the core watches beside the guard (see :class:`Supervisor`).

    Attributes
    ----------
    diverged_at : int or None
        The first batch the divergence guard flagged or the supervisor found rising, or None.
    stalled_at : int or None
        The first batch the supervisor found stalled, or None.
    """

    def __init__(
        self,
        ctl: IPILC,
        task: PointToPoint,
        reference: str,
        lambda0: float,
        start: Start,
        adapt: RLS | None = None,
        divergence: float = DEFAULTS["divergence"],
        on_divergence: str = "warn",
        supervisor: Supervisor | None = None,
    ):
        self._begin(ctl, task, reference, lambda0, start, adapt, divergence, on_divergence, supervisor)

    def _begin(
        self,
        ctl: IPILC,
        task: PointToPoint,
        reference: str,
        lambda0: float,
        start: Start,
        adapt: RLS | None = None,
        divergence: float = DEFAULTS["divergence"],
        on_divergence: str = "warn",
        supervisor: Supervisor | None = None,
        diverged_at: int | None = None,
        stalled_at: int | None = None,
    ) -> None:
        self.task = task
        self._ctl, self._reference, self._lambda0, self._adapt = ctl, reference, lambda0, adapt
        self._divergence, self._on_divergence = check_divergence(divergence, on_divergence), on_divergence
        self._supervisor = check_supervisor(supervisor)
        self._siso = ctl.model.is_siso
        self._c: _core.Online | _core.OnlineMimo
        if self._siso:
            self._c = _core.Online(
                ctl.model._as_core(),
                ctl._tuning(),
                task._as_core(),
                self._supervisor._settings(settings(reference, lambda0, self._divergence)),
                initial_reference=start.reference,
                u0=start.u0,
                y0=start.y0,
                constraints=ctl._bounds(task),
                adapt=None if adapt is None else adapt._as_core(),
            )
        else:  # ny outputs, nu inputs: arrays flat and time-major to the core (docs/mimo.md)
            scalar = np.ndim(lambda0) == 0
            self._c = _core.OnlineMimo(
                ctl.model._as_core(),
                ctl._tuning(),
                task._as_core(),
                self._supervisor._settings(
                    settings(reference, float(lambda0) if scalar else DEFAULTS["lambda0"], self._divergence)
                ),
                initial_reference=np.ravel(start.reference),
                u0=None if start.u0 is None else np.ravel(start.u0),
                y0=None if start.y0 is None else np.ravel(start.y0),
                lambda0s=None if scalar else np.asarray(lambda0, dtype=float),
                constraints=ctl._bounds(task),
                adapt=None if adapt is None else adapt._as_core(),
            )
        self.iteration = start.iteration  # batches ended so far
        self.diverged_at, self.stalled_at = diverged_at, stalled_at
        self._lock = threading.Lock()

    def __repr__(self) -> str:
        state = f"batch open at t = {self._c.time}" if self._c.open else "between batches"
        return f"Online(T={self.task.T}, s={self.task.s}, iterations done={self.iteration}, {state})"

    def _enter(self, what: str) -> None:
        if not self._lock.acquire(blocking=False):
            raise RuntimeError(f"{what}: this Online is in use by another thread; one controller serves one loop")

    def begin_batch(self) -> None:
        """Start batch k (from rest).

        Raises
        ------
        RuntimeError
            If a batch is open already (end it, or abort it with :meth:`abort_batch`).
        """
        self._enter("begin_batch()")
        try:
            if self.diverged_at is not None and self._on_divergence == "stop":
                raise RuntimeError(
                    f"stopped: batch {self.diverged_at} diverged (on_divergence='stop'); restart from "
                    "a saved state or another design"
                )
            self._c.begin_batch()  # the core's order: RuntimeError during a batch
        finally:
            self._lock.release()

    def step(self, y: float | npt.ArrayLike) -> float | np.ndarray:
        """One sample: the measured ``y(t, k)`` in, the input ``u(t, k)`` of eq. (23) out.

        Parameters
        ----------
        y : float, or array_like of shape (ny,) for a multivariable model
            The measurement ``y(t, k)``; a non-finite one is a fault (``u(t, k-1)`` is applied, to
            every input when any output is lost).

        Returns
        -------
        float, or ndarray of shape (nu,) for a multivariable model
            ``u(t, k)``.

        Raises
        ------
        TypeError
            If y is not a real number (SISO).
        ValueError
            If y does not have ny values (multivariable).
        RuntimeError
            Outside t = 0..T-1 of an open batch.
        """
        y = self._sample("y", y, self._ctl.model.ny)
        self._enter("step()")
        try:
            c = self._c  # RuntimeError outside t = 0..T-1 of an open batch
            return c.step(y) if isinstance(c, _core.OnlineMimo) else c.step(float(y))
        finally:
            self._lock.release()

    def _sample(self, name: str, x, size: int) -> float | np.ndarray:
        """One sample of the outputs or inputs: a real number (SISO) or `size` of them."""
        if self._siso:
            return number(name, x)
        v = real_array(name, x)
        if v.shape != (size,):
            what = "output" if name == "y" else "input"
            raise ValueError(f"{name} must have {size} values, one per {what}, got shape {v.shape}")
        return np.ascontiguousarray(v)

    def applied(self, u: float | npt.ArrayLike) -> None:
        """Report the input the actuator really applied at the last step (saturated, rate-limited,
        overridden by hand), so that the controller learns from it and not from its command
        (anti-windup): the next steps and the next batch use it as ``u(t, k)``.

        Parameters
        ----------
        u : float, or array_like of shape (nu,) for a multivariable model
            The applied ``u(t, k)`` of the last :meth:`step`; finite.

        Raises
        ------
        TypeError
            If u is not a real number.
        ValueError
            If u is not finite (or does not have nu values).
        RuntimeError
            Before the first step of an open batch.
        """
        u = self._sample("u", u, self._ctl.model.nu)
        self._enter("applied()")
        try:
            c = self._c  # RuntimeError before a step of an open batch; ValueError if not finite
            c.applied(u) if isinstance(c, _core.OnlineMimo) else c.applied(float(u))
        except ValueError as e:
            raise ValueError(f"{e}; got u = {u!r}") from None
        finally:
            self._lock.release()

    def end_batch(self, y: float | npt.ArrayLike) -> float:
        """The last measurement ``y(T, k)`` in; E_p of the batch (eq. 25) out.

        Parameters
        ----------
        y : float, or array_like of shape (ny,) for a multivariable model
            The measurement ``y(T, k)``.

        Returns
        -------
        float
            ``E_p(k)``; NaN when a critical output was not finite.

        Raises
        ------
        TypeError
            If y is not a real number (then nothing changes: the batch stays open).
        RuntimeError
            Before all T steps of an open batch.
        """
        y = self._sample("y", y, self._ctl.model.ny)  # before anything changes: a bad value loses nothing
        self._enter("end_batch()")
        try:
            c = self._c  # RuntimeError before all T steps of an open batch
            ep = c.end_batch(y) if isinstance(c, _core.OnlineMimo) else c.end_batch(float(y))
            self.iteration += 1
            verdict = self._c.verdict
            growing = verdict in (_core.Status.diverging, _core.Status.rising)
            for first, seen in (("diverged_at", growing), ("stalled_at", verdict == _core.Status.stalled)):
                if seen and getattr(self, first) is None:
                    setattr(self, first, self.iteration)
                    if self._on_divergence != "ignore":
                        warn_verdict(
                            verdict, self.iteration, ep, self._c.level, self._divergence, self._supervisor, stacklevel=3
                        )
            return ep
        finally:
            self._lock.release()

    def abort_batch(self) -> None:
        """Undo the open batch (an alarm, an operator stop): the next batch is as if it never ran.

        The batch memory ``y(.,k-1)``, ``u(.,k-1)`` and ``r(.,k)`` is put back bit for bit from
        the undo storage the step fills (3T+2 values beside the 3T+2 of the memory). Between
        batches there is nothing to undo, and nothing changes.
        """
        self._enter("abort_batch()")
        try:
            if self._c.open:
                self._c.abort_batch()
        finally:
            self._lock.release()

    def state(self) -> State:
        """What was learned after the batches ended so far, to restart from (``IPILC.online(task,
        state=...)``) or keep (:meth:`State.save`).

        Raises
        ------
        RuntimeError
            During a batch: end it or abort it first; or for an adaptive Online (its estimator's
            state is not kept in a State).
        """
        self._enter("state()")
        try:
            self._c.between("state()")  # RuntimeError during a batch
            if self._adapt is not None:
                raise RuntimeError(
                    "state() of an adaptive Online: the estimate and its covariance are not kept in a "
                    "State; save the batch memory and restart from initial_batch=(u, y) with the "
                    "model of Online.model instead"
                )
            return State.of(
                self._ctl,
                self.task,
                self._reference,
                self._lambda0,
                self._c.y,
                self._c.u,
                self._c.reference,
                self.iteration,
            )
        finally:
            self._lock.release()

    def save(self, path) -> None:
        """``state().save(path)``: the learned state to a ``.npz`` file, between batches.

        Parameters
        ----------
        path : str or path-like
            The file (see :meth:`State.save`).
        """
        self.state().save(path)

    def __getstate__(self) -> dict:  # pickle: the design and the learned state, between batches
        return {
            "ctl": self._ctl,
            "state": self.state(),
            "divergence": self._divergence,
            "on_divergence": self._on_divergence,
            "supervisor": self._supervisor,
            "diverged_at": self.diverged_at,
            "stalled_at": self.stalled_at,
        }

    def __setstate__(self, d: dict) -> None:
        st = d["state"]
        self._begin(
            d["ctl"],
            st.task,
            st.reference_mode,
            st.lambda0,
            Start.of(st),
            None,
            d.get("divergence", DEFAULTS["divergence"]),
            d.get("on_divergence", "warn"),
            d.get("supervisor"),
            d.get("diverged_at"),
            d.get("stalled_at"),
        )

    @property
    def faults(self) -> int:
        """Samples of the current (or last ended) batch where the fallback u(t, k-1) was used; 0 after
        ``abort_batch()``."""
        return self._c.faults

    @property
    def relaxed(self) -> int:
        """Samples of the current (or last ended) batch whose bounds were relaxed (see :class:`Constraints`)."""
        return self._c.relaxed

    @property
    def output_violations(self) -> tuple[int, int]:
        """The current (or last ended) batch's output limits broken (see :class:`OutputViolations`):
        samples whose predicted outputs could not keep them, and outputs measured past them."""
        return self._c.predicted, self._c.measured

    @property
    def model(self) -> Carima:
        """The model the controller predicts with now: the design's, or with ``adapt=`` the estimate
        in use for the next batch."""
        c = self._c
        return _model(self._ctl.model, c.model) if self._adapt else self._ctl.model

    @property
    def adaptation(self) -> dict | None:
        """With ``adapt=``: ``unexcited``, ``faulty`` and ``rejected`` batches so far (see :class:`RLS`); else None."""
        c = self._c
        if self._adapt is None:
            return None
        return dict(unexcited=c.unexcited, rejected=c.rejected, faulty=c.faulty)

    def _channels(self, x: np.ndarray, width: int) -> np.ndarray:
        """A copy from the core: as is (SISO), or (samples, width) for a multivariable model."""
        return x if self._siso else x.reshape(-1, width)

    @property
    def reference(self) -> np.ndarray:
        """r(.,k+1) after batch k (updated in place during the batch, eq. 7); a copy, (T+1,) or (T+1, ny)."""
        return self._channels(self._c.reference, self._ctl.model.ny)

    @property
    def y(self) -> np.ndarray:
        """``y(.,k)`` as the controller keeps it (at a failed measurement, ``y(t,k-1)``); a copy,
        (T+1,) or (T+1, ny)."""
        return self._channels(self._c.y, self._ctl.model.ny)

    @property
    def u(self) -> np.ndarray:
        """``u(.,k)``, the inputs of the current (or last) batch; a copy, (T,) or (T, nu)."""
        return self._channels(self._c.u, self._ctl.model.nu)
