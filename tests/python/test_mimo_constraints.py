"""Input bounds with several inputs (conventions §10, docs/mimo.md): the sample QP over M_t nu moves
against a general QP solver (qpsolvers with Clarabel, through the oracle's sample_qp), whole
constrained runs against the oracle's (the block formulation with that solver at every sample), the
bounds held, nothing changed where they never bind, online() as run(), and the shapes refused by
name."""

import math
import warnings

import numpy as np
import pytest
from agree import assert_agree
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from test_constraints import chain
from wood_berry_box import wood_berry_bounds

import ipilc
from ipilc import _core, oracle

qpsolvers = pytest.importorskip("qpsolvers")
KEPT = {0: "all", 1: "no_increment", 2: "amplitude"}
WB = ipilc.wood_berry()


@pytest.fixture(autouse=True)
def _quiet_solvers():
    """qpsolvers warns that it converts dense matrices for Clarabel: not the test's concern."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Converted matrix", module="qpsolvers")
        yield


# ---------------------------------------------------------------- one sample's QP


def problem(r, Mt, nu):
    """A random sample problem of nu inputs (time-major), a coupling metric; each bound given at
    random, per input and sample, some tight enough to bind or conflict."""
    nv = Mt * nu
    A = r.normal(size=(nv, nv))
    W = A @ A.T + 0.05 * np.eye(nv)
    vstar, up, u_last = 2 * r.normal(size=nv), r.normal(size=nv), r.normal(size=nu)
    pick = lambda f: f() if r.random() < 0.6 else None  # noqa: E731
    bounds = dict(
        u_min=pick(lambda: -np.abs(r.normal(size=(Mt, nu))) - 0.1),
        u_max=pick(lambda: np.abs(r.normal(size=(Mt, nu))) + 0.1),
        du_max=pick(lambda: np.abs(r.normal(size=(Mt, nu)))),
        v_max=pick(lambda: 0.5 * np.abs(r.normal(size=(Mt, nu)))),
    )
    return W, vstar, up, u_last, bounds


def full(bounds, Mt, nu):
    fill = dict(u_min=-np.inf, u_max=np.inf, du_max=np.inf, v_max=np.inf)
    return {k: np.full((Mt, nu), fill[k]) if v is None else v for k, v in bounds.items()}


def core_qp(W, vstar, up, u_last, bounds, nu):
    given_ = {k: np.ravel(v) for k, v in bounds.items() if v is not None}  # time-major: (Mt, nu) rows
    return _core.sample_qp(W, vstar, up, u_last, _core.Constraints(**given_), nu)


@pytest.mark.slow
@settings(max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), Mt=st.integers(1, 4), nu=st.integers(2, 3))
@example(seed=1293, Mt=4, nu=3)  # Clarabel stalls at 1e-12 on these two: the oracle's retry at its defaults
@example(seed=123295, Mt=2, nu=3)
def test_the_sample_qp_is_the_general_solvers(seed, Mt, nu):
    W, vstar, up, u_last, bounds = problem(np.random.default_rng(seed), Mt, nu)
    b = full(bounds, Mt, nu)
    ups = up.reshape(Mt, nu)
    for i in range(nu):  # each input's chain away from every feasibility edge
        for kept in ("all", "no_increment", "amplitude"):
            margin = chain(ups[:, i], u_last[i], *(b[k][:, i] for k in ("u_min", "u_max", "du_max", "v_max")), kept)
            assume(abs(margin) > 1e-6)
    V, kept, iterations, solved, u0, _ = core_qp(W, vstar, up, u_last, bounds, nu)
    ref, ref_kept = oracle.sample_qp(W, vstar, up, u_last, **b, inputs=nu)
    assert solved and iterations <= 8 * Mt * nu + 8
    assert KEPT[kept] == ref_kept
    assert_agree(V, ref, 1e-8, "V")
    assert np.all(b["u_min"][0] <= u0) and np.all(u0 <= b["u_max"][0])  # the final clamp


def test_random_sample_qps_agree_with_the_general_solver():
    """The same comparison on a fixed set of problems, in the quick suite: the core's V is the
    solver's to 1e-8 and its relaxation the same, on problems that bind and some that relax."""
    r = np.random.default_rng(20261224)
    ran = relaxed = 0
    for trial in range(150):
        Mt, nu = 1 + trial % 4, 2 + trial % 2
        W, vstar, up, u_last, bounds = problem(r, Mt, nu)
        V, kept, iterations, solved, *_ = core_qp(W, vstar, up, u_last, bounds, nu)
        ref, ref_kept = oracle.sample_qp(W, vstar, up, u_last, **full(bounds, Mt, nu), inputs=nu)
        assert solved and KEPT[kept] == ref_kept
        assert_agree(V, ref, 1e-7, f"V of problem {trial}")
        ran += iterations > 0
        relaxed += kept != 0
    assert ran > 60 and relaxed > 10


def test_each_input_is_relaxed_alone():
    """Input 0's increment bound cannot hold (u(t,k-1) far from its rate's reach), input 1's can:
    only input 0 loses v_max, and input 1 keeps its own."""
    W = np.eye(2)  # one move of each input
    up, u_last = np.array([5.0, 0.2]), np.array([0.0, 0.0])
    c = _core.Constraints(du_max=np.array([1.0]), v_max=np.array([1.0]))
    V, kept, *_ = _core.sample_qp(W, np.array([1.0, 1.0]), up, u_last, c, 2)
    assert KEPT[kept] == "no_increment"
    assert abs(up[0] + V[0]) <= 1.0 + 1e-12  # the rate held, v_max dropped
    assert abs(V[1]) <= 1.0 + 1e-12 and abs(up[1] + V[1]) <= 1.0 + 1e-12  # both of input 1's held


# ---------------------------------------------------------------- closed loops


def wood_berry(constraints=None):
    return ipilc.IPILC(WB.model, **WB.tuning, constraints=constraints)


def test_bounds_that_never_bind_change_nothing():
    """Wide bounds on both inputs: the constrained step is the unconstrained one, bit for bit."""
    free = wood_berry().run(WB.task, 10, plant=WB.plant, lambda0=WB.lambda0)
    wide = ipilc.Constraints(u_min=-10.0, u_max=[10.0, 20.0], du_max=5.0, v_max=5.0)
    res = wood_berry(wide).run(WB.task, 10, plant=WB.plant, lambda0=WB.lambda0)
    assert np.array_equal(res.u, free.u) and np.array_equal(res.errors, free.errors)
    assert not res.relaxed.any()


def test_wood_berry_box_is_the_oracles_and_holds():
    """The research code's box on Wood-Berry: the core's run is the oracle's (a general QP solver
    at every sample) to 1e-10, no input ever leaves it, and E_p falls to the floor the box leaves
    (the points at t = 20 need more input than it allows)."""
    lo, hi = wood_berry_bounds()
    c = ipilc.Constraints(u_min=lo, u_max=hi)
    res = wood_berry(c).run(WB.task, 15, plant=WB.plant, lambda0=WB.lambda0)
    ref = oracle.IPILC(WB.model, **WB.tuning, constraints=c).run(WB.task, 3, plant=WB.plant, lambda0=WB.lambda0)
    assert_agree(res.u[:3], ref.u, 1e-10, "u")
    assert_agree(res.errors[:3], ref.errors, 1e-10, "E_p")
    assert np.all(res.u >= lo) and np.all(res.u <= hi)
    assert np.any(res.u == lo) or np.any(res.u == hi)
    free = wood_berry().run(WB.task, 15, plant=WB.plant, lambda0=WB.lambda0)
    assert res.errors[-1] < 0.5 * res.errors[0] and res.errors[-1] > 1e3 * free.errors[-1]
    assert not res.relaxed.any()  # amplitude bounds alone always admit a solution


def random_plant(r, ny, nu, n=2, m=2):
    """A random stable MIMO CARIMA model (diagonal A, full B) with every input reaching the outputs."""
    a = np.zeros((n, ny, ny))
    for j in range(ny):
        p1, p2 = r.uniform(0.3, 0.8, 2)
        a[0, j, j], a[1, j, j] = -(p1 + p2), p1 * p2
    b = r.normal(size=(m, ny, nu))
    return ipilc.Carima(a=a, b=b)


@pytest.mark.parametrize("seed", range(3))
def test_random_mimo_runs_are_the_oracles(seed):
    """A random 3x2 (and 2x3) with bounds per input and sample, rate and increment bounds, noise-free:
    the core's constrained run is the oracle's to 1e-9 over 4 batches, relaxed samples alike, and
    every kept bound holds."""
    r = np.random.default_rng(100 + seed)
    ny, nu = (3, 2) if seed != 1 else (2, 3)
    model = random_plant(r, ny, nu)
    T = 24
    times = [int(t) for t in sorted(r.choice(np.arange(4, T + 1), size=4, replace=False))]
    per_output = [times[:2], times[2:]] + [[] for _ in range(ny - 2)]  # an output may have no points
    task = ipilc.PointToPoint(per_output, [list(r.normal(size=len(t))) for t in per_output], T)
    free = ipilc.IPILC(model, N=6, M=2).run(task, 4)
    peak = np.abs(free.u).max(axis=(0, 1))  # per input
    u_max = np.outer(0.6 * peak, 1.0 + 0.2 * np.sin(np.arange(T)))  # (nu, T): per input and sample
    c = ipilc.Constraints(u_min=-u_max, u_max=u_max, du_max=0.5 * peak, v_max=2.0 * peak)
    res = ipilc.IPILC(model, N=6, M=2, constraints=c).run(task, 4)
    ref = oracle.IPILC(model, N=6, M=2, constraints=c).run(task, 4)
    assert_agree(res.u, ref.u, 1e-9, "u")
    assert_agree(res.errors, ref.errors, 1e-9, "E_p")
    assert np.array_equal(res.relaxed, ref.relaxed)
    bound = u_max.T  # (T, nu)
    assert np.all(np.abs(res.u) <= bound)
    assert np.any(np.abs(res.u) == bound)  # they bind
    assert not res.relaxed.any()  # so every kept bound is every bound
    step = np.abs(np.diff(res.u, axis=1, prepend=0.0))
    assert np.all(step <= 0.5 * peak * (1 + 1e-12))
    learnt = np.abs(np.diff(res.u, axis=0, prepend=0.0))  # |u(t,k) - u(t,k-1)|, u(.,0) = 0
    assert np.all(learnt <= 2.0 * peak * (1 + 1e-12))


def test_online_is_run_with_bounds():
    """online() with bounds, fed run()'s measurements, gives run()'s inputs and E_p bit for bit."""
    lo, hi = wood_berry_bounds()
    c = ipilc.Constraints(u_min=lo, u_max=hi, du_max=[0.05, 0.03])
    ctl = wood_berry(c)
    res = ctl.run(WB.task, 4, plant=WB.plant, lambda0=WB.lambda0)
    on = ctl.online(WB.task, lambda0=WB.lambda0)
    for k in range(4):
        on.begin_batch()
        for t in range(WB.task.T):
            assert np.array_equal(on.step(res.y[k, t]), res.u[k, t])
        assert on.end_batch(res.y[k, -1]) == res.errors[k]
        assert on.relaxed == res.relaxed[k]
    assert res.relaxed.sum() > 0  # from rest the rate cannot reach the box at t = 0


def test_float32_keeps_the_bounds():
    lo, hi = wood_berry_bounds()
    res = wood_berry(ipilc.Constraints(u_min=lo, u_max=hi)).run(
        WB.task, 5, plant=WB.plant, lambda0=WB.lambda0, dtype=np.float32
    )
    assert res.u.dtype == np.float32
    assert np.all(res.u >= lo.astype(np.float32)) and np.all(res.u <= hi.astype(np.float32))
    assert np.all(res.u.astype(float) >= lo - 1e-7) and np.all(res.u.astype(float) <= hi + 1e-7)


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "given_, match",
    [
        (dict(u_min=[-1.0, -1.0, -1.0]), r"u_min must be a scalar, one value per input \(shape \(2,\)\)"),
        (dict(u_max=np.ones((3, 60))), r"u_max must be a scalar, one value per input"),
        (dict(du_max=np.ones(60)), r"du_max must be a scalar, one value per input"),
    ],
)
def test_shapes_that_fit_no_input_layout_are_refused(given_, match):
    with pytest.raises(ValueError, match=match):
        wood_berry(ipilc.Constraints(**given_))


def test_a_per_input_and_sample_bound_of_another_T_is_refused():
    ctl = wood_berry(ipilc.Constraints(u_max=np.ones((2, 59))))
    with pytest.raises(ValueError, match=r"u_max must be .* \(shape \(2, 60\)\)"):
        ctl.run(WB.task, 2, plant=WB.plant)


def test_crossed_bounds_of_one_input_are_named():
    with pytest.raises(ValueError, match="u_min"):
        ipilc.Constraints(u_min=[0.0, 1.0], u_max=[1.0, 0.5])
    with pytest.raises(ValueError, match=r"first at sample t = 3"):
        u_max = np.ones((2, 60))
        u_max[1, 3] = -2.0
        wood_berry(ipilc.Constraints(u_min=-1.0, u_max=u_max)).run(WB.task, 1, plant=WB.plant)


def test_the_box_is_the_cores():
    """The box the tests use is the one the C++ side defines (detail/wood_berry.hpp, wood_berry_box)."""
    lo, hi = wood_berry_bounds()
    assert math.isclose(lo[0], 0.2944, abs_tol=5e-5) and math.isclose(hi[1], 0.1648, abs_tol=5e-5)


# ---------------------------------------------------------------- the constrained lifted baseline


def test_wood_berry_box_against_the_constrained_lifted_baseline():
    """The research code's comparison: on Wood-Berry with the box, ConstrainedNormOptimalP2P (one
    OSQP QP over the batch per iteration) reaches the least E_p the box allows on the column (a
    QP over the whole batch by Clarabel, written here) within 10 batches and keeps the box to
    OSQP's tolerance; IPILC keeps it exactly and ends 1.40 times above that floor (its sample QP
    looks N = 15 samples ahead and tracks the whole updating reference, not the points alone)."""
    from scipy.sparse import csc_matrix

    from ipilc import baselines

    lo, hi = wood_berry_bounds()
    c = ipilc.Constraints(u_min=lo, u_max=hi)
    T = WB.task.T
    times, outputs, values = WB.task.flat()
    Gp = baselines.point_rows(WB.plant, WB.task)  # the column's own rows: y_j(t_i) = G_p[i] . u
    x = qpsolvers.solve_qp(
        csc_matrix(Gp.T @ Gp + 1e-12 * np.eye(T * 2)), -Gp.T @ values, lb=np.tile(lo, T), ub=np.tile(hi, T),
        solver="clarabel", tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12,
    )  # fmt: skip
    floor = float(np.sum((values - Gp @ x) ** 2))  # 0.021368
    lifted = baselines.ConstrainedNormOptimalP2P(WB.model, c).run(WB.task, 30, plant=WB.plant)
    res = wood_berry(c).run(WB.task, 30, plant=WB.plant, lambda0=WB.lambda0)
    assert np.all(lifted.u >= lo - 1e-7) and np.all(lifted.u <= hi + 1e-7)
    assert np.all(lifted.errors >= floor * (1 - 1e-9))
    assert abs(lifted.errors[9] - floor) <= 1e-6 * floor and abs(lifted.errors[-1] - floor) <= 1e-9
    assert np.all(res.u >= lo) and np.all(res.u <= hi)
    assert 1.35 * floor < res.errors[-1] < 1.45 * floor


def test_a_bounded_run_restarts_from_its_state(tmp_path):
    """Result.state of a run with bounds per input, saved and loaded, continues it bit for bit; a
    design with other bounds refuses it (the limits belong to the state's identity)."""
    lo, hi = wood_berry_bounds()
    c = ipilc.Constraints(u_min=lo, u_max=hi, du_max=[0.05, 0.03])
    whole = wood_berry(c).run(WB.task, 8, plant=WB.plant, lambda0=WB.lambda0)
    first = wood_berry(c).run(WB.task, 5, plant=WB.plant, lambda0=WB.lambda0)
    first.state.save(tmp_path / "state.npz")
    state = ipilc.State.load(tmp_path / "state.npz")
    rest = wood_berry(c).run(WB.task, 3, plant=WB.plant, lambda0=WB.lambda0, state=state)
    assert np.array_equal(rest.u, whole.u[5:]) and np.array_equal(rest.errors, whole.errors[5:])
    other = wood_berry(ipilc.Constraints(u_min=lo, u_max=hi))
    with pytest.raises(ValueError, match="limits differ"):
        other.run(WB.task, 1, plant=WB.plant, lambda0=WB.lambda0, state=state)


def test_one_overflowing_input_makes_the_sample_fall_back():
    """An input whose step overflows makes the whole sample fall back, as a lost output does: every
    input keeps u(t,k-1), one fault, with bounds (that never bind) or without, the same inputs."""
    a = np.zeros((1, 2, 2))
    a[0, 0, 0] = a[0, 1, 1] = -0.5
    b = np.zeros((1, 2, 2))
    b[0, 0, 0], b[0, 1, 1] = 1e-3, 1.0  # input 0's gain small: its move overflows first
    model = ipilc.Carima(a=a, b=b)
    task = ipilc.PointToPoint([[3], [3]], [[1.0], [1.0]], 6)
    runs = []
    for c in (None, ipilc.Constraints(u_min=-1e300, u_max=1e300)):
        on = ipilc.IPILC(model, N=2, M=1, S=1e-6, constraints=c).online(task, reference="fixed")
        on.begin_batch()
        us = [on.step(np.array([4e152 if t == 1 else 0.0, 0.0])) for t in range(6)]
        runs.append((np.array(us), on.faults))
    (free, faults_free), (bounded, faults_bounded) = runs
    assert np.array_equal(free, bounded) and faults_free == faults_bounded == 1
    assert np.array_equal(free[1], [0.0, 0.0])  # both inputs: u(1,0) = 0, though input 1's move was finite


def test_arrays_has_the_constructors_layout():
    """Constraints.arrays(T, nu) gives (nu, T) arrays, as the constructor takes them: a round trip
    is the identity, also where T == nu."""
    u_min = np.array([[0.0, 0.2], [0.1, 0.3]])  # (nu, T) = (2, 2)
    c = ipilc.Constraints(u_min=u_min, u_max=1.0)
    got = c.arrays(2, 2)
    assert np.array_equal(got["u_min"], u_min) and np.array_equal(got["u_max"], np.ones((2, 2)))
    again = ipilc.Constraints(u_min=got["u_min"], u_max=got["u_max"]).arrays(2, 2)
    assert np.array_equal(again["u_min"], u_min)
