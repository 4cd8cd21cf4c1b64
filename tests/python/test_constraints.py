"""Actuator limits (conventions §10): the core's sample QP against a general solver, closed loops
against the oracle, bounds that always hold, the applied input learnt from, and bad input."""

import math
import warnings

import numpy as np
import pytest
from agree import assert_agree
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

import ipilc
from ipilc import IPILC, Actuator, Carima, Constraints, PointToPoint, _core, oracle
from ipilc.oracle import sample_qp

qpsolvers = pytest.importorskip("qpsolvers")
KEPT = {0: "all", 1: "no_increment", 2: "amplitude"}


@pytest.fixture(autouse=True)
def _quiet_solvers():
    """qpsolvers warns that it converts dense matrices for Clarabel: not the test's concern."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Converted matrix", module="qpsolvers")
        yield


# ---------------------------------------------------------------- one sample's QP


def chain(up, u_last, u_min, u_max, du_max, v_max, kept):
    """The narrowest link of the chain of reachable inputs (> 0: feasible with that margin), written
    here for the test from the bounds' definition, to keep problems away from the feasibility edge."""
    lo, hi, margin = u_last, u_last, math.inf
    for j in range(up.size):
        a, b = u_min[j], u_max[j]
        if kept == "all":
            a, b = max(a, up[j] - v_max[j]), min(b, up[j] + v_max[j])
        if kept != "amplitude":
            a, b = max(a, lo - du_max[j]), min(b, hi + du_max[j])
        margin = min(margin, b - a)
        lo, hi = a, b
    return margin


def problem(rng_or_draw, M):
    """A random sample problem; each bound given at random, some tight enough to bind or conflict."""
    r = rng_or_draw
    A = r.normal(size=(M, M))
    W = A @ A.T + 0.05 * np.eye(M)
    vstar = 2 * r.normal(size=M)
    up = r.normal(size=M)
    u_last = float(r.normal())
    pick = lambda f: f() if r.random() < 0.6 else None  # noqa: E731
    return (
        W,
        vstar,
        up,
        u_last,
        dict(
            u_min=pick(lambda: -np.abs(r.normal(size=M)) - 0.1),
            u_max=pick(lambda: np.abs(r.normal(size=M)) + 0.1),
            du_max=pick(lambda: np.abs(r.normal(size=M))),
            v_max=pick(lambda: 0.5 * np.abs(r.normal(size=M))),
        ),
    )


def full(bounds, M):
    fill = dict(u_min=-np.inf, u_max=np.inf, du_max=np.inf, v_max=np.inf)
    return {k: np.full(M, fill[k]) if v is None else v for k, v in bounds.items()}


def active(W, V, up, u_last, b, tol):
    """The bounds at equality at V (a set of names), from the definition."""
    u = up + V
    prev = np.r_[u_last, u[:-1]]
    out = set()
    for j in range(V.size):
        for name, gap in (
            ("u_min", u[j] - b["u_min"][j]),
            ("u_max", b["u_max"][j] - u[j]),
            ("du-", (u[j] - prev[j]) + b["du_max"][j]),
            ("du+", b["du_max"][j] - (u[j] - prev[j])),
            ("v-", V[j] + b["v_max"][j]),
            ("v+", b["v_max"][j] - V[j]),
        ):
            if abs(gap) <= tol:
                out.add((name, j))
    return out


@pytest.mark.slow
@settings(max_examples=2500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), M=st.integers(1, 6))
def test_the_sample_qp_is_the_general_solvers(seed, M):
    W, vstar, up, u_last, bounds = problem(np.random.default_rng(seed), M)
    b = full(bounds, M)
    for kept in ("all", "no_increment", "amplitude"):  # away from every feasibility edge
        assume(abs(chain(up, u_last, b["u_min"], b["u_max"], b["du_max"], b["v_max"], kept)) > 1e-6)
    V, kept, iterations, solved, u0, _ = _core.sample_qp(W, vstar, up, u_last, _core.Constraints(**bounds))
    ref, ref_kept = sample_qp(W, vstar, up, u_last, **b)
    assert solved and iterations <= 8 * M + 8
    assert KEPT[kept] == ref_kept
    assert_agree(V, ref, 1e-8, "V")
    # The same active set where it is unique: bounds clearly at equality or clearly not, in both.
    tight, loose = active(W, V, up, u_last, b, 1e-9), active(W, V, up, u_last, b, 1e-6)
    if tight == loose:
        assert active(W, ref, up, u_last, b, 1e-9) == tight
    # The applied input is inside sample 0's kept bounds exactly (the final clamp).
    assert b["u_min"][0] <= u0 <= b["u_max"][0]


def test_the_relaxation_order_is_increment_then_rate():
    W, vstar, up = np.eye(2), np.array([1.0, 1.0]), np.array([5.0, 5.0])
    # u(t,k-1) = 5 far from u(t-1,k) = 0: |u - 0| <= 1 and |u - 5| <= 1 conflict -> v_max goes first.
    V, kept, *_ = _core.sample_qp(
        W, vstar, up, 0.0, _core.Constraints(du_max=np.array([1.0, 1.0]), v_max=np.array([1.0, 1.0]))
    )
    assert KEPT[kept] == "no_increment" and abs(up[0] + V[0]) <= 1.0 + 1e-12
    # u_min at t+1 out of the rate's reach from u_max at t: the rate bound goes too, amplitude stays.
    V, kept, *_ = _core.sample_qp(
        W,
        vstar,
        up,
        0.0,
        _core.Constraints(u_min=np.array([-1.0, 3.0]), u_max=np.array([0.5, 4.0]), du_max=np.array([1.0, 1.0])),
    )
    assert KEPT[kept] == "amplitude"
    assert -1.0 <= up[0] + V[0] <= 0.5 and 3.0 - 1e-12 <= up[1] + V[1] <= 4.0 + 1e-12
    assert (
        sample_qp(
            W, vstar, up, 0.0, np.array([-1.0, 3.0]), np.array([0.5, 4.0]), np.array([1.0, 1.0]), np.full(2, np.inf)
        )[1]
        == "amplitude"
    )


def test_inactive_bounds_return_the_unconstrained_optimum_untouched():
    W, vstar = np.array([[2.0, 0.3], [0.3, 1.0]]), np.array([0.1, -0.2])
    V, kept, iterations, solved, *_ = _core.sample_qp(
        W, vstar, np.zeros(2), 0.0, _core.Constraints(u_min=-1.0 * np.ones(1), u_max=np.ones(1))
    )
    assert iterations == 0 and np.array_equal(V, vstar)


# ---------------------------------------------------------------- closed loops against the oracle


def peak(case) -> float:
    return float(np.abs(IPILC(case.model, **case.tuning).run(case.task, 10, lambda0=case.lambda0).u).max())


def bounds_for(case, kind: str, per_sample: bool) -> Constraints:
    """Bounds that bind on the paper's cases (60 % of the unconstrained peak |u|); per_sample: the
    same shaped over t. The unstable case keeps 90 %: at 60 % its plant saturates hard, V* reaches
    1e5 against moves of 10, and the open-loop growth 2^(t/2) amplifies rounding, so that two
    correct solvers agree only to about 3e-5 there (the problem's conditioning, not an error)."""
    p, T = peak(case), case.task.T
    shape = 1 + 0.25 * np.sin(np.arange(T) / 7.0) if per_sample else 1.0
    unstable = case.name == "unstable"
    amp = (0.9 if unstable else 0.6) * p * shape
    rate = 0.15 * p * shape
    inc = (0.5 if unstable else 0.05) * p * shape
    given = dict(
        amplitude=dict(u_min=-amp, u_max=amp),
        rate=dict(du_max=rate),
        increment=dict(v_max=inc),
        together=dict(u_min=-amp, u_max=amp, du_max=2 * rate, v_max=2 * inc),
    )[kind]
    return Constraints(**given)


def assert_inside(u, c: Constraints, tol=1e-12, u_prev=None):
    """Every applied input of every batch within its bounds (relative to the bound's size)."""
    b = c.arrays(u.shape[1])
    scale = tol * (1 + np.abs(u).max())
    assert np.all(u >= b["u_min"] - scale) and np.all(u <= b["u_max"] + scale)
    rate = np.diff(np.c_[np.zeros(u.shape[0]), u], axis=1)
    assert np.all(np.abs(rate) <= b["du_max"] + scale)
    if u_prev is not None:
        assert np.all(np.abs(u - u_prev) <= b["v_max"] + scale)


def test_bounds_that_can_be_met_are_met():
    """A rate bound and an increment bound that hold together (u(., k-1) itself meets both) are never
    relaxed: where the previous sample's QP left u(t-1, k) a few ulps past the edge it could reach,
    the chain of the next sample is empty by about 1e-17, which is its own rounding (conventions
    §10), not a conflict. The two cases of an attack on the constrained step: a 4-sample batch whose
    sample 2 is pinned (v_max = 0), and firmware_sim's scalar bounds that broke v_max by 23 times."""
    inf = np.inf
    c = Constraints(du_max=0.1, v_max=[inf, inf, 0.0, inf])
    res = IPILC(Carima([-0.5], [1.0]), N=3, M=3, constraints=c).run(PointToPoint([4], [5.0], T=4), 1)
    assert res.relaxed.sum() == 0
    assert_inside(res.u, c, tol=1e-15, u_prev=np.zeros((1, 4)))
    model = Carima([-1.2309135041537194], [1.0, -1.2435681814269084, 0.030351298735721476])
    c = Constraints(du_max=0.10106540546218387, v_max=0.009150254690831968)
    ctl = IPILC(model, N=4, M=4, Q=144.0496188929749, S=0.04302502386879618, constraints=c)
    res = ctl.run(PointToPoint([7], [-15.731582686452949], T=7), 15)
    assert res.relaxed.sum() == 0
    assert_inside(res.u, c, tol=1e-15, u_prev=np.r_[np.zeros((1, 7)), res.u[:-1]])


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1))
@example(seed=2257)  # u(4, 6) put past sample 4's B_0 by 4e-17 where its first link crossed B_0 by rounding
def test_rate_and_increment_bounds_that_hold_together_are_never_relaxed(seed):
    """Rate and increment bounds alone, per sample, on random plants and tunings whose horizons cover
    the batch (N = M = T: each sample's QP sees every later bound, so no conflict hides beyond it):
    from rest, and then batch after batch, u(., k-1) meets both (it met the rate bound last batch),
    so nothing may be relaxed and every bound holds to rounding, in every batch."""
    rng = np.random.default_rng(seed)
    T = int(rng.integers(4, 12))
    model = Carima(rng.uniform(-0.9, 0.9, int(rng.integers(1, 3))), rng.uniform(0.2, 2.0, int(rng.integers(1, 3))))
    N = M = T
    du = rng.uniform(0.01, 1.0, T)
    vm = np.where(rng.random(T) < 0.2, 0.0, rng.uniform(0.0, 0.5, T))
    c = Constraints(du_max=du, v_max=vm)
    ctl = IPILC(model, N=N, M=M, Q=float(10 ** rng.uniform(-1, 3)), S=float(10 ** rng.uniform(-3, 1)), constraints=c)
    times = np.unique(rng.integers(1, T + 1, 2))
    res = ctl.run(PointToPoint(times, rng.uniform(-5, 5, len(times)), T=T), 6, on_divergence="ignore")
    assert res.relaxed.sum() == 0
    assert_inside(res.u, c, tol=1e-14, u_prev=np.r_[np.zeros((1, T)), res.u[:-1]])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["stable", "unstable"])
@pytest.mark.parametrize("kind", ["amplitude", "rate", "increment", "together"])
@pytest.mark.parametrize("per_sample", [False, True], ids=["scalar", "per-sample"])
@pytest.mark.parametrize("reference", ["updating", "fixed"])
def test_constrained_loops_agree_with_the_oracle(name, kind, per_sample, reference):
    case = ipilc.paper_case(name)
    c = bounds_for(case, kind, per_sample)
    args = dict(iterations=5, reference=reference, lambda0=case.lambda0)
    res = IPILC(case.model, **case.tuning, constraints=c).run(case.task, **args)
    ref = oracle.IPILC(case.model, **case.tuning, constraints=c).run(case.task, **args)
    for what in ("u", "y", "reference"):
        assert_agree(getattr(res, what), getattr(ref, what), 1e-7, what)
    assert_agree(res.errors, ref.errors, 1e-7, "E_p")
    assert np.array_equal(res.relaxed, ref.relaxed)
    assert res.faults.sum() == 0  # every QP finished (the edge of the bounds included)
    assert_inside(res.u, c, u_prev=np.r_[np.zeros((1, case.task.T)), res.u[:-1]])
    assert not np.allclose(res.u, IPILC(case.model, **case.tuning).run(case.task, **args).u), "the bounds bind"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["stable", "unstable"])
def test_float32_constrained_loops_are_within_1e_4_of_scale(name):
    case = ipilc.paper_case(name)
    c = bounds_for(case, "together", True)
    args = dict(iterations=5, lambda0=case.lambda0)
    res = IPILC(case.model, **case.tuning, constraints=c).run(case.task, dtype=np.float32, **args)
    ref = oracle.IPILC(case.model, **case.tuning, constraints=c).run(case.task, **args)
    for what in ("u", "y"):
        a, b = getattr(res, what), getattr(ref, what)
        assert np.abs(a - b).max() <= 1e-4 * np.abs(b).max(), what
    assert_inside(res.u.astype(float), c, tol=1e-6)
    assert res.faults.sum() == 0


def test_float32_bounds_are_rounded_inward():
    """In single precision each bound is rounded inward: u_max = 0.1 (no float32 holds it) becomes
    0.099999994, not 0.10000000149 (the nearest), so that the applied input keeps the bound as given;
    an input pinned at 0.1 (u_min = u_max) has no float32 value and is a ValueError, not a silent
    0.10000000149."""
    case = ipilc.paper_case("stable")
    c = Constraints(u_min=-0.1, u_max=0.1, du_max=0.05)
    res = IPILC(case.model, **case.tuning, constraints=c).run(case.task, 5, lambda0=case.lambda0, dtype=np.float32)
    u = res.u.astype(np.float64)
    assert u.max() <= 0.1 and u.min() >= -0.1
    assert u.max() == float(np.nextafter(np.float32(0.1), np.float32(0)))  # the bound binds, at its inner float
    du = np.diff(np.c_[np.zeros(len(u)), u], axis=1)
    assert np.abs(du).max() <= 0.05 + 2 * float(np.spacing(np.float32(0.1)))  # differences of float32 inputs
    pinned = Constraints(u_min=0.1, u_max=0.1)
    IPILC(case.model, **case.tuning, constraints=pinned).run(case.task, 1, lambda0=case.lambda0)  # double: fine
    with pytest.raises(ValueError, match="admit no input in single precision"):
        IPILC(case.model, **case.tuning, constraints=pinned).run(case.task, 1, lambda0=case.lambda0, dtype=np.float32)


def test_bounds_never_active_are_the_unconstrained_step_bit_for_bit():
    case = ipilc.paper_case("stable")
    loose = Constraints(u_min=-1e6, u_max=1e6, du_max=1e6, v_max=1e6)
    for dtype in (np.float64, np.float32):
        a = IPILC(case.model, **case.tuning).run(case.task, 20, lambda0=case.lambda0, dtype=dtype)
        b = IPILC(case.model, **case.tuning, constraints=loose).run(case.task, 20, lambda0=case.lambda0, dtype=dtype)
        assert np.array_equal(a.u, b.u) and np.array_equal(a.errors, b.errors)
    dyn = dict(N=6, M=2, Q=3.0, S=1.0)  # the dynamic-size instantiation
    a = IPILC(case.model, **dyn).run(case.task, 20, lambda0=case.lambda0)
    b = IPILC(case.model, **dyn, constraints=loose).run(case.task, 20, lambda0=case.lambda0)
    assert np.array_equal(a.u, b.u) and np.array_equal(a.errors, b.errors)


def test_a_conflicting_start_is_relaxed_counted_and_agrees():
    """A recorded batch far outside the increment bound's reach: v_max is relaxed at those samples."""
    case = ipilc.paper_case("stable")
    T = case.task.T
    u0, y0 = np.full(T, 0.5), np.zeros(T + 1)
    c = Constraints(u_min=-0.6, u_max=0.6, du_max=0.05, v_max=0.01)
    args = dict(iterations=3, lambda0=case.lambda0, initial_batch=(u0, y0))
    res = IPILC(case.model, **case.tuning, constraints=c).run(case.task, **args)
    ref = oracle.IPILC(case.model, **case.tuning, constraints=c).run(case.task, **args)
    assert res.relaxed[0] > 0 and np.array_equal(res.relaxed, ref.relaxed)
    assert_agree(res.u, ref.u, 1e-7, "u")
    assert_inside(res.u, Constraints(u_min=-0.6, u_max=0.6))


def test_a_lost_measurement_falls_back_inside_the_bounds():
    case = ipilc.paper_case("stable")
    c = Constraints(u_min=-0.5, u_max=0.5, du_max=0.1)
    online = IPILC(case.model, **case.tuning, constraints=c).online(
        case.task, lambda0=case.lambda0, initial_batch=(np.full(case.task.T, 2.0), np.zeros(case.task.T + 1))
    )
    online.begin_batch()
    us = [online.step(math.nan) for _ in range(case.task.T)]  # every sample lost: u(t,k-1) = 2 moved in
    assert online.faults == case.task.T
    assert max(us) <= 0.5 and np.allclose(us[:5], [0.1, 0.2, 0.3, 0.4, 0.5])


# ---------------------------------------------------------------- the applied input (anti-windup)


@pytest.mark.parametrize("feedback", [True, False])
@pytest.mark.parametrize("reference", ["updating", "fixed"])
def test_a_simulated_actuator_agrees_with_the_oracle(feedback, reference):
    case = ipilc.paper_case("stable")
    act = Actuator(u_min=-0.8, u_max=0.8, du_max=0.3, feedback=feedback)
    args = dict(iterations=6, reference=reference, lambda0=case.lambda0, actuator=act)
    res = IPILC(case.model, **case.tuning).run(case.task, **args)
    ref = oracle.IPILC(case.model, **case.tuning).run(case.task, **args)
    assert_agree(res.u, ref.u, 1e-9, "applied u")
    assert_agree(res.y, ref.y, 1e-9, "y")
    assert_agree(res.errors, ref.errors, 1e-9, "E_p")
    assert_inside(res.u, Constraints(u_min=-0.8, u_max=0.8, du_max=0.3))
    if feedback:
        assert res.u_commanded is None
    else:
        assert_agree(res.u_commanded, ref.u_commanded, 1e-9, "commanded u")
        assert np.abs(res.u_commanded).max() > 0.8  # the command left the actuator's range


def test_online_applied_is_the_actuator_feedback_of_run():
    """A hand loop that clips the command and reports it (Online.applied) is run(actuator=...)."""
    case = ipilc.paper_case("stable")
    ctl = IPILC(case.model, **case.tuning)
    act = Actuator(u_min=-0.7, u_max=0.7, du_max=0.25)
    res = ctl.run(case.task, 4, lambda0=case.lambda0, actuator=act)
    online = ctl.online(case.task, lambda0=case.lambda0)
    a, b = case.model.a, case.model.b
    for k in range(4):
        online.begin_batch()
        y, u = np.zeros(case.task.T + 1), np.zeros(case.task.T)
        last = 0.0
        for t in range(case.task.T + 1):
            y[t] = -sum(a[i] * y[t - 1 - i] for i in range(a.size) if t - 1 - i >= 0) + sum(
                b[j] * u[t - 1 - j] for j in range(b.size) if t - 1 - j >= 0
            )
            if t == case.task.T:
                assert online.end_batch(y[t]) == pytest.approx(res.errors[k], rel=1e-12)
                break
            cmd = online.step(y[t])
            u[t] = last = float(np.clip(np.clip(cmd, last - 0.25, last + 0.25), -0.7, 0.7))
            online.applied(u[t])
        assert_agree(online.u, res.u[k], 1e-12, "memory = applied")


def test_learning_from_the_command_winds_up_and_from_the_applied_input_does_not():
    """The issue's user: a saturating actuator the controller does not know, 150 batches."""
    case = ipilc.paper_case("stable")
    ctl = IPILC(case.model, **case.tuning)
    runs = {
        fb: ctl.run(
            case.task,
            150,
            reference="fixed",
            lambda0=case.lambda0,
            on_divergence="ignore",
            actuator=Actuator(u_min=-0.76, u_max=0.76, feedback=fb),
        )
        for fb in (True, False)
    }
    assert np.abs(runs[True].state.u).max() <= 0.76  # the memory holds what was applied
    assert np.abs(runs[False].u_commanded[-1]).max() > 10 * 0.76  # the commands wind up
    assert runs[True].errors[-1] < runs[False].errors[-1]


def test_applied_is_checked():
    case = ipilc.paper_case("stable")
    online = IPILC(case.model, **case.tuning).online(case.task, lambda0=case.lambda0)
    with pytest.raises(RuntimeError, match="after step"):
        online.applied(0.0)
    online.begin_batch()
    with pytest.raises(RuntimeError, match="after step"):
        online.applied(0.0)
    online.step(0.0)
    with pytest.raises(ValueError, match="finite"):
        online.applied(math.inf)
    with pytest.raises(TypeError):
        online.applied("1")  # type: ignore[arg-type]


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "given, name",
    [
        (dict(u_min=1.0, u_max=0.0), "u_min"),
        (dict(u_min=np.r_[0.0, 2.0], u_max=np.r_[1.0, 1.0]), "u_min"),
        (dict(u_max=math.nan), "u_min and u_max"),
        (dict(u_min=math.inf), "u_min"),
        (dict(du_max=-1.0), "du_max"),
        (dict(du_max=math.nan), "du_max"),
        (dict(v_max=np.r_[1.0, -0.1]), "v_max"),
        (dict(v_max=math.nan), "v_max"),
        (dict(u_max=[[[1.0]]]), "u_max"),
    ],
)
def test_bad_bounds_raise_naming_the_bound(given, name):
    with pytest.raises(ValueError, match=name):
        Constraints(**given)


def test_a_bound_of_the_wrong_length_is_found_at_setup():
    case = ipilc.paper_case("stable")
    ctl = IPILC(case.model, **case.tuning, constraints=Constraints(du_max=np.ones(case.task.T - 1)))
    with pytest.raises(ValueError, match=r"du_max must be a scalar or have T = 100 values"):
        ctl.run(case.task, 1)
    with pytest.raises(ValueError, match="du_max"):
        ctl.online(case.task)
    with pytest.raises(ValueError, match="u_max"):  # mixed lengths: found against T, naming the bound
        IPILC(case.model, constraints=Constraints(u_min=np.zeros(100), u_max=np.ones(7))).run(case.task, 1)
    with pytest.raises(TypeError, match="Constraints"):
        IPILC(case.model, constraints=dict(u_max=1.0))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="real number"):
        Constraints(u_max="1")


@pytest.mark.parametrize("given", [dict(u_min=1.0, u_max=0.0), dict(du_max=-1.0), dict(u_max=math.nan)])
def test_a_bad_actuator_raises(given):
    with pytest.raises(ValueError, match="actuator"):
        Actuator(**given)


def test_repr_shows_the_bounds_given():
    c = Constraints(u_min=0.0, u_max=np.ones(3))
    assert repr(c) == "Constraints(u_min=0, u_max=<3 values>)"
    assert "constraints=Constraints(u_min=0" in repr(IPILC(ipilc.Carima([-0.5], [1.0]), N=2, M=1, constraints=c))
