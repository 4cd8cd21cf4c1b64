"""`ipilc reproduce`: the paper's six figures and Figs. 8 and 9 with their CSV data, and the printed
table, from one run."""

import contextlib
import io
import subprocess
import sys

import numpy as np
import pytest

from ipilc.__main__ import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        rc = main(["reproduce", "--out", str(out)])
    return rc, out, text.getvalue()


def csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


FIGURES = (1, 2, 3, 4, 5, 6, 7, 8, 9)


@pytest.mark.slow
def test_writes_the_figures_with_data(run):
    rc, out, _ = run
    assert rc == 0
    for n in FIGURES:
        png = (out / f"fig{n}.png").read_bytes()
        assert png[:8] == PNG_MAGIC and len(png) > 20_000  # a drawn figure, not an empty canvas
        header, data = csv(out / f"fig{n}.csv")
        assert data.shape[1] == len(header) and np.all(np.isfinite(data))
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"fig{n}.{e}" for n in FIGURES for e in ("png", "csv")] + ["fig8_heat.csv", "fig7_windup.csv"]
    )


@pytest.mark.slow
def test_figure_data_show_the_claims(run):
    _, out, _ = run
    h, d = csv(out / "fig1.csv")
    assert h == ["k", "ipilc_ur", "gradient_p2p", "norm_optimal_p2p"] and d.shape == (30, 4)
    assert d[-1, 1] < 1e-8 and d[-1, 2] > 50
    h, d = csv(out / "fig2.csv")
    assert h == ["k", "ur_linear", "fr_linear", "ur_smooth", "fr_smooth"]
    assert d[9, 1] < 1e-6 < d[9, 2]  # k = 10, linear: UR below 1e-6, FR not
    assert d[2, 4] < d[2, 3]  # k = 3, smooth: FR ahead of UR (shown, not hidden)
    for n, rows in ((3, 101), (4, 101), (5, 100)):  # r and y over t = 0..T, u over t = 0..T-1
        h, d = csv(out / f"fig{n}.csv")
        assert h == ["t", "k1", "k3", "k5", "k30"] and d.shape == (rows, 5)
    _, y = csv(out / "fig4.csv")
    np.testing.assert_allclose(y[[32, 40, 65, 92], 4], [6, 8, -5, 9], atol=1e-9)  # y(t_i, 30) = y_r
    h, d = csv(out / "fig6.csv")
    mean = {name: d[10:30, h.index(f"eq27_{name}_mean")].mean() for name in ("ipilc_ur", "gradient_p2p")}
    assert mean["gradient_p2p"] >= 3 * mean["ipilc_ur"]
    col = {s: d[:, h.index(f"white_ipilc_ur_{s}")] for s in ("min", "p25", "mean", "p75", "max")}
    assert np.all(col["min"] <= col["p25"]) and np.all(col["p75"] <= col["max"])
    assert np.all(col["p25"] < col["p75"]) and np.all(col["min"] < col["mean"]) and np.all(col["mean"] < col["max"])
    h, d = csv(out / "fig9.csv")  # the learning gain: slower without noise, quieter with it
    assert d.shape == (50, 13)
    clean = {g: d[:, h.index(f"clean_gamma{g}")] for g in ("1", "0.5", "0.2")}
    noisy = {g: d[:, h.index(f"noisy_gamma{g}_mean")] for g in ("1", "0.5", "0.2")}
    assert clean["1"][9] < clean["0.5"][9] < clean["0.2"][9]
    assert noisy["0.2"][40:].mean() < noisy["0.5"][40:].mean() < noisy["1"][40:].mean()
    # docs/operations.md: gamma = 0.2 is below 0.004 from iteration 28 on, 0.0028 on average over 30-50
    assert noisy["0.2"][27:].max() < 0.004 and f"{noisy['0.2'][29:].mean():.4f}" == "0.0028"
    window = {g: noisy[g][10:].mean() for g in noisy}  # iterations 11-50: 0.023, 0.009, 0.064
    assert [f"{window[g]:.3f}" for g in ("1", "0.5", "0.2")] == ["0.023", "0.009", "0.064"]


@pytest.mark.slow
def test_fig8_certificates_agree_with_the_runs_and_the_analysis(run):
    import ipilc
    from ipilc import analysis

    _, out, _ = run
    h, d = csv(out / "fig8.csv")
    assert h[:3] == ["lambda0", "rho_ur_unstable", "rho_ur_stable"] and d.shape == (39, 7)
    assert h[3:] == ["determined_ur_unstable", "norm_ur_unstable", "determined_ur_stable", "norm_ur_stable"]
    stable, unstable = ipilc.paper_case("stable"), ipilc.paper_case("unstable")
    ctl = ipilc.IPILC(stable.model, **stable.tuning)
    i = int(np.argmin(np.abs(d[:, 0] + 0.8)))
    assert d[i, 0] == pytest.approx(-0.8)
    assert d[i, 2] == analysis.convergence(ctl, stable.task, lambda0=-0.8).rho
    # Fig. 8 (a) marks where double does not determine rho: case 1 near lambda0 = -2 and 0, never case 2
    edge = analysis.convergence(ipilc.IPILC(unstable.model, **unstable.tuning), unstable.task, lambda0=d[0, 0])
    assert d[0, 3] == 0 and edge.rho_determined is False and d[0, 4] == edge.norm
    assert d[:, 5].all() and d[i, 3] == 1 and np.all(d[:, 1] <= d[:, 4]) and np.all(d[:, 2] <= d[:, 6])
    assert np.all(d[:, [1, 2, 4, 6]] < 1)  # both cases converge for every lambda0 in (-2, 0), rho and norm
    _, f1 = csv(out / "fig1.csv")
    assert np.all(d[:, 1] > 0.5)  # the unstable case is never faster than rho 0.5
    h, heat = csv(out / "fig8_heat.csv")
    assert heat.shape == (13, 20) and h[0] == "q_over_s"
    assert np.isfinite(heat).all() and heat[:, 1:].min() < 0.3 and heat[:, 1:].max() > 0.9


@pytest.mark.slow
def test_fig7_limits_cost_convergence_and_the_applied_input_stops_windup(run):
    _, out, _ = run
    h, d = csv(out / "fig7.csv")
    assert h == [
        "k",
        "stable_IPILC-UR",
        "stable_IPILC-UR_bounded",
        "stable_lifted_QP_(OSQP)",
        "unstable_IPILC-UR",
        "unstable_IPILC-UR_bounded",
        "unstable_lifted_QP_(OSQP)",
    ]
    col = {name: d[:, i] for i, name in enumerate(h)}
    for key in ("stable", "unstable"):
        assert col[f"{key}_IPILC-UR"][-1] < 1e-8  # unconstrained: the targets are reached
        bounded = col[f"{key}_IPILC-UR_bounded"]
        assert bounded[-1] > 1e3 * col[f"{key}_IPILC-UR"][-1]  # 60 % of the peak |u| cannot reach them
        assert np.all(np.isfinite(bounded)) and bounded[-1] < bounded[0]  # but it learns within them
    h, w = csv(out / "fig7_windup.csv")  # docs/conventions.md §10 quotes these
    runs = ["FR_feedback", "FR_no_feedback", "UR_feedback", "UR_no_feedback", "UR_told_the_limit"]
    assert h == ["k"] + runs + [f"{r}_max_u" for r in runs] and w.shape == (150, 11)
    col = {name: w[:, i] for i, name in enumerate(h)}
    limit = col["FR_feedback_max_u"][0]
    for r in ("FR_feedback", "UR_feedback", "UR_told_the_limit"):  # the memory holds what was applied
        assert np.all(col[f"{r}_max_u"] <= limit + 1e-12)
    for r in ("FR_no_feedback", "UR_no_feedback"):  # without feedback the commands wind up
        assert col[f"{r}_max_u"][-1] > 300 * limit
    assert col["FR_feedback"][-1] == pytest.approx(col["FR_no_feedback"][-1], rel=1e-4)  # same saturated input
    assert col["UR_feedback"][-1] > 10 * col["UR_feedback"][0]  # UR drifts under a limit it does not know
    assert col["UR_told_the_limit"][-1] < col["UR_told_the_limit"][0]  # and settles when told


@pytest.mark.slow
def test_prints_the_table(run):
    _, out, text = run
    for label in ("1 unstable", "2 stable", "2 + eq. 27", "2 + white"):
        for method in ("IPILC-UR", "gradient P2P", "norm-optimal P2P"):
            assert any(line.startswith(label) and method in line for line in text.splitlines()), (label, method)
    header = next(line for line in text.splitlines() if line.startswith("case"))
    assert header.split()[-5:] == ["k=1", "k=3", "k=5", "k=10", "k=30"]
    _, d = csv(out / "fig1.csv")  # the table prints the same numbers as the CSV
    row = next(line for line in text.splitlines() if line.startswith("1 unstable") and "IPILC-UR" in line)
    np.testing.assert_allclose([float(x) for x in row.split()[-5:]], d[[0, 2, 4, 9, 29], 1], rtol=1e-3)
    assert "LiftedOverflowError" in text and "in all" in text
    assert sum(line.strip().startswith("gamma = ") for line in text.splitlines()) == 3


def test_package_import_does_not_load_matplotlib_and_cli_is_wired():
    code = "import sys, ipilc; assert 'matplotlib' not in sys.modules, 'matplotlib imported'"
    subprocess.run([sys.executable, "-c", code], check=True)
    help_text = subprocess.run(
        [sys.executable, "-m", "ipilc", "reproduce", "--help"], check=True, capture_output=True, text=True
    ).stdout
    assert "--out" in help_text
