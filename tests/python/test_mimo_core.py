"""The multivariable core (ipilc.IPILC.run with ny outputs and nu inputs) against the MIMO oracle
(ipilc.oracle.run_blocks) and the second route of mimo_route.py (no shared formula) to 1e-9 on random
cases; a decoupled 2x2 against two SISO runs; the Wood-Berry column; the channel rules."""

import numpy as np
import pytest
from mimo_route import run_route
from test_mimo_oracle import CASES, make_case, worst

import ipilc
from ipilc import oracle


def core_run(args, kw, dtype=np.float64):
    """The same problem through the library's public API."""
    a, b, points, T, N, M, Q, S = args
    model = ipilc.Carima(a, b)
    task = ipilc.PointToPoint([list(t) for t, _ in points], [list(v) for _, v in points], T)
    opts = dict(iterations=kw["iterations"], reference=kw["reference"])
    if kw["reference"] == "updating":
        opts["lambda0"] = kw["lambda0"]
    if "plant" in kw:
        opts["plant"] = ipilc.Carima(*kw["plant"])
    for name in ("disturbance", "initial_batch", "initial_reference"):
        if name in kw:
            opts[name] = kw[name]
    res = ipilc.IPILC(model, N=N, M=M, Q=Q, S=S, gamma=kw["gamma"]).run(task, dtype=dtype, **opts)
    return dict(y=res.y, u=res.u, r=res.reference, errors=res.errors)


def same(ours, theirs, tol, what):
    for field in ("y", "u", "r", "errors"):
        d = worst(ours[field], theirs[field])
        assert d <= tol, f"{what} {field}: {d:.3e} > {tol:.1e}"


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("name", list(CASES))
def test_core_equals_oracle_and_route(name, seed):
    spec = dict(CASES[name])
    ny, nu = spec.pop("ny"), spec.pop("nu")
    args, kw = make_case(seed, ny, nu, **spec)
    if kw["reference"] == "fixed":
        kw.pop("lambda0")
    ours = core_run(args, kw)
    assert ours["y"].shape == (kw["iterations"], args[3] + 1, ny) and ours["u"].shape == (kw["iterations"], args[3], nu)
    same(ours, oracle.run_blocks(*args, **kw), 1e-9, f"{name}: core vs oracle")
    same(ours, run_route(*args, **kw), 1e-9, f"{name}: core vs route")
    assert np.ptp(ours["errors"]) > 1e-6  # the comparison is of a run that moves


def test_float32_follows_double():
    args, kw = make_case(3, 2, 2)
    ours, single = core_run(args, kw), core_run(args, kw, np.float32)
    assert single["y"].dtype == np.float32
    assert worst(single["y"], ours["y"]) < 1e-3


def test_decoupled_equals_two_siso_runs():
    """Both paper cases side by side (A, B, Q, S block diagonal): the SISO runs, to 1e-12."""
    siso, models, tasks = [], [], []
    for a, b, times, values in (([2.0, 2.0], [1.0, 0.5], [10, 19, 22, 37], [3.0, 5.7, 6.6, 11.1]),
                                ([-1.5, 0.7], [1.0, 0.5], [32, 40, 65, 92], [6.0, 8.0, -5.0, 9.0])):  # fmt: skip
        model, task = ipilc.Carima(a, b), ipilc.PointToPoint(times, values, 100)
        siso.append(ipilc.IPILC(model, N=4, M=3, Q=5.0, S=1.0).run(task, iterations=12))
        models.append((a, b))
        tasks.append((times, values))
    A = np.zeros((2, 2, 2))
    B = np.zeros((2, 2, 2))
    for j, (a, b) in enumerate(models):
        A[:, j, j], B[:, j, j] = a, b
    task = ipilc.PointToPoint([t for t, _ in tasks], [v for _, v in tasks], 100)
    res = ipilc.IPILC(ipilc.Carima(A, B), N=4, M=3, Q=5.0, S=1.0).run(task, iterations=12)
    for j in range(2):
        assert worst(res.y[..., j], siso[j].y) <= 1e-12
        assert worst(res.u[..., j], siso[j].u) <= 1e-12
        assert worst(res.reference[..., j], siso[j].reference) <= 1e-12
    assert worst(res.errors, siso[0].errors + siso[1].errors) <= 1e-12


def wood_berry():
    """The named case (ipilc.wood_berry, from detail/wood_berry.hpp): model, plant, task, tuning as a dict."""
    case = ipilc.wood_berry()
    return case.model, case.plant, case.task, {**case.tuning, "lambda0": case.lambda0}


def test_wood_berry_converges_and_matches_the_oracle():
    model, plant, task, wb = wood_berry()
    assert (model.n, model.m, plant.n, plant.m) == (1, 8, 2, 9)
    ctl = ipilc.IPILC(model, N=wb["N"], M=wb["M"], Q=wb["Q"], S=wb["S"])
    assert ctl.gains().full_rank
    res = ctl.run(task, iterations=50, plant=plant)
    assert res.errors[-1] < 1e-12 * res.errors[0]
    assert res.y.shape == (50, 61, 2) and res.u.shape == (50, 60, 2)
    ref = oracle.run_blocks(
        model.a_blocks, model.b_blocks, task.per_output, task.T, wb["N"], wb["M"], wb["Q"], wb["S"], iterations=50,
        plant=(plant.a_blocks, plant.b_blocks),
    )  # fmt: skip
    assert worst(res.y, ref["y"]) <= 1e-9 and worst(res.u, ref["u"]) <= 1e-9
    assert np.max(np.abs(res.errors - ref["errors"])) <= 1e-9 * res.errors[0]


def test_the_wood_berry_box_is_the_research_codes():
    """ipilc.wood_berry().box (the core's ipilc::wood_berry_box, by Cramer's rule) against the box
    formed here: u_ss from the column's steady gains (Wood & Berry 1973) and the set point (1, -1)
    by LAPACK, each input within 5 % of |u_ss| (an ulp apart at most: two ways of solving)."""
    u_ss = np.linalg.solve([[12.8, -18.9], [6.6, -19.4]], [1.0, -1.0])
    box = ipilc.wood_berry().box
    assert np.allclose(box.u_min, u_ss - 0.05 * np.abs(u_ss), rtol=2**-51, atol=0)
    assert np.allclose(box.u_max, u_ss + 0.05 * np.abs(u_ss), rtol=2**-51, atol=0)
    assert box.du_max is None and box.v_max is None
    assert np.all(np.round(box.u_min, 4) == [0.2944, 0.1491]) and np.all(np.round(box.u_max, 4) == [0.3254, 0.1648])


def test_wood_berry_firmware_sim_is_python(fwsim, tmp_path):
    """firmware_sim --case wood-berry: the same E_p as IPILC.run to 1e-9 (relative), its CSV the same y and u."""
    import subprocess

    model, plant, task, wb = wood_berry()
    res = ipilc.IPILC(model, N=wb["N"], M=wb["M"], Q=wb["Q"], S=wb["S"]).run(task, iterations=20, plant=plant)
    csv = tmp_path / "wb.csv"
    out = subprocess.run(
        [fwsim, "--case", "wood-berry", "--iterations", "20", "--csv", str(csv)],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    ep = np.array([float(line.split()[1]) for line in out.splitlines()])
    assert np.max(np.abs(ep - res.errors) / res.errors) <= 1e-9
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert rows.shape == (20 * 61, 8)
    assert worst(rows[:, 2:4].reshape(20, 61, 2), res.y) <= 1e-9
    assert worst(rows[:, 4:6].reshape(20, 61, 2)[:, :-1], res.u) <= 1e-9
    single = subprocess.run(
        [fwsim, "--case", "wood-berry", "--iterations", "20", "--float"], capture_output=True, text=True,
        check=True,
    ).stdout  # fmt: skip
    f32 = ipilc.IPILC(model, N=wb["N"], M=wb["M"], Q=wb["Q"], S=wb["S"]).run(
        task, iterations=20, plant=plant, dtype=np.float32
    )
    ep32 = np.array([float(line.split()[1]) for line in single.splitlines()])
    # float: firmware_sim's fixed sizes and Python's dynamic ones round differently (E_p to 1e-4 of E_p(1))
    assert np.max(np.abs(ep32 - f32.errors)) <= 1e-4 * f32.errors[0]
    assert np.max(np.abs(ep32 - ep)) <= 1e-4 * ep[0]
    bad = subprocess.run([fwsim, "--case", "wood-berry", "--abort-at", "2:5"], capture_output=True, text=True)
    assert bad.returncode == 2 and "SISO only" in bad.stderr


def test_the_rank_rule():
    """G over the M moves has full column rank iff N >= M + the largest input delay (3: the steam)."""
    model, _, _, _ = wood_berry()
    for M in (1, 2, 3):
        for N in range(max(M, 4), M + 6):
            g = ipilc.IPILC(model, N=N, M=M, Q=1.0, S=1.0).gains()
            markov = g.markov.reshape(-1, 2, 2)
            G = np.zeros((N * 2, M * 2))
            for i in range(M):
                for h in range(i, N):
                    G[h * 2 : h * 2 + 2, i * 2 : i * 2 + 2] = markov[h - i]
            assert g.full_rank == (np.linalg.matrix_rank(G) == 2 * M) == (N >= M + 3), (N, M)


def test_channel_rules():
    model, _, task, wb = wood_berry()
    with pytest.raises(ValueError, match="N must exceed the model's input delay"):
        ipilc.IPILC(model, N=3, M=1)
    with pytest.raises(ValueError, match="Q must be a scalar, 2 values"):
        ipilc.IPILC(model, N=5, M=1, Q=np.eye(3))
    with pytest.raises(ValueError, match="S per input must have 2 values"):
        ipilc.IPILC(model, N=5, M=1, S=[1.0, 2.0, 3.0])
    ctl = ipilc.IPILC(model, N=wb["N"], M=wb["M"])
    with pytest.raises(ValueError, match="disturbance"):
        ctl.run(task, iterations=2, disturbance=np.zeros((2, task.T + 1)))
    with pytest.raises(ValueError, match="lambda0"):
        ctl.run(task, iterations=2, lambda0=[-0.5, -2.5])
    with pytest.raises(ValueError, match="initial_reference"):
        ctl.run(task, iterations=2, initial_reference=np.zeros(task.T + 1))
    siso_task = ipilc.PointToPoint([20], [1.0], task.T)
    with pytest.raises(ValueError, match="output"):
        ctl.run(siso_task, iterations=2)
    with pytest.raises(ValueError, match=r"u_min must be a scalar, one value per input \(shape \(2,\)\)"):
        ipilc.IPILC(model, N=wb["N"], M=wb["M"], constraints=ipilc.Constraints(u_min=[-1, -1, -1], u_max=1))


def test_per_output_weights_and_rates():
    """Q per output and lambda0 per output: as the full matrices and the oracle's rates."""
    model, _, task, wb = wood_berry()
    q = np.array([1.0, 3.0])
    a = ipilc.IPILC(model, N=15, M=3, Q=q, S=[1.0, 0.5]).run(task, iterations=5, lambda0=[-0.8, -0.4])
    Q = np.kron(np.eye(15), np.diag(q))
    S = np.kron(np.eye(3), np.diag([1.0, 0.5]))
    b = ipilc.IPILC(model, N=15, M=3, Q=Q, S=S).run(task, iterations=5, lambda0=[-0.8, -0.4])
    assert np.array_equal(a.y, b.y)
    ref = oracle.run_blocks(
        model.a_blocks, model.b_blocks, task.per_output, task.T, 15, 3, Q, S, iterations=5, lambda0=[-0.8, -0.4]
    )
    assert worst(a.reference, ref["r"]) <= 1e-9


def test_result_has_channels():
    model, _, task, wb = wood_berry()
    res = ipilc.IPILC(model, N=wb["N"], M=wb["M"]).run(task, iterations=3)
    frame = res.to_pandas()
    assert ("y", 1) in frame.columns and ("u", 0) in frame.columns
    assert frame[("y", 1)].to_numpy().reshape(3, -1).tolist() == res.y[..., 1].tolist()
    fig = res.plot()
    assert len(fig.axes) == 1 + 2 + 2 + 2  # E_p, y_1, y_2, u_1, u_2, reference_1, reference_2


def test_oracle_class_runs_the_block_formulation():
    """ipilc.oracle.IPILC with a MIMO model: the block formulation, as the core runs it."""
    model, plant, task, wb = wood_berry()
    design = dict(N=wb["N"], M=wb["M"], Q=wb["Q"], S=wb["S"])
    ours = ipilc.IPILC(model, **design).run(task, iterations=8, plant=plant)
    theirs = oracle.IPILC(model, **design).run(task, iterations=8, plant=plant)
    assert theirs.y.shape == ours.y.shape
    assert worst(ours.y, theirs.y) <= 1e-9 and worst(ours.reference, theirs.reference) <= 1e-9


def test_siso_only_features_say_so():
    """A simulated actuator has one input's limits (ipilc.Actuator): refused for a multivariable model."""
    model, plant, task, wb = wood_berry()
    ctl = ipilc.IPILC(model, N=wb["N"], M=wb["M"])
    with pytest.raises(ValueError, match=r"actuator= is not available for a multivariable model yet \(SISO only\)"):
        ctl.run(task, iterations=2, actuator=ipilc.Actuator(u_min=-1.0, u_max=1.0))
