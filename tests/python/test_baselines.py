"""Lifted-model baselines (conventions §5) against numbers worked out by hand, and their failure modes."""

import numpy as np
import pytest

import ipilc
from ipilc import baselines

# Tiny model for the hand examples: y(t) = 0.5 y(t-1) + u(t-1), so g_1 = 1, g_2 = 0.5, g_3 = 0.25.
TINY = ipilc.Carima([-0.5], [1.0])
TWO_POINTS = ipilc.PointToPoint([1, 2], [1.0, 1.0], T=2)  # G_p = [[1, 0], [0.5, 1]]
ONE_POINT = ipilc.PointToPoint([2], [1.0], T=2)  # G_p = [[0.5, 1]]


def test_lifted_matrix_by_hand_and_against_the_plant():
    G = baselines.lifted_matrix(TINY, 3)
    np.testing.assert_array_equal(G, [[1, 0, 0], [0.5, 1, 0], [0.25, 0.5, 1]])
    case = ipilc.paper_case("stable")
    u = np.random.default_rng(3).standard_normal(100)
    G = baselines.lifted_matrix(case.model, 100)
    np.testing.assert_allclose(G @ u, case.model.simulate(u)[1:], rtol=1e-12, atol=1e-12)  # lfilter path
    np.testing.assert_array_equal(baselines.point_rows(case.model, case.task), G[case.task.times - 1])
    np.testing.assert_array_equal(baselines.point_rows(case.model, case.task, lifted="full"), G[case.task.times - 1])


def test_gradient_two_iterations_by_hand():
    # beta = 0.5, y_r = [1, 1]; L = 0.5 G_p' = 0.5 [[1, 0.5], [0, 1]]
    # k=1: u = 0.5 [1.5, 1] = [0.75, 0.5]; y(1) = 0.75, y(2) = 0.375 + 0.5 = 0.875; e = [0.25, 0.125]
    # k=2: u += 0.5 [0.25 + 0.0625, 0.125] -> [0.90625, 0.5625]; y(1) = 0.90625,
    #      y(2) = 0.453125 + 0.5625 = 1.015625; e = [0.09375, -0.015625]
    r = baselines.GradientP2P(TINY, beta=0.5).run(TWO_POINTS, 2)
    np.testing.assert_allclose(r.u, [[0.75, 0.5], [0.90625, 0.5625]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.y, [[0, 0.75, 0.875], [0, 0.90625, 1.015625]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.point_errors, [[0.25, 0.125], [0.09375, -0.015625]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.errors, [0.078125, 0.009033203125], rtol=1e-14)


def test_gradient_default_beta_by_hand():
    # G_p G_p' = [[1, 0.5], [0.5, 1.25]]: trace 2.25, det 1, largest eigenvalue (2.25 + sqrt(2.25^2 - 4)) / 2
    beta = 2.0 / (2.25 + np.sqrt(1.0625))
    r = baselines.GradientP2P(TINY).run(TWO_POINTS, 1)
    np.testing.assert_allclose(r.u[0], beta * np.array([1.5, 1.0]), rtol=1e-14)
    # with one point the default step is dead-beat: e_1 = (1 - beta ||G_p||^2) y_r = 0
    assert baselines.GradientP2P(TINY).run(ONE_POINT, 1).errors[0] < 1e-30


def test_norm_optimal_two_iterations_by_hand():
    # q = r = 1: M = I + G_p G_p' = [[2, 0.5], [0.5, 2.25]], det 17/4, M^-1 = [[9, -2], [-2, 8]] / 17
    # k=1: M^-1 y_r = [7, 6]/17, u = G_p' [7, 6]/17 = [10, 6]/17; y = [0, 10/17, 5/17 + 6/17]; e = [7, 6]/17
    # k=2: M^-1 e = [3, 2]/17, u += G_p' [3, 2]/17 = [4, 2]/17 -> [14, 8]/17; y(2) = 7/17 + 8/17; e = [3, 2]/17
    r = baselines.NormOptimalP2P(TINY).run(TWO_POINTS, 2)
    np.testing.assert_allclose(r.u, np.array([[10, 6], [14, 8]]) / 17, rtol=1e-14)
    np.testing.assert_allclose(r.y, np.array([[0, 10, 11], [0, 14, 15]]) / 17, rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(r.point_errors, np.array([[7, 6], [3, 2]]) / 17, rtol=1e-13)
    np.testing.assert_allclose(r.errors, [85 / 289, 13 / 289], rtol=1e-13)


def test_norm_optimal_weights_by_hand():
    # q = 2, r = 0.5, one point: L = (1/r) G_p' / (1/q + ||G_p||^2 / r) = 2 G_p' / (0.5 + 2.5) = (2/3) G_p'
    # k=1: u = (2/3)[0.5, 1] = [1/3, 2/3]; y(2) = 1/6 + 2/3 = 5/6; e = 1/6
    # k=2: u += (2/3)(1/6)[0.5, 1] -> [7/18, 7/9]; y(1) = 7/18, y(2) = 7/36 + 28/36 = 35/36; e = 1/36
    r = baselines.NormOptimalP2P(TINY, q=2.0, r=0.5).run(ONE_POINT, 2)
    np.testing.assert_allclose(r.u, [[1 / 3, 2 / 3], [7 / 18, 7 / 9]], rtol=1e-14)
    np.testing.assert_allclose(r.y, [[0, 1 / 3, 5 / 6], [0, 7 / 18, 35 / 36]], rtol=1e-14)
    np.testing.assert_allclose(r.errors, [1 / 36, 1 / 1296], rtol=1e-12)


@pytest.mark.parametrize("cls", [baselines.GradientP2P, baselines.NormOptimalP2P])
def test_full_lifted_option_gives_the_same_run(cls):
    case = ipilc.paper_case("stable")
    rows = cls(case.model).run(case.task, 10)
    full = cls(case.model, lifted="full").run(case.task, 10)
    np.testing.assert_allclose(full.errors, rows.errors, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(full.u, rows.u, rtol=1e-12, atol=1e-14)


def test_plant_disturbance_and_keep():
    case = ipilc.paper_case("stable")
    plant = ipilc.Carima([-1.45, 0.68], [1.1, 0.45])  # differs from the model
    w = ipilc.disturbances.white(5, case.task.T, seed=7)
    r = baselines.GradientP2P(case.model).run(case.task, 5, plant=plant, disturbance=w)
    for k in range(5):
        np.testing.assert_allclose(r.y[k], plant.simulate(r.u[k], w[k]), rtol=1e-13, atol=1e-13)
    # The gain comes from the model, not the plant: u_1 = L_model e_0 with e_0 = y_r.
    np.testing.assert_allclose(r.u[0], baselines.GradientP2P(case.model).gain(case.task) @ case.task.values, rtol=1e-13)
    assert np.abs(baselines.GradientP2P(plant).gain(case.task) @ case.task.values - r.u[0]).max() > 1e-3
    np.testing.assert_allclose(r.errors, case.task.error(r.y), rtol=1e-13)
    last = baselines.GradientP2P(case.model).run(case.task, 5, plant=plant, disturbance=w, keep="last")
    assert last.y.shape == (1, case.task.T + 1) and last.u.shape == (1, case.task.T)
    np.testing.assert_array_equal(last.y[0], r.y[-1])
    np.testing.assert_array_equal(last.errors, r.errors)


def test_full_lifted_matrix_refused_above_the_memory_cap():
    model = ipilc.paper_case("stable").model
    with pytest.raises(baselines.LiftedTooLargeError, match=r"T = 10000000 needs 7\.629e\+08 MiB"):
        baselines.lifted_matrix(model, 10**7)  # 800 TB: refused before any allocation
    with pytest.raises(MemoryError):
        baselines.lifted_matrix(model, 100, max_bytes=8 * 100 * 100 - 1)
    assert baselines.lifted_matrix(model, 100, max_bytes=8 * 100 * 100).shape == (100, 100)
    task = ipilc.PointToPoint([5], [1.0], T=20000)
    with pytest.raises(ValueError, match="cap"):  # LiftedTooLargeError is also a ValueError
        baselines.GradientP2P(model, lifted="full").run(task, 1)


def test_unstable_lifted_matrix_overflows_at_t_2049():
    model = ipilc.paper_case("unstable").model  # |poles| = sqrt(2): g_t ~ 2^(t/2)
    G = baselines.lifted_matrix(model, 2048)
    assert np.all(np.isfinite(G)) and abs(G[-1, 0]) > 1e307
    with pytest.raises(baselines.LiftedOverflowError, match="g_2049"):
        baselines.lifted_matrix(model, 2049)


def test_overflowing_gain_and_output_are_errors_not_inf():
    model = ipilc.paper_case("unstable").model
    late = ipilc.PointToPoint([1970, 1980, 1990, 2000], [591.0, 594.0, 597.0, 600.0], T=2100)
    for ctl in (baselines.GradientP2P(model), baselines.NormOptimalP2P(model)):
        with pytest.raises(OverflowError, match=r"G_p G_p'"):  # g_2000 ~ 1e301 is finite, its square is not
            ctl.run(late, 2)
    with pytest.raises(baselines.LiftedOverflowError, match="plant output"):  # gain given: the batch overflows
        baselines.GradientP2P(model, beta=1e-300).run(late, 2)


@pytest.mark.parametrize("kwargs", [{"beta": 0.0}, {"beta": -1.0}, {"beta": float("nan")}, {"lifted": "half"}])
def test_gradient_rejects_bad_arguments(kwargs):
    with pytest.raises(ValueError):
        baselines.GradientP2P(TINY, **kwargs)


def test_run_rejects_bad_arguments():
    ctl = baselines.NormOptimalP2P(TINY)
    with pytest.raises(ValueError, match="disturbance must have shape"):
        ctl.run(TWO_POINTS, 2, disturbance=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="iterations"):
        ctl.run(TWO_POINTS, 0)
    with pytest.raises(ValueError, match="r must be"):
        baselines.NormOptimalP2P(TINY, r=0.0)
    with pytest.raises(ValueError, match="positive definite"):
        baselines.NormOptimalP2P(TINY, q=np.diag([1.0, -1.0])).run(TWO_POINTS, 1)
