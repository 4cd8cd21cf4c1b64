"""ipilc.identify at the edges: outputs that cannot identify a model, data at any scale a float
holds, orders and dead times against the batches' length, work bounded before anything is built,
and plant sets drawn from a fit with any spread that keeps them finite."""

import numpy as np
import pytest

import ipilc
from ipilc import identify

PLANT = ipilc.Carima([-1.5, 0.7], [1.0, 0.5])


def noisy(K=3, T=80, seed=0):
    """K batches from rest with random inputs and equation noise (so the fit is not exact)."""
    rng = np.random.default_rng(seed)
    U = rng.normal(size=(K, T))
    return U, np.array([PLANT.simulate(u, 0.05 * rng.normal(size=T + 1)) for u in U])


def test_outputs_that_do_not_vary_are_named():
    """y constant while u varies: before, a = -1, b = 1.5e-16 and fit = nan %."""
    U, _ = noisy()
    for Y in (np.ones((3, 81)), np.r_[0.0, np.ones(80)] * np.ones((3, 1))):  # from t = 0, and a step at t = 1
        with pytest.raises(ValueError, match=r"y does not vary over t >= 1 \(every sample is 1\)"):
            identify.arx(U, Y, na=2, nb=2)


def test_select_order_names_validation_outputs_that_do_not_vary():
    U, Y = noisy()
    with pytest.raises(ValueError, match=r"validation y does not vary over t >= 1 \(every sample is 2\)"):
        identify.select_order(U, Y, na=(2,), nb=(2,), delay=(0,), validation=(U, np.full((3, 81), 2.0)))
