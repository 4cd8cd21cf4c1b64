"""Online for a multivariable model (docs/mimo.md): step(y) with ny values returns nu; fed the
measurements of an IPILC.run, it gives run's inputs, E_p and reference bit for bit (the Wood-Berry
column, a random 3 x 2 case with an initial batch and lambda0 per output); in a loop with a plant
simulated here it converges as run does; a lost output falls back on every input; abort_batch undoes
a batch; what is SISO only so far is refused by name, and bad samples are refused."""

import numpy as np
import pytest
from test_mimo_oracle import make_case

import ipilc

WB = ipilc.wood_berry()


def sample(plant, y, u, t):
    """y(t) of the CARIMA plant A y = B u from the past of one batch (conventions §1: from rest)."""
    A, B = plant.a_blocks, plant.b_blocks
    out = np.zeros(plant.ny)
    for i in range(1, A.shape[0] + 1):
        if t - i >= 0:
            out -= A[i - 1] @ y[t - i]
    for j in range(1, B.shape[0] + 1):
        if t - j >= 0:
            out += B[j - 1] @ u[t - j]
    return out


def drive(online, plant, iterations, lose=None, abort=None):
    """Batches of `online` on `plant`; lose(k, t, y) -> the measurement; abort: {k: t} stops batch k
    after t steps, undoes it and runs it again. Returns E_p, y, u (of the plant) and faults."""
    T, ny, nu = online.task.T, plant.ny, plant.nu
    errors, ys, us, faults = [], [], [], []
    for k in range(iterations):
        for stop in [abort[k]] if abort and k in abort else []:
            one_batch(online, plant, T, ny, nu, None, k, stop)
            online.abort_batch()
        e, y, u = one_batch(online, plant, T, ny, nu, lose, k, T + 1)
        errors.append(e)
        ys.append(y)
        us.append(u)
        faults.append(online.faults)
    return np.array(errors), np.array(ys), np.array(us), np.array(faults)


def one_batch(online, plant, T, ny, nu, lose, k, stop):
    online.begin_batch()
    y, u = np.zeros((T + 1, ny)), np.zeros((T, nu))
    for t in range(min(stop, T + 1)):
        y[t] = sample(plant, y, u, t)
        meas = lose(k, t, y[t].copy()) if lose else y[t]
        if t < T:
            u[t] = online.step(meas)
        else:
            return online.end_batch(meas), y, u
    return None, y, u


def replay(online, res):
    """Feed `online` the measurements of each batch of `res` (IPILC.run); its inputs, E_p and the
    reference r(., k+1) after each batch (res.reference[k] is the r(., k) batch k ran with)."""
    T = online.task.T
    errors, us, refs = [], [], []
    for k in range(len(res.errors)):
        online.begin_batch()
        us.append([online.step(res.y[k, t]) for t in range(T)])
        errors.append(online.end_batch(res.y[k, T]))
        refs.append(online.reference)
    return np.array(errors), np.array(us), np.array(refs)


@pytest.mark.parametrize("reference", ["updating", "fixed"])
def test_wood_berry_online_is_run(reference):
    ctl = ipilc.IPILC(WB.model, **WB.tuning)
    K = 12
    res = ctl.run(WB.task, K, plant=WB.plant, reference=reference)
    online = ctl.online(WB.task, reference=reference)
    errors, u, r = replay(online, res)
    assert np.array_equal(errors, res.errors) and np.array_equal(u, res.u) and np.array_equal(r[:-1], res.reference[1:])
    assert online.y.shape == (WB.task.T + 1, 2) and online.u.shape == (WB.task.T, 2)
    assert np.array_equal(online.y, res.y[-1]) and np.array_equal(online.u, res.u[-1])
    assert res.errors[-1] < 1e-3 * res.errors[0]  # a run that learns, UR and FR
    # In a loop with the column simulated here (its own rounding): the same run to rounding.
    looped, _, _, faults = drive(ctl.online(WB.task, reference=reference), WB.plant, K)
    assert np.allclose(looped, res.errors, rtol=1e-9, atol=0) and not faults.any()


def test_random_3x2_online_is_run_with_an_initial_batch_and_lambda0_per_output():
    (a, b, points, T, N, M, Q, S), kw = make_case(3, 3, 2, delays=True, mismatch=True, initial="batch")
    model, plant = ipilc.Carima(a, b), ipilc.Carima(*kw["plant"])
    task = ipilc.PointToPoint([list(t) for t, _ in points], [list(v) for _, v in points], T)
    ctl = ipilc.IPILC(model, N=N, M=M, Q=Q, S=S)
    opts = dict(lambda0=kw["lambda0"], initial_reference="linear", initial_batch=kw["initial_batch"])
    res = ctl.run(task, 6, plant=plant, **opts)
    errors, u, r = replay(ctl.online(task, **opts), res)
    assert np.array_equal(errors, res.errors) and np.array_equal(u, res.u) and np.array_equal(r[:-1], res.reference[1:])
    assert np.ptp(res.errors) > 1e-6  # a run that moves


def test_a_lost_output_falls_back_on_every_input_and_abort_undoes_a_batch():
    ctl = ipilc.IPILC(WB.model, **WB.tuning)
    K = 5

    def lose(k, t, y):
        if k == 3 and t in (5, 20):  # y2 at t = 5; y1 at t = 20, a critical time of both outputs
            y[1 if t == 5 else 0] = np.nan
        return y

    clean = drive(ctl.online(WB.task), WB.plant, K)
    online = ctl.online(WB.task)
    errors, _, u, faults = drive(online, WB.plant, K, lose=lose, abort={1: 30})
    assert np.array_equal(errors[:3], clean[0][:3]) and np.array_equal(u[:3], clean[2][:3])  # abort: as if never run
    assert faults.tolist() == [0, 0, 0, 2, 0] and np.isnan(errors[3]) and np.isfinite(errors[4])
    assert np.array_equal(u[3, 5], u[2, 5]) and np.array_equal(u[3, 20], u[2, 20])  # u(t, k-1), both inputs
    assert not np.array_equal(u[3, 6], u[2, 6])  # the next sample learns again


def test_online_refuses_by_name():
    ctl = ipilc.IPILC(WB.model, **WB.tuning)
    online = ctl.online(WB.task)
    online.begin_batch()
    with pytest.raises(ValueError, match="y must have 2 values, one per output"):
        online.step([0.0])
    with pytest.raises(ValueError, match="y must have 2 values"):
        online.step(0.0)
    assert online.step([0.0, 0.0]).shape == (2,)
    with pytest.raises(ValueError, match="u must have 2 values, one per input"):
        online.applied([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="applied"):
        online.applied([np.inf, 0.0])
    with pytest.raises(RuntimeError, match="end_batch"):
        online.end_batch([0.0, 0.0])
    online.abort_batch()
    with pytest.raises(ValueError, match="SISO only"):
        online.state()
    with pytest.raises(ValueError, match="SISO only"):
        ctl.online(WB.task, adapt=ipilc.RLS())
    siso = ipilc.IPILC(ipilc.Carima([-0.5], [1.0]), N=2, M=1).online(ipilc.PointToPoint([3], [1.0], T=5))
    siso.begin_batch()
    with pytest.raises(TypeError, match="real number"):
        siso.step([0.0, 0.0])
