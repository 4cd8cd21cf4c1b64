"""Work bounded before it starts (issue 25, finding 5): the core estimates a setup's gains and a step's
work from the sizes alone (ipilc::setup_cost, step_cost); firmware_sim refuses a run beyond its cap
at once, and the Python package refuses gains beyond this machine's memory and says how long a long
run takes before starting it."""

import subprocess
import time
import warnings

import numpy as np
import pytest

import ipilc
from ipilc import _checks, _core

MODEL = ipilc.Carima([-0.5], [1.0])


def test_firmware_sim_refuses_a_setup_beyond_its_cap_at_once(fwsim):
    args = ["--a", "-0.5", "--b", "1", "--points", "500:1", "--T", "1000", "--N", "1000", "--M", "100"]
    start = time.perf_counter()
    p = subprocess.run([fwsim, *args, "--u-max", "0.1"], capture_output=True, text=True, timeout=60)
    elapsed = time.perf_counter() - start
    values, setup = _core.setup_cost(1, 1, 1000, 100, 1000, True)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.startswith(
        f"firmware_sim: the run needs about {setup + 30 * 1000 * _core.step_cost(1, 1, 1000, 100, True):.2g} "
    )
    assert f"(setup {setup:.2g}, at most" in p.stderr and f"more than {_core.long_work:.2g} (about 10 s)" in p.stderr
    assert elapsed < 5  # it spent 10 s and 888 MB in setup before
    assert values * 8 > 800e6  # the gains it would have allocated
    # Without bounds and with M = 10 the setup is 3.3e9 multiply-adds: within the cap, and it runs.
    light = [a if a != "100" else "10" for a in args]
    assert _core.setup_cost(1, 1, 1000, 10, 1000, False)[1] < 4e9
    light = subprocess.run([fwsim, *light, "--iterations", "1"], capture_output=True, text=True, timeout=120)
    assert light.returncode == 0, light.stderr


def test_a_long_run_says_how_long_before_starting():
    ctl = ipilc.IPILC(MODEL, N=1000, M=100, constraints=ipilc.Constraints(u_max=0.1))
    task = ipilc.PointToPoint([500], [1.0], T=1000)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the warning comes before any work: raised, the run never starts
        start = time.perf_counter()
        with pytest.raises(
            UserWarning, match=r"^this run needs about 1.\de\+11 multiply-adds \(setup 4.\de\+10, at most"
        ):
            ctl.run(task, 1)
        assert time.perf_counter() - start < 1
    ipilc.IPILC(MODEL).run(ipilc.PointToPoint([5], [1.0], T=10), 2)  # a small run says nothing (warnings are errors)


def test_gains_beyond_this_machines_memory_are_refused(monkeypatch):
    monkeypatch.setattr(_checks, "PHYSICAL_MEMORY", 2**20)
    ctl = ipilc.IPILC(MODEL, N=200, M=50, constraints=ipilc.Constraints(u_max=1.0))
    task = ipilc.PointToPoint([150], [1.0], T=200)
    with pytest.raises(ValueError, match=r"and the gains 0.0\d+ GiB, more than this machine's 0.000977 GiB"):
        ctl.run(task, 1)
    with pytest.raises(ValueError, match=r"and the gains"):
        ctl.online(task)
    values, _ = _core.setup_cost(1, 1, 200, 50, 200, True)
    assert values == 200 + 200**2 + 200 + 200**2 * 50 + 200 * 50 + 200 * 50**2  # g, k, cy; full k, cy, J


def test_a_long_certificate_says_how_long_before_starting():
    pc = ipilc.paper_case("stable")
    ctl = ipilc.IPILC(pc.model, **pc.tuning)
    task = ipilc.PointToPoint([300_000, 900_000], [1.0, 2.0], T=1_000_000)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        start = time.perf_counter()
        with pytest.raises(UserWarning, match=r"^the certificate at T = 1000000 \(arpack, 1 plant\(s\)\) needs about"):
            ipilc.analysis.convergence(ctl, task)
        assert time.perf_counter() - start < 1  # it spent 32 s and 525 MB before


def test_a_certificate_beyond_memory_is_refused(monkeypatch):
    monkeypatch.setattr(_checks, "PHYSICAL_MEMORY", 2**20)
    pc = ipilc.paper_case("stable")
    with pytest.raises(ValueError, match=r"^the certificate at T = 1000 \(dense\) needs about 0.0298 GiB, more than"):
        ipilc.analysis.convergence(ipilc.IPILC(pc.model, **pc.tuning), ipilc.PointToPoint([500], [1.0], T=1000))


def test_a_plant_set_beyond_keep_w_drops_each_w_as_it_is_made(monkeypatch):
    """40 plants at T = 200 would keep 40 W and U (25 MB) past a KEEP_W_BYTES of 1 MB: each certificate's
    W is gone before the next is made, not after all of them."""
    import gc
    import weakref

    from ipilc import analysis

    monkeypatch.setattr(analysis, "KEEP_W_BYTES", 2**20)
    made, alive_when_next = [], []
    real = analysis._certificate

    def watched(*args, **kwargs):
        gc.collect()
        alive_when_next.append(sum(ref() is not None for ref in made))
        cert = real(*args, **kwargs)
        made.append(weakref.ref(cert._W))
        return cert

    monkeypatch.setattr(analysis, "_certificate", watched)
    pc = ipilc.paper_case("stable")
    task = ipilc.PointToPoint([100, 200], [1.0, 2.0], T=200)
    plants = analysis.plant_set(pc.model, gain=(0.8, 1.2), samples=40, seed=1)
    cert = analysis.convergence(ipilc.IPILC(pc.model, **pc.tuning), task, plant=plants)
    assert len(made) == 40 and max(alive_when_next) == 0
    assert cert.W is None and np.isfinite(cert.rho)
