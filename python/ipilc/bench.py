"""Benchmarks: `python -m ipilc bench [--json FILE] [--quick] [--plot FILE]` (BENCHMARKS.md).

- step_ns: the C++ benchmark binary ipilc_bench (cpp/bench/bench.cpp), built from the source tree in
  Release (BUILD_BENCH below; the wheel does not carry it) and named by $IPILC_BENCH, ns per
  controller step with the plant simulation timed apart;
- constrained: the constrained step from ipilc_bench (bounds given but never active, and bounds that
  bind: ns per step, per-step percentiles and worst sample, samples where the QP ran, its
  iterations), and the core's per-sample QP against every solver qpsolvers has here, on the QPs of
  one constrained batch (constrained_qps);
- qp_vs_daqp (in cpp): the core's sample QP against DAQP's C library, both called from C++ inside
  ipilc_bench on every binding QP of the constrained run, and DAQP alone on the Wood-Berry sample
  QPs (daqp_table);
- run_us, oracle_ratio: IPILC.run and ipilc.oracle.IPILC.run on the stable case, 30 iterations;
- mimo (in cpp) and wood_berry: the Wood-Berry 2x2 step from ipilc_bench beside one fixed-size
  matrix-vector product of its multiply-adds and a straightforward block form, ns per step for
  ny = nu = 1..4, and IPILC.run on the column against the oracle's block formulation;
- scaling: one iteration of IPILC and of the lifted baselines for T = 1e2..1e7, time and memory,
  each point in a forked child process, up to where a method fails;
- analysis: ipilc.analysis.convergence on case 2 (T = 100 dense, T = 1e4 matrix-free), and tune()
  over a grid of tunings serially, on 2 threads and on a 2-worker Dask LocalCluster.

Every number is a median of at least 5 repetitions. Benchmarks are not tests: nothing here asserts
a time.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import platform
import resource
import subprocess
import time
import tracemalloc
import warnings
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable

import numpy as np

REPS = 5  # repetitions behind every median, at least
MEMORY_CAP = 2 * 2**30  # bytes: the full lifted matrix (8 T^2) is refused above it, other points too
QUICK_MEMORY_CAP = 256 * 2**20
METHODS = ("ipilc", "gradient_rows", "gradient_full", "normopt_rows", "normopt_full")
CASES = ("stable", "unstable")
# The C++ benchmark is built from the source tree (not installed with the wheel), then named by $IPILC_BENCH.
BUILD_BENCH = (
    "cmake -S . -B build/bench -DCMAKE_BUILD_TYPE=Release -DIPILC_BUILD_TESTS=OFF "
    "-DIPILC_BUILD_FIRMWARE_SIM=OFF && cmake --build build/bench --target ipilc_bench"
)


def find_binary() -> Path | None:
    """The C++ benchmark named by $IPILC_BENCH (built from the source tree: BUILD_BENCH), or None."""
    env = os.environ.get("IPILC_BENCH")
    return Path(env) if env else None


def require_binary() -> Path:
    """The C++ benchmark (find_binary), or FileNotFoundError saying how to build it."""
    binary = find_binary()
    if binary is None or not binary.is_file():
        where = "IPILC_BENCH is not set" if binary is None else f"IPILC_BENCH={binary} is not a file"
        raise FileNotFoundError(
            f"the C++ benchmark ipilc_bench is not part of the wheel ({where}); build it in the "
            f"source tree with\n  {BUILD_BENCH}\nthen set "
            "IPILC_BENCH=$PWD/build/bench/cpp/bench/ipilc_bench"
        )
    return binary


def cpu_model() -> str:
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return platform.processor() or "unknown"


def machine() -> dict:
    return {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "load_average": list(os.getloadavg()),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
    }


def cpp_steps(quick: bool) -> dict:
    """ns per step from ipilc_bench (its JSON, verbatim)."""
    binary = require_binary()
    out = subprocess.run(
        [str(binary)] + (["--quick"] if quick else []), capture_output=True, text=True, check=True, timeout=600
    )
    return json.loads(out.stdout)


def constrained_summary(cs: dict) -> dict:
    """The headline numbers of the constrained step (ipilc_bench's "constrained", in full in res["cpp"])."""
    ps = cs["per_step_ns"]
    return {
        "step_ns_unconstrained": cs["step_ns"]["unconstrained"],
        "step_ns_inactive": cs["step_ns"]["inactive"],
        "ratio_inactive_vs_unconstrained": cs["ratio_inactive_vs_unconstrained"],
        "step_ns_active": cs["step_ns"]["active"],
        "per_step_median_ns": ps["median"],
        "per_step_p99_ns": ps["p99"],
        "per_step_max_ns": ps["max"],
        "worst_sample_median_ns": ps["worst_sample_median"],
        "qp_sample_median_ns": ps["active_sample_median"],
        "active_samples_per_batch": cs["samples_per_batch"]["qp_ran"]["mean"],
        "active_samples_per_batch_max": cs["samples_per_batch"]["qp_ran"]["max"],
        "qp_iterations_mean": cs["qp_iterations"]["mean"],
        "qp_iterations_max": cs["qp_iterations"]["max"],
        "qp_ns": cs["qp_ns"]["median"],
    }


LIMIT_TS = (100, 1000, 10000)  # whole constrained runs against the lifted QP
LIMIT_ITERATIONS = 10


def constrained_runs(quick: bool) -> list[dict]:
    """Whole constrained runs, IPILC against the lifted QP baseline (OSQP), on the stable case scaled
    to each T, with |u| bounded to 60 % of the unconstrained peak and |du| to 60 % of its largest step."""
    import ipilc
    from ipilc import baselines

    case = ipilc.paper_case("stable")
    out = []
    for T in LIMIT_TS[:2] if quick else LIMIT_TS:
        task = scaled_task(case, T)
        free = ipilc.IPILC(case.model, **case.tuning).run(task, LIMIT_ITERATIONS, lambda0=case.lambda0)
        amp = 0.6 * float(np.abs(free.u).max())
        rate = 0.6 * float(np.abs(np.diff(np.c_[np.zeros(LIMIT_ITERATIONS), free.u], axis=1)).max())
        c = ipilc.Constraints(u_min=-amp, u_max=amp, du_max=rate)
        ctl = ipilc.IPILC(case.model, **case.tuning, constraints=c)
        row: dict[str, Any] = {"T": T, "iterations": LIMIT_ITERATIONS}
        run = lambda: ctl.run(task, LIMIT_ITERATIONS, lambda0=case.lambda0)  # noqa: E731, B023 (used in this pass)
        row["ipilc_s"] = median_seconds(run, 5 if quick else 9)
        row["ipilc_ep"] = float(run().errors[-1])
        try:
            t0 = time.perf_counter()
            res = baselines.ConstrainedNormOptimalP2P(case.model, c).run(task, LIMIT_ITERATIONS)
            row["lifted_s"] = time.perf_counter() - t0
            row["lifted_ep"] = float(res.errors[-1])
            row["ratio"] = row["lifted_s"] / row["ipilc_s"]
        except (ImportError, baselines.LiftedMatrixError) as err:
            row["lifted_error"] = f"{type(err).__name__}: {err}"
        out.append(row)
    return out


def median_seconds(fn, reps: int) -> float:
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def python_runs(quick: bool) -> dict:
    """IPILC.run vs the NumPy oracle on the stable case, 30 iterations, medians per call."""
    import ipilc

    case = ipilc.paper_case("stable")
    fast = ipilc.IPILC(case.model, **case.tuning)
    slow = ipilc.oracle.IPILC(case.model, **case.tuning)
    run = lambda: fast.run(case.task, 30, lambda0=case.lambda0)  # noqa: E731
    oracle = lambda: slow.run(case.task, 30, lambda0=case.lambda0)  # noqa: E731
    run()
    n_run, n_oracle = (51, REPS) if quick else (501, 9)
    run_s = median_seconds(run, n_run)
    oracle_s = median_seconds(oracle, n_oracle)
    return {
        "run_us": run_s * 1e6,
        "oracle_us": oracle_s * 1e6,
        "oracle_ratio": oracle_s / run_s,
        "run_reps": n_run,
        "oracle_reps": n_oracle,
    }


def wood_berry_runs(quick: bool) -> dict:
    """IPILC.run on the Wood-Berry column (docs/mimo.md), 30 iterations, against the oracle's block
    formulation; medians per call."""
    import ipilc

    case = ipilc.wood_berry()
    fast, slow = ipilc.IPILC(case.model, **case.tuning), ipilc.oracle.IPILC(case.model, **case.tuning)
    task, plant = case.task, case.plant
    run = lambda: fast.run(task, 30, plant=plant)  # noqa: E731
    oracle = lambda: slow.run(task, 30, plant=plant)  # noqa: E731
    run()
    n_run, n_oracle = (21, 3) if quick else (201, 5)
    run_s, oracle_s = median_seconds(run, n_run), median_seconds(oracle, n_oracle)
    return {"run_us": run_s * 1e6, "oracle_us": oracle_s * 1e6, "oracle_ratio": oracle_s / run_s, "run_reps": n_run}


def mimo_table(res: dict) -> list[str]:
    """The multivariable lines of table(): ipilc_bench's Wood-Berry step and IPILC.run's."""
    m = res["cpp"].get("mimo")
    if not m:
        return [f"multivariable: {find_binary()} has no Wood-Berry step: rebuild ipilc_bench"]
    s, mv, r = m["step_ns"], m["matvec_ns"], m["ratio_step_to_matvec"]
    sc = m["scaling_N10_M3_ns"]
    return [
        f"Wood-Berry 2x2 step ({m['madds_per_step']} multiply-adds): double {s['fixed_double']:.3g} ns, float "
        f"{s['fixed_float']:.3g} ns; one fixed-size matrix-vector product of as many: {mv['double']:.3g} / "
        f"{mv['float']:.3g} ns (ratio {r['double']:.2f} / {r['float']:.2f}); straightforward block form "
        f"{m['step_ns_straightforward']:.4g} ns ({m['speedup_vs_straightforward']:.0f} x)",
        "  ns per step at N = 10, M = 3, ny = nu = 1..4: " + ", ".join(f"{sc[k]:.3g}" for k in ("1", "2", "3", "4")),
        f"  IPILC.run on Wood-Berry, 30 iterations: {res['wood_berry']['run_us']:.1f} us, oracle "
        f"{res['wood_berry']['oracle_us'] / 1e3:.1f} ms, ratio {res['wood_berry']['oracle_ratio']:.0f}",
    ]


def _qp_rows(W: np.ndarray, vstar: np.ndarray, up: np.ndarray, u_last: float, window: dict, kept: int):
    """One sample's QP as ``min 1/2 V'PV + q'V s.t. GV <= h`` (P = W, q = -W V*): the bounds of
    oracle.sample_qp, the kinds the core kept (0 all, 1 no increment, 2 amplitude), finite rows only."""
    Mt = W.shape[0]
    eye = np.eye(Mt)
    diff = eye - np.eye(Mt, k=-1)
    step = up - np.r_[u_last, up[:-1]]
    rows = [(np.r_[eye, -eye], np.r_[window["u_max"] - up, up - window["u_min"]])]
    if kept <= 1:
        rows.append((np.r_[diff, -diff], np.r_[window["du_max"] - step, window["du_max"] + step]))
    if kept == 0:
        rows.append((np.r_[eye, -eye], np.r_[window["v_max"], window["v_max"]]))
    G = np.vstack([g for g, _ in rows])
    h = np.concatenate([b for _, b in rows])
    finite = np.isfinite(h)
    return W, -(W @ vstar), G[finite], h[finite]


def batch_qps(cpp: dict) -> tuple[list, float]:
    """The per-sample QPs of the constrained batch ipilc_bench timed its QPs on (cpp["constrained"]):
    the run with the same bounds by the core (IPILC.run), each sample's problem formed by
    ipilc.oracle (law: K, e, W; V* = gamma K e), kept at the samples where ipilc_bench's QP ran
    (its qp_ns.samples), else where V* breaks a bound here (the core's QP runs, _core.sample_qp
    says). Each entry: P, q, G, h, the core's solution V, and whether V* breaks a bound here: at a
    converged sample on the bound, V* is rounding residue (1e-17) whose sign decides. Also returns
    the largest |u(t) - u from the QP| of the batch, a check that the problems are the run's."""
    import ipilc

    from . import _core, oracle

    c = cpp["constrained"]
    b = c["bounds"]
    case = ipilc.paper_case(cpp["case"])
    cons = ipilc.Constraints(u_min=b["u_min"], u_max=b["u_max"], du_max=b["du_max"])
    k = int(c["qp_ns"]["batch"])
    res = ipilc.IPILC(case.model, **case.tuning, constraints=cons).run(
        case.task, k + 1, lambda0=case.lambda0, initial_reference="smooth"
    )
    ora = oracle.IPILC(case.model, **case.tuning, constraints=cons)
    T = case.task.T
    ym = res.y_measured if res.y_measured is not None else res.y
    y, u, r = ym[k], res.u[k], res.reference[k]
    y_prev, u_prev = (ym[k - 1], res.u[k - 1]) if k > 0 else (np.zeros(T + 1), np.zeros(T))
    pad = max(case.model.n, case.model.m)
    dy, v = np.zeros(pad + T + 1), np.zeros(pad + T)
    dy[pad:] = y - y_prev
    v[pad:] = u - u_prev
    bounds = cons.arrays(T)
    samples = c["qp_ns"].get("samples")
    qps, worst = [], 0.0
    for t in range(T):
        K, e, W = ora.law(t, T, r, y_prev, dy, v)
        Mt = W.shape[0]
        vstar = ora.gamma * (K @ e)
        window = {name: np.ascontiguousarray(a[t : t + Mt]) for name, a in bounds.items()}
        given = _core.Constraints(
            **{name: window[name] for name in ("u_min", "u_max", "du_max", "v_max") if getattr(cons, name) is not None}
        )
        up, u_last = np.ascontiguousarray(u_prev[t : t + Mt]), float(u[t - 1]) if t else 0.0
        V, kept, iterations, solved, u0, _ = _core.sample_qp(W, vstar, up, u_last, given)
        worst = max(worst, abs(u0 - u[t]))
        ran = kept != 0 or iterations > 0
        if (t in samples) if samples is not None else ran:
            P, q, G, h = _qp_rows(W, vstar, up, u_last, window, kept)
            qps.append(
                dict(t=t, P=P, q=q, G=G, h=h, V=np.asarray(V).ravel(), ran=ran, args=(W, vstar, up, u_last, given))
            )
    return qps, worst


def _median_ns(fn, reps: int) -> float:
    times = []
    for _ in range(reps):
        t0 = time.perf_counter_ns()
        fn()
        times.append(time.perf_counter_ns() - t0)
    return float(np.median(times))


def constrained_qps(cpp: dict, quick: bool) -> dict:
    """The core's per-sample QP against qpsolvers on the QPs of one constrained batch (batch_qps):
    every solver in qpsolvers.available_solvers, called through qpsolvers.solve_qp with its default
    settings, dense matrices where it takes them (else CSC, converted beforehand), nothing warm;
    per solver the median over the QPs of the median of `reps` calls per QP. ratio: the core's
    median ns per QP (ipilc_bench, SampleQp::solve on the same batch) / the fastest solver's."""
    out: dict[str, Any] = {}
    try:
        import qpsolvers
    except ImportError:
        return {"error": "qpsolvers is not installed (pip install ipilc[qp])"}
    from scipy import sparse

    from . import _core

    qps, worst = batch_qps(cpp)
    out["batch"] = int(cpp["constrained"]["qp_ns"]["batch"])
    out["count"] = len(qps)
    out["count_cpp"] = int(cpp["constrained"]["qp_ns"]["count"])
    out["count_breaking_a_bound_here"] = sum(p["ran"] for p in qps)
    out["check_max_du"] = float(worst)
    if not qps:
        return dict(out, error="no sample of the batch broke a bound")
    reps = REPS if quick else 21
    out["reps_per_qp"] = reps
    solvers: dict[str, dict] = {}
    for name in qpsolvers.available_solvers:
        dense = name in qpsolvers.dense_solvers
        per, err, failed = [], 0.0, 0
        for p in qps:
            P, G = (p["P"], p["G"]) if dense else (sparse.csc_matrix(p["P"]), sparse.csc_matrix(p["G"]))
            call = lambda: qpsolvers.solve_qp(P, p["q"], G, p["h"], solver=name)  # noqa: E731, B023 (as above)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    x = call()
                    if x is None:
                        failed += 1
                        continue
                    err = max(err, float(np.abs(x - p["V"]).max()))
                    per.append(_median_ns(call, reps))
            except Exception:  # a solver that cannot take the problem: counted, not fatal
                failed += 1
        solvers[name] = {
            "median_ns": float(np.median(per)) if per else float("nan"),
            "mean_ns": float(np.mean(per)) if per else float("nan"),
            "max_ns": float(np.max(per)) if per else float("nan"),
            "inputs": "dense" if dense else "csc",
            "max_abs_dV_vs_core": err,
            "failed": failed,
        }
    out["solvers"] = solvers
    ok = {k: v for k, v in solvers.items() if v["failed"] == 0 and np.isfinite(v["median_ns"])}
    core_ns = float(cpp["constrained"]["qp_ns"]["median"])
    out["core_ns"] = core_ns
    out["core_python_ns"] = float(
        np.median(
            [
                _median_ns(lambda: _core.sample_qp(*p["args"]), reps)  # noqa: B023
                for p in qps
            ]
        )
    )
    if ok:
        fastest = min(ok, key=lambda k: ok[k]["median_ns"])
        out["fastest_solver"] = fastest
        out["fastest_ns"] = ok[fastest]["median_ns"]
        out["ratio_core_vs_fastest"] = core_ns / ok[fastest]["median_ns"]
        out["ratio_core_python_vs_fastest"] = out["core_python_ns"] / ok[fastest]["median_ns"]
    return out


def scaled_task(case, T: int):
    """The paper case's task stretched to a batch of length T: t_i -> round(t_i T / 100)."""
    import ipilc

    times = np.maximum(1, np.round(case.task.times * (T / case.task.T)).astype(np.int64))
    return ipilc.PointToPoint(times, case.task.values, T)


TUNE_GRID: dict[str, Any] = dict(
    N=[2, 3, 4, 5, 6, 8, 10, 12, 16, 20],
    M=[1, 2],
    S=list(np.logspace(-4, 1, 10)),
    lambda0=[-0.5, -0.8, -1.0, -1.2, -1.5],
)  # 1000 tunings
QUICK_TUNE_GRID: dict[str, Any] = dict(N=[3, 4], M=[1, 2], S=[1e-2, 1.0], lambda0=[-0.8, -1.0])


def analysis_runs(quick: bool) -> dict:
    """convergence() seconds on case 2, and tune() tunings per second: serial, 2 threads, Dask."""
    from concurrent.futures import ThreadPoolExecutor

    import ipilc

    from . import analysis

    case = ipilc.paper_case("stable")
    ctl = ipilc.IPILC(case.model, **case.tuning)
    reps = REPS
    out: dict[str, Any] = {}
    for key, T, ref in (
        ("dense_T100_s", 100, "updating"),
        ("arpack_T1e4_s", 10_000, "updating"),
        ("power_T1e4_fixed_s", 10_000, "fixed"),
    ):
        if quick and T > 100:
            T = 2000
        task = scaled_task(case, T)
        cert = analysis.convergence(ctl, task, ref)
        timed = lambda: analysis.convergence(ctl, task, ref)  # noqa: E731, B023 (used in this pass)
        out[key] = median_seconds(timed, reps if T <= 2000 else 3)
        out[key.replace("_s", "_method")] = cert.method
        out[key.replace("_s", "_rho")] = cert.rho
    grid = QUICK_TUNE_GRID if quick else TUNE_GRID
    runs = {}
    t0 = time.perf_counter()
    serial = analysis.tune(case.model, case.task, **grid)
    runs["serial"] = time.perf_counter() - t0
    with ThreadPoolExecutor(2) as pool:
        t0 = time.perf_counter()
        threaded = analysis.tune(case.model, case.task, executor=pool, **grid)
        runs["threads2"] = time.perf_counter() - t0
    same = {"threads2": bool(serial.table.equals(threaded.table))}
    try:
        import distributed
    except ImportError:
        runs["dask2"] = float("nan")
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with (
                distributed.LocalCluster(
                    n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
                ) as lc,
                distributed.Client(lc) as client,
            ):
                analysis.tune(case.model, case.task, executor=client, **QUICK_TUNE_GRID)  # warm the workers
                t0 = time.perf_counter()
                clustered = analysis.tune(case.model, case.task, executor=client, **grid)
                runs["dask2"] = time.perf_counter() - t0
        same["dask2"] = bool(serial.table.equals(clustered.table))
    points = len(serial.table)
    out["tune"] = {
        "points": points,
        "seconds": runs,
        "per_second": {k: points / v for k, v in runs.items()},
        "speedup_threads2": runs["serial"] / runs["threads2"],
        "same_table": same,
        "invalid_points": int((serial.table["error"] != "").sum()),
    }
    return out


def _maxrss() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: KiB


def _one_point(case_name: str, method: str, T: int, cap: int, reps: int) -> dict:
    """One iteration of `method` at batch length T (in a forked child): median time, peak memory."""
    import ipilc
    from ipilc import baselines

    case = ipilc.paper_case(case_name)
    task = scaled_task(case, T)
    extra = 0  # bytes the C++ core allocates outside NumPy (not seen by tracemalloc)
    fn: Callable[[], ipilc.BatchResult]
    if method == "ipilc":
        ctl = ipilc.IPILC(case.model, **case.tuning)
        fn = lambda: ctl.run(task, 1, lambda0=case.lambda0, keep="last")  # noqa: E731
        # _core.run's own reference buffer r (T+1 doubles, an Eigen vector); y and u of the batch
        # live in the NumPy outputs (keep >= 1), which tracemalloc sees.
        extra = 8 * (T + 1)
    else:
        cls = baselines.GradientP2P if method.startswith("gradient") else baselines.NormOptimalP2P
        lifted = cls(case.model, lifted=method.split("_")[1], max_bytes=cap)
        fn = lambda: lifted.run(task, 1, keep="last")  # noqa: E731
    rss0 = _maxrss()
    t0 = time.perf_counter()
    try:
        with np.errstate(all="ignore"):
            first = fn()
    except baselines.LiftedTooLargeError as e:
        return {"status": "over_cap", "reason": str(e)}
    except (baselines.LiftedOverflowError, np.linalg.LinAlgError, OverflowError, FloatingPointError) as e:
        return {"status": "overflow", "reason": f"{type(e).__name__}: {e}"}
    first_s = time.perf_counter() - t0
    rss = _maxrss() - rss0
    if rss > cap:
        return {"status": "over_cap", "reason": f"peak RSS rose by {rss / 2**20:.0f} MiB, above the cap"}
    if not np.all(np.isfinite(first.errors)):
        return {"status": "overflow", "reason": "E_p is not finite"}
    seconds = median_seconds(fn, reps - 1) if reps > 1 else first_s
    tracemalloc.start()
    fn()
    traced = tracemalloc.get_traced_memory()[1] + extra
    tracemalloc.stop()
    out = {"status": "ok", "ms": seconds * 1e3, "rss_bytes": rss, "traced_bytes": traced, "E_p": float(first.errors[0])}
    if method == "ipilc" and T >= 10**5:  # where the time of one long iteration goes
        out["initial_reference_ms"] = median_seconds(lambda: ctl.initial_reference(task), reps) * 1e3
    return out


def _child(conn, *args):
    try:
        conn.send(_one_point(*args))
    except Exception as e:  # recorded, not raised: the scaling table says where a method failed
        conn.send({"status": "error", "reason": f"{type(e).__name__}: {e}"})
    finally:
        conn.close()


def point(case_name: str, method: str, T: int, cap: int, reps: int) -> dict:
    """_one_point in a forked child, so that its peak RSS is its own."""
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(send, case_name, method, T, cap, reps))
    with warnings.catch_warnings():  # Python >= 3.12 warns on fork with threads (OpenBLAS); the child only computes
        warnings.simplefilter("ignore", DeprecationWarning)
        proc.start()
    send.close()
    try:
        out = recv.recv()
    except EOFError:
        out = {"status": "error", "reason": f"child exited with code {proc.exitcode}"}
    proc.join()
    return out


def scaling(quick: bool, cap: int, Ts=None) -> list[dict]:
    """One entry per (case, T): {"T", "case", method: {status, ms, rss_bytes, traced_bytes, ...}}."""
    Ts = Ts or ([10**k for k in range(2, 6)] if quick else [10**k for k in range(2, 8)])
    rows = []
    for case_name in CASES:
        failed: dict[str, int] = {}
        last: dict[str, dict] = {}
        for T in Ts:
            row = {"T": T, "case": case_name}
            for method in METHODS:
                if method in failed:
                    row[method] = {"status": "not_run", "reason": f"failed at T = {failed[method]}"}
                    continue
                prev = last.get(method)
                if (
                    prev
                    and T > prev["T"]
                    and max(prev["rss_bytes"], prev["traced_bytes"]) * T / prev["T"] > cap
                    and not method.endswith("_full")
                ):
                    res = {"status": "over_cap", "reason": "memory predicted from the last decade exceeds the cap"}
                else:
                    res = point(case_name, method, T, cap, REPS)
                row[method] = res
                if res["status"] == "ok":
                    last[method] = dict(res, T=T)
                else:
                    failed[method] = T
            rows.append(row)
    return rows


def _cell(p: dict, key: str) -> str:
    if p["status"] != "ok":
        return p["status"]
    return f"{p['ms']:.3g}" if key == "ms" else f"{p[key] / 2**20:.3g}"


def table(res: dict) -> str:
    s = res["step_ns"]
    c = res["cpp"]
    lines = [
        f"machine: {res['machine']['cpu']}, {res['machine']['cores']} cores, {res['machine']['date']}, "
        f"load average at start {res['machine']['load_average'][0]:.2f}",
        f"C++ step, paper case '{c['case']}' (T = {c['T']}, {c['iterations']} iterations), median of "
        f"{c['repetitions']} repetitions, plant timed apart:",
        f"  {'instantiation':<32}{'ns/step':>10}{'madds':>7}",
    ]
    for key, label in (
        ("fixed_double", "<double,2,2,4,3>"),
        ("fixed_float", "<float,2,2,4,3>"),
        ("dynamic_double", "<double,Dynamic...>"),
    ):
        lines.append(f"  {label:<32}{s[key]:>10.3g}{c['madds_per_step']:>7}")
    lines.append(
        f"  {'straightforward eqs. 19-23':<32}{res['step_ns_straightforward']:>10.4g}"
        f"   (fixed double is {res['step_ns_straightforward'] / s['fixed_double']:.0f} x faster)"
    )
    t = c["timings_ns_per_sample"]
    lines.append(
        f"  plant alone {t['plant_fixed_double']['median']:.3g} ns, closed loop "
        f"{t['closed_loop_fixed_double']['median']:.3g} ns per sample (fixed double)"
    )
    cs = c.get("constrained")
    if cs:
        lines.extend(constrained_table(cs, res.get("constrained_qp", {})))
    if "qp_vs_daqp" in c:
        lines.extend(daqp_table(c["qp_vs_daqp"]))
    lines.append(
        f"Python, stable case, 30 iterations: IPILC.run {res['run_us']:.1f} us, oracle "
        f"{res['oracle_us'] / 1e3:.1f} ms, ratio {res['oracle_ratio']:.0f}"
    )
    lines.extend(mimo_table(res))
    for r in res.get("constrained_runs", []):
        lifted = (
            f"lifted QP (OSQP) {r['lifted_s']:.3g} s, E_p {r['lifted_ep']:.4g}, ratio {r['ratio']:.0f}"
            if "lifted_s" in r
            else f"lifted QP: {r['lifted_error'][:70]}"
        )
        lines.append(
            f"constrained run, case 2 at T = {r['T']}, {r['iterations']} iterations: IPILC "
            f"{r['ipilc_s'] * 1e3:.3g} ms, E_p {r['ipilc_ep']:.4g}; {lifted}"
        )
    a = res.get("analysis")
    if a:
        lines.append(
            f"analysis.convergence, case 2: T = 100 dense {a['dense_T100_s'] * 1e3:.3g} ms; T = 1e4 "
            f"UR {a['arpack_T1e4_method']} {a['arpack_T1e4_s']:.3g} s; "
            f"T = 1e4 FR {a['power_T1e4_fixed_method']} {a['power_T1e4_fixed_s']:.3g} s"
        )
        tu = a["tune"]
        ps = tu["per_second"]
        lines.append(
            f"analysis.tune, {tu['points']} tunings of case 2: {ps['serial']:.0f}/s serial, "
            f"{ps['threads2']:.0f}/s on 2 threads ({tu['speedup_threads2']:.2f} x), "
            f"{ps['dask2']:.0f}/s on a 2-worker Dask LocalCluster; same table: {tu['same_table']}"
        )
    for key, title in (
        ("ms", "One iteration vs T: median time [ms]"),
        ("traced_bytes", "peak allocated memory [MiB] (tracemalloc peak + the C++ core's buffers)"),
        ("rss_bytes", "peak RSS rise of the process [MiB] (ru_maxrss, coarse below ~1 MiB)"),
    ):
        lines.append(title + f"; memory cap {res['memory_cap_bytes'] / 2**20:.0f} MiB:")
        lines.append(f"  {'case':<9}{'T':>8}" + "".join(f"{m:>15}" for m in METHODS))
        for row in res["scaling"]:
            lines.append(f"  {row['case']:<9}{row['T']:>8.0e}" + "".join(f"{_cell(row[m], key):>15}" for m in METHODS))
    return "\n".join(lines)


def constrained_table(cs: dict, qp: dict) -> list[str]:
    """The constrained step's lines of table()."""
    b, st, ps, sp = cs["bounds"], cs["step_ns"], cs["per_step_ns"], cs["samples_per_batch"]
    lines = [
        f"Constrained step, {cs['instantiation']}, same replay (interleaved with the unconstrained one):",
        f"  bounds never active (+-{b['inactive']:g}): {st['inactive']:.3g} ns/step vs {st['unconstrained']:.3g} "
        f"unconstrained, ratio {cs['ratio_inactive_vs_unconstrained']:.2f} (target <= 2)",
        f"  bounds that bind (|u| <= {b['u_max']:.4g} = {b['fraction']:.0%} of the peak, "
        f"|du| <= {b['du_max']:.4g}): {st['active']:.3g} ns/step over the run",
        f"  per step ({ps['reps']} replays, clock {ps['clock_overhead_ns']:.3g} ns subtracted): median "
        f"{ps['median']:.3g}, p99 {ps['p99']:.3g}, p99.9 {ps['p999']:.3g}, max {ps['max']:.3g} ns; worst sample "
        f"(median over replays) {ps['worst_sample_median']:.3g} ns at (k, t) = {tuple(ps['worst_sample'])} "
        f"(target <= 150); QP samples {ps['active_sample_median']:.3g} ns median, others "
        f"{ps['inactive_sample_median']:.3g}",
        f"  QP ran at {sp['qp_ran']['mean']:.1f} samples per batch (min {sp['qp_ran']['min']:.0f}, max "
        f"{sp['qp_ran']['max']:.0f}); at the amplitude bound {sp['at_amplitude_bound']['mean']:.1f}, at the rate "
        f"bound {sp['at_rate_bound']['mean']:.1f}; iterations mean {cs['qp_iterations']['mean']:.2f}, max "
        f"{cs['qp_iterations']['max']}",
    ]
    q = cs["qp_ns"]
    lines.append(
        f"  one QP alone (SampleQp::solve, batch {q['batch']}, {q['count']} QPs): median {q['median']:.3g} "
        f"ns, max {q['max']:.3g}; V* feasible (early return) {cs['qp_feasible_check_ns']['median']:.3g} ns"
    )
    if qp.get("solvers"):
        names = sorted(qp["solvers"], key=lambda k: qp["solvers"][k]["median_ns"])
        lines.append(
            "  qpsolvers on the same QPs (median ns per QP): "
            + ", ".join(f"{k} {qp['solvers'][k]['median_ns']:.3g}" for k in names)
        )
        if "fastest_solver" in qp:
            lines.append(
                f"  core / fastest ({qp['fastest_solver']}): {qp['ratio_core_vs_fastest']:.3g} "
                f"({qp['fastest_ns'] / qp['core_ns']:.0f} x faster); through pybind11 (_core.sample_qp) "
                f"{qp['core_python_ns']:.3g} ns, ratio {qp['ratio_core_python_vs_fastest']:.3g}"
            )
    elif qp.get("error"):
        lines.append(f"  qpsolvers: {qp['error']}")
    return lines


def daqp_table(d: dict) -> list[str]:
    """The lines of table() for ipilc_bench's qp_vs_daqp: ns per QP, both called from C++."""
    if "error" in d:
        return [f"Sample QP against DAQP: not measured ({d['error']})"]
    s, w = d["siso"], d["wood_berry"]
    lines = [
        f"Sample QP against DAQP {d['daqp']['version']} (C, called from C++; {d['daqp']['settings']}), "
        f"{s['count']} binding QPs of the constrained run: core {s['core_ns']:.3g} ns per QP, DAQP set up "
        f"{s['daqp_ns']:.3g} (ratio {s['ratio_daqp_vs_core']:.2f}), at its default tolerance "
        f"{s['daqp_default_ns']:.3g}, daqp_quadprog {s['daqp_quadprog_ns']:.3g}; max |dV| "
        f"{s['checks']['max_dx_daqp']:.2g}",
    ]
    if "error" in w:
        lines.append(f"  Wood-Berry: {w['error']}")
    else:
        lines.append(
            f"  Wood-Berry ({w['variables']} moves, {w['count']} binding QPs, DAQP alone: the core has no "
            f"MIMO QP yet): DAQP set up {w['daqp_ns']:.3g} ns, default tolerance {w['daqp_default_ns']:.3g}, "
            f"daqp_quadprog {w['daqp_quadprog_ns']:.3g}"
        )
    return lines


def plot(res: dict, path: str) -> None:
    """docs/scaling.png: log-log time and memory of one iteration vs T, each method and case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_t, ax_m) = plt.subplots(1, 2, figsize=(11, 4.2))
    styles = {"stable": "-", "unstable": "--"}
    colors = dict(zip(METHODS, ("C0", "C1", "C2", "C3", "C4")))
    for case_name in CASES:
        for m in METHODS:
            pts = [(r["T"], r[m]) for r in res["scaling"] if r["case"] == case_name and r[m]["status"] == "ok"]
            if not pts:
                continue
            T = [p[0] for p in pts]
            ax_t.loglog(
                T, [p[1]["ms"] for p in pts], styles[case_name], marker="o", color=colors[m], label=f"{m} ({case_name})"
            )
            ax_m.loglog(
                T,
                [p[1]["traced_bytes"] / 2**20 for p in pts],
                styles[case_name],
                marker="o",
                color=colors[m],
                label=f"{m} ({case_name})",
            )
    ax_t.set(xlabel="T (samples per batch)", ylabel="one iteration [ms]", title="time")
    ax_m.set(xlabel="T (samples per batch)", ylabel="peak allocated memory [MiB]", title="memory")
    ax_m.axhline(res["memory_cap_bytes"] / 2**20, color="k", lw=0.8, ls=":", label="memory cap")
    for ax in (ax_t, ax_m):
        ax.grid(True, which="major", alpha=0.3)
    ax_m.legend(fontsize=7, loc="lower right")
    fig.suptitle(
        f"One iteration vs batch length T (points stop where a method fails), {res['machine']['cpu']}", fontsize=9
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def bench(quick: bool = False, json_path: str | None = None, plot_path: str | None = None, Ts=None) -> dict:
    cap = QUICK_MEMORY_CAP if quick else MEMORY_CAP
    res: dict[str, Any] = {"machine": machine(), "quick": quick, "memory_cap_bytes": cap}
    cpp = cpp_steps(quick)
    res["cpp"] = cpp
    res["step_ns"] = cpp["step_ns"]
    res["madds_per_step"] = cpp["madds_per_step"]
    res["step_ns_straightforward"] = cpp["step_ns_straightforward"]
    if "constrained" in cpp:
        res["constrained"] = constrained_summary(cpp["constrained"])
        q = res["constrained_qp"] = constrained_qps(cpp, quick)
        if "ratio_core_vs_fastest" in q:
            res["constrained"].update(
                qp_fastest_solver=q["fastest_solver"],
                qp_fastest_ns=q["fastest_ns"],
                qp_ratio_core_vs_fastest=q["ratio_core_vs_fastest"],
            )
    else:  # an ipilc_bench from before the constrained step
        res["constrained"] = {"error": f"{find_binary()} has no constrained step: rebuild ipilc_bench"}
    res.update(python_runs(quick))
    res["wood_berry"] = wood_berry_runs(quick)
    res["constrained_runs"] = constrained_runs(quick)
    res["analysis"] = analysis_runs(quick)
    res["scaling"] = scaling(quick, cap, Ts)
    res["machine"]["load_average_end"] = list(os.getloadavg())
    print(table(res))
    if json_path:
        Path(json_path).write_text(json.dumps(res, indent=1) + "\n")
    if plot_path:
        plot(res, plot_path)
    return res
