"""Bad input gets a ValueError that names the parameter and the rule."""

import math

import numpy as np
import pytest

import ipilc
from ipilc import _core, oracle

MODEL = ipilc.Carima([-1.5, 0.7], [1.0, 0.5])
TASK = ipilc.PointToPoint([32, 40, 65, 92], [6, 8, -5, 9], T=100)


@pytest.mark.parametrize("a, b, match", [
    ([], [1.0], "a must be a non-empty"),
    ([0.5, math.nan], [1.0], "a must be finite"),
    ([0.5, math.inf], [1.0], "a must be finite"),
    ([0.5], [], "b must be a non-empty"),
    ([0.5], [1.0, math.nan], "b must be finite"),
    ([0.5], [0.0, 0.0], "b must not be all zero"),
    ([[0.5]], [1.0], "a must be a non-empty 1-D"),
    (["x"], [1.0], "a must be a sequence of numbers"),
    ([0.5 + 1j], [1.0], "a must be a sequence of numbers"),
    ([0.5], [[1.0], [1.0, 2.0]], "b must be a sequence of numbers"),
])
def test_model(a, b, match):
    with pytest.raises(ValueError, match=match):
        ipilc.Carima(a, b)


@pytest.mark.parametrize("times, values, T, match", [
    ([10, 10], [1, 2], 20, "times must be strictly increasing"),
    ([12, 10], [1, 2], 20, "times must be strictly increasing"),
    ([0, 10], [1, 2], 20, r"times must lie in 1..T"),
    ([10, 21], [1, 2], 20, r"times must lie in 1..T"),
    ([], [], 20, "times must be a non-empty"),
    ([1.5], [1], 20, "times must be integers"),
    ([math.inf], [1], 20, "times must be integers"),
    (["a"], [1], 20, "times must be a sequence of integers"),
    ([10, 15], [1], 20, "values must have 2 entries"),
    ([10, 15], [1, math.nan], 20, "values must be finite"),
    ([10], [1], 0, "T must be >= 1"),
])
def test_task(times, values, T, match):
    with pytest.raises(ValueError, match=match):
        ipilc.PointToPoint(times, values, T)


@pytest.mark.parametrize("cls", [ipilc.IPILC, oracle.IPILC])
@pytest.mark.parametrize("kw, match", [
    (dict(N=0), "N must be >= 1"),
    (dict(M=0), "M must be >= 1"),
    (dict(N=3, M=4), "M must be <= N"),
    (dict(N=2.5), "N must be an integer"),
    (dict(Q=np.eye(3)), r"Q must be a scalar or a \(4, 4\) array"),
    (dict(S=np.eye(4)), r"S must be a scalar or a \(3, 3\) array"),
    (dict(Q=np.triu(np.ones((4, 4)))), "Q must be symmetric"),
    (dict(S=-1.0), "S must be positive definite"),
    (dict(Q=np.diag([1.0, 1.0, 0.0, 1.0])), "Q must be positive definite"),
    (dict(Q=math.nan), "Q must be finite"),
    (dict(Q="abc"), "Q must be a scalar or an array of numbers"),
    (dict(S=1j), "S must be a scalar or an array of numbers"),
])
def test_tuning(cls, kw, match):
    with pytest.raises(ValueError, match=match):
        cls(MODEL, **{**dict(N=4, M=3), **kw})


@pytest.mark.parametrize("cls", [ipilc.IPILC, oracle.IPILC])
@pytest.mark.parametrize("kw, match", [
    (dict(lambda0=0.0), r"lambda0 must lie in \(-2, 0\)"),
    (dict(lambda0=-2.0), r"lambda0 must lie in \(-2, 0\)"),
    (dict(lambda0=0.3), r"lambda0 must lie in \(-2, 0\)"),
    (dict(lambda0=math.nan), r"lambda0 must lie in \(-2, 0\)"),
    (dict(lambda0="x"), "lambda0 must be a real number"),
    (dict(lambda0=None), "lambda0 must be a real number"),
    (dict(lambda0=[-0.5, -0.5]), "lambda0 must be a real number"),
    (dict(reference="sliding"), "reference must be one of"),
    (dict(iterations=0), "iterations must be >= 1"),
    (dict(initial_reference="cubic"), "initial_reference must be one of"),
    (dict(initial_reference=np.zeros(100)), r"initial_reference must have shape \(101,\)"),
    (dict(initial_reference=np.full(101, math.inf)), "initial_reference must be finite"),
    (dict(disturbance=np.zeros((3, 101))), r"disturbance must have shape \(2, 101\)"),
    (dict(disturbance=np.full((2, 101), math.nan)), "disturbance must be finite"),
    (dict(plant="model"), "plant must be an ipilc.Carima"),
])
def test_run(cls, kw, match):
    with pytest.raises(ValueError, match=match):
        cls(MODEL).run(TASK, **{**dict(iterations=2), **kw})


@pytest.mark.parametrize("cls", [ipilc.IPILC, oracle.IPILC])
def test_horizon_must_see_the_input(cls):
    delayed = ipilc.Carima([-0.5], [0.0, 0.0, 1.0])  # two samples of extra dead time: g1 = g2 = 0
    with pytest.raises(ValueError, match=r"N must exceed the model's extra input delay \(2 leading zeros"):
        cls(delayed, N=2, M=1)
    ctl = cls(delayed, N=3, M=1)
    with pytest.warns(UserWarning, match="critical time t_1 = 2 lies within the model's input delay"):
        ctl.run(ipilc.PointToPoint([2, 9], [1.0, 1.0], T=12), 2)


def test_weights_are_made_exactly_symmetric():
    # Within the symmetry tolerance, Q is symmetrised, so the C++ core (stricter) accepts it too.
    Q = np.eye(4) + 5e-13 * np.triu(np.ones((4, 4)), 1)
    ctl = ipilc.IPILC(MODEL, Q=Q)
    np.testing.assert_array_equal(ctl.Q, ctl.Q.T)
    assert np.isfinite(ctl.run(TASK, 2).errors).all()


def test_fixed_reference_ignores_lambda0():
    res = ipilc.IPILC(MODEL).run(TASK, 2, reference="fixed", lambda0=5.0)
    np.testing.assert_array_equal(res.reference[0], res.reference[1])


def test_keep_and_dtype():
    with pytest.raises(ValueError, match="keep must be 'all' or 'last'"):
        ipilc.IPILC(MODEL).run(TASK, 2, keep="first")
    with pytest.raises(ValueError, match="dtype must be float64 or float32"):
        ipilc.IPILC(MODEL).run(TASK, 2, dtype=np.int32)


def test_core_reports_its_own_checks():
    # The bindings are a backstop: a Status from the core becomes a ValueError with its message.
    eye = np.eye(2)
    args = dict(a=[0.5], b=[0.0], Q=eye, S=eye[:1, :1], times=np.array([3]), initial_reference=np.zeros(6),
                lambda0=-0.5, iterations=1, plant_a=[0.5], plant_b=[1.0], disturbance=None, keep=1)
    with pytest.raises(ValueError, match="b must not be all zero"):
        _core.run(**args)
    with pytest.raises(ValueError, match="Q must be symmetric positive definite"):
        _core.run(**{**args, "b": [1.0], "Q": -eye})
    with pytest.raises(ValueError, match="critical times must be strictly increasing inside 1..T"):
        _core.run(**{**args, "b": [1.0], "times": np.array([9])})
    with pytest.raises(ValueError, match=r"lambda0 must lie in \(-2, 0\)"):
        _core.run(**{**args, "b": [1.0], "lambda0": -3.0})
    with pytest.raises(ValueError, match="disturbance must be a numeric array or None"):
        _core.run(**{**args, "b": [1.0], "disturbance": "abc"})
    with pytest.raises(ValueError, match="times must lie in 1..T"):
        _core.run(**{**args, "b": [1.0], "times": np.array([2**32 + 3])})
    with pytest.raises(ValueError, match=r"initial_reference must have length T\+1 with T >= 1"):
        _core.Online([0.5], [1.0], eye, eye[:1, :1], np.array([1]), np.zeros(1), -0.5)
    with pytest.raises(ValueError, match="T must be >= 1"):
        _core.initial_reference("smooth", np.array([1]), np.array([1.0]), -3)
    with pytest.raises(ValueError, match="N must exceed the input delay"):
        _core.run(**{**args, "b": [0.0, 0.0, 1.0]})
