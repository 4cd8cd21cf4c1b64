"""Online for a multivariable model (docs/mimo.md): step(y) with ny values returns nu; fed the
measurements of an IPILC.run, it gives run's inputs, E_p and reference bit for bit (the Wood-Berry
column, a random 3 x 2 case with an initial batch and lambda0 per output); in a loop with a plant
simulated here it converges as run does; a lost output falls back on every input; abort_batch undoes
a batch; its state (save, load, pickle) restarts it bit for bit; what is SISO only so far is
refused by name, and bad samples are refused."""

from types import SimpleNamespace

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
    siso = ipilc.IPILC(ipilc.Carima([-0.5], [1.0]), N=2, M=1).online(ipilc.PointToPoint([3], [1.0], T=5))
    siso.begin_batch()
    with pytest.raises(TypeError, match="real number"):
        siso.step([0.0, 0.0])


def test_state_restarts_run_and_online_bit_for_bit(tmp_path):
    """Result.state and Online.state() of a multivariable run, saved and loaded (and pickled), go on
    as the run that never stopped; lambda0 per output is part of the state's identity."""
    import pickle

    ctl = ipilc.IPILC(WB.model, **WB.tuning)
    lam = [-0.6, -0.9]
    full = ctl.run(WB.task, 10, plant=WB.plant, lambda0=lam)
    first = ctl.run(WB.task, 4, plant=WB.plant, lambda0=lam)
    assert first.state.y.shape == (61, 2) and first.state.u.shape == (60, 2) and first.state.reference.shape == (61, 2)
    first.state.save(tmp_path / "s.npz")
    loaded = ipilc.State.load(tmp_path / "s.npz")
    assert np.array_equal(loaded.lambda0, lam) and loaded.model.ny == 2 and loaded.task.ny == 2
    for name in ("y", "u", "reference", "Q", "S"):
        assert np.array_equal(getattr(loaded, name), getattr(first.state, name))
    rest = ctl.run(WB.task, 6, plant=WB.plant, lambda0=lam, state=loaded)
    assert np.array_equal(rest.errors, full.errors[4:]) and np.array_equal(rest.u, full.u[4:])
    assert rest.k.tolist() == list(range(5, 11))
    online = pickle.loads(pickle.dumps(ctl.online(WB.task, lambda0=lam, state=loaded)))
    errors, u, _ = replay(online, SimpleNamespace(errors=full.errors[4:], y=full.y[4:]))  # batches 5..10
    assert np.array_equal(errors, full.errors[4:]) and np.array_equal(u, full.u[4:])
    assert np.array_equal(online.state().u, full.u[-1])
    with pytest.raises(ValueError, match="lambda0 differ"):
        ctl.run(WB.task, 2, plant=WB.plant, state=loaded)  # the default lambda0, not the state's
    siso = ipilc.paper_case("stable")
    with pytest.raises(ValueError, match="2 output\\(s\\) and 2 input\\(s\\), the design's has 1 and 1"):
        ipilc.IPILC(siso.model, **siso.tuning).run(siso.task, 2, state=loaded)


def test_a_multivariable_state_file_is_checked_by_its_channels(tmp_path):
    """A version-4 file's arrays are sized by its ny, nu and checked before they are used: a y of one
    output's length, channels out of range, a version 3 with a rate per output, a version 4 without
    its channels, a point of an output the model does not have or out of order, a model that is not
    whole blocks; a member whose header claims more data than it holds is refused before it is read;
    the loaded state's task, model and limits are the saved ones."""
    ctl = ipilc.IPILC(WB.model, **WB.tuning)
    path = tmp_path / "s.npz"
    ctl.run(WB.task, 2, plant=WB.plant).state.save(path)
    with np.load(path) as f:
        d = dict(f)
    assert d["y"].shape == (61 * 2,) and int(d["ny"]) == 2 and d["outputs"].tolist() == [0, 1, 0, 1, 0, 1]
    for name, change, message in (
        ("short", {"y": d["y"][:61]}, "y has shape \\(61,\\), its sizes need \\(122,\\)"),
        ("wide", {"ny": np.array(5000)}, "channels are out of range: ny = 5000"),
        ("old", {"version": np.array(3)}, "its lambda0 is float64 of shape \\(2,\\), not float64 with 0 axes"),
        ("channels lost", {"version": np.array(4)}, "version 4 without its ny, nu, outputs"),
        ("other output", {"outputs": np.array([0, 1, 0, 1, 0, 2])}, "outputs outside 0..1"),
        ("out of order", {"outputs": np.array([1, 0, 0, 1, 0, 1])}, "not in order of time and output"),
        ("no data", {"y": np.zeros(0)}, "y has shape \\(0,\\)"),
        ("ragged a", {"a": d["a"][:3]}, "not whole blocks: 3 values of A in blocks of 4"),
    ):
        members = {**d, **change}
        if name == "channels lost":
            members = {k: v for k, v in members.items() if k not in ("ny", "nu", "outputs")}
        np.savez(tmp_path / f"{name}.npz", **members)
        with pytest.raises(ValueError, match=message):
            ipilc.State.load(tmp_path / f"{name}.npz")
    saved = ctl.run(WB.task, 2, plant=WB.plant).state
    loaded = ipilc.State.load(path)
    assert all(np.array_equal(a, b) for a, b in zip(loaded.task.flat(), saved.task.flat()))
    assert loaded.task.T == saved.task.T and loaded.task.dt == saved.task.dt == loaded.model.dt
    assert np.array_equal(loaded.model.a_blocks, saved.model.a_blocks)
    assert np.array_equal(loaded.model.b_blocks, saved.model.b_blocks)
    assert np.array_equal(loaded.limits, saved.limits) and loaded.limits.shape == (4, 120)
    # A y whose header claims (T+1) ny values but holds none: refused by its size before it is read.
    import zipfile

    hollow = tmp_path / "hollow.npz"
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(hollow, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "y.npy":
                data = data[: len(data) - 8 * 122]  # the header alone
            dst.writestr(info, data)
    with pytest.raises(ValueError, match="its y takes .* bytes, its shape needs"):
        ipilc.State.load(hollow)


def test_noise_and_gamma_online_is_run():
    """Measurement noise (run's noise=, y_measured) and a learning gain below 1: Online fed run's
    measured outputs gives run's inputs and E_p bit for bit; the plant's outputs are run's y."""
    ctl = ipilc.IPILC(WB.model, N=WB.tuning["N"], M=WB.tuning["M"], Q=WB.tuning["Q"], S=WB.tuning["S"], gamma=0.6)
    K, T = 6, WB.task.T
    noise = 0.01 * np.random.default_rng(4).standard_normal((K, T + 1, 2))
    res = ctl.run(WB.task, K, plant=WB.plant, noise=noise)
    assert np.allclose(res.y_measured, res.y + noise, rtol=0, atol=1e-15)  # the plant's y, plus the noise
    errors, u, _ = replay(ctl.online(WB.task), SimpleNamespace(errors=res.errors, y=res.y_measured))
    assert np.array_equal(errors, res.errors) and np.array_equal(u, res.u)
    assert not np.array_equal(res.u, ctl.run(WB.task, K, plant=WB.plant).u)  # the noise is in the loop


def test_a_multivariable_run_is_sized_before_it_starts():
    """check_memory for ny outputs and nu inputs: the step's multiply-adds are Wood-Berry's 92, and
    a run whose arrays cannot fit is refused before it starts."""
    case = WB.tuning
    assert ipilc._core.step_cost(WB.model.n, WB.model.m, case["N"], case["M"], False, 2, 2) == 92
    assert ipilc._core.step_cost(2, 2, 4, 3, False) == 7  # SISO: N + n + m - 1
    values, work = ipilc._core.setup_cost(WB.model.n, WB.model.m, case["N"], case["M"], WB.task.T, False, 2, 2)
    assert values == 15 * 2 * 2 + 15 * 2 * 15 * 2 + (1 * 2 + 7 * 2) * 15 * 2  # g, k, cy and cv
    assert work > ipilc._core.setup_cost(WB.model.n, WB.model.m, case["N"], case["M"], WB.task.T, False)[1]
    with pytest.raises(ValueError, match="need .* GiB for y, u and r"):
        ipilc.IPILC(WB.model, **WB.tuning).run(WB.task, 10**9, plant=WB.plant)
