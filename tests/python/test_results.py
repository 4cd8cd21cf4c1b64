"""Results (one base for IPILC's and the baselines'), their plot() and to_pandas(), reprs, and the
gains as the core computes them against the oracle's matrices of eqs. (14)-(22)."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import ipilc  # noqa: E402
from ipilc import baselines, oracle  # noqa: E402

CASE = ipilc.paper_case("stable")


@pytest.fixture(scope="module")
def results():
    ctl = ipilc.IPILC(CASE.model, **CASE.tuning)
    return {
        "ipilc": ctl.run(CASE.task, 6),
        "last": ctl.run(CASE.task, 6, keep="last"),
        "oracle": oracle.IPILC(CASE.model, **CASE.tuning).run(CASE.task, 3),
        "gradient": baselines.GradientP2P(CASE.model).run(CASE.task, 4),
    }


def test_one_base_with_an_iteration_axis(results):
    for name, res in results.items():
        assert isinstance(res, ipilc.BatchResult), name
        assert res.y.shape == (res.k.size, CASE.task.T + 1) and res.u.shape == (res.k.size, CASE.task.T)
        np.testing.assert_array_equal(res.t, np.arange(CASE.task.T + 1))
        assert res.task is CASE.task
    np.testing.assert_array_equal(results["ipilc"].k, np.arange(1, 7))
    np.testing.assert_array_equal(results["last"].k, [6])
    np.testing.assert_array_equal(results["last"].y[0], results["ipilc"].y[-1])
    assert results["gradient"].iterations == 4


def test_repr_says_what_ran(results):
    r = results["ipilc"]
    assert repr(r) == f"Result(iterations=6, T=100, s=4, kept=6, E_p(1)={r.errors[0]:.3e}, E_p(6)={r.errors[-1]:.3e})"
    assert repr(results["gradient"]).startswith("LiftedResult(iterations=4, T=100, s=4, kept=4,")
    assert (
        repr(ipilc.IPILC(CASE.model, **CASE.tuning)) == "IPILC(Carima(a=[-1.5, 0.7], b=[1.0, 0.5]), N=4, M=3, Q=5, S=1)"
    )
    assert repr(ipilc.IPILC(CASE.model, Q=np.diag([1.0, 2, 3, 4]))).endswith("Q=<4x4 array>, S=1)")
    assert (
        repr(baselines.GradientP2P(CASE.model))
        == "GradientP2P(Carima(a=[-1.5, 0.7], b=[1.0, 0.5]), beta=None, lifted='rows')"
    )
    assert repr(baselines.NormOptimalP2P(CASE.model, q=2.0)).endswith("q=2, r=1, lifted='rows')")
    online = ipilc.IPILC(CASE.model).online(CASE.task)
    assert repr(online) == "Online(T=100, s=4, iterations done=0, between batches)"
    online.begin_batch()
    online.step(0.0)
    assert repr(online) == "Online(T=100, s=4, iterations done=0, batch open at t = 1)"


def test_to_pandas(results):
    pd = pytest.importorskip("pandas")  # the test extra brings it; ipilc[pandas] for users
    r = results["ipilc"]
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == ["y", "u", "reference"]
    assert df.index.names == ["k", "t"] and len(df) == 6 * 101
    np.testing.assert_array_equal(df.loc[3, "y"].to_numpy(), r.y[2])
    np.testing.assert_array_equal(df.loc[3, "u"].to_numpy()[:-1], r.u[2])
    assert np.isnan(df.loc[3, "u"].iloc[-1])  # u(T) does not exist
    np.testing.assert_array_equal(df.loc[6, "reference"].to_numpy(), r.reference[5])
    assert list(results["gradient"].to_pandas().columns) == ["y", "u"]


def test_plot(results):
    fig = results["ipilc"].plot([1, 6])
    try:
        assert len(fig.axes) == 4  # E_p, y, u, reference
        np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), results["ipilc"].errors)
        y_lines = fig.axes[1].lines
        assert [line.get_label() for line in y_lines] == ["k = 1", "k = 6", "targets"]
        np.testing.assert_array_equal(y_lines[1].get_ydata(), results["ipilc"].y[5])
        np.testing.assert_array_equal(y_lines[2].get_xdata(), CASE.task.times)
    finally:
        plt.close(fig)
    plt.close(results["gradient"].plot())
    with pytest.raises(ValueError, match=r"iterations \[2\] were not kept \(kept: \[6\]\)"):
        results["last"].plot([2])


@pytest.mark.parametrize("name", ["stable", "unstable"])
def test_gains_against_the_oracle_matrices(name):
    """Column h-1 of k is the first row of K_t (eq. 22) for N_t = h; cy, cv fold F (eq. 19) into it."""
    case = ipilc.paper_case(name)
    ctl = ipilc.IPILC(case.model, **case.tuning)
    g = ctl.gains()
    a, b = case.model.a, case.model.b
    np.testing.assert_allclose(g.markov, case.model.markov(ctl.N), rtol=1e-13)
    for h in range(1, ctl.N + 1):
        Mh = min(ctl.M, h)
        A0, A1, B0, B1 = oracle.carima_matrices(a, b, h)
        A1inv = np.linalg.inv(A1)
        G = (A1inv @ B1)[:, :Mh]
        Q, S = ctl.Q[:h, :h], ctl.S[:Mh, :Mh]
        K0 = (np.linalg.inv(G.T @ Q @ G + S) @ G.T @ Q)[0]
        scale = np.abs(K0).max()
        np.testing.assert_allclose(g.k[:h, h - 1], K0, rtol=0, atol=1e-12 * scale)
        assert np.all(g.k[h:, h - 1] == 0)
        # v = K0 . (r - H - F), F = A1^-1 (B0 v_past - A0 dy_past), pasts oldest first in the oracle.
        # The core's pasts are newest first: cy . [dy(t)..] = -K0 . F's dy part, cv the same for v.
        np.testing.assert_allclose(g.cy[:, h - 1], (-(A1inv @ A0).T @ K0)[::-1], rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(g.cv[:, h - 1], ((A1inv @ B0).T @ K0)[::-1], rtol=0, atol=1e-10 * scale)


def test_gains_stop_at_T():
    ctl = ipilc.IPILC(CASE.model, N=50, M=3)
    assert ctl.gains(T=20).k.shape == (20, 20)
    np.testing.assert_allclose(ctl.gains(T=20).k, ctl.gains().k[:20, :20], rtol=0, atol=0)
