"""ipilc.analysis: the batch-to-batch map against two independent constructions (the lifted formula
from the gains, and unit-vector batches through the NumPy oracle), the certificate against
simulation, plant sets, and tune() serially, on threads and on a Dask LocalCluster."""

from __future__ import annotations

import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import ipilc
from ipilc import IPILC, Carima, PointToPoint, analysis, oracle
from ipilc.bench import scaled_task

STABLE, UNSTABLE = ipilc.paper_case("stable"), ipilc.paper_case("unstable")


def lifted(ctl: IPILC, plant: Carima, task: PointToPoint, reference: str, lambda0: float) -> np.ndarray:
    """W = Lambda (I - P L) from the lifted plant P (its Markov parameters) and the in-batch loop L
    written row by row from the gains (eq. 23 with dy = P v): independent of the core's loop, and
    well conditioned on stable plants only."""
    T = task.T
    g = ctl.gains(T)
    p = plant.markov(T)  # p[i] = g_{i+1}: y(t) = sum_{j<t} p[t-j-1] v(j)
    P = np.zeros((T, T))
    for t in range(1, T + 1):
        P[t - 1, :t] = p[t - 1 :: -1]
    n, mv = g.cy.shape[0], g.cv.shape[0]
    L = np.zeros((T, T))  # v(0..T-1) from e over t = 1..T
    for t in range(T):
        h = min(ctl.N, T - t)
        row = np.zeros(T)
        row[t : t + h] = g.k[:h, h - 1]
        for i in range(n):  # dy(t - i), t - i >= 1
            if t - i >= 1:
                row -= g.cy[i, h - 1] * (P[t - i - 1, : t - i] @ L[: t - i])
        for j in range(mv):
            if t - 1 - j >= 0:
                row -= g.cv[j, h - 1] * L[t - 1 - j]
        L[t] = ctl.gamma * row
    lam = np.full(T, 1.0 + (lambda0 if reference == "updating" else 0.0))
    lam[task.times - 1] = 1.0
    return lam[:, None] * (np.eye(T) - P @ L)


def oracle_map(ctl: IPILC, plant: Carima, task: PointToPoint, reference: str, lambda0: float) -> np.ndarray:
    """W column by column: e_j as r(., 1) (and as the targets at the critical times) of one oracle batch."""
    T = task.T
    orc = oracle.IPILC(ctl.model, ctl.N, ctl.M, ctl.Q, ctl.S, gamma=ctl.gamma)
    W = np.zeros((T, T))
    for j in range(T):
        e = np.zeros(T)
        e[j] = 1.0
        unit = PointToPoint(task.times, e[task.times - 1], T)
        res = orc.run(unit, 1, reference=reference, lambda0=lambda0, initial_reference=np.r_[0.0, e], plant=plant)
        W[:, j] = res.state.reference[1:] - res.y[0, 1:]
    return W


def eigenvalue_condition(W: np.ndarray) -> float:
    """The condition number of W's largest eigenvalue (1 / |y'x| of its unit eigenvectors)."""
    import scipy.linalg

    w, vl, vr = scipy.linalg.eig(W, left=True, right=True)
    i = int(np.argmax(np.abs(w)))
    overlap = abs(vl[:, i].conj() @ vr[:, i])
    return float(1.0 / overlap) if overlap > 0 else float("inf")  # 0: defective


CASES = [
    ("stable", "updating", None),
    ("stable", "fixed", None),
    ("unstable", "updating", None),
    ("unstable", "fixed", None),
    ("stable", "updating", Carima([-1.5, 0.7], [1.2, 0.5])),
    ("stable", "fixed", Carima([-1.45, 0.68], [0.9, 0.55])),
]


@pytest.mark.parametrize("name, reference, plant", CASES)
def test_map_matches_the_oracle(name, reference, plant):
    case = ipilc.paper_case(name)
    ctl = IPILC(case.model, **case.tuning)
    cert = analysis.convergence(ctl, case.task, reference, case.lambda0, plant=plant)
    W = oracle_map(ctl, plant or case.model, case.task, reference, case.lambda0)
    scale = np.abs(W).max()
    np.testing.assert_allclose(cert.W, W, rtol=0, atol=1e-12 * scale)
    rho = np.abs(np.linalg.eigvals(W)).max()
    # An eigenvalue moves by at most about its condition number times the perturbation.
    bound = max(1e-10, 10 * eigenvalue_condition(W) * np.linalg.norm(cert.W - W, 2))
    assert abs(cert.rho - rho) <= bound
    assert cert.norm == pytest.approx(np.linalg.norm(W, 2), rel=1e-10)
    # rho from the oracle's W and from NumPy's LAPACK (not the core's) on either W: within rho_error.
    others = [np.abs(ipilc._core.spectrum(W)["eigenvalues"]).max(), rho, np.abs(np.linalg.eigvals(cert.W)).max()]
    assert max(abs(r - cert.rho) for r in others) <= cert.rho_error


def test_case_1_with_the_fixed_reference_has_no_rho_in_double_and_the_norm_certifies():
    """Issue 25, item 7: case 1 (FR) has a top eigenvalue of condition ~1e13 or more, so rho is not
    determined in double: the oracle's map and NumPy's LAPACK give other values (0.735, 0.724 against
    0.734), all within rho_error, while the norm, 0.857, agrees to rounding. The certificate says so and
    certifies by the norm; on a plant set, one such plant is enough."""
    ctl = IPILC(UNSTABLE.model, **UNSTABLE.tuning)
    cert = analysis.convergence(ctl, UNSTABLE.task, "fixed")
    W = oracle_map(ctl, UNSTABLE.model, UNSTABLE.task, "fixed", UNSTABLE.lambda0)
    assert cert.norm == pytest.approx(np.linalg.norm(W, 2), rel=1e-12) == pytest.approx(0.857278, abs=5e-7)
    others = [np.abs(ipilc._core.spectrum(W)["eigenvalues"]).max()]
    others += [np.abs(np.linalg.eigvals(V)).max() for V in (W, cert.W)]
    spread = max(abs(r - cert.rho) for r in others)
    assert analysis.RHO_RESOLUTION * (1 - cert.rho) < spread <= cert.rho_error  # not determined, as estimated
    assert cert.rho_condition > 1e12 and cert.rho_determined is False
    assert cert.converges and cert.rho_bound == cert.norm and cert.monotone
    assert "not determined" in repr(cert) and "converges=True by the norm" in repr(cert)
    plt = pytest.importorskip("matplotlib.pyplot")
    fig = cert.plot(2, simulate=False)
    # rho's digits are LAPACK's (not determined: they differ between builds), the norm's are not.
    assert fig.axes[0].get_title() == f"rho = {cert.rho:.4f} (not determined), ||W|| = 0.8573"
    plt.close(fig)
    both = analysis.convergence(ctl, UNSTABLE.task, "fixed", plant=[STABLE.model, UNSTABLE.model])
    assert [c.rho_determined for c in both.cases] == [True, False] and both.rho_determined is False
    assert both.rho_bound == max(c.rho_bound for c in both.cases)


def balanced(W: np.ndarray) -> np.ndarray:
    """W as dgeev balances it (dgebal, permuted and scaled)."""
    from scipy.linalg.lapack import dgebal

    return dgebal(W, scale=1, permute=1)[0]


@pytest.mark.parametrize(
    "name, reference, T",
    [
        ("unstable", "updating", 100),
        ("stable", "fixed", 100),
        ("stable", "updating", 100),
        ("stable", "updating", 200),
    ],
)
def test_the_condition_is_that_of_the_top_eigenvectors(name, reference, T):
    """rho_condition (inverse iteration from the core's eigenvalue) against SciPy's left and right
    eigenvectors of the balanced W: ||x|| ||y|| / |y'x| for a simple top eigenvalue, and for the
    multiple one of case 2 (UR; its critical times share a rate: 2 eigenvalues within 1e-8 at T = 100,
    4 at T = 200, where one eigenvector pair alone gives 2.0), the norm of the spectral projector of
    those eigenvalues, 1 / sigma_min(Qy' Qx) of their orthonormal bases."""
    import scipy.linalg

    case = ipilc.paper_case(name)
    task = scaled_task(case, T)
    cert = analysis.convergence(IPILC(case.model, **case.tuning), task, reference, case.lambda0)
    B = balanced(cert.W)
    w, vl, vr = scipy.linalg.eig(B, left=True, right=True)
    top = w[np.argmax(np.abs(w))]
    near = np.abs(w - top) <= analysis.CLUSTER * np.abs(B).sum(axis=0).max()
    qx, qy = np.linalg.qr(vr[:, near])[0], np.linalg.qr(vl[:, near])[0]
    condition = 1 / np.linalg.svd(qy.conj().T @ qx, compute_uv=False)[-1]
    assert (near.sum() > 1) == (name == "stable" and reference == "updating")
    assert cert.rho_condition == pytest.approx(condition, rel=1e-4)
    assert cert.rho_determined and cert.rho_error < 1e-9


def test_henrici_bound():
    """_henrici: theta for a semisimple eigenvalue; for a 2 x 2 Jordan block [[l, nu], [0, l]] perturbed
    by theta in its corner the eigenvalues move by exactly sqrt(theta nu), within the bound's root
    (theta + sqrt(theta^2 + 4 theta nu)) / 2; and never beyond Henrici's statement max(t, t^(1/m))."""
    assert analysis._henrici(1e-14, 0.0, 3) == 1e-14 and analysis._henrici(1e-14, 0.5, 1) == 1e-14
    theta, nu = 1e-12, 0.07
    moved = np.abs(np.linalg.eigvals(np.array([[0.5, nu], [theta, 0.5]])) - 0.5).max()
    assert moved == pytest.approx(np.sqrt(theta * nu), rel=1e-6)
    assert analysis._henrici(theta, nu, 2) == pytest.approx((theta + np.sqrt(theta**2 + 4 * theta * nu)) / 2, rel=1e-9)
    for m in (2, 4, 30):
        t = theta * sum(nu**k for k in range(m))
        assert theta <= analysis._henrici(theta, nu, m) <= max(t, t ** (1 / m))
    J = np.diag(np.full(3, 0.5)) + np.diag([1.0, 1.0], 1)  # a defective eigenvalue moves like a cube root
    E = np.zeros((3, 3))
    E[2, 0] = 1e-15
    moved = np.abs(np.linalg.eigvals(J + E) - 0.5).max()
    nu = np.linalg.norm(np.triu(J, 1), 2)
    assert moved == pytest.approx(1e-5, rel=1e-3) and moved <= analysis._henrici(1e-15, nu, 3) < 1.01e-5


def test_eigenvalues_that_balancing_isolates_are_exact():
    """A heater plant with a sample more dead time than its model makes W triangular up to a
    permutation (its zeros are exact): rho is a diagonal entry, condition 1, though it is a defective
    double eigenvalue (the two critical times share it) that rounding of a dense W would move by ~4e-3."""
    import math

    heater = Carima([-math.exp(-1 / 30)], [0.0, 0.0, 0.0, 2 * (1 - math.exp(-1 / 30))])
    task = PointToPoint([60, 90], [50.0, 50.0], 90)
    plant = Carima(heater.a, np.r_[0.0, 1.2 * heater.b])  # 20 % more gain, one more sample of dead time
    cert = analysis.convergence(IPILC(heater, N=5, M=2, S=0.01), task, lambda0=-0.5, plant=plant)
    keep = np.arange(plant.delay, task.T)
    W = cert.W[np.ix_(keep, keep)]
    assert cert.rho == np.abs(np.diag(W)).max() and np.sum(np.abs(cert.eigenvalues) == cert.rho) == 2
    assert cert.rho_condition == 1.0 and cert.rho_determined
    B = balanced(W)
    size = float(np.abs(B).sum(axis=0).max())
    delta = W.shape[0] * analysis.EPS * size
    assert cert.rho_error <= delta
    dense = analysis._block_accuracy(B, cert.eigenvalues, size, delta)[1]  # the same matrix, taken as dense
    assert dense > analysis.RHO_RESOLUTION * (1 - cert.rho)


@pytest.mark.parametrize("reference", ["updating", "fixed"])
def test_map_matches_the_lifted_formula_on_the_stable_case(reference):
    for plant in (STABLE.model, Carima([-1.5, 0.7], [1.2, 0.5])):
        ctl = IPILC(STABLE.model, **STABLE.tuning)
        cert = analysis.convergence(ctl, STABLE.task, reference, STABLE.lambda0, plant=plant)
        W = lifted(ctl, plant, STABLE.task, reference, STABLE.lambda0)
        np.testing.assert_allclose(cert.W, W, rtol=0, atol=1e-10 * np.abs(W).max())
        if reference == "updating":  # its top eigenvalue is well conditioned
            assert eigenvalue_condition(W) < 1e3
            assert cert.rho == pytest.approx(np.abs(np.linalg.eigvals(W)).max(), rel=1e-10)


@pytest.mark.parametrize("name, reference, plant", CASES)
def test_predicted_errors_are_the_simulated_ones(name, reference, plant):
    case = ipilc.paper_case(name)
    ctl = IPILC(case.model, **case.tuning)
    cert = analysis.convergence(ctl, case.task, reference, case.lambda0, plant=plant)
    run = ctl.run(case.task, 25, reference=reference, lambda0=case.lambda0, plant=plant)
    predicted = cert.predicted(25)
    big = run.errors > 1e-16 * run.errors[0]  # above the rounding of E_p's own terms
    np.testing.assert_allclose(predicted[big], run.errors[big], rtol=1e-6)
    assert big.sum() >= 5


def test_rate_is_the_simulated_ratio_where_one_real_eigenvalue_leads():
    task = PointToPoint([30], [5.0], 40)  # one critical point: one leading eigenvalue, the rest <= 1 + lambda0
    for plant in (None, Carima([-1.5, 0.7], [1.2, 0.6])):
        ctl = IPILC(STABLE.model, S=10.0)
        cert = analysis.convergence(ctl, task, "updating", -0.8, plant=plant)
        ev = cert.eigenvalues[np.argsort(-np.abs(cert.eigenvalues))]
        assert ev[0].imag == 0 and abs(ev[1]) < 0.4 * abs(ev[0])
        e = ctl.run(task, 31, lambda0=-0.8, plant=plant).errors
        ratio = e[15:31] / e[14:30]  # iterations 15..30
        np.testing.assert_allclose(ratio, cert.rate, rtol=1e-6)


def test_converges_and_diverges_as_simulated():
    ctl = IPILC(STABLE.model, **STABLE.tuning)
    task = STABLE.task
    twice, four = Carima([-1.5, 0.7], [2.0, 1.0]), Carima([-1.5, 0.7], [4.0, 2.0])  # the plant's gain 2x, 4x
    for reference, plant, converges in [
        ("updating", None, True),
        ("fixed", None, True),
        ("updating", twice, True),
        ("fixed", twice, False),
        ("updating", four, False),
        ("fixed", four, False),
    ]:
        cert = analysis.convergence(ctl, task, reference, plant=plant)
        e = ctl.run(task, 60, reference=reference, plant=plant, on_divergence="ignore").errors
        assert cert.converges == converges, (reference, plant)
        if converges:
            assert cert.rho < 0.9 and e[-1] < 1e-6 * e[0]
        else:
            assert cert.rho > 1.2 and not e[-1] < 1e6 * e[0]  # grown a million-fold, or overflowed (NaN)


def test_a_converging_certificate_with_a_huge_transient_is_not_monotone():
    """The model's dead time one sample longer than the plant's: rho < 1 with the updating reference,
    but ||W|| ~ 1e21, and E_p first climbs to 1e36; the map and the run agree while both can."""
    model, plant = Carima([-1.5, 0.7], [0.0, 1.0, 0.5]), Carima([-1.5, 0.7], [1.0, 0.5])
    cert = analysis.convergence(IPILC(model), STABLE.task, plant=plant)
    assert cert.converges and cert.monotone is False and cert.norm > 1e20
    e = IPILC(model).run(STABLE.task, 60, plant=plant, on_divergence="ignore").errors
    np.testing.assert_allclose(cert.predicted(60)[:30], e[:30], rtol=1e-6)
    fixed = analysis.convergence(IPILC(model), STABLE.task, "fixed", plant=plant)
    assert not fixed.converges


def test_iterations_to_counts_the_predicted_batches():
    ctl = IPILC(STABLE.model, **STABLE.tuning)
    cert = analysis.convergence(ctl, STABLE.task)
    k = cert.iterations_to(1e-6)
    p = cert.predicted(k)
    assert p[-1] <= 1e-6 < p[:-1].min()
    run = ctl.run(STABLE.task, k)
    assert run.errors[-1] <= 1e-6 < run.errors[:-1].min()
    assert analysis.convergence(ctl, STABLE.task, plant=Carima([-1.5, 0.7], [4.0, 2.0])).iterations_to() is None


def test_plant_sets_report_the_worst_plant():
    plants = analysis.plant_set(STABLE.model, gain=(0.8, 1.2), delay=(0, 1))
    assert len(plants) == 6 and plants[0].b.tolist() == pytest.approx([0.8, 0.4])
    assert plants[3].b.tolist() == pytest.approx([0.0, 0.8, 0.4])
    ctl = IPILC(STABLE.model, **STABLE.tuning)
    cert = analysis.convergence(ctl, STABLE.task, plant=plants)
    single = [analysis.convergence(ctl, STABLE.task, plant=p).rho for p in plants]
    assert cert.rhos.tolist() == single
    assert cert.rho == max(single) and cert.plant is plants[cert.worst] and cert.worst == int(np.argmax(single))
    assert cert.converges and cert.monotone is False  # one more sample of dead time: a transient first
    assert cert.iterations_to() == max(c.iterations_to() for c in cert.cases)  # the slowest, not always the worst rho
    drawn = analysis.plant_set(STABLE.model, gain=(0.9, 1.1), coefficients=0.02, samples=5, seed=1)
    assert len(drawn) == 5 and drawn[0].b.tolist() != STABLE.model.b.tolist()
    assert [p.a.tolist() for p in drawn] == [
        p.a.tolist() for p in analysis.plant_set(STABLE.model, gain=(0.9, 1.1), coefficients=0.02, samples=5, seed=1)
    ]


def test_plant_sets_from_a_fitted_model():
    rng = np.random.default_rng(3)
    u = rng.standard_normal((5, 100))
    y = np.array([STABLE.model.simulate(ub, 0.01 * rng.standard_normal(101)) for ub in u])
    fit = ipilc.identify.arx(u, y, 2, 2)
    plants = analysis.plant_set(fit, samples=50, seed=0)
    theta = np.array([np.r_[p.a, p.b] for p in plants])
    assert np.all(np.abs(theta.mean(axis=0) - fit.parameters) < 4 * fit.std / np.sqrt(50) + 1e-12)
    cert = analysis.convergence(IPILC(fit.model, **STABLE.tuning), STABLE.task, plant=plants)
    assert cert.converges and len(cert.cases) == 50


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(lambda0=0.1), "lambda0"),
        (dict(lambda0=-2.0), "lambda0"),
        (dict(plant=[]), "empty plant set"),
        (dict(method="qr"), "method"),
    ],
)
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        analysis.convergence(IPILC(STABLE.model), STABLE.task, **kwargs)


def test_bad_plant_sets():
    with pytest.raises(TypeError, match="plant"):
        analysis.convergence(IPILC(STABLE.model), STABLE.task, plant="stable")
    with pytest.raises(ValueError, match="removes more"):
        analysis.plant_set(STABLE.model, delay=(-1, 0))
    with pytest.raises(ValueError, match="samples"):
        analysis.plant_set(STABLE.model, coefficients=0.1)
    with pytest.raises(ValueError, match="low <= high"):
        analysis.plant_set(STABLE.model, gain=(1.2, 0.8))


def test_large_T_takes_the_matrix_free_path():
    ctl = IPILC(STABLE.model, **STABLE.tuning)
    task = scaled_task(STABLE, 20_000)  # a dense W would be 3.2 GB
    cert = analysis.convergence(ctl, task)
    assert cert.method == "arpack" and cert.W is None and cert.norm is None and cert.monotone is None
    assert cert.rho_condition is None and cert.rho_determined is None and cert.converges == (cert.rho < 1)
    assert "(accuracy unknown)" in repr(cert)
    dense = analysis.convergence(ctl, scaled_task(STABLE, 300), method="dense")
    arpack = analysis.convergence(ctl, scaled_task(STABLE, 300), method="arpack")
    assert arpack.rho == pytest.approx(dense.rho, rel=1e-10) and cert.rho == pytest.approx(dense.rho, rel=1e-8)
    fixed = analysis.convergence(ctl, scaled_task(STABLE, 2000), "fixed")  # a cluster at the top: power estimate
    assert fixed.method == "power" and 0.85 < fixed.rho < 0.9


def test_tune_is_the_same_serially_on_threads_and_reports_invalid_points():
    grid = dict(N=[2, 4, 6], M=[1, 3], Q=[5.0], S=[1e-3, 1.0], lambda0=[-0.8, -0.5])
    serial = analysis.tune(STABLE.model, STABLE.task, **grid)
    with ThreadPoolExecutor(2) as pool:
        threaded = analysis.tune(STABLE.model, STABLE.task, executor=pool, **grid)
    assert serial.table.equals(threaded.table)
    invalid = serial.table[serial.table.error != ""]
    assert len(invalid) == 4 and (invalid.N == 2).all() and (invalid.M == 3).all()  # M > N, for each S, lambda0
    assert all("M <= N" in e for e in invalid.error) and invalid.rho.isna().all()
    valid = serial.table[serial.table.error == ""]
    assert (
        serial.certificate.rho
        == valid.rho.min()
        == pytest.approx(analysis.convergence(serial.ctl, STABLE.task, lambda0=serial.lambda0).rho)
    )
    by_k = analysis.tune(STABLE.model, STABLE.task, objective="iterations", **grid)
    assert by_k.certificate.iterations_to(1e-6) == valid.iterations.min()


def test_tune_does_not_rank_by_a_rho_that_double_does_not_determine():
    """Case 1, FR, S = 2: N = 4 has the smaller rho (0.860 against 0.882 for N = 5), but double does not
    determine it (rho_error ~ 1), and its norm, 0.982, is all that is certain; tune ranks it by the
    norm and recommends N = 5, whose rho is determined."""
    tuned = analysis.tune(UNSTABLE.model, UNSTABLE.task, reference="fixed", N=[4, 5], M=3, S=2.0)
    t = tuned.table
    assert t.rho[0] < t.rho[1] and np.isnan(t.rho_error).sum() == 0
    assert t.rho_error[0] > analysis.RHO_RESOLUTION * (1 - t.rho[0]) and t.rho_bound[0] == t.norm[0] > t.rho[1]
    assert t.rho_bound[1] == t.rho[1] and tuned.ctl.N == 5 and tuned.certificate.rho_determined


@pytest.mark.slow
def test_tune_on_a_dask_cluster():
    import distributed  # ipilc[test] installs it (ipilc[distributed] for users)

    grid = dict(N=[4, 6], S=[1e-3, 1.0], lambda0=[-0.8, -0.3])
    plants = analysis.plant_set(STABLE.model, gain=(0.8, 1.2))
    serial = analysis.tune(STABLE.model, STABLE.task, plants=plants, **grid)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the cluster's own start-up notices
        with (
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc,
            distributed.Client(lc) as client,
        ):
            clustered = analysis.tune(STABLE.model, STABLE.task, plants=plants, executor=client, **grid)
    assert serial.table.equals(clustered.table)
    assert (serial.table.worst >= 0).all()


def test_plot_draws_the_spectrum_and_both_error_curves():
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    cert = analysis.convergence(IPILC(STABLE.model, **STABLE.tuning), STABLE.task)
    fig = cert.plot(20)
    spectrum, errors = fig.axes
    assert len(spectrum.lines[1].get_xdata()) == STABLE.task.T
    predicted, simulated = errors.lines
    np.testing.assert_allclose(predicted.get_ydata()[:8], simulated.get_ydata()[:8], rtol=1e-6)


def test_the_core_spectrum_is_lapacks():
    """_core.spectrum (SciPy's LAPACK dgeev and dgesdd, called without the GIL) against NumPy's, on
    maps that are well scaled, one whose entries span 1e21, an exactly triangular one (N = M = 1,
    FR: its eigenvalues are its diagonal, which only LAPACK's permutation finds exactly), and
    matrices scaled 1e-20..1e20."""
    ctl = IPILC(STABLE.model, **STABLE.tuning)
    mats = [
        analysis.convergence(ctl, STABLE.task, ref, plant=p).W
        for ref in ("updating", "fixed")
        for p in (None, Carima([-1.5, 0.7], [2.0, 1.0]))
    ]
    mats.append(
        analysis.convergence(
            IPILC(Carima([-1.5, 0.7], [0.0, 1.0, 0.5])), STABLE.task, plant=Carima([-1.5, 0.7], [1.0, 0.5])
        ).W
    )
    tri = analysis.convergence(IPILC(STABLE.model, N=1, M=1), STABLE.task, "fixed").W
    assert np.array_equal(tri, np.tril(tri))
    mats.append(tri)
    D = np.diag([1e-20, 1.0, 1e20])
    mats.append(np.linalg.inv(D) @ np.array([[1.0, 1, 1], [1, 2, 1], [1, 1, 3]]) @ D)
    rng = np.random.default_rng(0)
    mats += [rng.standard_normal((n, n)) * np.logspace(-8, 8, n)[:, None] for n in (1, 2, 7, 60)]
    for W in mats:  # NumPy's LAPACK build may round differently: within the top eigenvalue's condition
        spec = ipilc._core.spectrum(W)
        ref = np.linalg.eigvals(W)
        rho = np.abs(ref).max()
        assert abs(np.abs(spec["eigenvalues"]).max() - rho) <= 1e-12 * rho + 1e-15 * eigenvalue_condition(
            W
        ) * np.linalg.norm(W, 2)
        assert spec["norm"] == pytest.approx(np.linalg.norm(W, 2), rel=1e-12)
    assert np.abs(ipilc._core.spectrum(mats[4])["eigenvalues"]).max() == pytest.approx(0.770571, rel=1e-5)
    A = rng.standard_normal((6, 6))  # every entry beyond 1e+-138: SciPy's dgeev alone gets these wrong
    for scale in (1e140, 1e150, 1e-150, 1e300):
        spec = ipilc._core.spectrum(A * scale)
        assert np.abs(spec["eigenvalues"]).max() == pytest.approx(np.abs(np.linalg.eigvals(A)).max() * scale, rel=1e-12)
        assert spec["norm"] == pytest.approx(np.linalg.norm(A, 2) * scale, rel=1e-12)
    assert np.abs(ipilc._core.spectrum(tri)["eigenvalues"]).max() == pytest.approx(
        np.abs(np.diag(tri)).max(), rel=1e-14
    )
    np.testing.assert_allclose(
        np.sort(ipilc._core.spectrum(mats[6])["eigenvalues"].real), np.sort(np.linalg.eigvals(mats[6]).real), rtol=1e-9
    )
    with pytest.raises(ValueError, match="square"):
        ipilc._core.spectrum(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="finite"):
        ipilc._core.spectrum(np.full((2, 2), np.nan))


def test_the_spectrum_is_exact_where_it_can_be():
    """analysis._spectrum (_core.spectrum) on what the certificate meets: a map whose
    top eigenvalue a dead-time mismatch sets (0.770571), an exactly triangular map (N = M = 1, FR: its
    eigenvalues are its diagonal, which dgeev's permutation finds exactly), a matrix whose entries
    span 1e40, and matrices scaled 1e+-150..1e300 (the spectrum scales with them); the norm against
    the square root of the largest eigenvalue of W'W, computed apart (eigvalsh)."""
    delayed = analysis.convergence(
        IPILC(Carima([-1.5, 0.7], [0.0, 1.0, 0.5])), STABLE.task, plant=Carima([-1.5, 0.7], [1.0, 0.5])
    ).W
    eig, _ = analysis._spectrum(delayed)
    assert np.abs(eig).max() == pytest.approx(0.770571, rel=1e-5)
    tri = analysis.convergence(IPILC(STABLE.model, N=1, M=1), STABLE.task, "fixed").W
    assert np.array_equal(tri, np.tril(tri))
    eig, _ = analysis._spectrum(tri)
    assert np.abs(eig).max() == pytest.approx(np.abs(np.diag(tri)).max(), rel=1e-14)
    D = np.diag([1e-20, 1.0, 1e20])
    similar = np.linalg.inv(D) @ np.array([[1.0, 1, 1], [1, 2, 1], [1, 1, 3]]) @ D  # eigenvalues of the middle
    eig, _ = analysis._spectrum(similar)
    np.testing.assert_allclose(
        np.sort(eig.real), np.linalg.eigvalsh(np.array([[1.0, 1, 1], [1, 2, 1], [1, 1, 3]])), rtol=1e-9
    )
    rng = np.random.default_rng(0)
    A = rng.standard_normal((6, 6))
    eig_a, norm_a = analysis._spectrum(A)
    assert norm_a == pytest.approx(np.sqrt(np.linalg.eigvalsh(A.T @ A).max()), rel=1e-12)
    for scale in (1e140, 1e150, 1e-150, 1e300):
        eig, norm = analysis._spectrum(A * scale)
        assert np.abs(eig).max() == pytest.approx(np.abs(eig_a).max() * scale, rel=1e-12)
        assert norm == pytest.approx(norm_a * scale, rel=1e-12)


def test_the_certificate_runs_blas_on_one_thread_and_restores_it(monkeypatch):
    """convergence and tune hold BLAS to one thread while they run (blas_threads=1, the default) and
    give the original back after, also after certificates that ran at once on threads (the first in
    sets the limit, the last out restores it); None leaves BLAS alone. (OpenBLAS reports its limit
    per calling thread, so the workers' own view is not checked.)"""
    import concurrent.futures

    from threadpoolctl import threadpool_info, threadpool_limits

    def blas():
        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    seen = []
    certificate = analysis._certificate

    def spy(*args):
        seen.append(blas())
        return certificate(*args)

    monkeypatch.setattr(analysis, "_certificate", spy)
    ctl = IPILC(STABLE.model, **STABLE.tuning)
    with threadpool_limits(2, user_api="blas"):
        before = blas()
        analysis.convergence(ctl, STABLE.task)
        assert seen[-1] == [1] * len(before) and blas() == before
        with concurrent.futures.ThreadPoolExecutor(2) as pool:
            list(pool.map(lambda _: analysis.convergence(ctl, STABLE.task), range(8)))
        assert blas() == before and analysis._blas_depth == 0
        analysis.tune(STABLE.model, STABLE.task, N=[4, 6])
        assert seen[-1] == [1] * len(before) and blas() == before
        analysis.convergence(ctl, STABLE.task, blas_threads=None)
        assert seen[-1] == before
    with pytest.raises(ValueError, match="blas_threads"):
        analysis.convergence(ctl, STABLE.task, blas_threads=0)


def test_the_dead_time_is_left_out_of_the_certificate():
    """With the fixed reference, the samples within the plant's dead time keep their error forever
    (no input reaches them): an eigenvalue 1 of W that E_p never sees. The certificate is of the
    rest, and says what the run does."""
    plant = Carima([-0.9], [0.0, 0.0, 0.5])
    task = PointToPoint([10, 20], [1.0, 2.0], 30)
    for reference in ("updating", "fixed"):
        ctl = IPILC(plant)
        cert = analysis.convergence(ctl, task, reference)
        W = cert.W
        np.testing.assert_allclose(W[:2, :2], np.diag(np.full(2, 1.0 if reference == "fixed" else 1 - 0.8)), rtol=1e-15)
        assert not W[:2, 2:].any()  # block triangular: the dead samples feed nothing back
        assert cert.converges and cert.rho == pytest.approx(np.abs(np.linalg.eigvals(W[2:, 2:])).max(), rel=1e-12)
        e = ctl.run(task, 30, reference=reference).errors
        k = cert.iterations_to()
        assert k is not None and e[k - 1] <= 1e-6 < e[: k - 1].min()
    tuned = analysis.tune(plant, task, reference="fixed", N=[3, 4, 6], S=[1e-2, 1.0])
    assert (tuned.table.rho < 1).all() and tuned.table.iterations.notna().all()
    # A critical time inside the plant's dead time stays in: that target is never learnt.
    late = Carima([-0.9], np.r_[np.zeros(10), 0.5])
    for reference in ("updating", "fixed"):
        cert = analysis.convergence(IPILC(Carima([-0.9], [0.5])), task, reference, plant=late)
        assert not cert.converges and cert.rho == pytest.approx(1.0, abs=1e-12)
        e = IPILC(Carima([-0.9], [0.5])).run(task, 20, reference=reference, plant=late, on_divergence="ignore").errors
        assert e[-1] >= 1.0  # y(10) = 0 for ever: E_p >= y_r(10)^2 = 1


def test_the_robustness_study_runs_on_an_executor():
    from ipilc import reproduce

    seeds = (0, 1, 2, 3)
    serial = reproduce.robustness(STABLE, "white", seeds, 8, sigma=0.1)
    with ThreadPoolExecutor(2) as pool:
        threaded = reproduce.robustness(STABLE, "white", seeds, 8, executor=pool, sigma=0.1)
    assert serial.keys() == threaded.keys()
    for name in serial:
        assert serial[name].shape == (4, 8)
        np.testing.assert_array_equal(serial[name], threaded[name])


def test_a_large_plant_set_predicts_without_keeping_every_map(monkeypatch):
    ctl = IPILC(STABLE.model, **STABLE.tuning)
    plants = analysis.plant_set(STABLE.model, gain=(0.8, 1.2))
    kept = analysis.convergence(ctl, STABLE.task, plant=plants)
    monkeypatch.setattr(analysis, "KEEP_W_BYTES", 0)
    lean = analysis.convergence(ctl, STABLE.task, plant=plants)
    assert all(c.W is None for c in lean.cases) and all(c.W is not None for c in kept.cases)
    np.testing.assert_allclose(lean.predicted(12), kept.predicted(12), rtol=1e-9)
    assert lean.iterations_to() == kept.iterations_to() and lean.rho == kept.rho
