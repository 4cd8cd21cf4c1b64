"""Units: the sample time dt flows from the model (from_control, from_polynomials, identify) and the
task (from_seconds) to the result, its plot and table, and the saved state; a task and a model at
different rates are refused, and a delay in whole samples may be written as a float."""

import numpy as np
import pytest

from ipilc import IPILC, Carima, PointToPoint, State, analysis, baselines, identify, oracle

control = pytest.importorskip("control")
G = control.tf([2.0], [30.0, 1.0])  # the heater of docs/tuning.md
MODEL = Carima.from_control(G, delay=3, dt=0.5)
TASK = PointToPoint.from_seconds([30.0, 45.0], [50.0, 50.0], duration=45.0, dt=0.5)


def test_dt_flows_from_the_model_and_the_task_to_the_result():
    assert MODEL.dt == 0.5 and TASK.dt == 0.5 and TASK.T == 90 and TASK.times.tolist() == [60, 90]
    np.testing.assert_array_equal(TASK.seconds, [30.0, 45.0])
    res = IPILC(MODEL, N=10, M=1, S=0.1).run(TASK, 3)
    assert res.dt == 0.5
    np.testing.assert_array_equal(res.time, np.arange(91) * 0.5)
    # A task without dt takes the model's; a model without dt the task's.
    untimed = PointToPoint([60, 90], [50.0, 50.0], T=90)
    assert IPILC(MODEL, N=10, M=1, S=0.1).run(untimed, 1).dt == 0.5
    assert IPILC(Carima(MODEL.a, MODEL.b), N=10, M=1, S=0.1).run(TASK, 1).dt == 0.5
    assert IPILC(Carima(MODEL.a, MODEL.b), N=10, M=1, S=0.1).run(untimed, 1).time is None
    assert baselines.NormOptimalP2P(MODEL).run(untimed, 2).dt == 0.5
    assert oracle.IPILC(MODEL, N=10, M=1, S=0.1).run(untimed, 1).dt == 0.5


def test_the_plot_and_the_table_are_in_seconds():
    pytest.importorskip("matplotlib")
    pd = pytest.importorskip("pandas")
    res = IPILC(MODEL, N=10, M=1, S=0.1).run(TASK, 3)
    fig = res.plot()
    y_axis = fig.axes[1]
    assert y_axis.get_xlabel() == "time (s)"
    np.testing.assert_array_equal(y_axis.lines[0].get_xdata(), np.arange(91) * 0.5)
    targets = y_axis.lines[-1]
    np.testing.assert_array_equal(targets.get_xdata(), [30.0, 45.0])
    df = res.to_pandas()
    assert df.index.names == ["k", "time"] and df.attrs["dt"] == 0.5
    assert df.loc[(2, 45.0), "y"] == res.y[1, 90]
    assert isinstance(df, pd.DataFrame)
    plain = IPILC(Carima(MODEL.a, MODEL.b), N=10, M=1, S=0.1).run(PointToPoint([60, 90], [50.0, 50.0], T=90), 1)
    assert plain.to_pandas().index.names == ["k", "t"] and plain.plot().axes[1].get_xlabel() == "t (samples)"


@pytest.mark.parametrize(
    "run",
    [
        lambda task: IPILC(MODEL, N=10, M=1, S=0.1).run(task, 1),
        lambda task: IPILC(MODEL, N=10, M=1, S=0.1).online(task),
        lambda task: oracle.IPILC(MODEL, N=10, M=1, S=0.1).run(task, 1),
        lambda task: baselines.GradientP2P(MODEL).run(task, 1),
        lambda task: analysis.convergence(IPILC(MODEL, N=10, M=1, S=0.1), task),
    ],
)
def test_a_task_at_another_rate_is_refused(run):
    at_one_second = PointToPoint.from_seconds([30.0, 45.0], [50.0, 50.0], duration=45.0, dt=1.0)
    with pytest.raises(ValueError, match=r"^the task's dt = 1 s is not the model's dt = 0.5 s"):
        run(at_one_second)


def test_a_plant_at_another_rate_is_refused():
    plant = Carima.from_control(G, delay=3, dt=1.0)
    with pytest.raises(ValueError, match=r"^the plant's dt = 1 s is not the model's dt = 0.5 s"):
        IPILC(MODEL, N=10, M=1, S=0.1).run(TASK, 1, plant=plant)
    assert all(p.dt == 0.5 for p in analysis.plant_set(MODEL, gain=(0.8, 1.2), delay=(0, 1)))


def test_the_state_keeps_dt(tmp_path):
    res = IPILC(MODEL, N=10, M=1, S=0.1).run(PointToPoint([60, 90], [50.0, 50.0], T=90), 2)
    res.state.save(tmp_path / "s.npz")
    state = State.load(tmp_path / "s.npz")
    assert state.task.dt == 0.5 and state.model.dt == 0.5
    more = IPILC(MODEL, N=10, M=1, S=0.1).run(TASK, 2, state=state)
    assert more.k.tolist() == [3, 4] and more.dt == 0.5
    with pytest.raises(ValueError, match=r"dt = 1 s is not the model's"):  # the task is checked first
        IPILC(MODEL, N=10, M=1, S=0.1).run(TASK.with_dt(1.0), 2, state=state)
    untimed = IPILC(Carima(MODEL.a, MODEL.b), N=10, M=1, S=0.1)
    with pytest.raises(ValueError, match=r"this state belongs to another design or task: dt differ"):
        untimed.run(TASK.with_dt(1.0), 2, state=state)
    untimed.run(PointToPoint([60, 90], [50.0, 50.0], T=90), 2, state=state)  # dt unknown: no conflict


def test_a_version_2_state_loads_with_dt_unknown(tmp_path):
    res = IPILC(MODEL, N=10, M=1, S=0.1).run(TASK, 2)
    res.state.save(tmp_path / "s.npz")
    with np.load(tmp_path / "s.npz") as z:  # as version 2 wrote it: no dt, no channels, one lambda0
        members = {k: z[k] for k in z.files if k not in ("dt", "ny", "nu", "outputs")}
    members["lambda0"] = members["lambda0"][0]
    members["version"] = np.array(2)
    np.savez(tmp_path / "v2.npz", **members)
    old = State.load(tmp_path / "v2.npz")
    assert old.task.dt is None and old.model.dt is None
    np.testing.assert_array_equal(old.u, res.state.u)
    members["version"] = np.array(3)  # version 3 without dt is not a state
    np.savez(tmp_path / "v3.npz", **members)
    with pytest.raises(ValueError, match=r"of version 3 without its dt; this ipilc reads versions 2, 3, 4, 5"):
        State.load(tmp_path / "v3.npz")
    members["dt"] = np.array(0.5)  # version 3: dt, no channels
    np.savez(tmp_path / "v3.npz", **members)
    v3 = State.load(tmp_path / "v3.npz")
    assert (
        v3.task.dt == 0.5
        and v3.lambda0 == res.state.lambda0
        and not v3.differences(IPILC(MODEL, N=10, M=1, S=0.1), TASK, "updating", res.state.lambda0)
    )
    np.testing.assert_array_equal(v3.y, res.state.y)


def test_identify_carries_dt():
    u = np.random.default_rng(0).normal(size=(3, 90))
    y = np.array([MODEL.simulate(b) for b in u])
    fit = identify.arx(u, y, na=1, nb=1, delay=3.0, dt=0.5)
    assert fit.model.dt == 0.5 and fit.delay == 3
    np.testing.assert_allclose(fit.model.b, MODEL.b, atol=1e-12)


@pytest.mark.parametrize(
    "call",
    [
        lambda d: Carima.from_control(G, delay=d, dt=0.5),
        lambda d: identify.arx(np.ones((2, 20)), np.ones((2, 21)), na=1, nb=1, delay=d),
        lambda d: analysis.plant_set(MODEL, delay=(0, d)),
    ],
)
def test_a_delay_is_a_whole_number_of_samples(call):
    with pytest.raises(ValueError, match=r"^delay = 3.5 is not a whole number of samples$"):
        call(3.5)
    with pytest.raises(TypeError, match=r"^delay must be a whole number of samples, got True"):
        call(True)


def test_from_control_takes_a_whole_float_delay():
    assert Carima.from_control(G, delay=3.0, dt=0.5).b.tolist() == MODEL.b.tolist()
    assert repr(PointToPoint.from_seconds([1.0], [1.0], duration=2.0, dt=0.5)) == (
        "PointToPoint(times=[2], values=[1.0], T=4, dt=0.5)"
    )
    with pytest.raises(ValueError, match=r"^dt must be a positive number of seconds, got -1"):
        PointToPoint([1], [1.0], T=2, dt=-1)
