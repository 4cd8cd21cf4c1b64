"""Models from where engineers have them (issue 11, interop): python-control and SciPy systems,
full polynomials, back to python-control, and tasks in seconds."""

import sys
import warnings

import numpy as np
import pytest
from scipy import signal

import ipilc

control = pytest.importorskip("control")  # the test extra brings it; ipilc[control] for users


def impulse(sysd, count):
    """g_1..g_count from python-control: its discrete impulse response is the pulse response / dt."""
    dt = 1.0 if sysd.dt is True else sysd.dt
    with warnings.catch_warnings():  # python-control's tf -> ss pads the numerator; SciPy warns of it
        warnings.simplefilter("ignore", signal.BadCoefficients)
        return control.impulse_response(sysd, T=np.arange(count + 1) * dt).outputs[1:] * dt


CASES = {
    "discrete tf": (control.tf([1.0, 0.5], [1.0, -1.5, 0.7], dt=1), None),
    "discrete tf, dt 0.1": (control.tf([0.2, 0.1], [1.0, -1.2, 0.4], dt=0.1), None),
    "continuous tf, zoh": (control.tf([2.0], [3.0, 1.0]), 0.5),
    "continuous 2nd order ss": (control.ss(control.tf([1.0], [1.0, 0.8, 4.0])), 0.1),
    "discrete ss with a relative degree of 2": (control.ss(control.tf([1.0], [1.0, -0.9, 0.2, 0.0], dt=1)), None),
}


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("delay", [0, 3])
def test_from_control_markov_parameters_are_the_impulse_response(name, delay):
    sys_, dt = CASES[name]
    model = ipilc.Carima.from_control(sys_, delay=delay, dt=dt)
    sysd = sys_ if dt is None else control.sample_system(sys_, dt, method="zoh")
    g = impulse(sysd, 40)
    expected = np.r_[np.zeros(delay), g][:40]
    np.testing.assert_allclose(model.markov(40), expected, rtol=0, atol=1e-12 * max(1.0, np.abs(g).max()))
    assert model.dt == (1.0 if dt is None and sys_.dt is not True and sys_.dt == 1 else dt or sys_.dt)


@pytest.mark.parametrize("name", CASES)
def test_round_trip(name):
    sys_, dt = CASES[name]
    model = ipilc.Carima.from_control(sys_, dt=dt)
    back = model.to_control()
    assert back.dt == model.dt
    np.testing.assert_allclose(impulse(back, 30), model.markov(30), rtol=0, atol=1e-12)
    again = ipilc.Carima.from_control(back)
    np.testing.assert_allclose(again.a, model.a, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(again.b, model.b, rtol=1e-13, atol=1e-15)


def test_scipy_systems():
    d = signal.dlti([1.0, 0.5], [1.0, -1.5, 0.7], dt=1)
    model = ipilc.Carima.from_control(d)
    np.testing.assert_allclose(model.a, [-1.5, 0.7])
    np.testing.assert_allclose(model.b, [1.0, 0.5])
    c = signal.lti([2.0], [3.0, 1.0])
    via_scipy = ipilc.Carima.from_control(c, dt=0.5)
    via_control = ipilc.Carima.from_control(control.tf([2.0], [3.0, 1.0]), dt=0.5)
    np.testing.assert_allclose(via_scipy.markov(20), via_control.markov(20), rtol=1e-12)


def test_a_converted_model_runs_and_converges():
    model = ipilc.Carima.from_control(control.tf([2.0], [3.0, 1.0]), delay=1, dt=0.5)
    task = ipilc.PointToPoint.from_seconds([5.0, 10.0], [1.0, -0.5], duration=15.0, dt=model.dt)
    res = ipilc.IPILC(model).run(task, 30)
    assert res.errors[-1] < 1e-9 * res.errors[0]


@pytest.mark.parametrize(
    "make, error, match",
    [
        (
            lambda: ipilc.Carima.from_control(control.tf([1.0, 0.5], [1.0, 0.2], dt=1)),
            ValueError,
            "not strictly proper .* direct feedthrough",
        ),
        (lambda: ipilc.Carima.from_control(control.tf([1.0], [1.0, 1.0])), ValueError, "continuous: give dt"),
        (
            lambda: ipilc.Carima.from_control(control.tf([1.0], [1.0, 0.5], dt=0.1), dt=0.2),
            ValueError,
            "discrete with dt = 0.1",
        ),
        (lambda: ipilc.Carima.from_control("G"), TypeError, "python-control TransferFunction"),
        (lambda: ipilc.Carima.from_polynomials([1.0, -0.5], [0.3, 1.0]), ValueError, "direct feedthrough"),
        (lambda: ipilc.Carima.from_polynomials([0.0, -0.5], [0.0, 1.0]), ValueError, "A0 != 0"),
        (
            lambda: ipilc.PointToPoint.from_seconds([0.35], [1.0], 2.0, 0.1),
            ValueError,
            r"times: 0.35 s is not on the sample grid of dt = 0.1 s \(3.5 samples\)",
        ),
        (lambda: ipilc.PointToPoint.from_seconds([0.3], [1.0], 2.05, 0.1), ValueError, "duration: 2.05 s"),
    ],
)
def test_bad_systems(make, error, match):
    with pytest.raises(error, match=match):
        make()


def test_a_mimo_system_is_a_mimo_model():
    # Refused before issue 23 ("must be SISO"); test_mimo_model.py checks the MIMO models.
    model = ipilc.Carima.from_control(control.tf([[[1.0]], [[1.0]]], [[[1.0, 0.5]], [[1.0, 0.2]]], dt=1))
    assert (model.ny, model.nu) == (2, 1)
    np.testing.assert_allclose(model.markov(2)[:, :, 0], [[1.0, 1.0], [-0.5, -0.2]])


def test_from_polynomials_normalises():
    model = ipilc.Carima.from_polynomials([2.0, 2.0, 1.0], [0.0, 1.0], dt=0.2)
    np.testing.assert_allclose(model.a, [1.0, 0.5])
    np.testing.assert_allclose(model.b, [0.5])
    assert model.dt == 0.2


def test_a_full_denominator_passed_as_a_is_refused():
    num, den = control.tfdata(control.tf([1.0, 0.5], [1.0, -1.5, 0.7], dt=1))
    with pytest.raises(ValueError, match=r"a\[0\] == 1 in a = \[1.0, -1.5, 0.7\]: a holds a1..an.*a_full=True"):
        ipilc.Carima(a=den[0][0], b=num[0][0])
    full = ipilc.Carima(a=den[0][0], b=num[0][0], a_full=True)
    np.testing.assert_array_equal(full.a, [-1.5, 0.7])
    assert repr(ipilc.Carima([1.0, 1.0], [1.0], a_full=True)) == "Carima(a=[1.0, 1.0], a_full=True, b=[1.0])"


def test_to_control_without_python_control_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "control", None)
    with pytest.raises(ImportError, match=r"pip install ipilc\[control\]"):
        ipilc.Carima([-0.5], [1.0]).to_control()
