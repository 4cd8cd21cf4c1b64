"""ipilc.identify: ARX from batches. Noise-free data give the parameters back; with noise the
estimate is calibrated (the truth inside 4 standard deviations over many seeds); the increment fit
is blind to a disturbance that repeats every batch; bad data are named."""

import numpy as np
import pytest

import ipilc
from ipilc import identify

PLANTS = [  # (a, b incl. the dead-time zeros): orders 1-4, with and without dead time
    ([-0.8], [0.5]),
    ([-1.5, 0.7], [1.0, 0.5]),
    ([-0.9], [0.0, 0.0, 0.3, 0.2]),
    ([-1.2, 0.5, -0.1], [0.0, 0.8, 0.3]),
    ([-1.0, 0.6, -0.2, 0.05], [0.2, 0.4, 0.1, 0.05]),
]


def delay_of(b):
    return int(np.flatnonzero(np.asarray(b) != 0)[0])


def batches(plant, K, T, rng, sigma=0.0, repeat=None):
    """K batches from rest with random inputs; e of std sigma through 1/A, plus a repeating w."""
    U = rng.normal(size=(K, T))
    Y = np.array(
        [
            plant.simulate(
                u, (sigma * rng.normal(size=T + 1) if sigma else np.zeros(T + 1)) + (0 if repeat is None else repeat)
            )
            for u in U
        ]
    )
    return U, Y


@pytest.mark.parametrize("a, b", PLANTS)
def test_noise_free_data_give_the_parameters_back(a, b):
    plant = ipilc.Carima(a, b)
    U, Y = batches(plant, 3, 60, np.random.default_rng(1))
    d = delay_of(b)
    res = identify.arx(U, Y, na=len(a), nb=len(b) - d, delay=d)
    np.testing.assert_allclose(res.parameters, np.r_[a, b[d:]], rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.model.b, b, atol=1e-10)
    assert res.fit > 100 - 1e-6 and res.sigma < 1e-9


@pytest.mark.parametrize("a, b", PLANTS[:4])
def test_the_covariance_is_calibrated(a, b):
    """Over 200 seeds, every true parameter lies within 4 standard deviations of its estimate in
    all but a handful, and the normalised errors have a spread near 1."""
    plant = ipilc.Carima(a, b)
    d = delay_of(b)
    truth = np.r_[a, b[d:]]
    z = []
    for seed in range(200):
        U, Y = batches(plant, 2, 80, np.random.default_rng(seed), sigma=0.05)
        res = identify.arx(U, Y, na=len(a), nb=len(b) - d, delay=d)
        z.append((res.parameters - truth) / res.std)
    z = np.array(z)
    assert np.mean(np.abs(z) > 4) < 0.01
    assert 0.8 < z.std() < 1.25


def test_the_increment_fit_ignores_a_repeating_disturbance():
    plant = ipilc.Carima([-1.5, 0.7], [1.0, 0.5])
    rng = np.random.default_rng(4)
    T = 80
    repeat = 0.5 * np.sin(np.arange(T + 1) / 4.0) + 0.3  # the same in every batch
    U, Y = batches(plant, 6, T, rng, sigma=0.01, repeat=repeat)
    truth = np.r_[plant.a, plant.b]
    plain = identify.arx(U, Y, na=2, nb=2)
    inc = identify.arx(U, Y, na=2, nb=2, increments=True)
    assert np.all(np.abs(inc.parameters - truth) < 4 * inc.std)
    assert np.max(np.abs(plain.parameters - truth) / plain.std) > 5  # biased: a 5-sigma miss (7.4 here)
    assert inc.increments and inc.rows == 5 * T


def test_batches_of_unequal_length_and_equal_length_outputs():
    plant = ipilc.Carima([-0.7], [0.0, 1.0])
    rng = np.random.default_rng(2)
    us = [rng.normal(size=T) for T in (30, 45, 20)]
    ys = [plant.simulate(u) for u in us]
    res = identify.arx(us, ys, na=1, nb=1, delay=1)
    np.testing.assert_allclose(res.parameters, [-0.7, 1.0], atol=1e-10)
    same = identify.arx(us, [y[:-1] for y in ys], na=1, nb=1, delay=1)  # y as long as u
    np.testing.assert_allclose(same.parameters, [-0.7, 1.0], atol=1e-10)
    one = identify.arx(us[0], ys[0], na=1, nb=1, delay=1)  # a single 1-D batch
    np.testing.assert_allclose(one.parameters, [-0.7, 1.0], atol=1e-10)


def test_fit_is_matlab_compare():
    plant = ipilc.Carima([-0.8], [0.5])
    rng = np.random.default_rng(3)
    U, Y = batches(plant, 2, 100, rng, sigma=0.1)
    res = identify.arx(U, Y, na=1, nb=1)
    sim = np.array([res.model.simulate(u) for u in U])
    y = Y[:, 1:].ravel()
    expected = 100 * (1 - np.linalg.norm(y - sim[:, 1:].ravel()) / np.linalg.norm(y - y.mean()))
    assert res.fit == pytest.approx(expected, rel=1e-12)
    assert 0 < res.fit < 100


def test_select_order_finds_the_true_structure():
    plant = ipilc.Carima([-1.2, 0.5, -0.1], [0.0, 0.8, 0.3])
    rng = np.random.default_rng(5)
    U, Y = batches(plant, 3, 120, rng, sigma=0.01)
    Uv, Yv = batches(plant, 2, 120, rng, sigma=0.01)
    for criterion in ("aic", "validation"):
        table = identify.select_order(
            U, Y, na=(1, 2, 3), nb=(1, 2, 3), delay=(0, 1, 2), criterion=criterion, validation=(Uv, Yv)
        )
        best = table.best
        assert (best.na, best.delay) == (3, 1) and best.nb in (2, 3), criterion
        assert len(table.rows) == 27 and table.rows[0]["na"] == best.na


@pytest.mark.parametrize(
    "u, y, kw, match",
    [
        (np.zeros((2, 30)), np.zeros((2, 31)), {}, "rank-deficient"),
        (np.ones((2, 30)), np.ones((2, 31)), {}, "rank-deficient"),  # constant from t = 0: not from rest
        (np.ones((1, 3)), np.ones((1, 4)), dict(na=2, nb=2), "too few samples: 3 equations"),
        (np.r_[np.ones(5), np.nan], np.ones(7), {}, r"u is not finite in batch 0 at t = 5"),
        (np.ones(6), np.r_[np.ones(3), np.inf, 1, 1, 1], {}, r"y is not finite in batch 0 at t = 3"),
        (np.ones((2, 6)), np.ones((3, 7)), {}, "u has 2 batches and y 3"),
        (np.ones(6), np.ones(9), {}, "one more"),
        (np.ones((1, 6)), np.ones((1, 7)), dict(increments=True), "at least two batches"),
        ([np.ones(6), np.ones(5)], [np.ones(7), np.ones(6)], dict(increments=True), "batches of one length"),
        (np.ones(6), np.ones(7), dict(na=0), "na >= 1"),
    ],
)
def test_bad_data_are_named(u, y, kw, match):
    kw = {"na": 1, "nb": 1, **kw}
    with pytest.raises(ValueError, match=match):
        identify.arx(u, y, **kw)


def test_select_order_reports_the_points_it_cannot_fit():
    plant = ipilc.Carima([-0.8], [0.5])
    U, Y = batches(plant, 1, 12, np.random.default_rng(0))
    table = identify.select_order(U, Y, na=(1, 6), nb=(1, 6), delay=(0,))
    errors = [r for r in table.rows if r["error"]]
    assert errors and all("too few samples" in r["error"] for r in errors)
    assert table.best.na == 1
    with pytest.raises(ValueError, match="needs validation"):
        identify.select_order(U, Y, criterion="validation")


def test_the_rank_test_is_blind_to_units():
    """A plant of gain 1e-8 (y near 1e-8 for u near 1) is as identifiable as one of gain 1."""
    plant = ipilc.Carima([-0.8], [1e-8])
    U, Y = batches(plant, 2, 50, np.random.default_rng(6))
    res = identify.arx(U, Y, na=1, nb=1)
    np.testing.assert_allclose(res.parameters, [-0.8, 1e-8], rtol=1e-8)


def test_a_step_from_rest_determines_the_model():
    plant = ipilc.Carima([-1.5, 0.7], [1.0, 0.5])
    u = np.ones(100)
    res = identify.arx(u, plant.simulate(u), na=2, nb=2)
    np.testing.assert_allclose(res.parameters, [-1.5, 0.7, 1.0, 0.5], atol=1e-9)
