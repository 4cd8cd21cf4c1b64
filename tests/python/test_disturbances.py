"""Disturbance models (conventions §7): shape, seeding, and that each is the signal its docstring says."""

import numpy as np
import pytest

import ipilc
from ipilc import disturbances

ALL = sorted(disturbances.MODELS)


@pytest.mark.parametrize("name", ALL)
def test_shape_and_seed(name):
    gen = disturbances.MODELS[name]
    a = gen(7, 50, seed=11)
    assert a.shape == (7, 51) and np.all(np.isfinite(a))
    np.testing.assert_array_equal(gen(7, 50, seed=11), a)
    assert not np.array_equal(gen(7, 50, seed=12), a)
    assert np.ptp(a, axis=1).min() > 0  # every batch is disturbed


def test_eq27_is_the_formula_with_one_integer_frequency_per_batch():
    t = np.arange(101)
    candidates = np.array([3e12 * np.sin(j * np.pi * t) for j in range(1, 9)])  # ceil(8 rand) in 1..8
    w = disturbances.eq27(400, 100, seed=0)
    match = (w[:, None, :] == candidates[None, :, :]).all(axis=2)  # (400, 8): which j each batch used
    assert np.all(match.sum(axis=1) == 1)
    counts = match.sum(axis=0)
    assert counts.min() > 25  # uniform over j = 1..8: about 50 each
    peaks = np.abs(candidates).max(axis=1)  # rounding noise: the documented peak 0.1 .. 0.9 over t <= 100
    assert 0.1 < peaks.min() < 0.12 and 0.9 < peaks.max() < 0.95
    assert np.all(w[:, 0] == 0.0)


def test_white_noise_statistics():
    w = disturbances.white(200, 1000, seed=1, sigma=0.3)
    assert abs(w.std() - 0.3) < 0.003  # 200 x 1001 samples: the standard error of the std is about 0.0005
    assert abs(w.mean()) < 0.003
    assert abs(np.corrcoef(w[:, 1:].ravel(), w[:, :-1].ravel())[0, 1]) < 0.01  # white in t


def test_sinusoid_has_one_random_phase_per_batch():
    A = 0.2
    w = disturbances.sinusoid(200, 40, seed=2, amplitude=A, period=4.0)
    # period 4: w(0) = A sin(phi), w(1) = A sin(pi/2 + phi) = A cos(phi)
    phi = np.arctan2(w[:, 0], w[:, 1])
    t = np.arange(41)
    np.testing.assert_allclose(w, A * np.sin(2 * np.pi * t / 4.0 + phi[:, None]), atol=1e-14)
    quadrant = np.floor((phi % (2 * np.pi)) / (np.pi / 2)).astype(int)
    assert np.bincount(quadrant, minlength=4).min() > 30  # phases spread over [0, 2 pi): about 50 each


def test_integrated_noise_is_a_random_walk_from_rest():
    w = disturbances.integrated(100, 500, seed=3, sigma=0.05)
    e = np.diff(w, axis=1, prepend=0.0)  # (1 - q^-1) w = e, w(-1) = 0
    assert abs(e.std() - 0.05) < 0.001
    assert abs(np.corrcoef(e[:, 1:].ravel(), e[:, :-1].ravel())[0, 1]) < 0.02
    assert w[:, -1].std() > 0.05 * np.sqrt(500) * 0.8  # the walk spreads like sqrt(t)


@pytest.mark.parametrize("name", ALL)
def test_feeds_run(name):
    case = ipilc.paper_case("stable")
    w = disturbances.MODELS[name](3, case.task.T, seed=0)
    clean = ipilc.IPILC(case.model, **case.tuning).run(case.task, 3)
    noisy = ipilc.IPILC(case.model, **case.tuning).run(case.task, 3, disturbance=w)
    assert np.abs(noisy.y - clean.y).max() > 1e-3


@pytest.mark.parametrize(
    "call",
    [
        lambda: disturbances.white(0, 10, seed=0),
        lambda: disturbances.white(3, 0, seed=0),
        lambda: disturbances.white(3, 10, seed=0, sigma=-1.0),
        lambda: disturbances.eq27(3, 10, seed=0, amplitude=float("inf")),
        lambda: disturbances.sinusoid(3, 10, seed=0, period=0.0),
        lambda: disturbances.integrated(3, 10, seed=0, sigma=float("nan")),
    ],
)
def test_bad_arguments(call):
    with pytest.raises(ValueError):
        call()


def test_an_equation_error_reaches_the_output_through_one_over_A():
    """The module's figure: on case 2, white w of sigma 0.01 gives y of std about 0.03 = 2.98 sigma,
    while as measurement noise (run(noise=)) it does not enter the plant at all."""
    case = ipilc.paper_case("stable")
    a = case.model.a
    h = np.zeros(3000)
    h[0] = 1.0
    for j in range(1, h.size):  # impulse response of 1/A
        h[j] = -sum(a[i] * h[j - 1 - i] for i in range(a.size) if j - 1 - i >= 0)
    gain = np.sqrt(np.sum(h**2))
    assert abs(gain - 2.98) < 0.005
    w = disturbances.white(400, case.task.T, seed=5, sigma=0.01)
    y = np.array([case.model.simulate(np.zeros(case.task.T), row) for row in w])
    assert abs(y[:, 50:].std() / (0.01 * gain) - 1) < 0.05
    ctl = ipilc.IPILC(case.model, **case.tuning)
    noisy = ctl.run(case.task, 3, noise=w[:3])
    for k in range(3):  # the plant's output is its response to the applied input alone
        np.testing.assert_allclose(noisy.y[k], case.model.simulate(noisy.u[k]), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(noisy.y_measured, noisy.y + w[:3])
