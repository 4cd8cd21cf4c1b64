"""The supervisor beside the divergence guard (Controller::batch_status, ipilc.Supervisor): it fires
on the heater runs the guard misses (a stalled constrained loop, a constrained loop that rises batch
after batch below the guard's level), and on none of the paper's runs, disturbance or noise studies."""

import math
import pickle
import subprocess

import numpy as np
import pytest

import ipilc
from ipilc import IPILC, Carima, Constraints, PointToPoint, Supervisor, analysis, disturbances, reproduce

DT, TAU, GAIN, DEAD = 1.0, 30.0, 2.0, 3
HEATER = Carima([-math.exp(-DT / TAU)], [0.0] * DEAD + [GAIN * (1 - math.exp(-DT / TAU))])
TASK = PointToPoint([60, 90], [50.0, 50.0], T=90)
PLANTS = analysis.plant_set(HEATER, gain=(0.8, 1.2), delay=(0, 2))
# The design tune recommends without require= (docs/tuning.md), under the heater's limits.
FAST = dict(N=5, M=1, S=0.01)
STALLING = IPILC(HEATER, **FAST, constraints=Constraints(0, 100, du_max=5))
RISING = IPILC(HEATER, N=4, M=2, S=0.01, constraints=Constraints(0, 100))
WINDOW = ipilc.Supervisor().window


def test_a_constrained_loop_that_freezes_above_its_targets_is_a_stall():
    with pytest.warns(ipilc.StallWarning, match=r"the learning has stalled at E_p = 0.335: the inputs stood still"):
        res = STALLING.run(TASK, 40, lambda0=-1.0, plant=PLANTS[0])
    k = res.stalled_at
    assert k is not None and res.diverged_at is None
    frozen = res.u[k - WINDOW - 1 : k]  # the window's batches and the one before: the same inputs
    moves = np.abs(np.diff(frozen, axis=0)).sum(axis=1)
    assert np.all(moves <= 64 * np.finfo(float).eps * np.abs(frozen[1:]).sum(axis=1))
    assert res.errors[k - 1] > 1e-6 * np.sum(TASK.values**2)  # above the tolerance: the targets are not met
    assert np.abs(res.u[k - WINDOW - 2] - res.u[k - WINDOW - 1]).max() > 0  # still only from there on
    quiet = STALLING.run(TASK, 40, lambda0=-1.0, plant=PLANTS[0], supervisor=Supervisor(window=0))
    assert quiet.stalled_at is None
    np.testing.assert_array_equal(quiet.errors, res.errors)  # the supervisor only watches


def test_a_constrained_loop_rising_below_the_guards_level_is_divergence():
    with pytest.warns(ipilc.DivergenceWarning, match=r"rose in each of the last 10 batches, to more than 10 times"):
        res = RISING.run(TASK, 40, lambda0=-1.0, plant=PLANTS[7])
    k = res.diverged_at
    assert k is not None and res.stalled_at is None
    assert np.all(np.diff(res.errors[k - WINDOW - 1 : k]) > 0)
    assert res.errors[k - 1] > 10 * res.errors[: k - 1].min()
    # The guard alone misses it: E_p stays far below 1e3 sum y_r^2 over the whole run (it then freezes: a stall at 54).
    alone = RISING.run(TASK, 40, lambda0=-1.0, plant=PLANTS[7], supervisor=Supervisor(window=0))
    assert alone.diverged_at is None and alone.errors.max() < 1e-3 * 1e3 * np.sum(TASK.values**2)
    with pytest.warns(ipilc.DivergenceWarning):
        stopped = RISING.run(TASK, 40, lambda0=-1.0, plant=PLANTS[7], on_divergence="stop")
    assert len(stopped.errors) == k and stopped.diverged_at == k


def test_growth_and_stall_are_seen_in_float32_too():
    with pytest.warns(ipilc.StallWarning):
        res = STALLING.run(TASK, 40, lambda0=-1.0, plant=PLANTS[0], dtype=np.float32)
    assert res.stalled_at is not None
    with pytest.warns(ipilc.DivergenceWarning, match="rose in each"):
        assert RISING.run(TASK, 40, lambda0=-1.0, plant=PLANTS[7], dtype=np.float32).diverged_at is not None


def test_online_sees_the_stall_as_run_does_and_keeps_it_through_pickle():
    """Online on the same plant (y(t) depends on u(0..t-1) only, so the plant is simulated on the
    inputs so far): the same batch warns, once; a pickle after it keeps stalled_at (the core's
    window itself starts again at setup, as the guard's level does)."""
    res = STALLING.run(TASK, 40, lambda0=-1.0, plant=PLANTS[0], on_divergence="ignore")
    online = STALLING.online(TASK, lambda0=-1.0)
    for k in range(1, 41):
        online.begin_batch()
        u = np.zeros(TASK.T)
        for t in range(TASK.T):
            u[t] = online.step(PLANTS[0].simulate(u)[t])
        if k == res.stalled_at:
            with pytest.warns(ipilc.StallWarning, match=f"batch {k}: the learning has stalled"):
                online.end_batch(PLANTS[0].simulate(u)[TASK.T])
        else:
            online.end_batch(PLANTS[0].simulate(u)[TASK.T])
        assert online.stalled_at == (res.stalled_at if k >= res.stalled_at else None)
        if k == res.stalled_at + 1:
            online = pickle.loads(pickle.dumps(online))
    assert online.diverged_at is None


PAPER_RUNS = [
    (name, reference, initial)
    for name in ("unstable", "stable")
    for reference in ("updating", "fixed")
    for initial in ("smooth", "linear", "zero")
]


@pytest.mark.parametrize("name, reference, initial", PAPER_RUNS)
def test_no_verdict_on_the_papers_runs(name, reference, initial):
    case = ipilc.paper_case(name)
    kw = dict(lambda0=case.lambda0) if reference == "updating" else {}
    res = IPILC(case.model, **case.tuning).run(case.task, 100, reference=reference, initial_reference=initial, **kw)
    assert res.stalled_at is None and res.diverged_at is None  # and no warning (filterwarnings = error)


@pytest.mark.parametrize("model", sorted(disturbances.MODELS))
@pytest.mark.parametrize("name", ["unstable", "stable"])
def test_no_verdict_on_the_disturbance_studies(model, name):
    """Fig. 6's studies (every seed, both references) and the same over 100 batches."""
    case = ipilc.paper_case(name)
    ctl = IPILC(case.model, **case.tuning)
    for seed in reproduce.SEEDS:
        w = disturbances.MODELS[model](100, case.task.T, seed=seed)
        for kw in (dict(lambda0=case.lambda0), dict(reference="fixed")):
            res = ctl.run(case.task, 100, disturbance=w, **kw)
            assert res.stalled_at is None and res.diverged_at is None


@pytest.mark.parametrize("gamma", reproduce.GAINS)
@pytest.mark.parametrize("sigma", [reproduce.NOISE_SIGMA, 0.5])
def test_no_verdict_on_the_noise_studies(gamma, sigma):
    """Fig. 9's study (case 2, measurement noise, every seed and gain) over 100 batches, and ten
    times the noise."""
    case = ipilc.paper_case("stable")
    ctl = IPILC(case.model, **case.tuning, gamma=gamma)
    for seed in reproduce.SEEDS:
        noise = disturbances.white(100, case.task.T, seed=seed, sigma=sigma)
        res = ctl.run(case.task, 100, lambda0=case.lambda0, noise=noise)
        assert res.stalled_at is None and res.diverged_at is None


def test_firmware_sim_reports_the_stall_in_the_cores_words(fwsim):
    p = PLANTS[0]

    def fmt(x):
        return ",".join(repr(float(v)) for v in x)

    args = [
        *("--a", fmt(HEATER.a), "--b", fmt(HEATER.b)),
        *("--plant-a", fmt(p.a), "--plant-b", fmt(p.b)),
        *("--points", "60:50,90:50", "--T", "90", "--N", "5", "--M", "1", "--S", "0.01", "--lambda0", "-1"),
        *("--u-min", "0", "--u-max", "100", "--du-max", "5", "--iterations", "40"),
    ]
    with pytest.warns(ipilc.StallWarning):
        k = STALLING.run(TASK, 40, lambda0=-1.0, plant=p).stalled_at
    out = subprocess.run([fwsim, *args], capture_output=True, text=True, timeout=120, check=True)
    message = ipilc._core.message(ipilc._core.Status.stalled)
    assert f"firmware_sim: iteration {k}: {message}" in out.stderr.splitlines()
    quiet = subprocess.run([fwsim, *args, "--window", "0"], capture_output=True, text=True, timeout=120, check=True)
    assert message not in quiet.stderr


@pytest.mark.parametrize(
    "kw, error, match",
    [
        (dict(window=-1), ValueError, r"^the supervisor needs window >= 0.*; got window = -1"),
        (dict(tolerance=float("nan")), ValueError, r"^the supervisor needs .*a finite tolerance >= 0"),
        (dict(tolerance=-1.0), ValueError, r"^the supervisor needs"),
        (dict(growth=1.0), ValueError, r"a growth factor > 1; got .*growth = 1$"),
        (dict(window=2.5), TypeError, r"^window must be an integer"),
        (dict(growth="x"), TypeError, r"^growth must be a real number"),
    ],
)
def test_bad_supervisor_settings(kw, error, match):
    with pytest.raises(error, match=match):
        Supervisor(**kw)


def test_supervisor_must_be_a_supervisor():
    with pytest.raises(TypeError, match=r"^supervisor must be an ipilc.Supervisor or None, got dict"):
        IPILC(HEATER, **FAST).run(TASK, 2, supervisor=dict(window=3))


def test_a_saturating_actuator_that_reports_back_is_a_stall():
    """A limit the controller is not told, with feedback: the plant gets the same clipped input every
    batch while the command keeps pushing past it. What counts is the applied move (0), not the
    commanded one: a stall. Without feedback the remembered command winds up: not still, no stall."""
    model = Carima([-0.5], [1.0])
    task = PointToPoint([3], [10.0], T=5)  # y(3) <= 1.75 with |u| <= 1: out of reach
    ctl = IPILC(model, N=2, M=1)
    with pytest.warns(ipilc.StallWarning):
        told = ctl.run(task, 40, actuator=ipilc.Actuator(u_min=-1.0, u_max=1.0, feedback=True))
    assert told.stalled_at is not None and told.stalled_at <= 2 + WINDOW + 5
    wound = ctl.run(task, 40, actuator=ipilc.Actuator(u_min=-1.0, u_max=1.0, feedback=False), on_divergence="ignore")
    assert wound.stalled_at is None


def test_a_tolerance_whose_floor_overflows_is_refused():
    task = PointToPoint([3], [1e150], T=5)
    with pytest.raises(ValueError, match=r"^the supervisor needs .*with tolerance \* sum y_r\^2 finite"):
        IPILC(Carima([-0.5], [1.0]), N=2, M=1).run(task, 1, supervisor=Supervisor(tolerance=1e300))
