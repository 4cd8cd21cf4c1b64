"""The per-sample controller: same numbers as run(), and sensor faults never poison it."""

import math

import numpy as np
import pytest
from loop import drive

import ipilc


@pytest.mark.parametrize("name", ["unstable", "stable"])
@pytest.mark.parametrize("reference", ["updating", "fixed"])
def test_online_equals_run(name, reference):
    case = ipilc.paper_case(name)
    ctl = ipilc.IPILC(case.model, **case.tuning)
    res = ctl.run(case.task, 8, reference=reference)
    online = ctl.online(case.task, reference=reference)
    errors, us, faults = drive(online, case.model, 8)
    np.testing.assert_allclose(errors, res.errors, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(us, res.u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        online.reference, ctl.run(case.task, 9, reference=reference).reference[-1], rtol=1e-12, atol=1e-12
    )
    assert not faults.any()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_measurement_falls_back_and_does_not_poison(bad):
    case = ipilc.paper_case("stable")
    ctl = ipilc.IPILC(case.model, **case.tuning)
    clean, _, _ = drive(ctl.online(case.task), case.model, 12)
    faulty_at = {(3, 20), (3, 21), (3, 40), (3, 77)}  # 40 is a critical time
    online = ctl.online(case.task)

    def fault(k, t, y):
        return bad if (k, t) in faulty_at else y

    errors, us, faults = drive(online, case.model, 12, fault)
    assert np.all(np.isfinite(us))
    np.testing.assert_array_equal(faults, [0, 0, 0, 4] + [0] * 8)
    assert math.isnan(errors[3])  # E_p unknown: y(40) was not measured
    # The fallback in batch 4: u(t,4) = u(t,3) where y(t) was lost.
    prev = ctl.run(case.task, 3).u[-1]
    for _, t in faulty_at:
        assert us[3][t] == prev[t]
    # Later batches converge as before: every later E_p within a factor 2 of the clean run's.
    assert np.all(errors[4:] < 2 * clean[4:])
    assert np.all(np.isfinite(online.y)) and np.all(np.isfinite(online.reference))


def test_state_errors():
    case = ipilc.paper_case("stable")
    online = ipilc.IPILC(case.model, **case.tuning).online(case.task)
    with pytest.raises(RuntimeError, match="step"):
        online.step(0.0)
    online.begin_batch()
    with pytest.raises(RuntimeError, match="begin_batch"):
        online.begin_batch()
    with pytest.raises(RuntimeError, match="end_batch"):
        online.end_batch(0.0)
    for _ in range(case.task.T):
        online.step(0.0)
    with pytest.raises(RuntimeError, match="step"):
        online.step(0.0)
    assert math.isfinite(online.end_batch(0.0))
