"""The NumPy oracle: IPILC written from the paper's matrix equations (14)-(23) as they stand,
one sample at a time, with the matrices A0, A1, B0, B1, A1^-1 and the full K formed every step.

It shares no numerical code with the C++ path (no folded gains, no in-place reference, its own
plant loop and its own initial reference); it is slow on purpose, and is the yardstick the C++
core is tested against. With constraints, each sample's QP (conventions §10) is written as
inequalities ``G V <= h`` and solved by a general solver (Clarabel, an interior-point method, via
``qpsolvers``: ``pip install ipilc[qp]``), its active set then solved exactly (KKT); whether the
bounds admit a solution is asked of a linear program (SciPy's HiGHS).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _core
from ._checks import (
    DEFAULTS,
    Start,
    check_actuator,
    check_constraints,
    check_design,
    check_run,
    check_signal,
    check_start,
    core,
    kept_iterations,
    timed,
)
from .adaptive import RLS
from .adaptive import estimated_model as _model
from .constraints import Actuator, Constraints
from .model import Carima, PointToPoint
from .results import Result
from .state import State


def reference_init(task: PointToPoint, mode, start: float = 0.0) -> np.ndarray:
    """r(.,1) (conventions §3): through (0, start) and the points, held after t_s, targets pinned."""
    T = task.T
    if isinstance(mode, np.ndarray):
        r = mode.copy()
    else:
        kt = np.r_[0, task.times]
        kv = np.r_[start, task.values]
        t = np.arange(T + 1)
        seg = np.clip(np.searchsorted(kt, t, side="left"), 1, kt.size - 1)  # knot interval (kt[seg-1], kt[seg]]
        x = np.clip((t - kt[seg - 1]) / (kt[seg] - kt[seg - 1]), 0.0, 1.0)
        shape = {"linear": x, "smooth": (1.0 - np.cos(np.pi * x)) / 2.0, "zero": None}[mode]
        r = np.full(T + 1, start) if shape is None else kv[seg - 1] + shape * (kv[seg] - kv[seg - 1])
    r[task.times] = task.values
    return r


def carima_matrices(a: np.ndarray, b: np.ndarray, Nt: int):
    """A0 (Nt x n), A1 (Nt x Nt), B0 (Nt x m-1), B1 (Nt x Nt) of eqs. (14)-(15): row j is eq. (11)
    at time t+j+1, over dy(t-n+1..t), dy(t+1..t+Nt), v(t-m+1..t-1), v(t..t+Nt-1)."""
    n, m = a.size, b.size
    alpha = np.r_[1.0, a]  # alpha_i multiplies dy(. - i)
    A0, A1 = np.zeros((Nt, n)), np.zeros((Nt, Nt))
    B0, B1 = np.zeros((Nt, m - 1)), np.zeros((Nt, Nt))
    for j in range(Nt):
        for p in range(n):  # dy(t-n+1+p): lag j + n - p from t+j+1
            lag = j + n - p
            if lag <= n:
                A0[j, p] = alpha[lag]
        for c in range(Nt):  # dy(t+1+c): lag j - c
            if 0 <= j - c <= n:
                A1[j, c] = alpha[j - c]
        for p in range(m - 1):  # v(t-m+1+p): lag j + m - p
            lag = j + m - p
            if lag <= m:
                B0[j, p] = b[lag - 1]
        for c in range(Nt):  # v(t+c): lag j + 1 - c
            if 1 <= j + 1 - c <= m:
                B1[j, c] = b[j - c]
    return A0, A1, B0, B1


class IPILC:
    """Same constructor and run() as ipilc.IPILC, in plain NumPy."""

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

    def initial_reference(self, task: PointToPoint, initial_reference="smooth", start: float = 0.0) -> np.ndarray:
        """r(.,1), the oracle's own construction (reference_init)."""
        if not isinstance(initial_reference, str):
            initial_reference = np.asarray(initial_reference, dtype=float)
        return reference_init(task, initial_reference, start)

    def control(
        self,
        t: int,
        T: int,
        r: np.ndarray,
        y_prev: np.ndarray,
        dy: np.ndarray,
        v: np.ndarray,
        model: Carima | None = None,
    ) -> float:
        """v(t,k) of eq. (23) for `model` (default: the design's). dy(tau), v(tau) are indexed tau + pad
        (pad = max(n, m) zeros before t = 0)."""
        K, e, _ = self.law(t, T, r, y_prev, dy, v, model)
        return float(K[0] @ e)  # eq. (23)

    def law(
        self,
        t: int,
        T: int,
        r: np.ndarray,
        y_prev: np.ndarray,
        dy: np.ndarray,
        v: np.ndarray,
        model: Carima | None = None,
    ):
        """K_t of eq. (22), ``r - F - H`` of eq. (23) and ``W = G'QG + S``: every move of sample t."""
        model = self.model if model is None else model
        a, b = model.a, model.b
        n, m = a.size, b.size
        pad = max(n, m)
        Nt = min(self.N, T - t)
        Mt = min(self.M, Nt)
        A0, A1, B0, B1 = carima_matrices(a, b, Nt)
        A1inv = np.linalg.inv(A1)
        G = (A1inv @ B1)[:, :Mt]  # eq. (18), v(t+Mt..) = 0
        dy_past = dy[pad + t - n + 1 : pad + t + 1]  # dy(t-n+1..t)
        v_past = v[pad + t - m + 1 : pad + t]  # v(t-m+1..t-1)
        F = A1inv @ (B0 @ v_past) - A1inv @ (A0 @ dy_past)  # eq. (19)
        H = y_prev[t + 1 : t + Nt + 1]  # eq. (20)
        Q = self.Q[:Nt, :Nt]
        S = self.S[:Mt, :Mt]
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is found just below
            W = G.T @ Q @ G + S
        if not np.all(np.isfinite(W)):  # the core's rule and words, found by the oracle's own numerics
            core(_core.Status.gains_overflow)
        try:
            K = np.linalg.inv(W) @ G.T @ Q  # eq. (22)
        except np.linalg.LinAlgError:
            core(_core.Status.gains_singular)
        return K, r[t + 1 : t + Nt + 1] - F - H, W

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
        actuator: Actuator | None = None,
    ) -> Result:
        """As ipilc.IPILC.run; the oracle computes in float64 only. With `adapt`, its own recursive
        least squares on the increments of eq. (11), written from the equations below. With
        constraints, each sample's QP by a general solver (sample_qp); with `actuator`, its own
        saturation and rate limit."""
        iterations, lam, _, plant, w = check_run(
            self.model, task, iterations, reference, lambda0, initial_reference, plant, disturbance, keep
        )
        noise = check_signal("noise", noise, (iterations, task.T + 1), _core.Status.noise, task.s)
        start: Start = check_start(self, task, reference, lam, initial_reference, initial_batch, state)
        if np.dtype(dtype) != np.float64:
            raise ValueError(f"dtype: the oracle computes in float64 only, got {dtype}")
        T = task.T
        pad = max(self.model.n, self.model.m)
        lam_t = np.full(T + 1, lam)  # eq. (8)
        lam_t[task.times] = 0.0
        r = start.reference.copy()
        r[task.times] = task.values  # eq. (6)
        if start.u0 is None or start.y0 is None:
            y_prev, u_prev = np.zeros(T + 1), np.zeros(T)  # iteration 0
        else:
            y_prev, u_prev = start.y0.copy(), start.u0.copy()
        Y, U, R = np.zeros((iterations, T + 1)), np.zeros((iterations, T)), np.zeros((iterations, T + 1))
        Ym = np.zeros((iterations, T + 1))
        pa, pb = plant.a, plant.b
        rls = _Rls(self, T, adapt) if adapt is not None else None
        bounds = None if self.constraints is None else self.constraints.arrays(T)
        actuator = check_actuator(actuator)
        U_plant, relaxed = np.zeros((iterations, T)), np.zeros(iterations, dtype=np.int64)
        model, models = self.model, []
        for k in range(iterations):
            models.append(model)
            if rls is not None:
                rls.begin()
            wk = np.zeros(T + 1) if w is None else w[k]
            nk = np.zeros(T + 1) if noise is None else noise[k]
            y, ym, u, ua = np.zeros(T + 1), np.zeros(T + 1), np.zeros(T), np.zeros(T)
            dy, v = np.zeros(pad + T + 1), np.zeros(pad + T)
            for t in range(T + 1):
                # plant, eq. (1): y(t) = -sum a_i y(t-i) + sum b_j u(t-j) + w(t)
                y[t] = (
                    wk[t]
                    - sum(pa[i - 1] * y[t - i] for i in range(1, pa.size + 1) if t - i >= 0)
                    + sum(pb[j - 1] * ua[t - j] for j in range(1, pb.size + 1) if t - j >= 0)
                )
                ym[t] = y[t] + nk[t]  # what the sensor reports; the controller knows only this
                dy[pad + t] = ym[t] - y_prev[t]
                if rls is not None:
                    rls.sample(dy, v, pad + t)
                if t < T:
                    if bounds is None:
                        v[pad + t] = self.gamma * self.control(t, T, r, y_prev, dy, v, model)  # applied increment
                    else:  # the QP of sample t over its M_t moves, from gamma times the unconstrained ones
                        K, e, W = self.law(t, T, r, y_prev, dy, v, model)
                        Mt = W.shape[0]
                        window = {name: b[t : t + Mt] for name, b in bounds.items()}
                        V, kept = sample_qp(
                            W, self.gamma * (K @ e), u_prev[t : t + Mt], u[t - 1] if t else 0.0, **window
                        )
                        v[pad + t] = V[0]
                        relaxed[k] += kept != "all"
                    u[t] = u_prev[t] + v[pad + t]  # eq. (9)
                    ua[t] = u[t]
                    if actuator is not None:  # rate-limited, then saturated, against the last applied input
                        last = ua[t - 1] if t else 0.0
                        ua[t] = np.clip(
                            np.clip(u[t], last - actuator.du_max, last + actuator.du_max),
                            actuator.u_min,
                            actuator.u_max,
                        )
                        if actuator.feedback:  # the controller learns from what was applied
                            u[t] = ua[t]
                            v[pad + t] = ua[t] - u_prev[t]
            Y[k], Ym[k], U[k], R[k], U_plant[k] = y, ym, u, r, ua
            r = r + lam_t * (r - ym)  # eq. (7); r(0) is not updated (eq. 7 runs over t = 1..T)
            r[0] = R[k, 0]
            y_prev, u_prev = ym, u
            if rls is not None:
                model = rls.end(model)
        kept = slice(None) if keep == "all" else slice(-1, None)
        end = State.of(self, task, reference, lam, y_prev, u_prev, r, start.iteration + iterations)
        commanded = None if actuator is None or actuator.feedback else U[kept]
        return Result(
            errors=task.error(Ym),
            y=Y[kept],
            u=U_plant[kept],
            relaxed=relaxed,
            u_commanded=commanded,
            k=start.iteration + kept_iterations(iterations, keep),
            task=timed(self.model, task),
            reference=R[kept],
            faults=np.zeros(iterations, dtype=np.int64),
            y_measured=Ym[kept],
            state=end,
            models=models if rls is not None else None,
            adaptation=None if rls is None else dict(unexcited=rls.unexcited, rejected=rls.rejected, faulty=0),
        )


def sample_qp(
    W: np.ndarray,
    vstar: np.ndarray,
    up: np.ndarray,
    u_last: float,
    u_min,
    u_max,
    du_max,
    v_max,
    solver: str = "clarabel",
):
    """One sample's QP (conventions §10) by a general solver: minimise ``(V - V*)' W (V - V*)`` over
    the moves V subject to, with ``u_j = up_j + V_j`` and ``u_{-1} = u_last``,
    ``u_min_j <= u_j <= u_max_j``, ``|u_j - u_{j-1}| <= du_max_j``, ``|V_j| <= v_max_j``; when that
    admits no solution (a linear program decides), without the increment bounds, then without the
    rate bounds too. Returns (V, kept) with kept in {'all', 'no_increment', 'amplitude'}."""
    try:
        import qpsolvers
    except ImportError:
        raise ImportError(
            "the oracle's constrained step needs qpsolvers with Clarabel: pip install ipilc[qp]"
        ) from None
    from scipy.optimize import linprog

    Mt = W.shape[0]
    lo, hi = np.asarray(u_min, float) - up, np.asarray(u_max, float) - up
    eye = np.eye(Mt)
    diff = eye - np.eye(Mt, k=-1)  # (u_j - u_{j-1}) = diff @ V + (up_j - up_{j-1}), up_{-1} + V_{-1} = u_last
    step = up - np.r_[u_last, up[:-1]]
    kinds = {
        "amplitude": (np.r_[eye, -eye], np.r_[hi, -lo]),
        "rate": (np.r_[diff, -diff], np.r_[du_max - step, du_max + step]),
        "increment": (np.r_[eye, -eye], np.r_[v_max, v_max]),
    }
    for kept, names in (
        ("all", ("amplitude", "rate", "increment")),
        ("no_increment", ("amplitude", "rate")),
        ("amplitude", ("amplitude",)),
    ):
        G = np.vstack([kinds[n][0] for n in names])
        h = np.concatenate([kinds[n][1] for n in names])
        finite = np.isfinite(h)
        G, h = G[finite], h[finite]
        if G.shape[0] == 0:
            return vstar.copy(), kept
        if (
            kept == "amplitude"
            or linprog(np.zeros(Mt), A_ub=G, b_ub=h, bounds=(None, None), method="highs").status != 2
        ):
            break
    if np.all(G @ vstar <= h):
        return vstar.copy(), kept
    # The solver on a scaled problem (V = c x, W / |W|): the minimiser is the same, the numbers O(1).
    c = max(1.0, np.abs(vstar).max(), np.abs(h).max())
    w = np.abs(W).max()
    tight: dict[str, Any] = (
        {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12} if solver == "clarabel" else {}
    )
    x = qpsolvers.solve_qp(W / w, -(W @ vstar) / (w * c), G, h / c, solver=solver, **tight)
    if x is None:
        raise RuntimeError(f"the reference QP solver {solver} found no solution of a feasible sample problem")
    return _polish(W, vstar, G, h, c * x), kept


def _polish(W, vstar, G, h, x):
    """The solver's active set solved exactly (the KKT equations): the first of a few activity
    tolerances whose solution is feasible with non-negative multipliers; else the solver's own x."""
    scale = 1.0 + np.abs(h) + np.abs(G) @ np.abs(x)
    for tol in (1e-6, 1e-5, 1e-7, 1e-4, 1e-8, 1e-3):
        active = np.flatnonzero(np.abs(G @ x - h) <= tol * scale)
        A, b = G[active], h[active]
        m = A.shape[0]
        K = np.block([[W, A.T], [A, np.zeros((m, m))]])
        sol = np.linalg.lstsq(K, np.r_[W @ vstar, b], rcond=None)[0]
        xp, lam = sol[: W.shape[0]], sol[W.shape[0] :]  # W x + A'lam = W V*, lam >= 0
        if np.all(G @ xp <= h + 1e-11 * scale) and np.all(lam >= -1e-10 * (1 + np.abs(lam).max(initial=0))):
            return xp
    return x


class _Rls:
    """Recursive least squares on the increments, dy(t) = -a1 dy(t-1) - .. + b1 v(t-1) + .. (eq. 11),
    one equation per measured sample t = 0..T of a batch, each batch from rest (zeros before t = 0):

        phi = [-dy(t-1..t-n), v(t-1..t-m)],  e = dy(t) - phi' theta,  K = P phi / (1 + phi' P phi),
        theta += K e,  P -= K phi' P;

    at the end of a batch: if sum phi' P phi < min_information (no excitation) the batch is undone;
    else P /= forgetting (while trace P / forgetting <= p initial_covariance), and the estimate
    replaces the model unless its gains cannot be formed. (The oracle's plant loses no measurement.)"""

    def __init__(self, ctl: IPILC, T: int, settings: RLS):
        self.ctl, self.T, self.s = ctl, T, settings
        self.n, self.m = ctl.model.n, ctl.model.m
        self.theta = np.r_[ctl.model.a, ctl.model.b]
        self.P = settings.initial_covariance * np.eye(self.n + self.m)
        self.unexcited = self.rejected = 0

    def begin(self):
        self.saved = (self.theta.copy(), self.P.copy())
        self.information = 0.0

    def sample(self, dy: np.ndarray, v: np.ndarray, i: int):
        phi = np.r_[-dy[i - self.n : i][::-1], v[i - self.m : i][::-1]]
        Pphi = self.P @ phi
        q = float(phi @ Pphi)
        self.information += q
        gain = Pphi / (1.0 + q)
        self.theta = self.theta + gain * (dy[i] - phi @ self.theta)
        self.P = self.P - np.outer(gain, Pphi)
        self.P = (self.P + self.P.T) / 2

    def end(self, model: Carima) -> Carima:
        if not self.information >= self.s.min_information:
            self.theta, self.P = self.saved
            self.unexcited += 1
            return model
        if np.trace(self.P) / self.s.forgetting <= self.s.initial_covariance * self.P.shape[0]:
            self.P = self.P / self.s.forgetting  # bounded trace: no windup through poor batches
        if not self._usable(self.theta[: self.n], self.theta[self.n :]):
            self.rejected += 1
            return model
        return _model(model, self.theta)

    def _usable(self, a: np.ndarray, b: np.ndarray) -> bool:
        """The core's rules on a model (check_design) and gains that can be formed (eq. 22) for every
        horizon length the batch uses, found by the oracle's own numerics."""
        c = self.ctl
        if _core.check_design(_core.Carima(a, b), _core.Tuning(c.Q, c.S, c.gamma)) != _core.Status.ok:
            return False
        H = min(c.N, self.T)
        g = _model(c.model, np.r_[a, b]).markov(H)
        with np.errstate(over="ignore", invalid="ignore"):
            for h in range(1, H + 1):
                Mh = min(c.M, h)
                G = np.array([[g[i - j] if i >= j else 0.0 for j in range(Mh)] for i in range(h)])
                W = G.T @ c.Q[:h, :h] @ G + c.S[:Mh, :Mh]
                if not np.all(np.isfinite(W)):
                    return False
                try:
                    np.linalg.cholesky(W)
                except np.linalg.LinAlgError:
                    return False
        return True
