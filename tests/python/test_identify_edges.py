"""ipilc.identify at the edges: outputs that cannot identify a model, data at any scale a float
holds, orders and dead times against the batches' length, work bounded before anything is built,
and plant sets drawn from a fit with any spread that keeps them finite."""

import numpy as np
import pytest

import ipilc
from ipilc import _checks, analysis, identify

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


# Scaling u and y by s rounds every sample once (2^-53 relative): the regressors, column-scaled, are
# those of s = 1 to that rounding, so the parameters and sigma move by about cond(regressors) x 1e-16
# (measured: under 3e-15 here; rtol 1e-12 leaves a factor of 300) and the covariance, through the
# residual sum (5% of the outputs), by under 3e-13 (rtol 1e-10); the fit, in percent, by 6e-14.
@pytest.mark.parametrize("s", [1e-300, 1e-150, 1e150, 1e200, 1e300])
def test_identification_is_scale_invariant(s):
    U, Y = noisy()
    ref = identify.arx(U, Y, na=2, nb=2)
    res = identify.arx(s * U, s * Y, na=2, nb=2)
    np.testing.assert_allclose(res.parameters, ref.parameters, rtol=1e-12)
    np.testing.assert_allclose(res.model.b, ref.model.b, rtol=1e-12)
    np.testing.assert_allclose(res.covariance, ref.covariance, rtol=1e-10)
    assert res.sigma == pytest.approx(s * ref.sigma, rel=1e-12)
    assert res.fit == pytest.approx(ref.fit, abs=1e-9)
    assert res.aic == pytest.approx(ref.aic + 2 * res.rows * np.log(s), rel=1e-12)  # shifted alike at every order


@pytest.mark.parametrize("su, sy", [(1e-50, 1e100), (1e100, 1e-50), (1.0, 1e-140), (1e-300, 1e-300 * 1e150)])
def test_b_scales_with_y_over_u_and_a_does_not_change(su, sy):
    U, Y = noisy()
    ref = identify.arx(U, Y, na=2, nb=2)
    res = identify.arx(su * U, sy * Y, na=2, nb=2)
    g = sy / su
    np.testing.assert_allclose(res.parameters[:2], ref.parameters[:2], rtol=1e-12)
    np.testing.assert_allclose(res.parameters[2:], g * ref.parameters[2:], rtol=1e-12)
    np.testing.assert_allclose(res.std, np.r_[1, 1, g, g] * ref.std, rtol=1e-10)
    assert res.fit == pytest.approx(ref.fit, abs=1e-9)


@pytest.mark.parametrize(
    "su, sy, match",
    [
        (1e-300, 1.0, r"b1 of order 1e\+300 .* y/u within about 1e-154\.\.1e\+154"),  # its variance overflows
        (1e200, 1e-200, r"b1 of order 1e-400 .* y/u within about 1e-154\.\.1e\+154"),  # b underflows
        (1.0, 1e-320, r"y is below the normal float range: its largest magnitude \S+e-31\d is under 2\.23e-308"),
        (1e-315, 1e-315, r"u is below the normal float range"),
    ],
)
def test_scales_out_of_the_float_range_are_named(su, sy, match):
    U, Y = noisy()
    with pytest.raises(ValueError, match=match):
        identify.arx(su * U, sy * Y, na=2, nb=2)


def test_differences_that_overflow_are_named():
    U = np.array([np.full(20, 1e308), np.full(20, -1e308)])
    with pytest.raises(ValueError, match=r"u's differences overflow between batches 0 and 1 at t = 0 \(-inf\)"):
        identify.arx(U, U, na=1, nb=1, increments=True)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(delay=2**70), r"delay = 1180591620717411303424 with nb = 2 .* delay in 0\.\.78"),
        (dict(delay=79), r"delay = 79 with nb = 2 .* delay in 0\.\.78"),
        (dict(na=81), r"na = 81 reaches back beyond the longest batch .* na in 1\.\.80"),
        (dict(nb=100), r"delay = 0 with nb = 100 .* at most 80"),
    ],
)
def test_orders_and_delays_beyond_the_batches_are_named(kw, match):
    U, Y = noisy(K=4)  # 80 samples t >= 1 a batch, 320 equations
    with pytest.raises(ValueError, match=match):
        identify.arx(U, Y, **{"na": 2, "nb": 2, **kw})


def test_select_order_reports_a_delay_beyond_the_batches():
    U, Y = noisy()
    table = identify.select_order(U, Y, na=(2,), nb=(2,), delay=(0, 2**70))
    assert table.best.delay == 0
    assert "delay = 1180591620717411303424" in table.rows[-1]["error"]


@pytest.fixture
def unbuilt(monkeypatch):
    """Fails a test in which arx builds a regressor."""

    def built(*args):
        raise AssertionError("the regressor was built before the orders were checked")

    monkeypatch.setattr(identify, "_regressors", built)


def test_too_high_orders_are_refused_before_the_regressor_is_built(unbuilt):
    """Before: na = 100000 on 950 equations built a 760 MB regressor (39 s) before refusing."""
    U, Y = noisy(K=10, T=95)
    with pytest.raises(ValueError, match="too few samples: 950 equations"):
        identify.arx(U, Y, na=100_000, nb=1)
    with pytest.raises(ValueError, match="delay = 1180591620717411303424"):
        identify.arx(U, Y, na=1, nb=1, delay=2**70)


def test_a_regressor_beyond_the_machine_s_memory_is_refused_before_it_is_built(unbuilt, monkeypatch):
    monkeypatch.setattr(_checks, "PHYSICAL_MEMORY", 2**20)  # a machine of 1 MiB
    U, Y = noisy(K=10, T=95)  # 950 rows x 60 parameters, three copies: 1.3 MiB
    with pytest.raises(ValueError, match=r"950 equations x 60 parameters need 0\.00127 GiB .* machine's 0\.000977 GiB"):
        identify.arx(U, Y, na=30, nb=30)


def fitted():
    U, Y = noisy()
    return identify.arx(U, Y, na=2, nb=2)


def test_plant_sets_from_a_fit_refuse_a_spread_that_overflows():
    """Before: sigma = 1e300 raised OverflowError (sigma**2) even where every drawn coefficient is a float."""
    fit = fitted()  # parameters near 1, standard deviations near 0.01
    wide = analysis.plant_set(fit, samples=5, seed=0, sigma=1e300)
    assert all(np.all(np.isfinite(np.r_[p.a, p.b])) for p in wide)
    U, Y = noisy()
    large = identify.arx(1e-100 * U, Y, na=2, nb=2)  # b near 1e100, its standard deviation 1e98
    with pytest.raises(ValueError, match=r"sigma = 1e\+300 must be finite, > 0 and at most \S+e\+2\d\d for these"):
        analysis.plant_set(large, samples=5, seed=0, sigma=1e300)
    for bad in (0.0, -1.0, np.inf, np.nan):
        with pytest.raises(ValueError, match=f"sigma = {bad:g} must be finite, > 0"):
            analysis.plant_set(fit, samples=5, seed=0, sigma=bad)


def coefficients(plants):
    return np.array([np.r_[p.a, p.b] for p in plants])


def test_plant_sets_from_a_fit_spread_in_proportion_to_sigma():
    fit = fitted()
    theta = coefficients(analysis.plant_set(fit, samples=5, seed=0))
    wide = coefficients(analysis.plant_set(fit, samples=5, seed=0, sigma=1e150))  # far off, every coefficient finite
    np.testing.assert_allclose(wide, fit.parameters + 1e150 * (theta - fit.parameters), rtol=1e-6)


def test_plant_sets_from_a_fit_in_any_units_are_the_same_plants():
    """Before: b near 1e100 (u in units 1e100 times larger) failed NumPy's absolute check of the
    covariance (RuntimeWarning: not positive-semidefinite)."""
    U, Y = noisy()
    fit, large = identify.arx(U, Y, na=2, nb=2), identify.arx(1e-100 * U, Y, na=2, nb=2)
    ref = coefficients(analysis.plant_set(fit, samples=50, seed=0))
    got = coefficients(analysis.plant_set(large, samples=50, seed=0))
    np.testing.assert_allclose(got, ref * np.r_[1, 1, 1e100, 1e100], rtol=1e-9)
