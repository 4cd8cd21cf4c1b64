"""Every bad value named with its value and, for arrays, its first bad index (the core's rule, then
where it broke); an argument that would be ignored is refused."""

import numpy as np
import pytest

import ipilc
from ipilc import _core

MODEL = ipilc.Carima([-0.9], [1.0, 0.5])
TASK = ipilc.PointToPoint([5, 10], [1.0, 2.0], T=10)


@pytest.mark.parametrize(
    "make, match",
    [
        (
            lambda: ipilc.IPILC(MODEL, N=4, M=2, Q=-1.0),
            r"^Q must be symmetric positive definite; got Q = -1, whose smallest eigenvalue is -1$",
        ),
        (
            lambda: ipilc.IPILC(MODEL, N=4, M=2, Q=np.diag([1.0, 1.0, -2.0, 1.0])),
            r"^Q must be .*; got Q = <4x4 array>, whose smallest eigenvalue is -2$",
        ),
        (lambda: ipilc.IPILC(MODEL, N=4, M=2, S=np.nan), r"^S must be .*; got S\[0, 0\] = nan$"),
        (
            lambda: ipilc.IPILC(MODEL, N=2, M=2, S=[[1.0, 0.5], [0.0, 1.0]]),
            r"; got S\[0, 1\] = 0.5 but S\[1, 0\] = 0.0$",
        ),
        (
            lambda: ipilc.Constraints(u_min=1, u_max=0),
            r"u_min <= u_max.*; first at sample t = 0: u_min = 1.0, u_max = 0.0$",
        ),
        (
            lambda: ipilc.Constraints(u_min=[0.0] * 5 + [1.0] + [0.0] * 4, u_max=0.5),
            r"; first at sample t = 5: u_min = 1.0, u_max = 0.5$",
        ),
        (
            lambda: ipilc.Constraints(du_max=[1.0, 1.0, np.nan]),
            r"^du_max must be >= 0.*; first at sample t = 2: du_max = nan$",
        ),
        (
            lambda: ipilc.Constraints(v_max=[1.0, -1.0], du_max=2.0),
            r"; first at sample t = 1: du_max = 2.0, v_max = -1.0$",
        ),
        (lambda: ipilc.Carima([-0.9, np.nan], [1.0]), r"^a must be finite; got a\[1\] = nan$"),
        (lambda: ipilc.Carima([-0.9], [1.0, 0.0, -np.inf]), r"^b must be finite; got b\[2\] = -inf$"),
        (
            lambda: ipilc.PointToPoint([5, 12, 13], [1.0, 2.0, 3.0], T=12),
            r"^times must .*; got times\[2\] = 13 in times",
        ),
        (lambda: ipilc.PointToPoint([5, 5], [1.0, 2.0], T=10), r"; got times\[1\] = 5 in times \[5, 5\], T = 10$"),
        (
            lambda: ipilc.PointToPoint([5, 10], [1.0, np.inf], T=10),
            r"^values \(the targets\) .*; first at values\[1\] = inf \(at most",
        ),
        (
            lambda: ipilc.IPILC(MODEL).run(TASK, 3, noise=np.where(np.arange(33).reshape(3, 11) == 25, np.nan, 0.0)),
            r"^the measurement noise .*; first at noise\[2, 3\] = nan \(at most",
        ),
        (
            lambda: ipilc.IPILC(MODEL).run(
                TASK, 2, disturbance=np.where(np.arange(22).reshape(2, 11) == 4, 1e300, 0.0)
            ),
            r"^the disturbance .*; first at disturbance\[0, 4\] = 1e\+300 \(at most 3.35e\+153 for s = 2\)$",
        ),
        (
            lambda: ipilc.IPILC(MODEL).run(TASK, 2, initial_reference=np.r_[np.zeros(7), np.nan, np.zeros(3)]),
            r"^the reference must be finite.*; first at initial_reference\[7\] = nan",
        ),
        (
            lambda: ipilc.IPILC(MODEL).run(TASK, 2, initial_batch=(np.r_[np.zeros(9), np.inf], np.zeros(11))),
            r"^the batch memory .*; first at initial_batch u0\[9\] = inf",
        ),
    ],
)
def test_the_bad_value_is_named_with_its_index(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_a_leading_one_is_refused_unless_a_is_full():
    with pytest.raises(ValueError, match=r"^a\[0\] == 1 in a = \[1.0, -0.9\]: a holds a1..an, the leading 1 of A"):
        ipilc.Carima([1.0, -0.9], [1.0])
    model = ipilc.Carima([1.0, -0.9], [1.0], a_full=True)  # A = 1 - 0.9 q^-1
    np.testing.assert_array_equal(model.a, [-0.9])
    np.testing.assert_array_equal(model.markov(3), ipilc.Carima([-0.9], [1.0]).markov(3))
    oscillating = ipilc.Carima([1.0, 1.0], [1.0], a_full=True)  # a1 = 1: A = 1 + q^-1
    np.testing.assert_array_equal(oscillating.markov(4), [1.0, -1.0, 1.0, -1.0])
    with pytest.raises(ValueError, match=r"^with a_full=True, a must be \[1, a1, ..\].*got \[2.0, 1.0\]"):
        ipilc.Carima([2.0, 1.0], [1.0], a_full=True)
    with pytest.raises(
        ValueError, match=r"with a_full=True, a must be \[1, a1, ..\] with at least one a_i, got \[1.0\]"
    ):
        ipilc.Carima([1.0], [1.0], a_full=True)


@pytest.mark.parametrize("lambda0", [0.3, -0.5, "x"])
def test_lambda0_with_the_fixed_reference_is_refused(lambda0):
    ctl = ipilc.IPILC(MODEL)
    with pytest.raises(ValueError, match=r"has no effect with the fixed reference.*reference='updating'"):
        ctl.run(TASK, 2, reference="fixed", lambda0=lambda0)
    with pytest.raises(ValueError, match=r"has no effect with the fixed reference"):
        ipilc.analysis.convergence(ctl, TASK, "fixed", lambda0=lambda0)
    ctl.run(TASK, 2, reference="fixed", lambda0=_core.defaults["lambda0"])  # the default, written out


def test_online_applied_names_the_value():
    online = ipilc.IPILC(MODEL).online(TASK)
    online.begin_batch()
    online.step(0.0)
    with pytest.raises(ValueError, match=r"^applied\(\) reports .*; got u = nan$"):
        online.applied(float("nan"))
