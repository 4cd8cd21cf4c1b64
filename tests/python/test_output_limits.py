"""Output limits (Constraints y_min, y_max; conventions §10): soft constraints on the predicted
outputs of every sample's horizon, hard wherever the input bounds allow, with an exact penalty
where they cannot. A heater whose temperature overshoots its points under the unconstrained law
keeps below its limit on the model, the same run as the oracle's (a general QP solver at every
sample), and its overshoot under a gain error is reported; with several outputs, the Wood-Berry
column and random models against the oracle's block formulation."""

import warnings

import numpy as np
import pytest

import ipilc
from ipilc import Carima, Constraints, PointToPoint, _core, oracle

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


def test_wood_berry_output_limits_are_the_oracles():
    """y2 >= -1.02 on the column (its target -1; the unconstrained law overshoots to -1.107): the core's
    run is the oracle's (the block formulation, each sample's QP with its 30 output rows by Clarabel)
    to 1e-9 over 5 batches, the counts alike; on the model as its own plant the limit holds."""
    wb = ipilc.wood_berry()
    c = Constraints(y_min=[-np.inf, -1.02])
    res = ipilc.IPILC(wb.model, **wb.tuning, constraints=c).run(wb.task, 5, plant=wb.plant, lambda0=wb.lambda0)
    ref = oracle.IPILC(wb.model, **wb.tuning, constraints=c).run(wb.task, 5, plant=wb.plant, lambda0=wb.lambda0)
    assert np.max(np.abs(res.u - ref.u)) <= 1e-9 and np.max(np.abs(res.y - ref.y)) <= 1e-9
    assert np.array_equal(res.output_violations.predicted, ref.output_violations.predicted)
    assert np.array_equal(res.output_violations.measured, ref.output_violations.measured)
    free = ipilc.IPILC(wb.model, **wb.tuning).run(wb.task, 5, plant=wb.plant, lambda0=wb.lambda0)
    assert free.y[:, :, 1].min() < -1.1 and res.y[:, :, 1].min() > -1.025
    own = ipilc.IPILC(wb.model, **wb.tuning, constraints=c).run(wb.task, 10, lambda0=wb.lambda0)
    assert own.y[:, :, 1].min() >= -1.02 - 1e-12 and not own.output_violations.measured.any()


def random_mimo(r, ny, nu):
    """A random stable MIMO model (diagonal A of two poles per output, full B), a task of points on
    two outputs, and its unconstrained run's output range."""
    a = np.zeros((2, ny, ny))
    for j in range(ny):
        p1, p2 = r.uniform(0.3, 0.8, 2)
        a[0, j, j], a[1, j, j] = -(p1 + p2), p1 * p2
    model = Carima(a=a, b=r.normal(size=(2, ny, nu)))
    T = 20
    times = [int(t) for t in sorted(r.choice(np.arange(4, T + 1), size=4, replace=False))]
    per_output = [times[:2], times[2:]] + [[] for _ in range(ny - 2)]
    task = PointToPoint(per_output, [list(r.normal(size=len(t))) for t in per_output], T)
    return model, task


@pytest.mark.parametrize("seed", range(4))
def test_random_mimo_output_limits_are_the_oracles(seed):
    """Random 2x2, 3x2 and 2x3 models with output limits per output and sample that bind (inside the
    unconstrained run's range) beside input bounds: the core's run is the oracle's (a general QP
    solver at every sample) to 1e-9 over 4 batches, the counts alike, the input bounds kept."""
    r = np.random.default_rng(300 + seed)
    ny, nu = [(2, 2), (3, 2), (2, 3), (2, 2)][seed]
    model, task = random_mimo(r, ny, nu)
    free = ipilc.IPILC(model, N=6, M=2).run(task, 4)
    lo, hi = free.y.min(axis=(0, 1)), free.y.max(axis=(0, 1))  # per output
    wobble = 1.0 + 0.1 * np.sin(np.arange(task.T))
    y_max = np.outer(0.8 * hi, wobble)  # (ny, T): per output and sample, inside the free range
    y_min = np.outer(0.8 * lo, wobble)
    u_max = 1.5 * np.abs(free.u).max(axis=(0, 1))
    c = Constraints(y_min=y_min, y_max=y_max, u_min=-u_max, u_max=u_max)
    res = ipilc.IPILC(model, N=6, M=2, constraints=c).run(task, 4)
    ref = oracle.IPILC(model, N=6, M=2, constraints=c).run(task, 4)
    scale = max(1.0, np.abs(ref.u).max())
    assert np.max(np.abs(res.u - ref.u)) <= 1e-9 * scale, np.max(np.abs(res.u - ref.u))
    assert np.array_equal(res.output_violations.predicted, ref.output_violations.predicted)
    assert np.array_equal(res.output_violations.measured, ref.output_violations.measured)
    assert np.all(np.abs(res.u) <= u_max)
    assert not np.allclose(res.u, free.u)  # the limits bind


@pytest.mark.parametrize("seed", range(2))
def test_random_mimo_output_limits_the_inputs_cannot_meet_are_the_oracles(seed):
    """Output 1 held above half its unconstrained peak from t = 1, the inputs within half theirs: from
    rest no input reaches it at once, so those samples are solved soft (an LP finds the rows
    infeasible; the oracle's soft problem with the core's weights, written from conventions §10);
    the runs agree to 1e-9, the soft samples and the outputs measured past the limit alike."""
    r = np.random.default_rng(300 + seed)
    ny, nu = [(2, 2), (3, 2)][seed]
    model, task = random_mimo(r, ny, nu)
    free = ipilc.IPILC(model, N=6, M=2).run(task, 4)
    y_min = np.full((ny, task.T), -np.inf)
    y_min[0] = 0.5 * free.y[:, :, 0].max()
    u_max = 0.5 * np.abs(free.u).max(axis=(0, 1))
    c = Constraints(y_min=y_min, u_min=-u_max, u_max=u_max)
    res = ipilc.IPILC(model, N=6, M=2, constraints=c).run(task, 4)
    ref = oracle.IPILC(model, N=6, M=2, constraints=c).run(task, 4)
    assert np.max(np.abs(res.u - ref.u)) <= 1e-9 * max(1.0, np.abs(ref.u).max())
    assert np.all(res.output_violations.predicted >= 1) and np.all(res.output_violations.measured >= 1)
    assert np.array_equal(res.output_violations.predicted, ref.output_violations.predicted)
    assert np.array_equal(res.output_violations.measured, ref.output_violations.measured)
    assert np.all(np.abs(res.u) <= u_max)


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


# ---------------------------------------------------------------- one sample's QP with output rows


def rows_problem(r, Mt, nu, rows):
    """A sample problem of Mt nu moves: a coupling metric W, V*, and amplitude bounds around u(t,k-1)
    (V = 0 strictly inside them), with `rows` random output rows y_hat = f + G V."""
    nv = Mt * nu
    A = r.normal(size=(nv, nv))
    W = A @ A.T + 0.05 * np.eye(nv)
    vstar, up, u_last = 2 * r.normal(size=nv), r.normal(size=nv), r.normal(size=nu)
    room = r.uniform(0.3, 1.5, size=(2, Mt, nu))
    bounds = dict(u_min=up.reshape(Mt, nu) - room[0], u_max=up.reshape(Mt, nu) + room[1])
    G, f = r.normal(size=(rows, nv)), r.normal(size=rows)
    return W, vstar, up, u_last, bounds, G, f


def core_rows(W, vstar, up, u_last, bounds, nu, rows):
    given_ = {k: np.ravel(v) for k, v in bounds.items()}
    V, kept, iterations, solved, _, soft = _core.sample_qp(
        W, vstar, up, u_last, _core.Constraints(**given_), nu, outputs=rows
    )  # fmt: skip
    assert solved and iterations <= 8 * (W.shape[0] + len(rows[1])) + 8
    return V, soft


def oracle_rows(W, vstar, up, u_last, bounds, nu, rows):
    nan = dict(du_max=np.inf, v_max=np.inf)
    return oracle.sample_qp(W, vstar, up, u_last, **bounds, **nan, inputs=nu, outputs=rows, soft=True)


@pytest.mark.parametrize("seed", range(300))
def test_the_sample_qp_with_output_rows_is_the_general_solvers(seed):
    """Random problems of 1 to 3 inputs and 1 to 3 moves each, with output rows (one to twice as
    many as the moves, some one-sided) that a point well inside the input bounds keeps by a margin
    of 0.05: solved hard, as the oracle (Clarabel, polished) does, to 1e-8; with one row more that
    no input within the bounds can meet (its lower limit above the row's largest value over the
    box), solved soft by both, to 1e-6 (the soft problem's eps makes it less well conditioned)."""
    r = np.random.default_rng(seed)
    Mt, nu = int(r.integers(1, 4)), int(r.integers(1, 4))
    nv = Mt * nu
    rows = int(r.integers(1, 2 * nv + 1))
    W, vstar, up, u_last, bounds, G, f = rows_problem(r, Mt, nu, rows)
    vc = 0.2 * r.uniform(-1, 1, size=nv)  # inside the box (its room is at least 0.3)
    yc = f + G @ vc
    lo, hi = yc - r.uniform(0.05, 1.0, rows), yc + r.uniform(0.05, 1.0, rows)
    lo[r.random(rows) < 0.3] = -np.inf
    hi[r.random(rows) < 0.3] = np.inf
    V, soft = core_rows(W, vstar, up, u_last, bounds, nu, (G, f, lo, hi))
    ref, _, ref_soft = oracle_rows(W, vstar, up, u_last, bounds, nu, (G, f, lo, hi))
    assert not soft and not ref_soft
    assert np.max(np.abs(V - ref)) <= 1e-8 * max(1.0, np.abs(ref).max())
    # One row that cannot hold: above its largest value over the input box.
    g = r.normal(size=nv)
    box_lo, box_hi = (np.ravel(bounds[k]) - up for k in ("u_min", "u_max"))
    top = np.sum(np.maximum(g * box_lo, g * box_hi))
    rows2 = (np.r_[G, [g]], np.r_[f, 0.0], np.r_[lo, top + 0.1], np.r_[hi, np.inf])
    V, soft = core_rows(W, vstar, up, u_last, bounds, nu, rows2)
    ref, _, ref_soft = oracle_rows(W, vstar, up, u_last, bounds, nu, rows2)
    assert soft and ref_soft
    assert np.max(np.abs(V - ref)) <= 1e-6 * max(1.0, np.abs(ref).max())


@pytest.mark.parametrize("seed", range(200))
def test_more_equality_rows_than_moves_are_solved_hard(seed):
    """Degenerate rows: y_min = y_max = f + G Vc on more rows than moves (G of full column rank), Vc
    inside the input bounds: Vc is the only feasible point, so the QP is feasible and its solution
    Vc. The hard phase must not take the rows' rounding-level dependency for a proof that they are
    infeasible (conventions §10): solved hard, V = Vc to 1e-9."""
    r = np.random.default_rng(10_000 + seed)
    Mt, nu = int(r.integers(1, 3)), int(r.integers(1, 3))
    nv = Mt * nu
    rows = nv + int(r.integers(1, nv + 2))
    W, vstar, up, u_last, bounds, G, f = rows_problem(r, Mt, nu, rows)
    vc = 0.2 * r.uniform(-1, 1, size=nv)
    y = f + G @ vc
    V, soft = core_rows(W, vstar, up, u_last, bounds, nu, (G, f, y, y))
    assert not soft
    assert np.max(np.abs(V - vc)) <= 1e-9
