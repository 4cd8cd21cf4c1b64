"""firmware_sim (C++ alone) against the Python package: the paper's four named cases and flag
cases, double to 1e-9 and float to float accuracy; eq. (27); sensor faults; the command line.

The binary comes from IPILC_FIRMWARE_SIM (set by tests/run.sh); without it these tests fail under
CI (CI=true) and are skipped otherwise.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from wood_berry_box import wood_berry_bounds

import ipilc

ROOT = Path(__file__).resolve().parents[2]
NAMED = ("unstable", "stable", "stable-fixed", "stable-disturbed")
# A case that is none of the paper's: third-order A, first-order B (m = 1), other horizons and weights.
FLAG_CASE = dict(
    a=[-1.2, 0.5, -0.1], b=[0.8], times=[5, 20, 45], values=[1.0, -2.0, 3.0], T=50, N=5, M=2, Q=2.0, S=0.5, lambda0=-0.5
)
FLAG_ARGS = [
    "--a",
    "-1.2,0.5,-0.1",
    "--b",
    "0.8",
    "--points",
    "5:1,20:-2,45:3",
    "--T",
    "50",
    "--N",
    "5",
    "--M",
    "2",
    "--Q",
    "2",
    "--S",
    "0.5",
    "--lambda0",
    "-0.5",
]
EPS32 = float(np.finfo(np.float32).eps)
# Float accuracy, in units of eps32 times the signal's scale. The float run is the double run with a
# rounding error at every operation; IPILC closes the loop on every measured y and its learning is
# a contraction over the iterations, so those errors grow neither along the batch (even for the
# unstable case, whose open-loop poles |z| = sqrt(2) would amplify them 2^50-fold over T = 100) nor
# over the iterations. Measured over 60 iterations: at most 6 eps32 max|y| in y and r, and at most
# 5 eps32 (max|y| + max|u|) in u (u is made of output-scale terms r - y, eq. 23). 32 leaves a margin
# of 5; a real float defect (a lost update, a wrong cast) is off by orders of magnitude. E_p has no
# relative float accuracy once it converges (double reaches 1e-23, float stops near (eps32 |y|)^2),
# so sqrt(E_p) is compared absolutely: by the triangle inequality
# |sqrt(E_f) - sqrt(E_d)| <= ||y_f(t_i) - y_d(t_i)||_2 <= sqrt(s) max|y_f - y_d|.
ULPS = 32


class Run:
    """One firmware_sim run: E_p per iteration, stderr, and the CSV as (K, T+1) arrays."""

    def __init__(self, exe: str, args: list[str], tmp_path: Path, tag: str):
        csv = tmp_path / f"{tag}.csv"
        p = subprocess.run([exe, *args, "--csv", str(csv)], capture_output=True, text=True, timeout=60)
        assert p.returncode == 0, p.stderr
        self.stderr = p.stderr
        lines = p.stdout.splitlines()
        k = np.array([int(line.split()[0]) for line in lines])
        assert np.array_equal(k, np.arange(1, k.size + 1))
        assert all(len(line.split()) == 2 for line in lines)
        self.errors = np.array([float(line.split()[1]) for line in lines])
        with open(csv) as f:
            assert f.readline().strip() == "k,t,y,u,r,w"
        data = np.loadtxt(csv, delimiter=",", skiprows=1)
        K = self.errors.size
        T = int(data[:, 1].max())
        assert data.shape == (K * (T + 1), 6)
        assert np.array_equal(data[:, 0], np.repeat(np.arange(1, K + 1), T + 1))
        assert np.array_equal(data[:, 1], np.tile(np.arange(T + 1), K))
        cols = {name: data[:, i].reshape(K, T + 1) for i, name in enumerate("ktyurw")}
        assert np.all(np.isnan(cols["u"][:, T]))  # u(T) does not exist (conventions §1)
        self.y, self.u, self.r, self.w = cols["y"], cols["u"][:, :T], cols["r"], cols["w"]


def python_named(name: str, K: int, w=None, initial="smooth", dtype=np.float64) -> ipilc.Result:
    pc = ipilc.paper_case("unstable" if name == "unstable" else "stable")
    return ipilc.IPILC(pc.model, **pc.tuning).run(
        pc.task,
        iterations=K,
        reference="fixed" if name == "stable-fixed" else "updating",
        lambda0=pc.lambda0,
        initial_reference=initial,
        disturbance=w,
        dtype=dtype,
    )


def python_flag(K: int, reference="updating", initial="smooth", dtype=np.float64) -> ipilc.Result:
    c = FLAG_CASE
    task = ipilc.PointToPoint(c["times"], c["values"], c["T"])
    ctl = ipilc.IPILC(ipilc.Carima(c["a"], c["b"]), N=c["N"], M=c["M"], Q=c["Q"], S=c["S"])
    return ctl.run(
        task,
        iterations=K,
        reference=reference,
        initial_reference=initial,
        dtype=dtype,
        **({"lambda0": c["lambda0"]} if reference == "updating" else {}),
    )


def assert_close(x, y, tol):
    """|x - y| <= tol * max(1, |y|) elementwise."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    assert np.array_equal(np.isnan(x), np.isnan(y))
    bad = np.abs(x - y) > tol * np.maximum(1.0, np.abs(y))
    assert not bad.any(), f"{bad.sum()} entries differ, worst {np.max(np.abs(x - y) / np.maximum(1, np.abs(y)))}"


def assert_agree_double(run: Run, res: ipilc.Result):
    for ours, theirs in ((run.errors, res.errors), (run.y, res.y), (run.u, res.u), (run.r, res.reference)):
        assert ours.shape == theirs.shape
        assert_close(ours, theirs, 1e-9)


def assert_float_accuracy(run: Run, res: ipilc.Result, s: int):
    """A float run against the double one (module comment: ULPS)."""
    y_scale = max(1.0, np.abs(res.y).max())
    assert np.abs(run.y - res.y).max() <= ULPS * EPS32 * y_scale
    assert np.abs(run.r - res.reference).max() <= ULPS * EPS32 * y_scale
    # u is formed from output-scale differences r - y (eq. 23): its rounding scales with y as well.
    assert np.abs(run.u - res.u).max() <= ULPS * EPS32 * (y_scale + np.abs(res.u).max())
    assert np.abs(np.sqrt(run.errors) - np.sqrt(res.errors)).max() <= np.sqrt(s) * ULPS * EPS32 * y_scale


@pytest.mark.parametrize("name", NAMED)
def test_named_cases_agree_with_python_in_double(fwsim, tmp_path, name):
    run = Run(fwsim, ["--case", name, "--iterations", "30"], tmp_path, name)
    res = python_named(name, 30, w=run.w if name == "stable-disturbed" else None)
    assert_agree_double(run, res)
    if name != "stable-disturbed":
        assert not run.w.any()
    if name == "stable-disturbed":  # eq. (27) changes every batch (peak ~0.1-0.9): bounded, not learnt
        assert np.all(run.errors < 1.0) and np.abs(run.w).max() > 0.05
    else:  # converges (section 4)
        assert run.errors[-1] < 1e-6 * run.errors[0]


@pytest.mark.parametrize("name,initial", [("unstable", "linear"), ("stable", "zero"), ("stable-fixed", "linear")])
def test_initial_reference_flag(fwsim, tmp_path, name, initial):
    run = Run(fwsim, ["--case", name, "--iterations", "20", "--initial-reference", initial], tmp_path, name)
    assert_agree_double(run, python_named(name, 20, initial=initial))
    assert not np.allclose(run.r[0], python_named(name, 1).reference[0])  # not the smooth default


@pytest.mark.parametrize("reference", ["updating", "fixed"])
def test_flag_case_agrees_with_python_in_double(fwsim, tmp_path, reference):
    flags = FLAG_ARGS if reference == "updating" else FLAG_ARGS[:-2]  # the fixed reference takes no lambda0
    args = [*flags, "--reference", reference, "--initial-reference", "linear", "--iterations", "25"]
    run = Run(fwsim, args, tmp_path, reference)
    assert_agree_double(run, python_flag(25, reference, "linear"))
    assert run.errors[-1] < 1e-3 * run.errors[0]


def test_flag_case_of_the_paper_equals_the_named_case(fwsim, tmp_path):
    """The dynamic-size path from flags and the fixed-size <2,2,4,3> path from detail/paper_cases.hpp."""
    flags = [
        "--a",
        "-1.5,0.7",
        "--b",
        "1,0.5",
        "--points",
        "32:6,40:8,65:-5,92:9",
        "--T",
        "100",
        "--N",
        "4",
        "--M",
        "3",
        "--Q",
        "5",
        "--S",
        "1",
        "--lambda0",
        "-0.8",
        "--reference",
        "updating",
        "--initial-reference",
        "smooth",
        "--iterations",
        "30",
    ]
    pc = ipilc.paper_case("stable")
    assert pc.model.a.tolist() == [-1.5, 0.7] and pc.task.times.tolist() == [32, 40, 65, 92]
    dynamic = Run(fwsim, flags, tmp_path, "dynamic")
    fixed = Run(fwsim, ["--case", "stable"], tmp_path, "fixed")
    assert_close(dynamic.errors, fixed.errors, 1e-12)
    assert_close(dynamic.u, fixed.u, 1e-12)


@pytest.mark.parametrize("name", NAMED)
def test_float_agrees_to_float_accuracy(fwsim, tmp_path, name):
    K = 60
    run = Run(fwsim, ["--case", name, "--iterations", str(K), "--float"], tmp_path, name)
    w = None
    if name == "stable-disturbed":  # the double run sees the double disturbance
        w = Run(fwsim, ["--case", name, "--iterations", str(K)], tmp_path, "double").w
        assert np.abs(run.w - w).max() <= EPS32 * np.abs(w).max()  # float's w is the rounded double one
    res = python_named(name, K, w=w)
    assert_float_accuracy(run, res, s=4)
    # float is not double: the runs differ, by rounding
    assert np.abs(run.y - res.y).max() > 0


def test_flag_case_float_agrees_to_float_accuracy(fwsim, tmp_path):
    run = Run(fwsim, [*FLAG_ARGS, "--iterations", "40", "--float"], tmp_path, "flag")
    assert_float_accuracy(run, python_flag(40), s=len(FLAG_CASE["times"]))


def test_eq27_disturbance(fwsim, tmp_path):
    """w(t,k) = 3e12 sin(ceil(8 rand(k)) pi t): one draw j in 1..8 per iteration, reproducible by seed."""
    K = 40
    run = Run(fwsim, ["--case", "stable-disturbed", "--iterations", str(K)], tmp_path, "seed1")
    t = np.arange(run.w.shape[1])
    candidates = np.array([3e12 * np.sin(j * np.pi * t) for j in range(1, 9)])  # (8, T+1)
    draws = []
    for row in run.w:
        match = [j for j in range(8) if np.allclose(row, candidates[j], rtol=1e-9, atol=0)]
        assert len(match) == 1
        draws.append(match[0] + 1)
    assert len(set(draws)) >= 5  # 40 uniform draws from 1..8 give at least 5 values (P(fewer) < 1e-7)
    assert 0.05 < np.abs(run.w).max() < 1.0  # rounding noise times 3e12 (conventions §7)
    again = Run(fwsim, ["--case", "stable-disturbed", "--iterations", str(K), "--seed", "1"], tmp_path, "again")
    assert np.array_equal(again.w, run.w)
    other = Run(fwsim, ["--case", "stable-disturbed", "--iterations", str(K), "--seed", "7"], tmp_path, "seed7")
    assert not np.array_equal(other.w, run.w)
    assert_agree_double(other, python_named("stable-disturbed", K, w=other.w))


@pytest.mark.parametrize(
    "name,samples,value", [("stable", [5, 33, 40], "nan"), ("unstable", [0, 10, 19, 50, 100], "inf")]
)
def test_sensor_faults(fwsim, tmp_path, name, samples, value):
    """Non-finite measurements in batch 3: finite inputs, counted, E_p NaN, then converging as before."""
    K, kf = 30, 3
    args = [
        "--case",
        name,
        "--iterations",
        str(K),
        "--fault-samples",
        ",".join(map(str, samples)),
        "--fault-iteration",
        str(kf),
        "--fault-value",
        value,
    ]
    run = Run(fwsim, args, tmp_path, "fault")
    clean = Run(fwsim, ["--case", name, "--iterations", str(K)], tmp_path, "clean")
    assert np.all(np.isfinite(run.u))
    assert re.findall(r"iteration (\d+): (\d+) fault", run.stderr) == [(str(kf), str(len(samples)))]
    assert "fault" not in clean.stderr
    assert np.isnan(run.errors[kf - 1])  # a critical output was lost
    assert np.isfinite(np.delete(run.errors, kf - 1)).all()
    # The controller kept y(t, k-1) at the failed samples (conventions: dy = 0 there).
    assert np.array_equal(run.y[kf - 1, samples], run.y[kf - 2, samples])
    np.testing.assert_array_equal(run.errors[: kf - 1], clean.errors[: kf - 1])
    # Converging as before: same E_p within a factor 10 from two batches after the fault on, and
    # the same six-plus decades of decrease by the end.
    ratio = run.errors[kf + 1 :] / clean.errors[kf + 1 :]
    assert np.all((ratio > 0.1) & (ratio < 10)), ratio
    assert run.errors[-1] < 1e-6 * run.errors[0]
    # And the same numbers as the Python package's per-sample controller fed the same faults.
    assert_close(run.errors[kf:], online_with_faults(name, K, samples, kf, float(value))[kf:], 1e-9)


def online_with_faults(name, K, samples, kf, value):
    pc = ipilc.paper_case(name)
    ctl = ipilc.IPILC(pc.model, **pc.tuning).online(pc.task, lambda0=pc.lambda0)
    a, b, T = pc.model.a, pc.model.b, pc.task.T
    errors = np.empty(K)
    for k in range(1, K + 1):
        ctl.begin_batch()
        y, u = np.zeros(T + 1), np.zeros(T)
        for t in range(T + 1):  # the plant recursion (conventions §1)
            y[t] = sum(b[j] * u[t - 1 - j] for j in range(b.size) if t - 1 - j >= 0) - sum(
                a[i] * y[t - 1 - i] for i in range(a.size) if t - 1 - i >= 0
            )
            meas = value if (k == kf and t in samples) else y[t]
            if t < T:
                u[t] = ctl.step(meas)
            else:
                errors[k - 1] = ctl.end_batch(meas)
    return errors


@pytest.mark.parametrize(
    "args,message",
    [
        (["--bogus"], "unknown flag '--bogus'"),
        ([], "give --case"),
        (["--case", "nope"], "--case: expected unstable, stable"),
        (["--case", "stable", "--iterations", "0"], "--iterations"),
        (["--case", "stable", "--iterations"], "--iterations needs a value"),
        (["--case", "stable", "--T", "50"], "--case takes no case flags"),
        (["--case", "stable", "--float", "--float"], "--float given twice"),
        (["--case", "stable", "--initial-reference", "cubic"], "--initial-reference"),
        (["--case", "stable", "--fault-samples", "5"], "go together"),
        (["--case", "stable", "--fault-samples", "101", "--fault-iteration", "1"], "0..T"),
        (["--case", "stable", "--seed", "-3"], "--seed"),
        (["--case", "stable", "--abort-at", "5"], "--abort-at: expected K:T"),
        (["--case", "stable", "--abort-at", "0:3"], "--abort-at: expected K:T"),
        (["--case", "stable", "--abort-at", "3:-1"], "--abort-at: expected K:T"),
        (["--case", "stable", "--abort-at", "31:3"], "--abort-at: the iteration must lie in 1..iterations"),
        (["--case", "stable", "--abort-at", "3:101"], "--abort-at: the sample count must lie in 0..T"),
        (["--case", "stable", "--gamma", "0.5"], "--case takes no case flags"),
        ([*FLAG_ARGS, "--gamma", "1.5"], "the learning gain gamma must lie in (0, 1]"),
        ([*FLAG_ARGS[:-2], "--lambda0", "0.5"], "lambda0 must lie in (-2, 0) with the updating reference"),
        ([*FLAG_ARGS[:-2], "--lambda0", "nan"], "lambda0 must lie in (-2, 0)"),
        ([*FLAG_ARGS[:-2], "--lambda0", "-0.5x"], "--lambda0: expected a number, got '-0.5x'"),
        (["--a", "1,x", "--b", "1", "--points", "3:1", "--T", "5"], "--a"),
        (["--a", "0.5", "--b", "0,0", "--points", "3:1", "--T", "5"], "b must not be all zero"),
        (["--a", "0.5", "--b", "1", "--points", "3:1,2:1", "--T", "5"], "strictly increasing"),
        (["--a", "0.5", "--b", "1", "--points", "9:1", "--T", "5"], "strictly increasing integers inside 1..T"),
        (["--a", "0.5", "--b", "1", "--points", "3:1", "--T", "5", "--N", "2", "--M", "3"], "1 <= M <= N"),
        (
            ["--a", "0.5", "--b", "1", "--points", "3:1", "--T", "5", "--Q", "-1"],
            "Q must be symmetric positive definite",
        ),
        (
            ["--a", "0.5", "--b", "1", "--points", "3:1", "--T", "5", "--Q", "1e999"],
            "Q must be symmetric positive definite",
        ),
        (
            [
                "--a",
                "0.5",
                "--b",
                "1",
                "--points",
                "3:1",
                "--T",
                "1000",
                "--iterations",
                "1000000",
                "--csv",
                "/dev/null",
            ],
            "must not exceed 2e8 samples",
        ),
        (
            ["--a", "0.5", "--b", "1", "--points", "3:1", "--T", "10000000", "--iterations", "1000"],
            "must not exceed 2e9 samples",
        ),
    ],
)
def test_bad_flag_or_value_exits_2_with_usage(fwsim, args, message):
    p = subprocess.run([fwsim, *args], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stdout == ""
    first, usage = p.stderr.split("\n", 1)
    assert message in first  # the line that says what is wrong, not the usage below it
    assert usage.startswith("usage: firmware_sim --case")


def test_help(fwsim):
    p = subprocess.run([fwsim, "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.startswith("usage: firmware_sim")


def test_stable_float_output_format(fwsim):
    """The format issue 6 compares against: 'k E_p', %.17g, one line per iteration, nothing else."""
    p = subprocess.run([fwsim, "--case", "stable", "--float"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stderr == ""
    lines = p.stdout.splitlines()
    assert len(lines) == 30
    for k, line in enumerate(lines, 1):
        ks, e = line.split(" ")
        assert ks == str(k)
        assert float(np.float32(float(e))) == float(e)  # a float's value, printed exactly
        assert e == f"{float(e):.17g}"


def code_of(path: Path) -> str:
    """The C++ text without comments and string literals."""
    text = path.read_text()
    text = re.sub(r"//[^\n]*|/\*.*?\*/", "", text, flags=re.S)
    return re.sub(r'"(\\.|[^"\\])*"', '""', text)


def test_core_headers_have_no_vector_iostream_or_exceptions():
    """Embedded discipline of cpp/include (the -fno-exceptions build of firmware_sim/embedded_check.cpp
    checks exceptions again, by the compiler)."""
    headers = sorted((ROOT / "cpp" / "include").rglob("*.hpp"))
    assert len(headers) >= 9
    banned = re.compile(
        r"std::vector|std::string|#include\s*<(vector|string|iostream|sstream|fstream|stdexcept|"
        r"exception|memory)>|\bthrow\b|\btry\b|\bcatch\b|\bnew\b|\bdelete\b|\bmalloc\b|std::cout|printf"
    )
    found = {h.name: banned.findall(code_of(h)) for h in headers}
    assert not any(found.values()), found
    assert banned.search("  std::vector<double> v; throw 1;")  # the pattern does catch them


@pytest.mark.parametrize("name", ["unstable", "stable-disturbed"])
def test_named_case_against_the_numpy_oracle(fwsim, tmp_path, name):
    # IPILC.run takes the same fixed-size C++ path as firmware_sim for the paper's sizes; the oracle
    # (NumPy, eqs. 14-23 as matrices) shares no code with either.
    from agree import assert_agree

    from ipilc import oracle

    run = Run(fwsim, ["--case", name, "--iterations", "12"], tmp_path, name)
    pc = ipilc.paper_case("unstable" if name == "unstable" else "stable")
    ref = oracle.IPILC(pc.model, **pc.tuning).run(pc.task, 12, disturbance=run.w if name != "unstable" else None)
    for field in ("y", "u", "reference"):
        assert_agree(getattr(run, "r" if field == "reference" else field), getattr(ref, field), 1e-9, field)
    # sqrt(E_p) is an output error in output units: relatively to 1e-9, down to the outputs'
    # rounding (|y| <= 12, about 1e-14 absolute, well below 1e-12).
    np.testing.assert_allclose(np.sqrt(run.errors), np.sqrt(ref.errors), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("at", ["1:0", "5:0", "5:37", "5:100", "12:99"])
@pytest.mark.parametrize("name", ["stable", "stable-disturbed"])
def test_an_aborted_batch_is_undone(fwsim, tmp_path, name, at):
    """--abort-at K:T: batch K stops after T steps, abort_batch() undoes it, it runs again; the
    output equals the run without the abort, bit for bit (%.17g)."""
    plain = Run(fwsim, ["--case", name, "--iterations", "12"], tmp_path, "plain")
    aborted = Run(fwsim, ["--case", name, "--iterations", "12", "--abort-at", at], tmp_path, "aborted")
    for what in ("errors", "y", "u", "r"):
        np.testing.assert_array_equal(getattr(aborted, what), getattr(plain, what), err_msg=what)
    k, t = at.split(":")
    assert f"iteration {k}: aborted after {t} step(s), undone, run again" in aborted.stderr


@pytest.mark.parametrize("gamma", ["0.5", "0.2"])
def test_gamma_flag_agrees_with_python(fwsim, tmp_path, gamma):
    run = Run(fwsim, [*FLAG_ARGS, "--gamma", gamma, "--iterations", "20"], tmp_path, "gamma")
    c = FLAG_CASE
    ctl = ipilc.IPILC(ipilc.Carima(c["a"], c["b"]), N=c["N"], M=c["M"], Q=c["Q"], S=c["S"], gamma=float(gamma))
    res = ctl.run(ipilc.PointToPoint(c["times"], c["values"], c["T"]), 20, lambda0=c["lambda0"])
    assert_agree_double(run, res)
    assert not np.allclose(run.u, python_flag(20).u)  # gamma changed something


# ---- Actuator limits (--u-min --u-max --du-max --v-max: the QpLimiter instantiation) -------------------
# Limits that bind. Paper case 2: its unconstrained peak |u| is 1.2708 (30 iterations), its peak rate
# |u(t) - u(t-1)| 0.415 and its peak increment |u(t,k) - u(t,k-1)| 0.033; the flag case: 0.828, 0.246
# and 0.084. None of these runs relaxes a bound (Result.relaxed all zero); BOUNDED_RELAXED does.
BOUNDED = {
    "stable": (["--case", "stable"], dict(u_min=-0.76, u_max=0.76, du_max=0.25, v_max=0.1)),
    "stable-rate": (["--case", "stable"], dict(u_min=-0.76, u_max=0.76, du_max=0.25)),
    "flag": (FLAG_ARGS, dict(u_min=-0.6, u_max=0.6, du_max=0.15, v_max=0.05)),
    "flag-increment": (FLAG_ARGS, dict(u_min=-0.7, u_max=0.7, v_max=0.05)),
}
# From u(., 0) = 0, u >= 0.2 is out of reach of v_max = 0.1 (and at t = 0 of du_max = 0.3 from rest):
# every sample of the first batch relaxes v_max.
BOUNDED_RELAXED = (["--case", "stable"], dict(u_min=0.2, u_max=2.0, du_max=0.3, v_max=0.1))


def bound_flags(bounds: dict) -> list[str]:
    return [a for name, v in bounds.items() for a in (f"--{name.replace('_', '-')}", repr(v))]


def python_bounded(args: list[str], bounds: dict, K: int, dtype=np.float64, **kw) -> ipilc.Result:
    constraints = ipilc.Constraints(**bounds)
    if args[:1] == ["--case"]:
        pc = ipilc.paper_case(args[1])
        ctl = ipilc.IPILC(pc.model, **pc.tuning, constraints=constraints)
        return ctl.run(pc.task, iterations=K, lambda0=pc.lambda0, dtype=dtype, **kw)
    c = FLAG_CASE
    ctl = ipilc.IPILC(ipilc.Carima(c["a"], c["b"]), N=c["N"], M=c["M"], Q=c["Q"], S=c["S"], constraints=constraints)
    task = ipilc.PointToPoint(c["times"], c["values"], c["T"])
    return ctl.run(task, iterations=K, lambda0=c["lambda0"], dtype=dtype, **kw)


def stalled_of(stderr: str) -> int | None:
    """The iteration firmware_sim's stderr names as the first stalled one (the core's supervisor)."""
    found = re.findall(r"iteration (\d+): the learning has stalled", stderr)
    return int(found[0]) if found else None


def relaxed_of(stderr: str, K: int) -> np.ndarray:
    """The per-iteration relaxed-sample counts of firmware_sim's stderr lines (0 where none)."""
    counts = np.zeros(K, dtype=int)
    for k, n in re.findall(r"iteration (\d+): (\d+) sample\(s\) with relaxed bounds", stderr):
        counts[int(k) - 1] = int(n)
    return counts


def assert_within_bounds(u: np.ndarray, bounds: dict, dtype=np.float64, increment=True):
    """The applied inputs of the CSV (K x T) against the limits as the run holds them (rounded to
    dtype): the amplitude exactly (it is never relaxed, and the applied input is clamped into it),
    the rate (u(-1,k) = 0) and the increment (u(t,0) = 0) up to the QP's rounding allowance, a few
    ulps of the terms."""
    eps = float(np.finfo(dtype).eps)
    b = {name: float(dtype(v)) for name, v in bounds.items()}
    assert np.all(np.isfinite(u))
    assert u.min() >= b.get("u_min", -np.inf) and u.max() <= b.get("u_max", np.inf)
    scale = 16 * eps * np.abs(u).max()
    if "du_max" in b:
        assert np.abs(np.diff(u, axis=1, prepend=0.0)).max() <= b["du_max"] * (1 + 16 * eps) + scale
    if "v_max" in b and increment:
        assert np.abs(np.diff(u, axis=0, prepend=0.0)).max() <= b["v_max"] * (1 + 16 * eps) + scale


@pytest.mark.parametrize("case", BOUNDED)
def test_bounded_case_agrees_with_python_in_double(fwsim, tmp_path, case):
    """Named cases take the fixed-size QpLimiter <2,2,4,3> path, flag cases the dynamic one; E_p to
    1e-12 against ipilc.IPILC(..., constraints=...), the signals to 1e-9, the limits kept."""
    args, bounds = BOUNDED[case]
    K = 30
    run = Run(fwsim, [*args, *bound_flags(bounds), "--iterations", str(K)], tmp_path, case)
    res = python_bounded(args, bounds, K)
    assert_close(run.errors, res.errors, 1e-12)
    assert_agree_double(run, res)
    assert not res.relaxed.any() and "relaxed" not in run.stderr
    assert_within_bounds(run.u, bounds)
    # The limits bind: the unconstrained run breaks them, and the constrained one touches them.
    free = (python_named(args[1], K) if args[0] == "--case" else python_flag(K)).u
    assert np.abs(free).max() > max(-bounds["u_min"], bounds["u_max"])
    assert np.isclose(run.u.max(), bounds["u_max"]) or np.isclose(run.u.min(), bounds["u_min"])
    assert not np.allclose(run.u, free)


@pytest.mark.parametrize("case", BOUNDED)
def test_bounded_case_float_agrees_to_float_accuracy(fwsim, tmp_path, case):
    """--float against the Python package's float32 run (and its double one). The QP's active set
    is decided on rounded numbers, so the tolerance is looser than the unconstrained ULPS: measured
    at most 7.3 eps32 max|y| on sqrt(E_p) against float32, 21 against double; 64 sqrt(s) allowed."""
    args, bounds = BOUNDED[case]
    K = 30
    run = Run(fwsim, [*args, *bound_flags(bounds), "--iterations", str(K), "--float"], tmp_path, case)
    s = 4 if args[0] == "--case" else len(FLAG_CASE["times"])
    for dtype in (np.float32, np.float64):
        res = python_bounded(args, bounds, K, dtype=dtype, on_divergence="ignore")
        tol = np.sqrt(s) * 2 * ULPS * EPS32 * max(1.0, np.abs(res.y).max())
        assert np.abs(np.sqrt(run.errors) - np.sqrt(res.errors)).max() <= tol, dtype
        if dtype == np.float32:  # the same core in float: the same supervisor's verdict. Its batch may
            # differ: the two float runs are not bit for bit (above), and a batch is still once its
            # moves fall below 64 eps of the inputs, where rounding decides.
            assert (stalled_of(run.stderr) is None) == (res.stalled_at is None)
    assert np.abs(run.y - res.y).max() > 0  # float is not double
    assert_within_bounds(run.u, bounds, np.float32)


def test_relaxed_bounds_are_reported_per_iteration(fwsim, tmp_path):
    args, bounds = BOUNDED_RELAXED
    K = 10
    run = Run(fwsim, [*args, *bound_flags(bounds), "--iterations", str(K)], tmp_path, "relaxed")
    res = python_bounded(args, bounds, K)
    assert_close(run.errors, res.errors, 1e-12)
    assert_agree_double(run, res)
    T = run.u.shape[1]
    assert res.relaxed[0] == T  # every sample of the first batch
    np.testing.assert_array_equal(relaxed_of(run.stderr, K), res.relaxed)
    assert "fault" not in run.stderr
    # The amplitude is hard (never relaxed); the rate and increment hold wherever nothing was relaxed.
    assert_within_bounds(run.u, bounds, increment=False)
    ok = res.relaxed[1:] == 0
    assert np.abs(np.diff(run.u, axis=0))[ok].max() <= bounds["v_max"] * (1 + 1e-12)


def test_bounds_with_an_abort_are_undone_too(fwsim, tmp_path):
    """The constrained step through abort_batch(): the same output as without the abort, bit for bit."""
    args, bounds = BOUNDED["stable"]
    plain = Run(fwsim, [*args, *bound_flags(bounds), "--iterations", "8"], tmp_path, "plain")
    aborted = Run(fwsim, [*args, *bound_flags(bounds), "--iterations", "8", "--abort-at", "4:50"], tmp_path, "ab")
    for what in ("errors", "y", "u", "r"):
        np.testing.assert_array_equal(getattr(aborted, what), getattr(plain, what), err_msg=what)


def core_message(**bounds) -> str:
    """The core's message (ipilc::message(Constraints::check(T))) as the Python package raises it."""
    pc = ipilc.paper_case("stable")
    with pytest.raises(ValueError) as e:
        ipilc.IPILC(pc.model, **pc.tuning, constraints=ipilc.Constraints(**bounds)).run(pc.task, 1)
    return str(e.value).split("; first at")[0]  # Python adds where; firmware_sim prints the rule


@pytest.mark.parametrize(
    "flags,bounds",
    [
        (["--u-min", "1", "--u-max", "0"], dict(u_min=1.0, u_max=0.0)),
        (["--u-min", "nan"], dict(u_min=float("nan"))),
        (["--u-min", "inf"], dict(u_min=float("inf"))),
        (["--u-max", "-inf"], dict(u_max=-float("inf"))),
        (["--du-max", "-0.5"], dict(du_max=-0.5)),
        (["--du-max", "nan"], dict(du_max=float("nan"))),
        (["--v-max", "-1e-300"], dict(v_max=-1e-300)),
        (["--v-max", "nan"], dict(v_max=float("nan"))),
    ],
)
@pytest.mark.parametrize("where", ["named", "flags", "float"])
def test_bad_bound_exits_2_with_the_core_message(fwsim, flags, bounds, where):
    base = {"named": ["--case", "stable"], "flags": FLAG_ARGS, "float": ["--case", "stable", "--float"]}[where]
    p = subprocess.run([fwsim, *base, *flags], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stdout == ""
    first, usage = p.stderr.split("\n", 1)
    assert first == "firmware_sim: " + core_message(**bounds)
    assert usage.startswith("usage: firmware_sim --case")


@pytest.mark.parametrize("flag", ["--u-min", "--u-max", "--du-max", "--v-max"])
@pytest.mark.parametrize("value", ["x", "", "0.5,1,2", "1e", "0.5,"])
def test_bound_that_is_not_a_number_exits_2(fwsim, flag, value):
    p = subprocess.run([fwsim, "--case", "stable", flag, value], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stdout == ""
    expects = "a number (--case wood-berry: or one per input, X1,X2)"
    assert p.stderr.split("\n", 1)[0] == f"firmware_sim: {flag}: expected {expects}, got '{value}'"


@pytest.mark.parametrize("args", [["--case", "stable", "--u-max", "0.5,1"], ["--case", "stable", "--box"]])
def test_bounds_per_input_are_for_the_multivariable_case(fwsim, args):
    p = subprocess.run([fwsim, *args], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.split("\n", 1)[0] == (
        "firmware_sim: a bound of one value per input or output (X1,X2) and --box are for --case wood-berry "
        "(one input: one value)"
    )


def test_usage_names_the_bound_flags(fwsim):
    p = subprocess.run([fwsim, "--help"], capture_output=True, text=True, timeout=60)
    for flag in ("--u-min", "--u-max", "--du-max", "--v-max"):
        assert flag in p.stdout


def test_a_lambda0_the_fixed_reference_would_ignore_is_refused(fwsim):
    """As Python's run(): a --lambda0 other than the default with --reference fixed is an error."""
    p = subprocess.run([fwsim, *FLAG_ARGS, "--reference", "fixed"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.startswith("firmware_sim: --lambda0 has no effect with --reference fixed")
    default = [*FLAG_ARGS[:-1], "-0.8", "--reference", "fixed", "--iterations", "2"]
    assert subprocess.run([fwsim, *default], capture_output=True, text=True, timeout=60).returncode == 0


# --case wood-berry with every channel's gain 20 % off: the model's gains 1.2 times the plant's on the
# diagonal and 0.8 times off it (the plant's K_jj / 1.2, K_ji / 0.8), docs/mimo.md#the-adaptive-model.
WB_SKEW = ["--plant-gain", "0.8333333333333334,1.25,1.25,0.8333333333333334"]


def wood_berry_errors(fwsim: str, *args: str) -> tuple[np.ndarray, str]:
    p = subprocess.run([fwsim, "--case", "wood-berry", *args], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert [int(line.split()[0]) for line in lines] == list(range(1, len(lines) + 1))
    return np.array([float(line.split()[1]) for line in lines]), p.stderr


def test_wood_berry_adapts_with_a_gain_error(fwsim, tmp_path):
    """--adapt rls: the adapted model's E_p is below the fixed model's from batch 2 on, and less than
    half of it at batch 40; without --adapt, --plant-gain 1,1,1,1 is the plain named case byte for byte."""
    fixed, _ = wood_berry_errors(fwsim, "--iterations", "40", *WB_SKEW)
    adapted, err = wood_berry_errors(fwsim, "--iterations", "40", *WB_SKEW, "--adapt", "rls")
    assert fixed[0] == adapted[0] and fixed[0] > 1.0  # batch 1 on the nominal model; the skew hurts it
    assert np.all(adapted[1:] < fixed[1:])
    assert adapted[-1] < 0.5 * fixed[-1] and adapted[-1] < 1e-8 * adapted[0]
    assert "firmware_sim: adapted model a = " in err and "0 batch(es) without excitation, 0 estimate(s) rejected" in err
    model = err.split("a = ")[1].split(" (stacked")[0]
    a, b = model.split(", b = ")
    assert len(a.split()) == 4 and len(b.split()) == 32  # A_1 (2 x 2), B_1..B_8 (16 x 2), row by row
    # The same with the forgetting and the initial covariance given, and a CSV of every batch.
    csv = tmp_path / "wb.csv"
    again, _ = wood_berry_errors(
        fwsim, "--iterations", "40", *WB_SKEW, "--adapt", "rls", "--forgetting", "1", "--initial-covariance", "1e4",
        "--csv", str(csv),
    )  # fmt: skip
    assert np.array_equal(again, adapted)
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert rows.shape == (40 * 61, 8)
    forgetful, _ = wood_berry_errors(fwsim, "--iterations", "40", *WB_SKEW, "--adapt", "rls", "--forgetting", "0.9")
    assert np.all(forgetful[1:] < fixed[1:])
    # Adaptive without RLS settings is the Controller: the nominal gains are the named case itself.
    plain = subprocess.run([fwsim, "--case", "wood-berry", "--iterations", "20"], capture_output=True, text=True)
    same = subprocess.run(
        [fwsim, "--case", "wood-berry", "--iterations", "20", "--plant-gain", "1,1,1,1", "--adapt", "none"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert plain.returncode == 0 and same.stdout == plain.stdout
    # float: the same run converges too.
    single, _ = wood_berry_errors(fwsim, "--iterations", "40", *WB_SKEW, "--adapt", "rls", "--float")
    assert np.max(np.abs(single[:10] - adapted[:10])) <= 1e-4 * adapted[0]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--case", "stable", "--plant-gain", "1,1,1,1"], "--plant-gain is for --case wood-berry"),
        (["--case", "wood-berry", "--plant-gain", "1,1,1"], "--plant-gain: expected four numbers"),
        (["--case", "stable", "--adapt", "rls"], "--case takes no case flags"),
        (["--case", "wood-berry", "--adapt", "rls", "--forgetting", "2"], "RLS"),
    ],
)
def test_wood_berry_adaptation_flags_are_checked(fwsim, args, message):
    p = subprocess.run([fwsim, *args], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stdout == ""
    assert message in p.stderr.split("\n", 1)[0]


# --case wood-berry with input bounds (conventions §10, docs/constraints.md#several-inputs).
WB = ipilc.wood_berry()


def test_wood_berry_box_agrees_with_python(fwsim, tmp_path):
    """--box: the core's fixed-size constrained Wood-Berry run is Python's (dynamic sizes) to 1e-12
    in double and within float rounding with --float; its CSV's inputs never leave the box; the box
    given as per-input flags (X1,X2, formed here by LAPACK, an ulp from C++'s) gives the same run to
    1e-12."""
    lo, hi = wood_berry_bounds()
    csv = tmp_path / "box.csv"  # (the CSV's inputs are printed %.17g: exact)
    errors, err = wood_berry_errors(fwsim, "--iterations", "30", "--box", "--csv", str(csv))
    assert err == ""  # nothing relaxed (amplitude bounds alone), no fault
    res = ipilc.IPILC(WB.model, **WB.tuning, constraints=ipilc.Constraints(u_min=lo, u_max=hi)).run(
        WB.task, 30, plant=WB.plant, lambda0=WB.lambda0
    )
    assert_close(errors, res.errors, 1e-12)
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    u = rows[~np.isnan(rows[:, 4])][:, 4:6]
    ulp = 4 * np.finfo(float).eps * hi  # (C++'s box is formed by Cramer's rule, this one by LAPACK)
    assert np.all(u >= lo - ulp) and np.all(u <= hi + ulp) and np.any(np.abs(u - lo) <= ulp)
    given = [f"{float(lo[0])!r},{float(lo[1])!r}", f"{float(hi[0])!r},{float(hi[1])!r}"]
    explicit, _ = wood_berry_errors(fwsim, "--iterations", "30", "--u-min", given[0], "--u-max", given[1])
    single, _ = wood_berry_errors(fwsim, "--iterations", "30", "--box", "--float")
    assert np.max(np.abs(np.sqrt(single) - np.sqrt(errors))) <= 32 * np.finfo(np.float32).eps
    # (the flags give the box in double; --box rounds wood_berry_box's own double values)
    assert np.max(np.abs(explicit - errors)) <= 1e-12 * errors[0]


def test_wood_berry_rate_bounds_per_input_are_reported(fwsim, tmp_path):
    """A rate bound per input beside the box: from rest (u(-1,k) = 0) no input reaches the box at t = 0
    within it, so that one sample of each batch is relaxed and reported; every other rate step holds."""
    du = (0.02, 0.01)
    csv = tmp_path / "rate.csv"
    errors, err = wood_berry_errors(
        fwsim, "--iterations", "5", "--box", "--du-max", f"{du[0]},{du[1]}", "--csv", str(csv)
    )  # fmt: skip
    assert relaxed_of(err, 5).tolist() == [1] * 5
    rows = np.loadtxt(csv, delimiter=",", skiprows=1).reshape(5, 61, 8)
    steps = np.abs(np.diff(rows[:, :60, 4:6], axis=1))  # |u(t) - u(t-1)|, t = 1..59
    assert np.all(steps <= np.array(du) * (1 + 1e-12))
    res = ipilc.IPILC(
        WB.model,
        **WB.tuning,
        constraints=ipilc.Constraints(u_min=WB.box.u_min, u_max=WB.box.u_max, du_max=du),  # --box: the core's
    ).run(WB.task, 5, plant=WB.plant, lambda0=WB.lambda0)
    assert_close(errors, res.errors, 1e-12)
    assert res.relaxed.tolist() == [1] * 5


def test_wood_berry_box_with_u_bounds_is_refused(fwsim):
    p = subprocess.run([fwsim, "--case", "wood-berry", "--box", "--u-max", "1"], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.startswith("firmware_sim: --box is u_min and u_max of both inputs")


# ---- Output limits (--y-min --y-max: the QpOutputLimiter instantiation; conventions §10) -------------
# The heater of test_output_limits.py as a flag case (dynamic sizes): unconstrained, it overshoots its
# points (1.0 at t = 8 and 40) to 1.0245; y_max = 1.01 holds it. Paper case 2 (fixed sizes <2,2,4,3>):
# unconstrained its y peaks at 9.087 past the target 9 at t = 92; y_max = 9.03 holds it.
HEATER_ARGS = ["--a", "-1.6,0.64", "--b", "0.04", "--points", "8:1,40:1", "--T", "40"]
HEATER_ARGS += ["--N", "5", "--M", "3", "--Q", "1", "--S", "0.01"]
OUTPUT_LIMITED = {
    "heater": (HEATER_ARGS, 1.01),
    "stable": (["--case", "stable"], 9.03),
}


def violations_of(stderr: str, K: int) -> tuple[np.ndarray, np.ndarray]:
    """The per-iteration predicted and measured counts of firmware_sim's output-limit lines (0 where none)."""
    predicted, measured = np.zeros(K, dtype=int), np.zeros(K, dtype=int)
    pattern = r"iteration (\d+): output limits broken: (\d+) sample\(s\) predicted .*?, (\d+) output\(s\) measured"
    for k, p, m in re.findall(pattern, stderr):
        predicted[int(k) - 1], measured[int(k) - 1] = int(p), int(m)
    return predicted, measured


def python_heater(K: int, constraints=None, dtype=np.float64, **kw) -> ipilc.Result:
    model = ipilc.Carima([-1.6, 0.64], [0.04])
    task = ipilc.PointToPoint([8, 40], [1.0, 1.0], 40)
    return ipilc.IPILC(model, N=5, M=3, Q=1.0, S=0.01, constraints=constraints).run(task, K, dtype=dtype, **kw)


def python_output_limited(case: str, K: int, limit: float, dtype=np.float64) -> ipilc.Result:
    c = ipilc.Constraints(y_max=limit)
    if case == "heater":
        return python_heater(K, c, dtype=dtype)
    pc = ipilc.paper_case("stable")
    return ipilc.IPILC(pc.model, **pc.tuning, constraints=c).run(pc.task, K, lambda0=pc.lambda0, dtype=dtype)


@pytest.mark.parametrize("case", OUTPUT_LIMITED)
def test_output_limits_agree_with_python(fwsim, tmp_path, case):
    """E_p to 1e-12 and the signals to 1e-9 against ipilc.IPILC(..., constraints=Constraints(y_max=)),
    in double; the limit binds (the unconstrained run breaks it) and holds on the model at every
    batch, nothing reported; --float within float rounding of it."""
    args, limit = OUTPUT_LIMITED[case]
    K = 30
    run = Run(fwsim, [*args, "--y-max", repr(limit), "--iterations", str(K)], tmp_path, case)
    res = python_output_limited(case, K, limit)
    assert_close(run.errors, res.errors, 1e-12)
    assert_agree_double(run, res)
    free = python_heater(K) if case == "heater" else python_named("stable", K)
    assert free.y.max() > limit + 0.005
    assert run.y[:, 1:].max() <= limit * (1 + 1024 * np.finfo(float).eps)
    assert "output limits" not in run.stderr and not res.output_violations.measured.any()
    single = Run(fwsim, [*args, "--y-max", repr(limit), "--iterations", str(K), "--float"], tmp_path, case + "-f")
    res32 = python_output_limited(case, K, limit, dtype=np.float32)
    tol = 2 * ULPS * EPS32 * max(1.0, np.abs(res.y).max())
    assert np.abs(single.y - res32.y).max() <= tol and np.abs(single.y - res.y).max() <= tol


def test_output_limit_violations_under_mismatch_are_reported(fwsim, tmp_path):
    """The heater's plant 20 % above the model (--plant-b): the limit holds on the predictions, not on
    the plant, and firmware_sim reports per iteration the outputs measured past it, as Python counts them."""
    K = 10
    run = Run(fwsim, [*HEATER_ARGS, "--plant-b", "0.048", "--y-max", "1.01", "--iterations", str(K)], tmp_path, "mis")
    res = python_heater(K, ipilc.Constraints(y_max=1.01), plant=ipilc.Carima([-1.6, 0.64], [0.048]))
    assert_close(run.errors, res.errors, 1e-12)
    predicted, measured = violations_of(run.stderr, K)
    assert measured.sum() > 0
    np.testing.assert_array_equal(measured, res.output_violations.measured)
    np.testing.assert_array_equal(predicted, res.output_violations.predicted)


def test_output_limits_the_inputs_cannot_meet_are_reported(fwsim, tmp_path):
    """y_min = 0.3 with u_max = 5: from rest no input within its bound lifts the heater there at once,
    so those samples' QPs are soft (predicted) and their outputs measured below it, as Python has it."""
    K = 5
    args = [*HEATER_ARGS, "--y-min", "0.3", "--y-max", "1.01", "--u-max", "5", "--iterations", str(K)]
    run = Run(fwsim, args, tmp_path, "soft")
    res = python_heater(K, ipilc.Constraints(y_min=0.3, y_max=1.01, u_max=5.0))
    assert_close(run.errors, res.errors, 1e-9)
    predicted, measured = violations_of(run.stderr, K)
    assert np.all(predicted >= 1) and np.all(measured >= 1)
    np.testing.assert_array_equal(predicted, res.output_violations.predicted)
    np.testing.assert_array_equal(measured, res.output_violations.measured)
    assert run.u.max() <= 5.0


def test_wood_berry_output_limits_per_output_agree_with_python(fwsim):
    """--case wood-berry --y-max 1.02,inf (y1 held below 1.02, y2 free): the fixed-size QpOutputLimiter
    run against the exact column is Python's (dynamic sizes) to 1e-12, its counts too."""
    errors, err = wood_berry_errors(fwsim, "--iterations", "20", "--y-max", "1.02,inf")
    res = ipilc.IPILC(WB.model, **WB.tuning, constraints=ipilc.Constraints(y_max=[1.02, np.inf])).run(
        WB.task, 20, plant=WB.plant, lambda0=WB.lambda0
    )
    assert_close(errors, res.errors, 1e-12)
    predicted, measured = violations_of(err, 20)
    np.testing.assert_array_equal(predicted, res.output_violations.predicted)
    np.testing.assert_array_equal(measured, res.output_violations.measured)
    free, _ = wood_berry_errors(fwsim, "--iterations", "20")
    assert not np.allclose(errors, free)  # the limit binds


@pytest.mark.parametrize(
    "args, message",
    [
        (["--case", "stable", "--y-min", "1", "--y-max", "0"], "y_min and y_max must not be NaN, with y_min <= y_max"),
        (["--case", "stable", "--y-max", "nan"], "y_min and y_max must not be NaN"),
        (["--case", "stable", "--y-max", "1,2"], "a bound of one value per input or output (X1,X2)"),
        (["--case", "wood-berry", "--y-max", "1,2,3"], "--y-max: expected a number"),
    ],
)
def test_bad_output_limits_exit_2(fwsim, args, message):
    p = subprocess.run([fwsim, *args], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.split("\n", 1)[0].startswith("firmware_sim: " + message), p.stderr.split("\n", 1)[0]
