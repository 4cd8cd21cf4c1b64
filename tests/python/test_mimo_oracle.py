"""The multivariable NumPy oracle (ipilc.oracle.run_blocks) against the second route of mimo_route.py (a
python-control state-space realisation, simulated free responses, a least-squares step), the SISO oracle it
must reduce to, and the Wood-Berry discretisation of the MIMO conventions."""

import control
import numpy as np
import pytest
from mimo_route import (
    WOOD_BERRY,
    channel_tfs,
    markov_blocks,
    realise,
    run_route,
    wood_berry_blocks,
    wood_berry_channel,
)

import ipilc
from ipilc import oracle

FIELDS = ("y", "u", "r", "errors", "next_reference")


def worst(actual, expected):
    """max |actual - expected| relative to the size of the signal: max(1, max |expected|)."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape, f"shape {actual.shape} != {expected.shape}"
    return float(np.max(np.abs(actual - expected)) / max(1.0, float(np.max(np.abs(expected)))))


def assert_same(a, b, tol, what=""):
    for field in FIELDS:
        d = worst(a[field], b[field])
        assert d <= tol, f"{what} {field}: {d:.3e} > {tol:.1e}"


def spec_markov(a, b, H):
    """g_j = B_j - sum_{i=1}^{min(n, j-1)} A_i g_{j-i} (the MIMO conventions)."""
    n, m = a.shape[0], b.shape[0]
    g = np.zeros((H, b.shape[1], b.shape[2]))
    for j in range(1, H + 1):
        g[j - 1] = b[j - 1] if j <= m else 0.0
        for i in range(1, min(n, j - 1) + 1):
            g[j - 1] -= a[i - 1] @ g[j - i - 1]
    return g


def poles(a):
    """The roots of det A(z^-1): eigenvalues of the block companion matrix."""
    n, ny, _ = a.shape
    C = np.zeros((n * ny, n * ny))
    C[:ny] = -np.hstack(list(a))
    C[ny:, :-ny] = np.eye((n - 1) * ny)
    return np.linalg.eigvals(C)


def scaled(rng, k, radius, diagonal):
    X = np.diag(rng.uniform(-1, 1, k)) if diagonal else rng.normal(size=(k, k))
    return X * (radius / max(np.abs(np.linalg.eigvals(X)).max(), 1e-3))


def spd(rng, k):
    X = rng.normal(size=(k, k)) / np.sqrt(k)
    W = X @ X.T + 0.5 * np.eye(k)
    return (W + W.T) / 2


def make_case(
    seed,
    ny,
    nu,
    *,
    unstable=False,
    nmp=False,
    diagonal=False,
    delays=False,
    mismatch=False,
    disturbance=False,
    reference="updating",
    gamma=1.0,
    empty_output=None,
    weights="full",
    initial=None,
    T=30,
    K=5,
):
    """A random MIMO problem: (a, b, points, T, N, M, Q, S) and the keywords of run_blocks."""
    rng = np.random.default_rng(seed)
    # A = (I - P1 q^-1)(I - P2 q^-1): its poles are the eigenvalues of P1 and P2.
    P1 = scaled(rng, ny, rng.uniform(1.08, 1.2) if unstable else rng.uniform(0.5, 0.9), diagonal)
    P2 = scaled(rng, ny, rng.uniform(0.2, 0.7), diagonal)
    a = np.stack([-(P1 + P2), P1 @ P2])
    B1 = np.diag(rng.uniform(0.5, 1.5, ny) * rng.choice([-1, 1], ny)) if diagonal else rng.normal(size=(ny, nu))
    if nmp:  # B = B1 (I - Z q^-1) q^-1: zeros at the eigenvalues of Z, one of them outside the unit circle
        Z = np.diag(rng.uniform(1.4, 1.8, nu)) if diagonal else scaled(rng, nu, 1.6, False)
        B2 = -B1 @ Z
    else:
        B2 = np.diag(rng.uniform(-0.5, 0.5, ny)) if diagonal else rng.normal(0, 0.5, (ny, nu))
    b = np.stack([B1, B2])
    dmax = 0
    if delays:  # dead time d_ji samples on channel (j, i): leading zero blocks
        d = rng.integers(0, 3, (ny, nu))
        if diagonal:
            d = np.diag(np.diag(d))
        d[0, 0], dmax = 0, 2
        d[-1, -1] = 2
        bd = np.zeros((2 + dmax, ny, nu))
        for j in range(ny):
            for i in range(nu):
                bd[d[j, i] : d[j, i] + 2, j, i] = b[:, j, i]
        b = bd
    N, M = 4 + dmax + int(rng.integers(0, 2)), 2 + int(rng.integers(0, 2))
    points = []
    for _ in range(ny):
        s = int(rng.integers(2, 4))
        times = np.sort(rng.choice(np.arange(4 + dmax, T + 1), s, replace=False))
        points.append((times, rng.uniform(-2, 2, s)))
    if empty_output is not None:
        points[empty_output] = (np.array([], dtype=int), np.array([]))
    if weights == "full":
        Q, S = spd(rng, N * ny), spd(rng, M * nu)
    elif weights == "vector":
        Q, S = rng.uniform(0.5, 5, ny), rng.uniform(0.5, 2, nu)
    else:
        Q, S = float(rng.uniform(1, 5)), float(rng.uniform(0.5, 2))
    kw = dict(iterations=K, gamma=gamma, reference=reference, lambda0=rng.uniform(-1.2, -0.3, ny))
    if mismatch:
        pa = np.concatenate([a + rng.normal(0, 0.03, a.shape), rng.normal(0, 0.02, (1, ny, ny))])
        pb = b * (1 + rng.normal(0, 0.1, b.shape))
        if diagonal:
            pa, pb = pa * np.eye(ny), pb * np.eye(ny)
        kw["plant"] = (pa, pb)
    if disturbance:
        kw["disturbance"] = rng.normal(0, 0.05, (K, T + 1, ny))
    if initial == "batch":
        kw["initial_batch"] = (rng.normal(0, 0.3, (T, nu)), rng.normal(0, 0.3, (T + 1, ny)))
    elif initial == "linear":
        kw["initial_reference"] = "linear"
    elif initial == "array":
        kw["initial_reference"] = rng.normal(0, 1, (T + 1, ny))
    return (a, b, points, T, N, M, Q, S), kw


CASES = {
    "2x2 coupled": dict(ny=2, nu=2),
    "2x2 coupled, fixed reference, scalar weights": dict(ny=2, nu=2, reference="fixed", weights="scalar"),
    "2x2 unstable": dict(ny=2, nu=2, unstable=True, weights="vector"),
    "2x2 non-minimum-phase, gamma 0.7": dict(ny=2, nu=2, nmp=True, gamma=0.7),
    "2x2 decoupled, dead times, mismatch": dict(ny=2, nu=2, diagonal=True, delays=True, mismatch=True),
    "2x2 dead times, disturbance, initial batch": dict(ny=2, nu=2, delays=True, disturbance=True, initial="batch"),
    "2x1 coupled, dead times, mismatch": dict(ny=2, nu=1, delays=True, mismatch=True),
    "2x1 non-minimum-phase, output 1 free, linear r(.,1)": dict(ny=2, nu=1, nmp=True, empty_output=1, initial="linear"),
    "1x2 disturbance, gamma 0.5": dict(ny=1, nu=2, disturbance=True, gamma=0.5, weights="vector"),
    "1x2 unstable, fixed reference, array r(.,1)": dict(ny=1, nu=2, unstable=True, reference="fixed", initial="array"),
    "3x2 coupled, output 0 free, dead times": dict(ny=3, nu=2, empty_output=0, delays=True),
    "3x2 unstable, mismatch, disturbance, fixed": dict(
        ny=3, nu=2, unstable=True, mismatch=True, disturbance=True, reference="fixed"
    ),
    "3x2 non-minimum-phase, gamma 0.8, output 2 free": dict(ny=3, nu=2, nmp=True, gamma=0.8, empty_output=2),
}


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("name", list(CASES))
def test_oracle_equals_route(name, seed):
    spec = dict(CASES[name])
    args, kw = make_case(seed, spec.pop("ny"), spec.pop("nu"), **spec)
    a, b = args[0], args[1]
    assert (np.abs(poles(a)).max() > 1.0) == spec.get("unstable", False)
    ours = oracle.run_blocks(*args, **kw)
    route = run_route(*args, **kw)
    assert_same(route, ours, 1e-9, name)
    # not vacuous: the signals move, the error changes from batch to batch, each output's task is there
    assert np.abs(ours["y"]).max() > 0.1 and np.abs(ours["u"]).max() > 0.01
    assert np.ptp(ours["errors"]) > 1e-6
    free = spec.get("empty_output")
    if free is not None and kw["reference"] == "updating":  # a free output's reference follows its output
        assert np.abs(ours["r"][1, 1:, free] - ours["r"][0, 1:, free]).max() > 1e-6
    if spec.get("delays"):
        assert not np.any(b[0, -1, -1])  # channel (ny-1, nu-1) starts two blocks late


def test_the_comparison_can_fail():
    """The comparison sees the mistakes one could make: output-major instead of time-major weights, a
    learning gain left out, the plant or the disturbance not applied, lambda0 of the wrong output."""
    args, kw = make_case(5, 2, 2, disturbance=True, mismatch=True)
    ours = oracle.run_blocks(*args, **kw)
    a, b, points, T, N, M, Q, S = args
    ny, nu = 2, 2
    perm_q = np.arange(N * ny).reshape(N, ny).T.reshape(-1)  # output-major order
    perm_s = np.arange(M * nu).reshape(M, nu).T.reshape(-1)
    wrong = [
        run_route(a, b, points, T, N, M, Q[np.ix_(perm_q, perm_q)], S[np.ix_(perm_s, perm_s)], **kw),
        run_route(*args, **{**kw, "gamma": 0.99}),
        run_route(*args, **{**kw, "plant": None}),
        run_route(*args, **{**kw, "disturbance": None}),
        run_route(*args, **{**kw, "lambda0": kw["lambda0"][::-1]}),
    ]
    for w in wrong:
        assert max(worst(w[f], ours[f]) for f in ("y", "u")) > 1e-4


def test_decoupled_equals_two_siso_runs():
    """Diagonal A, B, Q, S: each output is the SISO oracle of its own channel, to 1e-12."""
    for reference, seed in (("updating", 3), ("fixed", 4)):
        args, kw = make_case(
            seed, 2, 2, diagonal=True, delays=True, mismatch=True, disturbance=True, gamma=0.8, weights="vector"
        )
        kw["reference"] = reference
        a, b, points, T, N, M, Q, S = args
        ours = oracle.run_blocks(*args, **kw)
        pa, pb = kw["plant"]
        errors = np.zeros(kw["iterations"])
        for j in range(2):
            ctl = oracle.IPILC(ipilc.Carima(a[:, j, j], b[:, j, j]), N, M, Q=Q[j], S=S[j], gamma=kw["gamma"])
            siso = ctl.run(
                ipilc.PointToPoint(*points[j], T),
                kw["iterations"],
                reference=reference,
                **({"lambda0": kw["lambda0"][j]} if reference == "updating" else {}),  # FR: lambda = 0
                plant=ipilc.Carima(pa[:, j, j], pb[:, j, j]),
                disturbance=kw["disturbance"][:, :, j],
            )
            assert worst(ours["y"][:, :, j], siso.y) <= 1e-12
            assert worst(ours["u"][:, :, j], siso.u) <= 1e-12
            assert worst(ours["r"][:, :, j], siso.reference) <= 1e-12
            errors += siso.errors
        assert worst(ours["errors"], errors) <= 1e-12
        assert np.abs(b[:, 0, 0]).sum() and not b[0, 1, 1]  # the two channels have different dead times


@pytest.mark.parametrize("name", ["unstable", "stable"])
@pytest.mark.parametrize("reference", ["updating", "fixed"])
def test_siso_paper_cases(name, reference):
    """ny = nu = 1: run_blocks is the SISO oracle on the paper's cases, to 1e-12."""
    case = ipilc.paper_case(name)
    t = case.tuning
    siso = oracle.IPILC(case.model, **t).run(case.task, 30, reference=reference, lambda0=case.lambda0)
    ours = oracle.run_blocks(
        case.model.a.reshape(-1, 1, 1),
        case.model.b.reshape(-1, 1, 1),
        [(case.task.times, case.task.values)],
        case.task.T,
        t["N"],
        t["M"],
        t["Q"],
        t["S"],
        iterations=30,
        reference=reference,
        lambda0=case.lambda0,
    )
    for field, theirs in (("y", siso.y), ("u", siso.u), ("r", siso.reference), ("errors", siso.errors)):
        assert worst(ours[field][..., 0] if field != "errors" else ours[field], theirs) <= 1e-12, field
    assert siso.errors[-1] < 1e-3 * siso.errors[0]  # it learns


def test_siso_options():
    """ny = nu = 1 with gamma, a mismatched plant of another order, a disturbance, a recorded first batch
    and each initial reference: the SISO oracle's numbers, to 1e-12."""
    case = ipilc.paper_case("stable")
    T, K = case.task.T, 8
    rng = np.random.default_rng(7)
    w = rng.normal(0, 0.05, (K, T + 1))
    u0, y0 = rng.normal(0, 0.2, T), rng.normal(0, 0.2, T + 1)
    plant = ipilc.Carima([-1.45, 0.68, 0.01], [1.1, 0.45])
    for init in (None, "linear", "zero", rng.normal(0, 1, T + 1)):
        siso = oracle.IPILC(case.model, **case.tuning, gamma=0.6).run(
            case.task, K, plant=plant, disturbance=w, initial_batch=(u0, y0), initial_reference=init
        )
        ours = oracle.run_blocks(
            case.model.a.reshape(-1, 1, 1),
            case.model.b.reshape(-1, 1, 1),
            [(case.task.times, case.task.values)],
            T,
            **{k: case.tuning[k] for k in "NMQS"},
            iterations=K,
            gamma=0.6,
            plant=(plant.a.reshape(-1, 1, 1), plant.b.reshape(-1, 1, 1)),
            disturbance=w[:, :, None],
            initial_batch=(u0[:, None], y0[:, None]),
            initial_reference=init if not isinstance(init, np.ndarray) else init[:, None],
        )
        for field, theirs in (("y", siso.y), ("u", siso.u), ("r", siso.reference)):
            assert worst(ours[field][..., 0], theirs) <= 1e-12, field
        assert worst(ours["errors"], siso.errors) <= 1e-12


def test_block_matrices_siso_are_carima_matrices():
    rng = np.random.default_rng(2)
    for n, m in ((1, 1), (2, 2), (3, 1), (1, 4), (2, 5)):
        a, b = rng.normal(size=n), rng.normal(size=m)
        for Nt in range(1, 8):
            for x, y in zip(
                oracle.block_matrices(a[:, None, None], b[:, None, None], Nt), oracle.carima_matrices(a, b, Nt)
            ):
                assert np.array_equal(x, y)


@pytest.mark.parametrize(("ny", "nu", "n", "m"), [(2, 2, 2, 3), (2, 1, 3, 1), (1, 2, 1, 2), (3, 2, 2, 4)])
def test_block_matrices_hold_on_a_trajectory(ny, nu, n, m):
    """A0 dy_past + A1 dy_future = B0 v_past + B1 v_future on a trajectory that python-control simulates."""
    rng = np.random.default_rng(ny * 10 + nu)
    a, b = rng.normal(0, 0.3, (n, ny, ny)), rng.normal(size=(m, ny, nu))
    v = rng.normal(size=(40, nu))
    dy = control.forced_response(realise(a, b), T=np.arange(40), U=v.T, squeeze=False).outputs.T
    for Nt in (1, 3, 6):
        A0, A1, B0, B1 = oracle.block_matrices(a, b, Nt)
        assert np.array_equal(np.diag(A1), np.ones(Nt * ny)) and not np.any(np.triu(A1, 1))
        for t in (0, 2, 10, 25):
            past = [dy[tau] if tau >= 0 else np.zeros(ny) for tau in range(t - n + 1, t + 1)]
            vpast = [v[tau] if tau >= 0 else np.zeros(nu) for tau in range(t - m + 1, t)]
            lhs = A0 @ np.concatenate(past) + A1 @ dy[t + 1 : t + Nt + 1].reshape(-1)
            rhs = B0 @ np.concatenate(vpast or [np.zeros(0)]) + B1 @ v[t : t + Nt].reshape(-1)
            assert worst(lhs, rhs) <= 1e-12


@pytest.mark.parametrize(("ny", "nu"), [(2, 2), (2, 1), (1, 2), (3, 2)])
def test_route_realisation(ny, nu):
    """The combined state-space system, the per-channel transfer functions adj(A) B / det(A) and the spec's
    recursion give the same Markov blocks."""
    args, _ = make_case(ny + 3 * nu, ny, nu, delays=True)
    a, b = args[0], args[1]
    g = spec_markov(a, b, 25)
    assert worst(markov_blocks(realise(a, b), 25), g) <= 1e-12
    assert worst(markov_blocks(channel_tfs(a, b), 25), g) <= 1e-12


def test_wood_berry_blocks():
    a, b = wood_berry_blocks()
    assert a.shape == (2, 2, 2) and b.shape == (9, 2, 2)
    assert not a[:, 0, 1].any() and not a[:, 1, 0].any()  # row-common denominators: A diagonal
    p = {ji: np.exp(-1.0 / tau) for ji, (_, tau, _) in WOOD_BERRY.items()}
    for j in range(2):  # A_j = (1 - p_j0 q^-1)(1 - p_j1 q^-1)
        assert worst(a[:, j, j], [-(p[(j, 0)] + p[(j, 1)]), p[(j, 0)] * p[(j, 1)]]) <= 1e-15
    for (j, i), (_, _, delay) in WOOD_BERRY.items():  # channel (j, i) starts at q^-(1 + delay)
        assert not b[:delay, j, i].any() and b[delay, j, i] != 0
    assert not b[0, :, 0].any() and b[1, :, 0].any()  # input dead times: 1 and 3 samples
    assert not b[:3, :, 1].any() and b[3, :, 1].any()


def test_wood_berry_markov_blocks_are_the_channels_responses():
    """Each channel's Markov parameters are python-control's sampled responses of that channel: the
    impulse response of its ZOH discretisation, delayed, and the step response of the continuous
    K e^{-theta s} / (tau s + 1) at the sampling instants (ZOH is exact for steps), to 1e-12."""
    a, b = wood_berry_blocks()
    H = 60
    g = spec_markov(a, b, H)
    assert worst(markov_blocks(realise(a, b), H), g) <= 1e-12
    for (j, i), (gain, tau, delay) in WOOD_BERRY.items():
        sampled, d = wood_berry_channel(j, i)
        impulse = control.impulse_response(sampled, T=np.arange(H + 1), squeeze=False).outputs[0, 0]
        assert worst(g[:, j, i], np.r_[np.zeros(d), impulse][1 : H + 1]) <= 1e-12
        step = control.step_response(control.tf([gain], [tau, 1.0]), T=np.arange(H + 1.0), squeeze=False).outputs
        step = np.r_[np.zeros(d), step[0, 0]][: H + 1]  # the continuous step response at t - theta
        assert worst(np.r_[0.0, np.cumsum(g[:, j, i])], step) <= 1e-12
        assert abs(step[-1] - gain * (1 - np.exp(-(H - delay) / tau))) <= 1e-12 * abs(gain)


@pytest.mark.parametrize("reference", ["updating", "fixed"])
def test_wood_berry_oracle_equals_route(reference):
    """The column over 60-sample batches with critical points on both compositions."""
    a, b = wood_berry_blocks()
    points = [(np.array([20, 40, 60]), np.array([1.0, 0.5, 0.8])), (np.array([30, 60]), np.array([-0.5, 0.3]))]
    args = (a, b, points, 60, 12, 3, np.array([1.0, 1.0]), np.array([0.05, 0.05]))
    kw = dict(iterations=10, reference=reference)
    ours = oracle.run_blocks(*args, **kw)
    assert_same(run_route(*args, **kw), ours, 1e-9, "Wood-Berry")
    assert ours["errors"][-1] < 1e-2 * ours["errors"][0]  # it learns
