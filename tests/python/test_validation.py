"""Bad input: one table of cases run against Python, the private `_core` and firmware_sim, each of
which must refuse it with the core's own message (the core is the one owner of the rules); then
the Python-only checks (types are TypeErrors, shapes ValueErrors) and the reliability findings."""

import dataclasses
import math
import subprocess
import threading

import numpy as np
import pytest

import ipilc
from ipilc import _core, oracle

S = _core.Status
MODEL = ipilc.Carima([-1.5, 0.7], [1.0, 0.5])
TASK = ipilc.PointToPoint([32, 40, 65, 92], [6, 8, -5, 9], T=100)
BASE = dict(
    a=[0.5],
    b=[1.0],
    times=[3],
    values=[1.0],
    T=5,
    N=2,
    M=1,
    Q=1.0,
    S=1.0,
    gamma=1.0,
    reference="updating",
    lambda0=-0.5,
    float32=False,
    u_min=None,
    u_max=None,
    du_max=None,
    v_max=None,
)
BOUNDS = ("u_min", "u_max", "du_max", "v_max")

# Each case: what differs from BASE, and the Status the core gives. Scalar Q and S (multiples of the
# identity), so that firmware_sim's flags can say every case too.
TABLE = [
    ("b all zero", dict(b=[0.0, 0.0]), S.b_all_zero),
    ("a not finite", dict(a=[0.5, math.nan]), S.a_not_finite),
    ("b not finite", dict(b=[math.inf]), S.b_not_finite),
    ("N = 0", dict(N=0), S.horizon),
    ("M > N", dict(N=2, M=3), S.horizon),
    ("N > 1000", dict(N=1001), S.horizon),
    ("M > 100", dict(T=300, N=200, M=101), S.horizon),
    ("Q negative", dict(Q=-1.0), S.q_not_spd),
    ("Q not finite", dict(Q=math.inf), S.q_not_spd),
    ("S zero", dict(S=0.0), S.s_not_spd),
    ("N within the delay", dict(b=[0.0, 0.0, 1.0], N=2), S.delay),
    ("Q = 1e300, b = 1e5", dict(b=[1e5], Q=1e300), S.gains_overflow),
    ("unstable, N = 400", dict(a=[2.0, 2.0], b=[1.0, 0.5], T=500, N=400, M=3, Q=5.0), S.gains_singular),
    ("T = 0", dict(T=0), S.task_length),
    ("times not increasing", dict(times=[3, 2], values=[1.0, 1.0]), S.times),
    ("time 0", dict(times=[0]), S.times),
    ("time past T", dict(times=[6]), S.times),
    ("target not finite", dict(values=[math.nan]), S.targets),
    ("target overflows E_p", dict(values=[1e200]), S.targets),
    ("target finite in double, not in float", dict(values=[1e39], float32=True), S.targets),
    ("target overflows E_p in float", dict(values=[1e20], float32=True), S.targets),
    ("lambda0 = 0 with UR", dict(lambda0=0.0), S.lambda0),
    ("lambda0 = 0.3", dict(lambda0=0.3), S.lambda0),
    ("lambda0 = -2", dict(lambda0=-2.0), S.lambda0),
    ("lambda0 not finite", dict(lambda0=math.nan), S.lambda0),
    ("lambda0 = -1e-50 is -0 in float", dict(lambda0=-1e-50, float32=True), S.lambda0),
    ("gamma = 0", dict(gamma=0.0), S.learning_gain),
    ("gamma > 1", dict(gamma=1.5), S.learning_gain),
    ("gamma not finite", dict(gamma=math.nan), S.learning_gain),
    ("u_min > u_max", dict(u_min=1.0, u_max=0.0), S.amplitude_bounds),
    ("u_max not a number", dict(u_max=math.nan), S.amplitude_bounds),
    ("u_min = inf", dict(u_min=math.inf), S.amplitude_bounds),
    ("du_max negative", dict(du_max=-1.0), S.rate_bound),
    ("du_max not a number", dict(du_max=math.nan), S.rate_bound),
    ("v_max negative", dict(v_max=-0.5), S.increment_bound),
    ("v_max not a number", dict(v_max=math.nan, float32=True), S.increment_bound),
]
IDS = [row[0] for row in TABLE]


def case(diff):
    return {**BASE, **diff}


def python_run(c):
    bounds = {k: c[k] for k in BOUNDS if c[k] is not None}
    ctl = ipilc.IPILC(
        ipilc.Carima(c["a"], c["b"]),
        N=c["N"],
        M=c["M"],
        Q=c["Q"],
        S=c["S"],
        gamma=c["gamma"],
        constraints=ipilc.Constraints(**bounds) if bounds else None,
    )
    task = ipilc.PointToPoint(c["times"], c["values"], c["T"])
    ctl.run(task, 2, reference=c["reference"], lambda0=c["lambda0"], dtype=np.float32 if c["float32"] else np.float64)


def core_run(c):
    """The private module directly: the core's types in double, the run in float32 where asked (the
    cast is the core's)."""
    N, M = max(c["N"], 0), max(c["M"], 0)
    T = max(c["T"], 0)
    model = _core.Carima(np.asarray(c["a"], float), np.asarray(c["b"], float))
    tuning = _core.Tuning(np.diag(np.full(N, c["Q"])), np.diag(np.full(M, c["S"])), c["gamma"])
    task = _core.Task(np.asarray(c["times"]), np.asarray(c["values"], float), c["T"])
    settings = _core.Settings(reference=_core.ReferenceMode.__members__[c["reference"]], lambda0=c["lambda0"])
    bounds = _core.Constraints(**{k: np.array([c[k]]) for k in BOUNDS if c[k] is not None})
    _core.run(
        model,
        tuning,
        task,
        settings,
        initial_reference=np.zeros(T + 1),
        iterations=2,
        keep=1,
        plant=_core.Carima(np.array([0.5]), np.array([1.0])),
        constraints=bounds,
        float32=c["float32"],
    )


def firmware_args(c):
    join = lambda xs: ",".join(repr(float(x)) for x in xs)  # noqa: E731
    points = ",".join(f"{t}:{float(v)!r}" for t, v in zip(c["times"], c["values"]))
    return [
        "--a",
        join(c["a"]),
        "--b",
        join(c["b"]),
        "--points",
        points,
        "--T",
        str(c["T"]),
        "--N",
        str(c["N"]),
        "--M",
        str(c["M"]),
        "--Q",
        repr(float(c["Q"])),
        "--S",
        repr(float(c["S"])),
        "--gamma",
        repr(float(c["gamma"])),
        "--lambda0",
        repr(float(c["lambda0"])),
        "--reference",
        c["reference"],
        "--iterations",
        "2",
        *(["--float"] if c["float32"] else []),
        *[x for k in BOUNDS if c[k] is not None for x in ("--" + k.replace("_", "-"), repr(float(c[k])))],
    ]


def test_the_base_case_is_good(fwsim):
    python_run(BASE)
    core_run(BASE)
    assert subprocess.run([fwsim, *firmware_args(BASE)], capture_output=True, timeout=60).returncode == 0


@pytest.mark.parametrize("diff, status", [row[1:] for row in TABLE], ids=IDS)
def test_python_gives_the_core_message(diff, status):
    with pytest.raises(ValueError) as err:
        python_run(case(diff))
    assert str(err.value).startswith(_core.message(status))


@pytest.mark.parametrize("diff, status", [row[1:] for row in TABLE], ids=IDS)
def test_core_gives_its_message(diff, status):
    with pytest.raises(ValueError) as err:
        core_run(case(diff))
    assert str(err.value) == _core.message(status)


@pytest.mark.parametrize("diff, status", [row[1:] for row in TABLE], ids=IDS)
def test_firmware_sim_gives_the_core_message(fwsim, diff, status):
    p = subprocess.run([fwsim, *firmware_args(case(diff))], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.split("\n", 1)[0] == "firmware_sim: " + _core.message(status)


@pytest.mark.parametrize("cls", [ipilc.IPILC, oracle.IPILC])
def test_oracle_asks_the_same_rules(cls):
    with pytest.raises(ValueError, match=r"horizons must satisfy 1 <= M <= N"):
        cls(MODEL, N=3, M=4)
    with pytest.raises(ValueError, match=r"lambda0 must lie in \(-2, 0\)"):
        cls(MODEL).run(TASK, 2, lambda0=0.0)
    with pytest.raises(ValueError, match="the reference must be finite"):
        cls(MODEL).run(TASK, 2, initial_reference=np.full(101, math.inf))
    with pytest.raises(ValueError, match="the disturbance must be finite"):
        cls(MODEL).run(TASK, 2, disturbance=np.full((2, 101), 1e300))


def test_core_names_an_empty_model_as_python_does():
    with pytest.raises(ValueError) as py_err:
        ipilc.Carima([], [1.0])
    with pytest.raises(ValueError) as core_err:
        core_run(case(dict(a=[])))
    assert str(py_err.value) == str(core_err.value) == _core.message(S.model_order)


def test_oracle_finds_the_gain_rules_with_its_own_numerics():
    """The oracle computes K from eq. (22) itself, and says what the core says when it cannot."""
    big = ipilc.Carima([-0.5], [1e5])
    with pytest.raises(ValueError, match="^the gains overflow"):
        oracle.IPILC(big, N=2, M=1, Q=1e300).run(ipilc.PointToPoint([3], [1.0], 5), 1)
    with pytest.raises(ValueError, match="^the gains overflow"):
        ipilc.IPILC(big, N=2, M=1, Q=1e300).run(ipilc.PointToPoint([3], [1.0], 5), 1)


def test_a_measurement_beyond_the_bound_is_a_fault():
    """|y| above sqrt(max / (8 s)) could overflow E_p: it is a lost measurement, as a NaN is."""
    online = ipilc.IPILC(MODEL).online(TASK)
    online.begin_batch()
    for t in range(TASK.T):
        online.step(1e200 if t in (5, 32) else 0.0)  # t = 32: a critical time
    assert online.faults == 2
    assert math.isnan(online.end_batch(0.0))
    assert online.y[32] == 0.0 and online.y[5] == 0.0  # y(t, k-1) kept
    online.begin_batch()
    for _ in range(TASK.T):
        online.step(0.0)
    assert math.isfinite(online.end_batch(0.0)) and online.faults == 0


def test_an_input_beyond_the_bound_is_refused():
    """Inputs obey the signal bound of measurements: 1e308 (finite, but it drives the outputs past the
    bound, so that every later E_p is NaN) is refused from a restored state, a recorded batch and
    Online.applied; within the bound, all three are taken."""
    ctl = ipilc.IPILC(MODEL)
    state = ctl.run(TASK, 2).state
    big = state.u.copy()
    big[10] = 1e308
    bad = dataclasses.replace(state, u=big)
    with pytest.raises(ValueError, match="batch memory"):
        ctl.run(TASK, 1, state=bad)
    y0 = np.zeros(TASK.T + 1)
    with pytest.raises(ValueError, match="batch memory"):
        ctl.run(TASK, 1, initial_batch=(big, y0))
    limit = _core.signal_limit(TASK.s)
    ok = state.u.copy()
    ok[10] = limit
    assert math.isfinite(ctl.run(TASK, 1, initial_batch=(ok, y0), on_divergence="ignore").u[0, 0])
    online = ctl.online(TASK)
    online.begin_batch()
    online.step(0.0)
    with pytest.raises(ValueError, match="as a measurement"):
        online.applied(1e308)
    online.applied(limit)
    assert online.u[0] == limit


def test_the_limit_keeps_E_p_finite():
    for s in (1, 3, 4, 1000):
        limit = _core.signal_limit(s)
        assert math.isfinite(s * (2 * limit) ** 2)  # every target at +L, every output at -L


def test_defaults_are_the_cores():
    ctl = ipilc.IPILC(MODEL)
    assert (ctl.N, ctl.M) == (_core.defaults["N"], _core.defaults["M"]) == (4, 3)
    np.testing.assert_array_equal(ctl.Q, _core.defaults["Q"] * np.eye(4))
    np.testing.assert_array_equal(ctl.S, _core.defaults["S"] * np.eye(3))
    default = ctl.run(TASK, 3)
    np.testing.assert_array_equal(default.errors, ctl.run(TASK, 3, lambda0=_core.defaults["lambda0"]).errors)


# Types: TypeError, as NumPy and python-control raise.
@pytest.mark.parametrize(
    "make",
    [
        lambda: ipilc.Carima(np.array(["2020-01-01"], dtype="datetime64[D]"), [1.0]),
        lambda: ipilc.Carima([b"1"], [1.0]),
        lambda: ipilc.Carima(["x"], [1.0]),
        lambda: ipilc.Carima([True], [1.0]),
        lambda: ipilc.Carima([0.5 + 1j], [1.0]),
        lambda: ipilc.PointToPoint([True, False], [1, 2], 10),
        lambda: ipilc.PointToPoint(["3"], [1], 10),
        lambda: ipilc.PointToPoint([3], [np.datetime64("2020-01-01")], 10),
        lambda: ipilc.PointToPoint([3], [1], 10.0),
        lambda: ipilc.IPILC(MODEL, N=2.5),
        lambda: ipilc.IPILC(MODEL, Q="abc"),
        lambda: ipilc.IPILC(MODEL, S=1j),
        lambda: ipilc.IPILC("model"),
        lambda: ipilc.IPILC(MODEL).run("task"),
        lambda: ipilc.IPILC(MODEL).run(TASK, 2, lambda0="x"),
        lambda: ipilc.IPILC(MODEL).run(TASK, 2, lambda0=None),
        lambda: ipilc.IPILC(MODEL).run(TASK, 2, lambda0=[-0.5, -0.5]),
        lambda: ipilc.IPILC(MODEL).run(TASK, 2, plant="model"),
        lambda: ipilc.IPILC(MODEL).run(TASK, 2, disturbance=np.full((2, 101), "a")),
    ],
)
def test_wrong_types_are_type_errors(make):
    with pytest.raises(TypeError):
        make()


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: ipilc.Carima([[0.5]], [1.0]), "a must be a 1-D sequence"),
        (lambda: ipilc.Carima([0.5], [[1.0], [1.0, 2.0]]), "b must be a sequence of real numbers of a rectangular"),
        (lambda: ipilc.PointToPoint([], [], 10), "^times must be strictly increasing integers inside 1..T"),
        (lambda: ipilc.Carima([], [1.0]), "^a and b must each have at least one coefficient"),
        (lambda: ipilc.IPILC(MODEL).gains(T=-5), "^T must lie in 1..2147483646"),
        (lambda: ipilc.PointToPoint([1.5], [1], 10), "times must be strictly increasing integers"),
        (lambda: ipilc.PointToPoint([3, 5], [1], 10), "values must have one entry per time"),
        (lambda: ipilc.IPILC(MODEL, Q=np.eye(3)), r"Q must be a scalar or a \(4, 4\) array"),
        (lambda: ipilc.IPILC(MODEL).run(TASK, 0), "iterations must be >= 1"),
        (lambda: ipilc.IPILC(MODEL).run(TASK, 2, reference="sliding"), "reference must be 'updating' or 'fixed'"),
        (lambda: ipilc.IPILC(MODEL).run(TASK, 2, initial_reference="cubic"), "initial_reference must be one of"),
        (lambda: ipilc.IPILC(MODEL).run(TASK, 2, initial_reference=np.zeros(100)), r"must have shape \(101,\)"),
        (lambda: ipilc.IPILC(MODEL).run(TASK, 2, disturbance=np.zeros((3, 101))), r"must have shape \(2, 101\)"),
        (lambda: ipilc.IPILC(MODEL).run(TASK, 2, keep="first"), "keep must be 'all' or 'last'"),
        (lambda: ipilc.IPILC(MODEL).run(TASK, 2, dtype=np.int32), "dtype must be float64 or float32"),
    ],
)
def test_shapes_and_choices_are_value_errors(make, match):
    with pytest.raises(ValueError, match=match):
        make()


# The reliability findings, one test each.
@pytest.mark.parametrize("times", [[5, 1e300], [5, 2**63], [5, -(2**63)], [5, np.uint64(2**63)]])
def test_times_that_would_wrap_are_refused(times):
    with pytest.raises(ValueError, match=r"^times must be strictly increasing integers inside 1\.\.T"):
        ipilc.PointToPoint(times, [1, 2], 100)


@pytest.mark.slow
def test_huge_T_names_T_and_its_memory():
    with pytest.raises(ValueError, match=r"^T must lie in 1\.\.2147483646.*needs 2\.21e\+20 bytes"):
        ipilc.PointToPoint([5], [1], 2**63 - 1)
    task = ipilc.PointToPoint([5], [1.0], 2_000_000_000)  # valid, but 30 kept iterations do not fit
    with pytest.raises(ValueError, match=r"T = 2000000000 and 30 kept iteration\(s\) need 1\.39e\+03 GiB"):
        ipilc.IPILC(MODEL).run(task, 30)


def test_horizons_beyond_T_change_nothing():
    # N_t = min(N, T - t): any N >= T gives the same controller, and the gains stop at T (C++ test).
    short = ipilc.PointToPoint([10, 20], [1.0, -1.0], T=30)
    ref = ipilc.IPILC(MODEL, N=30, M=3).run(short, 5)
    for N in (31, 800, 1000):
        np.testing.assert_array_equal(ipilc.IPILC(MODEL, N=N, M=3).run(short, 5).u, ref.u)


def test_online_end_batch_converts_first():
    online = ipilc.IPILC(MODEL).online(TASK)
    online.begin_batch()
    for _ in range(TASK.T):
        online.step(0.0)
    with pytest.raises(TypeError, match="y must be a real number"):
        online.end_batch(None)
    assert online.iteration == 0  # nothing lost: the batch is still open
    assert math.isfinite(online.end_batch(0.0)) and online.iteration == 1


def test_online_refuses_a_second_thread():
    online = ipilc.IPILC(MODEL).online(TASK)
    online.begin_batch()
    inside = threading.Event()
    leave = threading.Event()
    original = online._c.step

    def slow_step(y):  # the first thread is inside step() until told to leave
        inside.set()
        leave.wait(10)
        return original(y)

    online._c = type("Slow", (), {"step": staticmethod(slow_step), "time": 0})()
    first = threading.Thread(target=online.step, args=(0.0,))
    first.start()
    assert inside.wait(10)
    with pytest.raises(RuntimeError, match="in use by another thread"):
        online.step(0.0)
    leave.set()
    first.join(10)


def test_float_cast_is_checked_after_the_cast():
    with pytest.raises(ValueError, match="^the reference must be finite"):
        ipilc.IPILC(MODEL).run(TASK, 2, initial_reference=np.full(101, 1e39), dtype=np.float32)
    with pytest.raises(ValueError, match="^the disturbance must be finite"):
        ipilc.IPILC(MODEL).run(TASK, 2, disturbance=np.full((2, 101), 1e39), dtype=np.float32)
    assert np.all(np.isfinite(ipilc.IPILC(MODEL).run(TASK, 2, disturbance=np.full((2, 101), 1e3)).errors))


def test_weights_are_made_exactly_symmetric():
    # Within rounding, Q is symmetrised, so the C++ core (stricter) accepts it.
    Q = np.eye(4) + 5e-13 * np.triu(np.ones((4, 4)), 1)
    ctl = ipilc.IPILC(MODEL, Q=Q)
    np.testing.assert_array_equal(ctl.Q, ctl.Q.T)
    assert np.isfinite(ctl.run(TASK, 2).errors).all()
    with pytest.raises(ValueError, match="^Q must be symmetric positive definite"):
        ipilc.IPILC(MODEL, Q=np.triu(np.ones((4, 4))))


def test_fixed_reference_keeps_its_reference_and_refuses_a_lambda0_it_would_ignore():
    res = ipilc.IPILC(MODEL).run(TASK, 2, reference="fixed", lambda0=_core.defaults["lambda0"])
    np.testing.assert_array_equal(res.reference[0], res.reference[1])
    with pytest.raises(ValueError, match=r"^lambda0 = 5.0 has no effect with the fixed reference"):
        ipilc.IPILC(MODEL).run(TASK, 2, reference="fixed", lambda0=5.0)


@pytest.mark.parametrize("cls", [ipilc.IPILC, oracle.IPILC])
def test_horizon_must_see_the_input(cls):
    delayed = ipilc.Carima([-0.5], [0.0, 0.0, 1.0])  # two samples of extra dead time: g1 = g2 = 0
    with pytest.raises(ValueError, match=r"^N must exceed the model's input delay.*got N = 2"):
        cls(delayed, N=2, M=1)
    ctl = cls(delayed, N=3, M=1)
    with pytest.warns(UserWarning, match="critical time t_1 = 2 lies within the model's input delay"):
        ctl.run(ipilc.PointToPoint([2, 9], [1.0, 1.0], T=12), 2)


def test_firmware_sim_accepts_subnormal_weights(fwsim):
    p = subprocess.run([fwsim, *firmware_args(case(dict(Q=1e-310)))], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    ep = [float(line.split()[1]) for line in p.stdout.splitlines()]
    expected = ipilc.IPILC(ipilc.Carima([0.5], [1.0]), N=2, M=1, Q=1e-310).run(ipilc.PointToPoint([3], [1.0], 5), 2)
    np.testing.assert_allclose(ep, expected.errors, rtol=1e-12)
