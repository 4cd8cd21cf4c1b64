"""A second route to multivariable IPILC, for tests/python/test_mimo_oracle.py, that shares no formula with
ipilc.oracle.run_blocks: no A0/A1/B0/B1, no A1^-1, no gain matrix K.

- The model A(q^-1) dy = B(q^-1) v is realised as a python-control state-space system in block observer form
  (state s_l(t) = sum_{i >= l} (-A_i dy(t+l-1-i) + B_i v(t+l-1-i)), l = 1..max(n, m)), and per channel as the
  SISO transfer functions of A^-1 B = adj(A) B / det(A) (channel_tfs), which the tests compare it with.
- The Markov blocks are python-control's impulse response of the combined system.
- The free response F + H at sample t is a simulation (python-control's initial_response) of the model from
  the state the measured past leaves, with every future increment zero.
- Each sample's moves V solve the least-squares problem ||[L_Q' G; L_S'] V - [L_Q' (R - F - H); 0]|| by
  numpy.linalg.lstsq, Q_t = L_Q L_Q' and S_t = L_S L_S' by Cholesky; the first nu rows (times gamma) are applied.
- The plant is its own observer-form system with the equation error w as a second input, stepped sample by
  sample; the initial reference, the updating reference and E_p are written again here, with loops.
"""

from __future__ import annotations

import control
import numpy as np


def _arrays(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.ndim == 3 and b.ndim == 3 and a.shape[1] == a.shape[2] == b.shape[1]
    return a, b


def _stacks(a, b):
    """-A_1..-A_p and B_1..B_p stacked as columns of blocks, p = max(n, m), zero blocks past n or m."""
    a, b = _arrays(a, b)
    n, ny, _ = a.shape
    m, _, nu = b.shape
    p = max(n, m)
    minus_a, bb = np.zeros((p * ny, ny)), np.zeros((p * ny, nu))
    for lag in range(p):
        if lag < n:
            minus_a[lag * ny : (lag + 1) * ny] = -a[lag]
        if lag < m:
            bb[lag * ny : (lag + 1) * ny] = b[lag]
    shift = np.eye(p * ny, k=ny)  # (Z s)_l = s_{l+1}
    first = np.eye(ny, p * ny)  # s_1
    return shift, minus_a, bb, first


def realise(a, b) -> control.StateSpace:
    """The combined system v -> dy (or u -> y from rest): block observer form, x(t+1) = (Z - A C) x + B v,
    dy = C x."""
    shift, minus_a, bb, first = _stacks(a, b)
    return control.ss(shift + minus_a @ first, bb, first, np.zeros((first.shape[0], bb.shape[1])), dt=1)


def predictor(a, b) -> control.StateSpace:
    """The same state driven by the measured increments: s(t+1) = Z s(t) - A dy(t) + B v(t), inputs [dy; v]."""
    shift, minus_a, bb, first = _stacks(a, b)
    return control.ss(
        shift, np.hstack([minus_a, bb]), first, np.zeros((first.shape[0], minus_a.shape[1] + bb.shape[1])), dt=1
    )


def plant_system(a, b) -> control.StateSpace:
    """The plant with its equation error: A y = B u + w, inputs [u; w], y = C x + w."""
    shift, minus_a, bb, first = _stacks(a, b)
    ny, nu = first.shape[0], bb.shape[1]
    return control.ss(
        shift + minus_a @ first, np.hstack([bb, minus_a]), first, np.hstack([np.zeros((ny, nu)), np.eye(ny)]), dt=1
    )


def _poly_det(P):
    """det of a square matrix of polynomials (coefficient arrays in ascending powers of q^-1), by Laplace."""
    k = len(P)
    if k == 1:
        return np.asarray(P[0][0], dtype=float)
    total = np.zeros(1)
    for c in range(k):
        minor = [[P[r][cc] for cc in range(k) if cc != c] for r in range(1, k)]
        term = np.convolve(P[0][c], _poly_det(minor)) * (-1.0) ** c
        total = _poly_add(total, term)
    return total


def _poly_add(p, q):
    out = np.zeros(max(len(p), len(q)))
    out[: len(p)] += p
    out[: len(q)] += q
    return out


def channel_tfs(a, b) -> list[list[control.TransferFunction]]:
    """Channel (j, i) of A^-1 B as a SISO python-control transfer function: (adj(A) B)_ji / det(A)."""
    a, b = _arrays(a, b)
    n, ny, _ = a.shape
    m, _, nu = b.shape
    A = [[np.r_[float(r == c), a[:, r, c]] for c in range(ny)] for r in range(ny)]  # A_rc(q^-1)
    B = [[np.r_[0.0, b[:, r, c]] for c in range(nu)] for r in range(ny)]
    det = _poly_det(A)
    adj = [[None] * ny for _ in range(ny)]
    for r in range(ny):
        for c in range(ny):
            minor = [[A[rr][cc] for cc in range(ny) if cc != c] for rr in range(ny) if rr != r]
            cof = _poly_det(minor) if ny > 1 else np.ones(1)
            adj[c][r] = cof * (-1.0) ** (r + c)
    out = []
    for j in range(ny):
        row = []
        for i in range(nu):
            num = np.zeros(1)
            for k in range(ny):
                num = _poly_add(num, np.convolve(adj[j][k], B[k][i]))
            size = max(len(num), len(det))  # q^-1 ascending, padded alike = z descending
            row.append(control.tf(np.r_[num, np.zeros(size - len(num))], np.r_[det, np.zeros(size - len(det))], dt=1))
        out.append(row)
    return out


def markov_blocks(system, H: int) -> np.ndarray:
    """g_1..g_H (H, ny, nu) of a system (or a ny x nu list of SISO systems) from python-control's impulse response."""
    T = np.arange(H + 1)
    if isinstance(system, list):
        g = np.zeros((H, len(system), len(system[0])))
        for j, row in enumerate(system):
            for i, tf in enumerate(row):
                g[:, j, i] = control.impulse_response(tf, T=T, squeeze=False).outputs[0, 0, 1:]
        return g
    out = control.impulse_response(system, T=T, squeeze=False).outputs  # (ny, nu, H+1)
    return np.moveaxis(out[:, :, 1:], -1, 0)


def _reference(points, T, ny, mode, start):
    """r(.,1): per output, half-cosine (or linear) blends between (0, start_j) and the points, held after the
    last one, targets pinned; constant start_j without points."""
    start = np.broadcast_to(np.asarray(start, dtype=float), (ny,))
    if not isinstance(mode, str):
        r = np.array(mode, dtype=float).reshape(T + 1, ny)
    else:
        r = np.zeros((T + 1, ny))
        for j, (times, values) in enumerate(points):
            knots = [(0, start[j])] + list(zip(np.asarray(times, int).tolist(), np.asarray(values, float).tolist()))
            for t in range(T + 1):
                if mode == "zero" or len(knots) == 1:
                    r[t, j] = start[j]
                    continue
                if t >= knots[-1][0]:
                    r[t, j] = knots[-1][1]
                    continue
                s = next(s for s in range(1, len(knots)) if knots[s - 1][0] <= t < knots[s][0])
                (t0, y0), (t1, y1) = knots[s - 1], knots[s]
                x = (t - t0) / (t1 - t0)
                blend = x if mode == "linear" else 0.5 - 0.5 * np.cos(np.pi * x)
                r[t, j] = y0 + (y1 - y0) * blend
    for j, (times, values) in enumerate(points):
        for t, value in zip(np.asarray(times, int), np.asarray(values, float)):
            r[t, j] = value
    return r


def _weight(W, H, size):
    W = np.asarray(W, dtype=float)
    if W.ndim == 0:
        return float(W) * np.eye(H * size)
    if W.ndim == 1:
        return np.diag(np.concatenate([W] * H))
    return W


def run_route(
    a,
    b,
    points,
    T: int,
    N: int,
    M: int,
    Q,
    S,
    *,
    iterations: int,
    gamma: float = 1.0,
    lambda0=-0.8,
    reference: str = "updating",
    initial_reference=None,
    plant=None,
    disturbance=None,
    initial_batch=None,
) -> dict:
    """As ipilc.oracle.run_blocks (same arguments, same dict), by the route of this module's docstring."""
    a, b = _arrays(a, b)
    ny, nu = b.shape[1], b.shape[2]
    K = iterations
    Q, S = _weight(Q, N, ny), _weight(S, M, nu)
    model, pred = realise(a, b), predictor(a, b)
    g = markov_blocks(model, N)
    plant_ss = plant_system(*(plant if plant is not None else (a, b)))
    Ap, Bp, Cp, Dp = (np.asarray(x) for x in (plant_ss.A, plant_ss.B, plant_ss.C, plant_ss.D))
    Zs, Bs = np.asarray(pred.A), np.asarray(pred.B)
    lam = np.zeros(ny) if reference == "fixed" else np.broadcast_to(np.asarray(lambda0, dtype=float), (ny,))
    if initial_batch is None:
        y_prev, u_prev = np.zeros((T + 1, ny)), np.zeros((T, nu))
    else:
        u_prev = np.array(initial_batch[0], dtype=float).reshape(T, nu)
        y_prev = np.array(initial_batch[1], dtype=float).reshape(T + 1, ny)
    r = _reference(points, T, ny, "smooth" if initial_reference is None else initial_reference, y_prev[0])
    Y, U, R = np.zeros((K, T + 1, ny)), np.zeros((K, T, nu)), np.zeros((K, T + 1, ny))
    for k in range(K):
        w = np.zeros((T + 1, ny)) if disturbance is None else np.asarray(disturbance, dtype=float)[k]
        x = np.zeros(Ap.shape[0])  # the plant, from rest
        s = np.zeros(Zs.shape[0])  # the predictor, from rest
        y, u = np.zeros((T + 1, ny)), np.zeros((T, nu))
        for t in range(T + 1):
            y[t] = Cp @ x + Dp @ np.r_[np.zeros(nu), w[t]]  # u(t) does not reach y(t)
            if t == T:
                break
            dy = y[t] - y_prev[t]
            Nt = min(N, T - t)
            Mt = min(M, Nt)
            free_state = Zs @ s + Bs @ np.r_[dy, np.zeros(nu)]  # the past's state at t+1, v(t) = 0
            sim = control.initial_response(model, T=np.arange(Nt + 1), X0=free_state, squeeze=False)
            F = sim.outputs[:, :Nt].T  # (Nt, ny): dy(t+1..t+Nt) with every future increment zero
            e = (r[t + 1 : t + Nt + 1] - y_prev[t + 1 : t + Nt + 1] - F).reshape(-1)
            G = np.zeros((Nt * ny, Mt * nu))
            for row in range(Nt):
                for col in range(min(row + 1, Mt)):
                    G[row * ny : (row + 1) * ny, col * nu : (col + 1) * nu] = g[row - col]
            LQ = np.linalg.cholesky(Q[: Nt * ny, : Nt * ny])
            LS = np.linalg.cholesky(S[: Mt * nu, : Mt * nu])
            V = np.linalg.lstsq(np.vstack([LQ.T @ G, LS.T]), np.r_[LQ.T @ e, np.zeros(Mt * nu)], rcond=None)[0]
            vt = gamma * V[:nu]
            u[t] = u_prev[t] + vt
            s = Zs @ s + Bs @ np.r_[dy, vt]
            x = Ap @ x + Bp @ np.r_[u[t], w[t]]
        Y[k], U[k], R[k] = y, u, r
        r = r.copy()
        for j, (times, _) in enumerate(points):
            critical = set(np.asarray(times, int).tolist())
            for t in range(1, T + 1):
                if t not in critical:
                    r[t, j] = r[t, j] + lam[j] * (r[t, j] - y[t, j])
        y_prev, u_prev = y, u
    errors = np.zeros(K)
    for k in range(K):
        for j, (times, values) in enumerate(points):
            for t, value in zip(np.asarray(times, int), np.asarray(values, float)):
                errors[k] += (value - Y[k, t, j]) ** 2
    return dict(y=Y, u=U, r=R, errors=errors, next_reference=r)


# The Wood-Berry column (Wood & Berry 1973), minutes: (gain, time constant, dead time) of G_ji, y1 top and
# y2 bottom composition, u1 reflux and u2 steam.
WOOD_BERRY = {(0, 0): (12.8, 16.7, 1), (0, 1): (-18.9, 21.0, 3), (1, 0): (6.6, 10.9, 7), (1, 1): (-19.4, 14.4, 3)}


def wood_berry_channel(j: int, i: int, dt: float = 1.0):
    """Channel (j, i) sampled: python-control's ZOH c2d of K/(tau s + 1), and the dead time in samples."""
    gain, tau, delay = WOOD_BERRY[(j, i)]
    return control.c2d(control.tf([gain], [tau, 1.0]), dt, "zoh"), int(round(delay / dt))


def _q_polys(tf, delay):
    """num(q^-1), den(q^-1) of a SISO discrete tf (ascending powers of q^-1), times q^-delay."""
    num = np.trim_zeros(np.asarray(tf.num[0][0], dtype=float), "f")
    den = np.asarray(tf.den[0][0], dtype=float)
    lead = den[0]
    num_q = np.r_[np.zeros(len(den) - len(num) + delay), num] / lead
    return num_q, den / lead


def wood_berry_blocks(dt: float = 1.0):
    """(a, b) of Wood-Berry over each row's common denominator: a (2, 2, 2) diagonal, A_j = product of row j's
    channel denominators; b (m, 2, 2), B_ji = numerator of channel (j, i) times the other channel's denominator."""
    polys = {ji: _q_polys(*wood_berry_channel(*ji, dt=dt)) for ji in WOOD_BERRY}
    rows_a, rows_b = [], []
    for j in range(2):
        den = np.convolve(polys[(j, 0)][1], polys[(j, 1)][1])
        rows_a.append(den)
        rows_b.append([np.convolve(polys[(j, i)][0], polys[(j, 1 - i)][1]) for i in range(2)])
    n = max(len(d) for d in rows_a) - 1
    m = max(len(p) for row in rows_b for p in row) - 1
    a, b = np.zeros((n, 2, 2)), np.zeros((m, 2, 2))
    for j in range(2):
        a[: len(rows_a[j]) - 1, j, j] = rows_a[j][1:]
        for i in range(2):
            assert rows_b[j][i][0] == 0.0  # strictly proper
            b[: len(rows_b[j][i]) - 1, j, i] = rows_b[j][i][1:]
    return a, b
