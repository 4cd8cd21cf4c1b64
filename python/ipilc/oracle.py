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

import warnings
from typing import Any, cast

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
from .results import OutputViolations, Result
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
        G, F, H = self.prediction(t, T, y_prev, dy, v, model)
        Nt, Mt = G.shape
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

    def prediction(self, t: int, T: int, y_prev: np.ndarray, dy: np.ndarray, v: np.ndarray, model=None):
        """G (eq. 18, over the M_t moves), F (eq. 19) and H (eq. 20) of sample t: the predicted outputs
        y(t+1..t+N_t, k) = G V + F + H."""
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
        return G, F, H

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
        if not self.model.is_siso:  # the block formulation (run_blocks), what it covers
            given = dict(noise=noise, state=state, adapt=adapt, actuator=actuator)
            for name, value in given.items():
                if value is not None:
                    raise ValueError(f"the oracle's {name}= is SISO only so far")
            if keep != "all":
                raise ValueError("the oracle's multivariable run keeps every batch (keep='all')")
            plant = self.model if plant is None else plant
            c = self.constraints
            limits = c.output_arrays(task.T, self.model.ny) if c is not None and c.outputs() else None
            out = run_blocks(
                self.model.a_blocks, self.model.b_blocks, task.per_output, task.T, self.N, self.M, self.Q, self.S,
                iterations=iterations, gamma=self.gamma, lambda0=lambda0, reference=reference,
                initial_reference=initial_reference, plant=(plant.a_blocks, plant.b_blocks),
                disturbance=disturbance, initial_batch=initial_batch,
                bounds=None if self.constraints is None else self.constraints.arrays(task.T, self.model.nu),
                limits=limits,
            )  # fmt: skip
            K = len(out["errors"])
            return Result(
                errors=out["errors"], y=out["y"], u=out["u"], k=np.arange(1, K + 1), task=timed(self.model, task),
                reference=out["r"], faults=np.zeros(K, dtype=np.int64), y_measured=out["y"], state=None,
                relaxed=out["relaxed"],
                output_violations=None if limits is None else OutputViolations(out["predicted"], out["measured"]),
            )  # fmt: skip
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
        limits = (
            None if self.constraints is None or not self.constraints.outputs() else self.constraints.output_arrays(T)
        )
        predicted, measured = np.zeros(iterations, dtype=np.int64), np.zeros(iterations, dtype=np.int64)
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
                        rows = None
                        if limits is not None:  # y(t+1..t+N_t) = G V + F + H, eqs. (17)-(20)
                            G, F, H = self.prediction(t, T, y_prev, dy, v, model)
                            Nt = G.shape[0]
                            rows = (G, F + H, limits["y_min"][t : t + Nt], limits["y_max"][t : t + Nt])
                        V, kept, soft = sample_qp(
                            W, self.gamma * (K @ e), u_prev[t : t + Mt], u[t - 1] if t else 0.0, **window,
                            outputs=rows, soft=True,
                        )  # fmt: skip
                        v[pad + t] = V[0]
                        relaxed[k] += kept != "all"
                        predicted[k] += soft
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
            if limits is not None:  # beyond 1024 ulps, as the core counts them
                tol = 1024 * np.finfo(float).eps
                lo, hi, yt = limits["y_min"], limits["y_max"], ym[1:]
                measured[k] = np.sum(
                    (yt > hi + tol * (np.abs(yt) + np.abs(hi))) | (yt < lo - tol * (np.abs(yt) + np.abs(lo)))
                )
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
            output_violations=None if limits is None else OutputViolations(predicted, measured),
        )


def sample_qp(
    W: np.ndarray,
    vstar: np.ndarray,
    up: np.ndarray,
    u_last,
    u_min,
    u_max,
    du_max,
    v_max,
    solver: str = "clarabel",
    inputs: int = 1,
    outputs=None,
    soft: bool = False,
):
    """One sample's QP (conventions §10) by a general solver: minimise ``(V - V*)' W (V - V*)`` over
    the moves V subject to, with ``u_j = up_j + V_j`` and ``u_{-1} = u_last``,
    ``u_min_j <= u_j <= u_max_j``, ``|u_j - u_{j-1}| <= du_max_j``, ``|V_j| <= v_max_j``; when that
    admits no solution (a linear program decides), without the increment bounds, then without the
    rate bounds too. Returns (V, kept) with kept in {'all', 'no_increment', 'amplitude'}.

    With several inputs, V holds ``M_t inputs`` moves time-major (entry ``j inputs + i``), up too;
    u_last has one value per input and each bound broadcasts to (M_t, inputs). Each input's bounds
    are on its own moves, and each input is relaxed alone; kept is the most relaxed input's.

    outputs: the output limits, (G, f, lo, hi), the predicted outputs f + G V of the horizon and
    their bounds (rows with no finite bound, or a zero row of G, are left out, as the core leaves
    them). They are imposed hard when an LP finds them feasible with the input bounds; else the soft
    problem is solved, with a slack per row and the core's weights (conventions §10, output limits),
    rho = 1e4 w (1 + |V*|) / |G| and eps = 1e-6 w / |G|^2, w = 1 / max diag(W^-1). soft=True:
    returns (V, kept, soft) with soft whether the soft problem was solved."""
    try:
        import qpsolvers  # noqa: F401 (the solvers below import it; missing, the extra is named here)
    except ImportError:
        raise ImportError(
            "the oracle's constrained step needs qpsolvers with Clarabel: pip install ipilc[qp]"
        ) from None
    from scipy.optimize import linprog

    nv = W.shape[0]
    Mt = nv // inputs
    order = ("all", "no_increment", "amplitude")
    last = np.broadcast_to(np.asarray(u_last, float), (inputs,))
    window = {
        name: np.broadcast_to(np.asarray(b, float).reshape(-1, inputs) if np.size(b) > 1 else b, (Mt, inputs))
        for name, b in (("u_min", u_min), ("u_max", u_max), ("du_max", du_max), ("v_max", v_max))
    }
    ups = np.asarray(up, float).reshape(Mt, inputs)
    rows, most = [], "all"
    for i in range(inputs):
        pick = np.zeros((Mt, nv))  # input i's moves among all of V
        pick[np.arange(Mt), np.arange(Mt) * inputs + i] = 1.0
        upi = ups[:, i]
        lo, hi = window["u_min"][:, i] - upi, window["u_max"][:, i] - upi
        eye = np.eye(Mt)
        diff = eye - np.eye(Mt, k=-1)  # (u_j - u_{j-1}) = diff @ V + (up_j - up_{j-1}), up_{-1} + V_{-1} = u_last
        step = upi - np.r_[last[i], upi[:-1]]
        du, vm = window["du_max"][:, i], window["v_max"][:, i]
        kinds = {
            "amplitude": (np.r_[eye, -eye], np.r_[hi, -lo]),
            "rate": (np.r_[diff, -diff], np.r_[du - step, du + step]),
            "increment": (np.r_[eye, -eye], np.r_[vm, vm]),
        }
        for kept, names in zip(order, (("amplitude", "rate", "increment"), ("amplitude", "rate"), ("amplitude",))):
            Gi = np.vstack([kinds[n][0] for n in names])
            hi_ = np.concatenate([kinds[n][1] for n in names])
            finite = np.isfinite(hi_)
            Gi, hi_ = Gi[finite], hi_[finite]
            if Gi.shape[0] == 0:
                break
            if (
                kept == "amplitude"
                or linprog(np.zeros(Mt), A_ub=Gi, b_ub=hi_, bounds=(None, None), method="highs").status != 2
            ):
                break
        rows.append((Gi @ pick, hi_))
        most = max(most, kept, key=order.index)
    kept = most
    G = np.vstack([g for g, _ in rows]) if rows else np.zeros((0, nv))
    h = np.concatenate([b for _, b in rows]) if rows else np.zeros(0)
    done = (lambda V, k, soft_=False: (V, k, soft_)) if soft else (lambda V, k, soft_=False: (V, k))
    if outputs is not None:
        Go, fo, lo, hi = (np.asarray(x, float) for x in outputs)
        Go = Go.reshape(len(fo), nv)
        keep = (np.isfinite(lo) | np.isfinite(hi)) & np.any(Go != 0, axis=1)
        Go, fo, lo, hi = Go[keep], fo[keep], lo[keep], hi[keep]
        if Go.shape[0]:
            Gy = np.r_[Go[np.isfinite(hi)], -Go[np.isfinite(lo)]]
            hy = np.r_[(hi - fo)[np.isfinite(hi)], (fo - lo)[np.isfinite(lo)]]
            Ga, ha = np.vstack([G, Gy]), np.r_[h, hy]
            if np.all(Ga @ vstar <= ha):
                return done(vstar.copy(), kept)
            if linprog(np.zeros(nv), A_ub=Ga, b_ub=ha, bounds=(None, None), method="highs").status != 2:
                return done(_solve_qp(W, vstar, Ga, ha, solver), kept)
            return done(_soft_qp(W, vstar, G, h, Go, fo, lo, hi, solver), kept, True)
    if G.shape[0] == 0:
        return done(vstar.copy(), kept)
    if np.all(G @ vstar <= h):
        return done(vstar.copy(), kept)
    return done(_solve_qp(W, vstar, G, h, solver), kept)


def _solve_qp(W, vstar, G, h, solver):
    """min (V - V*)' W (V - V*) subject to G V <= h, by the general solver, polished (_polish)."""
    # The solver on a scaled problem (V = c x, W / |W|): the minimiser is the same, the numbers O(1).
    c = max(1.0, np.abs(vstar).max(), np.abs(h).max())
    w = np.abs(W).max()
    x = _general(W / w, -(W @ vstar) / (w * c), G, h / c, solver, "a feasible sample problem")
    return _polish(W, vstar, G, h, c * x)


def _general(P, q, G, h, solver, what):
    """min 1/2 x'Px + q'x subject to G x <= h by qpsolvers' `solver`: Clarabel at 1e-12; where it stops
    short (a stall or its iteration limit, on an ill-conditioned problem), at its default tolerances,
    then OSQP (the polish's KKT solve then makes any of them exact)."""
    import qpsolvers

    tight: dict[str, Any] = (
        {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12} if solver == "clarabel" else {}
    )
    attempts = [(solver, tight)] + (
        [(solver, {}), ("osqp", dict(eps_abs=1e-10, eps_rel=1e-10, max_iter=100000))] if tight else []
    )
    x = None
    for name, options in attempts:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*terminated with status")
            warnings.filterwarnings("ignore", message="The default value of raise_error")  # OSQP's notice
            x = qpsolvers.solve_qp(P, q, G, h, solver=name, **options)
        if x is not None:
            break
    if x is None:
        raise RuntimeError(f"the reference QP solver {solver} found no solution of {what}")
    return x


def _soft_qp(W, vstar, G, h, Go, fo, lo, hi, solver):
    """The soft problem of sample_qp's output rows over (V, sigma): minimise 1/2 (V - V*)' W (V - V*)
    + rho sum sigma + eps/2 |sigma|^2 subject to the input rows G V <= h, lo - sigma <= f + Go V <=
    hi + sigma and sigma >= 0, with the core's weights (written here from conventions §10)."""
    nv, ns = W.shape[0], Go.shape[0]
    w = 1.0 / np.max(np.diag(np.linalg.inv(W)))
    gmax = np.abs(Go).max()
    rho = 1e4 * w * (1.0 + np.abs(vstar).max()) / gmax
    eps = 1e-6 * w / gmax**2
    P = np.block([[W, np.zeros((nv, ns))], [np.zeros((ns, nv)), eps * np.eye(ns)]])
    q = np.r_[-(W @ vstar), rho * np.ones(ns)]
    fin_hi, fin_lo = np.isfinite(hi), np.isfinite(lo)
    eye = np.eye(ns)
    A = np.vstack(
        [
            np.c_[G, np.zeros((G.shape[0], ns))],
            np.c_[Go[fin_hi], -eye[fin_hi]],
            np.c_[-Go[fin_lo], -eye[fin_lo]],
            np.c_[np.zeros((ns, nv)), -eye],
        ]
    )
    b = np.r_[h, (hi - fo)[fin_hi], (fo - lo)[fin_lo], np.zeros(ns)]
    x = _general(P, q, A, b, solver, "the soft problem")
    return _polish(P, np.linalg.solve(P, -q), A, b, x)[:nv]


def _polish(W, vstar, G, h, x):
    """The solver's active set solved exactly (the KKT equations): the first of a few activity
    tolerances whose solution is feasible with non-negative multipliers; else the solver's own x.
    The minimiser is unique (W is positive definite) but, with more active rows than moves or rows
    that depend on each other, its multipliers are not: they are checked by non-negative least
    squares (some lam >= 0 with A' lam = W (V* - x)), not by the least-norm ones, which may be negative."""
    from scipy.optimize import nnls

    scale = 1.0 + np.abs(h) + np.abs(G) @ np.abs(x)
    for tol in (1e-6, 1e-5, 1e-7, 1e-4, 1e-8, 1e-3):
        active = np.flatnonzero(np.abs(G @ x - h) <= tol * scale)
        A, b = G[active], h[active]
        m = A.shape[0]
        K = np.block([[W, A.T], [A, np.zeros((m, m))]])
        sol = np.linalg.lstsq(K, np.r_[W @ vstar, b], rcond=None)[0]
        xp = sol[: W.shape[0]]  # W x + A'lam = W V*, A x = b
        if not np.all(G @ xp <= h + 1e-11 * scale):
            continue
        grad = W @ (vstar - xp)
        residual = nnls(A.T, grad)[1] if m else np.linalg.norm(grad)
        if residual <= 1e-9 * (1.0 + np.linalg.norm(W @ vstar) + np.linalg.norm(W @ xp)):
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


# --- The multivariable oracle (ny outputs, nu inputs), on plain arrays ----------------------------------------
# Written from the MIMO conventions as they stand: the block matrices of eq. (11) at each sample, A1^-1 and the
# full K formed every step, one sample at a time, slow on purpose. It depends on neither the Python model classes
# nor the C++ core. Shapes: a (n, ny, ny) with a[i-1] = A_i, b (m, ny, nu) with b[j-1] = B_j; signals time-major,
# y (T+1, ny), u (T, nu), r (T+1, ny). With ny = nu = 1 it computes what IPILC.run above computes.


def _model_blocks(a, b, what: str = "model"):
    """a (n, ny, ny) and b (m, ny, nu) as float arrays, their sizes checked."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.ndim != 3 or a.shape[0] < 1 or a.shape[1] != a.shape[2]:
        raise ValueError(f"{what}: a must be (n, ny, ny) with n >= 1, got {a.shape}")
    if b.ndim != 3 or b.shape[0] < 1 or b.shape[1] != a.shape[1] or b.shape[2] < 1:
        raise ValueError(f"{what}: b must be (m, ny, nu) with m >= 1 and ny = {a.shape[1]}, got {b.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))) or not np.any(b):
        raise ValueError(f"{what}: a and b must be finite and b not all zero")
    return a, b


def block_matrices(a, b, Nt: int):
    """The block version of carima_matrices: A0 (Nt ny x n ny), A1 (Nt ny x Nt ny), B0 (Nt ny x (m-1) nu) and
    B1 (Nt ny x Nt nu). Block row j (0-based) is eq. (11), ``sum_i A_i dy(t+j+1-i) = sum_l B_l v(t+j+1-l)``
    with A_0 = I, over dy(t-n+1..t), dy(t+1..t+Nt), v(t-m+1..t-1), v(t..t+Nt-1), each stacked time-major
    (oldest first), so that ``A0 dy_past + A1 dy_future = B0 v_past + B1 v_future``."""
    a, b = _model_blocks(a, b)
    n, ny, _ = a.shape
    m, _, nu = b.shape
    alpha = [np.eye(ny), *a]  # alpha[i] = A_i multiplies dy(. - i)
    A0, A1 = np.zeros((Nt * ny, n * ny)), np.zeros((Nt * ny, Nt * ny))
    B0, B1 = np.zeros((Nt * ny, (m - 1) * nu)), np.zeros((Nt * ny, Nt * nu))
    for j in range(Nt):
        rows = slice(j * ny, (j + 1) * ny)
        for p in range(n):  # dy(t-n+1+p): lag j + n - p from t+j+1
            lag = j + n - p
            if lag <= n:
                A0[rows, p * ny : (p + 1) * ny] = alpha[lag]
        for c in range(Nt):  # dy(t+1+c): lag j - c
            if 0 <= j - c <= n:
                A1[rows, c * ny : (c + 1) * ny] = alpha[j - c]
        for p in range(m - 1):  # v(t-m+1+p): lag j + m - p
            lag = j + m - p
            if lag <= m:
                B0[rows, p * nu : (p + 1) * nu] = b[lag - 1]
        for c in range(Nt):  # v(t+c): lag j + 1 - c
            if 1 <= j + 1 - c <= m:
                B1[rows, c * nu : (c + 1) * nu] = b[j - c]
    return A0, A1, B0, B1


def _points_blocks(points, T: int, ny: int):
    """The task: one (times, values) pair per output, times strictly increasing inside 1..T."""
    if len(points) != ny:
        raise ValueError(f"points: one (times, values) pair per output, {ny} outputs, got {len(points)}")
    out = []
    for j, (times, values) in enumerate(points):
        times = np.asarray(times).reshape(-1)
        values = np.asarray(values, dtype=float).reshape(-1)
        if times.size and not np.issubdtype(times.dtype, np.integer):
            if not np.all(times == np.round(times)):
                raise ValueError(f"points of output {j}: times must be whole samples")
        times = times.astype(np.int64)
        if times.size != values.size:
            raise ValueError(f"points of output {j}: {times.size} times but {values.size} values")
        if times.size and (times[0] < 1 or times[-1] > T or np.any(np.diff(times) <= 0)):
            raise ValueError(f"points of output {j}: times must be strictly increasing inside 1..{T}")
        if not np.all(np.isfinite(values)):
            raise ValueError(f"points of output {j}: targets must be finite")
        out.append((times, values))
    return out


def reference_blocks(points, T: int, ny: int, mode="smooth", start=None) -> np.ndarray:
    """r(.,1) of the MIMO conventions, (T+1, ny): per output, the SISO rule (reference_init) through
    (0, start_j) and output j's points, held after its last point, targets pinned; an output with no
    points is constant start_j. `mode` is 'smooth', 'linear' or 'zero' (as reference_init), or a
    (T+1, ny) array whose values at the critical times are overwritten by the targets. `start`: a
    scalar or one value per output (None: 0, from rest)."""
    from types import SimpleNamespace

    points = _points_blocks(points, T, ny)
    start = np.broadcast_to(np.asarray(0.0 if start is None else start, dtype=float), (ny,))
    if not isinstance(mode, str):
        r = np.array(mode, dtype=float)
        if r.shape != (T + 1, ny):
            raise ValueError(f"initial reference: shape {(T + 1, ny)} expected, got {r.shape}")
    else:
        if mode not in ("smooth", "linear", "zero"):
            raise ValueError(f"initial reference: mode must be 'smooth', 'linear' or 'zero', got {mode!r}")
        r = np.empty((T + 1, ny))
        for j, (times, values) in enumerate(points):
            if times.size == 0:
                r[:, j] = start[j]
            else:  # the SISO rule, on a duck-typed task of this output's points
                task = cast(PointToPoint, SimpleNamespace(T=T, times=times, values=values))  # T, times, values
                r[:, j] = reference_init(task, mode, float(start[j]))
    for j, (times, values) in enumerate(points):
        r[times, j] = values  # eq. (6)
    return r


def _weight_blocks(W, H: int, size: int, what: str) -> np.ndarray:
    """Q ((H size) square) or S: a scalar (times I), one value per output/input repeated over the
    horizon (time-major), or the full matrix; symmetric positive definite."""
    W = np.asarray(W, dtype=float)
    if W.ndim == 0:
        W = float(W) * np.eye(H * size)
    elif W.ndim == 1 and W.size == size:
        W = np.diag(np.tile(W, H))
    if W.shape != (H * size, H * size):
        raise ValueError(f"{what}: a scalar, {size} values or a {H * size} square matrix, got shape {W.shape}")
    if not np.all(np.isfinite(W)) or not np.array_equal(W, W.T):
        raise ValueError(f"{what} must be finite and symmetric")
    try:
        np.linalg.cholesky(W)
    except np.linalg.LinAlgError:
        raise ValueError(f"{what} must be positive definite") from None
    return W


_NO_BOUNDS = {"u_min": -np.inf, "u_max": np.inf, "du_max": np.inf, "v_max": np.inf}  # Constraints.arrays, none


def run_blocks(
    a,
    b,
    points,
    T: int,
    N: int,
    M: int,
    Q,
    S,
    *,
    iterations: int,
    gamma: float = 1.0,
    lambda0=-0.8,
    reference: str = "updating",
    initial_reference=None,
    plant=None,
    disturbance=None,
    initial_batch=None,
    bounds: dict | None = None,
    limits: dict | None = None,
) -> dict:
    """IPILC with ny outputs and nu inputs, from the block matrices of eqs. (9)-(23), one sample at a time.

    a (n, ny, ny), b (m, ny, nu): the model. points: ny pairs (times, values), one per output (an output
    may have none). Q: the (N ny) square weight (or a scalar, or ny values repeated over the horizon),
    S: the (M nu) square weight (likewise). lambda0: a scalar or one value per output, used with
    reference='updating'; 'fixed' keeps r(.,1). initial_reference: None (the smooth rule from y0(0)),
    'smooth', 'linear', 'zero' or a (T+1, ny) array (targets pinned). plant: (a, b) of the plant (default
    the model). disturbance: (iterations, T+1, ny), the equation error w added to the plant's y(t).
    initial_batch: (u0 (T, nu), y0 (T+1, ny)), iteration 0 (default u = y = 0). bounds: the input
    bounds (Constraints.arrays(T, nu): u_min, u_max, du_max, v_max, each (nu, T)); each sample's
    moves then come from its QP (sample_qp, a general solver) from gamma V*. limits: the output limits
    (Constraints.output_arrays(T, ny): y_min, y_max, each (ny, T), column t-1 for sample t), the rows
    y(t+1..t+N_t) = G V + F + H of that QP (sample_qp's outputs, soft where they cannot hold).

    Returns a dict: y (K, T+1, ny), u (K, T, nu), r (K, T+1, ny) (the reference each batch used),
    errors (K,) E_p of eq. (25) summed over the outputs, next_reference (T+1, ny), relaxed (K,)
    the samples whose bounds were relaxed, predicted (K,) the samples whose output limits were solved
    soft and measured (K,) the outputs past their limits beyond 1024 ulps (as the core counts them)."""
    a, b = _model_blocks(a, b)
    n, ny, _ = a.shape
    m, _, nu = b.shape
    pa, pb = (a, b) if plant is None else _model_blocks(plant[0], plant[1], "plant")
    if pb.shape[1:] != (ny, nu):
        raise ValueError(f"plant: {ny} outputs and {nu} inputs as the model, got b of shape {pb.shape}")
    T, N, M, K = int(T), int(N), int(M), int(iterations)
    if not (T >= 1 and 1 <= M <= N and K >= 1 and 0.0 < gamma <= 1.0):
        raise ValueError("need T >= 1, 1 <= M <= N, iterations >= 1 and 0 < gamma <= 1")
    task = _points_blocks(points, T, ny)
    Q, S = _weight_blocks(Q, N, ny, "Q"), _weight_blocks(S, M, nu, "S")
    if reference == "fixed":
        lam = np.zeros(ny)
    elif reference == "updating":
        lam = np.broadcast_to(np.asarray(lambda0, dtype=float), (ny,)).copy()
        if not np.all((lam > -2.0) & (lam < 0.0)):
            raise ValueError(f"lambda0 must lie in (-2, 0) with the updating reference, got {lambda0!r}")
    else:
        raise ValueError(f"reference must be 'updating' or 'fixed', got {reference!r}")
    lam_t = np.tile(lam, (T + 1, 1))  # eq. (8), per output
    for j, (times, _) in enumerate(task):
        lam_t[times, j] = 0.0
    w = None
    if disturbance is not None:
        w = np.asarray(disturbance, dtype=float)
        if w.shape != (K, T + 1, ny):
            raise ValueError(f"disturbance: shape {(K, T + 1, ny)} expected, got {w.shape}")
    if initial_batch is None:
        y_prev, u_prev = np.zeros((T + 1, ny)), np.zeros((T, nu))  # iteration 0
    else:
        u_prev = np.array(initial_batch[0], dtype=float).reshape(T, nu)
        y_prev = np.array(initial_batch[1], dtype=float).reshape(T + 1, ny)
    r = reference_blocks(points, T, ny, "smooth" if initial_reference is None else initial_reference, y_prev[0])
    pad = max(n, m)
    Y, U, R = np.zeros((K, T + 1, ny)), np.zeros((K, T, nu)), np.zeros((K, T + 1, ny))
    relaxed = np.zeros(K, dtype=np.int64)
    predicted, measured = np.zeros(K, dtype=np.int64), np.zeros(K, dtype=np.int64)
    if limits is not None:
        bounds = bounds if bounds is not None else {n: np.full((nu, T), x) for n, x in _NO_BOUNDS.items()}
        y_lo, y_hi = (np.asarray(limits[name], float).reshape(ny, T).T for name in ("y_min", "y_max"))  # (T, ny)
    for k in range(K):
        wk = np.zeros((T + 1, ny)) if w is None else w[k]
        y, u = np.zeros((T + 1, ny)), np.zeros((T, nu))
        dy, v = np.zeros((pad + T + 1, ny)), np.zeros((pad + T, nu))
        for t in range(T + 1):
            # plant, eq. (1): y(t) = -sum A_i y(t-i) + sum B_j u(t-j) + w(t)
            y[t] = (
                wk[t]
                - sum(pa[i - 1] @ y[t - i] for i in range(1, pa.shape[0] + 1) if t - i >= 0)
                + sum(pb[j - 1] @ u[t - j] for j in range(1, pb.shape[0] + 1) if t - j >= 0)
            )
            dy[pad + t] = y[t] - y_prev[t]
            if t == T:
                break
            Nt = min(N, T - t)
            Mt = min(M, Nt)
            A0, A1, B0, B1 = block_matrices(a, b, Nt)
            A1inv = np.linalg.inv(A1)
            G = (A1inv @ B1)[:, : Mt * nu]  # eq. (18), v(t+Mt..) = 0
            dy_past = dy[pad + t - n + 1 : pad + t + 1].reshape(-1)  # dy(t-n+1..t), time-major
            v_past = v[pad + t - m + 1 : pad + t].reshape(-1)  # v(t-m+1..t-1)
            F = A1inv @ (B0 @ v_past) - A1inv @ (A0 @ dy_past)  # eq. (19)
            H = y_prev[t + 1 : t + Nt + 1].reshape(-1)  # eq. (20)
            Qt, St = Q[: Nt * ny, : Nt * ny], S[: Mt * nu, : Mt * nu]
            Kt = np.linalg.inv(G.T @ Qt @ G + St) @ G.T @ Qt  # eq. (22)
            V = Kt @ (r[t + 1 : t + Nt + 1].reshape(-1) - F - H)  # eq. (23), all Mt moves
            if bounds is None:
                v[pad + t] = gamma * V[:nu]  # the applied increment
            else:  # the QP of sample t over its Mt nu moves (conventions §10)
                Wt = G.T @ Qt @ G + St
                window = {name: x[:, t : t + Mt].T for name, x in bounds.items()}  # (Mt, nu)
                rows = None
                if limits is not None:  # y(t+1..t+N_t) = G V + F + H, time-major (entry (j-1) ny + o)
                    rows = (G, F + H, y_lo[t : t + Nt].reshape(-1), y_hi[t : t + Nt].reshape(-1))
                Vq, kept, soft = sample_qp(
                    Wt, gamma * V, u_prev[t : t + Mt].reshape(-1), u[t - 1] if t else np.zeros(nu),
                    **window, inputs=nu, outputs=rows, soft=True,
                )  # fmt: skip
                v[pad + t] = Vq[:nu]
                relaxed[k] += kept != "all"
                predicted[k] += soft
            u[t] = u_prev[t] + v[pad + t]  # eq. (9)
        Y[k], U[k], R[k] = y, u, r
        if limits is not None:  # beyond 1024 ulps, as the core counts them
            tol, yt = 1024 * np.finfo(float).eps, y[1:]
            measured[k] = np.sum(
                (yt > y_hi + tol * (np.abs(yt) + np.abs(y_hi))) | (yt < y_lo - tol * (np.abs(yt) + np.abs(y_lo)))
            )
        r = r + lam_t * (r - y)  # eq. (7), per output
        r[0] = R[k, 0]  # r(0) is not updated
        y_prev, u_prev = y, u
    errors = np.zeros(K)
    for j, (times, values) in enumerate(task):  # eq. (25), summed over the outputs
        errors = errors + np.sum((values - Y[:, times, j]) ** 2, axis=-1)
    return dict(y=Y, u=U, r=R, errors=errors, next_reference=r, relaxed=relaxed, predicted=predicted, measured=measured)
