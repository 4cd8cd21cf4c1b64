"""ipilc.identify on MIMO batches: one MISO ARX per output. The parameters, covariance, sigma and fit
equal a NumPy least-squares fit written here from the ARX equation; noise-free data give a known
plant back, by the direct fit and by the increment fit; the Wood-Berry column identified from noisy
batches predicts like the plant and a controller designed on it converges on the plant; the orders
are chosen per output; bad shapes are refused by name, never broadcast."""

import numpy as np
import pytest

import ipilc
from ipilc import identify

# (ny, nu, na per output, nb per channel, delay per channel)
STRUCTURES = [
    (2, 2, [2, 1], [[2, 1], [1, 3]], [[0, 2], [1, 0]]),
    (2, 1, [1, 3], [[2], [1]], [[1], [0]]),
    (1, 2, [2], [[1, 2]], [[3, 0]]),
    (3, 2, [1, 2, 2], [[1, 1], [2, 2], [3, 1]], [[0, 1], [2, 0], [1, 4]]),
]


def independent_fit(U, Y, j, na, nb, delay):
    """Output j's ARX by np.linalg.lstsq, from the equation sample by sample: the regressors of
    y_j(t), t = 1..T, are -y_j(t-1)..-y_j(t-na) and u_i(t-d-1)..u_i(t-d-nb) for each input i, zero
    before t = 0. Returns theta, sigma, the covariance and compare's fit of the simulated model."""
    K, T, nu = U.shape
    rows, target = [], []
    for k in range(K):
        for t in range(1, T + 1):
            row = [-Y[k, t - lag, j] if t - lag >= 0 else 0.0 for lag in range(1, na + 1)]
            for i in range(nu):
                row += [U[k, t - delay[i] - lag, i] if t - delay[i] - lag >= 0 else 0.0 for lag in range(1, nb[i] + 1)]
            rows.append(row)
            target.append(Y[k, t, j])
    Phi, target = np.array(rows), np.array(target)
    theta = np.linalg.lstsq(Phi, target, rcond=None)[0]
    resid = target - Phi @ theta
    s2 = resid @ resid / (Phi.shape[0] - Phi.shape[1])
    cov = s2 * np.linalg.inv(Phi.T @ Phi)
    a, bs = theta[:na], np.split(theta[na:], np.cumsum(nb)[:-1])
    sim = np.zeros((K, T + 1))
    for k in range(K):
        for t in range(1, T + 1):
            sim[k, t] = -sum(a[lag - 1] * sim[k, t - lag] for lag in range(1, na + 1) if t - lag >= 0)
            for i in range(nu):
                sim[k, t] += sum(
                    bs[i][lag - 1] * U[k, t - delay[i] - lag, i]
                    for lag in range(1, nb[i] + 1)
                    if t - delay[i] - lag >= 0
                )
    y, s = Y[:, 1:, j].ravel(), sim[:, 1:].ravel()
    fit = 100 * (1 - np.linalg.norm(y - s) / np.linalg.norm(y - y.mean()))
    return theta, np.sqrt(s2), cov, fit


@pytest.mark.parametrize("ny, nu, na, nb, delay", STRUCTURES, ids=[f"{s[0]}x{s[1]}" for s in STRUCTURES])
def test_the_fit_is_numpy_least_squares_of_the_arx_equation(ny, nu, na, nb, delay):
    rng = np.random.default_rng(ny * 10 + nu)
    K, T = 3, 40
    U = rng.normal(size=(K, T, nu))
    Y = rng.normal(size=(K, T + 1, ny))  # any data: the fit is a least-squares problem
    res = identify.arx(U, Y, na=na, nb=nb, delay=delay)
    assert isinstance(res, identify.MimoArxResult) and (res.ny, res.nu) == (ny, nu)
    assert res.na.tolist() == na and res.nb.tolist() == nb and res.delay.tolist() == delay
    assert res.rows == K * T and not res.increments
    for j in range(ny):
        theta, sigma, cov, fit = independent_fit(U, Y, j, na[j], nb[j], delay[j])
        np.testing.assert_allclose(res.parameters[j], theta, rtol=0, atol=1e-10)
        np.testing.assert_allclose(res.covariance[j], cov, rtol=1e-9, atol=1e-14)
        np.testing.assert_allclose(res.std[j], np.sqrt(np.diag(cov)), rtol=1e-9)
        assert res.sigma[j] == pytest.approx(sigma, rel=1e-10)
        assert res.rss[j] == pytest.approx(sigma**2 * (K * T - theta.size), rel=1e-9)
        assert res.fit[j] == pytest.approx(fit, rel=1e-9)
        assert res.aic[j] == pytest.approx(K * T * np.log(res.rss[j] / (K * T)) + 2 * theta.size, rel=1e-10)
    # the model: A diagonal with each output's denominator, b per channel after its dead time
    A, B = res.model.a_blocks, res.model.b_blocks
    assert (res.model.ny, res.model.nu) == (ny, nu)
    for j in range(ny):
        assert not np.any(np.delete(A[:, j, :], j, axis=1))  # off the diagonal: zero
        np.testing.assert_array_equal(A[: na[j], j, j], res.parameters[j][: na[j]])
        assert not np.any(A[na[j] :, j, j])
        start = na[j]
        for i in range(nu):
            d, n = delay[j][i], nb[j][i]
            assert not np.any(B[:d, j, i]) and not np.any(B[d + n :, j, i])
            np.testing.assert_array_equal(B[d : d + n, j, i], res.parameters[j][start : start + n])
            start += n


def plant_2x2():
    """Row 0: order 1, channels of dead time 0 and 2; row 1: order 2, dead times 1 and 0."""
    return ipilc.Carima(
        a=[[-0.7], [-1.2, 0.5]],
        b=[[[1.0, 0.4], [0.0, 0.0, 0.6]], [[0.0, 0.8], [0.3, -0.2, 0.1]]],
    )


def batches(plant, K, T, rng, sigma=0.0, repeat=None):
    """K batches from rest with random inputs, e of std sigma through 1/A, plus a repeating w."""
    U = rng.normal(size=(K, T, plant.nu))
    Y = []
    for u in U:
        w = sigma * rng.normal(size=(T + 1, plant.ny)) + (0 if repeat is None else repeat)
        Y.append(plant.simulate(u, w))
    return U, np.array(Y)


def test_noise_free_data_give_a_known_plant_back():
    plant = plant_2x2()
    U, Y = batches(plant, 3, 60, np.random.default_rng(1))
    res = identify.arx(U, Y, na=[1, 2], nb=[[2, 1], [1, 3]], delay=[[0, 2], [1, 0]], dt=2.0)
    np.testing.assert_allclose(res.parameters[0], [-0.7, 1.0, 0.4, 0.6], atol=1e-10)
    np.testing.assert_allclose(res.parameters[1], [-1.2, 0.5, 0.8, 0.3, -0.2, 0.1], atol=1e-10)
    np.testing.assert_allclose(res.model.a_blocks, plant.a_blocks, atol=1e-10)
    np.testing.assert_allclose(res.model.b_blocks, plant.b_blocks, atol=1e-10)
    np.testing.assert_array_equal(res.model.delays, plant.delays)
    assert res.model.dt == 2.0
    assert np.all(res.fit > 100 - 1e-6) and np.all(res.sigma < 1e-9)
    # the same batches as a list of (T, nu) and (T+1, ny) arrays
    listed = identify.arx(list(U), list(Y), na=[1, 2], nb=[[2, 1], [1, 3]], delay=[[0, 2], [1, 0]])
    for p, q in zip(listed.parameters, res.parameters):
        np.testing.assert_array_equal(p, q)


def test_one_number_is_every_output_s_or_channel_s():
    plant = ipilc.Carima(a=[[-0.5], [-0.8]], b=[[[0.0, 1.0], [0.0, 0.5]], [[0.0, 0.3], [0.0, 1.0]]])
    U, Y = batches(plant, 2, 50, np.random.default_rng(2))
    res = identify.arx(U, Y, na=1, nb=1, delay=1)
    assert res.na.tolist() == [1, 1] and res.nb.tolist() == [[1, 1]] * 2 and res.delay.tolist() == [[1, 1]] * 2
    np.testing.assert_allclose(res.model.b_blocks, plant.b_blocks, atol=1e-10)


def test_the_increment_fit_gives_the_same_model_noise_free():
    plant = plant_2x2()
    U, Y = batches(plant, 4, 60, np.random.default_rng(3))
    kw = dict(na=[1, 2], nb=[[2, 1], [1, 3]], delay=[[0, 2], [1, 0]])
    direct, inc = identify.arx(U, Y, **kw), identify.arx(U, Y, increments=True, **kw)
    assert inc.increments and inc.rows == 3 * 60 and direct.rows == 4 * 60
    for p, q in zip(inc.parameters, direct.parameters):
        np.testing.assert_allclose(p, q, atol=1e-10)
    np.testing.assert_allclose(inc.model.b_blocks, direct.model.b_blocks, atol=1e-10)


def test_the_increment_fit_ignores_a_repeating_disturbance():
    """A disturbance that repeats every batch: the increment fit still gives the plant back (to
    1e-10, noise-free), the direct fit is off by more than 1e-2."""
    plant = plant_2x2()
    T = 60
    t = np.arange(T + 1)[:, None]
    repeat = 0.5 * np.sin(t / np.array([4.0, 7.0])) + np.array([0.3, -0.2])
    U, Y = batches(plant, 4, T, np.random.default_rng(4), repeat=repeat)
    kw = dict(na=[1, 2], nb=[[2, 1], [1, 3]], delay=[[0, 2], [1, 0]])
    inc, direct = identify.arx(U, Y, increments=True, **kw), identify.arx(U, Y, **kw)
    np.testing.assert_allclose(inc.model.b_blocks, plant.b_blocks, atol=1e-10)
    np.testing.assert_allclose(inc.model.a_blocks, plant.a_blocks, atol=1e-10)
    assert np.abs(direct.model.b_blocks - plant.b_blocks).max() > 1e-2


def wood_berry_batches(seed=0, K=4, T=120, hold=10, sigma=0.01):
    """K batches of the column from rest: inputs +-1 held for `hold` samples (random levels per
    input), outputs with measurement noise of std sigma."""
    plant = ipilc.wood_berry().plant
    rng = np.random.default_rng(seed)
    U = np.repeat(rng.choice([-1.0, 1.0], size=(K, T // hold, 2)), hold, axis=1)
    Y = np.array([plant.simulate(u) for u in U]) + sigma * rng.normal(size=(K, T + 1, 2))
    return U, Y


def test_the_wood_berry_column_from_noisy_batches():
    """The column (case.plant: each row's denominator of order 2, two b per channel after dead times
    [[1, 3], [7, 3]]) from 4 batches of 120 samples with output noise 0.01 (the outputs swing about
    +-20). Measured: fit 95.9% and 97.9%; the Markov parameters g_1..g_60 within 1.1% of the
    plant's largest, the step response within 2.8% of its largest (over seeds 0-7: 1.1-1.9% and
    2.8-5.0%; output noise biases ARX, as its equation error is then coloured by A). IPILC designed
    on the fit, run on the plant: E_p from 0.067 to 1.2e-11 in 30 batches, as on the plant's own
    model (0.070 to 1.1e-11)."""
    case = ipilc.wood_berry()
    plant = case.plant
    U, Y = wood_berry_batches()
    fit = identify.arx(U, Y, na=2, nb=2, delay=plant.delays, dt=plant.dt)
    assert np.all(fit.fit > 95)
    g, g_true = fit.model.markov(60), plant.markov(60)
    assert np.abs(g - g_true).max() < 0.02 * np.abs(g_true).max()
    step, step_true = np.cumsum(g, axis=0), np.cumsum(g_true, axis=0)
    assert np.abs(step - step_true).max() < 0.04 * np.abs(step_true).max()
    np.testing.assert_array_equal(fit.model.delays, plant.delays)
    res = ipilc.IPILC(fit.model, **case.tuning).run(case.task, 30, plant=plant)
    assert res.diverged_at is None
    assert res.errors[-1] < 1e-9 * res.errors[0]


def test_select_order_picks_each_output_s_orders_and_delays():
    """One b per channel, dead times (0, 2) on output 0 and (3, 1) on output 1, orders 1 and 2: on a
    grid where only those delays fit (2 x 1 x 4^2 points per output), each output's are found on
    its own, by AIC and by held-out batches."""
    plant = ipilc.Carima(a=[[-0.7], [-1.2, 0.5]], b=[[[1.0], [0.0, 0.0, 0.6]], [[0.0, 0.0, 0.0, 0.8], [0.0, 0.5]]])
    rng = np.random.default_rng(5)
    U, Y = batches(plant, 3, 120, rng, sigma=0.01)
    Uv, Yv = batches(plant, 2, 120, rng, sigma=0.01)
    for criterion in ("aic", "validation"):
        table = identify.select_order(
            U, Y, na=(1, 2), nb=(1,), delay=(0, 1, 2, 3), criterion=criterion, validation=(Uv, Yv)
        )
        assert isinstance(table, identify.MimoOrderTable) and table.criterion == criterion
        best = table.best
        assert best.na.tolist() == [1, 2] and best.delay.tolist() == [[0, 2], [3, 1]], criterion
        assert [len(rows) for rows in table.rows] == [2 * 16] * 2
        for j, rows in enumerate(table.rows):
            first = rows[0]
            assert (first["na"], first["nb"], first["delay"]) == (best.na[j], (1, 1), tuple(best.delay[j]))
            key = "aic" if criterion == "aic" else "validation_fit"
            values = [r[key] for r in rows]
            assert values == sorted(values, reverse=criterion != "aic")
        direct = identify.arx(U, Y, na=best.na, nb=best.nb, delay=best.delay)
        for p, q in zip(best.parameters, direct.parameters):
            np.testing.assert_array_equal(p, q)


def test_select_order_on_a_grid_of_overlapping_structures():
    """With nb up to 3 and delays up to 2, delay 0 and nb 3 holds delay 2 and nb 1: AIC picks the
    na of each output, and structures that hold the plant's (measured here: output 0 (2, 3) with
    delays (0, 0) for the plant's (2, 1) with (0, 2)), whose responses are the plant's."""
    plant = plant_2x2()
    rng = np.random.default_rng(5)
    U, Y = batches(plant, 3, 120, rng, sigma=0.01)
    best = identify.select_order(U, Y, na=(1, 2), nb=(1, 2, 3), delay=(0, 1, 2)).best
    assert best.na.tolist() == [1, 2]
    d, nb = plant.delays, np.array([[2, 1], [1, 3]])
    assert np.all(best.delay <= d) and np.all(best.delay + best.nb >= d + nb)
    assert np.abs(best.model.markov(40) - plant.markov(40)).max() < 0.01


def test_select_order_reports_the_points_it_cannot_fit():
    plant = plant_2x2()
    U, Y = batches(plant, 1, 12, np.random.default_rng(6))
    table = identify.select_order(U, Y, na=(1, 11), nb=(1,), delay=(0, 2))  # na 11: 13 parameters, 12 equations
    for rows in table.rows:
        errors = [r for r in rows if r["error"]]
        assert errors and all("too few samples" in r["error"] for r in errors)
        assert rows[-1]["error"]  # last: the points that could not be fitted
    with pytest.raises(ValueError, match=r"no point of the grid could be fitted for output 0: too few samples"):
        identify.select_order(U, Y, na=(20,), nb=(1,), delay=(0,))
    Uv, Yv = batches(ipilc.Carima([[-0.5]], [[[1.0], [1.0], [1.0]]]), 1, 12, np.random.default_rng(6))
    with pytest.raises(
        ValueError, match=r"the validation data have 3 input\(s\) and 1 output\(s\), the fitting data 2 and 2"
    ):
        identify.select_order(U, Y, validation=(Uv, Yv))


def test_the_repr_is_readable():
    U, Y = batches(plant_2x2(), 3, 60, np.random.default_rng(1), sigma=0.01)
    res = identify.arx(U, Y, na=[1, 2], nb=[[2, 1], [1, 3]], delay=[[0, 2], [1, 0]])
    text = repr(res)
    assert text.startswith("MimoArxResult(ny=2, nu=2, na=[1, 2], nb=[[2, 1], [1, 3]], delay=[[0, 2], [1, 0]], fit=[")
    assert f"{res.fit[0]:.2f}%, {res.fit[1]:.2f}%], sigma=[{res.sigma[0]:.3g}, {res.sigma[1]:.3g}]" in text
    assert text.endswith("model=Carima(ny=2, nu=2, n=2, m=3))")


def test_one_by_one_data_in_the_mimo_forms_are_siso_data():
    plant = ipilc.Carima([-1.5, 0.7], [0.0, 1.0, 0.5])
    rng = np.random.default_rng(7)
    U = rng.normal(size=(3, 50))
    Y = np.array([plant.simulate(u, 0.05 * rng.normal(size=51)) for u in U])
    siso = identify.arx(U, Y, na=2, nb=2, delay=1)
    mimo = identify.arx(U[..., None], Y[..., None], na=[2], nb=[[2]], delay=[[1]])
    assert isinstance(mimo, identify.ArxResult) and mimo.model.is_siso
    np.testing.assert_array_equal(mimo.parameters, siso.parameters)
    np.testing.assert_array_equal(mimo.covariance, siso.covariance)
    assert (mimo.sigma, mimo.fit) == (siso.sigma, siso.fit)
    table = identify.select_order(U[..., None], Y[..., None], na=(1, 2), nb=(2,), delay=(1,))
    assert isinstance(table, identify.OrderTable) and table.best.na == 2


def data(K=3, T=30, ny=2, nu=2, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(K, T, nu)), rng.normal(size=(K, T + 1, ny))


U0, Y0 = data()


@pytest.mark.parametrize(
    "u, y, kw, error, match",
    [
        # orders and delays of the wrong shape: nothing but one number is broadcast
        (
            U0,
            Y0,
            dict(delay=[[0, 1]]),
            ValueError,
            r"delay must be one number \(every channel\) or one per channel, "
            r"shape \(2, 2\) for data of 2 output\(s\) x 2 input\(s\), got shape \(1, 2\)",
        ),
        (U0, Y0, dict(delay=[0, 1]), ValueError, r"delay must be one number .* got shape \(2,\)"),
        (U0, Y0, dict(delay=[[0, 1], [2]]), ValueError, r"delay must be one number .* got shape \(2,\)"),
        (
            U0,
            Y0,
            dict(nb=[1, 2]),
            ValueError,
            r"nb must be one number \(every channel\) or one per channel, shape \(2, 2\)",
        ),
        (
            U0,
            Y0,
            dict(na=[1, 2, 3]),
            ValueError,
            r"na must be one number \(every output\) or one per output, shape \(2,\) "
            r"for data of 2 output\(s\), got shape \(3,\)",
        ),
        (U0, Y0, dict(delay=[[0, -1], [0, 0]]), ValueError, r"delay must be >= 0 .* got delay\[0, 1\] = -1"),
        (U0, Y0, dict(delay=-2), ValueError, r"delay must be >= 0 .* got delay = -2"),
        (U0, Y0, dict(nb=[[1, 1], [0, 1]]), ValueError, r"nb must be >= 1 .* got nb\[1, 0\] = 0"),
        (U0, Y0, dict(na=[1, 0]), ValueError, r"na must be >= 1 .* got na\[1\] = 0"),
        (U0, Y0, dict(delay=[[0, 1.5], [0, 0]]), ValueError, r"delay\[0, 1\] = 1\.5 is not a whole number of samples"),
        (U0, Y0, dict(nb=[[1, 2.0], [1, 1]]), TypeError, r"nb\[0, 1\] must be an integer, got 2\.0"),
        (U0, Y0, dict(na=[1, True]), TypeError, r"na\[1\] must be an integer, got True"),
        # the data's shapes
        (
            [U0[0], U0[1][:25]],
            [Y0[0], Y0[1][:26]],
            {},
            ValueError,
            r"u's batches differ in length: u\[0\] has 30 samples and u\[1\] 25; MIMO identification needs batches "
            r"of one length, \(K, T, nu\)",
        ),
        (
            list(U0),
            [Y0[0], Y0[1], Y0[2][:20]],
            {},
            ValueError,
            r"y's batches differ in length: y\[0\] has 31 samples and y\[2\] 20",
        ),
        ([U0[0], U0[1][:, :1]], list(Y0[:2]), {}, ValueError, r"u\[1\] has 1 channel\(s\) \(columns\) and u\[0\] 2"),
        (U0, Y0[:2], {}, ValueError, r"u has 3 batches and y 2"),
        (U0, Y0[:, :30], {}, ValueError, r"y must have T\+1 = 31 samples a batch for u's T = 30 .* got 30"),
        (U0, Y0[:, :, 0], {}, ValueError, r"y must be MIMO data as the other signal is: \(K, T\+1, ny\)"),
        (U0[:, :, 0], Y0, {}, ValueError, r"u must be MIMO data as the other signal is: \(K, T, nu\)"),
        (list(U0[:, :, 0]), Y0, {}, ValueError, r"u\[0\] must be a 2-D batch \(samples, channels\)"),
        (U0[:, :, :0], Y0, {}, ValueError, r"the data need at least one input \(nu\) and one output \(ny\)"),
        (U0[:0], Y0[:0], {}, ValueError, r"u holds no batch"),
        # the data's values, named by channel
        (
            np.where(np.arange(30)[:, None] == 7, [0.0, np.nan], 1.0) * U0,
            Y0,
            {},
            ValueError,
            r"u\[:, :, 1\] is not finite in batch 0 at t = 7 \(nan\)",
        ),
        (
            U0,
            np.concatenate([Y0[:, :, :1], np.ones((3, 31, 1))], axis=2),
            {},
            ValueError,
            r"y\[:, :, 1\] does not vary over t >= 1 \(every sample is 1\)",
        ),
        (
            np.concatenate([U0[:, :, :1], np.zeros((3, 30, 1))], axis=2),
            Y0,
            {},
            ValueError,
            r"the regressors of output 0 are rank-deficient",
        ),
        (U0[:1], Y0[:1], dict(increments=True), ValueError, r"increments=True needs at least two batches"),
        (1e-320 * U0, Y0, {}, ValueError, r"u\[:, :, 0\] is below the normal float range"),
        # sizes, per output and channel
        (
            U0[:1, :5],
            Y0[:1, :6],
            dict(na=2, nb=2),
            ValueError,
            r"too few samples: 5 equations \(samples t >= 1\) for 6 parameters of output 0 "
            r"\(na\[0\] \+ nb\[0, :\]\.sum\(\)\)",
        ),
        (
            U0,
            Y0,
            dict(delay=[[0, 0], [0, 30]]),
            ValueError,
            r"delay\[1, 1\] = 30 with nb\[1, 1\] = 1 reaches back beyond the longest batch \(30 samples t >= 1\).*"
            r"delay\[1, 1\] \+ nb\[1, 1\] must be at most 30, so delay\[1, 1\] in 0\.\.29",
        ),
        (
            U0,
            Y0,
            dict(na=[1, 31]),
            ValueError,
            r"na\[1\] = 31 reaches back beyond the longest batch .* na\[1\] in 1\.\.30",
        ),
    ],
)
def test_bad_data_are_named(u, y, kw, error, match):
    kw = {"na": 1, "nb": 1, **kw}
    with pytest.raises(error, match=match):
        identify.arx(u, y, **kw)


def test_every_output_s_sizes_are_checked_before_a_regressor_is_built(monkeypatch):
    def built(*args):
        raise AssertionError("a regressor was built before every output's orders were checked")

    monkeypatch.setattr(identify, "_regressors", built)
    with pytest.raises(
        ValueError, match=r"too few samples: 90 equations \(samples t >= 1\) for 100002 parameters of output 1"
    ):
        identify.arx(U0, Y0, na=[1, 100_000], nb=1)
