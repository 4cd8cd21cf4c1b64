"""The benchmark command writes the keys BENCHMARKS.md relies on (tiny sizes; no timed assertions)."""

import importlib.util
import json
import os
import subprocess

import numpy as np
import pytest

import ipilc
from ipilc import bench
from ipilc.__main__ import main


def require_binary():
    path = bench.find_binary()
    if path is None or not path.exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"ipilc_bench not found: IPILC_BENCH={path} (tests/run.sh builds it from the tree and sets it)")
        pytest.skip("ipilc_bench not built")


@pytest.mark.slow
def test_bench_quick_json_keys(tmp_path, monkeypatch):
    require_binary()
    real = bench.scaling
    monkeypatch.setattr(bench, "scaling", lambda quick, cap, Ts=None: real(quick, cap, (100, 1000)))
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert set(res["step_ns"]) == {"fixed_double", "fixed_float", "dynamic_double"}
    for key in ("step_ns_straightforward", "run_us", "oracle_ratio"):
        assert np.isfinite(res[key]) and res[key] > 0
    assert all(np.isfinite(v) and v > 0 for v in res["step_ns"].values())
    assert res["madds_per_step"] == 7  # N + n + m - 1 for the paper's case
    # The replay reproduces the closed loop bit for bit; the straightforward form agrees to rounding.
    assert res["cpp"]["checks"]["replay_max_du"] == [0, 0, 0]
    assert res["cpp"]["checks"]["straightforward_max_du"] < 1e-9
    assert res["cpp"]["repetitions"] >= 5
    # The constrained step (bounds never active, bounds that bind): every headline number measured.
    c = res["constrained"]
    for key in (
        "step_ns_unconstrained",
        "step_ns_inactive",
        "ratio_inactive_vs_unconstrained",
        "step_ns_active",
        "per_step_median_ns",
        "per_step_p99_ns",
        "per_step_max_ns",
        "worst_sample_median_ns",
        "qp_sample_median_ns",
        "active_samples_per_batch",
        "active_samples_per_batch_max",
        "qp_iterations_mean",
        "qp_iterations_max",
        "qp_ns",
    ):
        assert np.isfinite(c[key]) and c[key] > 0, key
    cc = res["cpp"]["constrained"]
    # Bit for bit: the replay, inactive bounds against the unconstrained step; the QPs recomputed
    # beside the controller reproduce its inputs, and every one finished.
    assert cc["checks"]["replay_max_du"] == 0 and cc["checks"]["inactive_vs_unconstrained_max_du"] == 0
    assert cc["checks"]["qp_mirror_max_du"] < 1e-12 and cc["checks"]["qp_unsolved"] == 0
    sp = cc["samples_per_batch"]  # both kinds of bound bind
    assert sp["at_amplitude_bound"]["min"] > 0 and sp["at_rate_bound"]["max"] > 0
    assert cc["qp_ns"]["count"] == len(cc["qp_ns"]["samples"]) > 0 and cc["per_step_ns"]["reps"] >= 5
    q = res["constrained_qp"]
    if importlib.util.find_spec("qpsolvers") is None:
        assert "error" in q
    else:  # the same QPs as ipilc_bench's batch, the run reproduced; every solver timed
        assert q["count"] == q["count_cpp"] > 0 and q["check_max_du"] < 1e-9
        assert q["fastest_solver"] in q["solvers"] and c["qp_fastest_solver"] == q["fastest_solver"]
        for key in ("core_ns", "core_python_ns", "fastest_ns", "ratio_core_vs_fastest", "ratio_core_python_vs_fastest"):
            assert np.isfinite(q[key]) and q[key] > 0, key
        assert all(v["median_ns"] > 0 for v in q["solvers"].values() if v["failed"] == 0)
    assert "qp_vs_daqp" in res["cpp"]  # measured, or why not (test_sample_qp_against_daqp)
    runs = res["constrained_runs"]  # whole constrained runs against the lifted QP (quick: T = 100, 1000)
    assert [r["T"] for r in runs] == [100, 1000]
    for r in runs:
        assert r["ipilc_s"] > 0 and np.isfinite(r["ipilc_ep"])
        if importlib.util.find_spec("qpsolvers") is not None:
            assert r["lifted_s"] > 0 and r["ratio"] > 0 and np.isfinite(r["lifted_ep"])
    a = res["analysis"]  # the convergence timings and the tune() sweep (quick grid: 16 points)
    assert a["dense_T100_method"] == "dense" and a["dense_T100_s"] > 0
    assert a["tune"]["points"] == 16 and a["tune"]["same_table"] == {"threads2": True, "dask2": True}
    assert a["tune"]["invalid_points"] == 0 and a["arpack_T1e4_method"] == "arpack"  # quick: T = 2000
    rows = {(r["case"], r["T"]): r for r in res["scaling"]}
    assert set(rows) == {(c, T) for c in ("stable", "unstable") for T in (100, 1000)}
    # E_p of one IPILC iteration at T = 100 on the stable case, as IPILC.run gives it.
    case = ipilc.paper_case("stable")
    ep = ipilc.IPILC(case.model, **case.tuning).run(case.task, 1, lambda0=case.lambda0).errors[0]
    assert rows[("stable", 100)]["ipilc"]["status"] == "ok"
    assert rows[("stable", 100)]["ipilc"]["E_p"] == pytest.approx(ep, rel=1e-12)
    for method in bench.METHODS:
        assert rows[("stable", 1000)][method]["status"] == "ok"
        assert rows[("stable", 1000)][method]["traced_bytes"] > 0


def test_sample_qp_against_daqp():
    """ipilc_bench's qp_vs_daqp: the core's sample QP and DAQP's C library, both called from C++, on
    the same QPs (bounds binding in each) give the same solutions, SISO and Wood-Berry (6 moves, the
    box). No timed assertion."""
    require_binary()
    out = subprocess.run([str(bench.find_binary()), "--quick"], capture_output=True, text=True, check=True).stdout
    d = json.loads(out)["qp_vs_daqp"]
    if "error" in d:  # built without DAQP's sources: required where tests/run.sh had them
        if os.environ.get("IPILC_REQUIRE_DAQP") == "1":
            pytest.fail(f"ipilc_bench has no DAQP comparison: {d['error']}")
        pytest.skip(d["error"])
    s = d["siso"]
    assert s["count"] > 0 and s["relaxed"] == 0  # so each dense QP is the one the core solved
    assert s["active"]["box"] > 0 and s["active"]["rate"] > 0 and s["active"]["max_per_qp"] >= 1
    ch = s["checks"]
    assert ch["max_dx_daqp"] < 1e-9 and ch["max_dx_daqp_quadprog"] < 1e-9 and ch["max_dx_core_no_hint"] < 1e-12
    assert ch["daqp_not_optimal"] == ch["daqp_quadprog_not_optimal"] == ch["daqp_default_not_optimal"] == 0
    timed = ("core_ns", "core_no_hint_ns", "daqp_ns", "daqp_quadprog_ns", "daqp_default_ns", "ratio_daqp_vs_core")
    assert all(np.isfinite(s[key]) and s[key] > 0 for key in timed)
    w = d["wood_berry"]
    assert w["variables"] == 6 and w["count"] > 0 and w["relaxed"] == 0 and w["active"]["box"] > 0
    assert w["checks"]["kkt_max"] < 1e-9 and w["checks"]["max_dx_warm_vs_quadprog"] < 1e-9
    assert w["checks"]["max_dx_core_vs_daqp"] < 1e-11  # both exact to rounding (primal_tol 1e-12)
    assert w["checks"]["daqp_not_optimal"] == w["checks"]["daqp_quadprog_not_optimal"] == 0
    assert all(np.isfinite(w[key]) and w[key] > 0 for key in ("core_ns", "daqp_ns", "daqp_quadprog_ns"))


def test_full_lifted_matrix_refused_above_cap():
    # 8 T^2 = 8 MB at T = 1000, above a 1 MB cap: refused before it is formed.
    res = bench.point("stable", "gradient_full", 1000, 2**20, 1)
    assert res["status"] == "over_cap"
    assert "MiB" in res["reason"]


def test_without_the_binary_the_command_says_how_to_build_it(monkeypatch, capsys):
    """The wheel does not carry ipilc_bench: `ipilc bench` says how to build it from the tree (exit 2)."""
    for value in (None, "/nonexistent/ipilc_bench"):
        if value is None:
            monkeypatch.delenv("IPILC_BENCH", raising=False)
        else:
            monkeypatch.setenv("IPILC_BENCH", value)
        assert main(["bench", "--quick"]) == 2
        err = capsys.readouterr().err
        assert bench.BUILD_BENCH in err and "IPILC_BENCH" in err
