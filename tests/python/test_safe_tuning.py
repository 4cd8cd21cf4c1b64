"""tune() recommends only what is safe on the plant set: the heater of docs/tuning.md (G(s) = 2 / (30 s
+ 1) with 3 s dead time, sampled at 1 s, heater power 0..100 %), certified over gain +-20 % and one
extra sample of delay (six plants), tuned over 128 points."""

import math
import warnings

import numpy as np
import pytest

from ipilc import IPILC, Carima, Constraints, PointToPoint, analysis

DT, TAU, GAIN, DEAD = 1.0, 30.0, 2.0, 3
HEATER = Carima([-math.exp(-DT / TAU)], [0.0] * DEAD + [GAIN * (1 - math.exp(-DT / TAU))])
TASK = PointToPoint([60, 90], [50.0, 50.0], T=90)
PLANTS = analysis.plant_set(HEATER, gain=(0.8, 1.2), delay=(0, 1))
GRID = dict(N=[5, 10, 20, 40], M=[1, 2, 4, 8], S=[0.01, 0.1, 1.0, 10.0], lambda0=[-0.5, -1.0])
POWER = 100.0


def test_the_heater_model_is_the_zoh_sampling_of_its_transfer_function():
    control = pytest.importorskip("control")
    G = control.tf([GAIN], [TAU, 1.0])
    np.testing.assert_allclose(Carima.from_control(G, delay=DEAD, dt=DT).a, HEATER.a, rtol=1e-12)
    np.testing.assert_allclose(Carima.from_control(G, delay=DEAD, dt=DT).b, HEATER.b, rtol=1e-12)


@pytest.fixture(scope="module")
def default():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the default recommendation needs no warning here
        return analysis.tune(HEATER, TASK, PLANTS, max_input=POWER, constraints=Constraints(0, POWER, du_max=5), **GRID)


def unconstrained(tuned):
    c = tuned.ctl
    return IPILC(c.model, N=c.N, M=c.M, Q=c.Q, S=c.S, gamma=c.gamma)


def test_the_plant_set_has_six_plants():
    assert len(PLANTS) == 6 and len(analysis.tune(HEATER, TASK, PLANTS, N=5, M=1).table) == 1


def test_the_default_recommendation_is_monotone_and_keeps_the_inputs_within_150_percent(default):
    """The default (require='monotone') recommends a design with ||W||_2 < 1 on all six plants, and
    unconstrained it keeps every input within 150 % of heater power on every plant, over 60 batches."""
    assert default.require == "monotone" and default.met
    assert default.certificate.monotone and default.certificate.norm < 1
    for p in PLANTS:
        run = unconstrained(default).run(TASK, 60, lambda0=default.lambda0, plant=p, on_divergence="ignore")
        assert np.abs(run.u).max() <= 1.5 * POWER
        assert run.errors[-1] < 1e-6 * run.errors[0] or run.errors[-1] < 1e-6


def test_the_predicted_peak_input_and_transient_are_the_simulated_ones(default):
    """peak_input and transient come from the map and the input map: a run on each plant gives the
    same numbers (to rounding); the table's row of the winner holds them."""
    cert = default.certificate
    peaks, transients = [], []
    for p in PLANTS:
        run = unconstrained(default).run(TASK, analysis.TRANSIENT_BATCHES, lambda0=default.lambda0, plant=p)
        peaks.append(np.abs(run.u).max())
        transients.append(run.errors.max())
    assert cert.peak_input() == pytest.approx(max(peaks), rel=1e-9)
    assert cert.transient() == pytest.approx(max(transients), rel=1e-9)
    row = default.table[(default.table.N == default.ctl.N) & (default.table.M == default.ctl.M)]
    row = row[(row.S == default.ctl.S[0, 0]) & (row.lambda0 == default.lambda0)]
    assert row.peak_input.item() == pytest.approx(max(peaks), rel=1e-9)


def test_the_recommendation_was_run_under_the_constraints(default):
    assert default.ctl.constraints is not None and len(default.simulated) == len(PLANTS)
    for sim in default.simulated:
        assert 0.0 <= sim["peak_input"] <= POWER and sim["diverged_at"] is None
        assert sim["E_p"] < 1e-3


def test_without_the_requirement_the_fastest_is_not_safe_and_tune_says_so():
    """require=None ranks by rho alone: its winner on this grid is not monotone over the set, and its
    inputs go far past heater power on the plants with the extra delay; tune warns of both."""
    with pytest.warns(UserWarning) as record:
        fast = analysis.tune(HEATER, TASK, PLANTS, require=None, max_input=POWER, **GRID)
    messages = " ".join(str(w.message) for w in record)
    assert "not monotone" in messages and "exceeds max_input" in messages
    assert not fast.certificate.monotone and fast.certificate.converges
    assert fast.certificate.peak_input() > 3 * POWER


def test_a_grid_with_no_monotone_point_recommends_the_smallest_norm_and_warns():
    with pytest.warns(UserWarning, match="no point of the grid is monotone"):
        t = analysis.tune(HEATER, TASK, PLANTS, N=5, M=1, S=[0.01, 0.001], lambda0=-1.0)
    assert not t.met
    assert t.certificate.norm == pytest.approx(np.nanmin(t.table.norm), rel=1e-12)


def test_objectives_and_requirements_are_checked():
    with pytest.raises(ValueError, match="objective"):
        analysis.tune(HEATER, TASK, N=5, objective="fast")
    with pytest.raises(ValueError, match="require"):
        analysis.tune(HEATER, TASK, N=5, require="safe")
    t = analysis.tune(HEATER, TASK, PLANTS, objective="transient", N=[10, 20], M=[1, 2], S=[0.1, 1.0])
    valid = t.table[t.table.norm < 1]
    assert t.certificate.transient() == pytest.approx(valid.transient.min(), rel=1e-12)


def test_a_point_whose_map_overflows_is_a_row_not_an_exception():
    """A plant on which the in-batch loop is violently unstable: the map overflows, the point's row
    says rho = inf (and transient, peak_input inf), and the tuning goes on."""
    model, wild = Carima([-0.5], [1.0]), Carima([-0.5], [-1000.0])
    with pytest.warns(UserWarning):
        t = analysis.tune(model, PointToPoint([100, 200], [1.0, 1.0], T=200), wild, N=4, M=3)
    assert np.isinf(t.table.rho[0]) and np.isinf(t.table.transient[0]) and np.isinf(t.table.peak_input[0])


def test_without_norms_the_requirement_falls_back_to_convergence_and_the_objective():
    """Past DENSE_LIMIT the norm is unknown (the matrix-free path): 'monotone' cannot be checked, tune
    says so, and ranks the points that converge by the objective (here the fast one, not the first)."""
    task = PointToPoint([400, 1100], [1.0, 1.0], T=1100)
    model = Carima([-0.96], [0.04])
    with pytest.warns(UserWarning, match="cannot be checked"):
        t = analysis.tune(model, task, N=4, M=[1, 3], S=[1.0, 1e-4], lambda0=-1.2)
    assert t.certificate.rho == pytest.approx(t.table.rho.min(), rel=1e-9)
