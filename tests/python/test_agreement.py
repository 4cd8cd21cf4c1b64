"""The C++ core (ipilc.IPILC) against the NumPy oracle (ipilc.oracle.IPILC) to 1e-9."""

import numpy as np
import pytest
from agree import assert_agree
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ipilc
from ipilc import oracle


def compare(model, task, tuning, iterations, on_divergence="warn", **kw):
    res = ipilc.IPILC(model, **tuning).run(task, iterations, on_divergence=on_divergence, **kw)
    ref = oracle.IPILC(model, **tuning).run(task, iterations, **kw)
    for field in ("u", "y", "reference", "errors"):
        assert_agree(getattr(res, field), getattr(ref, field), 1e-9, field)
    assert not res.faults.any()
    return res, ref


@pytest.mark.parametrize("name", ["unstable", "stable"])
@pytest.mark.parametrize("reference", ["updating", "fixed"])
@pytest.mark.parametrize("initial_reference", ["smooth", "linear", "zero"])
def test_paper_cases(name, reference, initial_reference):
    case = ipilc.paper_case(name)
    res, _ = compare(
        case.model,
        case.task,
        case.tuning,
        30,
        reference=reference,
        lambda0=case.lambda0,
        initial_reference=initial_reference,
    )
    assert res.errors[-1] < 1e-3 * res.errors[0]  # it learns


def test_with_disturbance_array():
    case = ipilc.paper_case("stable")
    w = np.random.default_rng(1).normal(0, 0.05, (12, case.task.T + 1))
    res, _ = compare(case.model, case.task, case.tuning, 12, disturbance=w)
    clean = ipilc.IPILC(case.model, **case.tuning).run(case.task, 12)
    assert np.abs(res.y - clean.y).max() > 1e-3  # the disturbance reached the output


def test_with_mismatched_plant():
    case = ipilc.paper_case("stable")
    plant = ipilc.Carima([-1.45, 0.68, 0.01], [1.1, 0.45])  # other order, poles and gain
    res, _ = compare(case.model, case.task, case.tuning, 15, plant=plant)
    assert res.errors[-1] < 1e-8 * res.errors[0]  # learning absorbs the mismatch


@pytest.mark.filterwarnings(
    "ignore::ipilc.DivergenceWarning"
)  # a wrong model diverges on purpose (test_divergence.py tests the warning)
def test_with_unmodelled_dead_time():
    # One sample of dead time the model does not know: the same numbers in both, and it diverges
    # (reported, not hidden: ILC needs the model's delay right).
    case = ipilc.paper_case("stable")
    plant = ipilc.Carima([-1.45, 0.68], [0.0, 1.0, 0.5])
    res, _ = compare(case.model, case.task, case.tuning, 6, plant=plant)
    assert res.errors[-1] > 1e3


def test_array_initial_reference_has_targets_pinned():
    case = ipilc.paper_case("stable")
    r0 = np.sin(np.arange(case.task.T + 1) / 7.0)
    res, _ = compare(case.model, case.task, case.tuning, 3, initial_reference=r0)
    mask = np.ones(case.task.T + 1, bool)
    mask[case.task.times] = False
    np.testing.assert_array_equal(res.reference[0][mask], r0[mask])
    np.testing.assert_array_equal(res.reference[:, case.task.times], np.tile(case.task.values, (3, 1)))


@st.composite
def problems(draw):
    n = draw(st.integers(1, 4))
    # Poles: stable (inside 0.95) or with one unstable real pole up to 1.6.
    radii = draw(st.lists(st.floats(0.0, 0.95), min_size=n, max_size=n))
    signs = draw(st.lists(st.sampled_from([-1.0, 1.0]), min_size=n, max_size=n))
    poles = np.array(radii) * np.array(signs)
    if draw(st.booleans()):
        poles[0] = draw(st.sampled_from([-1.0, 1.0])) * draw(st.floats(1.05, 1.6))
    a = np.poly(poles)[1:]
    if not np.any(a):
        a = np.array([0.0])
    dead = draw(st.integers(0, 2))
    bm = draw(st.lists(st.floats(-2.0, 2.0), min_size=1, max_size=4))
    b0 = draw(st.floats(0.2, 2.0)) * draw(st.sampled_from([-1.0, 1.0]))
    b = np.r_[np.zeros(dead), b0, bm[1:]]
    T = draw(st.integers(6, 40))
    s = draw(st.integers(1, min(4, T)))
    s = min(s, T - dead)
    times = sorted(draw(st.lists(st.integers(dead + 1, T), min_size=s, max_size=s, unique=True)))
    values = draw(st.lists(st.floats(-10, 10), min_size=s, max_size=s))
    N = draw(st.integers(dead + 1, 6))  # N <= dead time is refused (no input in the horizon)
    M = draw(st.integers(1, N))

    def weight(size, scalar):
        if draw(st.booleans()):
            return scalar
        L = np.array(draw(st.lists(st.floats(-1, 1), min_size=size * size, max_size=size * size))).reshape(size, size)
        return L @ L.T + scalar * np.eye(size)

    Q = weight(N, draw(st.floats(0.5, 10)))
    S = weight(M, draw(st.floats(0.1, 5)))
    kw = dict(
        reference=draw(st.sampled_from(["updating", "fixed"])),
        initial_reference=draw(st.sampled_from(["smooth", "linear", "zero"])),
    )
    if kw["reference"] == "updating":  # the fixed reference refuses a lambda0 it would ignore
        kw["lambda0"] = draw(st.floats(-1.9, -0.1))
    return ipilc.Carima(a, b), ipilc.PointToPoint(times, values, T), dict(N=N, M=M, Q=Q, S=S), kw


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems(), st.integers(1, 4))
def test_randomized_models(problem, iterations):
    """The core against the oracle whatever a random design does: one that diverges agrees too (the
    guard's and the supervisor's warnings are test_supervisor's)."""
    model, task, tuning, kw = problem
    compare(model, task, tuning, iterations, on_divergence="ignore", **kw)


def test_keep_last_keeps_the_last_iteration_only():
    case = ipilc.paper_case("unstable")
    ctl = ipilc.IPILC(case.model, **case.tuning)
    full = ctl.run(case.task, 10)
    last = ctl.run(case.task, 10, keep="last")
    np.testing.assert_array_equal(last.errors, full.errors)
    assert last.y.shape == (1, case.task.T + 1) and last.u.shape == (1, case.task.T)
    np.testing.assert_array_equal(last.y[0], full.y[-1])
    np.testing.assert_array_equal(last.u[0], full.u[-1])
    np.testing.assert_array_equal(last.reference[0], full.reference[-1])


def test_markov_parameters():
    # B/A = (q^-1 + 0.5 q^-2) / (1 - 1.5 q^-1 + 0.7 q^-2): g1 = 1, g2 = 0.5 + 1.5 = 2, g3 = 1.5*2 - 0.7 = 2.3
    np.testing.assert_allclose(ipilc.Carima([-1.5, 0.7], [1.0, 0.5]).markov(3), [1.0, 2.0, 2.3])


def test_fixed_size_dispatch_matches_dynamic():
    # The bindings run the paper's sizes through the fixed <2,2,4,3> instantiation; a model padded
    # with a zero coefficient (n = 3) takes the Eigen::Dynamic one. Same numbers.
    case = ipilc.paper_case("unstable")
    fixed = ipilc.IPILC(case.model, **case.tuning).run(case.task, 20)
    padded = ipilc.Carima(np.r_[case.model.a, 0.0], case.model.b)
    dynamic = ipilc.IPILC(padded, **case.tuning).run(case.task, 20, plant=case.model)
    for field in ("u", "y", "reference", "errors"):
        assert_agree(getattr(fixed, field), getattr(dynamic, field), 1e-12, field)


@pytest.mark.parametrize("T", [1, 2, 3, 5])
def test_paper_sizes_with_a_batch_shorter_than_the_horizon(T):
    """The fixed-size <2,2,4,3> path with T < N = 4: gains only up to T, horizons N_t = min(N, T - t)."""
    case = ipilc.paper_case("stable")
    task = ipilc.PointToPoint([T], [1.5], T)
    res = ipilc.IPILC(case.model, **case.tuning).run(task, 6)
    ref = oracle.IPILC(case.model, **case.tuning).run(task, 6)
    for field in ("errors", "y", "u", "reference"):
        assert_agree(getattr(res, field), getattr(ref, field), what=field)
    assert res.errors[-1] < 1e-6 * res.errors[0]
