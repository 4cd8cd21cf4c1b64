"""The benchmark command writes the keys BENCHMARKS.md relies on (tiny sizes; no timed assertions)."""

import json
import os

import numpy as np
import pytest

import ipilc
from ipilc import bench
from ipilc.__main__ import main


def require_binary():
    path = bench.find_binary()
    if path is None or not path.exists():
        if os.environ.get("CI") == "true":
            pytest.fail("ipilc_bench is not installed beside ipilc._core (ipilc/bin/ipilc_bench)")
        pytest.skip("ipilc_bench not built")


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


def test_full_lifted_matrix_refused_above_cap():
    # 8 T^2 = 8 MB at T = 1000, above a 1 MB cap: refused before it is formed.
    res = bench.point("stable", "gradient_full", 1000, 2**20, 1)
    assert res["status"] == "over_cap"
    assert "MiB" in res["reason"]
