"""Output limits (Constraints y_min, y_max; conventions §10): soft constraints on the predicted
outputs of every sample's horizon, hard wherever the input bounds allow, with an exact penalty
where they cannot. A heater whose temperature overshoots its points under the unconstrained law
keeps below its limit on the model, the same run as the oracle's (a general QP solver at every
sample), and its overshoot under a gain error is reported."""

import warnings

import numpy as np
import pytest

import ipilc
from ipilc import Carima, Constraints, PointToPoint, oracle

pytest.importorskip("qpsolvers")


@pytest.fixture(autouse=True)
def _quiet_solvers():
    """qpsolvers warns that it converts dense matrices for Clarabel: not the test's concern."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Converted matrix", module="qpsolvers")
        yield


# A heater of two lags (a double pole at 0.8): to reach its points (1.0 at t = 8, held to t = 40)
# the unconstrained learning overshoots to 1.0245 between them.
HEATER = Carima([-1.6, 0.64], [0.04])
TASK = PointToPoint([8, 40], [1.0, 1.0], T=40)
TUNING = dict(N=5, M=3, Q=1.0, S=0.01)
LIMIT = 1.01


def heater(constraints=None, **kw):
    return ipilc.IPILC(HEATER, **TUNING, constraints=constraints)


def peak(res):
    return res.y[:, 1:].max(axis=1)


def test_the_unconstrained_heater_overshoots():
    res = heater().run(TASK, 30)
    assert res.output_violations is None
    assert peak(res)[-1] > 1.02 and res.errors[-1] < 1e-9


def test_the_limit_holds_on_the_model_and_the_points_are_still_learnt():
    res = heater(Constraints(y_max=LIMIT)).run(TASK, 30)
    tol = 1024 * np.finfo(float).eps * 2 * LIMIT
    assert np.all(peak(res) <= LIMIT + tol)
    assert np.all(res.output_violations.predicted == 0) and np.all(res.output_violations.measured == 0)
    assert res.errors[-1] < 1e-3 * res.errors[0] and np.all(np.diff(res.errors) < 0)


def test_the_core_is_the_oracle():
    """The same run by the oracle, each sample's QP by Clarabel with the output rows hard (an LP
    decides they are feasible): u and y to 1e-9."""
    c = Constraints(y_max=LIMIT)
    res = heater(c).run(TASK, 20)
    ref = oracle.IPILC(HEATER, **TUNING, constraints=c).run(TASK, 20)
    assert np.max(np.abs(res.u - ref.u)) <= 1e-9 and np.max(np.abs(res.y - ref.y)) <= 1e-9
    assert np.array_equal(res.output_violations.predicted, ref.output_violations.predicted)
    assert np.array_equal(res.output_violations.measured, ref.output_violations.measured)


def test_limits_that_never_bind_change_nothing():
    free = heater().run(TASK, 15)
    loose = heater(Constraints(y_min=-1e6, y_max=1e6)).run(TASK, 15)
    assert np.array_equal(free.u, loose.u) and np.array_equal(free.errors, loose.errors)


def test_limits_the_inputs_cannot_meet_are_soft():
    """From rest the heater cannot be above 0.3 at once with u <= 5: those samples' QPs are solved
    soft (counted), the input bound holds, and the core and the oracle's soft problem agree."""
    c = Constraints(y_min=0.3, y_max=LIMIT, u_max=5.0)
    res = heater(c).run(TASK, 10)
    ref = oracle.IPILC(HEATER, **TUNING, constraints=c).run(TASK, 10)
    assert np.all(res.output_violations.predicted >= 1)
    assert np.all(res.output_violations.measured >= 1)  # y(1), y(2) start from rest
    assert np.all(res.u <= 5.0)
    assert np.max(np.abs(res.u - ref.u)) <= 1e-6 * np.abs(ref.u).max()
    assert np.array_equal(res.output_violations.predicted, ref.output_violations.predicted)


def test_under_a_gain_error_the_overshoot_is_reported():
    """The plant's gain 20 % above the model's: the limit is kept on the predictions, not on the
    plant, so the heater goes past it; by less than the unconstrained law does, and counted."""
    plant = Carima([-1.6, 0.64], [0.048])
    free = heater().run(TASK, 30, plant=plant)
    limited = heater(Constraints(y_max=LIMIT)).run(TASK, 30, plant=plant)
    over = peak(limited) - LIMIT
    assert over.max() > 0 and limited.output_violations.measured.sum() > 0
    assert peak(limited)[-1] < peak(free)[-1]


def test_several_outputs():
    """The Wood-Berry model as its own plant with y1 held below 1.02: kept at every batch."""
    wb = ipilc.wood_berry()
    c = Constraints(y_max=[1.02, np.inf])
    res = ipilc.IPILC(wb.model, **wb.tuning, constraints=c).run(wb.task, 20, lambda0=wb.lambda0)
    assert res.y[:, 1:, 0].max() <= 1.02 + 1e-12
    assert np.all(res.output_violations.measured == 0) and np.all(res.output_violations.predicted == 0)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(y_min=1.0, y_max=0.5), r"y_min and y_max .*first at sample t = 1: y_min = 1.0, y_max = 0.5"),
        (dict(y_min=np.nan), r"y_min and y_max must not be NaN"),
        (dict(y_max=[1.0, 0.5, np.inf], y_min=[0.0, 0.7, 0.0]), r"first at sample t = 2"),
    ],
)
def test_bad_limits_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        Constraints(**kw)


def test_a_limit_of_the_wrong_shape_is_refused():
    with pytest.raises(ValueError, match=r"y_max must be a scalar or have 40 values"):
        heater(Constraints(y_max=np.ones(7))).run(TASK, 2)
    wb = ipilc.wood_berry()
    with pytest.raises(ValueError, match=r"y_max must be a scalar, one value per output \(shape \(2,\)\)"):
        ipilc.IPILC(wb.model, **wb.tuning, constraints=Constraints(y_max=np.ones(3)))
