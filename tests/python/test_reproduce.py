"""`ipilc reproduce`: the paper's six figures and Figs. 7-10 with their CSV data, and the printed
table, from one run."""

import contextlib
import io
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from ipilc.__main__ import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
ROOT = pathlib.Path(__file__).resolve().parents[2]


def overflow(fig):
    """How far (inches) what the figure draws leaves its canvas on each side, as saved (110 dpi)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    fig.set_dpi(110)
    fig.canvas.draw()
    drawn = fig.get_tightbbox(fig.canvas.get_renderer())
    w, h = fig.get_size_inches()
    return max(0.0, -drawn.x0), max(0.0, -drawn.y0), max(0.0, drawn.x1 - w), max(0.0, drawn.y1 - h)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """ipilc reproduce, with how far each figure's text leaves its PNG (0: all of it is on the image)."""
    from matplotlib.figure import Figure

    out = tmp_path_factory.mktemp("reproduce")
    text, cut = io.StringIO(), {}
    savefig = Figure.savefig

    def checked(fig, path, *args, **kwargs):
        cut[pathlib.Path(path).name] = max(overflow(fig))
        return savefig(fig, path, *args, **kwargs)

    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(text):
        mp.setattr(Figure, "savefig", checked)
        rc = main(["reproduce", "--out", str(out)])
    return rc, out, text.getvalue(), cut


def csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


FIGURES = (1, 2, 3, 4, 5, 6, 7, 8, 9, 10)


@pytest.mark.slow
def test_writes_the_figures_with_data(run):
    rc, out, _, cut = run
    assert rc == 0
    assert cut == {f"fig{n}.png": 0.0 for n in FIGURES}  # every title, legend and note inside its image
    for n in FIGURES:
        png = (out / f"fig{n}.png").read_bytes()
        assert png[:8] == PNG_MAGIC and len(png) > 20_000  # a drawn figure, not an empty canvas
        header, data = csv(out / f"fig{n}.csv")
        assert data.shape[1] == len(header) and np.all(np.isfinite(data))
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"fig{n}.{e}" for n in FIGURES for e in ("png", "csv")]
        + ["fig8_heat.csv", "fig7_inputs.csv", "fig7_bounds.csv", "fig7_windup.csv"]
        + ["fig10_outputs.csv", "fig10_inputs.csv", "fig10_plants.csv"]
    )


@pytest.mark.slow
def test_figure_data_show_the_claims(run):
    _, out, _, _ = run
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

    _, out, _, _ = run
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
def test_fig7_bounds_that_bind_and_that_the_points_can_meet(run):
    """(a, b, d, e): the bounds bind, the points are within reach under them (the constrained optimum is
    E_p = 0), and both bounded loops converge to it without breaking a bound."""
    _, out, text, _ = run
    h, d = csv(out / "fig7.csv")
    methods = ["IPILC-UR", "IPILC-UR_bounded", "lifted_QP_(OSQP)"]
    assert h == ["k"] + [f"{key}_{m}" for key in ("stable", "unstable") for m in methods] and d.shape == (60, 7)
    e = {name: d[:, i] for i, name in enumerate(h)}
    hu, u = csv(out / "fig7_inputs.csv")
    assert hu == ["t"] + h[1:] and u.shape == (100, 7)
    u = {name: u[:, i] for i, name in enumerate(hu)}
    hb, b = csv(out / "fig7_bounds.csv")
    assert hb == ["case", "u_max", "du_max", "u_needed"] and b[:, 0].tolist() == [2, 1]
    for key, (_, u_max, du_max, needed) in zip(("stable", "unstable"), b):
        assert needed < 0.8 * u_max  # the points are within reach, with a margin
        free = u[f"{key}_IPILC-UR"]
        assert np.abs(free).max() > u_max  # the unconstrained input breaks the bounds
        for m, slack in (("IPILC-UR_bounded", 1e-12), ("lifted_QP_(OSQP)", 1e-7)):  # OSQP holds them to ~1e-9
            bounded = u[f"{key}_{m}"]
            assert np.abs(bounded).max() <= u_max + slack
            assert np.abs(np.diff(bounded, prepend=0.0)).max() <= du_max + slack
        assert np.isclose(np.abs(u[f"{key}_IPILC-UR_bounded"]), u_max, rtol=0, atol=1e-12).any()  # and they bind
        assert np.all(np.diff(e[f"{key}_IPILC-UR_bounded"]) <= 0)  # E_p falls every batch
    # Case 2: both bounded loops at the optimum E_p = 0 (to rounding) by k = 60; case 1 (unstable) on the way.
    assert e["stable_IPILC-UR_bounded"][-1] < 1e-15 and e["stable_lifted_QP_(OSQP)"][-1] < 1e-15
    assert e["unstable_IPILC-UR_bounded"][-1] < 1e-7 and e["unstable_lifted_QP_(OSQP)"][-1] < 1e-4
    assert e["unstable_IPILC-UR_bounded"][-1] < 1e-8 * e["unstable_IPILC-UR_bounded"][0]
    quoted = [f"{e[f'unstable_{m}'][-1]:.1e}".replace("e-0", "e-") for m in methods[1:]]
    caption = " ".join((ROOT / "docs" / "constraints.md").read_text().split())
    assert (
        "on case 2 both are below 1e-15 by batch 60 (rounding); on case 1, E_p(60) = {} against {}".format(*quoted)
        in caption
    )
    assert f"dash-dot in b, e: {b[0, 3]:.3g} on case 2, {b[1, 3]:.3g} on case 1" in caption
    assert (
        "Fig. 7, case 2: |u| <= 1.148, |du| <= 0.3438 (the smallest |u| bound that meets the points at that "
        "rate: 0.9033)" in text
    )


@pytest.mark.slow
def test_fig7_a_limit_the_controller_is_not_told(run):
    """(c, f), the numbers docs/conventions.md §10 quotes: the same amplitude limit in an actuator the
    controller does not know. Reporting the applied input stops the windup of the memory, but with UR
    it does not stop the drift; told the limit, UR meets the points."""
    _, out, _, _ = run
    u_max = csv(out / "fig7_bounds.csv")[1][0, 1]
    h, w = csv(out / "fig7_windup.csv")
    runs = ["FR_feedback", "FR_no_feedback", "UR_feedback", "UR_no_feedback", "UR_told_the_limit"]
    assert h == ["k"] + runs + [f"{r}_max_u" for r in runs] and w.shape == (150, 11)
    col = {name: w[:, i] for i, name in enumerate(h)}
    for r in ("FR_feedback", "UR_feedback", "UR_told_the_limit"):  # the memory holds what was applied
        assert np.all(col[f"{r}_max_u"] <= u_max + 1e-12) and col[f"{r}_max_u"][-1] == pytest.approx(u_max)
    for r in ("FR_no_feedback", "UR_no_feedback"):  # without feedback the commands wind up
        assert col[f"{r}_max_u"][-1] > 30 * u_max
    assert col["FR_feedback"][-1] == pytest.approx(col["FR_no_feedback"][-1], rel=1e-4)  # the same clipped input
    assert 0.01 < col["FR_feedback"][-1] < col["FR_feedback"][0]  # FR stops short of the points
    for r in ("UR_feedback", "UR_no_feedback"):  # UR drifts under a limit it is not told, reported or not
        assert col[r][-1] > 100 * col[r][0]
    assert col["UR_feedback"][-1] > col["UR_no_feedback"][-1]  # reporting the applied input does not help
    assert col["UR_told_the_limit"][-1] < 1e-20  # told, it meets the points
    table = (ROOT / "docs" / "conventions.md").read_text()  # its rows, as this run gives them
    rows = ["FR | applied input reported", "FR | learns from its own commands", "UR | applied input reported"]
    rows += ["UR | learns from its own commands", "UR | told the limit (`Constraints`)"]
    for r, row in zip(runs, rows):
        last = "< 1e-20" if r == "UR_told_the_limit" else f"{col[r][-1]:.3g}"  # E_p at rounding: no digits
        assert f"| {row} | {col[r][0]:.3g} | {last} | {col[f'{r}_max_u'][-1]:.3g} |" in table, r


@pytest.mark.slow
def test_fig7_c_as_conventions_explains_it(run):
    """docs/conventions.md §10 on Fig. 7 (c): with FR the applied inputs with and without feedback differ
    by up to 0.03 and E_p by 7e-4; with UR the point lost is the last one, the reference before it sinks
    toward the clipped output, and the oracle drifts the same way."""
    import ipilc
    from ipilc import oracle

    _, out, _, _ = run
    u_max = csv(out / "fig7_bounds.csv")[1][0, 1]
    case = ipilc.paper_case("stable")
    ctl = ipilc.IPILC(case.model, **case.tuning)
    args = dict(lambda0=case.lambda0, initial_reference="linear", on_divergence="ignore")
    fr = {
        fb: ctl.run(case.task, 150, reference="fixed", actuator=ipilc.Actuator(-u_max, u_max, feedback=fb), **args)
        for fb in (True, False)
    }
    assert 0.02 < np.abs(fr[True].u - fr[False].u).max() < 0.031
    assert 5e-4 < np.abs(fr[True].errors - fr[False].errors).max() < 8e-4
    act = ipilc.Actuator(-u_max, u_max, feedback=True)
    ur = ctl.run(case.task, 150, actuator=act, **args)
    miss = (case.task.values - ur.y[-1, case.task.times]) ** 2
    assert miss[-1] > 0.99 * ur.errors[-1] and case.task.times[-1] == 92  # the last point is the one lost
    assert np.all(ur.reference[-1, 89:92] < ur.reference[0, 89:92] - 1)  # the reference sank before it
    np.testing.assert_allclose(ur.reference[-1, 89:92], ur.y[-2, 89:92], atol=0.5)  # toward the output
    ref = oracle.IPILC(case.model, **case.tuning).run(
        case.task, 150, lambda0=case.lambda0, initial_reference="linear", actuator=act
    )
    np.testing.assert_allclose(ref.errors, ur.errors, rtol=1e-6)  # the method's drift, not the core's


def test_fig7_note_says_in_full_why_the_lifted_baseline_is_missing(monkeypatch, tmp_path):
    """Without qpsolvers Fig. 7 is drawn without the lifted QP, and its note gives the whole reason
    (it used to be cut at 60 characters), inside the image."""
    import ipilc
    from ipilc import baselines, reproduce

    def missing():
        raise ImportError("ConstrainedNormOptimalP2P needs qpsolvers with OSQP: pip install ipilc[qp]")

    monkeypatch.setattr(baselines, "_qpsolvers", missing)
    cases = {key: ipilc.paper_case(key) for key in ("stable", "unstable")}
    lim = reproduce.limits(cases, 5)
    assert set(lim.errors["stable"]) == {"IPILC-UR", "IPILC-UR, bounded"}
    fig = reproduce._fig7(lim, tmp_path)
    note = " ".join(t.get_text().replace("\n", " ") for t in fig.texts)  # the suptitle and the note
    for number in "21":
        assert f"Case {number}: the lifted QP was not run: ConstrainedNormOptimalP2P needs qpsolvers" in note
    assert note.count("pip install ipilc[qp]") == 2
    assert max(overflow(fig)) == 0.0
    assert f"(k = 150: {lim.windup['UR, feedback'][-1]:.3g} reported" in note  # panel (c), from the data
    # The supervisor flags both UR runs that grow against the unknown limit, neither FR run nor UR told it.
    ur = lim.flagged["UR, feedback"], lim.flagged["UR, no feedback"]
    assert all(k is not None and 10 < k < 150 for k in ur)
    assert all(lim.flagged[label] is None for label in ("FR, feedback", "FR, no feedback", "UR, told the limit"))
    assert f"supervisor flags it as divergence at batch {ur[0]} (reported) and {ur[1]} (not)" in note


def test_fig7_needed_amplitude_is_where_the_points_come_within_reach():
    """_needed_amplitude (an LP on the lifted rows) against a least-squares QP (Clarabel): 1 % below it
    the points cannot be met under the rate bound, 1 % above they can."""
    qpsolvers = pytest.importorskip("qpsolvers")
    import scipy.sparse as sp

    import ipilc
    from ipilc import baselines, reproduce

    case = ipilc.paper_case("stable")
    T, rate = case.task.T, 0.35
    needed = reproduce._needed_amplitude(case.model, case.task, rate)
    Gp = baselines.point_rows(case.model, case.task)
    eye = sp.identity(T, format="csc")
    D = eye - sp.eye(T, k=-1, format="csc")
    G = sp.vstack([eye, -eye, D, -D], format="csc")
    best = {}
    for f in (0.99, 1.01):
        h = np.r_[np.full(2 * T, f * needed), np.full(2 * T, rate)]
        x = qpsolvers.solve_ls(sp.csc_matrix(Gp), case.task.values, G, h, solver="clarabel")
        best[f] = float(np.sum((Gp @ x - case.task.values) ** 2))
    assert best[0.99] > 1e-3 and best[1.01] < 1e-8


def docs_number(x):
    """A number as docs/mimo.md writes it: 2 significant digits, e-2 for e-02."""
    return f"{x:.1e}".replace("e-0", "e-").replace("e+0", "e").replace("e+", "e")


def test_fig10_plants_are_those_of_docs_mimo():
    """The 17 plants of docs/mimo.md's robustness study, named as there, each the column with the one
    change its name says (the model of the case stays nominal)."""
    import ipilc
    from ipilc import reproduce

    plants = reproduce.wood_berry_plants()
    assert list(plants) == ["nominal"] + [f"d{c}{d}" for c in ("11", "12", "21", "22") for d in ("+1", "-1")] + [
        f"K{c}x{g}" for c in ("11", "12", "21", "22") for g in ("1.2", "0.8")
    ]
    nominal = ipilc.wood_berry()
    np.testing.assert_array_equal(plants["nominal"].b_blocks, nominal.plant.b_blocks)
    delays = np.array([[1, 3], [7, 3]])
    np.testing.assert_array_equal(nominal.plant.delays, delays)

    def gain(p):  # steady-state gain per channel: sum(b) / (1 + sum(a)) of its (diagonal-A) row
        return p.b_blocks.sum(axis=0) / (1.0 + p.a_blocks.sum(axis=0).diagonal())[:, None]

    for name, plant in plants.items():
        d, g = delays.copy(), np.ones((2, 2))
        if name[0] == "d":
            d[int(name[1]) - 1, int(name[2]) - 1] += int(name[3:])
        elif name[0] == "K":
            g[int(name[1]) - 1, int(name[2]) - 1] = float(name[4:])
        np.testing.assert_array_equal(plant.delays, d, err_msg=name)
        np.testing.assert_allclose(gain(plant), g * gain(nominal.plant), rtol=1e-12, err_msg=name)


@pytest.mark.slow
def test_fig10_is_the_wood_berry_case_run_directly(run):
    """(a-c): the CSVs are IPILC.run and the lifted baselines on ipilc.wood_berry(), to the last bit; UR
    and FR converge on the column, UR to the E_p docs/mimo.md quotes, and meets the points."""
    import ipilc
    from ipilc import baselines

    _, out, text, _ = run
    case = ipilc.wood_berry()
    ctl = ipilc.IPILC(case.model, **case.tuning)
    K = 50
    direct = {
        "ipilc_ur": ctl.run(case.task, K, plant=case.plant, reference="updating", lambda0=case.lambda0),
        "ipilc_fr": ctl.run(case.task, K, plant=case.plant, reference="fixed"),
        "gradient_p2p": baselines.GradientP2P(case.model).run(case.task, K, plant=case.plant),
        "norm_optimal_p2p": baselines.NormOptimalP2P(case.model).run(case.task, K, plant=case.plant),
    }
    h, d = csv(out / "fig10.csv")
    assert h == ["k", *direct] and d.shape == (K, 5)
    np.testing.assert_array_equal(d[:, 0], np.arange(1, K + 1))
    for name, r in direct.items():
        np.testing.assert_array_equal(d[:, h.index(name)], r.errors, err_msg=name)
    ur, fr = direct["ipilc_ur"], direct["ipilc_fr"]
    hy, y = csv(out / "fig10_outputs.csv")
    hu, u = csv(out / "fig10_inputs.csv")
    assert y.shape == (61, 7) and u.shape == (60, 7)
    for j in range(2):
        for tag, r, row in (("k1", ur, 0), (f"ur_k{K}", ur, -1), (f"fr_k{K}", fr, -1)):
            np.testing.assert_array_equal(y[:, hy.index(f"y{j + 1}_{tag}")], r.y[row, :, j])
            np.testing.assert_array_equal(u[:, hu.index(f"u{j + 1}_{tag}")], r.u[row, :, j])
        times, values = case.task.per_output[j]
        np.testing.assert_allclose(y[times, hy.index(f"y{j + 1}_ur_k{K}")], values, atol=3e-9)
    np.testing.assert_array_equal(ur.y[0], fr.y[0])  # batch 1 is one curve for both: the same r(.,1)
    e = {name: d[:, h.index(name)] for name in direct}
    mimo = " ".join((ROOT / "docs" / "mimo.md").read_text().split())
    assert f"E_p(1) = {e['ipilc_ur'][0]:.3f} and E_p(50) = {docs_number(e['ipilc_ur'][-1])}" in mimo
    assert e["ipilc_ur"][-1] < 1e-17 and np.all(np.diff(e["ipilc_ur"]) < 0)
    assert e["ipilc_fr"][-1] < 6e-6 and np.all(np.diff(e["ipilc_fr"]) < 0)  # FR too (1e-6 of sum y_r^2), slower
    assert e["ipilc_fr"][-1] > 1e6 * e["ipilc_ur"][-1]
    assert e["gradient_p2p"][-1] > 0.05  # the gradient step 1 / ||G_p||^2 is slow on the column
    ks = ", ".join(f"{e['ipilc_ur'][k - 1]:.3g}" for k in (1, 30, 50))
    assert f"E_p at k = 1, 30, 50: IPILC-UR {ks};" in text
    page = (ROOT / "docs" / "reproduction.md").read_text()  # its table and what it says of (b)
    for name, label in zip(direct, ("IPILC-UR", "IPILC-FR", "gradient P2P", "norm-optimal P2P")):
        assert f"| {label} | " + " | ".join(f"{e[name][k - 1]:.2e}" for k in (1, 30, 50)) + " |" in page
    assert "FR holds both outputs within 1e-3 of r(.,1). UR's outputs differ from r(.,1) by up to 0.14" in " ".join(
        page.split()
    )
    r1 = fr.reference[0]
    assert np.abs(fr.y[-1, 20:] - r1[20:]).max() < 1e-3 and f"{np.abs(ur.y[-1, 20:] - r1[20:]).max():.2f}" == "0.14"


@pytest.mark.slow
def test_fig10_robustness_is_docs_mimo_study(run):
    """(d-f): E_p(1) / E_p(50) of IPILC-UR on each of the 17 plants is docs/mimo.md's table (first order,
    S = 1), and its summary row; UR converges on all 17. With FR the four plants whose diagonal dead time
    is off end above their first batch (docs/mimo.md: the fixed reference diverges there)."""
    _, out, text, _ = run
    h, d = csv(out / "fig10_plants.csv")
    assert d.shape == (50, 35) and h[0] == "k"
    ur = {name[3:]: d[:, i] for i, name in enumerate(h) if name.startswith("ur_")}
    fr = {name[3:]: d[:, i] for i, name in enumerate(h) if name.startswith("fr_")}
    assert len(ur) == len(fr) == 17 and list(ur) == list(fr)
    page = (ROOT / "docs" / "mimo.md").read_text()
    for plant, e in ur.items():
        row = next(line for line in page.splitlines() if line.startswith(f"| {plant} |"))
        assert row.split(" | ")[3] == f"{docs_number(e[0])} / {docs_number(e[-1])}", plant
    scale = 6.0  # sum y_r^2 of the task: three points at +1, three at -1
    assert all(e[-1] < 1e-6 * scale and e.max() <= e[0] for e in ur.values())  # converged, never above E_p(1)
    worst1 = max(ur, key=lambda p: ur[p][0])
    worst = max(ur, key=lambda p: ur[p][-1])
    nominal = ur["nominal"]
    summary = (
        f"| first order | 15 | 3 | 1 | {docs_number(nominal[0])} | {docs_number(nominal[-1])} | 17 | 0 | "
        f"{docs_number(ur[worst1][0])} ({worst1}) | {docs_number(ur[worst][-1])} ({worst}) |"
    )
    assert summary in page
    assert (worst, docs_number(ur[worst][-1])) == ("d11-1", "6.6e-9")
    assert f"worst E_p(50) {ur[worst][-1]:.2g} ({worst})" in text
    rising = {p for p, e in fr.items() if e[-1] > e[0]}
    assert rising == {"d11+1", "d11-1", "d22+1", "d22-1"}
    assert f"E_p(50) is {docs_number(fr['d22-1'][-1])} on d22-1" in " ".join(page.split())
    assert sum(e[-1] < 1e-6 * scale for e in fr.values()) == 12  # the other 13 less d12+1 (2e-5, falling)


@pytest.mark.slow
def test_prints_the_table(run):
    _, out, text, _ = run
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
