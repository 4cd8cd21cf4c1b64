"""ipilc.analysis with ny outputs and nu inputs: the batch-to-batch map W (T ny square, time-major) against two
independent constructions (the lifted formula from the block Markov parameters and the core's gains, and
unit-vector batches through the NumPy oracle), the certificate's E_p against a run, Wood-Berry against
docs/mimo.md's table, and a decoupled 2 x 2 against the two SISO certificates."""

from __future__ import annotations

import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from test_mimo_oracle import make_case

import ipilc
from ipilc import IPILC, Carima, PointToPoint, analysis, oracle

WB = ipilc.wood_berry()


def design(seed, ny, nu, **kw):
    """A random MIMO case of test_mimo_oracle.make_case: (IPILC, plant, task, reference, lambda0, the case)."""
    case, opts = make_case(seed, ny, nu, **kw)
    a, b, points, T, N, M, Q, S = case
    pa, pb = opts.get("plant", (a, b))
    task = PointToPoint([t for t, _ in points], [v for _, v in points], T)
    ctl = IPILC(Carima(a, b), N=N, M=M, Q=Q, S=S, gamma=opts["gamma"])
    lam = opts["lambda0"] if opts["reference"] == "updating" else -0.8  # (FR: the default, no effect)
    return ctl, Carima(pa, pb), task, opts["reference"], lam, (case, opts)


def lifted(ctl: IPILC, plant: Carima, task: PointToPoint, reference: str, lambda0) -> np.ndarray:
    """W = Lambda (I - P L) from the plant's lifted Markov blocks P and the in-batch loop L written sample by
    sample from the core's gains (eq. 23 with H = 0 and r = e from rest, dy = P v): block (s-1, c) of P is
    g_{s-c}; v_i(t) = gamma (k . e(t+1..t+h) - cy . dy_past - cv . v_past), column (h-1) nu + i."""
    T, ny, nu = task.T, plant.ny, plant.nu
    g = ipilc._core.gains_mimo(ctl.model._as_core(), ipilc._core.Tuning(ctl.Q, ctl.S), T)
    markov = plant.markov(T)  # (T, ny, nu): g_1..g_T
    P = np.zeros((T * ny, T * nu))
    for s in range(1, T + 1):
        for c in range(s):
            P[(s - 1) * ny : s * ny, c * nu : (c + 1) * nu] = markov[s - c - 1]
    n, m = ctl.model.n, ctl.model.m
    L = np.zeros((T * nu, T * ny))  # v(0..T-1) from e over t = 1..T
    Y = P @ L  # filled as L is: y(s) for s <= t depends on v(0..t-1) only
    for t in range(T):
        h = min(ctl.N, T - t)
        for i in range(nu):
            col = (h - 1) * nu + i
            row = np.zeros(T * ny)
            row[t * ny : (t + h) * ny] = g["k"][: h * ny, col]
            for q in range(n):  # dy(t - q), t - q >= 1
                if t - q >= 1:
                    row -= g["cy"][q * ny : (q + 1) * ny, col] @ Y[(t - q - 1) * ny : (t - q) * ny]
            for q in range(m - 1):  # v(t - 1 - q)
                if t - 1 - q >= 0:
                    row -= g["cv"][q * nu : (q + 1) * nu, col] @ L[(t - 1 - q) * nu : (t - q) * nu]
            L[t * nu + i] = ctl.gamma * row
        Y = P @ L
    rates = np.broadcast_to(np.asarray(lambda0 if reference == "updating" else 0.0, dtype=float), (ny,))
    lam = np.tile(1.0 + rates, T)
    for j, (times, _) in enumerate(task.per_output):
        lam[(times - 1) * ny + j] = 1.0
    return lam[:, None] * (np.eye(T * ny) - P @ L)


def oracle_map(case, opts) -> np.ndarray:
    """W column by column: the unit vector e as r(., 1) (and as the targets at the critical times) of one
    batch of the NumPy oracle of the block law (ipilc.oracle.run_blocks), from rest."""
    a, b, points, T, N, M, Q, S = case
    ny = b.shape[1]
    W = np.zeros((T * ny, T * ny))
    for col in range(T * ny):
        e = np.zeros((T, ny))
        e.flat[col] = 1.0
        unit = [(t, e[t - 1, j]) for j, (t, _) in enumerate(points)]
        out = oracle.run_blocks(
            a,
            b,
            unit,
            T,
            N,
            M,
            Q,
            S,
            iterations=1,
            gamma=opts["gamma"],
            lambda0=opts["lambda0"],
            reference=opts["reference"],
            initial_reference=np.r_[np.zeros((1, ny)), e],
            plant=opts.get("plant"),
        )
        W[:, col] = (out["next_reference"][1:] - out["y"][0, 1:]).ravel()
    return W


CASES = [
    (1, 2, 2, {}),
    (2, 2, 3, {"delays": True}),
    (3, 3, 2, {"unstable": True}),
    (4, 2, 2, {"mismatch": True, "reference": "fixed"}),
    (5, 2, 2, {"empty_output": 1, "weights": "vector"}),
]


@pytest.mark.parametrize("seed, ny, nu, kw", CASES)
def test_map_matches_the_lifted_formula(seed, ny, nu, kw):
    ctl, plant, task, reference, lambda0, _ = design(seed, ny, nu, T=16, **kw)
    cert = analysis.convergence(ctl, task, reference, lambda0, plant=plant)
    W = lifted(ctl, plant, task, reference, lambda0)
    assert cert.W.shape == (task.T * ny, task.T * ny)
    np.testing.assert_allclose(cert.W, W, rtol=0, atol=1e-10 * np.abs(W).max())
    assert cert.norm == pytest.approx(np.linalg.norm(W[np.ix_(*[kept(plant, task)] * 2)], 2), rel=1e-10)


@pytest.mark.parametrize("seed, ny, nu, kw", CASES[:3])
def test_map_matches_the_oracle(seed, ny, nu, kw):
    ctl, plant, task, reference, lambda0, (case, opts) = design(seed, ny, nu, T=12, **kw)
    cert = analysis.convergence(ctl, task, reference, lambda0, plant=plant)
    W = oracle_map(case, opts)
    np.testing.assert_allclose(cert.W, W, rtol=0, atol=1e-10 * np.abs(W).max())
    reached = W[np.ix_(*[kept(plant, task)] * 2)]
    others = [np.abs(np.linalg.eigvals(reached)).max(), np.abs(ipilc._core.spectrum(reached)["eigenvalues"]).max()]
    assert max(abs(r - cert.rho) for r in others) <= max(cert.rho_error, 1e-12)


def kept(plant: Carima, task: PointToPoint) -> np.ndarray:
    """The entries (t-1) ny + j of e the certificate keeps, written from the channels' dead times here: t >
    min_i d_ji (A diagonal) or, for a coupled A, t past the first nonzero row j of the numerically computed
    Markov blocks; and every critical time."""
    T, ny = task.T, plant.ny
    first = np.array([np.argmax(np.abs(plant.markov(T)[:, j, :]).max(axis=1) > 0) for j in range(ny)])
    keep = [(t - 1) * ny + j for t in range(1, T + 1) for j in range(ny) if t > first[j]]
    keep += [(t - 1) * ny + j for j, (times, _) in enumerate(task.per_output) for t in times]
    return np.array(sorted(set(keep)))


@pytest.mark.parametrize("seed, ny, nu, kw", [CASES[0], CASES[1], CASES[3]])
def test_predicted_E_p_is_the_run(seed, ny, nu, kw):
    """Without noise, E_p(k) from W's powers (and from batches of the map) is the run's, to rounding."""
    ctl, plant, task, reference, lambda0, _ = design(seed, ny, nu, T=20, **kw)
    cert = analysis.convergence(ctl, task, reference, lambda0, plant=plant)
    run = ctl.run(task, 15, reference=reference, lambda0=lambda0, plant=plant, on_divergence="ignore")
    tol = dict(rtol=1e-9, atol=1e-12 * run.errors[0])
    np.testing.assert_allclose(cert.predicted(15), run.errors, **tol)
    peak = float(np.max(np.abs(run.u)))
    assert cert.peak_input(15) == pytest.approx(peak, rel=1e-9)
    matrix_free = analysis.convergence(ctl, task, reference, lambda0, plant=plant, method="arpack")
    assert matrix_free.W is None and matrix_free.rho == pytest.approx(cert.rho, rel=1e-8)
    np.testing.assert_allclose(matrix_free.predicted(15), run.errors, **tol)  # batches of the map


def panel() -> dict[str, Carima]:
    """docs/mimo.md's robustness panel: the column, each dead time one sample longer and shorter, each
    gain 20 % higher and lower (the model stays nominal)."""
    plants = {"nominal": WB.plant}
    for j in range(2):
        for i in range(2):
            for step, sign in ((1, "+"), (-1, "-")):
                d = np.zeros((2, 2), dtype=int)
                d[j, i] = step
                plants[f"d{j + 1}{i + 1}{sign}1"] = ipilc.wood_berry(delays=d).plant
            for factor in (1.2, 0.8):
                g = np.ones((2, 2))
                g[j, i] = factor
                plants[f"K{j + 1}{i + 1}x{factor}"] = ipilc.wood_berry(gains=g).plant
    return plants


PANEL = panel()


def test_wood_berry_updating_reference_converges_on_the_panel():
    """docs/mimo.md's table (first order, N = 15, M = 3, S = 1, UR): rho 0.728 on the column, the worst
    0.908 (d11-1), the worst norm 1.10 (d22-1), rho < 1 on all 17."""
    ctl = IPILC(WB.model, **WB.tuning)
    names = list(PANEL)
    cert = analysis.convergence(ctl, WB.task, "updating", WB.lambda0, plant=list(PANEL.values()))
    nominal = cert.cases[0]
    assert nominal.W.shape == (120, 120)
    assert nominal.rho == pytest.approx(0.728, abs=5e-4) and nominal.converges
    assert names[cert.worst] == "d11-1" and cert.rho == pytest.approx(0.908, abs=5e-4)
    norms = [c.norm for c in cert.cases]
    assert names[int(np.argmax(norms))] == "d22-1" and cert.norm == pytest.approx(1.10, abs=5e-3)
    assert cert.converges and not cert.monotone and cert.rho_determined
    assert np.all(cert.rhos < 1)


def test_wood_berry_fixed_reference_diverges_where_the_docs_say():
    """docs/mimo.md (first order, S = 1, FR): rho 0.983 on the column, above 1 on d11+1, d11-1, d12+1,
    d22+1 and d22-1 (the worst 1.25, d22-1, norm 2.33), so 12 plants converge; Fig. 10's FR ends above its
    first batch on the four diagonal dead-time plants (docs/reproduction.md)."""
    ctl = IPILC(WB.model, **WB.tuning)
    names = list(PANEL)
    cert = analysis.convergence(ctl, WB.task, "fixed", plant=list(PANEL.values()))
    assert cert.cases[0].rho == pytest.approx(0.983, abs=5e-4) and cert.cases[0].converges
    diverging = {name for name, c in zip(names, cert.cases) if not c.converges}
    assert diverging == {"d11+1", "d11-1", "d12+1", "d22+1", "d22-1"}
    assert names[cert.worst] == "d22-1" and cert.rho == pytest.approx(1.25, abs=5e-3)
    assert cert.norm == pytest.approx(2.33, abs=5e-3)
    for name in ("d11+1", "d11-1", "d22+1", "d22-1"):
        run = ctl.run(WB.task, 50, reference="fixed", plant=PANEL[name], on_divergence="ignore")
        assert run.errors[-1] > run.errors[0], name


def test_wood_berry_removes_the_samples_no_input_reaches():
    """y1 is reached from t = 2 (d11 = 1) and y2 from t = 4 (d22 = d12 = 3, d21 = 7): 1 + 3 entries of e
    left out; with FR they are eigenvalues exactly 1 of the whole W."""
    ctl = IPILC(WB.model, **WB.tuning)
    cert = analysis.convergence(ctl, WB.task, "fixed", plant=WB.plant)
    assert analysis._unreached(WB.plant, WB.task.T).tolist() == [1, 3]
    assert cert.eigenvalues.size == 120 - 4
    unreached = [0, 1, 3, 5]  # (t-1) ny + j for y1(1), y2(1..3)
    W = cert.W
    for i in unreached:
        row = W[i].copy()
        assert row[i] == 1.0
        row[i] = 0.0
        assert not row.any()


def decoupled(lam1=-0.6, lam2=-0.9):
    """Two SISO loops side by side: the paper's stable case and a first-order plant with a dead time."""
    m1, m2 = ipilc.paper_case("stable").model, Carima([-0.6], [0.0, 0.8, 0.2])
    n, m = max(m1.n, m2.n), max(m1.m, m2.m)
    a, b = np.zeros((n, 2, 2)), np.zeros((m, 2, 2))
    a[: m1.n, 0, 0], a[: m2.n, 1, 1] = m1.a, m2.a
    b[: m1.m, 0, 0], b[: m2.m, 1, 1] = m1.b, m2.b
    T = 40
    t1, v1, t2, v2 = [10, 25, 40], [1.0, -0.5, 2.0], [5, 15, 30], [0.3, 1.0, -1.0]
    mimo = (IPILC(Carima(a, b), N=6, M=3, Q=[5.0, 2.0], S=[1.0, 0.5]), PointToPoint([t1, t2], [v1, v2], T))
    siso = [
        (IPILC(m1, N=6, M=3, Q=5.0, S=1.0), PointToPoint(t1, v1, T), lam1),
        (IPILC(m2, N=6, M=3, Q=2.0, S=0.5), PointToPoint(t2, v2, T), lam2),
    ]
    return mimo, siso


@pytest.mark.parametrize("reference", ["updating", "fixed"])
def test_a_decoupled_2x2_is_its_two_siso_certificates(reference):
    """Block-diagonal model, per-output Q and per-input S: W is the two SISO maps interleaved, so rho and the
    norm are the larger of the two SISO certificates', the spectrum their union. Output 2's dead time leaves
    its t = 1 out, as the SISO certificate does."""
    (ctl, task), siso = decoupled()
    lam = [-0.6, -0.9] if reference == "updating" else -0.8
    singles = [analysis.convergence(c, t, reference, lj if reference == "updating" else -0.8) for c, t, lj in siso]
    cert = analysis.convergence(ctl, task, reference, lam)
    np.testing.assert_allclose(cert.W[0::2, 0::2], singles[0].W, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cert.W[1::2, 1::2], singles[1].W, rtol=0, atol=1e-12)
    assert not cert.W[0::2, 1::2].any() and not cert.W[1::2, 0::2].any()
    assert cert.rho == pytest.approx(max(s.rho for s in singles), rel=1e-10, abs=1e-12)
    assert cert.norm == pytest.approx(max(s.norm for s in singles), rel=1e-10)
    union = np.sort(np.abs(np.concatenate([s.eigenvalues for s in singles])))
    np.testing.assert_allclose(np.sort(np.abs(cert.eigenvalues)), union, atol=1e-8)
    assert cert.converges == all(s.converges for s in singles)


def channel_names(ny=2, nu=2, delays=(-1, 1), gains=(0.8, 1.2)) -> list[str]:
    """plant_set's order for ny x nu: the nominal, then channel by channel its delays and gains."""
    names = ["nominal"]
    for j in range(1, ny + 1):
        for i in range(1, nu + 1):
            names += [f"d{j}{i}{d:+d}" for d in range(delays[0], delays[1] + 1) if d]
            names += [f"K{j}{i}x{g}" for g in gains]
    return names


def test_plant_set_per_channel_is_the_panel():
    """plant_set(column, gain=(0.8, 1.2), delay=(-1, 1)) is docs/mimo.md's 17 plants (ipilc.wood_berry's
    perturbed columns, sampled again from the continuous channels), to rounding; so are the certificates."""
    plants = analysis.plant_set(WB.plant, gain=(0.8, 1.2), delay=(-1, 1))
    names = channel_names()
    assert len(plants) == 17
    for name, p in zip(names, plants):
        ref = PANEL[name]
        assert (p.ny, p.nu) == (2, 2) and p.delays.tolist() == ref.delays.tolist(), name
        np.testing.assert_allclose(p.markov(60), ref.markov(60), rtol=0, atol=1e-13, err_msg=name)
    ctl = IPILC(WB.model, **WB.tuning)
    ours = analysis.convergence(ctl, WB.task, plant=plants)
    theirs = analysis.convergence(ctl, WB.task, plant=[PANEL[n] for n in names])
    np.testing.assert_allclose(ours.rhos, theirs.rhos, rtol=1e-9)


def wood_berry_batches():
    """Two batches of the Wood-Berry column under random inputs, for a fit: u (2, T, 2), y (2, T+1, 2)."""
    u = np.random.default_rng(0).normal(size=(2, WB.task.T, 2))
    return u, np.stack([WB.plant.simulate(uk) for uk in u])


def test_plant_set_per_channel_bounds_and_draws():
    """Bounds per channel (an (ny, nu, 2) array), draws that move every channel, and what is refused."""
    gain = [[(1.0, 1.0), (0.5, 2.0)], [(1.0, 1.0), (1.0, 1.0)]]
    delay = [[(0, 0), (0, 0)], [(0, 2), (0, 0)]]
    plants = analysis.plant_set(WB.plant, gain=gain, delay=delay)
    assert len(plants) == 1 + 2 + 2  # nominal, K12x0.5, K12x2, d21+1, d21+2 (channel by channel)
    assert plants[4].delays[1, 0] == WB.plant.delays[1, 0] + 2
    np.testing.assert_array_equal(np.delete(plants[4].delays.ravel(), 2), np.delete(WB.plant.delays.ravel(), 2))
    np.testing.assert_allclose(plants[2].b_blocks[:, 0, 1], 2 * WB.plant.b_blocks[:, 0, 1])
    np.testing.assert_array_equal(plants[2].a_blocks, WB.plant.a_blocks)
    drawn = analysis.plant_set(WB.plant, gain=(0.8, 1.2), delay=(-1, 1), coefficients=0.01, samples=5, seed=1)
    assert len(drawn) == 5 and len({tuple(p.delays.ravel()) for p in drawn}) > 1
    with pytest.raises(ValueError, match=r"shape \(2, 2, 2\)"):
        analysis.plant_set(WB.plant, gain=[(0.8, 1.2)] * 3)
    with pytest.raises(ValueError, match=r"delay\[0, 0\] low = -2 removes more than channel \(0, 0\)'s 1"):
        analysis.plant_set(WB.plant, delay=(-2, 0))
    with pytest.raises(ValueError, match="must be positive"):
        analysis.plant_set(WB.plant, gain=(0.0, 1.0))
    fit = ipilc.identify.arx(*wood_berry_batches(), na=1, nb=8)
    with pytest.raises(ValueError, match="SISO only so far: give its model"):
        analysis.plant_set(fit, samples=3)
    with pytest.raises(ValueError, match="the plant has 2 output"):
        analysis.convergence(IPILC(ipilc.paper_case("stable").model), ipilc.paper_case("stable").task, plant=WB.plant)


TUNE_GRID = dict(N=15, M=3, Q=[1.0, (1.0, 10.0)], S=[1.0, 3.0, (3.0, 1.0)])


def test_tune_over_mimo_grids_serially_and_on_threads():
    """Q per output and S per input as grid points (a tuple is one point): each row is that design's
    certificate on the panel; on threads the same table. docs/mimo.md: S = 1 is not monotone on the panel
    (norm 1.10, d22-1), S = 3 is (0.943)."""
    plants = list(PANEL.values())
    serial = analysis.tune(WB.model, WB.task, plants, **TUNE_GRID)
    with ThreadPoolExecutor(2) as pool:
        threaded = analysis.tune(WB.model, WB.task, plants, executor=pool, **TUNE_GRID)
    assert serial.table.equals(threaded.table)
    t = serial.table
    assert len(t) == 6 and (t.error == "").all()
    for _, row in t.iterrows():
        ctl = IPILC(WB.model, N=15, M=3, Q=row.Q, S=row.S)
        cert = analysis.convergence(ctl, WB.task, plant=plants)
        assert row.rho == cert.rho and row.norm == cert.norm and row.worst == cert.worst
    scalar = t[(t.Q == 1.0) & t.S.isin([1.0, 3.0])].set_index("S")
    assert scalar.norm[1.0] == pytest.approx(1.10, abs=5e-3) and scalar.norm[3.0] == pytest.approx(0.943, abs=5e-4)
    assert serial.met and serial.certificate.monotone and serial.certificate.norm < 1
    assert serial.ctl.S.shape == (6, 6)  # M nu square


@pytest.mark.slow
def test_tune_over_mimo_grids_on_a_dask_cluster():
    import distributed

    plants = list(PANEL.values())[:5]
    serial = analysis.tune(WB.model, WB.task, plants, **TUNE_GRID)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the cluster's own start-up notices
        with (
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc,
            distributed.Client(lc) as client,
        ):
            clustered = analysis.tune(WB.model, WB.task, plants, executor=client, **TUNE_GRID)
    assert serial.table.equals(clustered.table)
