"""Multivariable Carima and PointToPoint (issue 23, /tmp/spec conventions): the coefficient forms,
the Markov blocks and the plant, from_control against python-control's and SciPy's own
simulations (Wood-Berry among them), the task per output, and the errors that name what is wrong.
SISO keeps its 1-D forms: the last part checks that a 1 x 1 system in any form is the SISO model."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

import ipilc
from ipilc import Carima, PointToPoint

control = pytest.importorskip("control")

# Two outputs, two inputs, diagonal A of orders 1 and 2, channels of lengths 1..3 (one delayed).
A_ROWS = [[-0.5], [-0.8, 0.1]]
B_CHANNELS = [[[1.0], [0.0, 0.5]], [[0.2, 0.1, -0.05], [1.0]]]
MODEL = Carima(A_ROWS, B_CHANNELS)
FULL_A = np.array([[[-0.6, 0.2], [0.1, -0.4]], [[0.05, 0.0], [-0.02, 0.08]]])  # A_1, A_2: coupled
FULL_B = np.array([[[1.0, 0.3], [0.0, 0.8]], [[0.4, 0.0], [0.2, -0.1]]])  # B_1, B_2

# Wood-Berry (spec): gains, time constants (min), dead times (samples at dt = 1 min).
WB_K = np.array([[12.8, -18.9], [6.6, -19.4]])
WB_TAU = np.array([[16.7, 21.0], [10.9, 14.4]])
WB_DELAY = np.array([[1, 3], [7, 3]])


def wood_berry():
    return control.tf(
        [[[WB_K[j, i]] for i in range(2)] for j in range(2)],
        [[[WB_TAU[j, i], 1.0] for i in range(2)] for j in range(2)],
    )


def step(sys, count, dt):
    """python-control's step response at t = 0..count samples of a SISO system sampled by its own
    c2d (ZOH; its tf -> ss pads the numerator, which SciPy warns of, as in test_interop)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", signal.BadCoefficients)
        sysd = control.sample_system(sys, dt, method="zoh")
        return control.step_response(sysd, T=np.arange(count + 1) * dt).outputs


def pulses(model, count):
    """The Markov blocks by simulation: a unit pulse on each input in turn."""
    out = np.zeros((count, model.ny, model.nu))
    for i in range(model.nu):
        u = np.zeros((count, model.nu))
        u[0, i] = 1.0
        out[:, :, i] = model.simulate(u)[1:]
    return out


def arx_recursion(a, b, u):
    """y(t) = -sum A_i y(t-i) + sum B_j u(t-j), from rest: the definition, written out."""
    T = u.shape[0]
    y = np.zeros((T + 1, a.shape[1]))
    for t in range(T + 1):
        for i in range(1, a.shape[0] + 1):
            if t - i >= 0:
                y[t] -= a[i - 1] @ y[t - i]
        for j in range(1, b.shape[0] + 1):
            if t - j >= 0:
                y[t] += b[j - 1] @ u[t - j]
    return y


# --- the coefficient forms -------------------------------------------------------------------


def test_per_output_and_per_channel_forms_are_the_blocks():
    assert (MODEL.ny, MODEL.nu, MODEL.n, MODEL.m, MODEL.is_siso) == (2, 2, 2, 3, False)
    a = np.zeros((2, 2, 2))
    a[0] = np.diag([-0.5, -0.8])
    a[1] = np.diag([0.0, 0.1])
    b = np.zeros((3, 2, 2))
    b[0] = [[1.0, 0.0], [0.2, 1.0]]
    b[1] = [[0.0, 0.5], [0.1, 0.0]]
    b[2] = [[0.0, 0.0], [-0.05, 0.0]]
    np.testing.assert_array_equal(MODEL.a_blocks, a)
    np.testing.assert_array_equal(MODEL.b_blocks, b)
    assert MODEL.a is MODEL.a_blocks or np.array_equal(MODEL.a, a)  # MIMO: a, b are the blocks
    again = Carima(a, b)  # the same model from its blocks
    np.testing.assert_array_equal(again.a_blocks, a)
    np.testing.assert_array_equal(again.b_blocks, b)
    from_2d = Carima(np.array([[-0.5, 0.0], [-0.8, 0.1]]), b)  # an (ny, n) array: one row per output
    np.testing.assert_array_equal(from_2d.a_blocks, a)
    listed = Carima(a, list(b))  # a list of 2-D blocks is blocks, not channels
    np.testing.assert_array_equal(listed.b_blocks, b)


def test_the_coefficients_are_read_only_and_stacked_for_the_core():
    with pytest.raises(ValueError, match="read-only"):
        MODEL.a[0, 0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        MODEL.b_blocks[0, 0, 0] = 1.0
    sa, sb = MODEL._stacked_a(), MODEL._stacked_b()
    assert sa.shape == (2 * 2, 2) and sb.shape == (3 * 2, 2)
    assert sa.dtype == np.float64 and sa.flags.c_contiguous and sb.flags.c_contiguous
    for i in range(MODEL.n):  # rows i*ny.. = A_{i+1}
        np.testing.assert_array_equal(sa[i * 2 : i * 2 + 2], MODEL.a_blocks[i])
    for j in range(MODEL.m):
        np.testing.assert_array_equal(sb[j * 2 : j * 2 + 2], MODEL.b_blocks[j])
    siso = Carima([-1.5, 0.7], [1.0, 0.5])
    np.testing.assert_array_equal(siso._stacked_a(), [[-1.5], [0.7]])
    np.testing.assert_array_equal(siso._stacked_b(), [[1.0], [0.5]])


def test_delays_per_channel_and_per_input():
    np.testing.assert_array_equal(MODEL.delays, [[0, 1], [0, 0]])
    np.testing.assert_array_equal(MODEL.input_delays, [0, 0])
    late = Carima(A_ROWS, [[[0.0, 0.0, 1.0], [0.0, 0.5]], [[0.0, 0.0, 0.0, 0.2], []]])
    np.testing.assert_array_equal(late.delays, [[2, 1], [3, 4]])  # a zero channel counts all m = 4
    np.testing.assert_array_equal(late.input_delays, [2, 1])
    with pytest.raises(TypeError, match=r"^delay is one number for a SISO model; this one has 2 outputs x 2 inputs"):
        _ = MODEL.delay


def test_a_full_strips_the_identity_and_each_rows_leading_one():
    a = np.concatenate([np.eye(2)[None], FULL_A])
    full = Carima(a, FULL_B, a_full=True)
    np.testing.assert_array_equal(full.a_blocks, FULL_A)
    rows = Carima([[1.0, -0.5], [1.0, -0.8, 0.1]], B_CHANNELS, a_full=True)
    np.testing.assert_array_equal(rows.a_blocks, MODEL.a_blocks)
    ones = Carima([[1.0, 1.0], [1.0, -0.8, 0.1]], B_CHANNELS, a_full=True)  # a1 = 1 is written so
    assert ones.a_blocks[0, 0, 0] == 1.0


def test_a_one_by_one_model_in_any_form_is_the_siso_model():
    for a, b in (
        ([[-0.5]], [[[1.0, 0.5]]]),
        (np.full((1, 1, 1), -0.5), np.array([[[1.0]], [[0.5]]])),
        ([-0.5], [[[1.0, 0.5]]]),
    ):
        model = Carima(a, b)
        assert model.is_siso and (model.ny, model.nu) == (1, 1)
        assert model.a.shape == (1,) and model.b.shape == (2,)
        assert repr(model) == "Carima(a=[-0.5], b=[1.0, 0.5])"
    assert repr(Carima([[1.0, 1.0]], [[[1.0]]], a_full=True)) == "Carima(a=[1.0, 1.0], a_full=True, b=[1.0])"


def test_a_single_output_model_takes_a_1d_a():
    model = Carima([-0.5, 0.1], [[[1.0], [0.0, 2.0]]])
    assert (model.ny, model.nu, model.n) == (1, 2, 2)
    np.testing.assert_array_equal(model.a_blocks[:, 0, 0], [-0.5, 0.1])


def test_repr_shows_the_sizes():
    assert repr(MODEL) == "Carima(ny=2, nu=2, n=2, m=3)"
    assert repr(Carima(FULL_A, FULL_B, dt=0.5)) == "Carima(ny=2, nu=2, n=2, m=2, dt=0.5)"


# --- Markov blocks and the plant -------------------------------------------------------------


@pytest.mark.parametrize("model", [MODEL, Carima(FULL_A, FULL_B)], ids=["diagonal A", "full A"])
def test_markov_blocks_are_the_pulse_responses_and_the_spec_recursion(model):
    g = model.markov(25)
    assert g.shape == (25, model.ny, model.nu)
    np.testing.assert_allclose(g, pulses(model, 25), rtol=0, atol=1e-14)
    a, b = model.a_blocks, model.b_blocks
    for j in range(1, 26):  # g_j = B_j - sum_{i=1}^{min(n, j-1)} A_i g_{j-i}
        expected = (b[j - 1] if j <= model.m else 0.0) - sum(
            (a[i - 1] @ g[j - i - 1] for i in range(1, min(model.n, j - 1) + 1)), np.zeros((model.ny, model.nu))
        )
        np.testing.assert_allclose(g[j - 1], expected, rtol=0, atol=1e-15)
    assert model.markov(0).shape == (0, model.ny, model.nu)


@pytest.mark.parametrize("model", [MODEL, Carima(FULL_A, FULL_B)], ids=["diagonal A", "full A"])
def test_simulate_is_the_recursion_from_rest(model):
    rng = np.random.default_rng(3)
    u = rng.normal(size=(40, model.nu))
    w = rng.normal(size=(41, model.ny))
    y = model.simulate(u)
    assert y.shape == (41, model.ny)
    np.testing.assert_allclose(y, arx_recursion(model.a_blocks, model.b_blocks, u), rtol=1e-13, atol=1e-13)
    no_input = model.simulate(np.zeros((40, model.nu)), w)
    np.testing.assert_allclose(model.simulate(u, w), y + no_input, rtol=1e-12, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(
    ny=st.integers(1, 3),
    nu=st.integers(1, 3),
    n=st.integers(1, 3),
    m=st.integers(1, 3),
    seed=st.integers(0, 2**31 - 1),
)
def test_any_full_model_simulates_as_its_recursion_and_its_markov_blocks(ny, nu, n, m, seed):
    rng = np.random.default_rng(seed)
    a = 0.3 * rng.normal(size=(n, ny, ny))
    b = rng.normal(size=(m, ny, nu))
    model = Carima(a, b)
    u = rng.normal(size=(12, nu))
    y = arx_recursion(a, b, u)
    if model.is_siso:
        np.testing.assert_allclose(model.simulate(u[:, 0]), y[:, 0], rtol=1e-12, atol=1e-12)
        return
    np.testing.assert_allclose(model.simulate(u), y, rtol=1e-12, atol=1e-12)
    g = model.markov(12)  # y(t) = sum_j g_j u(t-j) from rest
    lifted = np.array([sum((g[j - 1] @ u[t - j] for j in range(1, t + 1)), np.zeros(ny)) for t in range(13)])
    np.testing.assert_allclose(lifted, y, rtol=1e-10, atol=1e-10)


def test_to_control_is_the_same_system_channel_by_channel():
    for model in (MODEL, Carima(FULL_A, FULL_B, dt=0.2)):
        tf = model.to_control()
        assert (tf.noutputs, tf.ninputs) == (model.ny, model.nu)
        assert tf.dt == (model.dt or 1.0)
        g = model.markov(30)
        dt = tf.dt
        for j in range(model.ny):
            for i in range(model.nu):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", signal.BadCoefficients)
                    pulse = control.impulse_response(tf[j, i], T=np.arange(31) * dt).outputs[1:] * dt
                np.testing.assert_allclose(pulse, g[:, j, i], rtol=0, atol=1e-12)


# --- from_control ----------------------------------------------------------------------------


def test_wood_berry_is_the_per_channel_zoh_with_its_dead_times():
    model = Carima.from_control(wood_berry(), delay=WB_DELAY, dt=1.0)
    assert (model.ny, model.nu, model.n, model.dt) == (2, 2, 2, 1.0)
    np.testing.assert_array_equal(model.delays, WB_DELAY)
    np.testing.assert_array_equal(model.input_delays, [1, 3])
    p = np.exp(-1.0 / WB_TAU)  # the spec: K(1-p) q^-1 / (1 - p q^-1), times q^-d
    for j in range(2):  # the row's common denominator: the product of its two lags (order 2)
        np.testing.assert_allclose(
            model.a_blocks[:, j, j], np.convolve([1.0, -p[j, 0]], [1.0, -p[j, 1]])[1:], rtol=1e-14
        )
    np.testing.assert_array_equal(model.a_blocks[:, 0, 1], 0.0)
    count = 60
    g = model.markov(count)
    for j in range(2):
        for i in range(2):
            k = np.arange(1, count + 1)
            spec = np.where(k > WB_DELAY[j, i], WB_K[j, i] * (1 - p[j, i]) * p[j, i] ** (k - 1 - WB_DELAY[j, i]), 0.0)
            np.testing.assert_allclose(g[:, j, i], spec, rtol=0, atol=1e-12)
            # python-control's own c2d of the channel, delayed by d samples
            response = step(wood_berry()[j, i], count, 1.0)
            u = np.zeros((count, 2))
            u[:, i] = 1.0
            d = WB_DELAY[j, i]
            np.testing.assert_allclose(
                model.simulate(u)[:, j], np.r_[np.zeros(d), response[: count + 1 - d]], atol=1e-10
            )


def test_a_continuous_state_space_matches_python_controls_forced_response():
    A = np.array([[-1.0, 0.5, 0.0], [0.0, -2.0, 1.0], [0.2, 0.0, -0.7]])
    B = np.array([[1.0, 0.0], [0.5, 1.0], [0.0, 0.3]])
    C = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.3, 0.3, 0.3]])
    ss = control.ss(A, B, C, np.zeros((3, 2)))
    model = Carima.from_control(ss, dt=0.25)
    assert (model.ny, model.nu, model.n, model.dt) == (3, 2, 3, 0.25)  # every channel has det(zI - A)
    u = np.random.default_rng(5).normal(size=(80, 2))
    sysd = control.sample_system(ss, 0.25, method="zoh")
    expected = control.forced_response(sysd, T=np.arange(81) * 0.25, U=np.r_[u, np.zeros((1, 2))].T).outputs.T
    np.testing.assert_allclose(model.simulate(u), expected, rtol=1e-10, atol=1e-10 * np.abs(expected).max())


def test_a_state_space_keeps_the_zeros_its_structure_makes():
    # u0 -> x0 -> x1 -> y0 (two samples), u1 -> x2 -> y1 (one), u1 never reaches y0, u0 never y1
    A = np.array([[0.5, 0.0, 0.0], [1.0, 0.3, 0.0], [0.0, 0.0, 0.2]])
    B = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    C = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    model = Carima.from_control(control.ss(A, B, C, np.zeros((2, 2)), dt=1))
    np.testing.assert_array_equal(model.delays, [[1, 3], [3, 0]])  # a zero channel counts all m = 3
    np.testing.assert_array_equal(model.b_blocks[:, 0, 1], 0.0)
    np.testing.assert_array_equal(model.b_blocks[:, 1, 0], 0.0)
    np.testing.assert_allclose(model.a_blocks[:, 0, 0], np.poly([0.5, 0.3, 0.2])[1:], rtol=1e-14)
    np.testing.assert_allclose(model.b_blocks[:, 0, 0], [0.0, 1.0, -0.2], atol=1e-15)
    np.testing.assert_allclose(model.b_blocks[:, 1, 1], [1.0, -0.8, 0.15], atol=1e-15)


def test_a_transfer_function_matrix_matches_each_channels_step():
    G = control.tf(
        [[[1.0], [2.0, 0.4]], [[0.0], [1.0, 0.5]], [[3.0], [0.5]]],
        [[[1.0, 0.5], [1.0, 0.2, 0.3]], [[1.0], [1.0, 0.3, 0.02]], [[2.0, 1.0], [1.0, 0.5]]],
    )
    delay = np.array([[0, 2], [0, 1], [4, 0]])
    model = Carima.from_control(G, delay=delay, dt=0.5)
    assert (model.ny, model.nu) == (3, 2)
    # row orders: 1 + 2; 2 (the zero channel adds nothing); 1 (2 s + 1 and s + 0.5 sample to the same
    # denominator, counted once)
    assert model.n == 3
    np.testing.assert_array_equal(model.a_blocks[2:, 1, 1], 0.0)
    np.testing.assert_array_equal(model.a_blocks[1:, 2, 2], 0.0)
    assert model.a_blocks[0, 2, 2] == pytest.approx(-np.exp(-0.25), rel=1e-15)
    count = 50
    for i in range(2):
        u = np.zeros((count, 2))
        u[:, i] = 1.0
        y = model.simulate(u)
        for j in range(3):
            response = step(G[j, i], count, 0.5)
            d = delay[j, i]
            np.testing.assert_allclose(y[:, j], np.r_[np.zeros(d), response[: count + 1 - d]], rtol=1e-10, atol=1e-10)


def test_equal_denominators_in_a_row_are_counted_once():
    G = control.tf([[[1.0], [2.0]], [[1.0], [1.0]]], [[[1.0, -0.5], [1.0, -0.5]], [[1.0, -0.5], [1.0, -0.9]]], dt=1)
    model = Carima.from_control(G, delay=2)  # one number: every channel
    np.testing.assert_array_equal(model.delays, [[2, 2], [2, 2]])
    np.testing.assert_allclose(model.a_blocks[:, 0, 0], [-0.5, 0.0])  # order 1, padded to n = 2
    np.testing.assert_allclose(model.a_blocks[:, 1, 1], [-1.4, 0.45])
    np.testing.assert_allclose(model.b_blocks[2, 0], [1.0, 2.0])


def test_scipy_systems_mimo():
    A = np.array([[-1.0, 0.3], [0.0, -0.5]])
    B = np.array([[1.0, 0.0], [0.2, 1.0]])
    C = np.array([[1.0, 0.0], [1.0, 1.0]])
    model = Carima.from_control(signal.lti(A, B, C, np.zeros((2, 2))), dt=0.1)
    d = signal.cont2discrete((A, B, C, np.zeros((2, 2))), 0.1, method="zoh")
    u = np.random.default_rng(1).normal(size=(60, 2))
    _, expected, _ = signal.dlsim(d[:4] + (0.1,), np.r_[u, np.zeros((1, 2))])
    np.testing.assert_allclose(model.simulate(u), expected, rtol=1e-10, atol=1e-12)
    simo = Carima.from_control(signal.dlti([[1.0], [0.5]], [1.0, -0.4], dt=0.2))  # one input, two outputs
    assert (simo.ny, simo.nu, simo.dt) == (2, 1, 0.2)
    np.testing.assert_allclose(simo.markov(3)[:, :, 0], [[1.0, 0.5], [0.4, 0.2], [0.16, 0.08]])


def test_from_control_round_trips_through_to_control():
    model = Carima.from_control(wood_berry(), delay=WB_DELAY, dt=1.0)
    again = Carima.from_control(model.to_control())
    assert again.dt == 1.0
    np.testing.assert_allclose(again.markov(40), model.markov(40), rtol=0, atol=1e-10)


@pytest.mark.parametrize(
    "make, error, match",
    [
        (
            lambda: Carima.from_control(wood_berry(), delay=[1, 3], dt=1.0),
            ValueError,
            r"^delay must be one number \(every channel\) or one per channel, shape \(ny, nu\) = \(2, 2\) for this "
            r"system of 2 outputs x 2 inputs, got shape \(2,\)$",
        ),
        (
            lambda: Carima.from_control(wood_berry(), delay=[[1, 3.5], [7, 3]], dt=1.0),
            ValueError,
            r"^delay\[0, 1\] = 3.5 is not a whole number of samples$",
        ),
        (
            lambda: Carima.from_control(wood_berry(), delay=[[1, 3], [-7, 3]], dt=1.0),
            ValueError,
            r"^delay must be >= 0, got delay\[1, 0\] = -7.0$",
        ),
        (lambda: Carima.from_control(wood_berry(), delay=[[True, 1], [1, 1]], dt=1.0), TypeError, r"^delay must be"),
        (lambda: Carima.from_control(wood_berry(), delay=-1, dt=1.0), ValueError, r"^delay must be >= 0, got -1$"),
        (
            lambda: Carima.from_control(control.tf([1.0], [1.0, 0.5], dt=1), delay=[[1]]),
            TypeError,
            r"^delay must be a whole number of samples for a SISO system, got shape \(1, 1\) \(a \(ny, nu\) array",
        ),
        (lambda: Carima.from_control(wood_berry()), ValueError, "continuous: give dt"),
        (
            lambda: Carima.from_control(control.tf([[[1.0], [1.0, 0.0]]], [[[1.0, 0.5], [1.0, 0.2]]], dt=1)),
            ValueError,
            r"^the channel input 1 -> output 0 is not strictly proper \(numerator degree 1, denominator degree 1\)",
        ),
        (
            lambda: Carima.from_control(control.ss(-np.eye(2), np.eye(2), np.eye(2), np.eye(2)), dt=0.1),
            ValueError,
            r"^the channel input 0 -> output 0 is not strictly proper",
        ),
        (
            lambda: Carima.from_control(control.tf([[[1.0], [1.0]]], [[[1.0, 0.5], [1.0, 0.2]]], dt=0.1), dt=0.2),
            ValueError,
            "discrete with dt = 0.1",
        ),
        (
            lambda: Carima.from_control(control.tf([[[0.0], [1.0]]], [[[1.0, 0.5], [1.0, 0.2]]], dt=1)),
            ValueError,
            r"input 0 never reaches any output",
        ),
    ],
)
def test_from_control_errors(make, error, match):
    with pytest.raises(error, match=match):
        make()


# --- errors of the constructor ---------------------------------------------------------------


@pytest.mark.parametrize(
    "make, error, match",
    [
        (lambda: Carima(FULL_A, np.ones((2, 3, 2))), ValueError, r"^a has shape \(2, 2, 2\) but b has 3 output\(s\)"),
        (lambda: Carima(np.ones((2, 2, 3)), FULL_B), ValueError, r"^a has shape \(2, 2, 3\) but b has 2"),
        (lambda: Carima([[-0.5]], B_CHANNELS), ValueError, r"^a has 1 per-output coefficient array\(s\) but b has 2"),
        (
            lambda: Carima([-0.5], B_CHANNELS),
            ValueError,
            r"^a is 1-D, one output's A, but b has 2 outputs \(b as nested lists is read per channel",
        ),
        (
            lambda: Carima(A_ROWS, [[[1.0], [0.5]], [[0.2]]]),
            ValueError,
            r"^b\[1\] has 1 channel\(s\) but b\[0\] has 2: per channel, b is ny lists of nu",
        ),
        (lambda: Carima(A_ROWS, [[[1.0], 0.5], [[0.2], [1.0]]]), ValueError, r"^b\[0\]\[1\] must be a 1-D sequence"),
        (
            lambda: Carima(A_ROWS, [[[1.0], ["x"]], [[0.2], [1.0]]]),
            TypeError,
            r"^b\[0\]\[1\] must be a sequence of real",
        ),
        (lambda: Carima(np.ones((2, 2, 2, 1)), FULL_B), ValueError, r"^a must be the full A, shape \(n, ny, ny\)"),
        (
            lambda: Carima([[-0.5], [-0.8, np.nan]], B_CHANNELS),
            ValueError,
            r"^a must be finite; got a\[1\]\[1\] = nan$",
        ),
        (
            lambda: Carima(np.where(np.arange(8).reshape(2, 2, 2) == 5, np.inf, FULL_A), FULL_B),
            ValueError,
            r"^a must be finite; got a\[1, 0, 1\] = inf$",
        ),
        (
            lambda: Carima(A_ROWS, [[[1.0], [0.0, -np.inf]], [[0.2], [1.0]]]),
            ValueError,
            r"^b must be finite; got b\[0\]\[1\]\[1\] = -inf$",
        ),
        (
            lambda: Carima(FULL_A, np.where(np.arange(8).reshape(2, 2, 2) == 6, np.nan, FULL_B)),
            ValueError,
            r"^b must be finite; got b\[1, 1, 0\] = nan$",
        ),
        (
            lambda: Carima(A_ROWS, [[[1.0], [0.0]], [[0.2], [0.0, 0.0]]]),
            ValueError,
            r"^b must not be all zero: the input would never reach the output; input 1 never reaches any output: "
            r"b\[:, :, 1\] \(column 1 of B\) is all zero$",
        ),
        (
            lambda: Carima(np.concatenate([np.eye(2)[None], FULL_A]), FULL_B),
            ValueError,
            r"^a\[0\] is the identity in a of shape \(3, 2, 2\): a holds A_1..A_n, the A_0 = I of A is implied\. "
            r"For a full A \[I, A_1, \.\.\] pass a_full=True",
        ),
        (lambda: Carima(FULL_A, FULL_B, a_full=True), ValueError, r"^with a_full=True, a must be \[I, A_1, \.\.\]"),
        (
            lambda: Carima([[1.0, -0.5], [-0.8, 0.1]], B_CHANNELS),
            ValueError,
            r"^a\[0\]\[0\] == 1 in a\[0\] = \[1.0, -0.5\]: a holds a1..an of each output.*a_full=True",
        ),
        (
            lambda: Carima([[1.0, -0.5], [-0.8, 0.1]], B_CHANNELS, a_full=True),
            ValueError,
            r"^with a_full=True, each output's a must be \[1, a1, \.\.\].*got a\[1\] = \[-0.8, 0.1\]$",
        ),
        (lambda: Carima([[], []], B_CHANNELS), ValueError, r"^a and b must each have at least one coefficient"),
        (
            lambda: Carima(np.zeros((1, 2, 2)), np.zeros((1, 2, 0))),
            ValueError,
            r"b has shape \(1, 2, 0\): a model needs",
        ),
        (
            lambda: MODEL.simulate(np.zeros(10)),
            ValueError,
            r"^u must have shape \(T, nu\) = \(T, 2\) \(time-major\), got \(10,\)$",
        ),
        (lambda: MODEL.simulate(np.zeros((10, 2)), np.zeros((10, 2))), ValueError, r"^w must have shape \(T\+1, ny\)"),
    ],
)
def test_constructor_errors_name_the_array(make, error, match):
    with pytest.raises(error, match=match):
        make()


# --- the task per output ---------------------------------------------------------------------

TASK = PointToPoint([[20, 50], [35], []], [[1.0, 2.0], [-1.0], []], T=60)


def test_a_task_per_output():
    assert (TASK.ny, TASK.s, TASK.T) == (3, 3, 60)
    assert isinstance(TASK.times, tuple) and isinstance(TASK.values, tuple)
    np.testing.assert_array_equal(TASK.times[0], [20, 50])
    assert TASK.times[2].dtype == np.int64 and TASK.values[2].size == 0
    pairs = TASK.per_output
    assert len(pairs) == 3 and pairs[1][0].tolist() == [35] and pairs[1][1].tolist() == [-1.0]
    t, j, v = TASK.flat()
    assert t.dtype == np.int32 and j.dtype == np.int32 and v.dtype == np.float64
    assert (t.tolist(), j.tolist(), v.tolist()) == ([20, 35, 50], [0, 1, 0], [1.0, -1.0, 2.0])
    same_time = PointToPoint([[10, 30], [10]], [[1.0, 3.0], [2.0]], T=30).flat()
    assert (same_time[0].tolist(), same_time[1].tolist(), same_time[2].tolist()) == ([10, 10, 30], [0, 1, 0], [1, 2, 3])
    assert repr(TASK) == "PointToPoint(times=[[20, 50], [35], []], values=[[1.0, 2.0], [-1.0], []], T=60)"
    with pytest.raises(ValueError, match="read-only"):
        TASK.times[0][0] = 3


def test_error_sums_over_outputs_and_their_points():
    rng = np.random.default_rng(2)
    Y = rng.normal(size=(4, 61, 3))
    expected = (1.0 - Y[:, 20, 0]) ** 2 + (2.0 - Y[:, 50, 0]) ** 2 + (-1.0 - Y[:, 35, 1]) ** 2
    np.testing.assert_allclose(TASK.error(Y), expected, rtol=1e-15)
    np.testing.assert_allclose(TASK.error(Y[1]), expected[1], rtol=1e-15)
    for bad in (np.zeros((61, 2)), np.zeros((60, 3)), np.zeros(61)):
        with pytest.raises(ValueError, match=r"^y must have shape \(\.\.\., T\+1, ny\) = \(\.\.\., 61, 3\), got"):
            TASK.error(bad)


def test_seconds_dt_and_from_seconds_per_output():
    task = PointToPoint.from_seconds([[0.5, 1.2], [], [0.3]], [[1.0, 2.0], [], [0.0]], duration=2.0, dt=0.1)
    assert task.dt == 0.1 and task.T == 20 and task.ny == 3
    assert [t.tolist() for t in task.times] == [[5, 12], [], [3]]
    assert [s.tolist() for s in task.seconds] == [[0.5, 1.2000000000000002], [], [0.30000000000000004]]
    back = task.with_dt(None)
    assert back.dt is None and back.seconds is None and back.ny == 3 and repr(back).endswith("T=20)")
    with pytest.raises(
        ValueError, match=r"^times\[1\]: 0.35 s is not on the sample grid of dt = 0.1 s \(3.5 samples\)$"
    ):
        PointToPoint.from_seconds([[0.5], [0.35]], [[1.0], [2.0]], duration=2.0, dt=0.1)


def test_a_task_of_one_output_per_output_is_the_siso_task():
    task = PointToPoint([[5, 10]], [[1.0, 2.0]], T=12)
    assert (
        task.ny == 1
        and task.times.shape == (2,)
        and repr(task) == "PointToPoint(times=[5, 10], values=[1.0, 2.0], T=12)"
    )
    siso = PointToPoint([5, 10], [1.0, 2.0], T=12)
    assert siso.ny == 1 and siso.s == 2 and siso.per_output[0][0] is siso.times
    t, j, v = siso.flat()
    assert (t.tolist(), j.tolist(), v.tolist()) == ([5, 10], [0, 0], [1.0, 2.0])


@pytest.mark.parametrize(
    "make, error, match",
    [
        (
            lambda: PointToPoint([[5, 10], [3, 3]], [[1, 2], [3, 4]], 12),
            ValueError,
            r"^times must be strictly increasing integers inside 1..T; got times\[1\]\[1\] = 3 in output 1's times "
            r"\[3, 3\], T = 12$",
        ),
        (
            lambda: PointToPoint([[5, 13], [3]], [[1, 2], [3]], 12),
            ValueError,
            r"; got times\[0\]\[1\] = 13 in output 0's",
        ),
        (
            lambda: PointToPoint([[5], [0, 4]], [[1], [3, 4]], 12),
            ValueError,
            r"; got times\[1\]\[0\] = 0 in output 1's",
        ),
        (lambda: PointToPoint([[5], [2.5]], [[1], [3]], 12), ValueError, r"; got times\[1\]\[0\] = 2.5 in output 1's"),
        (
            lambda: PointToPoint([[5, 10], [3]], [[1, 2], [3, 4]], 12),
            ValueError,
            r"^values\[1\] must have one entry per time of output 1: 1 times, 2 values$",
        ),
        (
            lambda: PointToPoint([[5, 10], [3]], [1.0, 2.0], 12),
            ValueError,
            r"^values must be given per output as times are: a list of 2 sequences",
        ),
        (lambda: PointToPoint([[5, 10], [3]], [[1, 2]], 12), ValueError, r"a list of 2 sequences, got \[\[1, 2\]\]$"),
        (
            lambda: PointToPoint([[5, 10], [3]], [[1, 2], [np.inf]], 12),
            ValueError,
            r"^values \(the targets\) must be finite.*; first at values\[1\]\[0\] = inf \(at most .* for s = 3\)$",
        ),
        (
            lambda: PointToPoint([[], []], [[], []], 12),
            ValueError,
            r"^times must be strictly increasing .*; no output has a critical time \(times = \[\[\], \[\]\]\), T = 12$",
        ),
        (lambda: PointToPoint([[5], [3]], [[1], [3]], 0), ValueError, r"^T must lie in 1..2147483646"),
        (lambda: PointToPoint([[5], ["a"]], [[1], [3]], 12), TypeError, r"^times\[1\] must be a sequence of real"),
        (lambda: PointToPoint([[5], [3]], [[1], [True]], 12), TypeError, r"^values\[1\] must be a sequence of real"),
    ],
)
def test_task_errors_name_the_output_and_index(make, error, match):
    with pytest.raises(error, match=match):
        make()


def test_a_task_for_another_number_of_outputs_is_refused():
    siso = ipilc.IPILC(Carima([-0.5], [1.0]))
    with pytest.raises(ValueError, match=r"^the task has points for 3 output\(s\) and the model has 1: a SISO model"):
        siso.run(TASK, 2)
    with pytest.raises(ValueError, match=r"^the plant has 2 output\(s\) x 2 input\(s\) and the model 1 x 1$"):
        siso.run(PointToPoint([5], [1.0], T=10), 2, plant=MODEL)


# --- SISO stays as it was ----------------------------------------------------------------------


def test_siso_keeps_its_forms_and_gains_the_mimo_attributes_consistently():
    model = Carima([-1.5, 0.7], [0.0, 1.0, 0.5], dt=0.1)
    assert model.a.shape == (2,) and model.b.shape == (3,)
    assert (model.ny, model.nu, model.is_siso, model.n, model.m, model.delay) == (1, 1, True, 2, 3, 1)
    assert model.a_blocks.shape == (2, 1, 1) and model.b_blocks.shape == (3, 1, 1)
    np.testing.assert_array_equal(model.delays, [[1]])
    np.testing.assert_array_equal(model.input_delays, [1])
    assert model.markov(4).shape == (4,) and model.simulate(np.ones(5)).shape == (6,)
    assert repr(model) == "Carima(a=[-1.5, 0.7], b=[0.0, 1.0, 0.5], dt=0.1)"
    task = PointToPoint([32, 40], [6, 8], T=100)
    assert task.times.shape == (2,) and task.values.shape == (2,) and task.error(np.zeros((3, 101))).shape == (3,)
    siso_from_control = Carima.from_control(control.tf([1.0, 0.5], [1.0, -1.5, 0.7], dt=1), delay=2)
    assert repr(siso_from_control) == "Carima(a=[-1.5, 0.7], b=[0.0, 0.0, 1.0, 0.5], dt=1)"
