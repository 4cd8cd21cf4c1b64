"""The adaptive model with several outputs and inputs (docs/mimo.md#the-adaptive-model): ``adapt=``
in run() and online() estimates every row of [A_1..A_n, B_1..B_m] between batches. Checked against
a recursive least squares written here from its equations, against firmware_sim's fixed-size run,
and on Wood-Berry with every channel's gain 20 % off."""

import os
import subprocess

import numpy as np
import pytest
from agree import assert_agree
from wood_berry_box import wood_berry_bounds

import ipilc

WB = ipilc.wood_berry()
# Every gain 20 % off: the model's 1.2 times the plant's on the diagonal, 0.8 times off it.
SKEW = np.array([[1 / 1.2, 1 / 0.8], [1 / 0.8, 1 / 1.2]])
SKEWED = ipilc.wood_berry(gains=SKEW)


def rls_models(model, y, u, settings: ipilc.RLS):
    """The model each batch k = 1..K uses, by RLS on the increments from y (K, T+1, ny) and u (K, T,
    nu) as run() measured and applied them, every batch from rest and iteration 0 zero: one
    regressor phi(t) = [-dy(t-1..t-n), v(t-1..t-m)] for all outputs (zero before t = 0), theta one
    column per output (row j of [A_1..A_n, B_1..B_m]) and one covariance P,
        K = P phi / (1 + phi' P phi),  theta += K (dy(t)' - phi' theta),  P -= K phi' P;
    a batch with sum phi' P phi below min_information is undone, else P /= forgetting while its trace
    stays within p initial_covariance."""
    n, m, ny, nu = model.n, model.m, model.ny, model.nu
    A, B = model.a_blocks, model.b_blocks
    theta = np.vstack([*(A[i].T for i in range(n)), *(B[j].T for j in range(m))])  # (p, ny)
    p = theta.shape[0]
    P = settings.initial_covariance * np.eye(p)
    K, T1 = y.shape[0], y.shape[1]
    y_prev, u_prev = np.zeros((T1, ny)), np.zeros((T1 - 1, nu))
    models = []
    for k in range(K):
        models.append(theta.copy())
        saved = theta.copy(), P.copy()
        dy, v = y[k] - y_prev, u[k] - u_prev
        information = 0.0
        for t in range(T1):
            past_dy = [-dy[t - i] if t - i >= 0 else np.zeros(ny) for i in range(1, n + 1)]
            past_v = [v[t - j] if t - j >= 0 else np.zeros(nu) for j in range(1, m + 1)]
            phi = np.concatenate(past_dy + past_v)
            Pphi = P @ phi
            q = phi @ Pphi
            information += q
            gain = Pphi / (1.0 + q)
            theta = theta + np.outer(gain, dy[t] - phi @ theta)
            P = P - np.outer(gain, Pphi)
        if information < settings.min_information:
            theta, P = saved
        elif np.trace(P) / settings.forgetting <= settings.initial_covariance * p:
            P = P / settings.forgetting
        y_prev, u_prev = y[k], u[k]
    return models


def theta_of(model):
    return np.vstack([*(model.a_blocks[i].T for i in range(model.n)), *(model.b_blocks[j].T for j in range(model.m))])


@pytest.mark.parametrize("forgetting", [1.0, 0.9])
def test_the_estimates_are_recursive_least_squares(forgetting):
    """On Wood-Berry with the skewed gains, each batch's model is the RLS of the measured increments
    (written above) to 1e-9, the first the design itself."""
    rls = ipilc.RLS(forgetting=forgetting)
    res = ipilc.IPILC(WB.model, **WB.tuning).run(WB.task, 12, plant=SKEWED.plant, lambda0=WB.lambda0, adapt=rls)
    ref = rls_models(WB.model, res.y_measured, res.u, rls)
    assert len(res.models) == 12 and np.array_equal(theta_of(res.models[0]), theta_of(WB.model))
    for k, (model, theta) in enumerate(zip(res.models, ref)):
        assert (model.ny, model.nu, model.n, model.m) == (2, 2, WB.model.n, WB.model.m)
        assert_agree(theta_of(model), theta, 1e-9, f"the model of batch {k + 1}")
    assert res.adaptation == dict(unexcited=0, rejected=0, faulty=0)
    assert not np.allclose(theta_of(res.models[-1]), theta_of(WB.model))  # it learnt


def test_wood_berry_with_every_gain_20_percent_off():
    """The adapted run's E_p is below the fixed model's from batch 2 on and under half of it at
    batch 40 (docs/mimo.md#the-adaptive-model); without adapt= it is the plain run bit for bit."""
    ctl = ipilc.IPILC(WB.model, **WB.tuning)
    fixed = ctl.run(WB.task, 40, plant=SKEWED.plant, lambda0=WB.lambda0)
    adapted = ctl.run(WB.task, 40, plant=SKEWED.plant, lambda0=WB.lambda0, adapt=ipilc.RLS())
    assert fixed.errors[0] == adapted.errors[0] > 1.0
    assert np.all(adapted.errors[1:] < fixed.errors[1:])
    assert adapted.errors[-1] < 0.5 * fixed.errors[-1]
    assert fixed.models is None and fixed.adaptation is None


def test_adaptation_with_input_bounds():
    """adapt= beside the box: the bounds hold on every batch, and the estimate is still the RLS of
    what was applied."""
    lo, hi = wood_berry_bounds()
    rls = ipilc.RLS()
    ctl = ipilc.IPILC(WB.model, **WB.tuning, constraints=ipilc.Constraints(u_min=lo, u_max=hi))
    res = ctl.run(WB.task, 8, plant=SKEWED.plant, lambda0=WB.lambda0, adapt=rls)
    assert np.all(res.u >= lo) and np.all(res.u <= hi)
    for model, theta in zip(res.models, rls_models(WB.model, res.y_measured, res.u, rls)):
        assert_agree(theta_of(model), theta, 1e-9, "the model")


def test_online_adapts_as_run():
    """online(adapt=...) fed run()'s measurements gives its inputs, E_p and models bit for bit."""
    ctl = ipilc.IPILC(WB.model, **WB.tuning)
    res = ctl.run(WB.task, 5, plant=SKEWED.plant, lambda0=WB.lambda0, adapt=ipilc.RLS())
    on = ctl.online(WB.task, lambda0=WB.lambda0, adapt=ipilc.RLS())
    for k in range(5):
        assert np.array_equal(theta_of(on.model), theta_of(res.models[k]))
        on.begin_batch()
        for t in range(WB.task.T):
            assert np.array_equal(on.step(res.y_measured[k, t]), res.u[k, t])
        assert on.end_batch(res.y_measured[k, -1]) == res.errors[k]
    assert on.adaptation == dict(unexcited=0, rejected=0, faulty=0)


def test_firmware_sim_adapts_as_python():
    """firmware_sim --case wood-berry --adapt rls (fixed sizes) and run(adapt=) (dynamic sizes) to
    rounding: E_p within 1e-9 of the first batch's over 40 batches."""
    fwsim = os.environ.get("IPILC_FIRMWARE_SIM")
    if not fwsim:
        pytest.skip("IPILC_FIRMWARE_SIM not set (tests/run.sh sets it)")
    gains = ",".join(repr(float(g)) for g in SKEW.ravel())
    p = subprocess.run(
        [fwsim, "--case", "wood-berry", "--iterations", "40", "--plant-gain", gains, "--adapt", "rls"],
        capture_output=True, text=True, timeout=60, check=True,
    )  # fmt: skip
    host = np.array([float(line.split()[1]) for line in p.stdout.splitlines()])
    res = ipilc.IPILC(WB.model, **WB.tuning).run(WB.task, 40, plant=SKEWED.plant, lambda0=WB.lambda0, adapt=ipilc.RLS())
    assert np.max(np.abs(host - res.errors)) <= 1e-9 * res.errors[0]
