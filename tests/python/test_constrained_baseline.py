"""The constrained lifted baseline (ConstrainedNormOptimalP2P): one OSQP QP per batch, checked against
the unconstrained law, its own bounds, an independent solver (Clarabel) and the KKT conditions."""

import sys

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import nnls

import ipilc
from ipilc import baselines
from ipilc.bench import scaled_task

qpsolvers = pytest.importorskip("qpsolvers")

CASE = ipilc.paper_case("stable")
ITERATIONS = 8
UNCONSTRAINED = baselines.NormOptimalP2P(CASE.model).run(CASE.task, ITERATIONS)
PEAK = float(np.abs(UNCONSTRAINED.u).max())  # 1.24
RATE = float(np.abs(np.diff(UNCONSTRAINED.u, axis=1, prepend=0.0)).max())  # 0.54
# binding: 60 % of the peak amplitude, half the peak rate; v_max loose enough to stay feasible
BOUNDS = dict(u_min=-0.6 * PEAK, u_max=0.6 * PEAK, du_max=0.5 * RATE, v_max=2.0)
TOL = 1e-7  # OSQP runs with eps_abs = eps_rel = 1e-9 and polishing (QP_SETTINGS); bounds hold within its tolerance


def violations(u, b):
    """Largest violation of each bound over every iteration's input (rows of u are iterations 1..)."""
    prev = np.vstack([np.zeros(u.shape[1]), u[:-1]])
    return {
        "u_min": float(np.max(b["u_min"] - u)),
        "u_max": float(np.max(u - b["u_max"])),
        "du_max": float(np.max(np.abs(np.diff(u, axis=1, prepend=0.0)) - b["du_max"])),
        "v_max": float(np.max(np.abs(u - prev) - b["v_max"])),
    }


def dense_first_qp(model, task, constraints, q=1.0, r=1.0):
    """The first iteration's QP in u (u_0 = 0, e_0 = y_r), formed densely and independently of the class:
    minimise 1/2 u'Hu - c'u (half the cost) subject to A u <= h, every bound as two one-sided rows."""
    Gp = baselines.lifted_matrix(model, task.T)[task.times - 1]
    Q = q * np.eye(task.s)
    H = Gp.T @ Q @ Gp + r * np.eye(task.T)
    c = Gp.T @ Q @ task.values
    b = constraints.arrays(task.T)
    eye = np.eye(task.T)
    D = eye - np.eye(task.T, k=-1)
    A = np.vstack([eye, -eye, D, -D, eye, -eye])  # amplitude, rate (u(-1) = 0), increment from u_0 = 0
    h = np.concatenate([b["u_max"], -b["u_min"], b["du_max"], b["du_max"], b["v_max"], b["v_max"]])
    keep = np.isfinite(h)
    return H, c, A[keep], h[keep]


def clarabel_solution(H, c, A, h):
    problem = qpsolvers.Problem(sp.csc_matrix(H), -c, sp.csc_matrix(A), h)
    # an interior-point u is good to about the square root of the gap: at 1e-10 only to 1e-5 here
    # (checked: 6e-5 from OSQP's, whose KKT residual is 1e-14); at 1e-14 to 2e-8 (1e-15: AlmostSolved)
    tol = 1e-14
    sol = qpsolvers.solve_problem(
        problem, solver="clarabel", tol_gap_abs=tol, tol_gap_rel=tol, tol_feas=tol, tol_ktratio=tol, max_iter=500
    )
    assert sol.found
    return sol.x


@pytest.fixture(scope="module")
def constrained():
    return baselines.ConstrainedNormOptimalP2P(CASE.model, ipilc.Constraints(**BOUNDS)).run(CASE.task, ITERATIONS)


@pytest.mark.parametrize(
    "constraints",
    [ipilc.Constraints(), ipilc.Constraints(u_min=-10.0, u_max=10.0, du_max=5.0, v_max=5.0)],
    ids=["no bounds", "bounds that never bind"],
)
def test_unconstrained_is_norm_optimal(constraints):
    res = baselines.ConstrainedNormOptimalP2P(CASE.model, constraints).run(CASE.task, ITERATIONS)
    assert isinstance(res, baselines.LiftedResult)
    np.testing.assert_allclose(res.u[0], UNCONSTRAINED.u[0], rtol=0, atol=1e-9)  # the first update
    np.testing.assert_allclose(res.u, UNCONSTRAINED.u, rtol=0, atol=1e-8)
    np.testing.assert_allclose(res.point_errors, UNCONSTRAINED.point_errors, rtol=0, atol=1e-8)
    assert res.status == ("solved",) * ITERATIONS and res.solve_time.shape == (ITERATIONS,)


def test_binding_bounds_hold_in_every_iteration(constrained):
    b = ipilc.Constraints(**BOUNDS).arrays(CASE.task.T)
    worst = violations(constrained.u, b)
    assert all(v <= TOL for v in worst.values()), worst
    # they do bind: the amplitude and rate bounds are reached, and the error cannot vanish
    assert np.isclose(np.abs(constrained.u).max(), 0.6 * PEAK, rtol=0, atol=TOL)
    assert np.isclose(np.abs(np.diff(constrained.u, axis=1, prepend=0.0)).max(), 0.5 * RATE, rtol=0, atol=TOL)
    assert constrained.errors[-1] > 1.0 > UNCONSTRAINED.errors[-1]
    assert np.all(np.diff(constrained.errors) <= 1e-9)  # the plant is the model: E_p does not increase


def test_first_qp_matches_clarabel(constrained):
    H, c, A, h = dense_first_qp(CASE.model, CASE.task, ipilc.Constraints(**BOUNDS))
    u = clarabel_solution(H, c, A, h)
    np.testing.assert_allclose(constrained.u[0], u, rtol=0, atol=1e-6)


def test_first_qp_solution_satisfies_kkt(constrained):
    H, c, A, h = dense_first_qp(CASE.model, CASE.task, ipilc.Constraints(**BOUNDS))
    u = constrained.u[0]
    slack = h - A @ u
    assert slack.min() >= -TOL  # primal feasible
    active = slack <= 1e-7
    assert active.sum() > 0
    grad = H @ u - c
    # stationarity, dual feasibility: grad + A_act' lam = 0 with lam >= 0 (nonnegative least squares)
    lam, residual = nnls(A[active].T, -grad)
    assert residual <= 1e-6 * max(1.0, np.linalg.norm(grad)), residual
    # no better feasible point: Clarabel's objective is not lower
    x = clarabel_solution(H, c, A, h)
    f = lambda v: 0.5 * v @ H @ v - c @ v  # noqa: E731
    assert f(u) <= f(x) + 1e-9


def test_keep_last_plant_and_disturbance():
    plant = ipilc.Carima([-1.45, 0.68], [1.1, 0.45])
    w = ipilc.disturbances.white(4, CASE.task.T, seed=3)
    C = ipilc.Constraints(**BOUNDS)
    ilc = baselines.ConstrainedNormOptimalP2P(CASE.model, C)
    full = ilc.run(CASE.task, 4, plant=plant, disturbance=w)
    last = ilc.run(CASE.task, 4, plant=plant, disturbance=w, keep="last")
    np.testing.assert_allclose(last.u[0], full.u[-1], rtol=0, atol=1e-9)
    assert last.solve_time.shape == (4,) and len(last.status) == 4
    assert all(v <= TOL for v in violations(full.u, C.arrays(CASE.task.T)).values())


def test_infeasible_bounds_raise_a_solver_error():
    # u_0 = 0 and |u_1 - u_0| <= 1 cannot reach u >= 2
    ilc = baselines.ConstrainedNormOptimalP2P(CASE.model, ipilc.Constraints(u_min=2.0, u_max=3.0, v_max=1.0))
    msg = r"iteration 1 \(status 'primal infeasible'\): the bounds admit no input"
    with pytest.raises(baselines.LiftedSolverError, match=msg):
        ilc.run(CASE.task, 3)


def test_bad_input():
    with pytest.raises(ValueError, match="du_max"):
        baselines.ConstrainedNormOptimalP2P(CASE.model, ipilc.Constraints(du_max=np.ones(50))).run(CASE.task, 1)
    with pytest.raises(ValueError, match="u_min"):
        baselines.ConstrainedNormOptimalP2P(CASE.model, ipilc.Constraints(u_min=-np.ones(101))).run(CASE.task, 1)
    for bad in (None, {"u_max": 1.0}, ipilc.Actuator(u_max=1.0)):
        with pytest.raises(TypeError, match="Constraints"):
            baselines.ConstrainedNormOptimalP2P(CASE.model, bad)
    with pytest.raises(ValueError, match="solver"):
        baselines.ConstrainedNormOptimalP2P(CASE.model, ipilc.Constraints(), solver="nope").run(CASE.task, 1)
    with pytest.raises(ValueError, match="r must be"):
        baselines.ConstrainedNormOptimalP2P(CASE.model, ipilc.Constraints(), r=0.0)
    with pytest.raises(NotImplementedError, match="QP"):
        baselines.ConstrainedNormOptimalP2P(CASE.model, ipilc.Constraints()).gain(CASE.task)


def test_missing_qpsolvers_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "qpsolvers", None)  # import qpsolvers then raises ImportError
    with pytest.raises(ImportError, match=r"pip install ipilc\[qp\]"):
        baselines.ConstrainedNormOptimalP2P(CASE.model, ipilc.Constraints()).run(CASE.task, 1)


@pytest.mark.parametrize("T", [3000, 6000], ids=["G_p G_p' overflows", "g_t overflows"])
def test_unstable_long_batch_overflows(T):
    unstable = ipilc.paper_case("unstable")
    task = scaled_task(unstable, T)  # t_s = 0.37 T: g_t ~ 2^(t/2) is infinite from g_2049, its square from ~g_1025
    ilc = baselines.ConstrainedNormOptimalP2P(unstable.model, ipilc.Constraints(u_min=-5.0, u_max=5.0))
    with pytest.raises(baselines.LiftedOverflowError):
        ilc.run(task, 2)
