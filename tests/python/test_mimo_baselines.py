"""The lifted baselines for multivariable models (issue 23 item 5): the block lifted matrix against unit-pulse
simulations, the runs against the plant, convergence on a random 2x2 and on Wood-Berry, a decoupled 2x2
against two SISO runs, and the errors."""

import math

import numpy as np
import pytest

import ipilc
from ipilc import baselines

RUNS = [baselines.GradientP2P, baselines.NormOptimalP2P]


def random_model(rng, ny, nu, n=2, m=3, radius=0.8):
    """A stable model with a full (non-diagonal) A: the MIMO simulate's general recursion."""
    while True:
        a = 0.4 * rng.standard_normal((n, ny, ny))
        companion = np.zeros((n * ny, n * ny))
        companion[:ny] = -np.concatenate(a, axis=1)
        companion[ny:, :-ny] = np.eye((n - 1) * ny)
        if np.abs(np.linalg.eigvals(companion)).max() < radius:
            return ipilc.Carima(a, rng.standard_normal((m, ny, nu)))


def pulse_matrix(model, T):
    """G column by column: column t nu + i is y(1..T), stacked time-major, for a unit pulse u_i(t) = 1."""
    G = np.zeros((T * model.ny, T * model.nu))
    for t in range(T):
        for i in range(model.nu):
            u = np.zeros((T, model.nu))
            u[t, i] = 1.0
            G[:, t * model.nu + i] = model.simulate(u)[1:].ravel()
    return G


# Wood-Berry (docs/mimo.md, the spec's formulas): first-order lags K (1 - p) q^-(1+d), p = exp(-1/tau), dt = 1 min.
def _p(tau):
    return math.exp(-1.0 / tau)


def _lag(K, tau, d, other=None):
    """K (1 - p) q^-(1+d) as b_1, b_2, ..; times (1 - p_other q^-1) if given."""
    b = [0.0] * d + [K * (1.0 - _p(tau))]
    if other is None:
        return b
    return [x - _p(other) * y for x, y in zip(b + [0.0], [0.0] + b)]


WB_MODEL = ipilc.Carima(  # one first-order denominator per row, the row's own diagonal time constant
    a=[[-_p(16.7)], [-_p(14.4)]],
    b=[[_lag(12.8, 16.7, 1), _lag(-18.9, 16.7, 3)], [_lag(6.6, 14.4, 7), _lag(-19.4, 14.4, 3)]],
)
WB_COLUMN = ipilc.Carima(  # the exact column: each row over the product of its channels' denominators
    a=[[-(_p(16.7) + _p(21.0)), _p(16.7) * _p(21.0)], [-(_p(10.9) + _p(14.4)), _p(10.9) * _p(14.4)]],
    b=[[_lag(12.8, 16.7, 1, 21.0), _lag(-18.9, 21.0, 3, 16.7)], [_lag(6.6, 10.9, 7, 14.4), _lag(-19.4, 14.4, 3, 10.9)]],
)
WB_TASK = ipilc.PointToPoint([[20, 40, 60], [20, 40, 60]], [[1.0, 1.0, 1.0], [-1.0, -1.0, -1.0]], 60)

RNG_MODEL = random_model(np.random.default_rng(23), 2, 2)
RNG_PLANT = random_model(np.random.default_rng(24), 2, 2)
RNG_TASK = ipilc.PointToPoint([[6, 15, 24], [10, 24]], [[1.0, -0.5, 2.0], [0.5, -1.0]], 30)


def test_wood_berry_from_the_formulas():
    np.testing.assert_array_equal(WB_MODEL.delays, [[1, 3], [7, 3]])
    np.testing.assert_array_equal(WB_COLUMN.delays, [[1, 3], [7, 3]])
    # The column's steady-state gains are the paper's K: sum(b) / (1 + sum(a)) per channel.
    gain = WB_COLUMN.b_blocks.sum(axis=0) / (1.0 + WB_COLUMN.a_blocks.sum(axis=0).diagonal())[:, None]
    np.testing.assert_allclose(gain, [[12.8, -18.9], [6.6, -19.4]], rtol=1e-12)


@pytest.mark.parametrize(
    "model",
    [
        RNG_MODEL,
        random_model(np.random.default_rng(1), 2, 1),
        random_model(np.random.default_rng(2), 1, 2),
        random_model(np.random.default_rng(3), 3, 2, n=1, m=2),
        WB_MODEL,
        WB_COLUMN,
    ],
    ids=["2x2", "2x1", "1x2", "3x2", "wood-berry", "wood-berry-column"],
)
def test_block_lifted_matrix_against_unit_pulses(model):
    T = 25
    G = baselines.lifted_matrix(model, T)
    assert G.shape == (T * model.ny, T * model.nu)
    P = pulse_matrix(model, T)
    np.testing.assert_allclose(G, P, rtol=1e-12, atol=1e-12 * np.abs(P).max())
    assert np.all(np.triu(G.reshape(T, model.ny, T, model.nu).transpose(1, 3, 0, 2), 1) == 0)  # causal
    # The point rows, from the Markov blocks only and from the full matrix, are G's rows in flat() order.
    times = [[3, 11, 25]] + [[5 + j, 20] for j in range(1, model.ny)]  # shared and separate times
    task = ipilc.PointToPoint(times, [[1.0] * len(t) for t in times], T)
    times, outputs, _ = task.flat()
    rows = baselines.point_rows(model, task)
    assert rows.shape == (task.s, T * model.nu)
    np.testing.assert_allclose(rows, P[(times - 1) * model.ny + outputs], rtol=1e-12, atol=1e-12 * np.abs(P).max())
    np.testing.assert_array_equal(baselines.point_rows(model, task, lifted="full"), G[(times - 1) * model.ny + outputs])


def test_lifted_matrix_of_a_free_output_task_and_a_late_point_only():
    task = ipilc.PointToPoint([[], [12]], [[], [1.0]], 30)  # output 0 free; the rows need g_1..g_12 only
    rows = baselines.point_rows(RNG_MODEL, task)
    np.testing.assert_allclose(rows, pulse_matrix(RNG_MODEL, 30)[[11 * 2 + 1]], rtol=1e-12, atol=1e-13)
    assert np.all(rows[:, 12 * 2 :] == 0)


@pytest.mark.parametrize("cls", RUNS)
def test_runs_against_the_plant(cls):
    K = 4
    w = 0.01 * np.random.default_rng(5).standard_normal((K, RNG_TASK.T + 1, 2))
    ctl = cls(RNG_MODEL)
    res = ctl.run(RNG_TASK, K, plant=RNG_PLANT, disturbance=w)
    assert res.y.shape == (K, 31, 2) and res.u.shape == (K, 30, 2) and res.point_errors.shape == (K, 5)
    for k in range(K):
        np.testing.assert_allclose(res.y[k], RNG_PLANT.simulate(res.u[k], w[k]), rtol=0, atol=1e-10)
    times, outputs, values = RNG_TASK.flat()
    np.testing.assert_allclose(res.point_errors, values - res.y[:, times, outputs], rtol=0, atol=1e-14)
    np.testing.assert_allclose(res.errors, RNG_TASK.error(res.y), rtol=1e-13)  # E_p summed over outputs
    # u_1 = L y_r, u stacked time-major; u_k = u_{k-1} + L e_{k-1}.
    L = ctl.gain(RNG_TASK)
    assert L.shape == (60, 5)
    np.testing.assert_allclose(res.u[0].ravel(), L @ values, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(res.u[2].ravel() - res.u[1].ravel(), L @ res.point_errors[1], rtol=1e-12, atol=1e-14)
    # Without plant and disturbance: y(1..T) = G u stacked time-major, G the block lifted matrix.
    free = ctl.run(RNG_TASK, 2)
    G = baselines.lifted_matrix(RNG_MODEL, RNG_TASK.T)
    np.testing.assert_allclose(G @ free.u[1].ravel(), free.y[1, 1:].ravel(), rtol=1e-12, atol=1e-12)
    last = ctl.run(RNG_TASK, K, plant=RNG_PLANT, disturbance=w, keep="last")
    assert last.y.shape == (1, 31, 2) and last.u.shape == (1, 30, 2)
    np.testing.assert_array_equal(last.y[0], res.y[-1])
    np.testing.assert_array_equal(last.errors, res.errors)


@pytest.mark.parametrize("cls, K, tol", [(baselines.GradientP2P, 300, 1e-12), (baselines.NormOptimalP2P, 30, 1e-25)])
def test_convergence_on_a_random_2x2(cls, K, tol):
    res = cls(RNG_MODEL).run(RNG_TASK, K)
    start = float(np.sum(RNG_TASK.flat()[2] ** 2))
    assert res.errors[0] < start and res.errors[-1] < tol * start
    assert np.all(np.diff(res.errors) <= 1e-28)  # model = plant: the point error never grows


def test_gradient_on_wood_berry_follows_its_point_iteration():
    """Model = plant: e_k = (I - beta G_p G_p')^k y_r, G_p from the unit pulses, beta = 1 / ||G_p||^2."""
    res = baselines.GradientP2P(WB_MODEL).run(WB_TASK, 500)
    times, outputs, values = WB_TASK.flat()
    Gp = pulse_matrix(WB_MODEL, WB_TASK.T)[(times - 1) * 2 + outputs]
    W = np.eye(6) - Gp @ Gp.T / np.linalg.norm(Gp, 2) ** 2
    e, predicted = values.copy(), []
    for _ in range(500):
        e = W @ e
        predicted.append(e)
    np.testing.assert_allclose(res.point_errors, predicted, rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.errors[[0, 49, 499]], [5.54, 0.121, 1.57e-15], rtol=5e-3)
    assert np.all(np.diff(res.errors) <= 0)


@pytest.mark.parametrize("plant", [WB_MODEL, WB_COLUMN], ids=["model", "column"])
def test_convergence_on_wood_berry(plant):
    """The first-order-per-row model against itself and against the exact column (docs/mimo.md)."""
    grad = baselines.GradientP2P(WB_MODEL).run(WB_TASK, 500, plant=plant)
    assert grad.errors[0] < 6.0 and grad.errors[99] < 3e-3 and grad.errors[-1] < 2e-15
    assert np.all(np.diff(grad.errors) <= 0)
    norm = baselines.NormOptimalP2P(WB_MODEL).run(WB_TASK, 50, plant=plant)
    assert norm.errors[0] < 1.0 and norm.errors[9] < 1e-7 and norm.errors[-1] < 1e-27
    assert np.all(np.diff(norm.errors) <= 1e-28)
    assert np.abs(norm.u[-1]).max() < 0.55  # the inputs that hold both compositions


def test_decoupled_2x2_is_two_siso_runs():
    a1, a2, b1, b2 = [-1.5, 0.7], [-0.6], [1.0, 0.5], [0.0, 0.8, -0.3]
    mimo = ipilc.Carima(a=[a1, a2], b=[[b1, [0.0]], [[0.0], b2]])
    plant = ipilc.Carima(a=[[-1.45, 0.68], [-0.62]], b=[[[1.1, 0.45], [0.0]], [[0.0], [0.0, 0.75, -0.3]]])
    sisos = [ipilc.Carima(a1, b1), ipilc.Carima(a2, b2)]
    splants = [ipilc.Carima([-1.45, 0.68], [1.1, 0.45]), ipilc.Carima([-0.62], [0.0, 0.75, -0.3])]
    t1, v1, t2, v2 = [8, 20, 35], [1.0, -0.5, 2.0], [5, 20, 40], [0.3, 1.0, -1.0]
    task = ipilc.PointToPoint([t1, t2], [v1, v2], 40)
    tasks = [ipilc.PointToPoint(t1, v1, 40), ipilc.PointToPoint(t2, v2, 40)]
    K = 12
    w = 0.01 * np.random.default_rng(9).standard_normal((K, 41, 2))
    _, outputs, _ = task.flat()
    # The default step is one for the whole plant: 1 / the larger of the two ||G_p||^2.
    beta = min(baselines.GradientP2P(s).step_size(baselines.point_rows(s, t)) for s, t in zip(sisos, tasks))
    assert baselines.GradientP2P(mimo).step_size(baselines.point_rows(mimo, task)) == pytest.approx(beta, rel=1e-13)
    cases = [
        (baselines.GradientP2P(mimo), [baselines.GradientP2P(s, beta=beta) for s in sisos]),
        (baselines.NormOptimalP2P(mimo, r=0.5), [baselines.NormOptimalP2P(s, r=0.5) for s in sisos]),
        (
            baselines.NormOptimalP2P(mimo, q=[2.0, 0.25]),
            [baselines.NormOptimalP2P(s, q=q) for s, q in zip(sisos, [2.0, 0.25])],
        ),
    ]
    for ctl, singles in cases:
        res = ctl.run(task, K, plant=plant, disturbance=w)
        total = np.zeros(K)
        for j, (single, t, p) in enumerate(zip(singles, tasks, splants)):
            one = single.run(t, K, plant=p, disturbance=w[:, :, j])
            np.testing.assert_allclose(res.y[:, :, j], one.y, rtol=0, atol=1e-12)
            np.testing.assert_allclose(res.u[:, :, j], one.u, rtol=0, atol=1e-12)
            np.testing.assert_allclose(res.point_errors[:, outputs == j], one.point_errors, rtol=0, atol=1e-12)
            total += one.errors
        np.testing.assert_allclose(res.errors, total, rtol=1e-12, atol=1e-24)


def test_wrong_number_of_outputs_is_refused():
    siso_task = ipilc.PointToPoint([10, 20], [1.0, 1.0], 30)
    three = ipilc.PointToPoint([[10], [20], []], [[1.0], [1.0], []], 30)
    for task, said in ((siso_task, r"task has points for 1 output\(s\) and the model has 2"), (three, "3 output")):
        for cls in RUNS:
            with pytest.raises(ValueError, match=said):
                cls(RNG_MODEL).run(task, 2)
            with pytest.raises(ValueError, match=said):
                cls(RNG_MODEL).gain(task)
        for lifted in baselines.LIFTED:
            with pytest.raises(ValueError, match=said):
                baselines.point_rows(RNG_MODEL, task, lifted)
    with pytest.raises(ValueError, match=r"task has points for 2 output\(s\) and the model has 1"):
        baselines.NormOptimalP2P(ipilc.Carima([-0.5], [1.0])).run(RNG_TASK, 2)
    with pytest.raises(ValueError, match="plant has 2 output"):
        baselines.GradientP2P(RNG_MODEL).run(RNG_TASK, 2, plant=random_model(np.random.default_rng(4), 2, 1))


def test_other_mimo_errors():
    ctl = baselines.NormOptimalP2P(RNG_MODEL)
    with pytest.raises(ValueError, match=r"disturbance must have shape \(2, 31, 2\)"):
        ctl.run(RNG_TASK, 2, disturbance=np.zeros((2, 31)))
    with pytest.raises(ValueError, match=r"u_max must be a scalar, one value per input"):
        baselines.ConstrainedNormOptimalP2P(RNG_MODEL, ipilc.Constraints(u_max=[1.0, 1.0, 1.0]))
    for q in ([1.0], [1.0, -1.0], [1.0, np.nan]):
        with pytest.raises(ValueError, match="ny = 2 positive finite values"):
            baselines.NormOptimalP2P(RNG_MODEL, q=q)
    assert repr(baselines.NormOptimalP2P(RNG_MODEL, q=[2.0, 0.5])).endswith("q=[2, 0.5], r=1, lifted='rows')")
    with pytest.raises(ValueError, match=r"\(5, 5\)"):  # a full Q is over the points
        baselines.NormOptimalP2P(RNG_MODEL, q=np.eye(4)).run(RNG_TASK, 1)
    with pytest.raises(baselines.LiftedTooLargeError, match=r"8 T\^2 ny nu bytes, ny = 2, nu = 2"):
        baselines.lifted_matrix(WB_MODEL, 10**6)
    assert baselines.lifted_matrix(WB_MODEL, 50, max_bytes=8 * 100 * 100).shape == (100, 100)
    with pytest.raises(MemoryError):
        baselines.lifted_matrix(WB_MODEL, 50, max_bytes=8 * 100 * 100 - 1)


def test_unstable_mimo_markov_blocks_overflow_as_an_error():
    model = ipilc.Carima(-2.0 * np.eye(2)[None], np.array([[[1.0, 0.5], [0.0, 1.0]]]))  # g_j = 2^(j-1) B_1
    assert np.isfinite(baselines.lifted_matrix(model, 1024)).all()
    with pytest.raises(baselines.LiftedOverflowError, match=r"g_1025 .*\|g_1024\| = 8\.99e\+307"):
        baselines.lifted_matrix(model, 1025)
    late = ipilc.PointToPoint([[1030], [1030]], [[1.0], [1.0]], 1040)
    with pytest.raises(baselines.LiftedOverflowError, match="g_1025"):
        baselines.GradientP2P(model).run(late, 1)
