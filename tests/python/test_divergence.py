"""The divergence guard: the core's verdict (Controller::batch_status) in run(), Online and firmware_sim,
checked against the rule computed here from the E_p it reports."""

from __future__ import annotations

import pickle
import subprocess
import warnings

import numpy as np
import pytest

import ipilc
from ipilc import IPILC, Carima, DivergenceWarning

STABLE = ipilc.paper_case("stable")
WRONG = STABLE.model  # the model; the plant has twice its gain: the fixed reference diverges (rho 1.23)
PLANT = Carima([-1.5, 0.7], [2.0, 1.0])
DELAYED = Carima([-1.5, 0.7], [0.0, 1.0, 0.5])  # one sample more dead time than PLANT's twin STABLE.model


def first_diverging(errors: np.ndarray, values: np.ndarray, factor: float = 1e3) -> int | None:
    """The rule, written again: the first k >= 2 whose E_p exceeds factor x max(sum y_r^2, E_p(1))."""
    level = max(float(np.sum(np.asarray(values, dtype=float) ** 2)), float(errors[0]))
    for k in range(1, len(errors)):
        if level > 0 and errors[k] > factor * level:
            return k + 1
    return None


def test_a_diverging_run_warns_once_and_records_the_batch():
    ctl = IPILC(WRONG)
    with pytest.warns(DivergenceWarning, match=r"batch \d+ diverges") as caught:
        res = ctl.run(STABLE.task, 60, reference="fixed", plant=PLANT)
    assert len([w for w in caught if w.category is DivergenceWarning]) == 1
    assert res.diverged_at == first_diverging(res.errors, STABLE.task.values) == 36
    assert len(res.errors) == 60  # warn: the run goes on
    # The model's dead time one sample longer than the plant's: E_p(1) = 2.7e36 and growing (FR).
    with pytest.warns(DivergenceWarning, match="batch 4 diverges"):
        first = IPILC(DELAYED).run(STABLE.task, 5, reference="fixed", plant=STABLE.model)
    assert first.diverged_at == 4 == first_diverging(first.errors, STABLE.task.values)
    assert IPILC(STABLE.model).run(STABLE.task, 60, reference="updating", plant=PLANT).diverged_at is None


def test_stop_ends_the_run_at_that_batch_bit_for_bit():
    ctl = IPILC(WRONG)
    full = ctl.run(STABLE.task, 60, reference="fixed", plant=PLANT, on_divergence="ignore")
    d = full.diverged_at
    with pytest.warns(DivergenceWarning):
        stopped = ctl.run(STABLE.task, 60, reference="fixed", plant=PLANT, on_divergence="stop")
    assert stopped.diverged_at == d and stopped.k.tolist() == list(range(1, d + 1))
    for name in ("errors", "faults", "y", "u", "reference"):
        np.testing.assert_array_equal(getattr(stopped, name), getattr(full, name)[:d])
    with pytest.warns(DivergenceWarning):
        last = ctl.run(STABLE.task, 60, reference="fixed", plant=PLANT, on_divergence="stop", keep="last")
    assert last.k.tolist() == [d]
    for name in ("y", "u", "reference"):
        np.testing.assert_array_equal(getattr(last, name)[0], getattr(full, name)[d - 1])
    more = ctl.run(STABLE.task, 60 - d, reference="fixed", plant=PLANT, state=stopped.state, on_divergence="ignore")
    np.testing.assert_array_equal(more.errors, full.errors[d:])


def test_stop_with_adaptation_keeps_the_last_batch():
    ctl = IPILC(WRONG)
    kw = dict(
        reference="fixed",
        plant=Carima([-1.5, 0.7], [4.0, 2.0]),
        adapt=ipilc.RLS(forgetting=0.9),
        noise=np.zeros((40, 101)),
    )
    full = ctl.run(STABLE.task, 40, on_divergence="ignore", **kw)
    d = full.diverged_at
    assert d is not None
    with pytest.warns(DivergenceWarning):
        last = ctl.run(STABLE.task, 40, on_divergence="stop", keep="last", **kw)
    assert last.k.tolist() == [d] and len(last.models) == d
    for name in ("y", "u", "reference", "y_measured"):
        np.testing.assert_array_equal(getattr(last, name)[0], getattr(full, name)[d - 1])


def test_ignore_records_without_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = IPILC(WRONG).run(STABLE.task, 60, reference="fixed", plant=PLANT, on_divergence="ignore")
    assert res.diverged_at == 36


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("reference", ["updating", "fixed"])
@pytest.mark.parametrize("name", ["stable", "unstable"])
def test_no_false_alarm_on_runs_that_converge_to_rounding(name, reference, dtype):
    case = ipilc.paper_case(name)
    res = IPILC(case.model, **case.tuning).run(case.task, 300, reference=reference, dtype=dtype)
    assert res.errors[-1] < 1e-6 * res.errors[0]
    assert res.diverged_at is None and first_diverging(res.errors, case.task.values) is None


def test_factor_and_numbering():
    ctl = IPILC(WRONG)
    res = ctl.run(STABLE.task, 80, reference="fixed", plant=PLANT, divergence=1e9, on_divergence="ignore")
    assert res.diverged_at == first_diverging(res.errors, STABLE.task.values, 1e9) > 36
    assert IPILC(WRONG).run(STABLE.task, 60, reference="fixed", plant=PLANT, divergence=np.inf).diverged_at is None
    first = ctl.run(STABLE.task, 30, reference="fixed", plant=PLANT)
    on = ctl.run(
        STABLE.task, 20, reference="fixed", plant=PLANT, state=first.state, divergence=10.0, on_divergence="ignore"
    )
    assert on.diverged_at == 30 + first_diverging(on.errors, STABLE.task.values, 10.0)  # numbered on from the state
    with pytest.warns(DivergenceWarning, match=f"batch {on.diverged_at} diverges"):
        ctl.run(STABLE.task, 20, reference="fixed", plant=PLANT, state=first.state, divergence=10.0)


def test_an_input_that_could_overflow_cannot_enter():
    """The largest gain S allows, a target at the signal limit, and u(., k-1) at the top of the range
    would make u(t, k-1) + v overflow (the core then falls back and calls it divergence:
    tests/cpp/test_embedded.cpp, check_overflow_is_divergence). Such a batch memory is refused: an
    input obeys the signal bound of a measurement."""
    model = Carima([-0.5], [1e-150])
    ctl = IPILC(model, N=2, M=1, Q=1.0, S=1e-300)
    task = ipilc.PointToPoint([3], [4e153], 5)
    big = np.finfo(float).max
    with pytest.raises(ValueError, match="batch memory"):
        ctl.run(task, 1, reference="fixed", initial_batch=(np.full(5, big), np.zeros(6)))


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        (dict(divergence=1.0), ValueError, "divergence factor must be > 1"),
        (dict(divergence=np.nan), ValueError, "divergence factor"),
        (dict(divergence="big"), TypeError, "divergence"),
        (dict(on_divergence="raise"), ValueError, "on_divergence"),
    ],
)
def test_bad_guard_settings(kwargs, error, match):
    with pytest.raises(error, match=match):
        IPILC(PLANT).run(STABLE.task, 2, **kwargs)
    with pytest.raises(error, match=match):
        IPILC(PLANT).online(STABLE.task, **kwargs)


def drive(online, plant: Carima, batches: int) -> list[float]:
    """Batches of an Online against a plant (CARIMA, from rest)."""
    errors = []
    T = online.task.T
    for _ in range(batches):
        online.begin_batch()
        u = np.zeros(T)
        y = np.zeros(T + 1)
        for t in range(T + 1):
            y[t] = plant.simulate(u)[t] if t else 0.0
            if t < T:
                u[t] = online.step(y[t])
        errors.append(online.end_batch(y[T]))
    return errors


def test_online_warns_once_and_stop_refuses_the_next_batch():
    on = IPILC(WRONG).online(STABLE.task, reference="fixed", on_divergence="stop")
    with pytest.warns(DivergenceWarning, match="batch 36 diverges") as caught:
        errors = drive(on, PLANT, 36)
    assert len(caught) == 1 and on.diverged_at == 36 == first_diverging(np.array(errors), STABLE.task.values)
    with pytest.raises(RuntimeError, match="stopped: batch 36 diverged"):
        on.begin_batch()
    again = pickle.loads(pickle.dumps(on))
    assert again.diverged_at == 36
    with pytest.raises(RuntimeError, match="stopped"):
        again.begin_batch()
    quiet = IPILC(WRONG).online(STABLE.task, reference="fixed", on_divergence="ignore")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        drive(quiet, PLANT, 40)
    assert quiet.diverged_at == 36


def test_firmware_sim_prints_the_diverging_batch(fwsim):
    args = [
        "--a",
        "-1.5,0.7",
        "--b",
        "0,1,0.5",
        "--plant-a",
        "-1.5,0.7",
        "--plant-b",
        "1,0.5",
        "--points",
        "32:6,40:8,65:-5,92:9",
        "--T",
        "100",
        "--reference",
        "fixed",
        "--iterations",
        "20",
    ]
    p = subprocess.run([fwsim, *args], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0
    lines = [line for line in p.stderr.splitlines() if "diverges" in line]
    assert lines == ["firmware_sim: iteration 4: " + ipilc._core.message(ipilc._core.Status.diverging)]
    args = [
        "--a",
        "-1.5,0.7",
        "--b",
        "1,0.5",
        "--plant-a",
        "-1.5,0.7",
        "--plant-b",
        "2,1",
        "--points",
        "32:6,40:8,65:-5,92:9",
        "--T",
        "100",
        "--reference",
        "fixed",
        "--iterations",
        "60",
    ]
    p = subprocess.run([fwsim, *args], capture_output=True, text=True, timeout=60)
    assert [line for line in p.stderr.splitlines() if "diverges" in line] == [
        "firmware_sim: iteration 36: " + ipilc._core.message(ipilc._core.Status.diverging)
    ]
    clean = subprocess.run(
        [fwsim, "--case", "stable", "--iterations", "300"], capture_output=True, text=True, timeout=60
    )
    assert "diverges" not in clean.stderr
